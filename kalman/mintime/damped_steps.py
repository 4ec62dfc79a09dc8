"""The iteration of the batched Levenberg--Marquardt solver, compiled where numba is installed.

Each iteration of :func:`kalman.mintime.shooting._levenberg_marquardt`
selects the members still running, forms and solves the damped normal
equations of each, takes the step (clipped at the zero bound, optionally with
an active set there), and accepts or rejects the result member by member.  On
the small systems of the minimum-time search (two to a dozen unknowns) NumPy
spends most of that in per-call overhead, some fifty calls an iteration; the
compiled loops (:mod:`kalman.mintime.damped_step_kernels`) do it one member at
a time, so a member's numbers depend on its own alone.  The NumPy functions
here are the same computations, used where numba is not installed (and tested
against the compiled ones).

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

from functools import cache

import numpy as np

from kalman.codegen.kernels import numba_available

__all__ = ["accept", "propose", "running"]


def _steps_numpy(J: np.ndarray, r: np.ndarray, mu: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """The damped Gauss--Newton steps of a batch, ``(B, k)`` (see the module docstring)."""
    J = np.where(fixed[:, None, :], 0.0, J)  # a fixed unknown takes no part in the step
    A = np.einsum("bri,brj->bij", J, J)
    g = np.einsum("bri,br->bi", J, r)
    diag = np.einsum("bii->bi", A)
    damp = mu[:, None] * diag + 1e-12 * (1 + np.max(diag, axis=1, keepdims=True))
    step = -np.linalg.solve(A + damp[:, :, None] * np.eye(J.shape[2]), g[..., None])[..., 0]
    step[fixed] = 0.0
    return step


def running_numpy(r, mu, progress, active, it: int, tolerance: float, stall: int) -> np.ndarray:
    """Update ``active`` in place and return the running members (:func:`running`)."""
    active &= (np.abs(r).max(axis=1) > tolerance) & (mu < 1e8)
    active &= it - progress <= stall
    return np.flatnonzero(active)


def propose_numpy(x, J, r, mu, fixed, lower, idx, bound_set: bool) -> np.ndarray:
    """The trial points of the members ``idx`` (:func:`propose`)."""
    step = _steps_numpy(J[idx], r[idx], mu[idx], fixed[idx])
    if bound_set:
        held = lower & (x[idx] <= 0.0) & (step < 0.0) & ~fixed[idx]
        rows = np.flatnonzero(held.any(axis=1))
        if rows.size:
            m = idx[rows]
            step[rows] = _steps_numpy(J[m], r[m], mu[m], fixed[m] | held[rows])
    trial = x[idx] + step
    trial[:, lower] = np.maximum(trial[:, lower], 0.0)
    return trial


def accept_numpy(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it: int):
    """Accept or reject the trials of the members ``idx`` in place (:func:`accept`)."""
    cost_new = (r_new * r_new).sum(axis=1)
    good = np.isfinite(cost_new) & (cost_new < cost[idx])
    chosen = idx[good]
    x[chosen] = trial[good]
    r[chosen], J[chosen], cost[chosen] = r_new[good], J_new[good], cost_new[good]
    mu[chosen] = np.maximum(mu[chosen] / 5, 1e-12)
    mu[idx[~good]] *= 6
    better = chosen[cost[chosen] < 0.5 * reference[chosen]]
    reference[better] = cost[better]
    progress[better] = it + 1


@cache
def _compiled():
    """The compiled module, or ``None`` where numba is not installed or cannot compile here."""
    if not numba_available():
        return None
    try:
        from kalman.mintime import damped_step_kernels
    except (ImportError, RuntimeError):  # e.g. no writable cache location for numba
        return None
    return damped_step_kernels


def running(r, mu, progress, active, it: int, tolerance: float, stall: int) -> np.ndarray:
    """Members still running: residual above ``tolerance``, ``mu < 1e8``, progress within ``stall``.

    ``active`` (``(B,)`` bool) is updated in place; returns its indices.
    """
    module = _compiled()
    if module is None:
        return running_numpy(r, mu, progress, active, it, tolerance, stall)
    return module.running_loop(r, mu, progress, active, it, tolerance, stall)


def propose(x, J, r, mu, fixed, lower, idx, bound_set: bool) -> np.ndarray:
    """The trial points ``x + s`` (clipped at ``0`` where ``lower``) of the members ``idx``."""
    module = _compiled()
    if module is None:
        return propose_numpy(x, J, r, mu, fixed, lower, idx, bound_set)
    return module.propose_loop(x, J, r, mu, fixed, lower, idx, bound_set)


def accept(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it: int) -> None:
    """Take each trial that lowers its member's cost; update ``mu`` and the progress record."""
    module = _compiled()
    if module is None:
        accept_numpy(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it)
        return
    module.accept_loop(x, r, J, cost, mu, reference, progress, idx, trial, r_new, J_new, it)
