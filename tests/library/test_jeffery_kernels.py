"""Tests of :mod:`kalman.mintime.propagators.jeffery_kernels` and :mod:`kalman.mintime.indirect.damped_steps`.

Each kernel is one text: compiled by numba it must give the bits of the same text
run as plain Python, agree with the NumPy paths (a Gauss--Legendre ``G``, a
generic chain) to rounding, and be the closed form the CAS derives
(:func:`kalman.analysis.jeffery.jeffery_solution`); a member's numbers must not
depend on its batch.
"""

from __future__ import annotations

import math
import types

import mpmath
import numpy as np
import pytest
import sympy as sp

from kalman.analysis.jeffery import jeffery_solution
from kalman.mintime.indirect import damped_steps
from kalman.mintime.indirect.damped_steps import accept, propose, running
from kalman.mintime.propagators import jeffery_kernels
from kalman.mintime.propagators.arcs import ShearSwimmerArcs, propagator_for
from kalman.mintime.propagators.asinh_cos_series import TAIL, asinh_cos_series, evaluate_series
from kalman.mintime.propagators.jeffery_arcs import asinh_cos_integral
from kalman.mintime.propagators.jeffery_kernels import compiled_chains
from kalman.mintime.propagators.propagation import Propagator
from kalman.systems.faxen import E, u
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import TIME

pytest.importorskip("numba")

#: a sphere (elementwise formulas), the Figure 3 reference shape r = 1.5, a slender rod
SHAPES = (0.0, 5 / 13, 0.9)


def _shape_a(r: float) -> float:
    E = (r * r - 1) / (r * r + 1)
    return math.sqrt(2 * E / (1 - E))


def _batch(seed: int, B: int = 31, N: int = 4):
    """Random starts, controls in {-1, 0, 1}, durations, lengths 1..N (empty arcs after)."""
    rng = np.random.default_rng(seed)
    z0 = rng.uniform(-2.0, 2.0, (B, 3))
    U = rng.choice([-1.0, 0.0, 1.0], (B, N))
    tau = rng.uniform(0.0, 1.5, (B, N))
    L = rng.integers(1, N + 1, B)
    tau[np.arange(N)[None, :] >= L[:, None]] = 0.0
    return z0, U, tau, L, rng.standard_normal((B, 3))


def _propagator(E_value: float) -> ShearSwimmerArcs:
    prop = propagator_for(swimmer_in_shear(), {"E": E_value})
    assert isinstance(prop, ShearSwimmerArcs) and prop._kernel() is not None
    return prop


def _close(a: np.ndarray, b: np.ndarray, rtol: float = 1e-13) -> bool:
    return bool(np.all(np.abs(a - b) <= rtol * (1 + np.abs(b))))


@pytest.mark.parametrize("E_value", SHAPES)
def test_compiled_terminal_chain_matches_numpy(E_value: float) -> None:
    """The compiled z(T), dz(T)/dz(0) and dz(T)/dtau equal the NumPy chain's to 1e-13."""
    prop = _propagator(E_value)
    z0, U, tau, L, _ = _batch(1)
    compiled = prop.terminal_sensitivity(z0, U, U == 0, tau, L)
    numpy_path = Propagator.terminal_sensitivity(prop, z0, U, U == 0, tau, L)
    for a, b in zip(compiled, numpy_path):
        assert _close(a, b)
    moved = prop.terminal_sensitivity(z0, U, U == 0, tau * 1.001, L)
    assert not _close(moved[2], numpy_path[2], 1e-6)


@pytest.mark.parametrize("E_value", SHAPES)
def test_compiled_boundary_chain_matches_numpy(E_value: float) -> None:
    """The compiled (z, p) at every boundary and d(z, p)/d(p(0), tau) equal NumPy's to 1e-13."""
    prop = _propagator(E_value)
    z0, U, tau, L, p0 = _batch(2)
    compiled = prop.boundary_sensitivity(z0, p0, U, U == 0, tau, L)
    numpy_path = Propagator.boundary_sensitivity(prop, z0, p0, U, U == 0, tau, L)
    for a, b in zip(compiled, numpy_path):
        assert a.shape == b.shape
        assert _close(a, b)
    flipped = prop.boundary_sensitivity(z0, -p0, U, U == 0, tau, L)
    assert not _close(flipped[2], numpy_path[2], 1e-6)


