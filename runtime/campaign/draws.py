"""Parameter draws of a campaign: ``--vary KEY=DIST``, reproducible from (seed, run index).

KEY is any scenario key (``section.key``, or a top-level key); a vector key takes one
component with ``[i]`` (``vehicle.r_C[0]``), and ``vehicle.inertia[i][j]`` one entry of a
matrix (symmetric entries are set together). DIST is one of

    uniform(a, b)        a <= x < b
    normal(mu, sigma)    sigma >= 0
    [v1, v2, ...]        one of the values, equally likely

Run k of a campaign with seed S draws from ``numpy.random.default_rng([S, k])``, the keys
in the order given, so a run is reproducible alone and adding runs never changes the old
ones. Its flights also get their own noise seed, drawn from the same generator. Every law
flies the same draw.
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass

import numpy as np

from ..core.schema import InputError

_KEY = re.compile(r"^([A-Za-z_][\w]*(?:\.[A-Za-z_][\w]*)?)((?:\[\d+\])*)$")
_CALL = re.compile(r"^(uniform|normal)\((.*)\)$")


class DrawError(InputError):
    """A bad --vary text: ``source`` is "--vary 'TEXT'", ``reason`` says what is expected."""


#: The largest magnitude a distribution may reach: the summary squares the drawn values
#: (variances, norms) and spans them on plot axes, so beyond 1e150 its arithmetic
#: overflows to inf; no physical key of a scenario comes near it.
MAX_MAGNITUDE = 1e150

#: A normal draw is checked out to this many sigma (numpy gives beyond 8 sigma with
#: probability about 1e-15).
_NORMAL_SIGMAS = 8.0


@dataclass(frozen=True)
class Vary:
    """One varied key: its text, the scenario key, the component index, the distribution."""
    text: str
    key: str
    index: tuple
    kind: str            # "uniform" | "normal" | "choice"
    args: tuple

    @property
    def column(self) -> str:
        """The column name of this key in runs.parquet."""
        return self.key + "".join(f"[{i}]" for i in self.index)

    def sample(self, rng: np.random.Generator) -> float:
        if self.kind == "uniform":
            return float(rng.uniform(*self.args))
        if self.kind == "normal":
            return float(rng.normal(*self.args))
        return float(self.args[int(rng.integers(len(self.args)))])


def parse_vary(text: str) -> Vary:
    """'KEY=DIST' -> Vary; raises DrawError naming the text."""
    if "=" not in text:
        raise DrawError(None, source=f"--vary {text!r}", reason="expected KEY=DIST, e.g. cart.mass=uniform(4,9)")
    key_text, dist = (x.strip() for x in text.split("=", 1))
    m = _KEY.match(key_text)
    if not m:
        raise DrawError(None, source=f"--vary {text!r}",
                        reason=f"{key_text!r} is not a key (section.key, optionally [i] or [i][j])")
    index = tuple(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    kind, args = _parse_dist(text, dist)
    return Vary(text, m.group(1), index, kind, args)


def _parse_dist(text, dist):
    call = _CALL.match(dist.replace(" ", ""))
    try:
        if call:
            args = tuple(float(a) for a in ast.literal_eval("(" + call.group(2) + ",)"))
            if len(args) != 2 or not all(np.isfinite(args)):
                raise ValueError
            if call.group(1) == "uniform" and not args[0] < args[1]:
                raise DrawError(None, source=f"--vary {text!r}", reason="uniform(a, b) needs a < b")
            if call.group(1) == "normal" and not args[1] >= 0:
                raise DrawError(None, source=f"--vary {text!r}", reason="normal(mu, sigma) needs sigma >= 0")
            reach = (abs(args[0]) + _NORMAL_SIGMAS * args[1] if call.group(1) == "normal"
                     else max(abs(args[0]), abs(args[1])))
            _check_magnitude(text, reach)
            return call.group(1), args
        values = ast.literal_eval(dist)
        if isinstance(values, list) and values and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                                       for v in values):
            out = tuple(float(v) for v in values)
            if not all(np.isfinite(out)):
                raise DrawError(None, source=f"--vary {text!r}", reason="the values must be finite")
            _check_magnitude(text, max(abs(v) for v in out))
            return "choice", out
    except DrawError:
        raise
    except (ValueError, SyntaxError, TypeError, OverflowError, MemoryError, RecursionError):
        pass
    raise DrawError(None, source=f"--vary {text!r}",
                    reason="DIST must be uniform(a, b), normal(mu, sigma) or [v1, v2, ...]")


def _check_magnitude(text, reach):
    if not reach <= MAX_MAGNITUDE:
        raise DrawError(None, source=f"--vary {text!r}",
                        reason=f"values reach {reach:.3g}; at most {MAX_MAGNITUDE:g} in magnitude "
                        "(the summary squares them)")


def draw(varies: list, seed: int, run: int) -> tuple[dict, int]:
    """({column: value} of run `run`, the run's noise seed): reproducible from (seed, run)."""
    rng = np.random.default_rng([int(seed), int(run)])
    values = {v.column: v.sample(rng) for v in varies}
    return values, int(rng.integers(0, 2 ** 31 - 1))


def overrides(varies: list, values: dict, base: dict) -> list[str]:
    """--set texts that put the drawn values into a scenario whose TOML dict is ``base``.

    base: ``Scenario.to_toml_dict()`` of the unmodified scenario (for the vector and matrix
    keys whose one component is drawn).
    """
    out: list = []
    whole: dict = {}
    for v in varies:
        x = values[v.column]
        if not v.index:
            out.append(f"{v.key}={x!r}")
            continue
        section, _, name = v.key.rpartition(".")
        current = whole.get(v.key)
        if current is None:
            current = np.array((base[section] if section else base)[name], dtype=float)
        current = _set(current, v, x)
        whole[v.key] = current
    for key, arr in whole.items():
        out.append(f"{key}={arr.tolist()!r}")
    return out


def _set(arr, v, x):
    try:
        arr[v.index] = x
        if arr.ndim == 2 and len(v.index) == 2:
            arr[v.index[::-1]] = x               # an inertia stays symmetric
    except IndexError:
        raise DrawError(None, source=f"--vary {v.text!r}",
                        reason=f"index {list(v.index)} is outside {v.key} of shape {arr.shape}") from None
    return arr
