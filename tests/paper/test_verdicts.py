"""Every analytic check decides the whole printed statement (issue 15, items 1, 5, 6, 7)."""

from __future__ import annotations

from unittest import mock

import pytest

from kalman.claims.registry import Verdict, load_registry, registered_check
from kalman.errors import ClaimsError

REGISTRY = load_registry()


def _verdict(claim_id: str, *printed: str):
    claim = REGISTRY.get(claim_id)
    outcome = registered_check(claim.check)(claim, printed or claim.printed_latex)
    return outcome


SDE = r"\mathrm{d}\theta_t = \frac{1}{2} u(t) \left ( {} +  E \cos 2 \theta_t \right )\,\mathrm{d}t + {}\,\mathrm{d}W_t"

#: (claim, a slightly wrong printed statement the old check confirmed)
WRONG = [
    (
        "singular-control-zero",
        r"\ddot{H_1} = 0 = \{ \{ H_1, H_0 \}, H_0 \} - u \{ \{ H_1, H_0 \}, H_1 \}",
    ),
    ("singular-control-zero", r"\ddot{H_1} = 0 = \{ \{ H_1, H_0 \}, H_0 \}"),
    ("full-controllability-nonzero-shear", r"\bar{u} = 0"),
    ("full-controllability-nonzero-shear", r"\bar{u} \geq 0"),
    ("singular-arc-brackets", r"\{ \{ H_1, H_0 \}, H_1 \} = 0"),
    ("singular-arc-brackets", r"\{ \{ H_1, H_0 \}, H_0 \} \neq 0"),
    ("ito-stratonovich", SDE.replace("{}", "1", 1).replace("{}", r"\sqrt{D}")),
    ("ito-stratonovich", SDE.replace("{}", "-1", 1).replace("{}", r"\sqrt{D} \cos \theta_t")),
]


@pytest.mark.parametrize(
    ("claim_id", "printed"), WRONG, ids=[f"{c}-{i}" for i, (c, _) in enumerate(WRONG)]
)
def test_a_wrong_statement_is_refuted(claim_id, printed):
    """A slightly wrong printed statement is refuted, never confirmed."""
    assert _verdict(claim_id, printed).verdict == Verdict.REFUTED


def test_leishmania_reads_the_printed_aspect_ratio():
    """r approx 2 at 100/s is refuted (the old check read only the claim's data)."""
    assert (
        _verdict("leishmania-rotation-rate", r"r\approx2", r"u=\SI{100}{\per\second}").verdict
        == Verdict.REFUTED
    )
    assert _verdict("leishmania-rotation-rate").verdict == Verdict.CONFIRMED


@pytest.mark.parametrize(
    "claim_id",
    [
        "singular-control-zero",
        "full-controllability-nonzero-shear",
        "singular-arc-brackets",
        "ito-stratonovich",
    ],
)
def test_the_registered_statement_is_confirmed(claim_id):
    """Each registered statement of these checks is still confirmed."""
    assert _verdict(claim_id).verdict == Verdict.CONFIRMED


def test_correct_rewrites_are_confirmed():
    """Correct rewrites (term order, an equivalent hypothesis) are confirmed."""
    rewrite = r"\ddot{H_1} = 0 = u \{ \{ H_1, H_0 \}, H_1 \} + \{ \{ H_1, H_0 \}, H_0 \}"
    assert _verdict("singular-control-zero", rewrite).verdict == Verdict.CONFIRMED
    assert (
        _verdict("full-controllability-nonzero-shear", r"\bar{u} > 0").verdict == Verdict.CONFIRMED
    )


def test_a_failed_proof_is_inconclusive_not_refuted():
    """When the positivity prover fails, the verdict is inconclusive and says so."""
    with mock.patch("kalman.checks.kalman_claims._delta_never_zero", return_value=False):
        outcome = _verdict("full-controllability-nonzero-shear")
    assert outcome.verdict == Verdict.INCONCLUSIVE
    assert "no refutation" in outcome.reason


def test_a_formula_and_its_negation_are_not_both_confirmed():
    """The printed determinants and their negations never both come back confirmed."""
    for claim_id in ("kalman-det-full", "kalman-det-partial"):
        (printed,) = REGISTRY.get(claim_id).printed_latex
        verdicts = {
            _verdict(claim_id, printed).verdict,
            _verdict(claim_id, f"-({printed})").verdict,
        }
        assert not verdicts <= {Verdict.CONFIRMED, Verdict.CONFIRMED_UP_TO_CONVENTION}


def test_a_sign_difference_is_reported_with_its_consequence():
    """The partial determinant's sign is refuted; the conclusion says the zero set is unchanged."""
    outcome = _verdict("kalman-det-partial")
    assert outcome.verdict == Verdict.REFUTED
    assert "negative of the derived" in outcome.conclusion and "zero set" in outcome.conclusion


def test_conclusions_follow_the_computation():
    """The determinant's conclusion drops its no-zero sentence when the proof fails."""
    (printed,) = REGISTRY.get("kalman-det-full").printed_latex
    proved = _verdict("kalman-det-full", printed).conclusion
    with mock.patch("kalman.checks.kalman_claims._delta_never_zero", return_value=False):
        unproved = _verdict("kalman-det-full", printed).conclusion
    assert "no zero for u_bar != 0" in proved and "survives" in proved
    assert "survives" not in unproved and "no proof" in unproved


