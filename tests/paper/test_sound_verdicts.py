"""Checks decide every relation they are given; zero sets beyond trigonometric polynomials (issue 15)."""

from __future__ import annotations

import mpmath
import pytest
import sympy as sp

from kalman.analysis.zero_set_witness import separating_point
from kalman.checks.notation import NOTATION
from kalman.claims.parameter_sets import decide_for_every_value, value_set
from kalman.claims.registry import Outcome, Verdict, load_registry, registered_check

REGISTRY = load_registry()


def _run(claim_id: str, index: int, text: str) -> Outcome:
    claim = REGISTRY.get(claim_id)
    printed = list(claim.printed_latex)
    printed[index] = text
    return registered_check(claim.check)(claim, tuple(printed))


def test_a_sphere_inequality_is_refuted_with_a_value_of_its_set():
    """'r != 1' is the set of all other aspect ratios; r = 2 there makes the motion depend on theta."""
    outcome = _run("sphere-orientation-independent", 0, r"r\neq1")
    assert outcome.verdict == Verdict.REFUTED
    assert outcome.witness.point["r"] == "2" and "exact" in outcome.reason


def test_a_rotation_rate_inequality_is_refuted_at_a_witness_evaluated_at_40_digits():
    """'r > 5.49' holds values (6.49) where the rate is far from three per second."""
    outcome = _run("leishmania-rotation-rate", 0, r"r>5.49")
    assert outcome.verdict == Verdict.REFUTED
    assert outcome.witness.point["r"] == "649/100" and "40 digits" in outcome.reason


def test_a_shear_rate_not_equal_to_the_printed_one_is_refuted():
    """'u != 100 /s' holds u = 0, where the cell does not turn."""
    outcome = _run("leishmania-rotation-rate", 1, r"u\neq\SI{100}{\per\second}")
    assert outcome.verdict == Verdict.REFUTED and outcome.witness.point["u"] == "0"


def test_a_relation_between_different_units_describes_no_value():
    """'1 = 100 /s' is satisfied by no shear rate: refuted, with the reason."""
    outcome = _run("leishmania-rotation-rate", 1, r"1=\SI{100}{\per\second}")
    assert outcome.verdict == Verdict.REFUTED and "different units" in outcome.reason


def test_the_printed_point_values_keep_their_verdict():
    """The registered 'r \\approx 5.49', 'u = 100 /s' and 'r = 1' are still confirmed."""
    claim = REGISTRY.get("leishmania-rotation-rate")
    assert registered_check(claim.check)(claim, claim.printed_latex).verdict == Verdict.CONFIRMED
    assert _run("sphere-orientation-independent", 0, "r=1").verdict == Verdict.CONFIRMED


def test_values_that_all_hold_on_an_infinite_set_are_no_proof():
    """Without a proof on the set, a property holding at every value tried is inconclusive."""
    x = sp.Symbol("x", real=True)
    read = value_set(sp.Gt(x, 3), x)
    outcome = decide_for_every_value(read, lambda v: Outcome(Verdict.CONFIRMED, "exact", "holds"))
    assert outcome.verdict == Verdict.INCONCLUSIVE and "not proved" in outcome.reason


def test_a_failing_value_of_an_infinite_set_refutes():
    """The first tried value of the set where the property fails is the witness."""
    x = sp.Symbol("x", real=True)
    read = value_set(sp.Gt(x, 3), x)

    def below_ten(v):
        return Outcome(Verdict.CONFIRMED if v < 10 else Verdict.REFUTED, "exact", f"x = {v}")

    outcome = decide_for_every_value(read, below_ten)
    assert outcome.verdict == Verdict.REFUTED and sp.Rational(outcome.witness.point["x"]) >= 10


def test_a_zero_set_of_a_non_trigonometric_polynomial_is_refuted_with_a_proved_zero():
    """cos(theta^2) = 0 for cos(theta) = 0: the witness interval holds a zero of cos(theta^2)."""
    outcome = _run(
        "partial-controllability-exceptions", 0, r"\cos{\bar{\theta}_0 \bar{\theta}_0}=0"
    )
    assert outcome.verdict == Verdict.REFUTED and "interval arithmetic" in outcome.method
    lo, hi = (sp.sympify(v) for v in outcome.witness.point["theta_bar_0"][4:-1].split(", "))
    assert mpmath.cos(float(lo) ** 2) * mpmath.cos(float(hi) ** 2) < 0


def test_an_unequal_relation_in_a_zero_set_is_refuted():
    """'cos theta_bar_0 != 0' describes nearly every orientation: refuted at an exact point."""
    outcome = _run("partial-controllability-exceptions", 0, r"\cos{\bar{\theta}_0}\neq0")
    assert outcome.verdict == Verdict.REFUTED


def test_separating_point_finds_a_difference_and_none_where_the_sets_agree():
    """A sign change separates cos(t^2) = 0 from cos t = 0; 2 cos t = 0 and cos t = 0 agree."""
    t = sp.Symbol("t", real=True)
    ranges = {t: (sp.S.Zero, 2 * sp.pi)}
    found = separating_point(sp.Eq(sp.cos(t**2), 0), sp.Eq(sp.cos(t), 0), [t], ranges)
    assert found is not None and found.in_first
    assert separating_point(sp.Eq(2 * sp.cos(t), 0), sp.Eq(sp.cos(t), 0), [t], ranges) is None


