"""Shooting on arc sequences: the batched Newton machinery of the minimum-time search.

An arc sequence (``("max", "singular")``) with durations ``tau`` is a control;
:class:`Shooting` gives the terminal residual and the residual of the
Pontryagin boundary-value problem in ``(p(0), tau)`` with exact Jacobians
(chained transition matrices of :mod:`kalman.mintime.propagators.arcs`), and
:func:`_levenberg_marquardt` solves a whole batch of starts at once.  Used by
:func:`kalman.mintime.search.solve_min_time`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from itertools import product

import numpy as np

from kalman.errors import KalmanError
from kalman.mintime.indirect.damped_steps import accept, propose, running
from kalman.mintime.indirect.extremal import Extremal, key_time
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.propagation import ARC_KINDS, Arc, ArcKind, Propagator
from kalman.mintime.solution import SearchOptions

__all__ = ["arc_sequences"]


def arc_sequences(max_arcs: int, singular: bool = True) -> tuple[tuple[ArcKind, ...], ...]:
    """Every arc sequence of length ``1..max_arcs`` without two equal neighbours.

    Equal neighbours would be one arc.  Ordered by length, then
    lexicographically in ``("max", "min", "singular")``.
    """
    kinds = tuple(k for k in sorted(ARC_KINDS) if singular or k != "singular")
    out = []
    for length in range(1, max_arcs + 1):
        for word in product(kinds, repeat=length):
            if all(a != b for a, b in zip(word, word[1:])):
                out.append(word)
    return tuple(out)


@dataclass
class Batch:
    """Starts of arc sequences, padded to a common length with empty arcs.

    A padded arc has duration 0 (fixed): its transition matrix is the identity.
    """

    sequence: np.ndarray  # (B,) index into the list of sequences
    U: np.ndarray  # (B, N) control values
    S: np.ndarray  # (B, N) singular flags
    L: np.ndarray  # (B,) number of real arcs
    tau: np.ndarray  # (B, N)

    @property
    def active(self) -> np.ndarray:
        """``(B, N)``: which arcs are real."""
        return np.arange(self.tau.shape[1])[None, :] < self.L[:, None]

    @cached_property
    def switch_rows(self) -> np.ndarray:
        """``(N + 1, B)``: the boundaries where ``H1 = 0`` is required.

        Interior switches, and the ends of singular arcs.
        """
        B, N = self.tau.shape
        j_ = np.arange(N + 1)[:, None]
        L, S = self.L, self.S
        last_singular = S[np.arange(B), np.maximum(L - 1, 0)]
        return ((j_ > 0) & (j_ < L)) | ((j_ == 0) & S[:, 0]) | ((j_ == L) & last_singular)

    def take(self, idx: np.ndarray) -> Batch:
        """The sub-batch ``idx``; its :attr:`switch_rows` are taken from this batch's."""
        out = Batch(self.sequence[idx], self.U[idx], self.S[idx], self.L[idx], self.tau[idx])
        out.__dict__["switch_rows"] = self.switch_rows[:, idx]  # computed once, here
        return out


