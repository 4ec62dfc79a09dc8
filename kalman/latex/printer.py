"""LaTeX out: the round-trip printer, and SymPy's own parser to check what it prints."""

from __future__ import annotations

import sys
from dataclasses import dataclass

import sympy as sp
from sympy.printing.latex import LatexPrinter

from kalman.errors import LatexParseError
from kalman.latex.forms import check_defined as _check_defined
from kalman.latex.forms import is_matrix as _is_matrix
from kalman.latex.notation import Notation, notation_for, prepare, resolve
from kalman.latex.parser import Parsed, parse_printed
from kalman.latex.tokens import CONSTANTS, fail

__all__ = [
    "RoundTrip",
    "latex_display",
    "parse_with_sympy",
    "round_trip",
    "round_trips",
    "to_latex",
]

# --------------------------------------------------------------------------- SymPy's parser

_PLACEHOLDER_LETTERS = "abcdefghijklmnopqrstuvwxyz"


def _placeholder(k: int) -> str:
    """``Q_{aa}``, ``Q_{ab}``...: names SymPy's grammar reads as one symbol."""
    digits = []
    for _ in range(2):
        k, rem = divmod(k, 26)
        digits.append(_PLACEHOLDER_LETTERS[rem])
    while k:
        k, rem = divmod(k, 26)
        digits.append(_PLACEHOLDER_LETTERS[rem])
    return "Q_{" + "".join(reversed(digits)) + "}"


def _lark_text(latex: str, notation: Notation) -> tuple[str, dict[str, sp.Basic]]:
    """``latex`` with notation symbols and constants replaced by placeholders."""
    tokens = prepare(latex, notation)
    names: dict[sp.Basic, str] = {}
    parts: list[str] = []
    for tok in tokens:
        if tok.kind == "letter":
            raise fail(f"unknown symbol '{tok.text}'; add it to the Notation", latex, tok.pos)
        if tok.kind == "sym" or (tok.kind == "cmd" and tok.text in CONSTANTS):
            value = tok.value if tok.kind == "sym" else CONSTANTS[tok.text]
            parts.append(names.setdefault(value, _placeholder(len(names))))
        else:
            parts.append(tok.text)
    return " ".join(parts), {name: value for value, name in names.items()}


