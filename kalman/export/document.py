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
* **Figures**: every ``NAME.pdf`` (or ``.png``/``.jpg``) of a figures
  folder, captioned from :func:`kalman.checks.figures.figure_specs` where a figure
  of that name is defined.

Everything taken from text fields is escaped (:func:`tex_escape`).  A
printed formula is typeset only if :func:`is_safe_math` accepts it (known
commands and environments, balanced groups); otherwise its source is shown
as text, so the document always compiles.  The text is a function of its
inputs alone (no date).
"""

from __future__ import annotations

import json
import os
import re
import unicodedata
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import sympy as sp

from kalman.errors import KalmanError
from kalman.export.derive import Derived, Entry, Skipped
from kalman.export.latex import LatexParseError, Notation, parse_printed, to_latex
from kalman.export.texlayout import LINE_WIDTH, display_lines, estimated_width

__all__ = [
    "DisplayedEquation",
    "FigureFile",
    "build_document",
    "claim_records",
    "derivation_groups",
    "displayed_equations",
    "find_figures",
    "is_safe_math",
    "iter_equations",
    "read_report",
    "record_equations",
    "render_equation",
    "tex_escape",
]

# --------------------------------------------------------------------------- text

_ESCAPES = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "%": r"\%",
    "#": r"\#", "_": r"\_", "^": r"\textasciicircum{}", "~": r"\textasciitilde{}",
    "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}",
}  # fmt: skip
_UNICODE = {
    "\u2212": r"\ensuremath{-}", "\u2013": "--", "\u2014": "---", "\u2018": "`", "\u2019": "'",
    "\u201c": "``", "\u201d": "''", "\u2026": r"\ldots{}", "\u2248": r"\ensuremath{\approx}",
    "\u2264": r"\ensuremath{\leq}", "\u2265": r"\ensuremath{\geq}", "\u2260": r"\ensuremath{\neq}",
    "\u2192": r"\ensuremath{\to}", "\u2190": r"\ensuremath{\leftarrow}",
    "\u221e": r"\ensuremath{\infty}", "\u00b7": r"\ensuremath{\cdot}", "\u221a": r"\ensuremath{\surd}",
    "\u2208": r"\ensuremath{\in}", "\u00b1": r"\ensuremath{\pm}", "\u00d7": r"\ensuremath{\times}",
    "\u2032": r"\ensuremath{'}", "\u2202": r"\ensuremath{\partial}", "\u2207": r"\ensuremath{\nabla}",
    "\u00b0": r"\ensuremath{^\circ}", "\u00b5": r"\ensuremath{\mu}", "\u00a0": "~", "\u00a7": r"\S{}", "\u00b6": r"\P{}",
}  # fmt: skip
_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lamda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega",
}  # fmt: skip
_UPPER_GREEK = {"gamma", "delta", "theta", "lamda", "xi", "pi", "sigma", "upsilon", "phi", "psi",
                "omega"}  # fmt: skip


def _greek(char: str) -> str | None:
    name = unicodedata.name(char, "")
    match = re.fullmatch(r"GREEK (SMALL|CAPITAL) LETTER ([A-Z]+)", name)
    if not match:
        return None
    letter = match.group(2).lower()
    if letter not in _GREEK or (match.group(1) == "CAPITAL" and letter not in _UPPER_GREEK):
        return None
    letter = "lambda" if letter == "lamda" else letter
    return rf"\ensuremath{{\{letter.capitalize() if match.group(1) == 'CAPITAL' else letter}}}"


_ACCENTS = {
    "\u0300": "`", "\u0301": "'", "\u0302": "^", "\u0303": "~", "\u0308": '"', "\u030a": "r",
    "\u0327": "c", "\u030c": "v", "\u0304": "=", "\u0306": "u", "\u0307": ".", "\u030b": "H",
}  # fmt: skip
_LETTERS = {"\u00df": r"\ss{}", "\u00e6": r"\ae{}", "\u00c6": r"\AE{}", "\u00f8": r"\o{}",
            "\u00d8": r"\O{}", "\u0153": r"\oe{}", "\u0152": r"\OE{}", "\u0142": r"\l{}",
            "\u0141": r"\L{}", "\u0131": r"\i{}"}  # fmt: skip


def _accented(char: str) -> str | None:
    """``é`` as ``\\'{e}``: an ASCII letter with accents LaTeX's default fonts have."""
    base, *marks = unicodedata.normalize("NFD", char)
    if not ("a" <= base.lower() <= "z") or not marks or any(m not in _ACCENTS for m in marks):
        return None
    out = "i" if base == "i" and marks else base
    out = r"\i{}" if out == "i" else out
    for mark in marks:
        out = f"\\{_ACCENTS[mark]}{{{out}}}"
    return out


def tex_escape(text: object) -> str:
    """``text`` as LaTeX text in plain ASCII, for the document's default (OT1) fonts.

    ASCII specials (``\\ { } $ & % # _ ^ ~ < > |``) are escaped; accented Latin
    letters become accent commands (``é`` is ``\\'{e}``); Greek letters and
    common symbols (``≈ ≤ → −``...) become math; anything else is written
    ``[U+XXXX]``.
    """
    out = []
    for char in str(text):
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif char in "\n\t\r":
            out.append(" ")
        elif " " <= char <= "~":
            out.append(char)
        elif char in _UNICODE:
            out.append(_UNICODE[char])
        elif char in _LETTERS:
            out.append(_LETTERS[char])
        elif (greek := _greek(char)) is not None:
            out.append(greek)
        elif (accented := _accented(char)) is not None:
            out.append(accented)
        elif unicodedata.category(char).startswith("C"):
            continue
        else:
            out.append(rf"\texttt{{[U+{ord(char):04X}]}}")
    return "".join(out)


_BREAK_AFTER = re.compile(r"(?<=[-_.,*/(=+])(?=\S)")


def _breakable(text: object) -> str:
    """Escaped text that may also break after ``_ - . , * / ( = +`` (formulas, long names)."""
    return r"\kb{}".join(tex_escape(piece) for piece in _BREAK_AFTER.split(str(text)))


def _code(text: object) -> str:
    """``\\texttt`` of escaped text, breakable like :func:`_breakable`."""
    return rf"\texttt{{{_breakable(text)}}}"


def _label(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9:.-]", "-", text)


# --------------------------------------------------------------------------- printed formulas

_GREEK_COMMANDS = {
    *_GREEK - {"lamda"}, "lambda", "varepsilon", "vartheta", "varphi", "varrho", "varsigma",
    "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi", "Omega",
}  # fmt: skip
_SAFE_COMMANDS = _GREEK_COMMANDS | {
    "sin", "cos", "tan", "cot", "sec", "csc", "arcsin", "arccos", "arctan", "sinh", "cosh",
    "tanh", "exp", "ln", "log", "lim", "max", "min", "sup", "inf", "det", "Re", "Im",
    "frac", "dfrac", "tfrac", "sqrt", "cdot", "times", "div", "pm", "mp", "cdots", "ldots",
    "dots", "vdots", "ddots", "sum", "prod", "int", "iint", "oint", "partial", "nabla",
    "infty", "to", "rightarrow", "leftarrow", "Rightarrow", "Leftarrow", "leftrightarrow",
    "mapsto", "approx", "sim", "simeq", "equiv", "propto", "neq", "ne", "leq", "le", "geq",
    "ge", "leqslant", "geqslant", "ll", "gg", "in", "notin", "subset", "subseteq", "cup",
    "cap", "setminus", "forall", "exists", "wedge", "vee", "land", "lor", "neg", "star",
    "ast", "circ", "bullet", "prime", "top", "intercal", "perp", "parallel", "mid", "colon",
    "ell", "hbar", "not", "left", "right", "big", "Big", "bigg", "Bigg", "bigl", "bigr",
    "Bigl", "Bigr", "biggl", "biggr", "langle", "rangle", "lbrace", "rbrace", "lvert",
    "rvert", "vert", "Vert", "lfloor", "rfloor", "lceil", "rceil", "bar", "vec", "dot",
    "ddot", "hat", "tilde", "check", "breve", "acute", "grave", "widehat", "widetilde",
    "overline", "underline", "mathrm", "mathbf", "mathit", "mathsf", "mathcal", "mathbb",
    "mathfrak", "bm", "boldsymbol", "text", "textrm", "textit", "textbf", "operatorname",
    "mathop", "quad", "qquad", "displaystyle", "textstyle", "limits", "nolimits", "begin",
    "end", "intd", "SI", "si", "per", "second", "metre", "meter", "micro", "milli", "nano",
    "kilo", "degree", "hertz", "percent",
}  # fmt: skip
_SAFE_ENVIRONMENTS = {"array", "matrix", "pmatrix", "bmatrix", "Bmatrix", "vmatrix", "Vmatrix",
                      "cases", "aligned", "gathered"}  # fmt: skip
_COMMAND_RE = re.compile(r"\\([A-Za-z]+)|\\(.)", re.DOTALL)


def is_safe_math(latex: str) -> bool:
    r"""Whether ``latex`` can be typeset in math mode by the document's preamble.

    Every command and environment must be known (standard math, ``amsmath``,
    ``siunitx`` units, the paper's ``\intd``), braces, ``\left``/``\right``
    and ``\begin``/``\end`` balanced, and ``$``, ``#`` or an unescaped ``%``
    absent.
    """
    if not isinstance(latex, str) or not latex.strip():
        return False
    depth, environments = 0, []
    left = right = 0
    i = 0
    while i < len(latex):
        char = latex[i]
        if char == "\\":
            match = _COMMAND_RE.match(latex, i)
            if match is None:
                return False
            name, symbol = match.groups()
            i = match.end()
            if symbol is not None:
                if symbol not in "{}|,;:! \\%&_^#$":
                    return False
                continue
            if name not in _SAFE_COMMANDS:
                return False
            left += name == "left"
            right += name == "right"
            if name in ("begin", "end"):
                env = re.match(r"\s*\{([A-Za-z]+)\}", latex[i:])
                if env is None or env.group(1) not in _SAFE_ENVIRONMENTS:
                    return False
                i += env.end()
                if name == "begin":
                    environments.append(env.group(1))
                elif not environments or environments.pop() != env.group(1):
                    return False
            continue
        if char in "$#%" or not " " <= char <= "~" and char not in "\n\t":
            return False
        if char == "{":
            depth += 1
        elif char == "}":
            depth -= 1
            if depth < 0:
                return False
        i += 1
    return depth == 0 and not environments and left == right


def _fitted(latex: str) -> str:
    """A printed formula, typeset as printed, shrunk to the line width if wider."""
    if not is_safe_math(latex):
        return rf"\begin{{quote}}\small {_code(latex)} \emph{{(source shown: not typeset)}}\end{{quote}}"
    return (
        "\\begin{fitmath}\n\\begin{aligned}\n" + latex.strip() + "\n\\end{aligned}\n\\end{fitmath}"
    )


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
    widths = [[estimated_width(to_latex(e, notation)) for e in row] for row in matrix.tolist()]
    return sum(max(col) + 2.0 for col in zip(*widths)) + 2.0 if widths else 0.0


def displayed_equations(
    expr: sp.Basic, notation: Notation, label: str, width: float = LINE_WIDTH
) -> tuple[DisplayedEquation, ...]:
    """The equations showing ``expr``: one, or one per non-zero entry of a wide matrix."""
    if not isinstance(expr, sp.MatrixBase):
        return (DisplayedEquation(label, "", display_lines(expr, notation, width), expr, notation),)
    matrix = sp.ImmutableMatrix(expr)
    if _matrix_width(matrix, notation) <= width:
        return (DisplayedEquation(label, "", (to_latex(matrix, notation),), matrix, notation),)
    out = []
    column = matrix.cols == 1
    for i in range(matrix.rows):
        for j in range(matrix.cols):
            entry = matrix[i, j]
            if entry == 0:
                continue
            caption = f"component {i + 1}" if column else f"entry ({i + 1}, {j + 1})"
            where = f"{i + 1}" if column else f"{i + 1}-{j + 1}"
            lines = display_lines(entry, notation, width)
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
        return f"{head}\\begin{{equation}}\\label{{{_label(eq.label)}}}\n{eq.lines[0]}\n\\end{{equation}}\n"
    body = " \\\\\n".join(eq.lines)
    return f"{head}\\begin{{multline}}\\label{{{_label(eq.label)}}}\n{body}\n\\end{{multline}}\n"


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
    if not path.is_file():
        raise KalmanError(f"report: no such file {path}")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise KalmanError(f"report: {path.name} is not valid JSON ({exc})") from None
    if not isinstance(document, dict) or document.get("schema") != 1:
        raise KalmanError(f"report: {path.name} is not a kalman check report of schema 1")
    return _validate_claims(document.get("claims"), f"report: {path.name}")


def claim_records(registry=None, *, jobs: int = 1, folders: Sequence[str] = ()) -> list[dict]:
    """Run ``registry`` (default: every registered claim) and return the report's claim records."""
    from kalman.claims.registry import load_registry
    from kalman.claims.report import result_record, run_claims

    registry = load_registry(folders) if registry is None else registry
    results = run_claims(registry, jobs=jobs, folders=tuple(folders))
    return [result_record(r, timings=False) for r in results]


def _derived_block(claim: Mapping[str, object], width: float, notation: Notation) -> str:
    latex = claim.get("derived_latex")
    if not latex:
        return "\\noindent\\emph{No derived expression (the check is numerical or qualitative).}\n"
    try:
        expr = parse_printed(latex, notation)
    except LatexParseError:
        expr = None
    if isinstance(expr, sp.Expr | sp.MatrixBase):
        return _equations_block(expr, notation, f"eq:claim:{claim['id']}", width)
    return _fitted(latex) + "\n"


def _claim_section(claim: Mapping[str, object], width: float, notation: Notation) -> str:
    out = [
        f"\\subsection{{{tex_escape(claim['id'])}}}\\label{{{_label('claim:' + str(claim['id']))}}}"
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
    out += [_fitted(p) for p in printed] if printed else ["\\emph{No formula is printed.}"]
    out += ["\\kalmanpart{Derived.}", _derived_block(claim, width, notation).rstrip()]
    out += ["\\kalmanpart{How.}", f"Method: {_breakable(claim['method'])}.", "",
            f"Reason: {_breakable(claim['reason'])}."]  # fmt: skip
    if claim.get("conclusion"):
        out += ["", f"Conclusion: {_breakable(claim['conclusion'])}"]
    witness = claim.get("witness")
    if isinstance(witness, dict):
        point = ", ".join(f"{k} = {v}" for k, v in dict(witness.get("point", {})).items())
        out += ["", f"Witness at {_breakable(point)}: printed = {_breakable(witness.get('printed'))}, "
                f"derived = {_breakable(witness.get('derived'))}."]  # fmt: skip
    if claim["assumptions"]:
        out += ["\\kalmanpart{Assumptions.}", "\\begin{itemize}"]
        out += [f"\\item {_breakable(a)}" for a in claim["assumptions"]]
        out.append("\\end{itemize}")
    if claim["details"]:
        out += ["\\kalmanpart{Details.}", "\\begin{itemize}"]
        for key, value in claim["details"].items():
            text = value if isinstance(value, str) else json.dumps(value, ensure_ascii=False)
            out.append(f"\\item {tex_escape(key)}: {_breakable(text)}")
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
        f"\\label{{{_label(figure.label)}}}\n\\end{{figure}}\n"
    )


# --------------------------------------------------------------------------- the document

_PREAMBLE = r"""% Written by `kalman latex`; do not edit.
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
            out.append(f"\\subsubsection*{{{tex_escape(record.title)}}}")
            line = f"\\noindent Record {_code(record.name)}, from {_code(record.derivation)}."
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
            out += [f"\\item {_code(s.name)} ({tex_escape(s.title)}): {tex_escape(s.reason)}"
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
