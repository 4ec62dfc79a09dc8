"""Closed-form arcs of the fields recognised by :func:`kalman.analysis.orientation.shear_arc_structure`, on NumPy arrays.

On an arc of constant control such a field reads ``dtheta/dt = w (epsilon cos
2theta - 1)/2``, ``dy/dt = sin theta``, ``dx/dt = cos theta + s y`` with the
per-arc numbers ``w = w(u)`` (turning), ``s = s(u)`` (shear) and the shape
``epsilon`` derived from the model.  The symbolic solution is that of
:func:`kalman.analysis.jeffery.jeffery_solution` (the normal form ``w = s = u``,
``epsilon = E``), with ``u y`` in ``dx/dt`` read as ``s y``; this module is its
vectorised propagation, with the transition matrix of the variational equation
and the costate of the minimum-time problem (:func:`jeffery_costate`) in closed
form.

The formulas themselves are written once, elementwise, in
:mod:`kalman.mintime.propagators.jeffery_kernels`, which also compiles them with
numba into the chains the minimum-time search runs on small batches; this module
calls them on arrays.  It serves the certificate (with an evaluation of ``G``
independent of the search's), the sampled trajectories and interpreters without
numba.  Along a chain the trigonometric values of ``theta`` are passed from the
end of one arc to the start of the next, and validation is left to trusted
callers.

``int_0^t y ds`` needs ``G(phi) = int_0^phi asinh(a cos s) ds``, for which SymPy
finds no closed form; it is evaluated by Gauss--Legendre quadrature of the
analytic integrand: ``G`` is odd and ``G(phi + pi) = -G(phi)``, so every value
reduces to one panel ``|phi| <= pi/2`` whose node count is chosen from the
distance of the integrand's complex singularities to the real axis, for an
error below ``1e-17`` (machine precision).

Where ``s = w`` (as in the normal form) every formula performs exactly the
floating-point operations of the normal form: ``s/w`` is then exactly 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import NamedTuple

import numpy as np

from kalman.errors import ParameterError
from kalman.mintime.propagators.jeffery_kernels import (
    costate_rate,
    costate_y_end,
    jeffery_arc_end,
    jeffery_constants,
    jeffery_costate_end,
    jeffery_phase,
    jeffery_phase_terms,
    sphere_arc_end,
    straight_arc_end,
    straight_costate_end,
    straight_transition_column,
    transition_column,
    turning_rate,
)

__all__ = ["JefferyArc", "angular_rate", "jeffery_arc", "jeffery_costate", "jeffery_states"]

#: target error of the Gauss--Legendre panel for ``G(phi)`` (below float64 resolution)
QUADRATURE_ERROR = 1e-17


def _shape(E_value: float) -> float:
    value = float(E_value)
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        raise ParameterError(f"E: must satisfy 0 <= E < 1 (a prolate spheroid), got {E_value!r}")
    return value


@cache
def _gauss_legendre(a: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes in ``[0, 1]`` and weights for ``int_0^phi asinh(a cos s) ds``, ``|phi| <= pi/2``.

    The integrand is analytic except where ``1 + a^2 cos^2 s = 0``, nearest at
    ``s = pi/2 +- i asinh(1/a)``; for the panel ``[0, pi/2]`` mapped to
    ``[-1, 1]`` that point has Bernstein-ellipse parameter ``rho`` and the
    ``n``-point rule errs by about ``rho^(-2n)``.
    """
    d = math.asinh(1.0 / a) if a > 0 else math.inf
    if math.isinf(d):
        n = 8
    else:
        z = complex(1.0, d / (math.pi / 4))
        w = np.sqrt(z * z - 1)
        rho = max(abs(z + w), abs(z - w))
        n = int(math.ceil(-math.log(QUADRATURE_ERROR) / (2 * math.log(rho)))) + 2
        n = min(max(n, 8), 400)
    nodes, weights = np.polynomial.legendre.leggauss(n)
    return (nodes + 1) / 2, weights / 2


def asinh_cos_integral(phase: np.ndarray, a: float) -> np.ndarray:
    """``G(phi) = int_0^phi asinh(a cos s) ds`` by one Gauss--Legendre panel after reduction.

    ``G`` is odd with ``G(phi + pi) = -G(phi)``, so ``G(phi_r + j pi) = (-1)^j G(phi_r)``
    with ``|phi_r| <= pi/2``.
    """
    j = np.round(phase / np.pi)
    reduced = phase - j * np.pi
    sign = np.where(np.mod(j, 2) == 0, 1.0, -1.0)
    nodes, weights = _gauss_legendre(a)
    values = np.arcsinh(a * np.cos(reduced[..., None] * nodes))
    return sign * reduced * (values @ weights)


