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
from kalman.claims.statements import read_printed
from kalman.errors import ClaimsError
from kalman.latex.forms import PoissonBracket
from kalman.systems.canonical import canonical, is_zero
from kalman.systems.models import swimmer_in_shear

from .notation import NOTATION, PLAIN_STATES, SYMBOL_MEANINGS
from .reading import with_derived

__all__ = ["evaluate_brackets", "relation_links"]

H0_SYMBOL, H1_SYMBOL = NOTATION.symbol("H_0"), NOTATION.symbol("H_1")
H1_DDOT = NOTATION.symbol(r"\ddot{H_1}")
#: the time derivatives of H_1 the paper's dots print, by order ("a dot denotes a derivative
#: with respect to time"), each computed along extremals
H1_RATES = {NOTATION.symbol(r"\dot{H_1}"): 1, H1_DDOT: 2}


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
    links = relation_links(read_printed(claim, 0, printed[0], NOTATION).statement, claim)
    parts = [
        with_derived(
            _decide(
                link,
                evaluate_brackets(link.lhs, ham),
                evaluate_brackets(link.rhs, ham),
                f"printed {_relation_text(link)}",
            ),
            evaluate_brackets(link.lhs, ham),
            sp.sstr(link.lhs),
            PLAIN_STATES,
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

    One end must be a time derivative of ``H_1`` (``\\ddot{H_1}``, or
    ``\\dot{H_1}``: each computed along extremals as ``{H1, H}`` repeated); a
    middle ``0`` holds on a singular arc, where ``H_1`` vanishes on an
    interval, and so does every derivative; every other term joined to it by
    ``=``, with its brackets computed, must equal that derivative.  The
    singular control is the root in ``u`` of the derivative.
    """
    if len(printed) != 1:
        raise ClaimsError(f"{claim.id}: expects 1 printed formula(s), got {len(printed)}")
    ham = _hamiltonian()
    u = ham.system.controls[0]
    links = relation_links(read_printed(claim, 0, printed[0], NOTATION).statement, claim)
    terms = [links[0].lhs, *(link.rhs for link in links)]
    orders = [H1_RATES[t] for t in terms if t in H1_RATES]
    if not orders:
        rate = canonical(switching_derivatives(ham, 2)[2])
        return Outcome(
            Verdict.REFUTED,
            "reading of the printed chain",
            "the chain contains no time derivative of H_1 (d2H1/dt2 = {{H1, H}, H})",
            rate,
            _meanings(rate),
        )
    order = orders[0]
    rate_symbol = next(t for t in terms if t in H1_RATES)
    rate = canonical(switching_derivatives(ham, order)[order])
    what_rate = "dH1/dt" if order == 1 else f"d{order}H1/dt{order}"
    # the value of each printed term on a singular arc: H1 and its rates vanish there
    values = []
    for term in terms:
        if term in H1_RATES:
            k = H1_RATES[term]
            values.append(
                (f"d{k}H1/dt{k} (computed along extremals)", switching_derivatives(ham, k)[k])
            )
        elif any(term.has(s) for s in H1_RATES):
            raise ClaimsError(
                f"{claim.id}: a time derivative of H_1 may appear only alone, as a term of the chain"
            )
        else:
            values.append((sp.sstr(term), evaluate_brackets(term, ham)))
    # terms joined to the rate by '=' links each equal it; a '\\neq' link is decided on its own
    segment = [0]
    for link in links:
        segment.append(segment[-1] + (0 if isinstance(link, sp.Eq) else 1))
    home = terms.index(rate_symbol)
    parts = []
    for k, (term, (name, value)) in enumerate(zip(terms, values)):
        if term == rate_symbol or segment[k] != segment[home]:
            continue
        if term == 0:  # a printed 0 (not a term that evaluates to 0): the value on the arc
            parts.append(
                Outcome(
                    Verdict.CONFIRMED,
                    "H1 = 0 on an interval",
                    f"{what_rate} = 0 on a singular arc",
                )
            )
        else:
            parts.append(
                with_derived(
                    compare_identity(
                        value, rate, what=f"{name} = {what_rate}", symbols=_meanings(rate)
                    ),
                    rate,
                    NOTATION.token(rate_symbol),
                    PLAIN_STATES,
                )
            )
    for k, link in enumerate(links):
        pair = (terms[k], terms[k + 1]), (values[k][1], values[k + 1][1])
        if not isinstance(link, sp.Eq):
            parts.insert(0, _unequal_link(link, *pair, rate))
        elif segment[k] != segment[home]:
            (_, _), (a, b) = pair
            parts.append(compare_identity(a, b, what=_relation_text(link), symbols=_meanings(a)))
    failed = [o for o in parts if o.verdict != Verdict.CONFIRMED]
    if failed:
        return failed[0]
    roots = sp.solve(rate, u)
    control = roots[0] if len(roots) == 1 else None
    if control is None:
        return Outcome(
            Verdict.INCONCLUSIVE,
            f"CAS: solve {what_rate} = 0 for u",
            f"{what_rate} = 0 has {len(roots)} roots in u",
            rate,
            _meanings(rate),
        )
    control = canonical(control)
    return Outcome(
        Verdict.CONFIRMED if control == 0 else Verdict.REFUTED,
        "CAS: d2H1/dt2 = {{H1,H},H} along extremals; every printed bracket computed; solved for u",
        "; ".join(o.reason for o in parts) + f"; singular control u = {control}",
        control,
        _meanings(control),
        details={what_rate: sp.sstr(rate), "validity": "order-one singular arcs"},
    )
