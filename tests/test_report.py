"""The report (runtime/report.py): Figs. 4-10, table1.md and summary.json from run directories.

The runs are synthetic: a paper-like mission sampled at 50 Hz, one log per law
with chosen metrics, so every number the report prints can be checked by hand.
`logio.read_run` is replaced by a lookup of these logs (the directories only
hold an empty log.parquet); one test writes real files through logio when it
exists.
"""
import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from tiltmrac.runtime import report
from tiltmrac.runtime.mission.reference import paper_mission

ROOT = Path(__file__).resolve().parents[1]
T_MAX = 10.0  # N per propeller
AXES = ("x", "y", "z", "phi", "theta", "psi")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@dataclass
class FakeLog:
    """The attributes of logio.FlightLog the report may use, and no others."""

    columns: dict
    law: str
    scenario: str = "paper_cart"
    completed: bool = True
    failure: str | None = None
    wall_s: float = 12.5
    meta: dict = field(default_factory=lambda: {"T_max": T_MAX})


def synthetic_columns(law_gain: float, t_end: float = 30.0, rate: float = 50.0, t_taut: float = 10.1,
                      h_drift: float = 0.0):
    """Every docs/simulation.md column for a mission that tracks the paper's reference with a lag.

    h falls by h_drift per second (a law leaving the constraint) on top of the error term.
    """
    t = np.arange(0.0, t_end + 0.5 / rate, 1.0 / rate)
    ref = paper_mission(t)
    lagged = paper_mission(np.maximum(t - 0.3 * law_gain, 0.0))
    cols = {"t": t}
    for i, a in enumerate("xyz"):
        cols[f"q_{a}"] = lagged["r"][:, i]
        cols[f"q_ref_{a}"] = ref["r"][:, i]
    taut = t >= t_taut
    since = np.maximum(t - t_taut, 0.0)
    cols["q_theta"] = -np.radians(3.0 * law_gain) * taut * (1 - np.exp(-since / 0.3)) * np.exp(-since / 4)
    for a in ("phi", "psi"):
        cols[f"q_{a}"] = np.zeros_like(t)
    for a in ("phi", "theta", "psi"):
        cols[f"q_ref_{a}"] = np.zeros_like(t)
    for a in AXES:
        cols[f"qdot_{a}"] = np.gradient(cols[f"q_{a}"], t)
    for i, a in enumerate(AXES):
        cols[f"e_{i + 1}"] = cols[f"q_{a}"] - cols[f"q_ref_{a}"]
        cols[f"e_{i + 7}"] = np.gradient(cols[f"e_{i + 1}"], t)
    e2 = sum(cols[f"e_{i}"] ** 2 for i in range(1, 13))
    cols["h"] = 185.5 - 400.0 * law_gain * e2 - h_drift * t
    cols["V"] = e2 / np.maximum(cols["h"], 1e-3)
    cols["dtheta_norm"] = 0.1 * t
    tension = np.where(taut, 15.0 * (1 - np.exp(-(t - t_taut))), 0.0)
    cols["rope_tension"] = tension
    cols["F_cmd_x"] = -0.8 * tension
    cols["F_cmd_y"] = np.zeros_like(t)
    cols["F_cmd_z"] = 2.0 * 9.81 + 0.3 * tension
    for k, name in enumerate(("u_Fx", "u_Fz", "u_Mx", "u_My", "u_Mz")):
        cols[name] = np.full_like(t, float(k))
    alpha = -np.arctan2(0.8 * tension, cols["F_cmd_z"])
    for i in range(1, 5):
        cols[f"T_cmd_{i}"] = np.hypot(cols["F_cmd_x"], cols["F_cmd_z"]) / 4 * (1 + 0.02 * i)
        cols[f"T_{i}"] = cols[f"T_cmd_{i}"] * 0.98
        cols[f"alpha_cmd_{i}"] = alpha
        cols[f"alpha_{i}"] = alpha + np.radians(0.5) * np.sin(3 * t)
    for a in ("x", "y", "z"):
        cols[f"F_{a}"] = cols[f"F_cmd_{a}"] * 0.98
    cols["cart_x"] = np.minimum(cols["q_x"] + 1.5, 0.0)
    cols["cart_y"] = np.zeros_like(t)
    cols["status"] = np.zeros(t.size, dtype=np.int32)
    return cols


