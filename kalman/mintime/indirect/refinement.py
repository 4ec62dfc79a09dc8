"""Arc sequences changed from the extremals found: unresolved arcs removed, arcs proposed.

An extremal of the search may hold an arc whose effect on the target is at the
scale of the terminal miss (:func:`kalman.mintime.certificates.existence.arc_effects`):
its presence cannot be told from its absence at the precision the target is
met, and the sequence with it may have no exact solution at all.
:func:`without_unresolved_arcs` removes such arcs (their duration given to the
arc before, or after, them; equal neighbours merged) and solves the shorter
sequence from the extremal's costate and durations.  Where that converges, the
shorter extremal replaces the unresolved one; otherwise the extremal is kept,
and its certificate calls it degenerate.

:func:`switching_proposals` reads the switching function ``H1 = p . f1`` of an
extremal that fails the maximum condition: where ``H1`` has the wrong sign on a
stretch of a bang arc, the arc of the other bound is inserted there (at the
zeros of ``H1`` found on the samples), and :func:`proposed_extremals` solves the
proposals from the extremal's costate; an arc that shrinks to zero on the way
is dropped and the shorter sequence solved again.  Repeated from the fastest
failing extremals, this finds long bang-bang sequences (a harmonic oscillator
far from its target, arcs of length ``pi`` one after the other) that the
enumeration up to ``max_arcs`` does not reach.
"""

from __future__ import annotations

import numpy as np

from kalman.mintime.certificates.certificate import CONDITION_TOLERANCE
from kalman.mintime.certificates.existence import RESOLUTION, arc_effects
from kalman.mintime.indirect.extremal import Extremal
from kalman.mintime.indirect.shooting import (
    MERGE_ITERATIONS,
    Shooting,
    batch_of,
    extremals,
    without_arcs,
)
from kalman.mintime.propagators.propagation import Arc

__all__ = [
    "PROPOSAL_ITERATIONS",
    "SAMPLES",
    "arc_start_costates_of",
    "neighbouring_seeds",
    "proposed_extremals",
    "switching_proposals",
    "without_unresolved_arcs",
]

#: samples per arc on which the switching function is read
SAMPLES = 64
#: iteration limit of the boundary-value problem of a proposed sequence
PROPOSAL_ITERATIONS = 40
#: arcs shorter than this fraction of T have shrunk to zero
ZERO_ARC = 1e-9


def _indexed(sequences: tuple, wanted) -> tuple[tuple, dict]:
    """``sequences`` extended by the ``wanted`` arc sequences it lacks, and each one's index."""
    index_of = {s: i for i, s in enumerate(sequences)}
    for kinds in wanted:
        if kinds not in index_of:
            index_of[kinds] = len(index_of)
            sequences = (*sequences, kinds)
    return sequences, index_of


def arc_start_costates_of(shooting: Shooting, batch, q: np.ndarray) -> np.ndarray | None:
    """``p`` at the start of every arc of a batch from ``p(0) = q`` (``None`` without costate form).

    Shape ``(B, N, n)``; only where singular arcs are in costate form, which need it.
    """
    if not getattr(shooting.prop, "costate_form", False):
        return None
    steps = shooting.prop.chain(
        np.broadcast_to(shooting.z0, q.shape).copy(), q.copy(), batch.U, batch.S, batch.tau
    )
    return np.stack([q, *(s.costate for s in steps[:-1])], axis=1)


def _dropped(kinds: tuple[str, ...], tau: np.ndarray, drop: np.ndarray):
    """``kinds`` without the arcs flagged ``drop``, each one's duration given to a neighbour."""
    tau = np.asarray(tau, dtype=float).copy()
    keep = ~drop
    for j in np.flatnonzero(drop):
        before = np.flatnonzero(keep[:j])
        after = np.flatnonzero(keep[j + 1 :])
        if before.size:
            tau[before[-1]] += tau[j]
        elif after.size:
            tau[j + 1 + after[0]] += tau[j]
    return without_arcs(kinds, tau, drop)


