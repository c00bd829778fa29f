"""The barrier study: when does (46) keep h > 0 where (47) does not? (docs/barrier-study.md)

    make barrier-study        # = python -m tiltmrac.runtime.campaign.barrier_study

Everything is flown by the campaign machinery of this package (``run_campaign``, one Dask
LocalCluster for the whole study) or, for the few single flights, by ``sim.flight.fly``:

1. **The grid.** h_max in ``H_MAX`` x M in {1_12 (scenarios/paper_cart.toml, the paper's),
   P (scenarios/paper_cart_theorem.toml, decision D-29)} x the laws (46), (47), pd, each cell a
   campaign over the same ``n`` draws of ``VARY`` (cart mass, rope length, centre-of-mass error,
   mocap delay and noise) and the same seed, so every cell meets the same payloads and noise.
   Per cell: the share of runs leaving the constraint set (h <= 0 at a logged sample) and of
   crashes, with Wilson 95 % intervals; h_min percentiles; (46) - (47) paired per draw.
2. **Sampling against the law.** The smallest h_max of ``H_MAX`` at which the nominal scenario
   flown by (46) at 1000 Hz keeps h > 0 (M = 1_12); there, the same draws at 150, 300 and 1000 Hz
   (the plant at ``RATE_PLANT_HZ`` for all three, so only the controller's rate changes).
3. **A 300 s hover** with the scenario's sensor noise (rope slack throughout): the drift of
   ||dTheta|| under (47) and (46).
4. **The mechanism** of (46)'s crash at h_max = 3 with M = 1_12, from the log: the barrier gain
   ratio |eta| / ((1 + V) |e^T P B|), the freeze while h <= 0, the sign of e^T(A^T M + M A)e.
5. **D-19's translational adaptation**: w = -Theta_hat^T Phi replayed from the log of (47) by the
   structured RK4 the controller runs (``kernels.emod_rk4_structured``, the off-block increments
   masked: exact for (47), whose entries evolve independently), checked against the logged
   ||dTheta||, and its RMS per axis against the PD feedback K_P e + K_D e_dot on the same axis.

The page, its tables and figures (``docs/barrier-study/*.png``) are written from these numbers;
the campaign directories go to ``--runs`` (a rerun resumes them). Nothing imports sympy/casadi.
"""
from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from .. import params as _params
from ..core.laws import LAW_LABEL, LAW_STYLE
from ..core.metrics import metrics
from ..mission.scenario import load as load_scenario
from ..report import DPI
from ..sim.flight import fly
from .driver import campaign_meta, check_or_write_meta, finished_runs, fly_draw, gather, write_part
from .summary import normalize, percentiles, read_runs, wilson_interval

#: The scenarios of the two constraint weights: the paper's M = 1_12 and M = P of (40) (D-29).
SCENARIOS = {"1_12": "scenarios/paper_cart.toml", "P": "scenarios/paper_cart_theorem.toml"}
#: Barrier levels of the grid: the paper's 185.5 down to where (47) leaves the set too.
H_MAX = (185.5, 20.0, 5.0, 3.0, 1.5, 1.0)
#: Laws of the grid: (46), (47) and the PD baseline (its h is that of e alone, dTheta = 0).
STUDY_LAWS = ("crmrac", "emod", "pd")
#: The randomized draws: cart mass, rope length, centre-of-mass error along x, mocap delay and noise.
VARY = ("cart.mass=uniform(4.0, 8.5)",
        "rope.length=uniform(1.6, 2.0)",
        "vehicle.r_C[0]=normal(0.0069, 0.01)",
        "sensors.delay_s=uniform(0.0, 0.04)",
        "sensors.position_noise_m=uniform(0.0005, 0.002)",
        "sensors.rate_noise_deg_s=uniform(1.5, 4.5)")
SEED = 12
#: Controller rates of the sampling study (Hz) and the one plant rate they share (a multiple of each).
RATES_HZ = (150.0, 300.0, 1000.0)
RATE_PLANT_HZ = 3000.0
#: The long hover: its length (s) and the h_max of the mechanism study.
HOVER_S = 300.0
#: Draws per cell of `make barrier-study`: 15 cells of 2-3 laws, 42 flights per draw (a 1000 Hz one
#: costs about 2.5 of a 150 Hz one). At about 0.5 s per 150 Hz flight on a quiet core, 20 draws are
#: some 5 min on 2 cores; docs/barrier-study.md records what its run took (66 min of flight computing
#: for the 840 flights on the day it was written, on 2 cores loaded about sixfold by other work).
N_DEFAULT = 20
MECHANISM_H_MAX = 3.0


# ----------------------------------------------------------------------------- flights

def _quiet_load(path, sets):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _params.ParameterWarning)
        return load_scenario(path, sets)


def _fly(path, sets, law):
    """(scenario, log, metrics) of one flight."""
    sc = _quiet_load(path, sets)
    log = fly(sc, law)
    return sc, log, metrics(log, sc.motors["T_max"])


