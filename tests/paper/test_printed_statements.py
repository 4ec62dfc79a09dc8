r"""What a symbolic claim decides when a reader gives it a formula (issue 23).

The paper's displays are accepted as printed (``\Delta = ...``); a left-hand side naming
another quantity, a statement that says nothing about the claim's quantity (``0=0``,
``E=E``) and a formula undefined at the claim's point (0/0 at ``\bar{u} = 0``) are
refused in one line with exit status 2, never confirmed; the paper's dots, subscripts and
units are read; the command law and the Hamiltonian split are decided by what they mean;
a refutation shows the derived formula in the paper's notation.
"""

from __future__ import annotations

import pytest

from kalman.claims.registry import Verdict, load_registry
from kalman.claims.report import run_one
from kalman.cli.main import main

REGISTRY = load_registry()
DISPLAY = (
    r"\Delta = \frac{1}{32} \bar{u} \left ( E \cos 2 \bar{\theta} -1 \right )  \left [ 2\bar{u}"
    r" \bar{y} E^2 \left ( \cos4 \bar{\theta} + 4\cos \bar{\theta}-1 \right ) + (E-1) \left \{4"
    r" + 2\cos\bar{\theta}+ E(1+ \cos \bar{\theta})\right \} \right ]."
)
LAW = (
    r"u(t) = \left \{ \begin{array}{l l} %s & \text{if } %s, \\ %s & \text{if } %s, \\"
    r" %s & \text{if } %s. \end{array} \right."
)
H_1 = r"H_1 = p_x y + \frac{1}{2} p_{\theta} (-1 + E \cos 2 \theta)"
SHAPE = (r"E = e^2/(2-e^2)", r"e=\sqrt{1-1/r^2}")


def _run(claim_id: str, *printed: str):
    return run_one(REGISTRY.get(claim_id), printed).outcome


def _cli(capsys, claim_id: str, *printed: str) -> tuple[int, str, str]:
    argv = ["check", claim_id]
    for text in printed:
        argv += ["--printed", text]
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _refused(capsys, claim_id: str, *printed: str) -> str:
    """The one-line error of a refused ``--printed`` (exit status 2, nothing decided)."""
    status, out, err = _cli(capsys, claim_id, *printed)
    assert status == 2 and out == "" and err.count("\n") == 1 and "Traceback" not in err
    return err


# -- the paper's displays, and left-hand sides that name another quantity


def test_the_determinants_display_is_decided_as_the_bare_formula():
    """``\\Delta = ...`` as displayed, and ``... = \\Delta``, give the registered verdict and reason."""
    claim = REGISTRY.get("kalman-det-full")
    registered = run_one(claim, claim.printed_latex).outcome
    for text in (DISPLAY, DISPLAY.removeprefix(r"\Delta =").rstrip(".") + r" = \Delta"):
        outcome = run_one(claim, (text,)).outcome
        assert (outcome.verdict, outcome.reason) == (registered.verdict, registered.reason)


@pytest.mark.parametrize(
    ("text", "shown"), [("x=1", "left-hand side x"), (DISPLAY.replace(r"\Delta", "E", 1), "side E")]
)
def test_another_left_hand_side_is_refused_naming_the_quantity(capsys, text, shown):
    """``x = 1`` or ``E = <the display>`` for the determinant: exit 2, naming ``\\Delta``."""
    err = _refused(capsys, "kalman-det-full", text)
    assert r"is a value of \Delta" in err and shown in err


def test_a_value_holding_its_own_quantity_is_refused(capsys):
    """``\\Delta = \\Delta`` gives no value of ``\\Delta``."""
    assert r"must not hold \Delta itself" in _refused(capsys, "kalman-det-full", r"\Delta=\Delta")


# -- statements that say nothing


@pytest.mark.parametrize("text", ["0=0", "E = E", r"\Delta = \Delta", r"\Delta - \Delta = 0"])
def test_a_statement_free_of_delta_is_refused_at_rest(capsys, text):
    """At rest, statements whose truth does not depend on Delta are refused, never confirmed."""
    err = _refused(capsys, "kalman-det-zero-at-rest", text)
    assert r"says nothing about \Delta" in err


def test_shape_parameter_refuses_e_equals_e(capsys):
    """``E=E`` for the shape parameter is refused; ``E^2 = ...`` is still decided (refuted)."""
    assert "says nothing about E" in _refused(capsys, "shape-parameter", "E=E", *SHAPE)
    assert _run("shape-parameter", "E^2 = (r^2-1)/(r^2+1)", *SHAPE).verdict == Verdict.REFUTED


def test_brackets_that_vanish_by_antisymmetry_say_nothing(capsys):
    """``0 = 0`` and ``{{H1, H1}, H0} = 0`` state nothing about H_0, H_1."""
    for text in ("0=0", r"\{ \{ H_1, H_1 \}, H_0 \} = 0"):
        assert "says nothing about H_1 or H_0" in _refused(capsys, "singular-arc-brackets", text)


