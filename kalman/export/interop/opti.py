"""Direct transcription of the minimum-time problem with CasADi + IPOPT.

This is the baseline the paper itself used (CasADi, Andersson et al. 2019): the
free final time ``T`` becomes a decision variable, time is scaled to
``s = t / T`` in ``[0, 1]``, the control is constant on ``N`` equal intervals and
bounded by ``[u_min, u_max]``, and the dynamics are imposed either by RK4
multiple shooting or by direct collocation.  The field is taken from the
:class:`~kalman.systems.system.ControlSystem` and converted from SymPy to CasADi ``SX``
symbolically (:func:`kalman.export.interop.casadi.to_casadi`), so nothing here is specific
to the swimmer.  :func:`min_time_opti` gives the same problem as a ready
``casadi.Opti``, for users who change it and solve their own variant.

``problem`` is any object with the attributes of
:class:`kalman.mintime.problem.MinTimeProblem`: ``system``, ``u_min``, ``u_max``,
``initial`` (a value for every state), ``target`` (values for a subset of the
states), ``parameters``, ``t_max`` (``None`` for no bound) and, optionally,
``periodic`` (names of angle-like states whose target is met modulo ``2 pi``).

Requires the optional extra ``casadi``; importing this module
without it raises :class:`ImportError`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, Protocol

import casadi as ca
import numpy as np

from kalman.errors import ModelError, ParameterError
from kalman.export.interop.casadi import casadi_field
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "IPOPT_OPTIONS",
    "DirectResult",
    "Guess",
    "MinTimeOpti",
    "Scheme",
    "OptiTranscription",
    "cold_starts",
    "direct_min_time",
    "min_time_opti",
    "straight_line_time",
    "transcribe",
]

Scheme = Literal["multiple_shooting", "collocation"]
SCHEMES: tuple[str, ...] = ("multiple_shooting", "collocation")

#: IPOPT settings used for every solve (fixed, so timings and verdicts are comparable).
IPOPT_OPTIONS: Mapping[str, object] = {
    "tol": 1e-10,
    "constr_viol_tol": 1e-10,
    "acceptable_iter": 0,  # no early "solved to acceptable level" exit
    "max_iter": 3000,
    "print_level": 0,
    "sb": "yes",
}


class MinTimeLike(Protocol):
    """The attributes of :class:`kalman.mintime.problem.MinTimeProblem` read here."""

    system: ControlSystem
    u_min: float
    u_max: float
    initial: Mapping[str, float]
    target: Mapping[str, float]
    parameters: Mapping[str, float]
    t_max: float | None


@dataclass(frozen=True)
class Guess:
    """A cold start: the constant control ``u`` on ``[0, T]`` and the final time ``T``."""

    u: float
    T: float


@dataclass(frozen=True)
class DirectResult:
    """One IPOPT solve of a transcription.

    Attributes
    ----------
    T : float
        The final time found.
    u : numpy.ndarray
        Shape ``(N,)``: the control on ``[k T / N, (k + 1) T / N)``.
    states : numpy.ndarray
        Shape ``(N + 1, n)``: the state at ``t_k = k T / N``, columns in the
        order of ``system.states``.
    success : bool
        IPOPT reported ``Solve_Succeeded`` and the constraints hold to ``1e-8``.
    status : str
        IPOPT's return status.
    wall_seconds : float
        Wall time of the IPOPT call alone.
    iterations : int
        IPOPT iterations.
    build_seconds : float
        Wall time spent building the NLP and the solver (shared by every
        solve of one :class:`OptiTranscription`).
    constraint_violation : float
        Largest absolute constraint residual at the returned point.
    scheme : str
        ``"multiple_shooting"`` or ``"collocation"``.
    N : int
        Number of control intervals.
    guess : Guess
        The cold start used.
    """

    T: float
    u: np.ndarray
    states: np.ndarray
    success: bool
    status: str
    wall_seconds: float
    iterations: int
    build_seconds: float
    constraint_violation: float
    scheme: str
    N: int
    guess: Guess


def straight_line_time(problem: MinTimeLike) -> float:
    """Cold-start ``T``: the distance from ``initial`` to ``target`` at unit speed.

    The distance is Euclidean over the targeted, non-periodic states; ``1.0``
    when it vanishes (e.g. only a heading is prescribed).
    """
    periodic = set(getattr(problem, "periodic", ())) | set(getattr(problem, "angle_periods", {}))
    missing = sorted(set(problem.target) - set(problem.initial))
    if missing:
        raise ModelError(f"initial: needs a value for every targeted state, missing {missing}")
    gaps = [
        numeric_parameter(f"target[{name!r}]", value)
        - numeric_parameter(name, problem.initial[name])
        for name, value in problem.target.items()
        if name not in periodic
    ]
    distance = math.hypot(*gaps) if gaps else 0.0
    return distance if distance > 0 else 1.0


def cold_starts(problem: MinTimeLike, count: int = 6) -> tuple[Guess, ...]:
    """``count`` constant-control cold starts spread evenly over ``[u_min, u_max]``.

    For ``[-1, 1]`` and ``count = 6`` the controls are ``-1, -0.6, -0.2, 0.2,
    0.6, 1``; every start uses :func:`straight_line_time` as ``T``.
    """
    if count < 1:
        raise ParameterError(f"count: must be a positive integer, got {count!r}")
    lo, hi = _bounds(problem)
    T = straight_line_time(problem)
    if count == 1:
        return (Guess(u=(lo + hi) / 2, T=T),)
    return tuple(Guess(u=float(v), T=T) for v in np.linspace(lo, hi, count))


def _bounds(problem: MinTimeLike) -> tuple[float, float]:
    lo = numeric_parameter("u_min", problem.u_min)
    hi = numeric_parameter("u_max", problem.u_max)
    if not lo < hi:
        raise ParameterError(f"u_min, u_max: need u_min < u_max, got {lo} and {hi}")
    return lo, hi


@dataclass(frozen=True)
class Specification:
    """The validated numbers of a problem, shared by :func:`transcribe` and :func:`min_time_opti`."""

    u_min: float
    u_max: float
    z0: np.ndarray
    terminal: tuple[tuple[int, float, float], ...]  # (state index, value, period or 0)
    t_max: float | None
    field: ca.Function


def specification(problem: MinTimeLike) -> Specification:
    """The validated bounds, start, terminal conditions, time limit and CasADi field of ``problem``.

    Raises
    ------
    ModelError, ParameterError
        If the system has more than one control, a state has no initial value, no state is
        prescribed at the end, or a number is not finite.
    """
    system = problem.system
    if len(system.controls) != 1:
        raise ModelError(f"system: needs exactly one control, got {len(system.controls)}")
    lo, hi = _bounds(problem)
    names = [s.name for s in system.states]
    missing = [s for s in names if s not in problem.initial]
    if missing:
        raise ModelError(f"initial: needs a value for every state, missing {missing}")
    z0 = np.array([numeric_parameter(f"initial[{s!r}]", problem.initial[s]) for s in names])
    targets = list(problem.target.items())
    if not targets:
        raise ModelError("target: must prescribe at least one state")
    target_index = system.state_indices([name for name, _ in targets])
    periodic = set(getattr(problem, "periodic", ()))
    periods = getattr(problem, "angle_periods", {})
    terminal = tuple(
        (
            i,
            numeric_parameter(f"target[{name!r}]", v),
            periods.get(name, 2 * math.pi * (name in periodic)),
        )
        for i, (name, v) in zip(target_index, targets)
    )
    t_max = None if problem.t_max is None else numeric_parameter("t_max", problem.t_max)
    if t_max is not None and t_max <= 0:
        raise ParameterError(f"t_max: must be positive, got {t_max}")
    f = casadi_field(system, system.parameter_values(problem.parameters))
    return Specification(lo, hi, z0, terminal, t_max, f)


def terminal_gap(final: object, value: float, period: float) -> object:
    """``z_i(T) - target_i``, or ``sin(pi (z_i(T) - target_i) / period)`` for an angle."""
    gap = final - value
    return ca.sin(math.pi * gap / period) if period else gap


def end_conditions(opti: ca.Opti, spec: Specification, z: object) -> None:
    """The prescribed final states of ``spec`` on the last column of ``z`` (angles modulo
    their period, :func:`terminal_gap`)."""
    for i, value, period in spec.terminal:
        opti.subject_to(terminal_gap(z[i, -1], value, period) == 0)


def rk4_steps(rate, z: object, t: object, dt: object, substeps: int) -> object:
    """``substeps`` classical RK4 steps of ``dz/dt = rate(z, t)`` from ``(z, t)``, step ``dt``
    (CasADi expressions: the end state)."""
    for i in range(substeps):
        ti = t + i * dt
        k1 = rate(z, ti)
        k2 = rate(z + dt / 2 * k1, ti + dt / 2)
        k3 = rate(z + dt / 2 * k2, ti + dt / 2)
        k4 = rate(z + dt * k3, ti + dt)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return z


def _rk4(f: ca.Function, n: int, substeps: int, N: int) -> ca.Function:
    """One control interval in scaled time: ``z_{k+1} = Phi(z_k, u_k, T, s_k)``."""
    z, u, T, s = ca.SX.sym("z", n), ca.SX.sym("u"), ca.SX.sym("T"), ca.SX.sym("s")
    end = rk4_steps(lambda zz, ss: T * f(zz, u, T * ss), z, s, 1.0 / (N * substeps), substeps)
    return ca.Function("Phi", [z, u, T, s], [end])


def _collocation_interval(
    f: ca.Function, n: int, degree: int, tau: tuple[float, ...], N: int
) -> ca.Function:
    """One interval of direct collocation in scaled time (step ``h = 1 / N``).

    Returns ``(end, residuals)``: the polynomial's end state ``Z D`` and the
    ``n d`` collocation residuals ``Z C_j - h T f(zc_j, u, T s_j)``, with
    ``Z = [z_k, zc_1..zc_d]`` and ``C, D`` from :func:`casadi.collocation_coeff`.
    """
    z, zc = ca.SX.sym("z", n), ca.SX.sym("zc", n, degree)
    u, T, s0 = ca.SX.sym("u"), ca.SX.sym("T"), ca.SX.sym("s")
    C, D, _ = ca.collocation_coeff(list(tau))
    h = 1.0 / N
    Zk = ca.horzcat(z, zc)
    residuals = [
        ca.mtimes(Zk, C[:, j]) - h * T * f(zc[:, j], u, T * (s0 + tau[j] * h))
        for j in range(degree)
    ]
    return ca.Function("collocate", [z, zc, u, T, s0], [ca.mtimes(Zk, D), ca.vertcat(*residuals)])


@dataclass
class OptiTranscription:
    """A built NLP for one problem, ``N`` and scheme; :meth:`solve` it from any :class:`Guess`.

    Notes
    -----
    Glossary: ``n`` states, ``N`` control intervals, ``d`` collocation degree.
    The decision vector is ``w = [T, u_0..u_{N-1}, vec(Z), vec(Zc)]`` with
    ``Z`` the ``n x (N+1)`` states at ``s_k = k / N`` and ``Zc`` the
    ``n x (N d)`` collocation states (empty for multiple shooting), both
    flattened column by column.  The constraints are the ``n N`` shooting or
    continuity gaps, then ``n N d`` collocation equations, then one terminal
    condition per target entry: ``z_i(T) - target_i`` or, for a periodic
    state, ``sin((z_i(T) - target_i) / 2)``.
    """

    problem: MinTimeLike
    N: int
    scheme: str
    step: ca.Function
    solver: ca.Function
    lbw: np.ndarray
    ubw: np.ndarray
    n_constraints: int
    degree: int
    tau: tuple[float, ...]
    build_seconds: float
    constraints: ca.Function = field(repr=False)

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.problem.system.states)

    def initial_point(self, guess: Guess) -> np.ndarray:
        """``w`` for ``guess``: the constant control integrated forward with RK4."""
        n, N = self.n, self.N
        z0 = self.lbw[1 + N : 1 + N + n]
        Z = np.empty((n, N + 1))
        Z[:, 0] = z0
        for k in range(N):
            Z[:, k + 1] = np.asarray(self.step(Z[:, k], guess.u, guess.T, k / N)).ravel()
        if not np.all(np.isfinite(Z)):
            Z[:, 1:] = z0[:, None]
        parts = [np.array([guess.T]), np.full(N, guess.u), Z.ravel(order="F")]
        if self.scheme == "collocation":
            Zc = np.concatenate(
                [Z[:, k, None] + np.outer(Z[:, k + 1] - Z[:, k], self.tau) for k in range(N)],
                axis=1,
            )
            parts.append(Zc.ravel(order="F"))
        return np.concatenate(parts)

    def solve(self, guess: Guess) -> DirectResult:
        """Run IPOPT from ``guess`` (no output; settings :data:`IPOPT_OPTIONS`)."""
        w0 = np.clip(self.initial_point(guess), self.lbw, self.ubw)
        zeros = np.zeros(self.n_constraints)
        start = time.perf_counter()
        out = self.solver(x0=w0, lbx=self.lbw, ubx=self.ubw, lbg=zeros, ubg=zeros)
        wall = time.perf_counter() - start
        stats = self.solver.stats()
        w = np.asarray(out["x"]).ravel()
        gap = np.asarray(self.constraints(w)).ravel()
        violation = float(np.max(np.abs(gap))) if gap.size else 0.0
        n, N = self.n, self.N
        status = str(stats.get("return_status", "unknown"))
        return DirectResult(
            T=float(w[0]),
            u=w[1 : 1 + N].copy(),
            states=w[1 + N : 1 + N + n * (N + 1)].reshape((N + 1, n)),
            success=status == "Solve_Succeeded" and violation <= 1e-8,
            status=status,
            wall_seconds=wall,
            iterations=int(stats.get("iter_count", -1)),
            build_seconds=self.build_seconds,
            constraint_violation=violation,
            scheme=self.scheme,
            N=N,
            guess=guess,
        )


def transcribe(
    problem: MinTimeLike,
    N: int,
    scheme: Scheme = "multiple_shooting",
    *,
    substeps: int = 4,
    degree: int = 3,
    points: Literal["legendre", "radau"] = "legendre",
    ipopt: Mapping[str, object] | None = None,
) -> OptiTranscription:
    """Build the free-final-time NLP of the minimum-time ``problem``.

    Parameters
    ----------
    problem : MinTimeProblem-like
        See the module docstring for the attributes read.
    N : int
        Number of equal control intervals (the control is constant on each).
    scheme : {"multiple_shooting", "collocation"}
        RK4 multiple shooting with ``substeps`` steps per interval, or direct
        collocation of degree ``degree`` at ``points`` (Gauss-Legendre or Radau).
    ipopt : Mapping, optional
        IPOPT options overriding :data:`IPOPT_OPTIONS`.

    Returns
    -------
    OptiTranscription
        The built solver; see its Notes for the layout of ``w``.
    """
    start = time.perf_counter()
    if scheme not in SCHEMES:
        raise ParameterError(f"scheme: must be one of {SCHEMES}, got {scheme!r}")
    for name, value, least in (("N", N, 1), ("substeps", substeps, 1), ("degree", degree, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < least:
            raise ParameterError(f"{name}: must be an integer >= {least}, got {value!r}")
    if points not in ("legendre", "radau"):
        raise ParameterError(f"points: must be 'legendre' or 'radau', got {points!r}")
    system = problem.system
    spec = specification(problem)
    lo, hi, z0, t_max = spec.u_min, spec.u_max, spec.z0, spec.t_max
    n = len(system.states)
    f = spec.field
    step = _rk4(f, n, substeps, N)
    T = ca.SX.sym("T")
    U = ca.SX.sym("u", N)
    Z = ca.SX.sym("Z", n, N + 1)
    s_grid = ca.DM(np.arange(N) / N).T
    if scheme == "multiple_shooting":
        tau: tuple[float, ...] = ()
        Zc = ca.SX(n, 0)
        shooting = step.map(N)(Z[:, :N], U.T, T, s_grid)
        gaps = [ca.vec(Z[:, 1:] - shooting)]
    else:
        tau = tuple(ca.collocation_points(degree, points))
        Zc = ca.SX.sym("Zc", n, N * degree)
        interval = _collocation_interval(f, n, degree, tau, N)
        continuity, collocation = interval.map(N)(Z[:, :N], Zc, U.T, T, s_grid)
        gaps = [ca.vec(Z[:, 1:] - continuity), ca.vec(collocation)]
    gaps += [terminal_gap(Z[i, N], value, wrap) for i, value, wrap in spec.terminal]
    g = ca.vertcat(*gaps)
    w = ca.vertcat(T, U, ca.vec(Z), ca.vec(Zc))

    inf = np.inf
    lbw = np.full(w.shape[0], -inf)
    ubw = np.full(w.shape[0], inf)
    lbw[0], ubw[0] = 0.0, (inf if t_max is None else t_max)
    lbw[1 : 1 + N], ubw[1 : 1 + N] = lo, hi
    lbw[1 + N : 1 + N + n] = ubw[1 + N : 1 + N + n] = z0

    options = dict(IPOPT_OPTIONS)
    options.update(ipopt or {})
    solver = ca.nlpsol(
        "direct_min_time",
        "ipopt",
        {"x": w, "f": T, "g": g},
        {"ipopt": options, "print_time": False, "error_on_fail": False},
    )
    return OptiTranscription(
        problem=problem,
        N=N,
        scheme=scheme,
        step=step,
        solver=solver,
        lbw=lbw,
        ubw=ubw,
        n_constraints=int(g.shape[0]),
        degree=degree if scheme == "collocation" else 0,
        tau=tau,
        build_seconds=time.perf_counter() - start,
        constraints=ca.Function("g", [w], [g]),
    )


def direct_min_time(
    problem: MinTimeLike,
    N: int,
    scheme: Scheme = "multiple_shooting",
    guess: Guess | None = None,
    **options: object,
) -> DirectResult:
    """Solve the minimum-time problem by direct transcription from one cold start.

    Parameters
    ----------
    problem : MinTimeProblem-like
        See the module docstring.
    N : int
        Number of control intervals.
    scheme : {"multiple_shooting", "collocation"}
        See :func:`transcribe`.
    guess : Guess, optional
        Constant control and final time to start from; by default the midpoint
        of ``[u_min, u_max]`` and :func:`straight_line_time`.
    **options
        Passed to :func:`transcribe` (``substeps``, ``degree``, ``points``, ``ipopt``).

    Returns
    -------
    DirectResult
        ``build_seconds`` holds the time spent building the NLP.
    """
    transcription = transcribe(problem, N, scheme, **options)
    if guess is None:
        guess = cold_starts(problem, 1)[0]
    return transcription.solve(guess)


@dataclass(frozen=True)
class MinTimeOpti:
    """The minimum-time problem as a ready :class:`casadi.Opti`, and its decision variables.

    Attributes
    ----------
    opti : casadi.Opti
        Objective ``T``, RK4 multiple-shooting dynamics, bounds, terminal
        conditions, initial guesses, and the solver ``"ipopt"`` with
        :data:`IPOPT_OPTIONS`; add constraints or change the objective, then
        call ``opti.solve()``.
    T : casadi.MX
        The final time.
    u : casadi.MX
        Shape ``(1, N)``: the control on ``[k T / N, (k + 1) T / N)``.
    z : casadi.MX
        Shape ``(n, N + 1)``: the state at ``t_k = k T / N``, rows in the
        order of ``system.states``.
    """

    opti: ca.Opti
    T: object
    u: object
    z: object


def min_time_opti(
    problem: MinTimeLike,
    N: int,
    *,
    substeps: int = 4,
    guess: Guess | None = None,
    ipopt: Mapping[str, object] | None = None,
) -> MinTimeOpti:
    """The minimum-time problem as a :class:`casadi.Opti` a user can modify and solve with IPOPT.

    Parameters
    ----------
    problem : MinTimeProblem-like
        See the module docstring for the attributes read.
    N : int
        Number of equal control intervals.
    substeps : int
        RK4 steps per interval.
    guess : Guess, optional
        Initial guess (constant control, final time); by default the midpoint
        of the bounds and :func:`straight_line_time`.
    ipopt : Mapping, optional
        IPOPT options overriding :data:`IPOPT_OPTIONS`.

    Returns
    -------
    MinTimeOpti
        The ``Opti`` object with the variables ``T``, ``u``, ``z``.
    """
    for name, value in (("N", N), ("substeps", substeps)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ParameterError(f"{name}: must be an integer >= 1, got {value!r}")
    spec = specification(problem)
    n = len(problem.system.states)
    step = _rk4(spec.field, n, substeps, N)
    opti = ca.Opti()
    T, u, z = opti.variable(), opti.variable(1, N), opti.variable(n, N + 1)
    opti.minimize(T)
    opti.subject_to(T >= 0)
    if spec.t_max is not None:
        opti.subject_to(T <= spec.t_max)
    opti.subject_to(opti.bounded(spec.u_min, u, spec.u_max))
    opti.subject_to(z[:, 0] == spec.z0)
    for k in range(N):
        opti.subject_to(z[:, k + 1] == step(z[:, k], u[0, k], T, k / N))
    end_conditions(opti, spec, z)
    start = cold_starts(problem, 1)[0] if guess is None else guess
    opti.set_initial(T, start.T)
    opti.set_initial(u, start.u)
    opti.set_initial(z, np.repeat(spec.z0[:, None], N + 1, axis=1))
    options = dict(IPOPT_OPTIONS)
    options.update(ipopt or {})
    opti.solver("ipopt", {"print_time": False, "error_on_fail": False}, options)
    return MinTimeOpti(opti=opti, T=T, u=u, z=z)