def cell_dir(runs: Path, m: str, h_max: float, rate: float | None = None) -> Path:
    name = f"M-{m}_h-{h_max:g}" + ("" if rate is None else f"_rate-{rate:g}")
    return runs / name


def grid_cells(runs: Path) -> dict:
    """{(m, h_max): (dir, scenario, --set texts, laws)} of the grid."""
    return {(m, h): (cell_dir(runs, m, h), path, [f"controller.h_max={h!r}"], list(STUDY_LAWS))
            for m, path in SCENARIOS.items() for h in H_MAX}


def rate_cells(runs: Path, h_max: float) -> dict:
    """{rate: (dir, scenario, --set texts, laws)} of the sampling study at h_max (M = 1_12)."""
    return {r: (cell_dir(runs, "1_12", h_max, r), SCENARIOS["1_12"],
                _rate_sets(r) + [f"controller.h_max={h_max!r}"], ["crmrac", "emod"]) for r in RATES_HZ}


def fly_cells(cells: list, n: int, client: Any) -> None:
    """Fly every cell as a campaign (runtime/campaign/driver.py: the same task ``fly_draw``, parts,
    campaign.json and runs.parquet as ``tiltmrac campaign``), all cells' runs queued at once on one
    client so that the workers never wait for a cell to finish; a rerun flies only missing parts."""
    from dask.distributed import as_completed

    futures, metas = {}, {}
    for d, path, sets, laws in cells:
        metas[d] = campaign_meta(path, n=n, laws=laws, vary=list(VARY), seed=SEED, base_overrides=sets)
        d.mkdir(parents=True, exist_ok=True)
        check_or_write_meta(d, metas[d])            # before parts/: a cell holding files but no campaign is refused
        (d / "parts").mkdir(exist_ok=True)
        done = finished_runs(d)
        for k in range(n):
            if k not in done:
                fut = client.submit(fly_draw, path, sets, list(VARY), SEED, k, laws, pure=False,
                                    key=f"barrier-{d.name}-{k}")
                futures[fut] = (d, k, laws)
    _log(f"barrier study: {len(futures)} run(s) to fly in {len(cells)} cells")
    for i, fut in enumerate(as_completed(futures), 1):
        d, k, laws = futures[fut]
        try:
            rows = fut.result()
        except Exception as err:                      # the task itself failed: recorded, as the driver does
            rows = [{"run": k, "seed": -1, "law": law, "completed": False, "failure": None,
                     "error": f"{type(err).__name__}: {err}"} for law in laws]
        write_part(d, k, rows)
        if i % 50 == 0:
            _log(f"barrier study: {i}/{len(futures)} runs")
    for d, *_ in cells:
        gather(d, range(n), metas[d])


def smallest_h_max_holding(rate_hz: float, m: str = "1_12") -> tuple[float, list]:
    """The smallest h_max of H_MAX where the nominal scenario flown by (46) at rate_hz keeps h > 0.

    Tried from the largest down, stopping at the first that fails. Returns (h_max,
    [(h_max, h_min, completed) for each tried]); H_MAX[0] if none holds.
    """
    tried, best = [], H_MAX[0]
    for h in H_MAX:
        _, log, mt = _fly(SCENARIOS[m], _rate_sets(rate_hz) + [f"controller.h_max={h!r}"], "crmrac")
        holds = mt["h_first_violation_s"] is None and log.completed
        tried.append((h, mt["h_min"], log.completed))
        if not holds:
            break
        best = h
    return best, tried


def _rate_sets(rate_hz):
    return [f"controller.rate_hz={rate_hz!r}", f"plant.rate_hz={RATE_PLANT_HZ!r}"]


def hover_sets(duration_s: float = HOVER_S) -> list:
    """--set texts of a hover of duration_s at the mission's start point (the rope stays slack)."""
    wp = "{ t = %r, r = [0.0, 0.0, 1.0], theta = 0.0, psi = 0.0 }"
    return [f"duration_s={duration_s!r}", f"reference.waypoints=[{wp % 0.0}, {wp % duration_s}]"]


def drift(t: np.ndarray, y: np.ndarray, window_s: float = 30.0) -> dict:
    """Mean of y over the first and the last window_s, and the least-squares slope (per 100 s)."""
    first, last = y[t <= t[0] + window_s], y[t >= t[-1] - window_s]
    slope = float(np.polyfit(t, y, 1)[0]) * 100.0 if t.size > 2 else math.nan
    return {"first": float(np.mean(first)), "last": float(np.mean(last)), "max": float(np.max(y)),
            "slope_per_100s": slope}


def run_hover() -> dict:
    """The 300 s hover flown by (47) and (46) (the paper's scenario): logs and drift numbers."""
    out = {}
    for law in ("emod", "crmrac"):
        sc, log, mt = _fly(SCENARIOS["1_12"], hover_sets(), law)
        c = log.columns
        out[law] = {"log": log, "metrics": mt, "dtheta": drift(c["t"], c["dtheta_norm"]),
                    "pos": drift(c["t"], np.hypot(np.hypot(c["q_x"] - c["q_ref_x"], c["q_y"] - c["q_ref_y"]),
                                                  c["q_z"] - c["q_ref_z"]))}
    return out


