"""Direct transcription on a free grid: the interval lengths are decision variables.

On the equal intervals of :mod:`kalman.export.interop.opti` a switch of a bang-bang or
bang-singular control falls inside an interval, and the transcription's ``T`` converges
slowly in ``N``: on the double integrator from ``(2, 1)``, CasADi's ``T`` at ``N = 200``,
``400`` and ``800`` stays ``7e-6``, ``4e-6`` and ``3.5e-6`` above the closed form
(``docs/performance.md``).  Here the ``N`` intervals keep a constant control each, but
interval ``k`` lasts ``T s_k / N`` with ``s_k`` free in ``[1 / spread, spread]`` and
``sum(s) = N``, so the grid moves its nodes onto the switches (multiple shooting with free
node times).  The problem is degenerate where the control does not switch (the nodes may
slide), so it is started from a solved equal-interval transcription of the same ``N``
(:func:`refine_on_free_grid`), which it refines.

The dynamics are the same RK4 multiple shooting (``substeps`` steps per interval) on the
field of :func:`kalman.export.interop.casadi.casadi_field`; nothing here is specific to a
model.  Requires the optional extra ``casadi``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from kalman.errors import ParameterError
from kalman.export.interop.opti import (
    IPOPT_OPTIONS,
    MinTimeLike,
    end_conditions,
    rk4_steps,
    specification,
)

__all__ = ["FreeGridResult", "refine_on_free_grid"]


@dataclass(frozen=True)
class FreeGridResult:
    """One IPOPT solve on a free grid.

    Attributes
    ----------
    T : float
        The final time found.
    u : numpy.ndarray
        Shape ``(N,)``: the control on interval ``k``.
    breaks : numpy.ndarray
        Shape ``(N + 1,)``: the node times, ``0`` to ``T``.
    states : numpy.ndarray
        Shape ``(N + 1, n)``: the state at the nodes, columns in the order of
        ``system.states``.
    success : bool
        IPOPT reported ``Solve_Succeeded``.
    status : str
        IPOPT's return status.
    seconds : float
        Wall time of building and solving.
    """

    T: float
    u: np.ndarray
    breaks: np.ndarray
    states: np.ndarray
    success: bool
    status: str
    seconds: float


def _interval(field: ca.Function, n: int, substeps: int) -> ca.Function:
    """``z_{k+1} = Phi(z_k, u_k, h_k, t_k)``: ``substeps`` RK4 steps over a length ``h_k``."""
    z, u, h, t = ca.SX.sym("z", n), ca.SX.sym("u"), ca.SX.sym("h"), ca.SX.sym("t")
    end = rk4_steps(lambda zz, tt: field(zz, u, tt), z, t, h / substeps, substeps)
    return ca.Function("Phi", [z, u, h, t], [end])


def refine_on_free_grid(
    problem: MinTimeLike,
    T: float,
    u: np.ndarray,
    states: np.ndarray,
    *,
    spread: float = 10.0,
    substeps: int = 4,
    ipopt: Mapping[str, object] | None = None,
) -> FreeGridResult:
    """Solve the minimum-time problem on a free grid, from an equal-interval solution.

    Parameters
    ----------
    problem : MinTimeProblem-like
        See :mod:`kalman.export.interop.opti` for the attributes read.
    T, u, states : float, array of shape ``(N,)``, array of shape ``(N + 1, n)``
        A solved equal-interval transcription (:class:`~kalman.export.interop.opti.DirectResult`
        or ``min_time_opti``): its final time, controls and node states, the start.
    spread : float
        Each interval lasts between ``T / (spread N)`` and ``spread T / N``.
    substeps : int
        RK4 steps per interval.
    ipopt : Mapping, optional
        IPOPT options overriding :data:`~kalman.export.interop.opti.IPOPT_OPTIONS`.

    Returns
    -------
    FreeGridResult
    """
    started = time.perf_counter()
    u = np.asarray(u, dtype=float).ravel()
    states = np.asarray(states, dtype=float)
    N, n = u.size, len(problem.system.states)
    if N < 1 or states.shape != (N + 1, n):
        raise ParameterError(
            f"u, states: need shapes (N,) and (N + 1, {n}), got {u.shape} and {states.shape}"
        )
    if not (math.isfinite(spread) and spread > 1):
        raise ParameterError(f"spread: must be a number > 1, got {spread!r}")
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ParameterError(f"substeps: must be an integer >= 1, got {substeps!r}")
    spec = specification(problem)
    step = _interval(spec.field, n, substeps)
    # the interval lengths' constraints before the control's bounds: IPOPT's path depends on
    # the order (the other way round, the oscillator's refinement from (3, 1) stopped at
    # Solved_To_Acceptable_Level, 1.5e-8 from the closed form instead of 1.9e-9)
    opti = ca.Opti()
    T_var, s = opti.variable(), opti.variable(1, N)  # interval k lasts T s_k / N
    u_var, z = opti.variable(1, N), opti.variable(n, N + 1)
    opti.minimize(T_var)
    opti.subject_to(T_var >= 0)
    if spec.t_max is not None:
        opti.subject_to(T_var <= spec.t_max)
    opti.subject_to(opti.bounded(1 / spread, s, spread))
    opti.subject_to(ca.sum2(s) == N)
    opti.subject_to(opti.bounded(spec.u_min, u_var, spec.u_max))
    opti.subject_to(z[:, 0] == spec.z0)
    t = 0
    for k in range(N):
        h = T_var * s[0, k] / N
        opti.subject_to(z[:, k + 1] == step(z[:, k], u_var[0, k], h, t))
        t = t + h
    end_conditions(opti, spec, z)
    opti.set_initial(T_var, float(T))
    opti.set_initial(s, 1.0)
    opti.set_initial(u_var, u)
    opti.set_initial(z, states.T)
    options = dict(IPOPT_OPTIONS)
    options.update(ipopt or {})
    opti.solver("ipopt", {"expand": True, "print_time": False, "error_on_fail": False}, options)
    try:
        solved = opti.solve()
        value = solved.value
    except RuntimeError:  # a failed solve raises in some CasADi versions
        value = opti.debug.value
    status = str(opti.stats().get("return_status", "unknown"))
    T_found = float(value(T_var))
    lengths = T_found * np.asarray(value(s), dtype=float).ravel() / N
    return FreeGridResult(
        T=T_found,
        u=np.asarray(value(u_var), dtype=float).ravel(),
        breaks=np.concatenate([[0.0], np.cumsum(lengths)]),
        states=np.asarray(value(z), dtype=float).T,
        success=status == "Solve_Succeeded",
        status=status,
        seconds=time.perf_counter() - started,
    )
