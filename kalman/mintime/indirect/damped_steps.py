"""The iteration of the batched Levenberg--Marquardt solver, compiled where numba is installed.

Each iteration of :func:`kalman.mintime.indirect.shooting._levenberg_marquardt`
selects the members still running, forms and solves the damped normal
equations of each, takes the step (clipped at the zero bound, optionally with
an active set there), and accepts or rejects the result member by member.  On
the small systems of the minimum-time search (two to a dozen unknowns) NumPy
would spend most of that in per-call overhead, some fifty calls an iteration;
three loops over the members do it one member at a time instead, so a member's
numbers depend on its own alone.

The loops are written once, in the subset of Python that numba compiles: where
numba is installed they run compiled (``error_model="numpy"``, no ``fastmath``,
cached on disk next to this file or in numba's user cache directory), elsewhere
the same functions run as plain Python, with the same operations in the same
order (the tests compare the two bit for bit).

Notes
-----
``x`` is ``(B, k)`` (members by unknowns), ``r`` ``(B, R)`` and ``J`` ``(B, R,
k)`` the residuals and their Jacobian, ``mu`` ``(B,)`` the damping, ``fixed``
``(B, k)`` the unknowns that do not move, ``lower`` ``(k,)`` those kept ``>=
0``; ``idx`` indexes the members running.  With ``J`` restricted to the free
columns (the fixed ones set to zero), a step ``s`` solves ``(A + diag(d)) s =
-J^T r`` with ``A = J^T J`` and ``d = mu diag(A) + 1e-12 (1 + max diag(A))``; its
fixed entries are ``0``.  With ``bound_set``, the entries at ``0`` whose step
points below it are held there and the step is solved again without them.  A
trial is accepted when its cost ``|r|^2`` is finite and lower: then ``mu``
shrinks five-fold (to ``1e-12`` at least), else it grows six-fold; a member
whose cost halves relative to its reference records the iteration (``progress``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from kalman.runtime.compile_lock import locked_first_call

__all__ = ["accept", "propose", "running"]

#: numba's options for every loop of this module (the roundings of the plain text)
JIT_OPTIONS = {"error_model": "numpy", "fastmath": False}


def running_loop(r, mu, progress, active, it, tolerance, stall):
    """:func:`running`, one member at a time."""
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
            for i in range(k):
                g[i] = np.nan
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


def _step(Jb, rb, mu, fixed, A, g):
    """The damped step of one member into ``g`` (``fixed`` entries ``0``; see the module docstring)."""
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


def propose_loop(x, J, r, mu, fixed, lower, idx, bound_set):
    """:func:`propose`, one member at a time."""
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


def accept_loop(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it):
    """:func:`accept`, one member at a time."""
    R, k = J.shape[1], J.shape[2]
    for t in range(idx.size):
        b = idx[t]
        total = 0.0
        for m in range(r_new.shape[1]):
            total += r_new[t, m] * r_new[t, m]
        if np.isfinite(total) and total < cost[b]:
            for i in range(x.shape[1]):
                x[b, i] = trial[t, i]
            for m in range(R):
                r[b, m] = r_new[t, m]
                for i in range(k):
                    J[b, m, i] = J_new[t, m, i]
            cost[b] = total
            mu[b] = max(mu[b] / 5, 1e-12)
            if total < 0.5 * reference[b]:
                reference[b] = total
                progress[b] = it + 1
        else:
            mu[b] *= 6


class _Loops(NamedTuple):
    """The three loops, compiled or as plain Python."""

    running: Callable
    propose: Callable
    accept: Callable


#: the loops as written, run where numba is missing
PLAIN = _Loops(running_loop, propose_loop, accept_loop)


@functools.cache
def _compiled() -> _Loops | None:
    """The loops compiled by numba (cached on disk), or ``None`` where numba is missing or cannot cache."""
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError:
        return None
    try:
        for function in (_solve_in_place, _step):
            register_jitable(**JIT_OPTIONS)(function)
        jit = numba.njit(cache=True, **JIT_OPTIONS)
        loops = (running_loop, propose_loop, accept_loop)
        return _Loops(*(locked_first_call(jit(loop)) for loop in loops))
    except RuntimeError:  # e.g. no writable cache location for numba
        return None


def _loops() -> _Loops:
    return _compiled() or PLAIN


def running(r, mu, progress, active, it: int, tolerance: float, stall: int) -> np.ndarray:
    """Members still running: residual above ``tolerance``, ``mu < 1e8``, progress within ``stall``.

    ``active`` (``(B,)`` bool) is updated in place; returns its indices.
    """
    return _loops().running(r, mu, progress, active, it, tolerance, stall)


def propose(x, J, r, mu, fixed, lower, idx, bound_set: bool) -> np.ndarray:
    """The trial points ``x + s`` (clipped at ``0`` where ``lower``) of the members ``idx``."""
    return _loops().propose(x, J, r, mu, fixed, lower, idx, bound_set)


def accept(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it: int) -> None:
    """Take each trial that lowers its member's cost; update ``mu`` and the progress record."""
    _loops().accept(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it)
