r"""Mutation testing of checks: do they refute slightly wrong statements and accept rewrites?

A *mutant* is a single-point change of a printed formula (a sign, a numeric
constant, ``\cos`` for ``\sin``, a dropped or added factor, exchanged
subscripts, a flipped relation, swapped bounds).  A mutant that the reader
parses to the same statement as the original, compared by canonical form, is
*equivalent* and not counted.  A *rewrite* is the same statement printed in
another form (expanded, factored, trigonometric identities applied), produced
by :func:`~kalman.export.latex.to_latex` from the parsed original.

:func:`mutation_report` runs both through a claim's registered check: a
mutant is *killed* when it is refuted, a rewrite *accepted* when it keeps the
registered formula's verdict.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import sympy as sp

from kalman.claims.registry import Claim, Verdict, registered_check
from kalman.errors import KalmanError
from kalman.export.latex import LatexParseError, Notation, parse_printed, to_latex
from kalman.systems.canonical import canonical

__all__ = ["ClaimMutations", "mutants", "mutation_report", "rewrites"]

_SWAPS = (
    (r"\cos", r"\sin"), (r"\sin", r"\cos"), ("H_1", "H_0"), ("H_0", "H_1"), ("_0", "_1"),
    (r"\text{min}", r"\text{max}"), (r"\text{max}", r"\text{min}"), ("<", ">"), (">", "<"),
    (r"\neq", "="), ("=", r"\neq"), (r"\dot{B}-A", r"\dot{B}+A"), ("-A", "+A"),
)  # fmt: skip
_NUMBER = re.compile(r"(?<![_^\\A-Za-z])\d+(?:\.\d+)?")
_SIGN = re.compile(r"(?<![\\{(\[^_=])[+-]")
_SYMBOL = re.compile(r"\\bar\{[a-z\\]+\}(?:_0)?|\b[xyEeu]\b")


def mutants(latex: str) -> Iterator[tuple[str, str]]:
    """``(kind, mutated latex)`` for every single-point mutation of ``latex``."""
    for match in _SIGN.finditer(latex):
        flipped = "-" if match.group() == "+" else "+"
        yield "sign", latex[: match.start()] + flipped + latex[match.end() :]
    for match in _NUMBER.finditer(latex):
        value = match.group()
        bumped = str(int(value) + 1) if value.isdigit() else value + "1"
        yield "constant", latex[: match.start()] + bumped + latex[match.end() :]
    for old, new in _SWAPS:
        start = latex.find(old)
        if start >= 0:
            kind = "relation" if old in ("<", ">", "=", r"\neq") else "swap"
            yield kind, latex[:start] + new + latex[start + len(old) :]
    for match in _SYMBOL.finditer(latex):
        yield "added factor", latex[: match.end()] + " " + match.group() + latex[match.end() :]
        yield "dropped factor", latex[: match.start()] + "1" + latex[match.end() :]


def _leaves(parsed: sp.Basic, apply: Callable[[sp.Expr], sp.Expr]) -> sp.Basic:
    if any(not isinstance(f, sp.sin | sp.cos) for f in parsed.atoms(sp.Function)):
        raise TypeError("only trigonometric polynomials are rewritten")
    if isinstance(parsed, sp.core.relational.Relational):
        return parsed.func(apply(parsed.lhs), apply(parsed.rhs), evaluate=False)
    if isinstance(parsed, sp.MatrixBase):
        return sp.ImmutableMatrix(parsed.applyfunc(apply))
    if isinstance(parsed, sp.Expr):
        return apply(parsed)
    raise TypeError("not rewritten")


def rewrites(latex: str, notation: Notation) -> Iterator[tuple[str, str]]:
    """``(kind, latex)`` of the same statement printed expanded, factored, with trig identities."""
    parsed = parse_printed(latex, notation)
    for kind, apply in (
        ("expanded", sp.expand),
        ("factored", sp.factor),
        ("trigonometric identity", lambda e: sp.expand_trig(e)),
    ):
        try:
            yield kind, to_latex(_leaves(parsed, apply), notation)
        except (TypeError, KalmanError):
            continue


def _same(a: sp.Basic, b: sp.Basic) -> bool:
    """Proved equal by canonical form (relations side by side, matrices entrywise)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, sp.core.relational.Relational):
        return _same(a.lhs, b.lhs) and _same(a.rhs, b.rhs)
    if isinstance(a, sp.MatrixBase):
        return a.shape == b.shape and all(_same(x, y) for x, y in zip(a, b))
    if a == b:
        return True
    if isinstance(a, sp.Expr) and not a.has(sp.Piecewise):
        try:
            return canonical(a - b) == 0
        except Exception:  # noqa: BLE001 -- a form canonical cannot reduce is not proved equal
            return False
    return False


@dataclass(frozen=True)
class ClaimMutations:
    """Counts for one claim (see the module docstring)."""

    claim: str
    baseline: Verdict
    killed: int
    survived: tuple[str, ...]
    equivalent: int
    unreadable: int
    refused: int
    accepted: int
    rejected: tuple[str, ...]

    @property
    def counted(self) -> int:
        """Non-equivalent mutants that the reader parses."""
        return self.killed + len(self.survived) + self.refused


def _verdict(claim: Claim, printed: tuple[str, ...]) -> Verdict | None:
    try:
        return registered_check(claim.check)(claim, printed).verdict
    except Exception:  # noqa: BLE001 -- a check that cannot take the input refuses it
        return None


def mutation_report(claim: Claim, notation: Notation) -> ClaimMutations:
    """Run every mutant and rewrite of every printed formula of ``claim`` through its check."""
    baseline = _verdict(claim, claim.printed_latex)
    killed = equivalent = unreadable = refused = accepted = 0
    survived: list[str] = []
    rejected: list[str] = []
    for index, latex in enumerate(claim.printed_latex):
        original = parse_printed(latex, notation)
        for kind, text in mutants(latex):
            try:
                parsed = parse_printed(text, notation)
            except LatexParseError:
                unreadable += 1
                continue
            if _same(parsed, original):
                equivalent += 1
                continue
            printed = (*claim.printed_latex[:index], text, *claim.printed_latex[index + 1 :])
            verdict = _verdict(claim, printed)
            if verdict is None:
                refused += 1
            elif verdict == Verdict.REFUTED:
                killed += 1
            else:
                survived.append(f"{kind}: {text}")
        for kind, text in rewrites(latex, notation):
            printed = (*claim.printed_latex[:index], text, *claim.printed_latex[index + 1 :])
            if _verdict(claim, printed) == baseline:
                accepted += 1
            else:
                rejected.append(f"{kind}: {text}")
    return ClaimMutations(
        claim.id, baseline, killed, tuple(survived), equivalent, unreadable, refused, accepted,
        tuple(rejected),
    )  # fmt: skip
