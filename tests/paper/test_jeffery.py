"""Tests of :mod:`kalman.analysis.jeffery` and :mod:`kalman.mintime.propagators.jeffery_arcs`: the CAS proof, the closed forms and their numeric code."""

from __future__ import annotations

import dataclasses
import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kalman.analysis.jeffery import (
    jeffery_period,
    jeffery_solution,
    phi,
    theta0,
    verify_jeffery_solution,
    x0,
    y0,
)
from kalman.errors import ParameterError
from kalman.mintime.propagators.jeffery_arcs import asinh_cos_integral, jeffery_arc, jeffery_states
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.extrapolation import simulate_mpmath
from kalman.systems.faxen import E, r, shape_parameter, u
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import TIME, ControlSystem

FAST = settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])

shapes = st.floats(0.0, 0.9)
controls = st.sampled_from([-5.0, -1.0, -0.3, 0.0, 0.7, 1.0, 5.0])
durations = st.floats(0.05, 8.0)
states = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-4, 4))


@pytest.fixture(scope="module")
def proof():
    """The CAS verdicts on the derived solution (computed once)."""
    return {c.name: c for c in verify_jeffery_solution()}


def test_solution_is_proved_to_solve_the_equations_of_motion(proof) -> None:
    """Every residual of eq. (2), the initial state and the sphere limit simplify to 0."""
    assert set(proof) >= {"theta", "y", "cos integral", "x", "initial state", "sphere"}
    assert all(c.verdict == "proved" for c in proof.values()), proof


def test_perturbed_phase_rate_is_refuted() -> None:
    """Flipping the sign of Omega breaks the theta equation, with an mpmath witness."""
    sol = jeffery_solution()
    wrong = dataclasses.replace(sol, phase_rate=-sol.phase_rate)
    verdicts = {c.name: c for c in verify_jeffery_solution(wrong)}
    assert verdicts["theta"].verdict == "refuted"
    assert verdicts["theta"].witness is not None


def test_perturbed_y_antiderivative_is_refuted() -> None:
    """Scaling Y(phi) by 1.01 breaks dy/dt = sin(theta)."""
    sol = jeffery_solution()
    wrong = dataclasses.replace(sol, y_of_phase=sp.Rational(101, 100) * sol.y_of_phase)
    verdicts = {c.name: c for c in verify_jeffery_solution(wrong)}
    assert verdicts["y"].verdict == "refuted"
    assert verdicts["theta"].verdict == "proved"


def test_ratio_and_phase_rate_have_the_stated_form() -> None:
    """k = sqrt((1-E)/(1+E)) and Omega = -u sqrt(1-E^2)/2; the reciprocal k is not it."""
    sol = jeffery_solution()
    assert sp.simplify(sol.ratio**2 - (1 - E) / (1 + E)) == 0
    assert sp.simplify(sol.phase_rate**2 - u**2 * (1 - E**2) / 4) == 0
    assert sp.simplify(sol.phase_rate.subs({u: 1, E: sp.Rational(1, 3)})) < 0
    assert sp.simplify(sol.ratio**2 - (1 + E) / (1 - E)) != 0


def test_jeffery_period_is_the_classical_one() -> None:
    """2 pi (r^2 + 1)/(r |u|) = 2 pi (r + 1/r)/|u|; half of it is not."""
    T = jeffery_period(swimmer_in_shear(), {E: shape_parameter(r)})
    assert sp.simplify(T - 2 * sp.pi * (r**2 + 1) / (r * sp.Abs(u))) == 0
    assert sp.simplify(T - 2 * sp.pi * (r + 1 / r) / sp.Abs(u)) == 0
    assert sp.simplify(T - sp.pi * (r + 1 / r) / sp.Abs(u)) != 0


def test_y_integral_is_left_to_quadrature() -> None:
    """SymPy finds no antiderivative of asinh(a cos phi): the x-integral is unevaluated."""
    sol = jeffery_solution()
    assert sol.y_integral_closed_form is False
    assert sol.y_integral.has(sp.Integral)


def test_latex_representation_lists_the_solution() -> None:
    """``_repr_latex_`` is an aligned block naming k, Omega and the period."""
    text = jeffery_solution()._repr_latex_()
    assert text.startswith(r"$\begin{aligned}")
    assert r"\Omega" in text and r"T_{\mathrm{Jeffery}}" in text


def test_numeric_code_matches_the_symbolic_solution() -> None:
    """theta, y and int cos(theta) of jeffery_states equal the lambdified CAS expressions."""
    sol = jeffery_solution()
    args = (TIME, x0, y0, theta0, u, E)
    theta_fn = sp.lambdify(args, sol.theta, "mpmath")
    y_fn = sp.lambdify(args, sol.y, "mpmath")
    rng = np.random.default_rng(7)
    for _ in range(6):
        t, z0, uu, Ev = (
            rng.uniform(0, 6),
            rng.uniform(-1, 1, 3),
            rng.uniform(0.5, 3),
            rng.uniform(0.05, 0.9),
        )
        z = jeffery_states(z0, np.array(uu), np.array([t]), Ev)[0]
        with mpmath.workdps(30):
            assert abs(z[2] - float(theta_fn(t, *z0, uu, Ev))) < 1e-12
            assert abs(z[1] - float(y_fn(t, *z0, uu, Ev))) < 1e-12


