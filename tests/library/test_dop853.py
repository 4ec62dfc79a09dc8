"""The compiled DOP853 of the integrated arcs: exact solutions, dense output, lost elements."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kalman.codegen.kernels import numba_available
from kalman.mintime.propagators import dop853

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")


def _linear_kernel(W, U, S, P, F, DF, US, jac):
    """``w' = -P[0] w + u`` on every component; the "singular control" is ``P[1] w[0]``."""
    m = W.shape[1]
    US[0] = P[1] * W[0, 0] if S[0] else np.nan
    for i in range(m):
        F[0, i] = -P[0] * W[0, i] + U[0]
        if jac:
            for j in range(m):
                DF[0, i, j] = -P[0] if i == j else 0.0


@pytest.fixture(scope="module")
def compiled():
    import numba

    integrate, signature = dop853.compiled_integrator()
    return integrate, numba.njit(signature)(_linear_kernel)


def _run(integrate, kernel, w0, u, tau, s, singular=None, band=(-np.inf, np.inf), P=(0.7, 0.0)):
    B = len(w0)
    singular = np.zeros(B, dtype=bool) if singular is None else singular
    return dop853.integrator_call(
        integrate, kernel, np.asarray(w0, dtype=float), np.asarray(u, dtype=float), singular,
        np.array(P, dtype=float), np.asarray(tau, dtype=float), np.asarray(s, dtype=float),
        True, 1e-12, singular, band,
    )  # fmt: skip


def test_exact_solution_and_transition_matrix_at_dense_samples(compiled):
    """``w(s) = (w0 - u/a) exp(-a tau s) + u/a`` and ``Psi = exp(-a tau s) I`` at samples
    inside the steps (the interpolant of order 7), at ``s = 0`` and at the end."""
    s = np.array([0.0, 0.13, 0.5, 0.77, 1.0])
    w0 = np.array([[1.0, 2.0], [0.5, -1.0], [3.0, 0.0]])
    u, tau = np.array([0.0, 1.0, -1.0]), np.array([1.0, 2.0, 5.0])
    ws, Psis = _run(*compiled, w0, u, tau, s)
    a = 0.7
    for b in range(3):
        decay = np.exp(-a * tau[b] * s)
        exact = (w0[b] - u[b] / a) * decay[:, None] + u[b] / a
        assert np.max(np.abs(ws[:, b] - exact)) < 1e-10
        assert np.max(np.abs(Psis[:, b] - decay[:, None, None] * np.eye(2))) < 1e-10
    assert np.array_equal(ws[0], w0)


def test_each_element_takes_its_own_steps(compiled):
    """An element's result is the same bits alone as in a batch with others."""
    s = np.array([0.4, 1.0])
    w0 = np.array([[1.0, 2.0], [50.0, -30.0]])
    ws, Psis = _run(*compiled, w0, [0.0, 1.0], [1.0, 9.0], s)
    for b in range(2):
        alone, alone_Psi = _run(*compiled, w0[b : b + 1], [[0.0, 1.0][b]], [[1.0, 9.0][b]], s)
        assert np.array_equal(alone[:, 0], ws[:, b])
        assert np.array_equal(alone_Psi[:, 0], Psis[:, b])


def test_an_element_leaving_the_band_is_lost_alone(compiled):
    """The watched control ``P[1] w[0]`` leaves ``[-1, 1]`` on the second element only:
    it is ``nan`` at every sample, the first is integrated as if alone."""
    s = np.array([0.5, 1.0])
    w0 = np.array([[0.5, 0.0], [0.9, 0.0]])
    singular = np.array([True, True])
    # u = 1 pushes w[0] towards 1/0.7 > 1: the second element crosses 1, the first does not
    ws, _ = _run(*compiled, w0, [1.0, 1.0], [0.3, 3.0], s, singular, (-1.0, 1.0), (0.7, 1.0))
    assert np.all(np.isnan(ws[:, 1]))
    alone, _ = _run(*compiled, w0[:1], [1.0], [0.3], s, singular[:1], (-1.0, 1.0), (0.7, 1.0))
    assert np.all(np.isfinite(ws[:, 0])) and np.array_equal(alone[:, 0], ws[:, 0])


