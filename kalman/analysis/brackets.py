"""Lie brackets of vector fields and accessibility distributions.

Convention: ``[f, g] = (Dg) f - (Df) g``, so that for the input field ``g``
and the drift ``f`` the Silverman–Meadows sequence at constant control is
``B_{k+1} = [f, B_k]`` up to sign.  Iterated brackets are generated on a Lyndon
(Hall) basis, so no bracket is a trivial rearrangement of another.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.analysis.controllability import KalmanRank, kalman_rank
from kalman.errors import ModelError
from kalman.latex.printer import latex_display
from kalman.systems.canonical import canonical_matrix
from kalman.systems.system import ControlSystem

__all__ = [
    "AccessibilityResult",
    "BracketTerm",
    "accessibility",
    "iterated_brackets",
    "lie_bracket",
    "lyndon_words",
]


def lie_bracket(f: sp.MatrixBase, g: sp.MatrixBase, states: Sequence[sp.Symbol]) -> sp.Matrix:
    """The Lie bracket ``[f, g] = (Dg) f - (Df) g`` of two vector fields."""
    z = sp.Matrix(states)
    f, g = sp.Matrix(f), sp.Matrix(g)
    if f.shape != (len(z), 1) or g.shape != (len(z), 1):
        raise ModelError(f"vector fields: must be columns of length {len(z)}")
    return sp.expand(g.jacobian(z) * f - f.jacobian(z) * g)


def lyndon_words(letters: int, max_length: int) -> list[tuple[int, ...]]:
    """All Lyndon words over ``0..letters-1`` up to ``max_length`` (Duval's algorithm), by length."""
    words: list[tuple[int, ...]] = []
    w = [-1]
    while w:
        w[-1] += 1
        words.append(tuple(w))
        m = len(w)
        while len(w) < max_length:
            w.append(w[len(w) - m])
        while w and w[-1] == letters - 1:
            w.pop()
    return sorted(words, key=lambda v: (len(v), v))


def standard_factorisation(word: tuple[int, ...]) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """Split a Lyndon word as ``uv`` with ``v`` its longest proper Lyndon suffix."""
    for i in range(1, len(word)):
        if _is_lyndon(word[i:]):
            return word[:i], word[i:]
    raise ModelError(f"word: {word} has no standard factorisation")


def _is_lyndon(word: tuple[int, ...]) -> bool:
    return all(word < word[i:] for i in range(1, len(word)))


@dataclass(frozen=True)
class BracketTerm:
    """One basis bracket: its word (``0`` is the drift, ``i`` the ``i``-th input) and field."""

    word: tuple[int, ...]
    label: str
    field: sp.ImmutableMatrix

    def _repr_latex_(self) -> str:
        """The bracket field as LaTeX (Jupyter)."""
        return latex_display(self.field)


def iterated_brackets(
    fields: Sequence[sp.MatrixBase],
    states: Sequence[sp.Symbol],
    depth: int,
    names: Sequence[str] | None = None,
) -> tuple[BracketTerm, ...]:
    """Brackets of ``fields`` on the Lyndon basis, words of length ``<= depth``.

    Each Lyndon word ``w = uv`` (``v`` its longest proper Lyndon suffix) gives
    the bracket ``[b(u), b(v)]``; e.g. ``(0, 0, 1)`` is ``[f0, [f0, f1]]``.
    These brackets form a basis of the free Lie algebra, so none is a
    rearrangement of another.
    """
    if depth < 1:
        raise ModelError(f"depth: must be at least 1, got {depth}")
    names = list(names or [f"f{i}" for i in range(len(fields))])
    cache: dict[tuple[int, ...], sp.Matrix] = {}
    labels: dict[tuple[int, ...], str] = {}
    out = []
    for word in lyndon_words(len(fields), depth):
        if len(word) == 1:
            cache[word] = sp.Matrix(fields[word[0]])
            labels[word] = names[word[0]]
        else:
            left, right = standard_factorisation(word)
            cache[word] = lie_bracket(cache[left], cache[right], states)
            labels[word] = f"[{labels[left]}, {labels[right]}]"
        out.append(BracketTerm(word, labels[word], canonical_matrix(cache[word])))
    return tuple(out)


@dataclass(frozen=True)
class AccessibilityResult:
    """Accessibility (or strong accessibility) distribution of a control-affine system.

    Attributes
    ----------
    brackets : tuple of BracketTerm
        The spanning fields used.
    rank : KalmanRank
        Generic rank and the maximal minors whose common zeros form the
        exceptional set where the rank drops.
    strong : bool
        Whether the drift alone was excluded (strong accessibility).
    """

    brackets: tuple[BracketTerm, ...]
    rank: KalmanRank
    strong: bool

    def rank_at(self, point: Mapping[sp.Symbol, float], tol: float = 1e-10) -> int:
        """Numeric rank at a point (singular values relative to the largest)."""
        M = np.array(
            sp.Matrix.hstack(*[b.field for b in self.brackets]).subs(point).evalf(30),
            dtype=float,
        )
        s = np.linalg.svd(M, compute_uv=False)
        return int(np.sum(s > tol * max(s[0], 1.0))) if s.size else 0

    def _repr_latex_(self) -> str:
        """The matrix of the spanning fields as LaTeX (Jupyter)."""
        return latex_display(sp.ImmutableMatrix.hstack(*(b.field for b in self.brackets)))


def accessibility(
    system: ControlSystem, depth: int = 3, strong: bool = False
) -> AccessibilityResult:
    """Accessibility distribution of ``dz/dt = f0 + sum u_i f_i``, brackets up to ``depth``.

    With ``strong=True`` the drift ``f0`` itself is left out (it still enters
    through brackets), which gives the strong-accessibility distribution.
    """
    split = system.control_affine()
    fields = [split.drift, *split.inputs]
    names = ["f0", *[f"f{i + 1}" for i in range(len(split.inputs))]]
    terms = iterated_brackets(fields, system.states, depth, names)
    if strong:
        terms = tuple(t for t in terms if t.word != (0,))
    matrix = sp.Matrix.hstack(*[t.field for t in terms])
    return AccessibilityResult(terms, kalman_rank(matrix), strong)
