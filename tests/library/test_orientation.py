"""Tests of :mod:`kalman.analysis.orientation`: Jeffery's form read off a model's own field."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from kalman.analysis.orientation import (
    _orbit_residual,
    jeffery_orbit,
    orientation_equation,
    phi,
    phi0,
    shear_arc_structure,
)
from kalman.cli.main import main
from kalman.errors import ModelError
from kalman.mintime.propagators.arcs import ShearSwimmerArcs, propagator_for
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs
from kalman.systems.canonical import is_zero
from kalman.systems.faxen import E, Flow, r, shape_parameter, swimmer_system, u, x, y
from kalman.systems.models import swimmer_in_flow
from kalman.systems.system import TIME, ControlSystem

W = sp.Symbol("W", real=True)
theta = sp.Symbol("theta", real=True)

#: shear plus solid-body rotation at rate W
SHEAR_ROTATION = Flow(
    "shear_rotation", sp.ImmutableMatrix([u * y - W * y, W * x, 0]), parameters=(W,)
)
#: planar extension plus solid-body rotation at rate W
EXTENSION_ROTATION = Flow(
    "extension_rotation", sp.ImmutableMatrix([u * x - W * y, -u * y + W * x, 0]), parameters=(W,)
)


def _numeric_theta(rate: sp.Expr, values: dict, theta_start: float, t_end: float) -> float:
    """theta(t_end) of dtheta/dt = rate by DOP853 at rtol = atol = 1e-12."""
    f = sp.lambdify(theta, rate.subs(values), "math")
    sol = solve_ivp(
        lambda t, z: [f(z[0])], (0, t_end), [theta_start], "DOP853", rtol=1e-12, atol=1e-12
    )
    return float(sol.y[0, -1])


def test_shear_coefficients_are_read_off_the_field() -> None:
    """Shear: a = -u/2, b = E u/2, c = 0, Delta = u^2 (1 - E^2)/4; b = u/2 is not it."""
    eq = orientation_equation(swimmer_in_flow("shear"))
    assert eq.angle.name == "theta"
    assert is_zero(eq.a + u / 2) and is_zero(eq.b - E * u / 2) and eq.c == 0
    assert is_zero(eq.discriminant - u**2 * (1 - E**2) / 4)
    assert not is_zero(eq.b - u / 2)


def test_shear_with_rotation_has_the_derived_period() -> None:
    """Shear + rotation W: a = W - u/2; theta advances by -2 pi in 2 pi/sqrt(Delta) (DOP853), not in 90 % of it."""
    system = swimmer_system(SHEAR_ROTATION)
    eq = orientation_equation(system)
    assert is_zero(eq.a - (W - u / 2)) and is_zero(eq.b - E * u / 2) and eq.c == 0
    values = {E: sp.Rational(1, 2), u: 2, W: sp.Rational(1, 4)}
    T = float(eq.period.subs(values))
    assert T == pytest.approx(2 * math.pi / math.sqrt(float(eq.discriminant.subs(values))))
    turn = _numeric_theta(eq.rate, values, 0.3, T) - 0.3
    assert turn == pytest.approx(-2 * math.pi, abs=1e-9)
    assert abs(_numeric_theta(eq.rate, values, 0.3, 0.9 * T) - 0.3 + 2 * math.pi) > 0.1
    assert float(eq.rotation_rate.subs(values)) == pytest.approx(1 / T)


def test_extension_has_fixed_points_and_no_orbit() -> None:
    """Extension: c = -E u, Delta = -E^2 u^2 <= 0; the fixed points zero the rate; no orbit."""
    eq = orientation_equation(swimmer_in_flow("extension"))
    assert eq.a == 0 and eq.b == 0 and is_zero(eq.c + E * u)
    assert eq.discriminant.is_nonpositive
    values = {E: sp.Rational(1, 3), u: sp.Rational(3, 2)}
    for point in eq.fixed_points:
        assert abs(float(eq.rate.subs(values).subs(theta, point.subs(values)))) < 1e-14
    with pytest.raises(ModelError, match="fixed point"):
        jeffery_orbit(eq)


def test_orbit_with_a_sine_term_solves_the_equation() -> None:
    """Extension + rotation (c != 0): the orbit theta(t) matches DOP853 to 1e-9; the normal form is proved."""
    eq = orientation_equation(swimmer_system(EXTENSION_ROTATION))
    assert is_zero(eq.a - W) and eq.b == 0 and is_zero(eq.c + E * u)
    orbit = jeffery_orbit(eq)
    assert orbit.proof == "proved"
    values = {E: sp.Rational(1, 2), u: 1, W: sp.Rational(3, 4)}
    start = float(orbit.theta_of_phase.subs(values).subs(phi, 0))
    for t_end in (0.4, 1.7, 3.0):
        exact = float(orbit.theta.subs(values).subs({phi0: 0, TIME: t_end}))
        assert exact == pytest.approx(_numeric_theta(eq.rate, values, start, t_end), abs=1e-9)
    wrong = float(orbit.theta.subs({**values, W: sp.Rational(7, 10)}).subs({phi0: 0, TIME: 1.7}))
    assert abs(wrong - _numeric_theta(eq.rate, values, start, 1.7)) > 1e-3


def test_normal_form_residual_fails_for_a_wrong_mean_rate() -> None:
    """The normal-form residual is 0; with the mean rate a shifted by R/10 it is not."""
    residual = _orbit_residual()
    assert is_zero(sp.together(residual))
    R = next(s for s in residual.free_symbols if s.name == "R")
    assert not is_zero(sp.together(residual - R / 10))


def test_other_rates_are_rejected_with_a_reason() -> None:
    """A rate in cos(theta), a rate depending on y and a field without an angle raise ModelError."""
    X, Y, TH, U = sp.symbols("x y theta u", real=True)
    odd = ControlSystem.from_equations(
        "odd", {X: sp.cos(TH), Y: sp.sin(TH), TH: U * sp.cos(TH)}, [U]
    )
    with pytest.raises(ModelError, match="not of the form"):
        orientation_equation(odd)
    with pytest.raises(ModelError, match="depends on y"):
        orientation_equation(swimmer_in_flow("poiseuille"))
    line = ControlSystem.from_equations("line", {X: U}, [U])
    with pytest.raises(ModelError, match="no orientation state"):
        orientation_equation(line)


def test_structure_is_derived_and_not_matched() -> None:
    """Shear gives w = s = u, epsilon = E; shear + rotation and extension have no closed-form arcs."""
    shear = shear_arc_structure(swimmer_in_flow("shear"))
    assert (shear.turning, shear.shape, shear.shear) == (u, E, u)
    with pytest.raises(ModelError, match="varies with the control"):
        shear_arc_structure(swimmer_system(SHEAR_ROTATION))
    with pytest.raises(ModelError, match="sin 2theta"):
        shear_arc_structure(swimmer_in_flow("extension"))


def test_closed_form_arcs_for_a_mutated_model_match_the_integrated_ones() -> None:
    """A field with turning 2u, shape E/2, shear 3u: closed-form arcs equal DOP853 arcs."""
    X, Y, TH, U = sp.symbols("x y theta u", real=True)
    field = {X: sp.cos(TH) + 3 * U * Y, Y: sp.sin(TH), TH: U * (E / 2 * sp.cos(2 * TH) - 1)}
    system = ControlSystem.from_equations("mutated", field, [U], [E])
    structure = shear_arc_structure(system)
    assert is_zero(structure.turning - 2 * U) and is_zero(structure.shape - E / 2)
    assert is_zero(structure.shear - 3 * U)
    params = {"E": 0.6}
    closed = propagator_for(system, params)
    assert isinstance(closed, ShearSwimmerArcs) and closed.E == pytest.approx(0.3)
    integrated = IntegratedArcs(system, params, closed.numerics)
    rng = np.random.default_rng(11)
    z0, p0 = rng.uniform(-1, 1, (3, 3)), rng.uniform(-1, 1, (3, 3))
    control = np.array([1.0, -1.0, 0.0])
    singular = control == 0
    tau = np.array([0.8, 1.3, 0.5])
    a = closed.step(z0, p0, control, singular, tau)
    b = integrated.step(z0, p0, control, singular, tau)
    assert np.allclose(a.state, b.state, atol=1e-10)
    assert np.allclose(a.costate, b.costate, atol=1e-10)
    assert np.allclose(a.jacobian, b.jacobian, atol=1e-9)
    assert np.allclose(a.rate, b.rate, atol=1e-10)
    normal = ShearSwimmerArcs(0.3, closed.numerics).step(z0, p0, control, singular, tau)
    assert not np.allclose(normal.state, b.state, atol=1e-3)


def test_shear_with_rotation_falls_back_to_integrated_arcs() -> None:
    """No closed form for shear + rotation (y' depends on x): the propagator integrates."""
    system = swimmer_system(SHEAR_ROTATION)
    assert isinstance(propagator_for(system, {"E": 0.3, "W": 0.2}), IntegratedArcs)


MODEL = """\
import sympy as sp
from kalman.systems.faxen import Flow, u, x, y
W = sp.Symbol("W", real=True)
FLOW = Flow("{name}", sp.ImmutableMatrix([{vx}, {vy}, 0]), parameters=(W,),
            meanings={{"W": "rotation rate of the flow"}})
LABEL = "{label}"
"""


@pytest.mark.parametrize(
    ("label", "vx", "vy", "records"),
    [
        ("shrot", "u*y - W*y", "W*x", {"period", "orbit", "ratio", "phase-rate", "fixed-points"}),
        ("exrot", "u*x - W*y", "-u*y + W*x", {"period", "orbit", "fixed-points"}),
    ],
)
def test_derive_gives_jeffery_records_for_user_flows(tmp_path, label, vx, vy, records) -> None:
    """`kalman derive --model` writes Jeffery records for shear + rotation and extension + rotation
    (its Jeffery step alone, ``--only jeffery``: the other steps are the same for every flow)."""
    path = tmp_path / f"{label}.py"
    path.write_text(MODEL.format(name=label, vx=vx, vy=vy, label=label), encoding="utf-8")
    out = tmp_path / "out"
    assert main(["derive", "--model", str(path), "--out", str(out), "--only", "jeffery"]) == 0
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    names = set(index["records"])
    assert index["only"] == ["jeffery"] and all(n.startswith(f"{label}-jeffery-") for n in names)
    assert {f"{label}-jeffery-{r}" for r in records | {"coefficients", "discriminant"}} <= names
    assert not any(s["name"] == f"{label}-jeffery" for s in index["skipped"])
    period = json.loads((out / f"{label}-jeffery-period.json").read_text(encoding="utf-8"))
    eq = orientation_equation(
        swimmer_system(SHEAR_ROTATION if label == "shrot" else EXTENSION_ROTATION)
    )
    expected = eq.period_in({E: shape_parameter(r)})
    assert is_zero(sp.sympify(period["sympy"], locals=_locals(expected)) - expected)
    assert "W" in period["sympy"]


def _locals(expr: sp.Expr) -> dict[str, sp.Symbol]:
    """The symbols of ``expr`` by name, for ``sympify`` of a record."""
    return {s.name: s for s in expr.free_symbols}


def test_uniform_rotation_has_the_trivial_orbit() -> None:
    """Solid-body rotation: theta = phi_0 + u t, proved from the model's own equation, period 2 pi/|u|."""
    orbit = jeffery_orbit(orientation_equation(swimmer_in_flow("rotation")))
    assert orbit.proof == "proved"
    assert is_zero(orbit.theta - (phi0 + u * TIME))
    assert is_zero(orbit.period - 2 * sp.pi / sp.Abs(u))
    assert not is_zero(orbit.period - sp.pi / sp.Abs(u))


def test_fixed_points_of_extension_with_rotation_zero_the_rate() -> None:
    """Extension + slow rotation (Delta < 0): both fixed points zero the rate; theta = 0 does not."""
    eq = orientation_equation(swimmer_system(EXTENSION_ROTATION))
    values = {E: sp.Rational(1, 2), u: 1, W: sp.Rational(1, 4)}
    assert eq.discriminant.subs(values) < 0
    rate = eq.rate.subs(values)
    for point in eq.fixed_points:
        assert abs(float(rate.subs(theta, point.subs(values)))) < 1e-14
    assert abs(float(rate.subs(theta, 0))) > 0.1
