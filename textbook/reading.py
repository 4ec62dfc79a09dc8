"""Reading a printed answer and putting the parts of a verdict together.

A claim prints one or more formulas; each check compares each of them with what
the library derives (:func:`kalman.claims.registry.compare_identity`) and then
:func:`combine` decides the claim: refuted if any part is refuted (its witness
is kept), confirmed if every part is, inconclusive otherwise.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from decimal import Decimal

import sympy as sp

from kalman.claims.registry import Outcome, Verdict
from kalman.export.latex import parse_printed
from kalman.textbook.notation import textbook_notation

__all__ = ["PrintedError", "combine", "printed_side", "printed_tolerance"]

_DECIMAL = re.compile(r"\d+\.\d+")


class PrintedError(ValueError):
    """The printed formula is not of the form the claim states."""


def printed_side(text: str, lhs: str) -> sp.Expr:
    """The right-hand side of the printed equation ``lhs = ...`` (read with the textbook notation).

    Raises
    ------
    PrintedError
        If the formula is not an equation whose left side is the symbol ``lhs``.
    """
    parsed = parse_printed(text, textbook_notation())
    symbol = parse_printed(lhs, textbook_notation())
    if not isinstance(parsed, sp.Equality) or parsed.lhs != symbol:
        raise PrintedError(f"the printed formula {text!r} is not an equation {lhs} = ...")
    return parsed.rhs


def printed_tolerance(text: str, exact: float) -> float:
    """Half a unit in the last printed decimal of ``text``, or ``exact`` if it prints no decimal."""
    found = _DECIMAL.findall(text)
    if not found:
        return exact
    digits = max(-Decimal(d).as_tuple().exponent for d in found)
    return 0.5 * 10.0 ** (-digits)


def combine(parts: Sequence[Outcome], method: str, what: str, derived=None, **details) -> Outcome:
    """One verdict from several parts: any refuted part refutes, all confirmed confirm."""
    verdicts = [p.verdict for p in parts]
    reasons = [p.reason for p in parts]
    shown = {"parts": reasons, **details}
    refuted = [p for p in parts if p.verdict == Verdict.REFUTED]
    if refuted:
        first = refuted[0]
        return Outcome(
            Verdict.REFUTED,
            method,
            f"{what}: {first.reason}",
            derived,
            witness=first.witness,
            details=shown,
            conclusion=first.conclusion,
        )
    if all(v == Verdict.CONFIRMED for v in verdicts):
        return Outcome(
            Verdict.CONFIRMED, method, f"{what}: {'; '.join(reasons)}", derived, details=shown
        )
    if all(v in (Verdict.CONFIRMED, Verdict.CONFIRMED_UP_TO_CONVENTION) for v in verdicts):
        return Outcome(
            Verdict.CONFIRMED_UP_TO_CONVENTION, method, f"{what}: confirmed up to convention",
            derived, details=shown,
        )  # fmt: skip
    open_parts = [p.reason for p in parts if p.verdict not in (Verdict.CONFIRMED,)]
    return Outcome(Verdict.INCONCLUSIVE, method, f"{what}: {open_parts[0]}", derived, details=shown)
