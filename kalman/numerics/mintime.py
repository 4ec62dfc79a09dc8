"""Minimum-time control (``eq:ocp``) by arc sequences, exact shooting and a certificate.

By the maximum principle the optimal control of a single-input
control-affine system is a concatenation of bang arcs at ``u_min``/``u_max``
and singular arcs (``bangarc``).  :func:`solve_min_time` parameterises the
control by an *arc sequence* (e.g. ``("max", "singular", "min")``) and the
arc durations, and for every sequence up to a length:

1. from several seeded starting durations, solves the terminal conditions
   for the durations (damped Gauss--Newton, minimum-norm steps);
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
   their transition matrices (:mod:`kalman.numerics.arcs`);
4. merges the extremals found, certifies them (:func:`kalman.numerics.certificate.certify`)
   in increasing final time, and returns the fastest certified one, with the
   other local extremals as runners-up and a record of the search.

All starts of all sequences run as one NumPy batch (shorter sequences are
padded with empty arcs); extremals with an arc shorter than ``1e-4 T`` are
re-solved without it and merged with the shorter sequence when ``T`` is the
same.  For the swimmer of eq. (2) every arc is propagated in closed form
(:mod:`kalman.analysis.jeffery`): a Figure-3 solve (45 sequences, 270 starts,
certificates) takes a few hundredths of a second.  :func:`solve_family`
solves a parameter sweep with continuation (each member re-searched from the
optima of the others).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import product

import numpy as np

from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.numerics.arcs import (
    ARC_KINDS,
    Arc,
    ArcKind,
    Propagator,
    ShearSwimmerArcs,
    propagator_for,
)
from kalman.numerics.certificate import Certificate, certify
from kalman.numerics.problem import MinTimeProblem
from kalman.numerics.simulate import PiecewiseConstant, Trajectory
from kalman.systems.system import numeric_parameter

__all__ = [
    "Candidate",
    "InfeasibleError",
    "MinTimeProblem",
    "MinTimeSolution",
    "SearchCoverage",
    "SearchOptions",
    "FamilySolution",
    "SequenceCoverage",
    "UncertifiedError",
    "arc_sequences",
    "sample_trajectory",
    "solve_family",
    "solve_min_time",
    "states_at",
]


class InfeasibleError(KalmanError):
    """No arc sequence of the search reaches the target (within ``t_max``)."""


class UncertifiedError(KalmanError):
    """Extremals reach the target, but none passes the Pontryagin certificate."""


# ---------------------------------------------------------------------------
# the problem
# ---------------------------------------------------------------------------


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SearchOptions:
    """How :func:`solve_min_time` searches.

    Attributes
    ----------
    max_arcs : int, optional
        Longest arc sequence enumerated; by default two more than the number
        of terminal conditions.
    starts : int, optional
        Seeded starting points per sequence; by default 6 for up to two
        terminal conditions and 30 for more (problems with several local
        optima are better solved as a family, :func:`solve_family`).
    seed : int
        Seed of the starting points (the search is deterministic).
    time_scale : float, optional
        Typical final time used to spread the starts; by default the distance
        to the target over the drift speed at ``z(0)`` (or ``t_max/2``).
    singular_arcs : bool
        Whether sequences may contain singular arcs.
    runners_up : int
        How many other extremals to certify and report.
    samples_per_arc : int
        Samples per arc in the certificate.
    independent_check : bool
        Certificates also re-integrate the control with DOP853.
    seeds : tuple of tuple of Arc
        Extra starting points (e.g. the optima of neighbouring problems, for
        continuation); their sequences are searched even when longer than
        ``max_arcs``.
    """

    max_arcs: int | None = None
    starts: int | None = None
    seed: int = 0
    time_scale: float | None = None
    singular_arcs: bool = True
    runners_up: int = 6
    samples_per_arc: int = 48
    independent_check: bool = False
    seeds: tuple[tuple[Arc, ...], ...] = ()

    def __post_init__(self) -> None:
        for name in ("max_arcs", "runners_up", "samples_per_arc"):
            value = getattr(self, name)
            if value is None and name == "max_arcs":
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"{name}: must be a positive integer, got {value!r}")
        starts = self.starts
        if starts is not None and (
            isinstance(starts, bool) or not isinstance(starts, int) or starts < 0
        ):
            raise ParameterError(f"starts: must be a non-negative integer, got {starts!r}")
        seeds = tuple(tuple(s) for s in self.seeds)
        for s in seeds:
            if not s or not all(isinstance(a, Arc) for a in s):
                raise ParameterError("seeds: each seed must be a non-empty sequence of Arc")
            if any(a.kind == b.kind for a, b in zip(s, s[1:])):
                raise ParameterError("seeds: neighbouring arcs of a seed must differ in kind")
        if starts == 0 and not seeds:
            raise ParameterError("starts: must be positive when no seeds are given")
        object.__setattr__(self, "seeds", seeds)
        if self.time_scale is not None and not numeric_parameter("time_scale", self.time_scale) > 0:
            raise ParameterError(f"time_scale: must be positive, got {self.time_scale!r}")

    def resolved(self, problem: MinTimeProblem) -> SearchOptions:
        """These options with the defaults of ``max_arcs`` and ``starts`` filled in for ``problem``."""
        m = len(problem.target)
        return dataclasses.replace(
            self,
            max_arcs=m + 2 if self.max_arcs is None else self.max_arcs,
            starts=(6 if m <= 2 else 30) if self.starts is None else self.starts,
        )


@dataclass(frozen=True)
class Candidate:
    """An extremal found by the search.

    Attributes
    ----------
    kinds : tuple of str
        The arc sequence.
    arcs : tuple of Arc
    T : float
        Final time.
    residual : float
        Largest residual of the Pontryagin boundary-value problem at convergence.
    starts : int
        How many starts converged to it.
    certificate : Certificate or None
        ``None`` when it was not certified (beyond the reported runners-up).
    """

    kinds: tuple[str, ...]
    arcs: tuple[Arc, ...]
    T: float
    residual: float
    starts: int
    certificate: Certificate | None = None

    @property
    def passed(self) -> bool | None:
        """The certificate's verdict (``None`` if not certified)."""
        return None if self.certificate is None else self.certificate.passed


