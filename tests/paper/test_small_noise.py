"""Tests of :mod:`kalman.stochastic.small_noise`: exact small-noise covariance, exact sphere spreads.

The closed forms are compared with independent numerics (the differential
Lyapunov equation integrated by SciPy, Gauss--Legendre quadrature, Monte
Carlo), and every comparison is shown to reject a slightly wrong model.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kalman.checks.experiments.noise_setup import (
    paper_noise_setting,
    paper_small_noise_amplification,
)
from kalman.errors import ModelError, ParameterError
from kalman.simulation.controls import PiecewiseConstant
from kalman.stochastic.small_noise import (
    D,
    T,
    small_noise_covariance,
    small_noise_covariance_numeric,
    sphere_spread,
    straight_swimming_variance,
)
from kalman.stochastic.spread import spread
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

FEW = settings(
    max_examples=5, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
SPHERE = {"E": 0}
T_END = 5 * math.pi


def _shear_sign_flipped() -> ControlSystem:
    """eq. (2) with the advection ``u y`` of the wrong sign (a slightly wrong model)."""
    system = swimmer_in_shear()
    (u,) = system.controls
    field = list(system.field)
    field[0] = field[0].subs(u, -u)
    return ControlSystem(
        "wrong-shear", system.states, system.controls, system.parameters, sp.ImmutableMatrix(field)
    )


def _numeric(system, breaks, values, theta0) -> np.ndarray:
    control = PiecewiseConstant(tuple(float(b) for b in breaks), tuple(float(v) for v in values))
    return small_noise_covariance_numeric(
        system, control, (0.0, 0.0, float(theta0)), (0.0, float(breaks[-1])), {"E": 0.0}
    )


def _closed(system, breaks, values, theta0) -> np.ndarray:
    result = small_noise_covariance(system, breaks, values, (0, 0, theta0), SPHERE)
    return np.array(sp.N(result.covariance, 20), dtype=float)


@pytest.fixture(scope="module")
def paper():
    return paper_small_noise_amplification()


def test_paper_limit_matches_the_lyapunov_equation(paper):
    """Both exact spread coefficients agree with SciPy's Lyapunov integration to 1e-10."""
    setting = paper_noise_setting()
    for case, control in ((paper.with_flow, setting.flow), (paper.without_flow, setting.still)):
        numeric = small_noise_covariance_numeric(
            setting.system, control, setting.z0, (0.0, T_END), setting.parameters
        )
        exact = np.array(sp.N(case.covariance, 20), dtype=float)
        assert np.allclose(numeric, exact, rtol=1e-10, atol=0)
        assert math.isclose(np.trace(numeric), float(case.spread_coefficient), rel_tol=1e-10)


def test_paper_limit_without_flow_is_T_cubed_over_three(paper):
    """No flow: sigma_e^2 / D -> T^3/3, the leading term of the exact straight-swimming variance."""
    leading = sp.series(straight_swimming_variance(), D, 0, 2).removeO().coeff(D)
    assert sp.simplify(leading - T**3 / 3) == 0
    assert sp.simplify(paper.without_flow.spread_coefficient - leading.subs(T, 5 * sp.pi)) == 0
    assert sp.simplify(paper.with_flow.spread_coefficient - leading.subs(T, 5 * sp.pi)) != 0


def test_wrong_shear_sign_is_refuted_by_the_lyapunov_equation():
    """The closed form of the model with -u y in dx/dt does not match the true model's numerics."""
    breaks = tuple(k * sp.pi for k in range(4))
    values = (1, -1, 1)
    right = _numeric(swimmer_in_shear(), breaks, values, sp.pi / 4)
    assert np.allclose(_closed(swimmer_in_shear(), breaks, values, sp.pi / 4), right, rtol=1e-10)
    wrong = _closed(_shear_sign_flipped(), breaks, values, sp.pi / 4)
    assert not np.allclose(wrong, right, rtol=1e-3)


