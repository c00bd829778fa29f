"""tools/mutants.py (`make mutants`) itself: it kills a known bug, lets a harmless edit survive,
refuses a stale mutant, and never touches the checkout. tests/mutants/ holds a real seed."""
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import mutants  # noqa: E402

from tiltmrac.runtime.core.exit_codes import ExitCode  # noqa: E402

#: the four gaps of the mutation run these mutants extend (each has its own test now)
ISSUE_SNIPPETS = ("tension * n[2]", "abs(th) >= theta_max", "(cols < 3)", 'f"seed={noise_seed}"')

KILLED = '''
[[mutant]]
name = "l2-without-root"
file = "runtime/core/metrics.py"
original = "return math.sqrt(float(np.trapezoid(magnitude ** 2, t)))"
replacement = "return float(np.trapezoid(magnitude ** 2, t))"
tests = ["tests/test_metrics.py"]
why = "the L2 norm without its square root"
'''
SURVIVES = '''
[[mutant]]
name = "a-comment"
file = "runtime/core/metrics.py"
original = "#: metrics.json's keys, in docs/simulation.md's order."
replacement = "#: the keys of metrics.json."
tests = ["tests/test_metrics.py::test_constant_signals"]
why = "an equivalent mutant: only a comment changes"
'''


def harness(tmp_path, text, *args):
    folder = tmp_path / "m"
    folder.mkdir(exist_ok=True)
    (folder / "one.toml").write_text(text)
    return subprocess.run([sys.executable, str(ROOT / "tools" / "mutants.py"), "--dir", str(folder), *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)


def checkout_state():
    return subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                          capture_output=True, text=True).stdout, (ROOT / "runtime/core/metrics.py").read_bytes()


def test_a_known_bug_is_killed_in_a_scratch_copy(tmp_path):
    before = checkout_state()
    r = harness(tmp_path, KILLED)
    assert r.returncode == ExitCode.OK, r.stdout + r.stderr
    assert "baseline: 1 test ids unmutated: passed" in r.stdout
    assert "KILLED" in r.stdout and "1 of 1 killed (100.0 %)" in r.stdout
    assert checkout_state() == before                       # the checkout is never edited


def test_a_harmless_edit_survives_and_fails_the_run(tmp_path):
    r = harness(tmp_path, SURVIVES, "--no-baseline")
    assert r.returncode == mutants.SURVIVED, r.stdout + r.stderr
    assert "SURVIVED" in r.stdout and "not killed: a-comment" in r.stdout


def test_a_stale_mutant_is_an_error_not_a_skip(tmp_path):
    r = harness(tmp_path, KILLED.replace("magnitude ** 2, t)))", "magnitude ** 3, t)))"))
    assert r.returncode == ExitCode.BAD_INPUT
    assert r.stderr.strip().count("\n") == 0 and "'l2-without-root' is stale" in r.stderr
    assert "found 0 times in runtime/core/metrics.py" in r.stderr


@pytest.mark.parametrize("change, message", [
    (lambda t: t.replace('tests = ["tests/test_metrics.py"]', 'tests = []'), "'tests' must list"),
    (lambda t: t.replace('why = "the L2 norm without its square root"\n', ""), "missing ['why']"),
    (lambda t: t + t, "is taken by"),
    (lambda t: t.replace("[[mutant]]", "[[mutants]]"), "unknown top-level keys"),
])
def test_an_invalid_mutants_file_is_named(tmp_path, change, message):
    r = harness(tmp_path, change(KILLED), "--list")
    assert r.returncode == ExitCode.BAD_INPUT and message in r.stderr and "one.toml" in r.stderr


def test_the_seed_mutants_are_fresh_and_spread():
    """At least 30, none stale, in derive/, cpp/, cpp/sim/ and runtime/, none of the issue's four."""
    seed = mutants.load_mutants()
    assert len(seed) >= 30
    for m in seed:
        mutants.check_fresh(m, ROOT)
        assert not any(s in m.original for s in ISSUE_SNIPPETS), m.name
        for t in m.tests:
            assert (ROOT / t.split("::")[0]).is_file(), (m.name, t)
    places = {m.file.split("/")[0] if not m.file.startswith("cpp/sim/") else "cpp/sim" for m in seed}
    assert places >= {"derive", "cpp", "cpp/sim", "runtime"}


def test_readme_mutants_example_runs_as_written():
    """The README's `make mutants` block, but for its last line (the whole list takes minutes)."""
    readme = (ROOT / "README.md").read_text()
    text = readme.split("`make mutants` asks", 1)[1]
    block = text.split("```sh\n", 1)[1].split("```", 1)[0]
    lines = [line for line in block.splitlines() if line.startswith(".venv/bin/python tools/mutants.py")]
    assert len(lines) == 2 and "make mutants" in block
    for line in lines:
        r = subprocess.run(["bash", "-e", "-c", line], cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout + r.stderr
    assert "1 of 1 killed" in r.stdout
