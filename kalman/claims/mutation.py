r"""Mutation testing of checks: do they refute slightly wrong statements and accept rewrites?

A *mutant* is a single-point change of a printed formula (a sign, a numeric
constant, ``\cos`` for ``\sin``, a dropped or added factor, exchanged
subscripts, a flipped relation, swapped bounds).  A *rewrite* is the same
statement printed in another form (expanded, factored, trigonometric identities
applied, brackets by antisymmetry), produced by
:func:`~kalman.latex.printer.to_latex` from the parsed original.

:func:`mutation_report` runs both through a claim's registered check.  Each
mutant falls in exactly one category (``docs/mutation.md``):

* *unreadable*: the reader refuses it (not counted);
* *equivalent*: proved the same statement as the original
  (:func:`~kalman.claims.equivalence.same_statement`: canonical form, same zero
  set, bracket antisymmetry, same law) -- not counted;
* *true*: a different statement the harness proves true without the check --
  for an identity claim a tautology ``a = a`` after bracket antisymmetry, or
  the original once the brackets a caller proves zero in the model are dropped
  (``zero_bracket``) -- not counted, reported;
* *last digit*: for a claim of kind ``numerical`` (values read with a declared
  tolerance), a change of the last printed digit; it may hold within the
  tolerance, so it is reported with the check's verdict and reason (its
  evaluation) and not counted; the leading digit is changed too, and counted;
* *off subject*: for a claim that names the quantities a formula is about
  (``Claim.quantities``), a relation whose truth no longer depends on any of
  them (``E = ...`` with ``E`` dropped: ``1 = ...``), which states nothing
  about the claim and which the check must refuse to decide
  (:func:`~kalman.claims.statements.read_printed`); refused, it is listed and
  not counted; decided, it is counted;
* *counted*: every other mutant -- *killed* when refuted, *refused* when the
  check raises, *survived* otherwise.

A rewrite is *accepted* when it keeps the registered formula's verdict.  A formula
registered as a value of a named quantity (``Claim.quantities``) is also rewritten
as the paper would display it, ``Q = value`` and ``value = Q``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from decimal import Decimal

import sympy as sp

from kalman.claims.equivalence import (
    bracket_normal_form,
    chain_links,
    same_statement,
    tautology,
    without_zero_terms,
)
from kalman.claims.registry import Claim, ClaimKind, Verdict, registered_check
from kalman.claims.statements import depends_on, quantity_symbols
from kalman.errors import KalmanError, LatexParseError
from kalman.latex.forms import Approximately, Increment, PoissonBracket
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.printer import to_latex

__all__ = ["ClaimMutations", "mutants", "mutation_report", "named_rewrites", "rewrites"]

_SWAPS = (
    (r"\cos", r"\sin"), (r"\sin", r"\cos"), ("H_1", "H_0"), ("H_0", "H_1"), ("_0", "_1"),
    (r"\text{min}", r"\text{max}"), (r"\text{max}", r"\text{min}"), ("<", ">"), (">", "<"),
    (r"\neq", "="), ("=", r"\neq"), (r"\dot{B}-A", r"\dot{B}+A"), ("-A", "+A"),
)  # fmt: skip
_NUMBER = re.compile(r"\d+(?:\.\d+)?")
_SIGN = re.compile(r"(?<![\\{(\[^_=])[+-]")
_SYMBOL = re.compile(r"\\bar\{[a-z\\]+\}(?:_0)?|\b[xyEeu]\b(?:\(t\))?")


def _numbers(latex: str) -> Iterator[re.Match]:
    """Printed numbers: not a subscript, superscript or digit of a name (``\\cos4`` counts)."""
    for match in _NUMBER.finditer(latex):
        start = match.start()
        before = latex[start - 1] if start else ""
        if before in ("_", "^", "\\", ".") or before.isdigit():
            continue
        if before.isalpha():
            letters = start
            while letters and latex[letters - 1].isalpha():
                letters -= 1
            if not (letters and latex[letters - 1] == "\\"):
                continue  # a digit glued to a name, not after a command such as \approx
        yield match


def _bumped(value: str, digit: str) -> str:
    """``value`` with its last (or leading) printed digit increased by one."""
    number = Decimal(value)
    exponent = number.adjusted() if digit == "leading" else number.as_tuple().exponent
    return str(number + Decimal(1).scaleb(exponent))


def mutants(latex: str, *, approximate: bool = False) -> Iterator[tuple[str, str]]:
    """``(kind, mutated latex)`` for every distinct single-point mutation of ``latex``.

    With ``approximate`` (values read with a tolerance) each number is changed
    at its leading digit (kind ``constant``) and at its last digit (kind
    ``last digit``); otherwise at its last digit (kind ``constant``).
    """
    seen = {latex}

    def fresh(kind: str, text: str) -> Iterator[tuple[str, str]]:
        if text not in seen:
            seen.add(text)
            yield kind, text

    for match in _SIGN.finditer(latex):
        flipped = "-" if match.group() == "+" else "+"
        yield from fresh("sign", latex[: match.start()] + flipped + latex[match.end() :])
    for match in _numbers(latex):
        value, head, tail = match.group(), latex[: match.start()], latex[match.end() :]
        if approximate:
            yield from fresh("constant", head + _bumped(value, "leading") + tail)
            yield from fresh("last digit", head + _bumped(value, "last") + tail)
        else:
            yield from fresh("constant", head + _bumped(value, "last") + tail)
    for old, new in _SWAPS:
        start = latex.find(old)
        if start >= 0:
            kind = "relation" if old in ("<", ">", "=", r"\neq") else "swap"
            yield from fresh(kind, latex[:start] + new + latex[start + len(old) :])
    for match in _SYMBOL.finditer(latex):
        added = latex[: match.end()] + " " + match.group() + latex[match.end() :]
        yield from fresh("added factor", added)
        before = latex[: match.start()].rstrip()
        if re.search(r"\\[A-Za-z]+$", before):
            one = "{1}"  # the argument of a command such as \cos
        elif before and (before[-1].isalnum() or before[-1] in "})"):
            one = r"\cdot 1 "
        else:
            one = "1 "
        yield from fresh("dropped factor", latex[: match.start()] + one + latex[match.end() :])


_FORMS = (PoissonBracket, Increment)


def _leaves(parsed: sp.Basic, apply: Callable[[sp.Expr], sp.Expr]) -> sp.Basic:
    if any(not isinstance(f, (sp.sin, sp.cos, *_FORMS)) for f in parsed.atoms(sp.Function)):
        raise TypeError("only trigonometric polynomials, brackets and increments are rewritten")
    if isinstance(parsed, sp.core.relational.Relational):
        return parsed.func(apply(parsed.lhs), apply(parsed.rhs), evaluate=False)
    if isinstance(parsed, sp.And):
        return sp.And(*(_leaves(a, apply) for a in parsed.args), evaluate=False)
    if isinstance(parsed, sp.MatrixBase):
        return sp.ImmutableMatrix(parsed.applyfunc(apply))
    if isinstance(parsed, sp.Expr):
        return apply(parsed)
    raise TypeError("not rewritten")


def _flipped_brackets(expr: sp.Expr) -> sp.Expr:
    """Every bracket ``{F, G}`` written ``-{G, F}`` (antisymmetry)."""
    return expr.replace(
        lambda b: isinstance(b, PoissonBracket),
        lambda b: -sp.Function("_Flip")(b.args[1], b.args[0]),
    ).replace(lambda b: b.func.__name__ == "_Flip", lambda b: PoissonBracket(*b.args))


_MARKS = {sp.Eq: "=", sp.Ne: r"\neq", sp.StrictLessThan: "<", sp.StrictGreaterThan: ">",
          sp.LessThan: r"\leq", sp.GreaterThan: r"\geq"}  # fmt: skip


def _printed(statement: sp.Basic, notation: Notation) -> str:
    """:func:`to_latex`, with a chain ``a = b = c`` (a conjunction of links) printed as a chain."""
    links = (chain_links(statement) or []) if isinstance(statement, sp.And) else []
    chained = (
        links
        and all(type(x) in _MARKS for x in links)
        and all(x.rhs == y.lhs for x, y in zip(links, links[1:]))
    )
    if not chained:
        return to_latex(statement, notation)
    parts = [to_latex(links[0].lhs, notation)]
    for link in links:
        parts += [_MARKS[type(link)], to_latex(link.rhs, notation)]
    return " ".join(parts)


def _disjoint(conditions: list[sp.Basic]) -> bool:
    """Proved pairwise disjoint: each condition's solution set in its one real symbol."""
    try:
        sets = [c.as_set() for c in conditions]
    except (NotImplementedError, TypeError, ValueError, AttributeError):
        return False
    symbols = {frozenset(c.free_symbols) for c in conditions}
    return len(symbols) == 1 and all(
        a.intersect(b) == sp.S.EmptySet for i, a in enumerate(sets) for b in sets[i + 1 :]
    )


