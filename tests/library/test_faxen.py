"""Faxén laws: exact symbolic integrals against direct numerical quadrature, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from kalman import Flow, faxen_velocities, swimmer_in_shear
from kalman.errors import FlowError
from kalman.systems.canonical import is_zero
from kalman.systems.faxen import E, e, theta, u, x, y, z
from kalman.systems.models import BUILTIN_FLOWS

SPACE = (x, y, z)


def _numeric_faxen(flow: Flow, ecc: float, centre, angle: float, amplitude: float):
    """Faxén integrals by quadrature, with derivatives of the flow by central differences."""
    v = sp.lambdify((x, y, z, u), list(flow.velocity), "numpy")
    field = lambda p: np.array(v(*p, amplitude), dtype=float)  # noqa: E731
    h = 1e-3

    def grad(p):
        return np.array(
            [
                (field(p + h * np.eye(3)[j]) - field(p - h * np.eye(3)[j])) / (2 * h)
                for j in range(3)
            ]
        ).T  # G[i, j] = d v_i / d x_j

    def lap(fun, p):
        return sum(
            (fun(p + h * np.eye(3)[j]) - 2 * fun(p) + fun(p - h * np.eye(3)[j])) / h**2
            for j in range(3)
        )

    d = np.array([np.cos(angle), np.sin(angle), 0.0])
    xc = np.array([centre[0], centre[1], 0.0])

    def strain_term(p):
        G = grad(p)
        S = (G + G.T) / 2
        return np.cross(d, S @ d)

    def curl(p):
        G = grad(p)
        return np.array([G[2, 1] - G[1, 2], G[0, 2] - G[2, 0], G[1, 0] - G[0, 1]])

    def comp(fun, i):
        return lambda s: fun(s)[i]

    U_int = lambda s: (
        field(xc + s * d) + (ecc**2 - s**2) * (1 - ecc**2) / (4 * ecc**2) * lap(field, xc + s * d)
    )  # noqa: E731
    W1 = lambda s: (ecc**2 - s**2) * curl(xc + s * d)  # noqa: E731
    W2 = lambda s: (
        (ecc**2 - s**2)
        * (  # noqa: E731
            strain_term(xc + s * d)
            + (ecc**2 - s**2) * (1 - ecc**2) / (8 * ecc**2) * lap(strain_term, xc + s * d)
        )
    )
    U = np.array([quad(comp(U_int, i), -ecc, ecc)[0] for i in range(3)]) / (2 * ecc)
    w = np.array([quad(comp(W1, i), -ecc, ecc)[0] for i in range(3)]) * 3 / (8 * ecc**3)
    w += (
        np.array([quad(comp(W2, i), -ecc, ecc)[0] for i in range(3)]) * 3 / (4 * ecc * (2 - ecc**2))
    )
    return U, w


@settings(max_examples=6, deadline=None)
@given(
    name=st.sampled_from(sorted(BUILTIN_FLOWS)),
    r=st.floats(1.05, 6.0),
    cx=st.floats(-1.5, 1.5),
    cy=st.floats(-1.5, 1.5),
    angle=st.floats(-3.1, 3.1),
    amplitude=st.floats(-2.0, 2.0),
)
def test_faxen_equals_quadrature(name, r, cx, cy, angle, amplitude):
    """The symbolic Faxén velocities equal quadrature of the integrals for every built-in flow."""
    flow = BUILTIN_FLOWS[name]()
    ecc = float(np.sqrt(1 - 1 / r**2))
    U_num, w_num = _numeric_faxen(flow, ecc, (cx, cy), angle, amplitude)
    vel = faxen_velocities(flow)
    point = {e: ecc, x: cx, y: cy, theta: angle, u: amplitude}
    U_sym = np.array([float(c.subs(point)) for c in vel.U])
    w_sym = np.array([float(c.subs(point)) for c in vel.omega])
    np.testing.assert_allclose(U_sym, U_num, atol=1e-5)
    np.testing.assert_allclose(w_sym, w_num, atol=1e-5)


def test_quadrature_detects_a_wrong_rotation_rate():
    """The quadrature comparison fails when the Jeffery term has the wrong sign."""
    flow = BUILTIN_FLOWS["shear"]()
    ecc = float(np.sqrt(1 - 1 / 2.0**2))
    _, w_num = _numeric_faxen(flow, ecc, (0.3, 0.4), 0.7, 1.0)
    wrong = (sp.Rational(1, 2) * u * (-E * sp.cos(2 * theta) - 1)).subs(E, e**2 / (2 - e**2))
    assert abs(float(wrong.subs({e: ecc, theta: 0.7, u: 1.0})) - w_num[2]) > 1e-2


def test_shear_gives_eq_motion_exactly():
    """Faxén laws in shear flow give eq. (2) with E = e^2/(2 - e^2), proved by the CAS."""
    system = swimmer_in_shear()
    expected = [sp.cos(theta) + u * y, sp.sin(theta), u * (-1 + E * sp.cos(2 * theta)) / 2]
    assert all(is_zero(a - b) for a, b in zip(system.field, expected))
    wrong = u * (-1 - E * sp.cos(2 * theta)) / 2
    assert not is_zero(system.field[2] - wrong)


def test_poiseuille_laplacian_terms_matter():
    """In Poiseuille flow the Laplacian terms change U_x, so dropping them is detectable."""
    vel = faxen_velocities(BUILTIN_FLOWS["poiseuille"]())
    naive = sp.integrate(
        sp.expand(u * (1 - (y + sp.Symbol("xi") * sp.sin(theta)) ** 2)), (sp.Symbol("xi"), -e, e)
    ) / (2 * e)
    assert not is_zero(vel.U[0] - naive)


@pytest.mark.parametrize(
    ("velocity", "message"),
    [
        ([sp.sin(y) * u, 0, 0], "not polynomial"),
        ([u * y, 0, u], "not planar"),
        ([u * y * z, 0, 0], "not planar"),
        ([0, 0, 0], "empty"),
        ([u * y, 0], "three components"),
        ([sp.Symbol("k") * y, 0, 0], "undeclared symbols"),
    ],
)
def test_bad_flows_raise(velocity, message):
    """Non-polynomial, non-planar, empty or malformed flows raise FlowError naming the rule."""
    with pytest.raises(FlowError, match=message):
        Flow("bad", velocity)
