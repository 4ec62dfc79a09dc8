r"""The errata of ``kalman latex``: each refuted claim, printed beside corrected.

For every claim a ``kalman check`` report refutes, the section shows the
formula as the paper prints it beside the corrected one (the derived
expression, in the paper style of :mod:`kalman.export.paper_style`, with the
printed left-hand side when the printed formula is an equation), the
witness the check found (a point where the two differ, and both values
there) and what the check computed about the paper's conclusion.  Every
piece comes from the report; nothing is typed in here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy as sp

from kalman.errors import KalmanError
from kalman.export.paper_style import to_paper_latex
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.tex_text import breakable, fitted, tex_escape, tex_label

__all__ = ["corrected_formula", "errata_section"]


def corrected_formula(claim: Mapping[str, object], notation: Notation) -> str | None:
    """The corrected formula of a claim in the paper style, or ``None`` if it has none.

    The derived expression (``derived_latex``, read with :func:`parse_printed`)
    is printed in the paper style; when the first printed formula is an
    equation ``lhs = rhs``, the corrected one keeps its ``lhs``.  A derived
    expression that cannot be read is returned as it is in the report.
    """
    derived = claim.get("derived_latex")
    if not isinstance(derived, str) or not derived:
        return None
    try:
        expr = parse_printed(derived, notation, max_terms=None)  # the library's own output
    except KalmanError:
        return derived
    if not isinstance(expr, sp.Expr | sp.MatrixBase):
        return derived
    text = to_paper_latex(expr, notation)
    printed = claim.get("printed_latex") or []
    if printed:
        try:
            first = parse_printed(str(printed[0]), notation)
        except KalmanError:
            first = None
        if isinstance(first, sp.Equality) and not isinstance(first.lhs, sp.MatrixBase):
            return f"{to_paper_latex(first.lhs, notation)} = {text}"
    return text


def _witness(claim: Mapping[str, object]) -> str:
    witness = claim.get("witness")
    if not isinstance(witness, Mapping):
        return "The report gives no witness point."
    point = ", ".join(f"{k} = {v}" for k, v in dict(witness.get("point", {})).items())
    return (
        f"At {breakable(point)} the printed formula gives {breakable(witness.get('printed'))} "
        f"and the derived one {breakable(witness.get('derived'))}."
    )


def _erratum(claim: Mapping[str, object], notation: Notation) -> str:
    printed = [str(p) for p in claim.get("printed_latex") or []]
    corrected = corrected_formula(claim, notation)
    left = "\n".join(fitted(p) for p in printed) if printed else "\\emph{No formula is printed.}"
    right = fitted(corrected) if corrected else "\\emph{No derived formula (numerical check).}"
    conclusion = claim.get("conclusion") or ""
    out = [
        f"\\subsection*{{Erratum: {tex_escape(claim['id'])}}}"
        f"\\label{{{tex_label('erratum:' + str(claim['id']))}}}",
        f"\\noindent {tex_escape(claim['location'])}: {tex_escape(claim['statement'])}.",
        "",
        "\\noindent\\begin{tabular}{@{}p{0.48\\linewidth}@{\\hspace{0.04\\linewidth}}"
        "p{0.48\\linewidth}@{}}",
        "\\textbf{As printed} & \\textbf{Corrected} \\\\ \\hline",
        f"{left} & {right} \\\\",
        "\\end{tabular}",
        "",
        f"\\noindent\\textbf{{Witness.}} {_witness(claim)}",
        "",
        "\\noindent\\textbf{Does the conclusion survive?} "
        + (breakable(conclusion) if conclusion else "The check does not say."),
        f" (Verdict reason: {breakable(claim['reason'])}.)",
    ]
    return "\n".join(out) + "\n"


def errata_section(claims: Sequence[Mapping[str, object]], notation: Notation) -> str:
    """The ``Errata`` section: one erratum per refuted claim, in report order."""
    refuted = [c for c in claims if c.get("verdict") == "refuted"]
    out = ["\\section{Errata}\\label{sec:errata}"]
    if not refuted:
        checked = len(claims)
        out.append(f"None of the {checked} checked claims was refuted.\n")
        return "\n".join(out)
    out.append(
        f"{len(refuted)} of the {len(claims)} checked claims are refuted. For each, the formula "
        "as printed is set beside the corrected one, with the point where they differ."
    )
    out += [_erratum(c, notation) for c in refuted]
    return "\n".join(out) + "\n"
