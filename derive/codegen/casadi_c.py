"""Emit one kernel as C99 through CasADi's code generator, then make it flight-ready.

CasADi writes the function body; this module rewrites what it writes so that the
file compiles warning-free under ``-std=c99 -Wall -Wextra -Wpedantic -Werror`` in
both precisions: ``casadi_real`` and the math functions come from ``tr_real.h``
(double by default, float with ``TR_REAL_FLOAT``), every floating literal goes
through ``TR_C()`` so the float build carries no double constant, and unused
calling-convention parameters are cast to void.
"""
from __future__ import annotations

import os
import re
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass

import casadi as ca

from .sympy_to_casadi import Translator

MATH = ("atan2", "atan", "sin", "cos", "tan", "sqrt", "fabs", "pow", "fmin", "fmax", "floor")
CODEGEN_OPTIONS: dict[str, bool | str] = {"with_header": True, "casadi_int": "int"}


@dataclass
class Emitted:
    """The C text of one kernel and the numbers reported about it."""
    c: str
    h: str
    n_instructions: int
    sizes: dict


def sx_inputs(kernel, kind=ca.SX):
    """One CasADi symbol per kernel input, with the input's shape: SX, or MX (kind=ca.MX) for
    a kernel whose calls of other kernels stay calls in the C."""
    out = {}
    for a in kernel.inputs:
        if a.shape == ():
            out[a.name] = kind.sym(a.name)
        elif len(a.shape) == 1:
            out[a.name] = kind.sym(a.name, a.shape[0])
        else:
            out[a.name] = kind.sym(a.name, *a.shape)
    return out


def symbol_table(kernel, sympy_in, sx_in):
    """Map every SymPy input symbol to its SX element."""
    table = {}
    for a in kernel.inputs:
        s, x = sympy_in[a.name], sx_in[a.name]
        if a.shape == ():
            table[s] = x
        else:
            for i in range(s.shape[0]):
                for j in range(s.shape[1]):
                    table[s[i, j]] = x[i, j]
    return table


def to_sx(tr: Translator, expr, arg) -> ca.SX:
    """Translate one SymPy output (scalar or Matrix) into an SX of the declared shape; a
    row vector stands for a declared vector (the derivation writes e^T X B as a row)."""
    if arg.shape == ():
        return tr(expr[0, 0] if hasattr(expr, "shape") else expr)
    rows = arg.shape[0]
    cols = arg.shape[1] if len(arg.shape) == 2 else 1
    if len(arg.shape) == 1 and tuple(expr.shape) == (1, rows):
        expr = expr.T
    if tuple(expr.shape) != (rows, cols):
        raise ValueError(f"{arg.name}: derivation gives shape {expr.shape}, manifest says {(rows, cols)}")
    return ca.vertcat(*[ca.horzcat(*[tr(expr[i, j]) for j in range(cols)]) for i in range(rows)])


def casadi_function(kernel, casadi_of) -> ca.Function:
    """The CasADi Function tr_<name> of a kernel (SymPy-built or composed)."""
    sx_in = sx_inputs(kernel, ca.MX if kernel.symbolic == "MX" else ca.SX)
    if kernel.compose is not None:
        def composed(name):
            if name not in kernel.composes:
                raise ValueError(f"kernel {kernel.name} composes {name}, which its entry does not list")
            return casadi_of(name)
        outs = kernel.compose(composed, sx_in)
    else:
        sympy_in = {a.name: a.symbols() for a in kernel.inputs}
        exprs = kernel.build(*[sympy_in[a.name] for a in kernel.inputs])
        if len(exprs) != len(kernel.outputs):
            raise ValueError(f"{kernel.source_name} gives {len(exprs)} outputs, manifest says {len(kernel.outputs)}")
        tr = Translator(symbol_table(kernel, sympy_in, sx_in))
        outs = [to_sx(tr, x, a) for x, a in zip(exprs, kernel.outputs)]
    outs = [ca.cse(o) for o in outs]
    return ca.Function(f"tr_{kernel.name}", [sx_in[a.name] for a in kernel.inputs], outs,
                       [a.name for a in kernel.inputs], [a.name for a in kernel.outputs])