@st.composite
def piecewise_controls(draw):
    """1-3 segments of rational lengths in [1/2, 2], rational shear rates in [-2, 2]."""
    count = draw(st.integers(1, 3))
    lengths = [Fraction(draw(st.integers(2, 8)), 4) for _ in range(count)]
    values = [Fraction(draw(st.integers(-8, 8)), 4) for _ in range(count)]
    theta0 = Fraction(draw(st.integers(-12, 12)), 8)
    breaks = [Fraction(0)]
    for length in lengths:
        breaks.append(breaks[-1] + length)
    exact = lambda seq: tuple(sp.Rational(q.numerator, q.denominator) for q in seq)
    return exact(breaks), exact(values), sp.Rational(theta0.numerator, theta0.denominator)


@FEW
@given(piecewise_controls())
def test_closed_form_matches_quadrature_at_random_controls(case):
    """Exact covariance equals the integrated Lyapunov equation; a wrong shear sign does not."""
    breaks, values, theta0 = case
    numeric = _numeric(swimmer_in_shear(), breaks, values, theta0)
    closed = _closed(swimmer_in_shear(), breaks, values, theta0)
    scale = np.abs(numeric).max()
    assert np.max(np.abs(closed - numeric)) <= 1e-9 * scale
    if any(v != 0 for v in values):
        wrong = _closed(_shear_sign_flipped(), breaks, values, theta0)
        assert np.max(np.abs(wrong - numeric)) > 1e-6 * scale


def test_amplification_factor_is_exact_and_reported_in_latex(paper):
    """The factor is the square root of an exact expression in pi, decimals from 30 digits."""
    assert paper.factor_squared.free_symbols == set()
    assert paper.factor_squared.has(sp.pi)
    assert sp.simplify(paper.factor**2 - paper.factor_squared) == 0
    value = float(sp.N(paper.factor, 30))
    assert paper.decimal(12).startswith(f"{value:.10f}"[:11])
    assert sp.latex(paper.factor_squared) in paper._repr_latex_()
    assert sp.latex(paper.with_flow.spread_coefficient) in paper.with_flow._repr_latex_()


def test_symbolic_initial_angle_reduces_to_the_paper_case(paper):
    """With theta0 a symbol, substituting pi/4 gives the paper's coefficient; pi/3 does not."""
    theta0 = sp.Symbol("theta_0", real=True)
    general = paper_small_noise_amplification(theta0=theta0).with_flow.spread_coefficient
    assert theta0 in general.free_symbols
    assert sp.simplify(general.subs(theta0, sp.pi / 4) - paper.with_flow.spread_coefficient) == 0
    assert sp.simplify(general.subs(theta0, sp.pi / 3) - paper.with_flow.spread_coefficient) != 0


def test_no_closed_form_for_elongated_swimmers():
    """For E != 0 the reference angle has no terminating Lie series: a ModelError, not a guess."""
    with pytest.raises(ModelError):
        small_noise_covariance(
            swimmer_in_shear(), (0, 1), (1,), (0, 0, 0), {"E": sp.Rational(1, 3)}
        )


def test_invalid_inputs_raise_parameter_errors():
    """Decreasing breaks, inexact numbers and missing parameters are rejected."""
    system = swimmer_in_shear()
    with pytest.raises(ParameterError):
        small_noise_covariance(system, (0, 2, 1), (1, 1), (0, 0, 0), SPHERE)
    with pytest.raises(ParameterError):
        small_noise_covariance(system, (0, 1), (0.5,), (0, 0, 0), SPHERE)
    with pytest.raises(ParameterError):
        small_noise_covariance(system, (0, 1), (1,), (0, 0, 0), {})
    with pytest.raises(ParameterError):
        paper_small_noise_amplification(half_periods=0)


# ---------------------------------------------------------------------------
# exact spreads of the sphere at finite D
# ---------------------------------------------------------------------------


def test_sphere_spread_without_flow_equals_the_closed_form():
    """Quadrature of the Gaussian moments equals the SymPy closed form for u = 0."""
    still = PiecewiseConstant((0.0, T_END), (0.0,))
    for d in (1e-3, 0.05, 0.5):
        at = {D: sp.Rational(str(d)), T: 5 * sp.pi}  # exact: the closed form cancels at small D
        exact = float(sp.N(straight_swimming_variance().subs(at), 30))
        assert math.isclose(sphere_spread(still, 0.3, T_END, d) ** 2, exact, rel_tol=1e-12)
        assert not math.isclose(sphere_spread(still, 0.3, T_END, 2 * d) ** 2, exact, rel_tol=1e-3)


