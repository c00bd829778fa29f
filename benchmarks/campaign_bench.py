"""Campaign throughput: 1000 flights of the 30 s paper scenario through Dask's LocalCluster.

Measured (``make bench-campaign``, written into BENCHMARKS.md between the campaign-bench
markers):

* the wall time of a 1000-flight campaign (500 draws x 2 laws, crmrac and emod, over cart
  mass, rope length, centre-of-mass error and sensor delay) on a LocalCluster sized to
  the machine (one single-threaded worker per core): the target is at most 3 minutes;
* flights per second with 1 and with 2 workers, side by side in the same run, from
  campaigns of 200 flights each (cluster start-up excluded: a warm-up campaign of 2 draws
  runs first on every cluster);
* one flight alone in this process, for scale.

Each campaign writes into a fresh temporary directory (nothing is resumed).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from machine import cpu_name, write_section  # noqa: E402

BENCH = ROOT / "BENCHMARKS.md"
BEGIN, END = "<!-- campaign-bench:begin -->", "<!-- campaign-bench:end -->"
SCENARIO = str(ROOT / "scenarios" / "paper_cart.toml")
VARY = ["cart.mass=uniform(3.0, 12.0)", "rope.length=uniform(1.6, 2.0)", "vehicle.r_C[0]=normal(0.0069, 0.01)",
        "sensors.delay_s=uniform(0.0, 0.05)"]
LAWS = ["crmrac", "emod"]


def campaign_on(client, n_draws: int, seed: int) -> float:
    """Wall time (s) of one campaign of n_draws x 2 laws on an existing client's cluster."""
    from tiltmrac.runtime.campaign.driver import run_campaign

    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run_campaign(SCENARIO, n=n_draws, laws=LAWS, vary=VARY, seed=seed, out=Path(d) / "c",
                     scheduler=client.scheduler.address, progress=False, print_fn=lambda *a: None)
        return time.perf_counter() - t0


def with_cluster(workers: int, jobs):
    """Run jobs(client) on a fresh LocalCluster of `workers` single-threaded workers."""
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            campaign_on(client, 2, seed=99)          # warm-up: imports on every worker
            return jobs(client)


def one_flight() -> float:
    from tiltmrac.runtime.mission.scenario import load
    from tiltmrac.runtime.sim.flight import fly

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = load(SCENARIO)
        best = min(fly(sc, "crmrac").wall_s for _ in range(5))
    return best


def measure(quick: bool) -> dict:
    n_rate = 10 if quick else 100                # draws per rate campaign (x 2 laws = flights)
    n_big = 20 if quick else 500
    cores = os.cpu_count() or 1
    out = {"cores": cores, "one_flight_s": one_flight(), "load_start": os.getloadavg()[0]}
    for w in (1, 2):
        out[f"rate_{w}"] = 2 * n_rate / with_cluster(w, lambda c, w=w: campaign_on(c, n_rate, seed=w))
    t0 = time.perf_counter()
    from tiltmrac.runtime.campaign.driver import run_campaign
    with tempfile.TemporaryDirectory() as d:
        run_campaign(SCENARIO, n=n_big, laws=LAWS, vary=VARY, seed=1, out=Path(d) / "c", scheduler="local",
                     progress=False, print_fn=lambda *a: None)
    out["big_wall_s"] = time.perf_counter() - t0
    out["big_flights"] = 2 * n_big
    out["load_end"] = os.getloadavg()[0]
    return out


def section(r: dict) -> str:
    met = r["big_flights"] < 1000 or r["big_wall_s"] <= 180.0
    lines = [BEGIN, "## Campaign throughput (`benchmarks/campaign_bench.py`)", "",
             f"Machine: {cpu_name()}, {r['cores']} cores; load average {r['load_start']:.2f} at the start, "
             f"{r['load_end']:.2f} at the end.", "",
             "| what | value |", "|---|---|",
             f"| {r['big_flights']} flights of the 30 s paper scenario (500 draws x crmrac, emod) on the "
             f"LocalCluster ({r['cores']} workers), cluster start-up included | {r['big_wall_s']:.1f} s |",
             f"| flights per second, 1 worker | {r['rate_1']:.1f} |",
             f"| flights per second, 2 workers | {r['rate_2']:.1f} ({r['rate_2'] / r['rate_1']:.2f}x) |",
             f"| one flight alone in this process (best of 5) | {r['one_flight_s'] * 1e3:.0f} ms "
             f"({1.0 / r['one_flight_s']:.1f} flights/s) |", "",
             f"Target: 1000 flights in at most 3 minutes on this machine: "
             f"{'met' if met else 'NOT met'} ({r['big_wall_s']:.1f} s for {r['big_flights']}).",
             "The rates come from 100-draw campaigns (200 flights) after a warm-up on each cluster.", END]
    return "\n".join(lines) + "\n"


def write(text: str) -> None:
    """Replace the marked section of BENCHMARKS.md, or append it."""
    write_section(text, BEGIN, END, BENCH)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small campaigns (a smoke run; not written)")
    args = ap.parse_args(argv)
    r = measure(args.quick)
    text = section(r)
    print(text)
    if not args.quick:
        write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
