"""Translate SymPy expressions into CasADi SX, keeping shared subexpressions shared.

Only the operations the derivation uses are supported; anything else raises
``TypeError`` naming the SymPy node, so a new term in the model cannot be
silently mistranslated.
"""
from __future__ import annotations

import casadi as ca
import sympy as sp

_UNARY = {
    sp.sin: ca.sin, sp.cos: ca.cos, sp.tan: ca.tan, sp.atan: ca.atan,
    sp.Abs: ca.fabs,
}
_COMPARE = {
    sp.StrictGreaterThan: lambda a, b: a > b, sp.GreaterThan: lambda a, b: a >= b,
    sp.StrictLessThan: lambda a, b: a < b, sp.LessThan: lambda a, b: a <= b,
}


class Translator:
    """Memoizing SymPy -> SX translator over a fixed symbol table."""

    def __init__(self, table: dict[sp.Symbol, ca.SX]):
        self.memo: dict[sp.Basic, ca.SX] = dict(table)

    def __call__(self, expr) -> ca.SX:
        expr = sp.sympify(expr)
        hit = self.memo.get(expr)
        if hit is not None:
            return hit
        out = self._convert(expr)
        self.memo[expr] = out
        return out

    def _convert(self, e) -> ca.SX:
        if e.is_Number:
            return ca.SX(float(e))
        if e.is_Symbol:
            raise TypeError(f"free symbol {e} is not an input of this kernel")
        if e.is_Add:
            return _fold(self, e.args, lambda a, b: a + b)
        if e.is_Mul:
            return _fold(self, e.args, lambda a, b: a * b)
        if e.is_Pow:
            return self._power(*e.args)
        if isinstance(e, sp.atan2):
            return ca.atan2(self(e.args[0]), self(e.args[1]))
        if isinstance(e, sp.Piecewise):
            return self._piecewise(e.args)
        for f, g in _UNARY.items():
            if isinstance(e, f):
                return g(self(e.args[0]))
        for f, compare in _COMPARE.items():
            if isinstance(e, f):
                return compare(self(e.args[0]), self(e.args[1]))
        raise TypeError(f"no CasADi translation for {type(e).__name__}: {e}")

    def _power(self, base, exponent) -> ca.SX:
        b = self(base)
        if exponent == 2:
            return b * b
        if exponent == -1:
            return 1 / b
        if exponent == -2:
            return 1 / (b * b)
        if exponent == sp.Rational(1, 2):
            return ca.sqrt(b)
        if exponent == sp.Rational(-1, 2):
            return 1 / ca.sqrt(b)
        if exponent.is_Integer and 0 < exponent <= 4:
            out = b
            for _ in range(int(exponent) - 1):
                out = out * b
            return out
        return ca.power(b, self(exponent))

    def _piecewise(self, pairs) -> ca.SX:
        (value, cond), rest = pairs[0], pairs[1:]
        if cond == sp.true:
            return self(value)
        return ca.if_else(self(cond), self(value), self._piecewise(rest))


def _fold(tr: Translator, args, op) -> ca.SX:
    """Left fold of op over the translated args, in SymPy's canonical order (deterministic)."""
    out = tr(args[0])
    for a in args[1:]:
        out = op(out, tr(a))
    return out
