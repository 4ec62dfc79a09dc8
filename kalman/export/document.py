r"""The standalone LaTeX document of ``kalman latex``: derivations, claims, figures.

* **Derivations**: every :class:`kalman.export.records.Derived` record, from the
  same :func:`kalman.export.derive.derive_system` and paper records as
  ``kalman derive``, each introduced by its sentence of mathematics
  (:attr:`~kalman.export.records.Derived.sentence`) and followed by its
  assumptions, typeset; numbered equations broken over lines at their
  outermost operators by :mod:`kalman.export.texlayout` (a wide quotient as
  ``\frac{1}{D}`` times its broken numerator, a matrix too wide for the page
  entry by entry); quantities that do not apply are listed with the reason,
  and an appendix table gives each equation's record and the function that
  derived it.
* **Claims**: for each claim of a ``kalman check`` report (schema in
  ``docs/report-schema.md``) the paper's printed formulas, displayed as
  printed at full size, beside the derived expression, with the verdict,
  method, reason, assumptions and details.
* **Errata**: every refuted claim, the printed formula and the corrected one
  in the same notation, with the witness and whether the conclusion survives
  (:mod:`kalman.export.errata`).
* **Figures**: every ``NAME.pdf`` (or ``.png``/``.jpg``) of a figures
  folder, captioned from :func:`kalman.checks.figures.figure_specs` where a figure
  of that name is defined.

Formulas are printed in the paper's style (:mod:`kalman.export.paper_style`),
each read back with :func:`parse_printed`; titles, prose and captions have
their ASCII mathematics typeset (:func:`kalman.export.prose.prose_latex`).
Everything taken from text fields is escaped (:mod:`kalman.latex.tex_text`).
A printed formula is typeset only if :func:`is_safe_math` accepts it (known
commands and environments, balanced groups); otherwise its source is shown as
text, so the document always compiles.  The text is a function of its inputs
alone (no date).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace

import sympy as sp

from kalman.claims.records import validate_claim_records
from kalman.errors import LatexParseError
from kalman.export.equations import (
    DisplayedEquation,
    equation_lines,
    equations_block,
    record_equations,
    render_equation,
    zero_entries,
)
from kalman.export.errata import errata_section, witness_sentence
from kalman.export.figures import FigureFile
from kalman.export.paper_style import to_paper_latex
from kalman.export.prose import prose_latex, reason_latex
from kalman.export.records import Assumption, Derived, Entry, Skipped, relation_operator
from kalman.export.texlayout import (
    LINE_WIDTH,
    display_printed,
    estimated_width,
)
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.tex_text import breakable, code, tex_escape, tex_label
from kalman.runtime.tasks import progress_bar

__all__ = [
    "FIRST_LINE",
    "build_document",
    "derivation_groups",
    "is_document",
    "iter_equations",
    "record_title",
]

# --------------------------------------------------------------------------- claims


def _derived_block(claim: Mapping[str, object], width: float, notation: Notation) -> str:
    latex = claim.get("derived_latex")
    if not latex:
        return "\\noindent\\emph{No derived expression (the check is numerical or qualitative).}\n"
    try:
        expr = parse_printed(latex, notation, max_terms=None)  # the library's own output
    except LatexParseError:
        expr = None
    if isinstance(expr, sp.Expr | sp.MatrixBase):
        return equations_block(expr, notation, f"eq:claim:{claim['id']}", width)
    return display_printed(latex, width)


def _detail(value: object, notation: Notation) -> str:
    """A detail of a claim: prose typeset, a table of ``a | b | c`` rows as a table."""
    if isinstance(value, str):
        return prose_latex(value, notation)
    texts = value if isinstance(value, list) and all(isinstance(v, str) for v in value) else None
    if texts and len({v.count(" | ") for v in texts}) == 1 and " | " in texts[0]:
        rows = [[prose_latex(c.strip(), notation) for c in v.split(" | ")] for v in texts]
        columns = len(rows[0])
        cell = (">{\\raggedright\\arraybackslash}"
                f"p{{\\dimexpr(\\linewidth-{2 * (columns - 1)}\\tabcolsep)/{columns}\\relax}}")  # fmt: skip
        spec = cell * columns
        body = [" & ".join(f"\\textbf{{{c}}}" for c in rows[0]) + " \\\\ \\hline \\endhead"]
        body += [" & ".join(r) + " \\\\" for r in rows[1:]]
        table = "\n".join(body)
        return (
            f"\n{{\\small\\begin{{longtable}}{{@{{}}{spec}@{{}}}}\n{table}\n\\end{{longtable}}}}\n"
        )
    if isinstance(value, list):  # a list of values, of pairs...: no JSON quotes
        return "; ".join(_listed(v, notation) for v in value)
    return breakable(json.dumps(value, ensure_ascii=False))


def _listed(value: object, notation: Notation) -> str:
    if isinstance(value, list):
        return "(" + ", ".join(_listed(v, notation) for v in value) + ")"
    if isinstance(value, str):
        return prose_latex(value, notation)
    return breakable(json.dumps(value, ensure_ascii=False))


def _claim_section(claim: Mapping[str, object], width: float, notation: Notation) -> str:
    prose = lambda key: prose_latex(claim[key], notation)  # noqa: E731
    out = [
        f"\\subsection{{{tex_escape(claim['id'])}}}\\label{{{tex_label('claim:' + str(claim['id']))}}}"
    ]
    out += [
        "\\begin{description}",
        f"\\item[Verdict] \\textbf{{{tex_escape(claim['verdict'])}}}",
        f"\\item[Location] {prose('location')}",
        f"\\item[Kind] {tex_escape(claim['kind'])}",
        f"\\item[Statement] {prose('statement')}",
        "\\end{description}",
        "\\kalmanpart{Printed in the paper.}",
    ]
    printed = claim["printed_latex"]
    out += (
        [display_printed(p, width) for p in printed]
        if printed
        else ["\\emph{No formula is printed.}"]
    )
    out += ["\\kalmanpart{Derived.}", _derived_block(claim, width, notation).rstrip()]
    out += [
        "\\kalmanpart{How.}",
        f"Method: {prose('method')}.",
        "",
        f"Reason: {reason_latex(claim['reason'], notation)}.",
    ]
    if claim.get("conclusion"):
        out += ["", f"Conclusion: {prose('conclusion')}"]
    if isinstance(claim.get("witness"), dict):
        out += ["", f"Witness. {witness_sentence(claim, notation)}"]
    if claim["assumptions"]:
        out += ["\\kalmanpart{Assumptions.}", "\\begin{itemize}"]
        out += [f"\\item {prose_latex(a, notation)}" for a in claim["assumptions"]]
        out.append("\\end{itemize}")
    if claim["details"]:
        shown = {
            prose_latex(k, notation): _detail(v, notation) for k, v in claim["details"].items()
        }
        items = {k: v for k, v in shown.items() if "longtable" not in v}
        out.append("\\kalmanpart{Details.}")
        if items:
            out += ["\\begin{itemize}", *(f"\\item {k}: {v}" for k, v in items.items())]
            out.append("\\end{itemize}")
        out += [f"\\noindent {k}:{v}" for k, v in shown.items() if k not in items]
    return "\n".join(out) + "\n"


def _claims_summary(claims: Sequence[Mapping[str, object]]) -> str:
    counts: dict[str, int] = {}
    for c in claims:
        counts[str(c["verdict"])] = counts.get(str(c["verdict"]), 0) + 1
    summary = ", ".join(f"{n} {tex_escape(v)}" for v, n in sorted(counts.items()))
    rows = [
        f"{tex_escape(c['id'])} & {tex_escape(c['location'])} & {tex_escape(c['verdict'])} \\\\"
        for c in claims
    ]
    return (
        f"{len(claims)} claims: {summary}.\n\n"
        "\\begin{longtable}{@{}p{0.34\\linewidth}p{0.4\\linewidth}p{0.2\\linewidth}@{}}\n"
        "\\textbf{claim} & \\textbf{location} & \\textbf{verdict} \\\\ \\hline\n\\endhead\n"
        + "\n".join(rows)
        + "\n\\end{longtable}\n"
    )


# --------------------------------------------------------------------------- figures


def _figure_block(figure: FigureFile, notation: Notation) -> str:
    return (
        "\\begin{figure}[htbp]\n\\centering\n"
        f"\\includegraphics[width=\\linewidth,height=0.4\\textheight,keepaspectratio]{{{figure.path}}}\n"
        f"\\caption{{{prose_latex(figure.caption, notation)}}}"
        f"\\label{{{tex_label(figure.label)}}}\n\\end{{figure}}\n"
    )


# --------------------------------------------------------------------------- the document

#: the first line of every document :func:`build_document` writes
FIRST_LINE = "% Written by `kalman latex`; do not edit.\n"


def is_document(data: bytes) -> bool:
    """Whether ``data`` is a document of ``kalman latex`` (by its first line)."""
    return data.startswith(FIRST_LINE.encode("utf-8"))


_PREAMBLE = r"""% Written by `kalman latex`; do not edit.
\ifdefined\pdfinfo\pdfinfo{/Creator (kalman latex)}\fi
\documentclass[a4paper,10pt]{article}
\usepackage[margin=2cm]{geometry}
\usepackage{amsmath,amssymb}
\usepackage{bm}
\usepackage{graphicx}
\usepackage{longtable}
\usepackage{array}
\newif\ifkalmansiunitx
\IfFileExists{siunitx.sty}{\kalmansiunitxtrue}{}
\ifkalmansiunitx
  \usepackage{siunitx}
