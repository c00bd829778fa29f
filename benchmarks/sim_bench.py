"""Speed of the flight simulation beside RotorPy's, written into BENCHMARKS.md.

Measured side by side in one run on this machine (never as a timed test):

  * tiltmrac: the 30 s paper scenario `scenarios/paper_cart.toml` flown with law `crmrac`, through
    `tiltmrac.runtime.sim.flight.fly(load(path), "crmrac")` -- the plant at the scenario's
    `plant.rate_hz` (fixed-step RK4), the controller at `controller.rate_hz`. `load` is not timed;
    `time.perf_counter` around `fly` is, best of 5 (fly's own `wall_s` is reported beside it);
  * RotorPy (the PyPI package `rotorpy`, in the benchmark environment `.venv-bench`, see
    benchmarks/bench.mk): 30 s of its default quadrotor (Crazyflie) with its default controller
    (SE3Control) on its README trajectory, at sim_rate 100 Hz and 500 Hz, best of 3 each, by
    benchmarks/rotorpy_run.py in a subprocess (construction and imports not timed).

Real-time factor RTF = simulated seconds / wall seconds (best run); the ratio is tiltmrac's RTF over
RotorPy's. Target of the issue: the 30 s paper scenario, plant >= 1 kHz and controller 150 Hz, in at
most 0.5 s of wall time (RTF >= 60).

Beside it, per law (crmrac, emod, pd; best of 5 each): the perf_counter wall and `log.wall_s` (fly's own,
the step loop alone), and a control step's cost, log.wall_s / steps (one controller step, sensors, log row
and `substeps` plant RK4 steps). A plant step's cost is measured twice: `kernels.Flight.hold` (the plant
alone, batches of 120 RK4 steps from the trim state, no controller) and, inside the flight, as the slope
of crmrac's best log.wall_s at plant.rate_hz 1200, 2400, 4800 and 9600 against the plant steps flown
(least squares; the intercept is the rest of a control step).

The tiltmrac half runs first (the 1-min load average at the start describes its conditions; RotorPy's
90 s then load one core by themselves). A start load above LOAD_MAX (1.5 on this 2-core machine) is
flagged in the section: rerun on a quiet machine.

If the tiltmrac simulator cannot be imported (or the scenario file is missing), the script says
"tiltmrac simulator not available: <error>", writes the RotorPy half and exits 0; a flight that
raises is reported and the script exits 1.

Usage: .venv/bin/python benchmarks/sim_bench.py [--rotorpy-python PY] [--quick] [--no-write]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

from machine import cpu_name, write_section  # noqa: E402  (benchmarks/ is on sys.path when run as a script)

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "BENCHMARKS.md"
BEGIN, END = "<!-- sim-bench:begin -->", "<!-- sim-bench:end -->"
COMMAND = "make bench-sim"
SCENARIO = "scenarios/paper_cart.toml"
LAW = "crmrac"
ROTORPY_RUN = ROOT / "benchmarks" / "rotorpy_run.py"
ROTORPY_RATES = (100, 500)          # Hz, RotorPy sim_rate
T_FINAL = 30.0                      # s, RotorPy's simulated time
TARGET_WALL_S = 0.5                 # s, the 30 s paper scenario
TARGET_PLANT_HZ, TARGET_CTRL_HZ = 1000.0, 150.0
LAWS = ("crmrac", "emod", "pd")     # per-law wall times
HOLD_BATCH, HOLD_BATCHES = 120, 50  # plant steps per Flight.hold batch (0.1 s at 1.2 kHz), batches
FIT_MULTIPLES = (1, 2, 4, 8)        # plant rates (x the scenario's) of the in-flight plant-step fit
LOAD_MAX = 1.5                      # 1-min load average above which the numbers are flagged

log = lambda *a: print(*a, file=sys.stderr, flush=True)  # noqa: E731


# ---------------------------------------------------------------------------- RotorPy
def default_rotorpy_python() -> str:
    """The benchmark environment's interpreter if it exists, else this one."""
    bench = ROOT / ".venv-bench" / "bin" / "python"
    return str(bench) if bench.exists() else sys.executable


