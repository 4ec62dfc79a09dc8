"""Sensitivity of a fixed flow policy to the swimmer's shape.

A policy tailored to one shape is applied to swimmers of other shapes.  This
module provides a bang-bang switching policy, sweeps the shape, and measures
what a reader describes in words:

* :func:`closure` -- how far a trajectory is from closing (in the plane and in
  orientation);
* :func:`mirror_symmetry` -- the distance of a trajectory from its own mirror
  image ``(x, y, theta)(t) -> (a - x, y, -theta)(t0 + tf - t)``, a symmetry of
  the spheroid in shear under a policy symmetric in time, for every ``E``;
* :func:`signed_miss` -- where an endpoint lies along a reference path, signed
  (positive: beyond the reference endpoint, an overshoot).

Every function takes the system, control and parameters as arguments.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from kalman.errors import ModelError, ParameterError
from kalman.simulation.controls import Control, PiecewiseConstant
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import Trajectory, shape_parameters
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "AlongPathMiss",
    "Closure",
    "MirrorSymmetry",
    "ShapeSweep",
    "arclength",
    "closure",
    "extended_reference",
    "mirror_symmetry",
    "miss_versus_shape",
    "shape_sweep",
    "signed_miss",
    "switching_policy",
    "trajectory_on_grid",
    "wrap_angle",
]

#: Points of the uniform output grid used by the trajectory helpers below.
GRID_POINTS = 2001


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """``angle`` reduced to ``(-pi, pi]``."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def switching_policy(
    t_star: float,
    period: float = math.pi,
    level: float = 1.0,
) -> PiecewiseConstant:
    """A bang-bang policy: ``+level``, then ``-level`` for one period, then ``+level``.

    ``u = +level`` for ``t - t* < period``, ``-level`` for
    ``period <= t - t* < 2 period`` and ``+level`` afterwards .

    Raises
    ------
    ParameterError
        If ``period`` is not positive or ``t_star + period`` is not positive.
    """
    t_star = numeric_parameter("t_star", t_star)
    period = numeric_parameter("period", period)
    level = numeric_parameter("level", level)
    if period <= 0:
        raise ParameterError(f"period: must be positive, got {period!r}")
    if t_star + period <= 0:
        raise ParameterError(f"t_star: the first switch t* + period must be positive, got {t_star}")
    first, second = t_star + period, t_star + 2 * period
    # the last break only closes the table: PiecewiseConstant keeps its last value after it
    return PiecewiseConstant((0.0, first, second, second + period), (level, -level, level))


def _position_columns(
    trajectory: Trajectory, position: Sequence[str], angle: str | None
) -> tuple[np.ndarray, np.ndarray | None]:
    if len(position) != 2:
        raise ModelError(f"position: needs two state names, got {list(position)}")
    xy = np.column_stack([trajectory.component(name) for name in position]).astype(float)
    theta = None if angle is None else np.asarray(trajectory.component(angle), dtype=float)
    return xy, theta


@dataclass(frozen=True)
class Closure:
    """How far a trajectory is from closing.

    Attributes
    ----------
    planar : float
        ``|(x, y)(tf) - (x, y)(t0)|``.
    angle : float
        ``theta(tf) - theta(t0)`` reduced to ``(-pi, pi]`` (0 for a closed orientation).
    path_length : float
        Length of the path in the plane (chord sum on the samples).
    """

    planar: float
    angle: float
    path_length: float

    @property
    def relative(self) -> float:
        """``planar / path_length``."""
        return self.planar / self.path_length if self.path_length > 0 else math.inf


def arclength(trajectory: Trajectory, position: Sequence[str] = ("x", "y")) -> np.ndarray:
    """Cumulative length of the path in the plane at every sample (chord sum), from 0."""
    xy, _ = _position_columns(trajectory, position, None)
    steps = np.hypot(*np.diff(xy, axis=0).T)
    return np.concatenate(([0.0], np.cumsum(steps)))


def closure(
    trajectory: Trajectory, position: Sequence[str] = ("x", "y"), angle: str = "theta"
) -> Closure:
    """The closure error of ``trajectory`` between its first and last samples."""
    xy, theta = _position_columns(trajectory, position, angle)
    return Closure(
        planar=float(np.hypot(*(xy[-1] - xy[0]))),
        angle=wrap_angle(theta[-1] - theta[0]),
        path_length=float(arclength(trajectory, position)[-1]),
    )


@dataclass(frozen=True)
class MirrorSymmetry:
    """Distance of a trajectory from its mirror image, traversed backwards.

    The mirror map is ``(x, y, theta)(t) -> (a - x, y, -theta)(t0 + tf - t)``
    with ``a = x(t0) + x(tf)`` (the mirror line is the vertical through the
    midpoint of the two ends).

    Attributes
    ----------
    planar : float
        Largest distance in the plane between a sample and its mirror partner.
    angle : float
        Largest ``|theta(t) + theta(t0 + tf - t)|``, reduced mod ``2 pi``.
    mirror_line : float
        ``a / 2``, the abscissa of the mirror line.
    """

    planar: float
    angle: float
    mirror_line: float


