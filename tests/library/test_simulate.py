"""Tests of :mod:`kalman.simulation.simulate`: controls, both integrators, exact solutions, segmentation."""

from __future__ import annotations

import importlib
import math
from types import SimpleNamespace

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.simulation.controls import PiecewiseConstant, PiecewiseLinear, SmoothControl, as_control
from kalman.simulation.extrapolation import simulate_mpmath
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import Trajectory, numeric_field, shape_parameters
from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow, swimmer_in_shear
from kalman.systems.system import ControlSystem

FAST = settings(
    max_examples=15,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
SLOW = settings(FAST, max_examples=8, phases=[Phase.explicit, Phase.generate])

NP = SimpleNamespace(sin=np.sin, cos=np.cos, atan2=np.arctan2, sqrt=np.sqrt, exp=np.exp)
MP = SimpleNamespace(sin=mpmath.sin, cos=mpmath.cos, atan2=mpmath.atan2, sqrt=mpmath.sqrt)

DPS = 22

#: The module itself (``kalman.simulation.simulate`` on the package is the function of that name).
SIMULATE_MODULE = importlib.import_module("kalman.simulation.simulate")

#: Accuracy expected of ``simulate`` at its default tolerances (1e-12) over horizons <= 5.
SCIPY_ACCURACY = 1e-9

# ---------------------------------------------------------------------------
# strategies (local to this file)
# ---------------------------------------------------------------------------

aspect_ratios = st.floats(1.0, 5.0)
elongated = st.floats(1.05, 5.0)
angles = st.floats(-3.0, 3.0)
coordinates = st.floats(-2.0, 2.0)
initial_states = st.tuples(coordinates, coordinates, angles)
levels = st.integers(-300, 300).map(lambda k: k / 100)  # control levels in [-3, 3]


@st.composite
def interior_times(draw: st.DrawFn, horizon: float, count: int) -> list[float]:
    """``count`` distinct sorted times well inside ``(0, horizon)``."""
    grid = draw(st.lists(st.integers(1, 99), min_size=count, max_size=count, unique=True))
    return [horizon * g / 100 for g in sorted(grid)]


@st.composite
def piecewise_constant(draw: st.DrawFn, horizon: float, max_pieces: int = 4) -> PiecewiseConstant:
    """A piecewise-constant control on ``[0, horizon]``."""
    n = draw(st.integers(1, max_pieces))
    values = draw(st.lists(levels, min_size=n, max_size=n))
    return PiecewiseConstant((0.0, *draw(interior_times(horizon, n - 1)), horizon), tuple(values))


@st.composite
def piecewise_linear(draw: st.DrawFn, horizon: float, max_knots: int = 4) -> PiecewiseLinear:
    """A piecewise-linear control with first knot 0 and last knot ``horizon``."""
    n = draw(st.integers(2, max_knots))
    values = draw(st.lists(levels, min_size=n, max_size=n))
    return PiecewiseLinear((0.0, *draw(interior_times(horizon, n - 2)), horizon), tuple(values))


def piecewise(horizon: float) -> st.SearchStrategy:
    """Either kind of piecewise control on ``[0, horizon]``."""
    return st.one_of(piecewise_constant(horizon), piecewise_linear(horizon))


# ---------------------------------------------------------------------------
# exact solutions used as references
# ---------------------------------------------------------------------------


def control_integral(control: PiecewiseConstant | PiecewiseLinear, t: object) -> object:
    """``U(t) = int_0^t u`` exactly, piece by piece (float or mpf, following ``t``)."""
    zero = t - t  # times in the arithmetic of ``t`` (exact for floats and mpf alike)
    if isinstance(control, PiecewiseConstant):
        b, v = [zero + s for s in control.breaks], control.values
        return sum(v[i] * max(zero, min(t, b[i + 1]) - b[i]) for i in range(len(v)))
    k, total = [zero + knot for knot in control.knots], zero
    for i in range(len(k) - 1):
        s = min(t, k[i + 1])
        if s > k[i]:
            total += (s - k[i]) * (control(k[i]) + control(s)) / 2
    return total


def jeffery_angle(theta0: object, E: object, U: object, lib: SimpleNamespace) -> object:
    """Orientation under eq. (2) for a control with integral ``U`` (Jeffery orbit).

    With ``k = sqrt((1-E)/(1+E))``, ``tan(theta) = k tan(phi)`` and
    ``dphi/dt = -u sqrt(1-E^2)/2``; both angles are followed continuously.
    """
    k = lib.sqrt((1 - E) / (1 + E))
    s0, c0 = lib.sin(theta0), lib.cos(theta0)
    phi0 = theta0 + lib.atan2((1 / k - 1) * s0 * c0, c0**2 + s0**2 / k)
    phi = phi0 - lib.sqrt(1 - E**2) / 2 * U
    s, c = lib.sin(phi), lib.cos(phi)
    return phi + lib.atan2((k - 1) * s * c, c**2 + k * s**2)


def flipped_orientation(system: ControlSystem) -> ControlSystem:
    """``system`` with the sign of ``thetadot`` flipped (a deliberately wrong model)."""
    f = system.field
    return ControlSystem(
        "flipped",
        system.states,
        system.controls,
        system.parameters,
        sp.ImmutableMatrix([f[0], f[1], -f[2]]),
    )


def as_float(values: np.ndarray) -> np.ndarray:
    """An ``mpf`` object array as floats."""
    return np.array(values, dtype=float)


# ---------------------------------------------------------------------------
# controls
# ---------------------------------------------------------------------------


@FAST
@given(piecewise_constant(3.0))
def test_piecewise_constant_is_right_continuous(c: PiecewiseConstant) -> None:
    """At each break the new value holds; just before it the old one; arrays match scalars."""
    for i, b in enumerate(c.breaks[:-1]):
        assert c(b) == c.values[i]
        if i > 0:
            assert c(np.nextafter(b, -np.inf)) == c.values[i - 1]
    grid = np.linspace(-1.0, 4.0, 97)
    assert np.array_equal(c(grid), [c(float(s)) for s in grid])
    assert c(-1.0) == c.values[0] and c(10.0) == c.values[-1]
    jumps = [i for i in range(1, len(c.values)) if c.values[i] != c.values[i - 1]]
    for i in jumps:  # a left-continuous reading is wrong wherever the value changes
        assert c(c.breaks[i]) != c.values[i - 1]


@FAST
@given(piecewise_linear(3.0), st.floats(0.1, 1.0))
def test_piecewise_linear_matches_interpolation(c: PiecewiseLinear, shift: float) -> None:
    """Evaluation equals ``numpy.interp`` (constant outside), scalar and mpf alike."""
    grid = np.linspace(-1.0, 4.0, 101)
    expected = np.interp(grid, c.knots, c.values)
    assert np.allclose(c(grid), expected, rtol=0, atol=1e-14)
    assert np.allclose([c(float(s)) for s in grid], expected, rtol=0, atol=1e-14)
    with mpmath.workdps(30):
        at_mp = [float(c(mpmath.mpf(float(s)))) for s in grid]
    assert np.allclose(at_mp, expected, rtol=0, atol=1e-14)
    wrong = PiecewiseLinear(c.knots, (c.values[0] + shift, *c.values[1:]))
    assert not np.allclose(wrong(grid), expected, rtol=0, atol=1e-3)


def test_discontinuities_of_each_control() -> None:
    """Jumps are the interior breaks; kinks are all knots; constants have none."""
    assert PiecewiseConstant((0.0, 1.0, 2.0, 3.0), (1.0, 2.0, 3.0)).discontinuities() == (1.0, 2.0)
    assert PiecewiseLinear((0.0, 1.0, 2.0), (0.0, 1.0, 0.0)).discontinuities() == (0.0, 1.0, 2.0)
    assert PiecewiseLinear((0.5,), (2.0,)).discontinuities() == ()
    assert as_control(0.7).discontinuities() == ()
    assert SmoothControl(np.sin, (0.5, 1.5)).discontinuities() == (0.5, 1.5)


def test_as_control_coerces_numbers_and_callables() -> None:
    """Numbers become constants, callables smooth controls, controls pass through."""
    grid = np.linspace(-2.0, 5.0, 9)
    assert np.array_equal(as_control(1.5)(grid), np.full(9, 1.5))
    assert as_control(np.cos)(0.0) == 1.0
    c = PiecewiseLinear((0.0, 1.0), (0.0, 1.0))
    assert as_control(c) is c
    with pytest.raises(ModelError, match=r"^control: must be a number, a callable"):
        as_control("fast")
    with pytest.raises(ParameterError, match=r"^control: must be finite"):
        as_control(float("inf"))


def test_smooth_control_vectorised_and_scalar_agree() -> None:
    """A scalar-only callable is applied element by element and agrees with a vectorised one."""
    grid = np.linspace(0.0, 3.0, 31)
    vectorised = SmoothControl(np.sin)
    only_scalar = SmoothControl(math.sin)
    assert np.allclose(only_scalar(grid), vectorised(grid), rtol=0, atol=1e-15)
    assert [only_scalar(float(s)) for s in grid] == [math.sin(s) for s in grid]
    assert not np.allclose(SmoothControl(math.cos)(grid), np.sin(grid), atol=1e-3)


@pytest.mark.parametrize(
    ("make", "error", "message"),
    [
        (lambda: PiecewiseConstant((0.0,), ()), ParameterError, r"^breaks: needs at least two"),
        (lambda: PiecewiseConstant((0.0, 0.0), (1.0,)), ParameterError, r"^breaks: must be str"),
        (lambda: PiecewiseConstant((0.0, 1.0), (1.0, 2.0)), ParameterError, r"^values: needs one"),
        (lambda: PiecewiseConstant((0.0, 1.0), (np.nan,)), ParameterError, r"^values: must be fin"),
        (lambda: PiecewiseLinear((), ()), ParameterError, r"^knots: needs at least one"),
        (lambda: PiecewiseLinear((1.0, 0.0), (1.0, 2.0)), ParameterError, r"^knots: must be stri"),
        (lambda: PiecewiseLinear((0.0, 1.0), (1.0,)), ParameterError, r"^values: needs one value"),
        (lambda: SmoothControl(3.0), ModelError, r"^function: must be callable"),
        (lambda: SmoothControl(np.sin, (2.0, 1.0)), ParameterError, r"^breakpoints: must be str"),
    ],
)
def test_control_validation(make, error, message) -> None:
    """Malformed controls raise one-line errors naming the argument."""
    with pytest.raises(error, match=message):
        make()


def test_valid_controls_are_accepted() -> None:
    """The corrected versions of the malformed controls above construct fine."""
    assert PiecewiseConstant([0.0, 1.0], [1.0]).breaks == (0.0, 1.0)
    assert PiecewiseLinear([0.0, 1.0], [1.0, 2.0])(0.5) == 1.5
    assert SmoothControl(np.sin, (1.0, 2.0)).breakpoints == (1.0, 2.0)


# ---------------------------------------------------------------------------
# shape parameter and numeric field
# ---------------------------------------------------------------------------


@FAST
@given(st.fractions(1, 5))
def test_shape_parameters_match_eccentricity_form(r) -> None:
    """``E`` equals ``e^2/(2 - e^2)`` with ``e^2 = 1 - 1/r^2`` (Appendix B), not ``(r-1)/(r+1)``."""
    e2 = 1 - 1 / sp.Rational(r) ** 2
    expected = float(e2 / (2 - e2))
    assert shape_parameters(float(r))["E"] == pytest.approx(expected, abs=1e-15)
    if r > 1:
        assert shape_parameters(float(r))["E"] != pytest.approx(float((r - 1) / (r + 1)))
    assert shape_parameters(1.0) == {"E": 0.0}


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (0.5, r"^aspect_ratio: must be >= 1"),
        (float("nan"), r"^aspect_ratio: must be finite"),
        ("long", r"^aspect_ratio: must be a real number"),
    ],
)
def test_shape_parameters_validation(value, message) -> None:
    """Aspect ratios below 1, non-finite or non-numeric are rejected by name."""
    with pytest.raises(ParameterError, match=message):
        shape_parameters(value)