def _case_rewrites(parsed: sp.Basic) -> Iterator[tuple[str, sp.Basic]]:
    """A case law with its conditions mirrored, and its branches reversed where they are disjoint."""
    if not (isinstance(parsed, sp.Eq) and isinstance(parsed.rhs, sp.Piecewise)):
        return
    pieces = parsed.rhs.args
    if not all(isinstance(c, sp.core.relational.Relational) for _, c in pieces):
        return
    mirrored = sp.Piecewise(*[(v, c.reversed) for v, c in pieces], evaluate=False)
    yield "conditions mirrored", sp.Eq(parsed.lhs, mirrored, evaluate=False)
    if _disjoint([c for _, c in pieces]):
        reordered = sp.Piecewise(*reversed(pieces), evaluate=False)
        yield "disjoint branches reordered", sp.Eq(parsed.lhs, reordered, evaluate=False)


def _exchanged(statement: sp.Basic) -> sp.Basic | None:
    """``b R' a`` for ``a R b`` (``<`` becomes ``>``), a chain read right to left; else None."""
    if isinstance(statement, sp.core.relational.Relational):
        return statement.reversed
    if isinstance(statement, Approximately):
        return Approximately(statement.rhs, statement.lhs)
    if isinstance(statement, sp.And) and all(type(x) in _MARKS for x in statement.args):
        return sp.And(*(x.reversed for x in reversed(statement.args)), evaluate=False)
    return None