def mirror_symmetry(
    trajectory: Trajectory, position: Sequence[str] = ("x", "y"), angle: str = "theta"
) -> MirrorSymmetry:
    """Mirror-symmetry error of a trajectory sampled on a time grid symmetric about its middle.

    Raises
    ------
    ModelError
        If the sample times are not symmetric (``t_i + t_{m-1-i} = t0 + tf``
        to ``1e-9`` relative).
    """
    t = trajectory.t
    total = t[0] + t[-1]
    if not np.allclose(t + t[::-1], total, rtol=0.0, atol=1e-9 * max(1.0, abs(t[-1]))):
        raise ModelError("trajectory: mirror symmetry needs sample times symmetric in time")
    xy, theta = _position_columns(trajectory, position, angle)
    a = xy[0, 0] + xy[-1, 0]
    mirrored = np.column_stack((a - xy[::-1, 0], xy[::-1, 1]))
    return MirrorSymmetry(
        planar=float(np.max(np.hypot(*(xy - mirrored).T))),
        angle=float(np.max(np.abs(wrap_angle(theta + theta[::-1])))),
        mirror_line=float(a / 2),
    )


def _uniform(t0: float, tf: float, points: int) -> np.ndarray:
    times = np.linspace(t0, tf, points)
    return (times + (t0 + tf - times[::-1])) / 2  # exactly symmetric about the middle


def trajectory_on_grid(
    system: ControlSystem,
    control: Control,
    z0: Sequence[float],
    t_final: float,
    parameters: Mapping[str, float],
    points: int = GRID_POINTS,
) -> Trajectory:
    """``simulate`` on a uniform grid of ``points`` times over ``[0, t_final]``, symmetric in time."""
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ParameterError(f"points: must be an integer >= 2, got {points!r}")
    t_final = numeric_parameter("t_final", t_final)
    return simulate(
        system, control, z0, (0.0, t_final), parameters, t_eval=_uniform(0.0, t_final, points)
    )


@dataclass(frozen=True)
class ShapeSweep:
    """Trajectories of one policy for several shapes.

    Attributes
    ----------
    aspect_ratios : numpy.ndarray
        The shapes ``r``, shape ``(k,)``.
    t : numpy.ndarray
        Sample times, shape ``(m,)``.
    z : numpy.ndarray
        States, shape ``(k, m, n)``.
    states : tuple of str
    """

    aspect_ratios: np.ndarray
    t: np.ndarray
    z: np.ndarray
    states: tuple[str, ...]

    def trajectory(self, index: int) -> Trajectory:
        """The trajectory of ``aspect_ratios[index]``."""
        return Trajectory(self.t, self.z[index], self.states)


def shape_sweep(
    system: ControlSystem,
    control: Control,
    z0: Sequence[float],
    t_final: float,
    aspect_ratios: Sequence[float],
    *,
    parameters_of: Callable[[float], Mapping[str, float]] = shape_parameters,
    points: int = 401,
) -> ShapeSweep:
    """Simulate the same control and initial state for every shape in ``aspect_ratios``.

    ``parameters_of(r)`` gives the parameter mapping of a shape
    (:func:`~kalman.simulation.simulate.shape_parameters` for eq. (2)).
    """
    ratios = np.array([numeric_parameter("aspect_ratios", r) for r in aspect_ratios])
    if ratios.size == 0:
        raise ParameterError("aspect_ratios: needs at least one shape")
    runs = [
        trajectory_on_grid(system, control, z0, t_final, parameters_of(r), points) for r in ratios
    ]
    return ShapeSweep(
        aspect_ratios=ratios,
        t=runs[0].t,
        z=np.stack([run.z for run in runs]),
        states=runs[0].names,
    )


@dataclass(frozen=True)
class AlongPathMiss:
    """Where a point lies along a reference path, relative to the reference endpoint.

    Attributes
    ----------
    miss : float
        ``s(closest) - s(t_end)``: arclength position, along the reference
        path, of the point of the path closest to the endpoint, minus the
        arclength of the reference endpoint.  Positive: beyond the reference
        endpoint (overshoot); negative: short of it (undershoot).
    closest_time : float
        Reference time of the closest point.
    distance : float
        Distance from the endpoint to the reference path.
    reference_length : float
        ``s(t_end)``, the length of the reference path up to its endpoint.
    """

    miss: float
    closest_time: float
    distance: float
    reference_length: float

    @property
    def relative(self) -> float:
        """``miss / reference_length``."""
        return self.miss / self.reference_length


