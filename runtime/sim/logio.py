"""Flight logs on disk: DIR/log.parquet, DIR/run.json, DIR/metrics.json (docs/simulation.md).

``FlightLog`` is one run: one row per control step, the columns of the docs'
table in that order (``COLUMNS``), float64 except ``status`` (int32, the TR_*
bits of cpp/tr_controller.h), and optionally ``extra`` columns after them (a real
flight's mode, loop period, link ages, ...; metrics and the report ignore them).
``write_run`` writes a simulated run's directory, ``write_flight_run`` one without
a Scenario (a real flight, runtime/flight/flightlog.py); ``read_run`` reads either
back; the Parquet round trip is exact (bit for bit, NaN included), extras too.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = ["COLUMNS", "FlightLog", "RunPaths", "zeros_columns", "write_run", "write_flight_run",
           "read_run"]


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


def write_run(out_dir, log: FlightLog, scenario) -> RunPaths:
    """Write DIR/log.parquet, DIR/run.json and DIR/metrics.json; return their paths.

    out_dir: created if needed. log: the run. scenario: the Scenario flown (its
    name must be log.scenario; run.json records its effective values flown with
    log.law, its overrides, seed and file). metrics use motors.T_max, the thrust
    the motors can give (the "available thrust" of the paper's Fig. 8).
    """
    if scenario.name != log.scenario:
        raise ValueError(f"write_run: the log is of scenario {log.scenario!r}, not {scenario.name!r}")
    flown = scenario if scenario.law == log.law else scenario.with_law(log.law)
    return _write_dir(out_dir, log, _run_record(log, flown), scenario.motors["T_max"])


def write_flight_run(out_dir, log: FlightLog, *, T_max: float, record: dict | None = None,
                     metric_rows=None) -> RunPaths:
    """Write a run directory without a Scenario (a real flight): the same three files.

    T_max: N, per-propeller thrust limit for the metrics (and the report's Fig. 8,
    through meta["T_max"], which should say the same). record: JSON-safe keys
    added to run.json beside scenario, law, steps, completed, failure, wall_s,
    columns, extra_columns, meta and tiltmrac_version (a clash raises ValueError).
    metric_rows: the rows the metrics count (metrics.metrics ``rows``; None: all).
    """
    base = _base_record(log)
    clash = sorted(set(base) & set(record or {}))
    if clash:
        raise ValueError(f"write_flight_run: record keys {clash} are run.json's own")
    return _write_dir(out_dir, log, {**base, **(record or {})}, T_max, metric_rows)


def _write_dir(out_dir, log, record, T_max, metric_rows=None):
    from .metrics import metrics           # metrics imports this module

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = RunPaths(out / "log.parquet", out / "run.json", out / "metrics.json")
    _write_parquet(paths.log, log)
    _write_json(paths.run, record)
    _write_json(paths.metrics, metrics(log, T_max=T_max, rows=metric_rows))
    return paths


def read_run(run_dir):
    """Read a run directory written by ``write_run`` or ``write_flight_run``: (FlightLog, metrics dict).

    Columns of log.parquet beyond COLUMNS come back in ``FlightLog.extra``, in
    file order. Raises FileNotFoundError for a missing file, ValueError when
    log.parquet and run.json disagree (law, scenario, steps, extra columns).
    """
    import pyarrow.parquet as pq

    d = Path(run_dir)
    table = pq.read_table(d / "log.parquet")
    run = json.loads((d / "run.json").read_text())
    metrics = json.loads((d / "metrics.json").read_text())
    columns = {name: table.column(name).to_numpy() for name in table.column_names if name in COLUMNS}
    extra = {name: table.column(name).to_numpy() for name in table.column_names if name not in COLUMNS}
    if list(extra) != run.get("extra_columns", list(extra)):
        raise ValueError(f"{d}: log.parquet has extra columns {list(extra)}, run.json {run['extra_columns']}")
    meta = table.schema.metadata or {}
    got = (meta.get(_META_LAW, b"").decode(), meta.get(_META_SCENARIO, b"").decode())
    if got != (run["law"], run["scenario"]):
        raise ValueError(f"{d}: log.parquet is of {got}, run.json of {(run['law'], run['scenario'])}")
    log = FlightLog(columns=columns, law=run["law"], scenario=run["scenario"], completed=run["completed"],
                    failure=run["failure"], wall_s=run["wall_s"], meta=run.get("meta", {}), extra=extra)
    if log.steps != run["steps"]:
        raise ValueError(f"{d}: log.parquet has {log.steps} rows, run.json says {run['steps']}")
    return log, metrics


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


def _write_json(path, obj):
    Path(path).write_text(json.dumps(_jsonable(obj), indent=2, allow_nan=False) + "\n")


def _jsonable(x):
    """Plain JSON values: NumPy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return os.fspath(x)
    return x
