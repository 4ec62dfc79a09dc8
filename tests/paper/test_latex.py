r"""LaTeX: the paper's printed formulas parse exactly; exports round-trip through both parsers.

Every reference expression here is an independent SymPy transcription typed in
this file; every check that a formula parses to it is paired with mutated
LaTeX (or a perturbed expression) that must *not* match.
"""

from __future__ import annotations

import operator
import os
import random
import subprocess
import sys

import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from kalman.checks.notation import paper_notation
from kalman.errors import KalmanError, LatexParseError, NotationError
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.printer import (
    RoundTrip,
    latex_display,
    parse_with_sympy,
    round_trip,
    round_trips,
    to_latex,
)
from kalman.systems import faxen
from kalman.systems.models import swimmer_in_shear

SYSTEM = swimmer_in_shear()
X, Y, TH = SYSTEM.states
(U,) = SYSTEM.controls
(E,) = SYSTEM.parameters
T = SYSTEM.time
R, ECC, XI = faxen.r, faxen.e, faxen.xi

# independent transcriptions of the paper's symbols (same names and assumptions)
real = lambda name: sp.Symbol(name, real=True)
UB, XB, YB, TB = real("u_bar"), real("x_bar"), real("y_bar"), real("theta_bar")
XB0, YB0, TB0 = real("x_bar_0"), real("y_bar_0"), real("theta_bar_0")
PX, PY, PTH, P0 = real("p_x"), real("p_y"), real("p_theta"), real("p_0")
H0, H1 = real("H_0"), real("H_1")
EZ, EX, EY = sp.Symbol("e_z"), sp.Symbol("e_x"), sp.Symbol("e_y")
OMEGA1, OMEGA2, PHI1, PHI2, U1, U2 = (
    real(n) for n in ("omega_1", "omega_2", "phi_1", "phi_2", "u_1", "u_2")
)

#: the paper's notation plus the vector symbols a few printed formulas use
VECTORS = paper_notation().extended(
    {
        r"\vec{z}": sp.Symbol("z"),
        r"\bar{\vec{z}}": sp.Symbol("z_bar"),
        r"\bar{\vec{z}}_0": sp.Symbol("z_bar_0"),
        r"\dot{\vec{z}}": sp.Symbol("z_dot"),
        r"\vec{p}": sp.Symbol("p"),
        r"\vec{e}_x": EX,
        r"\vec{e}_y": EY,
        r"\vec{e}_z": EZ,
        r"\vec{d}": sp.Symbol("d"),
        r"\vec{\omega}": sp.Symbol("omega"),
        r"\vec{x}_c": sp.Symbol("x_c"),
        r"\varepsilon": sp.Symbol("epsilon", positive=True),
        "A": sp.Symbol("A"),
        "B": sp.Symbol("B"),
        "B_1": sp.Symbol("B_1"),
        "B_2": sp.Symbol("B_2"),
        r"\dot{B}": sp.Symbol("B_dot"),
        r"\dot{B_1}": sp.Symbol("B_1_dot"),
        r"u_{\text{min}}": real("u_min"),
        r"u_{\text{max}}": real("u_max"),
        "u_1": U1,
        "u_2": U2,
        r"\omega_1": OMEGA1,
        r"\omega_2": OMEGA2,
        r"\phi_1": PHI1,
        r"\phi_2": PHI2,
    }
)

DELTA_LATEX = (
    r"\frac{1}{32} \bar{u} \left ( E \cos 2 \bar{\theta} -1 \right )  \left [ 2\bar{u} \bar{y} "
    r"E^2 \left ( \cos4 \bar{\theta} + 4\cos \bar{\theta}-1 \right ) + (E-1) \left \{4 + "
    r"2\cos\bar{\theta}+ E(1+ \cos \bar{\theta})\right \} \right ]"
)
DELTA = (
    sp.Rational(1, 32)
    * UB
    * (E * sp.cos(2 * TB) - 1)
    * (
        2 * UB * YB * E**2 * (sp.cos(4 * TB) + 4 * sp.cos(TB) - 1)
        + (E - 1) * (4 + 2 * sp.cos(TB) + E * (1 + sp.cos(TB)))
    )
)
PARTIAL_LATEX = (
    r"\frac{1}{2} (\bar{y}_0 + t \sin \bar{\theta}_0) \cos \bar{\theta}_0 "
    r"\left (E \cos 2 \bar{\theta}_0 -1 \right )."
)
PARTIAL = sp.Rational(1, 2) * (YB0 + T * sp.sin(TB0)) * sp.cos(TB0) * (E * sp.cos(2 * TB0) - 1)