@FAST
@given(
    st.sampled_from(sorted(BUILTIN_FLOWS)),
    aspect_ratios,
    initial_states,
    levels,
)
def test_numeric_field_matches_symbolic_field(flow, r, z, u) -> None:
    """Both backends of ``numeric_field`` equal SymPy's evaluation of ``system.field``."""
    system = swimmer_in_flow(flow)
    params = shape_parameters(r)
    subs = dict(zip(system.states, z, strict=True))
    subs |= {system.controls[0]: u, system.parameters[0]: params["E"]}
    exact = np.array([float(c) for c in system.field.subs(subs).evalf(30)])
    value = numeric_field(system, params)(0.0, np.array(z), np.array([u]))
    assert np.allclose(value, exact, rtol=1e-14, atol=1e-14)
    with mpmath.workdps(30):
        mp_value = numeric_field(system, params, "mpmath")(0.0, list(z), [u])
    assert np.allclose(as_float(mp_value), exact, rtol=1e-14, atol=1e-14)
    sensitivity = np.array([float(c) for c in system.field.diff(system.parameters[0]).subs(subs)])
    if np.max(np.abs(sensitivity)) > 0.1:  # where E matters, a wrong E must be detected
        wrong = numeric_field(system, {"E": params["E"] + 0.05})
        assert not np.allclose(wrong(0.0, np.array(z), np.array([u])), exact, rtol=0, atol=1e-4)