def rewrites(latex: str, notation: Notation) -> Iterator[tuple[str, str]]:
    """``(kind, latex)`` of the same statement: sides exchanged, expanded, factored, trig
    identities, antisymmetry, and for a case law its conditions mirrored and its disjoint
    branches reordered."""
    parsed = parse_printed(latex, notation)
    exchanged = _exchanged(parsed)
    if exchanged is not None:
        yield "sides exchanged", _printed(exchanged, notation)
    for kind, statement in _case_rewrites(parsed):
        yield kind, to_latex(statement, notation)
    kinds = [
        ("expanded", sp.expand),
        ("factored", sp.factor),
        ("trigonometric identity", lambda e: sp.expand_trig(e)),
    ]
    if parsed.has(PoissonBracket):
        kinds.append(("bracket antisymmetry", _flipped_brackets))
    seen = set()
    for kind, apply in kinds:
        try:
            text = _printed(_leaves(parsed, apply), notation)
        except (TypeError, KalmanError):
            continue
        if text not in seen:
            seen.add(text)
            yield kind, text


def named_rewrites(claim: Claim, index: int, notation: Notation) -> Iterator[tuple[str, str]]:
    """Formula ``index`` as the paper would display it, ``Q = value`` and ``value = Q``, where
    it is a value and the claim names its quantity ``Q`` (:mod:`kalman.claims.statements`)."""
    names = claim.quantities[index] if index < len(claim.quantities) else ()
    original = parse_printed(claim.printed_latex[index], notation)
    if not names or isinstance(
        original, sp.core.relational.Relational | sp.logic.boolalg.BooleanFunction
    ):
        return
    latex = claim.printed_latex[index]
    yield "named", f"{names[0]} = {latex}"
    yield "named, sides exchanged", f"{latex} = {names[0]}"


