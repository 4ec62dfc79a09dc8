"""The bracket tests behind :func:`kalman.analysis.stlc.stlc`, on brackets valued at a point.

:class:`BracketValues` computes the Hall (Lyndon) basis brackets of
``(f0, f1, ..., fm)`` layer by layer with
:func:`kalman.analysis.brackets.lie_bracket` and keeps their exact values at
the equilibrium ``z0``.  On them: Sussmann's condition ``S(theta)``
(Sussmann 1987), Hermes' condition (Hermes 1982; Sussmann 1983), and the
monotone coordinates that obstruct controllability.  The theorems, and why a
finite computation decides them, are in the docstring of
:mod:`kalman.analysis.stlc`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from itertools import permutations

import sympy as sp

from kalman.analysis.brackets import (
    BracketTerm,
    lie_bracket,
    lyndon_words,
    standard_factorisation,
)
from kalman.systems.canonical import is_zero

__all__ = [
    "BracketValues",
    "Condition",
    "exact",
    "hermes_condition",
    "in_span",
    "independent",
    "is_bad",
    "kalman_columns",
    "monotone_coordinate",
    "span_rank",
    "sussmann_condition",
    "theta_degree",
]

Tree = int | tuple


def exact(value: sp.Expr) -> sp.Expr:
    """An exact number in simplified form (rationals are kept as they are)."""
    value = sp.sympify(value)
    return value if value.is_Rational else sp.radsimp(sp.simplify(value))


def span_rank(columns: Sequence[sp.Matrix]) -> int:
    """The exact rank of the span of ``columns``."""
    return sp.Matrix.hstack(*columns).rank(simplify=True) if columns else 0


def in_span(vector: sp.Matrix, columns: Sequence[sp.Matrix]) -> bool:
    """Whether ``vector`` lies in the span of ``columns`` (exact ranks)."""
    if all(e == 0 for e in vector):
        return True
    return span_rank([*columns, vector]) == span_rank(columns)


def independent(words, values: Mapping, n: int) -> list[tuple[int, ...]]:
    """Greedily, in the given order, words whose values are independent (at most ``n``)."""
    chosen: list[tuple[int, ...]] = []
    for w in words:
        if span_rank([values[c] for c in chosen] + [values[w]]) > len(chosen):
            chosen.append(w)
        if len(chosen) == n:
            break
    return chosen


def degrees(word: tuple[int, ...], letters: int) -> tuple[int, ...]:
    """``(d0, d1, ..., dm)``: how many times each field appears in the bracket of ``word``."""
    return tuple(word.count(i) for i in range(letters))


def is_bad(word_degrees: tuple[int, ...]) -> bool:
    """Bad (Sussmann 1987): the drift an odd number of times, every input an even number."""
    return word_degrees[0] % 2 == 1 and all(d % 2 == 0 for d in word_degrees[1:])


def theta_degree(word_degrees: tuple[int, ...], theta: Fraction) -> Fraction:
    """``theta d0 + d1 + ... + dm``."""
    return theta * word_degrees[0] + sum(word_degrees[1:])


def _tree(word: tuple[int, ...]) -> Tree:
    """The bracket tree of a Lyndon word (its standard factorisation, recursively)."""
    if len(word) == 1:
        return word[0]
    left, right = standard_factorisation(word)
    return (_tree(left), _tree(right))


def _relabel(tree: Tree, sigma: Sequence[int]) -> Tree:
    """The tree with input ``i`` replaced by ``sigma[i - 1]`` (the drift ``0`` kept)."""
    if isinstance(tree, int):
        return tree if tree == 0 else sigma[tree - 1]
    return (_relabel(tree[0], sigma), _relabel(tree[1], sigma))


@dataclass
class BracketValues:
    """Basis brackets of ``fields = (f0, f1, ..., fm)``, layer by layer, valued at ``point``.

    Attributes
    ----------
    words : list of tuple of int
        The Lyndon words computed, by length (``0`` the drift, ``i`` the ``i``-th input).
    values : dict
        ``word -> bracket(z0)``, exact.
    depth : int
        The longest length computed.
    nilpotent : int or None
        A length at which every basis bracket vanishes identically: then every
        longer bracket does (the brackets of length ``L + 1`` are spanned by
        ``[f_i, B]`` with ``|B| = L``), and the words computed span the Lie algebra.
    """

    fields: tuple[sp.Matrix, ...]
    states: tuple[sp.Symbol, ...]
    point: Mapping[sp.Symbol, sp.Expr]
    words: list[tuple[int, ...]] = field(default_factory=list)
    values: dict[tuple[int, ...], sp.Matrix] = field(default_factory=dict)
    depth: int = 0
    nilpotent: int | None = None

    def __post_init__(self) -> None:
        self._fields: dict[Tree, sp.Matrix] = {i: sp.Matrix(f) for i, f in enumerate(self.fields)}
        self._names = ["f0", *(f"f{i}" for i in range(1, len(self.fields)))]

    @property
    def letters(self) -> int:
        """``m + 1``: the drift and the inputs."""
        return len(self.fields)

    def _field(self, tree: Tree) -> sp.Matrix:
        if tree not in self._fields:
            left, right = self._field(tree[0]), self._field(tree[1])
            self._fields[tree] = lie_bracket(left, right, self.states)
        return self._fields[tree]

    def _label(self, tree: Tree) -> str:
        if isinstance(tree, int):
            return self._names[tree]
        return f"[{self._label(tree[0])}, {self._label(tree[1])}]"

    def _value(self, tree: Tree) -> sp.Matrix:
        return sp.Matrix([exact(e.subs(self.point)) for e in self._field(tree)])

    def value(self, word: tuple[int, ...]) -> sp.Matrix:
        """The bracket of ``word`` at ``z0`` (computed on demand for a word not in a layer)."""
        if word not in self.values:
            return self._value(_tree(word))
        return self.values[word]

    def term(self, word: tuple[int, ...]) -> BracketTerm:
        """The bracket of ``word`` as a :class:`~kalman.analysis.brackets.BracketTerm`."""
        tree = _tree(word)
        return BracketTerm(word, self._label(tree), sp.ImmutableMatrix(self._field(tree)))

    def layer_size(self, length: int) -> int:
        """How many basis brackets have this length."""
        return sum(1 for w in lyndon_words(self.letters, length) if len(w) == length)

    def grow(self, max_depth: int, max_brackets: int) -> bool:
        """Compute the next layer, unless a cap or nilpotency stops it; whether it was computed."""
        nxt = self.depth + 1
        if self.nilpotent is not None or nxt > max_depth:
            return False
        if len(self.words) + self.layer_size(nxt) > max_brackets:
            return False
        self.depth = nxt
        vanish = True
        for word in (w for w in lyndon_words(self.letters, nxt) if len(w) == nxt):
            tree = _tree(word)
            self.words.append(word)
            self.values[word] = self._value(tree)
            vanish = vanish and all(is_zero(e) for e in self._field(tree))
        if vanish:
            self.nilpotent = nxt
        return True

    def beta(self, word: tuple[int, ...]) -> sp.Matrix:
        """``beta(B)(z0) = sum_sigma sigma(B)(z0)``, ``sigma`` permuting the inputs (Sussmann 1987)."""
        if self.letters == 2:
            return self.values[word]
        tree = _tree(word)
        total = sp.zeros(len(self.states), 1)
        for sigma in permutations(range(1, self.letters)):
            total += self._value(_relabel(tree, sigma))
        return total.applyfunc(exact)

    def rank(self, good_only: bool = False) -> int:
        """Rank at ``z0`` of the brackets computed (only the good ones for ``good_only``)."""
        words = [w for w in self.words if not (good_only and is_bad(degrees(w, self.letters)))]
        return span_rank([self.values[w] for w in words])


@dataclass(frozen=True)
class Condition:
    """A sufficient condition evaluated on the computed brackets.

    Attributes
    ----------
    name : str
    outcome : str
        ``"holds"``, ``"fails"`` (computed completely) or ``"undecided"``.
    note : str
        One line built from the computation.
    spanning : tuple of BracketTerm
        Where it holds: ``n`` brackets independent at ``z0``.
    neutralised : tuple of str
        The bad brackets checked (those not vanishing at ``z0``).
    theta : Fraction or None
        The weight of Sussmann's condition (``None`` for Hermes').
    """

    name: str
    outcome: str
    note: str
    spanning: tuple[BracketTerm, ...] = ()
    neutralised: tuple[str, ...] = ()
    theta: Fraction | None = None


def sussmann_condition(basis: BracketValues, theta: Fraction, n: int) -> Condition:
    """Sussmann's condition ``S(theta)`` on the computed brackets."""
    name = f"Sussmann S({theta})"
    letters = basis.letters
    deg = {w: degrees(w, letters) for w in basis.words}
    by_degree = sorted(basis.words, key=lambda w: (theta_degree(deg[w], theta), len(w), w))
    good = [w for w in by_degree if not is_bad(deg[w]) and any(e != 0 for e in basis.values[w])]
    chosen = independent(good, basis.values, n)
    if len(chosen) < n:
        return Condition(
            name, "undecided", f"the good brackets up to length {basis.depth} do not span"
        )
    D = max(theta_degree(deg[w], theta) for w in chosen)
    complete = basis.nilpotent is not None or (
        theta > 0 and basis.depth >= math.floor((D - 2) / theta) + 2
    )
    if not complete:
        return Condition(
            name,
            "undecided",
            f"the good brackets span at degree {D}, but bad brackets of that degree may be "
            f"longer than {basis.depth}",
        )
    checked = []
    for w in by_degree:
        d = theta_degree(deg[w], theta)
        if w == (0,) or not is_bad(deg[w]) or d > D:
            continue
        beta = basis.beta(w)
        if all(e == 0 for e in beta):
            continue
        label = basis.term(w).label
        lower = [basis.values[g] for g in good if theta_degree(deg[g], theta) < d]
        if not in_span(beta, lower):
            lower_complete = basis.nilpotent is not None or (
                theta > 0 and basis.depth >= math.floor((d - 1) / theta) + 1
            )
            return Condition(
                name,
                "fails" if lower_complete else "undecided",
                f"the bad bracket {label} (degree {d}) is not in the span at z0 of the good "
                f"brackets of lower degree{'' if lower_complete else ' computed'}",
            )
        checked.append(label)
    note = (
        f"the good brackets of degree <= {D} span R^{n} at z0, and each of the {len(checked)} "
        f"bad brackets of degree <= {D} not vanishing at z0 lies in the span of the good ones "
        "of lower degree"
    )
    spanning = tuple(basis.term(w) for w in chosen)
    return Condition(name, "holds", note, spanning, tuple(checked), theta)


