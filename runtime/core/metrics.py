"""Metrics of one run (docs/simulation.md, "Metrics"; decision D-13 for the norms).

Norms over the samples t_k that count (every logged row of a simulation; a flight's
flying phase, ``rows`` below and docs/flying.md, "Metrics of a flight"):
    L2(x)   = (integral of |x(t)|^2 dt)^(1/2), trapezoidal rule over the column t
              of those samples (a gap left by an excluded row is one trapezoid),
    Linf(x) = max_k |x(t_k)|,
with |.| the Euclidean norm of the sample (the absolute value of a scalar). A norm
of a signal with a non-finite sample, or of no samples, is None (null in JSON).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["KEYS", "metrics", "l2_norm", "linf_norm"]

#: metrics.json's keys, in docs/simulation.md's order.
KEYS = ("pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "pitch_Linf_deg", "e_L2", "e_Linf",
        "Fx_L2", "Fx_Linf", "Fz_L2", "Fz_Linf", "thrust_ratio_L2", "thrust_ratio_Linf",
        "h_min", "h_first_violation_s", "t_taut_s", "completed", "wall_s")


def l2_norm(t: np.ndarray, magnitude: np.ndarray) -> float | None:
    """(trapz of magnitude^2 over t)^(1/2): t (N,) s, magnitude (N,) >= 0. None if not finite or N = 0."""
    if magnitude.size == 0 or not np.all(np.isfinite(magnitude)) or not np.all(np.isfinite(t)):
        return None
    return math.sqrt(float(np.trapezoid(magnitude ** 2, t)))


def linf_norm(magnitude: np.ndarray) -> float | None:
    """max of magnitude (N,); None if not finite or N = 0."""
    if magnitude.size == 0 or not np.all(np.isfinite(magnitude)):
        return None
    return float(np.max(magnitude))


def metrics(log: Any, T_max: float, rows: np.ndarray | None = None) -> dict:
    """The metrics.json dict of a run: KEYS in order, plain floats, bools and None.

    log: the run (a core/logio.py FlightLog: its columns, completed and wall_s). T_max: N, per-propeller thrust limit (the motors'), so that
    thrust_ratio = |T_cmd| / |T_max 1_4| (Fig. 8's share of the available thrust).
    rows: None (every row counts: a simulation) or a bool array (log.steps,) of the
    rows that count (a flight's phase, runtime/flight/flightlog.py ``metric_rows``);
    every metric, h_min and the first times included, is over those rows only.
    """
    c = log.columns
    if rows is not None:
        rows = np.asarray(rows)
        if rows.dtype != bool or rows.shape != c["t"].shape:
            raise ValueError(f"metrics: rows must be a bool array of shape {c['t'].shape}, got "
                             f"{rows.dtype} {rows.shape}")
        c = {name: col[rows] for name, col in c.items()}
    with np.errstate(over="ignore", invalid="ignore"):      # a diverged run's inf / NaN give None
        return _metrics(c, log, float(T_max))


def _metrics(c, log, T_max):
    t = c["t"]

    def mag(*names):
        return np.sqrt(np.sum([c[n] ** 2 for n in names], axis=0)) if t.size else np.zeros(0)

    pos_err = np.sqrt((c["q_x"] - c["q_ref_x"]) ** 2 + (c["q_y"] - c["q_ref_y"]) ** 2
                      + (c["q_z"] - c["q_ref_z"]) ** 2)
    pitch_deg = np.abs(np.degrees(c["q_theta"]))
    e = mag(*(f"e_{i}" for i in range(1, 13)))
    fx, fz = np.abs(c["F_cmd_x"]), np.abs(c["F_cmd_z"])
    thrust = mag("T_cmd_1", "T_cmd_2", "T_cmd_3", "T_cmd_4")
    full = np.full(t.shape, 2.0 * T_max)           # |T_max 1_4| = 2 T_max
    l2_full = l2_norm(t, full)
    out = {
        "pos_err_L2": l2_norm(t, pos_err), "pos_err_Linf": linf_norm(pos_err),
        "pitch_L2_deg": l2_norm(t, pitch_deg), "pitch_Linf_deg": linf_norm(pitch_deg),
        "e_L2": l2_norm(t, e), "e_Linf": linf_norm(e),
        "Fx_L2": l2_norm(t, fx), "Fx_Linf": linf_norm(fx),
        "Fz_L2": l2_norm(t, fz), "Fz_Linf": linf_norm(fz),
        "thrust_ratio_L2": _ratio(l2_norm(t, thrust), l2_full),
        "thrust_ratio_Linf": _ratio(linf_norm(thrust), linf_norm(full)),
        "h_min": _finite_or_none(float(np.min(c["h"])) if t.size else None),
        "h_first_violation_s": _first_time(t, c["h"] <= 0.0),
        "t_taut_s": _first_time(t, c["rope_tension"] > 0.0),
        "completed": bool(log.completed),
        "wall_s": _finite_or_none(float(log.wall_s)),
    }
    return {k: out[k] for k in KEYS}


def _ratio(a, b):
    return None if a is None or b is None or b == 0.0 else a / b


def _finite_or_none(x):
    return x if x is not None and math.isfinite(x) else None


def _first_time(t, mask):
    """t of the first sample where mask holds, or None."""
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None
