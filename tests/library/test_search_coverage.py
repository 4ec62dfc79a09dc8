"""The search finds optima that need a detour or a short first arc, and says what it covered."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.optimize import least_squares

import kalman
from kalman.errors import InfeasibleError
from kalman.mintime.global_step import (
    Transcription,
    arcs_from_transcription,
    transcribe_min_time,
)
from kalman.mintime.search import _optimality
from kalman.mintime.solution import SearchOptions
from kalman.systems.system import ControlSystem

x, y, theta, u = sp.symbols("x y theta u", real=True)
DUBINS = ControlSystem.from_equations("dubins", {x: sp.cos(theta), y: sp.sin(theta), theta: u}, [u])


def _dubins_end(turns, durations):
    """End point of unit-speed circular (turn rate +-1) and straight arcs, in closed form."""
    px, py, heading = 0.0, 0.0, 0.0
    for w, t in zip(turns, durations):
        if w == 0:
            px, py = px + t * math.cos(heading), py + t * math.sin(heading)
        else:
            px += (math.sin(heading + w * t) - math.sin(heading)) / w
            py -= (math.cos(heading + w * t) - math.cos(heading)) / w
        heading += w * t
    return np.array([px, py])


def _shortest_dubins(target) -> float:
    """Shortest two- and three-piece path to ``target`` by seeded least squares (a reference)."""
    rng = np.random.default_rng(1)
    best = math.inf
    for turns in [(1, -1), (-1, 1), (1, 0), (-1, 0), (0, 1), (0, -1), (1, 0, -1), (-1, 0, 1)]:
        for _ in range(60):
            fit = least_squares(
                lambda t, turns=turns: _dubins_end(turns, t) - np.asarray(target),
                rng.uniform(0, 7, len(turns)),
                bounds=(0, 20),
            )
            if fit.cost < 1e-24:
                best = min(best, float(np.sum(fit.x)))
    return best


@pytest.mark.parametrize("target", [(0.5, 0.5), (-0.5, 0.2)])
def test_dubins_car_to_a_point_inside_its_turning_circle_gets_the_true_optimum(target):
    """The default search (with its global step) finds the shortest path, not a slower extremal."""
    problem = kalman.MinTimeProblem(
        DUBINS, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0}, {"x": target[0], "y": target[1]}
    )
    solution = kalman.solve_min_time(problem)
    assert solution.certificate.passed
    assert solution.T == pytest.approx(_shortest_dubins(target), abs=1e-8)
    assert solution.kinds == ("min", "max")


def test_the_global_step_climbs_a_ladder_of_final_times():
    """Starting far below the optimum (T = 0.7 against 6.2), the transcription still converges."""
    problem = kalman.MinTimeProblem(
        DUBINS, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0}, {"x": 0.5, "y": 0.5}
    )
    result = transcribe_min_time(problem, 16, time_scale=0.7)
    assert result.success and 5.5 < result.T < 7.0
    assert result.starts > 6  # more than the two rungs a nearby target needs


def test_a_switch_inside_an_interval_is_also_read_as_bang_bang():
    """Controls (0.5, 1, 1, 1): singular then max, or a short min piece then max."""
    problem = kalman.MinTimeProblem(
        DUBINS, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0}, {"x": 0.5, "y": 0.5}
    )
    coarse = Transcription(4, 4.0, np.array([0.5, 1.0, 1.0, 1.0]), np.zeros((5, 3)), True, 1, 1)
    assert [a.kind for a in arcs_from_transcription(problem, coarse)] == ["singular", "max"]
    split = arcs_from_transcription(problem, coarse, split=True)
    assert [a.kind for a in split] == ["min", "max"]
    assert split[0].duration == pytest.approx(0.25) and split[1].duration == pytest.approx(3.75)


def test_a_target_reached_only_by_a_long_detour_is_found():
    """The swimmer heading against x must turn round: T ~ 12, far beyond the first time scale."""
    problem = kalman.MinTimeProblem(
        kalman.swimmer_in_shear(), -1.0, 1.0, {"x": 0, "y": 0, "theta": math.pi},
        {"x": 1.0, "y": 2.0}, {"E": 5 / 13},
    )  # fmt: skip
    solution = kalman.solve_min_time(problem, SearchOptions(independent_check=True))
    assert solution.certificate.passed
    assert solution.certificate.condition("independent integration (DOP853)").passed
    assert 10 < solution.T < 14
    assert solution.coverage.time_scale == pytest.approx(5 * math.hypot(1.0, 2.0))  # one escalation


def test_an_unreachable_target_names_the_times_its_starts_covered():
    """t_max below the reach: 'no start of the search reached it', the passes and the range of T."""
    problem = kalman.MinTimeProblem(
        DUBINS, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0}, {"x": 3.0, "y": 0.0}, t_max=1.0
    )
    with pytest.raises(InfeasibleError) as caught:
        kalman.solve_min_time(problem)
    text = str(caught.value)
    assert "no start of the search reached it within t_max = 1" in text
    assert "starts spread over T in [" in text


def test_a_faster_transcription_within_its_allowance_is_not_called_slower():
    """T_transcription < T by less than the allowance: said so, never 'no faster control'."""
    coarse = Transcription(16, 5.7, np.ones(16), np.zeros((17, 3)), True, 6, 4)
    text = _optimality(5.75, coarse)
    assert "below this extremal but within its discretisation allowance" in text
    assert "no faster control was found" not in text
    assert "no faster control was found" in _optimality(5.6, coarse)
