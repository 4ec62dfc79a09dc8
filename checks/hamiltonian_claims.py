"""Checks of the Hamiltonian claims of Section 3: the split H = p0 + H0 + u H1 and the command law."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian, p0, singular_control
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError
from kalman.latex.printer import to_latex
from kalman.systems.canonical import canonical
from kalman.systems.faxen import (
    u,
)
from kalman.systems.models import swimmer_in_shear

from .notation import NOTATION, PLAIN_STATES
from .reading import _combine, _decide, _need, derived_formula, named_first, read_formula


@cache
def _hamiltonian():
    return hamiltonian(swimmer_in_shear())


@check("hamiltonian_split")
def hamiltonian_split(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The printed H0 and H1 read by what they make of H = p0 + p.f = H0 + u H1.

    ``H1`` must be the coefficient of ``u`` in ``H``.  ``H0`` may be read two
    ways: ``H`` at ``u = 0`` (``p0 + p.f(z, 0)``), which makes the paper's
    ``H = p0 + p.f = H0 + u H1`` literally true (confirmed), or the same
    without the constant ``p0`` (folded out of ``H0``, so ``H = p0 + H0 + u
    H1``: confirmed up to that convention).  A printed ``\\neq`` is refuted
    when its value is ``H0`` under either reading.  The split ``H - (H0 + u
    H1)`` is then computed with the printed values.
    """
    _need(printed, 2, claim)
    ham = _hamiltonian()
    statements = [read_formula(claim, printed, k).statement for k in range(2)]
    h0, h1 = NOTATION.symbol("H_0"), NOTATION.symbol("H_1")
    literal = canonical(ham.H.subs(u, 0))  # p0 + p.f(z, 0): H = H0 + u H1 as printed
    readings = (("H = H0 + u H1", literal), ("p0 folded out of H0", canonical(ham.H0)))
    h1_part = _decide(statements[1], h1, ham.H1, what="H1", notation=PLAIN_STATES)
    h0_parts = [
        (name, _decide(statements[0], h0, value, what="H0", notation=PLAIN_STATES))
        for name, value in readings
    ]
    if isinstance(statements[0], sp.Ne):  # true only if the value is H0 under neither reading
        refuted = [(n, o) for n, o in h0_parts if o.verdict == Verdict.REFUTED]
        name, h0_part = refuted[0] if refuted else h0_parts[0]
    else:
        held = [(n, o) for n, o in h0_parts if o.verdict == Verdict.CONFIRMED]
        name, h0_part = held[0] if held else h0_parts[1]
        if not held:
            h0_part = replace(
                h0_part,
                reason=h0_part.reason
                + f" (or, with p^0 in H_0, {derived_formula(literal, 'H_0', PLAIN_STATES)})",
            )
    derived = sp.ImmutableMatrix([ham.H0, ham.H1])
    out = _combine([h0_part, h1_part], "Hamiltonian split", derived)
    if out.verdict != Verdict.CONFIRMED:
        return out
    # the printed values where they are given as 'H_k = value'; another relation (E^2 H_0 = ...)
    # was decided above as a property of the model's H0 or H1, so the split uses the model's
    H0 = _printed_value(statements[0], h0, dict(readings)[name])
    H1 = _printed_value(statements[1], h1, ham.H1)
    rest = canonical(ham.H - (H0 + u * H1))
    method = out.method + "; H - (H0 + u H1) computed"
    if rest == 0:
        return Outcome(
            Verdict.CONFIRMED,
            method,
            "H0, H1 as printed; H = H0 + u H1 exactly (p0 is part of H0)"
            if name == readings[0][0]
            else "H0, H1 as printed; H = H0 + u H1 exactly",
            out.derived,
            out.symbols,
        )
    if rest == p0:
        return Outcome(
            Verdict.CONFIRMED_UP_TO_CONVENTION,
            method,
            "H0, H1 as printed; H = p0 + H0 + u H1 (p0 is folded out of H0)",
            out.derived,
            out.symbols,
            details={"convention": "the constant p0 is omitted from H0; brackets are unaffected"},
        )
    return Outcome(Verdict.REFUTED, "CAS", f"H - (H0 + u H1) = {rest}", out.derived, out.symbols)


def _printed_value(statement: sp.Basic, symbol: sp.Symbol, model: sp.Expr) -> sp.Expr:
    """The value of a printed ``symbol = value``; ``model`` for any other relation."""
    parsed = named_first(statement, symbol)
    if isinstance(parsed, sp.Eq) and parsed.lhs == symbol and not parsed.rhs.has(symbol):
        return parsed.rhs
    return model


def _condition_set(condition: sp.Basic, h1: sp.Symbol) -> sp.Set | str:
    """The values of ``H_1`` where a printed branch condition holds, or what is wrong with it."""
    if condition is sp.true:
        return sp.S.Reals
    if not isinstance(condition, sp.core.relational.Relational) or isinstance(
        condition, sp.Piecewise
    ):
        return f"the condition {condition} is not a comparison of H_1 with 0"
    if not condition.free_symbols <= {h1}:
        return f"the condition {condition} is not a condition on H_1 alone"
    try:
        values = sp.solveset(condition, h1, sp.S.Reals)
    except (NotImplementedError, TypeError, ValueError):
        return f"the condition {condition} could not be solved for H_1"
    if isinstance(values, sp.ConditionSet):
        return f"the condition {condition} could not be solved for H_1"
    return values


