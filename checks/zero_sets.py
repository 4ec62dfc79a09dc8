"""Exact comparison of zero sets of trigonometric polynomials in an angle and a position.

A set is a boolean combination of equations ``f = 0``.  Each ``f`` is factored
over the polynomial ring in ``cos``, ``sin`` and the position; each irreducible
factor in one variable is solved exactly (the angle on one period
``[0, 2 pi)``, the position on the reals).  A factor in the shape parameter
``E`` and the angle is removed when it is proved non-zero on the shape range.
The set is then a finite union of products ``A x B``, and two sets are equal
iff their slices agree at every angle that is a solution of some factor and at
a generic angle: a finite, exact test.  Where a step is out of reach (a factor
in both variables, a solution set that is not finite, a relation ``\\neq``) the
comparison returns ``None``; the caller then looks for a proved witness of
difference (:func:`kalman.analysis.zero_set_witness.separating_point`) and is
inconclusive without one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from kalman.systems.canonical import is_zero

__all__ = ["SetDifference", "compare_zero_sets"]

ALL = None  # an unconstrained factor of a product set


@dataclass(frozen=True)
class SetDifference:
    """Outcome of an exact comparison: equal, or a point in exactly one of the two sets."""

    equal: bool
    point: dict | None = None
    in_first: bool | None = None


def _atoms(condition: sp.Basic) -> sp.Basic:
    """Replace each ``Eq(f, g)`` by the disjunction of ``h = 0`` over irreducible factors ``h``."""
    if isinstance(condition, sp.Eq):
        constant, factors = sp.factor_list(
            sp.expand_trig(sp.together(condition.lhs - condition.rhs))
        )
        if constant == 0:  # 0 = 0 holds everywhere
            return sp.true
        return sp.Or(*[sp.Eq(f, 0) for f, _ in factors]) if factors else sp.false
    if isinstance(condition, sp.And | sp.Or):
        return type(condition)(*[_atoms(a) for a in condition.args])
    if condition in (sp.true, sp.false):
        return condition
    raise ValueError(f"not an equation or a combination of equations: {condition}")


def _finite(solutions: sp.Set) -> bool:
    return isinstance(solutions, sp.FiniteSet) or solutions == sp.S.EmptySet


def _solve_factor(f, angle, position, never_zero: Callable[[sp.Expr], bool]):
    """(angle set, position set) of ``f = 0``: FiniteSet, ALL or EmptySet; None if out of reach."""
    free = f.free_symbols
    if angle in free and position in free:
        return None
    if angle not in free and position not in free:
        if is_zero(f):
            return (ALL, ALL)
        return (sp.S.EmptySet, sp.S.EmptySet) if never_zero(f) else None
    if angle in free and len(free) > 1:  # the angle with the shape parameter
        return (sp.S.EmptySet, sp.S.EmptySet) if never_zero(f) else None
    if angle in free:
        solutions = sp.solveset(f, angle, sp.Interval.Ropen(0, 2 * sp.pi))
        return (solutions, ALL) if _finite(solutions) else None
    solutions = sp.solveset(f, position, sp.S.Reals)
    return (ALL, solutions) if _finite(solutions) else None


def _meet(a, b):
    if a is ALL:
        return b
    if b is ALL:
        return a
    return sp.FiniteSet(*[x for x in a if any(is_zero(x - y) for y in b)])


def _products(condition, angle, position, never_zero):
    """The set as a list of products (A, B), or None if out of reach."""
    dnf = sp.to_dnf(_atoms(condition))
    conjuncts = dnf.args if isinstance(dnf, sp.Or) else (dnf,)
    products = []
    for conj in conjuncts:
        if conj is sp.false:
            continue
        atoms = conj.args if isinstance(conj, sp.And) else (conj,)
        A, B = ALL, ALL
        for atom in atoms:
            if atom is sp.true:
                continue
            solved = _solve_factor(atom.lhs, angle, position, never_zero)
            if solved is None:
                return None
            A, B = _meet(A, solved[0]), _meet(B, solved[1])
        if not (A == sp.S.EmptySet or B == sp.S.EmptySet):
            products.append((A, B))
    return products


def _slice(products, value):
    """The position set over one angle: ALL or a FiniteSet."""
    out = sp.S.EmptySet
    for A, B in products:
        if A is ALL or any(is_zero(value - a) for a in A):
            if B is ALL:
                return ALL
            out = sp.Union(out, B)
    return out


def _periodic(condition, angle) -> bool:
    return all(
        is_zero(eq.lhs.subs(angle, angle + 2 * sp.pi) - eq.lhs)
        and is_zero(eq.rhs.subs(angle, angle + 2 * sp.pi) - eq.rhs)
        for eq in condition.atoms(sp.Eq)
    )


def compare_zero_sets(first, second, angle, position, never_zero) -> SetDifference | None:
    """Exact comparison of two sets of (angle, position); None where out of reach.

    ``never_zero(f)`` must return True only with a proof that ``f`` has no zero
    on the parameter range.  A set described by a condition that is not
    ``2 pi``-periodic in the angle is not a set of orientations: the point
    ``angle + 2 pi`` then separates the two descriptions.
    """
    if any(c.has(sp.Ne, sp.Not) for c in (first, second)):
        return None  # complements are not finite unions of products: out of reach here
    sets = [_products(c, angle, position, never_zero) for c in (first, second)]
    if any(p is None for p in sets):
        return None
    angles = []
    for products in sets:
        for A, _ in products:
            if A is not ALL:
                angles += [a for a in A if not any(is_zero(a - b) for b in angles)]
    generic = sp.Rational(1, 3)
    while any(is_zero(generic - a) for a in angles):
        generic += 1
    for value in [*angles, generic]:
        one, two = (_slice(p, value) for p in sets)
        if one is ALL and two is ALL:
            continue
        if one is ALL or two is ALL:
            finite = two if one is ALL else one
            y = sp.Rational(1, 7)
            while any(is_zero(y - b) for b in finite):
                y += 1
            return SetDifference(False, {angle: value, position: y}, one is ALL)
        extra = [b for b in one if not any(is_zero(b - c) for c in two)]
        if extra:
            return SetDifference(False, {angle: value, position: extra[0]}, True)
        extra = [c for c in two if not any(is_zero(b - c) for b in one)]
        if extra:
            return SetDifference(False, {angle: value, position: extra[0]}, False)
    for k, condition in enumerate((first, second)):
        if not _periodic(condition, angle):
            for value in angles:
                here = _slice(sets[k], value)
                y = next(iter(here)) if here not in (ALL, sp.S.EmptySet) else sp.Rational(1, 7)
                point = {angle: value + 2 * sp.pi, position: y}
                if bool(condition.subs(point)) != bool(condition.subs({angle: value, position: y})):
                    return SetDifference(False, point, bool(first.subs(point)))
    return SetDifference(True)
