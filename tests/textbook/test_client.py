"""The textbook client: installed beside the paper, not imported by the library, deciding its claims.

Every claim of ``kalman.textbook`` must come back confirmed (or, decided on a grid, evidence) from ``kalman check
--paper-package textbook``, and a slightly wrong answer (a coefficient, a time,
the STLC verdict, a rank) must be refuted by the same check.
"""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path

import pytest

from kalman.claims.mutation import mutation_report
from kalman.claims.paper import PAPER_VARIABLE, default_paper, installed_papers
from kalman.claims.registry import Verdict, load_registry, registered_check
from kalman.cli.main import main

LIBRARY = Path(__file__).resolve().parents[2] / "kalman"


@pytest.fixture(scope="module")
def registry():
    return load_registry(paper=installed_papers()["textbook"])


def decide(claim, printed=None, **data):
    """Run the claim's check on its printed formulas (or others), with some data replaced."""
    if data:
        claim = dataclasses.replace(claim, data={**claim.data, **data})
    return registered_check(claim.check)(claim, tuple(printed or claim.printed_latex))


def test_the_library_never_imports_the_textbook():
    """No module of kalman/ names kalman.textbook in an import (at any depth)."""
    offenders = []
    for path in sorted(LIBRARY.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [f"{path.name}: {n}" for n in names if n.startswith("kalman.textbook")]
    assert offenders == []


def test_the_textbook_is_an_installed_client_and_not_the_default():
    papers = installed_papers()
    assert papers["textbook"].package == "kalman.textbook"
    assert {"moreau2021", "textbook"} <= set(papers)


def test_select_paper_by_name(monkeypatch):
    """KALMAN_PAPER picks the paper the command line works on; an unknown name is refused."""
    monkeypatch.delenv(PAPER_VARIABLE, raising=False)
    assert default_paper().name == "moreau2021"
    monkeypatch.setenv(PAPER_VARIABLE, "textbook")
    assert default_paper().name == "textbook"


def test_an_unknown_paper_package_is_one_line_and_exit_2(monkeypatch, capsys):
    monkeypatch.delenv(PAPER_VARIABLE, raising=False)
    assert main(["check", "--paper-package", "nosuchpaper", "--list"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "nosuchpaper" in err and "moreau2021" in err and "textbook" in err


def test_list_shows_the_textbook_claims(monkeypatch, capsys):
    monkeypatch.delenv(PAPER_VARIABLE, raising=False)
    assert main(["check", "--paper-package", "textbook", "--list"]) == 0
    out = capsys.readouterr().out
    assert "double-integrator-min-time" in out and "kalman-det-full" not in out


def test_a_command_run_in_process_leaves_no_paper_chosen(monkeypatch, capsys):
    """``main(["...", "--paper-package", X])`` selects X for its run only: the environment is restored."""
    monkeypatch.delenv(PAPER_VARIABLE, raising=False)
    assert main(["check", "--paper-package", "textbook", "--list"]) == 0
    import os

    assert PAPER_VARIABLE not in os.environ
    assert default_paper().name == "moreau2021"


@pytest.mark.slow
def test_kalman_check_decides_every_textbook_claim(monkeypatch, tmp_path, capsys):
    """The whole client, from the command line: every claim confirmed (the free-heading
    synthesis, decided on a grid, is evidence), with --strict."""
    monkeypatch.delenv(PAPER_VARIABLE, raising=False)
    report = tmp_path / "textbook.json"
    code = main(["check", "--paper-package", "textbook", "--strict", "--json", str(report)])
    verdicts = {c["id"]: c["verdict"] for c in json.loads(report.read_text())["claims"]}
    assert len(verdicts) == 11
    evidence = {"zermelo-shear-free-headings"}
    assert {k for k, v in verdicts.items() if v != "confirmed"} == evidence, verdicts
    assert {verdicts[k] for k in evidence} == {"evidence"}
    assert code == 0


@pytest.mark.parametrize(
    "claim_id",
    [
        "double-integrator-switching-curve",
        "zermelo-shear-singular-control",
        "fuller-singular-order",
        "oscillator-switching-interval",
    ],
)
def test_every_formula_mutant_is_refuted(registry, claim_id):
    """The mutation harness: every counted mutant of the printed answer is refuted."""
    from kalman.textbook.notation import NOTATION

    report = mutation_report(registry.get(claim_id), NOTATION)
    assert report.counted > 0 and report.survived == ()
    assert report.rejected == ()


@pytest.mark.parametrize(
    "claim_id, printed",
    [
        ("double-integrator-switching-curve", [r"x = -v |v|"]),
        ("zermelo-shear-singular-control", [r"u_s = \cos^2\theta"]),
        ("fuller-singular-order", ["q = 1", "u_s = 0"]),
        ("oscillator-switching-interval", [r"t_s = 2 \pi"]),
    ],
)
def test_a_wrong_coefficient_is_refuted_with_a_witness(registry, claim_id, printed):
    outcome = decide(registry.get(claim_id), printed)
    assert outcome.verdict == Verdict.REFUTED and outcome.witness is not None


def test_a_wrong_closed_form_minimum_time_is_refuted(registry):
    """T* of the double integrator: a wrong coefficient and a wrong value, both refuted."""
    claim = registry.get("double-integrator-min-time")
    wrong_formula = [r"T^{\star} = v_0 + 3\sqrt{x_0 + \frac{1}{2} v_0^2}", *claim.printed_latex[1:]]
    assert decide(claim, wrong_formula).verdict == Verdict.REFUTED
    wrong_time = [claim.printed_latex[0], r"T^{\star} = 2", r"T^{\star} = 1 + 2\sqrt{2}"]
    outcome = decide(claim, wrong_time)
    assert outcome.verdict == Verdict.REFUTED and "T*(2, 1)" in outcome.reason


def test_the_double_integrator_min_time_is_confirmed_with_the_solver(registry):
    """T*(1, 0) = 2 by the closed form, and kalman.solve_min_time agrees to 1e-9."""
    claim = registry.get("double-integrator-min-time")
    outcome = decide(claim, claim.printed_latex[:2], points=[[1, 0]])
    assert outcome.verdict == Verdict.CONFIRMED
    assert "within 1e-09" in outcome.details["solver"][0]


def test_the_oscillator_min_times_refute_a_wrong_time(registry):
    """A wrong exact time on the last arc, and a wrong decimal time, are refuted."""
    claim = registry.get("oscillator-min-time")
    exact = decide(claim, [r"T^{\star} = \frac{\pi}{3}"], points=[[1, -1]])
    assert exact.verdict == Verdict.REFUTED and exact.witness is not None
    too_long = decide(claim, [r"T^{\star} = 5.302"], points=[[3, 1]])
    assert too_long.verdict == Verdict.REFUTED and "faster than printed" in too_long.reason
    too_short = decide(claim, [r"T^{\star} = 5.102"], points=[[3, 1]])
    assert too_short.verdict == Verdict.REFUTED and "unique optimum" in too_short.reason
    right = decide(claim, [claim.printed_latex[1]], points=[[3, 1]])
    assert right.verdict == Verdict.CONFIRMED


@pytest.mark.parametrize(
    "claim_id, data",
    [
        ("nonholonomic-stlc", {"answer": "not STLC"}),
        ("nonholonomic-stlc", {"linearisation_rank": 3}),
        ("square-drift-not-stlc", {"answer": "STLC"}),
        ("square-drift-not-stlc", {"accessible": False}),
        ("cubic-drift-stlc", {"answer": "not STLC"}),
        ("cubic-drift-stlc", {"linearisation_rank": 2}),
    ],
)
def test_a_wrong_stlc_answer_is_refuted(registry, claim_id, data):
    claim = registry.get(claim_id)
    assert decide(claim).verdict == Verdict.CONFIRMED
    outcome = decide(claim, **data)
    assert outcome.verdict == Verdict.REFUTED
    assert "computed" in outcome.reason
