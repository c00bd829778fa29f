"""make lint: its three checkers find what they are there to find, and the runtime's public
functions are annotated.

Each checker is run for real, on a copy of one of the project's files with one planted
violation, in a temporary tree, with the project's own configuration (pyproject.toml) and,
for stubtest, against the installed extension: ruff must report the unused import (F401),
mypy the type error, stubtest the stub that does not match the module.
"""
from __future__ import annotations

import ast
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
PYPROJECT = ROOT / "pyproject.toml"
ALLOWLIST = ROOT / "tools" / "stubtest-allowlist.txt"
#: the file the planted violations go into (any module of the runtime would do)
VICTIM = Path("runtime") / "core" / "geometry.py"


def run(cmd: list, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True, env=env, timeout=300)


def planted_tree(tmp_path: Path, append: str) -> Path:
    """tmp_path/runtime/core/geometry.py (and runtime/, runtime/core/ as packages) with ``append``
    added at the end; returns the tree's root."""
    for pkg in (Path("runtime"), Path("runtime") / "core"):
        (tmp_path / pkg).mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / pkg / "__init__.py", tmp_path / pkg / "__init__.py")
    (tmp_path / VICTIM).write_text((ROOT / VICTIM).read_text() + append)
    return tmp_path


# ------------------------------------------------------------------------------------ the makefile
def test_make_test_runs_lint_and_ci_runs_make_test():
    """`make test` depends on `make lint`, whose recipe runs ruff, mypy and stubtest; .ci/run is make test."""
    out = run(["make", "-n", "test"], ROOT).stdout   # -n: print, run nothing
    assert "ruff check" in out and "bin/mypy" in out and "mypy.stubtest" in out, out
    assert out.index("mypy.stubtest") < out.index("pytest")
    assert "make test" in (ROOT / ".ci" / "run").read_text()


# ------------------------------------------------------------------------------------ ruff
def test_ruff_passes_on_the_tree():
    res = run([VENV_BIN / "ruff", "check", "--quiet", "."], ROOT)
    assert res.returncode == 0, res.stdout + res.stderr


def test_ruff_reports_a_planted_unused_import(tmp_path):
    tree = planted_tree(tmp_path, "\n\ndef planted() -> None:\n    import json\n")
    clean = run([VENV_BIN / "ruff", "check", "--config", PYPROJECT, "--no-cache", str(VICTIM)],
                planted_tree(tmp_path / "clean", ""))
    assert clean.returncode == 0, clean.stdout
    res = run([VENV_BIN / "ruff", "check", "--config", PYPROJECT, "--no-cache", "--output-format", "concise",
               str(VICTIM)], tree)
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"{VICTIM}:" in res.stdout and "F401" in res.stdout and "`json` imported but unused" in res.stdout


# ------------------------------------------------------------------------------------ mypy
def test_mypy_reports_a_planted_type_error(tmp_path):
    """A str returned where the annotation says float, in a copy of a runtime module."""
    tree = planted_tree(tmp_path, '\n\ndef planted() -> float:\n    return "1.0"\n')
    res = run([VENV_BIN / "mypy", "--config-file", PYPROJECT, "--cache-dir", tmp_path / ".cache",
               "--show-error-codes", str(VICTIM)], tree)
    assert res.returncode == 1, res.stdout + res.stderr
    assert f"{VICTIM}:" in res.stdout and "[return-value]" in res.stdout, res.stdout
    assert 'Incompatible return value type (got "str", expected "float")' in res.stdout


# ------------------------------------------------------------------------------------ stubtest
def installed_package() -> Path:
    import tiltmrac
    return Path(tiltmrac.__file__).parent


