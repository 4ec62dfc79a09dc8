"""Pontryagin certificate of a candidate minimum-time control.

What it proves: that the candidate is a *Pontryagin extremal*, i.e. that it
satisfies the necessary conditions of the maximum principle listed below, to
the stated tolerances.  It does not prove optimality: an extremal may be a
local optimum or not optimal at all.  What is known beyond it is stated by
:attr:`kalman.mintime.solution.MinTimeSolution.optimality` (the comparison
with the global step of :mod:`kalman.mintime.global_step`).

Given a problem and a candidate (its arcs), the certificate rebuilds the
trajectory and the costate independently of the solver that produced the
candidate, fixes the free multipliers from the conditions, and checks every
necessary condition of the maximum principle for a free final time:

* the trajectory meets the terminal conditions, the arcs have positive
  lengths and bang arcs sit at the bounds;
* the costate solves the adjoint equation ``dp/dt = -dH/dz``
  (:func:`kalman.analysis.pontryagin.costate_equations`).  Being linear in ``p``, every
  solution is ``p(t) = G(t) p(T)`` with ``G(T) = I``; for fields with closed-form arcs
  ``G(t)^T`` is the closed-form transition matrix of :mod:`kalman.mintime.propagators.jeffery_arcs`
  (``p_x`` constant, ``p_y`` and ``p_theta`` from the transported conditions),
  for other systems the adjoint equation is integrated backward along the
  trajectory with DOP853;
* the multipliers ``(p(T), p0)`` are the null vector of the linear conditions
  ``p_k(T) = 0`` for free final states (transversality), ``H1 = 0`` at the
  switching times (and at the ends of singular arcs) and ``H(T) = 0``; the
  smallest singular value measures their consistency;
* then, sampled densely along every arc: ``H1`` has the sign the arc needs
  (``u_max`` where ``H1 >= 0``, ``u_min`` where ``H1 <= 0``: the maximum
  condition of Pontryagin's principle), ``H1 = 0`` and ``u`` equals the singular control
  ``-{{H1,H0},H0}/{{H1,H0},H1}`` on singular arcs, lies within ``[u_min,
  u_max]`` there (an admissible control), and those arcs also satisfy the
  generalised Legendre--Clebsch (Kelley) condition ``{{H1,H0},H1} >= 0``;
  ``H = p0 + p . f = 0`` everywhere (constant, free final time); ``p0 <= 0``
  (the extremal is *normal* when ``p0 < 0``, then scaled to ``p0 = -1``,
  *abnormal* when ``p0 = 0``); ``(p, p0)`` never vanishes.

A candidate failing any condition is reported as failing it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from kalman.analysis.pontryagin import costate_equations
from kalman.codegen.hamiltonian import cached_hamiltonian, symbolic_hamiltonian, system_key
from kalman.codegen.scalar_functions import lambdified
from kalman.errors import KalmanError, ParameterError
from kalman.mintime.propagators.arcs import ShearSwimmerArcs, propagator_for
from kalman.mintime.propagators.propagation import (
    INTEGRATION_TOLERANCE,
    Arc,
    Propagator,
    arc_costates,
)

if TYPE_CHECKING:
    from kalman.mintime.problem import MinTimeProblem

__all__ = ["Certificate", "Condition", "certify"]

#: default tolerances of the certificate (relative to the scale of each quantity)
TERMINAL_TOLERANCE = 1e-9
CONDITION_TOLERANCE = 1e-9
SINGULAR_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Condition:
    """One necessary condition, with the number that decides it.

    Attributes
    ----------
    name : str
    value : float
        The measured quantity (a violation, a residual or a sign-carrying value).
    tolerance : float
    passed : bool
    """

    name: str
    value: float
    tolerance: float
    passed: bool
    measure: str = "largest violation"
    rule: str = "<="

    def __str__(self) -> str:
        """``name: measure = value (needs rule tolerance): holds`` (or ``FAILS``)."""
        verdict = "holds" if self.passed else "FAILS"
        return (
            f"{self.name}: {self.measure} = {self.value:.3g} "
            f"(needs {self.rule} {self.tolerance:.0e}): {verdict}"
        )


@dataclass(frozen=True)
class Certificate:
    """The verdict of the maximum principle on a candidate.

    Attributes
    ----------
    passed : bool
        Every condition passed.
    conditions : tuple of Condition
    costate_initial : numpy.ndarray
        ``p(0)`` with the multipliers fixed (``p0 = -1`` when normal).
    costate_final : numpy.ndarray
        ``p(T)``.
    p0 : float
        The cost multiplier (``-1`` normal, ``0`` abnormal after scaling).
    normal : bool
    multipliers_unique : bool
        Whether the conditions fix ``(p(T), p0)`` up to a positive factor.
    method : str
        How the costate was obtained.
    """

    passed: bool
    conditions: tuple[Condition, ...]
    costate_initial: np.ndarray
    costate_final: np.ndarray
    p0: float
    normal: bool
    multipliers_unique: bool
    method: str
    samples: int = field(default=0)

    @property
    def kind(self) -> str:
        """What the certificate establishes: ``"Pontryagin extremal"`` or ``"not an extremal"``."""
        return "Pontryagin extremal" if self.passed else "not an extremal"

    def summary(self) -> str:
        """One line: what was established, and the failed conditions if any."""
        if self.passed:
            scaling = "normal, p0 = -1" if self.normal else "abnormal, p0 = 0"
            return (
                f"Pontryagin extremal: all {len(self.conditions)} necessary conditions hold "
                f"({scaling}); optimality is not implied"
            )
        return f"not an extremal: fails {', '.join(c.name for c in self.failed())}"

    def __str__(self) -> str:
        """The summary and every condition, one per line."""
        return "\n".join([self.summary(), *(f"  {c}" for c in self.conditions)])

    def failed(self) -> tuple[Condition, ...]:
        """The conditions that failed."""
        return tuple(c for c in self.conditions if not c.passed)

    def condition(self, name: str) -> Condition:
        """The condition called ``name``."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(name)


