"""CasADi on a free grid resolves the switch that equal intervals smear (the benchmarks' reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from kalman.errors import ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.systems.system import ControlSystem

pytest.importorskip("casadi", reason="casadi is not installed (optional extra 'casadi')")

from kalman.export.interop.free_grid import refine_on_free_grid  # noqa: E402
from kalman.export.interop.opti import cold_starts, min_time_opti  # noqa: E402

X, V, A = sp.symbols("x v a", real=True)
#: from (2, 1) to rest, |a| <= 1: a = -1 until the switching curve x = v^2 / 2, then a = +1
#: (Pontryagin et al. 1962): the switch at 1 + sqrt(2.5) and the end at 1 + 2 sqrt(2.5)
SWITCH, T_OPTIMAL = 1 + math.sqrt(2.5), 1 + 2 * math.sqrt(2.5)


@pytest.fixture(scope="module")
def problem_and_start():
    """The double integrator from (2, 1), and CasADi's solve of it on 40 equal intervals."""
    system = ControlSystem.from_equations("double_integrator", {X: V, V: A}, [A])
    problem = MinTimeProblem(system, -1.0, 1.0, {"x": 2.0, "v": 1.0}, {"x": 0.0, "v": 0.0})
    built = min_time_opti(problem, 40, guess=cold_starts(problem)[0])  # a = -1 throughout
    solved = built.opti.solve()
    start = (
        float(solved.value(built.T)),
        np.asarray(solved.value(built.u)).ravel(),
        np.asarray(solved.value(built.z)).T,
    )
    return problem, start


def test_the_free_grid_finds_the_switch_and_the_optimal_time(problem_and_start):
    """Equal intervals miss T by more than 1e-4; the free grid puts a node on the switch and
    finds T to 1e-8, its control at the bounds on either side, and reaches rest."""
    problem, (T, u, states) = problem_and_start
    assert abs(T - T_OPTIMAL) > 1e-4  # what the refinement has to repair
    result = refine_on_free_grid(problem, T, u, states)
    assert result.success, result.status
    assert abs(result.T - T_OPTIMAL) < 1e-8
    assert result.breaks[0] == 0 and math.isclose(result.breaks[-1], result.T, abs_tol=1e-12)
    assert np.all(np.diff(result.breaks) > 0)
    assert np.min(np.abs(result.breaks - SWITCH)) < 1e-6
    before = result.breaks[1:] <= SWITCH + 1e-6
    assert np.allclose(result.u[before], -1, atol=1e-6)
    assert np.allclose(result.u[~before], 1, atol=1e-6)
    assert np.allclose(result.states[-1], [0.0, 0.0], atol=1e-8)


def test_bad_starts_and_settings_are_refused(problem_and_start):
    """A start of the wrong shape, a spread of 1 and a non-integer substep count: one error."""
    problem, (T, u, states) = problem_and_start
    with pytest.raises(ParameterError, match=r"u, states: need shapes"):
        refine_on_free_grid(problem, T, u, states[:-1])
    with pytest.raises(ParameterError, match="spread: must be a number > 1"):
        refine_on_free_grid(problem, T, u, states, spread=1.0)
    with pytest.raises(ParameterError, match="substeps: must be an integer"):
        refine_on_free_grid(problem, T, u, states, substeps=2.5)
