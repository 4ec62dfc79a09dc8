r"""Derived records: what was derived, the sentence that states it, and what it assumes.

A :class:`Derived` record holds an expression, where it came from, the
sentence of mathematics that introduces it in a document
(:attr:`Derived.sentence`) and its assumptions; a :class:`Skipped` record
names a quantity that does not apply to a system, and why.  Both are made by
:func:`kalman.export.derive.derive_system` and a paper's own derivations.

An :class:`Assumption` is a sentence made of prose and mathematics: the prose
is text (``"valid where "``), the mathematics SymPy objects (``Ne(u, 0)``).
Its plain text (:attr:`Assumption.text`, the JSON of a record) prints a
relation the way one types it (``u != 0``, ``a >= 0``, conditions joined by
``and``), never SymPy's constructors (``Ne(u, 0)``); its LaTeX
(:meth:`Assumption.latex`) prints the mathematics in the paper style
(:mod:`kalman.export.paper_style`), ``u \neq 0``.

:func:`nonzero` states that an expression does not vanish in its simplest
terms: a constant factor is dropped and a product is split into its factors,
so the turning rate ``-2 u`` gives ``u != 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from kalman.export.paper_style import to_paper_latex
from kalman.latex.notation import Notation, notation_for
from kalman.latex.printer import latex_display, to_latex

__all__ = [
    "Assumption",
    "Derived",
    "Entry",
    "Skipped",
    "nonzero",
    "plain_text",
    "relation_operator",
    "sentence_latex",
]

#: relation -> (plain text, LaTeX)
_RELATIONS = {
    sp.Ne: ("!=", r"\neq"),
    sp.Eq: ("=", "="),
    sp.Ge: (">=", r"\geq"),
    sp.Le: ("<=", r"\leq"),
    sp.Gt: (">", ">"),
    sp.Lt: ("<", "<"),
}


def plain_text(expr: sp.Basic) -> str:
    """``expr`` as a user types it: ``a != 0 and b >= 0``; an expression in SymPy's text.

    Examples
    --------
    >>> u, y = sp.symbols("u y", real=True)
    >>> plain_text(sp.And(sp.Ne(u, 0), sp.Ge(y, 1)))
    'y >= 1 and u != 0'
    """
    if isinstance(expr, sp.And | sp.Or):
        word = " and " if isinstance(expr, sp.And) else " or "
        return word.join(plain_text(a) for a in _ordered(expr))
    for kind, (text, _) in _RELATIONS.items():
        if isinstance(expr, kind):
            return f"{sp.sstr(expr.lhs)} {text} {sp.sstr(expr.rhs)}"
    return sp.sstr(expr)


def _ordered(expr: sp.Basic) -> tuple[sp.Basic, ...]:
    """The operands of ``And``/``Or`` in a fixed order (SymPy stores them as a set)."""
    return tuple(sorted(expr.args, key=sp.default_sort_key))


def _relation_latex(expr: sp.Basic, notation: Notation | None) -> str:
    if isinstance(expr, sp.And | sp.Or):
        word = r",\ " if isinstance(expr, sp.And) else r"\ \text{or}\ "
        return word.join(_relation_latex(a, notation) for a in _ordered(expr))
    for kind, (_, tex) in _RELATIONS.items():
        if isinstance(expr, kind):
            lhs, rhs = to_paper_latex(expr.lhs, notation), to_paper_latex(expr.rhs, notation)
            return f"{lhs} {tex} {rhs}"
    return to_paper_latex(expr, notation)


@dataclass(frozen=True)
class Assumption:
    """One assumption of a record: prose (``str``) and mathematics (SymPy), in order.

    Parameters
    ----------
    parts : tuple of str or sympy objects
        The sentence; ``Assumption(("valid where ", sp.Ne(H, 0)))``.
    """

    parts: tuple[str | sp.Basic, ...]

    @property
    def text(self) -> str:
        """The sentence in plain text (:func:`plain_text` for each piece of mathematics)."""
        return "".join(p if isinstance(p, str) else plain_text(p) for p in self.parts)

    def __str__(self) -> str:
        return self.text

    def mathematics(self) -> tuple[sp.Basic, ...]:
        """The SymPy pieces of the sentence."""
        return tuple(p for p in self.parts if not isinstance(p, str))

    def pieces(self) -> tuple[str | sp.Basic, ...]:
        """The parts, each ``And`` split into its relations joined by ``" and "``."""
        out: list[str | sp.Basic] = []
        for part in self.parts:
            if isinstance(part, sp.And):
                for k, clause in enumerate(_ordered(part)):
                    out += [" and "] * (k > 0) + [clause]
            else:
                out.append(part)
        return tuple(out)


def relation_operator(expr: sp.Basic) -> str | None:
    r"""The LaTeX of the relation ``expr`` is (``\neq`` for ``Ne``), or ``None``."""
    for kind, (_, tex) in _RELATIONS.items():
        if isinstance(expr, kind):
            return tex
    return None


def nonzero(expr: sp.Expr) -> sp.Basic:
    """The condition ``expr != 0`` in its simplest terms (a constant factor dropped).

    Examples
    --------
    >>> u, E = sp.symbols("u E", real=True)
    >>> plain_text(nonzero(-2 * u))
    'u != 0'
    >>> plain_text(nonzero(u * (1 - E) / 3))
    'u != 0 and E - 1 != 0'
    """
    _, rest = sp.factor_terms(sp.factor(expr)).as_coeff_Mul()
    factors = []
    for f in sp.Mul.make_args(rest):
        base = f.base if f.is_Pow and f.exp.is_positive else f
        if base.is_number:
            continue
        if base.could_extract_minus_sign():
            base = -base
        if base not in factors:
            factors.append(base)
    if not factors:
        return sp.true if expr != 0 else sp.false
    return sp.And(*(sp.Ne(f, 0) for f in factors))


#: a part of a sentence: LaTeX text (with its own ``$...$``), or mathematics to print in a notation
SentencePart = str | sp.Basic | tuple


def _part_latex(part: SentencePart, notation: Notation | None) -> str:
    if isinstance(part, str):
        return part
    if isinstance(part, tuple):  # a tuple of symbols or expressions, printed (a, b, c)
        return r"\left(" + ", ".join(_part_latex(p, notation) for p in part) + r"\right)"
    return _relation_latex(part, notation)


def sentence_latex(parts: tuple[SentencePart, ...], notation: Notation | None = None) -> str:
    r"""A sentence of LaTeX: text parts as they are, mathematics printed in ``notation``.

    Mathematics parts are printed without ``$``; the text around them opens
    and closes math mode (``("the angle $", theta, "$ turns")``).
    """
    return "".join(_part_latex(p, notation) for p in parts)


@dataclass(frozen=True)
class Derived:
    """One derived quantity: a name, the expression and where it came from.

    Attributes
    ----------
    name, title : str
        The record's name (``label-suffix``) and a plain-text title.
    expr : sympy expression or matrix
        What was derived.
    derivation : str
        The function (and step) that derived it: the record's provenance.
    assumptions : tuple of str or Assumption
        What it assumes, as a user writes it.
    sentence : tuple of str and sympy parts
        The sentence of mathematics that introduces :attr:`expr` in a
        document (:func:`sentence_latex`), ending where the equation follows;
        empty for a record without one (the document then uses the title).
    base : Notation, optional
        The notation the record is printed in, before its own symbols are added.
    """

    name: str
    title: str
    expr: sp.Basic
    derivation: str
    assumptions: tuple[str | Assumption, ...] = ()
    base: Notation | None = field(default=None, compare=False, repr=False)
    sentence: tuple[SentencePart, ...] = field(default=(), compare=False, repr=False)

    @property
    def notation(self) -> Notation:
        """The notation the record is printed in: :func:`notation_for` over :attr:`base`."""
        return notation_for(self.expr.free_symbols, self.base)

    @property
    def latex(self) -> str:
        """The exported LaTeX: :func:`kalman.latex.printer.to_latex` in :attr:`notation`."""
        return to_latex(self.expr, self.notation)

    @property
    def sentence_latex(self) -> str:
        """:attr:`sentence` as LaTeX, its mathematics in the record's notation."""
        symbols = set(self.expr.free_symbols)
        for part in self.sentence:
            for p in part if isinstance(part, tuple) else (part,):
                if isinstance(p, sp.Basic):
                    symbols |= p.free_symbols
        return sentence_latex(self.sentence, notation_for(symbols, self.base))

    def _repr_latex_(self) -> str:
        return latex_display(self.expr, self.notation)


@dataclass(frozen=True)
class Skipped:
    """A quantity that does not apply to a system, and why (listed in the index)."""

    name: str
    title: str
    reason: str


Entry = Derived | Skipped
