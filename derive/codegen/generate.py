"""The code-generation driver behind ``make derive``.

Builds every kernel of the manifest, emits its C through CasADi, renders the
jinja2 glue (size header, umbrella header, pybind11 binding, typing stubs), the C
interface of derive/interface.py (tr_interface.h, interface.py) and the kernel
table of docs/kernels.md, and writes only files whose bytes changed, so a rerun
leaves mtimes alone.

Every generated file names its template and carries a sha256 over its own inputs
only (``plan()``): a kernel's file over the derive/ modules its derivation imports,
its manifest entry and the code generator; the stubs over the interface, the
bound entries and the hand-written stub fragments of cpp/. Editing one input
rewrites the files made from it, not all of them.
"""
from __future__ import annotations

import ast
import hashlib
import inspect
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import jinja2
import sympy as sp

from . import casadi_c, render_interface
from .manifest import KERNELS

DERIVE_DIR = Path(__file__).resolve().parents[1]
REPO = DERIVE_DIR.parent
TEMPLATES = Path(__file__).resolve().parent / "templates"
DOCS_TABLE = REPO / "docs" / "kernels.md"
TABLE_BEGIN = "<!-- kernel table: written by make derive from derive/codegen/manifest.py -->"
TABLE_END = "<!-- end of the kernel table -->"
#: The code generator itself: an input of every kernel's file.
ENGINE = ("derive/codegen/generate.py", "derive/codegen/casadi_c.py", "derive/codegen/sympy_to_casadi.py")
INTERFACE = ("derive/interface.py", "derive/symbols.py", "derive/codegen/render_interface.py",
             "derive/codegen/generate.py")
#: Hand-written stubs of what cpp/ binds by hand, appended to the generated stubs (Flight: double only).
FRAGMENTS = {"kernels.pyi": ("cpp/bind_allocation.pyi", "cpp/bind_controller.pyi", "cpp/sim/bind_sim.pyi"),
             "kernels_f32.pyi": ("cpp/bind_allocation.pyi", "cpp/bind_controller.pyi")}
TOOLS = f"sympy {sp.__version__}, casadi {ca.__version__}, jinja2 {jinja2.__version__}"  # type: ignore[attr-defined]  # casadi's stubs omit the __version__ the module has


@dataclass(frozen=True)
class Output:
    """One generated file: its template and what its bytes depend on (repo paths, entry names)."""
    name: str
    template: str
    files: tuple
    entries: tuple = ()
    needs_casadi: bool = False


# ----------------------------------------------------------------------------- inputs and hashes

