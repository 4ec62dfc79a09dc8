"""The certified optima of the minimum-time claims, read for their reports and decisions.

Numbers of a claim's ``[claim.data]``, the optima's arcs and searches as text, the
command-law structure of an optimum and the singular control of eq. (2), shared by the
claims of Figure 3 (:mod:`kalman.checks.optimal_control`), Appendix D
(:mod:`kalman.checks.appendix_d`) and the command law (:mod:`kalman.checks.command_law_numerics`).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from kalman.analysis.pontryagin import hamiltonian, singular_control
from kalman.claims.registry import Claim
from kalman.errors import ClaimsError, ModelError, ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import MinTimeSolution
from kalman.systems.models import swimmer_in_shear

__all__ = [
    "DIGITS",
    "TIME_DIGITS",
    "arc_sequence",
    "bangarc_structure",
    "claim_list",
    "claim_number",
    "family_search",
    "number_text",
    "refused",
    "relative_range",
    "same_setting",
    "singular_control_value",
    "switching_texts",
    "time_text",
]


#: significant digits of the minimal times in the details
TIME_DIGITS = 13
#: digits of the other numbers in the details
DIGITS = 6


def claim_number(claim: Claim, key: str) -> float:
    if key not in claim.data:
        raise ClaimsError(f"{claim.id}: [claim.data] needs {key!r}")
    return float(sp.sympify(str(claim.data[key])))


def same_setting(claim: Claim, key: str, stated: float, used: float) -> None:
    if not math.isclose(stated, used, rel_tol=0, abs_tol=1e-12):
        raise ClaimsError(f"{claim.id}: {key} = {stated:g} differs from the computation's {used:g}")


def time_text(value: float) -> str:
    return f"{value:#.{TIME_DIGITS}g}"


def number_text(value: float) -> str:
    return f"{value:.{DIGITS}g}"


def arc_sequence(solution: MinTimeSolution) -> str:
    return "-".join(solution.kinds)


def switching_texts(solution: MinTimeSolution) -> list[str]:
    return [time_text(t) for t in solution.switching_times]


def refused(claim_id: str, build):
    """``build()``, a bad printed setting refused in one line (a :class:`ClaimsError`)."""
    try:
        return build()
    except (ParameterError, ModelError) as exc:
        raise ClaimsError(f"{claim_id}: {str(exc).splitlines()[0]}") from None


def claim_list(claim: Claim, key: str) -> tuple[tuple[str, float], ...]:
    """A comma-separated list of ``[claim.data]``, each entry as text and as a number."""
    text = str(claim.data.get(key, "")).strip()
    if not text:
        raise ClaimsError(f"{claim.id}: [claim.data] needs {key!r}")
    try:
        return tuple(
            (h.strip(), math.nan if h.strip() == "literal" else float(sp.sympify(h)))
            for h in text.split(",")
        )
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(
            f"{claim.id}: [claim.data] {key} = {text!r} is not a list of numbers"
        ) from None


def bangarc_structure(problem: MinTimeProblem, solution: MinTimeSolution, u_singular: float):
    """Whether every arc is at a bound or singular with the singular control; the worst offset."""
    offsets = []
    for arc in solution.arcs:
        if arc.kind == "singular":
            offsets.append(abs(arc.control - u_singular))
        else:
            offsets.append(abs(arc.control - problem.bound(arc.kind)))
    return max(offsets) == 0.0, max(offsets)


def singular_control_value() -> float:
    """The singular control of eq. (2) from :func:`kalman.analysis.pontryagin.singular_control`."""
    control = singular_control(hamiltonian(swimmer_in_shear())).control
    if control is None or control.free_symbols:
        raise ClaimsError("command-law-numerics: the singular control of eq. (2) is not a constant")
    return float(control)


def family_search(family) -> str:
    """The search over a family, summed over its members."""
    first = family.solutions[0].coverage
    totals = [
        sum(getattr(s.coverage, name) for s in family.solutions)
        for name in ("feasible", "extremals", "distinct", "certified")
    ]
    members = len(family.solutions)
    return (
        f"per member: {len(first.sequences)} arc sequences of length <= {first.max_arcs}, "
        f"{first.starts_per_sequence} seeded starts each ({first.attempts} starts); over the "
        f"{members} members: {totals[0]} starts reached the target, {totals[1]} converged to "
        f"extremals, {totals[2]} distinct, {totals[3]} certified; then {family.rounds} round(s) "
        f"seeded by the other members' optima ({members - 1} seeds each)"
    )


def relative_range(times: np.ndarray) -> float:
    return float((times.max() - times.min()) / times.min())
