"""The C interface is declared once (derive/interface.py) and the generator is driven by it.

A field changed in a copy of the declaration shows up in the C struct, the binding's field
table and the stubs; each generated file's hash covers only its own inputs; every kernel call
of the control step has its work size checked at compile time; the built module, the
runtime's field lists and the stubs agree with the declaration.
"""
import ast
import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np

import tiltmrac
from tiltmrac import kernels, kernels_f32
from tiltmrac.runtime import params

ROOT = Path(__file__).resolve().parents[1]
GEN = ROOT / "generated"
CPP = ROOT / "cpp"
STUBS = ("kernels.pyi", "kernels_f32.pyi")


def _copy_sources(dest: Path) -> Path:
    """derive/ and the hand-written stub fragments of cpp/ in a scratch repository."""
    shutil.copytree(ROOT / "derive", dest / "derive", ignore=shutil.ignore_patterns("__pycache__"))
    for frag in CPP.rglob("*.pyi"):
        target = dest / frag.relative_to(ROOT)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(frag, target)
    return dest


def _derive(repo: Path, out: Path, *names: str) -> None:
    subprocess.run([sys.executable, "-m", "derive", "--out", str(out), "--quiet", "--only", ",".join(names)],
                   cwd=repo, check=True, env=dict(os.environ, PYTHONHASHSEED="0"))


def _digests(repo: Path) -> dict:
    code = "from derive.codegen.generate import plan, input_digest\n" \
           "for o in plan(): print(o.name, input_digest(o))"
    out = subprocess.run([sys.executable, "-c", code], cwd=repo, check=True, capture_output=True, text=True).stdout
    return dict(line.split() for line in out.splitlines())


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, f"{path}: {old!r} not found"
    path.write_text(text.replace(old, new, 1))


# ----------------------------------------------------------------------------- one declaration

def test_a_changed_field_follows_into_the_struct_the_binding_and_the_stubs(tmp_path):
    """Add tr_meas.alpha_ddot (4,) in a copy of derive/interface.py: the generated struct holds it
    at the right offset, the binding's table (the X-macro cpp/bind_controller.cpp expands, which
    names no field itself) lists it and the binding compiles with it, the stubs and
    tiltmrac.interface declare it."""
    repo = _copy_sources(tmp_path / "repo")
    _edit(repo / "derive" / "interface.py", '    Field("alpha_dot", (N_PROP,), "rad/s", "tilt rates"),\n',
          '    Field("alpha_dot", (N_PROP,), "rad/s", "tilt rates"),\n'
          '    Field("alpha_ddot", (N_PROP,), "rad/s^2", "tilt accelerations"),\n')
    gen = tmp_path / "gen"
    shutil.copytree(GEN, gen)
    _derive(repo, gen, "tr_interface.h", "interface.py", *STUBS)

    header = (gen / "tr_interface.h").read_text()
    assert re.search(r"casadi_real alpha_ddot\[4\];\s+/\* rad/s\^2, tilt accelerations \*/", header)
    assert "X(alpha_dot, 4, 0) X(alpha_ddot, 4, 0) X(Omega, 4, 0)" in header
    probe = tmp_path / "probe.c"
    probe.write_text('#include <stddef.h>\n#include <stdio.h>\n#include "tr_interface.h"\n'
                     'int main(void) { printf("%d %d\\n", (int)(offsetof(tr_meas, alpha_ddot) / sizeof(casadi_real)),'
                     ' (int)(sizeof(tr_meas) / sizeof(casadi_real))); return 0; }\n')
    exe = tmp_path / "probe"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-I", str(gen), "-I", str(CPP),
                    str(probe), "-o", str(exe)], check=True, capture_output=True, text=True)
    assert subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split() == ["20", "32"]

    binding = (CPP / "bind_controller.cpp").read_text()
    assert not re.search(r'"(alpha_dot|Omega_dot|qdot|r_ddot|psi_ddot|theta_bar|phi_filter_hz)"', binding)
    pybind = Path(__import__("pybind11").get_include())
    subprocess.run(["g++", "-std=c++17", "-fsyntax-only", "-I", str(gen), "-I", str(CPP), "-isystem", str(pybind),
                    "-isystem", sysconfig.get_paths()["include"], str(CPP / "bind_controller.cpp")],
                   check=True, capture_output=True, text=True)

    for stub in STUBS:
        text = (gen / stub).read_text()
        cls = text[text.index("class Measurement:"):text.index("class Reference:")]
        assert re.search(r"^    alpha_ddot: Real +# \(4,\) rad/s\^2: tilt accelerations$", cls, re.M), stub
    scope: dict = {}
    exec((gen / "interface.py").read_text(), scope)
    assert scope["MEAS_FIELDS"]["alpha_ddot"] == (4,)
    assert list(scope["MEAS_FIELDS"]).index("alpha_ddot") == 4