def test_a_member_does_not_depend_on_its_batch() -> None:
    """Each member's compiled numbers are bit-identical alone and inside a batch."""
    prop = _propagator(5 / 13)
    z0, U, tau, L, p0 = _batch(3)
    together = prop.boundary_sensitivity(z0, p0, U, U == 0, tau, L)
    for b in (0, 7, 30):
        alone = prop.boundary_sensitivity(
            z0[b : b + 1],
            p0[b : b + 1],
            U[b : b + 1],
            U[b : b + 1] == 0,
            tau[b : b + 1],
            L[b : b + 1],
        )
        for x, y in zip(alone, together):
            assert np.array_equal(x[0], y[b])


@pytest.mark.parametrize("r", [1.01, 1.5, 3.0, 10.0])
def test_series_of_G_is_within_its_bound(r: float) -> None:
    """The fitted series' truncation bound is below 1e-16 and it matches the panel on [-4pi, 4pi]."""
    a = _shape_a(r)
    series = asinh_cos_series(a)
    assert series is not None
    assert series.tail <= TAIL < 1e-16
    phases = np.random.default_rng(4).uniform(-4 * np.pi, 4 * np.pi, 4001)
    scale = float(asinh_cos_integral(np.array([np.pi / 2]), a)[0])
    gap = np.max(np.abs(evaluate_series(series, phases) - asinh_cos_integral(phases, a)))
    assert gap <= 1e-14 * scale


def test_series_of_G_against_30_digits() -> None:
    """At r = 1.5 the series is within 1e-15 (relative to max |G|) of mpmath at 30 digits."""
    a = _shape_a(1.5)
    series = asinh_cos_series(a)
    phases = np.linspace(-3.0, 3.0, 13)
    with mpmath.workdps(30):
        exact = [
            float(mpmath.quad(lambda s: mpmath.asinh(a * mpmath.cos(s)), [0, p])) for p in phases
        ]
    scale = float(asinh_cos_integral(np.array([np.pi / 2]), a)[0])
    assert np.max(np.abs(evaluate_series(series, phases) - exact)) <= 1e-15 * scale
    wrong = type(series)(series.a, series.coefficients * (1 + 1e-9), series.tail, series.gap)
    assert np.max(np.abs(evaluate_series(wrong, phases) - exact)) > 1e-12 * scale


def test_compiled_series_equals_the_numpy_evaluation() -> None:
    """The compiled G has the bits of the same text run on arrays by NumPy."""
    series = asinh_cos_series(_shape_a(2.0))
    phases = np.random.default_rng(5).uniform(-10, 10, 500)
    compiled = np.array([compiled_chains().series_value(p, series.coefficients) for p in phases])
    assert np.array_equal(compiled, evaluate_series(series, phases))


#: the C library's functions, which numba's compiled ``sin``... call.  NumPy's own ufuncs on a
#: scalar may take another implementation (its SIMD kernels on AVX-512 machines differ in the
#: last bit), so the plain text is run with these.
LIBM = {
    "sin": math.sin, "cos": math.cos, "arctan": math.atan, "arcsinh": math.asinh,
    "arcsin": math.asin, "sqrt": math.sqrt,
}  # fmt: skip


def _plain(functions: dict) -> dict:
    """Every function of jeffery_kernels, private ones included, re-made with ``functions``."""
    namespace = {**vars(jeffery_kernels), **functions}
    for name, value in vars(jeffery_kernels).items():
        if isinstance(value, types.FunctionType) and value.__module__ == jeffery_kernels.__name__:
            namespace[name] = types.FunctionType(value.__code__, namespace, name)
    return namespace


