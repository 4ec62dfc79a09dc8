"""The textbook systems, as :class:`~kalman.systems.system.ControlSystem` objects.

Every system is built from its equations here; the checks derive everything
else (Hamiltonians, singular controls, brackets, minimum times) with the library.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from kalman.systems.system import ControlSystem

__all__ = [
    "SYMBOLS",
    "brockett_integrator",
    "cubic_drift",
    "double_integrator",
    "dubins_car",
    "fuller",
    "harmonic_oscillator",
    "square_drift",
    "systems",
    "unicycle",
    "zermelo_shear",
]

#: the states and controls of the textbook systems, by name
SYMBOLS = {
    name: sp.Symbol(name, real=True) for name in ("x", "y", "z", "v", "theta", "c", "u", "w")
}
x, y, z, v, theta, c, u, w = (SYMBOLS[k] for k in ("x", "y", "z", "v", "theta", "c", "u", "w"))


@cache
def double_integrator() -> ControlSystem:
    """``x' = v, v' = u``."""
    return ControlSystem.from_equations(
        "double_integrator", {x: v, v: u}, [u], meanings={"x": "position", "v": "velocity"}
    )


@cache
def harmonic_oscillator() -> ControlSystem:
    """``x' = v, v' = -x + u``."""
    return ControlSystem.from_equations(
        "harmonic_oscillator", {x: v, v: -x + u}, [u], meanings={"x": "position", "v": "velocity"}
    )


@cache
def zermelo_shear() -> ControlSystem:
    """``x' = cos theta, y' = sin theta + x, theta' = u``: a vehicle in a linear shear current."""
    return ControlSystem.from_equations(
        "zermelo_shear",
        {x: sp.cos(theta), y: sp.sin(theta) + x, theta: u},
        [u],
        meanings={"theta": "heading", "u": "turning rate"},
    )


@cache
def dubins_car() -> ControlSystem:
    """``x' = cos theta, y' = sin theta, theta' = u``: Dubins' car, at unit speed."""
    return ControlSystem.from_equations(
        "dubins_car",
        {x: sp.cos(theta), y: sp.sin(theta), theta: u},
        [u],
        meanings={"theta": "heading", "u": "turning rate"},
    )


@cache
def fuller() -> ControlSystem:
    """Fuller's problem as a Mayer problem: ``c' = x^2, x' = v, v' = u`` (minimise ``c(T)``).

    The costate of ``c`` is constant and plays the part of the cost multiplier
    of ``int x^2 dt``.
    """
    return ControlSystem.from_equations(
        "fuller", {c: x**2, x: v, v: u}, [u], meanings={"c": "accumulated cost int x^2 dt"}
    )


@cache
def brockett_integrator() -> ControlSystem:
    """``x' = u, y' = w, z' = x w - y u``."""
    return ControlSystem.from_equations(
        "brockett_integrator", {x: u, y: w, z: x * w - y * u}, [u, w]
    )


@cache
def unicycle() -> ControlSystem:
    """``x' = u cos theta, y' = u sin theta, theta' = w``."""
    return ControlSystem.from_equations(
        "unicycle",
        {x: u * sp.cos(theta), y: u * sp.sin(theta), theta: w},
        [u, w],
        meanings={"u": "forward speed", "w": "turning rate"},
    )


@cache
def square_drift() -> ControlSystem:
    """``x' = u, y' = x^2``."""
    return ControlSystem.from_equations("square_drift", {x: u, y: x**2}, [u])


@cache
def cubic_drift() -> ControlSystem:
    """``x' = u, y' = x^3``."""
    return ControlSystem.from_equations("cubic_drift", {x: u, y: x**3}, [u])


def systems() -> dict[str, ControlSystem]:
    """The systems ``kalman derive --paper-package textbook`` records, by label."""
    return {
        s.name: s
        for s in (
            double_integrator(),
            harmonic_oscillator(),
            zermelo_shear(),
            dubins_car(),
            fuller(),
            square_drift(),
            cubic_drift(),
        )
    }
