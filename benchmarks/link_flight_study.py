"""README flights over each autopilot link, side by side: MAVLink, PX4 uXRCE-DDS at PX4's stock rates,
and uXRCE-DDS with the state topics at the loop's rate.

Measured (``make bench-link-flights``, written into BENCHMARKS.md between the link-flights markers):
N README flights per link, one after another on an otherwise idle machine, each as two processes
(``tiltmrac sitl scenarios/paper_cart.toml`` and ``tiltmrac fly configs/fly_sitl.toml``: 30 s of the
mission through the rope's jerk at ~10.1 s, then the landing) on fresh loopback ports, a fresh DDS
domain and a pty link in a temporary directory:

- ``mavlink``: the virtual autopilot over MAVLink 2 (UDP), ATTITUDE at 150 Hz;
- ``px4-dds``: ``sitl --autopilot px4-dds`` (PX4 1.17's topics, its stock 100 Hz cap on /fmu/out) and
  ``fly`` with ``[autopilot] link = "px4-dds"``;
- ``px4-dds@150``: the same with ``sitl --state-rate-hz 150``, a firmware built with ``rate_limit: 150.``
  on its attitude, rate and odometry topics (docs/px4-dds.md).

Per flight: completed or why not (flight_load_study.row), the loop's rate, jitter and compute p50 /
p99, the command latency p50 (cycle start to the thrusts leaving), the cycles synchronized to the
autopilot's attitude, and the position error's L2 over the flown rows beside ``tiltmrac simulate``'s.
Per link: the completion rate with its Wilson 95 % interval.

    .venv/bin/python benchmarks/link_flight_study.py --n 4          # ~10 min
    .venv/bin/python benchmarks/link_flight_study.py --n 4 --loads 0 2   # and each with stress-ng --cpu 2
    .venv/bin/python benchmarks/link_flight_study.py --n 1 --links px4-dds@150 --no-write

Nothing here runs in the test suite.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
import zlib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from flight_load_study import CONFIG, FLY_TIMEOUT_S, SCENARIO, SITL_S, free_port, row, start_load, stress_ng, tiltmrac, wilson  # noqa: E402
from machine import cpu_name, write_section  # noqa: E402

BEGIN, END = "<!-- link-flights:begin -->", "<!-- link-flights:end -->"
#: link name -> (sitl's autopilot arguments, fly's --set overrides) beyond the ports, domain and pty
LINKS = {
    "mavlink": ([], []),
    "px4-dds": (["--autopilot", "px4-dds"], ['autopilot.link="px4-dds"']),
    "px4-dds@150": (["--autopilot", "px4-dds", "--state-rate-hz", "150"], ['autopilot.link="px4-dds"']),
}


def fly_once(work: Path, link: str, domain: int, cpus: int = 0, stress: str | None = None) -> dict:
    """One README flight over ``link`` (a key of LINKS) with ``cpus`` cores of stress-ng (the path
    ``stress``) busy throughout; the study's row."""
    ap, mc, pty = free_port(), free_port(), str(work / "servos")
    load = start_load(stress, cpus)
    sitl_args, fly_sets = LINKS[link]
    if not sitl_args:
        sitl_args = ["--autopilot", f"udpout:127.0.0.1:{ap}"]
    else:
        sitl_args = [*sitl_args, "--dds-domain", str(domain)]
        fly_sets = [*fly_sets, f"autopilot.dds_domain={domain}"]
    sitl = subprocess.Popen(tiltmrac("sitl", SCENARIO, "--duration", str(SITL_S), *sitl_args,
                                     "--mocap", f"udpout:127.0.0.1:{mc}", "--servo-link", pty),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sitl.stdout.readline()                                        # "sitl: servos on ..."
        sets = [f'autopilot.url="udpin:127.0.0.1:{ap}"', f'mocap.url="udpin:127.0.0.1:{mc}"',
                f'servos.port="{pty}"', *fly_sets]
        fly = subprocess.run(tiltmrac("fly", CONFIG, "--out", str(work / "flight"),
                                      *[a for s in sets for a in ("--set", s)]),
                             capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
        out, _ = sitl.communicate(timeout=SITL_S + 60)
    except subprocess.TimeoutExpired:
        sitl.kill()
        return {"completed": False, "cause": "timeout"}
    finally:
        for p in (sitl, load):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    return {**row(work / "flight", fly, out), **log_figures(work / "flight")}


def log_figures(flight: Path) -> dict:
    """Compute p50 / p99 (ms), command latency p50 (ms), synchronized cycles and pos_err_L2 of a run."""
    from tiltmrac.runtime.core.logio import read_run

    if not (flight / "run.json").exists():
        return {}
    loop = json.loads((flight / "run.json").read_text()).get("summary", {}).get("loop", {})
    metrics = json.loads((flight / "metrics.json").read_text()) if (flight / "metrics.json").exists() else {}
    events = [json.loads(x) for x in (flight / "events.jsonl").read_text().splitlines()]
    timing = next((e for e in events if e["kind"] == "loop_timing"), {})
    log, _ = read_run(flight)
    c = {**log.columns, **log.extra}
    latency = c["command_latency_s"][c["mode"] == 2]
    return {"compute_p50_ms": 1e3 * loop.get("compute_p50_s", np.nan), "compute_p99_ms": 1e3 * loop.get("compute_p99_s", np.nan),
            "latency_p50_ms": 1e3 * float(np.nanmedian(latency)) if latency.size else None,
            "synced": timing.get("synced_cycles"), "cycles": timing.get("cycles"),
            "pos_err_L2": metrics.get("pos_err_L2")}


def simulated_pos_err_L2() -> float:
    """pos_err_L2 of ``tiltmrac simulate`` of the README mission (the same scenario, law crmrac)."""
    from tiltmrac.runtime.core.metrics import metrics
    from tiltmrac.runtime.mission.scenario import load
    from tiltmrac.runtime.params import ParameterWarning
    from tiltmrac.runtime.sim.flight import fly

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ParameterWarning)
        return float(metrics(fly(load(SCENARIO), "crmrac"), 10.0)["pos_err_L2"])


def section(rows: dict, sim_L2: float, load_start: float, load_end: float) -> str:
    """The Markdown section (markers included) of the study's rows {link: [row, ...]}."""
    def f(v, fmt="{:.2f}"):
        return "n/a" if v is None or (isinstance(v, float) and not np.isfinite(v)) else fmt.format(v)
    lines = [BEGIN, "## README flights over each autopilot link (`benchmarks/link_flight_study.py`)", "",
             f"Machine: {cpu_name()}, {os.cpu_count()} cores; load average {load_start:.2f} at the start, "
             f"{load_end:.2f} at the end. Each flight: the README's `sitl` + `fly` (30 s of the mission through "
             "the rope's jerk, then the landing), one after another; `mavlink` with ATTITUDE at 150 Hz, "
             "`px4-dds` with PX4 1.17's stock 100 Hz on its state topics, `px4-dds@150` with them at the "
             "loop's rate; `+ stress-ng --cpu N`: N cores of stress-ng (Debian's) busy for the whole flight. "
             f"`tiltmrac simulate` of the mission: pos_err_L2 {sim_L2:.4f} m s^½.", "",
             "| link | flights | completed | rate (Wilson 95 %) |", "|---|---|---|---|"]
    for link, rs in rows.items():
        k = sum(r["completed"] for r in rs)
        lo, hi = wilson(k, len(rs))
        lines.append(f"| {link} | {len(rs)} | {k} | {k / len(rs):.0%} ({lo:.0%}-{hi:.0%}) |")
    lines += ["", "| link | # | outcome | loop Hz | jitter p50 / p99 ms | compute p50 / p99 ms | command latency "
              "p50 ms | synchronized cycles | pos_err_L2 (m s^½) |", "|---|---|---|---|---|---|---|---|---|"]
    for link, rs in rows.items():
        for i, r in enumerate(rs, 1):
            sync = f"{r['synced']} / {r['cycles']}" if r.get("cycles") else "n/a"
            lines.append(f"| {link} | {i} | {'completed' if r['completed'] else r['cause']} "
                         f"| {f(r.get('rate_hz'), '{:.2f}')} | {f(r.get('jitter_p50_ms'), '{:.3f}')} / "
                         f"{f(r.get('jitter_p99_ms'))} | {f(r.get('compute_p50_ms'))} / {f(r.get('compute_p99_ms'))} "
                         f"| {f(r.get('latency_p50_ms'))} | {sync} "
                         f"| {f(r.get('pos_err_L2'), '{:.4f}') if r['completed'] else 'n/a'} |")
    lines += ["", END]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=4, help="flights per link (default 4)")
    ap.add_argument("--links", nargs="+", default=list(LINKS), choices=list(LINKS), help="links to fly (default all)")
    ap.add_argument("--loads", type=int, nargs="+", default=[0], help="stress-ng --cpu values per link (default 0)")
    ap.add_argument("--no-write", action="store_true", help="print the section instead of writing BENCHMARKS.md")
    args = ap.parse_args(argv)
    stress = stress_ng() if any(args.loads) else None
    load_start = os.getloadavg()[0]
    sim_L2 = simulated_pos_err_L2()
    rows: dict = {}
    with tempfile.TemporaryDirectory(prefix="link-flights-") as tmp:
        for link in args.links:
            for cpus in args.loads:
                name = link + (f" + stress-ng --cpu {cpus}" if cpus else "")
                rows[name] = []
                for i in range(args.n):
                    work = Path(tmp) / f"{link}-{cpus}-{i}"
                    work.mkdir()
                    domain = 100 + zlib.crc32(str(work).encode()) % 100       # its own DDS domain (0..232)
                    t0 = time.monotonic()
                    r = fly_once(work, link, domain, cpus, stress)
                    rows[name].append(r)
                    print(f"{name} flight {i + 1}/{args.n}: {'completed' if r['completed'] else r['cause']} "
                          f"({time.monotonic() - t0:.0f} s)", flush=True)
    text = section(rows, sim_L2, load_start, os.getloadavg()[0])
    if not args.no_write:
        write_section(text, BEGIN, END)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