def _shear_of(turning: np.ndarray, shear: np.ndarray | None) -> np.ndarray:
    """The per-arc shear ``s`` (``turning`` itself by default); ``s = 0`` wherever ``w = 0``."""
    if shear is None:
        return turning
    out = np.asarray(shear, dtype=float)
    if np.any(
        (np.broadcast_to(turning, np.broadcast_shapes(turning.shape, out.shape)) == 0) & (out != 0)
    ):
        raise ParameterError("shear: must vanish on straight arcs (where the turning rate is 0)")
    return out


def jeffery_states(
    state0: np.ndarray,
    control: np.ndarray,
    times: np.ndarray,
    E_value: float,
    shear: np.ndarray | None = None,
) -> np.ndarray:
    """States at ``times`` under a constant control, in closed form (see the module docstring).

    Parameters
    ----------
    state0 : array_like, shape ``(..., 3)``
        ``(x, y, theta)`` at time 0.
    control : array_like, shape ``(...)``
        The turning ``w`` of each arc (the control ``u`` of the normal form);
        ``w = 0`` gives the straight (singular) arc.
    times : array_like, shape ``(..., m)`` or broadcastable
        Times since the start of the arc (any sign).
    E_value : float
        The shape ``epsilon``, ``0 <= epsilon < 1``.
    shear : array_like, shape ``(...)``, optional
        The shear ``s`` of each arc; default ``w`` (the normal form).

    Returns
    -------
    numpy.ndarray, shape ``(..., m, 3)``
    """
    Ev = _shape(E_value)
    z0 = np.asarray(state0, dtype=float)
    turning = np.asarray(control, dtype=float)
    uu = turning[..., None]
    ss = _shear_of(turning, shear)[..., None]
    tt = np.asarray(times, dtype=float)
    x_0, y_0, th_0 = (z0[..., i, None] for i in range(3))
    s_0, c_0 = np.sin(th_0), np.cos(th_0)
    straight = uu == 0
    w = np.where(straight, 1.0, uu)
    sw = np.where(straight, 1.0, ss)
    if Ev == 0.0:
        x_t, y_t, th = sphere_arc_end(x_0, y_0, th_0, s_0, c_0, w, sw, tt)[:3]
    else:
        k_, a, b, half_root = jeffery_constants(Ev)
        rate = -w * half_root
        ph0 = jeffery_phase(th_0, s_0, c_0, k_)
        ph = ph0 + rate * tt
        start, end = jeffery_phase_terms(ph0, a, b), jeffery_phase_terms(ph, a, b)
        G0 = asinh_cos_integral(ph0 + 0 * ph, a)
        G1 = asinh_cos_integral(ph, a)
        x_t, y_t, th = jeffery_arc_end(x_0, y_0, ph, start, end, sw, tt, k_, a, b, rate, G0, G1)
    x_s, y_s = straight_arc_end(x_0, y_0, s_0, c_0, tt)
    out = np.stack(
        np.broadcast_arrays(
            np.where(straight, x_s, x_t), np.where(straight, y_s, y_t), np.where(straight, th_0, th)
        ),
        axis=-1,
    )
    return out


@dataclass(frozen=True)
class JefferyArc:
    """The end of a batch of constant-control arcs (see the module docstring).

    Attributes
    ----------
    state : numpy.ndarray, shape ``(B, 3)``
        ``(x, y, theta)`` at the end of each arc.
    transition : numpy.ndarray, shape ``(B, 3, 3)``
        ``Phi = d state / d state0``, the transition matrix of the variational
        equation along the arc, in closed form (see :func:`jeffery_arc`).
    rate : numpy.ndarray, shape ``(B, 3)``
        ``f(state)`` on the arc, the derivative of the end state with respect to the duration.
    omega0, omega1 : numpy.ndarray, shape ``(B,)``
        ``dtheta/dt`` at the start and the end.
    """

    state: np.ndarray
    transition: np.ndarray
    rate: np.ndarray
    omega0: np.ndarray
    omega1: np.ndarray