# ----------------------------------------------------------------------------- the mechanism

def _error_matrix(c) -> np.ndarray:
    return np.column_stack([c[f"e_{i}"] for i in range(1, 13)])


def mechanism(h_max: float = MECHANISM_H_MAX) -> dict:
    """Numbers of (46)'s departure from C with M = 1_12 at h_max, beside (47) and M = P.

    From the logged e, h, V, ||dTheta|| and status of each flight:
    - gain: the barrier's amplification of the adaptation rate, |eta| / ((1 + V) |e^T P B|) with
      eta = e^T (P + V M) B (44): the rate of (46) over that of (47) for the same e and Phi;
    - share of samples where e^T (A^T M + M A) e > 0 (the premise's violation acting on dV/dt);
    - the time spent with h <= 0 (Theta_hat frozen) and ||dTheta||^2 when frozen last.
    """
    from tiltmrac import kernels

    rows = {}
    for label, m, law in (("(46), M = 1_12", "1_12", "crmrac"), ("(47), M = 1_12", "1_12", "emod"),
                          ("(46), M = P", "P", "crmrac")):
        sc, log, mt = _fly(SCENARIOS[m], [f"controller.h_max={h_max!r}"], law)
        prm = _quiet_params(sc, law)
        c = log.columns
        E, P, M = _error_matrix(c), prm["P"], prm["M"]
        A = _params.reference_matrix(prm["KP"], prm["KD"])
        S = A.T @ M + M @ A
        ePB = np.linalg.norm(E @ P[:, 6:], axis=1)
        V = c["V"]
        eta = np.linalg.norm(E @ P[:, 6:] + V[:, None] * (E @ M[:, 6:]), axis=1)   # |e^T (P + V M) B|
        inside = c["h"] > 0
        gain = np.where(inside & (ePB > 0), eta / ((1 + V) * np.maximum(ePB, 1e-300)), np.nan)
        if law != "crmrac":                                # (47) has no eta: its rate is e^T P B itself
            gain[:] = np.nan
        eSe = np.einsum("ni,ij,nj->n", E, S, E)
        out_mask = (c["status"] & kernels.STATUS_OUTSIDE_BARRIER) != 0
        dt = float(np.median(np.diff(c["t"]))) if c["t"].size > 1 else math.nan
        frozen = c["dtheta_norm"][out_mask]
        eMe = np.einsum("ni,ij,nj->n", E, M, E)
        rows[label] = {
            "completed": log.completed, "failure": log.failure, "t_end": float(c["t"][-1]),
            "t_leave": mt["h_first_violation_s"], "h_min": mt["h_min"], "V_max": float(np.nanmax(V)),
            "dtheta2_max": float(np.max(c["dtheta_norm"] ** 2)), "eMe_max": float(np.max(eMe)),
            "gain": percentiles(gain) | {"p99": float(np.nanpercentile(gain, 99)) if np.any(np.isfinite(gain))
                                         else None},
            "premise_active": float(np.mean(eSe > 0)),
            "premise_active_near": float(np.mean(eSe[inside & (V > 1)] > 0)) if np.any(inside & (V > 1)) else None,
            "outside_s": float(out_mask.sum() * dt),
            "frozen_dtheta2_last": float(frozen[-1] ** 2) if frozen.size else None,
            "margin": _params.lyapunov_margin(prm["KP"], prm["KD"], M),
        }
    return rows


def _quiet_params(sc, law):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _params.ParameterWarning)
        return sc.controller_params(law)


# ----------------------------------------------------------------------------- D-19: w per axis

AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def replay_w_emod(scenario: Any, log: Any) -> dict:
    """w = -Theta_hat^T Phi (n, 6) of a (47) flight, replayed from its log.

    Phi from the logged (true) q, q_dot (the controller's from measured ones: noise and delay
    apart, the same); e as logged (what the law saw); one structured RK4 step of (47) per control
    step with the off-block increments set to zero (adapt = "blocks", D-19). Returns w, the
    replayed ||dTheta||_{F,Gamma^-1} (n,) and the feedback K_P e + K_D e_dot (n, 6).
    """
    from tiltmrac import kernels

    prm = _quiet_params(scenario, "emod")
    c = log.columns
    n = c["t"].size
    q = np.column_stack([c[f"q_{a}"] for a in ("x", "y", "z", "phi", "theta", "psi")])
    qd = np.column_stack([c[f"qdot_{a}"] for a in ("x", "y", "z", "phi", "theta", "psi")])
    E = _error_matrix(c)
    keep = ~_params.off_block_mask() if prm["adapt"] == "blocks" else np.ones((39, 6), bool)
    th = np.array(prm["theta0"], dtype=float)
    w, norm = np.zeros((n, 6)), np.zeros(n)
    inv_gamma = 1.0 / prm["gamma"]
    for k in range(n):
        phi = kernels.regressor(np.ascontiguousarray(q[k]), np.ascontiguousarray(qd[k]), prm["m"], prm["g"])
        w[k] = -(th - prm["theta_bar"]).T @ phi
        nxt = kernels.emod_rk4_structured(th, np.ascontiguousarray(E[k]), phi, prm["P"], prm["gamma"],
                                          prm["sigma"], prm["dt"])
        th = np.where(keep, nxt, th)
        d = th - prm["theta_bar"]
        norm[k] = math.sqrt(float(np.sum(d * d * inv_gamma[:, None])))
    fb = E[:, :6] @ prm["KP"].T + E[:, 6:] @ prm["KD"].T
    return {"w": w, "dtheta_norm": norm, "feedback": fb}


