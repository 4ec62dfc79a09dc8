"""Small-time local controllability at an equilibrium: proved, refuted or inconclusive.

Every system here has an answer known independently of the code (stated in its
docstring), and the test checks that the verdict is that answer, or inconclusive
where the implemented theorems do not reach it, never the opposite.
"""

from __future__ import annotations

from fractions import Fraction

import pytest
import sympy as sp

from kalman import ControlSystem
from kalman.analysis.stlc import STLCVerdict, stlc
from kalman.errors import ModelError, NotControlAffineError
from kalman.systems.system import TIME

x, y, z, v, th, u, w = sp.symbols("x y z v theta u w", real=True)
x1, x2, x3, x4 = sp.symbols("x1 x2 x3 x4", real=True)


def system(name, equations, controls):
    return ControlSystem.from_equations(name, equations, controls)


def test_linear_controllable_is_stlc_by_kalman():
    """The double integrator: its linearisation is controllable, so it is STLC (Kalman)."""
    result = stlc(system("double_integrator", {x: v, v: u}, [u]))
    assert result.verdict == STLCVerdict.STLC and result.kalman_rank == 2
    assert result.method.startswith("linearisation")
    assert [b.label for b in result.brackets] == ["f1", "[f0, f1]"]


def test_pendulum_at_its_lower_equilibrium_is_stlc_by_kalman():
    """A nonlinear drift with a controllable linearisation (x' = y, y' = -sin x + u)."""
    result = stlc(system("pendulum", {x: y, y: -sp.sin(x) + u}, [u]))
    assert result.verdict == STLCVerdict.STLC and result.method.startswith("linearisation")


@pytest.mark.parametrize(
    "name, equations",
    [
        ("brockett", {x: u, y: w, z: x * w - y * u}),
        ("unicycle", {x: u * sp.cos(th), y: u * sp.sin(th), th: w}),
    ],
)
def test_driftless_systems_are_stlc_though_their_linearisation_is_not_controllable(name, equations):
    """Brockett's integrator and the unicycle: Kalman rank 2 of 3, STLC by Chow's theorem."""
    result = stlc(system(name, equations, [u, w]))
    assert result.kalman_rank == 2
    assert result.verdict == STLCVerdict.STLC
    assert result.method.startswith("Chow-Rashevskii")
    assert result.accessibility_index == 2 and len(result.brackets) == 3
    assert "[f1, f2]" in [b.label for b in result.brackets]


def test_square_drift_is_accessible_but_not_stlc():
    """x' = u, y' = x^2: accessible (rank 2 at length 3), y never decreases: not STLC.

    Both obstructions are computed: the monotone coordinate y, and Sussmann's
    necessary condition ([f1, [f1, f0]](0) = (0, 2) outside S^1 = span(e1)).
    """
    result = stlc(system("square", {x: u, y: x**2}, [u]))
    assert result.accessibility_index == 3
    assert result.verdict == STLCVerdict.NOT_STLC
    assert result.covector == (0, 1)
    tests = {t.name: t.outcome for t in result.tests}
    assert tests["LARC"] == "holds"
    assert tests["Sussmann necessary"] == "fails" and tests["monotone coordinate"] == "holds"
    assert "y never decreases" in result.reason and "not in S^1(z0)" in result.reason


def test_necessary_condition_alone_refutes_stlc():
    """Without a monotone axis, Sussmann's necessary condition decides.

    x' = u, y' = x^2 - y^3 has no sign-definite rate, but [f1, [f1, f0]](0) =
    (0, 2) is outside S^1 = span(e1): not STLC (Sussmann 1983).
    """
    result = stlc(system("square_cubic", {x: u, y: x**2 - y**3}, [u]))
    assert result.verdict == STLCVerdict.NOT_STLC
    assert result.method.startswith("Sussmann's necessary condition")
    assert [b.label for b in result.brackets] == ["[[f0, f1], f1]"]
    assert result.covector == (0, 1)


@pytest.mark.parametrize(
    "name, equations, n",
    [
        ("cubic", {x: u, y: x**3}, 2),
        ("cubic_chain", {x1: u, x2: x1, x3: x1**3}, 3),
    ],
)
def test_cubic_drift_is_stlc_by_sussmann_though_linearisation_fails(name, equations, n):
    """x' = u, y' = x^3 (and with a chain): STLC, which the linearisation cannot show.

    The answer is elementary: x = int u takes either sign, so int x^3 does; by
    Sussmann's condition with theta = 1 the good bracket [[[f0, f1], f1], f1]
    (degree 4) spans the missing direction and the only bad bracket of lower
    degree, [[f0, f1], f1], vanishes at 0.
    """
    result = stlc(system(name, equations, [u]))
    assert result.kalman_rank == n - 1
    assert result.verdict == STLCVerdict.STLC
    assert result.theta == 1 and result.accessibility_index == 4
    assert "[[[f0, f1], f1], f1]" in [b.label for b in result.brackets]