def test_numeric_field_validation() -> None:
    """Unknown backends and missing or extra parameters are rejected by name."""
    system = swimmer_in_shear()
    with pytest.raises(ParameterError, match=r"^backend: must be 'numpy' or 'mpmath'"):
        numeric_field(system, {"E": 0.1}, "cupy")
    with pytest.raises(ParameterError, match=r"^E: a value is required"):
        numeric_field(system, {})
    with pytest.raises(ParameterError, match=r"^parameters: unknown names \['r'\]"):
        numeric_field(system, {"E": 0.1, "r": 2.0})
    assert numeric_field(system, {"E": 0.1})(0.0, np.zeros(3), np.zeros(1)).shape == (3,)


# ---------------------------------------------------------------------------
# input validation of the integrators
# ---------------------------------------------------------------------------

INTEGRATORS = [simulate, simulate_mpmath]

BAD_CALLS = [
    ({"z0": [0.0, 0.0]}, ModelError, r"^z0: needs 3 values \(x, y, theta\), got shape \(2,\)"),
    ({"z0": [[0.0, 0.0, 0.0]]}, ModelError, r"^z0: needs 3 values"),
    ({"z0": 0.0}, ModelError, r"^z0: must be a sequence of 3 numbers"),
    ({"z0": [0.0, np.nan, 0.0]}, ParameterError, r"^z0\[1\]: must be finite"),
    ({"z0": [0.0, np.inf, 0.0]}, ParameterError, r"^z0\[1\]: must be finite"),
    ({"t_span": (1.0, 1.0)}, ParameterError, r"^t_span: must be increasing \(t0 < tf\)"),
    ({"t_span": (2.0, 1.0)}, ParameterError, r"^t_span: must be increasing"),
    ({"t_span": (0.0, np.inf)}, ParameterError, r"^t_span: must be finite"),
    ({"t_span": (0.0, 1.0, 2.0)}, ParameterError, r"^t_span: must be a pair"),
    ({"control": (1.0, 2.0)}, ModelError, r"^control: spheroid_shear has 1 control\(s\) \(u\)"),
    ({"control": ()}, ModelError, r"^control: spheroid_shear has 1 control\(s\) \(u\), got 0"),
    ({"control": "fast"}, ModelError, r"^control: must be a number, a callable"),
    ({"parameters": {}}, ParameterError, r"^E: a value is required for this parameter"),
    ({"parameters": {"E": "big"}}, ParameterError, r"^E: must be a real number"),
    ({"t_eval": [0.0, 2.0]}, ParameterError, r"^t_eval: must lie in t_span"),
    ({"t_eval": [0.5, 0.2]}, ParameterError, r"^t_eval: must be strictly increasing"),
    ({"t_eval": [[0.5]]}, ParameterError, r"^t_eval: must be a non-empty 1-d array"),
]


