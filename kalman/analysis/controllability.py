"""Kalman-type rank tests for time-varying linear systems (Silverman & Meadows 1967).

The Silverman–Meadows sequence is ``B_0 = B`` and
``B_{k+1} = dB_k/dt - A B_k`` with ``d/dt`` the total derivative along the
reference trajectory.  For analytic data, the linearised system is
controllable on ``[0, T]`` if and only if ``rank(B_0 | B_1 | ... ) = n`` at
some ``t`` (all orders); ``rank(B_0 | ... | B_{n-1}) = n`` at some ``t`` is
sufficient for smooth data.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from kalman.analysis.linearise import Linearisation, total_derivative
from kalman.errors import ModelError
from kalman.latex.printer import latex_display
from kalman.systems.canonical import canonical, canonical_matrix

__all__ = [
    "KalmanRank",
    "kalman_determinant",
    "kalman_matrix",
    "kalman_rank",
    "partial_kalman_determinant",
    "partial_kalman_matrix",
    "partial_kalman_rank",
    "silverman_meadows",
]


def silverman_meadows(lin: Linearisation, order: int) -> tuple[sp.ImmutableMatrix, ...]:
    """``(B_0, ..., B_order)`` with ``B_{k+1} = dB_k/dt - A B_k`` (Silverman & Meadows 1967).

    Each ``B_k`` is returned in :func:`~kalman.systems.canonical.canonical` form.
    """
    if not isinstance(order, int) or order < 0:
        raise ModelError(f"order: must be a non-negative integer, got {order!r}")
    blocks = [canonical_matrix(lin.B)]
    for _ in range(order):
        previous = blocks[-1]
        nxt = total_derivative(previous, lin) - lin.A * previous
        blocks.append(canonical_matrix(nxt))
    return tuple(blocks)


def kalman_matrix(lin: Linearisation, order: int | None = None) -> sp.ImmutableMatrix:
    """The Kalman matrix ``(B | B_1 | ... | B_order)``; ``order`` defaults to ``n - 1``."""
    order = lin.system.dimension - 1 if order is None else order
    return sp.ImmutableMatrix(sp.Matrix.hstack(*silverman_meadows(lin, order)))


def kalman_determinant(lin: Linearisation) -> sp.Expr:
    """``det(B | B_1 | ... | B_{n-1})`` for a single-input system, in canonical form."""
    if len(lin.system.controls) != 1:
        raise ModelError("system: the Kalman determinant needs exactly one control")
    return canonical(kalman_matrix(lin).det(method="berkowitz"))


def partial_kalman_matrix(
    lin: Linearisation, states: Sequence[str], order: int | None = None
) -> sp.ImmutableMatrix:
    """Rows of the Kalman matrix for the chosen states (partial controllability).

    ``order`` defaults to ``n - 1`` (all of ``B_0..B_{n-1}``).
    """
    rows = lin.system.state_indices(states)
    if len(set(rows)) != len(rows) or not rows:
        raise ModelError(f"states: need distinct state names, got {list(states)}")
    K = kalman_matrix(lin, order)
    return sp.ImmutableMatrix(K.extract(list(rows), list(range(K.cols))))


def partial_kalman_determinant(lin: Linearisation, states: Sequence[str]) -> sp.Expr:
    """``det P(B | B_1 | ... | B_{p-1})`` for ``p`` chosen states, single input.

    ``P`` keeps the rows of the chosen states, so the matrix is ``p x p``.
    """
    if len(lin.system.controls) != 1:
        raise ModelError("system: the partial Kalman determinant needs exactly one control")
    p = len(states)
    return canonical(partial_kalman_matrix(lin, states, p - 1).det(method="berkowitz"))


@dataclass(frozen=True)
class KalmanRank:
    """Generic rank of a Kalman-type matrix and the set where it drops.

    Attributes
    ----------
    rank : int
        The largest ``k`` with a ``k x k`` minor not identically zero.
    full : bool
        Whether ``rank`` equals the number of rows.
    minors : tuple of sympy expressions
        The distinct non-zero maximal minors, in canonical form; the rank is
        lower exactly where all of them vanish.
    """

    rank: int
    full: bool
    minors: tuple[sp.Expr, ...]

    def _repr_latex_(self) -> str:
        """The column of maximal minors as LaTeX (Jupyter)."""
        return latex_display(sp.ImmutableMatrix(list(self.minors)))


def kalman_rank(matrix: Linearisation | sp.MatrixBase) -> KalmanRank:
    """Exact generic rank by minors, with the maximal minors describing where it drops.

    ``matrix`` is a :class:`~kalman.analysis.linearise.Linearisation` (as for
    :func:`kalman_determinant`: its :func:`kalman_matrix` is used) or any matrix.
    """
    if isinstance(matrix, Linearisation):
        matrix = kalman_matrix(matrix)
    if not isinstance(matrix, sp.MatrixBase):
        raise ModelError(
            f"matrix: must be a Linearisation or a sympy Matrix, got {type(matrix).__name__}"
        )
    M = sp.Matrix(matrix)
    for k in range(min(M.shape), 0, -1):
        found = []
        for rows in itertools.combinations(range(M.rows), k):
            for cols in itertools.combinations(range(M.cols), k):
                minor = canonical(M.extract(list(rows), list(cols)).det(method="berkowitz"))
                if minor != 0 and minor not in found and -minor not in found:
                    found.append(minor)
        if found:
            found.sort(key=sp.default_sort_key)
            return KalmanRank(k, k == M.rows, tuple(found))
    return KalmanRank(0, M.rows == 0, ())


def partial_kalman_rank(lin: Linearisation, states: Sequence[str]) -> KalmanRank:
    """Rank of the full partial matrix ``P(B | B_1 | ... | B_{n-1})`` for the chosen states.

    Unlike :func:`partial_kalman_determinant`, which keeps only ``(B | ... |
    B_{p-1})`` so that the matrix is square, this keeps every block up to
    ``B_{n-1}``: a vehicle steered by its turning rate, whose ``B`` has no
    position component, has a zero ``2 x 2`` determinant and yet position
    rank 2 through ``B_2`` when it turns.  The maximal minors describe the exceptional set:
    the rank is lower exactly where all of them vanish.

    Examples
    --------
    >>> import sympy as sp
    >>> from kalman import ControlSystem, linearise
    >>> x, y, th, w = sp.symbols("x y theta w", real=True)
    >>> car = ControlSystem("car", (x, y, th), (w,), (), sp.Matrix([sp.cos(th), sp.sin(th), w]))
    >>> lin = linearise(car)  # about a constant turning rate u_bar
    >>> partial_kalman_determinant(lin, ["x", "y"])
    0
    >>> position = partial_kalman_rank(lin, ["x", "y"])
    >>> position.rank, position.minors  # rank 2, lower only where u_bar = 0
    (2, (u_bar,))
    """
    return kalman_rank(partial_kalman_matrix(lin, states))