def hermes_condition(basis: BracketValues, n: int) -> Condition:
    """Hermes' condition ``S^{2k}(z0) ⊆ S^{2k-1}(z0)`` for every ``k`` (single input)."""
    if basis.nilpotent is None:
        return Condition(
            "Hermes",
            "undecided",
            "the spans S^j need every bracket, and the Lie algebra is not nilpotent within "
            f"length {basis.depth}",
        )
    ones = {w: w.count(1) for w in basis.words}
    span = lambda j: [basis.values[w] for w in basis.words if ones[w] <= j]  # noqa: E731
    for k in range(1, max(ones.values()) // 2 + 1):
        if span_rank(span(2 * k)) > span_rank(span(2 * k - 1)):
            return Condition(
                "Hermes", "fails", f"S^{2 * k}(z0) is not contained in S^{2 * k - 1}(z0)"
            )
    chosen = independent(basis.words, basis.values, n)
    note = (
        "S^(2k)(z0) ⊆ S^(2k-1)(z0) for every k, S^j spanned by the brackets with f1 at most "
        f"j times (the Lie algebra is spanned by the brackets of length < {basis.nilpotent})"
    )
    return Condition("Hermes", "holds", note, tuple(basis.term(w) for w in chosen))


def kalman_columns(drift, inputs, point, states) -> list[sp.Matrix]:
    """``A^k b_i`` at ``z0`` for ``k < n``, ``A = Df0(z0)``, ``b_i = f_i(z0)``."""
    n = len(states)
    A = sp.Matrix(drift).jacobian(sp.Matrix(states)).subs(point).applyfunc(exact)
    columns = []
    for g in inputs:
        b = sp.Matrix(g).subs(point).applyfunc(exact)
        for _ in range(n):
            columns.append(b)
            b = (A * b).applyfunc(exact)
    return columns


def _nonnegative(expr: sp.Expr, states) -> bool:
    """Whether ``expr >= 0`` for every real state, proved by SymPy's sign assumptions."""
    real = {s: sp.Dummy(s.name, real=True) for s in states}
    e = sp.sympify(expr).subs(real)
    return e.is_nonnegative is True or sp.factor(e).is_nonnegative is True


def monotone_coordinate(drift, inputs, states, covectors) -> tuple[tuple, str] | None:
    """The first covector ``c`` with ``c . z`` nondecreasing (or conserved) on every trajectory.

    ``c . f_i`` must vanish identically for every input and ``c . f0 >= 0`` for
    every real state (SymPy's sign assumptions prove it), so the proof holds
    for any controls.
    """
    n = len(states)
    for c in covectors:
        row = sp.Matrix([list(c)]).reshape(1, n)
        if any(not is_zero((row * sp.Matrix(g))[0]) for g in inputs):
            continue
        rate = sp.expand((row * sp.Matrix(drift))[0])
        quantity = sp.sstr(sp.expand((row * sp.Matrix(states))[0]))
        if is_zero(rate):
            return tuple(c), f"{quantity} is conserved (its rate vanishes for every control)"
        if _nonnegative(rate, states):
            return tuple(c), (
                f"{quantity} never decreases (its rate {sp.sstr(rate)} is >= 0 for every "
                "state and control)"
            )
    return None