def good_call() -> dict:
    """A valid set of arguments for either integrator."""
    return {
        "system": swimmer_in_shear(),
        "control": 0.5,
        "z0": [0.0, 0.0, 0.1],
        "t_span": (0.0, 1.0),
        "parameters": {"E": 0.2},
        "t_eval": [0.0, 0.5, 1.0],
    }


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize(("change", "error", "message"), BAD_CALLS)
def test_integrator_validation(integrator, change, error, message) -> None:
    """Each malformed argument raises a one-line error naming it."""
    arguments = good_call() | change
    with pytest.raises(error, match=message):
        integrator(**arguments)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_valid_call_is_accepted(integrator) -> None:
    """The unmodified arguments of the validation tests integrate without error."""
    trajectory = integrator(**good_call())
    assert trajectory.z.shape == (3, 3) and trajectory.names == ("x", "y", "theta")
    assert trajectory.states.shape == (3, 3) and np.array_equal(trajectory.states, trajectory.z.T)


def test_integrator_specific_validation() -> None:
    """Tolerances, methods, ``dps`` and mpmath-incompatible controls are checked."""
    arguments = good_call()
    with pytest.raises(ParameterError, match=r"^rtol: must be positive"):
        simulate(**arguments, rtol=0.0)
    with pytest.raises(ParameterError, match=r"^method: must be one of"):
        simulate(**arguments, method="Euler")
    with pytest.raises(ParameterError, match=r"^dps: must be an integer from 5 to"):
        simulate_mpmath(**arguments, dps=3)
    with pytest.raises(ModelError, match=r"^system: must be a ControlSystem"):
        simulate(**(arguments | {"system": "shear"}))
    with pytest.raises(ModelError, match=r"^control: must accept an mpmath.mpf time"):
        simulate_mpmath(**(arguments | {"control": SmoothControl(np.sin)}))
    mp_sine = SmoothControl(lambda t: mpmath.sin(t) if isinstance(t, mpmath.mpf) else np.sin(t))
    assert simulate_mpmath(**(arguments | {"control": mp_sine}), dps=15).z.shape == (3, 3)


# ---------------------------------------------------------------------------
# trajectories
# ---------------------------------------------------------------------------


def test_trajectory_accessors() -> None:
    """``final`` and ``component`` read the right entries; arrays are read-only."""
    z = np.arange(12.0).reshape(4, 3)
    trajectory = Trajectory(np.arange(4.0), z, ("x", "y", "theta"))
    assert np.array_equal(trajectory.final(), z[-1])
    assert np.array_equal(trajectory.component("y"), z[:, 1])
    assert not np.array_equal(trajectory.component("theta"), z[:, 1])
    with pytest.raises(ModelError, match=r"^name: unknown state 'phi'"):
        trajectory.component("phi")
    with pytest.raises(ModelError, match=r"^z: must have shape"):
        Trajectory(np.arange(3.0), z, ("x", "y", "theta"))
    with pytest.raises(ValueError):
        trajectory.z[0, 0] = 1.0


