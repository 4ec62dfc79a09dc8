r"""A printed relation on a parameter read as the set of values it describes.

A claim such as "at ``r = 1`` the motion does not depend on the orientation"
states a property at the parameter values its printed relation describes.  A
reader may print another relation (``r \neq 1``, ``r > 5.49``,
``u \neq \SI{100}{\per\second}``); the statement it then makes is: the set of
values is not empty, and the property holds at every value of it.

:func:`value_set` reads the relation as that set (solved exactly over the
domain the symbol's assumptions give), and :func:`decide_for_every_value`
decides the statement from a check's decision at one value:

* the set is empty: refuted (the statement is about no value);
* a value of the set where the property fails: refuted, with that value as the
  witness (the check's own decision at it, exact or at 30 digits, is quoted);
* a finite set where the property holds at every value: confirmed;
* an infinite set: confirmed only by a proof on the whole set that the check
  supplies (tried first); failing one, exact values of the set near its
  boundary are tried as witnesses; values that all hold are not a proof, so the
  verdict is then ``inconclusive`` and the reason names the values tried.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import sympy as sp

from kalman.claims.registry import Outcome, Verdict, Witness
from kalman.errors import ClaimsError

__all__ = ["ValueSet", "decide_for_every_value", "value_set"]

_ORDER = (sp.Eq, sp.Ne, sp.StrictLessThan, sp.StrictGreaterThan, sp.LessThan, sp.GreaterThan)


@dataclass(frozen=True)
class ValueSet:
    """The values of ``symbol`` (in ``unit``) that a printed relation describes.

    Attributes
    ----------
    symbol : sympy.Symbol
    values : sympy.Set
        A subset of the symbol's domain, as numbers of ``unit``.
    relation : str
        The printed relation, for reasons.
    exact_point : bool
        The relation is ``symbol = value`` or ``symbol \approx value``: one value named outright.
    empty_because : str
        Why the set is empty, when it is.
    """

    symbol: sp.Symbol
    values: sp.Set
    relation: str
    exact_point: bool = False
    empty_because: str = ""


def _domain(symbol: sp.Symbol) -> sp.Set:
    """The values the symbol's assumptions allow."""
    if symbol.is_positive:
        return sp.Interval.open(0, sp.oo)
    if symbol.is_nonnegative:
        return sp.Interval(0, sp.oo)
    if symbol.is_real:
        return sp.S.Reals
    raise ClaimsError(f"{symbol}: a parameter set needs a real symbol")


def value_set(
    relation: sp.Basic, symbol: sp.Symbol, unit: sp.Expr = sp.S.One, *, domain: sp.Set | None = None
) -> ValueSet:
    """The set of values of ``symbol`` described by a printed ``relation``.

    Parameters
    ----------
    relation : sympy relational or :class:`~kalman.latex.forms.Approximately`
        ``=``, ``\\approx``, ``\\neq``, ``<``, ``>``, ``\\leq`` or ``\\geq``
        between expressions in ``symbol`` (either side may hold it, or neither).
    symbol : sympy.Symbol
        The parameter; its values are numbers of ``unit``.
    unit : sympy expression
        Physical unit of the parameter (``1 / second``); the relation is
        divided by it, and a relation whose sides then keep a unit is between
        quantities of different dimensions, so no value satisfies it.
    domain : sympy.Set, optional
        Default: from the symbol's assumptions (positive, non-negative, real).

    Returns
    -------
    ValueSet

    Raises
    ------
    ClaimsError
        If ``relation`` is not one of the relations above.
    """
    from sympy.physics.units.quantities import Quantity

    from kalman.latex.forms import Approximately

    domain = _domain(symbol) if domain is None else domain
    text = sp.sstr(relation)
    approximate = isinstance(relation, Approximately)
    if not (approximate or isinstance(relation, _ORDER)):
        raise ClaimsError(f"expects a relation on {symbol} such as '{symbol} = value', got {text}")
    value = sp.Dummy("v", real=True)
    difference = sp.simplify(
        (relation.lhs - relation.rhs).subs(symbol, value * unit) / unit
    )  # in numbers of unit
    if difference.free_symbols - {value}:
        others = sorted(str(s) for s in difference.free_symbols - {value})
        raise ClaimsError(f"expects a relation on {symbol} alone, got {text} (also in {others})")
    if difference.atoms(Quantity):
        return ValueSet(
            symbol, sp.S.EmptySet, text, empty_because="the two sides have different units"
        )
    kind = sp.Eq if approximate else type(relation)
    solved = sp.solveset(kind(difference, 0), value, domain)
    point = (approximate or kind is sp.Eq) and symbol in (relation.lhs, relation.rhs)
    reason = "" if solved != sp.S.EmptySet else f"no value of {symbol} in {domain} satisfies it"
    return ValueSet(symbol, solved, text, point, reason)


