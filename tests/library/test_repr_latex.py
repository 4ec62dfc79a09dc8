"""Derived objects display as LaTeX in Jupyter (``_repr_latex_``), and the LaTeX parses back."""

from __future__ import annotations

import pytest
import sympy as sp

from kalman.analysis.brackets import accessibility
from kalman.analysis.controllability import kalman_matrix, kalman_rank
from kalman.analysis.linearise import linearise
from kalman.analysis.pontryagin import hamiltonian, singular_control
from kalman.export.records import Derived
from kalman.latex.notation import notation_for
from kalman.latex.printer import parse_with_sympy
from kalman.systems.faxen import faxen_velocities, shear_flow
from kalman.systems.models import swimmer_in_shear

SYSTEM = swimmer_in_shear()


def _objects() -> list[tuple[str, object, sp.Basic]]:
    """``(name, object, the expression its display shows)`` for every derived result type."""
    lin = linearise(SYSTEM)
    ham = hamiltonian(SYSTEM)
    sing = singular_control(ham)
    velocities = faxen_velocities(shear_flow())
    acc = accessibility(SYSTEM, 2)
    rank = kalman_rank(kalman_matrix(lin))
    record = Derived("demo", "demo", ham.H1, "test")
    return [
        ("Flow", shear_flow(), shear_flow().velocity),
        ("FaxenVelocities", velocities, sp.ImmutableMatrix.hstack(velocities.U, velocities.omega)),
        ("Linearisation", lin, sp.ImmutableMatrix.hstack(lin.A, lin.B)),
        ("KalmanRank", rank, sp.ImmutableMatrix(list(rank.minors))),
        ("BracketTerm", acc.brackets[-1], acc.brackets[-1].field),
        ("AccessibilityResult", acc, sp.ImmutableMatrix.hstack(*(b.field for b in acc.brackets))),
        ("Hamiltonian", ham, ham.H),
        ("SingularControl", sing, sing.control),
        ("Derived", record, ham.H1),
    ]


OBJECTS = _objects()


@pytest.mark.parametrize(("name", "obj", "shown"), OBJECTS, ids=[o[0] for o in OBJECTS])
def test_repr_latex_round_trips(name, obj, shown):
    """_repr_latex_ is $$...$$ whose body parses back to the object's expression, exactly."""
    text = obj._repr_latex_()
    assert text.startswith("$$") and text.endswith("$$") and text.count("$$") == 2
    parsed = parse_with_sympy(text[2:-2], notation_for(shown.free_symbols))
    difference = sp.simplify(parsed - shown)
    assert difference == (sp.zeros(*shown.shape) if shown.is_Matrix else 0)
    wrong = 2 * shown + (sp.ones(*shown.shape) if shown.is_Matrix else 1)
    assert sp.simplify(parsed - wrong) != (sp.zeros(*shown.shape) if shown.is_Matrix else 0)


def test_singular_control_without_a_formula_shows_the_brackets():
    """Where {{H1, H0}, H1} vanishes, the display is the column (H10, H100, H101)."""
    from kalman.systems.models import swimmer_in_flow

    sing = singular_control(hamiltonian(swimmer_in_flow("rotation")))
    assert sing.control is None
    text = sing._repr_latex_()
    parsed = parse_with_sympy(
        text[2:-2],
        notation_for(sing.H10.free_symbols | sing.H100.free_symbols | sing.H101.free_symbols),
    )
    assert parsed == sp.ImmutableMatrix([sing.H10, sing.H100, sing.H101])


def test_control_system_shows_its_equation_in_sympys_style():
    """A system displays d/dt z = f0(z) + u f1(z) in SymPy's own LaTeX (u y, not u \\cdot y),
    each matrix of which SymPy's printer wrote; a field that is not affine is shown whole."""
    text = SYSTEM._repr_latex_()
    assert text.startswith(r"$$\frac{d}{d t} \left[\begin{matrix}x\\y\\\theta")
    split = SYSTEM.control_affine()
    (u,) = SYSTEM.controls
    assert f"= {sp.latex(split.drift)} + u {sp.latex(split.inputs[0])}$$" in text
    assert r"\cdot" not in text
    x, v = sp.symbols("x v", real=True)
    from kalman.systems.system import ControlSystem

    bent = ControlSystem.from_equations("bent", {x: sp.sin(v)}, controls=[v])
    assert bent._repr_latex_().endswith(f"= {sp.latex(bent.field)}$$")