# ---------------------------------------------------------------------------
# exact solutions
# ---------------------------------------------------------------------------


@FAST
@given(st.sampled_from(sorted(BUILTIN_FLOWS)), aspect_ratios, initial_states)
def test_zero_control_swims_straight(flow, r, z0) -> None:
    """With ``u = 0`` the swimmer moves on ``(x0 + t cos th0, y0 + t sin th0, th0)``."""
    x0, y0, th0 = z0
    t = np.linspace(0.0, 3.0, 31)
    trajectory = simulate(swimmer_in_flow(flow), 0.0, z0, (0.0, 3.0), shape_parameters(r), t_eval=t)
    line = np.column_stack([x0 + t * np.cos(th0), y0 + t * np.sin(th0), np.full_like(t, th0)])
    assert np.allclose(trajectory.z, line, rtol=0, atol=1e-11)
    backwards = line.copy()
    backwards[:, :2] = [x0, y0] - (line[:, :2] - [x0, y0])  # heading th0 + pi
    assert not np.allclose(trajectory.z, backwards, rtol=0, atol=1.0)


@FAST
@given(initial_states, st.one_of(st.floats(-3.0, -0.5), st.floats(0.5, 3.0)))
def test_sphere_rotates_at_half_the_shear_rate(z0, u) -> None:
    """For ``r = 1`` (``E = 0``) and constant ``u``, ``theta = th0 - u t / 2``."""
    t = np.linspace(0.0, 4.0, 41)
    params = shape_parameters(1.0)
    theta = simulate(swimmer_in_shear(), u, z0, (0.0, 4.0), params, t_eval=t).component("theta")
    assert np.allclose(theta, z0[2] - u * t / 2, rtol=0, atol=1e-11)
    assert not np.allclose(theta, z0[2] + u * t / 2, rtol=0, atol=0.5)


@FAST
@given(elongated, initial_states, st.one_of(st.floats(-3.0, -0.5), st.floats(0.5, 3.0)))
def test_jeffery_orbit_for_constant_shear(r, z0, u) -> None:
    """For constant ``u`` and ``0 < E < 1``, ``theta(t)`` is the closed-form Jeffery orbit."""
    params = shape_parameters(r)
    t = np.linspace(0.0, 5.0, 51)
    theta = simulate(swimmer_in_shear(), u, z0, (0.0, 5.0), params, t_eval=t).component("theta")
    assert np.allclose(
        theta, jeffery_angle(z0[2], params["E"], u * t, NP), rtol=0, atol=SCIPY_ACCURACY
    )


@FAST
@given(elongated, initial_states, st.floats(1.0, 3.0))
def test_flipped_orientation_field_fails_the_jeffery_check(r, z0, u) -> None:
    """A model with ``thetadot`` of the wrong sign misses the Jeffery orbit by > 0.1."""
    params = shape_parameters(r)
    t = np.linspace(0.0, 5.0, 51)
    wrong = flipped_orientation(swimmer_in_shear())
    theta = simulate(wrong, u, z0, (0.0, 5.0), params, t_eval=t).component("theta")
    assert np.max(np.abs(theta - jeffery_angle(z0[2], params["E"], u * t, NP))) > 0.1


@FAST
@given(aspect_ratios, initial_states, piecewise(3.0))
def test_jeffery_phase_under_piecewise_controls(r, z0, control) -> None:
    """For any control, the Jeffery phase advances by ``-sqrt(1-E^2)/2 int u`` (SciPy)."""
    params = shape_parameters(r)
    t = np.linspace(0.0, 3.0, 61)
    theta = simulate(swimmer_in_shear(), control, z0, (0.0, 3.0), params, t_eval=t)
    U = np.array([control_integral(control, s) for s in t])
    exact = jeffery_angle(z0[2], params["E"], U, NP)
    assert np.allclose(theta.component("theta"), exact, rtol=0, atol=SCIPY_ACCURACY)


@SLOW
@given(aspect_ratios, initial_states, piecewise(2.0))
def test_mpmath_reaches_the_jeffery_orbit_to_high_precision(r, z0, control) -> None:
    """At 22 digits the mpmath integrator matches the exact orientation to ~1e-19."""
    params = shape_parameters(r)
    trajectory = simulate_mpmath(swimmer_in_shear(), control, z0, (0.0, 2.0), params, dps=DPS)
    with mpmath.workdps(DPS + 5):
        E = mpmath.mpf(params["E"])
        for s, theta in zip(trajectory.t, trajectory.component("theta"), strict=True):
            U = control_integral(control, mpmath.mpf(s))
            assert abs(theta - jeffery_angle(mpmath.mpf(z0[2]), E, U, MP)) < mpmath.mpf(10) ** -19


