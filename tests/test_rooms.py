"""The runtime's rooms and what each may import (docs/runtime.md), read from the source by AST.

Every module of runtime/ belongs to one room (its first folder, or the module itself for
runtime/params.py, runtime/report.py and runtime/cli.py). A room imports the runtime only from
itself and the rooms ``ALLOWED`` lists; the neutral core imports no other room. Imports inside
functions count as much as those at the top, and the modules import no one in a cycle.
A planted violation in a copy of the tree shows the checks can fail.
"""
from __future__ import annotations

import ast
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "tiltmrac.runtime"

#: room -> the other rooms it may import (docs/runtime.md, "Rooms").
ALLOWED = {
    "core": set(),
    "params": {"core"},
    "mission": {"core", "params"},
    "sim": {"core", "params", "mission"},
    "report": {"core", "mission"},
    "link": {"core"},
    "flight": {"core", "params", "mission", "link"},
    "sitl": {"core", "params", "mission", "sim", "link"},
    "campaign": {"core", "params", "mission", "sim", "report"},
    "cli": {"core", "params", "mission", "sim", "report", "link", "flight", "sitl", "campaign"},
    "__init__": set(),
    "package_init": set(),
}


def module_name(path: Path, runtime: Path) -> str:
    """tiltmrac.runtime.<dotted> of a file below runtime/ (a package's __init__ is the package)."""
    parts = list(path.relative_to(runtime).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join([PACKAGE, *parts])


def room_of(module: str) -> str:
    """The room of a tiltmrac.runtime module: its first component below the package."""
    rest = module[len(PACKAGE):].lstrip(".")
    return rest.split(".")[0] if rest else "__init__"


def imports(path: Path, runtime: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every tiltmrac.runtime module the file imports, at any depth."""
    this = module_name(path, runtime)
    package = this if path.name == "__init__.py" else this.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(base + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            # "from . import x" may name a module x of the package: count it as such
            names = [base] + [f"{base}.{a.name}" for a in node.names if a.name != "*"]
        else:
            continue
        out += [(node.lineno, n) for n in names if n.startswith(PACKAGE + ".")]   # the package itself: no room
    return out


def modules(runtime: Path) -> dict[str, Path]:
    return {module_name(p, runtime): p for p in sorted(runtime.rglob("*.py"))}


def violations(runtime: Path) -> list[str]:
    """'file:line: room a imports room b (module)' for every import the room table forbids."""
    known = modules(runtime)
    out, seen = [], set()
    for mod, path in known.items():
        here = room_of(mod)
        if here not in ALLOWED:
            out.append(f"{path}: module of no room {here!r} (add it to ALLOWED and docs/runtime.md)")
            continue
        for line, target in imports(path, runtime):
            there = room_of(target)
            # a name imported from a module is not a module; one statement is one violation
            if there != here and there not in ALLOWED[here] and target in known and (path, line) not in seen:
                seen.add((path, line))
                out.append(f"{path}:{line}: room {here} imports room {there} ({target})")
    return out


def cycles(runtime: Path) -> list[list[str]]:
    """The import cycles among the tree's modules (each as the modules on it), by depth-first search."""
    known = modules(runtime)
    graph = {m: sorted({t for _, t in imports(p, runtime) if t in known and t != m}) for m, p in known.items()}
    for m in graph:                       # importing a.b.c runs a.b first: a package is not a dependency
        graph[m] = [t for t in graph[m] if not m.startswith(t + ".")]
    found, state = [], {}

    def visit(m, stack):
        state[m] = "open"
        stack.append(m)
        for t in graph[m]:
            if state.get(t) == "open":
                found.append(stack[stack.index(t):] + [t])
            elif t not in state:
                visit(t, stack)
        stack.pop()
        state[m] = "done"

    for m in graph:
        if m not in state:
            visit(m, [])
    return found


def test_every_room_imports_only_what_it_may():
    assert violations(ROOT / "runtime") == []


def test_every_import_names_a_module_of_the_tree():
    """Each ``from X import ...`` of the runtime names a module that exists (those inside functions
    run only when called, so a moved module would otherwise be found by a flight)."""
    runtime = ROOT / "runtime"
    known = modules(runtime)
    missing = []
    for mod, path in known.items():
        if mod == f"{PACKAGE}.package_init":          # installed as tiltmrac/__init__.py: its "." is tiltmrac
            continue
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
            elif isinstance(node, ast.Import):
                base = next((a.name for a in node.names if a.name.startswith(PACKAGE + ".")), "")
            else:
                continue
            if base.startswith(PACKAGE + ".") and base not in known:
                missing.append(f"{path.relative_to(ROOT)}:{node.lineno}: {base}")
    assert missing == []


def test_no_import_cycle():
    assert cycles(ROOT / "runtime") == []


def test_the_core_is_neutral():
    """The core imports no other room of the runtime (ALLOWED says so; checked on its own too)."""
    core = ROOT / "runtime" / "core"
    for path in core.rglob("*.py"):
        assert all(room_of(t) == "core" for _, t in imports(path, ROOT / "runtime")), path


def _copy(tmp_path):
    dst = tmp_path / "runtime"
    shutil.copytree(ROOT / "runtime", dst, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def _plant(path: Path, line: str) -> None:
    path.write_text(path.read_text() + f"\n\ndef _planted():\n    {line}\n")


def test_a_planted_violation_is_found(tmp_path):
    runtime = _copy(tmp_path)
    _plant(runtime / "core" / "metrics.py", "from ..sim import plant")
    _plant(runtime / "flight" / "runner.py", "from ..sim.flight import fly")
    _plant(runtime / "sim" / "plant.py", "import tiltmrac.runtime.flight.app")
    found = violations(runtime)
    assert any("core/metrics.py" in v and "room core imports room sim" in v for v in found), found
    assert any("flight/runner.py" in v and "room flight imports room sim" in v for v in found), found
    assert any("sim/plant.py" in v and "room sim imports room flight" in v for v in found), found
    assert len(found) == 3, found


def test_a_planted_cycle_is_found(tmp_path):
    runtime = _copy(tmp_path)
    _plant(runtime / "core" / "metrics.py", "from . import logio")
    _plant(runtime / "core" / "logio.py", "from .metrics import metrics")
    found = cycles(runtime)
    assert any({f"{PACKAGE}.core.metrics", f"{PACKAGE}.core.logio"} <= set(c) for c in found), found


#: Facts of the runtime that have one definition (docs/runtime.md): fact -> the spellings it had;
#: exactly one module-level assignment, class or function of runtime/ (or firmware/make_replay.py)
#: may define it under any of them.
ONE_DEFINITION = {
    "spin signs": ("SPIN_SIGNS",), "corners": ("CORNERS", "_CORNERS"), "law list": ("LAWS", "LAW_ORDER"),
    "law labels": ("LAW_LABEL",), "law styles": ("LAW_STYLE",), "exit codes": ("ExitCode",),
    "failsafe bits": ("FAILSAFE",), "AX-12A tick": ("RAD_PER_TICK",), "AX-12A range": ("TICKS_MAX",),
    "landing height": ("LANDED_HEIGHT_M",), "landing tilt": ("LANDED_TILT_RAD",),
    "real-time priority": ("RT_PRIORITY",), "frame inertia": ("frame_inertia", "frame_properties"),
    "json": ("jsonable", "_jsonable"), "table numbers": ("fmt", "_fmt"), "TOML text": ("read_toml",),
    "--set": ("parse_set", "_override"), "did you mean": ("did_you_mean",),
}


def definitions(paths) -> dict[str, list[str]]:
    """name -> 'file:line' of each module-level assignment, class or function defining it."""
    out: dict[str, list[str]] = {}
    for path in paths:
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                names = [node.name]
            elif isinstance(node, ast.Assign):
                names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                names = [node.target.id]
            else:
                continue
            for n in names:
                out.setdefault(n, []).append(f"{path.relative_to(ROOT)}:{node.lineno}")
    return out


#: Same name, another fact: params.LAWS are the controller's tr_law names (the C interface's).
OTHER_FACTS = ("runtime/params.py",)


def test_each_fact_is_defined_once():
    found = definitions([*sorted((ROOT / "runtime").rglob("*.py")), ROOT / "firmware" / "make_replay.py"])
    found["LAWS"] = [p for p in found.get("LAWS", []) if not p.startswith(OTHER_FACTS)]
    places = {fact: [p for n in names for p in found.get(n, [])] for fact, names in ONE_DEFINITION.items()}
    assert {fact: where for fact, where in places.items() if len(where) != 1} == {}
