"""Checks of the singular-arc claims of Section 3: the brackets and the singular control.

Both read the whole printed statement: every Poisson bracket ``{F, G}`` it holds
is computed from the model's Hamiltonian (``eq:hamiltonian``), every relation is
decided, and a chain ``a = 0 = b`` is decided link by link.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian, singular_control, switching_derivatives
from kalman.claims.equivalence import chain_links
from kalman.claims.registry import Claim, Outcome, Verdict, check, compare_identity
from kalman.errors import ClaimsError
from kalman.latex.forms import PoissonBracket
from kalman.latex.parser import parse_printed
from kalman.systems.canonical import canonical, is_zero
from kalman.systems.models import swimmer_in_shear

from .notation import NOTATION, SYMBOL_MEANINGS

__all__ = ["evaluate_brackets", "relation_links"]

H0_SYMBOL, H1_SYMBOL = NOTATION.symbol("H_0"), NOTATION.symbol("H_1")
H1_DDOT = NOTATION.symbol(r"\ddot{H_1}")


@cache
def _hamiltonian():
    return hamiltonian(swimmer_in_shear())


_RELATION_SIGNS = {sp.Eq: "=", sp.Ne: "!=", sp.Lt: "<", sp.Le: "<=", sp.Gt: ">", sp.Ge: ">="}


def _relation_text(link: sp.Basic) -> str:
    """``lhs = rhs`` (or ``!=``, ``<``, ...) for a reason, instead of SymPy's ``Eq(lhs, rhs)``."""
    sign = _RELATION_SIGNS.get(type(link))
    if sign is None:
        return sp.sstr(link)
    return f"{sp.sstr(link.lhs)} {sign} {sp.sstr(link.rhs)}"


def _meanings(expr: object) -> dict[str, str]:
    if not isinstance(expr, sp.Basic):
        return {}
    return {s.name: SYMBOL_MEANINGS.get(s.name, "") for s in expr.free_symbols}


def evaluate_brackets(expr: sp.Basic, ham) -> sp.Expr:
    """``expr`` with ``H_0, H_1`` replaced by the model's and every bracket computed."""
    expr = expr.xreplace({H0_SYMBOL: ham.H0, H1_SYMBOL: ham.H1})
    brackets = sorted(expr.atoms(PoissonBracket), key=lambda b: sp.count_ops(b))
    while brackets:
        inner = brackets[0]
        expr = expr.xreplace({inner: ham.bracket(*inner.args)})
        brackets = sorted(expr.atoms(PoissonBracket), key=lambda b: sp.count_ops(b))
    return canonical(expr)


def relation_links(parsed: sp.Basic, claim: Claim) -> list[sp.core.relational.Relational]:
    """The relations of a printed statement, left to right (one, or the links of a chain)."""
    links = chain_links(parsed)
    if links is not None:
        return links
    raise ClaimsError(f"{claim.id}: expects a relation such as 'a = b', got {parsed}")


def _decide(link: sp.core.relational.Relational, lhs: sp.Expr, rhs: sp.Expr, what: str) -> Outcome:
    """Decide one printed relation between two computed sides (=, != exactly; others refused)."""
    if isinstance(link, sp.Eq):
        return compare_identity(lhs, rhs, what=what, symbols=_meanings(rhs))
    if isinstance(link, sp.Ne):
        equal = is_zero(lhs - rhs)
        return Outcome(
            Verdict.REFUTED if equal else Verdict.CONFIRMED,
            "CAS: multiple-angle normal form of lhs - rhs",
            f"{what}: the two sides are {'identically equal' if equal else 'not identically equal'}",
            canonical(lhs - rhs),
            _meanings(lhs - rhs),
        )
    raise ClaimsError(f"{what}: expects '=' or '\\neq', got {type(link).__name__}")


