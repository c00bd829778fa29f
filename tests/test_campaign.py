"""Campaigns: reproducible draws, failure isolation, resuming, and real Dask processes on loopback.

The Dask tests start `dask scheduler` and `dask worker` as separate processes (the commands
of the pinned distributed), fly short missions (duration_s = 4: hover only, 0.01 s a flight),
and are bounded in wall time.
"""
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from tiltmrac.runtime.campaign.draws import DrawError, draw, overrides, parse_vary
from tiltmrac.runtime.campaign.driver import CampaignError, finished_runs, fly_draw, run_campaign
from tiltmrac.runtime.mission.scenario import load

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = str(ROOT / "scenarios" / "paper_cart.toml")
DASK = str(Path(sys.executable).parent / "dask")
VARY = ["cart.mass=uniform(4.0, 9.0)", "rope.length=[1.7, 1.773, 1.85]", "vehicle.r_C[0]=normal(0.0069, 0.005)",
        "sensors.delay_s=uniform(0.0, 0.04)"]
pytestmark = pytest.mark.filterwarnings("ignore::tiltmrac.runtime.params.ParameterWarning")


# ------------------------------------------------------------------ draws

def test_draws_are_reproducible_from_seed_and_index():
    varies = [parse_vary(t) for t in VARY]
    a = [draw(varies, 7, k) for k in range(20)]
    b = [draw(varies, 7, k) for k in reversed(range(20))][::-1]
    assert a == b                                          # order of evaluation does not matter
    assert draw(varies, 8, 3) != a[3] and a[3] != a[4]
    masses = np.array([d[0]["cart.mass"] for d in a])
    assert np.all((masses >= 4.0) & (masses < 9.0))
    assert {d[0]["rope.length"] for d in a} <= {1.7, 1.773, 1.85}


def test_component_and_symmetric_matrix_overrides():
    base = load(SCENARIO).to_toml_dict()
    varies = [parse_vary("vehicle.r_C[2]=uniform(-0.01, 0.01)"), parse_vary("vehicle.inertia[0][2]=[0.001]")]
    texts = overrides(varies, {"vehicle.r_C[2]": -0.004, "vehicle.inertia[0][2]": 0.001}, base)
    sc = load(SCENARIO, texts)
    assert sc.vehicle["r_C"][2] == -0.004 and sc.vehicle["r_C"][0] == base["vehicle"]["r_C"][0]
    assert sc.vehicle["inertia"][0, 2] == sc.vehicle["inertia"][2, 0] == 0.001


@pytest.mark.parametrize("text, match", [
    ("cart.mass", "KEY=DIST"), ("cart.mass=gauss(1,2)", "uniform"), ("cart.mass=uniform(3,1)", "a < b"),
    ("cart.mass=normal(1,-1)", "sigma >= 0"), ("cart..mass=[1]", "not a key"), ("cart.mass=[]", "DIST")])
def test_bad_vary_texts_are_named(text, match):
    with pytest.raises(DrawError, match=match):
        parse_vary(text)


@pytest.mark.parametrize("vary, match", [
    ("cart.mas=uniform(1,2)", "not a key"), ("vehicle.r_C=uniform(0,1)", r"\[i\]"),
    ("cart.mass[0]=uniform(1,2)", "takes no index"), ("vehicle.r_C[3]=uniform(0,1)", "outside")])
def test_campaign_refuses_bad_keys_before_flying(tmp_path, vary, match):
    with pytest.raises(CampaignError, match=match):
        run_campaign(SCENARIO, n=2, laws=["pd"], vary=[vary], seed=0, out=tmp_path / "c", progress=False,
                     print_fn=lambda *a: None)


def test_a_run_that_raises_is_recorded_not_fatal():
    """A drawn value the loader refuses (a negative cart mass) gives rows with the error for every law."""
    rows = fly_draw(SCENARIO, ["duration_s=2"], ["cart.mass=[-1.0]"], 0, 0, ["crmrac", "pd"])
    assert [r["law"] for r in rows] == ["crmrac", "pd"]
    assert all("cart.mass" in r["error"] and r["completed"] is False for r in rows)
    ok = fly_draw(SCENARIO, ["duration_s=2"], ["cart.mass=[6.2]"], 0, 0, ["crmrac", "pd"])
    assert all(r["error"] is None and r["completed"] for r in ok)


