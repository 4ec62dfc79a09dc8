"""Angle targets read literally, modulo 2 pi or modulo pi, and the other readings reported."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from kalman.errors import ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

X, THETA, U = sp.symbols("x theta u", real=True)


def _rod(reading: str, heading: float = 1.3 * math.pi) -> MinTimeProblem:
    """A body sliding along ``x`` at ``cos^2 theta`` (apolar: same dynamics at ``theta + pi``)."""
    system = ControlSystem.from_equations("rod", {X: sp.cos(THETA) ** 2, THETA: U}, [U])
    return MinTimeProblem(
        system, -1.0, 1.0, {"x": 0.0, "theta": 0.0}, {"theta": heading}, angles={"theta": reading}
    )


def _swimmer(**changes) -> MinTimeProblem:
    """Appendix D's problem (``|u| <= 5``, ``r = 1.5``) to ``(1, 2, 0)``."""
    arguments = {
        "system": swimmer_in_shear(),
        "u_min": -5.0,
        "u_max": 5.0,
        "initial": {"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        "target": {"x": 1.0, "y": 2.0, "theta": 0.0},
        "parameters": shape_parameters(1.5),
    }
    arguments.update(changes)
    return MinTimeProblem(**arguments)


@pytest.mark.parametrize(
    ("reading", "turn"), [("literal", 1.3 * math.pi), ("2pi", 0.7 * math.pi), ("pi", 0.3 * math.pi)]
)
def test_each_reading_has_its_own_minimal_turn_and_reports_the_others(reading, turn):
    """Turning to 1.3 pi at |u| <= 1 takes 1.3 pi, 0.7 pi or 0.3 pi; each answer gives all three."""
    solution = solve_min_time(_rod(reading), SearchOptions(max_arcs=2, starts=2))
    assert abs(solution.T - turn) < 1e-9
    times = {r.reading: r.T for r in solution.readings}
    expected = {"literal": 1.3 * math.pi, "2pi": 0.7 * math.pi, "pi": 0.3 * math.pi}
    del expected[reading]
    assert set(times) == set(expected)
    for name, T in expected.items():
        assert abs(times[name] - T) < 1e-9
        assert not next(r for r in solution.readings if r.reading == name).same
    assert all(str(r) in solution.summary() for r in solution.readings)


def test_a_finer_reading_met_by_the_answer_needs_no_new_search():
    """The swimmer's optimum modulo 2 pi to theta_f = 0 ends at 0, so it answers the literal reading."""
    solution = solve_min_time(_swimmer(periodic=("theta",)), SearchOptions(max_arcs=4, starts=6))
    (literal,) = solution.readings
    assert literal.reading == "literal" and literal.same and literal.T == solution.T
    assert "meets theta = 0 literally" in literal.note


def test_readings_are_resolved_for_every_angle_target():
    """An angle target without a stated reading is literal; periodic is the 2 pi reading."""
    assert _swimmer().angles == {"theta": "literal"}
    assert _swimmer(periodic=("theta",)).angles == {"theta": "2pi"}
    assert _swimmer(target={"x": 1.0, "y": 2.0}).angles == {}


def test_modulo_pi_residual_wraps_by_pi():
    """Modulo pi, theta = -0.7 pi and 0.3 pi both meet theta_f = 1.3 pi; modulo 2 pi only -0.7 pi."""
    finals = np.array([[0.0, -0.7 * math.pi], [0.0, 0.3 * math.pi]])
    assert np.allclose(_rod("pi").terminal_residual(finals), 0.0, atol=1e-12)
    residual = _rod("2pi").terminal_residual(finals)
    assert abs(residual[0, 0]) < 1e-12 and abs(abs(residual[1, 0]) - math.pi) < 1e-12


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"angles": {"theta": "pi"}}, r"modulo pi needs the same dynamics .* theta -> theta \+ pi"),
        ({"angles": {"x": "2pi"}}, "x is not an angle of spheroid_shear"),
        ({"angles": {"theta": "literal"}, "periodic": ("theta",)}, "inconsistent with periodic"),
        ({"angles": {"theta": "modulo"}}, "a reading is one of"),
        ({"angles": {"phi": "2pi"}}, "'phi' is not a state"),
        ({"angles": {"y": "literal"}, "target": {"x": 1.0}}, "y has no terminal condition"),
        ({"periodic": ("x",)}, "periodic: 'x' is not an angle"),
        ({"angles": ["theta"]}, "must be a mapping"),
    ],
)
def test_inconsistent_readings_are_refused_in_one_line(changes, message):
    """A reading the model does not allow, or one contradicting periodic, is a one-line ParameterError."""
    with pytest.raises(ParameterError, match=message) as info:
        _swimmer(**changes)
    assert "\n" not in str(info.value)
