"""Reading a printed statement for the analytic checks: parsing, arity and combined verdicts."""

from __future__ import annotations

import sympy as sp

from kalman.claims.registry import (
    Claim,
    ClaimsError,
    Outcome,
    Verdict,
)
from kalman.export.latex import parse_printed

from .notation import PAPER, SYMBOL_MEANINGS

C = sp.Symbol("C", real=True)  # stands for cos(2 theta) in positivity arguments


def _meanings(expr: object) -> dict[str, str]:
    if not isinstance(expr, sp.Basic):
        return {}
    return {s.name: SYMBOL_MEANINGS.get(s.name, "") for s in expr.free_symbols}


def _expr(text: str) -> sp.Expr:
    """Parse a printed formula; an equation ``lhs = rhs`` gives ``rhs`` (its lhs is a name)."""
    parsed = parse_printed(text, PAPER)
    if isinstance(parsed, sp.Equality):
        return parsed.rhs
    return parsed


def _need(printed: tuple[str, ...], count: int, claim: Claim) -> None:
    if len(printed) != count:
        raise ClaimsError(f"{claim.id}: expects {count} printed formula(s), got {len(printed)}")


def _combine(outcomes: list[Outcome], what: str, derived: object) -> Outcome:
    """The weakest verdict of several sub-comparisons, with their reasons."""
    order = [
        Verdict.REFUTED,
        Verdict.INCONCLUSIVE,
        Verdict.EVIDENCE,
        Verdict.CONFIRMED_UP_TO_CONVENTION,
        Verdict.CONFIRMED,
    ]
    worst = min(outcomes, key=lambda o: order.index(o.verdict))
    details = {f"part {i + 1}": o.reason for i, o in enumerate(outcomes)}
    for o in outcomes:
        details.update(o.details)
    return Outcome(
        worst.verdict,
        worst.method,
        f"{what}: {worst.reason}"
        if worst.verdict != Verdict.CONFIRMED
        else f"{what}: all parts equal",
        derived,
        _meanings(derived),
        witness=worst.witness,
        details=details,
        conclusion=worst.conclusion,
    )