def _candidates(values: sp.Set) -> list[sp.Expr]:
    """Exact values of an infinite set to try as witnesses, near its boundary first."""
    ends = sorted(
        (b for b in values.boundary if b.is_finite and b.is_real), key=sp.default_sort_key
    )
    steps = (sp.Rational(1, 10), 1, 10)
    tried = [sp.S.Zero, sp.S.One, -sp.S.One, sp.Integer(2), sp.Rational(1, 2)]
    for b in ends:
        tried += [b + s for s in steps] + [b - s for s in steps] + [2 * b, b / 2, 10 * b]
    tried += [sp.Integer(10), sp.Integer(100), sp.Integer(-10)]
    out: list[sp.Expr] = []
    for v in tried:
        if v not in out and values.contains(v) is sp.true:
            out.append(v)
    return out


def decide_for_every_value(
    read: ValueSet,
    at_value: Callable[[sp.Expr], Outcome],
    *,
    on_set: Callable[[sp.Set], Outcome | None] | None = None,
) -> Outcome:
    """Decide "the property holds at every value of ``read``" (module docstring).

    Parameters
    ----------
    read : ValueSet
        The printed relation read as a set (:func:`value_set`).
    at_value : callable
        The check's decision of the property at one value of the parameter.
    on_set : callable, optional
        A proof on a whole infinite set; returns a confirmed outcome, or
        ``None`` (or another verdict) when it does not conclude.

    Returns
    -------
    Outcome
        For a relation naming one value outright, the check's own outcome at it.
    """
    name, values = read.symbol, read.values
    if values == sp.S.EmptySet:
        return Outcome(
            Verdict.REFUTED,
            "exact: the printed relation solved over the parameter's domain",
            f"the printed {read.relation} describes no value of {name}: {read.empty_because}",
        )
    proof = None
    if isinstance(values, sp.FiniteSet):
        points = sorted(values, key=sp.default_sort_key)
        if read.exact_point and len(points) == 1:
            return at_value(points[0])
        tried = points
    else:
        proof = on_set(values) if on_set is not None else None
        if proof is not None and proof.verdict in (
            Verdict.CONFIRMED,
            Verdict.CONFIRMED_UP_TO_CONVENTION,
        ):
            return proof
        try:
            tried = _candidates(values)
        except (TypeError, ValueError, NotImplementedError):
            tried = []  # a set SymPy cannot bound (a ConditionSet): no value to try
    outcomes = [(v, at_value(v)) for v in tried]
    for v, outcome in outcomes:
        if outcome.verdict == Verdict.REFUTED:
            witness = outcome.witness or Witness(
                {name.name: sp.sstr(v)}, "the property, at every value of the set", outcome.reason
            )
            return replace(
                outcome,
                method=f"witness value from the printed set; {outcome.method}",
                reason=f"{name} = {sp.sstr(v)} is in the set {sp.sstr(values)} of the printed "
                f"{read.relation}, and there ({outcome.method}): {outcome.reason}",
                witness=replace(witness, point={name.name: sp.sstr(v), **witness.point}),
            )
    if isinstance(values, sp.FiniteSet):
        weakest = [o for _, o in outcomes if o.verdict != Verdict.CONFIRMED]
        if not weakest:
            return Outcome(
                Verdict.CONFIRMED,
                f"every value of the finite set; {outcomes[0][1].method}",
                "; ".join(f"{name} = {sp.sstr(v)}: {o.reason}" for v, o in outcomes),
                outcomes[0][1].derived,
                outcomes[0][1].symbols,
            )
        return weakest[0]
    if proof is not None:
        return proof  # the check's own account of the proof that did not conclude
    sample = ", ".join(sp.sstr(v) for v in tried)
    return Outcome(
        Verdict.INCONCLUSIVE,
        "witness search over exact values of the printed set (evidence, not a proof)",
        f"the property holds at every value tried of the set {sp.sstr(values)} of the printed "
        f"{read.relation} ({sample}); it was not proved for every value",
    )
