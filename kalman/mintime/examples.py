"""Textbook minimum-time problems whose singular controls depend on the state.

A family of single-input control-affine problems from the optimal-control
literature, shared by the tests and the benchmark of the minimum-time solver
(``benchmarks/bench_singular.py``).  Each is built as a user would build it,
with :class:`~kalman.systems.system.ControlSystem` or the Faxén machinery, and
nothing about its solution is typed in: the singular controls, their order
and the optima are computed (:mod:`kalman.analysis.singular`,
:func:`kalman.mintime.search.solve_min_time`).

* ``cross_current``: a unit-speed vehicle in the linear cross-current
  ``y e_x``, steered by its turning rate ``|u| <= 1``, to a point with free
  final heading (the control-affine Zermelo problem; Bryson & Ho 1975, §2.7);
* ``cross_current_bounded``: ``cross_current`` with ``-1/2 <= u <= 1``: Zermelo's
  singular control ``u_s = -cos^2 theta`` leaves the bounds on the unconstrained
  optimum's singular arc, so the bound shapes the answer;
* ``zermelo_ramp``: the same vehicle in a current ``c x e_y`` growing along its path;
* ``cross_current_log``: ``cross_current`` with a fourth state, the log
  ``dw/dt = cos theta`` of the distance made along ``x`` through the water, free
  at the end.  With ``n = 4`` the conditions ``H = 0``, ``H1 = 0``, ``{H1, H0} = 0``
  cannot fix the costate, so the singular control stays in costate form
  ``u_s(z, p)``; the log does not act on the motion and is free, so the optimum
  is that of ``cross_current`` (a known answer for the costate-form solver);
* ``poiseuille_swimmer``: the spheroidal swimmer of Moreau et al. (2021) in plane Poiseuille
  flow whose amplitude is the control;
* ``shear_rotation_swimmer``: the swimmer in a controlled shear on top of a fixed
  solid-body rotation ``Omega``;
* ``jet``: a vehicle steered by its lateral acceleration across a jet
  ``dx/dt = 1/(1 + y^2)``, whose singular arc (riding the jet's axis) is of order two.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import sympy as sp

from kalman.mintime.problem import MinTimeProblem
from kalman.systems.faxen import Flow, swimmer_system
from kalman.systems.system import ControlSystem

__all__ = ["EXAMPLES", "example"]

x, y, theta, u, w = sp.symbols("x y theta u w", real=True)
log = sp.Symbol("log", real=True)
c = sp.Symbol("c", real=True)
Omega = sp.Symbol("Omega", real=True)


def cross_current() -> MinTimeProblem:
    """Unit speed in the current ``y e_x``, turning rate ``|u| <= 1``; target ``(4, -1)``."""
    system = ControlSystem.from_equations(
        "cross_current", {x: sp.cos(theta) + y, y: sp.sin(theta), theta: u}, [u]
    )
    return MinTimeProblem(system, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0}, {"x": 4, "y": -1})


def cross_current_bounded() -> MinTimeProblem:
    """:func:`cross_current` with ``-1/2 <= u <= 1`` (the singular control meets the bound)."""
    free = cross_current()
    return MinTimeProblem(free.system, -0.5, 1.0, free.initial, free.target)


def cross_current_log() -> MinTimeProblem:
    """:func:`cross_current` with the free log ``d log/dt = cos theta`` (singular control in costate form)."""
    system = ControlSystem.from_equations(
        "cross_current_log",
        {x: sp.cos(theta) + y, y: sp.sin(theta), theta: u, log: sp.cos(theta)},
        [u],
    )
    return MinTimeProblem(
        system, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0, "log": 0}, {"x": 4, "y": -1}
    )


def zermelo_ramp() -> MinTimeProblem:
    """Unit speed in the current ``c x e_y`` (``c = 1/2``), ``|u| <= 1``; target ``(2, 0)``."""
    system = ControlSystem.from_equations(
        "zermelo_ramp", {x: sp.cos(theta), y: sp.sin(theta) + c * x, theta: u}, [u], [c]
    )
    return MinTimeProblem(
        system, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0}, {"x": 2, "y": 0}, {"c": 0.5}
    )


def poiseuille_swimmer() -> MinTimeProblem:
    """The swimmer (``E = 0.4``) in Poiseuille flow ``u (1 - y^2) e_x``; ``(0, 0, pi/2)`` to ``(1, 2)``."""
    system = swimmer_system(Flow("poiseuille", sp.ImmutableMatrix([u * (1 - y**2), 0, 0])))
    return MinTimeProblem(
        system,
        -1.0,
        1.0,
        {"x": 0, "y": 0, "theta": math.pi / 2},
        {"x": 1, "y": 2},
        {"E": 0.4},
    )


def shear_rotation_swimmer() -> MinTimeProblem:
    """The swimmer (``E = 0.4``) in ``u y e_x`` plus a rotation ``Omega = 0.3``; to ``(1, 2)``."""
    flow = Flow(
        "shear_rotation",
        sp.ImmutableMatrix([u * y - Omega * y, Omega * x, 0]),
        parameters=(Omega,),
    )
    system = swimmer_system(flow)
    return MinTimeProblem(
        system,
        -1.0,
        1.0,
        {"x": 0, "y": 0, "theta": math.pi / 2},
        {"x": 1, "y": 2},
        {"E": 0.4, "Omega": 0.3},
    )


def jet() -> MinTimeProblem:
    """Lateral acceleration ``|u| <= 1`` across the jet ``dx/dt = 1/(1 + y^2)``; to ``x = 3``."""
    system = ControlSystem.from_equations("jet", {x: 1 / (1 + y**2), y: w, w: u}, [u])
    return MinTimeProblem(system, -1.0, 1.0, {"x": 0, "y": 0.5, "w": 0}, {"x": 3})


#: the examples by name
EXAMPLES: dict[str, Callable[[], MinTimeProblem]] = {
    "cross_current": cross_current,
    "cross_current_bounded": cross_current_bounded,
    "cross_current_log": cross_current_log,
    "zermelo_ramp": zermelo_ramp,
    "poiseuille_swimmer": poiseuille_swimmer,
    "shear_rotation_swimmer": shear_rotation_swimmer,
    "jet": jet,
}


def example(name: str) -> MinTimeProblem:
    """The example problem called ``name`` (one of :data:`EXAMPLES`)."""
    if name not in EXAMPLES:
        raise KeyError(f"example: unknown name {name!r} (known: {sorted(EXAMPLES)})")
    return EXAMPLES[name]()
