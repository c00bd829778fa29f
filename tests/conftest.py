"""Shared test setup: import paths for the oracle and the multibody model; the `slow` marker; the
hypothesis profile of the quick run.

`make test-fast` runs ``pytest -m "not slow" --hypothesis-profile=fast``; `make test` runs every test
at full strength. Which tests are slow is decided here, by module and test name, so that a new test
in an end-to-end module is slow without anyone marking it:

* every test of a module whose name holds one of SLOW_MODULE_WORDS (test_flying_e2e.py, test_flood.py,
  test_runner_load.py, and any future e2e, flood or load module): real-time flights through real
  sockets and processes;
* every test of SLOW_MODULES: test_fly_outcomes.py (real time too), and the long exhaustive checks
  (make in scratch clones, the symbolic multibody model, the firmware under QEMU, every kernel
  against the oracle);
* every test that uses a fixture of SLOW_FIXTURES (test_campaign.py's dask scheduler and worker
  processes; test_generated.py's rerun of the derivation);
* the tests of SLOW_TESTS: README blocks that fly in real time or start a Dask cluster, the strict
  compile of generated/, whole or long simulated flights and the CLI's four-law paper and campaign runs.

DDS (the PX4 uXRCE-DDS link, runtime/link/dds.py): CYCLONEDDS_URI is set to the loopback-only
configuration for the whole session, here, before any test module imports cyclonedds, so that no
test's discovery leaves the machine (a child process inherits it too); the fixture `dds_domain`
gives each test its own domain id, so that concurrent runs on the machine do not see each other.

The property tests set their own example counts (``@settings(max_examples=n)``), which a hypothesis
profile cannot lower. Under the profile FAST_PROFILE each runs ``fast_examples(n)`` of them instead:
the same strategies and the same derandomized first examples, fewer of them, so the quick run still
exercises every property and `make test` still proves each one with its full count.
"""
import math
import os
import sys
import zlib
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parents[1]
for p in (ROOT, ROOT / "tests"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

from tiltmrac.runtime.link.dds_config import DOMAIN_IDS, LOOPBACK_CONFIG  # noqa: E402  (no cyclonedds import)

os.environ["CYCLONEDDS_URI"] = LOOPBACK_CONFIG


def dds_domain_for(key: str) -> int:
    """A DDS domain id (0..232) for key (a test's node id) and this process: one test, one domain,
    and another process running the same test most likely on another."""
    return zlib.crc32(f"{key}:{os.getpid()}".encode()) % len(DOMAIN_IDS)


@pytest.fixture
def dds_domain(request) -> int:
    """This test's DDS domain id (dds_domain_for its node id)."""
    return dds_domain_for(request.node.nodeid)


#: a module whose name contains one of these runs in real time or floods processes
SLOW_MODULE_WORDS = ("e2e", "flood", "load")
#: whole modules that are slow although their name does not say so
SLOW_MODULES = (
    "test_fly_outcomes.py",           # fly and sitl end to end in real time, a failsafe landing
    "test_makefile.py",               # make in scratch clones: every target rebuilds after an edit
    "test_multibody.py",              # the independent multibody model (sympy.physics.mechanics) ...
    "test_multibody_selfcheck.py",    # ... is built symbolically first
    "test_firmware.py",               # cross-compiles the Cortex-M4F image and runs it under QEMU
    "test_cross_oracle.py",           # every kernel against the oracle at many points (make selftest too)
)
#: fixtures that start processes (multi-process Dask) or rerun the derivation
SLOW_FIXTURES = ("dask_processes", "regenerated")
#: single tests (module file name, test function name)
SLOW_TESTS = {
    ("test_readme.py", "test_flying_section_works_as_written"),      # sitl + fly, 30 s in real time
    ("test_readme.py", "test_campaign_example_runs_as_written"),     # a Dask LocalCluster of processes
    ("test_generated.py", "test_strict_c99_compile"),                # every generated file, gcc -std=c99 -pedantic
    # the whole paper mission (and a diverging one), simulated, each law
    ("test_closed_loop_controller.py", "test_paper_mission_is_tracked_and_e_decays"),
    ("test_closed_loop_controller.py", "test_full_adaptation_with_the_papers_gamma_diverges"),
    # `tiltmrac paper` and `campaign` end to end (four laws, their reports)
    ("test_cli_badinput.py", "test_paper_exits_0_with_the_report_and_says_which_runs_stopped"),
    ("test_cli_badinput.py", "test_campaign_whose_runs_raise_exits_runs_failed"),
    ("test_cli_badinput.py", "test_report_of_the_undamaged_run_still_works"),
    ("test_cli_outdir.py", "test_report_refuses_a_non_empty_out"),
    ("test_cli_outdir.py", "test_paper_report_names_the_final_run_directories"),
    ("test_cli_outdir.py", "test_campaign_refuses_another_campaign_and_force_starts_anew"),
    ("test_cli_outdir.py", "test_fly_into_a_simulated_run_with_no_sitl_leaves_it_byte_for_byte"),  # waits in real time
    # long simulated flights of the nominal plant and of a logged run
    ("test_plant.py", "test_hover_at_trim_stays_put"),
    ("test_plant.py", "test_rk4_is_fourth_order_and_short_last_step"),
    ("test_flightlog.py", "test_rows_come_back_exactly_and_the_report_draws_them"),
    # a 3 s sitl + fly flight in real time
    ("test_flight_metrics.py", "test_real_flight_metrics_are_not_null"),
    # the C interface's declaration changed in a scratch copy: regenerated and compiled (gcc, g++)
    ("test_interface.py", "test_a_changed_field_follows_into_the_struct_the_binding_and_the_stubs"),
    ("test_interface.py", "test_editing_one_template_or_module_rehashes_only_its_own_files"),
    # the mutation harness on scratch copies of the tree (make mutants is its real use)
    ("test_mutants_harness.py", "test_readme_mutants_example_runs_as_written"),
    ("test_mutants_harness.py", "test_a_known_bug_is_killed_in_a_scratch_copy"),
    ("test_mutants_harness.py", "test_a_harmless_edit_survives_and_fails_the_run"),
    # a writer process killed with SIGKILL at real-time moments of its stream
    ("test_flightlog.py", "test_kill_9_loses_at_most_the_last_100_ms"),
    # a barrier-study cell flown through an in-process Dask client
    ("test_barrier.py", "test_a_study_cell_flies_into_a_fresh_directory_and_a_rerun_resumes"),
    # the checks of this selection itself: pytest in subprocesses (make test runs them)
    ("test_test_selection.py", "test_every_real_time_module_is_slow"),
    ("test_test_selection.py", "test_the_fast_profile_lowers_a_tests_own_count"),
}

#: the hypothesis profile `make test-fast` selects (--hypothesis-profile=fast)
FAST_PROFILE = "fast"
#: under it a property test runs this fraction of its own max_examples ...
FAST_FRACTION = 0.02
#: ... but at least this many (or all of them, when it asks for fewer)
FAST_MIN_EXAMPLES = 10
# tests without their own count get the floor too; every other setting is hypothesis's default
settings.register_profile(FAST_PROFILE, max_examples=FAST_MIN_EXAMPLES)


def fast_examples(n: int) -> int:
    """The examples a property test asking for n runs under FAST_PROFILE (never more than n)."""
    return min(n, max(FAST_MIN_EXAMPLES, math.ceil(FAST_FRACTION * n)))


def is_slow(module: str, name: str, fixtures) -> bool:
    """Whether a test (its module's file name, its function name, its fixture names) is slow."""
    stem = Path(module).stem
    return (any(word in stem for word in SLOW_MODULE_WORDS) or Path(module).name in SLOW_MODULES
            or any(f in fixtures for f in SLOW_FIXTURES) or (Path(module).name, name) in SLOW_TESTS)


def use_fast_examples(test) -> None:
    """Lower a @given test's max_examples to fast_examples(n), in place (once per function).

    Hypothesis reads the settings a test runs with from the attribute its @given wrapper carries
    (there is no public way to lower a count a test's own @settings fixed); the new settings are
    the test's own with only max_examples changed.
    """
    own = test._hypothesis_internal_use_settings
    n = fast_examples(own.max_examples)
    if n < own.max_examples:
        test._hypothesis_internal_use_settings = settings(own, max_examples=n)


def pytest_collection_modifyitems(config, items):
    fast = config.getoption("hypothesis_profile", None) == FAST_PROFILE
    lowered = set()
    for item in items:
        function = getattr(item, "originalname", None) or item.name.split("[")[0]
        if is_slow(item.path.name, function, getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
        test = getattr(getattr(item, "obj", None), "__func__", getattr(item, "obj", None))
        if fast and getattr(test, "is_hypothesis_test", False) and id(test) not in lowered:
            use_fast_examples(test)
            lowered.add(id(test))
