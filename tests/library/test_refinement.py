"""kalman.mintime.indirect.refinement and the continuation of kalman.mintime.search: long sequences.

The harmonic oscillator ``x' = v``, ``v' = -x + u``, ``|u| <= 1``, steered to rest at the
origin from far away, ``(x, v) = (8, 5)``.  Its time-optimal control alternates between the
bounds, every interior arc exactly ``pi`` long (``H1 = p_v`` solves ``p_v'' = -p_v``, so its
zeros are ``pi`` apart: a closed-form property).  The optimum has 6 arcs; the search up to
the default ``max_arcs = 4`` ended with no certified answer (its fastest extremal, ``T =
17.44``, failed the maximum condition), and so did the global step's seeds.

Reference, in closed form: with ``u = c`` constant the state turns clockwise about ``(c, 0)`` at
unit rate, ``(x - c) + i v -> ((x - c) + i v) e^{-i t}``.  The sequence ``min``--``max``--...--``max``
with the four inner arcs of length ``pi`` ends at rest for exactly one pair of end arcs with
``0 < t_1, t_6 < pi``; ``mpmath.findroot`` at 40 digits on those two equations (from any start in
``[1, 2.5]^2``) gives ``t_1 = 0.60128203496914562335``, ``t_6 = 1.82347658193697527272`` and
``T = t_1 + 4 pi + t_6 = 14.991129231265293849913509832`` (:data:`CLOSED_FORM_T`).

A second reference: CasADi + IPOPT, RK4 multiple shooting with 4 substeps, control constant on each of
``N`` intervals, warm-started from the bang-bang synthesis, IPOPT ``tol = 1e-12``:
``T = 14.991822933398153`` (N = 400), ``14.991257281859925`` (N = 800) and
``14.991174272851087`` (N = 1600), decreasing towards the exact optimum as ``N`` grows.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from kalman.mintime.indirect.refinement import neighbouring_seeds, switching_proposals
from kalman.mintime.indirect.shooting import Shooting
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.arcs import propagator_for
from kalman.mintime.propagators.propagation import Arc
from kalman.mintime.search import solve_min_time
from kalman.systems.system import ControlSystem

x, v, u = sp.symbols("x v u", real=True)

#: the optimum from the closed-form flows (see the module docstring), and its end arcs
CLOSED_FORM_T = 14.991129231265293849913509832
CLOSED_FORM_ENDS = (0.60128203496914562335, 1.82347658193697527272)
#: CasADi RK4 multiple shooting (see the module docstring), by number of intervals
CASADI = {400: 14.991822933398153, 800: 14.991257281859925, 1600: 14.991174272851087}


def _oscillator(start=(8.0, 5.0)) -> MinTimeProblem:
    system = ControlSystem.from_equations("oscillator", {x: v, v: -x + u}, [u])
    return MinTimeProblem(system, -1.0, 1.0, {"x": start[0], "v": start[1]}, {"x": 0, "v": 0})


def test_an_arc_is_proposed_where_the_switching_function_has_the_wrong_sign():
    """From ``p(0) = (0, 1)``, ``H1 = p_v = cos t``: a ``max`` arc of length 5 is wrong on
    ``(pi/2, 3pi/2)``, so the proposal is ``max``--``min``--``max`` switching there."""
    problem = _oscillator()
    shooting = Shooting(problem, propagator_for(problem.system, {}, problem.bounds))
    (proposal,) = switching_proposals(shooting, ("max",), np.array([5.0]), np.array([0.0, 1.0]))
    kinds, tau = proposal
    assert kinds == ("max", "min", "max")
    np.testing.assert_allclose(tau, [math.pi / 2, math.pi, 5 - 1.5 * math.pi], atol=2e-3)
    assert switching_proposals(shooting, ("max",), np.array([1.0]), np.array([0.0, 1.0])) == []


def test_neighbouring_seeds_add_and_remove_an_arc_at_either_end():
    problem = _oscillator()
    arcs = (Arc("min", 1.0, -1.0), Arc("max", 2.0, 1.0))
    seeds = neighbouring_seeds(problem, arcs)
    assert seeds[0] == arcs
    words = {tuple(a.kind for a in s) for s in seeds}
    grown = {("min", "max", "min"), ("max", "min", "max")}
    assert words == {("min", "max"), ("max",), ("min",)} | grown
    assert all(math.isclose(sum(a.duration for a in s), 3.0, rel_tol=0.21) for s in seeds)
    removed = [s for s in seeds if len(s) == 1]  # a removed arc's time goes to its neighbour
    assert [[a.duration for a in s] for s in removed] == [[3.0], [3.0]]


@pytest.mark.slow
def test_six_bang_arcs_far_from_rest_with_the_default_options():
    """Found with the default options (continuation in the initial state), against CasADi."""
    solution = solve_min_time(_oscillator())
    assert solution.kinds == ("min", "max", "min", "max", "min", "max")
    inner = [a.duration for a in solution.arcs[1:-1]]
    np.testing.assert_allclose(inner, math.pi, rtol=1e-9)  # the closed-form property
    # CasADi approaches from above as N grows; ours is below its N = 1600 value, within its error
    assert CASADI[1600] - 1e-4 < solution.T < CASADI[1600]
    assert CASADI[1600] - solution.T < CASADI[800] - CASADI[1600]
    assert abs(solution.T - CLOSED_FORM_T) < 1e-10
    ends = (solution.arcs[0].duration, solution.arcs[-1].duration)
    np.testing.assert_allclose(ends, CLOSED_FORM_ENDS, atol=1e-10)
    assert solution.certificate.passed
    assert "continued in the initial state" in solution.coverage.continuation
    # the global step (N = 16) is far above the optimum: it is cited as no evidence
    assert "no faster control was found" not in solution.optimality
    assert not solution.global_step.no_faster_control
