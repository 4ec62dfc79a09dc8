"""The compiled field of integrated arcs gives the bits of the vectorised NumPy code."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from kalman.codegen.hamiltonian import hamiltonian_numerics
from kalman.codegen.kernels import numba_available
from kalman.codegen.modules import numpy_function, scalar_statements
from kalman.mintime.examples import cross_current_log, zermelo_ramp
from kalman.mintime.propagators.arc_fields import arc_expressions, field_kernel, kernel_source
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs

x, y, theta, u, c = sp.symbols("x y theta u c", real=True)


def test_scalar_statements_compute_the_vectorised_entries():
    """The statements, run on scalars, give every entry of numpy_function's array."""
    expr = sp.Matrix([sp.cos(theta), sp.sin(theta) + c * x, u, 0, -c * y * x, x**3 / (1 + y**2)])
    args = [x, y, theta, u, c]
    names, lines = scalar_statements(expr, args, lambda k: f"out[{k}]")
    assert [names[s] for s in args] == ["x", "y", "theta", "u", "c"]
    point = {"x": 0.3, "y": -1.7, "theta": 2.1, "u": 1.0, "c": 0.5}
    scope = {"np": np, "out": [None] * 6, **point}
    for line in lines:
        exec(line, scope)  # noqa: S102 - printed by kalman in this test
    vectorised = numpy_function(expr, args)(*(np.array([v]) for v in point.values()))
    assert [float(v) for v in scope["out"]] == [float(v) for v in vectorised[:, 0, 0]]
    assert "out[3] = 0.0" in lines


@pytest.mark.skipif(not numba_available(), reason="numba is not installed")
@pytest.mark.parametrize("make", [zermelo_ramp, cross_current_log], ids=["feedback", "costate"])
@pytest.mark.parametrize("part", [0, 1])
def test_compiled_arcs_match_the_numpy_arcs(make, part):
    """Bang and singular members (state feedback and costate form), with their transition
    matrices (an element whose singular control leaves the band is abandoned).

    The compiled field gives the NumPy code's bits wherever both evaluate it; the compiled
    DOP853 (each element on its own steps) and SciPy's (the batch on shared steps) lose the
    same elements and agree on the others to the integration tolerance."""
    problem = make()
    system = problem.system
    assert field_kernel(system, part) is not None
    numerics = hamiltonian_numerics(system, problem.parameters)
    prop = IntegratedArcs(system, problem.parameters, numerics, (problem.u_min, problem.u_max))
    n = system.dimension
    m = 2 * n if part == 0 else n
    rng = np.random.default_rng(3)
    B = 24
    w0 = rng.normal(size=(B, m))
    singular = rng.random(B) < 0.5
    control = np.where(singular, 0.0, rng.choice([-1.0, 1.0], B))
    tau = rng.uniform(0.1, 0.6, B)
    runs = []
    for kernels in ({}, {0: None, 1: None}):  # compiled, then the NumPy code
        prop._kernels = dict(kernels)
        runs.append(prop._integrate(w0, control, singular, tau, np.array([0.5, 1.0]), part))
    assert prop._kernels == {0: None, 1: None}
    (ws, Psis, compiled_fields), (ws_np, Psis_np, numpy_fields) = runs
    lost = np.isnan(ws[-1]).any(axis=1)
    assert np.array_equal(lost, np.isnan(ws_np[-1]).any(axis=1))
    assert not lost.all()
    kept = ~lost
    assert np.allclose(ws[:, kept], ws_np[:, kept], rtol=1e-9, atol=1e-9)
    assert np.allclose(Psis[:, kept], Psis_np[:, kept], rtol=1e-8, atol=1e-8)
    # the fields at the same points (the compiled DOP853's ends): the same bits
    for compiled, numpy in zip(compiled_fields(ws[-1]), numpy_fields(ws[-1]), strict=True):
        assert np.array_equal(compiled[kept], numpy[kept], equal_nan=True)


@pytest.mark.skipif(not numba_available(), reason="numba is not installed")
def test_a_kernel_compiles_in_memory_without_a_cache_folder(monkeypatch, tmp_path):
    """With every cache folder off (``KALMAN_CACHE_DIR=""``, no ``NUMBA_CACHE_DIR``) the field
    is compiled in memory, with the names the cached module imports, and gives the bits of
    the kernel loaded from its generated module on disk."""
    from kalman.codegen import kernels

    problem = zermelo_ramp()
    e = arc_expressions(problem.system)
    source = kernel_source(e, 0)
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))
    cached = kernels._cached_numba_kernel(source)  # from the module written to tmp_path
    assert cached is not None and kernels.kernel_folder() == tmp_path / "kernels"
    monkeypatch.setenv("KALMAN_CACHE_DIR", "")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    assert kernels.kernel_folder() is None
    in_memory = kernels.step_kernel.__wrapped__(source, "numba")
    assert in_memory is not cached
    m = len(e.parts[0][0])
    W = np.random.default_rng(5).normal(size=(4, m))
    P = np.array([float(v) for v in problem.parameter_tuple])
    runs = []
    for kernel in (in_memory, cached):
        F, DF, US = np.empty((4, m)), np.empty((4, m, m)), np.empty(4)
        kernel(W, np.array([1.0, -1.0, 1.0, -1.0]), np.zeros(4, bool), P, F, DF, US, True)
        runs.append((F, DF))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


@pytest.mark.parametrize("make", [zermelo_ramp, cross_current_log], ids=["feedback", "costate"])
@pytest.mark.parametrize("part", [0, 1])
def test_the_kernel_allocates_no_array_per_call(make, part):
    """The kernel runs at every stage of every step: its intermediates are scalar locals."""
    source = kernel_source(arc_expressions(make().system), part)
    assert "np.empty" not in source and "np.zeros" not in source and " for _i" not in source