def _is_zero(expr: sp.Expr) -> bool:
    """Exact zero test used by the confirming checks."""
    return sp.simplify(sp.expand(expr)) == 0


def _differs(a: object, b: object, seed: int = 0) -> bool:
    """``a`` and ``b`` take different values at some seeded random rational point."""
    if isinstance(a, sp.MatrixBase) or isinstance(b, sp.MatrixBase):
        if not (isinstance(a, sp.MatrixBase) and isinstance(b, sp.MatrixBase)):
            return True
        return a.shape != b.shape or any(_differs(p, q, seed) for p, q in zip(a, b, strict=True))
    rng = random.Random(seed)
    difference = sp.sympify(a - b)
    symbols = sorted(difference.free_symbols, key=str)
    for _ in range(3):
        point = {s: sp.Rational(rng.randint(1, 97), 101) for s in symbols}
        if abs(sp.N(difference.xreplace(point), 30)) > 1e-20:
            return True
    return False


# --------------------------------------------------------------------------- the paper


def test_delta_matches_independent_transcription():
    """The determinant Delta of Section 3 parses to the typed-in expression."""
    parsed = parse_printed(DELTA_LATEX, paper_notation())
    assert _is_zero(parsed - DELTA)
    assert not _is_zero(parsed - DELTA.subs(E, 2 * E))


DELTA_MUTATIONS = [
    ("coefficient 1/32", r"\frac{1}{32}", r"\frac{1}{16}"),
    ("coefficient 4 cos", r"4\cos \bar{\theta}-1", r"3\cos \bar{\theta}-1"),
    ("exponent of E", "E^2", "E^3"),
    ("sign in (E cos 2theta - 1)", r"2 \bar{\theta} -1 \right )", r"2 \bar{\theta} +1 \right )"),
    ("sign in (E - 1)", "(E-1)", "(E+1)"),
    ("cos to sin", r"\cos4 \bar{\theta}", r"\sin4 \bar{\theta}"),
    ("sin-free cos to sin", r"E(1+ \cos \bar{\theta})", r"E(1+ \sin \bar{\theta})"),
    ("term dropped", r" + 4\cos \bar{\theta}", ""),
    ("term dropped in braces", r"4 + 2\cos\bar{\theta}+", r"4 +"),
    ("multiple angle 4 to 3", r"\cos4", r"\cos3"),
    ("multiple angle 2 to 3", r"E \cos 2 \bar{\theta}", r"E \cos 3 \bar{\theta}"),
]


@pytest.mark.parametrize(
    ("name", "old", "new"), DELTA_MUTATIONS, ids=[m[0] for m in DELTA_MUTATIONS]
)
def test_delta_mutations_parse_to_something_else(name, old, new):
    """Each one-token change of the Delta LaTeX parses, and to an expression other than Delta."""
    assert DELTA_LATEX.count(old) == 1
    mutated = parse_printed(DELTA_LATEX.replace(old, new), paper_notation())
    assert _differs(mutated, DELTA)


def test_delta_as_printed_with_its_left_hand_side():
    r"""The display ``\Delta = ... .`` parses to an equation with Delta on the left."""
    printed = r"\Delta = " + DELTA_LATEX + ".\n"
    eq = parse_printed(printed, paper_notation())
    assert isinstance(eq, sp.Equality) and eq.lhs == real("Delta")
    assert _is_zero(eq.rhs - DELTA)
    assert _differs(eq.rhs, DELTA * (1 + UB))


def test_partial_kalman_determinant():
    """The partial determinant for ubar = 0 (Section 3) parses to the typed-in expression."""
    assert _is_zero(parse_printed(PARTIAL_LATEX, paper_notation()) - PARTIAL)
    cos_to_sin = PARTIAL_LATEX.replace(r"\cos \bar{\theta}_0 \left", r"\sin \bar{\theta}_0 \left")
    assert _differs(parse_printed(cos_to_sin, paper_notation()), PARTIAL)


