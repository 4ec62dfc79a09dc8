r"""What a printed formula of a claim states, and the formulas a claim refuses to decide.

A claim registers its printed formulas (``printed_latex``), the quantities each
is about (``quantities``: notation tokens such as ``\Delta``) and the point
where they are evaluated (``at``: printed equations such as ``\bar{u}=0``).
:func:`read_printed` reads a formula given for one of them (the registered one
or a reader's ``--printed``) and refuses, in one line, what cannot be decided:

* a formula registered as a value (the determinant, a rate) may be given alone
  or as the paper displays it, ``Q = value`` or ``value = Q`` with ``Q`` one of
  its quantities; another left-hand side, or a value holding ``Q`` itself, is
  refused, naming the quantity expected;
* a formula registered as a relation must have the same kind, and where the
  claim names quantities its truth must depend on one of them: ``0 = 0``,
  ``E = E`` or ``\Delta = \Delta`` hold whatever the quantity is, so they say
  nothing about it (the test: after bracket antisymmetry and the canonical
  form, ``lhs - rhs`` of some link still holds a quantity);
* a formula with a divisor that vanishes identically at the claim's point
  (``\frac{\bar{u}}{\bar{u}}`` at ``\bar{u} = 0``, 0/0), or everywhere, is
  undefined there, although SymPy has already cancelled it; the divisors come
  from :func:`~kalman.latex.parser.parse_with_denominators`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.core.relational import Relational

from kalman.claims.equivalence import bracket_normal_form, chain_links
from kalman.claims.registry import Claim
from kalman.claims.source_match import latex_tokens
from kalman.errors import ClaimsError, KalmanError, LatexParseError
from kalman.latex.forms import Approximately
from kalman.latex.notation import Notation
from kalman.latex.parser import Parsed, parse_printed, parse_with_denominators
from kalman.latex.printer import to_latex
from kalman.systems.canonical import canonical

__all__ = [
    "PrintedFormula",
    "claim_point",
    "depends_on",
    "describe",
    "quantity_symbols",
    "read_printed",
]


@dataclass(frozen=True)
class PrintedFormula:
    """One printed formula of a claim, as read.

    Attributes
    ----------
    statement : sympy expression, relation or matrix
        The whole formula.
    value : sympy expression or matrix, or None
        For a formula registered as a value: the value (the other side of
        ``Q = value``, or the formula itself).
    quantity : sympy.Symbol or None
        The quantity a ``Q = value`` names.
    denominators : tuple of sympy expressions
        Every divisor the formula prints.
    """

    statement: Parsed
    value: sp.Basic | None
    quantity: sp.Symbol | None
    denominators: tuple[sp.Expr, ...] = ()


def describe(parsed: object) -> str:
    """What a parsed formula is, in words: a relation, an expression, an m x n matrix."""
    if isinstance(parsed, sp.MatrixBase):
        return f"a {parsed.rows}x{parsed.cols} matrix"
    if isinstance(parsed, Relational | sp.logic.boolalg.BooleanFunction):  # chains, \approx, \in
        return "a relation"
    return "an expression"


@lru_cache(maxsize=256)
def _registered_kind(text: str, notation: Notation | None) -> str | None:
    """:func:`describe` of a registered formula; ``None`` if the reader does not read it."""
    try:
        return describe(parse_printed(text, notation))
    except LatexParseError:
        return None


def quantity_symbols(claim: Claim, index: int, notation: Notation | None) -> list[sp.Symbol]:
    """The symbols of the quantities formula ``index`` of ``claim`` is about (may be empty)."""
    tokens = claim.quantities[index] if index < len(claim.quantities) else ()
    if notation is None:
        return []
    try:
        return [notation.symbol(t) for t in tokens]
    except KalmanError as exc:
        raise ClaimsError(f"claim {claim.id}: a quantity of formula {index + 1}: {exc}") from None


def claim_point(claim: Claim, notation: Notation | None) -> dict[sp.Symbol, sp.Expr]:
    """The claim's point (``at``) as ``{symbol: value}``; empty where it has none.

    Raises
    ------
    ClaimsError
        If an entry is not an equation ``symbol = value`` with a value free of symbols.
    """
    point: dict[sp.Symbol, sp.Expr] = {}
    for text in claim.at:
        try:
            parsed = parse_printed(text, notation)
        except LatexParseError as exc:
            raise ClaimsError(f"claim {claim.id}: at {text!r}: {exc}") from None
        if not (
            isinstance(parsed, sp.Eq)
            and isinstance(parsed.lhs, sp.Symbol)
            and isinstance(parsed.rhs, sp.Expr)
            and not parsed.rhs.free_symbols
        ):
            raise ClaimsError(f"claim {claim.id}: at {text!r} must be 'symbol = value'")
        point[parsed.lhs] = parsed.rhs
    return point


def _latex(expr: sp.Basic, notation: Notation | None) -> str:
    """``expr`` in the notation's tokens, for a message (SymPy's text where it cannot be)."""
    try:
        return to_latex(expr, notation)
    except KalmanError:
        return sp.sstr(expr)


_RELATION_TOKENS = frozenset({"=", "<", ">", r"\neq", r"\ne", r"\approx", r"\leq", r"\geq"})


def _left_side(text: str) -> str:
    """The printed text before the first relation outside every group (for a message)."""
    tokens, depth = latex_tokens(text), 0
    for i, tok in enumerate(tokens):
        depth += {"{": 1, "(": 1, "[": 1, "}": -1, ")": -1, "]": -1}.get(tok, 0)
        if depth == 0 and tok in _RELATION_TOKENS:
            return " ".join(tokens[:i])
    return text


def _reduced_free_symbols(difference: sp.Basic) -> set[sp.Symbol]:
    """Free symbols of ``lhs - rhs`` once brackets and the canonical form have cancelled what they can."""
    reduced = bracket_normal_form(difference)
    try:
        reduced = canonical(reduced)
    except Exception:  # noqa: BLE001 -- a form canonical cannot reduce keeps its symbols
        pass
    return set(getattr(reduced, "free_symbols", set()))


def _link_sides(statement: sp.Basic) -> list[tuple[sp.Basic, sp.Basic]] | None:
    if isinstance(statement, Approximately):
        return [(statement.lhs, statement.rhs)]
    links = chain_links(statement)
    if links is None:
        return None
    return [(link.lhs, link.rhs) for link in links]


def depends_on(statement: sp.Basic, symbols: list[sp.Symbol]) -> bool:
    """Whether the truth of ``statement`` can depend on one of ``symbols`` (module docstring)."""
    wanted = set(symbols)
    sides = _link_sides(statement)
    if sides is None:
        return bool(set(getattr(statement, "free_symbols", set())) & wanted)
    for lhs, rhs in sides:
        try:
            difference = lhs - rhs
        except (TypeError, ValueError, sp.ShapeError):
            if (set(lhs.free_symbols) | set(rhs.free_symbols)) & wanted:
                return True
            continue
        if _reduced_free_symbols(difference) & wanted:
            return True
    return False


def _vanishes(divisor: sp.Expr, point: dict[sp.Symbol, sp.Expr]) -> bool:
    try:
        return canonical(divisor.subs(point)) == 0
    except Exception:  # noqa: BLE001 -- a divisor canonical cannot reduce is not proved zero
        return False


def read_printed(claim: Claim, index: int, text: str, notation: Notation | None) -> PrintedFormula:
    r"""Read formula ``index`` of ``claim`` as given in ``text``; refuse what says nothing.

    Parameters
    ----------
    claim : Claim
    index : int
        Which registered formula ``text`` stands for (from 0).
    text : str
        The formula, as registered or as a reader gives it.
    notation : Notation, optional
        The paper's reading notation.

    Returns
    -------
    PrintedFormula

    Raises
    ------
    LatexParseError
        If ``text`` does not read.
    ClaimsError
        One line naming what is refused and why (module docstring).
    """
    k = index + 1
    where = f"formula {k} of claim {claim.id}"
    parsed, denominators = parse_with_denominators(text, notation)
    point = claim_point(claim, notation)
    for divisor in denominators:
        if _vanishes(divisor, point):
            shown = _latex(divisor, notation)
            if point:
                raise ClaimsError(
                    f"{where} is undefined at {', '.join(claim.at)}: its divisor {shown} "
                    "vanishes there"
                )
            raise ClaimsError(f"{where} is undefined: its divisor {shown} is identically zero")
    given = describe(parsed)
    registered = (
        _registered_kind(claim.printed_latex[index], notation)
        if index < len(claim.printed_latex)
        else None
    )
    symbols = quantity_symbols(claim, index, notation)
    names = list(claim.quantities[index]) if symbols else []
    value, quantity = None, None
    if registered is not None and registered != "a relation":
        value = parsed
        if given == "a relation":
            if not names:
                raise ClaimsError(
                    f"{where} must be {registered}, got a relation (the paper names no "
                    "quantity for it)"
                )
            named = None
            if isinstance(parsed, sp.Eq):
                named = next((s for s in symbols if s in (parsed.lhs, parsed.rhs)), None)
            if named is None:
                got = (
                    f"a relation with left-hand side {_left_side(text)}"
                    if isinstance(parsed, sp.Eq)
                    else "a chain of relations"
                    if isinstance(parsed, sp.And)
                    else "a relation other than '='"
                )
                raise ClaimsError(
                    f"{where} is a value of {names[0]}: give it alone or as '{names[0]} = value', "
                    f"got {got}"
                )
            quantity = named
            value = parsed.rhs if parsed.lhs == named else parsed.lhs
            name = names[symbols.index(named)]
            if isinstance(value, sp.Basic) and value.has(named):
                raise ClaimsError(f"{where}: the value of {name} must not hold {name} itself")
            given = describe(value)
        if given != registered:
            raise ClaimsError(f"{where} must be {registered}, got {given}")
    elif registered == "a relation":
        if given != "a relation":
            raise ClaimsError(f"{where} must be {registered}, got {given}")
        if symbols and not depends_on(parsed, symbols):
            listed = " or ".join(names)
            raise ClaimsError(
                f"{where} says nothing about {listed}: its truth does not depend on "
                f"{'it' if len(names) == 1 else 'them'}"
            )
    return PrintedFormula(parsed, value, quantity, denominators)