@dataclass(frozen=True)
class ClaimMutations:
    """Counts for one claim (categories in the module docstring)."""

    claim: str
    baseline: Verdict
    killed: int
    survived: tuple[str, ...]
    equivalent: int
    unreadable: int
    refused: tuple[str, ...]
    accepted: int
    rejected: tuple[str, ...]
    true: tuple[str, ...] = ()
    last_digit: tuple[str, ...] = ()
    off_subject: tuple[str, ...] = ()

    @property
    def counted(self) -> int:
        """Mutants that count: readable, not proved equivalent or true, not a last digit."""
        return self.killed + len(self.survived) + len(self.refused)


def _outcome(claim: Claim, printed: tuple[str, ...]):
    try:
        return registered_check(claim.check)(claim, printed)
    except Exception:  # noqa: BLE001 -- a check that cannot take the input refuses it
        return None


def _proved_true(
    claim: Claim, parsed: sp.Basic, original: sp.Basic, zero_bracket, time
) -> str | None:
    """Why the harness knows a mutant is true without its check, or ``None``."""
    if claim.kind == ClaimKind.IDENTITY and tautology(parsed):
        return "a tautology after bracket antisymmetry"
    if zero_bracket is not None and parsed.has(PoissonBracket):
        reduced, base = (
            without_zero_terms(bracket_normal_form(s), zero_bracket) for s in (parsed, original)
        )
        if same_statement(reduced, base, time):
            return "the registered statement once brackets the model proves zero are dropped"
    return None


def mutation_report(
    claim: Claim,
    notation: Notation,
    *,
    zero_bracket: Callable[[sp.Basic], bool] | None = None,
) -> ClaimMutations:
    """Run every mutant and rewrite of every printed formula of ``claim`` through its check.

    Parameters
    ----------
    claim : Claim
    notation : Notation
        The paper's notation (its time symbol marks ``dt`` in stochastic equations).
    zero_bracket : callable, optional
        ``zero_bracket(bracket)`` is True only when the model's own brackets
        prove that printed bracket identically zero (used for *true* mutants).
    """
    baseline = _outcome(claim, claim.printed_latex)
    baseline = baseline.verdict if baseline is not None else None
    time = notation.time_symbol
    killed = equivalent = unreadable = accepted = 0
    survived: list[str] = []
    refused: list[str] = []
    rejected: list[str] = []
    true: list[str] = []
    last_digit: list[str] = []
    off_subject: list[str] = []
    approximate = claim.kind == ClaimKind.NUMERICAL
    for index, latex in enumerate(claim.printed_latex):
        original = parse_printed(latex, notation)
        for kind, text in mutants(latex, approximate=approximate):
            try:
                parsed = parse_printed(text, notation)
            except LatexParseError:
                unreadable += 1
                continue
            if same_statement(parsed, original, time):
                equivalent += 1
                continue
            printed = (*claim.printed_latex[:index], text, *claim.printed_latex[index + 1 :])
            why = _proved_true(claim, parsed, original, zero_bracket, time)
            if why is not None:
                true.append(f"{kind}: {text} ({why})")
                continue
            outcome = _outcome(claim, printed)
            symbols = quantity_symbols(claim, index, notation)
            if outcome is None and symbols and not depends_on(parsed, symbols):
                off_subject.append(f"{kind}: {text}")
            elif kind == "last digit":
                verdict = outcome.verdict.value if outcome else "refused"
                reason = outcome.reason if outcome else ""
                last_digit.append(f"{text}: {verdict}, {reason}")
            elif outcome is None:
                refused.append(f"{kind}: {text}")
            elif outcome.verdict == Verdict.REFUTED:
                killed += 1
            else:
                survived.append(f"{kind}: {text} ({outcome.verdict.value})")
        for kind, text in (*rewrites(latex, notation), *named_rewrites(claim, index, notation)):
            printed = (*claim.printed_latex[:index], text, *claim.printed_latex[index + 1 :])
            outcome = _outcome(claim, printed)
            if outcome is not None and outcome.verdict == baseline:
                accepted += 1
            else:
                verdict = outcome.verdict.value if outcome else "refused"
                rejected.append(f"{kind}: {text} ({verdict})")
    return ClaimMutations(
        claim.id, baseline, killed, tuple(survived), equivalent, unreadable, tuple(refused),
        accepted, tuple(rejected), tuple(true), tuple(last_digit), tuple(off_subject),
    )  # fmt: skip