def test_a_weight_below_one_or_hermes_proves_what_theta_one_cannot():
    """x1' = u, x2' = x1, x3' = x2 + x1^2, x4' = x1^3: S(1) fails, S(3/4) holds.

    The bad bracket [[f0, f1], f1] (degree 3) points along x3, which the good
    bracket [f0, [f0, f1]] reaches at degree 3, not lower; with theta = 3/4 its
    degree 5/2 is below the bad one's 11/4.  The Lie algebra is nilpotent, so
    Hermes' condition is decided too, and holds.
    """
    result = stlc(system("chain", {x1: u, x2: x1, x3: x2 + x1**2, x4: x1**3}, [u]))
    outcomes = {t.name: t.outcome for t in result.tests}
    assert outcomes["Sussmann S(1)"] == "fails"
    assert result.verdict == STLCVerdict.STLC and result.theta == Fraction(3, 4)
    assert outcomes["Hermes"] == "holds" and result.nilpotent is not None


def test_several_inputs_with_drift():
    """x' = u, y' = w, z' = x y is STLC (the good bracket [f2, [f1, f0]] spans z)."""
    result = stlc(system("product", {x: u, y: w, z: x * y}, [u, w]))
    assert result.verdict == STLCVerdict.STLC and result.theta == 1


def test_sum_of_squares_with_two_inputs_is_not_stlc():
    """x' = u, y' = w, z' = x^2 + y^2: z never decreases."""
    result = stlc(system("bowl", {x: u, y: w, z: x**2 + y**2}, [u, w]))
    assert result.verdict == STLCVerdict.NOT_STLC and result.covector == (0, 0, 1)


@pytest.mark.parametrize(
    "name, equations, controls",
    [
        # believed not STLC (Stefani's higher-order necessary condition, not implemented)
        ("quartic", {x1: u, x2: x1, x3: x1**4 + x2**5}, [u]),
        # STLC (z' = x^2 - y^2 takes both signs), but only bad brackets reach z
        ("saddle", {x: u, y: w, z: x**2 - y**2}, [u, w]),
    ],
)
def test_inconclusive_where_the_theorems_do_not_reach(name, equations, controls):
    """Neither a sufficient condition nor an obstruction: inconclusive, with the reasons."""
    result = stlc(system(name, equations, controls))
    assert result.verdict == STLCVerdict.INCONCLUSIVE
    assert result.accessibility_index is not None
    assert "no sufficient condition holds" in result.reason
    assert "Sussmann S(1)" in result.reason


def test_a_conserved_coordinate_is_an_obstruction():
    """x' = u, y' = 0: y is conserved, the Lie algebra (nilpotent) has rank 1."""
    result = stlc(system("frozen", {x: u, y: sp.Integer(0)}, [u]))
    assert result.verdict == STLCVerdict.NOT_STLC
    assert "conserved" in result.reason and "orbit" in result.reason


def test_the_depth_is_capped_and_said():
    """With max_depth 3 the cubic system is inconclusive: its proof needs length 4."""
    result = stlc(system("cubic", {x: u, y: x**3}, [u]), max_depth=3)
    assert result.verdict == STLCVerdict.INCONCLUSIVE and result.depth == 3
    assert "up to length 3" in result.reason


def test_another_equilibrium_and_parameters():
    """The pendulum x' = y, y' = -a sin x + u at (pi, 0), a = 2: linearisation decides."""
    a = sp.Symbol("a", positive=True)
    pendulum = ControlSystem("pendulum", (x, y), (u,), (a,), sp.Matrix([y, -a * sp.sin(x) + u]))
    result = stlc(pendulum, {"x": sp.pi}, {"a": 2})
    assert result.verdict == STLCVerdict.STLC and result.point == {"x": sp.pi, "y": 0}


@pytest.mark.parametrize(
    "build, kwargs, message",
    [
        (lambda: system("zermelo", {x: sp.cos(th), y: sp.sin(th) + x, th: u}, [u]), {},
         "not an equilibrium"),
        (lambda: system("abs", {x: u, y: sp.Abs(x)}, [u]), {}, "not analytic"),
        (lambda: system("timed", {x: u, y: TIME * x}, [u]), {}, "depends on the time"),
        (lambda: system("square", {x: u, y: x**2}, [u]), {"point": {"q": 1}}, "not states"),
        (lambda: system("square", {x: u, y: x**2}, [u]), {"max_depth": 0}, "max_depth"),
        (lambda: system("square", {x: u, y: x**2}, [u]), {"thetas": [2]}, "thetas"),
    ],
)  # fmt: skip
def test_refusals_are_one_line(build, kwargs, message):
    """Outside the theorems' hypotheses: a one-line ModelError, never a verdict."""
    with pytest.raises(ModelError, match=message) as info:
        stlc(build(), **kwargs)
    assert "\n" not in str(info.value)


def test_a_control_that_is_not_affine_is_refused():
    with pytest.raises(NotControlAffineError):
        stlc(system("quadratic_control", {x: u**2, y: x}, [u]))
