"""Singular arcs whose control leaves the bounds at an end: the bang arc that takes over there.

An extremal of the search may contain a singular arc whose control ``u_s``
lies outside ``[u_min, u_max]`` at one of its ends.  It is not admissible (the
certificate refuses it: "singular control within [u_min, u_max]"), but it
points at an admissible neighbour: where ``u_s`` would leave the bounds, the
control runs on the violated bound for a while, and the singular arc is
entered (or left) further on, where ``u_s`` is within the bounds.  For an
order-one singular arc the junction theorem of McDanell and Powers (1971)
(``q + r`` odd, ``r`` the order of the lowest derivative of ``u`` that is
discontinuous) makes a jump of the control the generic junction, so the
singular arc is joined where ``u_s`` is strictly inside the bounds, with the
usual conditions (``H1 = 0`` at the switch, ``H1 = 0`` and ``{H1, H0} = 0`` at
the entry).  No extra condition is imposed at the junction.

:func:`saturated_extremals` builds, for every such end, the sequence with the
bang arc at the violated bound inserted there (``max, singular, min`` with
``u_s < u_min`` at the singular arc's start gives ``max, min, singular,
min``), and solves its boundary-value problem
(:func:`kalman.mintime.indirect.shooting.extremals`) from the extremal's own costate
and durations, the inserted arc taking a fraction of the singular arc from
the ladder :data:`INSERTED_FRACTIONS`.  The ladder is needed: on the
Poiseuille swimmer of :mod:`kalman.mintime.examples` (``max, singular, min``
with ``u_s = -1.127`` at the singular arc's start) Newton converges to the
certified ``max, min, singular, min`` from 3 of the 13 fractions (1.6 %,
16 % and 25 %) and stalls from the others, because ``H1`` nearly touches zero
on the inserted arc (where it stalls from 1 %, the smallest singular value of
the Jacobian is ``8e-6``); the certified extremal's control jumps from ``-1``
to ``u_s = -0.941`` at the entry.
Whatever converges is certified like every other extremal by
:func:`kalman.mintime.search.solve_min_time`.

Only the ends of singular arcs are repaired: a singular control that leaves
the bounds inside an arc is refused by the certificate and not repaired.
"""

from __future__ import annotations

import math

import numpy as np

from kalman.mintime.indirect.extremal import Extremal
from kalman.mintime.indirect.shooting import Shooting, arc_controls, batch_of, extremals

__all__ = ["INSERTED_FRACTIONS", "saturated_extremals", "saturated_sequences"]

#: lengths of the inserted bang arc tried, as fractions of the singular arc it is taken
#: from: 13 values from 1e-3 to 1/4, each about 1.6 times the previous
INSERTED_FRACTIONS = tuple(float(f) for f in np.geomspace(1e-3, 0.25, 13))
#: iteration limit of the boundary-value problem of an inserted sequence
SATURATION_ITERATIONS = 40


def _end_controls(shooting: Shooting, kinds, tau: np.ndarray, q: np.ndarray) -> list:
    """``(u at the start, u at the end)`` of every arc of an extremal from ``p(0) = q``."""
    problem = shooting.problem
    prop = shooting.prop
    constant = prop.numerics.singular_value
    U = np.array([arc_controls(problem, kinds, math.nan if constant is None else constant)])
    S = np.array([[k == "singular" for k in kinds]])
    z = shooting.z0[None, :].copy()
    p = np.asarray(q, dtype=float)[None, :].copy()
    steps = prop.chain(z, p, U, S, np.asarray(tau, dtype=float)[None, :])
    zs = [z, *(s.state for s in steps)]
    ps = [p, *(s.costate for s in steps)]
    out = []
    for j in range(len(kinds)):
        ends = np.stack([zs[j], zs[j + 1]], axis=1)
        costates = np.stack([ps[j], ps[j + 1]], axis=1)
        u = prop.arc_controls(ends, U[:, j], S[:, j], costates)[0]
        out.append((float(u[0]), float(u[1])))
    return out


