r"""Proofs that two printed statements say the same thing, for the mutation harness.

The harness (:mod:`kalman.claims.mutation`) must not count a mutant that is the
original statement in another form, and must not count a different statement
that is true either; both need a proof, never a guess.  The proofs here are
each sufficient, none necessary (a pair they cannot relate is counted):

* **canonical form**: both sides, or entries, equal after
  :func:`~kalman.systems.canonical.canonical`;
* **same zero set**: for relations ``=`` and ``\neq``, the numerators of
  ``lhs - rhs`` have the same square-free part up to a non-zero constant and
  the denominators are equal up to one, so both relations describe the same
  set of points (``y^2 = 0`` and ``y = 0``, ``u^2 \neq 0`` and ``u \neq 0``);
  the same holds after substituting any functions for the variables, so an
  identity read this way holds for both or neither;
* **bracket antisymmetry**: Poisson brackets are first put in a normal form
  by ``{F, F} = 0``, ``{G, F} = -{F, G}`` and bilinearity in numbers
  (:func:`bracket_normal_form`), true of every Poisson bracket;
* **same law**: two stochastic equations ``dX = a dt + b dW`` whose drifts are
  equal and whose diffusion coefficients differ only in sign define the same
  process law (``-W`` is a Wiener process).

:func:`tautology` proves a statement true by itself (every link ``a = a``
after the bracket normal form), and :func:`without_zero_terms` drops the terms
a caller has proved zero (a bracket of the model that vanishes identically).
"""

from __future__ import annotations

from collections.abc import Callable

import sympy as sp
from sympy.core.relational import Relational
from sympy.polys.polyerrors import BasePolynomialError

from kalman.latex.forms import Increment, PoissonBracket
from kalman.latex.plain_text import sympy_value
from kalman.systems.canonical import canonical

__all__ = [
    "bracket_normal_form",
    "chain_links",
    "same_statement",
    "tautology",
    "without_zero_terms",
]


def _rebuild(expr: sp.Basic, args: list) -> sp.Basic:
    if isinstance(expr, Relational):
        return expr.func(*args, evaluate=False)
    if isinstance(expr, sp.And | sp.Or):
        return expr.func(*args, evaluate=False)
    return expr.func(*args)


def bracket_normal_form(expr: sp.Basic) -> sp.Basic:
    """``expr`` with every Poisson bracket reduced by antisymmetry and bilinearity in numbers."""
    if isinstance(expr, sp.MatrixBase):
        return sp.ImmutableMatrix(expr.applyfunc(bracket_normal_form))
    if not isinstance(expr, sp.Basic) or not expr.args:
        return expr
    args = [bracket_normal_form(a) for a in expr.args]
    if not isinstance(expr, PoissonBracket):
        return _rebuild(expr, args)
    (c_first, first), (c_second, second) = (sympy_value(a).as_coeff_Mul() for a in args)
    if c_first == 0 or c_second == 0 or first == second:
        return sp.S.Zero
    sign = 1
    if sp.default_sort_key(first) > sp.default_sort_key(second):
        first, second, sign = second, first, -1
    return sign * c_first * c_second * PoissonBracket(first, second)


def without_zero_terms(expr: sp.Basic, is_zero_term: Callable[[sp.Basic], bool]) -> sp.Basic:
    """``expr`` with each bracket that ``is_zero_term`` proves identically zero replaced by 0."""
    if not isinstance(expr, sp.Basic) or not expr.args:
        return expr
    if isinstance(expr, PoissonBracket) and is_zero_term(expr):
        return sp.S.Zero
    return _rebuild(expr, [without_zero_terms(a, is_zero_term) for a in expr.args])


def chain_links(statement: sp.Basic) -> list[Relational] | None:
    """The links of a printed relation or chain ``a = b = c``, left to right; else ``None``.

    The reader returns a chain as a conjunction, whose arguments SymPy sorts;
    the printed order is recovered by following each link's right-hand side to
    the next link's left-hand side (the first start, in SymPy's order, from
    which every link is used).
    """
    if isinstance(statement, Relational):
        return [statement]
    if not (
        isinstance(statement, sp.And) and all(isinstance(a, Relational) for a in statement.args)
    ):
        return None
    links = list(statement.args)
    for start in range(len(links)):
        order, rest = [links[start]], links[:start] + links[start + 1 :]
        while rest:
            following = next((x for x in rest if x.lhs == order[-1].rhs), None)
            if following is None:
                break
            order.append(following)
            rest.remove(following)
        if not rest:
            return order
    return links