@pytest.mark.parametrize("E_value", SHAPES)
def test_chains_as_plain_python_equal_the_compiled_bit_for_bit(E_value: float) -> None:
    """terminal_chain and boundary_chain run as plain Python (with libm) give the compiled bits."""
    prop = _propagator(E_value)
    _, constants, series = prop._kernel()
    z0, U, tau, L, p0 = _batch(10, B=6)
    W = np.ascontiguousarray(U)
    chains = compiled_chains()
    plain_text = _plain(LIBM)
    plain = plain_text["terminal_chain"](z0, W, W, tau, L, constants, series)
    for a, b in zip(plain, chains.terminal_chain(z0, W, W, tau, L, constants, series)):
        assert np.array_equal(a, b)
    plain = plain_text["boundary_chain"](z0, p0, W, W, tau, L, constants, series)
    for a, b in zip(plain, chains.boundary_chain(z0, p0, W, W, tau, L, constants, series)):
        assert np.array_equal(a, b)


# --------------------------------------------------------------------------- the one text and the CAS


def _namespace(functions: dict) -> dict:
    """The formulas of jeffery_kernels re-made with ``functions`` for NumPy's (the same code objects)."""
    namespace = {**vars(jeffery_kernels), **functions}
    for name in jeffery_kernels.__all__:
        value = getattr(jeffery_kernels, name)
        if isinstance(value, types.FunctionType):
            namespace[name] = types.FunctionType(value.__code__, namespace, name)
    return namespace


SYMPY = {
    "sin": sp.sin, "cos": sp.cos, "arctan": sp.atan, "arcsinh": sp.asinh,
    "arcsin": sp.asin, "sqrt": sp.sqrt, "floor": sp.floor,
}  # fmt: skip


def _same(printed: sp.Expr, derived: sp.Expr) -> bool:
    """Equal after expansion, with ``sqrt(1 - E^2)`` written ``sqrt(1 - E) sqrt(1 + E)`` (``|E| < 1``)."""
    split = {sp.sqrt(1 - E**2): sp.sqrt(1 - E) * sp.sqrt(1 + E)}
    return sp.expand((printed - derived).subs(split)) == 0


def test_the_kernel_text_is_the_derived_jeffery_arc() -> None:
    """Evaluated on SymPy symbols, the formulas the kernels compile are the CAS solution.

    Constants, phase, orientation, ``y`` and ``int cos theta`` are identical to
    :func:`kalman.analysis.jeffery.jeffery_solution` after expansion; ``int y``
    (the coefficient of ``s`` in ``x``) vanishes at ``tau = 0`` and has
    derivative ``y``; the sphere equals the solution's limit ``E = 0``.  A
    perturbed formula is told apart.
    """
    ns = _namespace(SYMPY)
    sol = jeffery_solution()
    x0, y0, th0 = sp.symbols("x_0 y_0 theta_0", real=True)
    s, tau, var = sp.symbols("s tau sigma", real=True)
    k, a, b, half_root = ns["jeffery_constants"](E)
    rate = -u * half_root
    for derived, printed in (
        (sol.ratio, k), (sol.asinh_scale, a), (sol.asin_scale, b), (sol.phase_rate, rate),
    ):  # fmt: skip
        assert sp.simplify(derived - printed) == 0
    phase0 = ns["jeffery_phase"](th0, sp.sin(th0), sp.cos(th0), k)
    assert sp.expand(phase0 - sol.initial_phase) == 0
    phase1 = phase0 + rate * tau
    G = lambda angle: sp.Integral(sp.asinh(a * sp.cos(var)), (var, 0, angle))
    terms = [ns["jeffery_phase_terms"](phase, a, b) for phase in (phase0, phase1)]
    end = lambda shear, G0, G1: ns["jeffery_arc_end"](
        x0, y0, phase1, *terms, shear, tau, k, a, b, rate, G0, G1
    )
    x1, y1, th1 = end(s, G(phase0), G(phase1))
    at_tau = {TIME: tau}
    assert _same(th1, sol.theta.subs(at_tau))
    assert _same(y1, sol.y.subs(at_tau))
    assert _same(x1.subs(s, 0) - x0, sol.cos_integral.subs(at_tau))
    assert not _same(th1, sol.theta.subs({TIME: 1.001 * tau}))
    y_integral = sp.diff(x1, s)
    assert sp.expand(y_integral.subs(tau, 0)) == 0
    assert sp.expand(sp.diff(y_integral, tau) - y1) == 0
    wrong = end(s, G(phase0), 1.001 * G(phase1))[0]
    assert sp.expand(sp.diff(sp.diff(wrong, s), tau) - y1) != 0
    w = sp.Symbol("w", real=True, nonzero=True)
    sphere = ns["sphere_arc_end"](x0, y0, th0, sp.sin(th0), sp.cos(th0), u, u, tau)
    limit = sol.sphere
    for printed, derived in zip(sphere[:3], (limit.x, limit.y, limit.theta)):
        assert sp.expand(printed - derived.subs(at_tau)) == 0
    shifted = ns["sphere_arc_end"](x0, y0, th0, sp.sin(th0), sp.cos(th0), w, w, tau)[0]
    assert sp.expand(shifted.subs(w, u) - limit.x.subs(at_tau) - tau) != 0


