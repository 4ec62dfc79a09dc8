"""How the textbook answers' LaTeX reads as the symbols of :mod:`kalman.textbook.systems`."""

from __future__ import annotations

from functools import cache

import sympy as sp

from kalman.latex.notation import Notation
from kalman.textbook.systems import SYMBOLS

__all__ = ["NOTATION", "textbook_notation"]

#: symbols of the answers that are not states or controls
ANSWER_SYMBOLS = {
    "x_0": sp.Symbol("x_0", real=True),
    "v_0": sp.Symbol("v_0", real=True),
    "u_s": sp.Symbol("u_s", real=True),
    "T": sp.Symbol("T", positive=True),
    "q": sp.Symbol("q", positive=True, integer=True),
    "t_s": sp.Symbol("t_s", positive=True),
}


@cache
def textbook_notation() -> Notation:
    """States ``x, y, z, v, \\theta, c``, controls ``u, w``, and the symbols of the answers.

    ``T^{\\star}`` and ``T`` are the minimum time, ``x_0, v_0`` an initial
    state, ``u_s`` a singular control, ``q`` the order of a singular arc and
    ``t_s`` the time between two switches.
    """
    table = {name: SYMBOLS[name] for name in ("x", "y", "z", "v", "c", "u", "w")}
    table[r"\theta"] = SYMBOLS["theta"]
    table.update(ANSWER_SYMBOLS)
    table[r"T^{\star}"] = ANSWER_SYMBOLS["T"]
    return Notation(table)


NOTATION = textbook_notation()
