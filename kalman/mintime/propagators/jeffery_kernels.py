"""The closed forms of the Jeffery arcs, written once for NumPy and for numba.

A field with the structure of the swimmer in shear
(:func:`kalman.analysis.orientation.shear_arc_structure`) reads, on an arc of
constant control, ``dtheta/dt = w (epsilon cos 2theta - 1)/2``, ``dy/dt = sin
theta``, ``dx/dt = cos theta + s y``.  Its end state, the transition matrix of
its variational equation and the costate of the minimum-time problem are the
closed forms of :func:`kalman.analysis.jeffery.jeffery_solution` and of
:mod:`kalman.mintime.propagators.jeffery_arcs`; this module is the one text of
those formulas.  Every formula is elementwise, in a subset of Python that numba
compiles (arithmetic and the NumPy functions imported below), so the same
function runs

* on arrays, as plain NumPy: :mod:`kalman.mintime.propagators.jeffery_arcs`
  (the certificate, the sampled trajectories, interpreters without numba), and
* on scalars, compiled by numba inside the chains :func:`terminal_chain` and
  :func:`boundary_chain`, which propagate a whole arc sequence per batch member
  in one loop (:func:`compiled_chains`), so that each member's numbers depend on
  that member alone, never on the batch it sits in.

The chains are written here too and run as plain Python where numba is missing
(the same operations in the same order), which the tests compare bit for bit
with their compiled form.  Keeping formulas and chains in one file is also what
keeps numba's disk cache honest: a cached function is invalidated when the file
that defines it changes, not when a function it calls changes elsewhere.

Two inputs differ between the paths, not the formulas:
``G(phi) = int_0^phi asinh(a cos s) ds`` is summed from its Chebyshev series
(:func:`asinh_cos_series_value`, coefficients from
:mod:`kalman.mintime.propagators.asinh_cos_series`) in the chains and by a
Gauss--Legendre panel on the NumPy path, so that the certificate checks the
search with an independent evaluation; and the NumPy path computes ``sin
2theta`` also for a sphere, where the chains pass ``0`` (multiplied by ``w
epsilon = 0`` either way).

Compiled with ``error_model="numpy"`` and without ``fastmath`` (so the roundings
are those of the plain-Python text run with the C library's ``sin``, ``cos``,
``atan``, ``asinh`` and ``asin``, which the compiled code calls; NumPy's own
ufuncs may differ from these in the last bit, on machines where NumPy uses its
SIMD kernels, such as AVX-512), and cached on disk by numba next to this
file (``__pycache__``), or in numba's user cache directory where that is not
writable; every process of an install shares that cache.

Notes
-----
Arrays of the chains, ``B`` members of ``N`` arcs each: ``z0`` ``(B, 3)`` with
columns ``(x, y, theta)``; ``W``, ``Sh``, ``tau`` ``(B, N)`` the turning ``w``,
the shear ``s`` and the duration of each arc; ``lengths`` ``(B,)`` the number of
real arcs (the others are empty and skipped).  ``constants`` is ``(epsilon, k,
a, b, sqrt(1 - epsilon^2)/2)`` (:func:`jeffery_constants`) and ``g`` the
coefficients of the series of ``G`` (unused for ``epsilon = 0``).  The
sensitivities are with respect to the stacked variables ``(v, tau_1, ...,
tau_N)``, ``v = z(0)`` for :func:`terminal_chain` and ``v = p(0)`` for
:func:`boundary_chain`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from math import pi, sqrt
from typing import NamedTuple

import numpy as np
from numpy import arcsin, arcsinh, arctan, cos, floor, sin

from kalman.runtime.compile_lock import locked_first_call

__all__ = [
    "CompiledChains",
    "asinh_cos_series_value",
    "boundary_chain",
    "compiled_chains",
    "costate_rate",
    "costate_y_end",
    "jeffery_arc_end",
    "jeffery_constants",
    "jeffery_costate_end",
    "jeffery_orientation",
    "jeffery_phase",
    "jeffery_phase_terms",
    "sphere_arc_end",
    "straight_arc_end",
    "straight_costate_end",
    "straight_transition_column",
    "terminal_chain",
    "transition_column",
    "turning_rate",
]

#: numba's options for every function of this module (the roundings of the plain text)
JIT_OPTIONS = {"error_model": "numpy", "fastmath": False}


def jeffery_constants(E_value: float) -> tuple[float, float, float, float]:
    """``(k, a, b, sqrt(1 - epsilon^2)/2)`` of the shape ``epsilon`` (``0 <= epsilon < 1``).

    ``tan theta = k tan phi`` with ``k = sqrt((1 - epsilon)/(1 + epsilon))``;
    ``a = sqrt(2 epsilon/(1 - epsilon))`` and ``b = sqrt(2 epsilon/(1 +
    epsilon))`` scale ``asinh(a cos phi)`` and ``asin(b sin phi)``; the Jeffery
    phase turns at ``Omega = -w sqrt(1 - epsilon^2)/2``.
    """
    k = sqrt((1 - E_value) / (1 + E_value))
    a = sqrt(2 * E_value / (1 - E_value))
    b = sqrt(2 * E_value / (1 + E_value))
    return k, a, b, sqrt(1 - E_value * E_value) / 2


# --------------------------------------------------------------------------- formulas


def turning_rate(w, E_value, cos_2theta):
    """``dtheta/dt = w (epsilon cos 2theta - 1)/2``; ``cos_2theta`` may be ``0`` for a sphere."""
    return w * (E_value * cos_2theta - 1) / 2


def jeffery_phase(theta, sin_theta, cos_theta, k):
    """The Jeffery phase ``phi``, ``tan theta = k tan phi``, continuous in ``theta``.

    Equal to ``theta`` at every multiple of ``pi/2`` (the inverse lift).
    """
    return theta + arctan(
        (1 / k - 1) * sin_theta * cos_theta / (cos_theta * cos_theta + sin_theta * sin_theta / k)
    )


def jeffery_orientation(phase, sin_phase, cos_phase, k):
    """``theta`` of the Jeffery phase, ``tan theta = k tan phi``, continuous in ``phi``.

    The denominator ``cos^2 phi + k sin^2 phi`` never vanishes (the lift).
    """
    return phase + arctan(
        (k - 1) * sin_phase * cos_phase / (cos_phase * cos_phase + k * sin_phase * sin_phase)
    )


def straight_arc_end(x0, y0, sin0, cos0, tau):
    """``(x, y)`` after ``tau`` on a straight arc (``w = 0``, where ``s = 0``)."""
    return x0 + tau * cos0, y0 + tau * sin0


def sphere_arc_end(x0, y0, theta0, sin0, cos0, w, s, tau):
    """``(x, y, theta, sin theta, cos theta)`` after ``tau`` for a sphere (``epsilon = 0``, ``w != 0``).

    ``theta = theta_0 - w t/2``, ``y = y_0 + 2 (cos theta - cos theta_0)/w`` and
    ``x = x_0 + s y_0 t - 2 s t cos theta_0/w - (2 + 4 s/w)(sin theta - sin
    theta_0)/w``.
    """
    sigma = s / w
    theta1 = theta0 - w * tau / 2
    sin1 = sin(theta1)
    cos1 = cos(theta1)
    y1 = y0 + 2 * (cos1 - cos0) / w
    x1 = x0 + s * y0 * tau - sigma * (2 * tau * cos0) - (2 + 4 * sigma) * (sin1 - sin0) / w
    return x1, y1, theta1, sin1, cos1


def jeffery_phase_terms(phase, a, b):
    """``(cos phi, sin phi, asinh(a cos phi), asin(b sin phi))`` at a Jeffery phase.

    The terms of :func:`jeffery_arc_end` at one end of an arc.
    """
    cos_phase = cos(phase)
    sin_phase = sin(phase)
    return cos_phase, sin_phase, arcsinh(a * cos_phase), arcsin(b * sin_phase)


def jeffery_arc_end(x0, y0, phase1, start, end, s, tau, k, a, b, rate, G0, G1):
    """``(x, y, theta)`` at the end of a Jeffery arc (``0 < epsilon < 1``, ``w != 0``).

    The phase runs uniformly, ``phi_1 = phi_0 + Omega tau`` (``rate`` is
    ``Omega``); ``start`` and ``end`` are the :func:`jeffery_phase_terms` of
    ``phi_0`` and ``phi_1``, ``G_i = G(phi_i)``.  With ``A = asinh(a cos phi)``:

    * ``y_1 = y_0 - (A_1 - A_0)/(a Omega)``;
    * ``int_0^tau cos theta = (asin(b sin phi_1) - asin(b sin phi_0))/(b Omega)``;
    * ``int_0^tau y = (y_0 + A_0/(a Omega)) tau - (G_1 - G_0)/(a Omega^2)``;
    * ``x_1 = x_0 + int cos theta + s int y``.
    """
    A0, C0 = start[2], start[3]
    cp1, sp1, A1, C1 = end
    theta1 = jeffery_orientation(phase1, sp1, cp1, k)
    aOm = a * rate
    y1 = y0 - (A1 - A0) / aOm
    y_integral = (y0 + A0 / aOm) * tau - (G1 - G0) / (aOm * rate)
    x1 = x0 + (C1 - C0) / (b * rate) + s * y_integral
    return x1, y1, theta1


def transition_column(y0, y1, sin0, cos0, sin1, cos1, s, tau, rate0, rate1):
    """``(Phi_13, Phi_23, Phi_33)``, the column of ``d state_1/d theta_0`` of a turning arc.

    A change of ``theta_0`` moves the orbit along itself, ``d theta(t) =
    (omega(t)/omega_0) d theta_0`` (``omega = dtheta/dt``, ``rate0`` and
    ``rate1`` at the ends); integrating ``dy = cos theta d theta`` and ``dx =
    -sin theta d theta + s dy`` gives ``Phi_13 = (cos theta_1 - cos theta_0 + s
    (y_1 - y_0) - s tau sin theta_0)/omega_0``, ``Phi_23 = (sin theta_1 - sin
    theta_0)/omega_0`` and ``Phi_33 = omega_1/omega_0``.  The rest of ``Phi`` is
    that of a shear: ``Phi_11 = Phi_22 = 1``, ``Phi_12 = s tau``.
    """
    phi13 = (cos1 - cos0 + s * (y1 - y0) - s * tau * sin0) / rate0
    phi23 = (sin1 - sin0) / rate0
    return phi13, phi23, rate1 / rate0


def straight_transition_column(sin0, cos0, tau):
    """``(Phi_13, Phi_23, Phi_33)`` of a straight arc: ``(-tau sin theta_0, tau cos theta_0, 1)``."""
    return -tau * sin0, tau * cos0, 1.0


def costate_y_end(px, py, st):
    """``p_y(tau) = p_y(0) - s tau p_x`` (``st = s tau``; ``p_x`` is constant on every arc)."""
    return py - st * px


def jeffery_costate_end(
    px, py1, pt, sin0, cos0, sin1, cos1, sin2_0, sin2_1, wE, s, st, rate0, rate1,
    phi13, phi23, phi33,
):  # fmt: skip
    """``p_theta`` at the end of a turning arc and its row of ``Psi`` (``w != 0``).

    The costate is ``p_1 = Phi^{-T} p_0``: with ``N_13 = omega_0 Phi_13`` and
    ``N_23 = omega_0 Phi_23`` (the numerators of :func:`transition_column`),
    ``p_theta(tau) = (omega_0 p_theta(0) - N_13 p_x - N_23 p_y(tau))/omega_1``,
    which keeps ``H = p . f`` constant.  ``py1`` is ``p_y(tau)``
    (:func:`costate_y_end`), ``sin2_*`` are ``sin 2theta`` at the ends, ``wE``
    is ``w epsilon`` and ``st`` is ``s tau``.

    Returns
    -------
    tuple
        ``(p_theta(tau), d/d theta_0, d/d p_x, d/d p_y, d/d p_theta)``: ``p_theta(tau)``
        and its derivatives in the start ``(theta_0, p_x(0), p_y(0), p_theta(0))``.
    """
    n13 = phi13 * rate0
    n23 = phi23 * rate0
    pt1 = (rate0 * pt - n13 * px - n23 * py1) / rate1
    d_rate0 = -wE * sin2_0
    d_rate1 = -wE * sin2_1
    dn13 = -sin1 * phi33 + sin0 + s * n23 / rate0 - st * cos0
    dn23 = cos1 * phi33 - cos0
    d_theta = (d_rate0 * pt - dn13 * px - dn23 * py1 - pt1 * d_rate1 * phi33) / rate1
    d_px = (-n13 + st * n23) / rate1
    d_py = -n23 / rate1
    d_pt = rate0 / rate1
    return pt1, d_theta, d_px, d_py, d_pt


def straight_costate_end(px, py, pt, sin0, cos0, tau):
    """:func:`jeffery_costate_end` on a straight arc: ``p_theta + tau (p_x sin theta_0 - p_y cos theta_0)``."""
    return (
        pt + tau * (px * sin0 - py * cos0),
        tau * (px * cos0 + py * sin0),
        tau * sin0,
        -tau * cos0,
        1.0,
    )


def costate_rate(px, py1, pt1, sin1, cos1, sin2_1, wE, s):
    """``(-dH/dy, -dH/dtheta)`` at the end of an arc (``-dH/dx = 0``).

    ``-dH/dy = -s p_x`` and ``-dH/dtheta = p_x sin theta - p_y cos theta + w
    epsilon p_theta sin 2theta`` (``wE = w epsilon``).
    """
    return -s * px, px * sin1 - py1 * cos1 + wE * pt1 * sin2_1


def asinh_cos_series_value(phase, g):
    """``G(phase)`` from the odd Chebyshev series ``g`` of ``|phi| <= pi/2``, after reduction.

    ``G`` is odd with ``G(phi + pi) = -G(phi)``; with ``x = phi_r/(pi/2)`` the
    series ``x sum_k g_k V_k(2 x^2 - 1)`` is summed by Clenshaw's recurrence
    (:mod:`kalman.mintime.propagators.asinh_cos_series`).
    """
    j = floor(phase / pi + 0.5)
    x = (phase - j * pi) / (pi / 2)
    t2 = 2.0 * (2.0 * x * x - 1.0)
    b1 = 0.0 * x
    b2 = 0.0 * x
    for k in range(g.size - 1, 0, -1):
        b1, b2 = g[k] + t2 * b1 - b2, b1
    odd = j - 2.0 * floor(0.5 * j)  # 0 or 1: the parity of the reduction
    return x * (g[0] + b1 * (t2 - 1.0) - b2) * (1.0 - 2.0 * odd)


# --------------------------------------------------------------------------- chains


def _arc(x0, y0, th0, s0, c0, cos2_0, w, sh, tau, constants, g):
    """One arc: ``(x1, y1, th1, s1, c1, cos2_1, om0, om1, phi13, phi23, phi33)``.

    ``cos2_*`` is ``cos 2theta`` (``0`` where ``epsilon = 0``, unused);
    ``om*`` are ``dtheta/dt`` at the ends and ``phi*`` the third column of ``Phi``.
    """
    if w == 0.0:  # straight (s = 0 here)
        x1, y1 = straight_arc_end(x0, y0, s0, c0, tau)
        phi13, phi23, phi33 = straight_transition_column(s0, c0, tau)
        return (x1, y1, th0, s0, c0, cos2_0, 0.0, 0.0, phi13, phi23, phi33)
    Ev = constants[0]
    if Ev == 0.0:
        x1, y1, th1, s1, c1 = sphere_arc_end(x0, y0, th0, s0, c0, w, sh, tau)
        cos2_1 = 0.0
    else:
        k = constants[1]
        rate = -w * constants[4]
        a = constants[2]
        b = constants[3]
        ph0 = jeffery_phase(th0, s0, c0, k)
        ph1 = ph0 + rate * tau
        start = jeffery_phase_terms(ph0, a, b)
        end = jeffery_phase_terms(ph1, a, b)
        G0 = asinh_cos_series_value(ph0, g)
        G1 = asinh_cos_series_value(ph1, g)
        x1, y1, th1 = jeffery_arc_end(x0, y0, ph1, start, end, sh, tau, k, a, b, rate, G0, G1)
        s1 = sin(th1)
        c1 = cos(th1)
        cos2_1 = cos(2 * th1)
    om0 = turning_rate(w, Ev, cos2_0)
    om1 = turning_rate(w, Ev, cos2_1)
    phi13, phi23, phi33 = transition_column(y0, y1, s0, c0, s1, c1, sh, tau, om0, om1)
    return (x1, y1, th1, s1, c1, cos2_1, om0, om1, phi13, phi23, phi33)


def _start(theta, Ev):
    """``(sin, cos, cos 2theta)`` of a start (``cos 2theta = 0`` where ``epsilon = 0``)."""
    return sin(theta), cos(theta), (cos(2 * theta) if Ev != 0.0 else 0.0)


def terminal_chain(z0, W, Sh, tau, lengths, constants, g):
    """End states and ``d z(T)/d(z(0), tau)`` of a batch: shapes ``(B, 3)``, ``(B, 3, 3 + N)``."""
    B, N = tau.shape
    Ev = constants[0]
    zT = np.empty((B, 3))
    D = np.zeros((B, 3, 3 + N))
    for m in range(B):
        x, y, th = z0[m, 0], z0[m, 1], z0[m, 2]
        s0, c0, cos2 = _start(th, Ev)
        for i in range(3):
            D[m, i, i] = 1.0
        for j in range(lengths[m]):
            w, sh, t = W[m, j], Sh[m, j], tau[m, j]
            x, y, th, s0, c0, cos2, om0, om1, phi13, phi23, phi33 = _arc(
                x, y, th, s0, c0, cos2, w, sh, t, constants, g
            )
            phi12 = sh * t
            for c in range(3 + j):
                d0, d1, d2 = D[m, 0, c], D[m, 1, c], D[m, 2, c]
                D[m, 0, c] = d0 + phi12 * d1 + phi13 * d2
                D[m, 1, c] = d1 + phi23 * d2
                D[m, 2, c] = phi33 * d2
            D[m, 0, 3 + j] = c0 + sh * y
            D[m, 1, 3 + j] = s0
            D[m, 2, 3 + j] = om1
        zT[m, 0], zT[m, 1], zT[m, 2] = x, y, th
    return zT, D


def _store(Ds, m, j, D):
    """``Ds[m, j] = D``, entry by entry (numba compiles an array assignment slowly)."""
    for i in range(D.shape[0]):
        for c in range(D.shape[1]):
            Ds[m, j, i, c] = D[i, c]


def boundary_chain(z0, q, W, Sh, tau, lengths, constants, g):
    """``(z, p)`` at the arc boundaries and ``d(z, p)/d(p(0), tau)`` there.

    Shapes ``(B, N + 1, 3)``, ``(B, N + 1, 3)``, ``(B, N + 1, 6, 3 + N)``; past
    the last real arc every boundary repeats the end.
    """
    B, N = tau.shape
    Ev = constants[0]
    zs = np.empty((B, N + 1, 3))
    ps = np.empty((B, N + 1, 3))
    Ds = np.zeros((B, N + 1, 6, 3 + N))
    D = np.zeros((6, 3 + N))
    for m in range(B):
        x, y, th = z0[m, 0], z0[m, 1], z0[m, 2]
        px, py, pt = q[m, 0], q[m, 1], q[m, 2]
        s0, c0, cos2 = _start(th, Ev)
        sin2 = sin(2 * th) if Ev != 0.0 else 0.0
        for i in range(6):
            for c in range(3 + N):
                D[i, c] = 0.0
        for i in range(3):
            D[3 + i, i] = 1.0
        zs[m, 0, 0], zs[m, 0, 1], zs[m, 0, 2] = x, y, th
        ps[m, 0, 0], ps[m, 0, 1], ps[m, 0, 2] = px, py, pt
        _store(Ds, m, 0, D)
        L = lengths[m]
        for j in range(L):
            w, sh, t = W[m, j], Sh[m, j], tau[m, j]
            s_0, c_0, sin2_0 = s0, c0, sin2
            x, y, th, s0, c0, cos2, om0, om1, phi13, phi23, phi33 = _arc(
                x, y, th, s0, c0, cos2, w, sh, t, constants, g
            )
            st = sh * t
            py1 = costate_y_end(px, py, st)
            if w == 0.0:
                sin2 = sin2_0
                wE = 0.0
                pt1, d_theta, d_px, d_py, d_pt = straight_costate_end(px, py, pt, s_0, c_0, t)
            else:
                sin2 = sin(2 * th) if Ev != 0.0 else 0.0
                wE = w * Ev
                pt1, d_theta, d_px, d_py, d_pt = jeffery_costate_end(
                    px, py1, pt, s_0, c_0, s0, c0, sin2_0, sin2, wE, sh, st, om0, om1,
                    phi13, phi23, phi33,
                )  # fmt: skip
            for c in range(3 + j):
                d0, d1, d2, d3, d4, d5 = D[0, c], D[1, c], D[2, c], D[3, c], D[4, c], D[5, c]
                D[0, c] = d0 + st * d1 + phi13 * d2
                D[1, c] = d1 + phi23 * d2
                D[2, c] = phi33 * d2
                D[4, c] = d4 - st * d3
                D[5, c] = d_theta * d2 + d_px * d3 + d_py * d4 + d_pt * d5
            D[0, 3 + j] = c0 + sh * y
            D[1, 3 + j] = s0
            D[2, 3 + j] = om1
            D[3, 3 + j] = 0.0
            D[4, 3 + j], D[5, 3 + j] = costate_rate(px, py1, pt1, s0, c0, sin2, wE, sh)
            py, pt = py1, pt1
            zs[m, j + 1, 0], zs[m, j + 1, 1], zs[m, j + 1, 2] = x, y, th
            ps[m, j + 1, 0], ps[m, j + 1, 1], ps[m, j + 1, 2] = px, py, pt
            _store(Ds, m, j + 1, D)
        for j in range(L, N):
            for i in range(3):
                zs[m, j + 1, i] = zs[m, L, i]
                ps[m, j + 1, i] = ps[m, L, i]
            _store(Ds, m, j + 1, D)
    return zs, ps, Ds


# --------------------------------------------------------------------------- compiling

#: the straight-line formulas, inlined by numba into the functions that call them
_INLINED = (
    turning_rate, jeffery_phase, jeffery_orientation, jeffery_phase_terms, straight_arc_end,
    sphere_arc_end, jeffery_arc_end, transition_column, straight_transition_column, costate_y_end,
    jeffery_costate_end, straight_costate_end, costate_rate,
)  # fmt: skip
#: the other functions the chains call (compiled with them, not inlined)
_CALLED = (asinh_cos_series_value, _arc, _start, _store)


class CompiledChains(NamedTuple):
    """The numba-compiled :func:`terminal_chain`, :func:`boundary_chain` and :func:`asinh_cos_series_value`."""

    terminal_chain: Callable
    boundary_chain: Callable
    series_value: Callable


@functools.cache
def compiled_chains() -> CompiledChains | None:
    """The chains compiled by numba (cached on disk), or ``None`` where numba is missing or cannot cache.

    The functions they call are registered with numba (``register_jitable``;
    the straight-line formulas are inlined), so they stay plain Python
    functions for the NumPy path.
    """
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError:
        return None
    try:
        for function in _INLINED:
            register_jitable(inline="always", **JIT_OPTIONS)(function)
        for function in _CALLED:
            register_jitable(**JIT_OPTIONS)(function)
        jit = numba.njit(cache=True, **JIT_OPTIONS)
        functions = (terminal_chain, boundary_chain, asinh_cos_series_value)
        return CompiledChains(*(locked_first_call(jit(f)) for f in functions))
    except RuntimeError:  # e.g. no writable cache location for numba
        return None