#: Chosen metrics per law (the report prints these; the differences below are by hand).
METRICS = {
    "crmrac": {"pos_err_L2": 2.0, "pos_err_Linf": 0.40, "pitch_L2_deg": 16.0, "pitch_Linf_deg": 6.0,
               "e_L2": 0.5, "e_Linf": 0.20, "Fx_L2": 50.0, "Fx_Linf": 12.0, "Fz_L2": 110.0,
               "Fz_Linf": 25.0, "thrust_ratio_L2": 0.50, "thrust_ratio_Linf": 0.80,
               "h_min": 60.0, "h_first_violation_s": None, "t_taut_s": 10.1, "completed": True,
               "wall_s": 12.5},
    "emod": {"pos_err_L2": 2.5, "pos_err_Linf": 0.60, "pitch_L2_deg": 20.0, "pitch_Linf_deg": 9.0,
             "e_L2": 0.8, "e_Linf": 0.50, "Fx_L2": 45.0, "Fx_Linf": 11.0, "Fz_L2": 121.0,
             "Fz_Linf": 26.0, "thrust_ratio_L2": 0.55, "thrust_ratio_Linf": 0.84,
             "h_min": -30.0, "h_first_violation_s": 4.6, "t_taut_s": 10.1, "completed": True,
             "wall_s": 12.5},
    "pd": {"pos_err_L2": 4.0, "pos_err_Linf": 0.90, "pitch_L2_deg": 24.0, "pitch_Linf_deg": 12.0,
           "e_L2": 1.0, "e_Linf": 0.7, "Fx_L2": 40.0, "Fx_Linf": 10.0, "Fz_L2": 120.0,
           "Fz_Linf": 25.0, "thrust_ratio_L2": 0.5, "thrust_ratio_Linf": 0.8,
           "h_min": -1500.0, "h_first_violation_s": 2.32, "t_taut_s": 10.1, "completed": True,
           "wall_s": 12.5},
}

#: ((47) − (46)) / (46) in %, computed by hand from METRICS.
HAND_DIFF = {"pos_err_L2": 25.0, "pos_err_Linf": 50.0, "pitch_L2_deg": 25.0, "pitch_Linf_deg": 50.0,
             "e_L2": 60.0, "e_Linf": 150.0, "Fx_L2": -10.0, "Fx_Linf": -100 / 12, "Fz_L2": 10.0,
             "Fz_Linf": 4.0, "thrust_ratio_L2": 10.0, "thrust_ratio_Linf": 5.0}

GAIN = {"crmrac": 0.5, "emod": 1.0, "pd": 1.5, "locked": 2.0}
#: h drift (1/s): crmrac keeps h > 0, emod crosses zero near 4.6 s as in the paper's Fig. 10.
DRIFT = {"crmrac": 0.0, "emod": 40.0, "pd": 80.0, "locked": 120.0}


def columns_of(law, **kw):
    """The law's synthetic columns, thrust scaled to METRICS' thrust_ratio_Linf (as metrics.py would find)."""
    cols = synthetic_columns(GAIN[law], h_drift=DRIFT[law], **kw)
    ratio = METRICS.get(law, METRICS["pd"])["thrust_ratio_Linf"]
    peak = np.sqrt(sum(cols[f"T_cmd_{i}"] ** 2 for i in range(1, 5))).max()
    for i in range(1, 5):
        cols[f"T_cmd_{i}"] *= ratio * 2 * T_MAX / peak
    return cols


def run_maker(root, monkeypatch):
    """Make run directories under root; read_run answers from an in-memory table of (log, metrics)."""
    table = {}
    monkeypatch.setattr(report, "read_run", lambda d: table[str(d)])

    def make(name, log, metrics):
        d = root / name
        d.mkdir()
        (d / "log.parquet").write_bytes(b"")
        table[str(d)] = (log, metrics)
        return d

    return make


@pytest.fixture
def runs(tmp_path, monkeypatch):
    return run_maker(tmp_path, monkeypatch)


