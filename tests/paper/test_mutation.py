"""The mutation harness, fast subset: mutants are refuted, rewrites accepted (issue 15)."""

from __future__ import annotations

import dataclasses
import functools

import pytest

from kalman.checks.notation import NOTATION
from kalman.claims.mutation import mutants, mutation_report, named_rewrites, rewrites
from kalman.claims.registry import Outcome, Verdict, check, load_registry

REGISTRY = load_registry()


@pytest.mark.parametrize(
    "claim_id", ["shape-parameter", "hamiltonian-split", "kalman-det-zero-at-rest"]
)
def test_every_mutant_is_refuted_and_every_rewrite_accepted(claim_id):
    """For these claims every parsed non-equivalent mutant is refuted and every rewrite accepted."""
    report = mutation_report(REGISTRY.get(claim_id), NOTATION)
    assert report.counted > 0 and report.survived == ()
    assert report.accepted > 0 and report.rejected == ()


def test_mutants_cover_the_kinds():
    """The generator makes sign, constant, swap, relation and factor mutants."""
    kinds = {
        kind for kind, _ in mutants(r"H_1 = p_x y + \frac{1}{2} p_{\theta} (-1 + E \cos 2 \theta)")
    }
    assert {"sign", "constant", "swap", "relation", "added factor", "dropped factor"} <= kinds


def test_rewrites_are_the_same_statement():
    """Every rewrite parses back to the same statement as the original."""
    from kalman.latex.parser import parse_printed
    from kalman.systems.canonical import canonical

    latex = r"\frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta \right )"
    for _, text in rewrites(latex, NOTATION):
        assert canonical(parse_printed(text, NOTATION) - parse_printed(latex, NOTATION)) == 0


@check("always_confirms_for_test")
def _always_confirms(claim, printed):
    return Outcome(Verdict.CONFIRMED, "none", "confirms anything")


def test_a_check_that_ignores_its_input_is_caught():
    """A check that confirms whatever it is given has no killed mutant: the harness can fail."""
    claim = dataclasses.replace(REGISTRY.get("shape-parameter"), check="always_confirms_for_test")
    report = mutation_report(claim, NOTATION)
    assert report.killed == 0 and len(report.survived) == report.counted > 0


def _model_harness():
    """The model-mutation benchmark module, loaded from its file."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "model_mutation.py"
    spec = importlib.util.spec_from_file_location("kalman_model_mutation", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _verdicts_under(mutation: str, claims):
    """The claims' results with the model as it is, then under one named model mutation."""
    from contextlib import ExitStack
    from unittest import mock

    harness = _model_harness()
    baseline = harness._verdicts(claims)
    try:
        with ExitStack() as stack:
            for target, replacement in harness.MUTATIONS[mutation]:
                stack.enter_context(mock.patch(target, replacement))
            mutated = harness._verdicts(claims)
    finally:
        harness._clear_caches()
    return baseline, mutated


def test_a_mutated_shape_relation_changes_the_dependent_verdict():
    """Perturbing E(r) in the model refutes shape-parameter and leaves faxen-shear unchanged."""
    claims = [REGISTRY.get("shape-parameter"), REGISTRY.get("faxen-shear")]
    baseline, mutated = _verdicts_under("shape relation", claims)
    assert (
        baseline["shape-parameter"][0] == "confirmed" and mutated["shape-parameter"][0] == "refuted"
    )
    assert mutated["faxen-shear"] == baseline["faxen-shear"]


def test_a_mutated_recursion_sign_is_run_not_crashed():
    """The recursion-sign mutant (B_{k+1} = dB_k/dt + A B_k) runs, and the partial Kalman
    determinant it gives differs: a mutant that raises would count as a change without
    testing anything."""
    claims = [REGISTRY.get("kalman-det-partial")]
    baseline, mutated = _verdicts_under("recursion sign", claims)
    assert not mutated["kalman-det-partial"][0].startswith("error")
    assert mutated["kalman-det-partial"] != baseline["kalman-det-partial"]


@functools.cache
def _bench():
    """The mutation benchmark module (its model-bracket predicate), loaded from its file once."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "mutation.py"
    spec = importlib.util.spec_from_file_location("kalman_mutation_bench", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@functools.cache
def _model_report(claim_id: str, model_brackets: bool):
    """``mutation_report`` of a registered claim, with the model's zero brackets or without.

    Computed once per module: two tests read the same report of ``singular-control-zero``.
    """
    zero = _bench().zero_bracket if model_brackets else None
    return mutation_report(REGISTRY.get(claim_id), NOTATION, zero_bracket=zero)


@pytest.mark.parametrize(
    "claim_id",
    [
        "singular-arc-brackets",
        "singular-control-zero",
        "full-controllability-nonzero-shear",
        "leishmania-rotation-rate",
        "sphere-orientation-independent",
        "ito-stratonovich",
    ],
)
def test_the_former_survivors_are_refuted_or_proved_harmless(claim_id):
    """Every counted mutant of these claims is refuted; none is refused; every rewrite accepted."""
    report = _model_report(claim_id, True)
    assert report.counted > 0 and report.survived == () and report.refused == ()
    assert report.accepted > 0 and report.rejected == ()


def test_a_mutant_true_only_in_the_model_is_reported_apart():
    """{{H1,H1},H0} + u {{H1,H0},H1}: the registered chain once the model's zero bracket is dropped."""
    without = _model_report("singular-control-zero", False)
    within = _model_report("singular-control-zero", True)
    assert len(within.true) == len(without.true) + 1
    assert within.counted == without.counted - 1