def test_hamiltonian_parts():
    """H_0 and H_1 of eq:hamiltonian parse to equations with the typed-in right-hand sides."""
    n = paper_notation()
    h0 = parse_printed(r"H_0 = p_x \cos \theta + p_y \sin \theta", n)
    h1 = parse_printed(r"H_1 = p_x y + \frac{1}{2} p_{\theta} (-1 + E \cos 2 \theta)", n)
    assert (h0.lhs, h1.lhs) == (H0, H1)
    assert _is_zero(h0.rhs - (PX * sp.cos(TH) + PY * sp.sin(TH)))
    expected_h1 = PX * Y + PTH * (-1 + E * sp.cos(2 * TH)) / 2
    assert _is_zero(h1.rhs - expected_h1)
    assert _differs(h1.rhs, PX * Y + PTH * (-1 + E * sp.cos(TH)) / 2)


MOTION_ROWS = [
    (r"\dot{x} & = \cos \theta + u(t) y\,, \\", "x_dot", 0),
    (r"\dot{y} & = \sin \theta\,, \\", "y_dot", 1),
    (
        r"\dot{\theta}&  = \frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta \right )\,,",
        "theta_dot",
        2,
    ),
]


@pytest.mark.parametrize(("row", "lhs", "index"), MOTION_ROWS)
def test_motion_rows_match_the_model(row, lhs, index):
    """Each row of eq:motion, as printed, is the model's field component (a sign flip is not)."""
    eq = parse_printed(row, paper_notation())
    assert eq.lhs == real(lhs)
    assert _is_zero(eq.rhs - SYSTEM.field[index])
    flipped = parse_printed(row.replace("=", "= -", 1), paper_notation())
    assert _differs(flipped.rhs, SYSTEM.field[index])


def test_shape_relations_are_consistent():
    """E(r), E(e) and e(r) as printed agree with each other and with kalman.systems.faxen."""
    n = paper_notation()
    e_of_r = parse_printed(r"e=\sqrt{1-1/r^2}", n)
    shape_of_e = parse_printed(r"E = e^2/(2-e^2)", n)
    shape_of_r = parse_printed(r"E=(r^2-1)/(r^2+1)", n)
    assert e_of_r.lhs == ECC and shape_of_e.lhs == E and shape_of_r.lhs == E
    assert _is_zero(shape_of_e.rhs.subs(ECC, e_of_r.rhs) - shape_of_r.rhs)
    assert _is_zero(shape_of_r.rhs - faxen.shape_parameter(R))
    assert _is_zero(e_of_r.rhs - faxen.eccentricity_from_shape(R))
    wrong = parse_printed(r"E=(r^2-1)/(r^2+2)", n)
    assert _differs(shape_of_e.rhs.subs(ECC, e_of_r.rhs), wrong.rhs)


def test_appendix_b_angular_equation():
    """Appendix B's theta-dot in terms of e equals eq:motion's after E = e^2/(2-e^2)."""
    n = paper_notation()
    printed = r"\dot{\theta} = \frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\cos{2\theta} - 1\right)\,."
    eq = parse_printed(printed, n)
    shape = parse_printed(r"E = e^2/(2-e^2)", n).rhs
    assert _is_zero(eq.rhs - SYSTEM.field[2].subs(E, shape))
    wrong = parse_printed(printed.replace("{2\\theta}", "{\\theta}"), n)
    assert _differs(wrong.rhs, SYSTEM.field[2].subs(E, shape))


def test_appendix_b_angular_velocity_vector():
    """The angular velocity of Appendix B, with e_z in the notation, parses to its transcription."""
    printed = (
        r"\vec{\omega} = \frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\cos{2\theta} - 1\right)\vec{e}_z\,,"
    )
    eq = parse_printed(printed, VECTORS)
    expected = U * (ECC**2 / (2 - ECC**2) * sp.cos(2 * TH) - 1) * EZ / 2
    assert _is_zero(eq.rhs - expected)
    assert _differs(eq.rhs, expected.subs(EZ, EX))


def test_reference_trajectory_is_a_column():
    """The straight reference trajectory [..]^T of Section 3 is a 3x1 Matrix."""
    printed = (
        r"[\bar{x}_0 + t \cos \bar{\theta}_0, \bar{y}_0 + t \sin \bar{\theta}_0, \bar{\theta}_0]^T"
    )
    parsed = parse_printed(printed, paper_notation())
    expected = sp.ImmutableMatrix([XB0 + T * sp.cos(TB0), YB0 + T * sp.sin(TB0), TB0])
    assert isinstance(parsed, sp.ImmutableMatrix) and parsed.shape == (3, 1)
    assert not _differs(parsed, expected)
    assert _differs(parse_printed(printed[:-2], paper_notation()), expected)  # no ^T: a row


