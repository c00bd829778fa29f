"""Mutation checks: does the suite notice a plausible bug? (`make mutants`)

    .venv/bin/python tools/mutants.py [--dir tests/mutants] [--only NAME,...] [--list] [--keep DIR]
                                      [--timeout S] [--no-baseline]

Each mutant of tests/mutants/*.toml is one source edit a developer could really make (a flipped
sign, a dropped term, an off-by-one, a wrong comparison)::

    [[mutant]]
    name = "bvls-kkt-sign"              # unique over all files
    file = "cpp/tr_bvls.c"              # path in the repository
    original = "if (g < -tol)"          # exact text, found exactly once in the file
    replacement = "if (g > -tol)"
    tests = ["tests/test_bvls_c.py"]    # pytest node ids or files that should fail
    why = "the KKT test of a bound variable looks at the wrong side"

Mutants are applied one at a time in a scratch copy of the repository (never in the checkout):
the tracked and untracked-but-not-ignored files are copied to a temporary folder, a package
overlay ``site/tiltmrac`` there links to the copy's runtime/ and derive/ and holds the installed
extension modules, and PYTHONPATH puts it ahead of the installed package. A mutant in a C or C++
source (cpp/, generated/) is compiled first: the copy is configured once with CMake (the same
CMakeLists.txt, Release) and rebuilt incrementally by Ninja, and the overlay gets its modules.
Then the listed tests run (pytest -x); a failing run (or one past the timeout) kills the mutant,
a passing one lets it survive; the file is restored byte for byte before the next one.

A mutant whose original text is no longer found exactly once is *stale*: the source moved on and
the mutant must be rewritten. It is reported as an error, not skipped. Before any mutant, the
union of the listed tests runs once unmutated: a baseline that fails makes every result
meaningless, so the run stops there.

Exit status: 0 every mutant killed; 1 (SURVIVED) at least one survived; ExitCode.BAD_INPUT (2)
a mutants file is invalid or a mutant is stale, or the unmutated baseline fails.
"""
from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from runtime.core.exit_codes import ExitCode  # noqa: E402  (the repository's own table)

MUTANTS_DIR = ROOT / "tests" / "mutants"
SURVIVED = 1                                     # exit status: a mutant survived
COMPILED = (".c", ".h", ".cpp", ".hpp")          # sources that need the extension rebuilt
FIELDS = ("name", "file", "original", "replacement", "tests", "why")
EXTENSIONS = ("kernels", "kernels_f32")          # the modules CMakeLists.txt builds


class MutantError(ValueError):
    """An invalid mutants file or a stale mutant: one line naming the file, the mutant and why."""


@dataclass(frozen=True)
class Mutant:
    """One source edit and the tests that should notice it."""
    name: str
    file: str
    original: str
    replacement: str
    tests: tuple
    why: str
    source: str                                  # the .toml it came from

    @property
    def compiled(self) -> bool:
        return self.file.endswith(COMPILED)


# ------------------------------------------------------------------ the mutants files

def load_mutants(folder: Path = MUTANTS_DIR) -> list[Mutant]:
    """Every mutant of folder/*.toml, in file then list order; MutantError on a bad entry."""
    out, seen = [], {}
    for path in sorted(folder.glob("*.toml")):
        rel = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
        try:
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except tomllib.TOMLDecodeError as err:
            raise MutantError(f"{rel}: not valid TOML: {err}") from None
        unknown = sorted(set(data) - {"mutant"})
        if unknown:
            raise MutantError(f"{rel}: unknown top-level keys {unknown} (only [[mutant]] tables)")
        for i, entry in enumerate(data.get("mutant", [])):
            where = f"{rel}: mutant[{i}]"
            missing = [k for k in FIELDS if k not in entry]
            extra = sorted(set(entry) - set(FIELDS))
            if missing or extra:
                raise MutantError(f"{where}: missing {missing}, unknown {extra}")
            if not all(isinstance(entry[k], str) and entry[k] for k in FIELDS if k != "tests"):
                raise MutantError(f"{where}: name, file, original, replacement and why must be non-empty strings")
            if not (isinstance(entry["tests"], list) and entry["tests"] and
                    all(isinstance(t, str) and t.startswith("tests/") for t in entry["tests"])):
                raise MutantError(f"{where} ({entry['name']}): 'tests' must list pytest node ids under tests/")
            if entry["original"] == entry["replacement"]:
                raise MutantError(f"{where} ({entry['name']}): the replacement equals the original")
            if entry["name"] in seen:
                raise MutantError(f"{where}: the name '{entry['name']}' is taken by {seen[entry['name']]}")
            seen[entry["name"]] = rel
            out.append(Mutant(**{k: entry[k] for k in FIELDS if k != "tests"}, tests=tuple(entry["tests"]),
                              source=str(rel)))
    return out