def _closest_on_polyline(xy: np.ndarray, point: np.ndarray) -> tuple[int, float, float]:
    """Segment index, fraction along it and distance of the point of a polyline closest to ``point``."""
    start, step = xy[:-1], np.diff(xy, axis=0)
    lengths2 = np.einsum("ij,ij->i", step, step)
    safe = np.where(lengths2 > 0, lengths2, 1.0)
    w = np.clip(np.einsum("ij,ij->i", point - start, step) / safe, 0.0, 1.0)
    w = np.where(lengths2 > 0, w, 0.0)
    gaps = np.hypot(*(start + w[:, None] * step - point).T)
    k = int(np.argmin(gaps))
    return k, float(w[k]), float(gaps[k])


def signed_miss(
    endpoint: Sequence[float],
    reference: Trajectory,
    t_end: float,
    window: float,
    position: Sequence[str] = ("x", "y"),
) -> AlongPathMiss:
    """The signed along-path miss of ``endpoint`` against ``reference``.

    Parameters
    ----------
    endpoint : (float, float)
        A point of the plane (e.g. the final position of a perturbed swimmer).
    reference : Trajectory
        The reference trajectory, sampled densely on an interval that extends
        beyond ``t_end`` (by continuing its control), so that an overshoot
        has a path point to be compared with.
    t_end : float
        Time of the reference endpoint (a sample time of ``reference``).
    window : float
        Only the part of the reference with ``|t - t_end| <= window`` is
        searched, so that a path passing twice near the same place (a closed
        orbit) is compared with its end, not its start.

    Returns
    -------
    AlongPathMiss
        ``miss = s(t_c) - s(t_end)``, ``s`` the arclength of the reference
        path from its start and ``t_c`` the time of the closest point of the
        searched part (projection onto the polyline of the samples).
    """
    point = np.array([numeric_parameter("endpoint", v) for v in endpoint])
    if point.shape != (2,):
        raise ParameterError(f"endpoint: needs two coordinates, got {point.size}")
    t_end = numeric_parameter("t_end", t_end)
    window = numeric_parameter("window", window)
    if window <= 0:
        raise ParameterError(f"window: must be positive, got {window!r}")
    t = reference.t
    matches = np.flatnonzero(np.isclose(t, t_end, rtol=0.0, atol=1e-12 * max(1.0, abs(t_end))))
    if matches.size != 1:
        raise ParameterError(f"t_end: must be a sample time of the reference, got {t_end}")
    xy, _ = _position_columns(reference, position, None)
    s = arclength(reference, position)
    inside = np.flatnonzero(np.abs(t - t_end) <= window)
    if inside.size < 2:
        raise ParameterError("window: the searched part of the reference needs two samples")
    lo, hi = inside[0], inside[-1]
    k, w, gap = _closest_on_polyline(xy[lo : hi + 1], point)
    i = lo + k
    s_closest = s[i] + w * (s[i + 1] - s[i])
    return AlongPathMiss(
        miss=float(s_closest - s[matches[0]]),
        closest_time=float(t[i] + w * (t[i + 1] - t[i])),
        distance=gap,
        reference_length=float(s[matches[0]]),
    )


def extended_reference(
    system: ControlSystem,
    control: Control,
    z0: Sequence[float],
    t_end: float,
    extension: float,
    parameters: Mapping[str, float],
    points: int = GRID_POINTS,
) -> Trajectory:
    """The trajectory on ``[0, t_end + extension]``, sampled at ``t_end`` exactly.

    ``points`` uniform samples cover ``[0, t_end]`` and proportionally many
    cover the extension, along which the control keeps its own definition
    (a :class:`~kalman.simulation.simulate.PiecewiseConstant` keeps its last value).
    """
    t_end = numeric_parameter("t_end", t_end)
    extension = numeric_parameter("extension", extension)
    if t_end <= 0 or extension <= 0:
        raise ParameterError(f"t_end, extension: must be positive, got {t_end}, {extension}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ParameterError(f"points: must be an integer >= 2, got {points!r}")
    after = max(2, math.ceil(points * extension / t_end))
    times = np.union1d(
        np.linspace(0.0, t_end, points), np.linspace(t_end, t_end + extension, after)
    )
    return simulate(system, control, z0, (0.0, t_end + extension), parameters, t_eval=times)


def miss_versus_shape(
    sweep: ShapeSweep,
    reference: Trajectory,
    t_end: float,
    window: float,
    position: Sequence[str] = ("x", "y"),
) -> tuple[AlongPathMiss, ...]:
    """:func:`signed_miss` of the final position of every trajectory of ``sweep``."""
    columns = [sweep.states.index(name) if name in sweep.states else -1 for name in position]
    if -1 in columns:
        raise ModelError(f"position: unknown state names {list(position)}")
    return tuple(
        signed_miss(sweep.z[k, -1, columns], reference, t_end, window, position)
        for k in range(sweep.aspect_ratios.size)
    )
