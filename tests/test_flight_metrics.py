"""A flight's metrics (issue 10, item 1): the norms of docs/simulation.md over the flying phase
(docs/flying.md, "Metrics of a flight"), not null because the idle rows before take-off or
the last row carry NaN in q.

A synthetic flight log whose norms are known by hand, through the real FlightRecorder (so the
mask is the one ``close`` uses), and one short real flight through sitl + fly.
"""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tiltmrac.runtime.core import logio
from tiltmrac.runtime.core import metrics as M
from tiltmrac.runtime.flight import flightlog as F

T_MAX = 10.0
HZ = 150.0
N_FLY = 301                     # flying rows: t = 0 .. 2 s
GAP = 120                       # one flying row without a mocap sample (q NaN)
POS_ERR, PITCH_DEG, E1, FX, FZ, T_EACH, H = 0.1, 2.0, 0.3, 1.0, 19.62, 4.905, 100.0


def _row(t, mode, q_ok=True, err=POS_ERR):
    """One cycle's row: q_x - q_ref_x = err, pitch PITCH_DEG, e_1 = E1, the rest zero."""
    row = {"t": t, "mode": F.MODES[mode], "failsafe": 0, "servo_error": 0, "status": 0}
    if mode in ("idle", "done"):
        return row                                  # no control step: q and the command NaN
    nan = math.nan
    row.update({f"q_{a}": 0.0 for a in ("x", "y", "z", "phi", "theta", "psi")})
    row.update({f"q_ref_{a}": 0.0 for a in ("x", "y", "z", "phi", "theta", "psi")})
    row.update({f"e_{i}": 0.0 for i in range(1, 13)})
    row.update(q_x=err if q_ok else nan, q_theta=math.radians(PITCH_DEG) if q_ok else nan, e_1=E1,
               F_cmd_x=FX, F_cmd_y=0.0, F_cmd_z=FZ, h=H, rope_tension=0.0)
    row.update({f"T_cmd_{i}": T_EACH for i in range(1, 5)})
    return row


def _synthetic_flight(d):
    """5 idle rows, 1 armed, N_FLY flying (one without q), 30 landing rows far off, 1 done."""
    rec = F.FlightRecorder(d, law="crmrac", scenario_name="synthetic", T_max=T_MAX)
    for _ in range(5):
        rec.append(_row(0.0, "idle"))
    rec.append(_row(0.0, "armed", err=7.0))
    for k in range(N_FLY):
        rec.append(_row(k / HZ, "flying", q_ok=k != GAP))
    for k in range(30):
        rec.append(_row((N_FLY + k) / HZ, "landing", err=5.0))
    rec.append(_row((N_FLY + 30) / HZ, "done"))
    return rec.close(True, None)


def test_synthetic_flight_has_the_norms_of_its_flying_phase(tmp_path):
    """Norms of constant signals over t in [0, 2] s: L2 = c sqrt(2), Linf = c; the NaN-q row is
    bridged by one trapezoid and counted, the idle, armed, landing and done rows do not count."""
    summary = _synthetic_flight(tmp_path)
    got = json.loads((tmp_path / "metrics.json").read_text())
    D = (N_FLY - 1) / HZ
    root = math.sqrt(D)
    want = {"pos_err_L2": POS_ERR * root, "pos_err_Linf": POS_ERR,
            "pitch_L2_deg": PITCH_DEG * root, "pitch_Linf_deg": PITCH_DEG,
            "e_L2": E1 * root, "e_Linf": E1, "Fx_L2": FX * root, "Fx_Linf": FX, "Fz_L2": FZ * root, "Fz_Linf": FZ,
            "thrust_ratio_L2": 2 * T_EACH / (2 * T_MAX), "thrust_ratio_Linf": 2 * T_EACH / (2 * T_MAX),
            "h_min": H, "h_first_violation_s": None, "t_taut_s": None}
    for key, value in want.items():
        assert got[key] == (None if value is None else pytest.approx(value, rel=1e-12)), key
    assert summary["metric_rows"] == {"phase": "mode == flying, q finite", "rows": 5 + 1 + N_FLY + 30 + 1,
                                      "flying": N_FLY, "counted": N_FLY - 1, "excluded_nonfinite_q": 1}
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["summary"]["metric_rows"] == summary["metric_rows"]