def w_share(scenario_path: str | Path = SCENARIOS["1_12"]) -> dict:
    """Per axis, over the nominal (47) flight: RMS w (m/s^2, rad/s^2), RMS K_P e + K_D e_dot,
    their ratio, and the replay's largest |dtheta_norm - logged| (the replay's fidelity)."""
    sc, log, mt = _fly(scenario_path, [], "emod")
    r = replay_w_emod(sc, log)
    c = log.columns
    taut = c["rope_tension"] > 0
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))   # noqa: E731
    axes: dict[str, dict] = {}
    for i, a in enumerate(AXES):
        axes[a] = {"w_rms": rms(r["w"][:, i]), "feedback_rms": rms(r["feedback"][:, i]),
                   "w_rms_taut": rms(r["w"][taut, i]) if taut.any() else None}
        axes[a]["ratio"] = axes[a]["w_rms"] / axes[a]["feedback_rms"] if axes[a]["feedback_rms"] else None
    pull = c["rope_tension"][taut] / sc.controller["m"]
    return {"axes": axes, "pull_rms": rms(pull) if pull.size else None,
            "replay_err": float(np.max(np.abs(r["dtheta_norm"] - c["dtheta_norm"]))),
            "dtheta_logged_max": float(np.max(c["dtheta_norm"]))}


# ----------------------------------------------------------------------------- cell numbers

def cell_numbers(d: Path) -> dict:
    """Per law of one campaign dir: n, leave and crash shares with Wilson intervals, h_min
    percentiles, median errors; and (46) - (47) paired per draw."""
    cols, _ = read_runs(d)
    cols = normalize(cols)
    ok = np.array([e is None for e in cols["error"]])
    out: dict[str, object] = {}
    for law in dict.fromkeys(cols["law"]):
        mine = (cols["law"] == law) & ok
        n = int(mine.sum())
        left = int(np.sum(~np.isnan(np.asarray(cols["h_first_violation_s"], float)[mine])))
        crashed = int(np.sum(~cols["completed"][mine]))
        out[law] = {"n": n, "left": left, "left_ci": wilson_interval(left, n), "crashed": crashed,
                    "crashed_ci": wilson_interval(crashed, n),
                    "h_min": percentiles(np.asarray(cols["h_min"], float)[mine]),
                    "pos": percentiles(np.asarray(cols["pos_err_Linf"], float)[mine]),
                    "pitch": percentiles(np.asarray(cols["pitch_Linf_deg"], float)[mine])}
    if "crmrac" in out and "emod" in out:
        out["paired"] = paired_difference(cols, ok)
    out["flights"] = int(ok.sum())
    out["flight_s"] = float(np.nansum(np.asarray(cols["wall_s"], float)[ok]))   # each flight's own C time
    return out


def paired_difference(cols: dict[str, np.ndarray], ok: np.ndarray) -> dict:
    """(46) - (47) per draw: pos_err_Linf (m) and pitch_Linf_deg (deg) percentiles over draws both
    completed; draws where exactly one law left the set."""
    def by_run(law):
        idx = np.flatnonzero((cols["law"] == law) & ok)
        return {int(cols["run"][i]): i for i in idx}
    a, b = by_run("crmrac"), by_run("emod")
    common = sorted(set(a) & set(b))
    ia, ib = np.array([a[r] for r in common], int), np.array([b[r] for r in common], int)
    both = cols["completed"][ia] & cols["completed"][ib]
    viol = np.asarray(cols["h_first_violation_s"], float)
    va, vb = ~np.isnan(viol[ia]), ~np.isnan(viol[ib])
    dpos = np.asarray(cols["pos_err_Linf"], float)[ia] - np.asarray(cols["pos_err_Linf"], float)[ib]
    dpitch = np.asarray(cols["pitch_Linf_deg"], float)[ia] - np.asarray(cols["pitch_Linf_deg"], float)[ib]
    return {"n_both_completed": int(both.sum()), "dpos": percentiles(dpos[both]),
            "dpitch": percentiles(dpitch[both]),
            "only_46_left": int(np.sum(va & ~vb)), "only_47_left": int(np.sum(vb & ~va))}


