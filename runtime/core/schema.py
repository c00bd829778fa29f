"""The toolkit of the runtime's input validators (docs/runtime.md): the three TOML files
(runtime/params.py: controller parameters; mission/scenario.py: scenarios; flight/config.py:
fly configurations) and the run directories, options and draws the commands read.

- ``InputError``: the one base of every rejected input. It carries ``source`` (the file, the
  ``--set`` text or the option, or None), ``key`` (the dotted key, or None) and ``reason``; its
  message is one line, "source: 'key': reason". The CLI answers any of them with that line and
  exit code BAD_INPUT.
- ``Rule``: how one key of a schema is read (its kind, length, bounds, choices, unit), and
  ``read_value``, which reads a value by its rule or raises naming the key.
- ``read_toml``: a file's TOML table, with one reason for whatever is not TOML text.
- ``parse_set`` / ``apply_set``: the ``--set section.key=value`` of every command, checked
  against a schema's sections and keys.
- ``did_you_mean`` / ``unknown``: the known name closest to a misspelt one, and the reason that
  names it with the known ones.

Nothing here imports sympy or casadi, nor any other room of the runtime.
"""
from __future__ import annotations

import difflib
import math
import numbers
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["InputError", "Rule", "positive", "nonnegative", "read_value", "read_number", "read_toml", "parse_set", "apply_set",
           "toml_value", "did_you_mean", "unknown", "dotted"]


class InputError(ValueError):
    """A rejected input: ``key`` (dotted, e.g. 'rope.length', or None), ``reason``, ``source``.

    ``source``: the file (str or path), the ``--set`` text or option, or None. The message is
    "source: " + KEY_FORMAT of the key + reason, each part left out when absent; a subclass may
    name its keys its own way (ParameterError: "parameter 'KP': ").
    """

    KEY_FORMAT = "'{key}': "

    def __init__(self, key, reason: str, source=None):
        self.key, self.reason, self.source = key, reason, source
        where = f"{source}: " if source else ""
        what = self.KEY_FORMAT.format(key=key) if key else ""
        super().__init__(f"{where}{what}{reason}")

    def __reduce__(self):
        """Pickle by the three parts (a campaign's worker raises, the client reads it)."""
        return type(self), (self.key, self.reason, self.source)


# ------------------------------------------------------------------ rules

@dataclass(frozen=True)
class Rule:
    """How one key is read: kind, length (vectors), bounds (lo / hi, inclusive or not), choices, unit.

    kind: "float" | "int" | "bool" | "str" | "vec" (n floats) | "list" (a TOML array, checked by
    its validator) or a kind its validator reads itself (a scenario's "mat3", "waypoints").
    """

    kind: str
    n: int = 0
    lo: float | None = None
    lo_incl: bool = False
    hi: float | None = None
    hi_incl: bool = True
    choices: tuple = ()
    unit: str = ""

    #: the Python type a value of each plain kind has once read
    TYPES = {"float": float, "int": int, "bool": bool, "str": str, "list": list}

    @property
    def type(self) -> type:
        """The Python type of a value read by this rule (float, int, bool, str, list); KeyError for vec etc."""
        return self.TYPES[self.kind]


def positive(unit: str = "") -> Rule:
    """A float > 0."""
    return Rule("float", lo=0.0, unit=unit)


def nonnegative(unit: str = "") -> Rule:
    """A float >= 0."""
    return Rule("float", lo=0.0, lo_incl=True, unit=unit)


