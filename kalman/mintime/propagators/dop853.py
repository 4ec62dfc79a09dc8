"""A compiled DOP853 for the integrated arcs: each element of a batch on its own steps.

:class:`kalman.mintime.propagators.integrated_arcs.IntegratedArcs` integrates the
Hamiltonian field of a general system (and its variational equation) over many short
arcs.  SciPy's ``solve_ivp`` spends most of that time in its Python step loop, so
this module prints the same method, Dormand and Prince's explicit Runge--Kutta
pair of order 8(5,3) with its dense output of order 7 (Hairer, Nørsett and Wanner
1993, Sec. II.10), as a loop (:func:`integrate`) that numba compiles once for every
system (:func:`compiled_integrator`, cached on disk beside this file).  The field is
each system's compiled kernel
(:func:`kalman.mintime.propagators.arc_fields.kernel_source`), passed as a
first-class function argument.

The method is SciPy's: its coefficients
(``scipy.integrate._ivp.dop853_coefficients``), its initial step (Hairer et al.
1993, Sec. II.4), its error norm (the fifth- and third-order estimates combined),
its step control (safety 0.9, factors in ``[0.2, 10]``, exponent ``-1/8``, no growth
after a rejected step) and its smallest step (ten spacings of the floats at ``t``).
Three things differ, all by design:

* every element of the batch is integrated on its own steps, its error measured
  on its own components, so an element's result does not depend on the others in
  its batch (SciPy's batch shares one step sequence, controlled by all elements);
* an arc of zero duration (the padding of a shorter sequence in a batch) is its start
  without steps, where its field is finite and its singular control in the band (the
  steps would leave it there, bit for bit);
* an element whose singular control leaves its domain or the abandon band, or whose
  step falls below the smallest one, or which takes more than :data:`MAX_STEPS`
  steps, is ``nan`` at every sample and the others are unaffected (SciPy's batch
  fails as a whole and is integrated again element by element).

The loop reads and writes arrays only, in a subset of Python that numba compiles; run
by the interpreter on a plain-Python kernel it gives the same bits.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np

from kalman.runtime.compile_lock import compile_lock, dispatcher_lock, function_key

__all__ = [
    "MAX_STEPS",
    "bound_kernel",
    "coefficients",
    "compiled_integrator",
    "integrate",
    "integrator_call",
]

#: the most steps one element may take over ``s in [0, 1]`` before it is given up (``nan``)
MAX_STEPS = 100_000


@functools.cache
def coefficients() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(A, E3, E5, D)`` of DOP853, SciPy's arrays (``A`` extended to the 16 stages of its
    dense output).  The nodes ``C`` are not needed: the fields integrated are autonomous."""
    from scipy.integrate._ivp import dop853_coefficients as c

    return tuple(np.ascontiguousarray(a, dtype=float) for a in (c.A, c.E3, c.E5, c.D))


def _rate(kernel, y, K, s, element) -> bool:
    """``K[s] = tau (F(w), DF(w) Psi)`` at ``y = (w, Psi)``; ``False`` where the element is lost.

    ``element`` is ``(W, U, S, P, F, DF, US, tau, lo, hi, watched, variational)``: the
    kernel's one-row buffers and arguments, the arc's duration, the abandon band and
    whether the singular control is watched, and whether ``Psi`` is integrated.
    """
    W, U, S, P, F, DF, US, tau, lo, hi, watched, variational = element
    m = W.shape[1]
    for i in range(m):
        W[0, i] = y[i]
    kernel(W, U, S, P, F, DF, US, variational)
    if watched and not (np.isfinite(US[0]) and US[0] >= lo and US[0] <= hi):  # lost
        return False
    for i in range(m):
        K[s, i] = tau * F[0, i]
    if variational:
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for k in range(m):
                    acc += DF[0, i, k] * y[m + k * m + j]
                K[s, m + i * m + j] = tau * acc
    return True


def _finite(K) -> bool:
    """Whether the rate ``K[0]`` is finite."""
    for i in range(K.shape[1]):
        if not np.isfinite(K[0, i]):
            return False
    return True