@FAST
@given(aspect_ratios, initial_states, piecewise(3.0))
def test_rotating_flow_exact_solution(r, z0, control) -> None:
    """In solid-body rotation ``x + i y = e^{i U} (z0 + t e^{i th0})`` and ``theta = th0 + U``."""
    t = np.linspace(0.0, 3.0, 31)
    system = swimmer_in_flow("rotation")
    trajectory = simulate(system, control, z0, (0.0, 3.0), shape_parameters(r), t_eval=t)
    U = np.array([control_integral(control, s) for s in t])
    position = np.exp(1j * U) * (z0[0] + 1j * z0[1] + t * np.exp(1j * z0[2]))
    assert np.allclose(trajectory.component("x"), position.real, rtol=0, atol=SCIPY_ACCURACY)
    assert np.allclose(trajectory.component("y"), position.imag, rtol=0, atol=SCIPY_ACCURACY)
    assert np.allclose(trajectory.component("theta"), z0[2] + U, rtol=0, atol=SCIPY_ACCURACY)
    if np.max(np.abs(U)) > 0.1:
        mirrored = np.exp(-1j * U) * (z0[0] + 1j * z0[1] + t * np.exp(1j * z0[2]))
        assert not np.allclose(trajectory.component("x") + 1j * trajectory.component("y"), mirrored)


@FAST
@given(elongated, initial_states, piecewise(3.0))
def test_extensional_flow_orientation(r, z0, control) -> None:
    """In planar extension ``tan(theta) = tan(th0) exp(-2 E U)`` on the same branch."""
    t = np.linspace(0.0, 3.0, 31)
    params = shape_parameters(r)
    system = swimmer_in_flow("extension")
    theta = simulate(system, control, z0, (0.0, 3.0), params, t_eval=t).component("theta")
    EU = params["E"] * np.array([control_integral(control, s) for s in t])
    exact = np.arctan2(np.sin(z0[2]) * np.exp(-EU), np.cos(z0[2]) * np.exp(EU))
    assert np.allclose(theta, exact, rtol=0, atol=SCIPY_ACCURACY)
    reversed_flow = np.arctan2(np.sin(z0[2]) * np.exp(EU), np.cos(z0[2]) * np.exp(-EU))
    if np.max(np.abs(EU)) > 0.1 and abs(np.sin(2 * z0[2])) > 0.1:
        assert not np.allclose(theta, reversed_flow, rtol=0, atol=1e-3)


def test_several_controls_one_per_input() -> None:
    """A two-input system takes a sequence of controls and matches its exact solution."""
    x, y, u1, u2, a = sp.symbols("x y u1 u2 a", real=True)
    system = ControlSystem.from_equations("pair", {x: a * u1, y: u2 * x}, (u1, u2), (a,))
    t = np.array([0.0, 0.5, 1.0, 2.0])
    c1, c2, x0, y0, av = 0.7, -1.3, 0.2, -0.4, 2.0
    exact = np.column_stack([x0 + av * c1 * t, y0 + c2 * (x0 * t + av * c1 * t**2 / 2)])
    for integrator in INTEGRATORS:
        trajectory = integrator(system, [c1, c2], [x0, y0], (0.0, 2.0), {"a": av}, t_eval=t)
        assert np.allclose(as_float(trajectory.z), exact, rtol=0, atol=1e-11)
        swapped = integrator(system, [c2, c1], [x0, y0], (0.0, 2.0), {"a": av}, t_eval=t)
        assert not np.allclose(as_float(swapped.z), exact, atol=1e-2)
    with pytest.raises(ModelError, match=r"^control: pair has 2 control\(s\) \(u1, u2\), got 1"):
        simulate(system, c1, [x0, y0], (0.0, 2.0), {"a": av})


# ---------------------------------------------------------------------------
# the two integrators agree
# ---------------------------------------------------------------------------


@SLOW
@given(
    st.sampled_from(["shear", "poiseuille", "extension"]),
    aspect_ratios,
    initial_states,
    piecewise(1.5),
)
def test_scipy_and_mpmath_agree(flow, r, z0, control) -> None:
    """DOP853 at 1e-12 and the 22-digit extrapolation agree to 1e-9 at every segment end."""
    system, params = swimmer_in_flow(flow), shape_parameters(r)
    precise = simulate_mpmath(system, control, z0, (0.0, 1.5), params, dps=DPS)
    fast = simulate(system, control, z0, (0.0, 1.5), params, t_eval=precise.t)
    assert np.array_equal(fast.t, precise.t)
    assert np.allclose(fast.z, as_float(precise.z), rtol=0, atol=SCIPY_ACCURACY)