@dataclass(frozen=True)
class SequenceCoverage:
    """What the search did with one arc sequence.

    Attributes
    ----------
    kinds : tuple of str
    starts : int
        Starting points tried.
    feasible : int
        Starts whose durations were brought to the target.
    extremals : int
        Starts that converged to a solution of the boundary-value problem with
        positive durations.
    distinct : int
        Distinct extremals among them.
    best_T : float or None
        Shortest final time among them.
    """

    kinds: tuple[str, ...]
    starts: int
    feasible: int
    extremals: int
    distinct: int
    best_T: float | None


@dataclass(frozen=True)
class SearchCoverage:
    """The record of a search.

    Attributes
    ----------
    max_arcs, starts_per_sequence : int
    sequences : tuple of SequenceCoverage
        Every sequence enumerated, in order.
    attempts, feasible, extremals, distinct, certified : int
        Totals: starts, starts reaching the target, converged extremals,
        distinct extremals, distinct extremals passing the certificate
        (among those certified).
    singular_arcs : str
        Whether and with which control singular arcs were searched.
    propagation : str
        "closed form" (eq. (2)) or "integrated".
    time_scale : float
        The time scale of the starts.
    """

    max_arcs: int
    starts_per_sequence: int
    sequences: tuple[SequenceCoverage, ...]
    attempts: int
    feasible: int
    extremals: int
    distinct: int
    certified: int
    singular_arcs: str
    propagation: str
    time_scale: float
    seeds: int = 0

    def summary(self) -> str:
        """One line describing the search."""
        return (
            f"{len(self.sequences)} arc sequences of length <= {self.max_arcs}, "
            f"{self.starts_per_sequence} starts each and {self.seeds} seeds "
            f"({self.attempts} starts): "
            f"{self.feasible} reached the target, {self.extremals} converged to extremals, "
            f"{self.distinct} distinct, {self.certified} certified; {self.singular_arcs}; "
            f"{self.propagation} arcs"
        )