def test_sphere_spread_tends_to_the_small_noise_limit(paper):
    """sigma_e^2 / D -> the exact coefficient as D -> 0, with an O(D) gap."""
    flow = paper_noise_setting().flow
    c = float(sp.N(paper.with_flow.spread_coefficient, 20))
    gaps = [abs(sphere_spread(flow, math.pi / 4, T_END, d) ** 2 / d - c) / c for d in (1e-5, 1e-4)]
    assert gaps[0] < 1e-4 and 5 < gaps[1] / gaps[0] < 20


def test_sphere_spread_quadrature_has_converged():
    """24 and 48 Gauss-Legendre nodes agree to 1e-12 with the flow on."""
    flow = paper_noise_setting().flow
    for d in (1e-3, 0.1):
        a = sphere_spread(flow, math.pi / 4, T_END, d)
        b = sphere_spread(flow, math.pi / 4, T_END, d, nodes=48)
        assert math.isclose(a, b, rel_tol=1e-12)


def test_monte_carlo_spread_holds_the_exact_value():
    """The 0.999 interval of the Euler-Maruyama sigma_e holds the exact value; a sign flip not."""
    setting = paper_noise_setting(steps_per_half_period=200)
    d = 0.02
    s = spread(setting.ensemble(True, d, 3000, 12).positions(), confidence=0.999)
    exact = sphere_spread(setting.flow, math.pi / 4, T_END, d)
    assert s.low <= exact <= s.high
    flipped = PiecewiseConstant(setting.flow.breaks, tuple(-v for v in setting.flow.values))
    assert not s.low <= sphere_spread(flipped, math.pi / 4, T_END, d) <= s.high


def test_impulse_response_quadrature_matches_the_closed_form(paper):
    """int |Phi(T, s) b|^2 ds by Gauss-Legendre over s, Phi from solve_ivp, equals the exact value."""
    from scipy.integrate import solve_ivp

    setting = paper_noise_setting()

    def response(s: float) -> np.ndarray:
        """(dx, dy)(T) after a unit kick of theta at s, by the variational equations."""
        stops = [b for b in setting.flow.breaks if b > s]
        z, start = np.array([0.0, 0.0, 1.0]), s
        for stop in stops:
            u = float(setting.flow(0.5 * (start + stop)))

            def rhs(t, w, u=u):
                theta = _reference_angle(t, setting)
                return [-math.sin(theta) * w[2] + u * w[1], math.cos(theta) * w[2], 0.0]

            z = solve_ivp(rhs, (start, stop), z, rtol=1e-12, atol=1e-13).y[:, -1]
            start = stop
        return z[:2]

    nodes, weights = np.polynomial.legendre.leggauss(20)
    total = 0.0
    for a, b in zip(setting.flow.breaks[:-1], setting.flow.breaks[1:]):
        for x, w in zip(nodes, weights):
            s = a + (b - a) * (x + 1) / 2
            total += w * (b - a) / 2 * float(np.sum(response(s) ** 2))
    exact = float(sp.N(paper.with_flow.spread_coefficient, 20))
    assert math.isclose(total, exact, rel_tol=1e-9)
    wrong = paper_small_noise_amplification(_shear_sign_flipped()).with_flow.spread_coefficient
    assert not math.isclose(total, float(sp.N(wrong, 20)), rel_tol=1e-4)


def _reference_angle(t: float, setting) -> float:
    """The noise-free angle of the sphere, ``theta0 - (1/2) int_0^t u``."""
    breaks = setting.flow.breaks
    turned = sum(
        float(setting.flow(0.5 * (p + q))) * (min(q, t) - p)
        for p, q in zip(breaks[:-1], breaks[1:])
        if p < t
    )
    return setting.z0[2] - 0.5 * turned