def angular_rate(theta_value: np.ndarray, control: np.ndarray, E_value: float) -> np.ndarray:
    """``dtheta/dt = w (epsilon cos 2theta - 1)/2``, ``w`` the turning of each arc."""
    return turning_rate(control, E_value, np.cos(2 * theta_value))


class _Trig(NamedTuple):
    """``sin theta``, ``cos theta``, ``cos 2theta`` and ``sin 2theta`` of a batch of orientations.

    The end of one arc is the start of the next, so a chain of arcs computes
    these once per junction (:meth:`kalman.mintime.propagators.arcs.Propagator.chain`).
    """

    sin: np.ndarray
    cos: np.ndarray
    cos2: np.ndarray | None
    sin2: np.ndarray


def _trig(
    theta_value: np.ndarray,
    E_value: float,
    sin_cos: tuple[np.ndarray, np.ndarray] | None = None,
) -> _Trig:
    """The :class:`_Trig` of ``theta_value``; ``cos2`` is ``None`` where ``E_value = 0`` (unused).

    ``sin_cos`` may pass ``(sin theta, cos theta)`` when already computed.
    """
    double = 2 * theta_value
    s, c = (np.sin(theta_value), np.cos(theta_value)) if sin_cos is None else sin_cos
    return _Trig(s, c, np.cos(double) if E_value != 0.0 else None, np.sin(double))


