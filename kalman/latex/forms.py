r"""The unevaluated forms a printed statement can hold besides expressions and relations.

A reader of a paper meets ``r \approx 5.49``, Poisson brackets ``\{F, G\}``,
the differentials ``\mathrm{d}\theta_t`` of a stochastic equation and ``\pm``.
:func:`~kalman.latex.parser.parse_printed` returns them as the classes below,
which SymPy never evaluates, so a check can read every part of what was printed.
"""

from __future__ import annotations

import sympy as sp
from sympy.logic.boolalg import BooleanFunction

from kalman.errors import LatexParseError

__all__ = [
    "Approximately",
    "Increment",
    "PlusMinus",
    "PoissonBracket",
    "check_defined",
    "is_matrix",
    "si_units",
]


class Approximately(BooleanFunction):
    """The printed relation ``lhs \\approx rhs`` (its tolerance is the check's to state)."""

    nargs = 2

    @classmethod
    def eval(cls, lhs: sp.Basic, rhs: sp.Basic) -> None:
        return None

    @property
    def lhs(self) -> sp.Basic:
        """The left-hand side."""
        return self.args[0]

    @property
    def rhs(self) -> sp.Basic:
        """The right-hand side."""
        return self.args[1]


class PoissonBracket(sp.Function):
    """The printed bracket ``{F, G}``, unevaluated (the check computes it from the model)."""

    nargs = 2

    @classmethod
    def eval(cls, first: sp.Basic, second: sp.Basic) -> None:
        return None

    def _sympystr(self, printer) -> str:
        """``{F, G}``, as it is printed (the text of reasons and records)."""
        return "{" + ", ".join(printer._print(a) for a in self.args) + "}"


class Increment(sp.Function):
    """The differential ``d X`` of a printed stochastic or differential equation (an increment)."""

    nargs = 1

    @classmethod
    def eval(cls, variable: sp.Basic) -> None:
        return None


class PlusMinus(sp.Function):
    """The printed ``\\pm a``: the pair of values ``a`` and ``-a``."""

    nargs = 1

    @classmethod
    def eval(cls, value: sp.Basic) -> None:
        return None


#: siunitx prefixes, as exact factors
_SI_PREFIXES = {r"\nano": sp.Rational(1, 10**9), r"\micro": sp.Rational(1, 10**6),
                r"\milli": sp.Rational(1, 1000), r"\centi": sp.Rational(1, 100),
                r"\kilo": sp.Integer(1000)}  # fmt: skip


def si_units(macros: list[str]) -> sp.Expr:
    """The unit of a siunitx list such as ``[\\micro, \\metre, \\per, \\second]``, exactly.

    Raises ``KeyError`` with the unknown macro.
    """
    from sympy.physics import units

    base = {
        r"\metre": units.meter,
        r"\meter": units.meter,
        r"\second": units.second,
        # siunitx's units accepted alongside the SI: minute and hour as exact seconds
        r"\minute": 60 * units.second,
        r"\hour": 3600 * units.second,
        r"\degree": units.degree,
    }
    factor, power = sp.Integer(1), 1
    for macro in macros:
        if macro == r"\per":
            power = -1
        elif macro in _SI_PREFIXES:
            factor *= _SI_PREFIXES[macro] ** power
        elif macro in base:
            factor *= base[macro] ** power
            power = 1
        else:
            raise KeyError(macro)
    return factor


def is_matrix(value: object) -> bool:
    """Whether ``value`` is a SymPy matrix."""
    return isinstance(value, sp.MatrixBase)


def check_defined(parsed: sp.Basic) -> None:
    """Refuse results with an undefined part (``0^{-1}`` gives ``zoo``)."""
    if parsed.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise LatexParseError("latex: the formula has an infinite or undefined part")
