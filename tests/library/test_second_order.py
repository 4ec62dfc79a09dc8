"""Second-order sufficient conditions of the switching-time problem: what they establish, and when."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import kalman
from kalman.mintime.certificates.second_order import second_order_check
from kalman.mintime.propagators.propagation import Arc
from kalman.systems.system import ControlSystem

x1, x2, u = sp.symbols("x1 x2 u", real=True)
DOUBLE_INTEGRATOR = ControlSystem.from_equations("double_integrator", {x1: x2, x2: u}, [u])


def _check(problem, solution=None):
    solution = solution or kalman.solve_min_time(problem)
    c = solution.certificate
    return solution, second_order_check(problem, solution.arcs, c.costate_initial, normal=c.normal)


def test_double_integrator_to_the_origin_is_a_strict_strong_local_minimum():
    """min-max to the origin: tangent space {0}, regular switch, H1 != 0 elsewhere."""
    problem = kalman.MinTimeProblem(
        DOUBLE_INTEGRATOR, -1.0, 1.0, {"x1": 1.0, "x2": 0.0}, {"x1": 0.0, "x2": 0.0}
    )
    solution, check = _check(problem)
    assert solution.kinds == ("min", "max") and solution.T == pytest.approx(2.0, abs=1e-12)
    assert check.holds and check.strict_bang_bang
    assert check.tangent_dimension == 0 and check.eigenvalues == ()
    assert check.scope.startswith("strict strong local minimum")
    assert check.switch_slope > 0.1 and check.switching_margin > 1e-3


def test_a_vanishing_switching_function_at_the_final_time_is_not_strict_bang_bang():
    """Free final velocity: p2(T) = 0 makes H1(T) = 0, so only a weaker statement is made."""
    problem = kalman.MinTimeProblem(
        DOUBLE_INTEGRATOR, -1.0, 1.0, {"x1": 1.0, "x2": 0.0}, {"x1": 0.0}
    )
    solution, check = _check(problem)
    assert solution.kinds == ("min",) and solution.T == pytest.approx(math.sqrt(2), abs=1e-12)
    assert check.strict_bang_bang is False
    assert "strict bang-bang property fails" in check.scope
    assert "strong" not in check.scope


def test_with_a_singular_arc_the_statement_is_limited_to_the_arc_sequence():
    """The README's swimmer problem: min-singular-max, one tangent direction, positive curvature."""
    problem = kalman.MinTimeProblem(
        kalman.swimmer_in_shear(), -1.0, 1.0, {"x": 0, "y": 0, "theta": math.pi / 2},
        {"x": 1.0, "y": 2.0}, {"E": 5 / 13},
    )  # fmt: skip
    solution, check = _check(problem)
    assert solution.kinds == ("min", "singular", "max")
    assert check.tangent_dimension == 1 and check.eigenvalues[0] > 0.1
    assert check.holds and check.strict_bang_bang is None
    assert check.scope.startswith("strict local minimum among controls with this arc sequence")
    assert "singular arcs present" in check.summary()


def test_a_feasible_point_that_is_not_stationary_is_not_called_a_minimum():
    """min-max-min with durations (1.25, 2, 0.75) reaches the origin, but is not stationary."""
    problem = kalman.MinTimeProblem(
        DOUBLE_INTEGRATOR, -1.0, 1.0, {"x1": 1.0, "x2": 0.0}, {"x1": 0.0, "x2": 0.0}
    )
    # -a + b - c = 0 and 1 - 2ab + b^2 = 0 (the terminal conditions) at a = 1.25
    arcs = (Arc("min", 1.25, -1.0), Arc("max", 2.0, 1.0), Arc("min", 0.75, -1.0))
    check = second_order_check(problem, arcs, np.array([1.0, 1.0]), normal=True)
    assert not check.holds and check.tangent_dimension == 1
    assert "not a stationary point of the switching-time problem" in check.scope


def test_arcs_that_miss_the_target_are_refused_as_such():
    """A candidate that does not reach the target gets no statement at all."""
    problem = kalman.MinTimeProblem(
        DOUBLE_INTEGRATOR, -1.0, 1.0, {"x1": 1.0, "x2": 0.0}, {"x1": 0.0, "x2": 0.0}
    )
    arcs = (Arc("min", 1.0, -1.0), Arc("max", 1.1, 1.0))
    check = second_order_check(problem, arcs, np.array([1.0, 1.0]), normal=True)
    assert not check.holds and "miss the target" in check.scope


def test_a_certified_extremal_can_be_a_saddle_of_the_switching_time_problem():
    """Turning round in shear: a slower certified extremal has a negative reduced eigenvalue."""
    problem = kalman.MinTimeProblem(
        kalman.swimmer_in_shear(), -1.0, 1.0, {"x": 0, "y": 0, "theta": math.pi},
        {"x": 1.0, "y": 2.0}, {"E": 5 / 13},
    )  # fmt: skip
    solution = kalman.solve_min_time(problem, kalman.SearchOptions(runners_up=10))
    assert solution.second_order.holds
    saddles = []
    for runner in solution.runners_up:
        if runner.certificate is None or not runner.certificate.passed:
            continue
        cert = runner.certificate
        check = second_order_check(problem, runner.arcs, cert.costate_initial, normal=cert.normal)
        if check.eigenvalues and min(check.eigenvalues) < 0:
            saddles.append(check)
    assert saddles, "expected a certified extremal that is not a local minimum"
    assert all(not c.holds and "second-order condition not met" in c.scope for c in saddles)


def test_singular_arcs_in_costate_form_are_not_claimed_locally_optimal():
    """The four-state cross-current vehicle: its costate-form singular arc is outside the test."""
    from kalman.mintime.examples import cross_current_log

    problem = cross_current_log()
    solution = kalman.solve_min_time(problem, kalman.SearchOptions(max_arcs=2, starts=4))
    assert solution.kinds == ("max", "singular") and solution.certificate.passed
    assert not solution.second_order.holds
    assert "costate form" in solution.second_order.scope
    assert solution.optimality.endswith(solution.second_order.scope)
