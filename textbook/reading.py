"""Reading a printed answer and putting the parts of a verdict together.

A claim prints one or more formulas; each check compares each of them with what
the library derives (:func:`kalman.claims.registry.compare_identity`) and then
:func:`combine` decides the claim: refuted if any part is refuted (its witness
is kept), confirmed if every part is, inconclusive otherwise.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from decimal import Decimal

import sympy as sp

from kalman.claims.registry import Outcome, Verdict, compare_identity
from kalman.latex.parser import parse_printed
from kalman.textbook.notation import textbook_notation

__all__ = [
    "PrintedError",
    "combine",
    "decide",
    "negate",
    "printed_tolerance",
    "printed_value",
]

_DECIMAL = re.compile(r"\d+\.\d+")


class PrintedError(ValueError):
    """The printed formula is not of the form the claim states."""


def _relation(text: str) -> sp.Rel:
    parsed = parse_printed(text, textbook_notation())
    if not isinstance(parsed, sp.Equality | sp.Unequality):
        raise PrintedError(f"the printed formula {text!r} is not an equation")
    return parsed


def negate(outcome: Outcome) -> Outcome:
    """The outcome for ``a != b`` given the one for ``a = b``: confirmed and refuted exchanged."""
    swap = {Verdict.CONFIRMED: Verdict.REFUTED, Verdict.REFUTED: Verdict.CONFIRMED}
    if outcome.verdict not in swap:
        return outcome
    return Outcome(
        swap[outcome.verdict],
        outcome.method,
        f"printed as an inequation; the equation: {outcome.reason}",
        outcome.derived,
        outcome.symbols,
        details=outcome.details,
    )


def decide(
    text: str,
    substitution: Mapping[sp.Symbol, sp.Expr],
    what: str,
    symbols: Mapping[str, str] | None = None,
) -> Outcome:
    """Decide the printed relation once its symbols are replaced by what the library derived.

    ``lhs = rhs`` is :func:`~kalman.claims.registry.compare_identity` of the printed side
    and the derived one (the side naming a substituted symbol) after ``substitution``;
    ``lhs != rhs`` is its negation.
    """
    try:
        relation = _relation(text)
    except PrintedError as exc:
        return Outcome(Verdict.INCONCLUSIVE, "reading the printed formula", str(exc))
    # the side naming the derived quantity is the derivation, the other side the printed
    # formula (``u_s = sin^2 theta`` or ``sin^2 theta = u_s``): the witness says which is which
    names = [bool(side.free_symbols & set(substitution)) for side in relation.args]
    order = (1, 0) if names == [False, True] else (0, 1)
    derived, printed = (relation.args[i].subs(substitution, simultaneous=True) for i in order)
    outcome = compare_identity(printed, derived, what=what, symbols=symbols)
    return outcome if isinstance(relation, sp.Equality) else negate(outcome)


def printed_value(text: str, symbol: str) -> tuple[sp.Expr, bool]:
    """``(value, equal)`` of a printed ``symbol = value`` (either side), ``equal`` false for ``!=``.

    Raises
    ------
    PrintedError
        If neither side is ``symbol`` alone or the other side is not a number.
    """
    relation = _relation(text)
    name = parse_printed(symbol, textbook_notation())
    lhs, rhs = relation.args
    if rhs == name:
        lhs, rhs = rhs, lhs
    if lhs != name or not rhs.is_number:
        raise PrintedError(f"the printed formula {text!r} is not {symbol} = a number")
    return rhs, isinstance(relation, sp.Equality)


def printed_tolerance(text: str, exact: float) -> float:
    """Half a unit in the last printed decimal of ``text``, or ``exact`` if it prints no decimal."""
    found = _DECIMAL.findall(text)
    if not found:
        return exact
    digits = max(-Decimal(d).as_tuple().exponent for d in found)
    return 0.5 * 10.0 ** (-digits)


def combine(parts: Sequence[Outcome], method: str, what: str, derived=None, **details) -> Outcome:
    """One verdict from several parts: any refuted part refutes, all confirmed confirm, and
    confirmed parts with evidence give evidence."""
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
    if all(v in (Verdict.CONFIRMED, Verdict.EVIDENCE) for v in verdicts):
        evidence = [p.reason for p in parts if p.verdict == Verdict.EVIDENCE]
        return Outcome(
            Verdict.EVIDENCE, method, f"{what}: {'; '.join(evidence)}", derived, details=shown
        )
    open_parts = [p.reason for p in parts if p.verdict not in (Verdict.CONFIRMED,)]
    return Outcome(Verdict.INCONCLUSIVE, method, f"{what}: {open_parts[0]}", derived, details=shown)