def test_agreement_check_detects_a_small_model_change() -> None:
    """Changing ``E`` by 1e-6 moves the result far beyond the 1e-9 agreement tolerance."""
    control = PiecewiseConstant((0.0, 0.6, 1.5), (2.0, -1.5))
    z0, params = [0.3, -0.2, 0.8], shape_parameters(2.0)
    precise = simulate_mpmath(swimmer_in_shear(), control, z0, (0.0, 1.5), params, dps=DPS)
    nudged = {"E": params["E"] + 1e-6}
    fast = simulate(swimmer_in_shear(), control, z0, (0.0, 1.5), nudged, t_eval=precise.t)
    assert np.max(np.abs(fast.z - as_float(precise.z))) > 1e-8


# ---------------------------------------------------------------------------
# segment-by-segment integration
# ---------------------------------------------------------------------------


@FAST
@given(piecewise(3.0), st.floats(0.2, 1.0), st.floats(2.0, 2.9))
def test_integration_restarts_at_every_discontinuity(control, t0, tf) -> None:
    """``solve_ivp`` runs once per segment; the segments chain the breaks inside the span."""
    spans = []
    import scipy.integrate

    real = scipy.integrate.solve_ivp

    def spy(fun, t_span, *args, **kwargs):
        """Record the span, then integrate as usual."""
        spans.append(t_span)
        return real(fun, t_span, *args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(scipy.integrate, "solve_ivp", spy)  # imported where it is used
        trajectory = simulate(swimmer_in_shear(), control, [0.0, 0.0, 0.5], (t0, tf), {"E": 0.4})
    inside = sorted({d for d in control.discontinuities() if t0 < d < tf})
    assert trajectory.restarts == tuple(inside)
    assert spans == list(zip([t0, *inside], [*inside, tf], strict=True))
    assert set(inside) <= set(trajectory.t) and np.all(np.diff(trajectory.t) > 0)


def test_ignoring_the_breaks_is_less_accurate() -> None:
    """Hiding the jumps from the integrator costs orders of magnitude in accuracy."""
    control = PiecewiseConstant((0.0, 0.7, 1.5, 2.2, 3.0), (1.0, -2.0, 2.5, -1.0))
    params, z0 = shape_parameters(3.0), [0.0, 0.0, 0.3]
    exact = jeffery_angle(z0[2], params["E"], control_integral(control, 3.0), NP)
    segmented = simulate(swimmer_in_shear(), control, z0, (0.0, 3.0), params)
    blind = simulate(swimmer_in_shear(), SmoothControl(control), z0, (0.0, 3.0), params)
    assert blind.restarts == () and len(segmented.restarts) == 3
    error_segmented = abs(segmented.final()[2] - exact)
    error_blind = abs(blind.final()[2] - exact)
    assert error_blind > 100 * error_segmented


def test_boundary_times_take_the_restart_state() -> None:
    """A break in ``t_eval`` gets the state that ends one segment and starts the next."""
    control = PiecewiseConstant((0.0, 0.8, 2.0), (1.5, -1.0))
    system, params, z0 = swimmer_in_shear(), {"E": 0.3}, [0.1, 0.2, 0.3]
    whole = simulate(system, control, z0, (0.0, 2.0), params, t_eval=[0.0, 0.8, 2.0])
    first = simulate(system, control, z0, (0.0, 0.8), params, t_eval=[0.0, 0.8])
    second = simulate(system, control, first.final(), (0.8, 2.0), params, t_eval=[0.8, 2.0])
    assert np.array_equal(whole.z[1], first.final())
    assert np.array_equal(whole.z[2], second.final())
    again = simulate(system, control, z0, (0.0, 2.0), params, t_eval=[0.0, 0.8, 2.0])
    assert np.array_equal(whole.z, again.z)
    late = simulate(system, control, z0, (0.0, 0.9), params, t_eval=[0.0, 0.9])
    assert not np.array_equal(whole.z[1], late.final())


def test_oversized_outputs_are_refused_with_the_estimate(monkeypatch) -> None:
    """An output grid beyond the memory limit is refused up front, naming its size in GiB."""
    import kalman.simulation.trajectory as trajectory

    monkeypatch.setattr(trajectory, "MAX_OUTPUT_BYTES", 1000)
    arguments = {**good_call(), "t_eval": np.linspace(0.0, 1.0, 100)}
    with pytest.raises(ParameterError, match=r"^t_eval: the trajectory of 100 times x 3 states"):
        simulate(**arguments)
    with pytest.raises(ParameterError, match=r"GiB \(limit .* GiB\); ask for fewer output times"):
        simulate_mpmath(**arguments)
    monkeypatch.setattr(trajectory, "MAX_OUTPUT_BYTES", 10_000)
    assert simulate(**arguments).z.shape == (100, 3)


def test_mpmath_precision_is_capped() -> None:
    """``dps`` above MAX_DPS is refused instead of running for hours."""
    from kalman.simulation.extrapolation import MAX_DPS

    with pytest.raises(ParameterError, match=rf"^dps: must be an integer from 5 to {MAX_DPS}"):
        simulate_mpmath(**good_call(), dps=MAX_DPS + 1)


def _spy_mpfr(monkeypatch) -> list:
    """What every MPFR run returned (``None``: the run was made in mpmath)."""
    from kalman.simulation import extrapolation

    returned = []
    real = extrapolation._mpfr_samples

    def spied(*args):
        returned.append(real(*args))
        return returned[-1]

    monkeypatch.setattr(extrapolation, "_mpfr_samples", spied)
    return returned


@pytest.mark.skipif(importlib.util.find_spec("gmpy2") is None, reason="gmpy2 is not installed")
@pytest.mark.parametrize("dps", [12, 20, 30])
def test_mpfr_arithmetic_gives_the_bits_of_mpmath(dps, monkeypatch) -> None:
    """The same extrapolation on gmpy2's MPFR numbers: at every sample the very ``mpf`` values
    of mpmath's run (swimmer bang arcs with a switch; a field with sqrt, exp, tanh and Float
    coefficients; atan2 at a signed zero, which MPFR keeps and mpmath does not)."""
    returned = _spy_mpfr(monkeypatch)
    q, v, a = sp.symbols("q v a", real=True)
    other = ControlSystem.from_equations(
        "smooth",
        {q: v + sp.sqrt(1 + q**2) / 3, v: -sp.tanh(q) + sp.Float(0.7) * a * sp.exp(-(v**2))},
        [a],
    )
    angle = ControlSystem.from_equations("angle", {q: sp.atan2(-a * q**2, q - 2)}, [a])
    cases = [
        (swimmer_in_shear(), PiecewiseConstant((0.0, 0.6, 1.7), (1.0, -1.0)),
         [0.1, -0.2, 1.3], {"E": 0.3}),
        (other, PiecewiseConstant((0.0, 1.0, 2.0), (-1.0, 0.5)), [0.4, -0.7], {}),
        (angle, PiecewiseConstant((0.0, 1.0), (0.0,)), [-0.5], {}),  # -0 * q^2 = -0 in MPFR
    ]  # fmt: skip
    for system, control, z0, params in cases:
        span = (0.0, control.breaks[-1])
        times = [0.0, 0.3, 0.6, span[1]]
        runs = [
            simulate_mpmath(system, control, z0, span, params, dps=dps, t_eval=times, arithmetic=a)
            for a in ("mpmath", "mpfr")
        ]
        assert returned[-1] is not None  # the MPFR run was made, not mpmath's again
        assert all(x == y for x, y in zip(runs[0].z.ravel(), runs[1].z.ravel(), strict=True))
        assert all(isinstance(x, mpmath.mpf) for x in runs[1].z.ravel())


def test_mpfr_arithmetic_falls_back_to_mpmath(monkeypatch) -> None:
    """A field using ``pi`` (not an MPFR name here), a smooth control, a square root of a
    negative number (complex in mpmath) and a run whose step underflows are made in mpmath:
    the same values, the same error."""
    returned = _spy_mpfr(monkeypatch)
    x, a = sp.symbols("x a", real=True)
    with_pi = ControlSystem.from_equations("with_pi", {x: sp.pi * x + a}, [a])
    draining = ControlSystem.from_equations("draining", {x: -sp.sqrt(x) + a}, [a])  # x = 0 at 2
    smooth = SmoothControl(lambda t: mpmath.sin(t) if isinstance(t, mpmath.mpf) else np.sin(t))
    constant = PiecewiseConstant((0.0, 3.0), (0.0,))
    for system, control, z0, span in (
        (with_pi, PiecewiseConstant((0.0, 1.0), (1.0,)), [0.5], (0.0, 1.0)),
        (with_pi, smooth, [0.5], (0.0, 1.0)),
        (draining, constant, [1.0], (0.0, 3.0)),
    ):
        runs = [simulate_mpmath(system, control, z0, span, {}, dps=15, arithmetic=k)
                for k in ("mpmath", "mpfr")]  # fmt: skip
        assert list(runs[0].z.ravel()) == list(runs[1].z.ravel())
    assert isinstance(runs[0].z[-1, 0], mpmath.mpc)  # beyond x = 0 mpmath's run is complex
    assert returned == [None, None, None]
    blow_up = ControlSystem.from_equations("blow_up", {x: x**2 + a}, [a])  # x(t) = 1/(1 - t)
    failures = []
    for kind in ("mpmath", "mpfr"):
        with pytest.raises(KalmanError) as caught:
            simulate_mpmath(blow_up, PiecewiseConstant((0.0, 2.0), (0.0,)), [1.0], (0.0, 2.0), {},
                            dps=12, arithmetic=kind)  # fmt: skip
        failures.append((type(caught.value), str(caught.value)))
    assert failures[0] == failures[1] and "step size underflow" in failures[0][1]
    assert returned[-1] is None
    with pytest.raises(ParameterError, match="arithmetic"):
        simulate_mpmath(blow_up, 0.0, [1.0], (0.0, 1.0), {}, arithmetic="float")
