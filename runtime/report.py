"""The paper's Figs. 4-10 and Table I, drawn from simulated flights (docs/simulation.md).

``make_report(dirs, out)`` reads one run per directory (``DIR/log.parquet`` and
its metrics, through ``logio.read_run``), one run per law, and writes

- ``fig4_trajectory.png`` ... ``fig10_h.png``: every law overlaid, a fixed colour
  and line style per law, the rope's taut time (dotted, per law) and the
  mission's move phases (shaded, found where the reference position changes);
- ``table1.md``: Table I with the paper's values next to the simulated ones,
  the norms' definitions (decision D-13), the per-law facts (taut time, h,
  completion) and the comparison of the position and pitch errors;
- ``summary.json``: the same numbers, machine-readable.

Only these attributes of a run's ``FlightLog`` are used: ``columns`` (names of
docs/simulation.md), ``law``, ``scenario``, ``completed``, ``failure``,
``wall_s`` and ``meta["T_max"]`` (N, per propeller).

Figures are drawn on ``matplotlib.figure.Figure`` objects, not pyplot: PNGs go
through the Agg canvas, no display or global backend state is involved.
"""
from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .core.jsonio import fmt as _fmt
from .core.laws import LAW_LABEL, LAW_STYLE, LAWS
from .core.logio import FlightLog, RunDirError, read_run
from .core.metrics import metrics as run_metrics
from .mission.reference import PAPER_DURATION

#: The reference's style: black dashed, which no law's style (core/laws.py) uses.
REF_STYLE: dict[str, Any] = {"color": "black", "linestyle": (0, (4, 3)), "linewidth": 1.2}   # Line2D keywords

#: Table I of the paper ("Comparison of the performances of the proposed adaptive
#: law (46) and e-modification of MRAC law (47)"), transcribed exactly as printed, one row a
#: line: metrics key | row label | paper's unit | Eq. (46) | Eq. (47) | Difference in %.
#: The digits stay strings so that "0.511" and "168.00" stay as printed.
_TABLE_I_AS_PRINTED = """
pos_err_L2        | ‖r_A(t) − r_ref(t)‖ L2  | m | 2.75   | 3.46   | 26.07
pos_err_Linf      | ‖r_A(t) − r_ref(t)‖ L∞  | m | 0.36   | 0.56   | 54.30
pitch_L2_deg      | ‖θ(t)‖ L2               | ° | 15.89  | 28.48  | 82.73
pitch_Linf_deg    | ‖θ(t)‖ L∞               | ° | 6.58   | 9.49   | 44.27
e_L2              | ‖e(t)‖ L2               |   | 0.32   | 0.511  | 59.67
e_Linf            | ‖e(t)‖ L∞               |   | 0.12   | 0.49   | 299.18
Fx_L2             | ‖F_X(t)‖ L2             | N | 55.30  | 49.50  | -10.48
Fx_Linf           | ‖F_X(t)‖ L∞             | N | 10.76  | 10.65  | -1.02
Fz_L2             | ‖F_Z(t)‖ L2             | N | 168.00 | 178.80 | 5.93
Fz_Linf           | ‖F_Z(t)‖ L∞             | N | 16.15  | 16.94  | 4.90
thrust_ratio_L2   | ‖T*(t)‖ L2 / ‖T_max‖ L2 |   | 0.76   | 0.79   | 3.93
thrust_ratio_Linf | ‖T*(t)‖ L∞ / T_max      |   | 0.92   | 0.96   | 4.45
"""
#: metrics key -> (row label, paper's unit, Eq. (46), Eq. (47), Difference in %), Table I's rows in order.
PAPER_TABLE_I = {key: tuple(rest) for key, *rest in
                 ([cell.strip() for cell in line.split("|")] for line in _TABLE_I_AS_PRINTED.strip().splitlines())}