def rotorpy(python: str, repeats: int) -> dict:
    """Run benchmarks/rotorpy_run.py under `python`; its JSON (wall times in s)."""
    cmd = [python, str(ROTORPY_RUN), "--t-final", str(T_FINAL), "--repeats", str(repeats),
           "--rates", *map(str, ROTORPY_RATES)]
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(cmd, cwd=ROOT, env=env, check=True, stdout=subprocess.PIPE, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


# ---------------------------------------------------------------------------- tiltmrac
def scenario_rates(path: Path) -> dict:
    """duration_s (s), plant_hz and ctrl_hz (Hz) as the scenario file states them."""
    d = tomllib.loads(path.read_text())
    return {"duration_s": float(d["duration_s"]), "plant_hz": float(d["plant"]["rate_hz"]),
            "ctrl_hz": float(d["controller"]["rate_hz"])}


def load_tiltmrac():
    """(fly, scenario) of the tiltmrac simulator; raises when it is not available."""
    from tiltmrac.runtime.mission.scenario import load
    from tiltmrac.runtime.sim.flight import fly
    path = ROOT / SCENARIO
    if not path.exists():
        raise FileNotFoundError(f"{SCENARIO} does not exist")
    return fly, load(str(path))


def fly_once(fly, sc, law: str = LAW) -> dict:
    """One timed flight: wall_s (s, perf_counter around fly), fly_wall_s (s, the log's), rows of the log."""
    t0 = time.perf_counter()
    flog = fly(sc, law)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "fly_wall_s": float(flog.wall_s), "rows": len(flog.columns["t"]),
            "failure": getattr(flog, "failure", None)}


def law_runs(fly, sc, law: str, repeats: int) -> dict:
    """Best of `repeats` flights of one law: wall_s, fly_wall_s (s, each its own minimum), medians, steps."""
    runs = [fly_once(fly, sc, law) for _ in range(repeats)]
    return {"law": law, "runs": runs, "wall_s": min(r["wall_s"] for r in runs),
            "median_s": statistics.median(r["wall_s"] for r in runs),
            "fly_wall_s": min(r["fly_wall_s"] for r in runs),
            "fly_median_s": statistics.median(r["fly_wall_s"] for r in runs),
            "steps": runs[0]["rows"], "failure": runs[0]["failure"]}


def plant_step_hold(sc) -> dict:
    """The plant alone: Flight.hold over HOLD_BATCH RK4 steps at trim thrust, from the same trim state each
    batch; per plant step (s): min and median over HOLD_BATCHES batches."""
    import warnings

    import numpy as np

    from tiltmrac import kernels
    from tiltmrac.runtime.sim import flight as F
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        params = sc.controller_params(LAW)
    fl = kernels.Flight(F.sim_config(sc, params["g"]), params, F.reference_rows(sc, 2, params["dt"]))
    y0 = fl.state
    T_trim, goal = np.full(4, sc.vehicle["mass"] * params["g"] / 4.0), np.zeros(4)
    per = []
    for _ in range(HOLD_BATCHES + 1):           # the first batch warms up and is dropped
        fl.set_state(**y0)
        t0 = time.perf_counter()
        fl.hold(T_trim, goal, HOLD_BATCH)
        per.append((time.perf_counter() - t0) / HOLD_BATCH)
    per = per[1:]
    return {"min_s": min(per), "median_s": statistics.median(per)}


def plant_step_in_flight(fly, sc, base: dict, repeats: int) -> dict:
    """LAW at FIT_MULTIPLES x the plant rate: least squares of the best log.wall_s (s) against the plant steps,
    wall = steps (substeps * plant step + rest); per_step_s and rest_s (s per control step)."""
    import numpy as np

    from tiltmrac.runtime.mission.scenario import load
    hz0, walls, subs = float(sc.plant["rate_hz"]), [base["fly_wall_s"]], [sc.substeps]
    for k in FIT_MULTIPLES[1:]:
        sck = load(str(ROOT / SCENARIO), [f"plant.rate_hz={k * hz0:g}"])
        walls.append(law_runs(fly, sck, LAW, repeats)["fly_wall_s"])
        subs.append(sck.substeps)
    A = np.c_[np.asarray(subs, dtype=float), np.ones(len(subs))] * base["steps"]
    (per_step, rest), *_ = np.linalg.lstsq(A, np.asarray(walls), rcond=None)
    return {"rates_hz": [k * hz0 for k in FIT_MULTIPLES], "fly_wall_s": walls, "per_step_s": float(per_step),
            "rest_s": float(rest)}


