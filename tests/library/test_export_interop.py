"""The CasADi and python-control exports agree with the generated NumPy code of the same model."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from kalman.codegen.modules import numpy_function
from kalman.codegen.quantities import system_arguments
from kalman.errors import ModelError, ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow
from kalman.systems.system import ControlSystem

ca = pytest.importorskip("casadi", reason="casadi is not installed (optional extra 'casadi')")
ct = pytest.importorskip("control", reason="python-control is not installed (extra 'control')")

from kalman.export.interop.casadi import to_casadi  # noqa: E402
from kalman.export.interop.control import to_control, to_state_space  # noqa: E402
from kalman.export.interop.opti import min_time_opti  # noqa: E402

X, V, U = sp.symbols("x v u", real=True)


def _points(system: ControlSystem, seed: int, count: int = 25):
    """Seeded random ``(z, u, p)`` triples for ``system``."""
    rng = np.random.default_rng(seed)
    n, m, q = len(system.states), len(system.controls), len(system.parameters)
    return [
        (rng.uniform(-2, 2, n), rng.uniform(-1, 1, m), rng.uniform(-0.9, 0.9, q))
        for _ in range(count)
    ]


def _generated(system: ControlSystem):
    """The field as generated NumPy code, ``f(*z, *u, *p)``."""
    return numpy_function(list(system.field), system_arguments(system), name="field")


@pytest.mark.parametrize("flow", sorted(BUILTIN_FLOWS))
def test_casadi_function_agrees_with_generated_code(flow: str) -> None:
    """``to_casadi(system)(z, u, p)`` equals the generated NumPy field to 1e-12 at random points."""
    system = swimmer_in_flow(flow)
    f, reference = to_casadi(system), _generated(system)
    for z, u, p in _points(system, seed=13):
        value = np.asarray(f(z, u, p)).ravel()
        expected = np.asarray(reference(*z, *u, *p), dtype=float).ravel()
        assert np.max(np.abs(value - expected)) <= 1e-12


def test_casadi_function_tells_a_different_model_apart() -> None:
    """The comparison can fail: the shear field with the sign of u flipped disagrees."""
    system = swimmer_in_flow("shear")
    flipped = ControlSystem(
        "flipped",
        system.states,
        system.controls,
        system.parameters,
        system.field.subs(system.controls[0], -system.controls[0]),
    )
    f, reference = to_casadi(flipped), _generated(system)
    gaps = [
        np.max(np.abs(np.asarray(f(z, u, p)).ravel() - np.ravel(reference(*z, *u, *p))))
        for z, u, p in _points(system, seed=14)
    ]
    assert max(gaps) > 1e-3


def test_casadi_function_names_and_time() -> None:
    """Inputs are named z, u, p (and t on request); an explicit time dependence needs time=True."""
    f = to_casadi(swimmer_in_flow("shear"))
    assert [f.name_in(i) for i in range(f.n_in())] == ["z", "u", "p"]
    drifting = ControlSystem.from_equations("drifting", {X: ControlSystem.time + U}, [U])
    with pytest.raises(ModelError, match="depends on t; pass time=True"):
        to_casadi(drifting)
    g = to_casadi(drifting, time=True)
    assert float(g([0.0], [0.5], [], 2.0)) == 2.5


@pytest.mark.parametrize("flow", sorted(BUILTIN_FLOWS))
def test_control_system_agrees_with_generated_code(flow: str) -> None:
    """The NonlinearIOSystem's dynamics equal the generated NumPy field to 1e-12."""
    system = swimmer_in_flow(flow)
    reference = _generated(system)
    for z, u, p in _points(system, seed=17):
        values = dict(zip((s.name for s in system.parameters), p))
        io = to_control(system, values)
        value = np.asarray(io.dynamics(0.0, z, u))
        expected = np.asarray(reference(*z, *u, *p), dtype=float).ravel()
        assert np.max(np.abs(value - expected)) <= 1e-12


def test_control_parameters_can_be_overridden_by_name() -> None:
    """python-control's params={'E': ...} reaches the generated field, and changes the rate."""
    system = swimmer_in_flow("shear")
    io = to_control(system, {"E": 0.0})
    z, u = [0.0, 1.0, 0.4], [0.5]
    base = np.asarray(io.dynamics(0.0, z, u))
    other = np.asarray(io.dynamics(0.0, z, u, params={"E": 0.5}))
    expected = np.ravel(_generated(system)(*z, *u, 0.5))
    assert np.max(np.abs(other - expected)) <= 1e-12
    assert abs(other[2] - base[2]) > 1e-3


def test_state_space_matches_finite_differences() -> None:
    """A, B of the exact linearisation agree with python-control's finite differences to 1e-6."""
    system = swimmer_in_flow("poiseuille")
    for z, u, p in _points(system, seed=19, count=5):
        values = dict(zip((s.name for s in system.parameters), p))
        exact = to_state_space(system, z, u, values)
        numeric = to_control(system, values).linearize(z, u)
        assert np.max(np.abs(exact.A - numeric.A)) < 1e-6
        assert np.max(np.abs(exact.B - numeric.B)) < 1e-6
        assert exact.A.shape == (3, 3) and exact.B.shape == (3, 1)


def test_exports_reject_bad_input() -> None:
    """Wrong lengths and missing parameters raise the library's errors naming the argument."""
    system = swimmer_in_flow("shear")
    with pytest.raises(ParameterError, match="E: a value is required"):
        to_control(system, {})
    with pytest.raises(ParameterError, match="z: needs 3 values, got 2"):
        to_state_space(system, [0.0, 1.0], [0.0], {"E": 0.0})


def test_min_time_opti_solves_the_double_integrator() -> None:
    """The ready Opti reaches (0, 0) from (1, 0) with |u| <= 1 in T = 2, the bang-bang optimum."""
    system = ControlSystem.from_equations("double_integrator", {X: V, V: U}, [U])
    problem = MinTimeProblem(system, -1.0, 1.0, {"x": 1.0, "v": 0.0}, {"x": 0.0, "v": 0.0})
    built = min_time_opti(problem, 20)
    built.opti.set_initial(built.u, -0.2)
    solution = built.opti.solve()
    T = float(solution.value(built.T))
    assert math.isclose(T, 2.0, rel_tol=0, abs_tol=1e-6)
    assert np.allclose(solution.value(built.z)[:, -1], [0.0, 0.0], atol=1e-8)


def test_min_time_opti_agrees_with_the_pontryagin_solver():
    """For Section 4.1's problem (r = 1.5) IPOPT on the Opti finds the certified T to 1e-5."""
    from kalman.mintime.search import solve_min_time

    system = swimmer_in_flow("shear")
    problem = MinTimeProblem(
        system, -1.0, 1.0, {"x": 0.0, "y": 0.0, "theta": math.pi / 2}, {"x": 1.0, "y": 2.0},
        {"E": 5 / 13},
    )  # fmt: skip
    built = min_time_opti(problem, 100)
    T = float(built.opti.solve().value(built.T))
    assert abs(T - solve_min_time(problem).T) < 1e-5