def _columns3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``np.stack([a, b, c], axis=-1)`` for three 1-d arrays of one length, without the overhead."""
    out = np.empty((a.shape[0], 3))
    out[:, 0] = a
    out[:, 1] = b
    out[:, 2] = c
    return out


def _arc_ends(
    z0: np.ndarray,
    u: np.ndarray,
    shear: np.ndarray,
    tau: np.ndarray,
    Ev: float,
    sin_cos: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
    """End states of a batch (``(B, 3)``, ``(B,)``, ``(B,)``, ``(B,)``) of arcs; ``w != 0`` only.

    ``u`` is the turning ``w`` of each arc, ``shear`` its ``s``; ``sin_cos`` may
    pass ``(sin theta_0, cos theta_0)`` when already computed.  Also returns
    ``(sin theta_1, cos theta_1)`` where the formulas compute them (``epsilon = 0``),
    else ``None``.
    """
    x_0, y_0, th_0 = z0[:, 0], z0[:, 1], z0[:, 2]
    s0, c0 = (np.sin(th_0), np.cos(th_0)) if sin_cos is None else sin_cos
    if Ev == 0.0:
        x_t, y_t, th, s1, c1 = sphere_arc_end(x_0, y_0, th_0, s0, c0, u, shear, tau)
        return _columns3(x_t, y_t, th), (s1, c1)
    k_, a, b, half_root = jeffery_constants(Ev)
    rate = -u * half_root
    ph0 = jeffery_phase(th_0, s0, c0, k_)
    ph = ph0 + rate * tau
    B = th_0.size
    both = np.concatenate([ph0, ph])  # one call per function for both ends
    c, s, A, C = jeffery_phase_terms(both, a, b)
    G = asinh_cos_integral(both, a)
    x_t, y_t, th = jeffery_arc_end(
        x_0, y_0, ph, (c[:B], s[:B], A[:B], C[:B]), (c[B:], s[B:], A[B:], C[B:]), shear, tau,
        k_, a, b, rate, G[:B], G[B:],
    )  # fmt: skip
    return _columns3(x_t, y_t, th), None


def jeffery_arc(
    state0: np.ndarray,
    control: np.ndarray,
    duration: np.ndarray,
    E_value: float,
    shear: np.ndarray | None = None,
) -> JefferyArc:
    """End state, transition matrix and end rate of constant-control arcs.

    Since ``theta`` obeys an autonomous equation, a change ``d theta_0`` moves
    the orbit along itself: ``d theta(t) = (omega(t)/omega_0) d theta_0`` with
    ``omega = dtheta/dt``; integrating ``dy = cos(theta) d theta`` and
    ``dx = -sin(theta) d theta + s dy`` gives the closed form

    ``Phi = [[1, s t, (cos th - cos th_0 + s (y - y_0) - s t sin th_0)/omega_0],
    [0, 1, (sin th - sin th_0)/omega_0], [0, 0, omega/omega_0]]``

    for ``w != 0``, and ``[[1, 0, -t sin th_0], [0, 1, t cos th_0], [0, 0, 1]]``
    on a straight arc (``w = 0``, where ``s = 0``).

    Parameters
    ----------
    state0 : array_like, shape ``(B, 3)``
    control, duration : array_like, shape ``(B,)``
        The turning ``w`` and the length of each arc.
    E_value : float
        The shape ``epsilon``.
    shear : array_like, shape ``(B,)``, optional
        The shear ``s`` of each arc; default ``w`` (the normal form).

    Returns
    -------
    JefferyArc
    """
    return jeffery_arc_with_trig(state0, control, duration, E_value, shear)[0]


def jeffery_arc_with_trig(
    state0: np.ndarray,
    control: np.ndarray,
    duration: np.ndarray,
    E_value: float,
    shear: np.ndarray | None = None,
    *,
    start: _Trig | None = None,
    checked: bool = False,
) -> tuple[JefferyArc, _Trig, _Trig]:
    """:func:`jeffery_arc` and the :class:`_Trig` of ``theta`` at the start and the end.

    The Jeffery formulas are evaluated on the arcs with ``w != 0`` only; the
    straight arcs take their closed form.  ``start`` may pass the
    :class:`_Trig` of ``state0``'s orientations (the end of the previous arc);
    ``checked`` skips the validation of ``E_value`` and ``shear`` (done once by
    the caller).  Neither changes a floating-point operation of the result.
    """
    Ev = float(E_value) if checked else _shape(E_value)
    z0 = np.asarray(state0, dtype=float)
    uu = np.asarray(control, dtype=float)
    if checked:
        ss = uu if shear is None else np.asarray(shear, dtype=float)
    else:
        ss = _shear_of(uu, shear)
    tau = np.asarray(duration, dtype=float)
    straight = uu == 0
    any_straight = bool(straight.any())
    th_0 = z0[:, 2]
    trig0 = _trig(th_0, Ev) if start is None else start
    s0, c0 = trig0.sin, trig0.cos
    if any_straight and Ev == 0.0:  # elementwise formulas: evaluate all, then choose
        z_straight = _columns3(z0[:, 0] + tau * c0, z0[:, 1] + tau * s0, th_0)
        z_turning, (s1, c1) = _arc_ends(z0, np.where(straight, 1.0, uu), ss, tau, Ev, (s0, c0))
        z1 = np.where(straight[:, None], z_straight, z_turning)
        end = (np.where(straight, s0, s1), np.where(straight, c0, c1))
    elif any_straight:  # the quadrature is not elementwise: the turning arcs alone
        z1 = _columns3(z0[:, 0] + tau * c0, z0[:, 1] + tau * s0, th_0)
        bang = ~straight
        end = None
        if bang.any():
            z1[bang] = _arc_ends(z0[bang], uu[bang], ss[bang], tau[bang], Ev, (s0[bang], c0[bang]))[
                0
            ]
        else:  # a straight arc keeps theta, hence its sine and cosine
            end = (s0, c0)
    else:
        z1, end = _arc_ends(z0, uu, ss, tau, Ev, (s0, c0))
    y_0, y_1, th_1 = z0[:, 1], z1[:, 1], z1[:, 2]
    trig1 = _trig(th_1, Ev, end)
    s1, c1 = trig1.sin, trig1.cos
    om0 = turning_rate(uu, Ev, 0.0 if trig0.cos2 is None else trig0.cos2)
    om1 = turning_rate(uu, Ev, 0.0 if trig1.cos2 is None else trig1.cos2)
    safe = np.where(straight, 1.0, om0) if any_straight else om0
    transition = np.zeros(z0.shape[:-1] + (3, 3))
    transition[:, 0, 0] = 1.0
    transition[:, 1, 1] = 1.0
    transition[:, 0, 1] = ss * tau
    phi13, phi23, phi33 = transition_column(y_0, y_1, s0, c0, s1, c1, ss, tau, safe, om1)
    if any_straight:
        s13, s23, s33 = straight_transition_column(s0, c0, tau)
        phi13 = np.where(straight, s13, phi13)
        phi23 = np.where(straight, s23, phi23)
        phi33 = np.where(straight, s33, phi33)
    transition[:, 0, 2] = phi13
    transition[:, 1, 2] = phi23
    transition[:, 2, 2] = phi33
    rate = _columns3(c1 + ss * y_1, s1, om1)
    return JefferyArc(z1, transition, rate, om0, om1), trig0, trig1


def jeffery_costate(
    arc: JefferyArc,
    trig0: _Trig,
    trig1: _Trig,
    p0: np.ndarray,
    w: np.ndarray,
    shear: np.ndarray,
    tau: np.ndarray,
    E_value: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The costate along a batch of arcs of :func:`jeffery_arc`, in closed form.

    The costate is ``p_1 = Phi^{-T} p_0``: ``p_x`` is constant, ``p_y(t) = p_y(0)
    - s t p_x`` and ``p_theta(t) = (omega_0 p_theta(0) - N_13 p_x - N_23
    p_y(t))/omega(t)`` (``N_13``, ``N_23`` the numerators of ``Phi_13``,
    ``Phi_23``), which keeps ``H = p . f`` constant; on a straight arc
    ``p_theta(t) = p_theta(0) + t (p_x sin theta_0 - p_y cos theta_0)``.

    Parameters
    ----------
    arc : JefferyArc
        The arcs, from ``state0`` with turning ``w``, shear ``shear`` and durations ``tau``.
    trig0, trig1 : _Trig
        The trigonometric values of ``theta`` at the start and the end.
    p0 : numpy.ndarray, shape ``(B, 3)``
        The costate at the start.
    w, shear, tau : numpy.ndarray, shape ``(B,)``
    E_value : float
        The shape ``epsilon``.

    Returns
    -------
    costate : numpy.ndarray, shape ``(B, 3)``
        ``p`` at the end.
    Psi : numpy.ndarray, shape ``(B, 6, 6)``
        ``d(state, costate)_end / d(state, costate)_start``.
    rate : numpy.ndarray, shape ``(B, 6)``
        ``(f, -dH/dz)`` at the end: the derivative of the end with respect to ``tau``.
    """
    s0, c0, s1, c1 = trig0.sin, trig0.cos, trig1.sin, trig1.cos
    z1, Phi = arc.state, arc.transition
    px, py, pt0 = p0[:, 0], p0[:, 1], p0[:, 2]
    straight = w == 0
    any_straight = bool(straight.any())
    st = Phi[:, 0, 1]  # s tau
    py1 = costate_y_end(px, py, st)
    wE = w * E_value
    om0, om1 = arc.omega0, arc.omega1
    om0s = np.where(straight, 1.0, om0) if any_straight else om0
    om1s = np.where(straight, 1.0, om1) if any_straight else om1
    sin_2th1 = trig1.sin2
    pt1, d_theta, d_px, d_py, d_pt = jeffery_costate_end(
        px, py1, pt0, s0, c0, s1, c1, trig0.sin2, sin_2th1, wE, shear, st, om0s, om1s,
        Phi[:, 0, 2], Phi[:, 1, 2], Phi[:, 2, 2],
    )  # fmt: skip
    if any_straight:
        e_pt, e_theta, e_px, e_py, e_pt0 = straight_costate_end(px, py, pt0, s0, c0, tau)
        pt1 = np.where(straight, e_pt, pt1)
        d_theta = np.where(straight, e_theta, d_theta)
        d_px = np.where(straight, e_px, d_px)
        d_py = np.where(straight, e_py, d_py)
        d_pt = np.where(straight, e_pt0, d_pt)
    B = z1.shape[0]
    Psi = np.zeros((B, 6, 6))
    Psi[:, :3, :3] = Phi
    Psi[:, 3, 3] = 1.0
    Psi[:, 4, 3] = -st
    Psi[:, 4, 4] = 1.0
    Psi[:, 5, 2] = d_theta
    Psi[:, 5, 3] = d_px
    Psi[:, 5, 4] = d_py
    Psi[:, 5, 5] = d_pt
    # (state, costate) and its rate; dp/dt = -dH/dz at the end:
    # (0, -s p_x, p_x sin th - p_y cos th + w epsilon p_theta sin 2th)
    out = np.empty((B, 12))
    out[:, :3] = z1
    out[:, 3] = px
    out[:, 4] = py1
    out[:, 5] = pt1
    out[:, 6:9] = arc.rate
    out[:, 9] = 0.0
    out[:, 10], out[:, 11] = costate_rate(px, py1, pt1, s1, c1, sin_2th1, wE, shear)
    return out[:, 3:6], Psi, out[:, 6:]
