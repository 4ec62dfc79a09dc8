"""The spread ``sigma_e = sqrt(sum_j Var z_j)`` of a cloud of endpoints, and ratios of spreads.

Both come with distribution-free confidence intervals by the delta method, so
a Monte Carlo estimate is reported as evidence with its uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kalman.errors import ParameterError
from kalman.systems.system import numeric_parameter

__all__ = ["SPREAD_METHOD", "Spread", "SpreadRatio", "spread", "spread_ratio"]

SPREAD_METHOD = (
    "sigma_e^2 = sum of the sample variances (ddof 1); normal interval for log sigma_e "
    "at the requested level, by the delta method with the sample variance of the squared "
    "deviations (distribution free, asymptotic in n)"
)


@dataclass(frozen=True)
class Spread:
    """The endpoint spread ``sigma_e = sqrt(sum_j Var z_j)`` with a confidence interval.

    Attributes
    ----------
    sigma, low, high : float
        The estimate and the interval (``low <= sigma <= high``).
    variance : float
        ``sigma**2``.
    variance_se : float
        Asymptotic standard error of ``variance``.
    n : int
        Number of realisations.
    confidence : float
        Level of the interval.
    method : str
    """

    sigma: float
    low: float
    high: float
    variance: float
    variance_se: float
    n: int
    confidence: float
    method: str = SPREAD_METHOD


def _squared_deviations(positions: object) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[0] < 2:
        raise ParameterError(f"positions: must have shape (n >= 2, k), got {np.shape(positions)}")
    if not np.all(np.isfinite(p)):
        raise ParameterError("positions: must be finite")
    n = p.shape[0]
    return ((p - p.mean(axis=0)) ** 2).sum(axis=1) * (n / (n - 1))


def _quantile(confidence: float) -> float:
    from scipy.stats import norm

    level = numeric_parameter("confidence", confidence)
    if not 0 < level < 1:
        raise ParameterError(f"confidence: must lie in (0, 1), got {level!r}")
    return float(norm.ppf(0.5 + level / 2))


def spread(positions: object, confidence: float = 0.95) -> Spread:
    """The spread ``sigma_e = sqrt(sum_j Var z_j)`` of endpoints ``positions`` (shape ``(n, k)``).

    ``sigma_e^2 = sum_j Var z_j`` uses the unbiased sample variances.  The
    interval is ``exp(log sigma_e +- z s / (2 sigma_e^2))`` with ``s`` the
    standard error of the mean of the squared deviations ``q_i = |z_i - zbar|^2``
    (delta method, valid for any distribution with finite fourth moments).
    """
    q = _squared_deviations(positions)
    z = _quantile(confidence)
    variance = float(q.mean())
    se = float(q.std(ddof=1) / math.sqrt(q.size))
    sigma = math.sqrt(variance)
    if variance == 0:
        return Spread(0.0, 0.0, 0.0, 0.0, 0.0, q.size, confidence)
    half = z * se / (2 * variance)
    return Spread(
        sigma, sigma * math.exp(-half), sigma * math.exp(half), variance, se, q.size, confidence
    )


@dataclass(frozen=True)
class SpreadRatio:
    """``sigma_e(a) / sigma_e(b)`` with a confidence interval.

    ``paired`` tells whether realisation ``i`` of both ensembles shares its
    noise (common random numbers); the interval accounts for the correlation.
    """

    value: float
    low: float
    high: float
    confidence: float
    paired: bool


def spread_ratio(
    numerator: object, denominator: object, confidence: float = 0.95, *, paired: bool = True
) -> SpreadRatio:
    """Ratio of the spreads of two sets of endpoints, with a delta-method interval.

    ``log(sigma_a / sigma_b) = (log S_a - log S_b) / 2`` with ``S`` the mean of
    ``q``; its variance is estimated by the sample variance of
    ``(q_a,i / S_a - q_b,i / S_b) / 2`` over ``n`` when ``paired`` (the pairs
    must be independent of one another, each pair may share noise), or by the
    sum of the two separate variances otherwise.
    """
    qa, qb = _squared_deviations(numerator), _squared_deviations(denominator)
    z = _quantile(confidence)
    sa, sb = float(qa.mean()), float(qb.mean())
    if sa == 0 or sb == 0:
        raise ParameterError("numerator, denominator: spreads must be positive for a ratio")
    if paired:
        if qa.size != qb.size:
            raise ParameterError(f"paired: needs equal sizes, got {qa.size} and {qb.size}")
        var = float(np.var(qa / sa - qb / sb, ddof=1)) / (4 * qa.size)
    else:
        var = (
            float(np.var(qa / sa, ddof=1)) / qa.size + float(np.var(qb / sb, ddof=1)) / qb.size
        ) / 4
    value = math.sqrt(sa / sb)
    half = z * math.sqrt(var)
    return SpreadRatio(value, value * math.exp(-half), value * math.exp(half), confidence, paired)