def derive_imports(path: Path) -> set[Path]:
    """The derive/ modules a module imports relatively (directly)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if not (isinstance(node, ast.ImportFrom) and node.level > 0):
            continue
        base = path.parent
        for _ in range(node.level - 1):
            base = base.parent
        stems = [node.module] if node.module else [a.name for a in node.names]
        for stem in stems:
            target = base.joinpath(*stem.split("."))
            for cand in (target.with_suffix(".py"), target / "__init__.py"):
                if cand.is_file() and DERIVE_DIR in cand.parents:
                    found.add(cand)
    return found


def module_closure(path: Path) -> set[Path]:
    """path and every derive/ module it imports, transitively."""
    seen, todo = set(), [path]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(derive_imports(p))
    return seen


def kernel_files(name: str, by_name: dict) -> set[str]:
    """Repo paths the kernel's C depends on: its derivation's modules (and those of the
    kernels it composes) and the code generator."""
    k = by_name[name]
    source = inspect.getsourcefile(k.source)
    if source is None:
        raise ValueError(f"kernel {name}: the source of {k.source!r} is not a Python file")
    paths = module_closure(Path(source))
    out = {p.relative_to(REPO).as_posix() for p in paths} | set(ENGINE)
    for other in k.composes:
        out |= kernel_files(other, by_name)
    return out


def entry_closure(name: str, by_name: dict) -> set[str]:
    k = by_name[name]
    return {name}.union(*(entry_closure(o, by_name) for o in k.composes))


def plan() -> list[Output]:
    """Every generated file with its template and inputs (cheap: builds nothing)."""
    by_name = {k.name: k for k in KERNELS}
    box = "derive/codegen/templates/_box.jinja"
    out = []
    for k in KERNELS:
        files, entries = kernel_files(k.name, by_name), tuple(sorted(entry_closure(k.name, by_name)))
        for ext in ("c", "h"):
            out.append(Output(f"tr_{k.name}.{ext}", f"kernel.{ext}.jinja", tuple(sorted(files | {box})),
                              entries, needs_casadi=True))
    everything = set().union(*(kernel_files(k.name, by_name) for k in KERNELS))
    bound = tuple(k.name for k in KERNELS if k.bind)
    out += [
        Output("tr_dims.h", "tr_dims.h.jinja", tuple(sorted(everything | {box, "derive/symbols.py",
                                                                          "derive/codegen/render_interface.py"})),
               tuple(by_name), needs_casadi=True),
        Output("tr_kernels.h", "tr_kernels.h.jinja", (box, "derive/codegen/generate.py"), tuple(by_name)),
        Output("bind_kernels.cpp", "bind_kernels.cpp.jinja", (box, "derive/codegen/generate.py"), bound),
        Output("tr_interface.h", "tr_interface.h.jinja", tuple(sorted(set(INTERFACE) | {box}))),
        Output("interface.py", "interface.py.jinja", INTERFACE),
    ]
    for stub, fragments in FRAGMENTS.items():
        out.append(Output(stub, "kernels.pyi.jinja", INTERFACE + fragments, bound))
    return out


def input_digest(o: Output) -> str:
    """sha256 (16 hex) over the output's template, files, manifest entries and tool versions."""
    by_name = {k.name: k for k in KERNELS}
    h = hashlib.sha256()
    for rel in (f"derive/codegen/templates/{o.template}",) + o.files:
        h.update(rel.encode() + b"\0" + (REPO / rel).read_bytes() + b"\0")
    for name in o.entries:
        k = by_name[name]
        h.update(k.description().encode() + b"\0")
        if k.compose is not None:
            h.update(inspect.getsource(k.compose).encode() + b"\0")
    h.update(TOOLS.encode())
    return h.hexdigest()[:16]


def inputs_lines(o: Output, digest: str, width: int = 88) -> list[str]:
    """The box's Inputs: text, wrapped: digest, files, entries, tools."""
    entries = f"manifest entr{'y' if len(o.entries) == 1 else 'ies'} {', '.join(o.entries)}; " if o.entries else ""
    if len(o.entries) == len(KERNELS) > 1:
        entries = "every manifest entry; "
    text = f"derivation sha256 {digest} over {', '.join(o.files)}; {entries}{TOOLS}"
    return textwrap.wrap(text, width, break_on_hyphens=False)


# ----------------------------------------------------------------------------- rendering

def environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATES), undefined=jinja2.StrictUndefined,
                              keep_trailing_newline=True, trim_blocks=True, lstrip_blocks=True)


class Registry:
    """Builds CasADi functions on demand and caches them (composed kernels call others)."""

    def __init__(self):
        self.by_name = {k.name: k for k in KERNELS}
        self.functions: dict[str, ca.Function] = {}

    def __call__(self, name: str) -> ca.Function:
        if name not in self.functions:
            self.functions[name] = casadi_c.casadi_function(self.by_name[name], self)
        return self.functions[name]


def fragment(rel: str) -> str:
    """A hand-written stub fragment without its leading comment, named by its path."""
    lines = (REPO / rel).read_text().splitlines()
    while lines and (lines[0].startswith("#") or not lines[0].strip()):
        lines.pop(0)
    return f"# {rel}\n" + "\n".join(lines) + "\n"


def emitted(log) -> dict:
    """Kernel name -> (casadi_c.Emitted), every kernel through CasADi."""
    reg, out = Registry(), {}
    for k in KERNELS:
        t0 = time.perf_counter()
        out[k.name] = casadi_c.emit(k, reg(k.name))
        log(f"  tr_{k.name:<24} {out[k.name].n_instructions:>6} ops  {time.perf_counter() - t0:6.2f} s")
    return out


