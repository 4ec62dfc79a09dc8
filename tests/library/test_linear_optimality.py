"""kalman.mintime.linear_optimality: a normal linear system steered to an equilibrium needs no global step."""

from __future__ import annotations

import math

import sympy as sp

from kalman.mintime.global_step import transcribe_min_time
from kalman.mintime.global_verdict import GLOBAL_GAP
from kalman.mintime.linear_optimality import linear_sufficiency
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions
from kalman.systems.system import ControlSystem
from kalman.textbook.systems import harmonic_oscillator

x, v, y, u, k = sp.symbols("x v y u k", real=True)
#: not from the paper or the textbook: a damped spring with a constant push, held at the
#: origin by the control u = -1/3
PUSHED = ControlSystem.from_equations(
    "pushed_spring", {x: v, v: -k * x - v / 5 + u + sp.Rational(1, 3)}, [u], parameters=[k]
)


def _problem(system, start, target, **extra):
    names = [s.name for s in system.states]
    return MinTimeProblem(system, -1.0, 1.0, dict(zip(names, start)), target, **extra)


def test_hypotheses_are_decided_from_the_field_the_target_and_the_bounds():
    origin = {"x": 0.0, "v": 0.0}
    pushed = linear_sufficiency(_problem(PUSHED, (1.0, 0.0), origin, parameters={"k": 2.0}))
    assert pushed is not None and pushed.rank == 2
    assert pushed.equilibrium_control == sp.Rational(-1, 3)
    oscillator = harmonic_oscillator()
    assert linear_sufficiency(_problem(oscillator, (3.0, 1.0), {"x": 0.0, "v": 0.0})) is not None
    # a target held only by a control outside the bounds (u_f = 2 - 1/3 at x_f = 1, k = 2)
    outside = _problem(PUSHED, (0.0, 0.0), {"x": 1.0, "v": 0.0}, parameters={"k": 2.0})
    assert linear_sufficiency(outside) is None
    # on the bound itself (u_f = 1): not strictly inside
    assert linear_sufficiency(_problem(oscillator, (0.0, 0.0), {"x": 1.0, "v": 0.0})) is None
    # not an equilibrium at all (v_f != 0 moves x), and a free final state
    assert linear_sufficiency(_problem(oscillator, (0.0, 0.0), {"x": 0.0, "v": 0.5})) is None
    assert linear_sufficiency(_problem(oscillator, (3.0, 1.0), {"x": 0.0})) is None
    # not normal: two identical decoupled lags driven by one control
    lags = ControlSystem.from_equations("lags", {x: -x + u, y: -y + u}, [u])
    assert linear_sufficiency(_problem(lags, (1.0, 0.5), {"x": 0.0, "y": 0.0})) is None
    # not linear
    bilinear = ControlSystem.from_equations("bilinear_spring", {x: v, v: -x + u * x + u}, [u])
    assert linear_sufficiency(_problem(bilinear, (1.0, 0.0), {"x": 0.0, "v": 0.0})) is None


def test_the_default_solve_skips_the_global_step_and_says_why():
    for problem in (
        _problem(PUSHED, (1.0, 0.0), {"x": 0.0, "v": 0.0}, parameters={"k": 2.0}),
        _problem(harmonic_oscillator(), (3.0, 1.0), {"x": 0.0, "v": 0.0}),
    ):
        solution = solve_min_time(problem)
        assert solution.certificate.passed
        assert solution.global_step.status == "not needed"
        assert "unique time-optimal control" in solution.optimality
        assert solution.transcription is None and "not needed" in solution.coverage.global_step
        # the same extremal as the search alone
        alone = solve_min_time(problem, SearchOptions(global_step="off"))
        assert solution.T == alone.T and solution.kinds == alone.kinds
        # and the transcription's cold starts, run anyway, find nothing faster
        cold = transcribe_min_time(problem, 16, 1.0)
        assert cold.success and cold.T >= solution.T * (1 - GLOBAL_GAP / 16)


def test_a_target_that_is_not_held_keeps_the_global_step():
    # x' = v, v' = -x + u: (0.5, 0) is held by u = 0.5, inside |u| <= 1, outside |u| <= 0.25
    oscillator = harmonic_oscillator()
    rest = {"x": 0.0, "v": 0.0}
    held = {"x": 0.5, "v": 0.0}
    assert linear_sufficiency(MinTimeProblem(oscillator, -1.0, 1.0, rest, held)) is not None
    assert linear_sufficiency(MinTimeProblem(oscillator, -0.25, 0.25, rest, held)) is None
    # (0, 0.5) is no equilibrium: the global step runs and its cold starts are read
    solution = solve_min_time(MinTimeProblem(oscillator, -1.0, 1.0, rest, {"x": 0.0, "v": 0.5}))
    assert solution.global_step.status == "agrees"
    assert math.isfinite(solution.transcription.cold_T)