def test_a_chain_with_an_unequal_link_is_decided():
    """'d2H1/dt2 != 0 = ...' is refuted: on a singular arc d2H1/dt2 = 0."""
    text = r"\ddot{H_1} \neq 0 = \{ \{ H_1, H_0 \}, H_0 \} + u \{ \{ H_1, H_0 \}, H_1 \}"
    assert _run("singular-control-zero", 0, text).verdict == Verdict.REFUTED


def test_a_chain_without_the_second_derivative_is_refuted():
    """A bracket expression equal to d2H1/dt2 is not the chain that names d2H1/dt2."""
    text = r"\{ \{ H_1, H_0 \}, H_0 \} + u \{ \{ H_1, H_0 \}, H_1 \} = 0"
    assert _run("singular-control-zero", 0, text).verdict == Verdict.REFUTED


def test_an_unequal_hamiltonian_part_is_refuted_not_refused():
    """'H_0 != p_x cos theta + p_y sin theta' denies the model's own H0."""
    text = r"H_0 \neq p_x \cos \theta + p_y \sin \theta"
    assert _run("hamiltonian-split", 0, text).verdict == Verdict.REFUTED


def test_an_unequal_sde_that_the_model_follows_is_refuted():
    """'d theta_t != (model drift) dt + sqrt(D) dW_t' denies the model's own equation."""
    text = REGISTRY.get("ito-stratonovich").printed_latex[0].replace("=", r"\neq", 1)
    assert _run("ito-stratonovich", 0, text).verdict == Verdict.REFUTED


@pytest.mark.parametrize("text", [r"\bar{u} \bar{u}\neq 0", r"\bar{u}>0"])
def test_hypotheses_inside_nonzero_shear_are_confirmed_by_the_proof(text):
    """Sets of shears that exclude 0 are covered by the proof that Delta has no zero."""
    assert _run("full-controllability-nonzero-shear", 0, text).verdict == Verdict.CONFIRMED


def test_a_hypothesis_that_allows_rest_is_refuted():
    """'1 != 0' read as a relation on u_bar allows u_bar = 0, where Delta vanishes."""
    outcome = _run("full-controllability-nonzero-shear", 0, r"1\neq 0")
    assert outcome.verdict == Verdict.REFUTED and outcome.witness.point["u_bar"] == "0"


def test_siunitx_quantities_print_as_the_reader_reads_them():
    """to_latex of 100/s is siunitx and parses back to the same quantity."""
    from sympy.physics.units import meter, second

    from kalman.latex.parser import parse_printed
    from kalman.latex.printer import to_latex

    u = NOTATION.symbol("u")
    text = to_latex(sp.Eq(u, 100 / second, evaluate=False), NOTATION)
    assert text == r"u = \SI{100}{\per\second}"
    assert parse_printed(text, NOTATION) == sp.Eq(u, 100 / second, evaluate=False)
    assert (
        parse_printed(to_latex(3 * meter / second**2, NOTATION), NOTATION) == 3 * meter / second**2
    )


def test_the_command_line_takes_an_inequality_for_an_approximate_value(capsys):
    """'kalman check --printed' accepts 'r > 5.49' where 'r \\approx 5.49' is registered."""
    from kalman.cli.main import main

    argv = ["check", "leishmania-rotation-rate", "--printed", "r > 5.49", "--printed"]
    assert main([*argv, r"u = \SI{100}{\per\second}"]) == 0
    assert "refuted" in capsys.readouterr().out


def test_a_sign_change_across_a_pole_is_no_zero():
    """1/cos t changes sign at pi/2 without vanishing: no witness that its zero set is not empty."""
    t = sp.Symbol("t", real=True)
    ranges = {t: (sp.S.Zero, 2 * sp.pi)}
    assert separating_point(sp.Eq(1 / sp.cos(t), 0), sp.Eq(t, 10), [t], ranges) is None


def test_a_chain_read_right_to_left_is_decided_whole():
    """'X = 0 = d2H1/dt2' with a wrong X is refuted (the sorted conjunction once hid X)."""
    wrong = r"\{ \{ H_1, H_0 \}, H_0 \} + 7 u \{ \{ H_1, H_0 \}, H_1 \} = 0 = \ddot{H_1}"
    right = wrong.replace("7 u", "u")
    assert _run("singular-control-zero", 0, wrong).verdict == Verdict.REFUTED
    assert _run("singular-control-zero", 0, right).verdict == Verdict.CONFIRMED


@pytest.mark.parametrize(
    ("claim_id", "index", "text"),
    [
        ("hamiltonian-split", 0, r"p_x \cos \theta + p_y \sin \theta = H_0"),
        ("kalman-criterion", 0, r"\dot{B}-AB = B_1(t)"),
        ("ito-stratonovich", 0, None),
        ("command-law", 0, None),
    ],
)
def test_a_statement_with_its_sides_exchanged_keeps_its_verdict(claim_id, index, text):
    """'value = name' reads as 'name = value' in every check that names a quantity."""
    claim = REGISTRY.get(claim_id)
    if text is None:
        lhs, rhs = claim.printed_latex[index].split("=", 1)
        text = f"{rhs} = {lhs}"
    before = registered_check(claim.check)(claim, claim.printed_latex).verdict
    assert _run(claim_id, index, text).verdict == before
