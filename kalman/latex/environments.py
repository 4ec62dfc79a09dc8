"""The environments of the LaTeX reader: case arrays and matrices.

:class:`EnvironmentReader` is a part of the recursive-descent reader of
:mod:`kalman.latex.parser`: its methods read a ``\\begin{...} ... \\end{...}``
at the cursor with the reader's own ``peek``, ``take``, ``expect``, ``error``,
``expression`` and ``relation``.
"""

from __future__ import annotations

import sympy as sp

from kalman.latex.forms import is_matrix
from kalman.latex.tokens import MATRIX_ENVIRONMENTS

__all__ = ["EnvironmentReader"]


class EnvironmentReader:
    """Reading of case arrays (as a Piecewise) and matrix environments (as a matrix)."""

    def cases(self) -> sp.Piecewise:
        """``\\begin{array} value & \\text{if } condition \\\\ ... \\end{array}`` as a Piecewise."""
        begin = self.take()
        pieces = []
        while self.peek() is not None and self.peek().kind != "end":
            value = self.expression()
            self.expect("&")
            word = self.peek()
            if word is not None and word.kind == "word":
                self.take()
            condition = (
                sp.true if word is not None and word.text == "otherwise" else self.relation()
            )
            pieces.append((value, condition))
            while self.at(",", "."):
                self.take()
            if self.peek() is not None and self.peek().kind == "rowsep":
                self.take()
            elif self.peek() is None or self.peek().kind != "end":
                raise self.error("expected '\\\\' or the end of the cases")
        end = self.peek()
        if end is None or end.value != begin.value:
            raise self.error(f"expected \\end{{{begin.value}}}")
        self.take()
        if not pieces:
            raise self.error("cases need at least one branch", begin)
        try:
            return sp.Piecewise(*pieces, evaluate=False)
        except (TypeError, ValueError) as exc:
            raise self.error(f"cannot form the cases ({exc})", begin) from None

    def matrix(self) -> sp.ImmutableMatrix:
        begin = self.take()
        if begin.value not in MATRIX_ENVIRONMENTS:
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
        if any(is_matrix(entry) for row in rows for entry in row):
            raise self.error("matrix entries must be scalars", begin)
        return sp.ImmutableMatrix(rows)
