"""Tests of :mod:`kalman.mintime`, :mod:`kalman.mintime.propagators.arcs` and :mod:`kalman.mintime.certificates.certificate`."""

from __future__ import annotations

import dataclasses
import math

import mpmath
import numpy as np
import pytest
import sympy as sp

from kalman.codegen.hamiltonian import hamiltonian_numerics
from kalman.errors import InfeasibleError, KalmanError, ParameterError
from kalman.mintime.certificates.certificate import certify
from kalman.mintime.indirect.shooting import arc_sequences
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.arcs import ShearSwimmerArcs, propagator_for
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs
from kalman.mintime.propagators.linear_arcs import LinearArcs
from kalman.mintime.propagators.propagation import Arc
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions, states_at
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.extrapolation import simulate_mpmath
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_flow, swimmer_in_shear
from kalman.systems.system import ControlSystem

X, Y, TH, V, U = sp.symbols("x y theta v u", real=True)


def figure3(aspect_ratio: float = 1.5, **changes) -> MinTimeProblem:
    """The problem of Figure 3 (theta_0 = pi/2)."""
    arguments = {
        "system": swimmer_in_shear(),
        "u_min": -1.0,
        "u_max": 1.0,
        "initial": {"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        "target": {"x": 1.0, "y": 2.0},
        "parameters": shape_parameters(aspect_ratio),
        "periodic": ("theta",),
    }
    arguments.update(changes)
    return MinTimeProblem(**arguments)


@pytest.fixture(scope="module")
def nominal():
    """The Figure-3 solution at r = 1.5 (solved once)."""
    return solve_min_time(figure3())


def dubins() -> ControlSystem:
    """The Dubins car: unit speed, turning rate u."""
    return ControlSystem.from_equations("dubins", {X: sp.cos(TH), Y: sp.sin(TH), TH: U}, [U])


def double_integrator() -> ControlSystem:
    """x' = v, v' = u."""
    return ControlSystem.from_equations("double_integrator", {X: V, V: U}, [U])


# ---------------------------------------------------------------------------
# the problem
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"u_min": 0.0}, "u_min, u_max"),
        ({"u_max": -0.5}, "u_min, u_max"),
        ({"target": {"z": 1.0}}, "not a state"),
        ({"target": {}}, "at least one"),
        ({"target": {"x": 1.0, X: 1.0}}, "duplicate"),
        ({"target": {"x": 1.0, X: 2.0}}, "inconsistent"),
        ({"initial": {"x": 0.0, "y": 0.0}}, "missing"),
        ({"initial": {"x": 0.0, "y": 0.0, "theta": 1.0, "w": 1.0}}, "unknown states"),
        ({"parameters": {}}, "E:"),
        ({"t_max": -1.0}, "t_max"),
        ({"periodic": ("phi",)}, "periodic"),
        ({"target": {"x": 0.0, "y": 0.0}}, "already met"),
    ],
)
def test_invalid_problems_are_rejected_in_one_line(changes, message) -> None:
    """Each broken rule raises a ParameterError naming the argument."""
    with pytest.raises(ParameterError, match=message) as info:
        figure3(**changes)
    assert "\n" not in str(info.value)


def test_a_valid_problem_is_accepted_and_normalised() -> None:
    """Angles of periodic targets are reduced modulo 2 pi; the parameters are kept by name."""
    p = figure3(target={"x": 1.0, "theta": 2 * math.pi + 0.5})
    assert math.isclose(p.target["theta"], 0.5)
    assert p.constrained_indices == (0, 2) and p.free_indices == (1,)
    assert set(p.parameters) == {"E"}


def test_arc_sequences_have_no_equal_neighbours() -> None:
    """3 * 2^(L-1) sequences of each length L, none with two equal neighbours."""
    seqs = arc_sequences(4)
    for length in range(1, 5):
        assert sum(len(s) == length for s in seqs) == 3 * 2 ** (length - 1)
    assert all(a != b for s in seqs for a, b in zip(s, s[1:]))
    assert all("singular" not in s for s in arc_sequences(3, singular=False))


def test_arcs_are_validated() -> None:
    """An unknown kind or a non-positive duration is refused."""
    with pytest.raises(ParameterError, match="kind"):
        Arc("bang", 1.0, 1.0)
    with pytest.raises(ParameterError, match="duration"):
        Arc("max", 0.0, 1.0)


# ---------------------------------------------------------------------------
# the paper's problem
# ---------------------------------------------------------------------------


