r"""The standalone LaTeX document of ``kalman latex``: derivations, claims, figures.

* **Derivations**: every :class:`kalman.export.derive.Derived` record, from the
  same :func:`kalman.export.derive.derive_system` and
  :func:`kalman.export.derive.derive_paper` as ``kalman derive``, as numbered
  equations broken over lines by :mod:`kalman.export.texlayout` (a matrix too wide
  for the page is shown entry by entry); quantities that do not apply are
  listed with the reason.
* **Claims**: for each claim of a ``kalman check`` report (schema in
  ``docs/report-schema.md``) the paper's printed formulas, typeset as
  printed, beside the derived expression, with the verdict, method, reason,
  assumptions and details.
* **Errata**: every refuted claim, the printed formula beside the corrected
  one, with the witness and whether the conclusion survives
  (:mod:`kalman.export.errata`).
* **Figures**: every ``NAME.pdf`` (or ``.png``/``.jpg``) of a figures
  folder, captioned from :func:`kalman.checks.figures.figure_specs` where a figure
  of that name is defined.

Formulas are printed in the paper's style (:mod:`kalman.export.paper_style`),
each read back with :func:`parse_printed`; record titles are typeset as
mathematics.  Everything taken from text fields is escaped (:func:`tex_escape`,
:mod:`kalman.latex.tex_text`).  A
printed formula is typeset only if :func:`is_safe_math` accepts it (known
commands and environments, balanced groups); otherwise its source is shown
as text, so the document always compiles.  The text is a function of its
inputs alone (no date).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import sympy as sp

from kalman.errors import KalmanError, LatexParseError
from kalman.export.derive import Derived, Entry, Skipped
from kalman.export.errata import errata_section
from kalman.export.paper_style import math_title, paper_latex, reads_back, to_paper_latex
from kalman.export.texlayout import LINE_WIDTH, break_lines, display_lines, estimated_width, joined
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.tex_text import breakable, code, fitted, is_safe_math, tex_escape, tex_label
from kalman.runtime.files import read_text_file

__all__ = [
    "FIRST_LINE",
    "DisplayedEquation",
    "FigureFile",
    "build_document",
    "claim_records",
    "derivation_groups",
    "displayed_equations",
    "equation_lines",
    "find_figures",
    "is_document",
    "iter_equations",
    "read_report",
    "record_title",
    "record_equations",
    "render_equation",
]

# --------------------------------------------------------------------------- equations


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


def equation_lines(
    expr: sp.Basic, notation: Notation, width: float = LINE_WIDTH
) -> tuple[str, ...]:
    """The lines of one displayed equation, in the paper style when they read back.

    The paper-style text (:func:`kalman.export.paper_style.paper_latex`) is cut
    by :func:`kalman.export.texlayout.break_lines`; if the joined lines do not
    read back to ``expr`` with :func:`parse_printed`, the strict layout
    (:func:`kalman.export.texlayout.display_lines`) is used instead.
    """
    paper = paper_latex(expr, notation)
    if paper.style == "paper":
        lines = break_lines(paper.latex, width)
        if len(lines) == 1 or reads_back(joined(lines), expr, notation):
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


def _zero_entries(expr: sp.Basic, shown: Sequence[DisplayedEquation]) -> str:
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
    """The LaTeX of one equation: ``equation`` for one line, ``multline`` for several."""
    head = f"\\noindent {tex_escape(eq.caption)}:\n" if eq.caption else ""
    if len(eq.lines) == 1:
        return f"{head}\\begin{{equation}}\\label{{{tex_label(eq.label)}}}\n{eq.lines[0]}\n\\end{{equation}}\n"
    body = " \\\\\n".join(eq.lines)
    return f"{head}\\begin{{multline}}\\label{{{tex_label(eq.label)}}}\n{body}\n\\end{{multline}}\n"


def _equations_block(expr: sp.Basic, notation: Notation, label: str, width: float) -> str:
    shown = displayed_equations(expr, notation, label, width)
    return _zero_entries(expr, shown) + "".join(render_equation(eq) for eq in shown)


def record_equations(record: Derived, width: float = LINE_WIDTH) -> tuple[DisplayedEquation, ...]:
    """The equations showing one derived record (label ``eq:<name>``)."""
    return displayed_equations(record.expr, record.notation, f"eq:{record.name}", width)


# --------------------------------------------------------------------------- claims

_REQUIRED = {
    "id": str, "location": str, "kind": str, "statement": str, "verdict": str, "method": str,
    "reason": str, "printed_latex": list, "assumptions": list, "conclusion": str, "details": dict,
}  # fmt: skip


def _validate_claims(claims: object, source: str) -> list[dict]:
    if not isinstance(claims, list):
        raise KalmanError(f"{source}: 'claims' must be a list")
    for k, claim in enumerate(claims, start=1):
        if not isinstance(claim, dict):
            raise KalmanError(f"{source}: claim {k} is not an object")
        for key, kind in _REQUIRED.items():
            if not isinstance(claim.get(key), kind):
                raise KalmanError(f"{source}: claim {k} needs '{key}' of type {kind.__name__}")
        if not all(isinstance(p, str) for p in claim["printed_latex"]):
            raise KalmanError(f"{source}: claim {k}: 'printed_latex' must be a list of strings")
        derived = claim.get("derived_latex")
        if derived is not None and not isinstance(derived, str):
            raise KalmanError(f"{source}: claim {k}: 'derived_latex' must be a string or null")
    return claims


def read_report(path: str | Path) -> list[dict]:
    """The claims of a ``kalman check --json`` report (schema 1), validated."""
    path = Path(path)
    text = read_text_file(path, "report")  # a FIFO or a device is refused at once
    try:
        document = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise KalmanError(f"report: {path.name} is not valid JSON ({exc})") from None
    if not isinstance(document, dict) or document.get("schema") != 1:
        raise KalmanError(f"report: {path.name} is not a kalman check report of schema 1")
    return _validate_claims(document.get("claims"), f"report: {path.name}")


def claim_records(
    registry=None,
    *,
    jobs: int = 1,
    folders: Sequence[str] = (),
    scheduler: str | None = None,
    on_workers=None,
) -> list[dict]:
    """Run ``registry`` (default: every registered claim) and return the report's claim records.

    ``jobs``, ``scheduler`` and ``on_workers`` are those of
    :func:`kalman.claims.report.run_claims`; the records do not depend on them.
    """
    from kalman.claims.registry import load_registry
    from kalman.claims.report import result_record, run_claims

    registry = load_registry(folders) if registry is None else registry
    results = run_claims(
        registry, jobs=jobs, folders=tuple(folders), scheduler=scheduler, on_workers=on_workers
    )
    return [result_record(r, timings=False) for r in results]


def _derived_block(claim: Mapping[str, object], width: float, notation: Notation) -> str:
    latex = claim.get("derived_latex")
    if not latex:
        return "\\noindent\\emph{No derived expression (the check is numerical or qualitative).}\n"
    try:
        expr = parse_printed(latex, notation, max_terms=None)  # the library's own output
    except LatexParseError:
        expr = None
    if isinstance(expr, sp.Expr | sp.MatrixBase):
        return _equations_block(expr, notation, f"eq:claim:{claim['id']}", width)
    return fitted(latex) + "\n"


def _claim_section(claim: Mapping[str, object], width: float, notation: Notation) -> str:
    out = [
        f"\\subsection{{{tex_escape(claim['id'])}}}\\label{{{tex_label('claim:' + str(claim['id']))}}}"
    ]
    out += [
        "\\begin{description}",
        f"\\item[Verdict] \\textbf{{{tex_escape(claim['verdict'])}}}",
        f"\\item[Location] {tex_escape(claim['location'])}",
        f"\\item[Kind] {tex_escape(claim['kind'])}",
        f"\\item[Statement] {tex_escape(claim['statement'])}",
        "\\end{description}",
        "\\kalmanpart{Printed in the paper.}",
    ]
    printed = claim["printed_latex"]
    out += [fitted(p) for p in printed] if printed else ["\\emph{No formula is printed.}"]
    out += ["\\kalmanpart{Derived.}", _derived_block(claim, width, notation).rstrip()]
    out += ["\\kalmanpart{How.}", f"Method: {breakable(claim['method'])}.", "",
            f"Reason: {breakable(claim['reason'])}."]  # fmt: skip
    if claim.get("conclusion"):
        out += ["", f"Conclusion: {breakable(claim['conclusion'])}"]
    witness = claim.get("witness")
    if isinstance(witness, dict):
        point = ", ".join(f"{k} = {v}" for k, v in dict(witness.get("point", {})).items())
        out += ["", f"Witness at {breakable(point)}: printed = {breakable(witness.get('printed'))}, "
                f"derived = {breakable(witness.get('derived'))}."]  # fmt: skip
    if claim["assumptions"]:
        out += ["\\kalmanpart{Assumptions.}", "\\begin{itemize}"]
        out += [f"\\item {breakable(a)}" for a in claim["assumptions"]]
        out.append("\\end{itemize}")
    if claim["details"]:
        out += ["\\kalmanpart{Details.}", "\\begin{itemize}"]
        for key, value in claim["details"].items():
            text = value if isinstance(value, str) else json.dumps(value, ensure_ascii=False)
            out.append(f"\\item {tex_escape(key)}: {breakable(text)}")
        out.append("\\end{itemize}")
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


@dataclass(frozen=True)
class FigureFile:
    """A figure file to include: its name, path as written in the document, caption, label."""

    name: str
    path: str
    caption: str
    label: str


_FIGURE_SUFFIXES = (".pdf", ".png", ".jpg", ".jpeg")


def _figure_captions(specs: Callable[[], Sequence[object]]) -> dict[str, tuple[str, str]]:
    try:
        return {s.name: (s.caption, s.label) for s in specs()}
    except Exception:  # a figure module being written must not stop the document
        return {}


def find_figures(
    folder: str | Path,
    relative_to: str | Path,
    specs: Callable[[], Sequence[object]] = tuple,
) -> tuple[FigureFile, ...]:
    """The figure files of ``folder`` (one per name, PDF preferred), by name.

    Paths are written relative to ``relative_to`` (the folder of the ``.tex``
    file); names other than letters, digits, ``_`` and ``-`` are left out.
    ``specs()`` gives the figure specifications (a paper's ``figures``) whose
    captions and labels name the files.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return ()
    by_name: dict[str, Path] = {}
    for path in sorted(folder.iterdir()):
        if path.suffix.lower() not in _FIGURE_SUFFIXES or not path.is_file():
            continue
        if not re.fullmatch(r"[A-Za-z0-9_-]+", path.stem):
            continue
        best = by_name.get(path.stem)
        rank = _FIGURE_SUFFIXES.index(path.suffix.lower())
        if best is None or rank < _FIGURE_SUFFIXES.index(best.suffix.lower()):
            by_name[path.stem] = path
    captions = _figure_captions(specs) if by_name else {}
    out = []
    for name, path in sorted(by_name.items()):
        try:
            where = Path(os.path.relpath(path.resolve(), Path(relative_to).resolve())).as_posix()
        except ValueError:  # another drive
            where = path.resolve().as_posix()
        caption, label = captions.get(name, (name.replace("_", " "), f"fig:{name}"))
        out.append(FigureFile(name, where, caption, label))
    return tuple(out)


def _figure_block(figure: FigureFile) -> str:
    return (
        "\\begin{figure}[htbp]\n\\centering\n"
        f"\\includegraphics[width=\\linewidth,height=0.4\\textheight,keepaspectratio]{{{figure.path}}}\n"
        f"\\caption{{{tex_escape(figure.caption)} (\\texttt{{{tex_escape(figure.name)}}})}}"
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


def record_title(title: str) -> str:
    """A record's title with its mathematics typeset, or escaped text if that is not safe."""
    typeset = math_title(title)
    pieces = typeset.split("$")
    if len(pieces) % 2 == 1 and all(is_safe_math(m) for m in pieces[1::2]):
        return typeset
    return tex_escape(title)


def _derivations(groups: Sequence[tuple[str, Sequence[Entry]]], width: float) -> str:
    out = [
        "\\section{Derived results}",
        "Every quantity recorded by \\texttt{kalman derive}, from the same records; "
        "the record names are those of the files of the derivations folder.",
    ]
    for heading, entries in groups:
        out.append(f"\\subsection{{{tex_escape(heading)}}}")
        skipped = [e for e in entries if isinstance(e, Skipped)]
        for record in (e for e in entries if isinstance(e, Derived)):
            out.append(f"\\subsubsection*{{{record_title(record.title)}}}")
            line = f"\\noindent Record {code(record.name)}, from {code(record.derivation)}."
            if record.assumptions:
                line += (
                    " Assumptions: " + "; ".join(tex_escape(a) for a in record.assumptions) + "."
                )
            out.append(line)
            shown = record_equations(record, width)
            out.append(
                (_zero_entries(record.expr, shown) + "".join(map(render_equation, shown))).rstrip()
            )
        if skipped:
            out += ["\\kalmanpart{Not derived.}", "\\begin{itemize}"]
            out += [f"\\item {code(s.name)} ({tex_escape(s.title)}): {tex_escape(s.reason)}"
                    for s in skipped]  # fmt: skip
            out.append("\\end{itemize}")
    return "\n".join(out) + "\n"


def build_document(
    derivations: Sequence[tuple[str, Sequence[Entry]]],
    claims: Sequence[Mapping[str, object]] = (),
    figures: Sequence[FigureFile] = (),
    *,
    title: str = "kalman: derived results and checked claims",
    figures_note: str = "",
    width: float = LINE_WIDTH,
    notation: Notation | None = None,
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
    """
    notation = Notation({}) if notation is None else notation
    claims = _validate_claims(list(claims), "claims")
    parts = [
        _PREAMBLE,
        f"\\title{{{tex_escape(title)}}}\n\\author{{Written by \\texttt{{kalman latex}}}}\n\\date{{}}\n",
        "\\begin{document}\n\\maketitle\n\\tableofcontents\n",
        _derivations(derivations, width),
        "\\section{Claims of the paper}\n",
    ]
    if claims:
        parts.append(_claims_summary(claims))
        parts += [_claim_section(c, width, notation) for c in claims]
        parts.append(errata_section(claims, notation))
    else:
        parts.append("No claims were checked.\n")
    parts.append("\\section{Figures}\n")
    if figures:
        parts += [_figure_block(f) for f in figures]
    else:
        parts.append(tex_escape(figures_note or "No figure files were found.") + "\n")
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
    for label, system in systems.items():
        entries = derive_system(system, label, budget_seconds=budget_seconds, notation=notation)
        groups.append((label, list(entries)))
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