class Shooting:
    """The residuals and exact Jacobians of the search, for one problem."""

    def __init__(self, problem: MinTimeProblem, prop: Propagator) -> None:
        self.problem = problem
        self.prop = prop
        self.num = prop.numerics
        self.n = problem.system.dimension
        self.z0 = problem.initial_state
        self.constrained = np.array(problem.constrained_indices)
        self.free = np.array(problem.free_indices, dtype=int)
        start = self.z0[None, :]
        self.f0_start = self.num.drift(start)[0]
        self.f1_start = self.num.input_field(start)[0]

    # -- terminal conditions in the durations ------------------------------------------
    def terminal(self, batch: Batch, tau: np.ndarray, rough: bool = False):
        """``r = C z(T) - target`` and ``dr/dtau``, shapes ``(B, m)``, ``(B, m, N)``; ``Phi(T, 0)``.

        ``rough`` integrates at the looser tolerance of starting points
        (:meth:`kalman.mintime.propagators.arcs.Propagator.rough_state_step`).
        """
        B, N = tau.shape
        z0 = np.broadcast_to(self.z0, (B, self.n)).copy()
        z, M, J = self.prop.terminal_sensitivity(z0, batch.U, batch.S, tau, batch.L, rough)
        return self.problem.terminal_residual(z), J[:, self.constrained], M

    # -- the Pontryagin boundary-value problem ------------------------------------------
    def pmp(self, batch: Batch, q: np.ndarray, tau: np.ndarray):
        """Residuals and Jacobian in ``(p(0), tau)``, shapes ``(B, R)``, ``(B, R, n + N)``.

        Rows: ``H1`` at the arc boundaries ``0..N`` (where required), ``H(0) - 1``,
        then per state the terminal condition or ``p_k(T)``, then, where the
        singular control is in costate form, the junction conditions ``D_1 = ...
        = D_{2q-1} = 0`` at the start of every singular arc (order 1: ``{H1, H0} = 0``;
        with ``H1 = 0`` there and ``u = u_s(z, p)`` on the arc, ``H1`` stays 0).
        """
        B, N = tau.shape
        n = self.n
        nv = n + N
        num = self.num
        U, S, L = batch.U, batch.S, batch.L
        z = np.broadcast_to(self.z0, (B, n)).copy()
        p = q.copy()
        junction = num.junction if num.singular_costate_feedback is not None else None
        k = 0 if junction is None else num.junction_gradient(z[:1], p[:1]).shape[1]
        base = N + 2 + n
        R = base + k * N
        r = np.zeros((B, R))
        J = np.zeros((B, R, nv))
        # H(0) = p . f(z(0), u) with u held fixed: the fields at z(0) are shared by every
        # member, and d(z(0), p(0))/d(p(0), tau) = (0; I, 0) leaves dH/dp(0) = f alone
        first_u = self.prop.arc_controls(z[:, None, :], U[:, 0], S[:, 0], p[:, None, :])[:, 0]
        f_start = self.f0_start + first_u[:, None] * self.f1_start
        r[:, N + 1] = np.sum(p * f_start, axis=1) - 1.0
        J[:, N + 1, :n] = f_start
        uses = batch.switch_rows
        used = np.flatnonzero(uses.any(axis=1))
        zs, ps, Ds = self.prop.boundary_sensitivity(z, p, U, S, tau, L)
        if used.size:  # (dH1/dz, f1(z)) at every boundary that needs it, in one evaluation
            z_used, p_used = zs[:, used], ps[:, used]
            gradient = num.switching_gradient(z_used.reshape(-1, n), p_used.reshape(-1, n))
            gradient = gradient.reshape(B, used.size, 2 * n)
            h1 = np.sum(p_used * gradient[..., n:], axis=-1)
            g = (gradient[..., None, :] @ Ds[:, used])[..., 0, :]
            use = uses[used].T
            r[:, used] = np.where(use, h1, 0.0)
            J[:, used] = np.where(use[..., None], g, 0.0)
        if k:  # junction conditions at the start of every singular arc (costate form)
            for j in range(N):
                if not S[:, j].any():
                    continue
                rows = slice(base + k * j, base + k * (j + 1))
                entry = S[:, j, None]
                r[:, rows] = np.where(entry, junction(zs[:, j], ps[:, j]), 0.0)
                g = np.einsum("bki,bij->bkj", num.junction_gradient(zs[:, j], ps[:, j]), Ds[:, j])
                J[:, rows] = np.where(entry[..., None], g, 0.0)
        z, p, D = zs[:, N], ps[:, N], Ds[:, N]
        C, F = self.constrained, self.free
        r[:, N + 2 + C] = self.problem.terminal_residual(z)
        J[:, N + 2 + C] = D[:, C]
        if F.size:
            r[:, N + 2 + F] = p[:, F]
            J[:, N + 2 + F] = D[:, n + F]
        return r, J