def test_a_refused_statement_is_inconclusive_through_the_api():
    """Called directly (no command line), the refusal is an inconclusive verdict with its reason."""
    outcome = _run("kalman-det-zero-at-rest", "E=E")
    assert outcome.verdict == Verdict.INCONCLUSIVE and "says nothing about" in outcome.reason


# -- undefined at the claim's point


def test_zero_over_zero_at_rest_is_refused(capsys):
    """``\\bar{u}/\\bar{u} - 1`` is 0/0 at the claim's point: refused, never 'confirmed exactly'."""
    text = r"\Delta = \frac{\bar{u}}{\bar{u}} - 1"
    err = _refused(capsys, "kalman-det-zero-at-rest", text)
    assert r"undefined at \bar{u}=0" in err and r"divisor \bar{u}" in err
    assert _run("kalman-det-zero-at-rest", text).verdict == Verdict.INCONCLUSIVE


def test_a_divisor_vanishing_elsewhere_is_read():
    """A divisor that vanishes only away from the point leaves the formula defined there."""
    text = r"\Delta = \frac{\bar{u}}{\bar{u} + 1}"
    assert _run("kalman-det-zero-at-rest", text).verdict == Verdict.CONFIRMED


def test_the_statement_is_read_at_the_claims_point():
    """At rest ``\\Delta = \\bar{u}`` states Delta = 0 (true); ``\\Delta = 1`` is refuted."""
    assert _run("kalman-det-zero-at-rest", r"\Delta = \bar{u}").verdict == Verdict.CONFIRMED
    refuted = _run("kalman-det-zero-at-rest", r"\Delta = 1")
    assert refuted.verdict == Verdict.REFUTED and refuted.reason.endswith(r"derived: \Delta = 0")


# -- the paper's dots, subscripts and units


def test_a_first_derivative_of_h1_is_read_and_refuted():
    """``\\dot{H_1} = 0 = ...`` is read (dH1/dt = {H1, H0}) and refuted, showing dH1/dt."""
    text = r"\dot{H_1} = 0 = \{ \{ H_1, H_0 \}, H_0 \} + u \{ \{ H_1, H_0 \}, H_1 \}"
    outcome = _run("singular-control-zero", text)
    assert outcome.verdict == Verdict.REFUTED and r"derived: \dot{H_1} =" in outcome.reason


def test_a_second_derivative_of_b_is_read_by_meaning():
    """``B_2 = \\ddot{B} - A B_1`` is refuted; the same recursion written out in B is confirmed."""
    first = r"B_1(t) = \dot{B}-AB"
    wrong = _run("kalman-criterion", first, r"B_2(t) = \ddot{B} - A B_1")
    assert wrong.verdict == Verdict.REFUTED and "differ" in wrong.reason
    expanded = r"B_2(t) = \ddot{B} - \dot{A} B - 2 A \dot{B} + A A B"
    assert _run("kalman-criterion", first, expanded).verdict == Verdict.CONFIRMED


def test_the_initial_state_subscripts_are_read_with_the_stated_assumption():
    """``\\cos{\\theta_{0}}=0`` etc. (Section 3.1's wording) decide the exceptional set."""
    outcome = _run(
        "partial-controllability-exceptions", r"\cos{\theta_{0}}=0", r"\sin{\theta_0}=0", "y_0=0"
    )
    assert outcome.verdict == Verdict.CONFIRMED
    assert any("z_0 = zbar_0" in a for a in outcome.assumptions)


def test_everywhere_exceptional_is_refuted_with_a_true_witness():
    """``0=0`` as a case makes every point exceptional: refuted at a point in the printed set."""
    outcome = _run(
        "partial-controllability-exceptions", "0=0", r"\sin{\bar{\theta}_0}=0", r"\bar{y}_0=0"
    )
    assert outcome.verdict == Verdict.REFUTED
    assert outcome.witness.printed == "in the set"


def test_a_shear_rate_per_minute_is_converted():
    """``\\SI{100}{\\per\\minute}`` is 5/3 per second (refuted); 6000 per minute is 100 per second."""
    per_minute = _run("leishmania-rotation-rate", r"r\approx5.49", r"u = \SI{100}{\per\minute}")
    assert per_minute.verdict == Verdict.REFUTED and "0.04676" in per_minute.reason
    same = _run("leishmania-rotation-rate", r"r\approx5.49", r"u = \SI{6000}{\per\minute}")
    assert same.verdict == Verdict.CONFIRMED


