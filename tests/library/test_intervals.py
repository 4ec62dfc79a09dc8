"""Tests of :mod:`kalman.systems.intervals`: proofs of non-vanishing by interval arithmetic."""

from __future__ import annotations

import mpmath
import pytest
import sympy as sp

import kalman.systems.canonical as canonical_module
from kalman.systems.canonical import is_zero
from kalman.systems.intervals import certainly_nonzero, interval_value

x, y = sp.symbols("x y")
r = sp.Symbol("r", real=True)
p = sp.Symbol("p", positive=True)
n = sp.Symbol("n", integer=True)


@pytest.mark.parametrize(
    "expr",
    [
        sp.sin(x) - x,
        sp.sqrt(p) - 1,
        sp.log(p) - 1,
        sp.tanh(x) - 1,
        sp.sqrt(2) - sp.Rational(7071, 5000),
        sp.cos(x) ** 2 - sp.sin(x) ** 2 - sp.cos(2 * x) + sp.Rational(1, 10**20),
        sp.sqrt(r**2 + 2 * r + 1) - r - 1,  # |r + 1| - (r + 1): non-zero for r < -1
    ],
)
def test_non_zero_expressions_are_proved_non_zero(expr):
    assert certainly_nonzero(expr)


@pytest.mark.parametrize(
    "expr",
    [
        sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1,
        (x**2 - 1) / (x - 1) - (x + 1),
        sp.sqrt(p**2 + 2 * p + 1) - p - 1,  # zero for every p > 0: the points respect p > 0
        sp.cos(n * sp.pi) - (-1) ** n,
        sp.sqrt(2) * sp.sqrt(3) - sp.sqrt(6),
    ],
)
def test_zero_expressions_are_never_proved_non_zero(expr):
    assert not certainly_nonzero(expr)


@pytest.mark.parametrize(
    "expr", [sp.I * x, sp.Float(1.5) * x, sp.Function("f")(x), sp.atan2(x, y), 1 / (x - x)]
)
def test_what_the_evaluator_does_not_know_proves_nothing(expr):
    assert not certainly_nonzero(expr)


def test_the_interval_encloses_the_value():
    low, high = interval_value(
        sp.sin(x) * sp.exp(y) + sp.pi, {x: sp.Rational(1, 3), y: sp.Integer(2)}
    )
    with mpmath.workdps(50):
        exact = mpmath.sin(mpmath.mpf(1) / 3) * mpmath.exp(2) + mpmath.pi
        assert low <= exact <= high and high - low < mpmath.mpf(10) ** -25


def test_is_zero_skips_simplification_once_non_zero_is_proved(monkeypatch):
    """A proof of non-vanishing answers ``False`` before ``sympy.simplify`` is tried."""

    def refuse(expr):
        raise AssertionError("simplify should not be reached")

    monkeypatch.setattr(canonical_module.sp, "simplify", refuse)
    assert not is_zero(sp.sin(x) ** 3 - x * sp.cos(y))
    assert is_zero(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1)
    with pytest.raises(AssertionError, match="simplify"):
        is_zero(sp.sqrt(p**2 + 2 * p + 1) - p - 1)