def test_appendix_c_control():
    """The randomised control of the controllability appendix parses with an extended notation."""
    printed = (
        r"u(t)=\bar{u}+\frac{1}{30}\left ( u_1 \sin(10 \omega_1 t+\phi_1)"
        r"+u_2 \sin(100 \omega_2 t+\phi_2) \right )\,,"
    )
    eq = parse_printed(printed, VECTORS)
    expected = (
        UB + (U1 * sp.sin(10 * OMEGA1 * T + PHI1) + U2 * sp.sin(100 * OMEGA2 * T + PHI2)) / 30
    )
    assert eq.lhs == U and _is_zero(eq.rhs - expected)
    assert _differs(eq.rhs, expected.subs(OMEGA2, OMEGA1))


#: every formula of Sections 2, 3 and Appendix B that is an expression over symbols
PRINTED = [
    r"r\geq1",
    r"r=1",
    r"r>1",
    r"\theta=0",
    r"E=(r^2-1)/(r^2+1)",
    r"\vec{z}=[x,y,\theta]^T",
    r"\bar{\vec{z}}_0 = [ \bar{x}_0,\bar{y}_0,\bar{\theta}_0 ]^T",
    r"\bar{\vec{z}} = [ \bar{x},\bar{y},\bar{\theta} ]^T",
    r"[0,T]",
    r"\bar{u}=0",
    r"|u(t)-\bar{u}| \leqslant \varepsilon",
    r"\dot{\vec{z}} = A(t) \vec{z} + B(t) u(t),",
    r"B_1(t) = \dot{B}-AB",
    r"B_2(t) = \dot{B_1}-A B_1",
    r"\Delta = " + DELTA_LATEX + ".",
    r"\bar{\vec{z}}(t) = [\bar{x}_0 + t \cos \bar{\theta}_0, \bar{y}_0 + t \sin \bar{\theta}_0, "
    r"\bar{\theta}_0]^T",
    r"\Delta=0",
    PARTIAL_LATEX,
    r"\cos{\bar{\theta}_0}=0",
    r"\sin{\bar{\theta}_0}=0",
    r"\bar{y}_0=0",
    r"\bar{u}\neq 0",
    r"\bar{u} \neq 0",
    r"\cos{\theta_0}=0",
    r"\sin{\theta_0}=0",
    r"y_0=0",
    r"\bar{u}=20",
    r"\bar{u}+u",
    r"\vec{z}-\bar{\vec{z}}",
    r"u_{\text{min}} < 0",
    r"u_{\text{max}}>0",
    r"\vec{p}=[p_x,p_y,p_{\theta}]^T",
    r"H_0 = p_x \cos \theta + p_y \sin \theta",
    r"H_1 = p_x y + \frac{1}{2} p_{\theta} (-1 + E \cos 2 \theta)",
    r"H_1 < 0",
    r"e=\sqrt{1-1/r^2}",
    r"\vec{x}_c = x\vec{e}_x + y\vec{e}_y",
    r"\vec{\omega} = \frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\cos{2\theta} - 1\right)\vec{e}_z\,,",
    r"\vec{d} = \cos{\theta}\vec{e}_x + \sin{\theta}\vec{e}_y",
    r"\dot{\theta} = \frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\cos{2\theta} - 1\right)\,.",
    r"E = e^2/(2-e^2)",
    *(row for row, _, _ in MOTION_ROWS),
]

#: printed formulas that are not expressions over symbols: they must be refused cleanly
OUT_OF_SCOPE = [
    r"\vec{u}(x,y,t) = u(t)y\vec{e}_x\,,",  # a field of several variables
    r"\dot{\vec{z}} = \vec{f}(\vec{z},u)",  # an abstract function
    r"\vec{z}(T)=\vec{z}_1",  # evaluation at another time
    r"H = p^0 + \vec{p} \cdot \vec{f}(\vec{z},u) = H_0 + u H_1",  # an abstract function
    r"\vec{U} = \frac{1}{2e}\int\limits_{-e}^{e}\left[1 + (e^2 - \xi^2)\frac{1-e^2}{4e^2}"
    r"\nabla^2\right]\vec{u}^{\infty}(\vec{x})\intd\xi",  # differential operators
    r"\dot{\vec{d}} = \vec{\omega}\wedge\vec{d}",  # cross product
]


@pytest.mark.parametrize("printed", PRINTED)
def test_every_printed_formula_parses(printed):
    """Each printed formula of Sections 2, 3 and Appendix B parses to a SymPy object."""
    parsed = parse_printed(printed, VECTORS)
    assert isinstance(parsed, sp.Basic | sp.MatrixBase)
    assert parsed.free_symbols <= set(VECTORS.symbols.values())