def _condition(
    name: str,
    value: float,
    tolerance: float,
    passed: bool | None = None,
    measure: str = "largest violation",
    rule: str = "<=",
) -> Condition:
    value = float(value)
    ok = bool(value <= tolerance) if passed is None else bool(passed)
    return Condition(name, value, float(tolerance), ok, measure, rule)


@dataclass(frozen=True)
class _Sampled:
    """Trajectory samples of a candidate: per arc, ``m`` samples from its start to its end."""

    times: np.ndarray  # (N, m) absolute times
    states: np.ndarray  # (N, m, n)
    controls: np.ndarray  # (N, m)
    boundaries: np.ndarray  # (N + 1, n)
    durations: np.ndarray  # (N,)
    driving: np.ndarray | None = None  # (N, m, n) the arcs' own costates (costate form)


def _sample(
    prop: Propagator,
    z0: np.ndarray,
    U: np.ndarray,
    S: np.ndarray,
    tau: np.ndarray,
    m: int,
    P: np.ndarray | None = None,
) -> _Sampled:
    """Samples of the candidate; ``P`` (costates at the arc starts) drives costate-form arcs."""
    N = tau.size
    bounds = [z0]
    for i in range(N):
        extra = {} if P is None else {"costate": P[i : i + 1]}
        z1, _, _ = prop.state_step(
            bounds[-1][None, :], U[i : i + 1], S[i : i + 1], tau[i : i + 1], **extra
        )
        bounds.append(z1[0])
    boundaries = np.array(bounds)
    fractions = np.linspace(0.0, 1.0, m)
    local = tau[:, None] * fractions[None, :]
    starts = np.concatenate([[0.0], np.cumsum(tau)[:-1]])
    if P is None:
        states = prop.states(boundaries[:-1], U, S, local)
        driving = None
    else:
        joint = prop.joint_states(boundaries[:-1], P, U, S, local)
        n = z0.size
        states, driving = joint[..., :n].copy(), joint[..., n:]
    states[:, -1, :] = boundaries[1:]  # the arc ends, exactly as chained
    controls = prop.arc_controls(states, U, S, driving)
    return _Sampled(starts[:, None] + local, states, controls, boundaries, tau, driving)


