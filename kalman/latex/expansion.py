"""How large a formula may become once expanded, decided from its tree without expanding it.

Why: a check compares a printed formula with the derived one by expanding
their difference, and ``(a + b + c + d + e)^{1000}`` has about ``4 10^10``
terms, so reading it must refuse it first (:func:`kalman.latex.parser.parse_printed`).
"""

from __future__ import annotations

import math

import sympy as sp

from kalman.errors import LatexParseError
from kalman.latex.forms import is_matrix

__all__ = [
    "MAX_EXPANDED_TERMS",
    "MAX_POWER_BITS",
    "MAX_SYMBOLIC_EXPONENT",
    "bound_expansion",
    "expanded_terms",
    "power_problem",
]

#: most terms a printed formula may have once expanded
MAX_EXPANDED_TERMS = 20_000
#: largest number of bits of an exact power of numbers the reader evaluates
MAX_POWER_BITS = 100_000
#: largest integer exponent of a non-numeric base (expanding more would not end in time)
MAX_SYMBOLIC_EXPONENT = 1_000


def expanded_terms(expr: sp.Basic, cap: int = MAX_EXPANDED_TERMS) -> int:
    """An upper bound on the number of terms of ``expr`` and of any part of it, once expanded.

    Computed from the tree without expanding anything: a sum adds the terms of
    its parts, a product multiplies them, and an integer power ``s^n`` of a
    sum of ``k`` terms has at most ``C(k + |n| - 1, |n|)`` (the monomials of
    degree ``|n|`` in ``k`` variables); a function counts as one term, its
    arguments being bounded on their own.  Counts stop growing past ``cap``
    (the result is then ``cap + 1``), so the bound itself stays cheap.

    Examples
    --------
    >>> import sympy as sp
    >>> a, b, c = sp.symbols("a b c")
    >>> expanded_terms((a + b + c) ** 2)
    6
    >>> expanded_terms((a + b + c + 1) ** 1000) > MAX_EXPANDED_TERMS
    True
    """
    worst = 0

    def terms(e: sp.Basic) -> int:
        nonlocal worst
        if isinstance(e, sp.MatrixBase):
            found = sum(terms(entry) for entry in e)
        elif isinstance(e, sp.Add):
            found = sum(terms(a) for a in e.args)
        elif isinstance(e, sp.Mul):
            found = 1
            for a in e.args:
                found = min(found * terms(a), cap + 1)
        elif isinstance(e, sp.Pow) and e.exp.is_Integer:
            k, n = terms(e.base), abs(int(e.exp))
            found = 1 if k == 1 else (cap + 1 if n > cap else min(math.comb(k + n - 1, n), cap + 1))
        else:
            found = 1
            for a in e.args:
                if isinstance(a, sp.Basic):
                    terms(a)  # bounded on its own
        found = min(found, cap + 1)
        worst = max(worst, found)
        return found

    terms(expr)
    return worst


def bound_expansion(expr: sp.Basic, max_terms: int | None = MAX_EXPANDED_TERMS) -> None:
    """Refuse ``expr`` if it may expand to more than ``max_terms`` terms (``None``: any).

    Raises
    ------
    LatexParseError
        Saying so, in one line.
    """
    if max_terms is not None and expanded_terms(expr, max_terms) > max_terms:
        raise LatexParseError(
            f"latex: the formula would expand to more than {max_terms} terms "
            "(a power of a long sum?); write it in a smaller form"
        )


def power_problem(base: sp.Basic, exponent: sp.Basic) -> str | None:
    """Why ``base^exponent`` is too large to build exactly (``10^{10^{10}}``), or ``None``."""
    if not (isinstance(exponent, sp.Rational) and not is_matrix(base)):
        return None
    if isinstance(base, sp.Rational):
        size = max(abs(base.p), abs(base.q)).bit_length()
        if size > 1 and abs(exponent) * size > MAX_POWER_BITS:
            return f"the power has more than {MAX_POWER_BITS} bits; write a smaller one"
    elif abs(exponent) > MAX_SYMBOLIC_EXPONENT:
        return f"exponent larger than {MAX_SYMBOLIC_EXPONENT} in absolute value"
    return None