@pytest.mark.parametrize("printed", OUT_OF_SCOPE)
def test_operator_formulas_are_refused_in_one_line(printed):
    """Operator formulas (integrals of fields, abstract functions) raise LatexParseError, one line."""
    with pytest.raises(LatexParseError, match=r"^latex: [^\n]*$"):
        parse_printed(printed, VECTORS)


def test_symbols_are_the_librarys_objects():
    """Parsed symbols carry the library's assumptions; a fresh assumption-free symbol differs."""
    parsed = parse_printed(r"\theta + E + \bar{\theta}_0", paper_notation())
    assert parsed.free_symbols == {TH, E, TB0}
    assert E.is_nonnegative and TH.is_real
    assert sp.Symbol("theta") not in parsed.free_symbols
    assert parse_printed(r"\theta", paper_notation()) != sp.Symbol("theta")


def test_integral_with_intd():
    r"""``\intd`` reads as the differential; the Faxén mean of 1 over [-e, e] is 1."""
    n = paper_notation()
    weight = parse_printed(r"\int\limits_{-e}^{e} (e^2 - \xi^2) \intd\xi", n)
    assert isinstance(weight, sp.Integral)
    assert _is_zero(weight.doit() - sp.Rational(4, 3) * ECC**3)
    assert not _is_zero(weight.doit() - sp.Rational(2, 3) * ECC**3)
    mean = parse_printed(r"\frac{1}{2e}\int\limits_{-e}^{e} 1 \, \mathrm{d}\xi\,.", n).doit()
    assert mean == 1
    assert parse_printed(r"\frac{1}{e}\int_{-e}^{e} 1 \intd\xi", n).doit() != 1


# --------------------------------------------------------------------------- pitfalls

PITFALLS = [
    # (latex, the intended reading, the other plausible reading)
    (r"\cos4 \bar{\theta}", sp.cos(4 * TB), sp.cos(4) * TB),
    (r"\cos 2 \bar{\theta}", sp.cos(2 * TB), sp.cos(2) * TB),
    (r"\cos \theta + u(t) y", sp.cos(TH) + U * Y, sp.cos(TH + U * Y)),
    (r"\cos \bar{\theta}_0 \left (E -1 \right )", sp.cos(TB0) * (E - 1), sp.cos(TB0 * (E - 1))),
    (r"\cos \theta \sin \theta", sp.cos(TH) * sp.sin(TH), sp.cos(TH * sp.sin(TH))),
    (r"\cos(\theta) y", sp.cos(TH) * Y, sp.cos(TH * Y)),
    (r"\cos^2 \theta", sp.cos(TH) ** 2, sp.cos(TH**2)),
    (r"\cos \theta^2", sp.cos(TH**2), sp.cos(TH) ** 2),
    (r"\cos{2\theta} - 1", sp.cos(2 * TH) - 1, sp.cos(2 * TH - 1)),
    (r"\left \{ E + 1 \right \} \left [ E - 1 \right ]", (E + 1) * (E - 1), E**2 + 1),
    (r"E\,\theta\! + \;y\quad", E * TH + Y, E + TH + Y),
    (r"u(t) y\,.", U * Y, U * T * Y),
    (r"E(1+ \cos \bar{\theta})", E * (1 + sp.cos(TB)), E),
    (r"2\bar{u} \bar{y} E^2", 2 * UB * YB * E**2, 4 * UB * YB * E),
    (r"\frac12 \theta", TH / 2, TH / 12),
    (r"e^2/(2-e^2)", ECC**2 / (2 - ECC**2), ECC**2 / 2 - ECC**2),
    (r"p_\theta + p_{\theta}", 2 * PTH, PTH + real("p") * TH),
    (r"\bar\theta_0", TB0, TB),
    (r"\left( p^0 \right)^{2}", P0**2, P0),
    (r"(x+1)^T", (X + 1) ** sp.Symbol("T", positive=True), X + 1),
    (r"[x, y, \theta]^T", sp.ImmutableMatrix([X, Y, TH]), sp.ImmutableMatrix([[X, Y, TH]])),
    (r"0.25 E", E / 4, E * sp.Float(0.2)),
]


@pytest.mark.parametrize(("latex", "intended", "other"), PITFALLS, ids=[p[0] for p in PITFALLS])
def test_pitfalls_read_the_intended_way(latex, intended, other):
    """Each pitfall of the paper's LaTeX gets the intended reading, not the other one."""
    parsed = parse_printed(latex, paper_notation())
    assert not _differs(parsed, intended)
    assert _differs(parsed, other)