def stubtest(site: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    """stubtest of tiltmrac.kernels as make lint runs it, with ``site`` first on the paths."""
    env = dict(os.environ, PYTHONPATH=str(site), MYPYPATH=str(site))
    return run([sys.executable, "-m", "mypy.stubtest", "--allowlist", ALLOWLIST,
                "--mypy-config-file", tmp_path / "none.ini", "tiltmrac.kernels"], tmp_path, env)


def test_stubtest_reports_a_planted_stub_mismatch(tmp_path):
    """A copy of the installed package whose kernels.pyi gains a function the extension lacks and
    loses the real_bytes the extension has: stubtest reports those two and nothing else (so the
    copy without them is clean, as make lint's stubtest of the installed package finds it)."""
    (tmp_path / "none.ini").write_text("[mypy]\n")
    site = tmp_path / "site"
    shutil.copytree(installed_package(), site / "tiltmrac", ignore=shutil.ignore_patterns("runtime", "derive",
                                                                                          "__pycache__"))
    stub = site / "tiltmrac" / "kernels.pyi"
    text = stub.read_text()
    line = next(ln for ln in text.splitlines(keepends=True) if ln.startswith("real_bytes: int"))
    stub.write_text(text.replace(line, "") + "\ndef planted(x: float) -> float: ...\n")
    res = stubtest(site, tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "tiltmrac.kernels.planted is not present at runtime" in res.stdout, res.stdout
    assert "tiltmrac.kernels.real_bytes is not present in stub" in res.stdout, res.stdout
    assert re.search(r"^Found 2 errors \(checked 1 module\)$", res.stdout, re.M), res.stdout


# ------------------------------------------------------------------------------------ annotations
def public_functions(root: Path):
    """(path, dotted name, node) of each public function and method below root: module-level
    functions and methods of public classes whose names do not start with an underscore."""
    def walk(path, body, prefix, public):
        for node in body:
            if isinstance(node, ast.ClassDef):
                yield from walk(path, node.body, prefix + node.name + ".", public and not node.name.startswith("_"))
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if public and not node.name.startswith("_"):
                    yield path, prefix + node.name, node

    for path in sorted(root.rglob("*.py")):
        yield from walk(path, ast.parse(path.read_text()).body, "", True)


def unannotated(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    """The arguments (self and cls aside) and the return that have no annotation."""
    a = node.args
    args = a.posonlyargs + a.args + a.kwonlyargs + [x for x in (a.vararg, a.kwarg) if x is not None]
    missing = [x.arg for x in args if x.annotation is None and x.arg not in ("self", "cls")]
    return missing + ([] if node.returns is not None else ["return"])


def test_every_public_runtime_function_is_annotated():
    found = list(public_functions(ROOT / "runtime"))
    assert len(found) > 150                     # the walk sees the runtime
    bad = [f"{p.relative_to(ROOT)}:{n.lineno} {name}: {', '.join(unannotated(n))}"
           for p, name, n in found if unannotated(n)]
    assert not bad, f"{len(bad)} of {len(found)} public functions not fully annotated:\n" + "\n".join(bad)


def test_the_annotation_check_sees_a_missing_annotation(tmp_path):
    (tmp_path / "m.py").write_text("def f(x: int, y) -> int:\n    return x\n\n"
                                   "class C:\n    def g(self, z: int):\n        return z\n\n"
                                   "    def _private(self, w):\n        return w\n")
    got = {name: unannotated(n) for _, name, n in public_functions(tmp_path)}
    assert got == {"f": ["y"], "C.g": ["return"]}


# ------------------------------------------------------------------------------------ facts typed once
def literal_assignments(path: Path, pattern: str) -> list[str]:
    """Module-level names matching pattern assigned a number (or a tuple of numbers, or 1 << n)."""
    def literal(node) -> bool:
        if isinstance(node, ast.Constant):
            return isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
        if isinstance(node, ast.Tuple):
            return all(literal(e) for e in node.elts)
        if isinstance(node, (ast.BinOp, ast.UnaryOp)):
            return all(literal(n) for n in ast.iter_child_nodes(node) if isinstance(n, ast.expr))
        return False

    out = []
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and literal(node.value):
            for target in node.targets:
                names = target.elts if isinstance(target, ast.Tuple) else [target]
                out += [f"{path.relative_to(ROOT)}:{node.lineno} {n.id}" for n in names
                        if isinstance(n, ast.Name) and re.fullmatch(pattern, n.id)]
    return out


def test_interface_constants_are_not_retyped():
    """The controller's law/allocation codes and status bits come from the generated interface, the
    spin signs from runtime/core/geometry.py, the AX-12A's registers from runtime/link/ax12.py."""
    status = r"(TR_LAW|TR_ALLOC|ERR|WARN|STATUS)_\w+|\w*_MASK"
    found = [hit for rel in ("firmware/make_replay.py", "tests/test_firmware.py", "tests/test_closed_loop_controller.py",
                             "benchmarks/step_bench.py")
             for hit in literal_assignments(ROOT / rel, status)]
    found += [hit for path in sorted((ROOT / "runtime").rglob("*.py")) if path.name != "ax12.py"
              for hit in literal_assignments(path, r"ADDR_\w+|MODEL_AX12A|ERR_(RANGE|CHECKSUM|INSTRUCTION)")]
    assert found == []


def test_the_c_binding_and_the_bench_take_sizes_and_signs_from_their_definitions():
    binding = (ROOT / "cpp" / "bind_allocation.cpp").read_text()
    assert re.findall(r"(?<![\w.])(39|234|144)(?![\w.])", binding) == []     # TR_NPHI, TR_NTHETA, TR_NE * TR_NE
    spins = re.compile(r"-1\.0,\s*1\.0,\s*-1\.0,\s*1\.0")
    for rel in ("benchmarks/c/bench_step.c", "benchmarks/step_bench.py"):
        assert not spins.search((ROOT / rel).read_text()), f"{rel} retypes SPIN_SIGNS"
