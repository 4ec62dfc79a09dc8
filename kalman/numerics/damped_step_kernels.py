"""The compiled loop of :func:`kalman.numerics.damped_steps.damped_steps` (numba).

Imported only where numba is installed; compiled with ``error_model="numpy"``,
without ``fastmath``, and cached on disk.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["damped_steps_loop"]

_jit = numba.njit(cache=True, error_model="numpy", fastmath=False)


@_jit
def damped_steps_loop(J, r, mu, fixed):
    """The steps of :func:`kalman.numerics.damped_steps.damped_steps`, one member at a time."""
    B, R, k = J.shape
    out = np.empty((B, k))
    A = np.empty((k, k))
    g = np.empty(k)
    for b in range(B):
        for i in range(k):
            total = 0.0
            for m in range(R):
                total += J[b, m, i] * r[b, m]
            g[i] = 0.0 if fixed[b, i] else -total
            for j in range(i, k):
                total = 0.0
                if not (fixed[b, i] or fixed[b, j]):
                    for m in range(R):
                        total += J[b, m, i] * J[b, m, j]
                A[i, j] = total
                A[j, i] = total
        largest = A[0, 0]
        for i in range(1, k):
            largest = max(largest, A[i, i])
        for i in range(k):
            A[i, i] += mu[b] * A[i, i] + 1e-12 * (1 + largest)
        _solve_in_place(A, g)
        for i in range(k):
            out[b, i] = 0.0 if fixed[b, i] else g[i]
    return out


@_jit
def _solve_in_place(A, g):
    """``g <- A^-1 g`` by Gaussian elimination with partial pivoting (``A`` is overwritten).

    A zero pivot (a singular matrix) gives ``nan``, which the solver rejects as a step.
    """
    k = g.size
    for c in range(k):
        pivot = c
        for i in range(c + 1, k):
            if abs(A[i, c]) > abs(A[pivot, c]):
                pivot = i
        if A[pivot, c] == 0.0:
            g[:] = np.nan
            return
        if pivot != c:
            for j in range(k):
                A[c, j], A[pivot, j] = A[pivot, j], A[c, j]
            g[c], g[pivot] = g[pivot], g[c]
        for i in range(c + 1, k):
            factor = A[i, c] / A[c, c]
            for j in range(c, k):
                A[i, j] -= factor * A[c, j]
            g[i] -= factor * g[c]
    for i in range(k - 1, -1, -1):
        total = g[i]
        for j in range(i + 1, k):
            total -= A[i, j] * g[j]
        g[i] = total / A[i, i]