def test_the_kernel_transition_and_costate_are_derivatives_of_its_end() -> None:
    """At 30 digits, Phi's column, p_theta's Psi row and the end rates are derivatives of the text.

    The text runs on mpmath numbers (``G`` by quadrature); ``d/d theta_0`` and
    ``d/d tau`` of its end state, and ``d p_theta(tau)`` of its costate, are
    taken by mpmath's numerical differentiation.  Evidence at sample points.
    """
    functions = {
        "sin": mpmath.sin, "cos": mpmath.cos, "arctan": mpmath.atan, "arcsinh": mpmath.asinh,
        "arcsin": mpmath.asin, "sqrt": mpmath.sqrt, "floor": mpmath.floor,
    }  # fmt: skip
    ns = _namespace(functions)
    with mpmath.workdps(30):
        Ev, w, s, tau = mpmath.mpf(5) / 13, mpmath.mpf(-1), mpmath.mpf("0.7"), mpmath.mpf("1.3")
        x0, y0, px, py, pt = (mpmath.mpf(v) for v in ("0.2", "-0.4", "0.9", "-0.3", "0.5"))
        k, a, b, half_root = ns["jeffery_constants"](Ev)
        rate = -w * half_root
        G = lambda angle: mpmath.quad(lambda v: mpmath.asinh(a * mpmath.cos(v)), [0, angle])

        def end(th0, t):
            ph0 = ns["jeffery_phase"](th0, mpmath.sin(th0), mpmath.cos(th0), k)
            ph1 = ph0 + rate * t
            terms = [ns["jeffery_phase_terms"](phase, a, b) for phase in (ph0, ph1)]
            return ns["jeffery_arc_end"](x0, y0, ph1, *terms, s, t, k, a, b, rate, G(ph0), G(ph1))

        def omega(theta):
            return ns["turning_rate"](w, Ev, mpmath.cos(2 * theta))

        def p_theta(th0):
            x1, y1, th1 = end(th0, tau)
            column = ns["transition_column"](
                y0, y1, mpmath.sin(th0), mpmath.cos(th0), mpmath.sin(th1), mpmath.cos(th1),
                s, tau, omega(th0), omega(th1),
            )  # fmt: skip
            py1 = ns["costate_y_end"](px, py, s * tau)
            return ns["jeffery_costate_end"](
                px, py1, pt, mpmath.sin(th0), mpmath.cos(th0), mpmath.sin(th1),
                mpmath.cos(th1), mpmath.sin(2 * th0), mpmath.sin(2 * th1), w * Ev, s, s * tau,
                omega(th0), omega(th1), *column,
            ), column  # fmt: skip

        th0 = mpmath.mpf("0.6")
        x1, y1, th1 = end(th0, tau)
        (pt1, d_theta, _, _, d_pt), column = p_theta(th0)
        for i, entry in enumerate(column):
            assert abs(mpmath.diff(lambda v, i=i: end(v, tau)[i], th0) - entry) < 1e-20
        rates = (mpmath.cos(th1) + s * y1, mpmath.sin(th1), omega(th1))
        for i, entry in enumerate(rates):
            assert abs(mpmath.diff(lambda t, i=i: end(th0, t)[i], tau) - entry) < 1e-20
        assert abs(mpmath.diff(lambda v: p_theta(v)[0][0], th0) - d_theta) < 1e-18
        # H = p . f is constant along the arc
        H0 = px * (mpmath.cos(th0) + s * y0) + py * mpmath.sin(th0) + pt * omega(th0)
        py1 = ns["costate_y_end"](px, py, s * tau)
        H1 = px * rates[0] + py1 * rates[1] + pt1 * rates[2]
        assert abs(H1 - H0) < 1e-25
        assert abs(d_pt - omega(th0) / omega(th1)) < 1e-25
        assert abs(mpmath.diff(lambda v: end(v, tau)[0], th0) - column[1]) > 1e-3


