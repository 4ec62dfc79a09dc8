"""Levenberg--Marquardt steps of a batch, compiled where numba is installed.

Each iteration of the batched solver of :mod:`kalman.numerics.shooting` forms
the damped normal equations of every active member and solves them.  On the
small systems of the minimum-time search (two to a dozen unknowns) NumPy's
batched ``einsum`` and ``solve`` cost mostly per-call overhead; the compiled
loop forms and solves one member at a time, so a member's step depends on its
own numbers only (:mod:`kalman.numerics.damped_step_kernels`).
:func:`damped_steps_numpy` is the same computation in NumPy, used where numba
is not installed (and tested against the compiled one).

Notes
-----
``J`` is ``(B, R, k)`` (residual rows by unknowns), ``r`` ``(B, R)``, ``mu``
``(B,)`` the damping of each member and ``fixed`` ``(B, k)`` the unknowns that
do not move.  With ``J`` restricted to the free columns (the fixed ones set to
zero), the step ``s`` solves ``(A + diag(d)) s = -J^T r`` with ``A = J^T J``
and ``d = mu diag(A) + 1e-12 (1 + max diag(A))``; its fixed entries are ``0``.
"""

from __future__ import annotations

import numpy as np

from kalman.numerics.kernels import numba_available

__all__ = ["damped_steps", "damped_steps_numpy"]


def damped_steps_numpy(J: np.ndarray, r: np.ndarray, mu: np.ndarray, fixed: np.ndarray):
    """The damped Gauss--Newton steps of a batch, ``(B, k)`` (see the module docstring)."""
    J = np.where(fixed[:, None, :], 0.0, J)  # a fixed unknown takes no part in the step
    A = np.einsum("bri,brj->bij", J, J)
    g = np.einsum("bri,br->bi", J, r)
    diag = np.einsum("bii->bi", A)
    damp = mu[:, None] * diag + 1e-12 * (1 + np.max(diag, axis=1, keepdims=True))
    step = -np.linalg.solve(A + damp[:, :, None] * np.eye(J.shape[2]), g[..., None])[..., 0]
    step[fixed] = 0.0
    return step


def damped_steps(J: np.ndarray, r: np.ndarray, mu: np.ndarray, fixed: np.ndarray) -> np.ndarray:
    """:func:`damped_steps_numpy`, by the compiled loop where numba is installed."""
    if not numba_available():
        return damped_steps_numpy(J, r, mu, fixed)
    from kalman.numerics.damped_step_kernels import damped_steps_loop

    return damped_steps_loop(
        np.ascontiguousarray(J, dtype=float), np.ascontiguousarray(r, dtype=float),
        np.ascontiguousarray(mu, dtype=float), np.ascontiguousarray(fixed, dtype=np.bool_),
    )  # fmt: skip
