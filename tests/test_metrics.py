"""Metrics of a run (runtime/core/metrics.py): on synthetic logs whose norms are known in
closed form, every key of docs/simulation.md equals the hand-computed value (D-13 norms)."""
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime.core import logio
from tiltmrac.runtime.core import metrics as M

ROOT = Path(__file__).resolve().parents[1]
T_MAX = 10.0


def log_of(t, completed=True, wall_s=2.5, **signals):
    """A FlightLog with time t (N,), zeros elsewhere, and the given columns (name -> (N,) or scalar)."""
    cols = logio.zeros_columns(len(t))
    cols["t"] = np.asarray(t, dtype=float)
    cols["h"][:] = 100.0
    for name, value in signals.items():
        cols[name] = np.broadcast_to(np.asarray(value, dtype=cols[name].dtype), (len(t),)).copy()
    return logio.FlightLog(cols, "crmrac", "synthetic", completed, None if completed else "diverged", wall_s)


def docs_keys():
    text = (ROOT / "docs" / "simulation.md").read_text()
    table = text.split("## Metrics")[1]
    rows = re.findall(r"^\| (.+?) \|", table, re.M)[1:]
    return tuple(k for row in rows for k in re.findall(r"`([^`]+)`", row))


def test_keys_are_the_docs_table_in_order():
    assert M.KEYS == docs_keys()
    out = M.metrics(log_of(np.linspace(0, 1, 11)), T_MAX)
    assert tuple(out) == M.KEYS
    assert all(v is None or type(v) in (float, bool) for v in out.values()), out
    json.dumps(out, allow_nan=False)


def test_constant_signals():
    """Constant |x| = c over [0, 10] s: L2 = c sqrt(10), Linf = c (trapezoid exact), any spacing."""
    t = np.concatenate([np.linspace(0.0, 3.0, 7), np.linspace(3.1, 10.0, 50)])     # uneven steps
    th = 0.1
    out = M.metrics(log_of(t, q_x=4.0, q_ref_x=1.0, q_y=-2.0, q_ref_y=2.0, q_z=1.0, q_ref_z=1.0,
                           q_theta=th, **{f"e_{i}": 0.5 for i in range(1, 13)},
                           F_cmd_x=-2.0, F_cmd_z=19.62,
                           **{f"T_cmd_{i}": 5.0 for i in range(1, 5)}), T_MAX)
    r10 = math.sqrt(10.0)
    assert out["pos_err_L2"] == pytest.approx(5.0 * r10, rel=1e-14)           # |(3, -4, 0)| = 5
    assert out["pos_err_Linf"] == pytest.approx(5.0, rel=1e-15)
    assert out["pitch_L2_deg"] == pytest.approx(math.degrees(th) * r10, rel=1e-14)
    assert out["pitch_Linf_deg"] == pytest.approx(math.degrees(th), rel=1e-15)
    assert out["e_L2"] == pytest.approx(math.sqrt(30.0), rel=1e-14)             # |e| = 0.5 sqrt(12)
    assert out["e_Linf"] == pytest.approx(math.sqrt(3.0), rel=1e-15)
    assert out["Fx_L2"] == pytest.approx(2.0 * r10, rel=1e-14)
    assert out["Fx_Linf"] == 2.0
    assert out["Fz_L2"] == pytest.approx(19.62 * r10, rel=1e-14)
    assert out["Fz_Linf"] == 19.62
    # |T_cmd| = 5 * 2 = 10 N of |T_max 1_4| = 2 T_max = 20 N
    assert out["thrust_ratio_L2"] == pytest.approx(0.5, rel=1e-14)
    assert out["thrust_ratio_Linf"] == pytest.approx(0.5, rel=1e-15)
    assert out["h_min"] == 100.0 and out["h_first_violation_s"] is None and out["t_taut_s"] is None
    assert out["completed"] is True and out["wall_s"] == 2.5


def test_linear_ramp_is_the_trapezoid_of_its_square():
    """x = a t on [0, T] in steps h: the trapezoid of (a t)^2 is a^2 (T^3 / 3 + T h^2 / 6)."""
    T, n, a = 8.0, 801, 0.25
    t = np.linspace(0.0, T, n)
    h = T / (n - 1)
    expected = a * math.sqrt(T ** 3 / 3 + T * h ** 2 / 6)
    out = M.metrics(log_of(t, q_y=a * t, F_cmd_z=-a * t, q_theta=np.radians(a * t)), T_MAX)
    assert out["pos_err_L2"] == pytest.approx(expected, rel=1e-13)
    assert out["pos_err_Linf"] == pytest.approx(a * T, rel=1e-15)
    assert out["Fz_L2"] == pytest.approx(expected, rel=1e-13)
    assert out["Fz_Linf"] == pytest.approx(a * T, rel=1e-15)
    assert out["pitch_L2_deg"] == pytest.approx(expected, rel=1e-13)


