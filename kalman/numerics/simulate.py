"""Numerical integration of a :class:`~kalman.systems.system.ControlSystem` under a given control.

Two independent integrators are provided:

* :func:`simulate`, SciPy's ``solve_ivp`` (DOP853 by default, tight tolerances);
* :func:`simulate_mpmath`, a Gragg--Bulirsch--Stoer extrapolation scheme written
  on mpmath, accurate to nearly ``dps`` digits.

Both integrate segment by segment: every jump of a piecewise-constant control
and every kink of a piecewise-linear one inside the time span ends a segment,
and the integrator restarts there from the state reached.  Inside a segment
the control is evaluated as its limit from the segment's interior, so a jump
at a segment's end never leaks into the last steps of that segment.

The controls (:class:`PiecewiseConstant`, :class:`PiecewiseLinear`,
:class:`SmoothControl`) are small value objects; for the paper's swimmer
(eq. (2), ``eq:motion``) the single control is the shear rate ``u(t)``.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from numbers import Real
from typing import Literal

import mpmath
import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from kalman.analysis.faxen import shape_parameter
from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.numerics.codegen import lambdified
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "Control",
    "PiecewiseConstant",
    "PiecewiseLinear",
    "SmoothControl",
    "Trajectory",
    "as_control",
    "numeric_field",
    "shape_parameters",
    "simulate",
    "simulate_mpmath",
]

#: Number of points of the default output grid of :func:`simulate` (segment ends are added).
DEFAULT_GRID_POINTS = 201

#: Methods of ``scipy.integrate.solve_ivp`` accepted by :func:`simulate`.
SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

#: Largest number of columns of the extrapolation table in :func:`simulate_mpmath`.
MAX_COLUMNS = 12

#: Extra decimal digits carried internally by :func:`simulate_mpmath`.
GUARD_DIGITS = 10


# ---------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------


def _real_tuple(name: str, values: object) -> tuple[float, ...]:
    """``values`` as a tuple of finite floats, or a :class:`ParameterError` naming ``name``."""
    if isinstance(values, (str, bytes)) or not isinstance(values, (Sequence, np.ndarray)):
        raise ParameterError(f"{name}: must be a sequence of real numbers, got {values!r}")
    return tuple(numeric_parameter(name, v) for v in values)


def _strictly_increasing(name: str, values: tuple[float, ...]) -> None:
    if any(b <= a for a, b in pairwise(values)):
        raise ParameterError(f"{name}: must be strictly increasing, got {values}")


def _is_number(obj: object) -> bool:
    return isinstance(obj, (Real, sp.Number)) and not isinstance(obj, bool)


# ---------------------------------------------------------------------------
# controls
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class PiecewiseConstant:
    """A control constant on each interval ``[t_i, t_{i+1})``.

    Parameters
    ----------
    breaks : tuple of float
        ``t_0 < t_1 < ... < t_n`` (``n + 1`` finite numbers, ``n >= 1``).
    values : tuple of float
        ``values[i]`` is the control on ``[t_i, t_{i+1})`` (``n`` finite numbers).
        The first value is also used for ``t < t_0`` and the last for ``t >= t_n``.
    """

    breaks: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        breaks = _real_tuple("breaks", self.breaks)
        values = _real_tuple("values", self.values)
        if len(breaks) < 2:
            raise ParameterError(f"breaks: needs at least two times, got {len(breaks)}")
        _strictly_increasing("breaks", breaks)
        if len(values) != len(breaks) - 1:
            raise ParameterError(
                f"values: needs one value per interval ({len(breaks) - 1}), got {len(values)}"
            )
        object.__setattr__(self, "breaks", breaks)
        object.__setattr__(self, "values", values)

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        """The control at ``t`` (right-continuous at every break)."""
        last = len(self.values) - 1
        if isinstance(t, np.ndarray):
            index = np.clip(np.searchsorted(self.breaks, t, side="right") - 1, 0, last)
            return np.asarray(self.values, dtype=float)[index]
        return self.values[min(max(bisect_right(self.breaks, t) - 1, 0), last)]

    def discontinuities(self) -> tuple[float, ...]:
        """The interior breaks ``t_1, ..., t_{n-1}``, where the control may jump."""
        return self.breaks[1:-1]


@dataclass(frozen=True)
class PiecewiseLinear:
    """A continuous control, linear between knots and constant outside them.

    Parameters
    ----------
    knots : tuple of float
        ``t_0 < t_1 < ... < t_n`` (finite, ``n >= 0``).
    values : tuple of float
        The control at each knot (same length as ``knots``).
    """

    knots: tuple[float, ...]
    values: tuple[float, ...]

    def __post_init__(self) -> None:
        knots = _real_tuple("knots", self.knots)
        values = _real_tuple("values", self.values)
        if not knots:
            raise ParameterError("knots: needs at least one knot")
        _strictly_increasing("knots", knots)
        if len(values) != len(knots):
            raise ParameterError(
                f"values: needs one value per knot ({len(knots)}), got {len(values)}"
            )
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "values", values)

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        """The control at ``t``; an ``mpmath.mpf`` time gives an ``mpf`` value."""
        k, v = self.knots, self.values
        if len(k) == 1:
            return np.full(np.shape(t), v[0]) if isinstance(t, np.ndarray) else v[0]
        last = len(k) - 2
        if isinstance(t, np.ndarray):
            kk, vv = np.asarray(k, dtype=float), np.asarray(v, dtype=float)
            i = np.clip(np.searchsorted(kk, t, side="right") - 1, 0, last)
            w = np.clip((t - kk[i]) / (kk[i + 1] - kk[i]), 0.0, 1.0)
            return vv[i] + (vv[i + 1] - vv[i]) * w
        i = min(max(bisect_right(k, t) - 1, 0), last)
        zero = t - t  # lifts the data into the arithmetic of t (an mpf time keeps its precision)
        k0, k1, v0, v1 = (zero + c for c in (k[i], k[i + 1], v[i], v[i + 1]))
        w = min(max((t - k0) / (k1 - k0), 0), 1)
        return v0 + (v1 - v0) * w

    def discontinuities(self) -> tuple[float, ...]:
        """The kinks: every knot when there are at least two, else none."""
        return self.knots if len(self.knots) > 1 else ()


@dataclass(frozen=True)
class SmoothControl:
    """An arbitrary control ``u(t)`` given by a callable.

    Parameters
    ----------
    function : callable
        ``u(t)``; it may be vectorised over NumPy arrays or scalar only.  For
        :func:`simulate_mpmath` it must accept an ``mpmath.mpf`` time.
    breakpoints : tuple of float
        Times where ``u`` or a low derivative is discontinuous; the integrators
        restart there.
    """

    function: Callable[[float], float]
    breakpoints: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not callable(self.function):
            raise ModelError(f"function: must be callable, got {self.function!r}")
        breakpoints = _real_tuple("breakpoints", self.breakpoints)
        _strictly_increasing("breakpoints", breakpoints)
        object.__setattr__(self, "breakpoints", breakpoints)

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        """The control at ``t`` (element by element if ``function`` is not vectorised)."""
        if isinstance(t, np.ndarray):
            try:
                out = np.asarray(self.function(t), dtype=float)
            except (TypeError, ValueError):
                out = None
            if out is None or out.shape != t.shape:
                out = np.array([float(self.function(s)) for s in t.ravel()]).reshape(t.shape)
            return out
        value = self.function(t)
        return float(value) if isinstance(t, (float, int)) else value

    def discontinuities(self) -> tuple[float, ...]:
        """The declared breakpoints."""
        return self.breakpoints


Control = PiecewiseConstant | PiecewiseLinear | SmoothControl


def as_control(obj: object) -> Control:
    """Coerce ``obj`` to a control.

    A control is returned unchanged; a real number ``c`` becomes the constant
    ``PiecewiseConstant((0.0, 1.0), (c,))`` (constant for all ``t``); any other
    callable becomes a :class:`SmoothControl` without breakpoints.
    """
    if isinstance(obj, (PiecewiseConstant, PiecewiseLinear, SmoothControl)):
        return obj
    if _is_number(obj):
        return PiecewiseConstant((0.0, 1.0), (numeric_parameter("control", obj),))
    if callable(obj):
        return SmoothControl(obj)
    raise ModelError(f"control: must be a number, a callable or a piecewise control, got {obj!r}")


def _controls_for(system: ControlSystem, control: object) -> tuple[Control, ...]:
    """One control per input of ``system``; a bare control is allowed for a single input."""
    items = tuple(control) if isinstance(control, (list, tuple)) else (control,)
    expected = len(system.controls)
    if len(items) != expected:
        names = ", ".join(u.name for u in system.controls) or "none"
        raise ModelError(
            f"control: {system.name} has {expected} control(s) ({names}), got {len(items)}"
        )
    return tuple(as_control(c) for c in items)


# ---------------------------------------------------------------------------
# trajectories
# ---------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------
# numeric vector fields
# ---------------------------------------------------------------------------


def _check_system(system: object) -> ControlSystem:
    if not isinstance(system, ControlSystem):
        raise ModelError(f"system: must be a ControlSystem, got {type(system).__name__}")
    return system


def _lambdified(system: ControlSystem, backend: str) -> Callable:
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
        The control system (for the swimmer, eq. (2), ``eq:motion``).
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
    system = _check_system(system)
    if backend not in ("numpy", "mpmath"):
        raise ParameterError(f"backend: must be 'numpy' or 'mpmath', got {backend!r}")
    values = system.parameter_values(parameters)
    raw = _lambdified(system, backend)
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
    """Parameter dictionary ``{"E": (r^2 - 1)/(r^2 + 1)}`` of eq. (2) (``eq:motion``).

    Raises
    ------
    ParameterError
        If ``aspect_ratio`` is not a finite real number ``>= 1``.
    """
    r = numeric_parameter("aspect_ratio", aspect_ratio)
    if r < 1:
        raise ParameterError(f"aspect_ratio: must be >= 1 (prolate or sphere), got {r!r}")
    return {"E": float(shape_parameter(r))}


# ---------------------------------------------------------------------------
# common input handling
# ---------------------------------------------------------------------------


def _initial_state(system: ControlSystem, z0: object) -> tuple[object, ...]:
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


def _time_span(t_span: object) -> tuple[float, float]:
    if isinstance(t_span, (str, bytes)) or not isinstance(t_span, (Sequence, np.ndarray)):
        raise ParameterError(f"t_span: must be a pair (t0, tf), got {t_span!r}")
    if len(t_span) != 2:
        raise ParameterError(f"t_span: must be a pair (t0, tf), got {len(t_span)} values")
    t0, tf = (numeric_parameter("t_span", v) for v in t_span)
    if not t0 < tf:
        raise ParameterError(f"t_span: must be increasing (t0 < tf), got ({t0}, {tf})")
    return t0, tf


def _output_times(t_eval: object, t0: float, tf: float) -> np.ndarray:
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


def _segment_ends(controls: tuple[Control, ...], t0: float, tf: float) -> tuple[float, ...]:
    """``(t0, d_1, ..., d_k, tf)`` with every control discontinuity ``d_i`` in ``(t0, tf)``."""
    inside = {d for c in controls for d in c.discontinuities() if t0 < d < tf}
    return (t0, *sorted(inside), tf)


def _positive(name: str, value: object) -> float:
    out = numeric_parameter(name, value)
    if out <= 0:
        raise ParameterError(f"{name}: must be positive, got {out!r}")
    return out


def _split_outputs(times: np.ndarray, ends: tuple[float, ...]) -> list[np.ndarray]:
    """Output times of each segment ``[a, b)`` (the last segment is closed)."""
    groups = []
    for k, (a, b) in enumerate(pairwise(ends)):
        last = k == len(ends) - 2
        mask = (times >= a) & ((times <= b) if last else (times < b))
        groups.append(times[mask])
    return groups


# ---------------------------------------------------------------------------
# SciPy integrator
# ---------------------------------------------------------------------------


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
        The control system, e.g. :func:`kalman.systems.models.swimmer_in_shear` (eq. (2)).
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
    system = _check_system(system)
    controls = _controls_for(system, control)
    z_start = np.array([float(v) for v in _initial_state(system, z0)])
    t0, tf = _time_span(t_span)
    rtol, atol = _positive("rtol", rtol), _positive("atol", atol)
    if method not in SCIPY_METHODS:
        raise ParameterError(f"method: must be one of {', '.join(SCIPY_METHODS)}, got {method!r}")
    field = numeric_field(system, parameters)
    ends = _segment_ends(controls, t0, tf)
    if t_eval is None:
        times = np.union1d(np.linspace(t0, tf, DEFAULT_GRID_POINTS), ends)
    else:
        times = _output_times(t_eval, t0, tf)
    samples = []
    for (a, b), out_times in zip(pairwise(ends), _split_outputs(times, ends), strict=True):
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


# ---------------------------------------------------------------------------
# mpmath integrator (Gragg--Bulirsch--Stoer extrapolation)
# ---------------------------------------------------------------------------


def _extrapolated_step(
    rate: Callable[[mpmath.mpf, list], list],
    t: mpmath.mpf,
    z: list,
    f0: list,
    H: mpmath.mpf,
    tol: mpmath.mpf,
) -> tuple[list | None, int]:
    """One Gragg--Bulirsch--Stoer step of length ``H`` from ``(t, z)``.

    The modified midpoint rule with ``n_j = 2 j`` substeps and Gragg's
    smoothing has an error expansion in even powers of ``H / n_j``; the
    Aitken--Neville table extrapolates it to ``h -> 0``.  Returns the most
    extrapolated value and its column once two successive diagonal entries
    agree to ``tol`` (relative to ``1 + |z|``), else ``(None, MAX_COLUMNS)``.
    """
    rows: list[list[list]] = []
    for j in range(1, MAX_COLUMNS + 1):
        n = 2 * j
        h = H / n
        previous = z
        current = [a + h * b for a, b in zip(z, f0, strict=True)]
        for m in range(1, n):
            slope = rate(t + m * h, current)
            advanced = [a + 2 * h * b for a, b in zip(previous, slope, strict=True)]
            previous, current = current, advanced
        slope = rate(t + H, current)
        row = [[(a + b + h * c) / 2 for a, b, c in zip(current, previous, slope, strict=True)]]
        for k in range(1, j):
            factor = (mpmath.mpf(n) / (n - 2 * k)) ** 2 - 1
            pairs = zip(row[k - 1], rows[-1][k - 1], strict=True)
            row.append([a + (a - b) / factor for a, b in pairs])
        rows.append(row)
        if j >= 2:
            error = max(abs(a - b) / (1 + abs(a)) for a, b in zip(row[-1], row[-2], strict=True))
            if error <= tol:
                return row[-1], j
    return None, MAX_COLUMNS


def _integrate_segment_mp(
    rate: Callable[[mpmath.mpf, list], list],
    a: mpmath.mpf,
    z: list,
    stops: list,
    tol: mpmath.mpf,
    step: mpmath.mpf,
) -> tuple[list[list], mpmath.mpf]:
    """States at each of ``stops`` (increasing, the last is the segment end); also the next step."""
    t, out = a, []
    smallest = (stops[-1] - a) * mpmath.mpf(2) ** (-mpmath.mp.prec // 2)
    for stop in stops:
        while t < stop:
            h = min(step, stop - t)
            new, column = _extrapolated_step(rate, t, z, rate(t, z), h, tol)
            if new is None:
                step = h / 2
                if step < smallest:
                    raise KalmanError(f"simulate_mpmath: step size underflow at t = {t}")
                continue
            t = stop if h == stop - t else t + h
            z = new
            if column <= MAX_COLUMNS // 2:
                step = max(step, 2 * h)
            elif column >= MAX_COLUMNS - 2:
                step = h * mpmath.mpf("0.6")
        out.append(z)
    return out, step


def _segment_rate(
    raw: Callable,
    controls: tuple[Control, ...],
    p: list,
    a: mpmath.mpf,
    b: mpmath.mpf,
) -> Callable[[mpmath.mpf, list], list]:
    """``z -> f(t, z, u(t))`` with ``u`` taken from the interior of ``[a, b]``."""
    scale = max(abs(a), abs(b), b - a)
    nudge = min((b - a) / 4, scale * mpmath.mpf(2) ** (8 - mpmath.mp.prec))
    lo, hi = a + nudge, b - nudge
    midpoint = (a + b) / 2
    for c in controls:
        try:
            mpmath.mpf(c(midpoint))
        except (TypeError, AttributeError, ValueError):
            raise ModelError(
                "control: must accept an mpmath.mpf time for simulate_mpmath "
                "(use mpmath functions in SmoothControl)"
            ) from None

    def rate(t: mpmath.mpf, z: list) -> list:
        inside = min(max(t, lo), hi)
        return raw(t, z, [mpmath.mpf(c(inside)) for c in controls], p)

    return rate


def simulate_mpmath(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    dps: int = 30,
    t_eval: Sequence[float] | np.ndarray | None = None,
) -> Trajectory:
    """Integrate ``dz/dt = f(z, u(t))`` in ``dps``-digit arithmetic with mpmath.

    An adaptive Gragg--Bulirsch--Stoer extrapolation (modified midpoint rule,
    step sequence ``2, 4, 6, ...``, up to :data:`MAX_COLUMNS` columns) is run
    with :data:`GUARD_DIGITS` extra digits; a step is accepted when the last two
    extrapolants agree to ``10**-(dps + 3)`` and halved otherwise.  The scheme
    shares nothing with :func:`simulate` beyond the symbolic field.

    Parameters
    ----------
    system, control, z0, t_span, parameters
        As for :func:`simulate`; entries of ``z0`` that are ``mpmath.mpf`` are
        used at full precision, other numbers through ``float``.
    dps : int
        Decimal digits of the result (at least 5).
    t_eval : array_like, optional
        Output times (strictly increasing, inside ``t_span``); by default the
        segment ends only, to keep the cost low.

    Returns
    -------
    Trajectory
        With ``z`` an object array of ``mpmath.mpf`` at ``dps`` digits and
        float times (which are exact binary fractions).
    """
    system = _check_system(system)
    controls = _controls_for(system, control)
    entries = _initial_state(system, z0)
    t0, tf = _time_span(t_span)
    if isinstance(dps, bool) or not isinstance(dps, int) or dps < 5:
        raise ParameterError(f"dps: must be an integer >= 5, got {dps!r}")
    values = system.parameter_values(parameters)
    ends = _segment_ends(controls, t0, tf)
    times = np.asarray(ends) if t_eval is None else _output_times(t_eval, t0, tf)
    raw = _lambdified(system, "mpmath")
    samples = []
    with mpmath.workdps(dps + GUARD_DIGITS):
        z = [v if isinstance(v, mpmath.mpf) else mpmath.mpf(float(v)) for v in entries]
        z = [+v for v in z]
        p = [mpmath.mpf(v) for v in values]
        tol = mpmath.mpf(10) ** (-(dps + 3))
        step = mpmath.mpf(min(tf - t0, 1.0))
        for (a, b), out_times in zip(pairwise(ends), _split_outputs(times, ends), strict=True):
            a_mp, b_mp = mpmath.mpf(a), mpmath.mpf(b)
            rate = _segment_rate(raw, controls, p, a_mp, b_mp)
            stops = [mpmath.mpf(s) for s in out_times if s > a] + [b_mp]
            stops = sorted(set(stops))
            states, step = _integrate_segment_mp(rate, a_mp, z, stops, tol, step)
            at = dict(zip(stops, states, strict=True))
            for s in out_times:
                samples.append(z if s == a else at[mpmath.mpf(s)])
            z = states[-1]
    with mpmath.workdps(dps):
        rounded = [[+v for v in row] for row in samples]
    z_out = np.empty((len(rounded), system.dimension), dtype=object)
    for i, row in enumerate(rounded):
        z_out[i, :] = row
    return Trajectory(
        t=np.asarray(times, dtype=float),
        z=z_out,
        states=tuple(s.name for s in system.states),
        restarts=ends[1:-1],
    )