def _basis_closed_form(prop: Propagator, sampled: _Sampled, U, S) -> np.ndarray:
    """``G(t)`` (``p(t) = G(t) p(T)``) at every sample from transition matrices, shape (N, m, n, n)."""
    N, m, n = sampled.states.shape
    remaining = sampled.durations[:, None] - (sampled.times - sampled.times[:, :1])
    remaining = np.maximum(remaining, 0.0)
    flat_z = sampled.states.reshape(N * m, n)
    flat_u = np.repeat(U, m)
    flat_s = np.repeat(S, m)
    _, Phi, _ = prop.state_step(flat_z, flat_u, flat_s, remaining.reshape(-1))
    Phi = Phi.reshape(N, m, n, n)
    G_end = np.eye(n)
    out = np.empty((N, m, n, n))
    for i in range(N - 1, -1, -1):
        out[i] = np.einsum("mji,jk->mik", Phi[i], G_end)  # Phi^T G_end
        G_end = out[i, 0]
    return out


_CACHE: dict[tuple, object] = {}


def _cached(name: str, problem: MinTimeProblem, build):
    """Generated code of ``problem.system`` (once per system; parameters are arguments)."""
    key = (name, system_key(problem.system, ()))
    if key not in _CACHE:
        _CACHE[key] = build(problem.system)
    return _CACHE[key]


def _adjoint_function(system):
    """``dp/dt = -dH/dz`` of :func:`kalman.analysis.pontryagin.costate_equations`, lambdified."""
    ham = cached_hamiltonian(system)
    rhs = costate_equations(ham)
    args = [*system.states, *ham.costates, *system.controls, *system.parameters]
    return lambdified(args, list(rhs), backend="numpy", cse=True)


def _basis_integrated(
    problem: MinTimeProblem, prop: Propagator, sampled: _Sampled, U, S
) -> np.ndarray:
    """``G(t)`` by integrating the adjoint equation backward along each arc (DOP853)."""
    from scipy.integrate import solve_ivp

    N, m, n = sampled.states.shape
    adjoint = _cached("adjoint", problem, _adjoint_function)
    numerics = prop.numerics
    out = np.empty((N, m, n, n))
    G_end = np.eye(n)
    for i in range(N - 1, -1, -1):
        t_start, t_end = sampled.times[i, 0], sampled.times[i, -1]

        # a costate-form singular arc is driven by its own costate, carried along backward
        driven = bool(S[i]) and sampled.driving is not None

        def control_at(z: np.ndarray, y: np.ndarray, i: int = i) -> float:
            if S[i] and numerics.singular_feedback is not None:
                return float(numerics.singular_feedback(z[None, :])[0])
            if S[i] and sampled.driving is not None:
                q = y[n + n * n :]
                return float(numerics.singular_costate_feedback(z[None, :], q[None, :])[0])
            return float(U[i])

        def rhs(t: float, y: np.ndarray, driven: bool = driven) -> np.ndarray:
            z = y[:n]
            G = y[n : n + n * n].reshape(n, n)
            uu = control_at(z, y)
            dz = numerics.field(z[None, :], np.array([uu]))[0]
            cols = adjoint(*z, *G, uu, *problem.parameter_tuple)
            dG = np.array([np.broadcast_to(np.asarray(c, dtype=float), (n,)) for c in cols])
            if not driven:
                return np.concatenate([dz, dG.ravel()])
            dq = np.array(adjoint(*z, *y[n + n * n :], uu, *problem.parameter_tuple), dtype=float)
            return np.concatenate([dz, dG.ravel(), dq])

        y_end = np.concatenate([sampled.boundaries[i + 1], G_end.ravel()])
        if driven:
            y_end = np.concatenate([y_end, sampled.driving[i, -1]])
        times = sampled.times[i][::-1]
        sol = solve_ivp(
            rhs,
            (t_end, t_start),
            y_end,
            method="DOP853",
            rtol=INTEGRATION_TOLERANCE,
            atol=INTEGRATION_TOLERANCE,
            t_eval=times,
        )
        if not sol.success:
            raise KalmanError(f"certificate: the adjoint integration failed: {sol.message}")
        out[i] = sol.y[n : n + n * n].T[::-1].reshape(m, n, n)
        G_end = out[i, 0]
    return out