def test_figure3_optimum_is_certified_bang_singular_bang(nominal) -> None:
    """r = 1.5: min, singular, max with a passed certificate and T just above 2."""
    assert nominal.kinds == ("min", "singular", "max")
    assert nominal.certificate.passed
    assert nominal.certificate.normal and nominal.certificate.p0 == -1.0
    assert 2.0 < nominal.T < 2.02
    assert [a.control for a in nominal.arcs] == [-1.0, 0.0, 1.0]


def test_figure3_time_is_accurate_to_1e_12(nominal) -> None:
    """The control reaches (1, 2) in 30-digit arithmetic; another search finds the same T."""
    trajectory = simulate_mpmath(
        nominal.problem.system,
        nominal.control,
        [0.0, 0.0, math.pi / 2],
        (0.0, nominal.T),
        nominal.problem.parameters,
        dps=30,
    )
    final = trajectory.final()
    with mpmath.workdps(30):
        miss = max(abs(final[0] - 1), abs(final[1] - 2))
    assert miss < 1e-13
    again = solve_min_time(figure3(), SearchOptions(starts=8, seed=11))
    assert abs(again.T - nominal.T) < 1e-12
    assert again.kinds == nominal.kinds


def test_figure3_runners_up_are_reported_with_their_status(nominal) -> None:
    """Slower extremals are listed; those failing a condition are never taken as optimal."""
    assert nominal.runners_up
    assert all(c.T >= nominal.T - 1e-12 or not c.passed for c in nominal.runners_up)
    failing = [c for c in nominal.runners_up if c.passed is False]
    assert failing
    assert all(
        "H1 sign on bang arcs (maximum condition)" in [f.name for f in c.certificate.failed()]
        for c in failing
    )
    cov = nominal.coverage
    searched = [s for s in cov.sequences if len(s.kinds) <= cov.max_arcs]
    assert cov.attempts == len(searched) * cov.starts_per_sequence + cov.seeds
    assert cov.attempts == sum(s.starts for s in cov.sequences)
    assert cov.feasible >= cov.extremals >= cov.distinct >= 1
    assert "closed form" in cov.summary()


def test_control_is_the_piecewise_constant_policy(nominal) -> None:
    """sol.control has the switching times as breaks and integrates to the target."""
    control = nominal.control
    assert isinstance(control, PiecewiseConstant)
    assert control.breaks == (0.0, *nominal.switching_times, nominal.T)
    trajectory = simulate(
        nominal.problem.system,
        control,
        [0.0, 0.0, math.pi / 2],
        (0.0, nominal.T),
        nominal.problem.parameters,
    )
    assert np.max(np.abs(trajectory.final()[:2] - [1.0, 2.0])) < 1e-9
    assert abs(nominal.final_state["x"] - 1.0) < 1e-12


def test_perturbed_switching_time_fails_the_certificate(nominal) -> None:
    """Moving the first switch by 1e-6 misses the target and breaks H1 = 0 at the switches."""
    arcs = list(nominal.arcs)
    arcs[0] = dataclasses.replace(arcs[0], duration=arcs[0].duration + 1e-6)
    cert = certify(nominal.problem, arcs)
    assert not cert.passed
    assert "terminal conditions" in [c.name for c in cert.failed()]


def test_sign_flipped_bang_fails_the_certificate(nominal) -> None:
    """Replacing the final u_max arc by u_min is rejected."""
    arcs = list(nominal.arcs)
    arcs[-1] = Arc("min", arcs[-1].duration, -1.0)
    assert not certify(nominal.problem, arcs).passed


def test_feasible_extremal_with_wrong_switching_sign_fails() -> None:
    """A runner-up extremal meets the terminal conditions but fails the maximum condition."""
    problem = figure3()
    sol = solve_min_time(problem)
    wrong = [c for c in sol.runners_up if c.passed is False][0]
    names = {c.name: c.passed for c in wrong.certificate.conditions}
    assert names["terminal conditions"] and not names["H1 sign on bang arcs (maximum condition)"]


def test_certificate_costate_agrees_between_closed_form_and_integration(nominal) -> None:
    """The costate from transition matrices equals the backward-integrated adjoint equation."""
    closed = certify(nominal.problem, nominal.arcs, method="closed-form")
    integrated = certify(nominal.problem, nominal.arcs, method="integrate")
    assert closed.passed and integrated.passed
    assert np.allclose(closed.costate_initial, integrated.costate_initial, atol=1e-8)
    assert np.allclose(closed.costate_initial, nominal.costate_initial, atol=1e-8)
    assert not np.allclose(closed.costate_initial, -integrated.costate_initial, atol=1e-3)


