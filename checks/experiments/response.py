"""Finite flow response times, in dimensional units.

A shear rate that switches between levels cannot jump: a real device ramps
it over a response time.  :func:`ramped_switching` builds such a
piecewise-linear policy; :func:`dimensional_trajectory` simulates the
dimensionless system and rescales the result to physical
units; :func:`response_time_study` compares the endpoints reached with
several response times.

Nondimensionalisation: with a length unit ``L`` and the swimming speed
``V``, time is measured in ``L / V`` and the shear rate ``gamma`` (1/s)
becomes ``u = gamma L / V``.  For a linear shear the dimensional equations
``X' = V cos(theta) + gamma Y, Y' = V sin(theta), theta' = gamma (E cos 2 theta - 1)/2``
contain no length, so the dimensional trajectory does not depend on the
choice of ``L`` (the body length or the semi-major axis).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from kalman.errors import ModelError, ParameterError
from kalman.simulation.controls import (
    Control,
    PiecewiseConstant,
    PiecewiseLinear,
    SmoothControl,
    as_control,
)
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import Trajectory
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "DimensionalRun",
    "ResponseStudy",
    "Scales",
    "dimensional_trajectory",
    "ramped_switching",
    "rescale_control",
    "response_time_study",
]


@dataclass(frozen=True)
class Scales:
    """Physical units of a dimensionless swimmer model.

    Attributes
    ----------
    length : float
        The length unit ``L`` (e.g. micrometres per model length unit).
    speed : float
        The swimming speed ``V``, in ``length`` units per second; the model's speed is 1.
    """

    length: float
    speed: float

    def __post_init__(self) -> None:
        for name in ("length", "speed"):
            value = numeric_parameter(name, getattr(self, name))
            if value <= 0:
                raise ParameterError(f"{name}: must be positive, got {value!r}")
            object.__setattr__(self, name, value)

    @property
    def time(self) -> float:
        """The time unit ``L / V`` in seconds."""
        return self.length / self.speed


def ramped_switching(
    switch_times: Sequence[float], levels: Sequence[float], ramp: float
) -> PiecewiseLinear:
    """A control that holds ``levels[0]`` and, from each ``switch_times[i]``, ramps linearly to ``levels[i + 1]`` over ``ramp``.

    Parameters
    ----------
    switch_times : sequence of float
        Strictly increasing times at which each change starts.
    levels : sequence of float
        One more level than switches.
    ramp : float
        The response time, positive and shorter than every gap between switches.
    """
    starts = tuple(numeric_parameter("switch_times", s) for s in switch_times)
    values = tuple(numeric_parameter("levels", v) for v in levels)
    ramp = numeric_parameter("ramp", ramp)
    if not starts:
        raise ParameterError("switch_times: needs at least one switch")
    if len(values) != len(starts) + 1:
        raise ParameterError(
            f"levels: needs one more level than switches ({len(starts) + 1}), got {len(values)}"
        )
    if ramp <= 0:
        raise ParameterError(f"ramp: must be positive, got {ramp!r}")
    if any(b - a <= ramp for a, b in pairwise(starts)):
        raise ParameterError(f"ramp: must be shorter than every gap between switches, got {ramp}")
    knots, knot_values = [], []
    for k, start in enumerate(starts):
        knots += [start, start + ramp]
        knot_values += [values[k], values[k + 1]]
    return PiecewiseLinear(tuple(knots), tuple(knot_values))


def rescale_control(control: object, time_unit: float) -> Control:
    """The dimensionless control ``u(s) = gamma(s T) T`` of a dimensional shear rate ``gamma(t)``.

    ``time_unit`` is ``T = L / V`` in the units of ``gamma``'s time.  Piecewise
    controls stay piecewise (breaks divided by ``T``, values multiplied by it).
    """
    T = numeric_parameter("time_unit", time_unit)
    if T <= 0:
        raise ParameterError(f"time_unit: must be positive, got {T!r}")
    gamma = as_control(control)
    if isinstance(gamma, PiecewiseConstant):
        return PiecewiseConstant(
            tuple(b / T for b in gamma.breaks), tuple(v * T for v in gamma.values)
        )
    if isinstance(gamma, PiecewiseLinear):
        return PiecewiseLinear(
            tuple(k / T for k in gamma.knots), tuple(v * T for v in gamma.values)
        )
    return SmoothControl(lambda s: gamma(s * T) * T, tuple(b / T for b in gamma.discontinuities()))


@dataclass(frozen=True)
class DimensionalRun:
    """A trajectory in physical units.

    Attributes
    ----------
    t : numpy.ndarray
        Times in seconds.
    position : numpy.ndarray
        ``(X, Y)`` in length units, shape ``(m, 2)``.
    angle : numpy.ndarray
        ``theta`` (radians), shape ``(m,)``.
    shear : numpy.ndarray
        The shear rate (1/s) at the sample times.
    """

    t: np.ndarray
    position: np.ndarray
    angle: np.ndarray
    shear: np.ndarray

    @property
    def endpoint(self) -> np.ndarray:
        """``(X, Y)`` at the last time."""
        return self.position[-1]

    @property
    def path_length(self) -> float:
        """Length of the path (chord sum), in length units."""
        return float(np.sum(np.hypot(*np.diff(self.position, axis=0).T)))


def dimensional_trajectory(
    system: ControlSystem,
    shear: object,
    start: Sequence[float],
    duration: float,
    scales: Scales,
    parameters: Mapping[str, float],
    *,
    points: int = 1001,
    position: Sequence[str] = ("x", "y"),
    angle: str = "theta",
) -> DimensionalRun:
    """Simulate a dimensional policy with the dimensionless model and rescale the result.

    Parameters
    ----------
    system : ControlSystem
        The dimensionless model (unit speed), e.g. eq. (2).
    shear : control
        The shear rate in 1/s as a function of seconds.
    start : (X0, Y0, theta0)
        Initial position (length units) and angle (radians), in the order of
        ``position`` then ``angle``; other states of ``system`` are not allowed.
    duration : float
        Seconds.
    scales : Scales
    parameters : Mapping[str, float]
        Parameters of ``system`` (e.g. ``shape_parameters(5.49)``).
    """
    names = (*position, angle)
    if sorted(names) != sorted(s.name for s in system.states):
        raise ModelError(f"position, angle: must name every state of {system.name}, got {names}")
    duration = numeric_parameter("duration", duration)
    if duration <= 0:
        raise ParameterError(f"duration: must be positive, got {duration!r}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ParameterError(f"points: must be an integer >= 2, got {points!r}")
    X0, Y0, theta0 = (numeric_parameter("start", v) for v in start)
    initial = dict(zip(names, (X0 / scales.length, Y0 / scales.length, theta0)))
    z0 = [initial[s.name] for s in system.states]
    t_final = duration / scales.time
    u = rescale_control(shear, scales.time)
    times = np.linspace(0.0, t_final, points)
    run: Trajectory = simulate(system, u, z0, (0.0, t_final), parameters, t_eval=times)
    xy = np.column_stack([run.component(n) for n in position]) * scales.length
    gamma = as_control(shear)
    return DimensionalRun(
        t=run.t * scales.time,
        position=xy,
        angle=np.asarray(run.component(angle), dtype=float),
        shear=np.asarray(gamma(run.t * scales.time), dtype=float),
    )


@dataclass(frozen=True)
class ResponseStudy:
    """Endpoints reached under one policy with several response times.

    Attributes
    ----------
    ramps : numpy.ndarray
        Response times (seconds).
    runs : tuple of DimensionalRun
        One per ramp.
    switch_times : numpy.ndarray
        Times (seconds) at which each change of the shear rate starts.
    levels : numpy.ndarray
        The shear-rate levels (1/s).
    """

    ramps: np.ndarray
    runs: tuple[DimensionalRun, ...]
    switch_times: np.ndarray
    levels: np.ndarray

    @property
    def endpoints(self) -> np.ndarray:
        """Final positions, shape ``(k, 2)``."""
        return np.stack([r.endpoint for r in self.runs])

    def endpoint_gap(self, i: int, j: int) -> float:
        """Distance between the endpoints of runs ``i`` and ``j``."""
        return float(np.hypot(*(self.runs[i].endpoint - self.runs[j].endpoint)))

    @property
    def largest_gap(self) -> float:
        """The largest distance between two endpoints."""
        k = len(self.runs)
        return max(
            (self.endpoint_gap(i, j) for i in range(k) for j in range(i + 1, k)), default=0.0
        )

    @property
    def shortest_path(self) -> float:
        """The shortest path length among the runs."""
        return min(r.path_length for r in self.runs)

    def switch_positions(self, index: int) -> np.ndarray:
        """Positions of run ``index`` at the switch times (linear interpolation), shape ``(s, 2)``."""
        run = self.runs[index]
        return np.column_stack(
            [np.interp(self.switch_times, run.t, run.position[:, c]) for c in (0, 1)]
        )


def response_time_study(
    system: ControlSystem,
    switch_times: Sequence[float],
    levels: Sequence[float],
    ramps: Sequence[float],
    start: Sequence[float],
    duration: float,
    scales: Scales,
    parameters: Mapping[str, float],
    *,
    max_shear: float | None = None,
    points: int = 1001,
) -> ResponseStudy:
    """Simulate :func:`ramped_switching` for every response time in ``ramps``.

    ``parameters`` are those of ``system`` (``shape_parameters(5.49)`` for
    the paper's Leishmania); the other arguments are as for
    :func:`ramped_switching` and :func:`dimensional_trajectory`.

    ``max_shear``, if given, bounds ``|levels|`` (1/s) and raises a
    :class:`ParameterError` when a level exceeds it.
    """
    level_values = np.array([numeric_parameter("levels", v) for v in levels])
    if max_shear is not None:
        bound = numeric_parameter("max_shear", max_shear)
        if np.any(np.abs(level_values) > bound):
            raise ParameterError(f"levels: must satisfy |level| <= {bound}, got {list(levels)}")
    ramp_values = np.array([numeric_parameter("ramps", r) for r in ramps])
    if ramp_values.size == 0:
        raise ParameterError("ramps: needs at least one response time")
    runs = tuple(
        dimensional_trajectory(
            system,
            ramped_switching(switch_times, level_values, ramp),
            start,
            duration,
            scales,
            parameters,
            points=points,
        )
        for ramp in ramp_values
    )
    return ResponseStudy(
        ramps=ramp_values,
        runs=runs,
        switch_times=np.array([numeric_parameter("switch_times", s) for s in switch_times]),
        levels=level_values,
    )
