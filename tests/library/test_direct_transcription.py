"""Tests of the CasADi translator and direct transcription (``kalman.export.interop.casadi``, ``.transcription``).

Every test is skipped, with the reason shown by ``-ra``, when CasADi is absent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
import sympy as sp

from kalman.errors import ModelError, ParameterError
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

pytest.importorskip(
    "casadi",
    reason="casadi is not installed (optional extra 'casadi'): direct transcription skipped",
)

from kalman.export.interop import casadi as kc  # noqa: E402
from kalman.export.interop import opti as dt  # noqa: E402

SCHEMES = ("multiple_shooting", "collocation")


@dataclass(frozen=True)
class Problem:
    """A stand-in with the attributes of ``kalman.mintime.problem.MinTimeProblem`` that are read."""

    system: ControlSystem
    u_min: float
    u_max: float
    initial: dict
    target: dict
    parameters: dict
    t_max: float | None = None
    periodic: tuple[str, ...] = ()


X, V, TH, U = sp.symbols("x v theta u", real=True)
DOUBLE_INTEGRATOR = ControlSystem.from_equations("double_integrator", {X: V, V: U}, [U])
ROTATION = ControlSystem.from_equations("rotation", {TH: U}, [U])


def _double_integrator(x0: float = 1.0) -> Problem:
    """Min time from ``(x0, 0)`` to rest at the origin with ``|u| <= 1``: ``T* = 2 sqrt(x0)``."""
    return Problem(DOUBLE_INTEGRATOR, -1.0, 1.0, {"x": x0, "v": 0.0}, {"x": 0.0, "v": 0.0}, {})


def _best_time(problem: Problem, N: int, scheme: str) -> float:
    """Smallest ``T`` over the six cold starts that IPOPT solved (``inf`` if none)."""
    transcription = dt.transcribe(problem, N, scheme)
    times = [r.T for r in map(transcription.solve, dt.cold_starts(problem)) if r.success]
    return min(times, default=math.inf)


def _converges(times: list[float], reference: float, last_tol: float) -> bool:
    """Errors ``|T_N - reference|`` strictly decrease along the list and the last is small."""
    errors = [abs(t - reference) for t in times]
    return all(b < a for a, b in zip(errors, errors[1:])) and errors[-1] < last_tol


@pytest.mark.parametrize("scheme", SCHEMES)
def test_double_integrator_time_converges_as_N_grows(scheme: str) -> None:
    """The best ``T`` tends to the closed form ``2 sqrt(x0)`` (odd ``N``: switch mid-interval)."""
    problem = _double_integrator(1.0)
    times = [_best_time(problem, N, scheme) for N in (5, 11, 21, 41)]
    exact = 2 * math.sqrt(problem.initial["x"])
    assert _converges(times, exact, last_tol=1e-3)
    assert all(t > exact for t in times)  # a discretised control cannot beat the optimum
    wrong = 2 * math.sqrt(1.02)  # the answer for a slightly different start
    assert not _converges(times, wrong, last_tol=1e-3)


def test_schemes_agree_on_the_swimmer() -> None:
    """Both schemes give the same Figure-3 time (r = 1.5) to 1e-6 at N = 40, and it is < sqrt(5)."""
    r = 1.5
    problem = Problem(
        swimmer_in_shear(),
        -1.0,
        1.0,
        {"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        {"x": 1.0, "y": 2.0},
        {"E": (r**2 - 1) / (r**2 + 1)},
        periodic=("theta",),
    )
    shooting, collocation = (_best_time(problem, 40, s) for s in SCHEMES)
    assert abs(shooting - collocation) < 1e-6
    assert shooting < math.sqrt(5)  # the shear helps: better than swimming straight at unit speed
    assert not abs(shooting - (collocation + 1e-4)) < 1e-6


@pytest.mark.parametrize("scheme", SCHEMES)
def test_periodic_target_is_met_modulo_two_pi(scheme: str) -> None:
    """Turning 0 -> 3pi/2 at |u| <= 1 takes pi/2 when theta is periodic (go the short way), 3pi/2 if not."""
    target = 3 * math.pi / 2
    base = dict(system=ROTATION, u_min=-1.0, u_max=1.0, initial={"theta": 0.0}, parameters={})
    periodic = Problem(**base, target={"theta": target}, periodic=("theta",))
    plain = Problem(**base, target={"theta": target})
    assert abs(_best_time(periodic, 8, scheme) - math.pi / 2) < 1e-8
    assert abs(_best_time(plain, 8, scheme) - target) < 1e-8
    assert not abs(_best_time(plain, 8, scheme) - math.pi / 2) < 1e-8


@pytest.mark.parametrize("scheme", SCHEMES)
def test_time_dependent_field_uses_physical_time(scheme: str) -> None:
    """For ``x' = t + u`` to ``x = 3/2`` at ``u <= 1``, ``T`` solves ``T^2/2 + T = 3/2``: ``T = 1``."""
    t = DOUBLE_INTEGRATOR.time
    system = ControlSystem.from_equations("drifting", {X: t + U}, [U])
    problem = Problem(system, -1.0, 1.0, {"x": 0.0}, {"x": 1.5}, {})
    found = dt.direct_min_time(problem, 6, scheme, dt.Guess(u=0.5, T=1.5))
    assert found.success and abs(found.T - 1.0) < 1e-8
    assert not abs(found.T - 1.5) < 1e-8  # the answer if t were ignored (x' = u)


