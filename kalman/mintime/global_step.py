"""A coarse direct transcription of the minimum-time problem: the global step.

The arc search of :mod:`kalman.mintime.search` is local: it finds the
extremals of the arc sequences it enumerates, from the starts it draws.  This
module gives an independent, global view of the same problem, cheap and
coarse: the control is constant on ``N`` equal intervals of ``[0, T]``, the
states at the ``N + 1`` nodes are unknowns, the dynamics are imposed by the
trapezoidal rule, and ``T`` is minimised with SciPy's SLSQP, with exact
constraint Jacobians from the generated code of
:func:`kalman.mintime.propagators.arcs.hamiltonian_numerics` (the fields and their
Jacobians are evaluated at all nodes at once, and written into the band of the
Jacobian by index arrays).

It is run twice by the search:

* from cold starts (:func:`transcribe_min_time`: constant controls, on a ladder
  of final times), before the search: their control profiles show the arc
  structure (bang arcs at the bounds, singular arcs in between), which seeds it;
* from the certified extremal's own control (:func:`refine_transcription`),
  after it: that start stays in the extremal's basin, so its ``T`` measures the
  transcription's own error there, and the cold starts are read against it.

Its optimum is not an extremal of the continuous problem (its error in ``T``
is of the order of the interval length), but its ``T`` is a yardstick: an
arc-search optimum clearly slower than the transcription is not the global
minimum, and a transcription that reaches the extremal's basin from cold starts
found no faster control at its resolution.  What a run established is decided
by :func:`kalman.mintime.global_verdict.global_verdict`.

Notes
-----
The decision vector is ``(z_0, ..., z_N, u_0, ..., u_{N-1}, T)``, ``z_k`` in
the order of ``system.states``: ``n (N + 1) + N + 1`` numbers.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from kalman.codegen.hamiltonian import hamiltonian_numerics
from kalman.errors import ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.propagation import Arc
from kalman.runtime.threads import single_threaded

__all__ = [
    "Transcription",
    "arcs_from_transcription",
    "interior_control",
    "interval_controls",
    "refine_transcription",
    "transcribe_min_time",
]

#: SLSQP iterations per start, and its tolerance
ITERATIONS = 400
TOLERANCE = 1e-10
#: the tolerance of the cold starts run by the search: they seed it with their arc structure
#: and show where the transcription's optima lie, which needs no more (SLSQP creeps towards
#: an optimum with singular arcs: at ``1e-10`` a Figure 3 start takes about 60 iterations, at
#: this one about 20, and its ``T`` is then within ``2e-5`` relative of the converged one)
COLD_TOLERANCE = 1e-6
#: SLSQP iterations of a cold start at that tolerance (the converged ones took at most 60 on the
#: problems of ``benchmarks/bench_singular.py``, Figure 3 and the detour and Dubins tests)
COLD_ITERATIONS = 200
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
        Starts tried and starts that converged (cold and warm).
    cold : int
        Cold starts tried (constant controls, :func:`transcribe_min_time`).
    cold_T : float
        Best ``T`` of the converged cold starts (``nan`` if none).
    warm : bool
        Whether a warm start from an extremal ran (:func:`refine_transcription`).
    warm_T : float
        ``T`` reached from it (``nan`` if it did not run or did not converge).
    reference_T : float
        ``T`` of the extremal it started from.
    """

    N: int
    T: float
    controls: np.ndarray
    states: np.ndarray
    success: bool
    starts: int
    converged: int
    cold_T: float = float("nan")
    cold: int = 0
    warm: bool = False
    warm_T: float = float("nan")
    reference_T: float = float("nan")

    def summary(self) -> str:
        """One line on the global step."""
        head = f"direct transcription (N = {self.N}, trapezoidal, SLSQP)"
        if not self.warm:
            if not self.success:
                return f"{head}: no start converged"
            return f"{head}: T = {self.T:.6g}, {self.converged}/{self.starts} starts converged"
        cold = (
            "no cold start"
            if self.cold == 0
            else f"{self.cold} cold start{'s' if self.cold > 1 else ''}, best T = {self.cold_T:.6g}"
            if self.cold_T == self.cold_T
            else f"{self.cold} cold start{'s' if self.cold > 1 else ''}, none converged"
        )
        warm = (
            f"from the answer's control T = {self.warm_T:.6g}"
            if self.warm_T == self.warm_T
            else "the start from the answer's control did not converge"
        )
        return f"{head}: {cold}; {warm}"


