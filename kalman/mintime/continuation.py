"""Continuation of a minimum-time problem from a nearby one the search answers.

Where :func:`kalman.mintime.search.solve_min_time` ends without a certified
answer, :func:`continued` moves the problem along a path from a nearby problem
it answers (the initial state moved from near the target, or the target moved
from near the initial state) and solves each step from the last answer's arcs,
or the sequences next to them (:func:`kalman.mintime.indirect.refinement.neighbouring_seeds`).
Along such a path the optimal arc sequence changes one arc at a time, so a long
sequence (a harmonic oscillator far from its target: arcs of length ``pi`` one
after the other) is reached from a short one.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from kalman.errors import InfeasibleError, UncertifiedError
from kalman.mintime.context import SolveContext
from kalman.mintime.global_step import Transcription
from kalman.mintime.indirect.refinement import neighbouring_seeds
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import MinTimeSolution

__all__ = ["CONTINUATION_SMALLEST", "CONTINUATION_START", "CONTINUATION_STEPS", "continued"]

#: continuation: the first fraction of the way, the smallest step, and how many steps at most
CONTINUATION_START = 1 / 16
CONTINUATION_SMALLEST = 1 / 512
CONTINUATION_STEPS = 64

#: the search of a problem with given options (all its passes)
Passes = Callable[[SolveContext], MinTimeSolution]
#: one pass of the search of a problem, compared with a given global step (or ``None``)
Pass = Callable[[SolveContext, Transcription | None], MinTimeSolution]


def continued(
    context: SolveContext,
    failure: InfeasibleError | UncertifiedError,
    passes: Passes,
    search: Pass,
) -> MinTimeSolution:
    """The answer by continuation from a nearby problem the search answers.

    Two paths are tried in turn (:func:`continued_along`): the initial state moved
    from near the target to its place (where the target can be held, e.g. a state of
    rest, the minimal time then varies continuously along the path), then the
    target moved from near the initial state to its place.

    Parameters
    ----------
    context : SolveContext
        The failed solve: its problem and resolved options.
    failure : InfeasibleError or UncertifiedError
        How the search alone ended; raised again when neither path reaches the problem.
    passes, search : callable
        The whole search of a problem, and one pass of it from seeds compared with a
        given global step (:mod:`kalman.mintime.search`).

    Returns
    -------
    MinTimeSolution
        The answer at the end of the path, its coverage saying how it was reached.
    """
    for moved in ("initial state", "target"):
        try:
            return continued_along(context, failure, passes, search, moved)
        except (InfeasibleError, UncertifiedError):
            continue
    raise failure


def continued_along(
    context: SolveContext,
    failure: InfeasibleError | UncertifiedError,
    passes: Passes,
    search: Pass,
    moved: str,
) -> MinTimeSolution:
    """Continuation moving the ``"initial state"`` or the ``"target"`` (see :func:`continued`).

    With ``r(0)`` the terminal residual at ``t = 0`` (angles read as the problem reads
    them), the targeted coordinates of the initial state are ``target + s r(0)``,
    or the target is ``z(0) - s r(0)``; ``s = 1`` is the problem.  The search answers a
    small ``s`` (:data:`CONTINUATION_START`, halved while it fails); each next step
    is solved from the last answer's arcs alone, and where that fails from the
    sequences next to it (an arc added or removed at either end; switching-function
    proposals add the arcs that appear inside), the step doubling after a success
    and halved after a failure, down to :data:`CONTINUATION_SMALLEST`.  The last
    step is the problem itself, its answer compared with the global step of the
    failed search.  Raises ``failure`` when the path is not followed to its end.
    """
    problem, options = context.problem, context.options
    z0 = problem.initial_state
    r0 = problem.terminal_residual(z0[None, :])[0]
    C = problem.constrained_indices
    names = problem.state_names

    def at(s: float) -> MinTimeProblem:
        if moved == "target":
            target = {names[i]: float(z0[i] - s * r) for i, r in zip(C, r0)}
            return dataclasses.replace(problem, target=target)
        initial = dict(problem.initial)
        for i, r in zip(C, r0):
            initial[names[i]] = float(z0[i] - (1.0 - s) * r)
        return dataclasses.replace(problem, initial=initial)

    quiet = dataclasses.replace(options, other_readings=False, continuation=False)
    s, answer = CONTINUATION_START, None
    while answer is None and s >= CONTINUATION_SMALLEST:
        try:
            answer = passes(context.for_problem(at(s), quiet))
        except (InfeasibleError, UncertifiedError):
            s /= 2
    if answer is None:
        raise failure
    first = s
    step, steps, halvings = s, 1, 0
    given = getattr(failure, "transcription", None)  # compared with the last answer
    while True:
        goal = min(1.0, s + step)
        steps += 1
        here = problem if goal == 1.0 else at(goal)
        found = None
        for seeds in ((answer.arcs,), neighbouring_seeds(problem, answer.arcs)[1:]):
            seeded = dataclasses.replace(quiet, seeds=seeds, starts=0, global_step="off")
            try:
                found = search(context.for_problem(here, seeded), given if goal == 1.0 else None)
                break
            except (InfeasibleError, UncertifiedError):
                continue
        if found is None:
            step = min(step, 1.0 - s) / 2
            halvings += 1
            if step < CONTINUATION_SMALLEST or steps >= CONTINUATION_STEPS:
                raise failure
            continue
        answer, s = found, goal
        if s == 1.0:
            break
        step *= 2
    note = (
        f"continued in the {moved} from {first:g} of the way in {steps} steps "
        f"({halvings} halved), each from the last answer's arcs (and, where they fail, "
        f"an arc added or removed at an end), after the search alone ended without a "
        f"certified answer"
    )
    coverage = dataclasses.replace(answer.coverage, continuation=note)
    return dataclasses.replace(answer, coverage=coverage)