def test_rows_of_the_equations_of_motion_are_read_with_their_dots():
    """``\\dot{x} = ...`` (eq:motion) and ``\\dot{\\theta} = ...`` (Appendix B) are accepted."""
    claim = REGISTRY.get("faxen-shear")
    printed = (
        claim.printed_latex[0],
        r"\dot{\theta} = \frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\cos{2\theta} - 1\right)\,.",
        r"\dot{x} & = \cos \theta + u(t) y\,,",
        r"\dot{y} = \sin \theta",
        r"\dot{\theta} = \frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta \right )",
    )
    assert run_one(claim, printed).outcome.verdict == Verdict.CONFIRMED
    wrong = run_one(claim, (*printed[:3], r"\dot{y} = \cos \theta", printed[4])).outcome
    assert wrong.verdict == Verdict.REFUTED and r"derived: \dot{y} = \sin\theta" in wrong.reason


# -- meaning, not form


@pytest.mark.parametrize(
    "branches",
    [
        (r"u_{\text{min}}", "-H_1 > 0", r"u_{\text{max}}", "-H_1 < 0", "0", "-H_1 = 0"),
        (r"u_{\text{max}}", "H_1 > 0", "0", "H_1 = 0", r"u_{\text{min}}", "H_1 < 0"),
        (r"u_{\text{min}}", "2 H_1 < 0", r"u_{\text{max}}", "0 < H_1", "0", r"H_1 \leq 0"),
    ],
)
def test_correct_rewrites_of_the_command_law_are_confirmed(branches):
    """Conditions are solved for H_1: ``-H_1 > 0`` is ``H_1 < 0``; order and overlap are read."""
    assert _run("command-law", LAW % branches).verdict == Verdict.CONFIRMED


@pytest.mark.parametrize(
    ("branches", "shown"),
    [
        ((r"u_{\text{min}}", r"H_1 \leq 0", r"u_{\text{max}}", "H_1 > 0", "0", "H_1 = 0"),
         r"u = u_{\text{min}} where H_1 = 0; derived: u = 0"),
        ((r"u_{\text{min}}", "H_1 < 0", r"u_{\text{max}}", "H_1 > 1", "0", "H_1 = 0"),
         "undefined for H_1 in (0, 1]"),
        ((r"u_{\text{min}}", "-H_1 < 0", r"u_{\text{max}}", "-H_1 > 0", "0", "H_1 = 0"),
         r"u = u_{\text{min}} where H_1 > 0; derived: u = u_{\text{max}}"),
    ],
)  # fmt: skip
def test_wrong_command_laws_are_refuted_with_the_derived_branch(branches, shown):
    """A law that differs on some sign of H_1, or leaves u undefined, is refuted and says where."""
    outcome = _run("command-law", LAW % branches)
    assert outcome.verdict == Verdict.REFUTED and shown in outcome.reason


def test_the_hamiltonian_split_with_p0_in_h0_is_literally_true():
    """``H_0 = p^0 + ...`` makes ``H = p^0 + p.f = H_0 + u H_1`` exact: confirmed."""
    literal = _run("hamiltonian-split", r"H_0 = p^0 + p_x\cos\theta + p_y\sin\theta", H_1)
    assert literal.verdict == Verdict.CONFIRMED
    paper = _run("hamiltonian-split", *REGISTRY.get("hamiltonian-split").printed_latex)
    assert paper.verdict == Verdict.CONFIRMED_UP_TO_CONVENTION


@pytest.mark.parametrize(
    "h0",
    [
        r"H_0 = p^0 + p_x\cos\theta - p_y\sin\theta",
        r"H_0 \neq p^0 + p_x\cos\theta + p_y\sin\theta",
        r"H_0 \neq p_x\cos\theta + p_y\sin\theta",
    ],
)
def test_wrong_h0_is_refuted_under_either_reading(h0):
    """A wrong H_0, or a denial of H_0 under either reading of p^0, is refuted."""
    outcome = _run("hamiltonian-split", h0, H_1)
    assert outcome.verdict == Verdict.REFUTED


# -- the derived formula in a refutation


def test_a_refutation_shows_the_derived_formula_in_the_papers_notation():
    """The reason ends with the derived formula, in the paper's tokens and style."""
    delta = _run("kalman-det-full", *REGISTRY.get("kalman-det-full").printed_latex)
    assert r"derived: \Delta = \frac{\bar{u}}{32} \left(E \cos 2\bar{\theta} - 1\right)^{2}" in (
        delta.reason
    )
    shape = _run("shape-parameter", "E=(r^2+1)/(r^2+1)", *SHAPE)
    assert shape.reason.endswith(r"derived: E = \frac{r^{2} - 1}{r^{2} + 1}")
    h1 = _run(
        "hamiltonian-split", REGISTRY.get("hamiltonian-split").printed_latex[0], "H_1 = p_x y"
    )
    assert (
        r"derived: H_1 = \frac{p_{\theta}}{2} \left(E \cos 2\theta - 1\right) + p_x y" in h1.reason
    )
