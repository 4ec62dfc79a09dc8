"""Exponential polynomials in two variables, with exact products and integrals.

An :class:`ExponentialSum` is a finite sum

    sum c * t^k exp(lam t) * s^m exp(mu s)

with coefficients ``c`` free of ``t`` and ``s``, stored as a mapping from the
exponents ``(k, lam, m, mu)`` to ``c``.  Sines and cosines of linear arguments
are such sums once written as exponentials, and the class is closed under
sums, products and integration ``int_s^t ... d sigma`` (the primitive of
``x^k exp(lam x)`` is again one), so the transition matrix of a triangular
linear system with such coefficients and its Gramian are computed term by
term, without expanding large expressions (the variation-of-constants formula,
e.g. Brockett 1970, *Finite Dimensional Linear Systems*, ch. 1).

Every coefficient and every exponent is kept expanded, so that equal exponents
are recognised as one key.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import sympy as sp

from kalman.errors import KalmanError

__all__ = ["ExponentialSum"]

#: exponents ``(k, lam, m, mu)`` of one term ``t^k exp(lam t) s^m exp(mu s)``
Exponents = tuple[int, sp.Expr, int, sp.Expr]


def _collect(terms: Iterable[tuple[Exponents, sp.Expr]]) -> dict[Exponents, sp.Expr]:
    """Terms with equal exponents added (coefficients expanded); zero coefficients dropped."""
    grouped: dict[Exponents, list[sp.Expr]] = {}
    for key, coeff in terms:
        grouped.setdefault(key, []).append(coeff)
    out = {}
    for key, coeffs in grouped.items():
        total = sp.expand(sp.Add(*coeffs))
        if total != 0:
            out[key] = total
    return out


def _primitive(k: int, lam: sp.Expr) -> list[tuple[int, sp.Expr]]:
    """``P`` with ``int x^k exp(lam x) dx = exp(lam x) sum_j c_j x^j`` as ``[(j, c_j), ...]``."""
    if lam == 0:
        return [(k + 1, sp.Rational(1, k + 1))]
    return [
        (k - j, (-1) ** j * sp.factorial(k) / sp.factorial(k - j) / lam ** (j + 1))
        for j in range(k + 1)
    ]


def _definite(k: int, lam: sp.Expr, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
    """``int_lower^upper x^k exp(lam x) dx``."""
    return sp.Add(
        *(
            c * (upper**j * sp.exp(lam * upper) - lower**j * sp.exp(lam * lower))
            for j, c in _primitive(k, lam)
        )
    )


@dataclass(frozen=True)
class ExponentialSum:
    """``sum c t^k exp(lam t) s^m exp(mu s)``, by exponents ``(k, lam, m, mu)``.

    Attributes
    ----------
    terms : Mapping
        Coefficient of each exponent tuple; no coefficient is zero.
    """

    terms: Mapping[Exponents, sp.Expr] = field(default_factory=dict)

    @classmethod
    def constant(cls, value: object) -> ExponentialSum:
        """The constant ``value``."""
        value = sp.expand(sp.sympify(value))
        return cls({} if value == 0 else {(0, sp.S.Zero, 0, sp.S.Zero): value})

    @classmethod
    def in_t(cls, basis: Mapping[tuple[int, sp.Expr], sp.Expr]) -> ExponentialSum:
        """``sum c t^k exp(lam t)`` from ``{(k, lam): c}``."""
        return cls(_collect(((k, lam, 0, sp.S.Zero), c) for (k, lam), c in basis.items()))

    def __add__(self, other: ExponentialSum) -> ExponentialSum:
        return ExponentialSum(_collect([*self.terms.items(), *other.terms.items()]))

    def __mul__(self, other: ExponentialSum) -> ExponentialSum:
        return ExponentialSum(
            _collect(
                (
                    (k1 + k2, sp.expand(l1 + l2), m1 + m2, sp.expand(u1 + u2)),
                    c1 * c2,
                )
                for (k1, l1, m1, u1), c1 in self.terms.items()
                for (k2, l2, m2, u2), c2 in other.terms.items()
            )
        )

    def scaled(self, factor: object) -> ExponentialSum:
        """``factor`` (free of ``t`` and ``s``) times this sum."""
        factor = sp.sympify(factor)
        return ExponentialSum(_collect((key, factor * c) for key, c in self.terms.items()))

    def integral_from_s(self) -> ExponentialSum:
        """``int_s^t`` of this sum with ``t`` renamed ``sigma``, as a sum in ``t`` and ``s``."""
        out = []
        for (k, lam, m, mu), c in self.terms.items():
            for j, cj in _primitive(k, lam):
                out.append(((j, lam, m, mu), c * cj))
                out.append(((0, sp.S.Zero, m + j, sp.expand(mu + lam)), -c * cj))
        return ExponentialSum(_collect(out))

    def at_t(self, value: sp.Expr) -> ExponentialSum:
        """The sum with ``t = value`` (a sum in ``s`` only)."""
        return ExponentialSum(
            _collect(
                ((0, sp.S.Zero, m, mu), c * value**k * sp.exp(lam * value))
                for (k, lam, m, mu), c in self.terms.items()
            )
        )

    def at_s(self, value: sp.Expr) -> sp.Expr:
        """The value of a sum in ``s`` only at ``s = value``."""
        self._only_s()
        return sp.Add(
            *(c * value**m * sp.exp(mu * value) for (_, _, m, mu), c in self.terms.items())
        )

    def integral_over_s(self, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
        """``int_lower^upper`` of a sum in ``s`` only."""
        self._only_s()
        return sp.Add(
            *(c * _definite(m, mu, lower, upper) for (_, _, m, mu), c in self.terms.items())
        )

    def _only_s(self) -> None:
        if any(k != 0 or lam != 0 for k, lam, _, _ in self.terms):
            raise KalmanError("ExponentialSum: the sum depends on t; evaluate it at a time first")