def _iteration_state(seed: int, B: int = 40, R: int = 9, k: int = 7):
    """A random state of the batched solver: x, r, J, cost, mu, reference, progress, fixed, lower."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 1.0, (B, k))
    x[:, 3:][rng.random((B, k - 3)) < 0.3] = 0.0  # some entries on the bound
    r = rng.standard_normal((B, R))
    J = rng.standard_normal((B, R, k))
    mu = 10.0 ** rng.uniform(-8, 2, B)
    fixed = rng.random((B, k)) < 0.15
    lower = np.arange(k) >= 3
    cost = (r * r).sum(axis=1)
    progress = rng.integers(0, 3, B)
    return x, r, J, cost, mu, cost * rng.uniform(1, 3, B), progress, fixed, lower


def _reference_steps(J, r, mu, fixed):
    """The damped Gauss--Newton steps by LAPACK (an implementation independent of the loops)."""
    J = np.where(fixed[:, None, :], 0.0, J)
    A = np.einsum("bri,brj->bij", J, J)
    g = np.einsum("bri,br->bi", J, r)
    diag = np.einsum("bii->bi", A)
    damp = mu[:, None] * diag + 1e-12 * (1 + np.max(diag, axis=1, keepdims=True))
    step = -np.linalg.solve(A + damp[:, :, None] * np.eye(J.shape[2]), g[..., None])[..., 0]
    step[fixed] = 0.0
    return step


@pytest.mark.parametrize("bound_set", [False, True])
def test_compiled_proposals_match_lapack(bound_set: bool) -> None:
    """Compiled trial points equal LAPACK's steps to 1e-10; fixed entries do not move, bounds hold."""
    x, r, J, _, mu, _, _, fixed, lower = _iteration_state(6)
    idx = np.arange(0, 40, 3)
    compiled = propose(x, J, r, mu, fixed, lower, idx, bound_set)
    step = _reference_steps(J[idx], r[idx], mu[idx], fixed[idx])
    if bound_set:
        held = lower & (x[idx] <= 0.0) & (step < 0.0) & ~fixed[idx]
        rows = np.flatnonzero(held.any(axis=1))
        m = idx[rows]
        step[rows] = _reference_steps(J[m], r[m], mu[m], fixed[m] | held[rows])
    reference = x[idx] + step
    reference[:, lower] = np.maximum(reference[:, lower], 0.0)
    assert np.allclose(compiled, reference, rtol=1e-10, atol=1e-12)
    assert np.array_equal(compiled[fixed[idx]], x[idx][fixed[idx]])
    assert np.all(compiled[:, lower] >= 0.0)
    assert not np.allclose(propose(x, J, -r, mu, fixed, lower, idx, bound_set), reference)
    plain = damped_steps.PLAIN.propose(x, J, r, mu, fixed, lower, idx, bound_set)
    assert np.array_equal(plain, compiled)


