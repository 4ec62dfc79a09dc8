"""Checks of the Hamiltonian claims of Section 3: the split H = p0 + H0 + u H1 and the command law."""

from __future__ import annotations

from functools import cache

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian, p0, singular_control
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError
from kalman.latex.parser import parse_printed
from kalman.systems.canonical import canonical
from kalman.systems.faxen import (
    u,
)
from kalman.systems.models import swimmer_in_shear

from .notation import NOTATION
from .reading import _combine, _decide, _expr, _need, named_first


@cache
def _hamiltonian():
    return hamiltonian(swimmer_in_shear())


@check("hamiltonian_split")
def hamiltonian_split(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """H0 and H1 compared exactly; H - (H0 + u H1) computed to name the p0 convention."""
    _need(printed, 2, claim)
    ham = _hamiltonian()
    # the printed values where they are given as equations; a relation such as '\\neq' states a
    # property of the model's H0 or H1 (decided above), so the split is formed with the model's
    H0, H1 = (
        value if isinstance(value, sp.Expr) else derived
        for value, derived in zip(
            (_expr(p, NOTATION.symbol(n)) for p, n in zip(printed, ("H_0", "H_1"))),
            (ham.H0, ham.H1),
        )
    )
    parts = [
        _decide(printed[0], NOTATION.symbol("H_0"), ham.H0, what="H0"),
        _decide(printed[1], NOTATION.symbol("H_1"), ham.H1, what="H1"),
    ]
    rest = canonical(ham.H - (H0 + u * H1))
    out = _combine(parts, "Hamiltonian split", sp.ImmutableMatrix([ham.H0, ham.H1]))
    if out.verdict == Verdict.CONFIRMED and rest != 0:
        if rest == p0:
            return Outcome(
                Verdict.CONFIRMED_UP_TO_CONVENTION,
                out.method + "; H - (H0 + u H1) = p0 computed",
                "H0, H1 as printed; H = p0 + H0 + u H1 (p0 is folded out of H0)",
                out.derived,
                out.symbols,
                details={
                    "convention": "the constant p0 is omitted from H0; brackets are unaffected"
                },
            )
        return Outcome(
            Verdict.REFUTED,
            "CAS",
            f"H - (H0 + u H1) = {rest}",
            out.derived,
            out.symbols,
        )
    return out


def _branches(text: str, claim: Claim) -> dict[str, sp.Expr] | str:
    """``{'<': value, '>': value, '=': value}`` of a printed ``u = {cases in H_1}``, or what is wrong."""
    control, h1 = NOTATION.symbol("u"), NOTATION.symbol("H_1")
    parsed = named_first(parse_printed(text, NOTATION), control)
    if not isinstance(parsed, sp.Eq | sp.Ne) or not isinstance(parsed.rhs, sp.Piecewise):
        raise ClaimsError(f"{claim.id}: expects 'u = <case array in H_1>'")
    if isinstance(parsed, sp.Ne):
        return "the printed statement says u differs from the law, but u is defined by it"
    if parsed.lhs != control:
        return f"the left-hand side is {parsed.lhs}, not the control u"
    marks = {sp.StrictLessThan: "<", sp.StrictGreaterThan: ">", sp.Equality: "="}
    flipped = {"<": ">", ">": "<", "=": "="}
    branches: dict[str, sp.Expr] = {}
    for value, condition in parsed.rhs.args:
        mark = marks.get(type(condition))
        if mark is None:
            return f"the condition {condition} is not a comparison of H_1 with 0"
        if (condition.lhs, condition.rhs) == (h1, 0):
            branches[mark] = value
        elif (condition.lhs, condition.rhs) == (0, h1):
            branches[flipped[mark]] = value
        else:
            return f"the condition {condition} is not a comparison of H_1 with 0"
    if set(branches) != {"<", ">", "="} or len(parsed.rhs.args) != 3:
        return "the law needs exactly the three branches H_1 < 0, H_1 > 0, H_1 = 0"
    return branches


@check("command_law")
def command_law(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Maximise H0 + u H1 over [u_min, u_max]: H(u*) - H(u) = (u* - u) H1 >= 0 decides each branch.

    The printed statement is read whole: its left-hand side must be ``u``, its
    relation ``=``, and each branch's condition a comparison of ``H_1`` with 0.
    """
    _need(printed, 1, claim)
    u_min, u_max = NOTATION.symbol(r"u_{\text{min}}"), NOTATION.symbol(r"u_{\text{max}}")
    branches = _branches(printed[0], claim)
    if isinstance(branches, str):
        return Outcome(Verdict.REFUTED, "reading of the printed law", branches, None, {})
    h1 = sp.Symbol("H_1", real=True)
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
    wrong = [rel for rel in ("<", ">", "=") if sp.simplify(branches[rel] - derived[rel]) != 0]
    if wrong:
        return Outcome(
            Verdict.REFUTED,
            "exact maximisation of the affine Hamiltonian; singular control from the brackets",
            f"branch H_1 {wrong[0]} 0 should be u = {derived[wrong[0]]}, printed {branches[wrong[0]]}",
            law,
            {"H_1": "switching function", "u_min": "lower bound", "u_max": "upper bound"},
        )
    return Outcome(
        Verdict.CONFIRMED,
        "exact maximisation of the affine Hamiltonian over [u_min, u_max]; singular branch from "
        "{{H1,H0},H0} = 0",
        "bang arcs as printed; u = 0 on singular arcs (H1 = 0 on an interval)",
        law,
        {"H_1": "switching function", "u_min": "lower bound", "u_max": "upper bound"},
        details={
            "note": "the branch H_1 = 0 applies on intervals where H1 vanishes (singular arcs); "
            "at isolated zeros of H1 the value of u is immaterial"
        },
    )


def _nonneg_given_bounds(expr: sp.Expr, u_min: sp.Symbol, u_max: sp.Symbol) -> bool:
    """Is ``expr >= 0`` whenever ``u_min < 0 < u_max``?  Exact for affine ``expr``."""
    a, b = sp.symbols("a b", positive=True)
    return sp.simplify(expr.subs({u_min: -a, u_max: b})).is_nonnegative is True
