"""Minimum-time control by arc sequences, exact shooting and a certificate.

By the maximum principle the optimal control of a single-input
control-affine system is a concatenation of bang arcs at ``u_min``/``u_max``
and singular arcs, on which the control is the singular control
in state-feedback form (:func:`kalman.analysis.singular.singular_feedback`).
:func:`solve_min_time` parameterises the
control by an *arc sequence* (e.g. ``("max", "singular", "min")``) and the
arc durations, and for every sequence up to a length:

1. from several seeded starting durations, solves the terminal conditions
   for the durations (damped Gauss--Newton, minimum-norm steps, durations at
   zero held there while the step points below it);
2. estimates the multipliers from ``1 = lambda^T dz(T)/dtau`` (the first-order
   condition of ``min sum(tau)``) and the initial costate
   ``p(0) = Phi(T, 0)^T p(T)``;
3. solves the Pontryagin boundary-value problem for ``(p(0), tau)`` with a
   Levenberg--Marquardt/Newton iteration: terminal conditions,
   transversality ``p_k(T) = 0`` for free final states, ``H(0) = 1`` (the
   normal scaling ``p0 = -1`` of ``H = p0 + p . f = 0``), ``H1 = 0`` at every
   switch and at the ends of singular arcs.  The Jacobian is exact: the
   arc-end state-costate derivative with respect to a duration is the
   Hamiltonian field at the arc end, transported along the later arcs by
   their transition matrices (:mod:`kalman.mintime.propagators.arcs`);
4. where a singular arc's control leaves the bounds at one of its ends, solves
   the sequence with the violated bound's arc inserted there
   (:mod:`kalman.mintime.indirect.saturation`);
5. merges the extremals found, certifies them (:func:`kalman.mintime.certificates.certificate.certify`:
   the necessary conditions, i.e. a Pontryagin extremal) in increasing final
   time, and returns the fastest certified one, with the other local
   extremals as runners-up and a record of the search;
6. unless ``SearchOptions.global_step`` says otherwise, a coarse direct
   transcription (:mod:`kalman.mintime.global_step`, the global step) first
   seeds the search with the arc structure of its control from cold starts,
   and afterwards is started from the answer's own control; what the two
   establish (:attr:`MinTimeSolution.global_step`: the transcription agrees,
   found a better extremal, found a faster control so that the answer is *not*
   the global optimum, or is no evidence either way) opens
   :attr:`MinTimeSolution.optimality`.  When the start from the answer
   reaches a faster control, the search is run once more from its arc
   structure.  The whole solve runs with one BLAS thread
   (:mod:`kalman.runtime.threads`).

All starts of all sequences run as one NumPy batch (shorter sequences are
padded with empty arcs); extremals with an arc shorter than ``1e-4 T`` are
re-solved without it and merged with the shorter sequence when ``T`` is the
same.  For the swimmer in shear (Moreau et al. 2021) every arc is propagated in closed form
(:mod:`kalman.analysis.jeffery`): a Figure-3 solve (45 sequences, 270 starts,
certificates) takes a few hundredths of a second.  :func:`solve_family`
(:mod:`kalman.mintime.families`) solves a parameter sweep with continuation
(each member re-searched from the optima of the others).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from kalman.codegen.hamiltonian import symbolic_hamiltonian
from kalman.errors import InfeasibleError, KalmanError, ParameterError, UncertifiedError
from kalman.mintime.angle_readings import PendingReading, other_readings
from kalman.mintime.certificates.ranking import Ranking
from kalman.mintime.certificates.second_order import second_order_check
from kalman.mintime.context import SolveContext
from kalman.mintime.continuation import continued
from kalman.mintime.global_order import node_states, own_starts_first
from kalman.mintime.global_step import (
    COLD_ITERATIONS,
    COLD_TOLERANCE,
    Transcription,
    arcs_from_transcription,
    interior_control,
    refine_transcription,
    transcribe_min_time,
)
from kalman.mintime.global_verdict import global_verdict
from kalman.mintime.indirect.extremal import Extremal
from kalman.mintime.indirect.refinement import (
    proposed_extremals,
    switching_proposals,
    without_unresolved_arcs,
)
from kalman.mintime.indirect.saturation import saturated_extremals
from kalman.mintime.indirect.shooting import (
    arc_sequences,
    batch_of,
    extremal_keys,
    extremals_by_length,
    feasible_by_length,
    merge_short_arcs,
    time_scale,
    without_arcs,
)
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import (
    MinTimeSolution,
    SearchCoverage,
    SearchOptions,
    SequenceCoverage,
    sample_trajectory,
)
from kalman.runtime.threads import single_threaded

__all__ = ["solve_min_time"]


def _optimality(T: float, transcription: Transcription | None) -> str:
    """What the global step establishes about the extremal of final time ``T`` (one sentence)."""
    return global_verdict(T, transcription).text


#: factor between the time scales of successive search passes, and how many passes at most
ESCALATION = 5.0
PASSES = 4


def _unanswered(order: int | None, transcription: Transcription | None, singular: bool) -> str:
    """What a run without a certified answer still computed: the order, the global step."""
    chatter = ""
    if order is not None and order >= 2 and singular:
        chatter = (
            f"; the singular arcs are of order {order}, so an optimum that joins them to "
            "bang arcs chatters (Fuller), which no finite bang/singular sequence represents"
        )
    if transcription is None:
        return f"{chatter}; no global step was run"
    return f"{chatter}; global step: {transcription.summary()} (approximate, not certified)"


#: rounds of switching-function proposals, and the failing extremals each round starts from
PROPOSAL_ROUNDS = 8
PROPOSAL_EXTREMALS = 3


def solve_min_time(
    problem: MinTimeProblem, options: SearchOptions | None = None
) -> MinTimeSolution:
    """Solve the minimum-time problem over the bang/singular arc sequences up to a length.

    The starts spread the final time over ``[0.6, 3]`` times a time scale
    (``options.time_scale``, or the distance to the target over the drift
    speed).  When no start ends in an extremal, the search is run again
    with the time scale multiplied by :data:`ESCALATION`, up to
    :data:`PASSES` passes (and within ``t_max``): a target that is reached
    only by a long detour is found too, and an error says which final times
    the starts covered.

    Parameters
    ----------
    problem : MinTimeProblem
    options : SearchOptions, optional

    Returns
    -------
    MinTimeSolution
        The fastest extremal passing its certificate.

    Raises
    ------
    InfeasibleError
        No start of any pass ends in an extremal (within ``t_max``).
    UncertifiedError
        Extremals were found but none passes the certificate.
    """
    if not isinstance(problem, MinTimeProblem):
        raise ParameterError(f"problem: must be a MinTimeProblem, got {type(problem).__name__}")
    context = SolveContext.of(problem, options)
    with single_threaded():  # small matrices: one BLAS thread (kalman.runtime.threads)
        return _solved(context)


def _solved(context: SolveContext) -> MinTimeSolution:
    """:func:`solve_min_time` in ``context``: the passes, continuation, the other readings."""
    problem, options = context.problem, context.options
    try:
        solution = _passes(context)
    except (InfeasibleError, UncertifiedError) as failure:
        if not options.continuation:
            raise
        solution = continued(context, failure, _passes, _search)
    if not (options.other_readings and problem.angles):
        return solution
    alone = dataclasses.replace(options, other_readings=False)
    readings = []
    for reading in other_readings(problem, solution):
        if isinstance(reading, PendingReading):
            try:
                answer = _solved(context.for_problem(reading.problem, alone))
            except KalmanError as error:
                answer = error
            reading = reading.answered(solution, answer)
        readings.append(reading)
    return dataclasses.replace(solution, readings=tuple(readings), wall_time=context.elapsed())


def _passes(context: SolveContext) -> MinTimeSolution:
    """The passes of :func:`solve_min_time`, the time scale escalated while none reaches."""
    problem, options = context.problem, context.options
    scale = time_scale(problem, context.shooting, options)
    first: InfeasibleError | None = None
    for k in range(PASSES if options.time_scale is None else 1):
        try:
            return _search(context.with_options(dataclasses.replace(options, time_scale=scale)))
        except InfeasibleError as exc:  # extremals failing the certificate are not retried
            first = first or exc
            low = 0.6 * scale / ESCALATION**k
            covered = f"starts spread over T in [{low:.3g}, {3 * scale:.3g}]"
            if problem.t_max is not None and 3 * scale >= problem.t_max:
                break  # the starts already reach t_max
            scale *= ESCALATION
    passes = "1 pass" if k == 0 else f"{k + 1} passes"
    first.args = (f"{first} ({passes}, {covered})",)  # the same error, its attributes kept
    raise first


def _search(
    context: SolveContext,
    cold: Transcription | None = None,
    first: float | None = None,
) -> MinTimeSolution:
    """One pass of :func:`solve_min_time` at the time scale ``options.time_scale``.

    ``cold`` is the global step's cold transcription when it was already
    computed, and ``first`` the first answer's ``T`` when this is the second
    search, seeded by a faster point of the global step.
    """
    problem, options, shooting = context.problem, context.options, context.shooting
    prop, num = context.propagator, context.propagator.numerics
    constant, admissible = num.singular_value, context.singular_admissible
    allow_singular = context.singular_arcs
    sequences = arc_sequences(options.max_arcs, allow_singular)
    run_global = context.global_step
    scale = time_scale(problem, shooting, options)
    transcription = cold
    if run_global and transcription is None:
        answer, transcription = own_starts_first(context, scale, _search)
        if answer is not None:
            return answer
    seeds = options.seeds
    seed_proxy, transcribed = None, 0
    if run_global:
        if transcription is None:
            transcription = transcribe_min_time(
                problem, options.global_intervals, scale, COLD_TOLERANCE, COLD_ITERATIONS
            )
        readings = {
            arcs_from_transcription(problem, transcription, allow_singular),
            arcs_from_transcription(problem, transcription, split=True),
        }  # a control between the bounds: a singular arc, or a switch inside the interval
        found_seeds = sorted((r for r in readings if r), key=lambda r: [a.kind for a in r])
        if found_seeds:
            seeds, transcribed = (*seeds, *found_seeds), len(found_seeds)
            seed_proxy = interior_control(problem, transcription)
    for s in seeds:
        kinds = tuple(a.kind for a in s)
        if "singular" in kinds and not allow_singular:
            raise ParameterError(f"seeds: singular arcs are not searched for {problem.system.name}")
        if kinds not in sequences:
            sequences = (*sequences, kinds)
    index_of = {s: i for i, s in enumerate(sequences)}
    rng = np.random.default_rng(options.seed)
    singular_value = context.singular_value
    K = options.starts
    totals = scale * np.geomspace(0.6, 3.0, K) if K > 1 else np.array([scale])
    members, durations = [], []
    for i, kinds in enumerate(sequences):
        if len(kinds) > options.max_arcs:
            continue  # a seed's sequence: only its seed is started
        fractions = rng.dirichlet(np.ones(len(kinds)), size=K)
        for j in range(K):
            members.append(i)
            durations.append(totals[j] * fractions[j])
    for s in seeds:
        members.append(index_of[tuple(a.kind for a in s)])
        durations.append(np.array([a.duration for a in s]))
    proxies = None
    if num.singular_costate_feedback is not None:
        # costate form: singular arcs reach the target under constant stand-ins
        # spread over the bounds (the global step's seed: its mean singular control)
        spread = problem.u_min + (np.arange(K) + 0.5) / K * (problem.u_max - problem.u_min)
        proxies = [float(spread[j % K]) for j in range(len(members) - len(seeds))]
        proxies += [0.0 for _ in seeds]
        if seed_proxy is not None:  # the transcription's seeds are the last ones
            proxies[len(proxies) - transcribed :] = [seed_proxy] * transcribed
    width = max(len(s) for s in sequences)
    batch = batch_of(problem, sequences, members, durations, width, singular_value, proxies)
    per_sequence = {i: [0, 0, 0] for i in range(len(sequences))}
    for i in members:
        per_sequence[i][0] += 1
    own = len(members) - transcribed  # members from here on are the global step's seeds

    def reducible(i: int, drop: np.ndarray) -> bool:  # the sequence without them is searched
        kinds, _ = without_arcs(sequences[i], np.zeros(drop.size), drop)
        return kinds in index_of

    # stage 1: reach the target; equal feasible points are solved once
    tau, feasible = feasible_by_length(shooting, batch, options.max_arcs)
    weight: dict[tuple, list[int]] = {}
    reached = np.flatnonzero(feasible)
    for b, key in zip(
        reached.tolist(), extremal_keys(batch.sequence[reached], tau[reached], batch.L[reached])
    ):
        per_sequence[key[0]][1] += 1
        weight.setdefault(key, []).append(b)
    entries = []
    if weight:
        reps = np.array([group[0] for group in weight.values()])
        counts = [len(group) for group in weight.values()]
        reached_own = [min(group) < own for group in weight.values()]
        sub = batch.take(reps)
        sub.tau = tau[reps]
        q, tau_x, res, ok = extremals_by_length(shooting, sub, options.max_arcs, 1e-13, reducible)
        for j in np.flatnonzero(ok):
            i = int(sub.sequence[j])
            per_sequence[i][2] += counts[j]
            entries.append(
                Extremal(
                    i,
                    tau_x[j, : sub.L[j]].copy(),
                    q[j].copy(),
                    float(res[j]),
                    starts=counts[j],
                    own=reached_own[j],
                )
            )
    entries = merge_short_arcs(shooting, entries, sequences, index_of, width, singular_value)
    # an arc held at 0 that the shorter sequence did not take over: not an extremal of its own
    entries = [e for e in entries if np.all(e.tau > 0)]
    # a singular arc whose control leaves the bounds at an end: the bound's arc inserted there
    sequences, inserted, attempts = saturated_extremals(
        shooting, entries, sequences, singular_value
    )
    for i, count in attempts.items():
        per_sequence.setdefault(i, [0, 0, 0])[0] += count
    for entry in inserted:
        per_sequence[entry.sequence][1] += 1
        per_sequence[entry.sequence][2] += 1
    entries += inserted
    # an arc whose effect on the target is at the scale of the miss: the shorter sequence
    sequences, entries = without_unresolved_arcs(shooting, entries, sequences, singular_value)
    for i in range(len(sequences)):
        per_sequence.setdefault(i, [0, 0, 0])
    listing = Ranking(context, sequences)
    listing.add(entries)
    best, candidates, certified, unintegrable = listing.certified()
    # H1 of the wrong sign on a bang arc of the fastest failing extremals: arcs inserted there
    proposed: set[tuple] = set()
    for _ in range(PROPOSAL_ROUNDS if best is None else 0):
        pending = [
            entry for key, entry in listing.ordered()
            if key not in proposed and listing.fails_maximum_condition(key)
        ][:PROPOSAL_EXTREMALS]  # fmt: skip
        if not pending:
            break
        proposed |= {e.key for e in pending}
        starts = [
            (kinds, tau, entry.q)
            for entry in pending
            for kinds, tau in switching_proposals(
                shooting, listing.sequences[entry.sequence], entry.tau, entry.q
            )
        ]
        sequences, new, attempts = proposed_extremals(
            shooting, starts, listing.sequences, singular_value
        )
        sequences, new = without_unresolved_arcs(shooting, new, sequences, singular_value)
        listing.sequences = sequences
        for i, count in attempts.items():
            per_sequence.setdefault(i, [0, 0, 0])[0] += count
        for entry in new:
            per_sequence.setdefault(entry.sequence, [0, 0, 0])[1] += 1
            per_sequence[entry.sequence][2] += 1
        listing.add(new)
        best, candidates, certified, unintegrable = listing.certified()
        if best is not None:
            break
    sequences, found = listing.sequences, listing.found
    for i in range(len(sequences)):
        per_sequence.setdefault(i, [0, 0, 0])
    distinct_per = {}
    best_per = {}
    for entry in found.values():
        i = entry.sequence
        distinct_per[i] = distinct_per.get(i, 0) + 1
        best_per[i] = min(best_per.get(i, math.inf), entry.T)
    coverage = SearchCoverage(
        max_arcs=options.max_arcs,
        starts_per_sequence=options.starts,
        sequences=tuple(
            SequenceCoverage(
                kinds=sequences[i],
                starts=c[0],
                feasible=c[1],
                extremals=c[2],
                distinct=distinct_per.get(i, 0),
                best_T=best_per.get(i),
            )
            for i, c in per_sequence.items()
        ),
        attempts=sum(c[0] for c in per_sequence.values()),
        feasible=sum(c[1] for c in per_sequence.values()),
        extremals=sum(c[2] for c in per_sequence.values()),
        distinct=len(found),
        certified=certified,
        singular_arcs=(
            num.singular_note
            if allow_singular
            else "no singular arcs searched"
            + (
                ""
                if admissible
                else f": the singular control u_s = {constant:g} is outside "
                f"[u_min, u_max] = [{problem.u_min:g}, {problem.u_max:g}]"
            )
        ),
        propagation="closed form" if prop.closed_form else "integrated",
        time_scale=scale,
        seeds=len(seeds),
        global_step="not run" if transcription is None else transcription.summary(),
    )
    if best is None:
        order = symbolic_hamiltonian(problem.system).feedback.order
        global_T = transcription.T if transcription is not None and transcription.success else None
        if not found:
            limit = "" if problem.t_max is None else f" within t_max = {problem.t_max:g}"
            what = (
                f"no start of the search reached it{limit} ({len(sequences)} arc sequences "
                f"of length <= {options.max_arcs})"
                if coverage.feasible == 0
                else f"no extremal of the arc sequences of length <= {options.max_arcs} converged"
                f"{limit} ({coverage.feasible} of {coverage.attempts} starts reached the target)"
            )
            raise InfeasibleError(
                f"target: {what}" + _unanswered(order, transcription, allow_singular),
                order=order,
                global_T=global_T,
                transcription=transcription,
            )
        if not candidates:
            raise UncertifiedError(
                f"target: {len(found)} extremals found, none could be integrated alone for "
                "its certificate" + _unanswered(order, transcription, allow_singular),
                order=order,
                global_T=global_T,
                transcription=transcription,
            )
        first = candidates[0]
        failed = ", ".join(c.name for c in first.certificate.failed()) if first.certificate else ""
        raise UncertifiedError(
            f"target: {len(found)} extremals found, none passes the certificate "
            f"(fastest T = {first.T:.12g} fails: {failed})"
            + _unanswered(order, transcription, allow_singular),
            order=order,
            fastest_T=first.T,
            global_T=global_T,
            candidates=tuple(candidates),
            transcription=transcription,
        )
    winner, entry = best
    checked = transcription
    if run_global:
        try:
            nodes = node_states(context, winner.arcs, options.global_intervals)
        except KalmanError:  # not integrable at the nodes: no warm start
            nodes = None
        if nodes is not None:
            checked = refine_transcription(
                problem, transcription, options.global_intervals, nodes, winner.T
            )
        coverage = dataclasses.replace(coverage, global_step=checked.summary())
    improved = first is not None and winner.T < first * (1 - 1e-9)
    verdict = global_verdict(
        winner.T,
        checked,
        seeded_only=not entry.own,
        first_T=first if improved else None,
    )
    if verdict.status == "faster control found" and first is None and checked.T == checked.warm_T:
        again = _second_search(context, transcription, checked, seeds, winner.T)
        if again is not None:
            return again
    local = second_order_check(
        problem,
        winner.arcs,
        winner.certificate.costate_initial,
        normal=winner.certificate.normal,
        propagator=prop,
    )
    trajectory_end = sample_trajectory(problem, winner.arcs, 2, propagator=prop).final()
    solution = MinTimeSolution(
        problem=problem,
        T=winner.T,
        arcs=winner.arcs,
        final_state=dict(zip(problem.state_names, (float(v) for v in trajectory_end))),
        certificate=winner.certificate,
        runners_up=tuple(candidates[: options.runners_up]),
        coverage=coverage,
        costate_initial=entry.q,
        optimality=f"{verdict.text}; locally: {local.scope}"
        + (
            f"; {unintegrable} extremal(s) of the search could not be integrated alone and "
            "were not certified"
            if unintegrable
            else ""
        ),
        transcription=checked,
        global_step=verdict,
        second_order=local,
        wall_time=context.elapsed(),
    )
    return solution


def _second_search(
    context: SolveContext,
    cold: Transcription | None,
    faster: Transcription,
    seeds: tuple,
    first: float,
) -> MinTimeSolution | None:
    """The search again, seeded by the arc readings of a transcription point faster than ``first``.

    Returns its answer when it is faster than ``first``, else ``None`` (the
    first answer stands, said not to be the global optimum).
    """
    problem, options = context.problem, context.options
    readings = {
        arcs_from_transcription(problem, faster, options.singular_arcs),
        arcs_from_transcription(problem, faster, split=True),
    }
    known = {tuple((a.kind, a.duration) for a in s) for s in seeds}
    extra = sorted(
        (r for r in readings if r and tuple((a.kind, a.duration) for a in r) not in known),
        key=lambda r: [a.kind for a in r],
    )
    if not extra:
        return None
    if not options.singular_arcs:
        extra = [r for r in extra if all(a.kind != "singular" for a in r)]
    seeded = dataclasses.replace(options, seeds=(*options.seeds, *extra))
    try:
        again = _search(context.with_options(seeded), cold=cold, first=first)
    except KalmanError:
        return None
    return again if again.T < first * (1 - 1e-9) else None
