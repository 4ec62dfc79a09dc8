"""Minimum-time families solved once, shared by the claims and the worker processes of a run.

Several claims (and figures) read the same certified minimum-time families: a
sweep over shapes from one initial heading, or one over prescribed final
headings.  A family is costly, so it is solved once and reused:

* in one process, by the content of its problems and search options (a
  changed problem is another family);
* across the workers of ``kalman check -j N``, through the run's on-disk cache
  (:func:`kalman.runtime.derivation_cache.run_cached`), under the SHA-256 of
  the library version and the same content.  A worker needing a family that
  another is solving waits for it instead of solving it again, and
  :func:`shared_families` lets two workers that need the same list of families
  split it between them.

The content is a text of everything the solution depends on: the model (by
``srepr``), the bounds, the ends, the parameter values, ``t_max`` and the
periodic states of every problem, the search options (``repr``, floats
exactly) and ``max_rounds``.  The solver is deterministic, so a family read
from the cache is the one :func:`~kalman.mintime.families.solve_family` would
return (tested).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from kalman.mintime.families import FamilySolution, solve_family
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import SearchOptions
from kalman.runtime.derivation_cache import content_hash, model_content, run_cached_all

__all__ = ["family_content", "problem_content", "shared_families", "shared_family"]

#: the kind of the cache entries (part of their key)
KIND = "min-time-family"

Progress = Callable[[int, int], None]

#: families solved or read in this process, by content hash (the lifetime of the process)
_SOLVED: dict[str, FamilySolution] = {}


def problem_content(problem: MinTimeProblem) -> str:
    """Everything the solution of ``problem`` depends on, as text (floats by ``repr``)."""
    return "\n".join(
        [
            model_content(problem.system),
            f"u in [{problem.u_min!r}, {problem.u_max!r}]",
            f"initial {sorted(problem.initial.items())!r}",
            f"target {sorted(problem.target.items())!r}",
            f"parameters {sorted(problem.parameters.items())!r}",
            f"t_max {problem.t_max!r}",
            f"periodic {problem.periodic!r}",
            f"angles {sorted(problem.angles.items())!r}",
        ]
    )


def family_content(
    problems: Sequence[MinTimeProblem], options: SearchOptions, max_rounds: int = 3
) -> str:
    """The content of a family: its problems in order, the options and ``max_rounds``."""
    parts = [f"options {options!r}", f"max_rounds {max_rounds!r}", f"members {len(problems)}"]
    parts += [f"member {i}\n{problem_content(p)}" for i, p in enumerate(problems)]
    return "\n".join(parts)


def shared_families(
    families: Sequence[tuple[Sequence[MinTimeProblem], SearchOptions | None]],
    *,
    max_rounds: int = 3,
    progress: Progress | None = None,
) -> list[FamilySolution]:
    """:func:`~kalman.mintime.families.solve_family` of every ``(problems, options)``, shared.

    Each family is solved at most once per process and, inside a run, once per
    run: families stored by another worker are read, those no worker has
    started are solved first (in order), then those being solved elsewhere are
    waited for.

    Parameters
    ----------
    families : sequence of (sequence of MinTimeProblem, SearchOptions or None)
    max_rounds : int
        As in :func:`~kalman.mintime.families.solve_family`.
    progress : callable, optional
        ``progress(done, total)`` over the families solved here.

    Returns
    -------
    list of FamilySolution
        In the order of ``families``.
    """
    report = progress or (lambda done, total: None)
    entries = []
    for problems, options in families:
        problems = list(problems)
        options = SearchOptions() if options is None else options
        content = family_content(problems, options, max_rounds)
        key = content_hash(KIND, content)

        def solve(problems=problems, options=options, key=key) -> FamilySolution:
            if key not in _SOLVED:
                _SOLVED[key] = solve_family(
                    problems, options, max_rounds=max_rounds, progress=report
                )
            return _SOLVED[key]

        entries.append((key, content, solve))
    solutions = run_cached_all([(KIND, content, solve) for _, content, solve in entries])
    for (key, _, _), solution in zip(entries, solutions):
        _SOLVED.setdefault(key, solution)
    report(len(entries), len(entries))
    return solutions


def shared_family(
    problems: Sequence[MinTimeProblem],
    options: SearchOptions | None = None,
    *,
    max_rounds: int = 3,
    progress: Progress | None = None,
) -> FamilySolution:
    """One family through :func:`shared_families`."""
    return shared_families([(problems, options)], max_rounds=max_rounds, progress=progress)[0]
