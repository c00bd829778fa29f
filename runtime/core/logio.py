"""Flight logs on disk: DIR/log.parquet, DIR/run.json, DIR/metrics.json (docs/simulation.md).

``FlightLog`` is one run: one row per control step, the columns of the docs'
table in that order (``COLUMNS``), float64 except ``status`` (int32, the TR_*
bits of cpp/tr_controller.h), and optionally ``extra`` columns after them (a real
flight's mode, loop period, link ages, ...; metrics and the report ignore them).
``write_run`` writes a simulated run's directory, ``write_flight_run`` one without
a Scenario (a real flight, runtime/flight/flightlog.py); both are given the run's
metrics (runtime/core/metrics.py computes them: writing computes nothing). ``read_run``
reads either back; the Parquet round trip is exact (bit for bit, NaN included), extras too.

A run directory is never overwritten by accident: ``check_out_dir`` refuses an
existing non-empty directory (or a file, or the empty path) unless forced, and
``staged_dir`` writes into a temporary sibling that replaces DIR in one rename once
everything is written, so a command that fails leaves the file system as it was.
``read_run`` checks what it reads and raises ``RunDirError`` naming the file.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .jsonio import write_json
from .schema import InputError

__all__ = ["COLUMNS", "FlightLog", "RunPaths", "RunDirError", "zeros_columns", "write_run", "write_flight_run",
           "read_run", "check_out_dir", "staged_dir", "claim_out_dir"]


class RunDirError(InputError):
    """A run directory that cannot be written (it holds files) or read (a file missing, empty or corrupt).

    ``source`` names the directory or file (or the --out option with it), ``reason`` the problem.
    """


def _axes(prefix, names):
    return tuple(f"{prefix}_{n}" for n in names)


_Q = ("x", "y", "z", "phi", "theta", "psi")
_PROP = ("1", "2", "3", "4")

#: The FlightLog columns, in docs/simulation.md's order.
COLUMNS = (("t",) + _axes("q", _Q) + _axes("qdot", _Q) + _axes("q_ref", _Q)
           + tuple(f"e_{i}" for i in range(1, 13)) + ("h", "V", "dtheta_norm")
           + _axes("u", ("Fx", "Fz", "Mx", "My", "Mz"))
           + _axes("T_cmd", _PROP) + _axes("alpha_cmd", _PROP) + _axes("T", _PROP) + _axes("alpha", _PROP)
           + _axes("F_cmd", "xyz") + _axes("F", "xyz") + ("rope_tension", "cart_x", "cart_y", "status"))

_INT_COLUMNS = ("status",)
_META_LAW, _META_SCENARIO = b"tiltmrac.law", b"tiltmrac.scenario"


def zeros_columns(n: int) -> dict:
    """A dict of zero columns of length n, in COLUMNS order (float64; status int32)."""
    return {c: np.zeros(n, dtype=np.int32 if c in _INT_COLUMNS else np.float64) for c in COLUMNS}


@dataclass
class FlightLog:
    """One simulated run.

    columns: name -> (N,) array, exactly COLUMNS in that order (float64, status
    int32; values that cast exactly are converted). law: the scenario law name
    (crmrac | emod | pd | locked). scenario: the scenario's name. completed: False
    when the run stopped early; failure: None or why ("ground", "diverged",
    "attitude"; a flight's own reasons, "interrupted"). wall_s: s, wall time of
    the run. meta: JSON-safe extras. extra: name -> (N,) array, columns beyond
    COLUMNS (names not among them; 1-D, numeric or bool, dtype kept as given),
    stored after the standard ones; metrics and the report do not read them.
    """
    columns: dict
    law: str
    scenario: str
    completed: bool
    failure: str | None
    wall_s: float
    meta: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def __post_init__(self):
        self.columns = _checked_columns(self.columns)
        self.extra = _checked_extra(self.extra, self.steps)
        if self.completed and self.failure is not None:
            raise ValueError(f"FlightLog: a completed run has no failure, got {self.failure!r}")

    @property
    def steps(self) -> int:
        """Number of logged control steps (rows)."""
        return int(self.columns["t"].size)


def _checked_columns(columns):
    names = tuple(columns)
    if names != COLUMNS:
        missing = [c for c in COLUMNS if c not in columns]
        extra = [c for c in names if c not in COLUMNS]
        raise ValueError(f"FlightLog columns must be exactly docs/simulation.md's, in order; missing "
                         f"{missing}, unknown {extra}" + ("" if missing or extra else ", order differs"))
    out, n = {}, None
    for name, values in columns.items():
        out[name] = _exact_cast(name, values, np.int32 if name in _INT_COLUMNS else np.float64)
        if n is None:
            n = out[name].size
        elif out[name].size != n:
            raise ValueError(f"FlightLog column {name!r} has {out[name].size} rows, 't' has {n}")
    return out


def _checked_extra(extra, n):
    out = {}
    for name, values in extra.items():
        if not isinstance(name, str) or name in COLUMNS:
            raise ValueError(f"FlightLog extra column {name!r} must be a str not among the standard columns")
        a = np.asarray(values)
        if a.ndim != 1 or a.dtype.kind not in "biuf":
            raise ValueError(f"FlightLog extra column {name!r} must be 1-D numeric or bool, "
                             f"got shape {a.shape} of {a.dtype}")
        if a.size != n:
            raise ValueError(f"FlightLog extra column {name!r} has {a.size} rows, 't' has {n}")
        out[name] = a
    return out


def _exact_cast(name, values, dtype):
    a = np.asarray(values)
    if a.ndim != 1:
        raise ValueError(f"FlightLog column {name!r} must be 1-D, got shape {a.shape}")
    if a.dtype == dtype:
        return a
    if a.dtype.kind in "iuf":
        with np.errstate(invalid="ignore", over="ignore"):
            b = a.astype(dtype)
        if np.array_equal(b, a, equal_nan=np.dtype(dtype).kind == "f"):
            return b
    raise ValueError(f"FlightLog column {name!r} must be {np.dtype(dtype).name}, got {a.dtype} "
                     "values that do not convert exactly")


class RunPaths(NamedTuple):
    """The files of a run directory."""
    log: Path
    run: Path
    metrics: Path


def write_run(out_dir: str | Path, log: FlightLog, scenario: Any, metrics: dict) -> RunPaths:
    """Write DIR/log.parquet, DIR/run.json and DIR/metrics.json; return their paths.

    out_dir: created if needed. log: the run. scenario: the Scenario flown (its
    name must be log.scenario; run.json records its effective values flown with
    log.law, its overrides, seed and file). metrics: the run's metrics.json dict
    (runtime/core/metrics.py ``metrics`` of log with the scenario's motors.T_max, the
    thrust the motors can give: the "available thrust" of the paper's Fig. 8).
    """
    if scenario.name != log.scenario:
        raise ValueError(f"write_run: the log is of scenario {log.scenario!r}, not {scenario.name!r}")
    flown = scenario if scenario.law == log.law else scenario.with_law(log.law)
    return _write_dir(out_dir, log, _run_record(log, flown), metrics)


def write_flight_run(out_dir: str | Path, log: FlightLog, *, metrics: dict, record: dict | None = None) -> RunPaths:
    """Write a run directory without a Scenario (a real flight): the same three files.

    metrics: the metrics.json dict (runtime/core/metrics.py ``metrics`` of log, with the
    per-propeller T_max that meta["T_max"] gives the report's Fig. 8, over the rows that
    count). record: JSON-safe keys added to run.json beside scenario, law, steps,
    completed, failure, wall_s, columns, extra_columns, meta and tiltmrac_version
    (a clash raises ValueError).
    """
    base = _base_record(log)
    clash = sorted(set(base) & set(record or {}))
    if clash:
        raise ValueError(f"write_flight_run: record keys {clash} are run.json's own")
    return _write_dir(out_dir, log, {**base, **(record or {})}, metrics)


def _write_dir(out_dir, log, record, metrics):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = RunPaths(out / "log.parquet", out / "run.json", out / "metrics.json")
    _write_parquet(paths.log, log)
    write_json(paths.run, record)
    write_json(paths.metrics, metrics)
    return paths


def read_run(run_dir: str | Path) -> tuple[FlightLog, dict]:
    """Read a run directory written by ``write_run`` or ``write_flight_run``: (FlightLog, metrics dict).

    Columns of log.parquet beyond COLUMNS come back in ``FlightLog.extra``, in
    file order. Raises RunDirError naming the file: a missing, empty, truncated or
    corrupt log.parquet, run.json or metrics.json, a run.json without its keys,
    log.parquet and run.json that disagree (law, scenario, steps, extra columns).
    """
    d = Path(run_dir)
    table = _read_parquet(d / "log.parquet")
    run = _read_json_object(d / "run.json")
    metrics = _read_json_object(d / "metrics.json")
    _check_run_record(d / "run.json", run)
    try:
        columns = {name: table.column(name).to_numpy() for name in table.column_names if name in COLUMNS}
        extra = {name: table.column(name).to_numpy() for name in table.column_names if name not in COLUMNS}
    except Exception as err:            # pyarrow: a column it cannot convert
        raise RunDirError(None, source=d / 'log.parquet', reason=f"unreadable column ({_first_line(err)})") from None
    if list(extra) != run.get("extra_columns", list(extra)):
        raise RunDirError(None, source=d,
                          reason=f"log.parquet has extra columns {list(extra)}, run.json {run['extra_columns']}")
    meta = table.schema.metadata or {}
    got = (meta.get(_META_LAW, b"").decode(errors="replace"), meta.get(_META_SCENARIO, b"").decode(errors="replace"))
    if got != (run["law"], run["scenario"]):
        raise RunDirError(None, source=d,
                          reason=f"log.parquet is of {got}, run.json of {(run['law'], run['scenario'])}")
    try:
        log = FlightLog(columns=columns, law=run["law"], scenario=run["scenario"], completed=run["completed"],
                        failure=run["failure"], wall_s=run["wall_s"], meta=run.get("meta") or {}, extra=extra)
    except ValueError as err:
        raise RunDirError(None, source=d / 'log.parquet', reason=_first_line(err)) from None
    if log.steps != run["steps"]:
        raise RunDirError(None, source=d, reason=f"log.parquet has {log.steps} rows, run.json says {run['steps']}")
    return log, metrics


#: run.json keys read_run needs -> the JSON types they may have (None: null allowed).
_RUN_KEYS = {"scenario": (str,), "law": (str,), "steps": (int,), "completed": (bool,),
             "failure": (str, type(None)), "wall_s": (int, float, type(None))}


def _check_run_record(path, run):
    for key, types in _RUN_KEYS.items():
        if key not in run:
            raise RunDirError(None, source=path, reason=f"missing key {key!r}")
        value = run[key]
        if not isinstance(value, types) or (isinstance(value, bool) and bool not in types):
            names = " or ".join("null" if t is type(None) else t.__name__ for t in types)
            raise RunDirError(None, source=path, reason=f"{key!r} must be {names}, got {value!r:.60}")
    if run["steps"] < 0:
        raise RunDirError(None, source=path, reason=f"'steps' must be >= 0, got {run['steps']}")
    if run["completed"] and run["failure"] is not None:
        raise RunDirError(None, source=path,
                          reason=f"'failure' must be null in a completed run, got {run['failure']!r:.60}")
    for key, kind in (("meta", dict), ("extra_columns", list)):
        if key in run and not isinstance(run[key], kind):
            raise RunDirError(None, source=path,
                              reason=f"{key!r} must be a JSON {'object' if kind is dict else 'array'}")


def _read_parquet(path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.is_file():
        raise _missing(path)
    try:
        return pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise RunDirError(None, source=path, reason=f"not a readable Parquet file ({_first_line(err)})") from None


def _read_json_object(path):
    """A JSON object from path; RunDirError naming the file for a missing, empty, non-UTF-8 or bad file."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise _missing(path) from None
    except UnicodeDecodeError:
        raise RunDirError(None, source=path, reason="not UTF-8 text (a JSON file was expected)") from None
    except OSError as err:
        raise RunDirError(None, source=path, reason=f"cannot read ({err.strerror or err})") from None
    if not text.strip():
        raise RunDirError(None, source=path, reason="empty (a JSON object was expected)")
    try:
        obj = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as err:
        raise RunDirError(None, source=path, reason=f"not valid JSON ({_first_line(err)})") from None
    if not isinstance(obj, dict):
        raise RunDirError(None, source=path, reason=f"must hold a JSON object, got {type(obj).__name__}")
    return obj


def _missing(path):
    return FileNotFoundError(2, "No such file (not a run directory)", os.fspath(path))


def _first_line(err):
    text = " ".join(str(err).split())
    return text if len(text) <= 200 else text[:197] + "..."


# ------------------------------------------------------------------ output directories

def check_out_dir(out: str | Path, *, force: bool = False, what: str = "--out") -> Path:
    """The output directory ``out`` as a Path if a command may write it; else RunDirError.

    Refused: the empty path (it would mean the current directory), a path that is
    a file, an existing directory that holds anything, unless ``force`` (then it
    is replaced as a whole once the new one is complete). A missing or empty
    directory is fine. Nothing is created here.
    """
    text = os.fspath(out)
    if not str(text).strip():
        raise RunDirError(None, source=f"{what} ''",
                          reason="empty path (name a directory; '.' would write into the current one)")
    path = Path(text)
    if path.exists() or path.is_symlink():
        if not path.is_dir():
            raise RunDirError(None, source=f"{what} {path}", reason="exists and is not a directory")
        if not force and any(path.iterdir()):
            raise RunDirError(None, source=f"{what} {path}",
                              reason="exists and is not empty; choose a new directory or pass --force "
                              "to replace it")
    return path


@contextlib.contextmanager
def staged_dir(out: str | Path, *, force: bool = False, what: str = "--out") -> Iterator[Path]:
    """Yield a new temporary sibling directory of ``out``; when the block ends normally it becomes ``out``.

    ``out`` is checked first (check_out_dir) and again before the swap. An existing
    empty ``out`` is replaced by the rename; with ``force`` a non-empty one is moved
    aside, the new one renamed in, then the old one deleted. If the block raises,
    the temporary directory and any parent created for it are removed, so the file
    system is as it was.
    """
    final = check_out_dir(out, force=force, what=what)
    created = _make_parents(final.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
    tmp.chmod(0o777 & ~_umask())                  # mkdtemp's 0700 would outlive the rename
    try:
        yield tmp
        _swap_in(tmp, check_out_dir(final, force=force, what=what))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for d in created:
            with contextlib.suppress(OSError):
                d.rmdir()
        raise


def claim_out_dir(out: str | Path, *, force: bool = False, what: str = "--out") -> Path:
    """Create ``out`` for a command that writes into it as it goes (a real flight's log).

    Checked as by check_out_dir; with ``force`` an existing ``out`` is deleted first.
    Call it only when the command is about to write (the flight starts).
    """
    final = check_out_dir(out, force=force, what=what)
    if force and final.is_dir():
        _remove_dir(final)
    final.mkdir(parents=True, exist_ok=True)
    return final


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _make_parents(parent: Path) -> list:
    """mkdir -p parent; return the directories created, deepest first."""
    missing = []
    p = parent.absolute()
    while not p.exists():
        missing.append(p)
        p = p.parent
    parent.mkdir(parents=True, exist_ok=True)
    return missing


def _swap_in(tmp: Path, final: Path) -> None:
    if final.is_dir() and any(final.iterdir()):
        old = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".old", dir=final.parent))
        os.replace(final, old / final.name)
        os.replace(tmp, final)
        shutil.rmtree(old)
    else:
        os.replace(tmp, final)          # rename(2) replaces an empty directory


def _remove_dir(path: Path) -> None:
    if path.is_symlink():
        path.unlink()
    else:
        shutil.rmtree(path)


def _write_parquet(path, log):
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table({name: pa.array(values) for name, values in (*log.columns.items(), *log.extra.items())})
    table = table.replace_schema_metadata({_META_LAW: log.law.encode(), _META_SCENARIO: log.scenario.encode()})
    pq.write_table(table, os.fspath(path))


def _run_record(log, scenario):
    return {**_base_record(log), "overrides": list(scenario.overrides), "seed": scenario.seed,
            "scenario_path": scenario.path, "effective": scenario.to_toml_dict()}


def _base_record(log):
    return {"scenario": log.scenario, "law": log.law, "steps": log.steps, "completed": log.completed,
            "failure": log.failure, "wall_s": float(log.wall_s), "columns": list(COLUMNS),
            "extra_columns": list(log.extra), "meta": log.meta, "tiltmrac_version": _version()}


def _version():
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("tiltmrac")
    except PackageNotFoundError:
        return None


