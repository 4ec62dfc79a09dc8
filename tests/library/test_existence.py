"""kalman.mintime.certificates.existence: a certificate that proves existence, not closeness.

The case: ``x' = cos theta``, ``y' = sin theta + x``, ``theta' = w``, ``w' = u``, ``|u| <= 1``,
from rest at the origin to ``(x, y) = (1, 0.5)``, ``theta`` and ``w`` free.  Reference, in
closed form: ``x' <= 1`` gives ``T >= 1``, and ``u = 0`` (``theta = w = 0``, ``x = t``,
``y = t^2/2``) attains it, one singular arc of length 1.  The solver used to certify
``singular``--``max`` with ``T = 0.999999999077``, below that bound: its last arc of length
``b = 0.00223`` moves the end by ``b^3/6 = 1.85e-9``, the scale of its miss ``9.2e-10``.
"""

from __future__ import annotations

import math

import pytest
import sympy as sp

from kalman.mintime.certificates.certificate import (
    ARCS_RESOLVED,
    HIGH_PRECISION_TERMINAL,
    LOWER_BOUND,
    certify,
)
from kalman.mintime.certificates.existence import time_lower_bound
from kalman.mintime.certificates.ranking import variant_of
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.propagation import Arc
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import Candidate, SearchOptions
from kalman.systems.system import ControlSystem

x, y, theta, w, u, c = sp.symbols("x y theta w u c", real=True)

#: the artefact the solver used to certify (durations as it printed them)
SPURIOUS = (Arc("singular", 0.9977705989093337, math.nan), Arc("max", 0.002229400167281333, 1.0))


def _four_state() -> MinTimeProblem:
    system = ControlSystem.from_equations(
        "four_state", {x: sp.cos(theta), y: sp.sin(theta) + x, theta: w, w: u}, [u]
    )
    return MinTimeProblem(
        system, -1.0, 1.0, {"x": 0, "y": 0, "theta": 0, "w": 0}, {"x": 1, "y": 0.5}
    )


def test_the_artefact_is_degenerate_and_below_the_proven_bound():
    """The old answer meets every necessary condition to 1e-9, and fails existence."""
    cert = certify(_four_state(), SPURIOUS)
    assert not cert.passed and cert.kind == "degenerate"
    assert all(c.passed for c in cert.conditions if c.group == "necessary")
    miss = cert.condition(HIGH_PRECISION_TERMINAL).value
    assert miss == pytest.approx(9.23e-10, rel=0.01)  # 20 digits: the miss is real
    resolved = cert.condition(ARCS_RESOLVED)
    b = SPURIOUS[1].duration
    assert resolved.value == pytest.approx(miss / (b**3 / 6), rel=0.02) and not resolved.passed
    bound = cert.condition(LOWER_BOUND)
    assert bound.value == pytest.approx(1 - sum(a.duration for a in SPURIOUS), rel=1e-6)
    assert not bound.passed and "T >= 1 from |dx/dt| <= 1" in bound.measure
    assert cert.summary().startswith("degenerate:")


def test_the_one_arc_answer_passes_every_check():
    """``u = 0`` for ``T = 1``: every necessary condition and existence check holds."""
    cert = certify(_four_state(), (Arc("singular", 1.0, math.nan),))
    assert cert.passed and cert.kind == "Pontryagin extremal"
    assert cert.condition(HIGH_PRECISION_TERMINAL).value < 1e-15
    assert "all 14 necessary conditions and 3 existence checks hold" in cert.summary()


def test_speed_bounds_are_proved_by_interval_enclosure():
    """A bound exists only where a targeted rate is enclosed for every state and control."""
    four = time_lower_bound(_four_state())
    assert (four.value, four.state, four.speed) == (1.0, "x", 1.0)
    assert str(four).startswith("T >= 1, since |dx/dt| = |cos(theta)| <= 1")
    car = ControlSystem.from_equations(
        "car", {x: c * sp.cos(theta), y: sp.sin(theta), theta: u}, [u], [c]
    )
    to = MinTimeProblem(car, -1, 1, {"x": 0, "y": 0, "theta": 0}, {"x": 0.9, "y": -0.5}, {"c": 3})
    assert time_lower_bound(to).value == pytest.approx(0.5) and time_lower_bound(to).state == "y"
    drift = ControlSystem.from_equations("drift", {x: y, y: u}, [u])  # x' = y is unbounded
    assert time_lower_bound(MinTimeProblem(drift, -1, 1, {"x": 0, "y": 0}, {"x": 1})) is None


def test_runners_up_of_one_sequence_and_time_are_variants():
    arcs = (Arc("max", 1.0, 1.0), Arc("min", 0.5, -1.0))
    seen = Candidate(("max", "min"), arcs, 1.5, 0.0, 1)
    assert variant_of(seen, ("max", "min"), [1.0 + 1e-3, 0.5 - 1e-3])
    assert not variant_of(seen, ("max", "min"), [1.1, 0.4])  # other durations
    assert not variant_of(seen, ("max", "min"), [1.0, 0.5 + 1e-6])  # another T
    assert not variant_of(seen, ("min", "max"), [1.0, 0.5])


def test_the_search_returns_the_singular_arc_and_no_shorter_artefact():
    """Two arcs at most, no global step (the quick form of the default case below)."""
    solution = solve_min_time(_four_state(), SearchOptions(max_arcs=2, global_step="off"))
    assert solution.kinds == ("singular",)
    assert abs(solution.T - 1.0) < 1e-12
    assert all(c.T >= 1.0 - 1e-12 for c in solution.runners_up)


@pytest.mark.slow
def test_default_options_return_the_one_arc_answer():
    """With the default options (46 sequences, the global step), about 5 minutes here."""
    solution = solve_min_time(_four_state())
    assert solution.kinds == ("singular",)
    assert abs(solution.T - 1.0) < 1e-12
    assert all(c.T >= 1.0 - 1e-12 for c in solution.runners_up)
    assert solution.certificate.condition(LOWER_BOUND).passed
