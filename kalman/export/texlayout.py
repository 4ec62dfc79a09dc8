r"""Displayed equations that fit the page: long expressions broken over lines.

:func:`kalman.latex.printer.to_latex` prints an expression on one line.  For a
document, :func:`display_lines` cuts it into lines no wider than a budget
(an estimate in character widths, :func:`estimated_width`), in two steps.

1. :func:`layout` prints the expression as :func:`~kalman.latex.printer.to_latex`
   does, except that a product or quotient too wide for a line is written
   with its long factors in parentheses and a long denominator as a factor
   ``\frac{1}{D} \cdot (...)`` or ``\left(D\right)^{-1}``, since nothing
   inside ``\frac{..}{..}`` can be broken.
2. :func:`break_lines` cuts the text before a ``+`` or ``-`` (or, inside
   a term still too wide, a ``\cdot``) outside every brace and environment,
   preferring the outermost level: a cut inside a parenthesis ``\left( ..
   \right)`` is made only where the bracketed term alone is too wide for a
   line, and then the parenthesis is closed with ``\right.`` and reopened
   with ``\left.``.

Both LaTeX parsers of :mod:`kalman.latex` drop ``\left.`` and ``\right.``,
so the lines joined by a space parse back to the expression
(:func:`joined`); the tests check this for every exported record.  A
function argument (``\cos{\left(..\right)}``) is never cut.
"""

from __future__ import annotations

import re

import sympy as sp

from kalman.latex.notation import Notation
from kalman.latex.printer import to_latex
from kalman.latex.tex_text import fitted, is_safe_math

__all__ = [
    "LINE_WIDTH",
    "break_lines",
    "display_fractions",
    "display_lines",
    "display_printed",
    "estimated_width",
    "joined",
    "layout",
]

#: the default width of a line, in character widths (an A4 page with 2 cm margins at 10 pt)
LINE_WIDTH = 64

_TOKEN_RE = re.compile(r"\\[A-Za-z]+|\\.|\s+|.", re.DOTALL)
_NAMED = {
    "sin", "cos", "tan", "cot", "sec", "csc", "log", "exp", "ln", "sinh", "cosh", "tanh",
    "arcsin", "arccos", "arctan", "operatorname", "min", "max",
}  # fmt: skip
_ZERO_WIDTH = {r"\left", r"\right", r"\displaystyle", r"\,", r"\!", r"\;", r"\:"}


def _argument(tokens: list[str], i: int) -> tuple[float, int]:
    """Width of the TeX argument starting at ``tokens[i]`` and the index after it."""
    while i < len(tokens) and tokens[i].isspace():
        i += 1
    if i >= len(tokens):
        return 0.0, i
    if tokens[i] == "{":
        return _width(tokens, i + 1, closing=True)
    return _width(tokens[i : i + 1], 0)[0], i + 1


def _width(tokens: list[str], i: int, closing: bool = False) -> tuple[float, int]:
    """Estimated width of ``tokens[i:]`` (up to the matching ``}`` when ``closing``)."""
    total = 0.0
    while i < len(tokens):
        tok = tokens[i]
        i += 1
        if tok == "}" and closing:
            return total, i
        if tok == "{":
            inner, i = _width(tokens, i, closing=True)
            total += inner
        elif tok in ("^", "_"):
            inner, i = _argument(tokens, i)
            total += 0.7 * inner
        elif tok in (r"\frac", r"\dfrac", r"\tfrac"):
            top, i = _argument(tokens, i)
            bottom, i = _argument(tokens, i)
            total += max(top, bottom) + 0.5
        elif tok in (r"\begin", r"\end"):
            _, i = _argument(tokens, i)  # the environment name
        elif tok in _ZERO_WIDTH or tok.isspace():
            if tok in (r"\left", r"\right") and i < len(tokens) and tokens[i] == ".":
                i += 1
        elif tok in ("+", "-", "=", "&", r"\\"):
            total += 2.0
        elif tok == r"\cdot":
            total += 1.2
        elif tok.startswith("\\") and tok[1:] in _NAMED:
            total += 0.8 * len(tok[1:])
        else:
            total += 1.0
    return total, i


def estimated_width(latex: str) -> float:
    """Rough printed width of ``latex`` in character widths (fractions count their wider part)."""
    return _width(_TOKEN_RE.findall(latex), 0)[0]


# --------------------------------------------------------------------------- layout


def _parenthesised(expr: sp.Basic, notation: Notation, width: float) -> str:
    return rf"\left({layout(expr, notation, width)}\right)"