def test_bracket_mutants_true_by_antisymmetry_are_reported_apart():
    """{{H1,H1},H0} = 0 is a tautology after antisymmetry: 'true', not counted, not a survivor."""
    report = mutation_report(REGISTRY.get("singular-arc-brackets"), NOTATION)
    assert any(r"\{ \{ H_1, H_1 \}, H_0 \}" in text for text in report.true)


def test_equivalence_is_proved_by_zero_sets_law_and_antisymmetry():
    """Same zero set, same law and bracket antisymmetry prove equivalence; near misses do not."""
    from kalman.claims.equivalence import same_statement, tautology
    from kalman.latex.parser import parse_printed

    def same(a, b):
        return same_statement(
            parse_printed(a, NOTATION), parse_printed(b, NOTATION), NOTATION.time_symbol
        )

    assert same(r"\bar{y}_0 \bar{y}_0 = 0", r"\bar{y}_0 = 0") == "same zero set (square-free parts)"
    assert same(r"\bar{u} \bar{u} \neq 0", r"\bar{u} \neq 0") is not None
    assert same(r"\bar{y}_0 (\bar{y}_0 - 1) = 0", r"\bar{y}_0 = 0") is None
    assert same(r"\bar{u} \neq 0", r"\bar{u} = 0") is None
    assert same("1 = 0", "0 = 0") is None
    sde = REGISTRY.get("ito-stratonovich").printed_latex[0]
    assert same(sde.replace(r"+ \sqrt{D}", r"- \sqrt{D}"), sde) == "same law (diffusion up to sign)"
    assert same(sde.replace("-1 +", "1 +"), sde) is None
    assert same(r"\{ \{ H_0, H_1 \}, H_0 \} = 0", r"\{ \{ H_1, H_0 \}, H_0 \} = 0") is not None
    assert tautology(parse_printed(r"\{ \{ H_1, H_1 \}, H_0 \} = 0", NOTATION))
    assert not tautology(parse_printed(r"\{ \{ H_1, H_0 \}, H_0 \} = 0", NOTATION))


def test_approximate_values_are_mutated_at_their_leading_and_last_digit():
    """'r \\approx 5.49' gives the counted 6.49 and the last-digit 5.50; exact claims only 5.50."""
    approximate = dict((text, kind) for kind, text in mutants(r"r\approx5.49", approximate=True))
    assert approximate[r"r\approx6.49"] == "constant"
    assert approximate[r"r\approx5.50"] == "last digit"
    exact = [text for kind, text in mutants(r"r\approx5.49") if kind == "constant"]
    assert exact == [r"r\approx5.50"]


def test_a_mutated_faxen_coefficient_changes_the_jeffery_claims():
    """E -> 1.1 E in d theta/dt changes the rotation-rate and period-monotonicity results."""
    claims = [REGISTRY.get("leishmania-rotation-rate"), REGISTRY.get("jeffery-period-monotone")]
    baseline, mutated = _verdicts_under("Faxén coefficient", claims)
    for claim in claims:
        assert mutated[claim.id] != baseline[claim.id]
    assert mutated["leishmania-rotation-rate"][0] == "refuted"  # no full turn: decided, no crash


@pytest.mark.parametrize("claim_id", ["kalman-det-partial", "straight-reference"])
def test_a_value_is_rewritten_with_its_name_where_the_claim_gives_one(claim_id):
    """``\\bar{\\vec{z}} = [...]^T`` (a named value) is a rewrite, and accepted; an unnamed
    value (the partial determinant) gets no such rewrite."""
    from kalman.claims.report import run_one

    claim = REGISTRY.get(claim_id)
    named = list(named_rewrites(claim, 0, NOTATION))
    if not claim.quantities:
        assert named == []
        return
    assert [kind for kind, _ in named] == ["named", "named, sides exchanged"]
    registered = run_one(claim, claim.printed_latex).outcome.verdict
    for _, text in named:
        assert run_one(claim, (text,)).outcome.verdict == registered


def test_a_mutant_that_drops_the_quantity_is_refused_and_reported_apart():
    """``1 = (r^2-1)/(r^2+1)`` says nothing about E: refused, listed off subject, not counted."""
    report = mutation_report(REGISTRY.get("shape-parameter"), NOTATION)
    assert "dropped factor: 1 =(r^2-1)/(r^2+1)" in report.off_subject
    assert report.refused == () and report.killed == report.counted > 0
