"""Nominal README flights under CPU load: completion rates with no load, one and two cores of stress-ng.

Measured (``make bench-flight-load``, written into BENCHMARKS.md between the flight-load
markers): N flights per load of the README's Flying section as written (``tiltmrac sitl
scenarios/paper_cart.toml`` and ``tiltmrac fly configs/fly_sitl.toml``: 30 s of the mission
through the rope's jerk at ~10.1 s, then the landing; sitl runs SITL_S = 60 s, not 40), each as two
processes on fresh loopback ports and a pty link in a temporary directory, with
``stress-ng --cpu 0|1|2`` (Debian's, installed by tools/ensure-stress-ng.sh) busy for the
whole flight. Per flight: completed (fly ended ``landed`` on a measured touch-down, no
failsafe, the plant never crashed) or why not (the failsafes' causes, the end reason, the
plant's failure), the loop's jitter p50 / p99 and worst period, its overruns and skipped
periods, and the SITL plant's late wake-ups, caught-up and lost periods
(runtime/sitl/vehicle.py). Per load: the completion rate with its Wilson 95 % interval.

    .venv/bin/python benchmarks/flight_load_study.py --n 10          # the study (~35 min)
    .venv/bin/python benchmarks/flight_load_study.py --n 2 --loads 0 1 2

Nothing here runs in the test suite.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from machine import cpu_name, write_section  # noqa: E402

BEGIN, END = "<!-- flight-load:begin -->", "<!-- flight-load:end -->"
SCENARIO = str(ROOT / "scenarios" / "paper_cart.toml")
CONFIG = str(ROOT / "configs" / "fly_sitl.toml")
#: sitl's --duration (s of wall time from its start). The README's 40 s leaves 6.5 s for fly to
#: start before its 30 s mission and 3.5 s landing; under load fly's start alone took longer
#: and sitl stopped mid-landing (ATTITUDE_STALE at ~30 s in every loaded flight), which says
#: nothing about the control loop, so the study gives the vehicle 60 s.
SITL_S = 60.0
FLY_TIMEOUT_S = 120.0           # a flight that takes longer is killed and counted as failed


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stress_ng() -> str:
    """The path of stress-ng (installed if missing); raises SystemExit with the installer's message."""
    r = subprocess.run(["bash", str(ROOT / "tools" / "ensure-stress-ng.sh")], capture_output=True, text=True)
    if r.returncode != 0:
        raise SystemExit(r.stderr.strip() or "stress-ng is missing")
    return r.stdout.strip()


def tiltmrac(*args) -> list[str]:
    return [sys.executable, "-m", "tiltmrac.runtime.cli", *args]


