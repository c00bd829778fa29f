"""Plain JSON of the runtime's records and the one number format of its Markdown tables.

``jsonable`` turns what the runtime computes (NumPy scalars and arrays, tuples, paths,
non-finite floats) into plain JSON values; ``write_json`` writes one file of it (strict JSON:
NaN and infinities never reach a file, they become null); ``fmt`` is a table cell.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["jsonable", "write_json", "fmt"]


def jsonable(x: object) -> Any:
    """x as plain JSON values, recursively: dict keys as str, tuples and arrays as lists, NumPy
    scalars as Python ones, int and float subclasses as int and float, paths as str, and
    non-finite floats as None. Other values are returned as they are."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, bool):
        return x
    if isinstance(x, int):
        return int(x)
    if isinstance(x, float):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, Path):
        return os.fspath(x)
    return x


def write_json(path: str | Path, obj: object) -> None:
    """Write ``jsonable(obj)`` to path as indented strict JSON with a final newline."""
    Path(path).write_text(json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n")


def fmt(x: float | None, spec: str = ".4g") -> str:
    """A number for a Markdown table: format(x, spec), or "—" for None (a metric with no value)."""
    return "—" if x is None else format(x, spec)
