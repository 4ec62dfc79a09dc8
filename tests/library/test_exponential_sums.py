"""Tests of :mod:`kalman.stochastic.exponential_sums` and of the small-noise path built on it.

Each operation of :class:`ExponentialSum` is compared with SymPy's own
integration and substitution on the expression the sum stands for, and the
exact small-noise covariance computed with the sums is compared, byte for
byte, with the one computed by successive quadrature of expressions.
"""

from __future__ import annotations

import pytest
import sympy as sp

import kalman.stochastic.small_noise as small_noise
from kalman.errors import KalmanError
from kalman.stochastic.exponential_sums import ExponentialSum
from kalman.stochastic.small_noise import small_noise_covariance
from kalman.systems.models import swimmer_in_shear

t, s, sigma = sp.symbols("t s sigma", real=True)


def _expression(e: ExponentialSum) -> sp.Expr:
    return sp.Add(
        *(
            c * t**k * sp.exp(lam * t) * s**m * sp.exp(mu * s)
            for (k, lam, m, mu), c in e.terms.items()
        )
    )


def _sample() -> ExponentialSum:
    return ExponentialSum(
        {
            (2, sp.I / 2, 0, sp.S.Zero): sp.Rational(3, 2),
            (0, sp.S.Zero, 1, -sp.I): sp.sqrt(2),
            (1, sp.S.Zero, 0, sp.S.Zero): sp.pi,
        }
    )


def _same(a: sp.Expr, b: sp.Expr) -> bool:
    return sp.simplify(sp.expand_complex(sp.expand(a - b))) == 0


def test_product_and_sum_are_those_of_the_expressions():
    a, b = _sample(), ExponentialSum.in_t({(0, -sp.I / 2): 2, (1, sp.S.Zero): -1})
    assert _same(_expression(a * b), _expression(a) * _expression(b))
    assert _same(_expression(a + b), _expression(a) + _expression(b))
    assert _same(_expression(a.scaled(sp.pi)), sp.pi * _expression(a))


def test_integral_from_s_is_the_definite_integral():
    a = _sample()
    expected = sp.integrate(_expression(a).subs(t, sigma), (sigma, s, t))
    assert _same(_expression(a.integral_from_s()), expected)


def test_evaluations_and_integral_over_s():
    a = _sample().at_t(sp.pi / 3)
    assert not any(k or lam for k, lam, _, _ in a.terms)
    assert _same(_expression(a), _expression(_sample()).subs(t, sp.pi / 3))
    assert _same(a.at_s(sp.Rational(1, 2)), _expression(a).subs(s, sp.Rational(1, 2)))
    integral = sp.integrate(_expression(a), (s, 0, sp.pi))
    assert _same(a.integral_over_s(0, sp.pi), integral)


def test_a_sum_in_t_is_not_evaluated_as_one_in_s():
    with pytest.raises(KalmanError, match="depends on t"):
        _sample().at_s(0)


CASES = [
    ((0, 0, sp.pi / 4), (1, -1, 1, -1, 1), "theta", ("x", "y")),
    ((0, sp.Symbol("y_0", real=True), sp.pi / 4), (1, 1, 1, 1, 1), "theta", ("x", "y")),
    ((0, 0, sp.Symbol("theta_0", real=True)), (1, -1, 1), "theta", ("x", "y")),
    ((0, 0, sp.Rational(1, 3)), (sp.Rational(1, 2), -2, 0), ("theta", "y"), ("x", "y", "theta")),
]


@pytest.mark.parametrize(("start", "values", "noisy", "observed"), CASES)
def test_the_exponential_path_equals_the_quadrature_path(
    monkeypatch, start, values, noisy, observed
):
    """Both paths of :func:`small_noise_covariance` give the same expressions, byte for byte."""
    system, breaks = swimmer_in_shear(), tuple(k * sp.pi for k in range(len(values) + 1))

    def derive():
        result = small_noise_covariance(
            system, breaks, values, start, {"E": 0}, noisy=noisy, observed=observed
        )
        return sp.srepr(result.covariance), sp.srepr(result.spread_coefficient)

    fast = derive()
    monkeypatch.setattr(small_noise, "exponential_matrix", lambda A, t: None)
    assert derive() == fast
