"""Formulas written as plain text in data files (``"pi/2"``, ``"5/13"``), read without running code.

Why not :func:`sympy.sympify`: it hands the text to Python's ``eval``, so a
problem or sweep file holding ``"__import__('os').system(...)"`` would run a
command.  Here the text is parsed by :func:`ast.parse` and the tree is walked
node by node: only numbers, the names given (symbols, and the constants
``pi`` and ``E``), the operators ``+ - * / **``, unary signs and calls of a
short list of elementary functions are accepted, and the SymPy objects are
built directly from them.  Anything else (an attribute, a subscript, a
lambda, a keyword argument, a string, a dunder name) is refused with one line
naming what was found.  Nothing is evaluated before it is bounded: a literal
has at most :data:`MAX_DIGITS` digits, the text at most :data:`MAX_LENGTH`
characters, and a power or exponential of numbers whose result would have
more than :data:`MAX_MAGNITUDE` decimal digits (``10**10**10``) is refused
before SymPy computes it.

:func:`sympy_value` is the one door to :func:`sympy.sympify` in the project:
it takes SymPy objects and Python or NumPy numbers, and refuses text (also
inside a tuple, whose items SymPy would sympify with ``eval``), so a value
built by the library is converted and a string from a file never is.
"""

from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy as sp

from kalman.errors import InputError

__all__ = [
    "FUNCTIONS",
    "MAX_DIGITS",
    "MAX_LENGTH",
    "MAX_MAGNITUDE",
    "read_formula",
    "read_number",
    "sympy_value",
]

#: the longest text read
MAX_LENGTH = 1_000
#: the most digits in one numeric literal
MAX_DIGITS = 100
#: the largest ``|log10 |x||`` of a number built while reading (``1e1000`` and ``1e-1000``)
MAX_MAGNITUDE = 1_000
#: the deepest tree read (the walk recurses)
MAX_DEPTH = 100

#: the functions a formula may call, by name, with their number of arguments
FUNCTIONS: dict[str, tuple[type[sp.Basic] | object, int]] = {
    "sqrt": (sp.sqrt, 1),
    "exp": (sp.exp, 1),
    "log": (sp.log, 1),
    "sin": (sp.sin, 1),
    "cos": (sp.cos, 1),
    "tan": (sp.tan, 1),
    "asin": (sp.asin, 1),
    "acos": (sp.acos, 1),
    "atan": (sp.atan, 1),
    "atan2": (sp.atan2, 2),
    "sinh": (sp.sinh, 1),
    "cosh": (sp.cosh, 1),
    "tanh": (sp.tanh, 1),
    "abs": (sp.Abs, 1),
}

#: the constants every formula may name
CONSTANTS: dict[str, sp.Expr] = {"pi": sp.pi, "E": sp.E}

#: functions that grow like ``exp`` of their argument
_EXPONENTIAL = {"exp", "sinh", "cosh"}

_OPERATORS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}


class _Refused(Exception):
    """Why a formula is not read (turned into the caller's one-line error)."""


def _magnitude(value: sp.Expr) -> float | None:
    """``log10 |value|`` of a number (``-inf`` for zero), ``None`` for a non-number.

    Read from the binary exponent of the evaluated number, so a number beyond
    the range of floats (``1e500``) still has a magnitude.
    """
    if not value.is_number:
        return None
    try:
        parts = sp.N(value, 20).as_real_imag()
    except (TypeError, ValueError, OverflowError, ArithmeticError):
        raise _Refused("it does not evaluate to a finite number") from None
    largest = -math.inf
    for part in parts:
        if part == 0:
            continue
        if not isinstance(part, sp.Float):
            raise _Refused("it does not evaluate to a finite number")
        _, mantissa, exponent, _ = part._mpf_
        if mantissa == 0:  # an infinity or nan of mpmath
            raise _Refused("it does not evaluate to a finite number")
        largest = max(largest, math.log10(mantissa) + exponent * math.log10(2))
    return largest


def _bounded(value: sp.Expr) -> sp.Expr:
    size = _magnitude(value)
    if size is not None and abs(size) > MAX_MAGNITUDE and size != -math.inf:
        raise _Refused(f"a number in it has more than {MAX_MAGNITUDE} digits")
    return value


