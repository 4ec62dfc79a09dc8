"""Tests of the compiled closed-form chains, the Chebyshev series of ``G`` and the solver loops.

The compiled paths (:mod:`kalman.mintime.propagators.jeffery_kernels`,
:mod:`kalman.mintime.damped_steps`) must agree with the NumPy paths they
replace to rounding, and a member's numbers must not depend on its batch.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest

from kalman.mintime.damped_steps import (
    accept,
    accept_numpy,
    propose,
    propose_numpy,
    running,
    running_numpy,
)
from kalman.mintime.propagators.arcs import ShearSwimmerArcs, propagator_for
from kalman.mintime.propagators.asinh_cos_series import TAIL, asinh_cos_series, evaluate_series
from kalman.mintime.propagators.jeffery_arcs import asinh_cos_integral
from kalman.mintime.propagators.propagation import Propagator
from kalman.systems.models import swimmer_in_shear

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
    """The compiled G agrees with the NumPy Clenshaw evaluation to 2 ulps of max |G|."""
    from kalman.mintime.propagators.jeffery_kernels import series_value

    series = asinh_cos_series(_shape_a(2.0))
    phases = np.random.default_rng(5).uniform(-10, 10, 500)
    compiled = np.array([series_value(p, series.coefficients) for p in phases])
    reference = evaluate_series(series, phases)
    assert np.max(np.abs(compiled - reference)) <= 4.5e-16 * np.max(np.abs(reference))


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


@pytest.mark.parametrize("bound_set", [False, True])
def test_compiled_proposals_match_numpy(bound_set: bool) -> None:
    """Compiled trial points equal NumPy's to 1e-10; fixed entries do not move, bounds hold."""
    x, r, J, _, mu, _, _, fixed, lower = _iteration_state(6)
    idx = np.arange(0, 40, 3)
    compiled = propose(x, J, r, mu, fixed, lower, idx, bound_set)
    reference = propose_numpy(x, J, r, mu, fixed, lower, idx, bound_set)
    assert np.allclose(compiled, reference, rtol=1e-10, atol=1e-12)
    assert np.array_equal(compiled[fixed[idx]], x[idx][fixed[idx]])
    assert np.all(compiled[:, lower] >= 0.0)
    assert not np.allclose(propose(x, J, -r, mu, fixed, lower, idx, bound_set), reference)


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


def test_compiled_acceptance_and_selection_match_numpy() -> None:
    """Compiled accept/running update x, r, J, cost, mu, reference, progress as NumPy does."""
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
    accept_numpy(*copies[1], idx, trial, r_new, J_new, 4)
    for a, b in zip(*copies):
        assert np.allclose(a, b, rtol=1e-14, atol=0.0)
    assert not np.array_equal(copies[0][0], x)  # some trials were taken
    assert copies[0][4][idx[0]] == 6 * mu[idx[0]]  # the nan trial was refused
    flags = [np.ones(40, dtype=bool) for _ in range(2)]
    got = running(r, mu, progress, flags[0], 7, 1.0, 5)
    want = running_numpy(r, mu, progress, flags[1], 7, 1.0, 5)
    assert np.array_equal(got, want) and np.array_equal(flags[0], flags[1])
    assert 0 < got.size < 40


def test_numpy_fallback_solves_figure3_alike(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without numba (NumPy chains and steps) a Figure 3 solve gives the same arcs and T to 1e-12."""
    from kalman.mintime import damped_steps as steps_module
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
    monkeypatch.setattr(steps_module, "_compiled", lambda: None)
    fallback = solve_min_time(problem, options)
    assert [a.kind for a in fallback.arcs] == [a.kind for a in compiled.arcs]
    assert abs(fallback.T - compiled.T) <= 1e-12
    assert fallback.certificate.passed and compiled.certificate.passed
    assert fallback.coverage.attempts == compiled.coverage.attempts
