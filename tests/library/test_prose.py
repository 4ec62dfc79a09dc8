"""Prose of reports, typeset: ASCII mathematics and LaTeX source written in a sentence."""

from __future__ import annotations

from kalman.export.prose import prose_latex, reason_latex, tex_spans
from kalman.latex.tex_text import is_safe_math


def test_latex_source_in_prose_is_typeset_not_escaped():
    """A setting written as LaTeX (t\\in[0,3\\pi + 2t^*]) prints as mathematics, its words
    and the ASCII mathematics around it as before."""
    text = prose_latex(r"setting = t\in[0,3\pi + 2t^*], at u_bar != 0")
    assert r"$t\in[0,3\pi + 2t^*]$" in text and "textbackslash" not in text
    assert r"$\bar{u} \neq 0$" in text


def test_only_known_balanced_latex_is_taken_as_mathematics():
    """An unknown command or unbalanced brackets stay text (escaped)."""
    assert tex_spans(r"see \input{x} now") == []
    assert tex_spans(r"t\in[0,1 and more") == []
    assert "textbackslash" in prose_latex(r"see \input{x} now")
    (span,) = tex_spans(r"at \theta_0 = 1")
    assert is_safe_math(r"at \theta_0 = 1"[span[0] : span[1]])


def test_a_reasons_derived_formula_is_named_not_printed_as_source():
    """A refuted reason ends '; derived: <LaTeX>': the document names the displayed formula."""
    reason = r"partial Kalman determinant: printed differs from derived; derived: - \frac{1}{8} \left(E t\right)"
    text = reason_latex(reason)
    assert text.endswith("printed differs from derived; derived: as displayed above")
    assert "frac" not in text
    assert reason_latex("printed equals derived exactly") == "printed equals derived exactly"
    assert reason_latex(reason, shown="the corrected formula above").endswith(
        "derived: the corrected formula above"
    )


def test_a_name_with_two_subscripts_stays_a_name():
    """theta_of_phase is a name (LaTeX refuses a double subscript); theta_bar_0 is a symbol."""
    assert prose_latex("theta_of_phase") == r"theta\_of\_phase"
    assert prose_latex("x1_0") == r"x1\_0"
    assert prose_latex("theta_bar_0 = 1") == r"$\bar{\theta}_{0} = 1$"
