"""kalman.mintime.propagators.linear_arcs: exact arcs of z' = A z + b u + d against integration."""

from __future__ import annotations

import numpy as np
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from kalman.codegen.hamiltonian import hamiltonian_numerics
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs
from kalman.mintime.propagators.linear_arcs import LinearArcs, linear_coefficients
from kalman.systems.system import ControlSystem

x, v, y, u, k = sp.symbols("x v y u k", real=True)
#: a damped oscillator with a constant push and a parameter: linear, not homogeneous
PLANT = ControlSystem.from_equations(
    "pushed_oscillator",
    {x: v, v: -k * x - v / 5 + u + sp.Rational(1, 3), y: x - 2 * v},
    [u],
    parameters=[k],
)


def _pair():
    numerics = hamiltonian_numerics(PLANT, {"k": 2.0})
    coefficients = linear_coefficients(PLANT, {"k": 2.0})
    assert coefficients is not None
    return LinearArcs(*coefficients, numerics), IntegratedArcs(PLANT, {"k": 2.0}, numerics, None)


def test_coefficients_are_read_from_the_field():
    A, b, d = linear_coefficients(PLANT, {"k": 2.0})
    assert np.allclose(A, [[0, 1, 0], [-2, -0.2, 0], [1, -2, 0]])
    assert np.allclose(b, [0, 1, 0]) and np.allclose(d, [0, 1 / 3, 0])
    bilinear = ControlSystem.from_equations("bilinear", {x: v, v: u * x}, [u])
    assert linear_coefficients(bilinear, {}) is None
    free = ControlSystem.from_equations("free", {x: v, v: k * u}, [u], parameters=[k])
    assert linear_coefficients(free, {"k": 3.0})[1].tolist() == [0.0, 3.0]


@settings(max_examples=15, deadline=None)
@given(
    st.lists(st.floats(-2, 2), min_size=6, max_size=6),
    st.sampled_from([-1.0, 1.0]),
    st.floats(0.05, 3.0),
)
def test_ends_transition_and_rates_agree_with_integration(w0, control, tau):
    """Ends, Psi and the end rate of one arc: the closed form and DOP853 at 1e-12 agree."""
    exact, integrated = _pair()
    z0, p0 = np.array([w0[:3]]), np.array([w0[3:]])
    args = (z0, p0, np.array([control]), np.array([False]), np.array([tau]))
    a, b = exact.step(*args), integrated.step(*args)
    assert np.allclose(a.state, b.state, atol=1e-9) and np.allclose(a.costate, b.costate, atol=1e-9)
    assert np.allclose(a.jacobian, b.jacobian, atol=1e-8)
    assert np.allclose(a.rate, b.rate, atol=1e-9)
    times = np.array([[0.0, tau / 3, tau]])
    assert np.allclose(exact.states(z0, [control], [False], times)[0, -1], a.state[0])
    assert np.allclose(
        exact.states(z0, [control], [False], times),
        integrated.states(z0, np.array([control]), np.array([False]), times),
        atol=1e-9,
    )