def tiltmrac(repeats: int) -> dict:
    """Best of `repeats` flights of the paper scenario per law, the plant step's cost, or {"unavailable": why} /
    {"error": why}."""
    try:
        fly, sc = load_tiltmrac()
    except Exception as exc:  # noqa: BLE001  (any failure to import or load means "not there yet")
        return {"unavailable": f"{type(exc).__name__}: {exc}"}
    rates = scenario_rates(ROOT / SCENARIO)
    rates.update(plant_hz=float(sc.plant["rate_hz"]), ctrl_hz=float(sc.controller["rate_hz"]),
                 substeps=int(sc.substeps))
    try:
        laws = {law: law_runs(fly, sc, law, repeats) for law in LAWS}
        plant = {"hold": plant_step_hold(sc), "flight": plant_step_in_flight(fly, sc, laws[LAW], repeats)}
    except Exception as exc:  # noqa: BLE001
        return {"error": f"{type(exc).__name__}: {exc}", **rates}
    main_law = laws[LAW]
    best = min(main_law["runs"], key=lambda r: r["wall_s"])
    return {**rates, "runs": main_law["runs"], "best": best, "wall_s": best["wall_s"],
            "median_s": main_law["median_s"], "simulated_s": best["rows"] / rates["ctrl_hz"],
            "laws": laws, "plant": plant}


# ---------------------------------------------------------------------------- report
def rtf(simulated_s: float, wall_s: float) -> float:
    """Real-time factor: simulated seconds per wall second."""
    return simulated_s / wall_s


def target_met(t: dict) -> bool:
    """The issue's target: plant >= 1 kHz, controller 150 Hz, 30 s in <= 0.5 s wall."""
    return (t["plant_hz"] >= TARGET_PLANT_HZ and t["ctrl_hz"] == TARGET_CTRL_HZ
            and t["simulated_s"] >= 30.0 - 1e-9 and t["wall_s"] <= TARGET_WALL_S)


def tiltmrac_row(t: dict) -> str:
    """Table row of the tiltmrac flight (or why there is none)."""
    name = f"tiltmrac, `{SCENARIO}`, law `{LAW}`"
    if "unavailable" in t or "error" in t:
        why = t.get("unavailable") or t["error"]
        label = "not available" if "unavailable" in t else "failed"
        return f"| {name} | – | – | – | {label}: `{why}` | – | – | – |"
    return (f"| {name} | {t['plant_hz']:g} Hz, fixed-step RK4 | {t['ctrl_hz']:g} Hz | {t['simulated_s']:.2f} | "
            f"{t['wall_s']:.3f} | {t['median_s']:.3f} | {rtf(t['simulated_s'], t['wall_s']):.1f} | 1 |")


def rotorpy_row(r: dict, t: dict, version: str) -> str:
    """Table row of one RotorPy rate, with tiltmrac's RTF over this one."""
    best, med = min(r["wall_s"]), statistics.median(r["wall_s"])
    rp = rtf(r["simulated_s"], best)
    ratio = f"{rtf(t['simulated_s'], t['wall_s']) / rp:.0f}" if "wall_s" in t else "–"
    hz = r["sim_rate_hz"]
    return (f"| RotorPy {version}, Crazyflie, `SE3Control` | {hz} Hz steps, `solve_ivp` RK45 (adaptive) in each "
            f"| {hz} Hz | {r['simulated_s']:.2f} | {best:.3f} | {med:.3f} | {rp:.2f} | {ratio} |")


def verdict(t: dict) -> str:
    """The line saying whether the 0.5 s target is met."""
    if "unavailable" in t:
        return f"- 30 s paper scenario in ≤ {TARGET_WALL_S} s (RTF ≥ 60): **not measured** (tiltmrac simulator not available)."
    if "error" in t:
        return f"- 30 s paper scenario in ≤ {TARGET_WALL_S} s (RTF ≥ 60): **not measured** (the flight failed)."
    ok = target_met(t)
    return (f"- 30 s paper scenario, plant {t['plant_hz']:g} Hz (≥ 1 kHz), controller {t['ctrl_hz']:g} Hz, in ≤ "
            f"{TARGET_WALL_S} s wall (RTF ≥ 60): " + ("met" if ok else "**not met**") +
            f" ({t['wall_s']:.3f} s, RTF {rtf(t['simulated_s'], t['wall_s']):.1f}).")


