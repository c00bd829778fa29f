"""What the templates of the C interface need from derive/interface.py: names and C text.

``context()`` is the jinja2 context of tr_interface.h.jinja, interface.py.jinja and the
struct part of kernels.pyi.jinja; the functions in it turn one declared field into its C
declaration, comment, X-macro arguments or Python type.
"""
from __future__ import annotations

import textwrap

from .. import interface, symbols

#: The dimensions of derive/symbols.py as the generated files name them (C: TR_<NAME>).
DIMS = ("N_Q", "N_E", "N_U", "N_PROP", "N_PROP_STATE", "N_PHI", "N_PHI_TRAN", "N_THETA_COLS")


def dims() -> list[tuple[str, int]]:
    """(name, value) of every dimension, N_THETA = N_PHI * N_THETA_COLS last."""
    out = [(name, getattr(symbols, name)) for name in DIMS]
    return out + [("N_THETA", symbols.N_PHI * symbols.N_THETA_COLS)]


def c_dim_name(name: str) -> str:
    """N_PHI -> TR_NPHI (the C spelling of a dimension)."""
    return "TR_" + name.replace("_", "", 1)


def c_real(x: float) -> str:
    """A C literal of casadi_real: TR_C(<shortest repr>), which always has a '.' or an exponent."""
    return f"TR_C({float(x)!r})"


def c_str(text: str) -> str:
    """A C string literal."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_decl(f: interface.Field) -> str:
    """The C declaration of a field: casadi_real x; casadi_real x[n]; int32_t x;"""
    if not f.is_real:
        return f"int32_t {f.name};"
    return f"casadi_real {f.name}[{f.numel}];" if f.shape else f"casadi_real {f.name};"


def c_comment(f: interface.Field) -> str:
    """Unit, doc and (for a matrix) its layout, as the struct's comment."""
    shape = f" ({f.shape[0]} x {f.shape[1]}, row-major)" if len(f.shape) == 2 else ""
    head = f"{f.ctype}: " if f.ctype else (f"{f.unit}, " if f.unit else "")
    return f"{head}{f.doc}{shape}"


def enum_name(f: interface.Field, c: interface.Choice) -> str:
    """TR_LAW_MRAC for choice mrac of law."""
    return f"TR_{f.name.upper()}_{c.name.upper()}"


def rows_cols(f: interface.Field) -> str:
    """X-macro shape arguments: rows, cols (0, 0 a scalar; n, 0 a vector)."""
    rows = f.shape[0] if f.shape else 0
    cols = f.shape[1] if len(f.shape) == 2 else 0
    return f"{rows}, {cols}"


def range_args(f: interface.Field) -> str:
    """lo, hi, lo_open, hi_open, scope of TR_PARAMS_RANGES."""
    r = f.range
    if r is None:
        return f"{c_real(0)}, {c_real(0)}, 0, 0, TR_RANGE_NONE"
    return f"{c_real(r.lo)}, {c_real(r.hi)}, {int(r.lo_open)}, {int(r.hi_open)}, TR_RANGE_{r.scope.upper()}"


def bit_index(bit: int) -> int:
    """The position of a one-bit mask."""
    if bit <= 0 or bit & (bit - 1):
        raise ValueError(f"status bit {bit:#x} is not a single bit")
    return bit.bit_length() - 1


def py_shape(f: interface.Field) -> str:
    return repr(tuple(f.shape))


def py_tuple(names) -> str:
    """A tuple of strings as Python source, wrapped at 100 columns."""
    names = list(names)
    text = "(" + ", ".join(f'"{n}"' for n in names) + ("," if len(names) == 1 else "") + ")"
    return "\n    ".join(textwrap.wrap(text, 96, break_on_hyphens=False, break_long_words=False))


def py_type(f: interface.Field) -> str:
    """The stub's type of a struct field: Real (a casadi_real view), float, int."""
    if not f.is_real:
        return "int"
    return "Real" if f.shape else "float"


def check() -> None:
    """Names the C side needs unique and in range (a declaration error is caught here, not by gcc)."""
    for s in interface.STRUCTS:
        names = [f.name for f in s.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"{s.c_name}: a field is declared twice")
    if any(b.bit & interface.ERROR_MASK and not b.flag.startswith("ERR_") for b in interface.STATUS):
        raise ValueError("an error bit (within ERROR_MASK) must be named ERR_*")
    for b in interface.STATUS:
        bit_index(b.bit)


def context() -> dict:
    """The jinja2 context of the interface's templates."""
    check()
    p = interface.PARAMS
    texts = [t for f in p.fields for t in (f.unit, f.range.why if f.range else "", f.rule)]
    return {
        "params": p, "structs": interface.STRUCTS, "status": interface.STATUS,
        "error_mask": interface.ERROR_MASK, "dims": dims(),
        "name_size": max(len(f.name) for f in p.fields) + 1, "text_size": max(len(t) for t in texts) + 1,
        "c_decl": c_decl, "c_comment": c_comment, "c_str": c_str, "enum_name": enum_name,
        "rows_cols": rows_cols, "range_args": range_args, "bit_index": bit_index,
        "py_shape": py_shape, "py_tuple": py_tuple, "py_type": py_type, "c_dim_name": c_dim_name,
    }
