"""The paper style reads like the paper, reads back with parse_printed, and errata show refutations."""

from __future__ import annotations

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from kalman.checks.notation import paper_notation
from kalman.export.derive import derive_system
from kalman.export.errata import corrected_formula, errata_section
from kalman.export.paper_style import math_title, paper_latex, reads_back, to_paper_latex
from kalman.export.records import Derived
from kalman.latex.parser import parse_printed
from kalman.latex.printer import to_latex
from kalman.systems.models import swimmer_in_shear

NOTATION = paper_notation()
SYSTEM = swimmer_in_shear()
X, Y, THETA = SYSTEM.states
(U,) = SYSTEM.controls
(E,) = SYSTEM.parameters


def test_the_issue_examples():
    """u y + cos(theta) and u (E cos 2 theta - 1) / 2 print as an author writes them."""
    assert to_paper_latex(U * Y + sp.cos(THETA), NOTATION) == r"u y + \cos\theta"
    half = to_paper_latex(U * (E * sp.cos(2 * THETA) - 1) / 2, NOTATION)
    assert half == r"\frac{u}{2} \left(E \cos 2\theta - 1\right)"
    assert r"\cdot" not in half and r"{\cos" not in half


def test_the_shortest_equal_form_is_chosen():
    """The field's last entry, derived as cos^2 - sin^2, prints in the double angle."""
    latex = to_paper_latex(SYSTEM.field[2], NOTATION)
    assert latex == r"\frac{u}{2} \left(E \cos 2\theta - 1\right)"
    assert len(latex) < len(to_latex(SYSTEM.field[2], NOTATION))


@pytest.fixture
def fresh_forms():
    """The paper style's remembered forms emptied before and after (a patched choice stays here)."""
    import kalman.export.paper_style as style

    style._remembered.cache_clear()
    yield style
    style._remembered.cache_clear()


def test_a_matrix_entry_is_chosen_once_and_found_alone(fresh_forms, monkeypatch):
    """A matrix's entries are chosen one by one and remembered: the entry asked alone afterwards
    (as the document typesets a wide matrix) is not chosen again, and reads as in the matrix."""
    matrix = sp.ImmutableMatrix([[U * Y + sp.cos(THETA), U * (E * sp.cos(2 * THETA) - 1) / 2]])
    chosen = []
    best = fresh_forms._best
    monkeypatch.setattr(fresh_forms, "_best", lambda e, p, n: chosen.append(e) or best(e, p, n))
    whole = paper_latex(matrix, NOTATION)
    alone = [to_paper_latex(entry, NOTATION) for entry in matrix]
    assert chosen == list(matrix)
    assert whole.style == "paper"
    assert whole.latex == r"\left[\begin{matrix}" + " & ".join(alone) + r"\end{matrix}\right]"


def test_a_matrix_with_an_entry_of_no_paper_form_is_strict(fresh_forms, monkeypatch):
    """If one entry has no paper-style form that reads back, the whole matrix is printed strict."""
    matrix = sp.ImmutableMatrix([[U * Y, sp.cos(THETA)]])
    reads = fresh_forms.reads_back
    monkeypatch.setattr(
        fresh_forms,
        "reads_back",
        lambda text, original, n: original != sp.cos(THETA) and reads(text, original, n),
    )
    printed = paper_latex(matrix, NOTATION)
    assert printed.style == "strict" and printed.latex == to_latex(matrix, NOTATION)
    assert paper_latex(U * Y, NOTATION).style == "paper"


def test_every_shear_record_is_paper_style_and_reads_back():
    """Each derived record of the shear swimmer prints in the paper style and reads back equal."""
    for entry in derive_system(SYSTEM, "spheroid-shear", notation=NOTATION):
        if isinstance(entry, Derived):
            printed = paper_latex(entry.expr, entry.notation)
            assert printed.style == "paper", entry.name
            assert reads_back(printed.latex, entry.expr, entry.notation), entry.name


def test_a_wrong_formula_does_not_read_back():
    """The reader tells a flipped sign or a halved angle apart (the check can fail)."""
    latex = to_paper_latex(SYSTEM.field[2], NOTATION)
    assert not reads_back(latex.replace("- 1", "+ 1"), SYSTEM.field[2], NOTATION)
    assert not reads_back(latex.replace(r"2\theta", r"\theta"), SYSTEM.field[2], NOTATION)


_atoms = st.sampled_from([X, Y, THETA, U, E, sp.Integer(2), sp.Rational(1, 3)])
_functions = st.sampled_from([sp.sin, sp.cos])


@st.composite
def _expressions(draw, depth: int = 3):
    """Small random expressions in the paper's symbols with sines and cosines."""
    if depth == 0 or draw(st.booleans()):
        atom = draw(_atoms)
        if draw(st.booleans()):
            return draw(_functions)(draw(st.integers(1, 3)) * draw(st.sampled_from([THETA, X])))
        return atom
    a, b = draw(_expressions(depth - 1)), draw(_expressions(depth - 1))
    return draw(st.sampled_from([a + b, a * b, a - b, a * b / 2, (a + b) ** 2]))


@given(_expressions())
def test_random_expressions_round_trip(expr):
    """Whatever the style chosen, the text reads back to the expression with parse_printed."""
    printed = paper_latex(expr, NOTATION)
    assert printed.style in ("paper", "strict")
    parsed = parse_printed(printed.latex, NOTATION)
    assert sp.simplify(parsed - expr) == 0


def test_titles_as_mathematics():
    """Plain-text record titles become mathematics with the prose left as text."""
    assert math_title("A = df/dz at (zbar, u_bar)") == (
        r"$A = \partial f/\partial z$ at $(\bar{z}, \bar{u})$"
    )
    assert math_title("det(B | B1 | B2)") == r"$\det(B \mid B_1 \mid B_2)$"
    assert math_title("Silverman-Meadows B_2") == "Silverman-Meadows $B_2$"
    assert math_title("maximal minors of the accessibility matrix (rank 2)") == (
        "maximal minors of the accessibility matrix (rank 2)"
    )


REFUTED = {
    "id": "demo-det",
    "location": "Section 3",
    "statement": "a determinant",
    "verdict": "refuted",
    "reason": "printed differs from derived",
    "printed_latex": [r"\Delta = \frac{\bar{u}}{2}"],
    "derived_latex": r"\frac{\bar{u} \cdot \left(E - 1\right)}{2}",
    "witness": {"point": {"E": "1/3", "u_bar": "1"}, "printed": "7", "derived": "11"},
    "conclusion": "the conclusion survives: Delta vanishes only at u_bar = 0 or E = 1",
}


def test_errata_show_printed_beside_corrected():
    """A refuted claim appears with both formulas, the witness and the conclusion."""
    text = errata_section([REFUTED, {**REFUTED, "id": "fine", "verdict": "confirmed"}], NOTATION)
    assert corrected_formula(REFUTED, NOTATION) == r"\Delta = \frac{\bar{u}}{2} \left(E - 1\right)"
    assert r"\frac{\bar{u}}{2} \left(E - 1\right)" in text and r"\Delta = \frac{\bar{u}}{2}" in text
    assert "1 of the 2 checked claims are refuted" in text
    assert "gives $7$ and the corrected one $11$" in text and "conclusion survives" in text
    assert "fine" not in text
    assert "None of the 1 checked claims" in errata_section(
        [{**REFUTED, "verdict": "confirmed"}], NOTATION
    )