def test_piecewise_linear_triangle_and_sign():
    """F_x rises from 0 to -6 over [0, 2] s and back to 0 over [2, 4] s, on the nodes of the
    kinks: the trapezoid of its square is 2 * 36 (2^3/3 + 2 h^2/6) / 4 (two ramps of slope 3)."""
    t = np.linspace(0.0, 4.0, 401)
    h = 0.01
    fx = -3.0 * np.minimum(t, 4.0 - t)
    out = M.metrics(log_of(t, F_cmd_x=fx), T_MAX)
    ramp = 9.0 * (2.0 ** 3 / 3 + 2.0 * h ** 2 / 6)          # one ramp, (3 t)^2 over [0, 2]
    assert out["Fx_L2"] == pytest.approx(math.sqrt(2 * ramp), rel=1e-13)
    assert out["Fx_Linf"] == pytest.approx(6.0, rel=1e-15)   # the largest magnitude, not max(x) = 0


def test_thrust_ratio_with_unequal_thrusts():
    t = np.linspace(0.0, 5.0, 51)
    out = M.metrics(log_of(t, T_cmd_1=10.0, T_cmd_2=0.0, T_cmd_3=0.0, T_cmd_4=0.0), T_MAX)
    assert out["thrust_ratio_L2"] == pytest.approx(0.5, rel=1e-14)       # 10 / 20
    peak = np.zeros(51)
    peak[20] = 10.0
    out = M.metrics(log_of(t, **{f"T_cmd_{i}": peak for i in range(1, 5)}), T_MAX)
    assert out["thrust_ratio_Linf"] == pytest.approx(1.0, rel=1e-15)     # all four at T_max
    # trapezoid: the peak sample weighs one step dt = 0.1 s out of 5 s
    assert out["thrust_ratio_L2"] == pytest.approx(math.sqrt(0.1 * 400.0 / (5.0 * 400.0)), rel=1e-14)


def test_barrier_crossing_at_a_known_time():
    t = np.linspace(0.0, 10.0, 1001)
    h = np.where(np.arange(1001) < 437, 5.0, -1.0)
    h[437] = 0.0                                                # h <= 0 counts as a violation
    out = M.metrics(log_of(t, h=h), T_MAX)
    assert out["h_first_violation_s"] == t[437] and out["h_min"] == -1.0
    out = M.metrics(log_of(t, h=np.linspace(3.0, 1e-9, 1001)), T_MAX)
    assert out["h_first_violation_s"] is None and out["h_min"] == 1e-9


def test_rope_taut_at_a_known_time_and_null_when_never():
    t = np.arange(1500) / 150.0
    tension = np.zeros(1500)
    tension[1515 - 30:] = 12.0
    out = M.metrics(log_of(t, rope_tension=tension), T_MAX)
    assert out["t_taut_s"] == t[1485] == 9.9
    assert M.metrics(log_of(t), T_MAX)["t_taut_s"] is None           # exactly 0 is slack


def test_incomplete_run():
    out = M.metrics(log_of(np.linspace(0, 1, 5), completed=False, wall_s=0.25), T_MAX)
    assert out["completed"] is False and out["wall_s"] == 0.25


def test_non_finite_and_empty_signals_give_null():
    t = np.linspace(0.0, 1.0, 11)
    qx = np.zeros(11)
    qx[4] = np.nan
    out = M.metrics(log_of(t, q_x=qx, F_cmd_x=np.inf), T_MAX)
    assert out["pos_err_L2"] is None and out["pos_err_Linf"] is None
    assert out["Fx_L2"] is None and out["Fx_Linf"] is None and out["Fz_L2"] == 0.0
    empty = M.metrics(log_of(np.zeros(0)), T_MAX)
    assert all(empty[k] is None for k in M.KEYS if k not in ("completed", "wall_s")), empty
    single = M.metrics(log_of([0.0], q_x=2.0), T_MAX)
    assert single["pos_err_L2"] == 0.0 and single["pos_err_Linf"] == 2.0
    assert single["thrust_ratio_L2"] is None                      # 0 / 0 over no time


def test_norm_helpers():
    t = np.array([0.0, 1.0, 3.0])
    assert M.l2_norm(t, np.array([1.0, 1.0, 2.0])) == pytest.approx(math.sqrt(1.0 + 5.0))
    assert M.linf_norm(np.array([1.0, 3.0, 2.0])) == 3.0
    assert M.l2_norm(t, np.array([1.0, np.nan, 2.0])) is None and M.linf_norm(np.zeros(0)) is None