def _stages(kernel, first, last, y, h, K, A, ys, element) -> bool:
    """The stages ``first <= s < last``: ``K[s] = f(y + h sum_j A[s, j] K[j])``."""
    N = y.size
    for s in range(first, last):
        for i in range(N):
            ys[i] = 0.0
        for j in range(s):
            a = A[s, j]
            if a == 0.0:  # a zero of the tableau adds nothing
                continue
            for i in range(N):
                ys[i] += K[j, i] * a
        for i in range(N):
            ys[i] = y[i] + ys[i] * h
        if not _rate(kernel, ys, K, s, element):
            return False
    return True


def _rms(v, scale) -> float:
    acc = 0.0
    for i in range(v.size):
        q = v[i] / scale[i]
        acc += q * q
    return np.sqrt(acc / v.size)


def _initial_step(kernel, y, K, ys, scale, work, rtol, atol, element) -> float:
    """Hairer et al. (1993, II.4), as SciPy's: ``K[0] = f(y)``, then a probe ``K[1]``; ``-1`` if lost."""
    N = y.size
    if not _rate(kernel, y, K, 0, element):
        return -1.0
    for i in range(N):
        scale[i] = atol + abs(y[i]) * rtol
    d0, d1 = _rms(y, scale), _rms(K[0], scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, 1.0)
    for i in range(N):
        ys[i] = y[i] + h0 * K[0, i]
    if not _rate(kernel, ys, K, 1, element):
        return -1.0
    for i in range(N):
        work[i] = K[1, i] - K[0, i]
    d2 = _rms(work, scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(min(100.0 * h0, h1), 1.0)


def _error(K, y, y_new, h_abs, scale, E3, E5, rtol, atol) -> float:
    """SciPy's DOP853 error norm: the fifth- and third-order estimates combined."""
    N = y.size
    n5 = 0.0
    n3 = 0.0
    for i in range(N):
        scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        a5 = 0.0
        a3 = 0.0
        for j in range(13):
            a5 += K[j, i] * E5[j]
            a3 += K[j, i] * E3[j]
        a5 /= scale[i]
        a3 /= scale[i]
        n5 += a5 * a5
        n3 += a3 * a3
    if n5 == 0.0 and n3 == 0.0:
        return 0.0
    return h_abs * n5 / np.sqrt((n5 + 0.01 * n3) * N)


def _dense(y, y_new, h, K, D, Fd) -> None:
    """The coefficients ``Fd`` of the step's interpolant of order 7 (SciPy's ``Dop853DenseOutput``)."""
    N = y.size
    for i in range(N):
        delta = y_new[i] - y[i]
        Fd[0, i] = delta
        Fd[1, i] = h * K[0, i] - delta
        Fd[2, i] = 2.0 * delta - h * (K[12, i] + K[0, i])
    for r in range(4):
        for i in range(N):
            Fd[3 + r, i] = 0.0
        for j in range(16):
            a = D[r, j]
            for i in range(N):
                Fd[3 + r, i] += a * K[j, i]
        for i in range(N):
            Fd[3 + r, i] *= h


def integrate(
    kernel, W0, U, S, P, TAU, SEVAL, OUT, variational, rtol, atol, watched, lo, hi,
    A, E3, E5, D, max_steps,
) -> None:  # fmt: skip
    """Integrate every element of the batch over ``s in [0, 1]``; ``OUT[k, b]`` at ``SEVAL[k]``.

    ``y = (w, Psi)`` with ``Psi(0) = I`` when ``variational`` (else ``y = w``), the rate
    ``tau (F(w), DF(w) Psi)`` from ``kernel``.  ``SEVAL`` is sorted in ``[0, 1]``.  A lost
    element (see the module docstring) is ``nan`` at every sample.
    """
    B, m = W0.shape
    N = OUT.shape[2]
    n_eval = SEVAL.size
    W, F, DF = np.empty((1, m)), np.empty((1, m)), np.empty((1, m, m))
    Uk, Sk, US = np.empty(1), np.empty(1, dtype=np.bool_), np.empty(1)
    K, Fd = np.empty((16, N)), np.empty((7, N))
    y, y_new, ys = np.empty(N), np.empty(N), np.empty(N)
    scale, work = np.empty(N), np.empty(N)
    for b in range(B):
        Uk[0] = U[b]
        Sk[0] = S[b]
        element = (W, Uk, Sk, P, F, DF, US, TAU[b], lo, hi, watched[b], variational)
        for i in range(N):
            y[i] = W0[b, i] if i < m else 0.0
        if variational:
            for i in range(m):
                y[m + i * m + i] = 1.0
        k = 0
        while k < n_eval and SEVAL[k] <= 0.0:
            for i in range(N):
                OUT[k, b, i] = y[i]
            k += 1
        if TAU[b] == 0.0:
            # an arc of no duration is its start (a padded arc of a shorter sequence), as the
            # steps would give it: lost where its field is not finite or leaves the band
            ok = _rate(kernel, y, K, 0, element) and _finite(K)
            for j in range(0 if not ok else k, n_eval):
                for i in range(N):
                    OUT[j, b, i] = y[i] + 0.0 if ok else np.nan
            continue
        h_abs = _initial_step(kernel, y, K, ys, scale, work, rtol, atol, element)
        ok = h_abs >= 0.0
        t = 0.0
        steps = 0
        while ok and t < 1.0:
            steps += 1
            min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
            ok = steps <= max_steps
            rejected = False
            accepted = False
            h = 0.0
            t_new = t
            h_abs = max(h_abs, min_step)  # as SciPy: a carried step is raised to the smallest
            while ok and not accepted:
                if h_abs < min_step:
                    ok = False
                    break
                t_new = min(t + h_abs, 1.0)
                h = t_new - t
                h_abs = abs(h)
                # stages 1..12; the last is at y_new = y + h sum(B K), K[12] = f(t + h, y_new)
                ok = _stages(kernel, 1, 13, y, h, K, A, ys, element)
                if not ok:
                    break
                error = _error(K, y, ys, h_abs, scale, E3, E5, rtol, atol)
                if error < 1.0:
                    factor = 10.0 if error == 0.0 else min(10.0, 0.9 * error ** (-1.0 / 8.0))
                    h_abs *= min(1.0, factor) if rejected else factor
                    accepted = True
                else:
                    factor = 0.9 * error ** (-1.0 / 8.0)
                    h_abs *= factor if factor > 0.2 else 0.2  # 0.2 also for a nan error
                    rejected = True
            if not ok:
                break
            for i in range(N):
                y_new[i] = ys[i]
            if k < n_eval and SEVAL[k] <= t_new:  # the dense output of the step
                ok = _stages(kernel, 13, 16, y, h, K, A, ys, element)
                if not ok:
                    break
                _dense(y, y_new, h, K, D, Fd)
                while k < n_eval and SEVAL[k] <= t_new:
                    if SEVAL[k] == t_new:
                        for i in range(N):
                            OUT[k, b, i] = y_new[i]
                    else:
                        x = (SEVAL[k] - t) / h
                        for i in range(N):
                            v = 0.0
                            for q in range(7):
                                v += Fd[6 - q, i]
                                v *= x if q % 2 == 0 else 1.0 - x
                            OUT[k, b, i] = v + y[i]
                    k += 1
            t = t_new
            for i in range(N):
                y[i] = y_new[i]
                K[0, i] = K[12, i]
        if not ok:
            for j in range(OUT.shape[0]):
                for i in range(N):
                    OUT[j, b, i] = np.nan


def _signatures():
    """``(kernel, integrate)`` numba signatures; the kernel is a first-class function argument."""
    from numba import types

    f1, f2, f3, b1 = (
        types.float64[::1],
        types.float64[:, ::1],
        types.float64[:, :, ::1],
        types.boolean[::1],
    )
    kernel = types.void(f2, f1, b1, f1, f2, f3, f1, types.boolean)
    whole = types.void(
        types.FunctionType(kernel), f2, f1, b1, f1, f1, f1, f3, types.boolean, types.float64,
        types.float64, b1, types.float64, types.float64, f2, f1, f1, f2, types.int64,
    )  # fmt: skip
    return kernel, whole


@functools.cache
def compiled_integrator() -> tuple[Callable, object] | None:
    """``(integrate, kernel signature)``: :func:`integrate` compiled by numba once for every
    system (cached on disk beside this file), or ``None`` without numba or a cache location.

    The field kernel is an argument of type ``FunctionType(kernel signature)``: a kernel
    compiled for that signature (``dispatcher.compile(signature)``) is called through
    its address, so a new system compiles its kernel only, never this loop.
    """
    try:
        import numba
        from numba.extending import register_jitable
    except ImportError:
        return None
    try:
        for function in (_rate, _finite, _stages, _rms, _initial_step, _error, _dense):
            register_jitable(error_model="numpy", fastmath=False)(function)
        kernel, whole = _signatures()
        jit = numba.njit(whole, cache=True, error_model="numpy", fastmath=False)
        with compile_lock(function_key(integrate)):  # one process compiles, the others load
            return jit(integrate), kernel
    except Exception:  # noqa: BLE001 - no cache location, or numba cannot type it: SciPy's
        return None


def bound_kernel(kernel: Callable, signature: object) -> object:
    """``kernel`` compiled for ``signature``, as the loop's first-class function argument.

    numba looks up a dispatcher's compiled address at every call of the loop (about 0.1 ms);
    the address is read here once and handed over through numba's wrapper address protocol.
    The dispatcher itself where that fails (the same calls, each with the lookup).
    """
    with dispatcher_lock(kernel):
        kernel.compile(signature)
    try:
        from numba.core.types import WrapperAddressProtocol
        from numba.experimental.function_type import _get_wrapper_address

        address = _get_wrapper_address(kernel, signature)
    except Exception:  # noqa: BLE001 - another numba: the dispatcher
        return kernel

    class Bound(WrapperAddressProtocol):
        def __wrapper_address__(self) -> int:
            return address

        def signature(self) -> object:
            return signature

    bound = Bound()
    bound.dispatcher = kernel  # keeps the compiled code (and its address) alive
    return bound


def integrator_call(
    integrate: Callable,
    kernel: Callable,
    w0: np.ndarray,
    control: np.ndarray,
    singular: np.ndarray,
    parameters: np.ndarray,
    tau: np.ndarray,
    s_eval: np.ndarray,
    variational: bool,
    tolerance: float,
    watched: np.ndarray,
    band: tuple[float, float],
) -> tuple[np.ndarray, np.ndarray | None]:
    """The compiled ``integrate`` with the field ``kernel`` on a batch: ``(w, Psi)`` at ``s_eval``.

    ``w0`` is ``(B, m)``; the result is ``(len(s_eval), B, m)`` and, with
    ``variational``, ``(len(s_eval), B, m, m)`` (``None`` without).  ``watched``
    marks the elements whose singular control must stay in ``band`` (closed); a lost
    element is ``nan``.
    """
    B, m = w0.shape
    N = m + m * m if variational else m
    out = np.full((len(s_eval), B, N), np.nan)  # a sample outside [0, 1] is never written
    A, E3, E5, D = coefficients()
    integrate(
        kernel,
        np.ascontiguousarray(w0, dtype=float),
        np.ascontiguousarray(control, dtype=float),
        np.ascontiguousarray(singular, dtype=bool),
        parameters,
        np.ascontiguousarray(tau, dtype=float),
        np.ascontiguousarray(s_eval, dtype=float),
        out,
        variational,
        tolerance,
        tolerance,
        np.ascontiguousarray(watched, dtype=bool),
        float(band[0]),
        float(band[1]),
        A, E3, E5, D,
        np.int64(MAX_STEPS),
    )  # fmt: skip
    ws = out[:, :, :m]
    Psis = out[:, :, m:].reshape(len(s_eval), B, m, m) if variational else None
    return ws, Psis