def parse_with_sympy(latex: str, notation: Notation | None = None) -> Parsed:
    """Parse with SymPy's own LaTeX parser (Lark backend) after the same pre-pass.

    Used to check that :func:`to_latex` output is read identically by an
    independent parser.  The paper's own formulas are mostly beyond it (see
    the module docstring); use :func:`parse_printed` for them.

    Parameters
    ----------
    latex : str
        LaTeX, typically the output of :func:`to_latex`.
    notation : Notation, optional
        Token -> Symbol table (default: none, so every symbol prints by SymPy's rules).

    Returns
    -------
    sympy.Expr, sympy relational or sympy.ImmutableMatrix
        SymPy's reading, over the notation's Symbols.

    Raises
    ------
    LatexParseError
        If SymPy's parser fails, returns an ambiguous parse, or produces a
        symbol that is not in the notation.
    """
    from lark import Tree
    from lark.exceptions import LarkError
    from sympy.parsing.latex import parse_latex
    from sympy.parsing.latex.errors import LaTeXParsingError

    notation = resolve(notation)
    text, placeholders = _lark_text(latex, notation)
    try:
        result = parse_latex(text, backend="lark")
    except (LarkError, LaTeXParsingError, TypeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise LatexParseError(f"latex: SymPy's parser failed: {first}") from None
    if isinstance(result, Tree):
        raise LatexParseError("latex: SymPy's parser found several readings")
    if isinstance(result, sp.MatrixBase):
        result = sp.ImmutableMatrix(result)
    if not isinstance(result, sp.Basic):
        raise LatexParseError(f"latex: SymPy's parser returned a {type(result).__name__}")
    by_name = {s: placeholders[str(s.name)] for s in result.free_symbols}
    unknown = sorted(str(s) for s in result.free_symbols if str(s.name) not in placeholders)
    if unknown:
        raise LatexParseError(f"latex: SymPy's parser produced unknown symbols {unknown}")
    result = result.xreplace(by_name)
    _check_defined(result)
    return result


# --------------------------------------------------------------------------- printing


class _RoundTripLatexPrinter(LatexPrinter):
    r"""SymPy's LaTeX printer, in the unambiguous subset both parsers read.

    Every function call is wrapped in braces (``{\cos{\left(\theta \right)}}``,
    powers as ``{\cos{\left(\theta \right)}}^{2}``), ``exp`` is ``\exp`` (the
    letter ``e`` is the eccentricity in the paper) and products use ``\cdot``.
    """

    def _print(self, expr: object, **kwargs: object) -> str:
        if expr is sp.S.Exp1:  # its own ``_latex`` method would print ``e``
            return r"{\exp{\left(1 \right)}}"
        quantity = _quantity_type()
        if quantity is not None and isinstance(
            expr, quantity
        ):  # its own ``_latex`` method would print ``\text{s}``
            return self._print_Quantity(expr)
        if isinstance(expr, sp.Function):
            exponent = kwargs.pop("exp", None)
            braced = "{" + super()._print(expr, **kwargs) + "}"
            return braced if exponent is None else f"{braced}^{{{exponent}}}"
        return super()._print(expr, **kwargs)

    def _print_exp(self, expr: sp.Expr, exp: str | None = None) -> str:
        return rf"\exp{{\left({self._print(expr.args[0])} \right)}}"

    # -- the printed forms of kalman.latex.forms and siunitx quantities, as the reader reads them
    def _print_PoissonBracket(self, expr: sp.Expr, exp: str | None = None) -> str:
        first, second = (self._print(a) for a in expr.args)
        return rf"\left\{{ {first}, {second} \right\}}"

    def _print_Increment(self, expr: sp.Expr, exp: str | None = None) -> str:
        return rf"\mathrm{{d}}{self._print(expr.args[0])}"

    def _print_Approximately(self, expr: sp.Basic) -> str:
        return rf"{self._print(expr.args[0])} \approx {self._print(expr.args[1])}"

    def _print_Piecewise(self, expr: sp.Piecewise, exp: str | None = None) -> str:
        rows = []
        for value, condition in expr.args:
            when = (
                r"\text{otherwise}"
                if condition is sp.true
                else rf"\text{{if }} {self._print(condition)}"
            )
            rows.append(f"{self._print(value)} & {when}")
        return r"\left\{ \begin{array}{l l} " + r" \\ ".join(rows) + r" \end{array} \right."

    def _print_Quantity(self, expr: sp.Expr) -> str:
        return self._print_Mul(sp.Mul(sp.S.One, expr, evaluate=False))

    def _print_Mul(self, expr: sp.Expr) -> str:
        macros = _si_macros(expr)
        if macros is None:
            return super()._print_Mul(expr)
        value, units = macros
        return rf"\SI{{{self._print(value)}}}{{{units}}}"


def _quantity_type() -> type | None:
    """SymPy's unit ``Quantity`` class, or ``None`` while no unit module is loaded.

    No expression can hold a unit before :mod:`sympy.physics.units` is imported (the
    reader imports it for ``\\SI``), so ``import kalman`` need not load it.
    """
    module = sys.modules.get("sympy.physics.units.quantities")
    return None if module is None else module.Quantity


#: siunitx macros of the units the reader knows (:func:`kalman.latex.forms.si_units`)
_SI_MACROS = {"meter": r"\metre", "second": r"\second", "degree": r"\degree"}


def _si_macros(expr: sp.Expr) -> tuple[sp.Expr, str] | None:
    """``(value, units)`` of a product of a value and integer powers of known units, or None."""
    Quantity = _quantity_type()
    if Quantity is None or not expr.atoms(Quantity):
        return None
    value, macros = [], []
    for factor in expr.args if isinstance(expr, sp.Mul) else (expr,):
        base, power = factor.as_base_exp()
        if isinstance(base, Quantity):
            macro = _SI_MACROS.get(str(base.name))
            if macro is None or not power.is_Integer:
                return None
            macros += [(r"\per" if power < 0 else "") + macro] * abs(int(power))
        elif factor.atoms(Quantity):
            return None
        else:
            value.append(factor)
    return sp.Mul(*value), "".join(macros)


def _printer(notation: Notation) -> _RoundTripLatexPrinter:
    return _RoundTripLatexPrinter(
        {
            "symbol_names": dict(notation._printed),
            "mul_symbol": "dot",
            "order": "lex",
            "mat_str": "matrix",
            "mat_delim": "[",
            "inv_trig_style": "full",
            "ln_notation": False,
        }
    )


def to_latex(expr: object, notation: Notation | None = None) -> str:
    r"""Print ``expr`` as LaTeX that parses back to it exactly (deterministic).

    Parameters
    ----------
    expr : sympy expression, relation or matrix
        Every free symbol should be in ``notation``; a symbol that is not (or
        has other assumptions) is printed by SymPy's default rules and will
        not parse back, which :func:`round_trip` reports.
    notation : Notation, optional
        Symbol -> token table (default: none, so every symbol prints by SymPy's rules).

    Returns
    -------
    str
        SymPy's LaTeX with ``\cdot`` products, braced function calls and
        matrices as ``\left[\begin{matrix}...\end{matrix}\right]``.

    Examples
    --------
    >>> import sympy as sp
    >>> u, th = sp.symbols("u theta", real=True)
    >>> to_latex(u * sp.cos(2 * th), Notation({"u": u, r"\theta": th}))
    'u \\cdot {\\cos{\\left(2 \\cdot \\theta \\right)}}'
    """
    notation = resolve(notation)
    if isinstance(expr, sp.MatrixBase):
        expr = sp.ImmutableMatrix(expr)
    else:
        try:
            expr = sp.sympify(expr, strict=True)
        except sp.SympifyError:
            raise LatexParseError(f"expr: cannot print {type(expr).__name__} as LaTeX") from None
    return _printer(notation).doprint(expr)


def latex_display(expr: object, notation: Notation | None = None) -> str:
    """``$$...$$`` around :func:`to_latex`, for ``_repr_latex_`` and notebooks.

    Without a ``notation`` the symbols get tokens from their names
    (:func:`~kalman.latex.notation.notation_for`), so the display parses back.
    """
    if notation is None and isinstance(expr, sp.Basic):
        notation = notation_for(expr.free_symbols)
    return f"$${to_latex(expr, notation)}$$"


@dataclass(frozen=True)
class RoundTrip:
    """The result of printing an expression and parsing it back.

    Attributes
    ----------
    latex : str
        The output of :func:`to_latex`.
    via_kalman : bool
        :func:`parse_printed` gives back an expression equal to the original.
    via_sympy : bool
        :func:`parse_with_sympy` (SymPy's Lark parser) does too.
    """

    latex: str
    via_kalman: bool
    via_sympy: bool

    @property
    def ok(self) -> bool:
        """Both parsers give back the original."""
        return self.via_kalman and self.via_sympy


def _same(parsed: object, original: object) -> bool:
    """Exact equality: structurally, or ``simplify(parsed - original) == 0``."""
    if _is_matrix(parsed) or _is_matrix(original):
        if not (_is_matrix(parsed) and _is_matrix(original)):
            return False
        if parsed.shape != original.shape:
            return False
        return all(_same(a, b) for a, b in zip(parsed, original, strict=True))
    if isinstance(parsed, sp.core.relational.Relational) or isinstance(
        original, sp.core.relational.Relational
    ):
        if type(parsed) is not type(original):
            return False
        return _same(parsed.lhs, original.lhs) and _same(parsed.rhs, original.rhs)
    difference = sp.sympify(parsed - original)
    return difference == 0 or sp.simplify(difference) == 0


def round_trip(expr: object, notation: Notation | None = None) -> RoundTrip:
    """Print ``expr`` with :func:`to_latex` and parse it back with both parsers."""
    notation = resolve(notation)
    original = sp.ImmutableMatrix(expr) if _is_matrix(expr) else sp.sympify(expr)
    latex = to_latex(original, notation)
    verdicts = []
    for parse in (parse_printed, parse_with_sympy):
        try:
            verdicts.append(_same(parse(latex, notation), original))
        except LatexParseError:
            verdicts.append(False)
    return RoundTrip(latex, *verdicts)


def round_trips(expr: object, notation: Notation | None = None) -> bool:
    """``True`` when :func:`to_latex` output parses back to ``expr`` with both parsers."""
    return round_trip(expr, notation).ok
