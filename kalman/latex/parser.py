"""The recursive-descent reader of printed formulas (conventions in :mod:`kalman.latex`)."""

from __future__ import annotations

import sympy as sp

from kalman.errors import LatexParseError
from kalman.latex.environments import EnvironmentReader
from kalman.latex.forms import Approximately, Increment, PlusMinus, PoissonBracket, si_units
from kalman.latex.forms import check_defined as _check_defined
from kalman.latex.forms import is_matrix as _is_matrix
from kalman.latex.notation import Notation, prepare, resolve
from kalman.latex.tokens import (
    ACCENTS,
    CONSTANTS,
    DIVIDE,
    FRACTIONS,
    FUNCTIONS,
    MULTIPLY,
    OPENERS,
    TRANSPOSE_MARKS,
    Token,
    fail,
)
from kalman.latex.tokens import RELATIONS as _ORDER_RELATIONS

__all__ = ["Parsed", "parse_printed", "parse_with_denominators"]

Parsed = sp.Expr | sp.core.relational.Relational | sp.ImmutableMatrix | sp.logic.boolalg.Boolean

#: deepest nesting of groups, fractions and scripts the reader follows (it recurses)
MAX_NESTING = 60
#: largest number of bits of an exact power of numbers the reader evaluates
MAX_POWER_BITS = 100_000
#: largest integer exponent of a non-numeric base (expanding more would not end in time)
MAX_SYMBOLIC_EXPONENT = 1_000
RELATIONS = {**_ORDER_RELATIONS, r"\approx": Approximately}
#: what must not vanish where a function is defined (the divisor of its quotient form)
_POLES = {
    r"\tan": (sp.cos,), r"\sec": (sp.cos,), r"\cot": (sp.sin,), r"\csc": (sp.sin,),
    r"\ln": (lambda a: a,), r"\log": (lambda a: a,),
}  # fmt: skip