@FAST
@given(shapes, controls, durations, states)
def test_closed_form_matches_high_precision_integration(Ev, uu, t, z0) -> None:
    """jeffery_states agrees with simulate_mpmath (30 digits) to 1e-12 relative."""
    system = swimmer_in_shear()
    z = jeffery_states(np.array(z0), np.array(uu), np.array([t]), Ev)[0]
    ref = simulate_mpmath(
        system, PiecewiseConstant((0.0, t), (uu,)), list(z0), (0.0, t), {"E": Ev}, dps=30
    )
    exact = np.array([float(v) for v in ref.final()])
    assert np.max(np.abs(z - exact)) < 1e-12 * (1 + np.max(np.abs(exact)))


def test_wrong_shape_parameter_is_detected_by_the_integration() -> None:
    """The closed form with a slightly wrong E disagrees with the integration."""
    system = swimmer_in_shear()
    z0, uu, t = [0.1, 0.2, 0.3], 1.0, 3.0
    ref = simulate_mpmath(
        system, PiecewiseConstant((0.0, t), (uu,)), z0, (0.0, t), {"E": 0.5}, dps=20
    )
    exact = np.array([float(v) for v in ref.final()])
    wrong = jeffery_states(np.array(z0), np.array(uu), np.array([t]), 0.501)[0]
    assert np.max(np.abs(wrong - exact)) > 1e-4


def test_orientation_is_continuous_across_multiples_of_half_pi() -> None:
    """Over three Jeffery periods theta decreases smoothly and by exactly 2 pi per period."""
    Ev, uu = 0.6, 1.3
    aspect = math.sqrt((1 + Ev) / (1 - Ev))
    period = 2 * math.pi * (aspect + 1 / aspect) / uu
    times = np.linspace(0, 3 * period, 6001)
    start = np.array([[0.0, 0.0, 0.4]])
    th = jeffery_states(start, np.array([uu]), times[None, :], Ev)[0, :, 2]
    steps = np.diff(th)
    assert np.all(steps < 0)
    assert np.max(np.abs(steps)) < uu * (1 + Ev) / 2 * (times[1] - times[0]) * 1.001
    turns = jeffery_states(start, np.array([uu]), np.array([[period]]), Ev)[0, 0, 2]
    assert abs(turns - (0.4 - 2 * math.pi)) < 1e-12
    half = jeffery_states(start, np.array([uu]), np.array([[period / 2]]), Ev)[0, 0, 2]
    assert abs(half - (0.4 - 2 * math.pi)) > 1.0


def test_sphere_is_the_limit_of_small_shape_parameter() -> None:
    """E = 0 (own closed form) and E = 1e-10 (general formula) give the same arc."""
    z0 = np.array([0.3, -0.2, 1.0])
    times = np.array([0.5, 2.0, 7.0])
    a = jeffery_states(z0, np.array(2.0), times, 0.0)
    b = jeffery_states(z0, np.array(2.0), times, 1e-10)
    assert np.max(np.abs(a - b)) < 1e-8
    c = jeffery_states(z0, np.array(2.0), times, 1e-3)
    assert np.max(np.abs(a - c)) > 1e-5


@pytest.mark.parametrize("a", [1e-3, 0.5, math.sqrt(3.0), 5.4])
def test_quadrature_of_the_x_integral_is_at_machine_precision(a) -> None:
    """G(phi) = int_0^phi asinh(a cos s) ds to 1e-15 for phases beyond the reduced range."""
    phases = np.array([-7.3, -math.pi / 2, -0.4, 0.0, 0.9, math.pi / 2, 2.5, math.pi, 11.0])
    got = asinh_cos_integral(phases, a)
    with mpmath.workdps(30):
        for p, g in zip(phases, got):
            ref = mpmath.quad(lambda s: mpmath.asinh(a * mpmath.cos(s)), mpmath.linspace(0, p, 12))
            assert abs(g - float(ref)) < 1e-15 * (1 + abs(float(ref)))
    assert abs(asinh_cos_integral(np.array([0.9]), a * 1.001)[0] - got[4]) > 1e-5 * abs(got[4])


def test_transition_matrix_matches_finite_differences() -> None:
    """Phi of jeffery_arc equals central differences of the closed-form end state."""
    rng = np.random.default_rng(3)
    z0 = rng.uniform(-1, 1, (4, 3))
    uu = np.array([1.0, -5.0, 0.0, 0.4])
    tau = np.array([1.7, 0.9, 2.2, 4.0])
    arc = jeffery_arc(z0, uu, tau, 0.45)
    h = 1e-6
    for j in range(3):
        dz = np.zeros(3)
        dz[j] = h
        plus = jeffery_arc(z0 + dz, uu, tau, 0.45).state
        minus = jeffery_arc(z0 - dz, uu, tau, 0.45).state
        assert np.allclose(arc.transition[:, :, j], (plus - minus) / (2 * h), atol=1e-7)
    rate = (jeffery_arc(z0, uu, tau + h, 0.45).state - jeffery_arc(z0, uu, tau - h, 0.45).state) / (
        2 * h
    )
    assert np.allclose(arc.rate, rate, atol=1e-7)
    wrong = arc.transition.copy()
    wrong[:, 0, 2] *= -1
    plus = jeffery_arc(z0 + np.array([0, 0, h]), uu, tau, 0.45).state
    minus = jeffery_arc(z0 - np.array([0, 0, h]), uu, tau, 0.45).state
    assert not np.allclose(wrong[:, :, 2], (plus - minus) / (2 * h), atol=1e-7)


