"""The compiled field of integrated arcs gives the bits of the vectorised NumPy code."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from kalman.codegen.hamiltonian import hamiltonian_numerics
from kalman.codegen.kernels import numba_available
from kalman.codegen.modules import numpy_function, scalar_statements
from kalman.mintime.examples import cross_current_log, zermelo_ramp
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs, _kernel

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
def test_compiled_arcs_match_the_numpy_arcs_bit_for_bit(make, part):
    """Bang and singular members (state feedback and costate form), with their transition
    matrices, some of them abandoned (their singular control leaves the band): the same bits."""
    problem = make()
    system = problem.system
    assert _kernel(system, part) is not None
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
        ws, Psis, fields = prop._integrate(w0, control, singular, tau, np.array([0.5, 1.0]), part)
        runs.append((ws, Psis, *fields(ws[-1])))
    assert prop._kernels == {0: None, 1: None}
    for compiled, numpy in zip(*runs, strict=True):
        assert np.array_equal(compiled, numpy, equal_nan=True)