def without_unresolved_arcs(
    shooting: Shooting,
    entries: list[Extremal],
    sequences: tuple[tuple[str, ...], ...],
    singular_value: float,
) -> tuple[tuple[tuple[str, ...], ...], list[Extremal]]:
    """Replace every extremal with an unresolved arc by the extremal of the shorter sequence.

    An arc is unresolved when its effect on the target is below
    :data:`~kalman.mintime.certificates.existence.RESOLUTION` times the
    extremal's terminal miss (both in double precision, with the search's
    propagator).  All such arcs are removed, or else only the least effective one;
    the shorter sequence is solved from the extremal's costate and durations, and
    its extremal, where it converges, takes the place of the old one (whatever
    its final time: the old one stood for no exact solution).  Repeated while
    something changes.

    Parameters
    ----------
    shooting : Shooting
    entries : list of Extremal
    sequences : tuple of tuple of str
        The arc sequences ``Extremal.sequence`` indexes.
    singular_value : float
        The singular control's constant value, ``nan`` when it depends on the state.

    Returns
    -------
    sequences : tuple of tuple of str
        With the shorter sequences not yet in it appended.
    entries : list of Extremal
    """
    problem = shooting.problem
    entries = list(entries)
    for _ in range(max((len(sequences[e.sequence]) for e in entries), default=0)):
        if not entries:
            break
        width = max(len(sequences[e.sequence]) for e in entries)
        members = [e.sequence for e in entries]
        batch = batch_of(problem, sequences, members, [e.tau for e in entries], width,
                         singular_value)  # fmt: skip
        q = np.array([e.q for e in entries])
        costates = arc_start_costates_of(shooting, batch, q)
        effects, misses = arc_effects(
            problem, shooting.prop, batch.U, batch.S, batch.tau, batch.L, costates
        )
        todo = []
        for e, entry in enumerate(entries):
            L = int(batch.L[e])
            unresolved = effects[e, :L] < RESOLUTION * misses[e]
            if L == 1 or not unresolved.any():
                continue
            options = [unresolved]
            if np.count_nonzero(unresolved) > 1:
                least = np.zeros(L, dtype=bool)
                least[int(np.argmin(effects[e, :L]))] = True
                options.append(least)
            for drop in options:
                kinds, reduced = _dropped(sequences[entry.sequence], entry.tau, drop)
                if kinds:
                    todo.append((e, kinds, reduced))
        if not todo:
            break
        sequences, index_of = _indexed(sequences, [k for _, k, _ in todo])
        shorter = batch_of(
            problem, sequences, [index_of[k] for _, k, _ in todo], [d for _, _, d in todo],
            max(len(k) for _, k, _ in todo), singular_value,
        )  # fmt: skip
        q0 = np.array([entries[e].q for e, _, _ in todo])
        q_x, tau_x, res, ok = extremals(shooting, shorter, q0, 1e-13, MERGE_ITERATIONS)
        changed = set()
        for j, (e, kinds, _) in enumerate(todo):
            if e in changed or not ok[j]:
                continue
            entries[e] = entries[e].resolved_as(
                index_of[kinds], tau_x[j, : shorter.L[j]].copy(), q_x[j].copy(), float(res[j])
            )
            changed.add(e)
        if not changed:
            break
    return sequences, entries


def _wrong_stretches(g: np.ndarray, times: np.ndarray, threshold: float) -> list[tuple]:
    """The stretches ``(a, b)`` where ``g < -threshold`` on the samples, ends at the zeros of ``g``."""
    wrong = g < -threshold
    out = []
    k = 0
    while k < g.size:
        if not wrong[k]:
            k += 1
            continue
        first = k
        while k + 1 < g.size and wrong[k + 1]:
            k += 1
        last = k
        # a stretch reaching the first or last sample interval starts or ends with the arc
        # (H1 vanishes at the switch itself)
        a = times[0] if first <= 1 else _zero(times, g, first - 1)
        b = times[-1] if last >= g.size - 2 else _zero(times, g, last)
        out.append((a, b))
        k += 1
    return out