# ----------------------------------------------------------------------------- figures

def _rate_figure(grid: dict, key: str, title: str) -> Figure:
    """Leave (or crash) share per law against h_max, one panel per M, Wilson 95 % bars."""
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    axes = fig.subplots(1, len(SCENARIOS), sharey=True)
    x = np.arange(len(H_MAX))
    for ax, m in zip(axes, SCENARIOS):
        for j, law in enumerate(STUDY_LAWS):
            k = np.array([grid[(m, h)][law][key] for h in H_MAX], float)
            n = np.array([grid[(m, h)][law]["n"] for h in H_MAX], float)
            ci = np.array([grid[(m, h)][law][key + "_ci"] for h in H_MAX], float)
            p = np.where(n > 0, k / np.maximum(n, 1), np.nan)
            off = (j - 1) * 0.12
            ax.errorbar(x + off, 100 * p, yerr=100 * np.abs(np.vstack([p - ci[:, 0], ci[:, 1] - p])),
                        fmt="o", capsize=3, color=LAW_STYLE[law]["color"], label=LAW_LABEL[law])
        ax.set_xticks(x, [f"{h:g}" for h in H_MAX])
        ax.set_xlabel("h_max")
        ax.set_title("M = 1₁₂ (paper)" if m == "1_12" else "M = P of (40) (Theorem 5.1)")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel(f"{title} (% of draws)")
    axes[0].legend(fontsize="small")
    return fig


def _hmin_figure(grid: dict) -> Figure:
    """Median h_min / h_max with the 5-95 % band, per law, against h_max, per M."""
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    axes = fig.subplots(1, len(SCENARIOS), sharey=True)
    x = np.arange(len(H_MAX))
    for ax, m in zip(axes, SCENARIOS):
        for j, law in enumerate(STUDY_LAWS):
            pc = [grid[(m, h)][law]["h_min"] for h in H_MAX]
            med = np.array([np.nan if p["p50"] is None else p["p50"] / h for p, h in zip(pc, H_MAX)])
            lo = np.array([np.nan if p["p5"] is None else p["p5"] / h for p, h in zip(pc, H_MAX)])
            hi = np.array([np.nan if p["p95"] is None else p["p95"] / h for p, h in zip(pc, H_MAX)])
            off = (j - 1) * 0.12
            ax.errorbar(x + off, med, yerr=np.abs(np.vstack([med - lo, hi - med])), fmt="o", capsize=3,
                        color=LAW_STYLE[law]["color"], label=LAW_LABEL[law])
        ax.axhline(0.0, color="black", linewidth=1.0)
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xticks(x, [f"{h:g}" for h in H_MAX])
        ax.set_xlabel("h_max")
        ax.set_title("M = 1₁₂ (paper)" if m == "1_12" else "M = P of (40) (Theorem 5.1)")
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("h_min / h_max (p5, p50, p95)")
    axes[0].legend(fontsize="small")
    return fig


def _hover_figure(hover: dict) -> Figure:
    fig = Figure(figsize=(9.0, 4.5), layout="constrained")
    axes = fig.subplots(2, 1, sharex=True)
    for law, r in hover.items():
        c = r["log"].columns
        st = LAW_STYLE[law]
        axes[0].plot(c["t"], c["dtheta_norm"], label=LAW_LABEL[law], linewidth=1.0, **st)
        err = np.hypot(np.hypot(c["q_x"] - c["q_ref_x"], c["q_y"] - c["q_ref_y"]), c["q_z"] - c["q_ref_z"])
        axes[1].plot(c["t"], err, linewidth=0.6, **st)
    axes[0].set_ylabel("‖ΔΘ‖_F,Γ⁻¹")
    axes[1].set_ylabel("‖r_A − r_ref‖ (m)")
    axes[1].set_xlabel("t (s)")
    axes[0].legend(fontsize="small")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{HOVER_S:g} s hover with the scenario's sensor noise (M = 1₁₂, h_max = 185.5)")
    return fig


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    return path


# ----------------------------------------------------------------------------- the page

def _f(x, spec=".3g"):
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _ending(r):
    return "yes" if r["completed"] else f"no, {r['failure']} at {r['t_end']:.2f} s"


def _share_text(k, n, ci):
    return f"{k}/{n} ({100 * k / n:.0f} %, [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}])" if n else "–"


def grid_table(grid: dict) -> list[str]:
    """One row per (M, h_max, law): how often the law left C and crashed, its h_min and errors."""
    def rows(g):
        for law in STUDY_LAWS:
            s, hm = g[law], g[law]["h_min"]
            yield (f"{LAW_LABEL[law]} | {_share_text(s['left'], s['n'], s['left_ci'])} | "
                   f"{_share_text(s['crashed'], s['n'], s['crashed_ci'])} | "
                   f"{_f(hm['p5'])} / {_f(hm['p50'])} / {_f(hm['p95'])} | "
                   f"{_f(s['pos']['p50'])} | {_f(s['pitch']['p50'])} |")
    return _per_cell(grid, "| M | h_max | law | left C: k/n (%, 95 % CI) | crashed: k/n (%, 95 % CI) | h_min p5 / "
                           "p50 / p95 | ‖r − r_ref‖∞ p50 (m) | ‖θ‖∞ p50 (deg) |", rows)


