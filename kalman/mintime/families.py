"""Families of minimum-time problems (parameter sweeps) solved with continuation.

Each member is searched on its own, then re-searched from the optima of the
others (:attr:`kalman.mintime.solution.SearchOptions.seeds`) until no member
improves.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from kalman.errors import KalmanError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import MinTimeSolution, SearchOptions

__all__ = ["FamilySolution", "solve_family"]


@dataclass(frozen=True)
class FamilySolution:
    """The minimum-time solutions of a family of related problems.

    Attributes
    ----------
    solutions : tuple of MinTimeSolution
        One per problem, in order.
    rounds : int
        Seeding rounds run after the independent searches.
    improved : tuple of int
        Problems whose optimum was improved by a seed from another member.
    """

    solutions: tuple[MinTimeSolution, ...]
    rounds: int
    improved: tuple[int, ...]


def solve_family(
    problems: Sequence[MinTimeProblem],
    options: SearchOptions | None = None,
    *,
    max_rounds: int = 3,
    progress=None,
) -> FamilySolution:
    """Solve related problems (a parameter sweep) with continuation between members.

    Every problem is first searched on its own with ``options``; then, in
    seeding rounds, each is searched again from the optima of all the others
    (:attr:`SearchOptions.seeds`, no random starts), keeping any improvement,
    until a round improves nothing (at most ``max_rounds``).

    Parameters
    ----------
    problems : sequence of MinTimeProblem
    options : SearchOptions, optional
    max_rounds : int
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    FamilySolution
    """
    options = SearchOptions() if options is None else options
    report = progress or (lambda done, total: None)
    total = len(problems) * (1 + max_rounds)
    best: list[MinTimeSolution] = []
    for i, problem in enumerate(problems):
        best.append(solve_min_time(problem, options))
        report(i + 1, total)
    improved: set[int] = set()
    rounds = 0
    for round_index in range(max_rounds):
        rounds += 1
        changed = False
        for i, problem in enumerate(problems):
            seeds = tuple(s.arcs for j, s in enumerate(best) if j != i)
            seeded = dataclasses.replace(
                options.resolved(problem), starts=0, seeds=seeds, continuation=False
            )  # a seeded re-search that fails keeps the member's own answer
            try:
                candidate = solve_min_time(problem, seeded)
            except KalmanError:
                candidate = None
            if candidate is not None and candidate.T < best[i].T * (1 - 1e-12):
                best[i] = candidate
                improved.add(i)
                changed = True
            report(len(problems) * (round_index + 1) + i + 1, total)
        if not changed:
            break
    report(total, total)
    return FamilySolution(tuple(best), rounds, tuple(sorted(improved)))