# ------------------------------------------------------------------ real Dask processes

def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DaskProcesses:
    """`dask scheduler` and `dask worker` processes on loopback."""

    def __init__(self, workers=1):
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = dict(os.environ, PYTHONWARNINGS="ignore")
        self.procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                        "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL, start_new_session=True)]
        self._wait_port()
        self.workers = [subprocess.Popen([DASK, "worker", self.address, "--nthreads", "1", "--no-nanny",
                                          "--no-dashboard", "--host", "127.0.0.1"], env=env,
                                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                         start_new_session=True) for _ in range(workers)]
        self.procs += self.workers
        self._wait_workers(workers)

    def _wait_port(self, timeout=30.0):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", self.port)) == 0:
                    return
            time.sleep(0.1)
        raise RuntimeError("dask scheduler did not start")

    def _wait_workers(self, n, timeout=60.0):
        from dask.distributed import Client

        with Client(self.address, timeout="20s") as c:
            c.wait_for_workers(n, timeout=timeout)

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=10)


@pytest.fixture
def dask_processes():
    made = []

    def make(workers=1):
        d = DaskProcesses(workers)
        made.append(d)
        return d
    yield make
    for d in made:
        d.close()


def test_campaign_on_an_external_scheduler_and_worker_then_resumes(dask_processes, tmp_path):
    d = dask_processes(1)
    out = tmp_path / "c"
    kw = dict(n=6, laws=["crmrac", "pd"], vary=VARY, seed=3, out=out, scheduler=d.address,
              base_overrides=["duration_s=4"], progress=False, print_fn=lambda *a: None)
    first = run_campaign(SCENARIO, **kw)
    assert first["flown"] == 6
    table = pq.read_table(out / "runs.parquet").to_pydict()
    assert len(table["run"]) == 12 and sorted(set(table["run"])) == list(range(6))
    assert all(e is None for e in table["error"])
    # the same draw was flown by both laws
    for k in range(6):
        masses = {table["cart.mass"][i] for i in range(12) if table["run"][i] == k}
        assert len(masses) == 1
    # reproducible: run 4 alone gives the same metrics
    again = fly_draw(SCENARIO, ["duration_s=4"], VARY, 3, 4, ["crmrac"])[0]
    i = next(i for i in range(12) if table["run"][i] == 4 and table["law"][i] == "crmrac")
    assert again["pos_err_Linf"] == table["pos_err_Linf"][i]
    # a rerun into the same DIR flies nothing; a bigger n flies only the new runs
    assert run_campaign(SCENARIO, **kw)["flown"] == 0
    assert run_campaign(SCENARIO, **dict(kw, n=8))["flown"] == 2
    with pytest.raises(CampaignError, match="another campaign"):
        run_campaign(SCENARIO, **dict(kw, seed=4))
    assert (out / "summary.md").is_file()


def test_killing_a_worker_loses_no_finished_run(dask_processes, tmp_path):
    """Two workers; one is killed (SIGKILL) once some runs are in: the campaign completes, every run
    is there exactly once, no run recorded an error, and the parts written before the kill are kept."""
    d = dask_processes(2)
    out = tmp_path / "c"
    result = {}

    def campaign():
        result["r"] = run_campaign(SCENARIO, n=40, laws=["crmrac", "pd"], vary=VARY, seed=5, out=out,
                                   scheduler=d.address, base_overrides=["duration_s=12"], progress=False,
                                   print_fn=lambda *a: None)
    thread = threading.Thread(target=campaign)
    thread.start()
    t_end = time.monotonic() + 60
    while len(finished_runs(out)) < 5 and time.monotonic() < t_end if (out / "parts").exists() else \
            time.monotonic() < t_end:
        time.sleep(0.02)
    before = {p.name: p.read_bytes() for p in (out / "parts").glob("run_*.json")}
    assert 5 <= len(before) < 40, len(before)
    os.killpg(d.workers[0].pid, signal.SIGKILL)
    thread.join(120)
    assert not thread.is_alive() and result["r"]["flown"] == 40
    table = pq.read_table(out / "runs.parquet").to_pydict()
    assert sorted(table["run"]) == sorted(list(range(40)) * 2)
    assert all(e is None for e in table["error"])
    for name, data in before.items():
        assert (out / "parts" / name).read_bytes() == data