def paired_table(grid: dict) -> list[str]:
    """One row per (M, h_max): the paired differences (46) - (47) on the draws both completed."""
    def rows(g):
        p = g["paired"]
        dp, dt = p["dpos"], p["dpitch"]
        yield (f"{p['n_both_completed']} | "
               f"{_f(dp['p5'], '+.3f')} / {_f(dp['p50'], '+.3f')} / {_f(dp['p95'], '+.3f')} | "
               f"{_f(dt['p5'], '+.2f')} / {_f(dt['p50'], '+.2f')} / {_f(dt['p95'], '+.2f')} | "
               f"{p['only_46_left']} | {p['only_47_left']} |")
    return _per_cell(grid, "| M | h_max | draws both completed | Δ‖r − r_ref‖∞ (46) − (47), p5 / p50 / p95 (m) "
                           "| Δ‖θ‖∞ p5 / p50 / p95 (deg) | only (46) left C | only (47) left C |", rows)


def _per_cell(grid: dict, header: str, rows) -> list[str]:
    """A Markdown table: header, its rule, then for each grid cell (M, h_max) in order the rows
    rows(grid[(M, h_max)]) yields, each after the cell's "| M | h_max | "."""
    lines = [header, "|---" * header.count(" | ") + "|---|"]
    for m in SCENARIOS:
        for h in H_MAX:
            lines += [f"| {_m_name(m)} | {h:g} | {row}" for row in rows(grid[(m, h)])]
    return lines


def lowest_clean(grid: dict, m: str, law: str) -> float | None:
    """The smallest h_max of H_MAX down to which law never left C on any draw (M = m), or None."""
    best = None
    for h in H_MAX:
        if grid[(m, h)][law]["left"]:
            break
        best = h
    return best


def _m_name(m):
    return "1₁₂" if m == "1_12" else "P"


def conclusion(grid: dict, rates: dict, h_star: float, hover: dict) -> list[str]:
    """The plain conclusion, computed from the numbers: down to which h_max each law stays inside C,
    the draws where (46) kept h > 0 and (47) did not (and the reverse), the tracking cost, sampling,
    and the hover's drift."""
    out = []
    for m in SCENARIOS:
        low = {law: lowest_clean(grid, m, law) for law in STUDY_LAWS}
        text = ", ".join(f"{LAW_LABEL[law]} down to h_max = {_f(low[law], 'g')}" if low[law] is not None
                         else f"{LAW_LABEL[law]} at no h_max" for law in STUDY_LAWS)
        only46 = sum(grid[(m, h)]["paired"]["only_47_left"] for h in H_MAX)
        only47 = sum(grid[(m, h)]["paired"]["only_46_left"] for h in H_MAX)
        out.append(f"- **M = {_m_name(m)}**: every draw stayed inside C with {text}. Over the grid, (46) kept "
                   f"h > 0 on {only46} draw(s) where (47) did not, and (47) on {only47} where (46) did not.")
    better = [f"M = {_m_name(m)}, h_max = {h:g}" for m in SCENARIOS for h in H_MAX
              if grid[(m, h)]["paired"]["only_47_left"] > grid[(m, h)]["paired"]["only_46_left"]]
    out.append("- Where the barrier of (46) keeps h > 0 while (47) does not: "
               + ("; ".join(better) if better else "nowhere in this grid") + ".")
    for m in SCENARIOS:
        dp = [grid[(m, h)]["paired"]["dpos"]["p50"] for h in H_MAX if grid[(m, h)]["paired"]["dpos"]["p50"] is not None]
        dt = [grid[(m, h)]["paired"]["dpitch"]["p50"] for h in H_MAX
              if grid[(m, h)]["paired"]["dpitch"]["p50"] is not None]
        if dp:
            out.append(f"- Cost in tracking, M = {_m_name(m)}, draws both laws completed: the median paired "
                       f"(46) − (47) of ‖r − r_ref‖∞ is {min(dp):+.3f} to {max(dp):+.3f} m over the cells, of "
                       f"‖θ‖∞ {min(dt):+.2f} to {max(dt):+.2f}° (the paper: −0.20 m and −2.91°).")
    left = {r: rates[r]["crmrac"]["left"] for r in RATES_HZ}
    n = rates[RATES_HZ[0]]["crmrac"]["n"]
    out.append(f"- Sampling, at h_max = {h_star:g} with M = 1₁₂: (46) left C on "
               + ", ".join(f"{left[r]} of {n} draws at {r:g} Hz" for r in RATES_HZ)
               + "; the nominal flight's departure at smaller h_max persists at 1000 Hz (D-30).")
    e, c = hover["emod"]["dtheta"], hover["crmrac"]["dtheta"]
    edge = math.sqrt(H_MAX[0])                   # ||dTheta|| that alone exhausts the paper's h_max
    reach = (f"at that rate ‖ΔΘ‖ would need about {(edge - e['last']) / e['slope_per_100s'] * 100:.3g} s more to "
             f"reach √h_max = {edge:.1f}" if e["slope_per_100s"] > 0 else "it does not grow")
    out.append(f"- {HOVER_S:g} s of hover: ‖ΔΘ‖ of (47) goes from {e['first']:.3f} (first 30 s) to {e['last']:.3f} "
               f"(last 30 s), slope {e['slope_per_100s']:+.1e} per 100 s ({reach}); (46) from {c['first']:.3f} "
               f"to {c['last']:.3f}.")
    return out


