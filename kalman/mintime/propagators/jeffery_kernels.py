"""Compiled chains of closed-form Jeffery arcs, with their sensitivities (numba).

The minimum-time search evaluates whole arc sequences of a field with the
structure of the swimmer in shear (:class:`kalman.mintime.propagators.arcs.ShearSwimmerArcs`)
many times on small batches.  NumPy spends most of that time in per-call
overhead (an arc is some 120 array operations); these kernels run the same
closed forms as one compiled loop per batch member, so each member's numbers
depend on that member alone, never on the batch it sits in.

The formulas are those of :mod:`kalman.mintime.propagators.jeffery_arcs` (the end state
of ``_arc_ends``, the transition matrix of :func:`~kalman.mintime.propagators.jeffery_arcs.jeffery_arc`,
the costate and ``Psi`` of :func:`~kalman.mintime.propagators.jeffery_arcs.jeffery_costate`),
written for one arc at a time; the NumPy path stays for interpreters without
numba and is tested against this one.  Two differences, both below rounding:
``G(phi) = int_0^phi asinh(a cos s) ds`` is summed from its Chebyshev series
(:mod:`kalman.mintime.propagators.asinh_cos_series`) instead of a Gauss--Legendre panel,
and the padded empty arcs of a shorter sequence are skipped, not propagated
with zero duration.

Compiled with ``error_model="numpy"``, without ``fastmath`` and cached on
disk; imported only where numba is installed.

Notes
-----
Arrays, ``B`` members of ``N`` arcs each: ``z0`` ``(B, 3)`` with columns
``(x, y, theta)``; ``W``, ``Sh``, ``tau`` ``(B, N)`` the turning ``w``, the
shear ``s`` and the duration of each arc; ``lengths`` ``(B,)`` the number of
real arcs (the others are empty).  ``constants`` is ``(epsilon, k, a, b,
sqrt(1 - epsilon^2)/2)`` and ``series`` the coefficients ``g_k`` of ``G``
(unused for ``epsilon = 0``).  The sensitivities are with respect to the
stacked variables ``(v, tau_1, ..., tau_N)``, ``v = z(0)`` for
:func:`terminal_chain` and ``v = p(0)`` for :func:`boundary_chain`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["boundary_chain", "series_value", "terminal_chain"]

_jit = numba.njit(cache=True, error_model="numpy", fastmath=False)


@_jit
def series_value(phase: float, g: np.ndarray) -> float:
    """``G(phase)`` from the odd Chebyshev series ``g`` on ``|phi| <= pi/2`` after reduction."""
    j = math.floor(phase / math.pi + 0.5)
    x = (phase - j * math.pi) / (math.pi / 2)
    t2 = 2.0 * (2.0 * x * x - 1.0)
    b1 = 0.0
    b2 = 0.0
    for k in range(g.size - 1, 0, -1):
        b1, b2 = g[k] + t2 * b1 - b2, b1
    value = x * (g[0] + b1 * (t2 - 1.0) - b2)
    return value if j % 2 == 0 else -value


@_jit
def _arc(x0, y0, th0, s0, c0, cos2_0, w, sh, tau, constants, g):
    """One arc: ``(x1, y1, th1, s1, c1, cos2_1, om0, om1, phi13, phi23, phi33)``.

    ``cos2_*`` is ``cos 2theta`` (``0`` where ``epsilon = 0``, unused);
    ``om*`` are ``dtheta/dt`` at the ends and ``phi*`` the third column of ``Phi``.
    """
    if w == 0.0:  # straight (s = 0 here)
        x1, y1 = x0 + tau * c0, y0 + tau * s0
        return (x1, y1, th0, s0, c0, cos2_0, 0.0, 0.0, -tau * s0, tau * c0, 1.0)
    Ev = constants[0]
    if Ev == 0.0:
        sigma = sh / w
        th1 = th0 - w * tau / 2
        s1 = math.sin(th1)
        c1 = math.cos(th1)
        y1 = y0 + 2 * (c1 - c0) / w
        x1 = x0 + sh * y0 * tau - sigma * (2 * tau * c0) - (2 + 4 * sigma) * (s1 - s0) / w
        om0 = w * -1.0 / 2
        om1 = om0
        cos2_1 = 0.0
    else:
        k = constants[1]
        a = constants[2]
        b = constants[3]
        Om = -w * constants[4]
        ph0 = th0 + math.atan((1 / k - 1) * s0 * c0 / (c0 * c0 + s0 * s0 / k))
        ph1 = ph0 + Om * tau
        cp0 = math.cos(ph0)
        sp0 = math.sin(ph0)
        cp1 = math.cos(ph1)
        sp1 = math.sin(ph1)
        th1 = ph1 + math.atan((k - 1) * sp1 * cp1 / (cp1 * cp1 + k * sp1 * sp1))
        A0 = math.asinh(a * cp0)
        A1 = math.asinh(a * cp1)
        aOm = a * Om
        y1 = y0 - (A1 - A0) / aOm
        y_int = (y0 + A0 / aOm) * tau - (series_value(ph1, g) - series_value(ph0, g)) / (aOm * Om)
        x1 = x0 + (math.asin(b * sp1) - math.asin(b * sp0)) / (b * Om) + sh * y_int
        s1 = math.sin(th1)
        c1 = math.cos(th1)
        cos2_1 = math.cos(2 * th1)
        om0 = w * (Ev * cos2_0 - 1) / 2
        om1 = w * (Ev * cos2_1 - 1) / 2
    n13 = c1 - c0 + sh * (y1 - y0) - sh * tau * s0
    n23 = s1 - s0
    return (x1, y1, th1, s1, c1, cos2_1, om0, om1, n13 / om0, n23 / om0, om1 / om0)


@_jit
def _start(theta, Ev):
    """``(sin, cos, cos 2theta)`` of a start (``cos 2theta = 0`` where ``epsilon = 0``)."""
    return math.sin(theta), math.cos(theta), (math.cos(2 * theta) if Ev != 0.0 else 0.0)


@_jit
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


@_jit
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
        sin2 = math.sin(2 * th) if Ev != 0.0 else 0.0
        D[:, :] = 0.0
        for i in range(3):
            D[3 + i, i] = 1.0
        zs[m, 0, 0], zs[m, 0, 1], zs[m, 0, 2] = x, y, th
        ps[m, 0, 0], ps[m, 0, 1], ps[m, 0, 2] = px, py, pt
        Ds[m, 0] = D
        L = lengths[m]
        for j in range(L):
            w, sh, t = W[m, j], Sh[m, j], tau[m, j]
            s_0, c_0, sin2_0 = s0, c0, sin2
            x, y, th, s0, c0, cos2, om0, om1, phi13, phi23, phi33 = _arc(
                x, y, th, s0, c0, cos2, w, sh, t, constants, g
            )
            st = sh * t
            py1 = py - st * px
            if w == 0.0:
                sin2 = sin2_0
                pt1 = pt + t * (px * s_0 - py * c_0)
                d_theta = t * (px * c_0 + py * s_0)
                d_px = t * s_0
                d_py = -t * c_0
                d_pt = 1.0
                wE = 0.0
            else:
                sin2 = math.sin(2 * th) if Ev != 0.0 else 0.0
                n13 = phi13 * om0
                n23 = phi23 * om0
                pt1 = (om0 * pt - n13 * px - n23 * py1) / om1
                wE = w * Ev
                d_om0 = -wE * sin2_0
                d_om1 = -wE * sin2
                dn13 = -s0 * phi33 + s_0 + sh * n23 / om0 - st * c_0
                dn23 = c0 * phi33 - c_0
                d_theta = (d_om0 * pt - dn13 * px - dn23 * py1 - pt1 * d_om1 * phi33) / om1
                d_px = (-n13 + st * n23) / om1
                d_py = -n23 / om1
                d_pt = om0 / om1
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
            D[4, 3 + j] = -sh * px
            D[5, 3 + j] = px * s0 - py1 * c0 + wE * pt1 * sin2
            py, pt = py1, pt1
            zs[m, j + 1, 0], zs[m, j + 1, 1], zs[m, j + 1, 2] = x, y, th
            ps[m, j + 1, 0], ps[m, j + 1, 1], ps[m, j + 1, 2] = px, py, pt
            Ds[m, j + 1] = D
        for j in range(L, N):
            zs[m, j + 1] = zs[m, L]
            ps[m, j + 1] = ps[m, L]
            Ds[m, j + 1] = D
    return zs, ps, Ds