def test_transpose_marker_T_is_final_time_on_scalars():
    """``^T`` transposes a matrix but is the power T (final time) on a scalar."""
    n = paper_notation()
    final_time = n.symbol("T")
    assert parse_printed("x^T", n) == X**final_time
    assert parse_printed("x^T", n) != X ** sp.Symbol("T")
    assert parse_printed(r"[x, y]^{\top}", n).shape == (2, 1)


ERRORS = [
    ("y(x)", "reads as an evaluation"),
    ("x^23", r"explicit \\cdot"),
    ("2 3", r"explicit \\cdot"),
    ("1/r y", "ambiguous"),
    ("q", "unknown symbol 'q'"),
    (r"\bar{z}", r"unknown symbol '\\bar\{z\}'"),
    ("x_1", "subscript"),
    (r"\cos^{-1} x", "ambiguous"),
    (r"\cos 2 (\theta)", "ambiguous argument"),
    (r"\cos 2 \cdot \theta", "ambiguous argument"),
    (r"\cos\theta y", "argument of \\\\cos ends is ambiguous"),
    (r"\sin \pi t", "argument of \\\\sin ends is ambiguous"),
    (r"x \in y", "needs an interval"),
    (r"\{ H_1, H_0, x \}", "two entries"),
    (r"\nabla x", "unsupported command"),
    ("(x", r"expected '\)'"),
    ("x # y", "unexpected character '#'"),
    ("[x, y] + 1", "incompatible operands"),
    (r"\frac{1}{0}", "division by zero"),
    (r"\,.", "empty"),
    (r"\begin{cases} x \end{cases}", "expected '&'"),
    (r"\begin{tabular} x \end{tabular}", "unsupported environment"),
    (r"\begin{matrix} x & y \\ 1 \end{matrix}", "equal length"),
    (r"\theta^{\top}", "transpose of a scalar"),
    (r"\int x", "differential"),
    (r"x \cdot -y", "unexpected '-'"),
    (r"\cos", "needs an argument"),
    ("0^{-1}", "infinite or undefined"),
]


@pytest.mark.parametrize(("latex", "match"), ERRORS, ids=[e[0] for e in ERRORS])
def test_bad_or_ambiguous_latex_is_refused(latex, match):
    """Malformed or ambiguous LaTeX raises a one-line LatexParseError naming the problem."""
    with pytest.raises(LatexParseError, match=match) as info:
        parse_printed(latex, paper_notation())
    assert "\n" not in str(info.value) and str(info.value).startswith("latex: ")
    assert isinstance(info.value, KalmanError)


def test_non_string_input_is_refused():
    """A non-string formula raises LatexParseError naming the argument."""
    with pytest.raises(LatexParseError, match="latex: must be a string"):
        parse_printed(3, paper_notation())


# --------------------------------------------------------------------------- notation


@pytest.mark.parametrize(
    ("symbols", "match"),
    [
        ({"p_x": real("a"), "p_{x}": real("b")}, "are one token"),
        ({"x+y": real("a")}, "must be one symbol"),
        ({r"\cos": real("a")}, "must be one symbol"),
        ({"{x}": real("a")}, "one symbol with balanced braces"),
        ({"x": 1}, "must be a sympy Symbol"),
        ({"": real("a")}, "non-empty"),
        ({r"\,": real("a")}, "non-empty"),
        ({"x_": real("a")}, "script without an argument"),
    ],
)
def test_malformed_notation_is_refused(symbols, match):
    """Bad keys or values raise NotationError naming the key and the rule."""
    with pytest.raises(NotationError, match=match):
        Notation(symbols)


def test_notation_lookups():
    """Keys match in any spelling; the first key listed for a symbol is the printed one."""
    n = paper_notation()
    assert n.symbol(r"p_\theta") == PTH and n.symbol(r"\bar\theta_0") == TB0
    with pytest.raises(NotationError, match="not in the notation"):
        n.symbol("q")
    with pytest.raises(NotationError, match="not in the notation"):
        n.token(sp.Symbol("theta"))
    s = real("s")
    twice = Notation({"a": s, "b": s})
    assert twice.token(s) == "a" and Notation({"b": s, "a": s}).token(s) == "b"
    assert parse_printed("a + b", twice) == 2 * s
    assert Notation({"a": s}) == Notation({"a": s}) and hash(Notation({"a": s})) == hash(
        Notation({"a": s})
    )
    assert Notation({"a": s}) != Notation({"a": real("r")})
    with pytest.raises(NotationError, match="must be a mapping"):
        Notation([("a", s)])
    with pytest.raises(NotationError, match="must be a Notation"):
        parse_printed("x", {"x": X})


