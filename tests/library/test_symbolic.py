"""Linearisation, Kalman determinants, Lie and Poisson brackets: exact results and their failure modes."""

from __future__ import annotations

import sympy as sp

from kalman.analysis.brackets import accessibility, iterated_brackets, lie_bracket, lyndon_words
from kalman.analysis.controllability import (
    kalman_determinant,
    kalman_rank,
    partial_kalman_determinant,
    silverman_meadows,
)
from kalman.analysis.linearise import linearise, reference_trajectory, u_bar
from kalman.analysis.pontryagin import (
    hamiltonian,
    poisson_bracket,
    singular_control,
    switching_derivatives,
)
from kalman.systems.canonical import canonical, is_zero
from kalman.systems.faxen import E, theta, y
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem


def test_delta_is_independent_of_y_and_compact():
    """Delta = u (E-1)(E cos 2th - 1)^2 (E cos 4th + 2 cos 2th + E + 4)/32, exactly."""
    delta = kalman_determinant(linearise(swimmer_in_shear()))
    expected = (
        u_bar
        * (E - 1)
        * (E * sp.cos(2 * theta) - 1) ** 2
        * (E * sp.cos(4 * theta) + 2 * sp.cos(2 * theta) + E + 4)
        / 32
    )
    assert is_zero(delta - expected)
    assert not delta.has(y)
    assert not is_zero(delta - expected.subs(sp.cos(4 * theta), sp.cos(2 * theta)))


def test_silverman_meadows_matches_lie_brackets_at_constant_control():
    """At constant control, B_{k+1} = [F, B_k] with F = f0 + u f1 (bracket convention Dg f - Df g)."""
    lin = linearise(swimmer_in_shear())
    system = lin.system
    seq = silverman_meadows(lin, 3)
    for k in range(3):
        bracket = lie_bracket(lin.reference_field, seq[k], system.states)
        assert all(is_zero(a - b) for a, b in zip(seq[k + 1], bracket))


def test_partial_determinant_along_straight_line():
    """At u_bar = 0 the (x, y) determinant is -(y0 + t sin th0) cos th0 (E cos 2 th0 - 1)/2."""
    rest = linearise(swimmer_in_shear(), 0)
    det = partial_kalman_determinant(rest, ["x", "y"])
    line = reference_trajectory(rest)
    along = det.subs(dict(zip(rest.system.states, line)))
    t = rest.system.time
    y0, th0 = sp.Symbol("y_bar_0", real=True), sp.Symbol("theta_bar_0", real=True)
    expected = -(y0 + t * sp.sin(th0)) * sp.cos(th0) * (E * sp.cos(2 * th0) - 1) / 2
    assert sp.simplify(along - expected) == 0
    assert sp.simplify(along + expected) != 0


def test_reference_trajectory_solves_the_ode():
    """The closed-form reference at u_bar = 0 satisfies dz/dt = f(z, 0) exactly."""
    rest = linearise(swimmer_in_shear(), 0)
    line = reference_trajectory(rest)
    t = rest.system.time
    rhs = rest.reference_field.subs(dict(zip(rest.system.states, line)))
    assert sp.simplify(line.diff(t) - rhs) == sp.zeros(3, 1)


def test_lyndon_basis_has_no_duplicates():
    """Lyndon words up to length 4 on 2 letters number 1+1+1+2+3 = 8 (Witt's formula)."""
    words = lyndon_words(2, 4)
    assert len(words) == len(set(words)) == 8


def test_brackets_jacobi_identity():
    """Generated brackets satisfy the Jacobi identity (a check that would catch a sign slip)."""
    s = swimmer_in_shear()
    f0, f1 = s.control_affine().drift, s.control_affine().inputs[0]
    z = s.states
    g = lie_bracket(f0, f1, z)
    jac = (
        lie_bracket(f0, lie_bracket(f1, g, z), z)
        + lie_bracket(f1, lie_bracket(g, f0, z), z)
        + lie_bracket(g, lie_bracket(f0, f1, z), z)
    )
    assert all(is_zero(c) for c in jac)
    terms = iterated_brackets([f0, f1], z, 3)
    assert [t.label for t in terms] == ["f0", "f1", "[f0, f1]", "[f0, [f0, f1]]", "[[f0, f1], f1]"]