def check_fresh(m: Mutant, tree: Path) -> str:
    """The text of m.file in tree; MutantError when the original is not found exactly once (stale)."""
    path = tree / m.file
    if not path.is_file():
        raise MutantError(f"{m.source}: mutant '{m.name}' is stale: {m.file} does not exist")
    text = path.read_text()
    n = text.count(m.original)
    if n != 1:
        raise MutantError(f"{m.source}: mutant '{m.name}' is stale: its original text is found {n} times "
                          f"in {m.file} (must be exactly once)")
    return text


# ------------------------------------------------------------------ the scratch copy

def repository_files(root: Path) -> list[str]:
    """Tracked plus untracked-but-not-ignored files (what the checkout holds as sources)."""
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=root, check=True,
                         capture_output=True).stdout.decode()
    return [p for p in out.split("\0") if p and (root / p).is_file()]


def installed_package() -> Path:
    """The installed tiltmrac folder (its extension modules are the unmutated build)."""
    import importlib.util
    spec = importlib.util.find_spec("tiltmrac")
    if spec is None or spec.origin is None:
        raise SystemExit("mutants: the tiltmrac package is not installed (make build)")
    return Path(spec.origin).parent


class Scratch:
    """A copy of the repository with a package overlay the tests import instead of the installed one."""

    def __init__(self, base: Path, log):
        self.dir, self.log = base, log
        self.site = base / "site"
        self.build_dir = base / "_cmake"
        self.configured = False
        for rel in repository_files(ROOT):
            dst = base / rel
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, dst)
        pkg = self.site / "tiltmrac"
        pkg.mkdir(parents=True)
        shutil.copy2(base / "runtime" / "package_init.py", pkg / "__init__.py")
        for sub in ("runtime", "derive"):
            (pkg / sub).symlink_to(base / sub, target_is_directory=True)
        for f in installed_package().iterdir():
            if f.name.startswith(EXTENSIONS) and f.suffix in (".so", ".pyi", ".pyd"):
                shutil.copy2(f, pkg / f.name)

    def env(self) -> dict:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(self.site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        return env

    def rebuild(self) -> None:
        """Compile the copy's extension modules (configure once; Ninja is incremental) into the overlay."""
        bin_dir = Path(sys.executable).parent
        if not self.configured:
            import pybind11
            cmd = [str(bin_dir / "cmake"), "-S", str(self.dir), "-B", str(self.build_dir), "-G", "Ninja",
                   "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_MAKE_PROGRAM={bin_dir / 'ninja'}",
                   f"-DPython_EXECUTABLE={sys.executable}", f"-Dpybind11_DIR={pybind11.get_cmake_dir()}"]
            self.log("  configuring the scratch build (once)")
            subprocess.run(cmd, check=True, capture_output=True)
            self.configured = True
        r = subprocess.run([str(bin_dir / "cmake"), "--build", str(self.build_dir)], capture_output=True, text=True)
        if r.returncode != 0:
            raise CompileError(r.stdout[-2000:] + r.stderr[-2000:])
        suffix = sysconfig.get_config_var("EXT_SUFFIX")
        for name in EXTENSIONS:
            shutil.copy2(self.build_dir / f"{name}{suffix}", self.site / "tiltmrac" / f"{name}{suffix}")


class CompileError(RuntimeError):
    """The mutated C did not compile (the compiler noticed: the mutant is killed)."""


# ------------------------------------------------------------------ running

def run_tests(scratch: Scratch, tests, timeout: float) -> tuple[str, float, str]:
    """('passed' | 'failed' | 'timeout' | 'error', seconds, the last lines of pytest's output)."""
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=", *tests]
    t0 = time.perf_counter()
    try:
        r = subprocess.run(cmd, cwd=scratch.dir, env=scratch.env(), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.perf_counter() - t0, ""
    tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-3:])
    # 1 failed; 2-4 (interrupted, internal, usage: e.g. a mutated module that no longer imports)
    # after a passing baseline mean the mutant broke the tests too; 5: nothing was collected
    outcome = "passed" if r.returncode == 0 else "error" if r.returncode == 5 else "failed"
    return outcome, time.perf_counter() - t0, tail