def write_page(path: Path, fig_dir: Path, n: int, grid: dict, rates: dict, h_star: float, tried: list,
               hover: dict, mech: dict, share: dict, wall: float) -> list[Path]:
    figs = [_save(_rate_figure(grid, "left", "left the constraint set"), fig_dir / "left_rate.png"),
            _save(_rate_figure(grid, "crashed", "crashed"), fig_dir / "crash_rate.png"),
            _save(_hmin_figure(grid), fig_dir / "h_min.png"),
            _save(_hover_figure(hover), fig_dir / "hover.png")]
    rel = lambda p: os.path.relpath(p, path.parent)   # noqa: E731
    cells = list(grid.values()) + list(rates.values())
    flights, flight_s = sum(c["flights"] for c in cells), sum(c["flight_s"] for c in cells)
    L = ["# The barrier study: (46) against (47) near the constraint set",
         "",
         "Written by `make barrier-study` (`python -m tiltmrac.runtime.campaign.barrier_study`, "
         "runtime/campaign/barrier_study.py); do not edit by hand. Decisions D-29 to D-34 "
         "(docs/decisions.md) say why each setting is what it is.",
         "",
         f"Every cell below is a `tiltmrac campaign` of the same {n} draws (seed {SEED}) of",
         "",
         *[f"- `{v}`" for v in VARY],
         "",
         "with the paper's gains, Γ, σ and plant. M = 1₁₂ flies `scenarios/paper_cart.toml` (the paper's "
         "choice, which violates Theorem 5.1's A_refᵀM + M A_ref ≤ 0: largest eigenvalue "
         f"{mech['(46), M = 1_12']['margin']:+.2f}); M = P flies `scenarios/paper_cart_theorem.toml` (M = P of (40), "
         f"largest eigenvalue {mech['(46), M = P']['margin']:+.2f}). A run *left C* when h ≤ 0 at some logged "
         "sample (a crash through h ≤ 0 included, D-27); intervals are Wilson 95 %. "
         f"The {flights} campaign flights took {flight_s / 60:.1f} min of computing in all (the sum of "
         f"their own wall_s, here, on {os.cpu_count()} cores shared with other work), about "
         f"{flight_s / 60 / (os.cpu_count() or 1):.1f} min of wall time on one worker per core; the run "
         f"that wrote this page took {wall / 60:.1f} min (a rerun flies only the campaign runs not yet in "
         "`runs/barrier-study/`).",
         "",
         "## Leaving the constraint set and crashing, per cell",
         "",
         f"![share of draws that left C]({rel(figs[0])})",
         "",
         f"![share of draws that crashed]({rel(figs[1])})",
         "",
         f"![h_min]({rel(figs[2])})",
         "",
         *grid_table(grid),
         "",
         "## (46) against (47) on the same draws",
         "",
         *paired_table(grid),
         "",
         "## Sampling against the law",
         "",
         "The smallest h_max of the grid at which the nominal scenario (no draw) flown by (46) at 1000 Hz "
         "keeps h > 0 with M = 1₁₂: " + ", ".join(f"h_max = {h:g}: h_min {_f(hm)}{'' if ok else ' (crashed)'}"
                                                  for h, hm, ok in tried)
         + f" → **h_max = {h_star:g}**. There, the same draws at three controller rates (plant at "
         f"{RATE_PLANT_HZ:g} Hz in all three):",
         "",
         "| rate (Hz) | law | left C | crashed | h_min p5 / p50 / p95 |",
         "|---|---|---|---|---|",
         *[f"| {r:g} | {LAW_LABEL[law]} | {_share_text(s['left'], s['n'], s['left_ci'])} | "
           f"{_share_text(s['crashed'], s['n'], s['crashed_ci'])} | {_f(s['h_min']['p5'])} / "
           f"{_f(s['h_min']['p50'])} / {_f(s['h_min']['p95'])} |"
           for r in RATES_HZ for law, s in rates[r].items() if law in STUDY_LAWS],
         "",
         f"## A {HOVER_S:g} s hover: does (47) drift?",
         "",
         f"![hover]({rel(figs[3])})",
         "",
         "| law | ‖ΔΘ‖ first 30 s | ‖ΔΘ‖ last 30 s | ‖ΔΘ‖ max | slope (per 100 s) | ‖r − r_ref‖ first / last 30 s (m) | h_min |",
         "|---|---|---|---|---|---|---|",
         *[f"| {LAW_LABEL[law]} | {r['dtheta']['first']:.4f} | {r['dtheta']['last']:.4f} | {r['dtheta']['max']:.4f} | "
           f"{r['dtheta']['slope_per_100s']:+.2e} | {r['pos']['first']:.4f} / {r['pos']['last']:.4f} | "
           f"{_f(r['metrics']['h_min'], '.2f')} |" for law, r in hover.items()],
         "",
         f"## Why (46) leaves C with M = 1₁₂ at h_max = {MECHANISM_H_MAX:g}",
         "",
         "gain = |η| / ((1 + V) |eᵀPB|) with η = eᵀ(P + V M)B (44): how much faster (46) adapts than (47) "
         "would for the same e and Φ (1 at V = 0, → |eᵀMB| / |eᵀPB| as V grows). 'premise acts' is the "
         "share of samples with eᵀ(A_refᵀM + M A_ref)e > 0, the term of dV/dt the premise excludes "
         "(D-4); 'near' restricts it to V > 1.",
         "",
         "| flight | completed | left C at (s) | max eᵀMe | max ‖ΔΘ‖² | V max | gain p50 / p99 / max | premise acts (all / near) | h ≤ 0 for (s) | ‖ΔΘ‖² frozen last |",
         "|---|---|---|---|---|---|---|---|---|---|",
         *[f"| {k} | {_ending(r)} | "
           f"{_f(r['t_leave'], '.2f')} | {r['eMe_max']:.3g} | {r['dtheta2_max']:.3g} | {r['V_max']:.3g} | "
           f"{_f(r['gain']['p50'], '.2f')} / {_f(r['gain']['p99'], '.2f')} / {_f(r['gain']['max'], '.3g')} | "
           f"{100 * r['premise_active']:.0f} % / {_f(None if r['premise_active_near'] is None else 100 * r['premise_active_near'], '.0f')} % | "
           f"{r['outside_s']:.2f} | {_f(r['frozen_dtheta2_last'])} |" for k, r in mech.items()],
         "",
         "## What D-19's translational adaptation does in the mission",
         "",
         "w = −Θ̂ᵀΦ replayed from the nominal (47) flight (the structured RK4 of the controller, off-block "
         f"increments masked; the replayed ‖ΔΘ‖ is within {share['replay_err']:.2g} of the logged one, whose "
         f"maximum is {share['dtheta_logged_max']:.3f}). RMS over the flight, and with the rope taut; the cart's "
         f"pull over m has RMS {_f(share['pull_rms'])} m/s² while taut.",
         "",
         "| axis | RMS w | RMS w, rope taut | RMS K_P e + K_D ė | w / feedback |",
         "|---|---|---|---|---|",
         *[f"| {a} | {s['w_rms']:.3g} | {_f(s['w_rms_taut'])} | {s['feedback_rms']:.3g} | {_f(s['ratio'])} |"
           for a, s in share["axes"].items()],
         "",
         "## Conclusion",
         "",
         *conclusion(grid, rates, h_star, hover),
         "",
    ]
    path.write_text("\n".join(L))
    return [path, *figs]