COS, SIN, Y0 = r"\cos{\bar{\theta}_0}=0", r"\sin{\bar{\theta}_0}=0", r"\bar{y}_0=0"


@pytest.mark.parametrize(
    "sets",
    [
        (COS, SIN, r"\bar{y}_0(\bar{y}_0 - 1)=0"),
        (COS, SIN, r"\bar{y}_0(2\bar{y}_0 - 1)=0"),
        (r"\cos{\bar{\theta}_0} (7 \bar{\theta}_0 - \pi)=0", SIN, Y0),
        (COS, r"\cos{\bar{\theta}_0}=0", Y0),
    ],
)
def test_wrong_exceptional_sets_are_refuted(sets):
    """Exceptional sets the old grid comparison confirmed are refuted exactly, with a point."""
    outcome = _verdict("partial-controllability-exceptions", *sets)
    assert outcome.verdict == Verdict.REFUTED and outcome.witness is not None


def test_equivalent_set_descriptions_are_confirmed():
    """sin 2 theta_0 = 0 with y_0 = 0 describes the same set together with cos theta_0 = 0."""
    outcome = _verdict("partial-controllability-exceptions", COS, r"\sin{2 \bar{\theta}_0}=0", Y0)
    assert outcome.verdict == Verdict.CONFIRMED
    assert "exact" in outcome.method and "grid" not in outcome.method


def test_partial_rank_sees_what_the_square_determinant_misses():
    """A vehicle steered by its turning rate: 2 x 2 determinant 0, full partial rank 2 (item 8)."""
    import sympy as sp

    from kalman import ControlSystem, linearise
    from kalman.analysis.controllability import partial_kalman_determinant, partial_kalman_rank

    x, y, th, w = sp.symbols("x y theta w", real=True)
    car = ControlSystem("car", (x, y, th), (w,), (), sp.Matrix([sp.cos(th), sp.sin(th), w]))
    lin = linearise(car)
    assert partial_kalman_determinant(lin, ["x", "y"]) == 0
    position = partial_kalman_rank(lin, ["x", "y"])
    assert position.rank == 2 and position.full
    assert len(position.minors) == 1 and position.minors[0].free_symbols == {
        sp.Symbol("u_bar", real=True)
    }
    assert partial_kalman_rank(linearise(car, 0), ["x", "y"]).rank == 1


@pytest.mark.parametrize(
    "recursions",
    [
        (r"B_1(t) = \dot{B}+AB", r"B_2(t) = \dot{B_1}+A B_1"),
        (r"B_1(t) = \dot{B}-AB", r"B_2(t) = \dot{B_1}-A B"),
        (r"B_1(t) = \dot{B}-BA", r"B_2(t) = \dot{B_1}-A B_1"),
    ],
)
def test_wrong_recursions_are_refuted(recursions):
    """A wrong sign, index or factor order of the recursion is refuted."""
    assert _verdict("kalman-criterion", *recursions).verdict == Verdict.REFUTED


def test_a_recursion_defining_another_matrix_is_refused_naming_the_expected_one():
    """Formula 1 must define B_1: ``B_2(t) = ...`` in its place is a one-line refusal naming B_1."""
    with pytest.raises(ClaimsError, match="B_1"):
        _verdict("kalman-criterion", r"B_2(t) = \dot{B}-AB", r"B_2(t) = \dot{B_1}-A B_1")


def test_a_reordered_recursion_is_confirmed():
    """The recursion written with its terms in another order is still confirmed."""
    outcome = _verdict(
        "kalman-criterion", r"B_1(t) = -AB + \dot{B}", r"B_2(t) = -A B_1 + \dot{B_1}"
    )
    assert outcome.verdict == Verdict.CONFIRMED


def test_relations_on_determinants_are_decided():
    """Delta != 0 at rest is refuted (Delta is identically 0 there), Delta^2 = 0 too is read."""
    assert _verdict("kalman-det-zero-at-rest", r"\Delta \neq 0").verdict == Verdict.REFUTED
    assert (
        _verdict(
            "shape-parameter", "E^2=(r^2-1)/(r^2+1)", "E = e^2/(2-e^2)", r"e=\sqrt{1-1/r^2}"
        ).verdict
        == Verdict.REFUTED
    )


def test_the_command_law_is_read_whole():
    """u != law, a wrong left-hand side or a wrong branch is refuted; 0 > H_1 reads as H_1 < 0."""
    (law,) = REGISTRY.get("command-law").printed_latex
    assert _verdict("command-law", law.replace(r"u(t) =", r"u(t) \neq")).verdict == Verdict.REFUTED
    assert _verdict("command-law", law.replace("u(t) =", "u u(t) =")).verdict == Verdict.REFUTED
    assert _verdict("command-law", law.replace("H_1 < 0", "H_1 > 0", 1)).verdict == Verdict.REFUTED
    assert (
        _verdict("command-law", law.replace("H_1 < 0", "0 > H_1", 1)).verdict == Verdict.CONFIRMED
    )


def test_analytic_records_do_not_depend_on_the_number_of_workers():
    """The analytic claims' report is byte-identical run serially in one process and with -j 2."""
    from kalman.claims.registry import load_registry
    from kalman.claims.report import render_json, run_claims

    registry = load_registry()
    analytic = registry.select([c.id for c in registry.claims if c.source == "analytic.toml"])
    assert render_json(run_claims(analytic)) == render_json(run_claims(analytic, jobs=2))
