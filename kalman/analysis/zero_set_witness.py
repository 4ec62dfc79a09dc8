r"""A rigorous witness that two sets described by equations differ.

A set here is a boolean combination (``And``, ``Or``, ``Not``) of relations
``f = g`` and ``f \neq g`` in a few real variables, such as the exceptional
set "``\cos \theta = 0``, or ``\sin \theta = 0`` and ``y = 0``".  Where an
exact comparison is out of reach (``\cos(\theta^2) = 0`` is no trigonometric
polynomial), :func:`separating_point` looks for a point that lies in one set
and not in the other, and proves it:

* at an exact point, each relation is decided exactly (a side identically
  equal to the other) or by interval arithmetic (``mpmath.iv``, 30 digits): an
  interval enclosure of ``f - g`` that excludes 0 proves ``f \neq g`` there;
* on a small interval of one variable (the others exact), a sign change of
  ``h = f - g`` between the two ends, with ``h`` finite (so continuous) on the
  whole interval, proves that ``h = 0`` at some point of it (intermediate
  values); every other relation is then decided on the whole interval by its
  enclosure, so it holds or fails at that point, whichever it is.

The two sets are evaluated in three-valued logic (true, false, unknown); only
a point where one is true and the other false is a witness.  No witness is no
proof of equality: the caller stays inconclusive.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mpmath
import sympy as sp

from kalman.systems.canonical import is_zero

__all__ = ["SeparatingPoint", "interval_enclosure", "separating_point"]

_GENERIC = (sp.Rational(1, 3), sp.Rational(1, 7), sp.S.Zero)


@dataclass(frozen=True)
class SeparatingPoint:
    """A point in exactly one of two sets.

    Attributes
    ----------
    point : dict
        Symbol -> exact value, or ``(lo, hi)``: the point lies in that closed interval.
    in_first : bool
        The point is in the first set (and not in the second).
    how : str
        How membership was proved, for the reason of a verdict.
    """

    point: dict
    in_first: bool
    how: str


def interval_enclosure(expr: sp.Basic, env: Mapping[sp.Symbol, object]):
    """An ``mpmath.iv`` enclosure of ``expr`` over the box ``env``; ``None`` if not supported.

    Parameters
    ----------
    expr : sympy.Basic
        Built from symbols, rationals, ``pi``, ``E``, sums, products, integer powers,
        square roots of non-negative boxes, ``sin``, ``cos`` and ``exp``.
    env : Mapping[sympy.Symbol, mpmath.iv.mpf]
        The interval of every symbol of ``expr`` (unbounded ends allowed).

    Returns
    -------
    mpmath.iv.mpf or None
        An interval containing every value of ``expr`` on the box (outward rounding),
        or ``None`` where ``expr`` uses anything else.
    """
    try:
        return _enclosure(expr, env)
    except (ArithmeticError, TypeError, ValueError):
        return None


def _enclosure(expr: sp.Basic, env: Mapping[sp.Symbol, object]):
    iv = mpmath.iv
    if isinstance(expr, sp.Symbol):
        return env.get(expr)
    if isinstance(expr, sp.Rational):
        return iv.mpf(int(expr.p)) / iv.mpf(int(expr.q))
    if expr is sp.pi:
        return iv.pi
    if expr is sp.E:
        return iv.e
    args = [_enclosure(a, env) for a in expr.args]
    if any(a is None for a in args):
        return None
    if isinstance(expr, sp.Add):
        return sum(args[1:], args[0])
    if isinstance(expr, sp.Mul):
        out = args[0]
        for a in args[1:]:
            out = out * a
        return out
    if isinstance(expr, sp.Pow):
        base, exponent = expr.args
        if exponent.is_Integer:
            return args[0] ** int(exponent)
        if exponent == sp.S.Half and args[0].a >= 0:  # real and continuous on the box
            return iv.sqrt(args[0])
        return None
    functions = {sp.sin: iv.sin, sp.cos: iv.cos, sp.exp: iv.exp}
    if type(expr) in functions:
        return functions[type(expr)](args[0])
    return None


def _finite(box) -> bool:
    return box is not None and mpmath.isfinite(box.a) and mpmath.isfinite(box.b)


def _atoms(condition: sp.Basic) -> list[sp.Expr]:
    """``f - g`` of every relation of a set, in order of appearance."""
    out = []
    for rel in sp.preorder_traversal(condition):
        if isinstance(rel, sp.Eq | sp.Ne):
            difference = rel.lhs - rel.rhs
            if difference not in out:
                out.append(difference)
    return out


def _truth(condition: sp.Basic, zero: Mapping[sp.Expr, bool | None]) -> bool | None:
    """Three-valued (Kleene) truth of a set's condition, given which ``f - g`` vanish."""
    if condition is sp.true or condition is sp.false:
        return bool(condition)
    if isinstance(condition, sp.Eq | sp.Ne):
        vanishes = zero[condition.lhs - condition.rhs]
        if vanishes is None:
            return None
        return vanishes if isinstance(condition, sp.Eq) else not vanishes
    if isinstance(condition, sp.Not):
        inner = _truth(condition.args[0], zero)
        return None if inner is None else not inner
    if isinstance(condition, sp.And | sp.Or):
        values = [_truth(a, zero) for a in condition.args]
        decisive = isinstance(condition, sp.Or)  # True decides an Or, False an And
        if decisive in values:
            return decisive
        return None if None in values else not decisive
    raise ValueError(f"not a combination of equations: {condition}")


