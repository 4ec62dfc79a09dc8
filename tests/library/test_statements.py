r"""Reading a claim's printed formula: named values, empty statements, undefined points.

The library knows no paper: a toy claim ``q = a/b`` at ``b = 1`` stands for any.
"""

from __future__ import annotations

import pytest
import sympy as sp

from kalman.claims.registry import Claim, ClaimKind, _claim_from_record
from kalman.claims.statements import claim_point, read_printed
from kalman.errors import ClaimsError
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed, parse_with_denominators

a, b, q = (sp.Symbol(n, real=True) for n in "abq")
NOTATION = Notation({"a": a, "b": b, "q": q})


def _claim(printed: str, quantities=(("q",),), at=()) -> Claim:
    return Claim(
        id="toy", location="", kind=ClaimKind.IDENTITY, statement="", printed_latex=(printed,),
        assumptions=(), check="none", quantities=quantities, at=at,
    )  # fmt: skip


def test_divisors_are_kept_although_sympy_cancels_them():
    """``a/a`` is 1 to SymPy; the divisor ``a`` is still reported, numbers are not."""
    parsed, divisors = parse_with_denominators(
        r"\frac{a}{a} + \frac{b}{2} + a^{-2} + \tan b", NOTATION
    )
    assert parsed == 1 + b / 2 + a**-2 + sp.tan(b)
    assert divisors == (a, sp.cos(b))  # a^{-2} has the divisor a, already listed
    assert parse_printed(r"\frac{a}{a}", NOTATION) == 1


def test_siunitx_minutes_and_hours_are_seconds():
    """``\\SI{1}{\\per\\minute}`` is 1/60 per second; ``\\SI{2}{\\hour}`` is 7200 s."""
    from sympy.physics.units import second

    assert parse_printed(r"\SI{1}{\per\minute}") == 1 / (60 * second)
    assert parse_printed(r"\SI{2}{\hour}") == 7200 * second


def test_a_value_may_be_given_with_its_name_on_either_side():
    """``q = a``, ``a = q`` and ``a`` give the value ``a``; ``b = a`` and ``q = q`` are refused."""
    claim = _claim("a")
    for text in ("q = a", "a = q", "a"):
        assert read_printed(claim, 0, text, NOTATION).value == a
    assert read_printed(claim, 0, "q = a", NOTATION).quantity == q
    with pytest.raises(ClaimsError, match="is a value of q: give it alone or as 'q = value', got a relation with left-hand side b"):  # fmt: skip
        read_printed(claim, 0, "b = a", NOTATION)
    with pytest.raises(ClaimsError, match="must not hold q itself"):
        read_printed(claim, 0, "q = q + a", NOTATION)


def test_an_unnamed_value_takes_no_relation():
    """Without a quantity a value is refused as a relation, as before."""
    with pytest.raises(ClaimsError, match="must be an expression, got a relation"):
        read_printed(_claim("a", quantities=((),)), 0, "q = a", NOTATION)


@pytest.mark.parametrize("text", ["0 = 0", "a = a", "q = q", "q - q = b - b", "a = b"])
def test_a_relation_free_of_the_quantity_says_nothing(text):
    """A relation whose truth does not depend on ``q`` is refused, true or false."""
    with pytest.raises(ClaimsError, match="says nothing about q"):
        read_printed(_claim("q = a"), 0, text, NOTATION)


def test_a_relation_on_the_quantity_is_read_whole():
    """``q^2 = a`` depends on ``q`` and is returned as printed, for the check to decide."""
    read = read_printed(_claim("q = a"), 0, "q^2 = a", NOTATION)
    assert read.statement == sp.Eq(q**2, a) and read.value is None


def test_undefined_at_the_point_or_everywhere_is_refused():
    """At ``b = 1``, ``(b - 1)/(b - 1)`` is 0/0; ``1/(b - b^2/b)`` is nowhere defined."""
    claim = _claim("q = a", at=("b = 1",))
    assert claim_point(claim, NOTATION) == {b: 1}
    with pytest.raises(ClaimsError, match=r"undefined at b = 1: its divisor b - 1 vanishes there"):
        read_printed(claim, 0, r"q = \frac{b - 1}{b - 1}", NOTATION)
    assert read_printed(claim, 0, r"q = \frac{a}{b}", NOTATION).denominators == (b,)
    with pytest.raises(ClaimsError, match="is identically zero"):
        read_printed(_claim("q = a"), 0, r"q = \frac{1}{a^2 - (a - 1)(a + 1) - 1}", NOTATION)


def test_the_record_fields_are_checked():
    """``quantities`` needs one entry per formula; ``at`` must be ``symbol = value``."""
    record = {"id": "x", "location": "", "kind": "identity", "statement": "", "check": "c"}
    parsed = _claim_from_record({**record, "printed_latex": ["a", "b"], "quantities": ["q", ["a", "b"]]}, "f")  # fmt: skip
    assert parsed.quantities == (("q",), ("a", "b"))
    with pytest.raises(ClaimsError, match="one entry per printed formula"):
        _claim_from_record({**record, "printed_latex": ["a"], "quantities": ["q", "a"]}, "f")
    with pytest.raises(ClaimsError, match="must be 'symbol = value'"):
        claim_point(_claim("a", at=("a + b = 1",)), NOTATION)
