"""Extremals told apart by their final time, and multipliers the conditions leave free."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from kalman.mintime.certificates.certificate import MAXIMUM_CONDITION, certify
from kalman.mintime.certificates.multipliers import sign_keeping_multiplier
from kalman.mintime.indirect.extremal import extremal_key
from kalman.mintime.indirect.shooting import extremal_keys
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.propagation import Arc
from kalman.mintime.search import solve_min_time
from kalman.systems.system import ControlSystem

x, y, theta, u = sp.symbols("x y theta u", real=True)
v = sp.Symbol("v", positive=True)


def _car() -> ControlSystem:
    return ControlSystem.from_equations(
        "half_turn_car", {x: v * sp.cos(theta), y: v * sp.sin(theta), theta: u}, [u], [v]
    )


def _half_turn() -> MinTimeProblem:
    """From the origin heading east to (0, 2), heading free: one arc at u = 1, T = pi."""
    return MinTimeProblem(_car(), -1.0, 1.0, [0, 0, 0], {"x": 0, "y": 2}, {"v": 1})


def test_proportional_durations_are_distinct_extremals():
    """One arc for a half turn and for one and a half turns: the same fractions, two keys;
    one extremal found twice (to rounding): one key; the batched keys are the same."""
    assert extremal_key(0, np.array([math.pi])) != extremal_key(0, np.array([3 * math.pi]))
    assert extremal_key(0, np.array([math.pi])) == extremal_key(0, np.array([math.pi + 1e-12]))
    tau = np.array([[1.0, 2.0, 0.0], [3.0, 6.0, 0.0], [0.5, 0.25, 0.25]])
    keys = extremal_keys(np.array([1, 1, 2]), tau, np.array([2, 2, 3]))
    assert keys == [extremal_key(i, t[:L]) for i, t, L in zip([1, 1, 2], tau, [2, 2, 3])]
    assert keys[0] != keys[1]


def test_the_half_turn_is_certified_from_its_free_multipliers():
    """With the final heading free, the conditions leave p_y free; H1 = p_theta keeps its sign
    on the arc only for p_y <= 0, so the certificate must take such a member."""
    problem = _half_turn()
    cert = certify(problem, [Arc("max", math.pi, 1.0)])
    assert not cert.multipliers_unique
    assert cert.passed, [c.name for c in cert.failed()]
    assert cert.condition(MAXIMUM_CONDITION).value <= 1e-9
    solution = solve_min_time(problem)
    assert [a.kind for a in solution.arcs] == ["max"]
    assert abs(solution.T - math.pi) < 1e-10


def test_the_linear_programme_keeps_the_sign_where_a_member_can():
    """Two free directions; H1 = c1 s - c2 on one max arc (samples s in [0, 1]) with p0 = -c3:
    the member found has H1 >= 0 on the arc, where the start (c2 = 1) has not."""
    null = np.eye(3)[[0, 1, 2]]  # v = (p1, p2, p0): all of R^3 (k = 3)
    s = np.linspace(0.0, 1.0, 5)
    g = np.zeros((1, 5, 2))
    g[0, :, 0], g[0, :, 1] = s, -1.0  # H1 = p1 s - p2
    start = np.array([0.0, 1.0, -1.0])
    v_best = sign_keeping_multiplier(null, g, np.array([1.0]), np.array([False]), start)
    assert v_best is not None and abs(v_best[2] + 1.0) < 1e-12
    assert np.all(g[0] @ v_best[:2] >= -1e-12)
    # no normal member: p0 is fixed at 0 by the conditions
    assert sign_keeping_multiplier(null[:2], g, np.array([1.0]), np.array([False]), start) is None
