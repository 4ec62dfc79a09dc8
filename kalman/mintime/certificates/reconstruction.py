"""The candidate of a certificate rebuilt independently of the solver: samples and costate basis.

:func:`sample_candidate` samples the trajectory of a candidate (its arcs from
the initial state, with the propagator of the problem); the costate is
``p(t) = G(t) p(T)``, the adjoint equation ``dp/dt = -dH/dz`` being linear in
``p``: :func:`transition_basis` gives ``G(t)^T`` from the state transition
matrices (closed form where the arcs have one), :func:`adjoint_basis`
integrates the adjoint equation
(:func:`kalman.analysis.pontryagin.costate_equations`, generated separately
from the solver's code) backward along the trajectory with DOP853.  Used by
:func:`kalman.mintime.certificates.certificate.certify`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from kalman.analysis.pontryagin import costate_equations
from kalman.codegen.hamiltonian import cached_hamiltonian, system_key
from kalman.codegen.scalar_functions import lambdified
from kalman.errors import KalmanError
from kalman.mintime.propagators.propagation import INTEGRATION_TOLERANCE, Propagator

if TYPE_CHECKING:
    from kalman.mintime.problem import MinTimeProblem

__all__ = ["Sampled", "adjoint_basis", "generated_once", "sample_candidate", "transition_basis"]


@dataclass(frozen=True)
class Sampled:
    """Trajectory samples of a candidate: per arc, ``m`` samples from its start to its end."""

    times: np.ndarray  # (N, m) absolute times
    states: np.ndarray  # (N, m, n)
    controls: np.ndarray  # (N, m)
    boundaries: np.ndarray  # (N + 1, n)
    durations: np.ndarray  # (N,)
    driving: np.ndarray | None = None  # (N, m, n) the arcs' own costates (costate form)


def sample_candidate(
    prop: Propagator,
    z0: np.ndarray,
    U: np.ndarray,
    S: np.ndarray,
    tau: np.ndarray,
    m: int,
    P: np.ndarray | None = None,
) -> Sampled:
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
    return Sampled(starts[:, None] + local, states, controls, boundaries, tau, driving)


def transition_basis(prop: Propagator, sampled: Sampled, U, S) -> np.ndarray:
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


_GENERATED: dict[tuple, object] = {}


def generated_once(name: str, problem: MinTimeProblem, build):
    """Generated code of ``problem.system`` (once per system; parameters are arguments)."""
    key = (name, system_key(problem.system, ()))
    if key not in _GENERATED:
        _GENERATED[key] = build(problem.system)
    return _GENERATED[key]


def _adjoint_function(system):
    """``dp/dt = -dH/dz`` of :func:`kalman.analysis.pontryagin.costate_equations`, lambdified."""
    ham = cached_hamiltonian(system)
    rhs = costate_equations(ham)
    args = [*system.states, *ham.costates, *system.controls, *system.parameters]
    return lambdified(args, list(rhs), backend="numpy", cse=True)


def _adjoint_flow_function(system):
    """``(dz/dt, dG/dt)`` as one list: ``dz/dt = f(z, u)``, and every column of ``G`` a
    costate of :func:`kalman.analysis.pontryagin.costate_equations` (``dG/dt = -(df/dz)^T G``),
    lambdified on ``(z, G row by row, u, parameters)``."""
    ham = cached_hamiltonian(system)
    rhs = sp.Matrix(list(costate_equations(ham)))
    n = system.dimension
    G = sp.Matrix(n, n, lambda i, j: sp.Symbol(f"_adjoint_G_{i}_{j}", real=True))
    columns = [list(rhs.xreplace(dict(zip(ham.costates, G[:, j], strict=True)))) for j in range(n)]
    values = [*system.field, *(columns[j][i] for i in range(n) for j in range(n))]
    args = [*system.states, *G, *system.controls, *system.parameters]
    return lambdified(args, values, backend="numpy", cse=True)


def adjoint_basis(problem: MinTimeProblem, prop: Propagator, sampled: Sampled, U, S) -> np.ndarray:
    """``G(t)`` by integrating the adjoint equation backward along each arc (DOP853)."""
    from scipy.integrate import solve_ivp

    N, m, n = sampled.states.shape
    adjoint = generated_once("adjoint", problem, _adjoint_function)
    flow = generated_once("adjoint flow", problem, _adjoint_flow_function)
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
            uu = control_at(z, y)
            dzG = np.array(flow(*y[: n + n * n], uu, *problem.parameter_tuple), dtype=float)
            if not driven:
                return dzG
            dq = np.array(adjoint(*z, *y[n + n * n :], uu, *problem.parameter_tuple), dtype=float)
            return np.concatenate([dzG, dq])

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