class _Pieces:
    """Objective, constraints and exact Jacobians of the trapezoidal transcription with ``N`` intervals.

    The fields ``f0``, ``f1`` and their Jacobians are evaluated once per point
    at all ``N + 1`` nodes (SLSQP asks for the constraints and then their
    Jacobians at the same point), and the Jacobian of the defects is written
    into its fixed band of a preallocated matrix by index arrays.
    """

    def __init__(self, problem: MinTimeProblem, N: int) -> None:
        self.problem, self.N = problem, N
        self.numerics = hamiltonian_numerics(problem.system, problem.parameters)
        self.n = n = problem.system.dimension
        self.nz = nz = n * (N + 1)
        self.size = size = nz + N + 1
        C = np.array(problem.constrained_indices)
        k = np.arange(N)[:, None, None]
        i = np.arange(n)[None, :, None]
        j = np.arange(n)[None, None, :]
        self._rows = np.broadcast_to(k * n + i, (N, n, n))
        self._left = np.broadcast_to(k * n + j, (N, n, n))
        self._right = self._left + n
        self._rows_u = np.arange(N)[:, None] * n + np.arange(n)[None, :]
        self._cols_u = np.broadcast_to(nz + np.arange(N)[:, None], (N, n))
        self._eye = np.eye(n)
        self._at: np.ndarray | None = None
        self._fields: tuple[np.ndarray, np.ndarray] = ()
        self._jacobians: tuple[np.ndarray, np.ndarray] | None = None
        self._jacobian = np.zeros((N * n + C.size, size))  # the defects' band, then the target's
        self._jacobian[N * n + np.arange(C.size), n * N + C] = 1.0
        self._gradient = np.zeros(size)
        self._gradient[-1] = 1.0
        self.bounds = (
            [(float(v), float(v)) for v in problem.initial_state]
            + [(None, None)] * (n * N)
            + [(problem.u_min, problem.u_max)] * N
            + [(1e-6, problem.t_max)]
        )
        # one equality constraint, the defects and then the terminal residual: SLSQP stacks its
        # constraints in this order anyway, and one callback halves SciPy's wrapping per point
        self.constraints = [{"type": "eq", "fun": self.equalities, "jac": self.equalities_jacobian}]

    def split(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``(Z, U, T)``: the node states ``(N + 1, n)``, the controls ``(N,)`` and ``T``."""
        return X[: self.nz].reshape(self.N + 1, self.n), X[self.nz : -1], X[-1]

    def _evaluate(self, X: np.ndarray) -> None:
        if self._at is None or not np.array_equal(self._at, X):
            Z = X[: self.nz].reshape(self.N + 1, self.n)
            self._at = X.copy()
            self._fields = (self.numerics.drift(Z), self.numerics.input_field(Z))
            self._jacobians = None

    def _rates(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``f(z_k, u_k)``, ``f(z_{k+1}, u_k)`` and ``f1(z_k) + f1(z_{k+1})`` per interval."""
        self._evaluate(X)
        f0, f1 = self._fields
        U = X[self.nz : -1, None]
        return f0[:-1] + U * f1[:-1], f0[1:] + U * f1[1:], f1[:-1] + f1[1:]

    def objective(self, X: np.ndarray) -> float:
        """``T``."""
        return X[-1]

    def gradient(self, X: np.ndarray) -> np.ndarray:
        """``dT/dX``."""
        return self._gradient

    def defects(self, X: np.ndarray) -> np.ndarray:
        """``z_{k+1} - z_k - h/2 (f(z_k, u_k) + f(z_{k+1}, u_k))``, ``h = T/N``, flattened."""
        Z, _, T = self.split(X)
        fa, fb, _ = self._rates(X)
        return (Z[1:] - Z[:-1] - 0.5 * T / self.N * (fa + fb)).ravel()

    def defects_jacobian(self, X: np.ndarray) -> np.ndarray:
        """The exact Jacobian of :meth:`defects`, shape ``(N n, size)``."""
        self._fill_jacobian(X)
        return self._jacobian[: self.N * self.n].copy()

    def _fill_jacobian(self, X: np.ndarray) -> None:
        """Write the Jacobian of the defects at ``X`` into its band of ``self._jacobian``."""
        fa, fb, g = self._rates(X)
        if self._jacobians is None:
            Z = X[: self.nz].reshape(self.N + 1, self.n)
            self._jacobians = (self.numerics.drift_jacobian(Z), self.numerics.input_jacobian(Z))
        J0, J1 = self._jacobians
        U, h = X[self.nz : -1, None, None], X[-1] / self.N
        D = self._jacobian[: self.N * self.n]  # the band's entries are all rewritten: no zeroing
        D[self._rows, self._left] = -self._eye - 0.5 * h * (J0[:-1] + U * J1[:-1])
        D[self._rows, self._right] = self._eye - 0.5 * h * (J0[1:] + U * J1[1:])
        D[self._rows_u, self._cols_u] = -0.5 * h * g
        D[:, -1] = (-0.5 / self.N * (fa + fb)).ravel()

    def equalities(self, X: np.ndarray) -> np.ndarray:
        """:meth:`defects` and then :meth:`terminal`, one vector."""
        return np.concatenate([self.defects(X), self.terminal(X)])

    def equalities_jacobian(self, X: np.ndarray) -> np.ndarray:
        """The exact Jacobian of :meth:`equalities` (the target's rows are constant)."""
        self._fill_jacobian(X)
        return self._jacobian.copy()

    def terminal(self, X: np.ndarray) -> np.ndarray:
        """The terminal residual at ``z_N``."""
        return self.problem.terminal_residual(X[self.n * self.N : self.nz][None, :])[0]

    def violation(self, X: np.ndarray) -> float:
        """Largest constraint residual at ``X``."""
        return max(np.max(np.abs(self.defects(X))), np.max(np.abs(self.terminal(X))))

    def solve(
        self, X0: np.ndarray, tolerance: float = TOLERANCE, iterations: int = ITERATIONS
    ) -> np.ndarray | None:
        """SLSQP from ``X0``; the point reached if it is feasible (:data:`FEASIBILITY`), else ``None``.

        A start that SLSQP ends as converged at a tolerance looser than
        :data:`TOLERANCE` but not yet feasible is carried on at :data:`TOLERANCE`.
        """
        from scipy.optimize import minimize

        if not np.all(np.isfinite(X0)):
            return None
        # SciPy's own BLAS, loaded by the import above, is limited too (kalman.runtime.threads)
        with np.errstate(all="ignore"), single_threaded():
            result = minimize(
                self.objective,
                X0,
                jac=self.gradient,
                bounds=self.bounds,
                constraints=self.constraints,
                method="SLSQP",
                options={"maxiter": iterations, "ftol": tolerance},
            )
        X = result.x
        if not np.all(np.isfinite(X)) or X[-1] <= 0:
            return None
        if self.violation(X) > FEASIBILITY:
            # stopped by the loose tolerance before it was feasible: carry on at the tight one
            # (not after a failed line search or the iteration limit: those do not recover)
            converged = result.status == 0 and tolerance > TOLERANCE
            return self.solve(X, TOLERANCE) if converged else None
        return X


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
    problem: MinTimeProblem,
    N: int = 40,
    time_scale: float = 1.0,
    tolerance: float = TOLERANCE,
    iterations: int = ITERATIONS,
) -> Transcription:
    """Minimise ``T`` over the trapezoidal transcription with ``N`` intervals from cold starts.

    Parameters
    ----------
    problem : MinTimeProblem
    N : int
        Control intervals (``>= 4``).
    time_scale : float
        Typical final time.  The starts use the constant controls ``u_min/2``,
        ``0`` and ``u_max/2`` with ``T`` on the ladder ``2^k * time_scale``,
        ``k = 0, 1, ...`` (at most :data:`LADDER` rungs, capped by ``t_max``),
        climbing until a rung where a start converges: a target that needs a
        detour much longer than the time scale is found too.
    tolerance, iterations : float, int
        SLSQP's ``ftol`` and iteration limit per start (:data:`TOLERANCE`,
        :data:`ITERATIONS`; the search uses :data:`COLD_TOLERANCE` and
        :data:`COLD_ITERATIONS`).

    Returns
    -------
    Transcription
    """
    if isinstance(N, bool) or not isinstance(N, int) or N < 4:
        raise ParameterError(f"N: must be an integer >= 4, got {N!r}")
    controls = (0.5 * problem.u_min, 0.0, 0.5 * problem.u_max)
    pieces = _Pieces(problem, N)
    best = None
    starts = converged = 0
    for rung in range(LADDER):
        T = time_scale * 2.0**rung
        last = problem.t_max is not None and T >= problem.t_max
        if last:
            T = problem.t_max  # the last rung: longer ones are not admissible
        for u in controls:
            starts += 1
            X = pieces.solve(_start(problem, pieces.numerics, N, u, T), tolerance, iterations)
            if X is None:
                continue
            converged += 1
            if best is None or X[-1] < best[-1]:
                best = X
        if converged or last:
            break
    if best is None:
        n = problem.system.dimension
        return Transcription(
            N, float("nan"), np.full(N, np.nan), np.full((N + 1, n), np.nan), False, starts, 0
        )
    Z, U, T = pieces.split(best)
    return Transcription(
        N, float(T), U.copy(), Z.copy(), True, starts, converged, cold_T=float(T), cold=starts
    )


