"""Clouds of perturbed trajectories around a reference.

Local controllability around ``(zbar, ubar)`` means that small controls
``ubar + v`` reach a neighbourhood of ``zbar(T)``.  The deviations
``z(T) - zbar(T)`` under many random small controls (sums of two random
sines, :class:`RandomControl`) form a cloud; this module measures its shape:

* :func:`principal_spread` -- the principal standard deviations of the cloud in
  chosen coordinates (a flat cloud has a tiny smallest one);
* :func:`amplitude_exponent` -- how the spread along a principal axis scales
  with the perturbation amplitude (``1`` for a direction reached at first
  order, ``2`` for one reached only at second order);
* :func:`kalman_range` -- the column space of the (partial) Kalman matrix
  ``(B | B_1 | ... )`` at the reference state, the directions the
  linearisation reaches, to compare with the cloud.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.analysis.controllability import kalman_matrix
from kalman.analysis.linearise import linearise
from kalman.codegen.scalar_functions import lambdified
from kalman.errors import ModelError, ParameterError
from kalman.simulation.batched import simulate_batch
from kalman.simulation.controls import SmoothControl
from kalman.simulation.simulate import simulate
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "Cloud",
    "KalmanRange",
    "RandomControl",
    "PrincipalSpread",
    "amplitude_exponent",
    "uniform_draws",
    "controllability_cloud",
    "kalman_range",
    "principal_spread",
    "subspace_angle",
]

#: Number of parameters of one draw: ``u1, u2, omega1, omega2, phi1, phi2``.
DRAW_SIZE = 6


def _appendix_c_control(
    reference: float,
    draw: Sequence,
    amplitude: float,
    frequencies: tuple[float, float],
    t: float | np.ndarray,
    sin: Callable,
) -> float | np.ndarray:
    """``ubar + a (u1 sin(f1 w1 t + phi1) + u2 sin(f2 w2 t + phi2))``; ``draw`` entries may be arrays."""
    u1, u2, w1, w2, phi1, phi2 = draw
    f1, f2 = frequencies
    return reference + amplitude * (u1 * sin(f1 * w1 * t + phi1) + u2 * sin(f2 * w2 * t + phi2))


@dataclass(frozen=True)
class RandomControl:
    """``ubar + a (u1 sin(f1 w1 t + phi1) + u2 sin(f2 w2 t + phi2))`` (``app:controllability``).

    Attributes
    ----------
    reference : float
        ``ubar``.
    draw : tuple of float
        ``(u1, u2, w1, w2, phi1, phi2)``.
    amplitude : float
        ``a``.
    frequencies : (float, float)
        ``(f1, f2)``.
    """

    reference: float
    draw: tuple[float, ...]
    amplitude: float
    frequencies: tuple[float, float]

    def __post_init__(self) -> None:
        draw = tuple(numeric_parameter("draw", v) for v in self.draw)
        if len(draw) != DRAW_SIZE:
            raise ParameterError(f"draw: needs {DRAW_SIZE} numbers, got {len(draw)}")
        frequencies = tuple(numeric_parameter("frequencies", v) for v in self.frequencies)
        if len(frequencies) != 2:
            raise ParameterError(f"frequencies: needs two numbers, got {len(frequencies)}")
        object.__setattr__(self, "reference", numeric_parameter("reference", self.reference))
        object.__setattr__(self, "draw", draw)
        object.__setattr__(self, "amplitude", numeric_parameter("amplitude", self.amplitude))
        object.__setattr__(self, "frequencies", frequencies)

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        """The control at ``t`` (``math`` for a scalar, NumPy for an array)."""
        sin = np.sin if isinstance(t, np.ndarray) else math.sin
        return _appendix_c_control(
            self.reference, self.draw, self.amplitude, self.frequencies, t, sin
        )

    def control(self) -> SmoothControl:
        """As a :class:`~kalman.simulation.simulate.SmoothControl` (smooth: no breakpoints)."""
        return SmoothControl(self)


@dataclass(frozen=True)
class Cloud:
    """A reference trajectory and trajectories under perturbed controls.

    Attributes
    ----------
    t : numpy.ndarray
        Sample times, shape ``(m,)``, from ``0`` to the final time.
    reference : numpy.ndarray
        ``zbar`` at the sample times, shape ``(m, n)``.
    perturbed : numpy.ndarray
        ``z`` for every control, shape ``(k, m, n)``.
    states : tuple of str
    reference_control : float
        ``ubar``.
    """

    t: np.ndarray
    reference: np.ndarray
    perturbed: np.ndarray
    states: tuple[str, ...]
    reference_control: float

    @property
    def deviations(self) -> np.ndarray:
        """``z(T) - zbar(T)`` for every control, shape ``(k, n)``."""
        return self.perturbed[:, -1, :] - self.reference[-1]

    def columns(self, names: Sequence[str]) -> list[int]:
        """Positions of the named states."""
        unknown = [n for n in names if n not in self.states]
        if unknown or not names:
            raise ModelError(f"names: unknown or missing state names {list(names)}")
        return [self.states.index(n) for n in names]

    def path_length(self, position: Sequence[str] = ("x", "y")) -> float:
        """Length of the reference path in the given coordinates (chord sum)."""
        ref = self.reference[:, self.columns(position)]
        return float(np.sum(np.linalg.norm(np.diff(ref, axis=0), axis=1)))

    def largest_deviation(self, position: Sequence[str] = ("x", "y")) -> float:
        """``max_{k, t} |z_k(t) - zbar(t)|`` in the given coordinates."""
        cols = self.columns(position)
        gaps = self.perturbed[:, :, cols] - self.reference[None, :, cols]
        return float(np.max(np.linalg.norm(gaps, axis=2)))


def controllability_cloud(
    system: ControlSystem,
    z0: Sequence[float],
    reference_control: float,
    parameters: Mapping[str, float],
    *,
    t_final: float = 1.0,
    count: int = 100,
    seed: int = 0,
    amplitude: float,
    frequencies: tuple[float, float],
    points: int = 101,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> Cloud:
    """Trajectories of a single-input ``system`` under ``count`` random controls around ``ubar``.

    The controls are :class:`RandomControl` with draws from
    :func:`uniform_draws` (``count``, ``seed``) and the given amplitude and
    frequency multipliers;
    the reference is the trajectory under the constant ``ubar``.  The paper
    does not state the final time; ``t_final`` defaults to ``1``.  The
    perturbed trajectories are integrated together
    (:func:`kalman.simulation.batched.simulate_batch`), each to ``rtol``, ``atol``.
    """
    if len(system.controls) != 1:
        raise ModelError("system: a controllability cloud needs exactly one control")
    ubar = numeric_parameter("reference_control", reference_control)
    t_final = numeric_parameter("t_final", t_final)
    if t_final <= 0:
        raise ParameterError(f"t_final: must be positive, got {t_final!r}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ParameterError(f"points: must be an integer >= 2, got {points!r}")
    times = np.linspace(0.0, t_final, points)
    run = lambda control: simulate(
        system, control, z0, (0.0, t_final), parameters, t_eval=times, rtol=rtol, atol=atol
    )
    reference = run(ubar)
    draws = uniform_draws(count, seed)
    first = RandomControl(ubar, tuple(draws[0]), amplitude, frequencies)  # validated
    columns = tuple(draws.T)
    perturbed = simulate_batch(
        system,
        lambda t: _appendix_c_control(ubar, columns, first.amplitude, first.frequencies, t, np.sin),
        np.repeat(reference.z[:1], count, axis=0),
        times,
        parameters,
        rtol=rtol,
        atol=atol,
    )
    return Cloud(
        t=reference.t,
        reference=np.asarray(reference.z, dtype=float),
        perturbed=perturbed,
        states=reference.names,
        reference_control=ubar,
    )


@dataclass(frozen=True)
class PrincipalSpread:
    """Principal standard deviations and axes of a cloud of points.

    Attributes
    ----------
    deviations : numpy.ndarray
        Principal standard deviations, decreasing (square roots of the
        eigenvalues of the sample covariance), shape ``(d,)``.
    axes : numpy.ndarray
        Unit principal axes as rows, in the same order, shape ``(d, d)``.
    names : tuple of str
        The coordinates.
    """

    deviations: np.ndarray
    axes: np.ndarray
    names: tuple[str, ...]

    @property
    def ratio(self) -> float:
        """Smallest over largest principal standard deviation (0 for a degenerate cloud)."""
        top = float(self.deviations[0])
        return float(self.deviations[-1]) / top if top > 0 else 0.0

    @property
    def thin_axis(self) -> np.ndarray:
        """The principal axis of the smallest spread."""
        return self.axes[-1]

    @property
    def main_axis(self) -> np.ndarray:
        """The principal axis of the largest spread."""
        return self.axes[0]


def principal_spread(cloud: Cloud, names: Sequence[str]) -> PrincipalSpread:
    """The principal spread of ``cloud.deviations`` in the named coordinates (e.g. ``("x", "y")``).

    Coordinates are used as they are (lengths and radians, unscaled).  Axes
    are normalised to a non-negative largest-magnitude entry, so they are
    deterministic.
    """
    cols = cloud.columns(names)
    points = cloud.deviations[:, cols]
    if points.shape[0] < 2:
        raise ParameterError("cloud: needs at least two perturbed trajectories")
    centred = points - points.mean(axis=0)
    _, singular, vt = np.linalg.svd(centred, full_matrices=True)
    full = np.zeros(len(cols))
    full[: singular.size] = singular
    signs = np.sign(vt[np.arange(vt.shape[0]), np.argmax(np.abs(vt), axis=1)])
    return PrincipalSpread(
        deviations=full / math.sqrt(points.shape[0] - 1),
        axes=vt * signs[:, None],
        names=tuple(names),
    )


def amplitude_exponent(
    larger: PrincipalSpread, smaller: PrincipalSpread, factor: float
) -> np.ndarray:
    """``log(larger / smaller) / log(factor)`` for each principal standard deviation.

    ``larger`` and ``smaller`` are spreads of clouds with the same draws and
    amplitudes in the ratio ``factor > 1``; an exponent near ``1`` marks a
    direction reached at first order in the amplitude, near ``2`` one reached
    only at second order.
    """
    factor = numeric_parameter("factor", factor)
    if factor <= 1:
        raise ParameterError(f"factor: must be > 1, got {factor!r}")
    if larger.deviations.shape != smaller.deviations.shape:
        raise ParameterError("smaller: must be a spread in the same coordinates as larger")
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(larger.deviations / smaller.deviations) / math.log(factor)


@dataclass(frozen=True)
class KalmanRange:
    """The column space of a (partial) Kalman matrix at one reference state.

    Attributes
    ----------
    basis : numpy.ndarray
        Orthonormal basis of the numerical column space, as rows, shape ``(rank, p)``.
    singular_values : numpy.ndarray
        Singular values of the matrix, decreasing.
    rank : int
        Numerical rank (singular values above ``tolerance`` times the largest).
    names : tuple of str
        The rows kept (the states of a partial Kalman matrix).
    """

    basis: np.ndarray
    singular_values: np.ndarray
    rank: int
    names: tuple[str, ...]

    def normal(self) -> np.ndarray:
        """A unit vector orthogonal to the range (for a rank ``p - 1`` range)."""
        if self.rank != len(self.names) - 1:
            raise ModelError(
                f"range: has rank {self.rank}, a normal needs rank {len(self.names) - 1}"
            )
        _, _, vt = np.linalg.svd(self.basis, full_matrices=True)
        return vt[-1]


_KALMAN_FUNCTIONS: dict[tuple, object] = {}


def _kalman_function(system: ControlSystem, reference_control: float):
    """``K(t, z, p)`` lambdified, cached by the system's content and ``ubar``."""
    key = (system.field, system.states, system.controls, system.parameters, reference_control)
    if key not in _KALMAN_FUNCTIONS:
        lin = linearise(system, sp.nsimplify(reference_control))
        args = [system.time, system.states, system.parameters]
        _KALMAN_FUNCTIONS[key] = lambdified(args, kalman_matrix(lin), backend="numpy")
    return _KALMAN_FUNCTIONS[key]


