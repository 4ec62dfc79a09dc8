"""Numerical integration of a :class:`~kalman.systems.system.ControlSystem` under a given control.

Two independent integrators are provided:

* :func:`simulate`, SciPy's ``solve_ivp`` (DOP853 by default, tight tolerances);
* :func:`simulate_mpmath`, a Gragg--Bulirsch--Stoer extrapolation scheme written
  on mpmath, accurate to nearly ``dps`` digits (in :mod:`kalman.simulation.extrapolation`).

Both integrate segment by segment: every jump of a piecewise-constant control
and every kink of a piecewise-linear one inside the time span ends a segment,
and the integrator restarts there from the state reached.  Inside a segment
the control is evaluated as its limit from the segment's interior, so a jump
at a segment's end never leaks into the last steps of that segment.

The controls (:class:`PiecewiseConstant`, :class:`PiecewiseLinear`,
:class:`SmoothControl`, in :mod:`kalman.simulation.controls`) are small value
objects; the result is a :class:`Trajectory` (:mod:`kalman.simulation.trajectory`).
This module gathers them, so ``kalman.simulation.simulate`` is the one place to
import the simulation API from.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import pairwise

import numpy as np

from kalman.errors import KalmanError, ParameterError
from kalman.simulation.controls import (
    controls_for,
)
from kalman.simulation.trajectory import (
    Trajectory,
    check_output_size,
    checked_system,
    initial_state,
    numeric_field,
    output_times,
    positive_parameter,
    segment_ends,
    split_outputs,
    time_span,
)
from kalman.systems.system import ControlSystem

__all__ = [
    "DEFAULT_GRID_POINTS",
    "SCIPY_METHODS",
    "simulate",
]

#: Number of points of the default output grid of :func:`simulate` (segment ends are added).
DEFAULT_GRID_POINTS = 201

#: Methods of ``scipy.integrate.solve_ivp`` accepted by :func:`simulate`.
SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


def simulate(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    t_eval: Sequence[float] | np.ndarray | None = None,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    method: str = "DOP853",
) -> Trajectory:
    """Integrate ``dz/dt = f(z, u(t))`` with ``scipy.integrate.solve_ivp``.

    Parameters
    ----------
    system : ControlSystem
        The control system, e.g. :func:`kalman.systems.models.swimmer_in_shear`.
    control : control, number, callable, or sequence of them
        One control per input of ``system`` (a bare one for a single input);
        coerced with :func:`as_control`.
    z0 : sequence of float
        Initial state, in ``system.states`` order.
    t_span : (float, float)
        ``(t0, tf)`` with ``t0 < tf``.
    parameters : Mapping[str, float]
        Parameter values by name (see :func:`shape_parameters`).
    t_eval : array_like, optional
        Strictly increasing output times inside ``t_span``.  By default a
        uniform grid of :data:`DEFAULT_GRID_POINTS` points plus every segment end.
    rtol, atol : float
        Tolerances passed to ``solve_ivp``.
    method : str
        A ``solve_ivp`` method.

    Returns
    -------
    Trajectory
        The states at the output times.  Each segment ``[a, b]`` between
        consecutive control discontinuities is integrated separately; a time
        on a segment boundary receives the state at the end of the earlier
        segment, which is also the initial state of the next.
    """
    from scipy.integrate import solve_ivp

    system = checked_system(system)
    controls = controls_for(system, control)
    z_start = np.array([float(v) for v in initial_state(system, z0)])
    t0, tf = time_span(t_span)
    rtol, atol = positive_parameter("rtol", rtol), positive_parameter("atol", atol)
    if method not in SCIPY_METHODS:
        raise ParameterError(f"method: must be one of {', '.join(SCIPY_METHODS)}, got {method!r}")
    field = numeric_field(system, parameters)
    ends = segment_ends(controls, t0, tf)
    if t_eval is None:
        times = np.union1d(np.linspace(t0, tf, DEFAULT_GRID_POINTS), ends)
    else:
        times = output_times(t_eval, t0, tf)
    check_output_size(times.size, system.dimension, 8, "the trajectory")
    samples = []
    for (a, b), out_times in zip(pairwise(ends), split_outputs(times, ends), strict=True):
        lo, hi = np.nextafter(a, b), np.nextafter(b, a)

        def rhs(t: float, z: np.ndarray, lo: float = lo, hi: float = hi) -> np.ndarray:
            inside = min(max(t, lo), hi)
            return field(t, z, np.array([float(c(inside)) for c in controls]))

        solution = solve_ivp(
            rhs, (a, b), z_start, method=method, rtol=rtol, atol=atol, dense_output=True
        )
        if not solution.success:
            raise KalmanError(f"simulate: solve_ivp failed on [{a}, {b}]: {solution.message}")
        z_end = solution.y[:, -1].copy()
        for s in out_times:
            samples.append(z_start if s == a else z_end if s == b else solution.sol(s))
        z_start = z_end
    return Trajectory(
        t=times,
        z=np.array(samples, dtype=float).reshape(times.size, system.dimension),
        states=tuple(s.name for s in system.states),
        restarts=ends[1:-1],
    )
