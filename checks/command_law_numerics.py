"""Check of the command law against the computed optima (``optimal_control.toml``).

Every optimum of Figure 3 and Appendix D carries a Pontryagin certificate, which fixes
the sign of ``H1`` on each of its arcs; the printed law, read at that sign, must give the
arc's control (:func:`printed_command_law`).
"""

from __future__ import annotations

import math

import sympy as sp

from kalman.checks.figures import cached_families, care_needed, orientation
from kalman.checks.optima import (
    bangarc_structure,
    number_text,
    singular_control_value,
)
from kalman.checks.printed import COMMAND_LAW, read
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError
from kalman.mintime.certificate import certify
from kalman.mintime.problem import MinTimeProblem

__all__ = ["printed_command_law"]


#: the values of H1 at which a printed law is read: a small positive and negative value (every
#: bang arc that starts or ends at a switch takes them, since H1 = 0 there) and 0 (singular arcs)
_H1_PROBES = {
    "max": sp.Rational(1, 10**6),
    "min": -sp.Rational(1, 10**6),
    "singular": sp.Integer(0),
}


def printed_command_law(printed: tuple[str, ...], claim: Claim):
    """The printed command law ``u(t) = ...`` as a function of ``H_1`` and the bounds.

    Raises
    ------
    ClaimsError
        If the formula is not ``u = ...`` in ``H_1``, ``u_min`` and ``u_max`` only.
    """
    law = read(claim, printed, COMMAND_LAW)["command law"].value
    symbols = {s.name: s for s in sp.sympify(law).free_symbols}
    if "H_1" not in symbols:
        raise ClaimsError(f"{claim.id}: the printed law does not depend on H_1")
    return law, symbols


def _law_control(law, symbols, kind: str, problem: MinTimeProblem) -> float | None:
    """The control the printed law prescribes on an arc of ``kind`` (``None``: none, or not a number)."""
    values = {symbols["H_1"]: _H1_PROBES[kind]}
    for name, bound in (("u_min", problem.u_min), ("u_max", problem.u_max)):
        if name in symbols:
            values[symbols[name]] = sp.nsimplify(bound)
    value = sp.sympify(law).subs(values)
    return float(value) if value.is_number and value.is_real else None


@check("command_law_numerics", reader=lambda claim, printed: printed_command_law(printed, claim))
def command_law_numerics(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The printed command law against every computed optimum (``bangarc``), with certificates.

    Each optimum's certificate establishes the sign of ``H1`` on each arc (the maximum
    condition: ``H1 > 0`` on arcs at ``u_max``, ``< 0`` at ``u_min``, ``= 0`` on
    singular arcs); the printed law is evaluated at that sign (``H1 = +-1e-6`` and 0:
    every bang arc next to a switch takes these values, since ``H1 = 0`` at a switch)
    and must give the arc's control.  So the law is read by its meaning (``-H_1 < 0``
    is ``H_1 > 0``), not its form.  The arc structure itself holds by construction of
    the solver (tested against a direct transcription in ``tests/paper/test_command_law_structure.py``).
    """
    law, symbols = printed_command_law(printed, claim)
    u_singular = singular_control_value()
    cases = []
    cached_families([care_needed.family_request(), orientation.family_request()])  # shared out
    fig3 = care_needed.care_needed_solutions()
    for r, s in zip(care_needed.DEFAULT_SETUP.aspect_ratios, fig3.solutions):
        cases.append((f"Figure 3, r = {r:g}", care_needed.figure3_problem(r), s))
    appd = orientation.orientation_solutions(orientation.ASPECT_RATIO)
    for h, s in zip(orientation.HEADINGS, appd.solutions):
        problem = orientation.orientation_problem(h, orientation.ASPECT_RATIO)
        cases.append((f"Appendix D, theta_f = {h / math.pi:g} pi", problem, s))
    failures, law_failures = [], []
    worst_offset = 0.0
    worst_gap = 0.0
    arcs_read = 0
    for name, problem, solution in cases:
        ok, offset = bangarc_structure(problem, solution, u_singular)
        worst_offset = max(worst_offset, offset)
        cert = certify(problem, solution.arcs, independent=True)
        gap = cert.condition("independent integration (DOP853)").value
        worst_gap = max(worst_gap, gap)
        if not ok:
            failures.append(f"{name}: an arc is neither at a bound nor singular with u = 0")
        if not cert.passed:
            failures.append(f"{name}: fails {', '.join(c.name for c in cert.failed())}")
            continue
        for k, arc in enumerate(solution.arcs, 1):
            arcs_read += 1
            prescribed = _law_control(law, symbols, arc.kind, problem)
            if prescribed is None or abs(prescribed - arc.control) > 1e-12:
                sign = {"max": "H1 > 0", "min": "H1 < 0", "singular": "H1 = 0"}[arc.kind]
                law_failures.append(
                    f"{name}, arc {k} ({arc.kind}, {sign} certified): the printed law gives "
                    + ("no control" if prescribed is None else f"u = {prescribed:g}")
                    + f", the optimum uses u = {arc.control:g}"
                )
    holds = not failures and not law_failures
    details = {
        "optima checked": str(len(cases)),
        "arcs read against the printed law": str(arcs_read),
        "singular control from singular_control": number_text(u_singular),
        "largest offset of an arc control from the command law (zero by construction)": number_text(
            worst_offset
        ),
        "largest final-state gap to the DOP853 re-integration": f"{worst_gap:.3e}",
        "failures": failures,
        "arcs the printed law does not give": law_failures[:10],
    }
    if law_failures:
        verdict = Verdict.REFUTED
        reason = (
            f"the printed law disagrees with {len(law_failures)} of {arcs_read} certified arcs; "
            f"first: {law_failures[0]}"
        )
    elif failures:
        verdict = Verdict.REFUTED
        reason = (
            f"{len({f.split(':')[0] for f in failures})}/{len(cases)} optima fail their certificate"
        )
    else:
        verdict = Verdict.EVIDENCE
        reason = (
            f"{len(cases)}/{len(cases)} optima are Pontryagin extremals (certificate passed) and "
            f"the printed law gives the control of each of their {arcs_read} arcs; structure "
            "bang/singular by construction"
        )
    return Outcome(
        verdict,
        "certificate of the maximum principle (costate, multipliers, H1 signs, H = 0, "
        "transversality, Kelley) for each optimum, with an independent DOP853 re-integration; "
        "the printed law evaluated at the certified sign of H1 on every arc; the bang/singular "
        "structure holds by construction of the solver and is only bookkept here",
        reason,
        details=details,
        conclusion="" if holds else "; ".join((law_failures + failures)[:3]),
    )