def test_metrics_take_the_rows_explicitly():
    """metrics(log, T_max, rows) is the norms of the selected rows; a wrong mask is refused."""
    n = 10
    cols = logio.zeros_columns(n)
    cols["t"][:] = np.arange(n) / HZ
    cols["q_x"][:] = np.r_[np.full(3, np.nan), np.full(n - 3, 0.5)]
    log = logio.FlightLog(columns=cols, law="crmrac", scenario="s", completed=True, failure=None, wall_s=1.0)
    assert M.metrics(log, T_MAX)["pos_err_Linf"] is None             # a simulation: every row counts
    rows = np.arange(n) >= 3
    m = M.metrics(log, T_MAX, rows=rows)
    assert m["pos_err_Linf"] == 0.5 and m["pos_err_L2"] == pytest.approx(0.5 * math.sqrt((n - 4) / HZ))
    assert M.metrics(log, T_MAX, rows=np.zeros(n, bool))["pos_err_L2"] is None   # no row: None
    for bad in (rows.astype(int), rows[:-1]):
        with pytest.raises(ValueError, match="rows must be a bool array"):
            M.metrics(log, T_MAX, rows=bad)


def test_a_log_without_modes_counts_no_row():
    cols = logio.zeros_columns(4)
    rows, counts = F.metric_rows(cols, {})
    assert not rows.any() and counts["counted"] == 0 and counts["rows"] == 4


def test_real_flight_metrics_are_not_null(tmp_path):
    """sitl + fly, 3 s of the README mission: every norm of Table I is a number, and the position
    error is that of the flying rows with finite q (computed here from the log by hand)."""
    from test_flying_e2e import Sitl, norms

    from tiltmrac.runtime.flight import app

    sitl = Sitl(tmp_path, 12.0)
    try:
        out = tmp_path / "flight"
        app.fly(str(Path(__file__).resolve().parents[1] / "configs" / "fly_sitl.toml"),
                sitl.fly_overrides(duration_s=3.0), out=str(out), print_fn=lambda *a: None)
        sitl.finish()
    finally:
        sitl.kill()
    got = json.loads((out / "metrics.json").read_text())
    for key in ("pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "pitch_Linf_deg", "e_L2", "e_Linf", "Fx_L2",
                "Fx_Linf", "Fz_L2", "Fz_Linf", "thrust_ratio_L2", "thrust_ratio_Linf", "h_min"):
        assert isinstance(got[key], float) and math.isfinite(got[key]), (key, got[key])
    log, _ = logio.read_run(out)
    c = {**log.columns, **log.extra}
    fl = (c["mode"] == F.MODES["flying"]) & np.isfinite(c["q_x"])
    pos = np.column_stack([c[f"q_{a}"] - c[f"q_ref_{a}"] for a in "xyz"])[fl]
    assert got["pos_err_L2"] == pytest.approx(norms(c["t"][fl], pos)[0], rel=1e-12)
    # the rows counted are those of the phase, whether or not a failsafe cut the flight short
    counted = json.loads((out / "run.json").read_text())["summary"]["metric_rows"]["counted"]
    assert fl.sum() == counted > 0


def test_a_flights_report_shows_its_table_i_as_flown(tmp_path):
    """``tiltmrac report`` of a flight: Table I with the flight's norms in its column, labelled
    flown (not simulated), as README's "Flying" shows it."""
    from tiltmrac.runtime.report import make_report

    _synthetic_flight(tmp_path / "run")
    make_report([tmp_path / "run"], tmp_path / "report")
    md = (tmp_path / "report" / "table1.md").read_text()
    assert md.startswith("# Table I of the paper, flown (scenario: synthetic)")
    assert "| flown crmrac |" in md and "simulated" not in md.split("## Norms")[0]
    row = next(line for line in md.splitlines() if "`pos_err_Linf`" in line)
    assert row.split("|")[3].strip() == "0.1"