#: Units of the simulated values (docs/simulation.md, Metrics): an L2 norm carries s^½.
SIM_UNIT = {
    "pos_err_L2": "m s^½", "pos_err_Linf": "m", "pitch_L2_deg": "deg s^½",
    "pitch_Linf_deg": "deg", "e_L2": "s^½", "e_Linf": "", "Fx_L2": "N s^½",
    "Fx_Linf": "N", "Fz_L2": "N s^½", "Fz_Linf": "N", "thrust_ratio_L2": "",
    "thrust_ratio_Linf": "",
}

#: Pairs (L2 key, L∞ key) of one signal: RMS = L2 / √duration can never exceed L∞.
NORM_PAIRS = (("pos_err_L2", "pos_err_Linf"), ("pitch_L2_deg", "pitch_Linf_deg"),
              ("e_L2", "e_Linf"), ("Fx_L2", "Fx_Linf"), ("Fz_L2", "Fz_Linf"))

#: The errors whose winner the report states (the paper's main claim).
COMPARED = ("pos_err_L2", "pos_err_Linf", "pitch_L2_deg", "pitch_Linf_deg")

#: Columns the figures read; a log without one of them cannot be reported.
REQUIRED_COLUMNS = (
    ["t", "q_x", "q_y", "q_z", "q_theta", "q_ref_x", "q_ref_y", "q_ref_z", "q_ref_theta", "h",
     "F_cmd_x", "F_cmd_z", "rope_tension"]
    + [f"e_{i}" for i in range(1, 13)]
    + [f"T_cmd_{i}" for i in range(1, 5)]
    + [f"alpha_cmd_{i}" for i in range(1, 5)]
    + [f"alpha_{i}" for i in range(1, 5)]
)

#: A reference position step larger than this (m per control step) counts as moving.
#: A minimum-jerk leg passes it within a few hundredths of a second of its start.
MOVE_TOL_M = 1e-6

DPI = 150


@dataclass
class Run:
    """One flown scenario: where it was read from, its log and its metrics."""

    dir: Path
    log: FlightLog
    metrics: dict

    @property
    def law(self) -> str:
        return self.log.law

    @property
    def label(self) -> str:
        """Legend name; a run that stopped early says why."""
        if self.log.completed:
            return LAW_LABEL[self.law]
        return f"{LAW_LABEL[self.law]} (stopped: {self.log.failure or 'unknown'})"

    def col(self, name: str) -> np.ndarray:
        return np.asarray(self.log.columns[name], dtype=float)

    def norm(self, names: Iterable[str]) -> np.ndarray:
        """Euclidean norm, row by row, of the named columns."""
        return np.sqrt(sum(self.col(n) ** 2 for n in names))


# ----------------------------------------------------------------------------- loading

def load_run(d: str | Path) -> Run:
    """Read one run directory; errors (logio.RunDirError, FileNotFoundError) name the file and the problem."""
    d = Path(d)
    if not (d / "log.parquet").is_file():
        raise FileNotFoundError(f"{d}: no log.parquet (not a run directory of `tiltmrac simulate`)")
    log, metrics = read_run(d)
    if log.law not in LAW_STYLE:
        raise RunDirError(None, source=d, reason=f"unknown law {log.law!r} (expected one of {', '.join(LAWS)})")
    missing = [c for c in REQUIRED_COLUMNS if c not in log.columns]
    if missing:
        raise RunDirError(None, source=d, reason=f"log.parquet lacks column(s) {', '.join(missing)}")
    if np.asarray(log.columns["t"]).size == 0:
        raise RunDirError(None, source=d, reason="log.parquet has no rows: nothing to draw")
    _check_metrics(d / "metrics.json", metrics)
    run = Run(d, log, dict(metrics or {}))
    absent = [k for k in PAPER_TABLE_I if k not in run.metrics]
    if absent:  # metrics.json older or partial: recompute from the log
        run.metrics = {**run_metrics(log, t_max(run)), **run.metrics}
    return run


#: metrics.json keys the report reads besides Table I's: each a number or null.
_FACT_KEYS = ("t_taut_s", "h_min", "h_first_violation_s")


