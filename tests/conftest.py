"""Shared test setup: import paths for the oracle and the multibody model; the `slow` marker.

`make test-fast` runs ``pytest -m "not slow"``. Which tests are slow is decided here, by module and
test name, so that a new test in an end-to-end module is slow without anyone marking it:

* every test of a module whose name holds one of SLOW_MODULE_WORDS (test_flying_e2e.py, and any
  future e2e, flood or load module): real-time flights through real sockets and processes;
* every test that uses a fixture of SLOW_FIXTURES (test_campaign.py's dask scheduler and worker
  processes);
* the tests of SLOW_TESTS: README blocks that fly in real time or start a Dask cluster.
"""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

#: a module whose name contains one of these runs in real time or floods processes
SLOW_MODULE_WORDS = ("e2e", "flood", "load")
#: fixtures that start processes (multi-process Dask)
SLOW_FIXTURES = ("dask_processes",)
#: single tests (module file name, test function name)
SLOW_TESTS = {
    ("test_readme.py", "test_flying_section_works_as_written"),      # sitl + fly, 30 s in real time
    ("test_readme.py", "test_campaign_example_runs_as_written"),     # a Dask LocalCluster of processes
}


def is_slow(module: str, name: str, fixtures) -> bool:
    """Whether a test (its module's file name, its function name, its fixture names) is slow."""
    stem = Path(module).stem
    return (any(word in stem for word in SLOW_MODULE_WORDS) or any(f in fixtures for f in SLOW_FIXTURES)
            or (Path(module).name, name) in SLOW_TESTS)


def pytest_collection_modifyitems(config, items):
    for item in items:
        function = getattr(item, "originalname", None) or item.name.split("[")[0]
        if is_slow(item.path.name, function, getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