def _factor(expr: sp.Basic, notation: Notation, width: float) -> str:
    """One factor of a product, parenthesised where needed."""
    if isinstance(expr, sp.Add):
        return _parenthesised(expr, notation, width)
    if isinstance(expr, sp.Pow) and not expr.exp.is_Integer:
        return to_latex(expr, notation)
    if isinstance(expr, sp.Pow) and isinstance(expr.base, sp.Add | sp.Mul):
        base = _parenthesised(expr.base, notation, width)
        return f"{base}^{{{to_latex(expr.exp, notation)}}}"
    return layout(expr, notation, width)


def layout(expr: sp.Basic, notation: Notation, width: float = LINE_WIDTH) -> str:
    r"""LaTeX of ``expr`` that :func:`break_lines` can cut into lines of ``width``.

    The same text as :func:`~kalman.latex.printer.to_latex` when it fits on a line;
    otherwise sums, products and quotients are written term by term and
    factor by factor (long factors in ``\left( .. \right)``), recursively.
    """
    text = to_latex(expr, notation)
    if estimated_width(text) <= width or not isinstance(expr, sp.Add | sp.Mul | sp.Pow):
        return text
    if isinstance(expr, sp.Add):
        parts = []
        for k, term in enumerate(expr.as_ordered_terms(order="lex")):
            negative = term.could_extract_minus_sign()
            body = layout(-term if negative else term, notation, width)
            if k == 0:
                parts.append(f"- {body}" if negative else body)
            else:
                parts.append(f" - {body}" if negative else f" + {body}")
        return "".join(parts)
    if expr.could_extract_minus_sign():
        inner = layout(-expr, notation, width)
        return f"- {inner}"
    numer, denom = sp.fraction(expr)
    if isinstance(expr, sp.Pow) and denom == 1:
        return _factor(expr, notation, width)
    factors = [_factor(f, notation, width) for f in sp.Mul.make_args(numer) if f != 1]
    if denom != 1:
        bottom = to_latex(denom, notation)
        if estimated_width(bottom) <= width / 2:
            factors.insert(0, rf"\frac{{1}}{{{bottom}}}")
        else:
            factors.append(rf"{_parenthesised(denom, notation, width)}^{{-1}}")
    return " \\cdot ".join(factors) if factors else "1"


# --------------------------------------------------------------------------- breaking


def _cuts(text: str) -> list[tuple[int, str, int]]:
    """``(position, kind, level)`` of each ``" + "``, ``" - "`` and ``" \\cdot "``.

    Only cuts outside braces and environments are listed; ``level`` is the
    number of ``\\left`` parentheses open there.
    """
    out = []
    depth = env = level = 0
    i = 0
    while i < len(text):
        if text.startswith(r"\begin{", i):
            env += 1
        elif text.startswith(r"\end{", i):
            env -= 1
        char = text[i]
        if char == "\\" and i + 1 < len(text):
            at_cdot = i > 0 and text[i - 1] == " " and text.startswith(r"\cdot ", i)
            if depth == 0 and env == 0 and at_cdot:
                out.append((i - 1, "cdot", level))
            if re.match(r"\\left(?![A-Za-z])", text[i:]):
                level += 1
            elif re.match(r"\\right(?![A-Za-z])", text[i:]):
                level -= 1
            i += 2 if not text[i + 1].isalpha() else 1
            continue
        if char == "{":
            depth += 1
        elif char == "}":
            depth -= 1
        elif depth == 0 and env == 0 and text.startswith((" + ", " - "), i):
            out.append((i, "sum", level))
        i += 1
    return out


def _groups(text: str) -> list[tuple[int, int, int]]:
    """``(start, end, level)`` of each ``\\left .. \\right`` outside braces, with its exponent.

    ``level`` is the number of parentheses open inside it (1 for an outermost one).
    """
    out, stack = [], []
    depth = 0
    i = 0
    while i < len(text):
        char = text[i]
        if char == "\\" and i + 1 < len(text):
            if depth == 0 and re.match(r"\\left(?![A-Za-z])", text[i:]):
                stack.append(i)
            elif depth == 0 and stack and re.match(r"\\right(?![A-Za-z])", text[i:]):
                start = stack.pop()
                end = i + len(r"\right")
                end += 2 if text[end : end + 1] == "\\" else 1  # the delimiter: ")" or "\}"
                power = re.match(r"\^(\{[^{}]*\}|\w)", text[end:])
                end += power.end() if power else 0
                out.append((start, end, len(stack) + 1))
                i = end
                continue
            i += 2 if not text[i + 1].isalpha() else 1
            continue
        depth += (char == "{") - (char == "}")
        i += 1
    return out


