"""The lexer of the LaTeX reader: tokens, the pre-pass normalisations and the errors.

:func:`tokenise` cuts a formula into tokens and applies the normalisations that
:mod:`kalman.latex` describes (spacing and sizing prefixes dropped,
differentials and braces recognised, digits after scripts split as TeX does);
:func:`brace_arguments` braces single-token arguments of scripts and accents.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import NamedTuple

import sympy as sp

from kalman.errors import LatexParseError

__all__ = ["Token", "brace_arguments", "fail", "tokenise"]

#: what :func:`parse_printed` can return
Parsed = sp.Expr | sp.core.relational.Relational | sp.ImmutableMatrix


class Token(NamedTuple):
    kind: str  # num, letter, cmd, op, begin, end, diff, rowsep, word; sym after notation matching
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
    |(?P<word>\\text\s*\{\s*(?P<wtext>if|otherwise)\s*\})
    |(?P<diff>\\intd(?![A-Za-z])|\\(?:mathrm|text|operatorname)\s*\{\s*d\s*\})
    |(?P<begin>\\begin\s*\{\s*(?P<benv>[A-Za-z]+)\s*\})
    |(?P<end>\\end\s*\{\s*(?P<eenv>[A-Za-z]+)\s*\})
    |(?P<lbrace>\\\{|\\lbrace(?![A-Za-z]))
    |(?P<rbrace>\\\}|\\rbrace(?![A-Za-z]))
    |(?P<vert>\\[lr]?vert(?![A-Za-z]))
    |(?P<cmd>\\[A-Za-z]+|\\%)
    |(?P<num>\d+(?:\.\d+)?)
    |(?P<letter>[A-Za-z])
    |(?P<op>[-+*/=<>()\[\]{}^_,&.;|'!:])
    """,
    re.VERBOSE,
)
_ARRAY_COLUMNS_RE = re.compile(r"\s*\{[^{}]*\}")

SCRIPTS = frozenset({"_", "^"})
ACCENTS = frozenset(
    {
        r"\bar", r"\vec", r"\dot", r"\ddot", r"\hat", r"\tilde", r"\check", r"\breve",
        r"\acute", r"\grave", r"\widehat", r"\widetilde", r"\overline", r"\underline",
        r"\mathrm", r"\mathbf", r"\mathit", r"\mathsf", r"\mathcal", r"\mathbb", r"\bm",
        r"\boldsymbol", r"\text", r"\operatorname",
    }
)  # fmt: skip
FUNCTIONS: Mapping[str, Callable[[sp.Expr], sp.Expr]] = MappingProxyType(
    {
        r"\sin": sp.sin, r"\cos": sp.cos, r"\tan": sp.tan, r"\cot": sp.cot,
        r"\sec": sp.sec, r"\csc": sp.csc, r"\arcsin": sp.asin, r"\arccos": sp.acos,
        r"\arctan": sp.atan, r"\sinh": sp.sinh, r"\cosh": sp.cosh, r"\tanh": sp.tanh,
        r"\exp": sp.exp, r"\ln": sp.log, r"\log": sp.log,
    }
)  # fmt: skip
FRACTIONS = frozenset({r"\frac", r"\dfrac", r"\tfrac"})
MULTIPLY = frozenset({r"\cdot", r"\times", "*"})
DIVIDE = frozenset({"/", r"\div"})
RELATIONS: Mapping[str, type] = MappingProxyType(
    {
        "=": sp.Eq, r"\neq": sp.Ne, r"\ne": sp.Ne, "<": sp.Lt, ">": sp.Gt,
        r"\leq": sp.Le, r"\le": sp.Le, r"\leqslant": sp.Le,
        r"\geq": sp.Ge, r"\ge": sp.Ge, r"\geqslant": sp.Ge,
    }
)  # fmt: skip
#: named constants; ``\%`` is the factor 1/100 (``65\%`` reads as 13/20)
CONSTANTS: Mapping[str, sp.Expr] = MappingProxyType({r"\pi": sp.pi, r"\%": sp.Rational(1, 100)})
MATRIX_ENVIRONMENTS = frozenset({"matrix", "pmatrix", "bmatrix", "Bmatrix", "array"})
TRANSPOSE_MARKS = frozenset({"T", r"\top", r"\intercal", r"\mathsf{T}", r"\mathrm{T}"})
OPENERS: Mapping[str, str] = MappingProxyType({"(": ")", "[": "]", r"\{": r"\}", "{": "}"})
RESERVED = frozenset({*FUNCTIONS, *FRACTIONS, *MULTIPLY, *DIVIDE, *RELATIONS, r"\sqrt", r"\int"})
_TRAILING = frozenset({",", ".", ";", "\\\\"})


def fail(message: str, source: str, pos: int | None) -> LatexParseError:
    """A one-line :class:`LatexParseError` pointing at ``pos`` in ``source``."""
    where = len(source) if pos is None else pos
    excerpt = " ".join(source[max(0, where - 15) : where + 15].split())
    return LatexParseError(f"latex: {message} at offset {where} (near '{excerpt}')")


def tokenise(source: str) -> list[Token]:
    """Cut ``source`` into tokens, applying the normalisations of the module docstring."""
    tokens: list[Token] = []
    pos = 0
    while pos < len(source):
        m = _TOKEN_RE.match(source, pos)
        if m is None:
            raise fail(f"unexpected character '{source[pos]}'", source, pos)
        kind = m.lastgroup
        end = m.end()
        if kind in ("space", "nulldelim", "sizer"):
            pos = end
            continue
        text = m.group()
        if kind == "num" and tokens and tokens[-1].text in SCRIPTS:
            text, end = text[0], pos + 1  # TeX: a script takes one character
        if kind == "begin":
            env = m.group("benv")
            if env == "array":  # skip the column specification
                spec = _ARRAY_COLUMNS_RE.match(source, end)
                end = spec.end() if spec else end
            tokens.append(Token("begin", rf"\begin{{{env}}}", pos, env))
        elif kind == "end":
            env = m.group("eenv")
            tokens.append(Token("end", rf"\end{{{env}}}", pos, env))
        elif kind == "word":
            tokens.append(Token("word", m.group("wtext"), pos))
        elif kind == "diff":
            tokens.append(Token("diff", r"\mathrm{d}", pos))
        elif kind == "lbrace":
            tokens.append(Token("op", r"\{", pos))
        elif kind == "rbrace":
            tokens.append(Token("op", r"\}", pos))
        elif kind == "vert":
            tokens.append(Token("op", "|", pos))
        elif kind == "rowsep":
            tokens.append(Token("rowsep", text, pos))
        else:
            tokens.append(Token(kind, text, pos))
        pos = end
    while tokens and tokens[-1].text in _TRAILING:
        tokens.pop()
    return tokens


def brace_arguments(tokens: list[Token]) -> list[Token]:
    """Brace the single-token argument of ``_``, ``^`` and accents: ``_0`` -> ``_{0}``."""
    out: list[Token] = []
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        out.append(tok)
        i += 1
        takes_argument = tok.text in SCRIPTS or (tok.kind == "cmd" and tok.text in ACCENTS)
        if takes_argument and i < len(tokens) and tokens[i].text != "{":
            arg = tokens[i]
            out.extend((Token("op", "{", arg.pos), arg, Token("op", "}", arg.pos)))
            i += 1
    return out