def _set_text(values: sp.Set) -> str:
    """A set of real numbers as a reader writes it: ``(0, 1]``, ``{0}``, unions with 'or'."""
    if isinstance(values, sp.Interval):
        left, right = "(" if values.left_open else "[", ")" if values.right_open else "]"
        return f"{left}{sp.sstr(values.start)}, {sp.sstr(values.end)}{right}"
    if isinstance(values, sp.Union):
        return " or ".join(_set_text(part) for part in values.args)
    if isinstance(values, sp.FiniteSet):
        return "{" + ", ".join(sp.sstr(v) for v in values) + "}"
    return sp.sstr(values)


def _law(text: sp.Basic, claim: Claim) -> list[tuple[sp.Expr, sp.Set]] | str:
    """The printed law ``u = {cases in H_1}`` as ``(value, values of H_1 where it applies)``.

    The first branch whose condition holds applies (as in a case array read
    top to bottom); a value of ``H_1`` where no condition holds leaves ``u``
    undefined, which is what is wrong with the law.
    """
    control, h1 = NOTATION.symbol("u"), NOTATION.symbol("H_1")
    parsed = named_first(text, control)
    if not isinstance(parsed, sp.Eq | sp.Ne) or not isinstance(parsed.rhs, sp.Piecewise):
        raise ClaimsError(f"{claim.id}: expects 'u = <case array in H_1>'")
    if isinstance(parsed, sp.Ne):
        return "the printed statement says u differs from the law, but u is defined by it"
    if parsed.lhs != control:
        return f"the left-hand side is {parsed.lhs}, not the control u"
    remaining: sp.Set = sp.S.Reals
    pieces = []
    for value, condition in parsed.rhs.args:
        values = _condition_set(condition, h1)
        if isinstance(values, str):
            return values
        pieces.append((value, sp.Intersection(values, remaining)))
        remaining = sp.Complement(remaining, values)
    if remaining != sp.S.EmptySet:
        return f"the law leaves u undefined for H_1 in {_set_text(remaining)}"
    return pieces


@check("command_law")
def command_law(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Maximise H0 + u H1 over [u_min, u_max]: H(u*) - H(u) = (u* - u) H1 >= 0 decides each sign.

    The printed statement is read whole and by what it means: its left-hand
    side must be ``u``, its relation ``=``, and each branch's condition a
    relation in ``H_1`` alone, solved over the reals (so ``-H_1 > 0`` is
    ``H_1 < 0``); the law it defines must give, on each of ``H_1 < 0``,
    ``H_1 = 0`` and ``H_1 > 0``, the control the maximum principle gives there.
    """
    _need(printed, 1, claim)
    u_min, u_max = NOTATION.symbol(r"u_{\text{min}}"), NOTATION.symbol(r"u_{\text{max}}")
    pieces = _law(read_formula(claim, printed, 0).statement, claim)
    if isinstance(pieces, str):
        return Outcome(Verdict.REFUTED, "reading of the printed law", pieces, None, {})
    h1 = NOTATION.symbol("H_1")
    w = sp.Symbol("w", real=True)  # any admissible control
    derived = {}
    for relation, sign in (("<", -1), (">", 1)):
        # choose the endpoint whose excess (u* - w) H1 is >= 0 for every w in [u_min, u_max]
        for candidate in (u_min, u_max):
            excess = (candidate - w) * sign
            worst = [excess.subs(w, u_min), excess.subs(w, u_max)]
            if all(
                sp.simplify(x).is_nonnegative or _nonneg_given_bounds(x, u_min, u_max)
                for x in worst
            ):
                derived[relation] = candidate
                break
    derived["="] = singular_control(_hamiltonian()).control
    law = sp.Piecewise((derived["<"], h1 < 0), (derived[">"], h1 > 0), (derived["="], True))
    signs = {
        "<": sp.Interval.open(-sp.oo, 0),
        "=": sp.FiniteSet(0),
        ">": sp.Interval.open(0, sp.oo),
    }
    meanings = {"H_1": "switching function", "u_min": "lower bound", "u_max": "upper bound"}
    for value, values in pieces:
        for relation, where in signs.items():
            overlap = sp.Intersection(values, where)
            if overlap == sp.S.EmptySet or sp.simplify(value - derived[relation]) == 0:
                continue
            return Outcome(
                Verdict.REFUTED,
                "exact maximisation of the affine Hamiltonian; singular control from the brackets",
                f"the printed law gives u = {to_latex(value, NOTATION)} "
                + (
                    f"where H_1 {relation} 0"
                    if overlap == where
                    else f"for H_1 in {_set_text(overlap)}"
                )
                + f"; derived: u = {to_latex(derived[relation], NOTATION)} where H_1 {relation} 0",
                law,
                meanings,
            )
    return Outcome(
        Verdict.CONFIRMED,
        "exact maximisation of the affine Hamiltonian over [u_min, u_max]; singular branch from "
        "{{H1,H0},H0} = 0; the printed conditions solved for H_1",
        "bang arcs as printed; u = 0 on singular arcs (H1 = 0 on an interval)",
        law,
        meanings,
        details={
            "note": "the branch H_1 = 0 applies on intervals where H1 vanishes (singular arcs); "
            "at isolated zeros of H1 the value of u is immaterial"
        },
    )


def _nonneg_given_bounds(expr: sp.Expr, u_min: sp.Symbol, u_max: sp.Symbol) -> bool:
    """Is ``expr >= 0`` whenever ``u_min < 0 < u_max``?  Exact for affine ``expr``."""
    a, b = sp.symbols("a b", positive=True)
    return sp.simplify(expr.subs({u_min: -a, u_max: b})).is_nonnegative is True