#: CasADi's C reads an MX input of at least this many entries in place instead of copying
#: it into the work vector, with a static array of zeros (as long as the longest such
#: input: 234 reals for beta's Theta_bar) standing in for a NULL argument. The work vector
#: has a slot for every input either way, so copying them all costs no RAM and saves that
#: array's flash; the kernels are emitted with this threshold.
NO_COPY_ELISION = 1 << 30


@contextmanager
def copy_every_input():
    """CasADi's global copy-elision threshold at NO_COPY_ELISION while emitting."""
    old = ca.GlobalOptions.getCopyElisionMinSize()
    ca.GlobalOptions.setCopyElisionMinSize(NO_COPY_ELISION)
    try:
        yield
    finally:
        ca.GlobalOptions.setCopyElisionMinSize(old)


def emit(kernel, fn: ca.Function) -> Emitted:
    """Run CasADi's C code generator on fn and post-process the text."""
    with tempfile.TemporaryDirectory() as tmp, copy_every_input():
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            cg = ca.CodeGenerator(f"{fn.name()}.c", CODEGEN_OPTIONS)
            cg.add(fn)
            cg.generate()
            c = open(f"{fn.name()}.c").read()
            h = open(f"{fn.name()}.h").read()
        finally:
            os.chdir(cwd)
    sizes = {"SZ_ARG": fn.sz_arg(), "SZ_RES": fn.sz_res(), "SZ_IW": fn.sz_iw(), "SZ_W": fn.sz_w()}
    return Emitted(postprocess_c(c), postprocess_h(h), fn.n_instructions(), sizes)


_REAL_BLOCK = re.compile(r"#ifndef casadi_real\n#define casadi_real \w+\n#endif\n")
_LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?)(?![\w.])")
_MATH_CALL = re.compile(r"(?<![\w.])(" + "|".join(MATH) + r")\(")
_FUNC_DEF = re.compile(r"^((?:static |CASADI_SYMBOL_EXPORT )?[\w ]+?\**\s*\w+)\(([^)]*)\) \{\n", re.M)


def postprocess_c(text: str) -> str:
    """Make CasADi's C precision-generic and warning-free (see module docstring)."""
    text = _REAL_BLOCK.sub('#include "tr_real.h"\n', text)
    text = text.replace("#include <math.h>\n", "")
    text = _MATH_CALL.sub(lambda m: f"TR_{m.group(1).upper()}(", text)
    text = _replace_outside_strings(text)
    return _void_unused_parameters(text)


_SIZE_MACRO = re.compile(r"^#define (tr_(\w+?)_(SZ_ARG|SZ_RES|SZ_IW|SZ_W)) \d+$", re.M)


def postprocess_h(text: str) -> str:
    """Headers: take casadi_real from tr_real.h, and the sizes from tr_dims.h (CasADi's own
    tr_<k>_SZ_* macros become aliases of TR_<K>_SZ_*, so each size has one definition)."""
    text = _REAL_BLOCK.sub('#include "tr_real.h"\n#include "tr_dims.h"\n', text)
    return _SIZE_MACRO.sub(lambda m: f"#define {m.group(1)} TR_{m.group(2).upper()}_{m.group(3)}", text)


def _replace_outside_strings(text: str) -> str:
    """Wrap floating literals in TR_C() everywhere but in comments and strings."""
    out = []
    for line in text.splitlines(keepends=True):
        stripped = line.lstrip()
        if stripped.startswith(("/*", "*", "//", "#")) or '"' in line:
            out.append(line)
        else:
            out.append(_LITERAL.sub(r"TR_C(\1)", line))
    return "".join(out)


def _void_unused_parameters(text: str) -> str:
    """Insert (void)p; for every parameter a function body never mentions."""
    pieces, pos = [], 0
    for m in _FUNC_DEF.finditer(text):
        body_start = m.end()
        body = text[body_start:_body_end(text, body_start)]
        names = [p.split()[-1].lstrip("*") for p in m.group(2).split(",") if p.strip() not in ("", "void")]
        unused = [n for n in names if not re.search(rf"\b{re.escape(n)}\b", body)]
        pieces.append(text[pos:body_start])
        if unused:
            pieces.append("  " + " ".join(f"(void){n};" for n in unused) + "\n")
        pos = body_start
    pieces.append(text[pos:])
    return "".join(pieces)


def _body_end(text: str, start: int) -> int:
    """Index of the brace that closes the function body opened just before start."""
    depth = 1
    for i in range(start, len(text)):
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                return i
    raise ValueError("unbalanced braces in CasADi output")