def test_bound_set_changes_the_steps_at_the_bound() -> None:
    """The active set re-solves exactly the members with an entry at 0 pushed below it."""
    x, r, J, _, mu, _, _, fixed, lower = _iteration_state(7)
    idx = np.arange(40)
    clipped = propose(x, J, r, mu, fixed, lower, idx, False)
    held = propose(x, J, r, mu, fixed, lower, idx, True)
    differs = np.any(clipped != held, axis=1)
    assert differs.any() and not differs.all()
    at_bound = (x == 0.0) & lower & ~fixed
    assert np.all(at_bound[differs].any(axis=1))


def test_compiled_acceptance_and_selection_equal_plain_python() -> None:
    """Compiled accept/running update x, r, J, cost, mu, reference, progress as the plain text does."""
    state = _iteration_state(8)
    x, r, J, cost, mu, reference, progress, fixed, lower = state
    idx = np.arange(1, 40, 2)
    rng = np.random.default_rng(9)
    trial = x[idx] + 0.01
    r_new = r[idx] * rng.uniform(0.3, 1.4, (idx.size, 1))
    r_new[0, 0] = np.nan
    J_new = J[idx] * 2.0
    copies = [[a.copy() for a in (x, r, J, cost, mu, reference, progress)] for _ in range(2)]
    accept(*copies[0], idx, trial, r_new, J_new, 4)
    damped_steps.PLAIN.accept(*copies[1], idx, trial, r_new, J_new, 4)
    for a, b in zip(*copies):
        assert np.array_equal(a, b)
    cost_new = (r_new * r_new).sum(axis=1)
    taken = np.isfinite(cost_new) & (cost_new < cost[idx])
    assert 0 < taken.sum() < idx.size
    assert np.array_equal(copies[0][0][idx[taken]], trial[taken])
    assert np.array_equal(copies[0][0][idx[~taken]], x[idx[~taken]])
    assert copies[0][4][idx[0]] == 6 * mu[idx[0]]  # the nan trial was refused
    flags = [np.ones(40, dtype=bool) for _ in range(2)]
    got = running(r, mu, progress, flags[0], 7, 1.0, 5)
    want = damped_steps.PLAIN.running(r, mu, progress, flags[1], 7, 1.0, 5)
    assert np.array_equal(got, want) and np.array_equal(flags[0], flags[1])
    expected = (np.abs(r).max(axis=1) > 1.0) & (mu < 1e8) & (7 - progress <= 5)
    assert np.array_equal(got, np.flatnonzero(expected))
    assert 0 < got.size < 40


def test_numpy_fallback_solves_figure3_alike(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without numba (NumPy chains, plain-Python steps) a Figure 3 solve gives the same arcs and T to 1e-12."""
    from kalman.mintime.problem import MinTimeProblem
    from kalman.mintime.search import solve_min_time
    from kalman.mintime.solution import SearchOptions
    from kalman.simulation.trajectory import shape_parameters

    problem = MinTimeProblem(
        swimmer_in_shear(),
        u_min=-1.0,
        u_max=1.0,
        initial={"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        target={"x": 1.0, "y": 2.0},
        parameters=shape_parameters(1.5),
        periodic=("theta",),
    )
    options = SearchOptions(global_step="auto")
    compiled = solve_min_time(problem, options)
    prop = propagator_for(problem.system, problem.parameters)
    monkeypatch.setattr(prop, "compiled", False)
    monkeypatch.setattr(damped_steps, "_compiled", lambda: None)
    fallback = solve_min_time(problem, options)
    assert [a.kind for a in fallback.arcs] == [a.kind for a in compiled.arcs]
    assert abs(fallback.T - compiled.T) <= 1e-12
    assert fallback.certificate.passed and compiled.certificate.passed
    assert fallback.coverage.attempts == compiled.coverage.attempts