def _atoms(text: str, cuts, a: int, b: int, level: int, width: float) -> list[tuple[int, int]]:
    """``text[a:b]`` as pieces never cut, cut at the outermost level where it is too wide.

    Where ``text[a:b]`` has no operator to cut at its own level, it is cut
    between its bracketed factors, and only a factor itself too wide for a
    line is opened: a bracketed factor that fits a line is never cut.
    """
    if estimated_width(text[a:b]) <= width:
        return [(a, b)]
    for kind in ("sum", "cdot"):
        at = [p for p, k, lv in cuts if k == kind and lv == level and a < p < b]
        if at:
            edges = [a, *at, b]
            return [
                atom
                for x, y in zip(edges, edges[1:])
                for atom in _atoms(text, cuts, x, y, level, width)
            ]
    inner = [(g0, g1) for g0, g1, lv in _groups(text) if lv == level + 1 and a <= g0 and g1 <= b]
    if inner:
        out, start = [], a  # the factors one by one: a wide one opened, the others whole
        for g0, g1 in inner:
            if g0 > start:
                out.append((start, g0))
            if estimated_width(text[g0:g1]) > width:
                out += _atoms(text, cuts, g0, g1, level + 1, width)
            else:
                out.append((g0, g1))
            start = g1
        return out + ([(start, b)] if start < b else [])
    if any(lv > level and a < p < b for p, _, lv in cuts):
        return _atoms(text, cuts, a, b, level + 1, width)
    return [(a, b)]


def _open_parentheses(prefix: str) -> int:
    return len(re.findall(r"\\left(?![A-Za-z])", prefix)) - len(
        re.findall(r"\\right(?![A-Za-z])", prefix)
    )


def break_lines(text: str, width: float = LINE_WIDTH) -> tuple[str, ...]:
    r"""Cut ``text`` into lines of about ``width`` (see the module docstring).

    Lines are cut before a ``+``/``-`` outside braces, or before a ``\cdot``
    inside a term that does not fit; ``\left(`` open at a cut is closed with
    ``\right.`` and reopened with ``\left.`` on the next line.
    """
    if estimated_width(text) <= width:
        return (text,)
    cuts = _cuts(text)
    atoms = _atoms(text, cuts, 0, len(text), 0, width)  # (start, end) of pieces never cut
    lines: list[tuple[int, int]] = []
    start = end = 0
    for a, b in atoms:
        if end > start and estimated_width(text[start:b]) > width:
            lines.append((start, end))
            start = a
        end = b
    lines.append((start, end))
    out = []
    for a, b in lines:
        before, after = _open_parentheses(text[:a]), _open_parentheses(text[:b])
        body = text[a:b].strip()
        out.append(r"\left. " * before + body + r" \right." * after)
    return tuple(out)


def display_fractions(latex: str) -> str:
    r"""``latex`` with ``\frac`` as ``\dfrac`` inside its matrices (display size in an entry)."""
    return re.sub(
        r"\\begin\{matrix\}.*?\\end\{matrix\}",
        lambda m: m.group(0).replace(r"\frac{", r"\dfrac{"),
        latex,
        flags=re.S,
    )


def display_lines(expr: sp.Basic, notation: Notation, width: float = LINE_WIDTH) -> tuple[str, ...]:
    """:func:`layout` then :func:`break_lines`: the lines of a displayed equation."""
    return break_lines(layout(expr, notation, width), width)


def joined(lines: tuple[str, ...] | list[str]) -> str:
    r"""The lines as one formula (the ``\left.``/``\right.`` the parsers drop stay)."""
    return " ".join(lines)


def display_printed(latex: str, width: float = LINE_WIDTH) -> str:
    r"""A formula (a paper's printed LaTeX) displayed at full size, broken at its operators.

    One line in ``equation*``, several in ``multline*`` (:func:`break_lines`);
    a formula with its own alignment (``&``, ``\\``) keeps its rows in
    ``align*``.  Only a formula that cannot be broken to fit (a line still a
    quarter wider than the page) is shrunk to the line
    (:func:`kalman.latex.tex_text.fitted`), which also shows the source of a
    formula the document cannot typeset.
    """
    if not is_safe_math(latex):
        return fitted(latex) + "\n"
    body = re.sub(r"(\\\\\s*)+$", "", latex.strip())
    if re.search(r"(?<!\\)&|\\\\", body):
        rows = re.split(r"\\\\", body)
        if max(estimated_width(r) for r in rows) > 1.25 * width:
            return fitted(latex) + "\n"
        return f"\\begin{{align*}}\n{body}\n\\end{{align*}}\n"
    lines = break_lines(body, width)
    if max(estimated_width(line) for line in lines) > 1.25 * width:
        return fitted(latex) + "\n"
    if len(lines) == 1:
        return f"\\begin{{equation*}}\n{body}\n\\end{{equation*}}\n"
    return "\\begin{multline*}\n" + " \\\\\n".join(lines) + "\n\\end{multline*}\n"