def _vanishes(difference: sp.Expr, exact: Mapping, box: Mapping) -> bool | None:
    """Whether ``difference`` is 0 on the whole box (True), nowhere on it (False), or unknown."""
    at = difference.subs(exact)
    if is_zero(at):
        return True
    enclosure = interval_enclosure(at, box)
    if enclosure is not None and (enclosure.a > 0 or enclosure.b < 0):
        return False
    return None


def _box(exact: Mapping[sp.Symbol, sp.Expr], scanned=None) -> dict:
    box = {s: interval_enclosure(v, {}) for s, v in exact.items()}
    if scanned is not None:
        symbol, lo, hi = scanned
        box[symbol] = mpmath.iv.mpf([interval_enclosure(lo, {}).a, interval_enclosure(hi, {}).b])
    return box


def _sign(value) -> int:
    if value is None or not _finite(value):
        return 0
    return 1 if value.a > 0 else -1 if value.b < 0 else 0


def separating_point(
    first: sp.Basic,
    second: sp.Basic,
    variables: Sequence[sp.Symbol],
    ranges: Mapping[sp.Symbol, tuple[sp.Expr, sp.Expr]],
    *,
    pieces: int = 96,
    digits: int = 30,
) -> SeparatingPoint | None:
    """A proved point of one set not in the other, or ``None`` (module docstring).

    Parameters
    ----------
    first, second : sympy Boolean
        Combinations of ``Eq``/``Ne`` in ``variables`` (no other free symbol).
    variables : sequence of Symbol
        The coordinates of the sets.
    ranges : mapping Symbol -> (lo, hi)
        Exact bounds of the scan of each variable (``(0, 2 pi)`` for an angle).
    pieces : int
        Number of equal sub-intervals of each scan.
    digits : int
        Working precision of the interval arithmetic.

    Returns
    -------
    SeparatingPoint or None
    """
    atoms = _atoms(first) + [a for a in _atoms(second) if a not in _atoms(first)]
    values = {v: list(_GENERIC) for v in variables}
    saved = mpmath.iv.dps
    mpmath.iv.dps = digits
    try:
        for exact in itertools.product(*values.values()):
            point = dict(zip(variables, exact))
            box = _box(point)
            zero = {a: _vanishes(a, point, box) for a in atoms}
            found = _differ(first, second, zero)
            if found is not None:
                how = f"exact point; relations decided exactly or by {digits}-digit intervals"
                return SeparatingPoint(point, found, how)
        for h in atoms:
            for v in [s for s in variables if s in h.free_symbols]:
                others = [s for s in variables if s != v]
                for exact in itertools.product(*(values[s] for s in others)):
                    fixed = dict(zip(others, exact))
                    found = _scan(h, v, fixed, ranges[v], atoms, first, second, pieces)
                    if found is not None:
                        return found
    finally:
        mpmath.iv.dps = saved
    return None


def _differ(first, second, zero) -> bool | None:
    """``True``/``False``: the point is in the first/second set only; ``None``: not shown."""
    one, two = _truth(first, zero), _truth(second, zero)
    if one is None or two is None or one == two:
        return None
    return one


def _scan(h, v, fixed, bounds, atoms, first, second, pieces) -> SeparatingPoint | None:
    """Sub-intervals of ``v`` where ``h`` changes sign and the two sets then differ."""
    lo, hi = bounds
    h_fixed = h.subs(fixed)
    if is_zero(h_fixed):
        return None
    ends = [lo + (hi - lo) * sp.Rational(k, pieces) for k in range(pieces + 1)]
    signs = [_sign(interval_enclosure(h_fixed, _box({**fixed, v: x}))) for x in ends]
    for k in range(pieces):
        if signs[k] * signs[k + 1] >= 0:
            continue
        box = _box(fixed, (v, ends[k], ends[k + 1]))
        if not _finite(interval_enclosure(h_fixed, box)):
            continue  # no enclosure: continuity on the interval is not shown
        zero = {}
        for a in atoms:
            ratio = sp.cancel(a / h)
            zero[a] = True if ratio.is_number and not is_zero(ratio) else _vanishes(a, fixed, box)
        found = _differ(first, second, zero)
        if found is not None:
            how = (
                f"{sp.sstr(h)} changes sign on [{sp.sstr(ends[k])}, {sp.sstr(ends[k + 1])}] "
                f"(interval arithmetic), so vanishes there; every other relation is decided on "
                f"the whole interval by its enclosure"
            )
            return SeparatingPoint({**fixed, v: (ends[k], ends[k + 1])}, found, how)
    return None