def _zero(times: np.ndarray, g: np.ndarray, k: int) -> float:
    """The zero of the line through ``(times[k], g[k])`` and ``(times[k + 1], g[k + 1])``."""
    t0, t1, g0, g1 = times[k], times[k + 1], g[k], g[k + 1]
    return float(t0 + (t1 - t0) * g0 / (g0 - g1)) if g0 != g1 else float(t0)


def _merged(pieces: list[tuple[str, float]]) -> tuple[tuple[str, ...], np.ndarray]:
    """Pieces ``(kind, duration)`` with empty ones dropped and equal neighbours joined."""
    kinds: list[str] = []
    durations: list[float] = []
    for kind, duration in pieces:
        if duration <= 0:
            continue
        if kinds and kinds[-1] == kind:
            durations[-1] += duration
        else:
            kinds.append(kind)
            durations.append(duration)
    return tuple(kinds), np.array(durations)


def switching_proposals(
    shooting: Shooting, kinds: tuple[str, ...], tau: np.ndarray, q: np.ndarray
) -> list[tuple[tuple[str, ...], np.ndarray]]:
    """Sequences with the other bound's arc inserted where ``H1`` has the wrong sign.

    ``H1 = p . f1`` is sampled on :data:`SAMPLES` points of every arc of the
    extremal ``(kinds, tau)`` from ``p(0) = q``; a bang arc needs ``H1 >= 0``
    (``max``) or ``H1 <= 0`` (``min``), to the certificate's tolerance relative to
    ``max |p| |f1|``.  Every stretch where it fails becomes an arc of the other
    bound, from one zero of ``H1`` to the next.

    Returns
    -------
    list of (kinds, durations)
        One proposal with every stretch changed and, where there are several,
        one per stretch; empty when ``H1`` has the right sign everywhere.
    """
    prop, num = shooting.prop, shooting.num
    problem = shooting.problem
    z = shooting.z0[None, :].copy()
    p = np.asarray(q, dtype=float)[None, :].copy()
    fractions = np.linspace(0.0, 1.0, SAMPLES)
    values, scale = [], 1e-300
    for kind, duration in zip(kinds, tau):
        control = np.array([0.0 if kind == "singular" else problem.bound(kind)])
        singular = np.array([kind == "singular"])
        inner = prop.step(
            np.repeat(z, SAMPLES, 0), np.repeat(p, SAMPLES, 0), np.repeat(control, SAMPLES),
            np.repeat(singular, SAMPLES), duration * fractions,
        )  # fmt: skip
        values.append(num.switching(inner.state, inner.costate))
        f1 = np.linalg.norm(num.input_field(inner.state), axis=-1)
        scale = max(scale, float(np.max(np.linalg.norm(inner.costate, axis=-1) * f1)))
        z, p = inner.state[-1:], inner.costate[-1:]
    if not np.all(np.isfinite(np.concatenate(values))):
        return []
    changes = []  # (arc, stretch)
    for j, (kind, duration) in enumerate(zip(kinds, tau)):
        if kind == "singular":
            continue
        sign = 1.0 if kind == "max" else -1.0
        for a, b in _wrong_stretches(
            sign * values[j], duration * fractions, CONDITION_TOLERANCE * scale
        ):
            changes.append((j, a, b))
    if not changes:
        return []
    out = []
    for chosen in [changes] + ([[c] for c in changes] if len(changes) > 1 else []):
        pieces: list[tuple[str, float]] = []
        for j, (kind, duration) in enumerate(zip(kinds, tau)):
            other = "min" if kind == "max" else "max"
            at = 0.0
            for _, a, b in sorted(c for c in chosen if c[0] == j):
                pieces += [(kind, a - at), (other, b - a)]
                at = b
            pieces.append((kind, float(duration) - at))
        new_kinds, new_tau = _merged(pieces)
        if new_kinds and new_kinds != tuple(kinds):
            out.append((new_kinds, new_tau))
    return out


