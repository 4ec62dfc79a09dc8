r"""LaTeX in and out: the paper's printed formulas as SymPy, and SymPy as LaTeX.

Two directions, both exact.

* :func:`parse_printed` reads a formula as the paper prints it (Sections 2, 3
  and Appendix B), e.g. the determinant ``\Delta`` of Section 3 or ``H_1`` of
  eq. ``eq:hamiltonian``, and returns a SymPy expression over the library's
  own symbols (assumptions included), chosen by a :class:`Notation`.
* :func:`to_latex` prints a derived expression so that it parses back, with
  :func:`parse_printed` and with SymPy's own parser
  (``sympy.parsing.latex.parse_latex(..., backend="lark")``, see
  :func:`parse_with_sympy`), to an expression equal to the original;
  :func:`round_trip` checks this.

Why a parser of our own
-----------------------
SymPy's Lark grammar reads the argument of ``\cos`` as the whole rest of the
expression and keeps every reading, so ``\cos \theta + u y`` comes back as an
unresolved ambiguity (``cos(theta + u*y)`` or ``cos(theta) + u*y``); it also
rejects ``x^{2} y`` and ``(a + b) \cos c``, and also reads ``\left(`` as
``\le ft(``.  The paper's formulas are full of exactly these forms.  So
:func:`parse_printed` runs a tokenising pre-pass and then a small
recursive-descent parser with the paper's conventions (below), which either
returns the exact expression or raises :class:`LatexParseError`; it never
guesses between two readings.  :func:`to_latex` prints in the restricted form
SymPy's parser does read unambiguously (explicit ``\cdot``, every function
call wrapped in braces), so both parsers can check every export.

The pre-pass
------------
A single regular expression (``_TOKEN_RE``) cuts the text into tokens; in the
same pass it

* drops spacing (``\,``, ``\!``, ``\;``, ``\:``, ``\quad``, ``~``,
  ``\displaystyle``, ``\limits``) and the sizing prefixes ``\left``,
  ``\right``, ``\big`` ... (``\left.`` and ``\right.`` vanish entirely), so
  ``\left \{ ... \right \}`` and ``\left [ ... \right ]`` are plain groups;
* reads ``\intd`` (the paper's macro), ``\mathrm{d}`` and ``\text{d}`` as the
  differential of an integral;
* reads ``\{``/``\lbrace`` and ``\}``/``\rbrace`` as grouping braces and
  ``\vert``/``\lvert``/``\rvert`` as ``|``;
* splits a digit run after ``_`` or ``^`` as TeX does (``x^23`` is
  ``x^{2} 3``, which the parser then refuses for want of a ``\cdot``).

Then trailing punctuation (``,``, ``.``, ``;``, ``\\``) is dropped, a
single-token argument of ``_``, ``^`` or an accent is braced (``\bar\theta_0``
becomes ``\bar{\theta}_{0}``), every notation token is replaced by a
placeholder token carrying the notation's Symbol (longest match first, on
whole tokens), and alignment ``&`` outside a matrix is dropped.

Conventions of the parser
-------------------------
* ``\cos 2 \theta`` is ``cos(2 theta)``: an unbraced argument is an optional
  number followed by one symbol (with its own superscript, if any), so
  ``\cos \theta + u y`` is ``cos(theta) + u y`` and ``\cos \bar{\theta}_0
  (E - 1)`` is ``cos(theta_bar_0) (E - 1)``; a symbol or number right after
  such an argument (``\cos \theta y``, ``\sin \pi t``, ``\cos 2 \cdot
  \theta``) is refused as ambiguous.  ``\cos(...)`` and ``\cos{...}`` take
  the group; ``\cos^2 \theta`` is ``cos(theta)^2``.
* Adjacent factors multiply.  A factor that starts with a number needs an
  explicit ``\cdot`` (``x 2`` is refused), and ``a / b c`` is refused as
  ambiguous: write ``\frac{a}{b c}`` or ``(a / b) c``.
* A notation symbol applied to the time token, ``u(t)``, is that symbol;
  applied to any other single token (``y(0)``) it is refused as ambiguous.
* ``[a, b, c]`` is a row matrix and ``[a, b, c]^T`` a column; ``^T``,
  ``^\top`` and ``^\intercal`` transpose a matrix; ``\begin{matrix}``,
  ``pmatrix``, ``bmatrix`` and ``array`` give matrices.
* Decimal numbers are read as exact rationals (``0.5`` is ``1/2``).
* ``=``, ``\neq``, ``<``, ``>``, ``\leq``, ``\geq`` (and ``\le``,
  ``\leqslant``...) give an unevaluated relation; chains are refused.
* ``\int_{a}^{b} f \intd\xi`` is an unevaluated :class:`sympy.Integral`.

SymPy's parser, for checking exports
------------------------------------
:func:`parse_with_sympy` runs the same pre-pass, writes each notation symbol
(and ``\pi``) as a placeholder SymPy's grammar reads as one symbol
(``Q_{aa}``, ``Q_{ab}``...), calls ``parse_latex(..., backend="lark")`` and
maps the placeholders back to the notation's Symbols.

Limits
------
Operator formulas (Faxén integrals of ``\nabla`` terms, Poisson brackets,
cross products, abstract ``f(z, u)``) are refused, not approximated.  The
imaginary unit is not read.  A Float prints as a decimal and parses back as
the exact rational of that decimal.  SymPy's grammar also reads ``\cosh`` as
``\cos h``, so hyperbolic functions round-trip through :func:`parse_printed`
only (:attr:`RoundTrip.via_sympy` is then ``False``).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType
from typing import NamedTuple

import sympy as sp
from sympy.printing.latex import LatexPrinter

from kalman.errors import KalmanError

__all__ = [
    "LatexParseError",
    "Notation",
    "NotationError",
    "RoundTrip",
    "latex_display",
    "notation_for",
    "parse_printed",
    "parse_with_sympy",
    "round_trip",
    "round_trips",
    "to_latex",
]

#: what :func:`parse_printed` can return
Parsed = sp.Expr | sp.core.relational.Relational | sp.ImmutableMatrix


class LatexParseError(KalmanError):
    """A LaTeX formula cannot be read exactly (syntax, unknown symbol, ambiguity)."""


class NotationError(KalmanError):
    """A :class:`Notation` is malformed (a key is not one symbol token, a value not a Symbol)."""


# --------------------------------------------------------------------------- tokens


class _Token(NamedTuple):
    kind: str  # num, letter, cmd, op, begin, end, diff, rowsep; sym after notation matching
    text: str  # canonical text (``\lbrace`` -> ``\{``)
    pos: int  # offset in the original string
    value: object = None  # the Symbol of a ``sym`` token, the environment of begin/end


_TOKEN_RE = re.compile(
    r"""
    (?P<space>\s+|~|\\[,!;:\ ]
        |\\(?:quad|qquad|displaystyle|textstyle|limits|nolimits)(?![A-Za-z])
        |\\mathop\s*\{\s*\})
    |(?P<nulldelim>\\(?:left|right)\s*\.)
    |(?P<sizer>\\(?:left|right|[bB]igg?[lr]?)(?![A-Za-z]))
    |(?P<rowsep>\\\\)
    |(?P<diff>\\intd(?![A-Za-z])|\\(?:mathrm|text|operatorname)\s*\{\s*d\s*\})
    |(?P<begin>\\begin\s*\{\s*(?P<benv>[A-Za-z]+)\s*\})
    |(?P<end>\\end\s*\{\s*(?P<eenv>[A-Za-z]+)\s*\})
    |(?P<lbrace>\\\{|\\lbrace(?![A-Za-z]))
    |(?P<rbrace>\\\}|\\rbrace(?![A-Za-z]))
    |(?P<vert>\\[lr]?vert(?![A-Za-z]))
    |(?P<cmd>\\[A-Za-z]+)
    |(?P<num>\d+(?:\.\d+)?)
    |(?P<letter>[A-Za-z])
    |(?P<op>[-+*/=<>()\[\]{}^_,&.;|'!:])
    """,
    re.VERBOSE,
)
_ARRAY_COLUMNS_RE = re.compile(r"\s*\{[^{}]*\}")

_SCRIPTS = frozenset({"_", "^"})
_ACCENTS = frozenset(
    {
        r"\bar", r"\vec", r"\dot", r"\ddot", r"\hat", r"\tilde", r"\check", r"\breve",
        r"\acute", r"\grave", r"\widehat", r"\widetilde", r"\overline", r"\underline",
        r"\mathrm", r"\mathbf", r"\mathit", r"\mathsf", r"\mathcal", r"\mathbb", r"\bm",
        r"\boldsymbol", r"\text", r"\operatorname",
    }
)  # fmt: skip
_FUNCTIONS: Mapping[str, Callable[[sp.Expr], sp.Expr]] = MappingProxyType(
    {
        r"\sin": sp.sin, r"\cos": sp.cos, r"\tan": sp.tan, r"\cot": sp.cot,
        r"\sec": sp.sec, r"\csc": sp.csc, r"\arcsin": sp.asin, r"\arccos": sp.acos,
        r"\arctan": sp.atan, r"\sinh": sp.sinh, r"\cosh": sp.cosh, r"\tanh": sp.tanh,
        r"\exp": sp.exp, r"\ln": sp.log, r"\log": sp.log,
    }
)  # fmt: skip
_FRACTIONS = frozenset({r"\frac", r"\dfrac", r"\tfrac"})
_MULTIPLY = frozenset({r"\cdot", r"\times", "*"})
_DIVIDE = frozenset({"/", r"\div"})
_RELATIONS: Mapping[str, type] = MappingProxyType(
    {
        "=": sp.Eq, r"\neq": sp.Ne, r"\ne": sp.Ne, "<": sp.Lt, ">": sp.Gt,
        r"\leq": sp.Le, r"\le": sp.Le, r"\leqslant": sp.Le,
        r"\geq": sp.Ge, r"\ge": sp.Ge, r"\geqslant": sp.Ge,
    }
)  # fmt: skip
_CONSTANTS: Mapping[str, sp.Expr] = MappingProxyType({r"\pi": sp.pi})
_MATRIX_ENVIRONMENTS = frozenset({"matrix", "pmatrix", "bmatrix", "Bmatrix", "array"})
_TRANSPOSE_MARKS = frozenset({"T", r"\top", r"\intercal", r"\mathsf{T}", r"\mathrm{T}"})
_OPENERS: Mapping[str, str] = MappingProxyType({"(": ")", "[": "]", r"\{": r"\}", "{": "}"})
_RESERVED = frozenset(
    {*_FUNCTIONS, *_FRACTIONS, *_MULTIPLY, *_DIVIDE, *_RELATIONS, r"\sqrt", r"\int"}
)
_TRAILING = frozenset({",", ".", ";", "\\\\"})


def _fail(message: str, source: str, pos: int | None) -> LatexParseError:
    """A one-line :class:`LatexParseError` pointing at ``pos`` in ``source``."""
    where = len(source) if pos is None else pos
    excerpt = " ".join(source[max(0, where - 15) : where + 15].split())
    return LatexParseError(f"latex: {message} at offset {where} (near '{excerpt}')")


def _tokenise(source: str) -> list[_Token]:
    """Cut ``source`` into tokens, applying the normalisations of the module docstring."""
    tokens: list[_Token] = []
    pos = 0
    while pos < len(source):
        m = _TOKEN_RE.match(source, pos)
        if m is None:
            raise _fail(f"unexpected character '{source[pos]}'", source, pos)
        kind = m.lastgroup
        end = m.end()
        if kind in ("space", "nulldelim", "sizer"):
            pos = end
            continue
        text = m.group()
        if kind == "num" and tokens and tokens[-1].text in _SCRIPTS:
            text, end = text[0], pos + 1  # TeX: a script takes one character
        if kind == "begin":
            env = m.group("benv")
            if env == "array":  # skip the column specification
                spec = _ARRAY_COLUMNS_RE.match(source, end)
                end = spec.end() if spec else end
            tokens.append(_Token("begin", rf"\begin{{{env}}}", pos, env))
        elif kind == "end":
            env = m.group("eenv")
            tokens.append(_Token("end", rf"\end{{{env}}}", pos, env))
        elif kind == "diff":
            tokens.append(_Token("diff", r"\mathrm{d}", pos))
        elif kind == "lbrace":
            tokens.append(_Token("op", r"\{", pos))
        elif kind == "rbrace":
            tokens.append(_Token("op", r"\}", pos))
        elif kind == "vert":
            tokens.append(_Token("op", "|", pos))
        elif kind == "rowsep":
            tokens.append(_Token("rowsep", text, pos))
        else:
            tokens.append(_Token(kind, text, pos))
        pos = end
    while tokens and tokens[-1].text in _TRAILING:
        tokens.pop()
    return tokens


def _brace_arguments(tokens: list[_Token]) -> list[_Token]:
    """Brace the single-token argument of ``_``, ``^`` and accents: ``_0`` -> ``_{0}``."""
    out: list[_Token] = []
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        out.append(tok)
        i += 1
        takes_argument = tok.text in _SCRIPTS or (tok.kind == "cmd" and tok.text in _ACCENTS)
        if takes_argument and i < len(tokens) and tokens[i].text != "{":
            arg = tokens[i]
            out.extend((_Token("op", "{", arg.pos), arg, _Token("op", "}", arg.pos)))
            i += 1
    return out


def _key_tokens(key: str) -> tuple[str, ...]:
    """The canonical token texts of a notation key, or a :class:`NotationError`."""
    if not isinstance(key, str) or not key.strip():
        raise NotationError(f"symbols: key '{key}' must be a non-empty LaTeX string")
    try:
        tokens = _brace_arguments(_tokenise(key))
    except LatexParseError as exc:
        raise NotationError(f"symbols: key '{key}' is not valid LaTeX ({exc})") from None
    if not tokens:
        raise NotationError(f"symbols: key '{key}' must be a non-empty LaTeX string")
    depth = 0
    for i, tok in enumerate(tokens):
        if tok.text in _SCRIPTS and (i + 1 == len(tokens) or tokens[i + 1].text != "{"):
            raise NotationError(f"symbols: key '{key}' has a script without an argument")
        allowed = tok.kind in ("letter", "num") or (tok.kind == "cmd" and tok.text not in _RESERVED)
        allowed = allowed or (tok.kind == "op" and tok.text in {"_", "^", "{", "}"})
        if not allowed:
            raise NotationError(f"symbols: key '{key}' must be one symbol, found '{tok.text}'")
        depth += {"{": 1, "}": -1}.get(tok.text, 0) if tok.kind == "op" else 0
        if depth < 0:
            break
    if depth != 0 or tokens[0].kind not in ("letter", "cmd"):
        raise NotationError(f"symbols: key '{key}' must be one symbol with balanced braces")
    return tuple(tok.text for tok in tokens)


# --------------------------------------------------------------------------- notation


@dataclass(frozen=True)
class Notation:
    r"""How the paper's LaTeX tokens map to the library's symbols.

    Parameters
    ----------
    symbols : Mapping[str, sympy.Symbol]
        ``{LaTeX token: Symbol}``, e.g. ``{r"\bar{\theta}_0": theta_bar_0}``.
        Keys are compared token by token after bracing single-token
        arguments, so ``p_\theta`` and ``p_{\theta}`` are the same key.  The
        first key listed for a symbol is the one :func:`to_latex` prints.
    time : str
        The time token; ``u(t)`` reads as ``u`` for every notation symbol.

    Examples
    --------
    >>> import sympy as sp
    >>> th = sp.Symbol("theta", real=True)
    >>> n = Notation({r"\theta": th})
    >>> n.token(th)
    '\\theta'
    """

    symbols: Mapping[str, sp.Symbol]
    time: str = "t"
    _index: Mapping[str, tuple[tuple[tuple[str, ...], sp.Symbol], ...]] = field(
        init=False, repr=False, compare=False
    )
    _printed: Mapping[sp.Symbol, str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.symbols, Mapping):
            raise NotationError("symbols: must be a mapping from LaTeX tokens to sympy Symbols")
        if not isinstance(self.time, str):
            raise NotationError(f"time: must be a LaTeX token string, got {self.time!r}")
        table = dict(self.symbols)
        seen: dict[tuple[str, ...], str] = {}
        index: dict[str, list[tuple[tuple[str, ...], sp.Symbol]]] = {}
        printed: dict[sp.Symbol, str] = {}
        for key, symbol in table.items():
            if not isinstance(symbol, sp.Symbol):
                raise NotationError(f"symbols: value of '{key}' must be a sympy Symbol")
            canon = _key_tokens(key)
            if canon in seen:
                raise NotationError(f"symbols: keys '{seen[canon]}' and '{key}' are one token")
            seen[canon] = key
            index.setdefault(canon[0], []).append((canon, symbol))
            printed.setdefault(symbol, key)
        frozen_index = {k: tuple(sorted(v, key=lambda e: -len(e[0]))) for k, v in index.items()}
        object.__setattr__(self, "symbols", MappingProxyType(table))
        object.__setattr__(self, "_index", MappingProxyType(frozen_index))
        object.__setattr__(self, "_printed", MappingProxyType(printed))

    def __hash__(self) -> int:
        return hash((tuple(self.symbols.items()), self.time))

    def symbol(self, token: str) -> sp.Symbol:
        """The Symbol of ``token`` (any spelling of the key), or a :class:`NotationError`."""
        canon = _key_tokens(token)
        for key_tokens, symbol in self._index.get(canon[0], ()):
            if key_tokens == canon:
                return symbol
        raise NotationError(f"token: '{token}' is not in the notation")

    def token(self, symbol: sp.Symbol) -> str:
        """The LaTeX token printed for ``symbol``, or a :class:`NotationError`."""
        if symbol not in self._printed:
            raise NotationError(f"symbol: {symbol!r} (with its assumptions) is not in the notation")
        return self._printed[symbol]

    @property
    def time_symbol(self) -> sp.Symbol | None:
        """The Symbol of the time token, if the notation has one."""
        try:
            return self.symbol(self.time)
        except NotationError:
            return None

    def extended(self, symbols: Mapping[str, sp.Symbol]) -> Notation:
        """A new notation with ``symbols`` added (a key already present is replaced)."""
        return Notation({**self.symbols, **dict(symbols)}, time=self.time)


#: the notation with no tokens (the default): symbols print by SymPy's own rules
_EMPTY = Notation({})


def _token(name: str) -> str:
    """A LaTeX token for a symbol name: ``x_bar_0`` is ``\\bar{x}_0``, ``p_x`` is ``p_{x}``."""
    for suffix, wrap in (("_bar_0", r"\bar{{{}}}_0"), ("_bar", r"\bar{{{}}}")):
        if name.endswith(suffix) and len(name) > len(suffix):
            return wrap.format(_token(name[: -len(suffix)]))
    if name.startswith("p_") and len(name) > 2:
        return f"p_{{{_token(name[2:])}}}"
    token = sp.latex(sp.Symbol(name))
    if re.fullmatch(r"[A-Za-z]{2,}", token):
        return rf"\mathrm{{{token}}}"
    return token


@cache
def _notation(symbols: tuple[sp.Symbol, ...], base: Notation) -> Notation:
    extra: dict[str, sp.Symbol] = {}
    taken = {token for token, symbol in base.symbols.items() if symbol in symbols}
    for symbol in symbols:
        try:
            base.token(symbol)
            continue
        except NotationError:
            pass
        for token in (
            _token(symbol.name),
            rf"\mathrm{{{re.sub(r'[^A-Za-z0-9]', '', symbol.name)}}}",
        ):
            if token in extra or token in taken:
                continue
            try:
                Notation({token: symbol})
            except NotationError:
                continue
            extra[token] = symbol
            break
    return base.extended(extra) if extra else base


def notation_for(symbols: Iterable[sp.Symbol], base: Notation | None = None) -> Notation:
    """``base`` (a paper's notation), extended with a token for every other symbol given.

    A symbol already in ``base`` keeps its token;
    another gets one from its name (``omega`` is ``\\omega``, ``x1`` is
    ``x_{1}``, ``x1_bar_0`` is ``\\bar{x_{1}}_0``, ``p_x1`` is
    ``p_{x_{1}}``, ``vel`` is ``\\mathrm{vel}``), replacing a paper token it
    collides with.  The result depends on the set of symbols alone.
    """
    ordered = tuple(sorted(set(symbols), key=lambda s: (s.name, str(s.assumptions0))))
    return _notation(ordered, _EMPTY if base is None else base)


def _resolve(notation: Notation | None) -> Notation:
    if notation is None:
        return _EMPTY
    if not isinstance(notation, Notation):
        raise NotationError(f"notation: must be a Notation, got {type(notation).__name__}")
    return notation


def _prepare(latex: str, notation: Notation) -> list[_Token]:
    """The token stream of ``latex`` with notation tokens replaced by ``sym`` tokens."""
    if not isinstance(latex, str):
        raise LatexParseError(f"latex: must be a string, got {type(latex).__name__}")
    tokens = _brace_arguments(_tokenise(latex))
    out: list[_Token] = []
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        for key, symbol in notation._index.get(tok.text, ()):
            if tuple(t.text for t in tokens[i : i + len(key)]) == key:
                out.append(_Token("sym", "".join(key), tok.pos, symbol))
                i += len(key)
                break
        else:
            out.append(tok)
            i += 1
    kept: list[_Token] = []
    depth = 0
    for tok in out:
        depth += {"begin": 1, "end": -1}.get(tok.kind, 0)
        if not (tok.text == "&" and depth == 0):
            kept.append(tok)
    return kept


# --------------------------------------------------------------------------- parser


class _Parser:
    """Recursive descent over the prepared tokens (grammar in the module docstring)."""

    def __init__(self, tokens: list[_Token], source: str, notation: Notation) -> None:
        self.tokens = tokens
        self.source = source
        self.i = 0
        self.time = notation.time_symbol
        self.abs_depth = 0
        self.integral_depth = 0

    # -- helpers
    def peek(self, k: int = 0) -> _Token | None:
        j = self.i + k
        return self.tokens[j] if j < len(self.tokens) else None

    def take(self) -> _Token:
        tok = self.peek()
        if tok is None:
            raise self.error("unexpected end of formula")
        self.i += 1
        return tok

    def at(self, *texts: str) -> bool:
        tok = self.peek()
        return tok is not None and tok.kind not in ("sym", "num", "letter") and tok.text in texts

    def expect(self, text: str) -> _Token:
        if not self.at(text):
            tok = self.peek()
            found = "the end" if tok is None else f"'{tok.text}'"
            raise self.error(f"expected '{text}', found {found}")
        return self.take()

    def error(self, message: str, tok: _Token | None = None) -> LatexParseError:
        tok = tok if tok is not None else self.peek()
        return _fail(message, self.source, None if tok is None else tok.pos)

    # -- grammar
    def statement(self) -> Parsed:
        lhs = self.expression()
        tok = self.peek()
        if tok is not None and tok.kind in ("op", "cmd") and tok.text in _RELATIONS:
            self.take()
            rhs = self.expression()
            nxt = self.peek()
            if nxt is not None and nxt.text in _RELATIONS and nxt.kind in ("op", "cmd"):
                raise self.error("chained relations are not supported; parse each one")
            self.finish()
            try:
                return _RELATIONS[tok.text](lhs, rhs, evaluate=False)
            except (TypeError, ValueError) as exc:
                raise self.error(f"cannot form the relation ({exc})", tok) from None
        self.finish()
        return lhs

    def finish(self) -> None:
        tok = self.peek()
        if tok is not None:
            raise self.error(f"unexpected '{tok.text}'")

    def expression(self) -> sp.Basic:
        sign = self.take().text if self.at("+", "-") else "+"
        value = self.term()
        value = -value if sign == "-" else value
        while self.at("+", "-"):
            op = self.take()
            rhs = self.term()
            value = self.combine(op, value, rhs)
        return value

    def combine(self, op: _Token, a: sp.Basic, b: sp.Basic) -> sp.Basic:
        if op.text in _DIVIDE and _is_matrix(b):
            raise self.error("cannot divide by a matrix", op)
        if op.text in _DIVIDE and b.is_zero is True:
            raise self.error("division by zero", op)
        try:
            if op.text == "+":
                return a + b
            if op.text == "-":
                return a - b
            return a / b if op.text in _DIVIDE else a * b
        except (TypeError, ValueError, sp.ShapeError) as exc:
            raise self.error(f"incompatible operands ({exc})", op) from None

    def starts_factor(self, tok: _Token | None) -> bool:
        if tok is None:
            return False
        if tok.kind in ("num", "sym", "begin"):
            return True
        if tok.kind == "letter":
            return not (self.integral_depth and tok.text == "d")
        if tok.kind == "cmd":
            return (
                tok.text in _FUNCTIONS
                or tok.text in _FRACTIONS
                or tok.text in _ACCENTS
                or (tok.text in (r"\sqrt", r"\int", *_CONSTANTS))
            )
        if tok.kind == "op":
            return tok.text in _OPENERS or (tok.text == "|" and not self.abs_depth)
        return False

    def term(self) -> sp.Basic:
        value = self.factor()
        after_divide = False
        while True:
            tok = self.peek()
            if tok is not None and tok.kind in ("op", "cmd") and tok.text in _MULTIPLY | _DIVIDE:
                self.take()
                value = self.combine(tok, value, self.factor())
                after_divide = tok.text in _DIVIDE
            elif self.starts_factor(tok):
                if after_divide:
                    raise self.error("'a / b c' is ambiguous; write \\frac{a}{b c} or (a / b) c")
                if tok.kind == "num":
                    raise self.error("a number after a factor needs an explicit \\cdot")
                value = self.combine(_Token("op", "*", tok.pos), value, self.factor())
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
        if _is_matrix(base) and inner in _TRANSPOSE_MARKS:
            self.i = j
            return base.T
        if inner in (r"\top", r"\intercal"):
            raise self.error("transpose of a scalar", caret)
        self.i = start
        exponent = self.braced()
        try:
            return base**exponent
        except (TypeError, ValueError, sp.NonSquareMatrixError) as exc:
            raise self.error(f"cannot raise to this power ({exc})", caret) from None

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
                rest = _Token("num", tok.text[1:], tok.pos + 1)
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
        if tok.kind == "begin":
            return self.matrix()
        if tok.kind == "letter":
            raise self.error(f"unknown symbol '{tok.text}'; add it to the Notation")
        if tok.kind == "op" and tok.text in _OPENERS:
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
            elif single and inner is not None and inner.kind in ("sym", "num", "letter"):
                raise self.error(
                    f"'{tok.text}({inner.text})' reads as an evaluation; "
                    f"write {tok.text} \\cdot ({inner.text}) for a product",
                    tok,
                )
        return tok.value

    def group(self) -> sp.Basic:
        opener = self.take()
        closer = _OPENERS[opener.text]
        items = [self.expression()]
        while self.at(","):
            self.take()
            items.append(self.expression())
        self.expect(closer)
        if len(items) == 1:
            return items[0]
        if opener.text != "[":
            raise self.error("a comma list is a vector only in brackets: [a, b]^T", opener)
        if any(_is_matrix(item) for item in items):
            raise self.error("vector entries must be scalars", opener)
        return sp.ImmutableMatrix([items])

    def matrix(self) -> sp.ImmutableMatrix:
        begin = self.take()
        if begin.value not in _MATRIX_ENVIRONMENTS:
            raise self.error(f"unsupported environment '{begin.value}'", begin)
        rows: list[list[sp.Basic]] = [[]]
        while True:
            if self.peek() is not None and self.peek().kind == "end":
                break
            rows[-1].append(self.expression())
            if self.at("&"):
                self.take()
            elif self.peek() is not None and self.peek().kind == "rowsep":
                self.take()
                rows.append([])
            else:
                break
        end = self.peek()
        if end is None or end.kind != "end" or end.value != begin.value:
            raise self.error(f"expected \\end{{{begin.value}}}")
        self.take()
        if not rows[-1]:
            rows.pop()
        if not rows or len({len(row) for row in rows}) != 1:
            raise self.error("matrix rows must be non-empty and of equal length", begin)
        if any(_is_matrix(entry) for row in rows for entry in row):
            raise self.error("matrix entries must be scalars", begin)
        return sp.ImmutableMatrix(rows)

    def command(self) -> sp.Basic:
        tok = self.take()
        name = tok.text
        if name in _FRACTIONS:
            numerator = self.argument()
            denominator = self.argument()
            return self.combine(_Token("op", "/", tok.pos), numerator, denominator)
        if name == r"\sqrt":
            degree = None
            if self.at("["):
                self.take()
                degree = self.expression()
                self.expect("]")
            radicand = self.argument()
            return sp.sqrt(radicand) if degree is None else sp.root(radicand, degree)
        if name in _FUNCTIONS:
            return self.function(tok)
        if name == r"\int":
            return self.integral(tok)
        if name in _CONSTANTS:
            return _CONSTANTS[name]
        if name in _ACCENTS:
            self.i -= 1
            raise self.error(f"unknown symbol '{self.spelling()}'; add it to the Notation", tok)
        raise self.error(f"unsupported command '{name}'", tok)

    def spelling(self) -> str:
        """The text of an accent construct at the cursor (for messages)."""
        parts, depth = [], 0
        for tok in self.tokens[self.i :]:
            parts.append(tok.text)
            depth += {"{": 1, "}": -1}.get(tok.text, 0)
            if depth == 0 and tok.text == "}":
                break
        return "".join(parts)

    def function(self, name: _Token) -> sp.Basic:
        exponent = None
        if self.at("^"):
            self.take()
            exponent = self.braced()
            if exponent.is_negative:
                raise self.error(
                    f"{name.text}^{{{exponent}}} is ambiguous; write an inverse or a quotient", name
                )
        tok = self.peek()
        if tok is not None and tok.kind == "op" and tok.text in _OPENERS:
            arg = self.group()
        else:
            arg = self.bare_argument(name)
            nxt = self.peek()
            if nxt is not None and (
                nxt.kind in ("sym", "num", "letter")
                or nxt.text in _FRACTIONS
                or nxt.text in _CONSTANTS
                or nxt.text == r"\sqrt"
            ):
                raise self.error(f"where the argument of {name.text} ends is ambiguous; brace it")
        if _is_matrix(arg):
            raise self.error(f"{name.text} of a matrix", name)
        value = _FUNCTIONS[name.text](arg)
        return value if exponent is None else value**exponent

    def bare_argument(self, name: _Token) -> sp.Basic:
        """An unbraced argument: ``\\frac{..}{..}``, or ``[number] [symbol[^script]]``."""
        tok = self.peek()
        if tok is not None and tok.kind == "cmd" and tok.text in _FRACTIONS:
            return self.command()
        coefficient: sp.Basic = sp.Integer(1)
        if tok is not None and tok.kind == "num":
            self.take()
            coefficient = sp.Rational(tok.text)
            tok = self.peek()
            follows = tok is not None and tok.kind in ("op", "cmd")
            if follows and (tok.text in _OPENERS or tok.text in _MULTIPLY | _DIVIDE):
                raise self.error(f"ambiguous argument of {name.text}; brace it", tok)
            if tok is None or not (tok.kind == "sym" or tok.text in _CONSTANTS):
                return coefficient
        if tok is not None and (
            tok.kind == "sym" or (tok.kind == "cmd" and tok.text in _CONSTANTS)
        ):
            atom = self.symbol() if tok.kind == "sym" else _CONSTANTS[self.take().text]
            if self.at("^"):
                atom = self.power(atom)
            return coefficient * atom
        raise self.error(f"{name.text} needs an argument", name)

    def integral(self, tok: _Token) -> sp.Basic:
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


def _is_matrix(value: object) -> bool:
    return isinstance(value, sp.MatrixBase)


def parse_printed(latex: str, notation: Notation | None = None) -> Parsed:
    r"""Parse a formula printed in the paper into SymPy, exactly.

    Parameters
    ----------
    latex : str
        The formula as the paper prints it (without ``$``), e.g. the
        determinant ``\Delta`` of Section 3 or ``H_1`` of eq.
        ``eq:hamiltonian``.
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
    notation = _resolve(notation)
    tokens = _prepare(latex, notation)
    if not tokens:
        raise LatexParseError("latex: the formula is empty")
    parsed = _Parser(tokens, latex, notation).statement()
    _check_defined(parsed)
    return parsed


def _check_defined(parsed: Parsed) -> None:
    """Refuse results with an undefined part (``0^{-1}`` gives ``zoo``)."""
    if parsed.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
        raise LatexParseError("latex: the formula has an infinite or undefined part")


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
    tokens = _prepare(latex, notation)
    names: dict[sp.Basic, str] = {}
    parts: list[str] = []
    for tok in tokens:
        if tok.kind == "letter":
            raise _fail(f"unknown symbol '{tok.text}'; add it to the Notation", latex, tok.pos)
        if tok.kind == "sym" or (tok.kind == "cmd" and tok.text in _CONSTANTS):
            value = tok.value if tok.kind == "sym" else _CONSTANTS[tok.text]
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

    notation = _resolve(notation)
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
        if isinstance(expr, sp.Function):
            exponent = kwargs.pop("exp", None)
            braced = "{" + super()._print(expr, **kwargs) + "}"
            return braced if exponent is None else f"{braced}^{{{exponent}}}"
        return super()._print(expr, **kwargs)

    def _print_exp(self, expr: sp.Expr, exp: str | None = None) -> str:
        return rf"\exp{{\left({self._print(expr.args[0])} \right)}}"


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
    notation = _resolve(notation)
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
    (:func:`notation_for`), so the display parses back.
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
    notation = _resolve(notation)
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