def test_the_module_the_runtime_and_the_stubs_agree_with_the_declaration():
    from tiltmrac import interface
    for mod in (kernels, kernels_f32):
        assert {n[len("STATUS_"):]: getattr(mod, n) for n in dir(mod)
                if n.startswith("STATUS_") and n != "STATUS_ERROR_MASK"} == interface.STATUS_BITS
        assert mod.STATUS_ERROR_MASK == interface.STATUS_ERROR_MASK
        for struct, fields in ((mod.Measurement(), interface.MEAS_FIELDS), (mod.Reference(), interface.REF_FIELDS)):
            for name, shape in fields.items():
                assert np.shape(getattr(struct, name)) == shape, (mod.__name__, name)
        assert {name: r["unit"] for name, r in mod.PARAM_RANGES.items()} == \
               {name: interface.PARAM_UNITS[name] for name in mod.PARAM_RANGES}
    assert params.FIELDS == interface.PARAM_FIELDS
    assert (params.LAWS, params.ALLOCS, params.ADAPTS) == tuple(interface.PARAM_CHOICES[k] for k in ("law", "alloc", "adapt"))
    assert kernels_f32.Measurement().q.dtype == np.float32 and kernels.Measurement().q.dtype == np.float64
    installed = Path(tiltmrac.__file__).parent
    for stub, dtype in (("kernels.pyi", "float64"), ("kernels_f32.pyi", "float32")):
        text = (GEN / stub).read_text()
        assert (installed / stub).read_text() == text, f"the installed {stub} is not generated/{stub}"
        assert f"Real = NDArray[np.{dtype}]" in text
        assert ("class Flight:" in text) == (stub == "kernels.pyi") == hasattr(kernels if stub == "kernels.pyi"
                                                                                 else kernels_f32, "Flight")


def test_the_c_interface_is_typed_nowhere_else():
    """No field list, dimension literal or status bit survives outside the generated header."""
    header = (CPP / "tr_controller.h").read_text()
    for gone in ("TR_NQ_", "TR_NE_", "TR_NPHI_", "TR_NTHETA_"):
        assert not re.search(rf"\b{gone}\b", header), gone
    for gone in ("[39]", "[144]", "[36]", "typedef struct {\n  casadi_real Lx", "TR_WARN_THRUST_SATURATED = ",
                 "tr_param_field_names"):
        assert gone not in header, gone
    source = (CPP / "tr_controller.c").read_text()
    assert '"Lx", "Ly"' not in source and "case F_" not in source and "tr_work_fits_" not in source
    assert "TR_C(5.0)" not in source, "the parameter ranges belong to derive/interface.py"
    bench = (ROOT / "benchmarks" / "step_bench.py").read_text()
    assert not re.search(r"^(WARN|ERR)_\w+.*= *\d", bench, re.M), "step_bench.py retypes status bits"
    assert re.search(r"^from tiltmrac\.interface import STATUS_BITS", bench, re.M)
    dims = (GEN / "tr_dims.h").read_text()
    for name, value in (("TR_NQ", 6), ("TR_NPHI", 39), ("TR_NPHI_TRAN", 9), ("TR_NTHETA", 234)):
        assert f"#define {name} {value}\n" in dims


# ----------------------------------------------------------------------------- work sizes

def _kernel_names() -> set:
    return {p.stem[3:] for p in GEN.glob("tr_*.c")} - {"interface"}


def test_every_kernel_call_of_the_step_checks_its_work_size():
    source = (CPP / "tr_controller.c").read_text()
    used = {m for m in re.findall(r"\btr_(\w+)\b", source) if m in _kernel_names()}
    assert used >= {"regressor", "beta_given", "control_input", "phi_ref", "allocate_equal", "allocate_independent",
                    "allocation_matrix", "lyapunov_p"}
    for name in used:
        calls = re.findall(rf"[\w(]*\(?[^\n]*\btr_{name}\b[^\n]*", source)
        assert all(f"TR_RUN(c, tr_{name}, arg, res)" in line for line in calls), (name, calls)


def _work_terms() -> set:
    """The kernels whose TR_<K>_SZ_W the definition of TR_WORK takes the maximum of."""
    header = (CPP / "tr_controller.h").read_text()
    definition = re.search(r"#define TR_WORK\b((?:.*\\\n)*.*)", header).group(1)
    return {k.lower() for k in re.findall(r"\bTR_(\w+)_SZ_W\b", definition)}


def test_the_work_space_is_the_largest_need_of_the_kernels_the_step_calls():
    """TR_WORK is the maximum of the SZ_W of exactly the kernels tr_controller.c calls, not a number."""
    source = (CPP / "tr_controller.c").read_text()
    used = {m for m in re.findall(r"\btr_(\w+)\b", source) if m in _kernel_names()}
    assert _work_terms() == used, (sorted(_work_terms()), sorted(used))
    assert not re.search(r"#define TR_WORK \d", (CPP / "tr_controller.h").read_text())