def proposed_extremals(
    shooting: Shooting,
    proposals: list[tuple[tuple[str, ...], np.ndarray, np.ndarray]],
    sequences: tuple[tuple[str, ...], ...],
    singular_value: float,
) -> tuple[tuple[tuple[str, ...], ...], list[Extremal], dict[int, int]]:
    """Solve proposed sequences ``(kinds, durations, p(0))``; an arc shrunk to zero is dropped.

    Members that converge with an arc shorter than :data:`ZERO_ARC` times ``T`` are
    solved again without it (equal neighbours joined), once.

    Returns
    -------
    sequences : tuple of tuple of str
        With the proposed sequences not yet in it appended.
    found : list of Extremal
        The converged extremals (one per start).
    attempts : dict
        How many starts each sequence index received.
    """
    problem = shooting.problem
    found: list[Extremal] = []
    attempts: dict[int, int] = {}
    for _ in range(2):
        if not proposals:
            break
        sequences, index_of = _indexed(sequences, [k for k, _, _ in proposals])
        members = [index_of[k] for k, _, _ in proposals]
        width = max(len(k) for k, _, _ in proposals)
        batch = batch_of(problem, sequences, members, [d for _, d, _ in proposals], width,
                         singular_value)  # fmt: skip
        q0 = np.array([q for _, _, q in proposals])
        q, tau, res, ok = extremals(shooting, batch, q0, 1e-13, PROPOSAL_ITERATIONS)
        again = []
        for j, i in enumerate(members):
            attempts[i] = attempts.get(i, 0) + 1
            L = int(batch.L[j])
            if ok[j]:
                found.append(Extremal(i, tau[j, :L].copy(), q[j].copy(), float(res[j])))
                continue
            T = float(np.sum(tau[j, :L]))
            zero = tau[j, :L] <= ZERO_ARC * T
            if res[j] < 1e-9 and np.all(np.isfinite(tau[j])) and zero.any() and not zero.all():
                kinds, reduced = _merged(
                    [(k, float(d)) for k, d, z in zip(sequences[i], tau[j, :L], zero) if not z]
                )
                again.append((kinds, reduced, q[j].copy()))
        proposals = again
    return sequences, found, attempts


#: lengths of an arc added at an end of a seed, relative to its final time (an arc that
#: appears where a family of extremals folds grows like the square root of the distance)
GROWN = (1e-3, 1e-2, 0.05, 0.2)


def neighbouring_seeds(problem, arcs: tuple[Arc, ...]) -> tuple[tuple[Arc, ...], ...]:
    """``arcs`` and the sequences next to it: an arc added or removed at either end.

    As a target moves, the arcs of its optimum change at the ends first: a new arc
    appears where ``H1`` starts to cross zero near ``t = 0`` or ``t = T``, and an end
    arc shrinks to nothing.  The added arc is at a bound other than its neighbour's,
    :data:`GROWN` times ``T`` long (each); a removed arc's duration goes to its neighbour.
    """
    T = sum(a.duration for a in arcs)
    out = [tuple(arcs)]

    def bang(kind: str, duration: float) -> Arc:
        return Arc(kind, duration, problem.bound(kind))

    for grown in GROWN:
        for kind in ("max", "min"):
            if arcs[-1].kind != kind:
                out.append((*arcs, bang(kind, grown * T)))
            if arcs[0].kind != kind:
                out.append((bang(kind, grown * T), *arcs))
    if len(arcs) > 1:
        for drop, into in ((0, 1), (len(arcs) - 1, len(arcs) - 2)):
            kept = list(arcs)
            kept[into] = Arc(
                kept[into].kind, kept[into].duration + arcs[drop].duration, kept[into].control,
                kept[into].costate,
            )  # fmt: skip
            del kept[drop]
            out.append(tuple(kept))
    return tuple(out)
