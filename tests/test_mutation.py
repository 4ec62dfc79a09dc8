"""The mutation harness, fast subset: mutants are refuted, rewrites accepted (issue 15)."""

from __future__ import annotations

import dataclasses

import pytest

from kalman.checks.notation import PAPER
from kalman.claims.mutation import mutants, mutation_report, rewrites
from kalman.claims.registry import Outcome, Verdict, check, load_registry

REGISTRY = load_registry()


@pytest.mark.parametrize(
    "claim_id", ["shape-parameter", "hamiltonian-split", "kalman-det-zero-at-rest"]
)
def test_every_mutant_is_refuted_and_every_rewrite_accepted(claim_id):
    """For these claims every parsed non-equivalent mutant is refuted and every rewrite accepted."""
    report = mutation_report(REGISTRY.get(claim_id), PAPER)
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
    from kalman.export.latex import parse_printed
    from kalman.systems.canonical import canonical

    latex = r"\frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta \right )"
    for _, text in rewrites(latex, PAPER):
        assert canonical(parse_printed(text, PAPER) - parse_printed(latex, PAPER)) == 0


@check("always_confirms_for_test")
def _always_confirms(claim, printed):
    return Outcome(Verdict.CONFIRMED, "none", "confirms anything")


def test_a_check_that_ignores_its_input_is_caught():
    """A check that confirms whatever it is given has no killed mutant: the harness can fail."""
    claim = dataclasses.replace(REGISTRY.get("shape-parameter"), check="always_confirms_for_test")
    report = mutation_report(claim, PAPER)
    assert report.killed == 0 and len(report.survived) == report.counted > 0


def _model_harness():
    """The model-mutation benchmark module, loaded from its file."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "benchmarks" / "model_mutation.py"
    spec = importlib.util.spec_from_file_location("kalman_model_mutation", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_mutated_shape_relation_changes_the_dependent_verdict():
    """Perturbing E(r) in the model refutes shape-parameter and leaves faxen-shear unchanged."""
    from contextlib import ExitStack
    from unittest import mock

    harness = _model_harness()
    claims = [REGISTRY.get("shape-parameter"), REGISTRY.get("faxen-shear")]
    baseline = harness._verdicts(claims)
    with ExitStack() as stack:
        for target, replacement in harness.MUTATIONS["shape relation"]:
            stack.enter_context(mock.patch(target, replacement))
        mutated = harness._verdicts(claims)
    harness._clear_caches()
    assert (
        baseline["shape-parameter"][0] == "confirmed" and mutated["shape-parameter"][0] == "refuted"
    )
    assert mutated["faxen-shear"] == baseline["faxen-shear"]