# --------------------------------------------------------------------------- export


def test_to_latex_examples_round_trip():
    """Typical derived expressions, relations and matrices round-trip through both parsers."""
    cases = [
        DELTA,
        sp.expand(DELTA),
        PARTIAL,
        sp.Eq(H1, PX * Y + PTH * (E * sp.cos(2 * TH) - 1) / 2),
        SYSTEM.field,
        sp.ImmutableMatrix([[1, E], [Y, 0]]),
        sp.sqrt(1 - 1 / R**2),
        ECC * sp.exp(TH) + sp.E,
        P0**2 * TB0**3 / (1 + E) ** 3,
        sp.pi * TH / 4 + sp.cos(TB0) ** sp.Rational(3, 2),
        sp.Integer(0),
    ]
    for expr in cases:
        result = round_trip(expr, paper_notation())
        assert isinstance(result, RoundTrip)
        assert result.via_kalman and result.via_sympy and result.ok, result.latex


def test_round_trip_rejects_foreign_symbols():
    """A symbol with other assumptions, or outside the notation, does not round-trip."""
    assert round_trips(TH * E, paper_notation())
    assert not round_trips(sp.Symbol("theta") * E, paper_notation())
    assert not round_trips(sp.Symbol("q") * E, paper_notation())


def test_export_is_parsed_identically_by_sympy():
    """parse_with_sympy and parse_printed agree on exported LaTeX, matrices included."""
    n = paper_notation()
    for expr in (SYSTEM.field, DELTA, sp.Eq(E, (R**2 - 1) / (R**2 + 1))):
        latex = to_latex(expr, n)
        assert parse_with_sympy(latex, n) == parse_printed(latex, n)
    assert _differs(parse_with_sympy(to_latex(DELTA, n), n), DELTA.subs(E, 1 - E))


def test_sympy_parser_is_ambiguous_on_the_papers_forms():
    r"""SymPy's own parser refuses the paper's ``\cos \theta + u y`` (why parse_printed exists)."""
    with pytest.raises(LatexParseError, match="several readings"):
        parse_with_sympy(r"\cos \theta + u y", paper_notation())
    with pytest.raises(LatexParseError, match="unknown symbol 'q'"):
        parse_with_sympy("q", paper_notation())
    assert parse_printed(r"\cos \theta + u y", paper_notation()) == sp.cos(TH) + U * Y


def test_matrix_export_format():
    """Matrices export as \\left[\\begin{matrix}...\\end{matrix}\\right] and parse back."""
    latex = to_latex(SYSTEM.field, paper_notation())
    assert latex.startswith(r"\left[\begin{matrix}") and latex.endswith(r"\end{matrix}\right]")
    assert parse_printed(latex, paper_notation()) == SYSTEM.field
    assert _differs(parse_printed(latex.replace(r"\sin", r"\cos"), paper_notation()), SYSTEM.field)


def test_exp_and_eccentricity_are_kept_apart():
    """exp prints as \\exp, so the eccentricity e is never mistaken for Euler's number."""
    latex = to_latex(ECC * sp.exp(TH) + sp.E, paper_notation())
    assert r"\exp" in latex and "e^" not in latex
    assert parse_printed(latex, paper_notation()) == ECC * sp.exp(TH) + sp.E
    assert parse_printed(
        r"e \cdot {\exp{\left(\theta \right)}}", paper_notation()
    ) != sp.E * sp.exp(TH)


def test_to_latex_uses_notation_tokens():
    """Symbols print as the notation's tokens, e.g. \\bar{\\theta}_0 and p^0."""
    latex = to_latex(TB0**2 + P0, paper_notation())
    assert r"\bar{\theta}_0" in latex and "p^0" in latex
    assert "theta_bar" not in latex


def test_to_latex_is_deterministic():
    """The same expression prints identically however built; a different one does not."""
    a = to_latex(sp.expand(DELTA), paper_notation())
    b = to_latex(sp.expand(DELTA.subs(UB, UB)), paper_notation())
    c = to_latex(sp.Add(*reversed(sp.expand(DELTA).args)), paper_notation())
    assert a == b == c
    assert to_latex(sp.expand(DELTA) + Y, paper_notation()) != a


