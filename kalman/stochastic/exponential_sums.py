"""Exponential polynomials in two variables, with exact products and integrals.

An :class:`ExponentialSum` is a finite sum

    sum c * t^k exp(lam t) * s^m exp(mu s)

with coefficients ``c`` free of ``t`` and ``s``, stored as a mapping from the
exponents ``(k, lam, m, mu)`` to ``c``.  Sines and cosines of linear arguments
are such sums once written as exponentials, and the class is closed under
sums, products and integration ``int_s^t ... d sigma`` (the primitive of
``x^k exp(lam x)`` is again one), so the transition matrix of a triangular
linear system with such coefficients (:func:`transition_sums`, by successive
quadrature) and its Gramian (:func:`exponential_gramian`) are computed term by
term, without expanding large expressions.

Every coefficient and every exponent is kept expanded, so that equal exponents
are recognised as one key; results go back to real form only at the end
(:func:`real_form`), which keeps products of ``exp(i a)`` together as
``exp(i 2a)``, as a single quadrature of the whole expression would.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from itertools import pairwise

import sympy as sp

from kalman.errors import KalmanError
from kalman.latex.plain_text import sympy_value

__all__ = [
    "ExponentialSum",
    "exponential_basis",
    "exponential_gramian",
    "exponential_matrix",
    "real_form",
    "transition_sums",
]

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
        value = sp.expand(sympy_value(value))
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
        factor = sympy_value(factor)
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


def _exp_monomial(term: sp.Expr, var: sp.Symbol) -> tuple[sp.Expr, int, sp.Expr] | None:
    """``term = c var^k exp(lam var)`` as ``(c, k, lam)``, or ``None`` if not of that form."""
    coeff, rest = term.as_independent(var, as_Add=False)
    power, arg = 0, sp.S.Zero
    for factor in sp.Mul.make_args(sp.powsimp(rest, combine="exp")):
        base, exponent = factor.as_base_exp()
        if base == var and exponent.is_Integer and exponent >= 0:
            power += int(exponent)
        elif isinstance(factor, sp.exp):
            arg += factor.args[0]
        elif factor != 1:
            return None
    lam = sp.expand(sp.diff(arg, var))
    if lam.has(var):
        return None
    return coeff * sp.exp(sp.expand(arg - lam * var)), power, lam


def exponential_basis(expr: sp.Expr, var: sp.Symbol) -> dict[tuple[int, sp.Expr], sp.Expr] | None:
    """``expr = sum c_(k, lam) var^k exp(lam var)`` as ``{(k, lam): c}``, or ``None``.

    ``sin`` and ``cos`` are rewritten as exponentials; ``None`` if a term is not
    of that form (e.g. ``cos(var^2)``).
    """
    out: dict[tuple[int, sp.Expr], list[sp.Expr]] = {}
    for term in sp.Add.make_args(sp.expand(sympy_value(expr).rewrite(sp.exp))):
        parsed = _exp_monomial(term, var)
        if parsed is None:
            return None
        coeff, k, lam = parsed
        out.setdefault((k, lam), []).append(coeff)
    return {key: sp.Add(*terms) for key, terms in out.items()}


def exponential_matrix(A: sp.Matrix, t: sp.Symbol) -> dict | None:
    """The non-zero entries of ``A(t)``, ``{(i, j): ExponentialSum}``, or ``None`` if one is not a sum."""
    out = {}
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            if A[i, j] != 0:
                basis = exponential_basis(A[i, j], t)
                if basis is None:
                    return None
                out[i, j] = ExponentialSum.in_t(basis)
    return out


def transition_sums(entries: dict, order: list[int], n: int) -> list[list[ExponentialSum]]:
    """``Phi(t, s)`` of ``dz' = A(t) dz``, ``Phi(s, s) = I``, for a triangular ``A``.

    ``entries`` are those of :func:`exponential_matrix`; ``order`` lists the
    states so that ``dz_i'`` only involves states before ``i``.  Each entry is
    ``delta_ij + int_s^t (A Phi)_ij``, computed column by column in ``order``.
    """
    phi: list[list[ExponentialSum]] = [[ExponentialSum()] * n for _ in range(n)]
    for j in range(n):
        for i in order:
            rate = ExponentialSum()
            for (row, col), entry in entries.items():
                if row == i:
                    rate = rate + entry * phi[col][j]
            phi[i][j] = ExponentialSum.constant(int(i == j)) + rate.integral_from_s()
    return phi


def real_form(expr: sp.Expr) -> sp.Expr:
    """An exact expression with exponentials of imaginary arguments back in real form."""
    return sp.expand(sp.expand_complex(sp.expand(expr)).rewrite(sp.cos))


def exponential_gramian(
    segments: Sequence[tuple[dict, list[int]]],
    breaks: Sequence[sp.Expr],
    b: sp.Matrix,
    watch: Sequence[int],
) -> sp.Matrix:
    """``int_t0^T (Phi(T, s) b)_W (Phi(T, s) b)_W^T ds`` exactly, ``W`` the rows ``watch``.

    ``segments`` holds, per interval ``[breaks[k], breaks[k+1]]``, the entries of
    ``A`` (:func:`exponential_matrix`) and the order of :func:`transition_sums`;
    ``b`` has one column per noise, each with a single non-zero entry.  On segment
    ``k``, ``Phi(T, s) = Phi(T, t_{k+1}) Phi(t_{k+1}, s)``, and the products of the
    sums are integrated over the segment term by term.  The result is written
    back in real form (:func:`real_form`).
    """
    n, watch = b.shape[0], list(watch)
    noisy = [next(i for i in range(n) if b[i, col] != 0) for col in range(b.shape[1])]
    moved = []  # Phi(t_{k+1}, s) as sums in s, per segment
    for (entries, order), (_, bnd) in zip(segments, pairwise(breaks)):
        moved.append([[e.at_t(bnd) for e in row] for row in transition_sums(entries, order, n)])
    # Phi(T, t_{k+1}): products of the segments' Phi(t_{j+1}, t_j) from the end
    later = [sp.eye(n)]
    for phi, a in zip(moved[:0:-1], breaks[-2:0:-1]):
        step = sp.Matrix([[sp.expand(e.at_s(a)) for e in row] for row in phi])
        later.insert(0, (later[0] * step).applyfunc(sp.expand))
    total = [[sp.S.Zero] * len(watch) for _ in watch]
    for phi, after, (a, bnd) in zip(moved, later, pairwise(breaks)):
        for j in noisy:
            response = []
            for i in watch:
                entry = ExponentialSum()
                for m in range(n):
                    if after[i, m] != 0:
                        entry = entry + phi[m][j].scaled(after[i, m])
                response.append(entry)
            for p in range(len(watch)):
                for q in range(p, len(watch)):
                    total[p][q] += (response[p] * response[q]).integral_over_s(a, bnd)
    out = sp.zeros(len(watch), len(watch))
    for p in range(len(watch)):
        for q in range(p, len(watch)):
            out[p, q] = out[q, p] = real_form(total[p][q])
    return out