# ----------------------------------------------------------------------------- main

def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=N_DEFAULT, help=f"draws per cell (default {N_DEFAULT})")
    ap.add_argument("--runs", default="runs/barrier-study", help="campaign directories (a rerun resumes)")
    ap.add_argument("--page", default="docs/barrier-study.md", help="the page written")
    ap.add_argument("--figures", default="docs/barrier-study", help="directory of its figures")
    ap.add_argument("--workers", type=int, default=None, help="Dask workers (default: one per core)")
    a = ap.parse_args(argv)
    from dask.distributed import Client, LocalCluster

    t0 = time.perf_counter()
    runs = Path(a.runs)
    h_star, tried = smallest_h_max_holding(RATES_HZ[-1])
    grid_c, rate_c = grid_cells(runs), rate_cells(runs, h_star)
    with LocalCluster(n_workers=a.workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        fly_cells(list(grid_c.values()) + list(rate_c.values()), a.n, client)
    dirs = {k: c[0] for k, c in grid_c.items()}
    rate_dirs = {k: c[0] for k, c in rate_c.items()}
    grid = {k: cell_numbers(d) for k, d in dirs.items()}
    rates = {r: cell_numbers(d) for r, d in rate_dirs.items()}
    _log("barrier study: hover, mechanism, w share")
    hover, mech, share = run_hover(), mechanism(), w_share()
    written = write_page(Path(a.page), Path(a.figures), a.n, grid, rates, h_star, tried, hover, mech, share,
                         time.perf_counter() - t0)
    _log("barrier study: wrote " + ", ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
