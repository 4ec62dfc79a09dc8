"""The compiled loops of :mod:`kalman.mintime.damped_steps` (numba).

Imported only where numba is installed; compiled with ``error_model="numpy"``,
without ``fastmath``, and cached on disk.  Every loop runs over the members
one at a time (the arrays are those of :mod:`kalman.mintime.damped_steps`).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["accept_loop", "propose_loop", "running_loop"]

_jit = numba.njit(cache=True, error_model="numpy", fastmath=False)


@_jit
def running_loop(r, mu, progress, active, it, tolerance, stall):
    """:func:`kalman.mintime.damped_steps.running`."""
    B, R = r.shape
    count = 0
    out = np.empty(B, dtype=np.int64)
    for b in range(B):
        if not active[b]:
            continue
        largest = 0.0
        for m in range(R):
            value = abs(r[b, m])
            if not (value <= largest):  # larger, or nan (which then stops the member)
                largest = value
            if largest != largest:
                break
        if not (largest > tolerance and mu[b] < 1e8 and it - progress[b] <= stall):
            active[b] = False
            continue
        out[count] = b
        count += 1
    return out[:count]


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


@_jit
def _step(Jb, rb, mu, fixed, A, g):
    """The damped step of one member into ``g`` (``fixed`` entries ``0``)."""
    R, k = Jb.shape
    for i in range(k):
        total = 0.0
        for m in range(R):
            total += Jb[m, i] * rb[m]
        g[i] = 0.0 if fixed[i] else -total
        for j in range(i, k):
            total = 0.0
            if not (fixed[i] or fixed[j]):
                for m in range(R):
                    total += Jb[m, i] * Jb[m, j]
            A[i, j] = total
            A[j, i] = total
    largest = A[0, 0]
    for i in range(1, k):
        largest = max(largest, A[i, i])
    for i in range(k):
        A[i, i] += mu * A[i, i] + 1e-12 * (1 + largest)
    _solve_in_place(A, g)
    for i in range(k):
        if fixed[i]:
            g[i] = 0.0


@_jit
def propose_loop(x, J, r, mu, fixed, lower, idx, bound_set):
    """:func:`kalman.mintime.damped_steps.propose`."""
    k = x.shape[1]
    trial = np.empty((idx.size, k))
    A = np.empty((k, k))
    g = np.empty(k)
    held = np.empty(k, dtype=np.bool_)
    for t in range(idx.size):
        b = idx[t]
        _step(J[b], r[b], mu[b], fixed[b], A, g)
        if bound_set:
            again = False
            for i in range(k):
                held[i] = fixed[b, i] or (lower[i] and x[b, i] <= 0.0 and g[i] < 0.0)
                again = again or (held[i] and not fixed[b, i])
            if again:
                _step(J[b], r[b], mu[b], held, A, g)
        for i in range(k):
            value = x[b, i] + g[i]
            trial[t, i] = max(value, 0.0) if lower[i] else value
    return trial


@_jit
def accept_loop(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it):
    """:func:`kalman.mintime.damped_steps.accept`."""
    for t in range(idx.size):
        b = idx[t]
        total = 0.0
        for m in range(r_new.shape[1]):
            total += r_new[t, m] * r_new[t, m]
        if np.isfinite(total) and total < cost[b]:
            x[b] = trial[t]
            r[b] = r_new[t]
            J[b] = J_new[t]
            cost[b] = total
            mu[b] = max(mu[b] / 5, 1e-12)
            if total < 0.5 * reference[b]:
                reference[b] = total
                progress[b] = it + 1
        else:
            mu[b] *= 6