def standard_runs(make):
    """crmrac, emod, pd complete; locked stopped on the ground at 12 s (metrics recomputed)."""
    dirs = [make(law, FakeLog(columns_of(law), law), METRICS[law]) for law in METRICS]
    stopped = FakeLog(columns_of("locked", t_end=12.0), "locked", completed=False, failure="ground")
    locked_metrics = {**METRICS["pd"], "pos_err_L2": 3.0, "completed": False,
                      "h_min": -1254.5, "h_first_violation_s": 1.56}
    dirs.append(make("locked", stopped, locked_metrics))
    return dirs


@pytest.fixture(scope="module")
def report_out(tmp_path_factory):
    """One report of the four standard runs, shared by the tests that only read it."""
    root = tmp_path_factory.mktemp("runs")
    with pytest.MonkeyPatch.context() as mp:
        dirs = standard_runs(run_maker(root, mp))
        out = root / "report"
        # emod's directory first: the report orders laws itself
        paths = report.make_report([dirs[1], dirs[0], *dirs[2:]], out)
    return out, paths


def test_writes_every_figure_as_a_readable_png(report_out):
    out, paths = report_out
    assert [p.name for p in paths] == list(report.FIGURES) + ["table1.md", "summary.json"]
    assert len(report.FIGURES) == 7
    for name in report.FIGURES:
        data = (out / name).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 20_000, name
        img = imread(out / name)
        assert img.shape[1] == 1200 and img.shape[0] > 500, (name, img.shape)  # 8 in at 150 dpi
        assert img[..., :3].std() > 0.05, name  # not a blank canvas


def test_table1_has_every_row_and_the_papers_values(report_out):
    md = (report_out[0] / "table1.md").read_text(encoding="utf-8")
    table = [line for line in md.splitlines() if line.startswith("| ‖")]
    assert len(table) == 12
    for line, (key, (label, _, p46, p47, pdiff)) in zip(table, report.PAPER_TABLE_I.items()):
        assert label in line and f"`{key}`" in line
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert cells[1].split()[0].rstrip("°") == p46 and cells[3].split()[0].rstrip("°") == p47 and cells[5] == f"{pdiff} %"
    # columns for the extra laws are there
    assert "| simulated pd |" in md and "| simulated locked (stopped: ground) |" in md


def test_the_papers_values_are_table_one():
    """Spot checks against the printed Table I (the strings keep its digits)."""
    t = report.PAPER_TABLE_I
    assert t["pos_err_L2"][2:] == ("2.75", "3.46", "26.07")
    assert t["e_L2"][2:] == ("0.32", "0.511", "59.67")
    assert t["e_Linf"][2:] == ("0.12", "0.49", "299.18")
    assert t["Fz_L2"][2:] == ("168.00", "178.80", "5.93")
    assert t["thrust_ratio_Linf"][2:] == ("0.92", "0.96", "4.45")
    assert list(t) == ["pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "pitch_Linf_deg", "e_L2", "e_Linf",
                       "Fx_L2", "Fx_Linf", "Fz_L2", "Fz_Linf", "thrust_ratio_L2", "thrust_ratio_Linf"]


def test_simulated_differences_are_the_hand_computed_ones(report_out):
    out = report_out[0]
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    md = (out / "table1.md").read_text(encoding="utf-8")
    rows = {r["key"]: r for r in summary["table1"]}
    for key, expected in HAND_DIFF.items():
        assert rows[key]["sim_difference_pct"] == pytest.approx(expected, rel=1e-12), key
        assert rows[key]["sim"]["crmrac"] == METRICS["crmrac"][key]
        line = next(line for line in md.splitlines() if f"`{key}`" in line and line.startswith("|"))
        assert f"{expected:.2f} %" in line, key