def interval_controls(problem: MinTimeProblem, states: np.ndarray, T: float) -> np.ndarray:
    """The control on each interval that best fits the trapezoidal rule to ``states`` at the nodes.

    For ``f = f0 + u f1`` the defect of interval ``k`` is affine in ``u_k``;
    its least-squares root, clipped to ``[u_min, u_max]``, is the control.
    On a bang interval of an exact trajectory it is the bound (up to the
    rule's error), and on a singular or switching interval the mean control.
    """
    numerics = hamiltonian_numerics(problem.system, problem.parameters)
    h = T / (len(states) - 1)
    f0, f1 = numerics.drift(states), numerics.input_field(states)
    rest = states[1:] - states[:-1] - 0.5 * h * (f0[:-1] + f0[1:])
    g = 0.5 * h * (f1[:-1] + f1[1:])
    weight = np.einsum("ki,ki->k", g, g)
    u = np.einsum("ki,ki->k", rest, g) / np.where(weight > 0, weight, 1.0)
    middle = 0.5 * (problem.u_min + problem.u_max)
    return np.clip(np.where(weight > 0, u, middle), problem.u_min, problem.u_max)


def refine_transcription(
    problem: MinTimeProblem,
    cold: Transcription | None,
    N: int,
    states: np.ndarray,
    reference_T: float,
) -> Transcription:
    """The transcription warm-started from an extremal's states at the ``N + 1`` nodes.

    ``states`` are the extremal's states at ``k T/N`` (``T = reference_T``);
    the controls are :func:`interval_controls`.  SLSQP from that point stays
    in the extremal's basin, so its ``T`` (:attr:`Transcription.warm_T`)
    measures the transcription's own error at this extremal, against which
    the cold starts of ``cold`` are read (:mod:`kalman.mintime.global_verdict`).

    Returns
    -------
    Transcription
        ``cold`` with the warm start added (the best point of either).
    """
    pieces = _Pieces(problem, N)
    X0 = np.concatenate(
        [states.ravel(), interval_controls(problem, states, reference_T), [reference_T]]
    )
    X = pieces.solve(X0)
    n = problem.system.dimension
    base = cold or Transcription(
        N, float("nan"), np.full(N, np.nan), np.full((N + 1, n), np.nan), False, 0, 0
    )
    extra = {"warm": True, "warm_T": float("nan") if X is None else float(X[-1])}
    extra["reference_T"] = float(reference_T)
    if X is None or (base.success and base.T <= X[-1]):
        return dataclasses.replace(
            base, starts=base.starts + 1, converged=base.converged + (X is not None), **extra
        )
    Z, U, T = pieces.split(X)
    return dataclasses.replace(
        base,
        T=float(T),
        controls=U.copy(),
        states=Z.copy(),
        success=True,
        starts=base.starts + 1,
        converged=base.converged + 1,
        **extra,
    )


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