def _singular_formula(system):
    """``d^{2q} H1/dt^{2q} = A(z, p) + u B(z, p)`` on singular arcs of order ``q``, lambdified.

    ``A, B`` are ``{D_k, H0}, {D_k, H1}`` of :func:`kalman.analysis.singular.singular_feedback`
    (for ``q = 1``: ``{{H1,H0},H0}`` and ``{{H1,H0},H1}`` of
    :func:`kalman.analysis.pontryagin.singular_control`), derived once per system
    when the problem is built; also the order and the Kelley sign ``(-1)^(q+1)``.
    """
    ham = cached_hamiltonian(system)
    sing = symbolic_hamiltonian(system)
    feedback = sing.feedback
    args = [*system.states, *ham.costates, *system.parameters]
    if feedback is None or feedback.order is None or feedback.order == 1:
        drift, inputs, order, sign = sing.h100, sing.h101, 1, 1
    else:
        drift, inputs = feedback.bracket_drift, feedback.bracket_input
        order, sign = feedback.order, feedback.kelley_sign
    h100 = lambdified(args, drift, backend="numpy")
    h101 = lambdified(args, inputs, backend="numpy")
    return h100, h101, order, sign


def certify(
    problem: MinTimeProblem,
    arcs: Sequence[Arc],
    *,
    samples_per_arc: int = 48,
    method: Literal["auto", "closed-form", "integrate"] = "auto",
    independent: bool = False,
) -> Certificate:
    """Check every necessary condition of the maximum principle for a candidate.

    Parameters
    ----------
    problem : MinTimeProblem
    arcs : sequence of Arc
        The candidate (bang and singular arcs, in order).
    samples_per_arc : int
        Samples of each arc (ends included) for the sign and ``H`` checks.
    method : {"auto", "closed-form", "integrate"}
        How the costate is rebuilt: from the closed-form transition matrices
        (the fields of Jeffery arcs) or by integrating the adjoint equation; "auto"
        uses the closed form when available.
    independent : bool
        Also integrate the candidate control with :func:`kalman.simulation.simulate.simulate`
        (DOP853) and compare the terminal state.

    Returns
    -------
    Certificate
    """
    arcs = tuple(arcs)
    if not arcs or not all(isinstance(a, Arc) for a in arcs):
        raise ParameterError("arcs: need a non-empty sequence of Arc")
    if samples_per_arc < 2:
        raise ParameterError(f"samples_per_arc: must be >= 2, got {samples_per_arc!r}")
    if method not in ("auto", "closed-form", "integrate"):
        raise ParameterError(f"method: must be auto, closed-form or integrate, got {method!r}")
    prop = propagator_for(problem.system, problem.parameters, problem.bounds)
    numerics = prop.numerics
    closed = isinstance(prop, ShearSwimmerArcs)
    if method == "closed-form" and not closed:
        raise ParameterError("method: no closed-form costate for this system (use 'integrate')")
    use_closed = closed and method != "integrate"
    S = np.array([a.kind == "singular" for a in arcs])
    U = np.array([a.control for a in arcs], dtype=float)
    tau = np.array([a.duration for a in arcs])
    P = arc_costates(prop, arcs)
    sampled = _sample(prop, problem.initial_state, U, S, tau, samples_per_arc, P)
    N, m, n = sampled.states.shape
    zT = sampled.boundaries[-1]
    conditions = []
    flat_z = sampled.states.reshape(-1, n)
    f0_flat, f1_flat = numerics.drift(flat_z), numerics.input_field(flat_z)  # evaluated once

    miss = float(np.max(np.abs(problem.terminal_residual(zT[None, :])[0])))
    conditions.append(_condition("terminal conditions", miss, TERMINAL_TOLERANCE))
    conditions.append(
        _condition(
            "durations positive",
            float(np.min(tau)),
            0.0,
            bool(np.all(tau > 0)),
            "shortest arc",
            ">",
        )
    )
    bang_offset = max(
        (abs(a.control - problem.bound(a.kind)) for a in arcs if a.kind != "singular"),
        default=0.0,
    )
    conditions.append(_condition("bang arcs at the bounds", bang_offset, 0.0))

    G = (
        _basis_closed_form(prop, sampled, U, S)
        if use_closed
        else _basis_integrated(problem, prop, sampled, U, S)
    )
    method_text = (
        "closed-form transition matrices (p_x constant; p_y, p_theta transported)"
        if use_closed
        else "adjoint equation integrated backward (DOP853)"
    )

    # -- linear conditions on v = (p(T), p0) --------------------------------------------
    rows = []
    for k in problem.free_indices:
        row = np.zeros(n + 1)
        row[k] = 1.0
        rows.append(row)
    boundary_G = [G[i, 0] for i in range(N)] + [G[N - 1, -1]]
    switch_points = [
        j
        for j in range(N + 1)
        if 0 < j < N or (j < N and S[j]) or (j > 0 and S[j - 1])  # interior, or singular end
    ]
    if switch_points:
        f1_switch = numerics.input_field(sampled.boundaries[switch_points])
        for j, f1 in zip(switch_points, f1_switch):
            rows.append(np.concatenate([f1 @ boundary_G[j], [0.0]]))
    fT = f0_flat[-1] + sampled.controls[-1, -1] * f1_flat[-1]  # f(z(T)): the last sample
    rows.append(np.concatenate([fT, [1.0]]))
    M = np.array(rows)
    M = M / np.maximum(np.linalg.norm(M, axis=1, keepdims=True), 1e-300)
    _, sigma, Vt = np.linalg.svd(M)
    sigma_full = np.concatenate([sigma, np.zeros(max(0, n + 1 - sigma.size))])
    v = Vt[-1]
    consistency = float(sigma_full[n])
    unique = bool(sigma_full[n - 1] > 1e-6) if n >= 1 else True
    conditions.append(
        _condition(
            "multipliers consistent (transversality, H1 = 0 at switches, H(T) = 0)",
            consistency,
            CONDITION_TOLERANCE,
        )
    )

    # -- sign and scale of the multipliers ---------------------------------------------------
    p_T, p0 = v[:n], float(v[n])
    normal = abs(p0) > 1e-9 * max(1.0, float(np.max(np.abs(p_T))))

    def dense(p_T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.einsum("amij,j->ami", G, p_T)
        h1 = np.einsum("...i,...i->...", p.reshape(-1, n), f1_flat).reshape(N, m)  # p . f1
        return p, h1

    kind_sign = np.array(
        [1.0 if a.kind == "max" else -1.0 if a.kind == "min" else 0.0 for a in arcs]
    )
    if normal:
        p_T, p0 = p_T / -p0, -1.0
    else:
        p_T, p0 = p_T / np.linalg.norm(p_T), 0.0
        _, h1 = dense(p_T)
        if np.sum(np.minimum(kind_sign[:, None] * h1, 0)) < np.sum(
            np.minimum(-kind_sign[:, None] * h1, 0)
        ):
            p_T = -p_T
    p, h1 = dense(p_T)
    flat_p = p.reshape(-1, n)
    f1_norm = np.linalg.norm(f1_flat, axis=-1).reshape(N, m)
    p_norm = np.linalg.norm(p, axis=-1)
    scale1 = max(float(np.max(p_norm * f1_norm)), 1e-300)

    switch_values = [abs(h1[j, 0]) if j < N else abs(h1[N - 1, -1]) for j in switch_points]
    conditions.append(
        _condition(
            "H1 = 0 at switching times",
            max(switch_values, default=0.0) / scale1,
            CONDITION_TOLERANCE,
        )
    )
    bang = kind_sign != 0
    violation = np.maximum(-kind_sign[:, None] * h1, 0.0)
    worst_sign = float(np.max(violation[bang])) / scale1 if np.any(bang) else 0.0
    conditions.append(
        _condition("H1 sign on bang arcs (maximum condition)", worst_sign, CONDITION_TOLERANCE)
    )
    h100_fn, h101_fn, order, sign = _cached("singular", problem, _singular_formula)
    if np.any(S):
        zs, ps = sampled.states[S].reshape(-1, n), p[S].reshape(-1, n)
        on_singular = float(np.max(np.abs(h1[S]))) / scale1
        values = problem.parameter_tuple
        h100 = np.broadcast_to(
            np.asarray(h100_fn(*zs.T, *ps.T, *values), dtype=float), zs.shape[:1]
        )
        h101 = np.broadcast_to(
            np.asarray(h101_fn(*zs.T, *ps.T, *values), dtype=float), zs.shape[:1]
        )
        declared = np.repeat(U[S], m)
        u_arc = np.where(np.isfinite(declared), declared, sampled.controls[S].reshape(-1))
        scale101 = max(float(np.max(np.abs(h101))), 1e-300)
        regular = np.abs(h101) > 1e-6 * scale101
        if np.any(regular):
            mismatch = float(np.max(np.abs(h100[regular] + u_arc[regular] * h101[regular])))
            mismatch /= scale101
        else:
            mismatch = np.inf
        kelley = float(np.max(np.maximum(-sign * h101, 0.0))) / max(scale101, scale1)
        beyond = np.maximum(np.maximum(u_arc - problem.u_max, problem.u_min - u_arc), 0.0)
        outside = float(np.max(np.where(np.isfinite(u_arc), beyond, np.inf)))
        outside /= problem.u_max - problem.u_min
    else:
        on_singular = mismatch = kelley = outside = 0.0
    conditions.append(_condition("H1 = 0 on singular arcs", on_singular, SINGULAR_TOLERANCE))
    conditions.append(_condition("singular control on singular arcs", mismatch, SINGULAR_TOLERANCE))
    conditions.append(
        _condition(
            "singular control within [u_min, u_max] (admissible)", outside, CONDITION_TOLERANCE
        )
    )
    kelley_name = (
        "Kelley condition {{H1,H0},H1} >= 0 on singular arcs"
        if order == 1
        else f"Kelley condition (-1)^{order} d/du d^{2 * order}H1/dt^{2 * order} <= 0 on singular arcs"
    )
    conditions.append(_condition(kelley_name, kelley, SINGULAR_TOLERANCE))
    f_flat = f0_flat + sampled.controls.reshape(-1)[:, None] * f1_flat  # f = f0 + u f1
    H = p0 + np.einsum("...i,...i->...", flat_p, f_flat)
    f_norm = np.linalg.norm(f_flat, axis=-1)
    h_scale = max(abs(p0), float(np.max(p_norm.reshape(-1) * f_norm)), 1e-300)
    conditions.append(
        _condition(
            "H = 0 along the extremal", float(np.max(np.abs(H))) / h_scale, CONDITION_TOLERANCE
        )
    )
    free = list(problem.free_indices)
    transversality = (
        float(np.max(np.abs(p_T[free]))) / max(float(np.max(np.abs(p_T))), 1e-300) if free else 0.0
    )
    conditions.append(
        _condition("transversality p(T) = 0 on free states", transversality, CONDITION_TOLERANCE)
    )
    conditions.append(_condition("p0 <= 0", p0, 0.0, measure="p0"))
    nontrivial = float(np.min(np.sqrt(np.sum(p**2, axis=-1) + p0**2)))
    conditions.append(
        _condition(
            "nontriviality (p, p0) != 0",
            nontrivial,
            1e-9,
            nontrivial > 1e-9,
            "smallest |(p, p0)|",
            ">",
        )
    )
    if independent:
        from kalman.simulation.controls import PiecewiseConstant
        from kalman.simulation.simulate import simulate

        if np.any(np.isnan(U)):
            raise ParameterError("independent: needs constant controls on every arc")
        breaks = tuple(np.concatenate([[0.0], np.cumsum(tau)]))
        control = PiecewiseConstant(breaks, tuple(float(c) for c in U))
        trajectory = simulate(
            problem.system,
            control,
            list(problem.initial_state),
            (0.0, breaks[-1]),
            problem.parameters,
            t_eval=[breaks[-1]],
        )
        gap = float(np.max(np.abs(trajectory.final() - zT)))
        conditions.append(_condition("independent integration (DOP853)", gap, 1e-8))
    p_initial = G[0, 0] @ p_T
    return Certificate(
        passed=all(c.passed for c in conditions),
        conditions=tuple(conditions),
        costate_initial=p_initial,
        costate_final=p_T,
        p0=p0,
        normal=bool(normal),
        multipliers_unique=unique,
        method=method_text,
        samples=N * m,
    )
