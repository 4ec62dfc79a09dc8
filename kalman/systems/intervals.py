"""A proof that an expression is not identically zero: its value at one point, in interval arithmetic.

:func:`certainly_nonzero` evaluates an expression at a few rational points of
its symbols' domains (each point has every assumption of its symbol: a
``positive`` symbol gets a positive value, an ``integer`` one an integer) with
mpmath's interval arithmetic, whose every operation rounds outwards.  An
interval that excludes 0 proves that the value there is not 0, so the
expression does not vanish identically.  Anything the evaluator does not know
(an unknown function, a float, a complex value, a division by an interval
containing 0) gives no proof, never a wrong one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import mpmath
import sympy as sp

from kalman.latex.plain_text import sympy_value

__all__ = ["certainly_nonzero", "interval_value"]

#: working precision of the interval evaluation, in decimal digits
DIGITS = 30

iv = mpmath.iv


def _sinh(x):
    return (iv.exp(x) - iv.exp(-x)) / 2


def _cosh(x):
    return (iv.exp(x) + iv.exp(-x)) / 2


#: functions of one argument evaluated on intervals (any formula encloses the value)
_FUNCTIONS: dict[type, Callable] = {
    sp.sin: iv.sin,
    sp.cos: iv.cos,
    sp.tan: iv.tan,
    sp.exp: iv.exp,
    sp.sinh: _sinh,
    sp.cosh: _cosh,
    sp.tanh: lambda x: _sinh(x) / _cosh(x),
}


class _Unknown(Exception):
    """The evaluator cannot enclose this expression."""


def _positive(x) -> bool:
    return x.a > 0


def _evaluate(expr: sp.Expr, point: Mapping[sp.Symbol, object]):
    if expr.is_Symbol:
        if expr not in point:
            raise _Unknown
        return point[expr]
    if expr.is_Integer:
        return iv.mpf(int(expr))
    if expr.is_Rational:
        return iv.mpf(int(expr.p)) / iv.mpf(int(expr.q))
    if expr is sp.pi:
        return iv.pi
    if expr is sp.E:
        return iv.e
    if expr.is_Add:
        total = iv.mpf(0)
        for a in expr.args:
            total += _evaluate(a, point)
        return total
    if expr.is_Mul:
        product = iv.mpf(1)
        for a in expr.args:
            product *= _evaluate(a, point)
        return product
    if expr.is_Pow:
        base, exponent = expr.args
        value = _evaluate(base, point)
        if exponent.is_Integer:
            n = int(exponent)
            if n < 0 and value.a <= 0 <= value.b:
                raise _Unknown
            return value**n
        if exponent.is_Rational and _positive(value):
            return iv.exp(_evaluate(exponent, point) * iv.log(value))
        raise _Unknown
    if isinstance(expr, sp.log):
        value = _evaluate(expr.args[0], point)
        if not _positive(value):
            raise _Unknown
        return iv.log(value)
    if isinstance(expr, sp.Abs):
        value = _evaluate(expr.args[0], point)
        return abs(value)
    function = _FUNCTIONS.get(type(expr))
    if function is not None and len(expr.args) == 1:
        return function(_evaluate(expr.args[0], point))
    raise _Unknown


def interval_value(
    expr: sp.Expr, point: Mapping[sp.Symbol, sp.Rational]
) -> tuple[mpmath.mpf, mpmath.mpf] | None:
    """Bounds ``(low, high)`` enclosing ``expr`` at ``point``, or ``None`` if it cannot be enclosed.

    The bounds are the exact endpoints of the interval (mpmath floats, not rounded again).
    """
    previous = iv.dps
    iv.dps = DIGITS
    try:
        values = {s: iv.mpf(int(v.p)) / iv.mpf(int(v.q)) for s, v in point.items()}
        low, high = _evaluate(sympy_value(expr), values)._mpi_
    except (_Unknown, ZeroDivisionError, ValueError, TypeError, OverflowError):
        return None
    finally:
        iv.dps = previous
    low, high = mpmath.mp.make_mpf(low), mpmath.mp.make_mpf(high)
    if not (mpmath.isfinite(low) and mpmath.isfinite(high)):
        return None
    return low, high


#: the values tried for a symbol, in order (small, unrelated rationals)
_CANDIDATES = tuple(
    sp.Rational(p, q) for p, q in ((3, 7), (-13, 6), (5, 11), (7, 5), (-2, 9), (2, 1), (11, 3))
)


def _value_for(symbol: sp.Symbol, shift: int) -> sp.Rational | None:
    """A rational with every assumption of ``symbol``, or ``None`` if none of the candidates has."""
    facts = symbol.assumptions0
    for i in range(len(_CANDIDATES)):
        value = _CANDIDATES[(i + shift) % len(_CANDIDATES)]
        for candidate in (value, sp.Integer(int(value.p // value.q) or 1)):
            if all(getattr(candidate, f"is_{k}") == v for k, v in facts.items()):
                return candidate
    return None


def certainly_nonzero(expr: sp.Expr, points: int = 4) -> bool:
    """``True`` if interval arithmetic proves ``expr`` non-zero at a point of its domain.

    ``True`` proves that ``expr`` does not vanish identically; ``False`` proves
    nothing (the points may be zeros, or the evaluator may not know the expression).
    """
    expr = sympy_value(expr)
    symbols = sorted(expr.free_symbols, key=sp.default_sort_key)
    if any(not isinstance(s, sp.Symbol) for s in symbols):
        return False
    for attempt in range(points):
        point = {}
        for i, s in enumerate(symbols):
            value = _value_for(s, attempt + 3 * i)
            if value is None:
                return False
            point[s] = value
        bounds = interval_value(expr, point)
        if bounds is not None and (bounds[0] > 0 or bounds[1] < 0):
            return True
    return False