def test_to_latex_independent_of_hash_seed():
    """Two interpreters with different hash seeds print the same LaTeX."""
    code = (
        "import sympy as sp\n"
        "from kalman.checks.notation import paper_notation\nfrom kalman.latex.parser import parse_printed\nfrom kalman.latex.printer import to_latex\n"
        "n = paper_notation()\n"
        f"d = parse_printed({DELTA_LATEX!r}, n)\n"
        "print(to_latex(sp.expand(d), n))\n"
    )
    outputs = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        run = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
        )
        outputs.append(run.stdout)
    assert outputs[0] == outputs[1] == to_latex(sp.expand(DELTA), paper_notation()) + "\n"


def test_latex_display():
    """latex_display wraps the export in $$ for notebooks."""
    shown = latex_display(SYSTEM.field[2], paper_notation())
    assert shown == "$$" + to_latex(SYSTEM.field[2], paper_notation()) + "$$"
    assert shown != "$$" + to_latex(SYSTEM.field[1], paper_notation()) + "$$"


def test_to_latex_refuses_non_expressions():
    """Objects SymPy cannot represent raise LatexParseError naming the argument."""
    with pytest.raises(LatexParseError, match="expr: cannot print object"):
        to_latex(object(), paper_notation())


# --------------------------------------------------------------------------- hypothesis

coefficients = st.builds(
    sp.Rational, st.integers(-9, 9).filter(lambda k: k != 0), st.integers(1, 6)
)
trig_factors = st.one_of(
    st.just(sp.Integer(1)),
    st.builds(
        lambda f, k, p: f(k * TH) ** p,
        st.sampled_from([sp.cos, sp.sin]),
        st.integers(1, 4),
        st.integers(1, 3),
    ),
)
monomials = st.builds(
    lambda c, a, b, d, trig: c * Y**a * E**b * U**d * trig,
    coefficients,
    st.integers(0, 2),
    st.integers(0, 3),
    st.integers(0, 2),
    trig_factors,
)
trig_polynomials = st.lists(monomials, min_size=1, max_size=4).map(lambda ms: sp.Add(*ms))
polynomials_in_E = st.lists(st.integers(-5, 5), min_size=1, max_size=4).map(
    lambda cs: sp.Add(*(c * E**i for i, c in enumerate(cs)))
)
rationals_in_E = st.tuples(polynomials_in_E, polynomials_in_E.filter(lambda p: p != 0)).map(
    lambda pq: pq[0] / pq[1]
)
expressions = st.one_of(
    trig_polynomials,
    rationals_in_E,
    st.builds(operator.mul, trig_polynomials, rationals_in_E),
    st.builds(operator.add, trig_polynomials, rationals_in_E),
    trig_polynomials.map(lambda p: p.subs({TH: TB0, U: UB, Y: P0})),
)
matrices = st.tuples(st.integers(1, 3), st.integers(1, 3)).flatmap(
    lambda shape: st.lists(
        expressions, min_size=shape[0] * shape[1], max_size=shape[0] * shape[1]
    ).map(lambda entries: sp.ImmutableMatrix(shape[0], shape[1], entries))
)


@settings(max_examples=12, deadline=None, derandomize=True)
@given(expressions)
def test_random_expressions_round_trip(expr):
    """Random trig polynomials and rational functions of E round-trip through both parsers."""
    result = round_trip(expr, paper_notation())
    assert result.ok, result.latex
    parsed = parse_printed(result.latex, paper_notation())
    assert _differs(parsed, expr + Y * E / 1000)  # a slightly wrong expression is told apart
    if " + " in result.latex:
        flipped = parse_printed(result.latex.replace(" + ", " - ", 1), paper_notation())
        assert _differs(flipped, expr)


@settings(max_examples=4, deadline=None, derandomize=True)
@given(matrices)
def test_random_matrices_round_trip(matrix):
    """Random matrices of such expressions round-trip as \\begin{matrix} through both parsers."""
    result = round_trip(matrix, paper_notation())
    assert result.ok, result.latex
    wrong = matrix.T if matrix.shape[0] != matrix.shape[1] else matrix + sp.eye(matrix.shape[0])
    assert _differs(parse_printed(result.latex, paper_notation()), wrong)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, derandomize=True)
@given(st.one_of(expressions, matrices))
def test_many_random_round_trips(expr):
    """A longer run of the round-trip property (CI)."""
    assert round_trips(expr, paper_notation())
