"""Controls ``u(t)`` for the integrators: piecewise-constant, piecewise-linear, smooth.

They are small frozen value objects that validate their data and report
where they are not smooth (:meth:`discontinuities`), so that the integrators
of :mod:`kalman.simulation.simulate` restart there; for the swimmer
in shear (Moreau et al. 2021) the single control is the shear rate ``u(t)``.
"""

from __future__ import annotations

from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from numbers import Real

import numpy as np
import sympy as sp

from kalman.errors import ModelError, ParameterError
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "Control",
    "PiecewiseConstant",
    "PiecewiseLinear",
    "SmoothControl",
    "as_control",
    "controls_for",
]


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


def controls_for(system: ControlSystem, control: object) -> tuple[Control, ...]:
    """One control per input of ``system``; a bare control is allowed for a single input."""
    items = tuple(control) if isinstance(control, (list, tuple)) else (control,)
    expected = len(system.controls)
    if len(items) != expected:
        names = ", ".join(u.name for u in system.controls) or "none"
        raise ModelError(
            f"control: {system.name} has {expected} control(s) ({names}), got {len(items)}"
        )
    return tuple(as_control(c) for c in items)