def test_casadi_field_equals_the_sympy_field() -> None:
    """The SX field evaluates to the SymPy field at seeded random points; a sign flip does not."""
    system = swimmer_in_shear()
    rng = np.random.default_rng(20210527)
    E = 5 / 13
    f = kc.casadi_field(system, (E,))
    exact = sp.lambdify((system.states, system.controls, system.parameters), list(system.field))
    flipped = sp.lambdify(
        (system.states, system.controls, system.parameters),
        list(system.field.subs(U, -U)),
    )
    for z, u in zip(rng.uniform(-3, 3, (20, 3)), rng.uniform(-2, 2, 20)):
        value = np.asarray(f(z, u, 0.0)).ravel()
        assert np.allclose(value, exact(z, [u], [E]), rtol=0, atol=1e-13)
        assert not np.allclose(value, flipped(z, [u], [E]), rtol=0, atol=1e-13)


def test_cold_starts_spread_over_the_bounds() -> None:
    """Six starts at u = -1, -0.6, ..., 1 (times u_max) and T = straight-line distance sqrt(5)."""
    problem = Problem(
        swimmer_in_shear(),
        -1.0,
        1.0,
        {"x": 0.0, "y": 0.0, "theta": 1.0},
        {"x": 1.0, "y": 2.0, "theta": 0.5},
        {"E": 0.0},
        periodic=("theta",),
    )
    starts = dt.cold_starts(problem)
    assert np.allclose([g.u for g in starts], np.linspace(-1, 1, 6), rtol=0, atol=1e-15)
    assert all(abs(g.T - math.sqrt(5)) < 1e-15 for g in starts)
    assert not all(abs(g.T - math.sqrt(5.25)) < 1e-15 for g in starts)  # theta not counted


def test_result_shapes_and_layout() -> None:
    """``u`` has N entries in the bounds, ``states`` N + 1 rows starting at the initial state."""
    problem = _double_integrator(1.0)
    found = dt.direct_min_time(problem, 7, "collocation", dt.Guess(u=-0.2, T=1.0))
    assert found.u.shape == (7,) and found.states.shape == (8, 2)
    assert np.all(found.u >= -1.0 - 1e-9) and np.all(found.u <= 1.0 + 1e-9)
    assert np.allclose(found.states[0], [1.0, 0.0]) and np.allclose(found.states[-1], [0.0, 0.0])
    assert not np.allclose(found.states[-1], [1.0, 0.0])