def read_value(key: str, value: object, rule: Rule, src: object, error: type[InputError]) -> Any:
    """One value read by its rule: float, int, bool, str, list as given, (n,) float64 for "vec".

    Numbers must be finite and in the rule's bounds; a str in its choices when it has some.
    Raises ``error(key, reason, src)``. Kinds beyond these are their validator's (ValueError).
    """
    if rule.kind == "float":
        return bounded(key, read_number(key, value, src, error), rule, src, error)
    if rule.kind == "int":
        if not isinstance(value, numbers.Integral) or isinstance(value, bool):
            raise error(key, f"must be an integer, got {value!r:.60}", src)
        if rule.lo_incl and rule.hi_incl and rule.lo is not None and rule.hi is not None \
                and not rule.lo <= int(value) <= rule.hi:
            raise error(key, f"must be in {rule.lo:g}..{rule.hi:g}, got {value}", src)     # a range of ids
        return int(bounded(key, int(value), rule, src, error))
    if rule.kind == "bool":
        if not isinstance(value, bool):
            raise error(key, f"must be true or false, got {value!r:.60}", src)
        return value
    if rule.kind == "str":
        if not isinstance(value, str):
            raise error(key, f"must be a string, got {value!r:.60}", src)
        if rule.choices and value not in rule.choices:
            raise error(key, f"must be one of {', '.join(rule.choices)}; got {value!r:.60}", src)
        return value
    if rule.kind == "list":
        if not isinstance(value, list):
            raise error(key, f"must be an array, got {value!r:.60}", src)
        return value
    if rule.kind == "vec":
        a = numeric_array(key, value, src, error)
        if a.shape != (rule.n,):
            raise error(key, f"must be an array of {rule.n} numbers ({rule.unit}), got shape {a.shape}", src)
        for i, x in enumerate(a):
            bounded(f"{key}[{i}]", float(x), rule, src, error)
        return a
    raise ValueError(f"read_value: kind {rule.kind!r} of {key!r} is its validator's to read")


def read_number(key: str, value: object, src: object, error: type[InputError]) -> float:
    """A finite float from a TOML number (an integer too; a boolean is not a number)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise error(key, f"must be a number, got {value!r:.60}", src)
    v = float(value)
    if not math.isfinite(v):
        raise error(key, f"must be finite, got {v}", src)
    return v


def bounded(key: str, v: Any, rule: Rule, src: object, error: type[InputError]) -> Any:
    """v if it lies in the rule's bounds, else error naming the bound."""
    if rule.lo is not None and not (v >= rule.lo if rule.lo_incl else v > rule.lo):
        raise error(key, f"must be {'>=' if rule.lo_incl else '>'} {rule.lo:g}, got {v!r}", src)
    if rule.hi is not None and not (v <= rule.hi if rule.hi_incl else v < rule.hi):
        raise error(key, f"must be {'<=' if rule.hi_incl else '<'} {rule.hi:g}, got {v!r}", src)
    return v


def numeric_array(key: str, value: object, src: object, error: type[InputError]) -> np.ndarray:
    """A finite float64 array from nested lists of numbers (no booleans, strings or ragged rows)."""
    def bad(x):
        if isinstance(x, list):
            return any(bad(y) for y in x)
        return isinstance(x, bool) or not isinstance(x, numbers.Real)
    if not isinstance(value, list) or bad(value):
        raise error(key, f"must be an array of numbers, got {value!r:.80}", src)
    try:
        a = np.array(value, dtype=np.float64)
    except ValueError:
        raise error(key, "must be a rectangular array (ragged rows?)", src) from None
    if not np.all(np.isfinite(a)):
        raise error(key, f"must be finite, got {a.tolist()}", src)
    return a


# ------------------------------------------------------------------ files

def read_toml(source: str | Path, error: type[InputError]) -> dict:
    """The TOML table of the file at source; error(None, reason, source) for text that is not TOML.

    Binary garbage, text that is not UTF-8 and TOML syntax errors are all answered with one
    reason naming the file (tomllib would raise UnicodeDecodeError for the first two). OSError
    (a missing file, a directory) propagates.
    """
    with open(source, "rb") as f:
        data = f.read()
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as err:
        raise error(None, f"not a TOML file: byte {err.start} is not UTF-8 text", source) from None
    except tomllib.TOMLDecodeError as err:
        raise error(None, f"not valid TOML: {err}", source) from None
    except RecursionError:
        raise error(None, "not valid TOML: nested too deeply", source) from None


# ------------------------------------------------------------------ --set

_BARE_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*\Z")


def dotted(section: str, key: str) -> str:
    """"section.key", or key for a top-level key (section "")."""
    return f"{section}.{key}" if section else key