@dataclass(frozen=True)
class MinTimeSolution:
    """The certified minimum-time control among the sequences searched.

    Attributes
    ----------
    problem : MinTimeProblem
    T : float
        The minimal time.
    arcs : tuple of Arc
    final_state : dict
        ``z(T)`` by state name.
    certificate : Certificate
        Passed.
    runners_up : tuple of Candidate
        Other extremals (slower, or failing the certificate), by final time.
    coverage : SearchCoverage
    costate_initial : numpy.ndarray
        ``p(0)`` from the shooting (normal scaling ``p0 = -1``).
    wall_time : float
        Seconds spent (search and certificates); not deterministic.
    """

    problem: MinTimeProblem
    T: float
    arcs: tuple[Arc, ...]
    final_state: dict[str, float]
    certificate: Certificate
    runners_up: tuple[Candidate, ...]
    coverage: SearchCoverage
    costate_initial: np.ndarray
    wall_time: float = field(default=0.0, compare=False)

    @property
    def kinds(self) -> tuple[str, ...]:
        """The arc sequence."""
        return tuple(a.kind for a in self.arcs)

    @property
    def switching_times(self) -> tuple[float, ...]:
        """The times where the control changes, ``0 < t_1 < ... < T``."""
        return tuple(float(t) for t in np.cumsum([a.duration for a in self.arcs])[:-1])

    @property
    def control(self) -> PiecewiseConstant:
        """The optimal control on ``[0, T]`` as a :class:`~kalman.numerics.simulate.PiecewiseConstant`."""
        if any(not math.isfinite(a.control) for a in self.arcs):
            raise ModelError("control: a singular arc has a state-dependent control")
        breaks = (0.0, *self.switching_times, self.T)
        return PiecewiseConstant(breaks, tuple(a.control for a in self.arcs))

    def trajectory(self, samples_per_arc: int = 64) -> Trajectory:
        """The optimal trajectory, sampled on every arc (closed form for eq. (2))."""
        return sample_trajectory(self.problem, self.arcs, samples_per_arc)


def sample_trajectory(
    problem: MinTimeProblem, arcs: Sequence[Arc], samples_per_arc: int = 64
) -> Trajectory:
    """The trajectory of ``problem.system`` under ``arcs`` from ``problem.initial``.

    Each arc is sampled at ``samples_per_arc`` times from its start (its end is
    the next arc's start; the final time is added).  The parameters of
    ``problem`` are used, so a policy can be applied to another swimmer by
    building a problem with other parameters.
    """
    if samples_per_arc < 2:
        raise ParameterError(f"samples_per_arc: must be >= 2, got {samples_per_arc!r}")
    prop = propagator_for(problem.system, problem.parameters)
    U = np.array([a.control for a in arcs], dtype=float)
    S = np.array([a.kind == "singular" for a in arcs])
    tau = np.array([a.duration for a in arcs])
    z = [problem.initial_state]
    for i in range(len(arcs)):
        z1, _, _ = prop.state_step(z[-1][None, :], U[i : i + 1], S[i : i + 1], tau[i : i + 1])
        z.append(z1[0])
    fractions = np.linspace(0.0, 1.0, samples_per_arc + 1)[:-1]
    local = tau[:, None] * fractions
    states = prop.states(np.array(z[:-1]), U, S, local)
    starts = np.concatenate([[0.0], np.cumsum(tau)[:-1]])
    times = (starts[:, None] + local).reshape(-1)
    states = states.reshape(-1, len(z[0]))
    return Trajectory(
        t=np.append(times, float(np.sum(tau))),
        z=np.vstack([states, z[-1][None, :]]),
        states=problem.state_names,
        restarts=tuple(float(s) for s in starts[1:]),
    )