def test_comparison_names_the_smaller_error(report_out):
    out = report_out[0]
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    comp = {c["key"]: c for c in summary["comparison"]}
    assert set(comp) == {"pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "pitch_Linf_deg"}
    assert all(c["best"] == "crmrac" for c in comp.values())
    assert comp["pos_err_L2"]["others_larger_pct"]["emod"] == pytest.approx(25.0)
    assert comp["pos_err_L2"]["others_larger_pct"]["locked"] == pytest.approx(50.0)
    md = (out / "table1.md").read_text(encoding="utf-8")
    assert "`pitch_Linf_deg` (deg): smallest with crmrac (46), 6 — emod (47) 9 (50.00 % larger)" in md
    assert "locked (alpha = 0) *stopped at 12.00 s* 3 (50.00 % larger)" in md
    assert "normed over its logged part only" in md


def test_paper_inconsistency_is_computed_from_its_values(report_out):
    found = {(f["l2"], f["eq"]): f for f in report.paper_inconsistencies()}
    fz = found[("Fz_L2", "46")]
    assert fz["rms"] == pytest.approx(168.0 / 30 ** 0.5) and fz["linf_value"] == 16.15
    assert ("Fx_L2", "46") not in found  # 55.30 / √30 = 10.1 <= 10.76: consistent
    md = (report_out[0] / "table1.md").read_text(encoding="utf-8")
    assert "168.00 / √30 = 30.7 exceeds `Fz_Linf` = 16.15" in md
    assert "trapezoidal" in md and "L∞(x) = max ‖x(t)‖" in md


def test_per_law_facts_and_the_stopped_run(report_out):
    out = report_out[0]
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    r = summary["runs"]
    assert list(r) == ["crmrac", "emod", "pd", "locked"]
    assert r["emod"]["h_first_violation_s"] == 4.6 and r["emod"]["h_min"] == -30.0
    assert r["crmrac"]["h_first_violation_s"] is None and r["crmrac"]["t_taut_s"] == 10.1
    assert r["locked"]["completed"] is False and r["locked"]["failure"] == "ground"
    assert r["locked"]["t_end_s"] == pytest.approx(12.0)
    md = (out / "table1.md").read_text(encoding="utf-8")
    locked_line = next(line for line in md.splitlines() if line.startswith("| locked (alpha = 0) |"))
    assert "| no | ground | 12.00 |" in locked_line
    assert "| 4.60 |" in next(line for line in md.splitlines() if line.startswith("| emod (47) |"))


def test_stopped_run_is_labelled_with_its_failure(runs):
    d = runs("locked", FakeLog(synthetic_columns(1.0, t_end=5.0), "locked", completed=False,
                               failure="diverged"), METRICS["pd"])
    run = report.load_run(d)
    assert run.label == "locked (alpha = 0) (stopped: diverged)"
    fig = report.fig4_trajectory([run])
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "locked (alpha = 0) (stopped: diverged)" in labels
    line = fig.axes[0].get_lines()[0]
    assert line.get_xdata()[-1] == pytest.approx(5.0)  # drawn up to where it stopped


def test_fig10_marks_each_first_violation(runs):
    made = [runs(law, FakeLog(columns_of(law), law), METRICS[law]) for law in ("crmrac", "emod")]
    fig = report.fig10_h(report.load_runs(made))
    notes = [t.get_text() for t in fig.axes[0].texts]
    assert notes == ["h ≤ 0 at 4.60 s"]  # crmrac never violates
    assert fig.axes[0].get_yscale() == "symlog"  # emod's h falls far below -h_max


def test_move_phases_come_from_the_reference(runs):
    run = report.load_run(runs("crmrac", FakeLog(synthetic_columns(0.5), "crmrac"), METRICS["crmrac"]))
    phases = report.move_phases(run)
    assert len(phases) == 2
    for (a, b), (a0, b0) in zip(phases, [(7.0, 15.0), (22.0, 26.0)]):
        assert a == pytest.approx(a0, abs=0.1) and b == pytest.approx(b0, abs=0.1)


def test_facts_fall_back_to_the_log_when_metrics_lack_them(runs):
    cols = columns_of("emod")
    metrics = {k: v for k, v in METRICS["emod"].items()
               if k not in ("t_taut_s", "h_min", "h_first_violation_s")}
    run = report.load_run(runs("emod", FakeLog(cols, "emod"), metrics))
    t = cols["t"]
    assert report.taut_time(run) == t[np.argmax(cols["rope_tension"] > 0)]
    assert report.first_violation(run) == t[np.argmax(cols["h"] <= 0)]
    assert report.h_min(run) == cols["h"].min()


def test_t_max_falls_back_to_the_thrust_ratio(runs):
    cols = synthetic_columns(1.0)
    peak = np.sqrt(sum(cols[f"T_cmd_{i}"] ** 2 for i in range(1, 5))).max()
    metrics = {**METRICS["emod"], "thrust_ratio_Linf": peak / (2 * 8.0)}
    run = report.load_run(runs("emod", FakeLog(cols, "emod", meta={}), metrics))
    assert report.t_max(run) == pytest.approx(8.0)


def test_t_max_of_meta_disagreeing_with_the_metrics_warns(runs):
    cols = synthetic_columns(1.0)
    peak = np.sqrt(sum(cols[f"T_cmd_{i}"] ** 2 for i in range(1, 5))).max()
    metrics = {**METRICS["emod"], "thrust_ratio_Linf": peak / (2 * 8.0)}
    run = report.load_run(runs("emod", FakeLog(cols, "emod"), metrics))  # meta says 10 N
    with pytest.warns(UserWarning, match="meta T_max = 10 N .* implies 8 N"):
        assert report.t_max(run) == T_MAX


def test_duplicate_laws_raise_naming_both(runs):
    a = runs("a", FakeLog(synthetic_columns(0.5), "crmrac"), METRICS["crmrac"])
    b = runs("b", FakeLog(synthetic_columns(0.7), "crmrac"), METRICS["crmrac"])
    with pytest.raises(ValueError, match="crmrac") as err:
        report.make_report([a, b], a.parent / "out")
    assert str(a) in str(err.value) and str(b) in str(err.value)


def test_directory_without_log_raises_naming_it(tmp_path):
    d = tmp_path / "empty_run"
    d.mkdir()
    with pytest.raises(FileNotFoundError, match="empty_run.*log.parquet"):
        report.make_report([d], tmp_path / "out")


def test_bad_logs_are_named(runs):
    cols = synthetic_columns(1.0)
    del cols["rope_tension"]
    d = runs("norope", FakeLog(cols, "emod"), METRICS["emod"])
    with pytest.raises(ValueError, match="norope.*rope_tension"):
        report.load_run(d)
    d = runs("odd", FakeLog(synthetic_columns(1.0), "mystery"), METRICS["emod"])
    with pytest.raises(ValueError, match="odd.*mystery"):
        report.load_run(d)
    with pytest.raises(ValueError, match="at least one"):
        report.make_report([], d / "out")


def test_round_trip_through_logio(tmp_path):
    """Real files: logio.write_run of the paper scenario, then the report (skipped until they exist)."""
    logio = pytest.importorskip("tiltmrac.runtime.core.logio")
    metrics = pytest.importorskip("tiltmrac.runtime.core.metrics").metrics
    scenario = pytest.importorskip("tiltmrac.runtime.mission.scenario")
    path = ROOT / "scenarios" / "paper_cart.toml"
    if not path.is_file():
        pytest.skip(f"no {path}")
    scen = scenario.load(path)
    t_max = float(scen.motors["T_max"])
    dirs = []
    for law, meta in (("crmrac", {"T_max": t_max}), ("emod", {})):  # emod: T_max from its metrics
        cols = columns_of(law)
        log = logio.FlightLog(columns={c: cols[c] for c in logio.COLUMNS}, law=law, scenario=scen.name,
                              completed=True, failure=None, wall_s=1.0, meta=meta)
        logio.write_run(tmp_path / law, log, scen, metrics(log, T_max=t_max))
        dirs.append(tmp_path / law)
    paths = report.make_report(dirs, tmp_path / "report")
    assert len(paths) == 9 and all(p.stat().st_size > 0 for p in paths)
    summary = json.loads((tmp_path / "report" / "summary.json").read_text(encoding="utf-8"))
    written = json.loads((tmp_path / "emod" / "metrics.json").read_text())
    row = next(r for r in summary["table1"] if r["key"] == "pos_err_L2")
    assert row["sim"]["emod"] == pytest.approx(written["pos_err_L2"])
    run = report.load_run(tmp_path / "emod")
    assert report.t_max(run) == pytest.approx(t_max)


def test_report_imports_no_derivation_tools():
    code = ("import sys, tiltmrac.runtime.report\n"
            "bad = sorted(m for m in ('sympy', 'casadi', 'jinja2') if m in sys.modules)\n"
            "assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True, cwd="/")
