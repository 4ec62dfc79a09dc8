"""The multiplier of a certificate where its linear conditions leave it free.

:func:`kalman.mintime.certificates.certificate.certify` finds the multipliers
``v = (p(T), p0)`` of a candidate extremal as the null vectors of the linear
conditions the maximum principle puts on them (transversality, ``H1 = 0`` at the
switches, ``H(T) = 0``).  Where that null space has more than one dimension the
conditions do not fix ``v``, and the maximum condition (the sign of ``H1`` on each bang
arc) holds for some of its members and not for others: the car turning a half circle
to a point with its final heading free has ``p_y`` free, and ``H1 = p_theta`` stays
``>= 0`` on the arc for ``p_y <= 0`` only.  The extremal is a Pontryagin extremal when
*some* member satisfies every condition, so the certificate takes the member that best
keeps the maximum condition, found by a linear programme over the null space.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sign_keeping_multiplier"]


def sign_keeping_multiplier(
    null: np.ndarray,
    g: np.ndarray,
    kind_sign: np.ndarray,
    singular: np.ndarray,
    start: np.ndarray,
) -> np.ndarray | None:
    """The normal multiplier of the span of ``null`` that best keeps the sign of ``H1``.

    Parameters
    ----------
    null : (k, n + 1) array
        Orthonormal rows spanning the multipliers ``v = (p(T), p0)`` that the linear
        conditions allow (``k >= 2``).
    g : (N, m, n) array
        ``H1`` at sample ``s`` of arc ``a`` is ``g[a, s] . p(T)``.
    kind_sign : (N,) array
        ``+1`` on arcs at ``u_max``, ``-1`` at ``u_min``, ``0`` on singular arcs.
    singular : (N,) bool array
        The singular arcs, on which ``H1 = 0`` is kept.
    start : (n + 1,) array
        The member found otherwise (its scale bounds the search).

    Returns
    -------
    numpy.ndarray or None
        ``v`` with ``p0 = -1`` maximising the smallest ``kind_sign H1`` over the bang
        samples (``H1 = 0`` on the singular samples), the coefficients of ``null`` within
        ten times those of ``start``; ``None`` where the linear programme has no such
        solution (no normal member, or ``H1 = 0`` cannot be kept on the singular arcs).
        Linear programming by HiGHS (``scipy.optimize.linprog``), deterministic.
    """
    from scipy.optimize import linprog

    k, size = null.shape
    n = size - 1
    W = null.T
    if not np.any(np.abs(W[n]) > 1e-12):
        return None
    bang = kind_sign != 0
    if not np.any(bang):
        return None
    rows = (kind_sign[bang, None, None] * g[bang]).reshape(-1, n) @ W[:n]  # kind_sign H1 in c
    scale = max(float(np.max(np.abs(rows))), 1e-300)
    # variables (c, t): maximise t subject to t - kind_sign H1 <= 0 at every bang sample
    A_ub = np.hstack([-rows / scale, np.ones((rows.shape[0], 1))])
    b_ub = np.zeros(rows.shape[0])
    A_eq = [np.concatenate([W[n], [0.0]])]
    b_eq = [-1.0]
    if np.any(singular):
        on_singular = g[singular].reshape(-1, n) @ W[:n] / scale
        A_eq += [np.concatenate([row, [0.0]]) for row in on_singular]
        b_eq += [0.0] * on_singular.shape[0]
    c0 = null @ (start / -start[n]) if abs(start[n]) > 1e-12 else null @ start
    bound = 10.0 * max(1.0, float(np.max(np.abs(c0))))
    result = linprog(
        np.concatenate([np.zeros(k), [-1.0]]),
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=np.array(A_eq),
        b_eq=np.array(b_eq),
        bounds=[(-bound, bound)] * k + [(None, 1.0)],
        method="highs",
    )
    if result.status != 0:
        return None
    return W @ result.x[:k]