def test_t_max_below_the_optimum_is_infeasible() -> None:
    """With ``t_max = 1.5 < T* = 2`` IPOPT cannot succeed; with ``t_max = 3`` it can."""
    base = _double_integrator(1.0)
    tight = Problem(**{**base.__dict__, "t_max": 1.5})
    loose = Problem(**{**base.__dict__, "t_max": 3.0})
    guess = dt.Guess(u=-0.2, T=1.0)
    assert not dt.direct_min_time(tight, 11, "multiple_shooting", guess).success
    assert dt.direct_min_time(loose, 11, "multiple_shooting", guess).success


@pytest.mark.parametrize(
    ("change", "kwargs", "error", "match"),
    [
        ({}, {"scheme": "shooting"}, ParameterError, "scheme: must be one of"),
        ({}, {"N": 0}, ParameterError, "N: must be an integer >= 1"),
        ({"u_min": 1.0}, {}, ParameterError, "u_min, u_max: need u_min < u_max"),
        ({"initial": {"x": 1.0}}, {}, ModelError, r"initial: .*missing \['v'\]"),
        ({"target": {}}, {}, ModelError, "target: must prescribe"),
        ({"target": {"w": 0.0}}, {}, ModelError, "unknown state name 'w'"),
        ({"t_max": -1.0}, {}, ParameterError, "t_max: must be positive"),
    ],
)
def test_invalid_input_is_rejected(change, kwargs, error, match) -> None:
    """Bad problems or options raise the library's errors naming the argument."""
    problem = Problem(**{**_double_integrator().__dict__, **change})
    arguments = {"N": 4, "scheme": "multiple_shooting", **kwargs}
    with pytest.raises(error, match=match):
        dt.transcribe(problem, arguments["N"], arguments["scheme"])


def test_unsupported_function_is_rejected() -> None:
    """A field with a function CasADi lacks here (``besselj``) raises :class:`ModelError`."""
    system = ControlSystem.from_equations("odd", {X: sp.besselj(0, X) + U}, [U])
    with pytest.raises(ModelError, match=r"field: functions \['besselj'\]"):
        kc.casadi_field(system, ())


def test_to_casadi_matches_sympy_on_every_supported_node() -> None:
    """Sums, products, powers, constants and each mapped function agree with SymPy numerically."""
    import casadi as ca

    a, b = sp.symbols("a b", real=True)
    A, B = ca.SX.sym("A"), ca.SX.sym("B")
    exprs = [
        sp.Max(a, b, 1) - sp.Min(a, b),
        sp.sign(a) * sp.Abs(a) ** sp.Rational(1, 3),
        sp.atan2(b, a) + sp.E * a - sp.pi / b**2,
        sp.sqrt(b**2 + 1) * sp.exp(a) * sp.cos(2 * b) + sp.sin(a) * sp.tan(b / 3),
        sp.tanh(a) - sp.asin(a / 4) + sp.acos(b / 4) + sp.atan(a) + sp.sinh(b) / sp.cosh(a),
        sp.log(1 + a**2),
    ]
    g = ca.Function(
        "g", [A, B], [ca.vertcat(*[kc.casadi_expression(e, {a: A, b: B}) for e in exprs])]
    )
    wrong = [e.subs(sp.Max(a, b, 1), sp.Min(a, b, 1)) for e in exprs]
    rng = np.random.default_rng(7)
    for va, vb in rng.uniform(-2, 2, (10, 2)):
        value = np.asarray(g(va, vb)).ravel()
        exact = [float(e.subs({a: va, b: vb})) for e in exprs]
        assert np.allclose(value, exact, rtol=1e-13, atol=1e-13)
        assert not np.allclose(value, [float(e.subs({a: va, b: vb})) for e in wrong])


def test_to_casadi_rejects_unknown_symbols() -> None:
    """A symbol without a CasADi value raises :class:`ModelError` naming it."""
    import casadi as ca

    a, b = sp.symbols("a b")
    with pytest.raises(ModelError, match=r"symbols \['b'\] have no CasADi value"):
        kc.casadi_expression(a + b, {a: ca.SX.sym("A")})