def _check_metrics(path, metrics: dict) -> None:
    """Every value the report reads from metrics.json is a finite number or null (RunDirError otherwise)."""
    for key in (*PAPER_TABLE_I, *_FACT_KEYS):
        value = metrics.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise RunDirError(None, source=path, reason=f"{key!r} must be a number or null, got {value!r:.60}")


def load_runs(dirs: Iterable[str | Path]) -> list[Run]:
    """Read every directory, one run per law, in the law registry's order (core/laws.py)."""
    if not dirs:
        raise RunDirError(None, "make_report needs at least one run directory")
    seen: dict[str, Path] = {}
    runs = []
    for d in dirs:
        run = load_run(d)
        if run.law in seen:
            raise RunDirError(None, source=f"two runs of law {run.law!r}", reason=f"{seen[run.law]} and {run.dir}")
        seen[run.law] = run.dir
        runs.append(run)
    return sorted(runs, key=lambda r: list(LAWS).index(r.law))


def t_max(run: Run) -> float:
    """Per-propeller T_max (N): the log's meta, else back from the metrics' thrust ratio.

    thrust_ratio_Linf = max ‖T_cmd‖ / ‖T_max 1₄‖ = max ‖T_cmd‖ / (2 T_max).
    """
    meta = getattr(run.log, "meta", None) or {}
    ratio = run.metrics.get("thrust_ratio_Linf")
    peak = np.nanmax(run.norm([f"T_cmd_{i}" for i in range(1, 5)])) if run.col("t").size else np.nan
    from_metrics = float(peak / (2.0 * ratio)) if ratio is not None and ratio > 0 else None
    if meta.get("T_max") is not None:
        value = meta["T_max"]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
            raise RunDirError(None, source=run.dir / 'run.json',
                              reason=f"meta 'T_max' must be a number > 0 (N), got {value!r:.60}")
        value = float(value)
        if from_metrics is not None and not math.isclose(value, from_metrics, rel_tol=1e-6):
            # Fig. 8 would then disagree with Table I's thrust rows
            warnings.warn(f"{run.dir}: meta T_max = {value:g} N but the metrics' thrust ratio implies "
                          f"{from_metrics:g} N", stacklevel=2)
        return value
    if from_metrics is None:
        raise RunDirError(None, source=run.dir,
                          reason="no T_max in the log's meta and no thrust_ratio_Linf to recover it")
    return from_metrics


# ----------------------------------------------------------------------------- facts per run

def _first_time(t: np.ndarray, mask: np.ndarray):
    """First t where mask holds, or None."""
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def taut_time(run: Run) -> float | None:
    """First t with rope tension > 0 (metrics' t_taut_s when given)."""
    if "t_taut_s" in run.metrics:
        return run.metrics["t_taut_s"]
    return _first_time(run.col("t"), run.col("rope_tension") > 0)


def first_violation(run: Run) -> float | None:
    """First t with h <= 0 (metrics' h_first_violation_s when given)."""
    if "h_first_violation_s" in run.metrics:
        return run.metrics["h_first_violation_s"]
    return _first_time(run.col("t"), run.col("h") <= 0)


def h_min(run: Run) -> float | None:
    """Smallest h over the logged samples (metrics' h_min when given)."""
    if "h_min" in run.metrics:
        return run.metrics["h_min"]
    h = run.col("h")
    return float(np.nanmin(h)) if np.isfinite(h).any() else None


def run_facts(run: Run) -> dict:
    """What the report states about one run besides Table I."""
    return {
        "dir": str(run.dir), "scenario": run.log.scenario, "completed": bool(run.log.completed),
        "failure": run.log.failure, "wall_s": _num(run.log.wall_s),
        "t_end_s": float(run.col("t")[-1]), "t_taut_s": _num(taut_time(run)),
        "h_min": _num(h_min(run)), "h_first_violation_s": _num(first_violation(run)),
    }


