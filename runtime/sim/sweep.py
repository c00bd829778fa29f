"""One key swept over values, every law flown at each: where the paper's gains stop flying.

    tiltmrac sweep SCENARIO KEY START:STOP:STEP [--laws crmrac,emod,pd,locked] [--set ...]

Prints a Markdown table, one row per value: for each law whether it completed
the mission, or when and why it stopped, with its position error L-infinity and
min h. Runs take a tenth of a second each, so a sweep is interactive.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..core.metrics import metrics
from ..mission.scenario import ScenarioError, load
from .flight import fly


def parse_range(text: str) -> np.ndarray:
    """'start:stop:step' (stop included) or 'v1,v2,...' -> the values (K,)."""
    try:
        if ":" in text:
            start, stop, step = (float(x) for x in text.split(":"))
            if not step > 0 or stop < start:
                raise ValueError
            return np.round(np.arange(start, stop + 0.5 * step, step), 12)
        return np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise ScenarioError(None, f"sweep values {text!r}: expected START:STOP:STEP (STEP > 0) or v1,v2,...") from None


def cell(log: Any, T_max: float) -> str:
    """One law's outcome: 'ok 0.37 m / h 182' or 'stop 6.35 s attitude'."""
    m = metrics(log, T_max)
    if not log.completed:
        return f"stop {float(log.columns['t'][-1]):.2f} s {log.failure}"
    return f"ok {m['pos_err_Linf']:.3f} m, h_min {m['h_min']:.1f}"


def sweep(path: str | Path, key: str, values: Sequence[float] | np.ndarray, laws: Sequence[str], overrides: Sequence[str] = ()) -> list[list[str]]:
    """Rows [value, outcome per law] of the sweep (strings)."""
    rows = []
    for v in values:
        scenario = load(path, list(overrides) + [f"{key}={float(v)!r}"])
        T_max = scenario.motors["T_max"]
        rows.append([f"{v:g}"] + [cell(fly(scenario, law), T_max) for law in laws])
    return rows


def table(key: str, laws: Sequence[str], rows: list[list[str]]) -> str:
    """The Markdown table of a sweep."""
    head = f"| {key} | " + " | ".join(laws) + " |\n|---|" + "---|" * len(laws) + "\n"
    return head + "".join("| " + " | ".join(r) + " |\n" for r in rows)
