"""The record of one solution of an arc sequence's Pontryagin boundary-value problem.

The search (:func:`kalman.mintime.search.solve_min_time`) solves the
boundary-value problem of many arc sequences from many starts; every converged
start is an :class:`Extremal`.  Equal points (the same sequence, final time and arc
fractions to six digits) share a :meth:`Extremal.key`, so that the search
certifies each distinct extremal once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = ["Extremal", "extremal_key", "key_time"]


def key_time(T: float) -> float:
    """The final time as extremal keys hold it: to 6 significant digits."""
    return float(f"{T:.6g}")


def extremal_key(sequence: int, tau: np.ndarray) -> tuple:
    """The sequence, its final time ``T`` to 6 significant digits and its arc fractions
    ``tau / T`` to 6 digits: equal points share a key.

    ``T`` is part of it: the fractions alone do not tell apart two extremals of one sequence
    whose durations are proportional, such as one arc of a periodic flow run for one or for
    three half-periods (the car's half turn and one and a half turns to the same point).
    """
    T = float(np.sum(tau))
    return (sequence, key_time(T), *np.round(tau / T, 6).tolist())


@dataclass(frozen=True)
class Extremal:
    """A converged solution ``(p(0), tau)`` of one arc sequence's boundary-value problem.

    Attributes
    ----------
    sequence : int
        Index of its arc sequence in the search's list of sequences.
    tau : numpy.ndarray
        The arc durations.
    q : numpy.ndarray
        The initial costate ``p(0)`` (normal scaling ``p0 = -1``).
    residual : float
        Largest residual of the boundary-value problem at convergence.
    starts : int
        How many starts converged to it.
    own : bool
        Reached from the search's own starts, not only from the global step's seeds.
    """

    sequence: int
    tau: np.ndarray
    q: np.ndarray
    residual: float
    starts: int = 1
    own: bool = True

    @property
    def T(self) -> float:
        """The final time, the sum of the durations."""
        return float(np.sum(self.tau))

    @property
    def key(self) -> tuple:
        """:func:`extremal_key` of this extremal."""
        return extremal_key(self.sequence, self.tau)

    def found_again(self, other: Extremal) -> Extremal:
        """This extremal found again as ``other``: starts added, the smaller residual's point kept."""
        best = other if other.residual < self.residual else self
        return dataclasses.replace(
            self,
            tau=best.tau,
            q=best.q,
            residual=best.residual,
            starts=self.starts + other.starts,
            own=self.own or other.own,
        )

    def resolved_as(
        self, sequence: int, tau: np.ndarray, q: np.ndarray, residual: float
    ) -> Extremal:
        """The same extremal re-solved as another sequence (its starts and origin kept)."""
        return dataclasses.replace(self, sequence=sequence, tau=tau, q=q, residual=residual)
