r"""The errata of ``kalman latex``: each refuted claim, as printed and corrected, in one notation.

For every claim a ``kalman check`` report refutes, the section shows the
formula as the paper prints it, at full size and broken at its operators
(:func:`kalman.export.texlayout.display_printed`), then the corrected one *in
the paper's own tokens*: where the paper writes the reference state
``\bar{\theta}`` for the library's ``theta``, so does the correction
(:func:`claim_notation`).  When the derived expression is a constant multiple
of the printed one (a sign, a factor 2), the correction is the printed formula
with that factor, not an expanded form of it.  Then the witness the check
found (a point where the two differ, both values to 6 significant digits; the
exact values stay in the JSON report) and what the check computed about the
paper's conclusion.  Every piece comes from the report; nothing is typed in.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import sympy as sp

from kalman.errors import KalmanError
from kalman.export.paper_style import reads_back, to_paper_latex
from kalman.export.prose import prose_latex, reason_latex, significant
from kalman.export.texlayout import LINE_WIDTH, display_printed
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed

__all__ = ["claim_notation", "corrected_formula", "errata_section", "witness_sentence"]


def claim_notation(
    claim: Mapping[str, object], notation: Notation, reading: Notation | None = None
) -> Notation:
    r"""``notation`` with each symbol printed by the token the claim's printed formulas use.

    ``reading`` maps the paper's tokens to symbols (``\bar{\theta}`` to ``theta``);
    every token of it written in the printed LaTeX (a token with a command or a
    brace, found verbatim) becomes the token of its symbol, the first one found
    (longest first) winning.  Symbols the printed formulas do not show keep
    their token in ``notation``.
    """
    if reading is None:
        return notation
    printed = " ".join(str(p) for p in claim.get("printed_latex") or [])
    chosen: dict[str, sp.Symbol] = {}
    for token in sorted(reading.symbols, key=len, reverse=True):
        symbol = reading.symbols[token]
        if not re.search(r"[\\{]", token) or symbol in chosen.values():
            continue
        if re.search(re.escape(token) + r"(?![A-Za-z])", printed):
            chosen[token] = symbol
    if not chosen:
        return notation
    rest = {
        t: s for t, s in notation.symbols.items() if s not in chosen.values() and t not in chosen
    }
    try:
        return Notation({**chosen, **rest}, time=notation.time)
    except KalmanError:
        return notation


def _top_level_equals(latex: str) -> int | None:
    """The index of the first ``=`` outside braces, or ``None``."""
    depth = 0
    for i, char in enumerate(latex):
        depth += char == "{"
        depth -= char == "}"
        if char == "=" and depth == 0 and latex[i - 1 : i] not in ("<", ">", "!", "\\"):
            return i
    return None


def _rational_factor(expr: sp.Expr, printed: sp.Expr) -> sp.Rational | None:
    """The rational ``c`` with ``expr = c printed`` identically, or ``None``.

    ``c`` is guessed from the values at a fixed rational point and then proved:
    ``expr - c printed`` must expand (trigonometric functions of sums and
    multiples expanded) to 0.
    """
    symbols = sorted(expr.free_symbols | printed.free_symbols, key=lambda s: s.name)
    point = {s: sp.Rational(3 + 2 * k, 7 + 3 * k) for k, s in enumerate(symbols)}
    at = sp.N(printed.subs(point), 30)
    if not at.is_number or abs(at) < 1e-12:
        return None
    guess = sp.nsimplify(sp.N(expr.subs(point), 30) / at, rational=True, tolerance=1e-20)
    if not isinstance(guess, sp.Rational) or guess.q > 1000:
        return None
    difference = sp.expand(sp.expand_trig(expr - guess * printed))
    return guess if difference == 0 or sp.simplify(difference) == 0 else None


def _scaled(factor: sp.Expr, printed: sp.Expr, text: str, notation: Notation) -> str:
    """``text`` (a printed formula of ``printed``) multiplied by the rational ``factor``."""
    body = text.strip()
    if isinstance(printed, sp.Add):
        body = rf"\left({body}\right)"
    if factor == -1:
        return f"-{body}"
    return f"{to_paper_latex(factor, notation)} {body}"


def corrected_formula(
    claim: Mapping[str, object], notation: Notation, reading: Notation | None = None
) -> str | None:
    r"""The corrected formula of a claim, in the paper's tokens, or ``None`` if it has none.

    The derived expression (``derived_latex``, read with :func:`parse_printed`
    in ``notation``) is printed in the tokens of :func:`claim_notation`; when it
    is a rational multiple of the first printed formula, it is that formula with
    the factor in front (``-\frac{1}{2} ...`` for a sign); when the printed
    formula is an equation ``lhs = rhs``, the corrected one keeps the printed
    ``lhs``.  Every form is read back and compared with the derived expression;
    one that is not equal is never returned.  A derived expression that cannot
    be read is returned as it is in the report.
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
    tokens = claim_notation(claim, notation, reading)
    reader = reading or notation
    text = to_paper_latex(expr, tokens)
    printed = [str(p) for p in claim.get("printed_latex") or []]
    lhs = ""
    if printed:
        try:
            first = parse_printed(printed[0], reader)
        except KalmanError:
            first = None
        rhs_text = printed[0]
        if isinstance(first, sp.Equality) and not isinstance(first.lhs, sp.MatrixBase):
            cut = _top_level_equals(printed[0])
            if cut is not None:
                lhs, rhs_text = printed[0][:cut].strip() + " = ", printed[0][cut + 1 :]
            first = first.rhs
        if isinstance(first, sp.Expr) and isinstance(expr, sp.Expr) and first != 0:
            factor = _rational_factor(expr, first)
            if factor is not None and factor not in (0, 1):
                scaled = _scaled(factor, first, rhs_text, tokens)
                if reads_back(scaled, expr, reader):
                    text = scaled
    return lhs + text


