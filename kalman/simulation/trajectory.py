"""A sampled solution ``z(t)``, and the inputs every integrator of the library validates.

:class:`Trajectory` is the result of :func:`kalman.simulation.simulate.simulate`
and :func:`kalman.simulation.extrapolation.simulate_mpmath`.  The functions
here check the system, initial state, time span and output times once for
both integrators, and cut the span into the segments between control
discontinuities that each integrator runs separately.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Literal

import mpmath
import numpy as np

from kalman.codegen.scalar_functions import lambdified
from kalman.errors import ModelError, ParameterError
from kalman.simulation.controls import Control
from kalman.systems.faxen import shape_parameter
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "MAX_OUTPUT_BYTES",
    "Trajectory",
    "check_output_size",
    "checked_system",
    "initial_state",
    "lambdified_field",
    "numeric_field",
    "output_times",
    "positive_parameter",
    "segment_ends",
    "shape_parameters",
    "split_outputs",
    "time_span",
]

#: Largest output a single integration may allocate, in bytes (refused beyond, with the estimate).
MAX_OUTPUT_BYTES = 2 * 1024**3


@dataclass(frozen=True)
class Trajectory:
    """A sampled solution ``z(t)``.

    Attributes
    ----------
    t : numpy.ndarray
        Times, shape ``(m,)``, strictly increasing.
    z : numpy.ndarray
        States, shape ``(m, n)``, columns in the order of ``states``
        (float, or ``object`` holding ``mpmath.mpf`` for :func:`simulate_mpmath`).
    states : tuple of str
        Names of the states.
    restarts : tuple of float
        Times inside the span where the integrator was restarted (control
        discontinuities and kinks).
    """

    t: np.ndarray
    z: np.ndarray
    states: tuple[str, ...]
    restarts: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float)
        z = np.array(self.z, dtype=object if np.asarray(self.z).dtype == object else float)
        states = tuple(self.states)
        if t.ndim != 1 or z.shape != (t.size, len(states)):
            raise ModelError(
                f"z: must have shape (len(t), len(states)) = ({t.size}, {len(states)}), "
                f"got {z.shape}"
            )
        t.setflags(write=False)
        z.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "restarts", tuple(float(s) for s in self.restarts))

    def final(self) -> np.ndarray:
        """The state at the last time."""
        return self.z[-1]

    def component(self, name: str) -> np.ndarray:
        """The time series of the state called ``name``."""
        if name not in self.states:
            raise ModelError(f"name: unknown state {name!r} (states are {', '.join(self.states)})")
        return self.z[:, self.states.index(name)]


def checked_system(system: object) -> ControlSystem:
    if not isinstance(system, ControlSystem):
        raise ModelError(f"system: must be a ControlSystem, got {type(system).__name__}")
    return system


def lambdified_field(system: ControlSystem, backend: str) -> Callable:
    """``f(t, z, u, p)`` from ``sympy.lambdify`` with common subexpressions eliminated."""
    arguments = [system.time, system.states, system.controls, system.parameters]
    return lambdified(arguments, list(system.field), backend=backend, cse=True)


def numeric_field(
    system: ControlSystem,
    parameters: Mapping[str, float],
    backend: Literal["numpy", "mpmath"] = "numpy",
) -> Callable[[float, np.ndarray, np.ndarray], np.ndarray]:
    """The vector field ``f(t, z, u)`` of ``system`` as a numeric function.

    Parameters
    ----------
    system : ControlSystem
        The control system (e.g. :func:`kalman.systems.models.swimmer_in_shear`).
    parameters : Mapping[str, float]
        A value for every parameter, by name (e.g. ``{"E": 0.3}``); validated
        by :meth:`ControlSystem.parameter_values`.
    backend : {"numpy", "mpmath"}
        Floating-point arithmetic of the result.

    Returns
    -------
    callable
        ``f(t, z, u)`` with ``z`` the states in ``system.states`` order and
        ``u`` a 1-d array of control values; returns a float array of length
        ``n`` (``numpy``) or an object array of ``mpmath.mpf`` (``mpmath``,
        at the current ``mpmath.mp`` precision).
    """
    system = checked_system(system)
    if backend not in ("numpy", "mpmath"):
        raise ParameterError(f"backend: must be 'numpy' or 'mpmath', got {backend!r}")
    values = system.parameter_values(parameters)
    raw = lambdified_field(system, backend)
    if backend == "numpy":
        p = np.array(values, dtype=float)

        def field(t: float, z: np.ndarray, u: np.ndarray) -> np.ndarray:
            return np.array(raw(t, z, u, p), dtype=float)

    else:
        p_mp = [mpmath.mpf(v) for v in values]

        def field(t: float, z: np.ndarray, u: np.ndarray) -> np.ndarray:
            out = raw(mpmath.mpf(t), list(z), list(u), p_mp)
            return np.array([mpmath.mpf(c) for c in out], dtype=object)

    return field


def shape_parameters(aspect_ratio: float) -> dict[str, float]:
    """Parameter dictionary ``{"E": (r^2 - 1)/(r^2 + 1)}`` of a spheroid of aspect ratio ``r``.

    Raises
    ------
    ParameterError
        If ``aspect_ratio`` is not a finite real number ``>= 1``.
    """
    r = numeric_parameter("aspect_ratio", aspect_ratio)
    if r < 1:
        raise ParameterError(f"aspect_ratio: must be >= 1 (prolate or sphere), got {r!r}")
    return {"E": float(shape_parameter(r))}


def initial_state(system: ControlSystem, z0: object) -> tuple[object, ...]:
    """``z0`` validated: length ``n`` and finite entries (returned unconverted)."""
    if isinstance(z0, (str, bytes)) or not isinstance(z0, (Sequence, np.ndarray)):
        raise ModelError(f"z0: must be a sequence of {system.dimension} numbers, got {z0!r}")
    try:
        entries = tuple(np.asarray(z0, dtype=object).ravel()) if np.ndim(z0) == 1 else None
    except ValueError:  # a ragged nesting
        entries = None
    if entries is None or len(entries) != system.dimension:
        names = ", ".join(s.name for s in system.states)
        shape = np.shape(np.asarray(z0, dtype=object))
        raise ModelError(f"z0: needs {system.dimension} values ({names}), got shape {shape}")
    for i, v in enumerate(entries):
        numeric_parameter(f"z0[{i}]", v)
    return entries


def time_span(t_span: object) -> tuple[float, float]:
    if isinstance(t_span, (str, bytes)) or not isinstance(t_span, (Sequence, np.ndarray)):
        raise ParameterError(f"t_span: must be a pair (t0, tf), got {t_span!r}")
    if len(t_span) != 2:
        raise ParameterError(f"t_span: must be a pair (t0, tf), got {len(t_span)} values")
    t0, tf = (numeric_parameter("t_span", v) for v in t_span)
    if not t0 < tf:
        raise ParameterError(f"t_span: must be increasing (t0 < tf), got ({t0}, {tf})")
    return t0, tf


def output_times(t_eval: object, t0: float, tf: float) -> np.ndarray:
    try:
        times = np.asarray(t_eval, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(f"t_eval: must be a 1-d array of times, got {t_eval!r}") from None
    if times.ndim != 1 or times.size == 0:
        raise ParameterError(f"t_eval: must be a non-empty 1-d array, got shape {times.shape}")
    if not np.all(np.isfinite(times)):
        raise ParameterError("t_eval: must be finite")
    if np.any(np.diff(times) <= 0):
        raise ParameterError("t_eval: must be strictly increasing")
    if times[0] < t0 or times[-1] > tf:
        raise ParameterError(f"t_eval: must lie in t_span [{t0}, {tf}]")
    return times


def segment_ends(controls: tuple[Control, ...], t0: float, tf: float) -> tuple[float, ...]:
    """``(t0, d_1, ..., d_k, tf)`` with every control discontinuity ``d_i`` in ``(t0, tf)``."""
    inside = {d for c in controls for d in c.discontinuities() if t0 < d < tf}
    return (t0, *sorted(inside), tf)


def positive_parameter(name: str, value: object) -> float:
    out = numeric_parameter(name, value)
    if out <= 0:
        raise ParameterError(f"{name}: must be positive, got {out!r}")
    return out


def split_outputs(times: np.ndarray, ends: tuple[float, ...]) -> list[np.ndarray]:
    """Output times of each segment ``[a, b)`` (the last segment is closed)."""
    groups = []
    for k, (a, b) in enumerate(pairwise(ends)):
        last = k == len(ends) - 2
        mask = (times >= a) & ((times <= b) if last else (times < b))
        groups.append(times[mask])
    return groups


def check_output_size(points: int, dimension: int, bytes_per_value: int, what: str) -> None:
    """Refuse an output of ``points x dimension`` values larger than :data:`MAX_OUTPUT_BYTES`.

    The estimate (``points * dimension * bytes_per_value``) is in the message,
    so the caller can ask for fewer output times or integrate in pieces.
    """
    need = points * dimension * bytes_per_value
    if need > MAX_OUTPUT_BYTES:
        raise ParameterError(
            f"t_eval: {what} of {points} times x {dimension} states would take about "
            f"{need / 1024**3:.1f} GiB (limit {MAX_OUTPUT_BYTES / 1024**3:g} GiB); "
            "ask for fewer output times or integrate the span in pieces"
        )
