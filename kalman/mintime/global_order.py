"""The order of the global step and the arc search: the search's own starts first.

:func:`own_starts_first` runs the arc search (``search``, one pass of
:func:`kalman.mintime.search.solve_min_time` in a
:class:`~kalman.mintime.context.SolveContext`) without the global step, then the
global step's cold starts (:func:`kalman.mintime.global_step.transcribe_min_time`,
constant controls) from the answer's final time, and the warm start from the
answer's control (:func:`kalman.mintime.global_step.refine_transcription`) at
its states at the nodes (:func:`node_states`).  Where a theorem proves the
answer the unique optimum (:func:`kalman.mintime.linear_optimality.linear_sufficiency`:
a normal linear system steered to an equilibrium), neither is run.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from kalman.errors import KalmanError
from kalman.mintime.context import SolveContext
from kalman.mintime.global_step import (
    COLD_ITERATIONS,
    COLD_TOLERANCE,
    Transcription,
    refine_transcription,
    transcribe_min_time,
)
from kalman.mintime.global_verdict import AGREEMENT, global_verdict
from kalman.mintime.linear_optimality import linear_sufficiency, sufficiency_verdict
from kalman.mintime.propagators.propagation import Arc, arc_costates
from kalman.mintime.solution import MinTimeSolution, arc_starts, require_finite

__all__ = ["NOT_NEEDED", "node_states", "own_starts_first"]

#: the search record's line on a global step that a theorem made unnecessary
NOT_NEEDED = (
    "not needed (a normal linear system steered to an equilibrium: the extremal is the "
    "unique optimum)"
)


def node_states(context: SolveContext, arcs: tuple[Arc, ...], N: int) -> np.ndarray:
    """The states of ``arcs`` at the ``N + 1`` times ``k T / N`` (one propagation per arc)."""
    problem, prop = context.problem, context.propagator
    U = np.array([a.control for a in arcs], dtype=float)
    S = np.array([a.kind == "singular" for a in arcs])
    tau = np.array([a.duration for a in arcs])
    P = arc_costates(prop, arcs)
    z = arc_starts(prop, problem.initial_state, U, S, tau, P)
    ends = np.cumsum(tau)
    times = ends[-1] * np.arange(N + 1) / N
    arc = np.minimum(np.searchsorted(ends, times, side="right"), len(arcs) - 1)
    out = np.empty((N + 1, problem.system.dimension))
    for i in range(len(arcs)):
        at = np.flatnonzero(arc == i)
        if at.size == 0:
            continue
        local = np.clip(times[at] - (ends[i] - tau[i]), 0.0, tau[i])
        if local[-1] <= 0.0:
            out[at] = z[i]
            continue
        extra = {} if P is None else {"costate": P[i : i + 1]}
        out[at] = prop.states(z[i][None, :], U[i : i + 1], S[i : i + 1], local[None, :], **extra)[0]
    out[-1] = z[-1]
    require_finite(out)
    return out


def own_starts_first(
    context: SolveContext, scale: float, search: Callable[[SolveContext], MinTimeSolution]
) -> tuple[MinTimeSolution | None, Transcription | None]:
    """The search from its own starts, then the global step's cold starts.

    The cold starts keep their constant controls and their ladder of final times
    from the time scale ``scale`` (or from the answer's ``T`` where that is
    shorter): started at the answer's ``T`` alone they stay in its basin and miss
    a faster one below it.  The warm start from the answer's control then measures the
    transcription's error there (:func:`refine_transcription`).

    Returns
    -------
    (MinTimeSolution or None, Transcription or None)
        The answer, with what the global step established, when no cold start
        reached a ``T`` below the answer's basin (the warm start's ``T``, or the
        answer's without one) by more than :data:`AGREEMENT` relative, or when the
        answer is proved optimal (then with no transcription: ``None``); otherwise
        ``None`` and the cold transcription, whose readings then seed the search
        again (and when the search's own starts reach nothing: the cold
        transcription from ``scale``).
    """
    problem, options = context.problem, context.options
    N = options.global_intervals
    try:
        own = search(context.with_options(dataclasses.replace(options, global_step="off")))
    except KalmanError:
        return None, transcribe_min_time(problem, N, scale, COLD_TOLERANCE, COLD_ITERATIONS)
    hypotheses = linear_sufficiency(problem)
    if hypotheses is not None:  # the answer is the unique optimum: no start can do better
        verdict = sufficiency_verdict(own.T, hypotheses)
        answer = dataclasses.replace(
            own,
            optimality=verdict.text + own.optimality.removeprefix(own.global_step.text),
            coverage=dataclasses.replace(own.coverage, global_step=NOT_NEEDED),
            global_step=verdict,
            wall_time=context.elapsed(),
        )
        return answer, None
    # the ladder starts at the time scale, as without an answer, or at the answer's T where
    # that is shorter: a start at the answer's T alone stays in its basin (the swimmer from
    # (0, 0, 0) to (0.5, 0.5, 0), E = 0: 34.74 kept while rungs from the time scale reach 24.6)
    cold = transcribe_min_time(problem, N, min(scale, own.T), COLD_TOLERANCE, COLD_ITERATIONS)
    try:
        nodes = node_states(context, own.arcs, N)
    except KalmanError:  # not integrable at the nodes: no warm start, the seeded search decides
        return None, cold
    checked = refine_transcription(problem, cold, N, nodes, own.T)
    basin = checked.warm_T if math.isfinite(checked.warm_T) else own.T
    if math.isfinite(checked.cold_T) and checked.cold_T < basin * (1 - AGREEMENT):
        return None, cold  # a cold start found a faster point: its readings seed the search
    verdict = global_verdict(own.T, checked)
    answer = dataclasses.replace(
        own,  # its optimality opens with the "not run" sentence of its global step
        optimality=verdict.text + own.optimality.removeprefix(own.global_step.text),
        coverage=dataclasses.replace(own.coverage, global_step=checked.summary()),
        transcription=checked,
        global_step=verdict,
        wall_time=context.elapsed(),
    )
    return answer, cold
