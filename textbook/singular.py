"""Singular arcs with known answers: Zermelo's problem in a linear shear, Fuller's problem.

Both are derived by :func:`kalman.analysis.singular.singular_feedback` on the
minimum-time Hamiltonian of the system (:func:`kalman.hamiltonian`); for
Fuller's problem, posed as a Mayer problem with the cost ``c' = x^2`` as a state,
the constant costate of ``c`` is the multiplier of the cost, so the switching
function and its derivatives are those of Fuller's Hamiltonian.
"""

from __future__ import annotations

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian
from kalman.analysis.singular import singular_feedback
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.textbook.notation import ANSWER_SYMBOLS
from kalman.textbook.reading import combine, decide
from kalman.textbook.systems import fuller, zermelo_shear

__all__: list[str] = []

U_S = ANSWER_SYMBOLS["u_s"]


@check("textbook_zermelo_singular_control")
def zermelo_singular_control(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """``u_s = sin^2 theta``: the library's singular feedback against the printed one."""
    method = "kalman.analysis.singular.singular_feedback (costate eliminated, state feedback)"
    feedback = singular_feedback(hamiltonian(zermelo_shear()))
    if feedback.order != 1 or feedback.control is None:
        return Outcome(Verdict.INCONCLUSIVE, method, feedback.note)
    outcome = decide(
        printed[0],
        {U_S: feedback.control},
        what="singular control",
        symbols={"theta": "heading"},
    )
    return combine(
        [outcome],
        method,
        "Zermelo's singular control",
        feedback.control,
        derivation=feedback.note,
        kelley=sp.sstr(feedback.kelley),
    )


@check("textbook_fuller_order")
def fuller_order(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The order ``q`` of Fuller's singular arc, its control, and Kelley's condition."""
    method = "kalman.analysis.singular.singular_feedback on Fuller's Hamiltonian"
    feedback = singular_feedback(hamiltonian(fuller()))
    if feedback.order is None:
        return Outcome(Verdict.INCONCLUSIVE, method, feedback.note)
    parts = [
        decide(printed[0], {ANSWER_SYMBOLS["q"]: feedback.order}, what="order of the singular arc"),
        decide(printed[1], {U_S: feedback.control}, what="singular control"),
    ]
    # Kelley's condition (-1)^(q+1) {D_k, H1} >= 0 for the normal multiplier p_c = -1; at a
    # junction of a singular arc of even order with a bang arc the control cannot be
    # piecewise continuous (McDanell & Powers 1971): optimal arcs reaching it chatter
    p_c = sp.Symbol("p_c", real=True)
    kelley = sp.simplify(feedback.kelley.subs(p_c, -1))
    holds = kelley.is_nonnegative is True
    junction = (
        f"order {feedback.order} is even and Kelley's condition holds: a junction with a bang "
        "arc chatters (McDanell & Powers 1971)"
        if holds and feedback.order % 2 == 0
        else f"order {feedback.order}, Kelley's condition {sp.sstr(kelley)} >= 0: "
        f"{'holds' if holds else 'not shown'}"
    )
    if not holds:
        parts.append(Outcome(Verdict.INCONCLUSIVE, method, f"Kelley's condition: {junction}"))
    return combine(
        parts,
        method,
        "Fuller's singular arc",
        sp.Integer(feedback.order),
        derivation=feedback.note,
        kelley=f"{sp.sstr(feedback.kelley)} = {sp.sstr(kelley)} at p_c = -1",
        junction=junction,
    )