@check("singular_arc_brackets")
def singular_arc_brackets(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Each printed bracket relation decided from the model; {{H1,H0},H1} on the singular surface."""
    if len(printed) != 1:
        raise ClaimsError(f"{claim.id}: expects 1 printed formula(s), got {len(printed)}")
    ham = _hamiltonian()
    sing = singular_control(ham)
    links = relation_links(parse_printed(printed[0], NOTATION), claim)
    parts = [
        _decide(
            link,
            evaluate_brackets(link.lhs, ham),
            evaluate_brackets(link.rhs, ham),
            f"printed {_relation_text(link)}",
        )
        for link in links
    ]
    failed = [o for o in parts if o.verdict != Verdict.CONFIRMED]
    if failed:
        return failed[0]
    # On a singular arc H1 = {H1, H0} = 0: solve for p_theta and p_y, then H101 there.
    p_x, p_y, p_t = ham.costates
    solved = sp.solve([ham.H1, sing.H10], [p_t, p_y], dict=True)
    on_surface = [canonical(sing.H101.subs(s), collect=(p_x,)) for s in solved]
    nonzero = sing.H101 != 0 and all(v != 0 for v in on_surface)
    if not nonzero:
        return Outcome(
            Verdict.REFUTED,
            "CAS: {{H1,H0},H1} restricted to H1 = {H1,H0} = 0",
            "{{H1, H0}, H1} vanishes on the singular surface",
            sing.H101,
            _meanings(sing.H101),
        )
    return Outcome(
        Verdict.CONFIRMED,
        "CAS: every printed bracket computed from the model's Hamiltonian; "
        "{{H1,H0},H1} restricted to H1 = {H1,H0} = 0",
        "; ".join(o.reason for o in parts)
        + "; {{H1,H0},H1} is not identically zero, also on the singular surface",
        sing.H101,
        _meanings(sing.H101),
        details={
            "{H1, H0}": sp.sstr(sing.H10),
            "{{H1, H0}, H1} on H1 = {H1, H0} = 0": [sp.sstr(v) for v in on_surface],
        },
    )


def _unequal_link(
    link: sp.core.relational.Relational,
    terms: tuple[sp.Expr, sp.Expr],
    values: tuple[sp.Expr, sp.Expr],
    second: sp.Expr,
) -> Outcome:
    """A printed ``a \\neq b`` of the chain, decided from the values of its two sides.

    On a singular arc d2H1/dt2 = 0; a printed ``0`` is that value, and so is a
    term identically equal to d2H1/dt2.  Two sides that both vanish there, or
    that are identically equal, refute the link; two computed sides not
    identically equal confirm it (as ``=`` is decided identically); a printed 0
    against a term not shown to vanish on singular arcs is not decided.
    """
    method = "CAS: the brackets of both sides computed from the model's Hamiltonian"
    if not isinstance(link, sp.Ne):
        return Outcome(
            Verdict.INCONCLUSIVE,
            method,
            f"the order relation {_relation_text(link)} is not decided",
        )
    on_arc_zero = [t == 0 or is_zero(v - second) for t, v in zip(terms, values)]
    if all(on_arc_zero):
        return Outcome(
            Verdict.REFUTED,
            method,
            f"printed {_relation_text(link)}: both sides vanish on a singular arc, where d2H1/dt2 = 0",
            second,
            _meanings(second),
        )
    if 0 in terms:
        return Outcome(
            Verdict.INCONCLUSIVE,
            method,
            f"printed {_relation_text(link)}: whether the other side vanishes on singular arcs is not decided",
        )
    equal = is_zero(values[0] - values[1])
    return Outcome(
        Verdict.REFUTED if equal else Verdict.CONFIRMED,
        method,
        f"printed {_relation_text(link)}: the two sides are "
        f"{'identically equal' if equal else 'not identically equal'}",
        canonical(values[0] - values[1]),
        _meanings(values[0] - values[1]),
    )


@check("singular_control_zero")
def singular_control_zero(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The printed chain d2H1/dt2 = 0 = (brackets) decided link by link; its root in u computed.

    The left end must be the second time derivative of ``H_1`` (computed along
    extremals); a middle ``0`` holds on a singular arc, where ``H_1`` vanishes
    on an interval; the right end, with its brackets computed, must equal
    d2H1/dt2.  The singular control is the root in ``u`` of the right end.
    """
    if len(printed) != 1:
        raise ClaimsError(f"{claim.id}: expects 1 printed formula(s), got {len(printed)}")
    ham = _hamiltonian()
    u = ham.system.controls[0]
    second = canonical(switching_derivatives(ham, 2)[2])
    links = relation_links(parse_printed(printed[0], NOTATION), claim)
    terms = [links[0].lhs, *(link.rhs for link in links)]
    # the value of each printed term on a singular arc: d2H1/dt2 there is 0, H1 and its rate too
    values = []
    for term in terms:
        if term == H1_DDOT:
            values.append(("d2H1/dt2 (computed along extremals)", second))
        elif term.has(H1_DDOT):
            raise ClaimsError(
                f"{claim.id}: d2H1/dt2 may appear only alone, as one end of the chain"
            )
        else:
            values.append((sp.sstr(term), evaluate_brackets(term, ham)))
    if H1_DDOT not in terms:
        return Outcome(
            Verdict.REFUTED,
            "reading of the printed chain",
            "the chain does not contain d2H1/dt2",
            second,
            _meanings(second),
        )
    # terms joined to d2H1/dt2 by '=' links each equal it; a '\\neq' link is decided on its own
    segment = [0]
    for link in links:
        segment.append(segment[-1] + (0 if isinstance(link, sp.Eq) else 1))
    home = terms.index(H1_DDOT)
    parts = []
    for k, (term, (name, value)) in enumerate(zip(terms, values)):
        if term == H1_DDOT or segment[k] != segment[home]:
            continue
        if term == 0:  # a printed 0 (not a term that evaluates to 0): the value on the arc
            parts.append(
                Outcome(
                    Verdict.CONFIRMED, "H1 = 0 on an interval", "d2H1/dt2 = 0 on a singular arc"
                )
            )
        else:
            parts.append(
                compare_identity(
                    value, second, what=f"{name} = d2H1/dt2", symbols=_meanings(second)
                )
            )
    for k, link in enumerate(links):
        pair = (terms[k], terms[k + 1]), (values[k][1], values[k + 1][1])
        if not isinstance(link, sp.Eq):
            parts.insert(0, _unequal_link(link, *pair, second))
        elif segment[k] != segment[home]:
            (_, _), (a, b) = pair
            parts.append(compare_identity(a, b, what=_relation_text(link), symbols=_meanings(a)))
    failed = [o for o in parts if o.verdict != Verdict.CONFIRMED]
    if failed:
        return failed[0]
    roots = sp.solve(second, u)
    control = roots[0] if len(roots) == 1 else None
    if control is None:
        return Outcome(
            Verdict.INCONCLUSIVE,
            "CAS: solve d2H1/dt2 = 0 for u",
            f"d2H1/dt2 = 0 has {len(roots)} roots in u",
            second,
            _meanings(second),
        )
    control = canonical(control)
    return Outcome(
        Verdict.CONFIRMED if control == 0 else Verdict.REFUTED,
        "CAS: d2H1/dt2 = {{H1,H},H} along extremals; every printed bracket computed; solved for u",
        "; ".join(o.reason for o in parts) + f"; singular control u = {control}",
        control,
        _meanings(control),
        details={"d2H1/dt2": sp.sstr(second), "validity": "order-one singular arcs"},
    )