# ---------------------------------------------------------------------------
# the search
# ---------------------------------------------------------------------------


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
class _Batch:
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

    def take(self, idx: np.ndarray) -> _Batch:
        """The sub-batch ``idx``."""
        return _Batch(self.sequence[idx], self.U[idx], self.S[idx], self.L[idx], self.tau[idx])


class _Shooting:
    """The residuals and exact Jacobians of the search, for one problem."""

    def __init__(self, problem: MinTimeProblem, prop: Propagator) -> None:
        self.problem = problem
        self.prop = prop
        self.num = prop.numerics
        self.n = problem.system.dimension
        self.z0 = problem.initial_state
        self.constrained = np.array(problem.constrained_indices)
        self.free = np.array(problem.free_indices, dtype=int)

    # -- terminal conditions in the durations ------------------------------------------
    def terminal(self, batch: _Batch, tau: np.ndarray, rough: bool = False):
        """``r = C z(T) - target`` and ``dr/dtau``, shapes ``(B, m)``, ``(B, m, N)``; ``Phi(T, 0)``.

        ``rough`` integrates at the looser tolerance of starting points
        (:meth:`kalman.numerics.arcs.Propagator.rough_state_step`).
        """
        B, N = tau.shape
        z = np.broadcast_to(self.z0, (B, self.n)).copy()
        Phis, rates = [], []
        step = self.prop.rough_state_step if rough else self.prop.state_step
        for j in range(N):
            z, Phi, f = step(z, batch.U[:, j], batch.S[:, j], tau[:, j])
            Phis.append(Phi)
            rates.append(f)
        r = self.problem.terminal_residual(z)
        C = self.constrained
        M = np.broadcast_to(np.eye(self.n), (B, self.n, self.n)).copy()
        J = np.empty((B, C.size, N))
        active = batch.active
        for j in range(N - 1, -1, -1):
            J[:, :, j] = np.einsum("bij,bj->bi", M, rates[j])[:, C] * active[:, j, None]
            M = M @ Phis[j]
        return r, J, M

    # -- the Pontryagin boundary-value problem ------------------------------------------
    def pmp(self, batch: _Batch, q: np.ndarray, tau: np.ndarray):
        """Residuals and Jacobian in ``(p(0), tau)``, shapes ``(B, R)``, ``(B, R, n + N)``.

        Rows: ``H1`` at the arc boundaries ``0..N`` (where required), ``H(0) - 1``,
        then per state the terminal condition or ``p_k(T)``.
        """
        B, N = tau.shape
        n = self.n
        nv = n + N
        num = self.num
        U, S, L = batch.U, batch.S, batch.L
        active = batch.active
        last_singular = S[np.arange(B), np.maximum(L - 1, 0)]
        z = np.broadcast_to(self.z0, (B, n)).copy()
        p = q.copy()
        D = np.zeros((B, 2 * n, nv))
        D[:, n:, :n] = np.eye(n)
        R = (N + 1) + 1 + n
        r = np.zeros((B, R))
        J = np.zeros((B, R, nv))
        first_u = self.prop.arc_controls(z[:, None, :], U[:, 0], S[:, 0])[:, 0]
        r[:, N + 1] = num.hamiltonian(z, p, first_u) - 1.0
        J[:, N + 1] = np.einsum("bi,bij->bj", num.hamiltonian_gradient(z, p, first_u), D)
        # where H1 = 0 is required: interior switches, and the ends of singular arcs
        j_ = np.arange(N + 1)[:, None]
        uses = ((j_ > 0) & (j_ < L)) | ((j_ == 0) & S[:, 0]) | ((j_ == L) & last_singular)
        any_use = uses.any(axis=1).tolist()
        for j in range(N + 1):
            use = uses[j]
            if any_use[j]:
                gradient = num.switching_gradient(z, p)  # (dH1/dz, f1(z))
                h1 = np.einsum("bi,bi->b", p, gradient[:, n:])
                g = np.einsum("bi,bij->bj", gradient, D)
                r[:, j] = np.where(use, h1, 0.0)
                J[:, j] = np.where(use[:, None], g, 0.0)
            if j == N:
                break
            step = self.prop.step(z, p, U[:, j], S[:, j], tau[:, j])
            D = step.jacobian @ D
            D[:, :, n + j] += step.rate * active[:, j, None]
            z, p = step.state, step.costate
        C, F = self.constrained, self.free
        r[:, N + 2 + C] = self.problem.terminal_residual(z)
        J[:, N + 2 + C] = D[:, C]
        if F.size:
            r[:, N + 2 + F] = p[:, F]
            J[:, N + 2 + F] = D[:, n + F]
        return r, J