def witness_sentence(
    claim: Mapping[str, object], notation: Notation | None = None, other: str = "derived"
) -> str:
    """The witness of a report, typeset: the point, and both values to 6 significant digits.

    ``other`` names the second formula (``"derived"``; the errata say ``"corrected"``).
    """
    witness = claim.get("witness")
    if not isinstance(witness, Mapping):
        return "The report gives no witness point."
    point = dict(witness.get("point", {}))
    where = ", ".join(prose_latex(f"{k} = {v}", notation) for k, v in point.items())
    printed, derived = (significant(witness.get(k)) for k in ("printed", "derived"))
    return (
        f"At {where} the printed formula gives {printed} and the {other} one {derived}"
        " (to 6 significant digits; the exact values are in the JSON report)."
    )


def _erratum(
    claim: Mapping[str, object], notation: Notation, reading: Notation | None, width: float
) -> str:
    printed = [str(p) for p in claim.get("printed_latex") or []]
    corrected = corrected_formula(claim, notation, reading)
    tokens = claim_notation(claim, notation, reading)
    conclusion = claim.get("conclusion") or ""
    out = [
        f"\\subsection*{{Erratum: {prose_latex(claim['id'])}}}"
        f"\\label{{erratum:{re.sub(r'[^A-Za-z0-9:.-]', '-', str(claim['id']))}}}",
        f"\\noindent {prose_latex(claim['location'], tokens)}: "
        f"{prose_latex(claim['statement'], tokens)}.",
        "",
        "\\noindent\\textbf{As printed:}",
        *(display_printed(p, width) for p in printed),
        *([] if printed else ["\\emph{No formula is printed.}", ""]),
        "\\noindent\\textbf{Corrected:}",
        display_printed(corrected, width) if corrected else "\\emph{No derived formula.}\n",
        f"\\noindent\\textbf{{Witness.}} {witness_sentence(claim, tokens, 'corrected')}",
        "",
        "\\noindent\\textbf{Does the conclusion survive?} "
        + (prose_latex(conclusion, tokens) if conclusion else "The check does not say.")
        + f" (Verdict reason: {reason_latex(claim['reason'], tokens, 'the corrected formula above')}.)",
    ]
    return "\n".join(out) + "\n"


def errata_section(
    claims: Sequence[Mapping[str, object]],
    notation: Notation,
    reading: Notation | None = None,
    width: float = LINE_WIDTH,
) -> str:
    """The ``Errata`` section: one erratum per refuted claim, in report order.

    ``reading`` is the paper's reading notation (see :func:`claim_notation`).
    """
    refuted = [c for c in claims if c.get("verdict") == "refuted"]
    out = ["\\section{Errata}\\label{sec:errata}"]
    if not refuted:
        checked = len(claims)
        out.append(f"None of the {checked} checked claims was refuted.\n")
        return "\n".join(out)
    out.append(
        f"{len(refuted)} of the {len(claims)} checked claims are refuted. For each, the formula "
        "as printed, then the corrected one in the same notation, and a point where they differ."
    )
    out += [_erratum(c, notation, reading, width) for c in refuted]
    return "\n".join(out) + "\n"