def saturated_sequences(
    shooting: Shooting, kinds: tuple[str, ...], tau: np.ndarray, q: np.ndarray
) -> list[tuple[tuple[str, ...], np.ndarray]]:
    """The starts with a bang arc inserted where a singular arc's control leaves the bounds.

    Parameters
    ----------
    shooting : Shooting
    kinds : tuple of str
        The arc sequence of the extremal.
    tau : numpy.ndarray
        Its durations.
    q : numpy.ndarray
        Its initial costate.

    Returns
    -------
    list of (kinds, durations)
        For every singular-arc end whose control is not finite or outside
        ``[u_min, u_max]``, and not already next to an arc at the violated
        bound: the sequence with that bound's arc inserted there, once per
        fraction of :data:`INSERTED_FRACTIONS` (the inserted length taken from
        the singular arc).
    """
    if "singular" not in kinds:
        return []
    problem = shooting.problem
    controls = _end_controls(shooting, kinds, tau, q)
    out = []
    for j, kind in enumerate(kinds):
        if kind != "singular":
            continue
        for end, u in enumerate(controls[j]):
            if np.isfinite(u) and problem.u_min <= u <= problem.u_max:
                continue
            bang = "min" if not np.isfinite(u) or u < problem.u_min else "max"
            neighbour = j - 1 if end == 0 else j + 1
            if 0 <= neighbour < len(kinds) and kinds[neighbour] == bang:
                continue  # the bound is already there: no new sequence
            at = j if end == 0 else j + 1
            new_kinds = (*kinds[:at], bang, *kinds[at:])
            for fraction in INSERTED_FRACTIONS:
                delta = fraction * float(tau[j])
                new_tau = np.insert(np.asarray(tau, dtype=float), at, delta)
                new_tau[j + 1 if end == 0 else j] -= delta
                out.append((new_kinds, new_tau))
    return out


def saturated_extremals(
    shooting: Shooting,
    entries: list[Extremal],
    sequences: tuple[tuple[str, ...], ...],
    singular_value: float,
) -> tuple[tuple[tuple[str, ...], ...], list[Extremal], dict[int, int]]:
    """Solve the inserted sequences of every extremal in ``entries`` (see the module docstring).

    Parameters
    ----------
    shooting : Shooting
    entries : list of Extremal
        The extremals of the search.
    sequences : tuple of tuple of str
        The arc sequences that ``Extremal.sequence`` indexes.
    singular_value : float
        The singular control's constant value, ``nan`` when it depends on the state.

    Returns
    -------
    sequences : tuple of tuple of str
        ``sequences`` with the inserted sequences not yet in it appended.
    found : list of Extremal
        The converged extremals of the inserted sequences (one per start).
    attempts : dict
        How many starts each (new or old) sequence index received.
    """
    todo, seen = [], set()
    for entry in entries:
        key = entry.key
        if key in seen:
            continue  # the same extremal, found from another start
        seen.add(key)
        kinds = sequences[entry.sequence]
        for new_kinds, new_tau in saturated_sequences(shooting, kinds, entry.tau, entry.q):
            todo.append((new_kinds, new_tau, entry.q))
    if not todo:
        return sequences, [], {}
    index_of = {s: i for i, s in enumerate(sequences)}
    for new_kinds, _, _ in todo:
        if new_kinds not in index_of:
            index_of[new_kinds] = len(index_of)
            sequences = (*sequences, new_kinds)
    members = [index_of[k] for k, _, _ in todo]
    width = max(len(k) for k, _, _ in todo)
    batch = batch_of(
        shooting.problem, sequences, members, [t for _, t, _ in todo], width, singular_value
    )
    q0 = np.array([q for _, _, q in todo])
    q, tau, res, ok = extremals(shooting, batch, q0, 1e-13, SATURATION_ITERATIONS)
    attempts: dict[int, int] = {}
    found = []
    for j, i in enumerate(members):
        attempts[i] = attempts.get(i, 0) + 1
        if ok[j]:
            found.append(Extremal(i, tau[j, : batch.L[j]].copy(), q[j].copy(), float(res[j])))
    return sequences, found, attempts