#: an element stops when its squared residual has not halved for this many iterations
STALL_ITERATIONS = 5
#: iteration limits of the two stages and of the re-solve of shortened sequences
FEASIBILITY_ITERATIONS = 20
SHOOTING_ITERATIONS = 20
MERGE_ITERATIONS = 12


def _levenberg_marquardt(residual, x, lower, fixed, iterations, tolerance):
    """Batched damped Gauss--Newton on ``x`` (``(B, k)``).

    ``lower`` (``(k,)``) marks entries kept ``>= 0``; ``fixed`` (``(B, k)``)
    entries that do not move.  An element stops once its largest residual is
    below ``tolerance``, or when it stalls.  Returns ``x`` and the largest
    residual of each element.
    """
    B, k = x.shape
    r, J = residual(x, np.arange(B))
    cost = (r * r).sum(axis=1)
    mu = np.full(B, 1e-3)
    reference = cost.copy()
    progress = np.zeros(B, dtype=int)
    active = np.ones(B, dtype=bool)
    eye = np.eye(k)
    for it in range(iterations):
        active &= (np.abs(r).max(axis=1) > tolerance) & (mu < 1e8)
        active &= it - progress <= STALL_ITERATIONS
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        Ja, ra = J[idx], r[idx]
        A = np.einsum("bri,brj->bij", Ja, Ja)
        g = np.einsum("bri,br->bi", Ja, ra)
        diag = np.einsum("bii->bi", A)
        damp = mu[idx, None] * diag + 1e-12 * (1 + np.max(diag, axis=1, keepdims=True))
        step = -np.linalg.solve(A + damp[:, :, None] * eye, g[..., None])[..., 0]
        step[fixed[idx]] = 0.0
        trial = x[idx] + step
        trial[:, lower] = np.maximum(trial[:, lower], 0.0)
        r_new, J_new = residual(trial, idx)
        cost_new = (r_new * r_new).sum(axis=1)
        good = np.isfinite(cost_new) & (cost_new < cost[idx])
        chosen = idx[good]
        x[chosen] = trial[good]
        r[chosen], J[chosen], cost[chosen] = r_new[good], J_new[good], cost_new[good]
        mu[chosen] = np.maximum(mu[chosen] / 5, 1e-12)
        mu[idx[~good]] *= 6
        better = chosen[cost[chosen] < 0.5 * reference[chosen]]
        reference[better] = cost[better]
        progress[better] = it + 1
    return x, np.abs(r).max(axis=1)


def _time_scale(problem: MinTimeProblem, shooting: _Shooting, options: SearchOptions) -> float:
    if options.time_scale is not None:
        return float(options.time_scale)
    if problem.t_max is not None:
        return problem.t_max / 2
    distance = float(np.linalg.norm(problem.terminal_residual(problem.initial_state[None, :])))
    speed = float(np.linalg.norm(shooting.num.drift(problem.initial_state[None, :])[0]))
    return distance / speed if speed > 1e-12 else max(distance, 1.0)


def _controls_of(problem: MinTimeProblem, kinds, singular_value: float) -> list[float]:
    return [singular_value if k == "singular" else problem.bound(k) for k in kinds]