def test_a_work_space_too_small_for_one_kernel_does_not_compile(tmp_path):
    """With tr_beta_given's SZ_W left out of TR_WORK the controller is refused by the compiler."""
    for name in ("tr_controller.c", "tr_controller.h"):   # the copy's header is the one the copy includes
        shutil.copy(CPP / name, tmp_path / name)
    cmd = ["gcc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fsyntax-only", "-I", str(GEN),
           "-I", str(CPP), str(tmp_path / "tr_controller.c")]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    assert "beta_given" in _work_terms()
    _edit(tmp_path / "tr_controller.h", "TR_BETA_GIVEN_SZ_W", "0")
    bad = subprocess.run(cmd, capture_output=True, text=True)
    assert bad.returncode != 0 and "negative" in bad.stderr and "tr_beta_given" in bad.stderr, bad.stderr[-2000:]


def test_each_size_has_one_definition():
    """CasADi's tr_<k>_SZ_* macros are aliases of tr_dims.h's TR_<K>_SZ_* (they used to disagree)."""
    for name in _kernel_names():
        header = (GEN / f"tr_{name}.h").read_text()
        for key in ("SZ_ARG", "SZ_RES", "SZ_IW", "SZ_W"):
            assert f"#define tr_{name}_{key} TR_{name.upper()}_{key}\n" in header, (name, key)


# ----------------------------------------------------------------------------- the generator

def test_editing_one_template_or_module_rehashes_only_its_own_files(tmp_path):
    """A stub's docstring edit changes the hash of the two stubs alone; an edit of derive/mrac.py
    that of the kernels derived from it and tr_dims.h, and nothing of the interface or the stubs."""
    base = _digests(ROOT)
    repo = _copy_sources(tmp_path / "repo")
    _edit(repo / "derive" / "codegen" / "templates" / "kernels.pyi.jinja", '"""Typing stub of', '"""The typing stub of')
    changed = {n for n, d in _digests(repo).items() if base[n] != d}
    assert changed == set(STUBS)

    repo2 = _copy_sources(tmp_path / "repo2")
    with open(repo2 / "derive" / "mrac.py", "a") as f:
        f.write("\n# a comment\n")
    changed = {n for n, d in _digests(repo2).items() if base[n] != d}
    assert {"tr_mrac_rhs.c", "tr_lyapunov_p.h", "tr_mrac_rk4.c", "tr_dims.h"} <= changed
    assert not changed & {"tr_interface.h", "interface.py", "tr_rotation.c", "tr_beta.h", "tr_kernels.h", *STUBS}


def test_every_generated_file_names_its_template():
    for p in GEN.iterdir():
        m = re.search(r"Template: +(derive/codegen/templates/[\w.]+\.jinja)", p.read_text()[:1500])
        assert m and (ROOT / m.group(1)).is_file(), p.name


def test_the_manifest_names_each_function_once():
    """No entry re-wraps its source in a lambda or a helper: KERNELS holds no lambda, and an
    entry's outputs are its source's (the manifest's own functions are the RK4 compositions
    and beta's assembly of its parts, in MX and as beta_given's one SX graph)."""
    tree = ast.parse((ROOT / "derive" / "codegen" / "manifest.py").read_text())
    kernels_tuple = next(n for n in ast.walk(tree) if isinstance(n, ast.Assign)
                         and any(getattr(t, "id", "") == "KERNELS" for t in n.targets))
    assert not any(isinstance(n, ast.Lambda) for n in ast.walk(kernels_tuple))
    assert not any(isinstance(n, ast.keyword) and n.arg == "build" for n in ast.walk(kernels_tuple))
    helpers = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert helpers <= {"A", "_mrac_rk4", "_emod_rk4", "_fmin", "_beta", "_beta_given", "_beta_law", "_beta_parts"}, helpers


def test_hand_written_c_lives_in_cpp_and_templates_hold_no_c_of_their_own():
    templates = ROOT / "derive" / "codegen" / "templates"
    assert not (GEN / "tr_mrac_step.c").exists() and (CPP / "tr_mrac_step.c").is_file()
    for t in templates.glob("*.jinja"):
        text = t.read_text()
        assert "class Controller" not in text and "class Flight" not in text, t.name
        assert not re.search(r"^static \w+", text, re.M), f"{t.name} holds hand-written C"


def test_the_docs_table_is_the_manifest():
    from derive.codegen import generate
    text = (ROOT / "docs" / "kernels.md").read_text()
    assert generate.with_docs_table(text) == text, "run `make derive`: docs/kernels.md's kernel table is stale"


def test_the_errata_the_decisions_cite_are_in_docs():
    decisions = (ROOT / "docs" / "decisions.md").read_text()
    assert "shared/notes" not in decisions
    assert "docs/errata.md" in decisions
    errata = (ROOT / "docs" / "errata.md").read_text()
    cited = {int(n) for n in re.findall(r"^\| D-\d+b? \| (\d+)\.", decisions, re.M)}
    listed = {int(n) for n in re.findall(r"^### E(\d+)\b", errata, re.M)}
    assert cited and cited <= listed, cited - listed


def test_mrac_cites_tests_that_exist():
    for path in (ROOT / "derive").rglob("*.py"):
        for cite in re.findall(r"tests/(\w+\.py)", path.read_text()):
            assert (ROOT / "tests" / cite).is_file(), f"{path.name} cites tests/{cite}"
