"""Tests of :meth:`kalman.mintime.propagators.arcs.Propagator.chain`: a sequence of closed-form arcs at once.

The chain reuses the trigonometric values of ``theta`` at every junction and, for
``epsilon = 0``, evaluates a batch with straight arcs whole; neither may change a
single bit of the result, which is what the minimum-time solver's byte-identical
reports rest on.
"""

from __future__ import annotations

import numpy as np
import pytest

from kalman.errors import ParameterError
from kalman.mintime.propagators.arcs import ShearSwimmerArcs, propagator_for
from kalman.mintime.propagators.jeffery_arcs import _trig, jeffery_arc, jeffery_arc_with_trig
from kalman.systems.models import swimmer_in_shear

#: the shape ``E`` of a sphere (elementwise formulas) and of ``r = 1.5`` (with quadrature)
SHAPES = (0.0, 5 / 13)


def _batch(seed: int, B: int = 23, N: int = 4):
    """Random starts, controls in ``{-1, 0, 1}`` (0: straight, singular), durations, costates."""
    rng = np.random.default_rng(seed)
    z0 = rng.uniform(-2.0, 2.0, (B, 3))
    U = rng.choice([-1.0, 0.0, 1.0], (B, N))
    tau = rng.uniform(0.0, 1.5, (B, N))
    p0 = rng.standard_normal((B, 3))
    return z0, U, U == 0, tau, p0


def _propagator(E_value: float) -> ShearSwimmerArcs:
    prop = propagator_for(swimmer_in_shear(), {"E": E_value})
    assert isinstance(prop, ShearSwimmerArcs)
    return prop


@pytest.mark.parametrize("E_value", SHAPES)
def test_chain_equals_the_arcs_one_by_one_bit_for_bit(E_value: float) -> None:
    """chain(z, p, ...) gives exactly the states, costates, Psi and rates of step after step."""
    prop = _propagator(E_value)
    z0, U, S, tau, p0 = _batch(1)
    chained = prop.chain(z0, p0, U, S, tau)
    z, p = z0, p0
    for j, link in enumerate(chained):
        alone = prop.step(z, p, U[:, j], S[:, j], tau[:, j])
        for name in ("state", "costate", "jacobian", "rate"):
            assert np.array_equal(getattr(link, name), getattr(alone, name)), (j, name)
        z, p = alone.state, alone.costate


@pytest.mark.parametrize("E_value", SHAPES)
def test_state_chain_equals_state_steps_bit_for_bit(E_value: float) -> None:
    """chain(z, None, ...) gives exactly the states, Phi and rates of state_step after state_step."""
    prop = _propagator(E_value)
    z0, U, S, tau, _ = _batch(2)
    z = z0
    for j, link in enumerate(prop.chain(z0, None, U, S, tau)):
        z1, Phi, f = prop.state_step(z, U[:, j], S[:, j], tau[:, j])
        assert link.costate is None
        assert np.array_equal(link.state, z1) and np.array_equal(link.jacobian, Phi)
        assert np.array_equal(link.rate, f)
        z = z1


@pytest.mark.parametrize("E_value", SHAPES)
def test_carried_trigonometric_values_change_nothing(E_value: float) -> None:
    """Passing the start's sin, cos, cos 2theta, sin 2theta gives the same arcs as recomputing them."""
    z0, U, _, tau, _ = _batch(3)
    fresh, _, _ = jeffery_arc_with_trig(z0, U[:, 0], tau[:, 0], E_value)
    carried, _, _ = jeffery_arc_with_trig(
        z0, U[:, 0], tau[:, 0], E_value, start=_trig(z0[:, 2], E_value), checked=True
    )
    public = jeffery_arc(z0, U[:, 0], tau[:, 0], E_value)
    for name in ("state", "transition", "rate", "omega0", "omega1"):
        assert np.array_equal(getattr(fresh, name), getattr(carried, name)), name
        assert np.array_equal(getattr(fresh, name), getattr(public, name)), name


def test_wrong_carried_values_are_seen() -> None:
    """Carrying the trigonometric values of another orientation changes the arc (the test can fail)."""
    z0, U, _, tau, _ = _batch(4)
    fresh, _, _ = jeffery_arc_with_trig(z0, U[:, 0], tau[:, 0], 0.0)
    wrong = _trig(z0[:, 2] + 1e-3, 0.0)
    moved, _, _ = jeffery_arc_with_trig(z0, U[:, 0], tau[:, 0], 0.0, start=wrong, checked=True)
    assert not np.array_equal(fresh.state, moved.state)


def test_generated_shear_must_vanish_on_straight_arcs() -> None:
    """A closed-form propagator whose shear does not vanish where the turning does is refused."""
    numerics = _propagator(0.0).numerics
    prop = ShearSwimmerArcs(0.0, numerics, turning=lambda u: u, shear=lambda u: u + 1.0)
    z0, _, _, tau, _ = _batch(5)
    straight = np.zeros(len(z0))
    with pytest.raises(ParameterError, match="shear: must vanish on straight arcs"):
        prop.state_step(z0, straight, np.zeros(len(z0), dtype=bool), tau[:, 0])
