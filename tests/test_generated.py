"""generated/ is what `make derive` writes now, byte for byte, and is flight-ready C.

Golden-file check as in SymForce and PX4's EKF: regenerate into a temporary
folder (in a fresh process with another hash seed) and compare.
"""
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated"
STRICT = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O1", "-c"]
C_SOURCES = sorted(GEN.glob("tr_*.c")) + [ROOT / "cpp" / n for n in ("tr_bvls.c", "tr_allocation.c", "tr_mrac_step.c", "tr_controller.c")]


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    out = tmp_path_factory.mktemp("regenerated")
    env = dict(os.environ, PYTHONHASHSEED="12345")
    subprocess.run([sys.executable, "-m", "derive", "--out", str(out), "--quiet"], cwd=ROOT, env=env, check=True)
    return out


def test_generated_is_not_stale(regenerated):
    want = {p.name: p.read_bytes() for p in regenerated.iterdir()}
    have = {p.name: p.read_bytes() for p in GEN.iterdir() if p.is_file()}
    stale = sorted(n for n in want if have.get(n) != want[n])
    extra = sorted(set(have) - set(want))
    assert not stale and not extra, f"run `make derive`: stale {stale}, not generated {extra}"


def test_every_file_has_the_generated_box():
    for p in GEN.iterdir():
        text = p.read_text()
        assert "GENERATED FILE - DO NOT EDIT BY HAND" in text[:400], p.name
        assert "derivation sha256" in text[:1200] and "make derive" in text[:1200], p.name
        if p.suffix in (".c", ".h") and p.name.startswith("tr_") and p.name not in ("tr_dims.h", "tr_kernels.h"):
            assert "Derived by:  derive." in text[:600], p.name
        assert not re.search(r"\b20\d\d-\d\d-\d\d\b|\b\d\d:\d\d:\d\d\b", text), f"{p.name} has a timestamp"


@pytest.mark.parametrize("precision", ["double", "float"])
def test_strict_c99_compile(tmp_path, precision):
    """-std=c99 -Wall -Wextra -Wpedantic -Werror, both precisions; no mutable statics; one prefix."""
    flags = ["-DTR_REAL_FLOAT"] if precision == "float" else []
    subprocess.run(STRICT + flags + ["-I", str(GEN), "-I", str(ROOT / "cpp")] + [str(p) for p in C_SOURCES],
                   cwd=tmp_path, check=True, capture_output=True, text=True)
    objs = sorted(str(p) for p in tmp_path.glob("*.o"))
    nm = subprocess.run(["nm", "-P"] + objs, check=True, capture_output=True, text=True).stdout
    symbols = [line.split() for line in nm.splitlines() if line and not line.endswith(":")]
    writable = [s[0] for s in symbols if len(s) > 1 and s[1] in "dDbBcC"]
    assert not writable, f"mutable static state: {writable}"
    exported = [s[0] for s in symbols if len(s) > 1 and s[1] in "TDRB"]
    assert all(name.startswith("tr_") for name in exported), [n for n in exported if not n.startswith("tr_")]
    undefined = {s[0] for s in symbols if len(s) > 1 and s[1] == "U"}
    libm_double = {"sin", "cos", "tan", "atan", "atan2", "sqrt", "fabs", "pow", "fmin", "fmax", "floor"}
    if precision == "float":
        assert not undefined & libm_double, f"double libm calls in the float build: {undefined & libm_double}"
    assert not undefined & {"malloc", "calloc", "realloc", "free", "printf"}


def test_no_bare_double_literal_or_math_call():
    """The float build carries no double constant: every literal goes through TR_C()."""
    literal = re.compile(r"(?<![\w.(])\d+\.\d*(?:e[+-]?\d+)?(?![\w.])")
    call = re.compile(r"(?<![\w.])(sin|cos|tan|atan2?|sqrt|fabs|pow|fmin|fmax)\(")
    for p in GEN.glob("tr_*.c"):
        code = [l for l in p.read_text().splitlines() if not l.lstrip().startswith(("/*", "*", "#")) and '"' not in l]
        body = "\n".join(code).replace("TR_C(", "TR_C_(")
        bare = [m.group(0) for m in literal.finditer(body) if not body[max(0, m.start() - 5):m.start()].endswith("TR_C_(")]
        assert not bare, f"{p.name}: literals outside TR_C(): {bare[:5]}"
        assert not call.search(body), f"{p.name}: direct math call {call.search(body).group(0)}"


def test_make_derive_twice_is_byte_identical(tmp_path, regenerated):
    """A second run over its own output changes nothing."""
    shutil.copytree(regenerated, tmp_path / "gen")
    out = subprocess.run([sys.executable, "-m", "derive", "--out", str(tmp_path / "gen")], cwd=ROOT,
                         check=True, capture_output=True, text=True).stdout
    assert "0 file(s) changed" in out
