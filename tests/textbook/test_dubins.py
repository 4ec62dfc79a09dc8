"""Dubins' car to a point (kalman.textbook.dubins): every CS and CC path, exact, and the claim."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from kalman.claims.mutation import mutation_report
from kalman.claims.paper import installed_papers
from kalman.claims.registry import Verdict, load_registry, registered_check
from kalman.systems.system import ControlSystem
from kalman.textbook.dubins import car_geometry, shortest_paths
from kalman.textbook.systems import dubins_car

TARGETS = [(2, 2), (3, -1), (-1, 3), (0.5, 0.5), (0, 1), (-2, -0.5)]


@pytest.fixture(scope="module")
def claim():
    return load_registry(paper=installed_papers()["textbook"]).get("dubins-min-time")


def _end(path, start=(0.0, 0.0, 0.0)):
    """Where the path's controls take the car, integrated numerically (DOP853)."""
    x, y, th = start
    durations = [float(a) for a in path.arcs]
    controls = [*path.senses, 0][: len(durations)] if path.family == "CS" else list(path.senses)
    state = np.array([x, y, th])
    for u, t in zip(controls, durations):
        if t == 0:
            continue
        sol = solve_ivp(
            lambda _, z, u=u: [np.cos(z[2]), np.sin(z[2]), u],
            (0, t),
            state,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        state = sol.y[:, -1]
    return state


@pytest.mark.parametrize("target", TARGETS)
def test_every_path_reaches_the_target(target):
    """Each enumerated CS and CC path, flowed with its controls, ends on the target."""
    paths = shortest_paths(dubins_car(), (0, 0, 0), target)
    assert paths, target
    for path in paths:
        end = _end(path)
        assert np.allclose(end[:2], target, atol=1e-9), (path, end)
        assert abs(sum(float(a) for a in path.arcs) - float(path.time)) < 1e-12


def test_a_target_inside_a_turning_circle_is_reached_by_cc():
    """(0, 1) is the centre of the left circle: no CS path turns left, and CC is shortest."""
    paths = shortest_paths(dubins_car(), (0, 0, 0), (0, 1))
    assert paths[0].family == "CC"
    assert all(p.senses != (1,) for p in paths)


def test_the_geometry_is_read_from_the_field():
    """Speed 2 and gain 1: lengths double, times stay (radius 2 at speed 2); not a car: refused."""
    x, y, th, u = sp.symbols("x y theta u", real=True)
    fast = ControlSystem.from_equations("fast", {x: 2 * sp.cos(th), y: 2 * sp.sin(th), th: u}, [u])
    assert car_geometry(fast) == (2, 1)
    slow = shortest_paths(dubins_car(), (0, 0, 0), (2, 2))[0].time
    assert sp.simplify(shortest_paths(fast, (0, 0, 0), (4, 4))[0].time - slow) == 0
    drift = ControlSystem.from_equations("drift", {x: sp.cos(th) + y, y: sp.sin(th), th: u}, [u])
    assert car_geometry(drift) is None
    with pytest.raises(ValueError, match="not a car"):
        shortest_paths(drift, (0, 0, 0), (1, 1))


def test_the_claim_is_confirmed_and_a_wrong_answer_refuted(claim):
    run = registered_check(claim.check)
    assert run(claim, claim.printed_latex).verdict == Verdict.CONFIRMED
    wrong = (r"T^{\star} = 2 + \arctan\frac{5}{3}", *claim.printed_latex[1:])
    outcome = run(claim, wrong)
    assert outcome.verdict == Verdict.REFUTED and outcome.witness is not None
    other = dataclasses.replace(claim, data={**claim.data, "families": ["CC", "CS", "CS"]})
    assert run(other, claim.printed_latex).verdict == Verdict.REFUTED


def test_every_formula_mutant_is_refuted(claim):
    from kalman.textbook.notation import NOTATION

    report = mutation_report(claim, NOTATION)
    assert report.counted > 0 and report.survived == ()