#: arcs shorter than this fraction of T are tested for removal
SHORT_ARC = 1e-4
#: an arc whose duration halved (a ratio within HALVING of 1/2) at this many accepted steps
#: in a row is held at 0 (:class:`ShrinkingArcs`)
COLLAPSE_HALVINGS = 3
HALVING = 0.1
#: an element whose step fails while its residuals are below FLOOR tolerances stops: that is
#: the round-off of its integration, which no step gets below
FLOOR = 100.0
#: an element stops when its squared residual has not halved for this many iterations
STALL_ITERATIONS = 5
#: iteration limits of the two stages and of the re-solve of shortened sequences
FEASIBILITY_ITERATIONS = 20
SHOOTING_ITERATIONS = 20
MERGE_ITERATIONS = 12


def _levenberg_marquardt(
    residual, x, lower, fixed, iterations, tolerance, bound_set=False, collapse=None
):
    """Batched damped Gauss--Newton on ``x`` (``(B, k)``).

    ``lower`` (``(k,)``) marks entries kept ``>= 0``; ``fixed`` (``(B, k)``)
    entries that do not move.  An element stops once its largest residual is
    below ``tolerance``, when it stalls, or when a step fails with every residual below
    ``FLOOR * tolerance``.  With ``bound_set``, the entries at
    ``0`` whose step points below it are held at ``0`` and the step is solved
    again on the others (an active set renewed at every iteration, so an entry
    leaves the bound when the step points inward); otherwise the step is only
    clipped at the bound.  ``collapse(x, r, idx)``, if given, marks (``(len(idx), k)`` bool)
    entries of the running elements ``idx`` that go to ``0`` and stay there: those elements are
    evaluated there and continue from it.  Returns ``x`` and the largest residual of each element.
    """
    B, k = x.shape
    r, J = residual(x, np.arange(B))
    r, J = np.ascontiguousarray(r, dtype=float), np.ascontiguousarray(J, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    fixed = np.array(fixed, dtype=bool)  # a copy: entries held at 0 join it
    lower = np.ascontiguousarray(lower, dtype=bool)
    cost = (r * r).sum(axis=1)
    mu = np.full(B, 1e-3)
    reference = cost.copy()
    progress = np.zeros(B, dtype=np.int64)
    active = np.ones(B, dtype=bool)
    for it in range(iterations):
        idx = running(r, mu, progress, active, it, tolerance, STALL_ITERATIONS)
        if idx.size == 0:
            break
        if collapse is not None:
            moved = _collapse(residual, collapse(x[idx], r[idx], idx), idx, x, r, J, fixed)
            cost[moved] = (r[moved] * r[moved]).sum(axis=1)
            reference[moved], progress[moved] = cost[moved], it  # a new start
        trial = propose(x, J, r, mu, fixed, lower, idx, bound_set)
        try:
            r_new, J_new = residual(trial, idx)
        except KalmanError:  # a lone member whose arcs cannot be integrated: rejected,
            if idx.size != 1:  # as a failing member of a larger batch is (nan)
                raise
            r_new, J_new = np.full((1, *r.shape[1:]), np.nan), np.full((1, *J.shape[1:]), np.nan)
        before = cost[idx]
        accept(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it)
        # a step that fails within FLOOR * tolerance: the integration's own error is reached
        active[idx[(cost[idx] == before) & (before < (FLOOR * tolerance) ** 2)]] = False
    return x, np.abs(r).max(axis=1)


def _collapse(residual, mask, idx, x, r, J, fixed) -> np.ndarray:
    """Hold the entries ``mask`` of the elements ``idx`` at ``0`` and evaluate those elements
    there; returns their indices."""
    moved = idx[np.flatnonzero(mask.any(axis=1))]
    if moved.size:
        rows = mask[mask.any(axis=1)]
        x[moved] = np.where(rows, 0.0, x[moved])
        fixed[moved] |= rows
        try:
            r[moved], J[moved] = residual(x[moved], moved)
        except KalmanError:  # as a trial of a lone member: it stops (nan)
            if moved.size != 1:
                raise
            r[moved], J[moved] = np.nan, np.nan
    return moved


def time_scale(problem: MinTimeProblem, shooting: Shooting, options: SearchOptions) -> float:
    if options.time_scale is not None:
        return float(options.time_scale)
    if problem.t_max is not None:
        return problem.t_max / 2
    distance = float(np.linalg.norm(problem.terminal_residual(problem.initial_state[None, :])))
    speed = float(np.linalg.norm(shooting.num.drift(problem.initial_state[None, :])[0]))
    return distance / speed if speed > 1e-12 else max(distance, 1.0)


def arc_controls(problem: MinTimeProblem, kinds, singular_value: float) -> list[float]:
    """Control values of the arcs; a state-dependent singular arc (``nan``) takes ``0``.

    That ``0`` is used only where a singular arc in costate form is propagated
    without its costate (reaching the target from the starting points); with
    state feedback the feedback is applied, and in the boundary-value problem
    the costate form ``u_s(z, p)``.
    """
    value = 0.0 if singular_value != singular_value else singular_value
    return [value if k == "singular" else problem.bound(k) for k in kinds]


def batch_of(
    problem: MinTimeProblem,
    sequences,
    members: list[int],
    durations: list[np.ndarray],
    width: int,
    singular_value: float,
    proxies: list[float] | None = None,
) -> Batch:
    """A padded batch: ``members[b]`` indexes ``sequences``, ``durations[b]`` its arcs.

    ``proxies[b]`` is the constant control standing in for the singular arcs
    of member ``b`` where they are in costate form and propagated without a
    costate (:func:`arc_controls`).
    """
    B = len(members)
    rows = {i: None for i in members}  # each sequence's padded row, built once
    for i in rows:
        kinds = sequences[i]
        U_i = np.full(width, problem.u_max)
        U_i[: len(kinds)] = arc_controls(problem, kinds, singular_value)
        S_i = np.zeros(width, dtype=bool)
        S_i[: len(kinds)] = [k == "singular" for k in kinds]
        rows[i] = (U_i, S_i, len(kinds))
    U = np.array([rows[i][0] for i in members]).reshape(B, width)
    S = np.array([rows[i][1] for i in members], dtype=bool).reshape(B, width)
    L = np.array([rows[i][2] for i in members], dtype=int)
    tau = np.zeros((B, width))
    for b, d in enumerate(durations):
        tau[b, : L[b]] = d
    if proxies is not None:  # a member's own stand-in control on its singular arcs
        for b, i in enumerate(members):
            N = L[b]
            U[b, :N] = arc_controls(problem, sequences[i], proxies[b])
    return Batch(np.array(members, dtype=int), U, S, L, tau)


def feasible_durations(shooting: Shooting, batch: Batch) -> tuple[np.ndarray, np.ndarray]:
    """Bring the durations to the target (stage 1); returns durations and a success mask."""
    problem = shooting.problem

    def terminal(x, idx):
        r, J, _ = shooting.terminal(batch.take(idx), x, rough=True)
        return r, J

    N = batch.tau.shape[1]
    tau, miss = _levenberg_marquardt(
        terminal,
        batch.tau.copy(),
        np.ones(N, dtype=bool),
        ~batch.active,
        FEASIBILITY_ITERATIONS,
        1e-11,
        bound_set=True,
    )
    ok = (miss < 1e-9) & np.all(np.isfinite(tau), axis=1)
    if problem.t_max is not None:
        ok &= np.sum(tau, axis=1) <= problem.t_max * (1 + 1e-9)
    return tau, ok


class ShrinkingArcs:
    """The ``collapse`` rule of :func:`_levenberg_marquardt` for the durations of ``batch``
    (the unknowns from ``offset`` on): an arc whose duration halved, to within ``HALVING``,
    at ``COLLAPSE_HALVINGS`` accepted steps in a row goes to ``0``, if ``reducible`` says the
    sequence without it (and its other arcs at ``0``) is searched too.  :attr:`held`
    (``(B, N)`` bool) records the arcs it held.

    Gauss--Newton halves the distance to a root at which the residual is quadratic in the
    unknown: an arc converging to the bound ``0`` where its switching function and its
    derivative both vanish (a bang arc beside a singular arc that starts at once) does that,
    and would take some twenty iterations to get within ``1e-6``.
    """

    def __init__(
        self, batch: Batch, offset: int, reducible: Callable[[int, np.ndarray], bool]
    ) -> None:
        self.batch, self.offset, self.reducible = batch, offset, reducible
        B, N = batch.tau.shape
        self.held = np.zeros((B, N), dtype=bool)
        self._last = np.full((B, N), np.nan)
        self._halvings = np.zeros((B, N), dtype=int)

    def __call__(self, x: np.ndarray, r: np.ndarray, idx: np.ndarray) -> np.ndarray:
        batch = self.batch
        tau = x[:, self.offset :]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = tau / self._last[idx]
        moved = tau != self._last[idx]  # an accepted step (a rejected one leaves tau)
        halved = np.abs(ratio - 0.5) < HALVING
        count = np.where(moved, np.where(halved, self._halvings[idx] + 1, 0), self._halvings[idx])
        self._halvings[idx], self._last[idx] = count, tau
        shrinking = (tau > 0) & (count >= COLLAPSE_HALVINGS) & batch.active[idx]
        mask = np.zeros_like(x, dtype=bool)
        for t in np.flatnonzero(shrinking.any(axis=1) & (batch.L[idx] > 1)):
            L = batch.L[idx[t]]
            drop = shrinking[t, :L] | (tau[t, :L] == 0)
            if not drop.all() and self.reducible(int(batch.sequence[idx[t]]), drop):
                mask[t, self.offset :] = shrinking[t]
                self.held[idx[t]] |= shrinking[t]
        return mask


def extremals(
    shooting: Shooting,
    batch: Batch,
    q0: np.ndarray | None,
    tolerance: float,
    iterations: int = SHOOTING_ITERATIONS,
    reducible: Callable[[int, np.ndarray], bool] | None = None,
):
    """Solve the boundary-value problem from ``batch`` (stages 2 and 3).

    With ``reducible`` (a sequence index and a mask of its arcs -> whether the sequence
    without them is searched), an arc whose duration halves at every step is held at ``0``
    (:class:`ShrinkingArcs`), where the problem is that of the shorter sequence: converging
    to the bound ``tau = 0`` where the residual is quadratic in it, the Gauss--Newton steps
    only halve it; held there, they converge as on the shorter sequence.  Such an element
    counts as converged with its arc of duration ``0``; :func:`merge_short_arcs` then
    re-solves it as the shorter sequence and keeps that only if its final time is the same.

    Returns ``(q, tau, residual, converged)``.
    """
    n = shooting.n
    B, N = batch.tau.shape
    tau = batch.tau
    if q0 is None:
        _, J, M = shooting.terminal(batch, tau)
        # lambda from 1 = J^T lambda on the real arcs, p(T) = C^T lambda, p(0) = Phi(T, 0)^T p(T)
        JJt = np.einsum("bik,bjk->bij", J, J) + 1e-12 * np.eye(J.shape[1])
        ones = batch.active.astype(float)
        lam = np.linalg.solve(JJt, np.einsum("bik,bk->bi", J, ones)[..., None])[..., 0]
        pT = np.zeros((B, n))
        pT[:, shooting.constrained] = lam
        q0 = np.einsum("bji,bj->bi", M, pT)
    x0 = np.concatenate([q0, tau], axis=1)
    lower = np.concatenate([np.zeros(n, dtype=bool), np.ones(N, dtype=bool)])
    fixed = np.concatenate([np.zeros((B, n), dtype=bool), ~batch.active], axis=1)

    def pmp(x, idx):
        return shooting.pmp(batch.take(idx), x[:, :n], x[:, n:])

    collapse = None if reducible is None else ShrinkingArcs(batch, n, reducible)
    x, res = _levenberg_marquardt(pmp, x0, lower, fixed, iterations, tolerance, collapse=collapse)
    q, tau = x[:, :n], x[:, n:]
    T = np.sum(tau, axis=1, keepdims=True)
    held = np.zeros_like(tau, dtype=bool) if collapse is None else collapse.held
    positive = np.all((tau > 1e-9 * T) | ~batch.active | held, axis=1)
    ok = (res < 1e-9) & positive & np.all(np.isfinite(x), axis=1)
    if shooting.problem.t_max is not None:
        ok &= T[:, 0] <= shooting.problem.t_max * (1 + 1e-12)
    return q, tau, res, ok


def length_groups(batch: Batch, short: int) -> list[np.ndarray]:
    """Member indices of ``batch``: those of at most ``short`` arcs, then each longer length apart.

    A seed of many arcs (the bang-bang reading of a transcription's singular
    arc) would otherwise pad every member of the batch to its length.
    """
    groups = [np.flatnonzero(batch.L <= short)]
    groups += [np.flatnonzero(batch.L == L) for L in sorted(set(batch.L[batch.L > short].tolist()))]
    return [g for g in groups if g.size]


def narrowed(batch: Batch, idx: np.ndarray) -> Batch:
    """The members ``idx``, padded only to the longest of them."""
    w = int(batch.L[idx].max())
    return Batch(
        batch.sequence[idx], batch.U[idx, :w], batch.S[idx, :w], batch.L[idx], batch.tau[idx, :w]
    )


def feasible_by_length(
    shooting: Shooting, batch: Batch, short: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`feasible_durations` on each group of :func:`length_groups`, in the order of ``batch``."""
    tau = np.zeros_like(batch.tau)
    ok = np.zeros(batch.tau.shape[0], dtype=bool)
    for idx in length_groups(batch, short):
        t, o = feasible_durations(shooting, narrowed(batch, idx))
        tau[idx, : t.shape[1]], ok[idx] = t, o
    return tau, ok


def extremals_by_length(
    shooting: Shooting,
    batch: Batch,
    short: int,
    tolerance: float,
    reducible: Callable[[int, np.ndarray], bool] | None = None,
):
    """:func:`extremals` (from no costate) on each group of :func:`length_groups`."""
    B, N = batch.tau.shape
    q = np.zeros((B, shooting.n))
    tau = np.zeros((B, N))
    res = np.zeros(B)
    ok = np.zeros(B, dtype=bool)
    for idx in length_groups(batch, short):
        qq, t, r, o = extremals(
            shooting, narrowed(batch, idx), None, tolerance, reducible=reducible
        )
        q[idx], tau[idx, : t.shape[1]], res[idx], ok[idx] = qq, t, r, o
    return q, tau, res, ok


def extremal_keys(sequence: np.ndarray, tau: np.ndarray, lengths: np.ndarray) -> list[tuple]:
    """:func:`~kalman.mintime.indirect.extremal.extremal_key` of every row of a padded ``(B, N)`` batch (``lengths`` real arcs each)."""
    T = np.sum(tau, axis=1, keepdims=True)  # the padded arcs add exact zeros
    fractions = np.round(tau / T, 6).tolist()
    return [
        (int(i), key_time(t), *f[:L])
        for i, t, f, L in zip(sequence.tolist(), T[:, 0].tolist(), fractions, lengths.tolist())
    ]


def sequence_arcs(
    problem: MinTimeProblem, kinds, tau, singular_value: float, costates=None
) -> tuple[Arc, ...]:
    """The arcs of a sequence; ``costates`` (``p`` at each arc start) go to costate-form singular arcs."""
    return tuple(
        Arc(
            k,
            float(d),
            float(singular_value if k == "singular" else problem.bound(k)),
            None if costates is None or k != "singular" else tuple(costates[i]),
        )
        for i, (k, d) in enumerate(zip(kinds, tau))
    )


def arc_start_costates(shooting: Shooting, kinds, tau: np.ndarray, q: np.ndarray):
    """``p`` at the start of every arc of an extremal from ``p(0) = q`` (``None`` without
    singular arcs in costate form)."""
    if shooting.num.singular_costate_feedback is None or "singular" not in kinds:
        return None
    problem = shooting.problem
    z, p = shooting.z0[None, :].copy(), np.asarray(q, dtype=float)[None, :].copy()
    out = []
    for kind, d in zip(kinds, tau):
        out.append(p[0].copy())
        u = np.array([0.0 if kind == "singular" else problem.bound(kind)])
        step = shooting.prop.step(z, p, u, np.array([kind == "singular"]), np.array([d]))
        z, p = step.state, step.costate
    return out


def without_arcs(kinds: tuple[str, ...], tau: np.ndarray, drop: np.ndarray):
    """``kinds`` and durations ``tau`` without the arcs flagged ``drop``, equal neighbours joined."""
    out_k: list[str] = []
    out_d: list[float] = []
    for kind, duration, dropped in zip(kinds, tau, drop):
        if dropped:
            continue
        if out_k and out_k[-1] == kind:
            out_d[-1] += float(duration)
        else:
            out_k.append(kind)
            out_d.append(float(duration))
    return tuple(out_k), np.array(out_d)


def merge_short_arcs(
    shooting: Shooting,
    entries: list[Extremal],
    sequences,
    index_of: dict,
    width: int,
    singular_value: float,
) -> list[Extremal]:
    """Replace extremals with removable short arcs by the extremal of the shorter sequence.

    Arcs shorter than ``SHORT_ARC * T`` are dropped (all of them, else only the
    shortest; equal neighbours merged) and the shorter sequence is solved from
    the extremal's costate and remaining durations; if it converges to the
    same final time (to ``1e-9`` relative) the short arcs were a degenerate
    feature of the longer parameterisation and the shorter extremal replaces it.
    """
    problem = shooting.problem
    for _ in range(width):
        todo = []
        for e, entry in enumerate(entries):
            tau = entry.tau
            T = entry.T
            short = tau < SHORT_ARC * T
            if not np.any(short) or tau.size == 1:
                continue
            options = [short]
            if np.count_nonzero(short) > 1:
                single = np.zeros_like(short)
                single[int(np.argmin(tau))] = True
                options.append(single)
            for mask in options:
                kinds, reduced = without_arcs(sequences[entry.sequence], tau, mask)
                if kinds and kinds in index_of:
                    todo.append((e, index_of[kinds], reduced))
        if not todo:
            return entries
        batch = batch_of(
            problem, sequences, [t[1] for t in todo], [t[2] for t in todo], width, singular_value
        )
        q0 = np.array([entries[e].q for e, _, _ in todo])
        q, tau, res, ok = extremals(shooting, batch, q0, 1e-13, MERGE_ITERATIONS)
        changed = set()
        for j, (e, i, _) in enumerate(todo):
            if e in changed:
                continue
            T_old = entries[e].T
            T_new = float(np.sum(tau[j]))
            if ok[j] and abs(T_new - T_old) <= 1e-9 * T_old:
                entries[e] = entries[e].resolved_as(
                    i, tau[j, : batch.L[j]].copy(), q[j].copy(), float(res[j])
                )
                changed.add(e)
        if not changed:
            return entries
    return entries
