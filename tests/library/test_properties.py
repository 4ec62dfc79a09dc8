"""Property tests of the generated numeric model against simulation and finite differences.

The generated module of the paper's swimmer (eq. (2), ``eq:motion``) is
checked against quantities computed independently of its formulas: finite
differences along trajectories simulated with SciPy, determinants of
numerically assembled Kalman matrices (Section 3), controllability Gramians
of the linearisation (``eq:motion-lin``), and the Pontryagin extremals of the
Hamiltonian (``eq:hamiltonian``).  A deliberately wrong model (the sign of
the ``theta`` rate flipped) shows that each comparison can fail.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import sys
from functools import cache
from pathlib import Path
from types import ModuleType

import numpy as np
import sympy as sp
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from kalman.analysis.controllability import kalman_matrix, kalman_rank, partial_kalman_matrix
from kalman.analysis.linearise import linearise, reference_trajectory, u_bar
from kalman.codegen.model_module import derived_quantities, numeric_model
from kalman.codegen.modules import numpy_module
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import numeric_field, shape_parameters
from kalman.systems.models import swimmer_in_shear


def _load_strategies() -> ModuleType:
    """The sibling ``strategies.py`` (tests are collected without touching ``sys.path``)."""
    name = "kalman_property_strategies"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, Path(__file__).resolve().parents[1] / "strategies.py"
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


S = _load_strategies()

PROPERTY = settings(max_examples=10, deadline=None, derandomize=True)

SYSTEM = swimmer_in_shear()
MODEL = numeric_model(swimmer_in_shear())
X, Y, THETA = SYSTEM.states
(E_SYMBOL,) = SYSTEM.parameters

#: Integration tolerances of every reference trajectory and extremal.
TOLERANCE = 1e-12

#: Agreement required of a finite-difference comparison.
AGREEMENT = 1e-6

#: Discrepancy a deliberately wrong model must at least produce (far above :data:`AGREEMENT`).
DISCREPANCY = 100 * AGREEMENT

#: Relative singular value above which a Gramian direction counts as reachable.
FULL_THRESHOLD = 1e-8

#: Relative singular value below which a Gramian direction counts as unreachable.
DEFICIENT_THRESHOLD = 1e-9

#: Window lengths ``T`` of the Gramians ``W(0, T)``.
HORIZONS = (1.5, 3.0)

#: Largest ``|y0|`` in the Gramian tests: the ``x`` row of ``B`` is ``y``, so far from the
#: axis the ``x`` direction dominates and the relative singular values lose their meaning.
GRAMIAN_HEIGHT = 0.5

BLOCKS = ("B", "B1", "B2")


@cache
def wrong_model() -> ModuleType:
    """The derived quantities of the swimmer with the sign of the ``theta`` rate flipped."""
    f = SYSTEM.field
    wrong = dataclasses.replace(
        SYSTEM, name="spheroid_shear_wrong_sign", field=sp.ImmutableMatrix([f[0], f[1], -f[2]])
    )
    return numpy_module(derived_quantities(wrong))


def shape(r: float) -> float:
    """The shape parameter ``E`` of aspect ratio ``r``."""
    return shape_parameters(r)["E"]


# --------------------------------------------------------------------------- finite differences


def first_derivative(values: np.ndarray, h: float) -> np.ndarray:
    """Fourth-order central difference along the last axis (drops two samples at each end)."""
    v = values
    return (v[..., :-4] - 8 * v[..., 1:-3] + 8 * v[..., 3:-1] - v[..., 4:]) / (12 * h)


def second_derivative(values: np.ndarray, h: float) -> np.ndarray:
    """Fourth-order central second difference along the last axis."""
    v = values
    return (
        -v[..., :-4] + 16 * v[..., 1:-3] - 30 * v[..., 2:-2] + 16 * v[..., 3:-1] - v[..., 4:]
    ) / (12 * h**2)


def stencil(centre: float, h: float, half_width: int) -> np.ndarray:
    """The times ``centre + j h`` for ``|j| <= half_width``."""
    return centre + h * np.arange(-half_width, half_width + 1)


def reference_states(r: float, z0: tuple, control: float, times: np.ndarray) -> np.ndarray:
    """The simulated swimmer at constant control, shape ``(3, len(times))``."""
    trajectory = simulate(
        SYSTEM,
        control,
        z0,
        (0.0, float(times[-1])),
        shape_parameters(r),
        t_eval=times,
        rtol=TOLERANCE,
        atol=TOLERANCE,
    )
    return trajectory.z.T


def silverman_meadows_residual(
    model: ModuleType, k: int, r: float, z0: tuple, control: float, t: float, h: float = 1e-4
) -> float:
    """Largest entry of ``B_k - (dB_{k-1}/dt - A B_{k-1})`` at ``t``, ``d/dt`` by differences."""
    E = shape(r)
    z = reference_states(r, z0, control, stencil(t, h, 2))
    previous = getattr(model, BLOCKS[k - 1])(*z, control, E)[:, 0, :]
    centre = z[:, 2:3]
    A = model.A(*centre, control, E)[:, :, 0]
    expected = first_derivative(previous, h)[:, 0] - A @ previous[:, 2]
    generated = getattr(model, BLOCKS[k])(*centre, control, E)[:, 0, 0]
    return float(np.max(np.abs(generated - expected)))


def numerical_kalman_matrix(
    r: float, z0: tuple, control: float, t: float, h: float = 1e-3
) -> tuple[np.ndarray, np.ndarray]:
    """``(B | B_1 | B_2)`` at ``t`` from generated ``A``, ``B`` and differences; also ``z(t)``."""
    E = shape(r)
    z = reference_states(r, z0, control, stencil(t, h, 4))
    A = MODEL.A(*z, control, E)
    B0 = MODEL.B(*z, control, E)[:, 0, :]
    B1 = first_derivative(B0, h) - np.einsum("ijn,jn->in", A[..., 2:-2], B0[:, 2:-2])
    B2 = first_derivative(B1, h) - np.einsum("ijn,jn->in", A[..., 4:-4], B1[:, 2:-2])
    return np.column_stack([B0[:, 4], B1[:, 2], B2[:, 0]]), z[:, 4]


def extremal(r: float, z0: tuple, p0: tuple, control: float, times: np.ndarray) -> np.ndarray:
    """State and costate at ``times`` for ``z' = f(z, u)``, ``p' = -dH/dz``; shape ``(6, n)``."""
    E = shape(r)
    field = numeric_field(SYSTEM, {"E": E})
    u = np.array([control])

    def rhs(t: float, w: np.ndarray) -> np.ndarray:
        p_rate = MODEL.costate_rhs(*w[:, None], control, E)[:, 0, 0]
        return np.concatenate([field(t, w[:3], u), p_rate])

    solution = solve_ivp(
        rhs,
        (0.0, float(times[-1])),
        np.array([*z0, *p0], dtype=float),
        method="DOP853",
        rtol=TOLERANCE,
        atol=TOLERANCE,
        t_eval=times,
    )
    return solution.y


def bracket_residuals(
    model: ModuleType, r: float, z0: tuple, p0: tuple, control: float, t: float, h: float = 1e-3
) -> tuple[float, float]:
    """``|dH1/dt - H10|`` and ``|d^2H1/dt^2 - (H100 + u H101)|`` along an extremal at ``t``."""
    E = shape(r)
    w = extremal(r, z0, p0, control, stencil(t, h, 2))
    H1 = model.H1(*w, E)
    centre = w[:, 2:3]
    first = first_derivative(H1, h)[0] - model.H10(*centre, E)[0]
    second = second_derivative(H1, h)[0] - (
        model.H100(*centre, E)[0] + control * model.H101(*centre, E)[0]
    )
    return abs(float(first)), abs(float(second))


# --------------------------------------------------------------------------- Gramians


def gramians(r: float, z0: tuple, control: float) -> tuple[np.ndarray, ...]:
    """``W(0, T) = int_0^T Phi(T, s) B B^T Phi(T, s)^T ds`` for each ``T`` in :data:`HORIZONS`.

    The reference, the transition matrix ``Phi(s, 0)`` of ``d/ds Phi = A Phi``
    and ``G(s) = int Phi(s', 0)^{-1} B B^T Phi(s', 0)^{-T} ds'`` are integrated
    together; then ``W(0, T) = Phi(T, 0) G(T) Phi(T, 0)^T``.
    """
    E = shape(r)
    field = numeric_field(SYSTEM, {"E": E})
    u = np.array([control])

    def rhs(t: float, w: np.ndarray) -> np.ndarray:
        z, Phi = w[:3], w[3:12].reshape(3, 3)
        A = MODEL.A(*z[:, None], control, E)[:, :, 0]
        B = MODEL.B(*z[:, None], control, E)[:, :, 0]
        Q = np.linalg.solve(Phi, B)
        return np.concatenate([field(t, z, u), (A @ Phi).ravel(), (Q @ Q.T).ravel()])

    w0 = np.concatenate([np.asarray(z0, dtype=float), np.eye(3).ravel(), np.zeros(9)])
    solution = solve_ivp(
        rhs, (0.0, max(HORIZONS)), w0, method="DOP853", rtol=TOLERANCE, atol=TOLERANCE,
        t_eval=HORIZONS,
    )  # fmt: skip
    simulated = reference_states(r, z0, control, np.asarray(HORIZONS))
    if not np.allclose(solution.y[:3], simulated, rtol=0, atol=1e-9):
        raise AssertionError("the Gramian's reference departs from the simulated reference")
    out = []
    for column in solution.y.T:
        Phi, G = column[3:12].reshape(3, 3), column[12:].reshape(3, 3)
        out.append(Phi @ G @ Phi.T)
    return tuple(out)


def gramian_rank(W: np.ndarray) -> int | None:
    """Numerical rank of a Gramian; ``None`` when a singular value falls between the thresholds."""
    s = np.linalg.svd(W, compute_uv=False)
    relative = s / s[0]
    if np.any((relative > DEFICIENT_THRESHOLD) & (relative <= FULL_THRESHOLD)):
        return None
    return int(np.count_nonzero(relative > FULL_THRESHOLD))


@cache
def symbolic_kalman_matrices(order: int = 2) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix]:
    """``(B | ... | B_order)`` and its ``(x, y)`` rows, along the reference at ``u_bar``."""
    lin = linearise(SYSTEM, u_bar)
    return kalman_matrix(lin, order), partial_kalman_matrix(lin, ("x", "y"), order)


@cache
def straight_line() -> sp.ImmutableMatrix:
    """The closed-form reference at ``u_bar = 0`` (initial state ``x_bar_0, ...``)."""
    return reference_trajectory(linearise(SYSTEM, 0))


def symbolic_verdicts(
    r: float,
    x0: float,
    y0: float,
    angle: S.GridAngle,
    control: float,
    horizon: float,
    order: int = 2,
) -> tuple[int, int]:
    """Exact ranks of the Kalman matrix and of its ``(x, y)`` rows on the window ``[0, T]``.

    The rank is taken at ``t = 0``; at ``u_bar = 0`` the reference is a
    straight line in closed form and the larger of the ranks at ``t = 0`` and
    ``t = T/2`` is used (a rank drop at one instant does not reduce the
    Gramian's rank).  Every float is converted exactly to a rational.
    """
    values = {
        E_SYMBOL: sp.Rational(shape(r)),
        u_bar: sp.Rational(control),
        X: sp.Rational(x0),
        Y: sp.Rational(y0),
        THETA: angle.exact,
    }
    points = [values]
    if control == 0:
        initial = {sp.Symbol(f"{s.name}_bar_0", real=True): values[s] for s in SYSTEM.states}
        line = straight_line().subs(initial).subs(SYSTEM.time, sp.Rational(horizon) / 2)
        points.append({**values, **dict(zip(SYSTEM.states, line, strict=True))})
    full, planar = symbolic_kalman_matrices(order)
    return (
        max(kalman_rank(full.subs(p)).rank for p in points),
        max(kalman_rank(planar.subs(p)).rank for p in points),
    )


# --------------------------------------------------------------------------- tests


@PROPERTY
@given(
    r=S.aspect_ratios(),
    z0=S.states(),
    control=S.controls(),
    t=S.observation_times(),
    k=st.sampled_from((1, 2)),
)
def test_silverman_meadows_blocks_match_finite_differences(r, z0, control, t, k):
    """Generated B_k equals dB_{k-1}/dt - A B_{k-1} by finite differences along a simulation."""
    assert silverman_meadows_residual(MODEL, k, r, z0, control, t) < AGREEMENT


@PROPERTY
@given(r=S.aspect_ratios(), z0=S.states(), control=S.controls(), t=S.observation_times())
def test_kalman_determinant_matches_numerical_kalman_matrix(r, z0, control, t):
    """Generated kalman_det equals det(B | B_1 | B_2) assembled by finite differences."""
    K, z = numerical_kalman_matrix(r, z0, control, t)
    generated = MODEL.kalman_det(*z[:, None], control, shape(r))[0]
    assert abs(generated - np.linalg.det(K)) < AGREEMENT


@PROPERTY
@given(
    r=S.aspect_ratios(min_value=2.0),
    z0=S.states(theta=S.headings(0.4, 1.1)),
    control=S.controls(min_magnitude=0.5),
    t=S.observation_times(max_value=0.4),
)
def test_wrong_kalman_determinant_is_detected(r, z0, control, t):
    """The wrong model's kalman_det differs from the numerically assembled determinant."""
    K, z = numerical_kalman_matrix(r, z0, control, t)
    generated = wrong_model().kalman_det(*z[:, None], control, shape(r))[0]
    assert abs(generated - np.linalg.det(K)) > DISCREPANCY


@PROPERTY
@given(
    r=S.aspect_ratios(),
    x0=S.positions(),
    y0=S.positions(GRAMIAN_HEIGHT),
    angle=S.grid_angles(),
    control=st.one_of(st.just(0.0), S.controls(min_magnitude=0.5)),
)
@example(r=2.0, x0=0.5, y0=1.0, angle=S.GridAngle(6, 12), control=0.0)
@example(r=3.0, x0=-1.0, y0=0.25, angle=S.GridAngle(-6, 12), control=0.0)
@example(r=1.5, x0=0.0, y0=0.0, angle=S.GridAngle(0, 12), control=0.0)
@example(r=1.5, x0=0.0, y0=0.0, angle=S.GridAngle(3, 12), control=0.0)
@example(r=4.0, x0=1.0, y0=-0.5, angle=S.GridAngle(6, 12), control=-0.5)
def test_gramian_rank_agrees_with_symbolic_verdict(r, x0, y0, angle, control):
    """The rank of the controllability Gramian on each window equals the exact Kalman rank."""
    z0 = (x0, y0, angle.value)
    for horizon, W in zip(HORIZONS, gramians(r, z0, control), strict=True):
        full, planar = symbolic_verdicts(r, x0, y0, angle, control, horizon)
        assert gramian_rank(W) == full
        assert gramian_rank(W[:2, :2]) == planar


@PROPERTY
@given(
    r=S.aspect_ratios(),
    x0=S.positions(),
    y0=S.positions(GRAMIAN_HEIGHT),
    angle=S.grid_angles(),
    control=S.controls(min_magnitude=0.5),
)
@example(r=2.0, x0=0.5, y0=1.0, angle=S.GridAngle(6, 12), control=0.0)
def test_gramian_rejects_truncated_kalman_verdict(r, x0, y0, angle, control):
    """A verdict from the truncated matrix (B | B_1), or ignoring cos theta = 0, is refuted."""
    z0 = (x0, y0, angle.value)
    W = gramians(r, z0, control)[0]
    if control != 0:
        truncated, _ = symbolic_verdicts(r, x0, y0, angle, control, HORIZONS[0], order=1)
        assert gramian_rank(W) != truncated
    else:
        generic = kalman_rank(symbolic_kalman_matrices()[1].subs(u_bar, 0)).rank
        assert gramian_rank(W[:2, :2]) != generic


@PROPERTY
@given(
    r=S.aspect_ratios(),
    z0=S.states(),
    p0=S.costates(),
    control=S.controls(),
    t=S.observation_times(),
)
def test_poisson_brackets_match_extremal_derivatives(r, z0, p0, control, t):
    """dH1/dt = H10 and d^2H1/dt^2 = H100 + u H101 by finite differences along extremals."""
    first, second = bracket_residuals(MODEL, r, z0, p0, control, t)
    assert first < AGREEMENT
    assert second < AGREEMENT


@PROPERTY
@given(r=S.aspect_ratios(), z=S.states(), control=S.controls())
def test_generated_field_matches_numeric_field_and_sympy(r, z, control):
    """Generated f equals kalman.simulation.simulate.numeric_field and direct SymPy evaluation."""
    E = shape(r)
    generated = MODEL.f(*np.asarray(z)[:, None], control, E)[:, 0, 0]
    lambdified = numeric_field(SYSTEM, {"E": E})(0.0, np.asarray(z), np.array([control]))
    point = {**dict(zip(SYSTEM.states, z, strict=True)), SYSTEM.controls[0]: control, E_SYMBOL: E}
    symbolic = np.array([float(c) for c in SYSTEM.field.subs(point).evalf(20)])
    np.testing.assert_allclose(generated, lambdified, rtol=0, atol=1e-13)
    np.testing.assert_allclose(generated, symbolic, rtol=0, atol=1e-13)


@PROPERTY
@given(
    r=S.aspect_ratios(min_value=2.0),
    z0=S.states(theta=S.headings(0.4, 1.1)),
    p_x=S.controls(min_magnitude=0.5),
    p_theta=S.positions(),
    control=S.controls(min_magnitude=0.5, max_magnitude=1.0),
    t=S.observation_times(max_value=0.3),
)
def test_wrong_model_fails_the_property_checks(r, z0, p_x, p_theta, control, t):
    """A theta-rate sign flip is caught by the field, Silverman-Meadows and bracket checks."""
    # The flip leaves dH1/dt = H10 intact; d^2H1/dt^2 is off by 2 u k d(H10)/dtheta, with
    # k = (E cos 2theta - 1)/2, which keeps one sign for p_y = 0 and theta in (0, pi/2).
    p0 = (p_x, 0.0, p_theta)
    E = shape(r)
    wrong = wrong_model()
    field = wrong.f(*np.asarray(z0)[:, None], control, E)[:, 0, 0]
    lambdified = numeric_field(SYSTEM, {"E": E})(0.0, np.asarray(z0), np.array([control]))
    assert np.max(np.abs(field - lambdified)) > DISCREPANCY
    blocks = max(silverman_meadows_residual(wrong, k, r, z0, control, t) for k in (1, 2))
    assert blocks > DISCREPANCY
    assert max(bracket_residuals(wrong, r, z0, p0, control, t)) > DISCREPANCY


def drift_plus_control_term(z: tuple, p: tuple, control: float, E: float) -> float:
    """``H0 + u H1`` with ``H0 = p_x cos theta + p_y sin theta`` written out by hand."""
    args = (*np.asarray(z)[:, None], *np.asarray(p)[:, None])
    theta = z[2]
    H0 = p[0] * np.cos(theta) + p[1] * np.sin(theta)
    return float(H0 + control * MODEL.H1(*args, E)[0])


@PROPERTY
@given(r=S.aspect_ratios(), z=S.states(), p=S.costates(), control=S.controls())
def test_hamiltonian_is_drift_plus_control_times_switching_function(r, z, p, control):
    """Generated H equals H0 + u H1 with H0 = p_x cos theta + p_y sin theta by hand."""
    E = shape(r)
    H = MODEL.H(*np.asarray(z)[:, None], *np.asarray(p)[:, None], control, E)[0]
    assert abs(H - drift_plus_control_term(z, p, control, E)) < 1e-12


@PROPERTY
@given(
    r=S.aspect_ratios(),
    z=S.states(),
    p=S.costates().filter(lambda p: abs(p[2]) > 0.5),
    control=S.controls(min_magnitude=0.5),
)
def test_wrong_hamiltonian_is_not_drift_plus_control_term(r, z, p, control):
    """The wrong model's H differs from H0 + u H1 when u p_theta is not small."""
    E = shape(r)
    H = wrong_model().H(*np.asarray(z)[:, None], *np.asarray(p)[:, None], control, E)[0]
    assert abs(H - drift_plus_control_term(z, p, control, E)) > DISCREPANCY