_links = chain_links


def _canonical_zero(expr: sp.Expr) -> bool:
    try:
        return canonical(expr) == 0
    except Exception:  # noqa: BLE001 -- a form canonical cannot reduce is not proved zero
        return False


def tautology(statement: sp.Basic) -> bool:
    """Every link of ``statement`` is ``a = a`` once brackets are in normal form."""
    links = _links(bracket_normal_form(statement))
    return links is not None and all(
        isinstance(link, sp.Eq) and _canonical_zero(link.lhs - link.rhs) for link in links
    )


def _same_expression(a: sp.Basic, b: sp.Basic) -> bool:
    if a == b:
        return True
    if isinstance(a, sp.Expr) and isinstance(b, sp.Expr) and not a.has(sp.Piecewise):
        return _canonical_zero(a - b)
    return False


def _square_free(numerator: sp.Expr) -> sp.Expr:
    """The square-free part of a non-zero numerator (1 for a number)."""
    expanded = sp.expand(numerator)
    return sp.S.One if expanded.is_number else sp.sqf_part(expanded)


def _same_zero_set(a: Relational, b: Relational) -> bool:
    """``lhs - rhs`` of both: equal square-free numerators and denominators, up to constants."""
    try:
        (na, da), (nb, db) = (sp.fraction(sp.together(r.lhs - r.rhs)) for r in (a, b))
        if not sp.cancel(da / db).is_number:
            return False
        if _canonical_zero(na) or _canonical_zero(nb):
            return _canonical_zero(na) and _canonical_zero(nb)
        ratio = sp.cancel(_square_free(na) / _square_free(nb))
    except (BasePolynomialError, TypeError, ValueError):
        return False
    return bool(ratio.is_number) and not _canonical_zero(ratio)


def _same_law(a: sp.Eq, b: sp.Eq, time: sp.Symbol) -> bool:
    """Two equations ``dX = a dt + sum b_k dW_k``: same drift, diffusions equal up to sign."""
    if not (isinstance(a.lhs, Increment) and a.lhs == b.lhs):
        return False
    increments = (a.rhs.atoms(Increment) | b.rhs.atoms(Increment)) - {Increment(time)}
    drift_a, drift_b = (sp.expand(s.rhs).coeff(Increment(time)) for s in (a, b))
    if not _same_expression(drift_a, drift_b):
        return False
    rest = sp.expand(a.rhs - drift_a * Increment(time))
    other = sp.expand(b.rhs - drift_b * Increment(time))
    for dW in increments:
        ca, cb = rest.coeff(dW), other.coeff(dW)
        if not (_same_expression(ca, cb) or _same_expression(ca, -cb)):
            return False
        rest, other = sp.expand(rest - ca * dW), sp.expand(other - cb * dW)
    return _canonical_zero(rest) and _canonical_zero(other) and not (rest.has(Increment))


def same_statement(a: sp.Basic, b: sp.Basic, time: sp.Symbol | None = None) -> str | None:
    """The proof that ``a`` and ``b`` state the same thing (module docstring), or ``None``."""
    a, b = bracket_normal_form(a), bracket_normal_form(b)
    if isinstance(a, sp.MatrixBase) or isinstance(b, sp.MatrixBase):
        if not (isinstance(a, sp.MatrixBase) and isinstance(b, sp.MatrixBase)):
            return None
        if a.shape != b.shape or not all(_same_expression(x, y) for x, y in zip(a, b)):
            return None
        return "canonical form"
    links_a, links_b = _links(a), _links(b)
    if links_a is None or links_b is None:
        if type(a) is type(b) and (
            _same_expression(a, b)
            or (
                isinstance(a, sp.Basic)
                and len(a.args) == len(b.args) == 2
                and all(_same_expression(x, y) for x, y in zip(a.args, b.args))
            )
        ):
            return "canonical form"
        return None
    if len(links_a) != len(links_b) or any(
        type(x) is not type(y) for x, y in zip(links_a, links_b)
    ):
        return None
    proofs = []
    for x, y in zip(links_a, links_b):
        if _same_expression(x.lhs, y.lhs) and _same_expression(x.rhs, y.rhs):
            proofs.append("canonical form")
        elif time is not None and isinstance(x, sp.Eq) and _same_law(x, y, time):
            proofs.append("same law (diffusion up to sign)")
        elif isinstance(x, sp.Eq | sp.Ne) and len(links_a) == 1 and _same_zero_set(x, y):
            proofs.append("same zero set (square-free parts)")
        else:
            return None
    return max(proofs, key=len)
