"""`make test-fast` leaves out what runs in real time and runs the property tests on fewer examples;
`make test` runs everything at full strength (tests/conftest.py decides both)."""
import subprocess
import sys
from pathlib import Path

import conftest
import pytest

ROOT = Path(__file__).resolve().parents[1]
#: the modules that fly in real time through sockets, ptys and processes (docs/flying.md)
REAL_TIME = ("test_flying_e2e.py", "test_flood.py", "test_runner_load.py", "test_fly_outcomes.py")


def collect(*args) -> list[str]:
    """The node ids pytest collects under ROOT with args."""
    r = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider", *args],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    return [line for line in r.stdout.splitlines() if "::" in line]


def test_every_real_time_module_is_slow():
    files = [f"tests/{name}" for name in REAL_TIME] + ["tests/test_readme.py"]
    fast = collect("-m", "not slow", *files)
    slow = collect("-m", "slow", *files)
    assert fast and all(n.startswith("tests/test_readme.py::") for n in fast), fast
    for name in REAL_TIME:
        assert any(n.startswith(f"tests/{name}::") for n in slow), name
    for test in ("test_flying_section_works_as_written", "test_campaign_example_runs_as_written"):
        assert f"tests/test_readme.py::{test}" in slow


def test_simulation_modules_stay_fast():
    assert not conftest.is_slow("test_sim_plant.py", "test_motors_follow_the_pwm_curve_in_flight", ())
    assert not conftest.is_slow("test_controller_properties.py", "test_huge_vertical_demand_saturates", ())
    assert conftest.is_slow("test_campaign.py", "test_any", ("tmp_path", "dask_processes"))


@pytest.mark.parametrize("n, fast", [(3000, 60), (1000, 20), (400, 10), (100, 10), (5, 5), (1, 1)])
def test_fast_examples(n, fast):
    assert conftest.fast_examples(n) == fast


COUNTING = '''
from hypothesis import given, settings, strategies as st

@settings(max_examples=1000, derandomize=True, database=None, deadline=None)
@given(x=st.integers(0, 10 ** 9))
def test_counted(x):
    with open({path!r}, "a") as f:
        f.write("x\\n")

@given(x=st.integers(0, 10 ** 9))
def test_default_count(x):
    with open({path2!r}, "a") as f:
        f.write("x\\n")
'''


@pytest.mark.parametrize("profile, counted, default", [(["--hypothesis-profile=fast"], 20, 10), ([], 1000, 100)])
def test_the_fast_profile_lowers_a_tests_own_count(tmp_path, profile, counted, default):
    """A property asking for 1000 examples runs 20 under the fast profile and all 1000 without it."""
    log, log2 = tmp_path / "calls", tmp_path / "calls_default"
    (tmp_path / "test_counting.py").write_text(COUNTING.format(path=str(log), path2=str(log2)))
    env = {"PYTHONPATH": str(ROOT / "tests"), "PATH": "/usr/bin:/bin"}
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "conftest", "-p", "no:cacheprovider",
                        "--rootdir", str(tmp_path), *profile, str(tmp_path / "test_counting.py")],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert len(log.read_text().splitlines()) == counted
    assert len(log2.read_text().splitlines()) == default