def _batch_of(
    problem: MinTimeProblem,
    sequences,
    members: list[int],
    durations: list[np.ndarray],
    width: int,
    singular_value: float,
) -> _Batch:
    """A padded batch: ``members[b]`` indexes ``sequences``, ``durations[b]`` its arcs."""
    B = len(members)
    U = np.full((B, width), problem.u_max)
    S = np.zeros((B, width), dtype=bool)
    tau = np.zeros((B, width))
    L = np.zeros(B, dtype=int)
    for b, (i, d) in enumerate(zip(members, durations)):
        kinds = sequences[i]
        N = len(kinds)
        U[b, :N] = _controls_of(problem, kinds, singular_value)
        S[b, :N] = [k == "singular" for k in kinds]
        tau[b, :N] = d
        L[b] = N
    return _Batch(np.array(members, dtype=int), U, S, L, tau)


def _feasible(shooting: _Shooting, batch: _Batch) -> tuple[np.ndarray, np.ndarray]:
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
    )
    ok = (miss < 1e-9) & np.all(np.isfinite(tau), axis=1)
    if problem.t_max is not None:
        ok &= np.sum(tau, axis=1) <= problem.t_max * (1 + 1e-9)
    return tau, ok


def _extremals(
    shooting: _Shooting,
    batch: _Batch,
    q0: np.ndarray | None,
    tolerance: float,
    iterations: int = SHOOTING_ITERATIONS,
):
    """Solve the boundary-value problem from ``batch`` (stages 2 and 3).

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

    x, res = _levenberg_marquardt(pmp, x0, lower, fixed, iterations, tolerance)
    q, tau = x[:, :n], x[:, n:]
    T = np.sum(tau, axis=1, keepdims=True)
    positive = np.all((tau > 1e-9 * T) | ~batch.active, axis=1)
    ok = (res < 1e-9) & positive & np.all(np.isfinite(x), axis=1)
    if shooting.problem.t_max is not None:
        ok &= T[:, 0] <= shooting.problem.t_max * (1 + 1e-12)
    return q, tau, res, ok


def _key(sequence: int, tau: np.ndarray) -> tuple:
    T = float(np.sum(tau))
    return (sequence, *np.round(tau / T, 6))


#: arcs shorter than this fraction of T are tested for removal
SHORT_ARC = 1e-4


def _arcs(problem: MinTimeProblem, kinds, tau, singular_value: float) -> tuple[Arc, ...]:
    return tuple(
        Arc(k, float(d), float(singular_value if k == "singular" else problem.bound(k)))
        for k, d in zip(kinds, tau)
    )


def _without_short_arcs(kinds: tuple[str, ...], tau: np.ndarray, short: np.ndarray):
    """``kinds`` without the arcs flagged ``short``, equal neighbours merged."""
    out_k: list[str] = []
    out_d: list[float] = []
    for kind, dur, drop in zip(kinds, tau, short):
        if drop:
            continue
        if out_k and out_k[-1] == kind:
            out_d[-1] += dur
        else:
            out_k.append(kind)
            out_d.append(float(dur))
    return tuple(out_k), np.array(out_d)


def _merge_short_arcs(shooting, entries, sequences, index_of, width, singular_value):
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
            tau = entry["tau"]
            T = float(np.sum(tau))
            short = tau < SHORT_ARC * T
            if not np.any(short) or tau.size == 1:
                continue
            options = [short]
            if np.count_nonzero(short) > 1:
                single = np.zeros_like(short)
                single[int(np.argmin(tau))] = True
                options.append(single)
            for mask in options:
                kinds, reduced = _without_short_arcs(sequences[entry["sequence"]], tau, mask)
                if kinds and kinds in index_of:
                    todo.append((e, index_of[kinds], reduced))
        if not todo:
            return entries
        batch = _batch_of(
            problem, sequences, [t[1] for t in todo], [t[2] for t in todo], width, singular_value
        )
        q0 = np.array([entries[e]["q"] for e, _, _ in todo])
        q, tau, res, ok = _extremals(shooting, batch, q0, 1e-13, MERGE_ITERATIONS)
        changed = set()
        for j, (e, i, _) in enumerate(todo):
            if e in changed:
                continue
            T_old = float(np.sum(entries[e]["tau"]))
            T_new = float(np.sum(tau[j]))
            if ok[j] and abs(T_new - T_old) <= 1e-9 * T_old:
                entries[e] = {
                    "sequence": i,
                    "tau": tau[j, : batch.L[j]].copy(),
                    "q": q[j].copy(),
                    "residual": float(res[j]),
                    "starts": entries[e]["starts"],
                }
                changed.add(e)
        if not changed:
            return entries
    return entries


def solve_min_time(
    problem: MinTimeProblem, options: SearchOptions | None = None
) -> MinTimeSolution:
    """Solve ``eq:ocp`` over the bang/singular arc sequences (``bangarc``) up to a length.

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
        No sequence reaches the target (within ``t_max``).
    UncertifiedError
        Extremals were found but none passes the certificate.
    """
    if not isinstance(problem, MinTimeProblem):
        raise ParameterError(f"problem: must be a MinTimeProblem, got {type(problem).__name__}")
    options = (SearchOptions() if options is None else options).resolved(problem)
    started = time.perf_counter()
    prop = propagator_for(problem.system, problem.parameters)
    shooting = _Shooting(problem, prop)
    num = prop.numerics
    allow_singular = options.singular_arcs and num.singular_feedback is not None
    sequences = arc_sequences(options.max_arcs, allow_singular)
    for s in options.seeds:
        kinds = tuple(a.kind for a in s)
        if "singular" in kinds and not allow_singular:
            raise ParameterError(f"seeds: singular arcs are not searched for {problem.system.name}")
        if kinds not in sequences:
            sequences = (*sequences, kinds)
    index_of = {s: i for i, s in enumerate(sequences)}
    scale = _time_scale(problem, shooting, options)
    rng = np.random.default_rng(options.seed)
    singular_value = num.singular_value if num.singular_value is not None else math.nan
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
    for s in options.seeds:
        members.append(index_of[tuple(a.kind for a in s)])
        durations.append(np.array([a.duration for a in s]))
    width = max(len(s) for s in sequences)
    batch = _batch_of(problem, sequences, members, durations, width, singular_value)
    per_sequence = {i: [0, 0, 0] for i in range(len(sequences))}
    for i in members:
        per_sequence[i][0] += 1
    # stage 1: reach the target; equal feasible points are solved once
    tau, feasible = _feasible(shooting, batch)
    weight: dict[tuple, list[int]] = {}
    for b in np.flatnonzero(feasible):
        i = int(batch.sequence[b])
        per_sequence[i][1] += 1
        weight.setdefault(_key(i, tau[b, : batch.L[b]]), []).append(int(b))
    entries = []
    if weight:
        reps = np.array([group[0] for group in weight.values()])
        counts = [len(group) for group in weight.values()]
        sub = batch.take(reps)
        sub.tau = tau[reps]
        q, tau_x, res, ok = _extremals(shooting, sub, None, 1e-13)
        for j in np.flatnonzero(ok):
            i = int(sub.sequence[j])
            per_sequence[i][2] += counts[j]
            entries.append(
                {
                    "sequence": i,
                    "tau": tau_x[j, : sub.L[j]].copy(),
                    "q": q[j].copy(),
                    "residual": float(res[j]),
                    "starts": counts[j],
                }
            )
    entries = _merge_short_arcs(shooting, entries, sequences, index_of, width, singular_value)
    found: dict[tuple, dict] = {}
    for entry in entries:
        key = _key(entry["sequence"], entry["tau"])
        if key in found:
            found[key]["starts"] += entry["starts"]
            if entry["residual"] < found[key]["residual"]:
                found[key].update({k: entry[k] for k in ("tau", "q", "residual")})
        else:
            found[key] = dict(entry)
    ordered = sorted(found.values(), key=lambda e: (float(np.sum(e["tau"])), e["sequence"]))
    candidates = []
    best = None
    certified = 0
    for entry in ordered:
        kinds = sequences[entry["sequence"]]
        arcs = _arcs(problem, kinds, entry["tau"], singular_value)
        T = float(sum(a.duration for a in arcs))
        need = best is None or len(candidates) < options.runners_up
        cert = (
            certify(
                problem,
                arcs,
                samples_per_arc=options.samples_per_arc,
                independent=options.independent_check,
            )
            if need
            else None
        )
        if cert is not None and cert.passed:
            certified += 1
        candidate = Candidate(kinds, arcs, T, entry["residual"], entry["starts"], cert)
        if best is None and cert is not None and cert.passed:
            best = (candidate, entry)
        else:
            candidates.append(candidate)
    distinct_per = {}
    best_per = {}
    for entry in found.values():
        i = entry["sequence"]
        distinct_per[i] = distinct_per.get(i, 0) + 1
        T = float(np.sum(entry["tau"]))
        best_per[i] = min(best_per.get(i, math.inf), T)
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
        singular_arcs=num.singular_note if allow_singular else "no singular arcs searched",
        propagation="closed form" if isinstance(prop, ShearSwimmerArcs) else "integrated",
        time_scale=scale,
        seeds=len(options.seeds),
    )
    if best is None:
        if not found:
            limit = "" if problem.t_max is None else f" within t_max = {problem.t_max:g}"
            raise InfeasibleError(
                f"target: no arc sequence of length <= {options.max_arcs} reaches it{limit}"
            )
        first = candidates[0]
        failed = ", ".join(c.name for c in first.certificate.failed()) if first.certificate else ""
        raise UncertifiedError(
            f"target: {len(found)} extremals found, none passes the certificate "
            f"(fastest T = {first.T:.12g} fails: {failed})"
        )
    winner, entry = best
    trajectory_end = sample_trajectory(problem, winner.arcs, 2).final()
    return MinTimeSolution(
        problem=problem,
        T=winner.T,
        arcs=winner.arcs,
        final_state=dict(zip(problem.state_names, (float(v) for v in trajectory_end))),
        certificate=winner.certificate,
        runners_up=tuple(candidates[: options.runners_up]),
        coverage=coverage,
        costate_initial=entry["q"],
        wall_time=time.perf_counter() - started,
    )


# ---------------------------------------------------------------------------
# families of problems: continuation by seeding
# ---------------------------------------------------------------------------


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
            seeded = dataclasses.replace(options.resolved(problem), starts=0, seeds=seeds)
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


def states_at(problem: MinTimeProblem, arcs: Sequence[Arc], times: np.ndarray) -> np.ndarray:
    """States of ``problem.system`` under ``arcs`` from ``problem.initial`` at ``times``.

    ``times`` lie in ``[0, T]``; each is propagated from the start of its arc
    (closed form for eq. (2), else integrated one time at a time).
    """
    times = np.asarray(times, dtype=float)
    prop = propagator_for(problem.system, problem.parameters)
    U = np.array([a.control for a in arcs], dtype=float)
    S = np.array([a.kind == "singular" for a in arcs])
    tau = np.array([a.duration for a in arcs])
    ends = np.cumsum(tau)
    if np.any(times < 0) or np.any(times > ends[-1] * (1 + 1e-12)):
        raise ParameterError("times: must lie in [0, T]")
    starts = ends - tau
    z = [problem.initial_state]
    for i in range(len(arcs)):
        z1, _, _ = prop.state_step(z[-1][None, :], U[i : i + 1], S[i : i + 1], tau[i : i + 1])
        z.append(z1[0])
    arc = np.minimum(np.searchsorted(ends, times, side="right"), len(arcs) - 1)
    local = np.clip(times - starts[arc], 0.0, tau[arc])
    z_start = np.array(z[:-1])[arc]
    if isinstance(prop, ShearSwimmerArcs):
        return prop.states(z_start, U[arc], S[arc], local[:, None])[:, 0, :]
    out = np.empty((times.size, len(z[0])))
    for k in range(times.size):
        if local[k] == 0.0:
            out[k] = z_start[k]
        else:
            out[k] = prop.states(
                z_start[k : k + 1],
                U[arc[k] : arc[k] + 1],
                S[arc[k] : arc[k] + 1],
                local[k : k + 1, None],
            )[0, -1]
    return out
