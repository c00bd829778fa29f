"""The Makefile rebuilds what an edit makes stale, and only that.

A scratch clone of the repository (with this checkout's Makefiles laid over it) is
marked up to date with `make -t` (touch: no recipe runs), then one source at a time
is given a newer time stamp and `make -q` (question: exit 1 when a target is out of
date, nothing runs) is asked about the targets that read it. Nothing is compiled.
"""
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MAKEFILES = ("Makefile", "firmware/firmware.mk", "benchmarks/bench.mk")
FW = ["-f", "firmware/firmware.mk", "FW_INNER=1", "PY=python3", "FW_PACKAGE=.stamps/build"]
FW_FILES = ["build/firmware/tiltmrac_fw.elf", "build/firmware/replay_host"]

pytestmark = pytest.mark.skipif(shutil.which("make") is None or shutil.which("git") is None,
                                reason="needs make and git")


def make(repo, *args):
    """Run make in the clone; its exit status (for -q: 0 up to date, 1 out of date)."""
    r = subprocess.run(["make", "--no-print-directory", *args], cwd=repo, capture_output=True, text=True)
    assert r.returncode in (0, 1), f"make {' '.join(args)} failed:\n{r.stdout}\n{r.stderr}"
    return r.returncode


def touch_after(repo, path, reference=".stamps/build"):
    """Give path a time stamp 10 s after reference's (no waiting on the clock's resolution)."""
    t = os.stat(repo / reference).st_mtime + 10
    os.utime(repo / path, (t, t))


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    repo = tmp_path_factory.mktemp("make") / "repo"
    subprocess.run(["git", "clone", "-q", "--no-hardlinks", str(ROOT), str(repo)], check=True)
    for name in MAKEFILES:
        shutil.copy2(ROOT / name, repo / name)
    return repo


@pytest.fixture
def fresh(clone):
    """The clone with every stamp (top level and firmware) touched after every source: the
    sources are dated an hour back first (an earlier test dated one ahead)."""
    old = time.time() - 3600
    for path in subprocess.run(["git", "ls-files"], cwd=clone, capture_output=True, text=True,
                               check=True).stdout.split():
        os.utime(clone / path, (old, old))
    (clone / ".stamps").mkdir(exist_ok=True)
    assert make(clone, "-t", "build") == 0
    assert make(clone, "-q", "build") == 0, "a freshly touched tree must be up to date"
    for d in ("obj", "host"):
        (clone / "build/firmware" / d).mkdir(parents=True, exist_ok=True)
    assert make(clone, *FW, "-t", *FW_FILES) == 0
    assert make(clone, *FW, "-q", *FW_FILES) == 0
    return clone


@pytest.mark.parametrize("path", ["cpp/sim/tr_sim.c", "cpp/sim/bind_sim.cpp", "cpp/sim/tr_sim.h",
                                  "cpp/tr_controller.c", "cpp/tr_bvls.h", "generated/tr_theta.c",
                                  "generated/tr_dims.h", "runtime/sim/flight.py", "runtime/package_init.py",
                                  "CMakeLists.txt", "pyproject.toml"])
def test_an_edited_source_makes_the_build_stale(fresh, path):
    touch_after(fresh, path)
    assert make(fresh, "-q", "build") == 1, f"make build would not rebuild after an edit of {path}"


@pytest.mark.parametrize("path", ["derive/mrac.py", "derive/codegen/templates/kernel.c.jinja", "cpp/bind_controller.pyi"])
def test_an_edited_derivation_makes_generated_stale(fresh, path):
    touch_after(fresh, path)
    assert make(fresh, "-q", "derive") == 1
    assert make(fresh, "-q", "build") == 1


def test_the_firmware_follows_its_sources_and_the_package(fresh):
    """The image recompiles after an edit of a controller source; the replay data (computed with
    the installed package) after a package rebuild."""
    touch_after(fresh, "cpp/tr_controller.c", "build/firmware/tiltmrac_fw.elf")
    for target in FW_FILES:
        assert make(fresh, *FW, "-q", target) == 1, target
    assert make(fresh, *FW, "-t", *FW_FILES) == 0
    touch_after(fresh, ".stamps/build", "build/firmware/replay_data.h")
    assert make(fresh, *FW, "-q", "build/firmware/replay_data.h") == 1


def test_a_pytest_marker_edit_does_not_reinstall_the_environment(fresh):
    """The environment follows pyproject.toml's pins, not its other tables. The install is
    really asked for, with pip replaced by echo (so the restat of the pin list is exercised)."""
    fake = ["PY=/bin/true", "PIP=echo REINSTALL"]
    assert make(fresh, "-B", ".stamps/requirements.txt") == 0      # the real pin list (runs python3)
    make(fresh, "-t", ".stamps/venv")
    pyproject = fresh / "pyproject.toml"
    text = pyproject.read_text()
    try:
        pyproject.write_text(text.replace('addopts = "-ra"', 'addopts = "-ra -q"'))
        touch_after(fresh, "pyproject.toml", ".stamps/venv")
        assert "REINSTALL" not in run(fresh, ".stamps/venv", *fake)
        pins = text.replace('"numpy==', '"numpy>=')
        assert pins != text
        pyproject.write_text(pins)
        touch_after(fresh, "pyproject.toml", ".stamps/venv")
        assert "REINSTALL" in run(fresh, ".stamps/venv", *fake)
    finally:
        pyproject.write_text(text)


def run(repo, *args):
    """make's output (the recipes it ran)."""
    r = subprocess.run(["make", "--no-print-directory", *args], cwd=repo, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return r.stdout