def move_phases(run: Run, tol: float = MOVE_TOL_M) -> list[tuple[float, float]]:
    """Intervals (s) where the reference position changes from one step to the next."""
    t = run.col("t")
    ref = np.stack([run.col(f"q_ref_{a}") for a in "xyz"], axis=1)
    step = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    moving = np.concatenate([[False], step > tol, [False]])
    edges = np.flatnonzero(np.diff(moving.astype(int)))
    # sample k moves when ref[k] differs from ref[k-1]: the phase spans t[k-1] .. t[k_last]
    return [(float(t[a - 1]), float(t[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


# ----------------------------------------------------------------------------- figures

def _new_figure(nrows: int, title: str):
    """A figure of nrows stacked panels sharing the time axis."""
    fig = Figure(figsize=(8.0, 2.3 + 2.1 * nrows), layout="constrained")
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    fig.suptitle(title)
    axes[-1].set_xlabel("t (s)")
    return fig, list(axes)


def _plot(ax, run: Run, y, faint: bool = False, **kw):
    """Draw y(t) in the law's style; an early stop ends with a cross."""
    t = run.col("t")
    style = dict(LAW_STYLE[run.law], linewidth=0.8 if faint else 1.3, alpha=0.35 if faint else 1.0)
    ax.plot(t, y, label=None if faint else run.label, **{**style, **kw})
    if not run.log.completed and not faint:
        ax.plot(t[-1:], np.asarray(y)[-1:], marker="x", markersize=8, color=style["color"])


def _decorate(fig, axes, runs: list[Run], extra_handles=()):
    """Shade the move phases, mark each law's taut time, and add one legend."""
    phases = move_phases(max(runs, key=lambda r: r.col("t")[-1]))
    t_end = max(float(r.col("t")[-1]) for r in runs)
    t0 = min(float(r.col("t")[0]) for r in runs)
    for ax in axes:
        for a, b in phases:
            ax.axvspan(a, b, color="0.85", alpha=0.5, linewidth=0, zorder=0)
        for run in runs:
            tt = taut_time(run)
            if tt is not None:
                ax.axvline(tt, color=LAW_STYLE[run.law]["color"], linestyle=":", linewidth=1.0)
        ax.grid(True, alpha=0.3)
        ax.set_xlim(t0, t_end)
    handles, _ = axes[0].get_legend_handles_labels()
    handles += list(extra_handles)
    handles.append(Line2D([], [], color="0.3", linestyle=":", label="rope taut (law's colour)"))
    if phases:
        handles.append(Patch(color="0.85", label="reference moving"))
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize="small")


def _ref_handle():
    return Line2D([], [], label="reference", **REF_STYLE)


def _longest(runs: list[Run]) -> Run:
    """The run with the most samples: its reference is drawn once for all laws."""
    return max(runs, key=lambda r: r.col("t").size)


def fig4_trajectory(runs: list[Run]) -> Figure:
    """Fig. 4: x, y, z of A against the reference."""
    fig, axes = _new_figure(3, "Paper Fig. 4: position of A and its reference")
    ref = _longest(runs)
    for ax, a in zip(axes, "xyz"):
        for run in runs:
            _plot(ax, run, run.col(f"q_{a}"))
        ax.plot(ref.col("t"), ref.col(f"q_ref_{a}"), **REF_STYLE)
        ax.set_ylabel(f"{a} (m)")
    _decorate(fig, axes, runs, [_ref_handle()])
    return fig


def fig5_pitch(runs: list[Run]) -> Figure:
    """Fig. 5: pitch angle in degrees."""
    fig, axes = _new_figure(1, "Paper Fig. 5: pitch angle θ")
    for run in runs:
        _plot(axes[0], run, np.degrees(run.col("q_theta")))
    ref = _longest(runs)
    axes[0].plot(ref.col("t"), np.degrees(ref.col("q_ref_theta")), **REF_STYLE)
    axes[0].set_ylabel("θ (deg)")
    _decorate(fig, axes, runs, [_ref_handle()])
    return fig


def fig6_error(runs: list[Run]) -> Figure:
    """Fig. 6: norm of the tracking error e (12 components)."""
    fig, axes = _new_figure(1, "Paper Fig. 6: tracking error ‖e(t)‖")
    for run in runs:
        _plot(axes[0], run, run.norm([f"e_{i}" for i in range(1, 13)]))
    axes[0].set_ylabel("‖e‖")
    _decorate(fig, axes, runs)
    return fig


def fig7_thrust_xz(runs: list[Run]) -> Figure:
    """Fig. 7: commanded thrust force along inertial X and Z."""
    fig, axes = _new_figure(2, "Paper Fig. 7: commanded thrust force along X and Z")
    for ax, a in zip(axes, "xz"):
        for run in runs:
            _plot(ax, run, run.col(f"F_cmd_{a}"))
        ax.set_ylabel(f"F_cmd,{a.upper()} (N)")
    _decorate(fig, axes, runs)
    return fig


def fig8_thrust_share(runs: list[Run]) -> Figure:
    """Fig. 8: ‖T_cmd‖ / ‖T_max 1₄‖ in percent."""
    fig, axes = _new_figure(1, "Paper Fig. 8: share of the available thrust ‖T*‖ / ‖T_max 1₄‖")
    for run in runs:
        share = run.norm([f"T_cmd_{i}" for i in range(1, 5)]) / (2.0 * t_max(run))
        _plot(axes[0], run, 100.0 * share)
    axes[0].axhline(100.0, color="0.4", linewidth=0.8)
    axes[0].set_ylabel("thrust used (%)")
    _decorate(fig, axes, runs)
    return fig


def fig9_tilt(runs: list[Run]) -> Figure:
    """Fig. 9: mean commanded tilt (realized mean tilt drawn faintly)."""
    fig, axes = _new_figure(1, "Paper Fig. 9: mean tilt angle of the propellers")
    for run in runs:
        cmd = np.mean([run.col(f"alpha_cmd_{i}") for i in range(1, 5)], axis=0)
        real = np.mean([run.col(f"alpha_{i}") for i in range(1, 5)], axis=0)
        _plot(axes[0], run, np.degrees(real), faint=True)
        _plot(axes[0], run, np.degrees(cmd))
    axes[0].set_ylabel("mean α (deg)")
    faint = Line2D([], [], color="0.3", alpha=0.35, linewidth=0.8, label="faint: realized mean α")
    _decorate(fig, axes, runs, [faint])
    return fig


def fig10_h(runs: list[Run]) -> Figure:
    """Fig. 10: the constraint function h (38), its zero line and first violations (top); V (39)
    and ||dTheta||_{F,Gamma^-1} on a logarithmic axis (bottom).

    At the paper's h_max = 185.5, h stays within a few units of h_max while V is about 1e-3 and
    ||dTheta|| below 1: on h's axis both would be flat lines at zero, so they get their own panel.
    V is drawn in the law's style, ||dTheta|| in the law's colour, dotted; V = 0 (logged outside
    the barrier's domain, h <= 0) is left out of the log axis.
    """
    fig, axes = _new_figure(2, "Paper Fig. 10: constraint function h(e, ΔΘ), V and ‖ΔΘ‖")
    ax = axes[0]
    n_marked = 0
    for run in runs:
        _plot(ax, run, run.col("h"))
        tv = first_violation(run)
        if tv is not None:
            color = LAW_STYLE[run.law]["color"]
            ax.plot([tv], [0.0], marker="v", markersize=9, color=color)
            # labels stacked upwards so that close violation times stay readable
            ax.annotate(f"h ≤ 0 at {tv:.2f} s", (tv, 0.0), textcoords="offset points",
                        xytext=(6, 8 + 13 * n_marked), color=color, fontsize="small")
            n_marked += 1
    ax.axhline(0.0, color="black", linewidth=1.0)
    _symlog_below(ax, runs)
    _v_and_dtheta(axes[1], runs)
    marker = Line2D([], [], color="0.3", marker="v", linestyle="none", label="first h ≤ 0")
    v_line = Line2D([], [], color="0.3", linestyle="-", label="V (39), lower panel")
    d_line = Line2D([], [], color="0.3", linestyle=DTHETA_STYLE, label="‖ΔΘ‖_F,Γ⁻¹, lower panel")
    _decorate(fig, axes, runs, [marker, v_line, d_line])
    return fig


#: Line style of ||dTheta|| in Fig. 10's lower panel (V takes the law's own style).
DTHETA_STYLE = (0, (1, 1.5))


def _v_and_dtheta(ax, runs: list[Run]):
    """V and ||dTheta||_{F,Gamma^-1} of each run on a log axis; non-positive samples are gaps."""
    for run in runs:
        v = np.where(run.col("V") > 0, run.col("V"), np.nan)
        d = np.where(run.col("dtheta_norm") > 0, run.col("dtheta_norm"), np.nan)
        _plot(ax, run, v)
        ax.plot(run.col("t"), d, color=LAW_STYLE[run.law]["color"], linestyle=DTHETA_STYLE, linewidth=1.1)
    ax.set_yscale("log")
    ax.set_ylabel("V, ‖ΔΘ‖ (log)")


def _symlog_below(ax, runs: list[Run]):
    """Linear over [-h_top, h_top], logarithmic beyond: h <= h_max keeps the positive side
    linear, while a law that leaves the constraint can reach -1e6 and would flatten the rest."""
    h = np.concatenate([r.col("h") for r in runs])
    h = h[np.isfinite(h)]
    top = float(np.max(np.abs(h[h > 0]))) if (h > 0).any() else 1.0
    if h.size and h.min() < -top:
        ax.set_yscale("symlog", linthresh=top)
        ax.set_ylabel("h (log scale below −%.4g)" % top)
    else:
        ax.set_ylabel("h")


#: File name -> figure function, in the paper's order.
FIGURES = {
    "fig4_trajectory.png": fig4_trajectory,
    "fig5_pitch.png": fig5_pitch,
    "fig6_error.png": fig6_error,
    "fig7_thrust_xz.png": fig7_thrust_xz,
    "fig8_thrust_share.png": fig8_thrust_share,
    "fig9_tilt.png": fig9_tilt,
    "fig10_h.png": fig10_h,
}


# ----------------------------------------------------------------------------- numbers

def _num(x):
    """A finite float, or None (JSON has no NaN; the table prints a dash)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def rel_diff_pct(v46: float | None, v47: float | None) -> float | None:
    """((47) − (46)) / (46) in %, the paper's Difference; None when undefined."""
    v46, v47 = _num(v46), _num(v47)
    if v46 is None or v47 is None or v46 == 0.0:
        return None
    return 100.0 * (v47 - v46) / v46


def table_rows(runs: list[Run]) -> list[dict]:
    """Table I, one dict per row: the paper's values and the simulated ones."""
    by_law = {r.law: r for r in runs}
    rows = []
    for key, (label, unit, p46, p47, pdiff) in PAPER_TABLE_I.items():
        sim = {law: _num(r.metrics.get(key)) for law, r in by_law.items()}
        rows.append({
            "key": key, "label": label, "paper_unit": unit, "sim_unit": SIM_UNIT[key],
            "paper_46": float(p46), "paper_47": float(p47), "paper_difference_pct": float(pdiff),
            "sim": sim, "sim_difference_pct": rel_diff_pct(sim.get("crmrac"), sim.get("emod")),
        })
    return rows


def paper_inconsistencies(duration: float = PAPER_DURATION) -> list[dict]:
    """Rows of Table I whose L2 over √duration (an RMS) exceeds the printed L∞ (a maximum)."""
    found = []
    for l2, linf in NORM_PAIRS:
        for col, eq in ((2, "46"), (3, "47")):
            rms = float(PAPER_TABLE_I[l2][col]) / math.sqrt(duration)
            peak = float(PAPER_TABLE_I[linf][col])
            if rms > peak:
                found.append({"l2": l2, "linf": linf, "eq": eq, "l2_value": float(PAPER_TABLE_I[l2][col]),
                              "rms": rms, "linf_value": peak})
    return found


def comparison(runs: list[Run]) -> list[dict]:
    """For each compared error: the law with the smallest value and how much larger the others are."""
    out = []
    for key in COMPARED:
        vals = {r.law: _num(r.metrics.get(key)) for r in runs}
        vals = {law: v for law, v in vals.items() if v is not None}
        if not vals:
            continue
        best = min(vals, key=lambda law: vals[law])
        others = {law: rel_diff_pct(vals[best], v) for law, v in vals.items() if law != best}
        out.append({"key": key, "best": best, "best_value": vals[best], "values": vals,
                    "others_larger_pct": others})
    return out


# ----------------------------------------------------------------------------- Markdown

def _pct(x) -> str:
    return "—" if x is None else f"{x:.2f} %"


def _paper(value: str, unit: str) -> str:
    """A paper value with its printed unit ("2.75 m", "15.89°")."""
    return f"{value}{unit}" if unit in ("", "°") else f"{value} {unit}"


def _origin(runs: list[Run]) -> str:
    """"flown" when every run is a flight (its log's meta says source = "flight": ``tiltmrac fly``),
    "simulated" when none is, "simulated or flown" for a mix."""
    flown = {r.log.meta.get("source") == "flight" for r in runs}
    return "flown" if flown == {True} else "simulated" if flown <= {False} else "simulated or flown"


def _column(law: str, runs: list[Run]) -> str:
    """Header of a simulated (or flown) column; a run that stopped early says so."""
    run = next((r for r in runs if r.law == law), None)
    origin = _origin([run] if run is not None else runs)
    if run is None or run.log.completed:
        return f"{origin} {law}"
    return f"{origin} {law} (stopped: {run.log.failure or 'unknown'})"


def _table_md(runs: list[Run], rows: list[dict]) -> list[str]:
    """The Table I block: paper and simulated columns side by side."""
    laws = [r.law for r in runs]
    extra = [law for law in ("pd", "locked") if law in laws]
    head = ["quantity", "paper (46)", _column("crmrac", runs), "paper (47)", _column("emod", runs),
            "paper Difference", f"{_origin(runs)} ((47) − (46)) / (46)"] + [_column(law, runs) for law in extra]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row in rows:
        unit = f" ({row['sim_unit']})" if row["sim_unit"] else ""
        _, punit, p46, p47, pdiff = PAPER_TABLE_I[row["key"]]
        sim = row["sim"]
        cells = [f"{row['label']} `{row['key']}`{unit}", _paper(p46, punit), _fmt(sim.get("crmrac")),
                 _paper(p47, punit), _fmt(sim.get("emod")), f"{pdiff} %",
                 _pct(row["sim_difference_pct"])] + [_fmt(sim.get(law)) for law in extra]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _norms_md(found: list[dict]) -> list[str]:
    """The norms used and why the paper's digits cannot all be matched."""
    lines = ["", "## Norms", "",
             "Over the logged samples of each run (decision D-13): "
             "L2(x) = (∫‖x(t)‖² dt)^½ by the trapezoidal rule over `t`, L∞(x) = max ‖x(t)‖. "
             "The thrust rows are ‖ ‖T_cmd‖ ‖_L2 / ‖ ‖T_max 1₄‖ ‖_L2 and max ‖T_cmd‖ / ‖T_max 1₄‖.", "",
             f"Under these definitions the paper's numbers cannot all hold: over its {PAPER_DURATION:g} s "
             "mission an L2 norm divided by √duration is an RMS value, which never exceeds the maximum."]
    for f in found:
        lines.append(f"- `{f['l2']}` of ({f['eq']}): {f['l2_value']:.2f} / √{PAPER_DURATION:g} = "
                     f"{f['rms']:.3g} exceeds `{f['linf']}` = {f['linf_value']:.2f}.")
    lines += ["", "So the comparison is about shape (which law wins, by how much, h staying positive), "
              "not the paper's digits. The paper's Difference column is ((47) − (46)) / (46), loosely "
              f"rounded (for `e_Linf`: {_pct(rel_diff_pct(0.12, 0.49))} from its own values, printed 299.18 %)."]
    return lines


def _runs_md(runs: list[Run]) -> list[str]:
    """Per-law facts: completion, taut time, h."""
    lines = ["", "## Runs", "",
             "| law | directory | scenario | completed | failure | t end (s) | rope taut (s) | h_min | first h ≤ 0 (s) | wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for run in runs:
        f = run_facts(run)
        lines.append(f"| {LAW_LABEL[run.law]} | `{f['dir']}` | {f['scenario']} | {'yes' if f['completed'] else 'no'} "
                     f"| {f['failure'] or '—'} | {f['t_end_s']:.2f} | {_fmt(f['t_taut_s'], '.2f')} "
                     f"| {_fmt(f['h_min'])} | {_fmt(f['h_first_violation_s'], '.2f')} | {_fmt(f['wall_s'], '.1f')} |")
    return lines


def _comparison_md(runs: list[Run], comp: list[dict]) -> list[str]:
    """Which law has the smaller position and pitch errors, and by how much."""
    lines = ["", "## Position and pitch errors: which law is smaller", ""]
    stopped = {r.law: float(r.col("t")[-1]) for r in runs if not r.log.completed}
    if stopped:
        lines += ["A run that stopped early is normed over its logged part only, so its L2 norms "
                  "are not comparable with those of complete runs (marked *stopped* below).", ""]

    def name(law):
        return LAW_LABEL[law] + (f" *stopped at {stopped[law]:.2f} s*" if law in stopped else "")

    for c in comp:
        others = "; ".join(f"{name(law)} {_fmt(c['values'][law])} ({_pct(p)} larger)"
                           for law, p in c["others_larger_pct"].items())
        tail = f" — {others}" if others else ""
        lines.append(f"- `{c['key']}` ({SIM_UNIT[c['key']] or 'no unit'}): smallest with "
                     f"{name(c['best'])}, {_fmt(c['best_value'])}{tail}.")
    return lines


def table1_markdown(runs: list[Run], rows: list, found: list, comp: list) -> str:
    """The whole table1.md text."""
    names = ", ".join(sorted({r.log.scenario for r in runs}))
    origin = _origin(runs)
    lines = [f"# Table I of the paper, {origin} (scenario: {names})", "",
             f"Paper values transcribed from Table I (units as printed there); {origin} values in the "
             "units of docs/simulation.md. Differences are ((47) − (46)) / (46).", ""]
    lines += _table_md(runs, rows) + _norms_md(found) + _runs_md(runs) + _comparison_md(runs, comp)
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- entry point

def make_report(dirs: Iterable[str | Path], out: str | Path) -> list[Path]:
    """Draw Figs. 4-10 and write table1.md and summary.json for the runs in dirs.

    dirs: run directories (each with log.parquet), at most one per law.
    out: report directory, created if needed. Returns the written paths.
    """
    runs = load_runs([Path(d) for d in dirs])
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name, draw in FIGURES.items():
        path = out / name
        draw(runs).savefig(path, dpi=DPI)
        written.append(path)
    rows, found, comp = table_rows(runs), paper_inconsistencies(), comparison(runs)
    md = out / "table1.md"
    md.write_text(table1_markdown(runs, rows, found, comp), encoding="utf-8")
    summary = {
        "runs": {r.law: run_facts(r) for r in runs},
        "table1": rows, "paper_inconsistencies": found, "comparison": comp,
        "figures": list(FIGURES),
    }
    js = out / "summary.json"
    js.write_text(json.dumps(summary, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    return written + [md, js]