def kalman_range(
    system: ControlSystem,
    reference_control: float,
    state: Sequence[float],
    parameters: Mapping[str, float],
    *,
    names: Sequence[str] | None = None,
    t: float = 0.0,
    tolerance: float = 1e-9,
) -> KalmanRange:
    """The range of ``(B | B_1 | ... | B_{n-1})`` at ``state`` (rows ``names`` only).

    The Kalman matrix of :func:`kalman.analysis.controllability.kalman_matrix` about
    the constant ``ubar``, in the state symbols (standing for the reference
    state), is evaluated at ``state`` and time ``t``.  For analytic data its
    columns at the final time span the directions the linearisation reaches.
    """
    ubar = numeric_parameter("reference_control", reference_control)
    names = tuple(s.name for s in system.states) if names is None else tuple(names)
    rows = system.state_indices(names)
    values = system.parameter_values(parameters)
    z = [numeric_parameter("state", v) for v in state]
    if len(z) != system.dimension:
        raise ModelError(f"state: needs {system.dimension} values, got {len(z)}")
    K = np.asarray(_kalman_function(system, ubar)(t, z, values), dtype=float)[list(rows), :]
    u, s, _ = np.linalg.svd(K)
    rank = int(np.sum(s > tolerance * s[0])) if s.size and s[0] > 0 else 0
    return KalmanRange(basis=u[:, :rank].T, singular_values=s, rank=rank, names=names)


def subspace_angle(vector: Sequence[float], basis: np.ndarray) -> float:
    """Angle (radians, in ``[0, pi/2]``) between a vector and the span of the rows of ``basis``."""
    v = np.asarray(vector, dtype=float)
    norm = np.linalg.norm(v)
    if norm == 0:
        raise ParameterError("vector: must be non-zero")
    q, _ = np.linalg.qr(np.asarray(basis, dtype=float).T)
    unit = v / norm
    along = q @ (q.T @ unit)
    return float(math.atan2(np.linalg.norm(unit - along), np.linalg.norm(along)))


def uniform_draws(count: int, seed: int) -> np.ndarray:
    """``count`` draws of ``(u1, u2, w1, w2, phi1, phi2)``, uniform in ``[-1, 1]``, seeded.

    Uses ``numpy.random.default_rng(seed)``; the result has shape ``(count, 6)``.
    """
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ParameterError(f"count: must be a positive integer, got {count!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ParameterError(f"seed: must be a non-negative integer, got {seed!r}")
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(count, DRAW_SIZE))