def test_shape_parameter_outside_the_prolate_range_is_rejected() -> None:
    """E < 0 or E >= 1 raises a ParameterError naming E."""
    for bad in (-0.1, 1.0, math.nan):
        with pytest.raises(ParameterError, match="E:"):
            jeffery_states(np.zeros(3), np.array(1.0), np.array([1.0]), bad)


def test_phase_symbol_is_the_argument_of_the_phase_functions() -> None:
    """theta(phi), Y(phi) and C(phi) depend on phi and the parameters only."""
    sol = jeffery_solution()
    for expr in (sol.theta_of_phase, sol.y_of_phase, sol.cos_of_phase):
        assert phi in expr.free_symbols
        assert expr.free_symbols <= {phi, E, u}


# ---------------------------------------------------------------------------
# derived from the model: the closed form follows a mutated Faxén coefficient
# ---------------------------------------------------------------------------


def _mutated_shear(factor: sp.Rational) -> ControlSystem:
    """A copy of the paper's model with the Faxén coefficient E of dtheta/dt scaled by ``factor``."""
    model = swimmer_in_shear()
    rate = model.field[2].subs(E, factor * E)
    return dataclasses.replace(model, field=sp.ImmutableMatrix([*model.field[:2], rate]))


def test_solution_of_the_model_is_the_normal_form_for_the_paper() -> None:
    """For eq. (2) the derived coefficients are the normal form's (w = s = u, epsilon = E)."""
    assert jeffery_solution(swimmer_in_shear()) == jeffery_solution()
    mutated = jeffery_solution(_mutated_shear(sp.Rational(9, 10)))
    assert sp.simplify(mutated.ratio**2 - (1 - 9 * E / 10) / (1 + 9 * E / 10)) == 0
    assert mutated.period != jeffery_solution().period


def test_period_follows_a_mutated_faxen_coefficient() -> None:
    """With 9E/10 in dtheta/dt the period is 2 pi/sqrt(u^2 (1 - 81 E^2/100)/4), not the paper's."""
    T = jeffery_period(_mutated_shear(sp.Rational(9, 10)))
    assert sp.simplify(T - 4 * sp.pi / (sp.Abs(u) * sp.sqrt(1 - sp.Rational(81, 100) * E**2))) == 0
    assert sp.simplify(T - jeffery_period(swimmer_in_shear())) != 0


def test_claims_numbers_change_with_a_mutated_model(monkeypatch) -> None:
    """The rotation-rate, period-monotone and overshoot claims read the period from the model."""
    from kalman.checks import analytic, robustness
    from kalman.claims.registry import load_registry

    registry = load_registry()
    rate_claim = registry.get("leishmania-rotation-rate")
    monotone_claim = registry.get("jeffery-period-monotone")
    before_rate = analytic.leishmania_rotation_rate(rate_claim, rate_claim.printed_latex)
    before_monotone = analytic.jeffery_period_monotone.__wrapped__(
        monotone_claim, monotone_claim.printed_latex
    )
    before_period = robustness._jeffery_period(swimmer_in_shear())
    mutated = _mutated_shear(sp.Rational(9, 10))
    monkeypatch.setattr(analytic, "swimmer_in_shear", lambda: mutated)
    after_rate = analytic.leishmania_rotation_rate(rate_claim, rate_claim.printed_latex)
    after_monotone = analytic.jeffery_period_monotone.__wrapped__(
        monotone_claim, monotone_claim.printed_latex
    )
    key = "rotations_per_second"
    assert after_rate.details[key] != before_rate.details[key]
    assert after_monotone.details["period in r"] != before_monotone.details["period in r"]
    assert sp.sstr(robustness._jeffery_period(mutated)) != sp.sstr(before_period)


def test_overshoot_claim_reports_the_mutated_models_period() -> None:
    """decide_overshoot_undershoot on a mutated copy reports that copy's Jeffery period."""
    from kalman.checks import robustness
    from kalman.claims.registry import load_registry

    claim = load_registry().get("nonmonotone-overshoot-undershoot")
    mutated = _mutated_shear(sp.Rational(9, 10))
    outcome = robustness.decide_overshoot_undershoot(
        mutated, claim.data, claim.printed_latex, claim.id
    )
    reported = outcome.details["Jeffery period T(r)"]
    assert reported == sp.sstr(robustness._jeffery_period(mutated))
    assert reported != sp.sstr(robustness._jeffery_period(swimmer_in_shear()))