def law_section(t: dict) -> list[str]:
    """Per-law wall times, a control step's and a plant step's cost (lines of the section)."""
    n_sub, hz = t["substeps"], t["plant_hz"]
    L = ["", f"Per law, best of {len(t['laws'][LAW]['runs'])} flights each of the same {t['duration_s']:g} s "
             f"(`perf_counter` around `fly`; `log.wall_s`: fly's own timer around the step loop). A control step "
             f"= `log.wall_s` / steps: one `tr_controller_step`, the sensors, the log row and {n_sub} plant RK4 "
             "steps.", "",
         "| law | steps | wall, best (s) | wall, median (s) | `log.wall_s`, best (s) | `log.wall_s`, median (s) | "
         "RTF (`log.wall_s`) | control step (µs) |",
         "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for law, r in t["laws"].items():
        sim = r["steps"] / t["ctrl_hz"]
        L.append(f"| `{law}` | {r['steps']} | {r['wall_s']:.3f} | {r['median_s']:.3f} | {r['fly_wall_s']:.3f} | "
                 f"{r['fly_median_s']:.3f} | {rtf(sim, r['fly_wall_s']):.0f} | "
                 f"{r['fly_wall_s'] / r['steps'] * 1e6:.1f} |"
                 + ("" if r["failure"] is None else f" stopped: {r['failure']}"))
    hold, fl = t["plant"]["hold"], t["plant"]["flight"]
    base = t["laws"][LAW]
    ctrl_us = base["fly_wall_s"] / base["steps"] * 1e6
    L += ["",
          f"- A plant step ({hz:g} Hz RK4: four evaluations of the Kane plant's generated `tr_plant_dynamics`, a 6×6 "
          f"Cholesky solve each, rope and cart): **{hold['median_s'] * 1e6:.2f} µs** median, "
          f"{hold['min_s'] * 1e6:.2f} µs best, on the plant alone (`kernels.Flight.hold`, {HOLD_BATCHES} batches of "
          f"{HOLD_BATCH} steps from the trim state); inside the flight **{fl['per_step_s'] * 1e6:.2f} µs**: the slope "
          f"of `{LAW}`'s best `log.wall_s` over plant rates {', '.join(f'{r:g}' for r in fl['rates_hz'])} Hz "
          f"({', '.join(f'{w:.3f}' for w in fl['fly_wall_s'])} s) against the plant steps flown, whose intercept "
          f"leaves {fl['rest_s'] * 1e6:.1f} µs per control step for the rest.",
          f"- A control step of `{LAW}` costs {ctrl_us:.1f} µs at {hz:g} Hz: {n_sub} plant steps ≈ "
          f"{n_sub * fl['per_step_s'] * 1e6:.1f} µs and ≈ {fl['rest_s'] * 1e6:.1f} µs for the controller step "
          "(`tr_controller_step`, see the control-step section above), the sensors, the log row and fly's chunk "
          f"loop; the plant is {n_sub * fl['per_step_s'] * 1e6 / ctrl_us * 100:.0f} % of the flight "
          f"({base['steps'] * n_sub} plant steps in {t['duration_s']:g} s)."]
    return L


def render(t: dict, rp: dict, machine: str, repeats: tuple[int, int], load_flag: float | None = None) -> str:
    """The BENCHMARKS.md section, markers included."""
    L = [BEGIN, "## The flight simulation beside RotorPy", "",
         f"Measured by `benchmarks/sim_bench.py` (`{COMMAND}`) in one run, the tiltmrac half first: tiltmrac flies `{SCENARIO}` "
         f"(law `{LAW}`) through `fly`, best of {repeats[0]} (`time.perf_counter` around `fly`; `load` not timed); "
         f"RotorPy {rp['rotorpy_version']} (PyPI, in `.venv-bench`, exact pins in "
         "`benchmarks/requirements-rotorpy.txt`) flies its README example without wind "
         "(`Multirotor(crazyflie_params.quad_params)`, `SE3Control`, `TwoDLissajous`, default IMU and mocap, "
         f"`use_mocap=False`, no plots) for {T_FINAL:g} s, best of {repeats[1]} per rate, in a subprocess "
         "(`benchmarks/rotorpy_run.py`; only `Environment.run` timed). RotorPy updates the controller at every "
         "step of `sim_rate`. RTF = simulated s / wall s of the best run; ratio = tiltmrac's RTF / the row's RTF.", "",
         f"Machine: {machine}.", "",
         "| simulator | plant | controller | simulated (s) | wall, best (s) | wall, median (s) | RTF | tiltmrac RTF ÷ RTF |",
         "|---|---|---:|---:|---:|---:|---:|---:|", tiltmrac_row(t)]
    L += [rotorpy_row(r, t, rp["rotorpy_version"]) for r in rp["runs"]]
    L += ["", verdict(t)]
    if "best" in t:
        mine = rtf(t["simulated_s"], t["wall_s"])
        side = "; ".join(f"RotorPy at {r['sim_rate_hz']} Hz {rtf(r['simulated_s'], min(r['wall_s'])):.2f}, "
                         f"{mine / rtf(r['simulated_s'], min(r['wall_s'])):.0f}× slower than tiltmrac"
                         for r in rp["runs"])
        L.append(f"- Real-time factors side by side: tiltmrac {mine:.0f} (1.2 kHz RK4 plant, 150 Hz controller); {side}.")
        L.append(f"- `fly`'s own `wall_s` of the best run: {t['best']['fly_wall_s']:.3f} s (the step loop; the rest "
                 f"of the {t['wall_s']:.3f} s is building the scenario's parameters, the reference rows and the "
                 "simulator).")
        if t["best"]["failure"] or t["simulated_s"] < t["duration_s"] - 1e-9:
            L.append(f"- The flight stopped early: {t['simulated_s']:.2f} of {t['duration_s']:g} s "
                     f"(failure: {t['best']['failure']}).")
        L += law_section(t)
    if load_flag:
        L.append(f"- **Measured on a busy machine** (1-min load average {load_flag:.2f} > {LOAD_MAX:g} at the start): "
                 "rerun on a quiet one.")
    L.append(END)
    return "\n".join(L) + "\n"


def machine_line(load_start: float, load_mid: float, rp: dict) -> str:
    """Cores, CPU, kernel, load average at start, between the halves and at the end, interpreters and
    NumPy/SciPy of both sides."""
    import numpy
    import scipy
    virt = " (virtual machine)" if " hypervisor" in Path("/proc/cpuinfo").read_text() else ""
    return (f"{os.cpu_count()} cores, {cpu_name()}{virt}, Linux {platform.release()}, 1-min load average "
            f"{load_start:.2f} at the start (tiltmrac half first), {load_mid:.2f} before the RotorPy half and "
            f"{os.getloadavg()[0]:.2f} at the end; tiltmrac: Python "
            f"{platform.python_version()}, NumPy {numpy.__version__}, SciPy {scipy.__version__}; RotorPy: Python "
            f"{rp['python']}, NumPy {rp['numpy']}, SciPy {rp['scipy']}")


def write(section: str) -> None:
    """Replace the marked section of BENCHMARKS.md, or append it."""
    write_section(section, BEGIN, END, BENCH)


# ---------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rotorpy-python", default=default_rotorpy_python(),
                    help="interpreter with rotorpy installed (default .venv-bench/bin/python)")
    ap.add_argument("--quick", action="store_true", help="one run of each (a smoke run)")
    ap.add_argument("--no-write", action="store_true", help="print the section, leave BENCHMARKS.md alone")
    args = ap.parse_args(argv)
    repeats = (1, 1) if args.quick else (5, 3)
    load_start = os.getloadavg()[0]
    if load_start > LOAD_MAX:
        log(f"warning: 1-min load average {load_start:.2f} > {LOAD_MAX:g}: the machine is busy, the numbers "
            "will be flagged; rerun when it is quiet")

    log(f"tiltmrac: {repeats[0]} flights of {SCENARIO} per law {', '.join(LAWS)}, plant step ...")
    t = tiltmrac(repeats[0])
    if "unavailable" in t:
        log(f"tiltmrac simulator not available: {t['unavailable']}")
    elif "error" in t:
        log(f"tiltmrac flight failed: {t['error']}")
    load_mid = os.getloadavg()[0]
    log(f"RotorPy ({args.rotorpy_python}) ...")
    rp = rotorpy(args.rotorpy_python, repeats[1])

    section = render(t, rp, machine_line(load_start, load_mid, rp), repeats,
                     load_start if load_start > LOAD_MAX else None)
    print(section)
    if not args.no_write:
        write(section)
        log(f"wrote the sim-bench section of {BENCH}")
    return 1 if "error" in t else 0


if __name__ == "__main__":
    sys.exit(main())