\else % plain stand-ins for the units the paper uses
  \providecommand{\SI}[2]{#1\,\mathrm{#2}}\providecommand{\si}[1]{\mathrm{#1}}
  \providecommand{\per}{/}\providecommand{\second}{s}\providecommand{\metre}{m}
  \providecommand{\meter}{m}\providecommand{\micro}{\mu}\providecommand{\milli}{m}
  \providecommand{\nano}{n}\providecommand{\kilo}{k}\providecommand{\hertz}{Hz}
  \providecommand{\degree}{{}^\circ}\providecommand{\percent}{\%}
\fi
% the paper's macros
\renewcommand{\vec}[1]{\bm{#1}}
\providecommand{\intd}{\mathop{}\!\mathrm{d}}
\allowdisplaybreaks
\sloppy
% a heading of its own line inside a claim or a system
\newcommand{\kalmanpart}[1]{\par\medskip\noindent\textbf{#1}\par\nopagebreak}
% a discretionary line break in long names and formulas of the text
\newcommand{\kb}{\discretionary{}{}{}}
\ifdefined\pdftrailerid\pdftrailerid{}\fi
% a formula typeset as printed, shrunk to the line if it is wider
\newsavebox{\kalmanbox}
\newenvironment{fitmath}%
  {\par\smallskip\noindent\begin{lrbox}{\kalmanbox}$\displaystyle}%
  {$\end{lrbox}\hfil\ifdim\wd\kalmanbox>\linewidth
     \resizebox{\linewidth}{!}{\usebox{\kalmanbox}}\else\usebox{\kalmanbox}\fi\hfil\par\smallskip}
"""


def record_title(title: str, notation: Notation | None = None) -> str:
    """A record's title with its mathematics typeset (:func:`kalman.export.prose.prose_latex`)."""
    return prose_latex(title, notation)


#: an assumption's formula wider than this (in character widths) is displayed, not inline
_INLINE_WIDTH = 40.0


def _math_part(expr: sp.Basic, notation: Notation, width: float) -> str:
    """A formula of an assumption: inline if short, else displayed and broken like an equation."""
    op = relation_operator(expr)
    lhs, rhs = (expr.lhs, expr.rhs) if op else (expr, None)
    tail = f" {op} {to_paper_latex(rhs, notation)}" if op else ""
    inline = to_paper_latex(lhs, notation) + tail
    if estimated_width(inline) <= _INLINE_WIDTH:
        return f"${inline}$"
    lines = list(equation_lines(lhs, notation, width - 6))
    lines[-1] += tail
    if len(lines) == 1:
        return f"\\begin{{equation*}}\n{lines[0]}\n\\end{{equation*}}\n"
    return "\\begin{multline*}\n" + " \\\\\n".join(lines) + "\n\\end{multline*}\n"


def _assumption(item: str | Assumption, notation: Notation, width: float) -> str:
    """One assumption typeset: prose as text, long formulas displayed and broken at operators."""
    if isinstance(item, str):
        return prose_latex(item, notation)
    return "".join(
        prose_latex(p, notation) if isinstance(p, str) else _math_part(p, notation, width)
        for p in item.pieces()
    )


def _record_block(record: Derived, width: float) -> str:
    """A record: its title, the sentence of mathematics, the equation(s) and the assumptions."""
    notation = record.notation
    said = record.sentence_latex if record.sentence else f"{record_title(record.title, notation)}:"
    shown = record_equations(record, width)
    out = [
        f"\\subsubsection*{{{record_title(record.title, notation)}}}",
        f"\\noindent {said}",
        (zero_entries(record.expr, shown) + "".join(map(render_equation, shown))).rstrip(),
    ]
    items = [_assumption(a, notation, width) for a in record.assumptions]
    if len(items) == 1 and "\\begin" not in items[0]:
        out.append(f"\\noindent Assumption: {items[0]}.")
    elif items:
        out += ["\\noindent Assumptions:", "\\begin{itemize}\\setlength{\\itemsep}{0pt}"]
        out += [f"\\item {item}" for item in items]
        out.append("\\end{itemize}")
    return "\n".join(out)


def _derivations(
    groups: Sequence[tuple[str, Sequence[Entry]]], width: float, notation: Notation
) -> str:
    out = [
        "\\section{Derived results}\\label{sec:derived}",
        "Every quantity recorded by \\texttt{kalman derive}, in the words of the mathematics;"
        " Appendix~\\ref{sec:provenance} names the record and the function that derived each"
        " equation.",
    ]
    bar = progress_bar(
        sum(isinstance(e, Derived) for _, es in groups for e in es), "records typeset"
    )
    for heading, entries in groups:
        out.append(f"\\subsection{{{prose_latex(heading, notation)}}}")
        skipped = [e for e in entries if isinstance(e, Skipped)]
        for record in (e for e in entries if isinstance(e, Derived)):
            out.append(_record_block(record, width))
            bar.update(1)
        if skipped:
            out += ["\\kalmanpart{Not derived.}", "\\begin{itemize}"]
            out += [f"\\item {record_title(s.title, notation)} ({code(s.name)}):"
                    f" {prose_latex(s.reason, notation)}" for s in skipped]  # fmt: skip
            out.append("\\end{itemize}")
    bar.close()
    return "\n".join(out) + "\n"


def _provenance(groups: Sequence[tuple[str, Sequence[Entry]]], width: float) -> str:
    """The appendix table: each derived equation, its record and the function that derived it."""
    rows = []
    for _, entries in groups:
        for record in (e for e in entries if isinstance(e, Derived)):
            shown = record_equations(record, width)
            refs = ", ".join(f"\\eqref{{{tex_label(eq.label)}}}" for eq in shown[:1])
            more = f"--\\eqref{{{tex_label(shown[-1].label)}}}" if len(shown) > 1 else ""
            rows.append(f"{refs}{more} & {code(record.name)} & {code(record.derivation)} \\\\")
    return (
        "\\section{Provenance of the derived results}\\label{sec:provenance}\n"
        "Each equation of Section~\\ref{sec:derived}, the record of \\texttt{kalman derive} that holds it"
        " (\\texttt{NAME.json} and \\texttt{NAME.tex} in the derivations folder) and the function"
        " that derived it.\n\n"
        "\\begin{longtable}{@{}p{0.13\\linewidth}p{0.33\\linewidth}p{0.48\\linewidth}@{}}\n"
        "\\textbf{equation} & \\textbf{record} & \\textbf{derived by} \\\\ \\hline\n\\endhead\n"
        + "\n".join(rows)
        + "\n\\end{longtable}\n"
    )


def build_document(
    derivations: Sequence[tuple[str, Sequence[Entry]]],
    claims: Sequence[Mapping[str, object]] = (),
    figures: Sequence[FigureFile] = (),
    *,
    title: str = "kalman: derived results and checked claims",
    figures_note: str = "",
    width: float = LINE_WIDTH,
    notation: Notation | None = None,
    reading: Notation | None = None,
) -> str:
    """The whole document as a string (deterministic, no date).

    Parameters
    ----------
    derivations : sequence of (heading, entries)
        One section per system: the :class:`~kalman.export.derive.Derived` and
        :class:`~kalman.export.derive.Skipped` entries of
        :func:`kalman.export.derive.derive_system`, or a paper's records.
    claims : sequence of mappings
        Claim records of a ``kalman check --json`` report (see
        :func:`read_report`, :func:`claim_records`).
    figures : sequence of FigureFile
        Files to include (:func:`find_figures`).
    title : str
        The document's title (escaped).
    figures_note : str
        Text shown when ``figures`` is empty (escaped).
    width : float
        Line width for the equations, in character widths.
    notation : Notation, optional
        The paper's notation, in which the claims' derived formulas are read.
    reading : Notation, optional
        How the paper's printed tokens read as symbols (``\\bar{\\theta}`` as ``theta``):
        the errata print the corrected formulas in the printed tokens.  Default ``notation``.
    """
    notation = Notation({}) if notation is None else notation
    claims = validate_claim_records(list(claims), "claims")
    parts = [
        _PREAMBLE,
        f"\\title{{{tex_escape(title)}}}\n\\author{{Written by \\texttt{{kalman latex}}}}\n\\date{{}}\n",
        "\\begin{document}\n\\maketitle\n\\tableofcontents\n",
        _derivations(derivations, width, notation),
        "\\section{Claims of the paper}\n",
    ]
    if claims:
        parts.append(_claims_summary(claims))
        parts += [_claim_section(c, width, notation) for c in claims]
        parts.append(errata_section(claims, notation, reading))
    else:
        parts.append("No claims were checked.\n")
    parts.append("\\section{Figures}\n")
    if figures:
        parts += [_figure_block(f, notation) for f in figures]
        parts.append("\\clearpage\n")  # every figure placed before the appendix
    else:
        parts.append(tex_escape(figures_note or "No figure files were found.") + "\n")
    if any(isinstance(e, Derived) for _, entries in derivations for e in entries):
        parts += ["\\appendix\n", _provenance(derivations, width)]
    parts.append("\\end{document}\n")
    return "\n".join(parts)


def derivation_groups(
    systems: Mapping[str, object] | None = None,
    *,
    paper: object = None,
    budget_seconds: float | None = None,
) -> list[tuple[str, list[Entry]]]:
    """``(label, entries)`` per system, then the records of ``paper`` (a :class:`Paper`).

    ``systems`` defaults to the paper's; without a paper, to the built-in set.
    """
    from kalman.export.derive import builtin_systems, derive_system

    notation = None if paper is None else paper.notation
    if systems is None:
        systems = builtin_systems() if paper is None else paper.systems()
        records = [] if paper is None else list(paper.records())
    else:
        records = []
    groups = []
    bar = progress_bar(len(systems), "systems derived")  # a line now and then on a long run
    try:
        for label, system in systems.items():
            entries = derive_system(system, label, budget_seconds=budget_seconds, notation=notation)
            groups.append((label, list(entries)))
            bar.update(1)
    finally:
        bar.close()
    if records:
        groups.append((paper.records_title, [replace(r, base=notation) for r in records]))
    return groups


def iter_equations(
    groups: Iterable[tuple[str, Sequence[Entry]]], width: float = LINE_WIDTH
) -> list[tuple[Derived, DisplayedEquation]]:
    """Every equation the document shows for the records of ``groups``, with its record."""
    return [
        (record, eq)
        for _, entries in groups
        for record in entries
        if isinstance(record, Derived)
        for eq in record_equations(record, width)
    ]