def parse_set(text: str, known: Callable[[str], tuple], sections: tuple, error: type[InputError], *,
              loose: bool = False) -> tuple[str, str, Any]:
    """Split a --set "section.key=value" (or "key=value" for a top-level key) into (section, key, value).

    known(section) -> the keys a section ("" the top level) may hold; sections: the schema's
    sections. value is read as a TOML value, or taken as a string when it is a bare word
    (``controller.law=emod``: a shell ate the quotes) or, with ``loose``, whatever text is not
    TOML (a fly configuration's urls and paths: ``autopilot.url=udpin:127.0.0.1:14550``). Raises ``error(dotted key, reason,
    "--set TEXT")`` on a malformed text, an unknown section or key.
    """
    source = f"--set {text}"
    if not isinstance(text, str) or "=" not in text:
        raise error(None, "expected section.key=value (or key=value for a top-level key)", source)
    name, value_text = (s.strip() for s in text.split("=", 1))
    parts = name.split(".")
    if len(parts) == 1:
        section, key = "", parts[0]
    elif len(parts) == 2:
        section, key = parts
    else:
        raise error(name, "expected section.key (one dot): a whole value is replaced, e.g. "
                          "--set vehicle.inertia={diag=[0.02,0.04,0.05]}", source)
    if section and section not in sections:
        raise error(name, unknown(section, sections, "sections", head=f"unknown key: unknown section [{section}]"),
                    source)
    if key not in known(section):
        if not section and key in sections:
            raise error(name, f"[{key}] is a section: override one of its keys, e.g. {key}.{known(key)[0]}=...",
                        source)
        raise error(name, unknown(key, known(section), f"keys of {_where(section)}",
                                  sections if not section else ()), source)
    return section, key, toml_value(value_text, name, source, error, loose=loose)


def toml_value(text: str, name: str, source: object, error: type[InputError], *, loose: bool = False) -> Any:
    """The TOML value of text (a --set's right side), or text itself when it is a bare word (any
    text with ``loose``)."""
    try:
        return tomllib.loads("v = " + text)["v"]
    except tomllib.TOMLDecodeError as err:
        if loose or (_BARE_WORD.match(text) and text not in ("true", "false", "inf", "nan")):
            return text
        raise error(name, f"the value {text!r} is not a TOML value ({err})", source) from None


def apply_set(raw: dict, section: str, key: str, value: object, source: object, error: type[InputError]) -> None:
    """raw[section][key] = value (raw[key] for a top-level key), making the section if it is absent."""
    table = raw if not section else raw.setdefault(section, {})
    if not isinstance(table, dict):
        raise error(section, f"must be a table [{section}], got {type(table).__name__}", source)
    table[key] = value


# ------------------------------------------------------------------ did you mean

def did_you_mean(word: str, known: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The known name closest to word (case-insensitive, difflib's ratio >= cutoff), or None."""
    lower = {k.lower(): k for k in known}
    hit = difflib.get_close_matches(str(word).lower(), list(lower), n=1, cutoff=cutoff)
    return lower[hit[0]] if hit else None


def unknown(word: str, known: tuple, what: str, sections: Iterable[str] = (), head: str = "unknown key") -> str:
    """The reason for an unknown name: "HEAD; did you mean 'x'? known WHAT: a, b, [s], ..." (the
    sections, when given, listed as tables after the known keys)."""
    hit = did_you_mean(word, known)
    hint = f"did you mean '{hit}'? " if hit else ""
    tables = "".join(f", [{s}]" for s in sections)
    return f"{head}; {hint}known {what}: {', '.join(known)}{tables}"


def _where(section: str) -> str:
    return f"[{section}]" if section else "the top level"


def check_keys(raw: Mapping, sections: tuple, known: Callable[[str], tuple], src: object, error: type[InputError],
               optional: Callable[[str], tuple] = lambda section: ()) -> None:
    """Every key of raw known and every required one there: unknown keys first (a typo explains a
    missing key), then missing sections and keys. Sections ("" the top level) are tables of raw."""
    for key, value in raw.items():
        if key in sections:
            if not isinstance(value, dict):
                raise error(key, f"must be a table [{key}], got {type(value).__name__}", src)
            for sub in value:
                if sub not in known(key):
                    raise error(f"{key}.{sub}", unknown(sub, known(key), f"keys of {_where(key)}"), src)
        elif key not in known(""):
            raise error(key, unknown(key, known(""), f"keys of {_where('')}", sections), src)
    for section in ("",) + tuple(sections):
        table = raw if not section else raw.get(section)
        if table is None:
            raise error(section, f"missing section [{section}] (keys: {', '.join(known(section))})", src)
        missing = [dotted(section, k) for k in known(section) if k not in table and k not in optional(section)]
        if missing:
            raise error(missing[0], f"missing (every key of the schema is required; missing: {', '.join(missing)})",
                        src)