def test_accessibility_full_rank_except_needle():
    """The swimmer is accessible for E < 1; every maximal minor carries the factor (E - 1)."""
    acc = accessibility(swimmer_in_shear(), 3)
    assert acc.rank.rank == 3
    assert all(is_zero(m.subs(E, 1)) for m in acc.rank.minors)
    assert acc.rank_at({y: 0.3, theta: 0.4, E: 0.5}) == 3
    assert acc.rank_at({y: 0.3, theta: 0.4, E: 1}) == 2


def test_singular_brackets():
    """{{H1,H0},H0} = 0 and {{H1,H0},H1} != 0 exactly; the singular control is 0."""
    ham = hamiltonian(swimmer_in_shear())
    sing = singular_control(ham)
    assert sing.H100 == 0 and sing.H101 != 0 and sing.control == 0
    second = switching_derivatives(ham, 2)[2]
    u = ham.system.controls[0]
    assert is_zero(second - (sing.H100 + u * sing.H101))


def test_poisson_bracket_antisymmetry_and_canonical_pairs():
    """{z_i, p_j} = delta_ij and {F, G} = -{G, F}."""
    ham = hamiltonian(swimmer_in_shear())
    z, p = ham.system.states, ham.costates
    assert poisson_bracket(z[0], p[0], z, p) == 1 and poisson_bracket(z[0], p[1], z, p) == 0
    assert is_zero(ham.bracket(ham.H0, ham.H1) + ham.bracket(ham.H1, ham.H0))


def test_sign_flip_breaks_singular_structure():
    """With the Jeffery term's sign flipped, {{H1,H0},H0} is still 0 but H1 changes: the check sees it."""
    s = swimmer_in_shear()
    x, yy, th = s.states
    u = s.controls[0]
    wrong = ControlSystem(
        "wrong",
        s.states,
        s.controls,
        s.parameters,
        sp.ImmutableMatrix([sp.cos(th) - u * yy, sp.sin(th), u * (E * sp.cos(2 * th) - 1) / 2]),
    )
    assert not is_zero(hamiltonian(wrong).H1 - hamiltonian(s).H1)
    assert canonical(kalman_determinant(linearise(wrong))) != canonical(
        kalman_determinant(linearise(s))
    )


def test_kalman_rank_of_user_system():
    """A user's double integrator is fully controllable: rank 2 with constant minor."""
    a, b, v = sp.symbols("a b v", real=True)
    s = ControlSystem.from_equations("di", {a: b, b: v}, controls=[v])
    lin = linearise(s, 0)
    assert kalman_determinant(lin) != 0
    assert kalman_rank(sp.Matrix([[1, 0], [0, 0]])).rank == 1


def test_canonical_is_remembered_and_equals_the_form_computed_afresh(monkeypatch):
    """A repeated canonical form is not computed again (SymPy's own cache returns the same
    objects either way, so the work itself is counted), and equals the form computed anew;
    a different input (another coefficient, a collected variable) is computed for itself."""
    import kalman.systems.canonical as module

    factorings = []
    factor_trig = module._factor_trig
    monkeypatch.setattr(module, "_factor_trig", lambda e: factorings.append(e) or factor_trig(e))
    w = sp.Symbol("w_remembered", real=True)  # a form no other test has asked for
    expr = E * sp.sin(theta) ** 2 * sp.cos(theta) - sp.cos(theta) + w
    first = canonical(expr)
    computed = len(factorings)
    assert computed > 0
    assert canonical(expr) == first and len(factorings) == computed  # remembered
    assert first == module._canonical.__wrapped__(expr, ())
    assert canonical(expr.subs(w, 2 * w)) != first and len(factorings) > computed
    assert canonical(expr, collect=(w,)) == module._canonical.__wrapped__(expr, (w,))
