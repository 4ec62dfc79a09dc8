r"""Numbered equations of the LaTeX document: a derived expression displayed, broken to the page.

A derived record or a claim's derived expression is shown as one or more
:class:`DisplayedEquation` (one per matrix entry when the matrix is too wide),
printed in the paper's style (:mod:`kalman.export.paper_style`), each read back
with the project's parser, and broken over lines at its outermost operators by
:mod:`kalman.export.texlayout` (a wide quotient as ``\frac{1}{D}`` times its
broken numerator).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from kalman.export.paper_style import paper_latex, reads_back, to_paper_latex
from kalman.export.records import Derived
from kalman.export.texlayout import (
    LINE_WIDTH,
    break_lines,
    display_fractions,
    display_lines,
    estimated_width,
    joined,
)
from kalman.latex.notation import Notation
from kalman.latex.tex_text import tex_escape, tex_label

__all__ = [
    "DisplayedEquation",
    "zero_entries",
    "displayed_equations",
    "equation_lines",
    "equations_block",
    "record_equations",
    "render_equation",
]


@dataclass(frozen=True)
class DisplayedEquation:
    """One numbered equation of the document.

    Attributes
    ----------
    label : str
        Its ``\\label``.
    caption : str
        Text before it (``"entry (1, 2)"`` for a matrix shown entry by entry), or ``""``.
    lines : tuple of str
        The lines of :func:`kalman.export.texlayout.display_lines`; joined by a
        space they parse back to :attr:`expr`.
    expr : sympy expression or matrix
        What the equation shows.
    notation : Notation
        The notation it is printed in.
    """

    label: str
    caption: str
    lines: tuple[str, ...]
    expr: sp.Basic
    notation: Notation


def _matrix_width(matrix: sp.MatrixBase, notation: Notation) -> float:
    widths = [
        [estimated_width(to_paper_latex(e, notation)) for e in row] for row in matrix.tolist()
    ]
    return sum(max(col) + 2.0 for col in zip(*widths)) + 2.0 if widths else 0.0


def _quotient_lines(expr: sp.Basic, notation: Notation, width: float) -> tuple[str, ...] | None:
    r"""A wide quotient ``N/D`` as ``\frac{1}{D} N`` cut at the operators of ``N``, or ``None``.

    A denominator too wide for half a line is written ``N \left(D\right)^{-1}`` and cut too.
    """
    if not isinstance(expr, sp.Expr):
        return None
    numer, denom = sp.fraction(expr)
    if denom == 1 or not numer.free_symbols:
        return None
    sign = ""
    if numer.could_extract_minus_sign():
        sign, numer = "- ", -numer
    body = to_paper_latex(numer, notation)
    if isinstance(numer, sp.Add):
        body = rf"\left({body}\right)"
    bottom = to_paper_latex(denom, notation)
    if estimated_width(bottom) > width / 2:  # a wide denominator is cut too, as (D)^{-1}
        return break_lines(rf"{sign}{body} \left({bottom}\right)^{{-1}}", width)
    return break_lines(rf"{sign}\frac{{1}}{{{bottom}}} {body}", width)


def equation_lines(
    expr: sp.Basic, notation: Notation, width: float = LINE_WIDTH
) -> tuple[str, ...]:
    """The lines of one displayed equation, in the paper style when they read back.

    The paper-style text (:func:`kalman.export.paper_style.paper_latex`) is cut
    by :func:`kalman.export.texlayout.break_lines`; a quotient too wide for a
    line, whose fraction bar cannot be cut, is written ``\\frac{1}{D} N`` and
    cut inside ``N``.  If the joined lines do not read back to ``expr`` with
    :func:`parse_printed`, or still do not fit, the strict layout
    (:func:`kalman.export.texlayout.display_lines`) is used instead.
    """
    paper = paper_latex(expr, notation)
    if paper.style == "paper":
        lines = break_lines(paper.latex, width)
        if len(lines) == 1 and estimated_width(lines[0]) <= width:
            return lines
        if len(lines) == 1:
            lines = _quotient_lines(expr, notation, width) or lines
        if len(lines) > 1 and reads_back(joined(lines), expr, notation):
            return lines
    return display_lines(expr, notation, width)


def displayed_equations(
    expr: sp.Basic, notation: Notation, label: str, width: float = LINE_WIDTH
) -> tuple[DisplayedEquation, ...]:
    """The equations showing ``expr``: one, or one per non-zero entry of a wide matrix."""
    if not isinstance(expr, sp.MatrixBase):
        return (
            DisplayedEquation(label, "", equation_lines(expr, notation, width), expr, notation),
        )
    matrix = sp.ImmutableMatrix(expr)
    if _matrix_width(matrix, notation) <= width:
        return (
            DisplayedEquation(label, "", (to_paper_latex(matrix, notation),), matrix, notation),
        )
    out = []
    column = matrix.cols == 1
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            entry = matrix[i, j]
            if entry == 0:
                continue
            caption = f"component {i + 1}" if column else f"entry ({i + 1}, {j + 1})"
            where = f"{i + 1}" if column else f"{i + 1}-{j + 1}"
            lines = equation_lines(entry, notation, width)
            out.append(DisplayedEquation(f"{label}:{where}", caption, lines, entry, notation))
    return tuple(out)


def zero_entries(expr: sp.Basic, shown: Sequence[DisplayedEquation]) -> str:
    """A sentence naming the zero entries of a matrix shown entry by entry (else ``""``)."""
    if not isinstance(expr, sp.MatrixBase) or len(shown) == 1 and not shown[0].caption:
        return ""
    matrix = sp.ImmutableMatrix(expr)
    zeros = [(i, j) for i in range(matrix.rows) for j in range(matrix.cols) if matrix[i, j] == 0]
    if not zeros:
        return ""
    column = matrix.cols == 1
    where = ", ".join(f"{i + 1}" if column else f"({i + 1}, {j + 1})" for i, j in zeros)
    kind = "components" if column else "entries"
    return f"The {matrix.rows}$\\times${matrix.cols} matrix is shown by its non-zero {kind}; {kind} {where} are 0.\n"


def render_equation(eq: DisplayedEquation) -> str:
    """The LaTeX of one equation: ``equation`` for one line, ``multline`` for several.

    A fraction in a matrix entry is set at display size (``\\dfrac``), as in the
    equation around it, not at the size of a fraction within a line.
    """
    head = f"\\noindent {tex_escape(eq.caption)}:\n" if eq.caption else ""
    lines = [display_fractions(line) for line in eq.lines]
    if len(lines) == 1:
        return f"{head}\\begin{{equation}}\\label{{{tex_label(eq.label)}}}\n{lines[0]}\n\\end{{equation}}\n"
    body = " \\\\\n".join(lines)
    return f"{head}\\begin{{multline}}\\label{{{tex_label(eq.label)}}}\n{body}\n\\end{{multline}}\n"


def equations_block(expr: sp.Basic, notation: Notation, label: str, width: float) -> str:
    """The numbered equations of ``expr`` (label ``label``), with a note of its zero entries."""
    shown = displayed_equations(expr, notation, label, width)
    return zero_entries(expr, shown) + "".join(render_equation(eq) for eq in shown)


@lru_cache(maxsize=1024)  # the body and the provenance table show the same equations
def record_equations(record: Derived, width: float = LINE_WIDTH) -> tuple[DisplayedEquation, ...]:
    """The equations showing one derived record (label ``eq:<name>``)."""
    return displayed_equations(record.expr, record.notation, f"eq:{record.name}", width)
