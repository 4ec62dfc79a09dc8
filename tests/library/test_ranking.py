"""The order in which a search certifies its extremals: equal final times do not let
round-off choose between equal optima (the mirror optima of Appendix D at theta_f = pi/2)."""

from __future__ import annotations

import numpy as np

from kalman.mintime.certificates.ranking import EQUAL_T, Ranking
from kalman.mintime.indirect.extremal import Extremal


def _ranking(times: dict[int, float]) -> Ranking:
    """A ranking of one-arc extremals: sequence index -> final time."""
    ranking = Ranking(None, [("max",)] * (1 + max(times)))
    ranking.add(
        [Extremal(i, np.array([T]), np.zeros(3), 1e-14, starts=1) for i, T in times.items()]
    )
    return ranking


def _order(ranking: Ranking) -> list[int]:
    return [entry.sequence for _, entry in ranking.ordered()]


def test_equal_final_times_are_ordered_by_sequence_whichever_is_rounded_lower():
    """Two extremals 1.5e-16 apart in T (the mirror pair's round-off) come in sequence order,
    whichever of the two round-off made faster; a clearly faster one still comes first."""
    T = 3.1636027613985935
    for lower, higher in ((3, 7), (7, 3)):
        ranking = _ranking({lower: T, higher: T * (1 + 1.5e-16), 5: 3.0})
        assert _order(ranking) == [5, 3, 7]


def test_times_further_apart_than_the_tolerance_are_ordered_by_time():
    T = 2.0
    ranking = _ranking({2: T * (1 + 10 * EQUAL_T), 9: T})
    assert _order(ranking) == [9, 2]