def _literal(node: ast.Constant, text: str, rational: bool) -> sp.Expr:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _Refused(f"{type(value).__name__} literal {value!r} is not a number")
    source = ast.get_source_segment(text, node) or repr(value)
    if sum(c.isdigit() for c in source) > MAX_DIGITS:
        raise _Refused(f"a number literal has more than {MAX_DIGITS} digits")
    if isinstance(value, int):
        return sp.Integer(value)
    if not math.isfinite(value):
        raise _Refused(f"{source} is not a finite number")
    cleaned = source.replace("_", "")
    return sp.Rational(cleaned) if rational else sp.Float(cleaned, 15)


class _Reader:
    def __init__(self, text: str, symbols: Mapping[str, sp.Expr], rational: bool) -> None:
        self.text = text
        self.names = {**CONSTANTS, **symbols}
        self.rational = rational

    def read(self, node: ast.AST, depth: int = 0) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise _Refused(f"nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            return _literal(node, self.text, self.rational)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.UAdd | ast.USub):
            value = self.read(node.operand, depth + 1)
            return -value if isinstance(node.op, ast.USub) else value
        if isinstance(node, ast.BinOp) and type(node.op) in _OPERATORS:
            left = self.read(node.left, depth + 1)
            right = self.read(node.right, depth + 1)
            return _bounded(self.combine(node.op, left, right))
        if isinstance(node, ast.Call):
            return _bounded(self.call(node, depth))
        raise _Refused(_describe(node))

    def name(self, name: str) -> sp.Expr:
        if name in self.names:
            return self.names[name]
        if name in FUNCTIONS:
            raise _Refused(f"the function {name} must be called, as {name}(...)")
        known = ", ".join(sorted(self.names))
        raise _Refused(f"unknown name {name!r} (known names: {known})")

    def combine(self, op: ast.operator, left: sp.Expr, right: sp.Expr) -> sp.Expr:
        if isinstance(op, ast.Add):
            return left + right
        if isinstance(op, ast.Sub):
            return left - right
        if isinstance(op, ast.Mult):
            return left * right
        if isinstance(op, ast.Div):
            return left / right
        base, exponent = _magnitude(left), _magnitude(right)
        if base is not None and exponent is not None and base not in (0, -math.inf):
            # |log10 |left ** right|| = |right| |log10 |left||, decided before SymPy computes it
            size = math.inf if exponent > 300 else 10.0**exponent * abs(base)
            if size > MAX_MAGNITUDE:
                raise _Refused(f"a power in it has more than {MAX_MAGNITUDE} digits")
        elif base is None and exponent is not None and exponent > math.log10(MAX_MAGNITUDE):
            raise _Refused(f"an exponent in it is larger than {MAX_MAGNITUDE}")
        return left**right

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if isinstance(node.func, ast.Attribute):
            raise _Refused("attribute access not allowed in a formula")
        if not isinstance(node.func, ast.Name):
            raise _Refused(f"only the functions {', '.join(FUNCTIONS)} may be called")
        name = node.func.id
        if name not in FUNCTIONS:
            raise _Refused(f"{name!r} is not a function a formula may call "
                           f"(one of {', '.join(FUNCTIONS)})")  # fmt: skip
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise _Refused(f"{name}(...) takes plain arguments, not keywords or *args")
        function, arity = FUNCTIONS[name]
        if len(node.args) != arity:
            raise _Refused(f"{name} takes {arity} argument(s), got {len(node.args)}")
        args = [self.read(a, depth + 1) for a in node.args]
        if name in _EXPONENTIAL:
            size = _magnitude(args[0])
            if size is not None and size > math.log10(MAX_MAGNITUDE * math.log(10)):
                raise _Refused(f"{name} of a number larger than about {MAX_MAGNITUDE * 2.3:g}")
        return function(*args)


def _describe(node: ast.AST) -> str:
    """What a refused node is, in words."""
    words = {
        ast.Attribute: "attribute access",
        ast.Subscript: "subscripts",
        ast.Lambda: "lambda",
        ast.Compare: "comparisons",
        ast.BoolOp: "and/or",
        ast.IfExp: "if-else",
        ast.List: "lists",
        ast.Tuple: "tuples",
        ast.Dict: "dicts",
        ast.Set: "sets",
        ast.ListComp: "comprehensions",
        ast.GeneratorExp: "generators",
        ast.JoinedStr: "f-strings",
        ast.NamedExpr: "assignments",
        ast.Starred: "*args",
    }
    what = words.get(type(node))
    if what is None and isinstance(node, ast.BinOp | ast.UnaryOp):
        what = f"the operator {type(node.op).__name__}"
    return f"{what or type(node).__name__} not allowed in a formula"


def _read(
    text: str,
    what: str,
    expected: str,
    symbols: Mapping[str, sp.Expr],
    rational: bool,
    error: type[InputError],
) -> sp.Expr:
    """The formula ``text``; refused as ``{what}: must be {expected}, got ...: {reason}``."""
    if not isinstance(text, str):
        raise error(f"{what}: must be {expected} as text, got {type(text).__name__}")
    shown = text if len(text) <= 60 else text[:57] + "..."
    if len(text) > MAX_LENGTH:
        raise error(f"{what}: must be {expected} of at most {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
        return _Reader(text.strip(), symbols, rational).read(tree.body)
    except _Refused as exc:
        reason = str(exc)
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        reason = "not a formula" if isinstance(exc, SyntaxError) else type(exc).__name__
    raise error(f"{what}: must be {expected}, got {shown!r}: {reason}")


def read_formula(
    text: str,
    what: str = "value",
    *,
    symbols: Mapping[str, sp.Expr] | None = None,
    rational: bool = False,
    error: type[InputError] = InputError,
) -> sp.Expr:
    """Read ``text`` as a formula of numbers, ``pi``, ``E``, ``symbols`` and :data:`FUNCTIONS`.

    Parameters
    ----------
    text : str
        Plain text such as ``"3*pi/4"`` or ``"sqrt(1 - 1/r**2)"``.
    what : str
        Names the value in the error message (``"initial[theta]"``).
    symbols : mapping of str to sympy.Expr, optional
        The names the formula may use besides ``pi`` and ``E``.
    rational : bool
        Read decimal literals as exact rationals (``0.1`` is ``1/10``).
    error : type of InputError
        The exception raised for a formula that is refused.

    Raises
    ------
    InputError
        (or ``error``) For text that is not such a formula, is too long, or
        builds a number too large to evaluate; one line naming ``what``.

    Examples
    --------
    >>> read_formula("3*pi/4")
    3*pi/4
    >>> read_formula("().__class__")
    Traceback (most recent call last):
    ...
    kalman.errors.InputError: value: must be a formula, got '().__class__': attribute access not allowed in a formula
    """
    return _read(text, what, "a formula", symbols or {}, rational, error)


def read_number(
    text: str, what: str = "value", *, rational: bool = False, error: type[InputError] = InputError
) -> sp.Expr:
    """Read ``text`` as an exact real number (``"5/13"``, ``"pi/2"``, ``"sqrt(2)/2"``).

    As :func:`read_formula` with no symbols; the result is also checked to be
    a finite real number.

    Examples
    --------
    >>> read_number("5/13")
    5/13
    >>> read_number("10**10**10")
    Traceback (most recent call last):
    ...
    kalman.errors.InputError: value: must be a real number, got '10**10**10': a power in it has more than 1000 digits
    """
    value = _read(text, what, "a real number", {}, rational, error)
    if value.is_real is False or value.is_finite is False or value.has(sp.nan, sp.zoo):
        raise error(f"{what}: must be a finite real number, got {text!r}")
    return value


def _holds_text(value: object) -> bool:
    if isinstance(value, str | bytes):
        return True
    if isinstance(value, tuple | list | set | frozenset):
        return any(_holds_text(v) for v in value)
    if isinstance(value, dict):
        return any(_holds_text(k) or _holds_text(v) for k, v in value.items())
    return False


def sympy_value(value: object, what: str = "value") -> sp.Basic:
    """``value`` as a SymPy object: a SymPy object as it is, a number or a tuple of them converted.

    Unlike :func:`sympy.sympify`, text is never read (so never evaluated):
    a string, or a tuple holding one, is refused; use :func:`read_formula` for
    a formula written as text.

    Raises
    ------
    InputError
        For text, or a value SymPy has no conversion for (a list, ``None``).

    Examples
    --------
    >>> sympy_value(3)
    3
    >>> sympy_value("3")
    Traceback (most recent call last):
    ...
    kalman.errors.InputError: value: must be a number or a SymPy object, got text '3'
    """
    if isinstance(value, sp.Basic):
        return value
    if _holds_text(value):
        raise InputError(f"{what}: must be a number or a SymPy object, got text {value!r:.60}")
    try:
        return sp.sympify(value, strict=True)
    except sp.SympifyError:
        raise InputError(
            f"{what}: must be a number or a SymPy object, got {type(value).__name__}"
        ) from None