class _Parser(EnvironmentReader):
    """Recursive descent over the prepared tokens (grammar in the module docstring)."""

    def __init__(self, tokens: list[Token], source: str, notation: Notation) -> None:
        self.tokens = tokens
        self.source = source
        self.i = 0
        self.time = notation.time_symbol
        self.abs_depth = 0
        self.integral_depth = 0
        self.nesting = 0
        #: every divisor the formula prints, before SymPy cancels it (``\frac{u}{u}`` is 1)
        self.denominators: list[sp.Expr] = []

    def divisor(self, value: sp.Basic) -> None:
        """Record a printed divisor (a number other than 0 needs no record)."""
        if isinstance(value, sp.Expr) and not value.is_number and value not in self.denominators:
            self.denominators.append(value)

    # -- helpers
    def peek(self, k: int = 0) -> Token | None:
        j = self.i + k
        return self.tokens[j] if j < len(self.tokens) else None

    def take(self) -> Token:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end of formula")
        self.i += 1
        return tok

    def at(self, *texts: str) -> bool:
        tok = self.peek()
        return tok is not None and tok.kind not in ("sym", "num", "letter") and tok.text in texts

    def expect(self, text: str) -> Token:
        if not self.at(text):
            tok = self.peek()
            found = "the end" if tok is None else f"'{tok.text}'"
            raise self.error(f"expected '{text}', found {found}")
        return self.take()

    def error(self, message: str, tok: Token | None = None) -> LatexParseError:
        tok = tok if tok is not None else self.peek()
        return fail(message, self.source, None if tok is None else tok.pos)

    # -- grammar
    def statement(self) -> Parsed:
        value = self.relation()
        self.finish()
        return value

    def at_relation(self) -> bool:
        tok = self.peek()
        return tok is not None and tok.kind in ("op", "cmd") and tok.text in (*RELATIONS, r"\in")

    def relation(self) -> Parsed:
        """``a``, ``a R b`` or a chain ``a R b S c`` (the conjunction of its links)."""
        terms = [self.expression()]
        links = []
        while self.at_relation():
            tok = self.take()
            if tok.text == r"\in":
                links.append((tok, self.interval()))
                terms.append(None)
                continue
            if terms[-1] is None:
                raise self.error("a membership cannot be chained", tok)
            terms.append(self.expression())
            links.append((tok, terms[-1]))
        if not links:
            return terms[0]
        relations = []
        for k, (tok, rhs) in enumerate(links):
            lhs = terms[k]
            try:
                if tok.text == r"\in":
                    relations.append(sp.Contains(lhs, rhs, evaluate=False))
                else:
                    relations.append(RELATIONS[tok.text](lhs, rhs, evaluate=False))
            except (TypeError, ValueError) as exc:
                raise self.error(f"cannot form the relation ({exc})", tok) from None
        return relations[0] if len(relations) == 1 else sp.And(*relations, evaluate=False)

    def interval(self) -> sp.Interval:
        """``[a, b]``, ``(a, b)``, ``[a, b)`` or ``]a, b[`` after ``\\in``."""
        opener = self.take()
        if opener.text not in ("[", "(", "]"):
            raise self.error("'\\in' needs an interval such as [a, b]", opener)
        lower = self.expression()
        self.expect(",")
        upper = self.expression()
        closer = self.take()
        if closer.text not in ("]", ")", "["):
            raise self.error("expected the end of the interval", closer)
        if _is_matrix(lower) or _is_matrix(upper):
            raise self.error("interval ends must be scalars", opener)
        try:
            return sp.Interval(
                lower, upper, left_open=opener.text != "[", right_open=closer.text != "]"
            )
        except (TypeError, ValueError) as exc:
            raise self.error(f"cannot form the interval ({exc})", opener) from None

    def finish(self) -> None:
        tok = self.peek()
        if tok is not None:
            raise self.error(f"unexpected '{tok.text}'")

    def expression(self) -> sp.Basic:
        self.nesting += 1
        if self.nesting > MAX_NESTING:
            raise self.error(f"nesting deeper than {MAX_NESTING} levels")
        if self.at(r"\pm"):
            self.take()
            value = PlusMinus(self.term())
        else:
            sign = self.take().text if self.at("+", "-") else "+"
            value = self.term()
            value = -value if sign == "-" else value
        while self.at("+", "-"):
            op = self.take()
            rhs = self.term()
            value = self.combine(op, value, rhs)
        self.nesting -= 1
        return value

    def combine(self, op: Token, a: sp.Basic, b: sp.Basic) -> sp.Basic:
        if op.text in DIVIDE and _is_matrix(b):
            raise self.error("cannot divide by a matrix", op)
        if op.text in DIVIDE and b.is_zero is True:
            raise self.error("division by zero", op)
        if op.text in DIVIDE:
            self.divisor(b)
        try:
            if op.text == "+":
                return a + b
            if op.text == "-":
                return a - b
            return a / b if op.text in DIVIDE else a * b
        except (TypeError, ValueError, sp.ShapeError) as exc:
            raise self.error(f"incompatible operands ({exc})", op) from None

    def starts_factor(self, tok: Token | None) -> bool:
        if tok is None:
            return False
        if tok.kind in ("num", "sym", "begin"):
            return True
        if tok.kind == "diff":
            return not self.integral_depth
        if tok.kind == "letter":
            return not (self.integral_depth and tok.text == "d")
        if tok.kind == "cmd":
            return (
                tok.text in FUNCTIONS
                or tok.text in FRACTIONS
                or tok.text in ACCENTS
                or (tok.text in (r"\sqrt", r"\int", r"\SI", *CONSTANTS))
            )
        if tok.kind == "op":
            return tok.text in OPENERS or (tok.text == "|" and not self.abs_depth)
        return False

    def term(self) -> sp.Basic:
        value = self.factor()
        after_divide = False
        while True:
            tok = self.peek()
            if tok is not None and tok.kind in ("op", "cmd") and tok.text in MULTIPLY | DIVIDE:
                self.take()
                value = self.combine(tok, value, self.factor())
                after_divide = tok.text in DIVIDE
            elif self.starts_factor(tok):
                if after_divide:
                    raise self.error("'a / b c' is ambiguous; write \\frac{a}{b c} or (a / b) c")
                if tok.kind == "num":
                    raise self.error("a number after a factor needs an explicit \\cdot")
                value = self.combine(Token("op", "*", tok.pos), value, self.factor())
            else:
                return value

    def factor(self) -> sp.Basic:
        value = self.primary()
        if self.at("^"):
            value = self.power(value)
        if self.at("^"):
            raise self.error("double superscript; brace the base")
        if self.at("_"):
            self.i += 1
            script = self.spelling()
            self.i -= 1
            raise self.error(f"a symbol with subscript '{script}' is not in the notation")
        return value

    def power(self, base: sp.Basic) -> sp.Basic:
        caret = self.expect("^")
        start = self.i
        self.expect("{")
        depth, j = 1, self.i
        while j < len(self.tokens) and depth:
            depth += {"{": 1, "}": -1}.get(self.tokens[j].text, 0)
            j += 1
        inner = "".join(t.text for t in self.tokens[self.i : j - 1])
        if _is_matrix(base) and inner in TRANSPOSE_MARKS:
            self.i = j
            return base.T
        if inner in (r"\top", r"\intercal"):
            raise self.error("transpose of a scalar", caret)
        self.i = start
        exponent = self.braced()
        self.bound_power(base, exponent, caret)
        if isinstance(exponent, sp.Expr) and exponent.is_negative:
            self.divisor(base)
        try:
            return base**exponent
        except (TypeError, ValueError, sp.NonSquareMatrixError) as exc:
            raise self.error(f"cannot raise to this power ({exc})", caret) from None

    def bound_power(self, base: sp.Basic, exponent: sp.Basic, caret: Token) -> None:
        """Refuse a power too large to evaluate exactly (``10^{10^{10}}``) before SymPy tries."""
        if not (isinstance(exponent, sp.Rational) and not _is_matrix(base)):
            return
        if isinstance(base, sp.Rational):
            size = max(abs(base.p), abs(base.q)).bit_length()
            if size > 1 and abs(exponent) * size > MAX_POWER_BITS:
                raise self.error(
                    f"the power has more than {MAX_POWER_BITS} bits; write a smaller one", caret
                )
        elif abs(exponent) > MAX_SYMBOLIC_EXPONENT:
            raise self.error(
                f"exponent larger than {MAX_SYMBOLIC_EXPONENT} in absolute value", caret
            )

    def braced(self) -> sp.Basic:
        self.expect("{")
        value = self.expression()
        self.expect("}")
        return value

    def argument(self) -> sp.Basic:
        """A TeX macro argument: a braced group or a single token (``\\frac12``)."""
        tok = self.peek()
        if tok is not None and tok.text == "{" and tok.kind == "op":
            return self.braced()
        if tok is not None and tok.kind == "num":
            self.take()
            if len(tok.text) > 1:
                if not tok.text[1].isdigit():
                    raise self.error("brace a decimal macro argument", tok)
                rest = Token("num", tok.text[1:], tok.pos + 1)
                self.tokens.insert(self.i, rest)
            return sp.Integer(tok.text[0])
        if tok is not None and tok.kind == "sym":
            self.take()
            return tok.value
        raise self.error("expected a macro argument")

    def primary(self) -> sp.Basic:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end of formula")
        if tok.kind == "num":
            self.take()
            return sp.Rational(tok.text)
        if tok.kind == "sym":
            return self.symbol()
        if tok.kind == "begin" and tok.value == "cases":
            return self.cases()
        if tok.kind == "begin":
            return self.matrix()
        if tok.kind == "diff":
            self.take()
            variable = self.peek()
            if variable is None or variable.kind != "sym":
                raise self.error("a differential needs a symbol: \\mathrm{d}t")
            return Increment(self.symbol())
        if tok.text == r"\{" and tok.kind == "op":
            after = self.peek(1)
            if after is not None and after.kind == "begin" and after.value in ("array", "cases"):
                self.take()
                return self.cases()
        if tok.kind == "letter":
            raise self.error(f"unknown symbol '{tok.text}'; add it to the Notation")
        if tok.kind == "op" and tok.text in OPENERS:
            return self.group()
        if tok.kind == "op" and tok.text == "|" and not self.abs_depth:
            self.take()
            self.abs_depth += 1
            value = self.expression()
            self.abs_depth -= 1
            self.expect("|")
            return sp.Abs(value)
        if tok.kind == "cmd":
            return self.command()
        raise self.error(f"unexpected '{tok.text}'")

    def symbol(self) -> sp.Basic:
        tok = self.take()
        if self.at("("):
            inner = self.peek(1)
            closer = self.peek(2)
            single = closer is not None and closer.text == ")" and closer.kind == "op"
            if single and inner is not None and inner.kind == "sym" and inner.value == self.time:
                self.i += 3  # u(t) is u
            elif (
                single
                and inner is not None
                and (inner.kind == "num" or (inner.kind == "sym" and tok.text.startswith("\\vec")))
            ):
                self.i += 3  # x(0): the value at that time; \vec{x}(\xi): a field along the axis
                arg = sp.Rational(inner.text) if inner.kind == "num" else inner.value
                return sp.Function(tok.value.name)(arg)
            elif single and inner is not None and inner.kind in ("sym", "num", "letter"):
                raise self.error(
                    f"'{tok.text}({inner.text})' reads as an evaluation; "
                    f"write {tok.text} \\cdot ({inner.text}) for a product",
                    tok,
                )
        return tok.value

    def group(self) -> sp.Basic:
        opener = self.take()
        closer = OPENERS[opener.text]
        items = [self.expression()]
        while self.at(","):
            self.take()
            items.append(self.expression())
        self.expect(closer)
        if len(items) == 1:
            return items[0]
        if any(_is_matrix(item) for item in items):
            raise self.error("vector entries must be scalars", opener)
        if opener.text == r"\{":
            if len(items) != 2:
                raise self.error("a bracket \\{F, G\\} has two entries", opener)
            return PoissonBracket(*items)
        if opener.text == "(":
            return sp.Tuple(*items)
        if opener.text != "[":
            raise self.error(
                "a comma list is a vector in brackets [a, b]^T or a tuple (a, b)", opener
            )
        return sp.ImmutableMatrix([items])

    def command(self) -> sp.Basic:
        tok = self.take()
        name = tok.text
        if name in FRACTIONS:
            numerator = self.argument()
            denominator = self.argument()
            return self.combine(Token("op", "/", tok.pos), numerator, denominator)
        if name == r"\sqrt":
            degree = None
            if self.at("["):
                self.take()
                degree = self.expression()
                self.expect("]")
            radicand = self.argument()
            return sp.sqrt(radicand) if degree is None else sp.root(radicand, degree)
        if name in FUNCTIONS:
            return self.function(tok)
        if name == r"\SI":
            return self.quantity(tok)
        if name == r"\int":
            return self.integral(tok)
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in ACCENTS:
            self.i -= 1
            raise self.error(f"unknown symbol '{self.spelling()}'; add it to the Notation", tok)
        raise self.error(f"unsupported command '{name}'", tok)

    def quantity(self, tok: Token) -> sp.Basic:
        """``\\SI{value}{units}`` (siunitx) as ``value`` times exact SI base units."""
        value = self.braced()
        self.expect("{")
        units = []
        while not self.at("}"):
            units.append(self.take())
        self.expect("}")
        try:
            return value * si_units([u.text for u in units])
        except KeyError as exc:
            raise self.error(f"unknown unit '{exc.args[0]}' in \\SI", tok) from None

    def spelling(self) -> str:
        """The text of an accent construct at the cursor (for messages)."""
        parts, depth = [], 0
        for tok in self.tokens[self.i :]:
            parts.append(tok.text)
            depth += {"{": 1, "}": -1}.get(tok.text, 0)
            if depth == 0 and tok.text == "}":
                break
        return "".join(parts)

    def function(self, name: Token) -> sp.Basic:
        exponent = None
        if self.at("^"):
            self.take()
            exponent = self.braced()
            if exponent.is_negative:
                raise self.error(
                    f"{name.text}^{{{exponent}}} is ambiguous; write an inverse or a quotient", name
                )
        tok = self.peek()
        if tok is not None and tok.kind == "op" and tok.text in OPENERS:
            arg = self.group()
        else:
            arg = self.bare_argument(name)
            nxt = self.peek()
            if nxt is not None and (
                nxt.kind in ("sym", "num", "letter")
                or nxt.text in FRACTIONS
                or nxt.text in CONSTANTS
                or nxt.text == r"\sqrt"
            ):
                raise self.error(f"where the argument of {name.text} ends is ambiguous; brace it")
        if _is_matrix(arg):
            raise self.error(f"{name.text} of a matrix", name)
        value = FUNCTIONS[name.text](arg)
        for divisor in _POLES.get(name.text, ()):
            self.divisor(divisor(arg))
        return value if exponent is None else value**exponent

    def bare_argument(self, name: Token) -> sp.Basic:
        """An unbraced argument: ``\\frac{..}{..}``, or ``[number] [symbol[^script]]``."""
        tok = self.peek()
        if tok is not None and tok.kind == "cmd" and tok.text in FRACTIONS:
            return self.command()
        coefficient: sp.Basic = sp.Integer(1)
        if tok is not None and tok.kind == "num":
            self.take()
            coefficient = sp.Rational(tok.text)
            tok = self.peek()
            follows = tok is not None and tok.kind in ("op", "cmd")
            if follows and (tok.text in OPENERS or tok.text in MULTIPLY | DIVIDE):
                raise self.error(f"ambiguous argument of {name.text}; brace it", tok)
            if tok is None or not (tok.kind == "sym" or tok.text in CONSTANTS):
                return coefficient
        if tok is not None and (tok.kind == "sym" or (tok.kind == "cmd" and tok.text in CONSTANTS)):
            atom = self.symbol() if tok.kind == "sym" else CONSTANTS[self.take().text]
            if self.at("^"):
                atom = self.power(atom)
            return coefficient * atom
        raise self.error(f"{name.text} needs an argument", name)

    def integral(self, tok: Token) -> sp.Basic:
        lower = upper = None
        for _ in range(2):
            if self.at("_") and lower is None:
                self.take()
                lower = self.braced()
            elif self.at("^") and upper is None:
                self.take()
                upper = self.braced()
        if (lower is None) != (upper is None):
            raise self.error("an integral needs both limits or none", tok)
        self.integral_depth += 1
        integrand = self.expression()
        self.integral_depth -= 1
        d = self.peek()
        if d is None or not (d.kind == "diff" or (d.kind == "letter" and d.text == "d")):
            raise self.error("expected the differential (\\intd, \\mathrm{d} or d)")
        self.take()
        var = self.peek()
        if var is None or var.kind != "sym":
            raise self.error("expected the variable of integration")
        self.take()
        limits = (var.value,) if lower is None else (var.value, lower, upper)
        return sp.Integral(integrand, limits)


