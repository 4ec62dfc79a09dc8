r"""What a derived record assumes, as a user would write it and as a paper typesets it.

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

from dataclasses import dataclass

import sympy as sp

from kalman.latex.notation import Notation

__all__ = ["Assumption", "nonzero", "plain_text"]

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
    from kalman.export.paper_style import to_paper_latex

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

    def latex_pieces(self, notation: Notation | None = None) -> tuple[tuple[str, str], ...]:
        """``(kind, text)`` per part: ``("prose", plain text)`` or ``("math", LaTeX)``."""
        return tuple(
            ("prose", p) if isinstance(p, str) else ("math", _relation_latex(p, notation))
            for p in self.parts
        )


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