def render_all(log=print, only=None) -> dict[str, str]:
    """Every generated file's name -> text (or only the names in only)."""
    env, outputs = environment(), [o for o in plan() if only is None or o.name in only]
    c_out = emitted(log) if any(o.needs_casadi for o in outputs) else {}
    infos: list[dict[str, Any]] = [{"k": k, "ops": c_out[k.name].n_instructions if c_out else None,
              "sizes": c_out[k.name].sizes if c_out else None} for k in KERNELS]
    by_name = {i["k"].name: i for i in infos}
    iface = render_interface.context()
    files = {}
    for o in outputs:
        digest = input_digest(o)
        ctx = {"template": o.template, "inputs_lines": inputs_lines(o, digest), "kernels": infos, **iface}
        if o.name.startswith("tr_") and o.name[3:].rsplit(".", 1)[0] in by_name and o.template.startswith("kernel."):
            name, ext = o.name[3:].rsplit(".", 1)
            ctx.update(by_name[name], body=getattr(c_out[name], ext))
        elif o.name == "tr_interface.h":
            ctx.update(summary="the structs, enums, status bits and field tables of the control step's C API",
                       derived_by="derive.interface")
        elif o.name.endswith(".pyi"):
            f32 = o.name == "kernels_f32.pyi"
            ctx.update(module="kernels_f32" if f32 else "kernels", real_dtype="float32" if f32 else "float64",
                       fragments=[fragment(rel) for rel in FRAGMENTS[o.name]],
                       precision_note="the float build: casadi_real = float; kernels take and return float64 "
                                      "arrays, the structs' arrays are float32 views; no Flight" if f32 else
                                      "float64 arrays in and out")
        files[o.name] = env.get_template(o.template).render(**ctx)
    if "tr_dims.h" in files:
        check_unique_macros(files["tr_dims.h"])
    return files


def docs_table() -> str:
    """The kernel table of docs/kernels.md (the bound kernels of the manifest)."""
    return environment().get_template("kernels.md.jinja").render(kernels=[k for k in KERNELS if k.bind])


def with_docs_table(text: str) -> str:
    """docs/kernels.md's text with the part between TABLE_BEGIN and TABLE_END made anew."""
    head, rest = text.split(TABLE_BEGIN, 1)
    _, tail = rest.split(TABLE_END, 1)
    return f"{head}{TABLE_BEGIN}\n{docs_table()}{TABLE_END}{tail}"


def check_unique_macros(header: str) -> None:
    """Two arguments whose names differ only in case must not collide in tr_dims.h."""
    names = [line.split()[1] for line in header.splitlines() if line.startswith("#define ")]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"tr_dims.h would define these macros twice: {dup}")


def write(files: dict[str, str], out_dir: Path, prune: bool = True) -> list[str]:
    """Write changed files; with prune, delete tr_* files no longer generated; return the names
    that changed."""
    out_dir.mkdir(parents=True, exist_ok=True)
    changed = []
    for name, text in files.items():
        path = out_dir / name
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
            changed.append(name)
    for path in out_dir.glob("tr_*.[ch]") if prune else ():
        if path.name not in files:
            path.unlink()
            changed.append(path.name)
    return changed


def main(argv=None) -> int:
    import argparse
    ap = argparse.ArgumentParser(prog="python -m derive", description=__doc__)
    default_out = REPO / "generated"
    ap.add_argument("--out", type=Path, default=default_out, help="output folder")
    ap.add_argument("--only", help="comma-separated file names: render and write just these")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    log = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    only = set(args.only.split(",")) if args.only else None
    unknown = only - {o.name for o in plan()} if only else set()
    if unknown:
        print(f"python -m derive: --only: no generated file named {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    log(f"deriving {len(KERNELS)} kernels into {args.out}")
    changed = write(render_all(log, only), args.out, prune=only is None)
    if args.out.resolve() == default_out.resolve() and only is None:
        text = DOCS_TABLE.read_text()
        if with_docs_table(text) != text:
            DOCS_TABLE.write_text(with_docs_table(text))
            changed.append("docs/kernels.md")
    log(f"done in {time.perf_counter() - t0:.1f} s; {len(changed)} file(s) changed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
