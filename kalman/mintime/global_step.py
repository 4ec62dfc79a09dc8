"""A coarse direct transcription of the minimum-time problem: the global step.

The arc search of :mod:`kalman.mintime.search` is local: it finds the
extremals of the arc sequences it enumerates, from the starts it draws.  This
module gives an independent, global view of the same problem, cheap and
coarse: the control is constant on ``N`` equal intervals of ``[0, T]``, the
states at the ``N + 1`` nodes are unknowns, the dynamics are imposed by the
trapezoidal rule, and ``T`` is minimised with SciPy's SLSQP from a few
constant-control starts, with exact constraint Jacobians from the generated
code of :func:`kalman.mintime.propagators.arcs.hamiltonian_numerics`.

Its optimum is not an extremal of the continuous problem (its error in ``T``
is of the order of the interval length), but its control profile shows the
arc structure (bang arcs at the bounds, singular arcs in between), which
seeds the arc search, and its ``T`` is a yardstick: an arc-search optimum
clearly slower than the transcription is not the global minimum, and the
solver says so (:attr:`kalman.mintime.search.MinTimeSolution.optimality`).

Notes
-----
The decision vector is ``(z_0, ..., z_N, u_0, ..., u_{N-1}, T)``, ``z_k`` in
the order of ``system.states``: ``n (N + 1) + N + 1`` numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kalman.codegen.hamiltonian import hamiltonian_numerics
from kalman.errors import ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.propagation import Arc

__all__ = ["Transcription", "arcs_from_transcription", "interior_control", "transcribe_min_time"]

#: SLSQP iterations per start, and its tolerance
ITERATIONS = 400
TOLERANCE = 1e-10
#: largest constraint residual of an accepted transcription optimum
FEASIBILITY = 1e-7
#: rungs of the ladder of starting final times (``2^k`` times the time scale)
LADDER = 7
#: a control within this fraction of ``u_max - u_min`` of a bound is at that bound
BOUND_FRACTION = 1e-3


@dataclass(frozen=True)
class Transcription:
    """The best point of a coarse direct transcription.

    Attributes
    ----------
    N : int
        Control intervals.
    T : float
        Final time (``nan`` when no start converged).
    controls : numpy.ndarray
        Shape ``(N,)``: the control on ``[k T/N, (k + 1) T/N)``.
    states : numpy.ndarray
        Shape ``(N + 1, n)``: the states at the nodes.
    success : bool
        Some start converged to a feasible point (constraints within ``FEASIBILITY``).
    starts, converged : int
        Starts tried and starts that converged.
    """

    N: int
    T: float
    controls: np.ndarray
    states: np.ndarray
    success: bool
    starts: int
    converged: int

    def summary(self) -> str:
        """One line on the global step."""
        if not self.success:
            return f"direct transcription (N = {self.N}, trapezoidal, SLSQP): no start converged"
        return (
            f"direct transcription (N = {self.N}, trapezoidal, SLSQP): T = {self.T:.6g}, "
            f"{self.converged}/{self.starts} starts converged"
        )


def _pieces(problem: MinTimeProblem, N: int):
    """Objective, constraints and their Jacobians of the trapezoidal transcription."""
    numerics = hamiltonian_numerics(problem.system, problem.parameters)
    n = problem.system.dimension
    size = n * (N + 1) + N + 1
    z0 = problem.initial_state
    C = np.array(problem.constrained_indices)

    def split(X):
        return X[: n * (N + 1)].reshape(N + 1, n), X[n * (N + 1) : -1], X[-1]

    def defects(X):
        Z, U, T = split(X)
        h = T / N
        fa = numerics.field(Z[:-1], U)
        fb = numerics.field(Z[1:], U)
        return (Z[1:] - Z[:-1] - 0.5 * h * (fa + fb)).ravel()

    def defects_jacobian(X):
        Z, U, T = split(X)
        h = T / N
        eye = np.eye(n)
        Ja = numerics.drift_jacobian(Z[:-1]) + U[:, None, None] * numerics.input_jacobian(Z[:-1])
        Jb = numerics.drift_jacobian(Z[1:]) + U[:, None, None] * numerics.input_jacobian(Z[1:])
        ga = numerics.input_field(Z[:-1])
        gb = numerics.input_field(Z[1:])
        fa = numerics.field(Z[:-1], U)
        fb = numerics.field(Z[1:], U)
        D = np.zeros((N * n, size))
        for k in range(N):
            rows = slice(k * n, (k + 1) * n)
            D[rows, k * n : (k + 1) * n] = -eye - 0.5 * h * Ja[k]
            D[rows, (k + 1) * n : (k + 2) * n] = eye - 0.5 * h * Jb[k]
            D[rows, n * (N + 1) + k] = -0.5 * h * (ga[k] + gb[k])
            D[rows, -1] = -0.5 / N * (fa[k] + fb[k])
        return D

    def terminal(X):
        Z, _, _ = split(X)
        return problem.terminal_residual(Z[-1][None, :])[0]

    def terminal_jacobian(X):
        D = np.zeros((C.size, size))
        D[np.arange(C.size), n * N + C] = 1.0
        return D

    def objective(X):
        return X[-1]

    def gradient(X):
        g = np.zeros(size)
        g[-1] = 1.0
        return g

    bounds = (
        [(float(v), float(v)) for v in z0]
        + [(None, None)] * (n * N)
        + [(problem.u_min, problem.u_max)] * N
        + [(1e-6, problem.t_max)]
    )
    constraints = [
        {"type": "eq", "fun": defects, "jac": defects_jacobian},
        {"type": "eq", "fun": terminal, "jac": terminal_jacobian},
    ]
    return objective, gradient, bounds, constraints, defects, terminal, split, numerics


def _start(problem: MinTimeProblem, numerics, N: int, u: float, T: float) -> np.ndarray:
    """The states of the constant control ``u`` on ``[0, T]`` (explicit midpoint rule)."""
    n = problem.system.dimension
    Z = np.empty((N + 1, n))
    Z[0] = problem.initial_state
    h = T / N
    for k in range(N):
        z = Z[k][None, :]
        mid = z + 0.5 * h * numerics.field(z, np.array([u]))
        Z[k + 1] = (z + h * numerics.field(mid, np.array([u])))[0]
    return np.concatenate([Z.ravel(), np.full(N, u), [T]])


def transcribe_min_time(
    problem: MinTimeProblem, N: int = 40, time_scale: float = 1.0
) -> Transcription:
    """Minimise ``T`` over the trapezoidal transcription with ``N`` intervals (the global step).

    Parameters
    ----------
    problem : MinTimeProblem
    N : int
        Control intervals (``>= 4``).
    time_scale : float
        Typical final time.  The starts use the constant controls ``u_min/2``,
        ``0`` and ``u_max/2`` with ``T`` on the ladder ``2^k * time_scale``,
        ``k = 0, 1, ...`` (at most :data:`LADDER` rungs, capped by ``t_max``),
        climbing until the rung after the first one where a start converges:
        a target that needs a detour much longer than the time scale is found too.

    Returns
    -------
    Transcription
    """
    from scipy.optimize import minimize

    if isinstance(N, bool) or not isinstance(N, int) or N < 4:
        raise ParameterError(f"N: must be an integer >= 4, got {N!r}")
    objective, gradient, bounds, constraints, defects, terminal, split, numerics = _pieces(
        problem, N
    )
    best = None
    starts = converged = 0
    last_rung = LADDER - 1
    for rung in range(LADDER):
        if rung > last_rung:
            break
        T = time_scale * 2.0**rung
        if problem.t_max is not None and T >= problem.t_max:
            T, last_rung = problem.t_max, rung  # the last rung: longer ones are not admissible
        for u in (0.5 * problem.u_min, 0.0, 0.5 * problem.u_max):
            starts += 1
            X0 = _start(problem, numerics, N, u, T)
            if not np.all(np.isfinite(X0)):
                continue
            with np.errstate(all="ignore"):
                result = minimize(
                    objective,
                    X0,
                    jac=gradient,
                    bounds=bounds,
                    constraints=constraints,
                    method="SLSQP",
                    options={"maxiter": ITERATIONS, "ftol": TOLERANCE},
                )
            X = result.x
            if not np.all(np.isfinite(X)):
                continue
            violation = max(np.max(np.abs(defects(X))), np.max(np.abs(terminal(X))))
            if violation > FEASIBILITY or X[-1] <= 0:
                continue
            converged += 1
            last_rung = min(last_rung, rung + 1)
            if best is None or X[-1] < best[-1]:
                best = X
    n = problem.system.dimension
    if best is None:
        return Transcription(
            N, float("nan"), np.full(N, np.nan), np.full((N + 1, n), np.nan), False, starts, 0
        )
    Z, U, T = split(best)
    return Transcription(N, float(T), U.copy(), Z.copy(), True, starts, converged)


def arcs_from_transcription(
    problem: MinTimeProblem,
    transcription: Transcription,
    singular: bool = True,
    split: bool = False,
) -> tuple[Arc, ...]:
    """The arc sequence a transcription's control profile suggests (a seed for the arc search).

    An interval whose control lies within ``BOUND_FRACTION (u_max - u_min)``
    of a bound is a bang interval.  Any other is singular (with ``singular``),
    or, with ``split``, the bang-bang reading of a switch inside the interval:
    a piece at ``u_min`` and a piece at ``u_max`` whose durations average to
    the interval's control, the piece that continues the previous interval
    first; otherwise it is given to the nearer bound.  Runs of equal kinds
    become arcs; a run of a single interval between two runs of the same kind
    is absorbed by them.
    """
    if not transcription.success:
        return ()
    width = problem.u_max - problem.u_min
    h = transcription.T / transcription.N
    pieces: list[list] = []  # [kind, duration]
    for u in transcription.controls:
        if u >= problem.u_max - BOUND_FRACTION * width:
            pieces.append(["max", h])
        elif u <= problem.u_min + BOUND_FRACTION * width:
            pieces.append(["min", h])
        elif split:
            at_max = (u - problem.u_min) / width * h
            order = ["max", "min"] if pieces and pieces[-1][0] == "max" else ["min", "max"]
            pieces += [[k, at_max if k == "max" else h - at_max] for k in order]
        elif singular:
            pieces.append(["singular", h])
        else:
            pieces.append(["max" if u > 0.5 * (problem.u_min + problem.u_max) else "min", h])
    if not split:
        for k in range(1, len(pieces) - 1):
            if pieces[k - 1][0] == pieces[k + 1][0] != pieces[k][0]:
                pieces[k][0] = pieces[k - 1][0]
    runs: list[list] = []
    for kind, duration in pieces:
        if runs and runs[-1][0] == kind:
            runs[-1][1] += duration
        else:
            runs.append([kind, duration])
    return tuple(
        Arc(kind, duration, problem.bound(kind) if kind != "singular" else float("nan"))
        for kind, duration in runs
    )


def interior_control(problem: MinTimeProblem, transcription: Transcription) -> float | None:
    """The mean control of the intervals off the bounds (the singular ones), ``None`` if none.

    A stand-in constant for singular arcs in costate form while the search
    first reaches the target without a costate.
    """
    if not transcription.success:
        return None
    width = problem.u_max - problem.u_min
    u = transcription.controls
    inside = (u < problem.u_max - BOUND_FRACTION * width) & (
        u > problem.u_min + BOUND_FRACTION * width
    )
    return float(np.mean(u[inside])) if inside.any() else None
