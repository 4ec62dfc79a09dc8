"""The reader accepts every registered printed formula and refuses hostile input in one line."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings

from kalman.checks.notation import NOTATION
from kalman.claims.registry import load_registry
from kalman.errors import LatexParseError
from kalman.latex.forms import Approximately, Increment, PlusMinus, PoissonBracket
from kalman.latex.parser import parse_printed


def _strategies():
    """The sibling ``strategies.py`` (tests are collected without touching ``sys.path``)."""
    name = "kalman_property_strategies"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            name, Path(__file__).resolve().parents[1] / "strategies.py"
        )
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


latex_token_streams = _strategies().latex_token_streams

REGISTERED = [(c.id, p) for c in load_registry().claims for p in c.printed_latex]

#: seconds any single formula may take to be read or refused (a safety bound, not a verdict)
READING_BOUND = 10.0


@pytest.mark.parametrize(
    ("claim_id", "printed"), REGISTERED, ids=[f"{c}:{i}" for i, (c, _) in enumerate(REGISTERED)]
)
def test_every_registered_formula_parses(claim_id, printed):
    """Each printed formula of every registered claim parses under the paper's reading notation."""
    parsed = parse_printed(printed, NOTATION)
    assert isinstance(parsed, sp.Basic | sp.MatrixBase)


def test_chains_are_conjunctions():
    """A chain a = 0 = b reads as (a = 0) and (0 = b), in order."""
    parsed = parse_printed(r"\ddot{H_1} = 0 = \{ \{ H_1, H_0 \}, H_0 \}", NOTATION)
    first, second = parsed.args if parsed.args[0].lhs != 0 else parsed.args[::-1]
    assert first.lhs == sp.Symbol("H_1_ddot", real=True) and first.rhs == 0
    assert isinstance(second.rhs, PoissonBracket)


def test_brackets_and_matrices_keep_their_order():
    """Poisson brackets are unevaluated and ordered; matrix symbols do not commute."""
    H0, H1 = NOTATION.symbol("H_0"), NOTATION.symbol("H_1")
    assert parse_printed(r"\{H_1, H_0\}", NOTATION) == PoissonBracket(H1, H0)
    assert parse_printed(r"\{H_1, H_0\}", NOTATION) != parse_printed(r"\{H_0, H_1\}", NOTATION)
    assert parse_printed("AB", NOTATION) != parse_printed("BA", NOTATION)


def test_approx_units_differentials_and_pm():
    """approx, siunitx quantities, SDE differentials and the plus-minus sign are read exactly."""
    from sympy.physics.units import meter, second

    assert parse_printed(r"r\approx5.49", NOTATION) == Approximately(
        NOTATION.symbol("r"), sp.Rational(549, 100)
    )
    assert parse_printed(r"\SI{20}{\micro\metre\per\second}", NOTATION) == meter / second / 50000
    sde = parse_printed(r"\mathrm{d}\theta_t = \sqrt{D}\,\mathrm{d}W_t", NOTATION)
    assert sde.lhs == Increment(NOTATION.symbol(r"\theta"))
    assert parse_printed(r"\pm 5", NOTATION) == PlusMinus(5)


def test_case_arrays_are_piecewise():
    """A printed case split reads as a Piecewise whose branches keep their conditions."""
    law = parse_printed(
        r"u = \left \{ \begin{array}{l l} 1 & \text{if } H_1 > 0, \\ 0 & \text{if } H_1 < 0. \end{array} \right.",
        NOTATION,
    )
    H1 = NOTATION.symbol("H_1")
    assert isinstance(law.rhs, sp.Piecewise)
    assert law.rhs.subs(H1, 2) == 1 and law.rhs.subs(H1, -2) == 0


@pytest.mark.parametrize(
    "latex",
    [r"10^{10^{10}}", r"2^{2^{40}}", r"x^{10^{10}}", r"(1 + x)^{100000}"],
)
def test_huge_powers_are_refused_fast(latex):
    """Powers too large to evaluate are refused in one line before any evaluation."""
    start = time.perf_counter()
    with pytest.raises(LatexParseError, match=r"^latex: [^\n]*(bits|exponent)[^\n]*$"):
        parse_printed(latex, NOTATION)
    assert time.perf_counter() - start < READING_BOUND


def test_moderate_powers_are_still_exact():
    """A power of reasonable size is still evaluated exactly."""
    assert parse_printed(r"2^{100}", NOTATION) == 2**100
    assert parse_printed(r"x^{12}", NOTATION) == NOTATION.symbol("x") ** 12


@pytest.mark.parametrize(
    "latex",
    [
        r"\frac{1}{" * 500 + "x" + "}" * 500,
        "(" * 2000 + "1" + ")" * 2000,
        "x^{" * 300 + "2" + "}" * 300,
    ],
)
def test_deep_nesting_is_one_line(latex):
    """500 nested fractions or 2000 parentheses give a one-line LatexParseError, no RecursionError."""
    with pytest.raises(LatexParseError, match=r"^latex: nesting deeper than \d+ levels[^\n]*$"):
        parse_printed(latex, NOTATION)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(latex_token_streams())
def test_random_token_streams_parse_or_refuse(latex):
    """Any stream of LaTeX tokens either parses or raises LatexParseError, within a time bound."""
    start = time.perf_counter()
    try:
        parse_printed(latex, NOTATION)
    except LatexParseError as exc:
        assert "\n" not in str(exc)
    assert time.perf_counter() - start < READING_BOUND
