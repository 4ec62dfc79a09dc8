"""A Chebyshev series of ``G(phi) = int_0^phi asinh(a cos s) ds``, fitted once per shape.

The closed-form Jeffery arcs (:mod:`kalman.mintime.propagators.jeffery_arcs`) need ``G`` at
both ends of every arc.  Their NumPy path evaluates it by a Gauss--Legendre
panel, some twenty ``cos`` and ``asinh`` per value; the compiled chain of
:mod:`kalman.mintime.propagators.jeffery_kernels` evaluates instead a Chebyshev series
of the same function, a few dozen multiply-adds by Clenshaw's recurrence
(:func:`~kalman.mintime.propagators.jeffery_kernels.asinh_cos_series_value`, on
arrays here and on scalars there).

``G`` is odd with ``G(phi + pi) = -G(phi)``, so one panel ``|phi| <= pi/2``
suffices, where ``G`` has only odd Chebyshev terms in ``x = phi/(pi/2)``:
``G = x sum_k g_k V_k(2x^2 - 1)`` with ``V_0 = 1``, ``V_1 = 2t - 1`` and
``V_{k+1} = 2t V_k - V_{k-1}`` (``T_{2k+1}(x) = x V_k(2x^2 - 1)``).  The
integrand is interpolated at Chebyshev points to a degree chosen from the
distance of its complex singularities (``cos s = +- i/a``) to the panel and
integrated term by term.  Those singularities lie on the Bernstein ellipse of
parameter ``rho``, so the coefficients decay like ``rho^-(2k+1)`` (times a
decreasing algebraic factor): the envelope ``C rho^-(2k+1)``, with ``C`` the
largest ``|g_k| rho^(2k+1)`` among the coefficients above rounding, bounds the
dropped ones, and the series is cut where the geometric sum of that envelope
falls below :data:`TAIL`, relative to ``max |G| = G(pi/2)``.  (The computed
coefficients themselves end in a floor of rounding noise near ``1e-18`` and
cannot be summed for the bound.)  Each fit is then compared with the
Gauss--Legendre panel on a grid (:attr:`AsinhCosSeries.gap`) and refused
above :data:`GAP`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
from numpy.polynomial import chebyshev

from kalman.mintime.propagators.jeffery_arcs import asinh_cos_integral
from kalman.mintime.propagators.jeffery_kernels import asinh_cos_series_value

__all__ = ["AsinhCosSeries", "asinh_cos_series", "evaluate_series"]

#: the dropped coefficients sum to at most this, relative to ``max |G|``
TAIL = 1e-17
#: largest accepted gap to the Gauss--Legendre panel on the check grid, relative to ``max |G|``
GAP = 1e-14
#: points of the check grid on ``[0, pi/2]``
CHECK_POINTS = 1001
#: largest degree fitted (shapes closer to a needle fall back to the panel)
MAX_DEGREE = 2000


@dataclass(frozen=True)
class AsinhCosSeries:
    """The odd Chebyshev series of ``G`` for one ``a`` (see the module docstring).

    Attributes
    ----------
    a : float
    coefficients : numpy.ndarray
        ``g_k``, the coefficients of ``T_{2k+1}(phi/(pi/2))``.
    tail : float
        Sum of the ``|g_k|`` dropped, relative to ``max |G|``: the truncation bound.
    gap : float
        Largest difference to the Gauss--Legendre panel on the check grid,
        relative to ``max |G|`` (rounding of both evaluations included).
    """

    a: float
    coefficients: np.ndarray
    tail: float
    gap: float


def _ellipse(a: float) -> float:
    """``rho`` of the Bernstein ellipse of ``|phi| <= pi/2`` through the nearest singularity."""
    d = math.asinh(1.0 / a)  # cos s = +- i/a at s = +-pi/2 +- i d
    z = complex(1.0, d / (math.pi / 2))
    w = complex(np.sqrt(z * z - 1))
    return max(abs(z + w), abs(z - w))


def _degree(rho: float) -> int:
    """Interpolation degree for an error far below :data:`TAIL`."""
    n = int(math.ceil(-math.log(TAIL * 1e-3) / math.log(rho)))
    return min(max(n + 8, 16), MAX_DEGREE)


def evaluate_series(series: AsinhCosSeries, phase: np.ndarray) -> np.ndarray:
    """``G(phase)`` from the series, on arrays.

    The evaluation is :func:`kalman.mintime.propagators.jeffery_kernels.asinh_cos_series_value`,
    the text the compiled chains run on scalars.
    """
    return asinh_cos_series_value(np.asarray(phase, dtype=float), series.coefficients)


@cache
def asinh_cos_series(a: float) -> AsinhCosSeries | None:
    """The fitted series for ``a > 0`` (cached per value), or ``None`` if it fails its check."""
    a = float(a)
    if not (math.isfinite(a) and a > 0):
        return None
    rho = _ellipse(a)
    n = _degree(rho)
    if n >= MAX_DEGREE:
        return None
    integrand = chebyshev.chebinterpolate(lambda x: np.arcsinh(a * np.cos(x * np.pi / 2)), n)
    full = chebyshev.chebint(integrand, lbnd=0) * (np.pi / 2)  # G in x = phi/(pi/2)
    odd = full[1::2].copy()
    scale = float(asinh_cos_integral(np.array([np.pi / 2]), a)[0])
    decay = rho ** -(2.0 * np.arange(odd.size) + 1)  # the envelope's shape, rho^-(2k+1)
    resolved = np.abs(odd) > 1e-13 * scale  # well above the rounding floor
    envelope = float(np.max(np.abs(odd[resolved]) / decay[resolved]))
    tails = envelope * decay / (1 - rho**-2) / scale  # tails[k] bounds sum_{i >= k} |g_i|
    below = np.flatnonzero(tails <= TAIL)
    if below.size == 0:
        return None
    kept = int(below[0])
    tail = float(tails[kept])
    series = AsinhCosSeries(a, odd[:kept], tail, 0.0)
    grid = np.linspace(0.0, np.pi / 2, CHECK_POINTS)
    gap = float(np.max(np.abs(evaluate_series(series, grid) - asinh_cos_integral(grid, a))))
    series = AsinhCosSeries(a, odd[:kept], tail, gap / scale)
    return series if series.gap <= GAP else None
