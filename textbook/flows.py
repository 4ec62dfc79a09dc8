"""Exact flows of polynomial fields whose Lie series terminates (bang arcs of the double integrator).

For an analytic field ``f`` the flow is the Lie series
``z(t) = sum_k t^k / k! L_f^k z`` (``L_f`` the derivative along ``f``).  When
``L_f^k z`` vanishes for some ``k`` (a nilpotent field, e.g. a chain of
integrators at a constant control) the series is a polynomial in ``t`` and is the
flow exactly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

from kalman.errors import ModelError

__all__ = ["polynomial_flow"]

#: most terms of the Lie series before the field is called not nilpotent
MAX_TERMS = 12


def polynomial_flow(
    field: Sequence[sp.Expr],
    states: Sequence[sp.Symbol],
    time: sp.Symbol,
    start: Mapping[sp.Symbol, sp.Expr],
) -> dict[sp.Symbol, sp.Expr]:
    """``z(time)`` from ``z(0) = start`` along ``field``, exactly (a terminating Lie series).

    Raises
    ------
    ModelError
        If the series does not terminate within :data:`MAX_TERMS` terms.
    """
    field = [sp.sympify(f) for f in field]
    out = {}
    for s in states:
        term, total = s, sp.Integer(0)
        for k in range(MAX_TERMS):
            if term == 0:
                break
            total += time**k / sp.factorial(k) * term
            term = sp.expand(sum(sp.diff(term, q) * f for q, f in zip(states, field)))
        else:
            raise ModelError(f"flow: the Lie series of {s} does not terminate in {MAX_TERMS} terms")
        out[s] = sp.expand(total.subs(start, simultaneous=True))
    return out
