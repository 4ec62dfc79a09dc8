"""Tests of :mod:`kalman.mintime.problem`: the systems the solver takes, and what it refuses."""

from __future__ import annotations

import pytest
import sympy as sp

from kalman import ControlSystem, MinTimeProblem
from kalman.errors import ModelError
from kalman.mintime.problem import SOLVER_CLASS

x, y, u, w = sp.symbols("x y u w", real=True)
t = sp.Symbol("t", real=True)

OUTSIDE = {
    "two controls": (
        ControlSystem.from_equations("mi", {x: u, y: w}, controls=(u, w)),
        "2 controls",
    ),
    "time in the field": (
        ControlSystem.from_equations("td", {x: u, y: x + t}, controls=(u,)),
        "depends on the time t",
    ),
    "not affine in u": (
        ControlSystem.from_equations("na", {x: u**2, y: x}, controls=(u,)),
        "not affine in the control",
    ),
}


@pytest.mark.parametrize("case", sorted(OUTSIDE))
def test_a_system_outside_the_class_is_refused_in_one_line(case):
    """Multi-input, non-autonomous and non-affine systems are refused, naming the class."""
    system, why = OUTSIDE[case]
    with pytest.raises(ModelError) as info:
        MinTimeProblem(system, -1, 1, {"x": 0, "y": 0}, {"x": 1, "y": 1})
    message = str(info.value)
    assert why in message and SOLVER_CLASS in message and "\n" not in message


def test_a_system_inside_the_class_is_accepted():
    """The double integrator is autonomous, single-input and affine in its control."""
    system = ControlSystem.from_equations("dbl", {x: y, y: u}, controls=(u,))
    problem = MinTimeProblem(system, -1, 1, {"x": 1, "y": 0}, {"x": 0, "y": 0})
    assert problem.u_min == -1.0 and problem.u_max == 1.0