def mutate(scratch: Scratch, m: Mutant, timeout: float) -> tuple[str, float, str]:
    """Apply m in the copy, build if compiled, run its tests, restore; (verdict, seconds, detail)."""
    path = scratch.dir / m.file
    text = check_fresh(m, scratch.dir)
    t0 = time.perf_counter()
    try:
        path.write_text(text.replace(m.original, m.replacement))
        if m.compiled:
            try:
                scratch.rebuild()
            except CompileError as err:
                return "killed", time.perf_counter() - t0, "does not compile: " + err.args[0].splitlines()[-1]
        outcome, _, tail = run_tests(scratch, m.tests, timeout)
    finally:
        path.write_text(text)
    verdict = {"failed": "killed", "timeout": "killed", "passed": "survived"}.get(outcome, "error")
    return verdict, time.perf_counter() - t0, tail if outcome != "timeout" else f"timeout after {timeout:g} s"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="tools/mutants.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", type=Path, default=MUTANTS_DIR, help="the folder of *.toml mutants files")
    ap.add_argument("--only", help="comma-separated mutant names")
    ap.add_argument("--list", action="store_true", help="list the mutants and check none is stale; run nothing")
    ap.add_argument("--keep", type=Path, help="build the scratch copy in this (new) folder and keep it")
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per test run (a timeout kills)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the listed tests")
    args = ap.parse_args(argv)
    log = lambda *a: print(*a, flush=True)  # noqa: E731
    try:
        mutants = load_mutants(args.dir)
        if not mutants:
            raise MutantError(f"{args.dir}: no mutants (*.toml with [[mutant]] tables)")
        if args.only:
            names = args.only.split(",")
            unknown = sorted(set(names) - {m.name for m in mutants})
            if unknown:
                raise MutantError(f"--only: no mutant named {unknown}")
            mutants = [m for m in mutants if m.name in names]
        for m in mutants:                       # every stale mutant is an error before anything runs
            check_fresh(m, ROOT)
    except MutantError as err:
        print(f"mutants: {err}", file=sys.stderr)
        return ExitCode.BAD_INPUT
    if args.list:
        for m in mutants:
            log(f"{m.name:<34} {m.file:<34} {m.why}")
        log(f"{len(mutants)} mutants, none stale")
        return ExitCode.OK
    # the Python mutants first (no compiling), then the C ones; each C mutant's rebuild also
    # recompiles the file the previous one restored
    mutants.sort(key=lambda m: m.compiled)
    base = args.keep if args.keep else Path(tempfile.mkdtemp(prefix="tiltmrac-mutants-"))
    if args.keep:
        base.mkdir(parents=True)
    try:
        return run_all(Scratch(base, log), mutants, args, log)
    finally:
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)


def run_all(scratch: Scratch, mutants: list, args, log) -> int:
    t0 = time.perf_counter()
    if not args.no_baseline:
        tests = sorted({t for m in mutants for t in m.tests})
        outcome, secs, tail = run_tests(scratch, tests, args.timeout * 3)
        log(f"baseline: {len(tests)} test ids unmutated: {outcome} ({secs:.0f} s)")
        if outcome != "passed":
            print(f"mutants: the unmutated tests do not pass, results would mean nothing:\n{tail}", file=sys.stderr)
            return ExitCode.BAD_INPUT
    counts = {"killed": 0, "survived": 0, "error": 0}
    survivors = []
    for i, m in enumerate(mutants, 1):
        verdict, secs, detail = mutate(scratch, m, args.timeout)
        counts[verdict] += 1
        log(f"[{i:>2}/{len(mutants)}] {verdict.upper():<8} {m.name:<34} {secs:6.1f} s  {m.file}")
        if verdict != "killed":
            survivors.append(m)
            log(f"         why: {m.why}\n         tests: {' '.join(m.tests)}\n         {detail}")
    n = len(mutants)
    log(f"\n{counts['killed']} of {n} killed ({100 * counts['killed'] / max(n, 1):.1f} %), "
        f"{counts['survived']} survived, {counts['error']} errors; {time.perf_counter() - t0:.0f} s")
    for m in survivors:
        log(f"  not killed: {m.name} ({m.source})")
    if counts["error"]:
        return ExitCode.BAD_INPUT
    return SURVIVED if counts["survived"] else ExitCode.OK


if __name__ == "__main__":
    sys.exit(main())