def test_independent_integration_in_the_certificate(nominal) -> None:
    """The DOP853 re-integration of the optimum agrees with the closed form."""
    cert = certify(nominal.problem, nominal.arcs, independent=True)
    assert cert.condition("independent integration (DOP853)").value < 1e-9


def test_time_limit_below_the_optimum_is_infeasible() -> None:
    """|dy/dt| <= 1 makes T >= 2: t_max = 1.5 raises InfeasibleError."""
    with pytest.raises(InfeasibleError, match="t_max"):
        solve_min_time(figure3(t_max=1.5))
    assert issubclass(InfeasibleError, KalmanError)


def test_time_limit_above_the_optimum_keeps_it(nominal) -> None:
    """t_max = 3 does not change the optimum."""
    limited = solve_min_time(figure3(t_max=3.0))
    assert abs(limited.T - nominal.T) < 1e-12


def test_periodic_target_is_matched_modulo_two_pi() -> None:
    """theta_f and theta_f + 2 pi give the same optimum (Appendix D setting, theta_f = 3 pi/8).

    The other readings of the heading (literal, modulo pi) are not what this tests, and they
    cost 18 of the 19 s of the two solves (tests/library/test_angle_readings.py holds them).
    """
    options = SearchOptions(max_arcs=3, starts=8, other_readings=False)

    def problem(theta_f):
        return figure3(u_min=-5.0, u_max=5.0, target={"x": 1.0, "y": 2.0, "theta": theta_f})

    a = solve_min_time(problem(3 * math.pi / 8), options)
    b = solve_min_time(problem(3 * math.pi / 8 + 2 * math.pi), options)
    assert a.certificate.passed and abs(a.T - b.T) < 1e-12
    assert abs(math.remainder(a.final_state["theta"] - 3 * math.pi / 8, 2 * math.pi)) < 1e-10


def test_trajectory_samples_agree_with_states_at(nominal) -> None:
    """sample_trajectory and states_at give the same states at the same times."""
    trajectory = nominal.trajectory(16)
    again = states_at(nominal.problem, nominal.arcs, trajectory.t)
    assert np.allclose(trajectory.z, again, atol=1e-13)
    assert trajectory.t[-1] == pytest.approx(nominal.T)
    shifted = states_at(nominal.problem, nominal.arcs, np.clip(trajectory.t + 1e-3, 0, nominal.T))
    assert not np.allclose(trajectory.z, shifted, atol=1e-6)


# ---------------------------------------------------------------------------
# exact sensitivities
# ---------------------------------------------------------------------------


def test_closed_form_arc_derivatives_match_the_integrated_variational_equation() -> None:
    """Psi and dw/dtau of the Jeffery arcs equal those of the integrated Hamiltonian system."""
    system, params = swimmer_in_shear(), {"E": 0.3}
    numerics = hamiltonian_numerics(system, params)
    closed = ShearSwimmerArcs(0.3, numerics)
    integrated = IntegratedArcs(system, params, numerics)
    rng = np.random.default_rng(5)
    z0, p0 = rng.uniform(-1, 1, (4, 3)), rng.uniform(-1, 1, (4, 3))
    u = np.array([1.0, -1.0, 0.0, 3.0])
    singular = u == 0
    tau = np.array([1.2, 0.6, 1.5, 0.9])
    a = closed.step(z0, p0, u, singular, tau)
    b = integrated.step(z0, p0, u, singular, tau)
    assert np.allclose(a.state, b.state, atol=1e-10)
    assert np.allclose(a.costate, b.costate, atol=1e-10)
    assert np.allclose(a.jacobian, b.jacobian, atol=1e-9)
    assert np.allclose(a.rate, b.rate, atol=1e-10)
    assert not np.allclose(a.jacobian[:, 5, 2], -b.jacobian[:, 5, 2], atol=1e-3)


def test_shooting_jacobian_is_exact() -> None:
    """The Jacobian of the Pontryagin residual equals central differences (no FD in the solver)."""
    from kalman.mintime.indirect.shooting import Shooting, batch_of

    problem = figure3()
    prop = propagator_for(problem.system, problem.parameters)
    shooting = Shooting(problem, prop)
    sequences = (("min", "singular", "max"), ("max", "min"))
    batch = batch_of(
        problem, sequences, [0, 1], [np.array([0.1, 1.2, 0.6]), np.array([0.4, 1.9])], 3, 0.0
    )
    rng = np.random.default_rng(2)
    q = rng.uniform(-1, 1, (2, 3))
    r, J = shooting.pmp(batch, q, batch.tau)
    x = np.concatenate([q, batch.tau], axis=1)
    h = 1e-6
    differences = []
    for k in range(x.shape[1]):
        step = np.zeros_like(x)
        step[:, k] = h
        step[:, 3:] *= batch.active  # padded arcs stay empty
        rp, _ = shooting.pmp(batch, (x + step)[:, :3], (x + step)[:, 3:])
        rm, _ = shooting.pmp(batch, (x - step)[:, :3], (x - step)[:, 3:])
        differences.append((rp - rm) / (2 * h))
        assert np.allclose(J[:, :, k], differences[-1], atol=1e-6)
    assert r.shape == (2, 3 + 2 + 3)
    assert not np.allclose(-J[:, :, 4], differences[4], atol=1e-6)