def start_load(stress: str | None, cpus: int) -> subprocess.Popen | None:
    """``cpus`` cores of stress-ng (the path ``stress``) busy for longer than a flight; None for no load."""
    if not cpus or stress is None:
        return None
    return subprocess.Popen([stress, "--cpu", str(cpus), "--timeout", f"{int(SITL_S + 30)}s", "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def fly_once(work: Path, cpus: int, stress: str) -> dict:
    """One README flight with ``cpus`` cores of stress-ng; the row of the study (see the module docstring)."""
    ap, mc, link = free_port(), free_port(), str(work / "servos")
    load = start_load(stress, cpus)
    sitl = subprocess.Popen(tiltmrac("sitl", SCENARIO, "--duration", str(SITL_S), "--autopilot", f"udpout:127.0.0.1:{ap}",
                                     "--mocap", f"udpout:127.0.0.1:{mc}", "--servo-link", link),
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        sitl.stdout.readline()                                        # "sitl: servos on ..."
        sets = [f'autopilot.url="udpin:127.0.0.1:{ap}"', f'mocap.url="udpin:127.0.0.1:{mc}"', f'servos.port="{link}"']
        fly = subprocess.run(tiltmrac("fly", CONFIG, "--out", str(work / "flight"),
                                      *[a for s in sets for a in ("--set", s)]),
                             capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
        out, err = sitl.communicate(timeout=SITL_S + 60)
    except subprocess.TimeoutExpired:
        sitl.kill()
        return {"completed": False, "cause": "timeout"}
    finally:
        for p in (sitl, load):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    return row(work / "flight", fly, out)


def row(flight: Path, fly, sitl_out: str) -> dict:
    """The study's row of one flight from its run directory, fly's result and sitl's stdout."""
    sitl = next((json.loads(x[6:]) for x in sitl_out.splitlines() if x.startswith("sitl: {")), {})
    events = [json.loads(x) for x in (flight / "events.jsonl").read_text().splitlines()] \
        if (flight / "events.jsonl").exists() else []
    done = [e for e in events if e["kind"] == "mode" and e["new"] == "done"]
    reason = done[-1].get("reason") if done else None
    trips = [e for e in events if e["kind"] == "failsafe"]
    causes = [f"{e['cause']} at {e['t']:.1f} s" for e in trips]
    timing = next((e for e in events if e["kind"] == "loop_timing"), {})
    loop = {}
    if (flight / "run.json").exists():
        loop = json.loads((flight / "run.json").read_text()).get("summary", {}).get("loop", {})
    completed = reason == "landed" and not causes and sitl.get("failure") is None
    why = [] if completed else [*causes, *([f"plant: {sitl['failure']}"] if sitl.get("failure") else []),
                                *([f"ended: {reason}"] if reason not in (None, "landed") else []),
                                *([f"fly exit {fly.returncode}: {fly.stderr.strip().splitlines()[-1][:80]}"]
                                  if fly.returncode and fly.stderr.strip() else [])]
    st = sitl.get("timing", {})
    return {"completed": completed, "cause": ", ".join(why) or ("" if completed else "unknown"),
            "jitter_p50_ms": _ms(loop.get("jitter_p50_s")), "jitter_p99_ms": _ms(loop.get("jitter_p99_s")),
            "worst_ms": _ms(timing.get("worst_period_s")), "overruns": timing.get("overruns"),
            "skipped": timing.get("skipped_periods"), "rate_hz": loop.get("rate_hz"),
            "sitl_late": st.get("late_wakeups"), "sitl_caught_up": st.get("caught_up_periods"),
            "sitl_lost": st.get("lost_periods"), "priority": timing.get("priority")}


def _ms(s):
    return None if s is None else 1e3 * s


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials (0..1)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    c = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    m = (p + z * z / (2 * n)) / (1 + z * z / n)
    return max(0.0, m - c), min(1.0, m + c)


def section(rows: dict, load_start: float, load_end: float) -> str:
    """The Markdown section (markers included) of the study's rows {cpus: [row, ...]}."""
    def f(v, fmt="{:.2f}"):
        return "n/a" if v is None else fmt.format(v)
    lines = [BEGIN, "## Nominal flights under CPU load (`benchmarks/flight_load_study.py`)", "",
             f"Machine: {cpu_name()}, {os.cpu_count()} cores; load average {load_start:.2f} at the start, "
             f"{load_end:.2f} at the end (other work included). Each flight: the README's `sitl` + `fly` "
             "(30 s of the mission through the rope's jerk, then the landing) with `stress-ng --cpu N` busy "
             "throughout.", "",
             "| stress-ng --cpu | flights | completed | rate (Wilson 95 %) |", "|---|---|---|---|"]
    for cpus, rs in rows.items():
        k = sum(r["completed"] for r in rs)
        lo, hi = wilson(k, len(rs))
        lines.append(f"| {cpus} | {len(rs)} | {k} | {k / len(rs):.0%} ({lo:.0%}-{hi:.0%}) |")
    lines += ["", "| load | # | outcome | loop Hz | jitter p50 / p99 ms | worst period ms | overruns / skipped "
              "| sitl late / caught up / lost |", "|---|---|---|---|---|---|---|---|"]
    for cpus, rs in rows.items():
        for i, r in enumerate(rs, 1):
            lines.append(f"| {cpus} | {i} | {'completed' if r['completed'] else r['cause']} | {f(r.get('rate_hz'), '{:.1f}')} "
                         f"| {f(r.get('jitter_p50_ms'), '{:.3f}')} / {f(r.get('jitter_p99_ms'))} "
                         f"| {f(r.get('worst_ms'), '{:.1f}')} | {r.get('overruns')} / {r.get('skipped')} "
                         f"| {r.get('sitl_late')} / {r.get('sitl_caught_up')} / {r.get('sitl_lost')} |")
    prio = sorted({r.get("priority") for rs in rows.values() for r in rs if r.get("priority")})
    lines += ["", f"Loop scheduling: {', '.join(prio) or 'n/a'}.", END]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10, help="flights per load (default 10)")
    ap.add_argument("--loads", type=int, nargs="+", default=[0, 1, 2], help="stress-ng --cpu values (default 0 1 2)")
    ap.add_argument("--no-write", action="store_true", help="print the section instead of writing BENCHMARKS.md")
    args = ap.parse_args(argv)
    stress = stress_ng()
    load_start = os.getloadavg()[0]
    rows = {}
    with tempfile.TemporaryDirectory(prefix="flight-load-") as tmp:
        for cpus in args.loads:
            rows[cpus] = []
            for i in range(args.n):
                work = Path(tmp) / f"cpu{cpus}-{i}"
                work.mkdir()
                t0 = time.monotonic()
                r = fly_once(work, cpus, stress)
                rows[cpus].append(r)
                print(f"cpu {cpus} flight {i + 1}/{args.n}: {'completed' if r['completed'] else r['cause']} "
                      f"({time.monotonic() - t0:.0f} s)", flush=True)
    text = section(rows, load_start, os.getloadavg()[0])
    if args.no_write:
        print(text)
    else:
        write_section(text, BEGIN, END)
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