def test_agrees_with_scipy_dop853_on_a_nonlinear_field(compiled):
    """The pendulum ``(x, v)' = (v, -sin x)``: the same method as SciPy's, to the tolerance."""
    import numba

    integrate, signature = dop853.compiled_integrator()

    def pendulum(W, U, S, P, F, DF, US, jac):
        US[0] = np.nan
        F[0, 0] = W[0, 1]
        F[0, 1] = -np.sin(W[0, 0]) + U[0]
        if jac:
            DF[0, 0, 0], DF[0, 0, 1] = 0.0, 1.0
            DF[0, 1, 0], DF[0, 1, 1] = -np.cos(W[0, 0]), 0.0

    kernel = numba.njit(signature)(pendulum)
    s = np.linspace(0.0, 1.0, 7)
    ws, _ = _run(integrate, kernel, [[2.5, 0.0]], [0.3], [6.0], s)
    ref = solve_ivp(
        lambda t, z: [6.0 * z[1], 6.0 * (-np.sin(z[0]) + 0.3)], (0, 1), [2.5, 0.0],
        method="DOP853", rtol=1e-13, atol=1e-13, t_eval=s,
    )  # fmt: skip
    assert np.max(np.abs(ws[:, 0] - ref.y.T)) < 1e-9


def test_the_text_is_plain_python_with_the_same_bits(compiled):
    """:func:`dop853.integrate` run by the interpreter on the plain kernel: the compiled bits."""
    s = np.array([0.3, 1.0])
    w0 = np.array([[1.0, 2.0]])
    ws, Psis = _run(*compiled, w0, [1.0], [2.0], s)
    A, E3, E5, D = dop853.coefficients()
    out = np.empty((2, 1, 6))
    dop853.integrate(
        _linear_kernel, w0, np.array([1.0]), np.zeros(1, dtype=bool), np.array([0.7, 0.0]),
        np.array([2.0]), s, out, True, 1e-12, 1e-12, np.zeros(1, dtype=bool), -np.inf, np.inf,
        A, E3, E5, D, dop853.MAX_STEPS,
    )  # fmt: skip
    assert np.array_equal(out[:, :, :2], ws)
    assert np.array_equal(out[:, :, 2:].reshape(2, 1, 2, 2), Psis)


def test_an_arc_of_no_duration_is_its_start(compiled):
    """``tau = 0`` (the padding of a shorter sequence): the start and ``Psi = I`` at every
    sample, as the steps leave them; lost where its singular control is outside the band."""
    s = np.array([0.0, 0.5, 1.0])
    w0 = np.array([[1.5, -2.0], [0.9, 0.0], [0.2, 0.0]])
    singular = np.array([False, True, True])
    ws, Psis = _run(*compiled, w0, [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], s, singular, (-0.5, 0.5),
                    (0.7, 1.0))  # fmt: skip
    for b in (0, 2):
        assert np.array_equal(ws[:, b], np.broadcast_to(w0[b], (3, 2)))
        assert np.array_equal(Psis[:, b], np.broadcast_to(np.eye(2), (3, 2, 2)))
    assert np.all(np.isnan(ws[:, 1])) and np.all(np.isnan(Psis[:, 1]))  # u_s = 0.9 > 0.5
    # a tiny duration takes steps and ends within rounding of the start
    near, _ = _run(*compiled, w0[:1], [1.0], [1e-300], s)
    assert np.array_equal(near[-1, 0], w0[0])


def test_a_bound_kernel_gives_the_dispatchers_bits(compiled):
    """The kernel handed over by its address (``bound_kernel``) gives the bits of the dispatcher."""
    import numba

    integrate, _ = compiled
    _, signature = dop853.compiled_integrator()
    kernel = numba.njit(_linear_kernel)
    bound = dop853.bound_kernel(kernel, signature)
    assert bound is not kernel
    s = np.array([0.3, 1.0])
    w0 = np.array([[1.0, 2.0], [0.5, -1.0]])
    runs = [_run(integrate, k, w0, [1.0, -1.0], [0.7, 2.0], s) for k in (kernel, bound)]
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])


def test_an_infinite_singular_control_is_lost_without_a_band(compiled):
    """With no band (``(-inf, inf)``) a watched singular control that is infinite loses its
    element, as a ``nan`` one does; the finite one is integrated."""
    s = np.array([1.0])
    w0 = np.array([[0.5, 0.0], [0.5, 0.0]])
    singular = np.array([True, True])
    ws, _ = _run(*compiled, w0, [0.0, 0.0], [0.3, 0.3], s, singular, (-np.inf, np.inf),
                 (0.7, 1.0))  # fmt: skip
    assert np.all(np.isfinite(ws[:, 0]))
    lost, _ = _run(*compiled, w0[:1], [0.0], [0.3], s, singular[:1], (-np.inf, np.inf),
                   (0.7, np.inf))  # fmt: skip
    assert np.all(np.isnan(lost))