# ---------------------------------------------------------------------------
# other systems
# ---------------------------------------------------------------------------


def test_dubins_car_to_a_point_matches_the_analytic_time() -> None:
    """Dubins, |u| <= 1, (0, 0, pi/2) to (3, 1): turn pi/2 then 2 straight, T = pi/2 + 2."""
    problem = MinTimeProblem(
        dubins(),
        -1.0,
        1.0,
        {"x": 0, "y": 0, "theta": math.pi / 2},
        {"x": 3.0, "y": 1.0},
        periodic=("theta",),
    )
    sol = solve_min_time(problem, SearchOptions(max_arcs=2, starts=3))
    assert sol.kinds == ("min", "singular")
    assert abs(sol.T - (math.pi / 2 + 2)) < 1e-10
    # theta' = u is Jeffery's form with a = u, b = c = 0, and x' = cos, y' = sin: closed form
    assert sol.certificate.passed and sol.coverage.propagation == "closed form"
    assert isinstance(propagator_for(dubins(), {}), ShearSwimmerArcs)


def test_double_integrator_has_exact_linear_arcs() -> None:
    """A linear time-invariant system gets the exact (matrix exponential) arcs."""
    assert isinstance(propagator_for(double_integrator(), {}), LinearArcs)
    assert propagator_for(double_integrator(), {}).closed_form


def test_a_nonlinear_system_without_orientation_is_integrated() -> None:
    """Neither the swimmer's structure nor a linear field: the integrated arcs."""
    x, v, a = sp.symbols("x v a", real=True)
    cubic = ControlSystem.from_equations("cubic_spring", {x: v, v: -(x**3) + a}, [a])
    prop = propagator_for(cubic, {})
    assert isinstance(prop, IntegratedArcs) and not prop.closed_form


def test_double_integrator_is_bang_bang_with_the_classical_time() -> None:
    """x'' = u, |u| <= 1, (1, 0) to (0, 0): u = -1 then +1, T = 2; no singular arcs."""
    problem = MinTimeProblem(double_integrator(), -1.0, 1.0, {"x": 1, "v": 0}, {"x": 0.0, "v": 0.0})
    sol = solve_min_time(problem, SearchOptions(max_arcs=2, starts=3))
    assert sol.kinds == ("min", "max")
    assert abs(sol.T - 2.0) < 1e-10
    assert "no singular" in sol.coverage.singular_arcs
    wrong = [Arc("max", 1.0, 1.0), Arc("min", 1.0, -1.0)]
    assert not certify(problem, wrong).passed


def test_swimmer_in_extensional_flow_is_solved_and_certified() -> None:
    """Another flow of the library (u_s = 0 there too), propagated by integration."""
    system = swimmer_in_flow("extension")
    problem = MinTimeProblem(
        system,
        -1.0,
        1.0,
        {"x": 0.2, "y": 0.1, "theta": 0.3},
        {"x": 1.0, "y": 0.8},
        {"E": 0.4},
        periodic=("theta",),
    )
    sol = solve_min_time(problem, SearchOptions(max_arcs=2, starts=3))
    assert sol.certificate.passed
    check = certify(problem, sol.arcs, independent=True)
    assert check.condition("independent integration (DOP853)").value < 1e-8
    assert sol.coverage.propagation == "integrated"


def test_poiseuille_singular_control_is_integrated_in_its_smaller_form(shared_derivations) -> None:
    """Poiseuille: the costate is eliminated, but u_s(z, p) is smaller, so it is integrated
    (its symbolic Hamiltonian read from the session's derivation cache when derived there)."""
    numerics = hamiltonian_numerics(swimmer_in_flow("poiseuille"), {"E": 0.3})
    assert numerics.singular_feedback is None
    assert numerics.singular_costate_feedback is not None
    assert "costate eliminated" in numerics.singular_note
    assert "integrated in costate form" in numerics.singular_note
    shear = hamiltonian_numerics(swimmer_in_shear(), {"E": 0.3})
    assert shear.singular_value == 0.0