def parse_with_denominators(
    latex: str, notation: Notation | None = None
) -> tuple[Parsed, tuple[sp.Expr, ...]]:
    r""":func:`parse_printed`, with every divisor the formula prints.

    SymPy cancels as it builds (``\frac{\bar{u}}{\bar{u}}`` is 1), so a formula
    that is undefined where a divisor vanishes (0/0 at ``\bar{u} = 0``) reads
    like one that is defined there.  The divisors are those of ``/``,
    ``\frac``, negative powers, ``\tan`` and ``\sec`` (``\cos`` of the
    argument), ``\cot`` and ``\csc`` (``\sin``), and the argument of a
    logarithm; numbers are left out.

    Returns
    -------
    tuple
        The parsed formula and its divisors, in printed order, each once.

    Examples
    --------
    >>> import sympy as sp
    >>> u = sp.Symbol("u", real=True)
    >>> parse_with_denominators(r"\frac{u}{u} - 1", Notation({"u": u}))
    (0, (u,))
    """
    notation = resolve(notation)
    tokens = prepare(latex, notation)
    if not tokens:
        raise LatexParseError("latex: the formula is empty")
    parser = _Parser(tokens, latex, notation)
    parsed = parser.statement()
    _check_defined(parsed)
    return parsed, tuple(parser.denominators)


def parse_printed(latex: str, notation: Notation | None = None) -> Parsed:
    r"""Parse a formula printed in the paper into SymPy, exactly.

    Parameters
    ----------
    latex : str
        The formula as the paper prints it (without ``$``), e.g. a Kalman
        determinant ``\Delta`` or a switching function ``H_1 = p . f_1``.
    notation : Notation, optional
        Token -> Symbol table (default: none, so every symbol prints by SymPy's rules).

    Returns
    -------
    sympy.Expr, sympy relational or sympy.ImmutableMatrix
        An unevaluated relation for ``a = b`` (``\neq``, ``<``...), a matrix
        for a matrix environment or a bracketed comma list, otherwise an
        expression over the notation's Symbols.

    Raises
    ------
    LatexParseError
        On a syntax error, an unknown symbol or command, or an ambiguous form
        (the conventions are in the module docstring).

    Examples
    --------
    >>> import sympy as sp
    >>> u, E, th, t = sp.symbols("u E theta t", real=True)
    >>> n = Notation({"u": u, "E": E, r"\theta": th, "t": t})
    >>> parse_printed(r"\frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta \right )\,,", n)
    u*(E*cos(2*theta) - 1)/2
    """
    return parse_with_denominators(latex, notation)[0]
