"""The claims registry and `kalman check`: verdicts, mutations, exit statuses, determinism."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from kalman.claims.registry import Verdict, load_registry
from kalman.claims.report import render_json, run_claims
from kalman.claims.source_match import paper_transcription_problems
from kalman.cli.main import main

SEED = Path(__file__).resolve().parents[3] / "shared" / "seed" / "000_887f87a3c2a62c23.txt"
REQUIRED = [
    "shape-parameter", "faxen-shear", "sphere-orientation-independent",
    "leishmania-rotation-rate", "straight-reference", "kalman-criterion", "kalman-det-full",
    "kalman-det-zero-at-rest", "kalman-det-partial", "partial-controllability-exceptions",
    "full-controllability-nonzero-shear", "hamiltonian-split", "singular-arc-brackets",
    "singular-control-zero", "command-law", "jeffery-period-monotone", "ito-stratonovich",
]  # fmt: skip


@pytest.fixture(scope="module")
def registry():
    return load_registry()


@pytest.fixture(scope="module")
def results(registry_results):
    """Every claim's result, from the session's one run of the whole registry."""
    return {r.claim.id: r for r in registry_results}


def test_every_required_claim_is_registered(registry):
    """All claim ids named by the claims issue are in the embedded registry."""
    assert set(REQUIRED) <= set(registry.ids())


def test_expected_verdicts(results):
    """The verdicts the derivations support (computed, not typed: this pins regressions)."""
    verdicts = {k: v.outcome.verdict for k, v in results.items()}
    assert verdicts["kalman-det-full"] == Verdict.REFUTED
    assert verdicts["kalman-det-partial"] == Verdict.REFUTED  # a sign the paper's definitions fix
    assert verdicts["hamiltonian-split"] == Verdict.CONFIRMED_UP_TO_CONVENTION
    for claim in ("faxen-shear", "singular-arc-brackets", "full-controllability-nonzero-shear"):
        assert verdicts[claim] == Verdict.CONFIRMED
    assert Verdict.INCONCLUSIVE not in verdicts.values()


def test_refuted_claim_has_a_30_digit_witness(results):
    """A refutation carries a witness with both values to at least 30 significant digits."""
    w = results["kalman-det-full"].outcome.witness
    for value in (w.printed, w.derived):
        mantissa = re.sub(r"e[-+]?\d+$", "", value).lstrip("-").replace(".", "").lstrip("0")
        assert len(mantissa) >= 30


# (claim id, index of the printed formula, mutated LaTeX) -- every kind of slip
MUTATIONS = [
    ("shape-parameter", 0, r"E=(r^2-1)/(r^2+2)"),
    ("shape-parameter", 1, r"E = e^2/(2+e^2)"),
    ("shape-parameter", 2, r"e=\sqrt{1+1/r^2}"),
    ("faxen-shear", 1, r"\frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\sin{2\theta} - 1\right)"),
    ("faxen-shear", 1, r"\frac{1}{2}u(t)\left(\frac{e^2}{2-e^2}\cos{3\theta} - 1\right)"),
    ("faxen-shear", 2, r"\cos \theta - u(t) y"),
    ("faxen-shear", 2, r"\cos \theta"),
    ("faxen-shear", 4, r"\frac{1}{3} u(t) \left ( -1 +  E \cos 2 \theta \right )"),
    ("straight-reference", 0, r"[\bar{x}_0 + t \sin \bar{\theta}_0, \bar{y}_0 + t \sin \bar{\theta}_0, \bar{\theta}_0]^T"),
    ("straight-reference", 0, r"[\bar{x}_0 + 2 t \cos \bar{\theta}_0, \bar{y}_0 + t \sin \bar{\theta}_0, \bar{\theta}_0]^T"),
    ("kalman-det-partial", 0, r"\frac{1}{2} (\bar{y}_0 + t \cos \bar{\theta}_0) \cos \bar{\theta}_0 \left (E \cos 2 \bar{\theta}_0 -1 \right )"),
    ("kalman-det-partial", 0, r"\frac{1}{4} (\bar{y}_0 + t \sin \bar{\theta}_0) \cos \bar{\theta}_0 \left (E \cos 2 \bar{\theta}_0 -1 \right )"),
    ("kalman-det-partial", 0, r"\frac{1}{2} (\bar{y}_0 + t \sin \bar{\theta}_0) \cos \bar{\theta}_0 \left (E \cos 4 \bar{\theta}_0 -1 \right )"),
    ("kalman-det-partial", 0, r"\frac{1}{2} \bar{y}_0 \cos \bar{\theta}_0 \left (E \cos 2 \bar{\theta}_0 -1 \right )"),
    ("kalman-det-partial", 0, r"\frac{1}{2} (\bar{y}_0 + t \sin \bar{\theta}_0) \cos \bar{\theta}_0 \left (E \cos 2 \bar{\theta}_0 +1 \right )"),
    ("kalman-det-full", 0, r"\frac{1}{32} \bar{u} (E - 1) \left ( E \cos 2 \bar{\theta} -1 \right )^2 (E \cos 4 \bar{\theta} + E + 2 \cos 2 \bar{\theta} + 5)"),
    ("kalman-det-full", 0, r"\frac{1}{32} \bar{u} (E - 1) \left ( E \cos 2 \bar{\theta} -1 \right )^2 (E \sin 4 \bar{\theta} + E + 2 \cos 2 \bar{\theta} + 4)"),
    ("kalman-det-zero-at-rest", 0, r"\Delta=1"),
    ("hamiltonian-split", 0, r"H_0 = p_x \cos \theta - p_y \sin \theta"),
    ("hamiltonian-split", 1, r"H_1 = p_x y + \frac{1}{2} p_{\theta} (-1 + E \sin 2 \theta)"),
    ("hamiltonian-split", 1, r"H_1 = \frac{1}{2} p_{\theta} (-1 + E \cos 2 \theta)"),
    ("singular-arc-brackets", 0, r"\{ \{ H_1, H_0 \}, H_0 \} = 1"),
    ("command-law", 0, r"u(t) = \left \{ \begin{array}{l l} u_{\text{max}} & \text{if } H_1 < 0, \\ u_{\text{min}} & \text{if } H_1 > 0, \\ 0 & \text{if } H_1 = 0. \end{array} \right."),
    ("command-law", 0, r"u(t) = \left \{ \begin{array}{l l} u_{\text{min}} & \text{if } H_1 < 0, \\ u_{\text{max}} & \text{if } H_1 > 0, \\ u_{\text{max}} & \text{if } H_1 = 0. \end{array} \right."),
    ("ito-stratonovich", 0, r"\mathrm{d}\theta_t = \frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta_t \right )\,\mathrm{d}t + \sqrt{D} \cos \theta_t\,\mathrm{d}W_t"),
    ("kalman-criterion", 0, r"B_1(t) = \dot{B}+AB"),
    ("partial-controllability-exceptions", 0, r"\sin{\bar{\theta}_0}=0"),
    ("partial-controllability-exceptions", 2, r"\bar{y}_0=1"),
    ("sphere-orientation-independent", 0, r"r=2"),
]  # fmt: skip


@pytest.mark.parametrize(("claim_id", "index", "mutated"), MUTATIONS)
def test_mutations_are_refuted(registry, claim_id, index, mutated):
    """A one-slip mutation of a printed formula is refuted, never confirmed."""
    claim = registry.get(claim_id)
    printed = list(claim.printed_latex)
    printed[index] = mutated
    if claim_id == "kalman-criterion":
        printed[1] = r"B_2(t) = \dot{B_1}+A B_1"
    (result,) = run_claims(registry.select([claim_id]), printed={claim_id: tuple(printed)})
    assert result.outcome.verdict == Verdict.REFUTED, result.outcome.reason


def test_report_is_deterministic_across_runs_and_jobs(tmp_path):
    """JSON reports are byte-identical across runs and across -j 1 and -j 2."""
    ids = ["shape-parameter", "kalman-det-full", "kalman-det-partial", "command-law"]
    outs = []
    for jobs in (1, 2, 1):
        path = tmp_path / f"r{len(outs)}.json"
        assert main(["check", *ids, "-j", str(jobs), "--json", str(path)]) == 0
        outs.append(path.read_bytes())
    assert outs[0] == outs[1] == outs[2]
    doc = json.loads(outs[0])
    assert [c["id"] for c in doc["claims"]] == ids
    for c in doc["claims"]:
        for key in ("id", "location", "kind", "verdict", "method", "printed_latex",
                    "derived_latex", "derived_sympy", "symbols", "witness", "assumptions", "seconds"):  # fmt: skip
            assert key in c


def test_derived_sympy_parses_back(registry, results):
    """Every derived_sympy string sympifies back to the derived expression's text."""
    import sympy as sp

    doc = json.loads(render_json(list(results.values())))
    for c in doc["claims"]:
        if c["derived_sympy"]:
            names = {s["name"]: sp.Symbol(s["name"]) for s in c["symbols"]}
            sp.sympify(c["derived_sympy"], locals=names)


@pytest.mark.parametrize(
    ("argv", "status", "message"),
    [
        (["check", "no-such-claim"], 2, "unknown id 'no-such-claim'"),
        (["check", "kalman-det-full", "--printed", r"\frac{1}{"], 2, "latex"),
        (["check", "--paper", "missing.tex"], 2, "no such file"),
        (["check", "--json", "no/such/folder/r.json", "shape-parameter"], 2, "does not exist"),
        (["check", "-j", "0"], 2, "at least 1"),
        (["check", "--bogus"], 2, "unrecognized arguments"),
    ],
)
def test_bad_usage_exits_2_with_one_line(capsys, argv, status, message):
    """Bad usage or input: one line on stderr, exit status 2, no traceback."""
    assert main(argv) == status
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_strict_exit_status(tmp_path):
    """--strict exits 1 when a claim is refuted, 0 otherwise; without it 0."""
    assert main(["check", "kalman-det-full"]) == 0
    assert main(["check", "kalman-det-full", "--strict"]) == 1
    assert main(["check", "shape-parameter", "--strict"]) == 0


def test_printed_override_can_confirm_a_correction(capsys):
    """An author's corrected Delta, given with --printed, is confirmed."""
    corrected = (
        r"\frac{1}{32} \bar{u} (E - 1) \left ( E \cos 2 \bar{\theta} -1 \right )^2"
        r" (E \cos 4 \bar{\theta} + E + 2 \cos 2 \bar{\theta} + 4)"
    )
    assert main(["check", "kalman-det-full", "--printed", corrected]) == 0
    assert "confirmed" in capsys.readouterr().out


def test_console_script_runs_from_another_directory(tmp_path):
    """`kalman check --list` works as an installed command from any folder."""
    out = subprocess.run(
        [sys.executable, "-m", "kalman.cli.main", "check", "--list"],
        cwd=tmp_path, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert "kalman-det-full" in out.stdout


@pytest.mark.skipif(
    not SEED.is_file(), reason="the paper's LaTeX source (shared/seed) is not present"
)
def test_printed_formulas_appear_in_the_paper(registry):
    """Every registered printed formula is found verbatim (whitespace aside) in the paper."""
    assert paper_transcription_problems(registry, SEED.read_text(encoding="utf-8")) == []


def test_transcription_slip_is_caught(registry):
    """A formula missing from the source is reported by the --paper check."""
    problems = paper_transcription_problems(
        registry.select(["shape-parameter"]), "E=(r^2-1)/(r^2+1)"
    )
    assert [p[1] for p in problems] == [r"E = e^2/(2-e^2)", r"e=\sqrt{1-1/r^2}"]


def test_json_report_to_standard_output(capsys, tmp_path, monkeypatch):
    """``--json -`` writes the report to stdout and the table to stderr, and no file named -."""
    monkeypatch.chdir(tmp_path)
    assert main(["check", "shape-parameter", "--json", "-"]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert [c["id"] for c in report["claims"]] == ["shape-parameter"]
    assert "shape-parameter" in captured.err
    assert not (tmp_path / "-").exists()


def test_two_reports_to_standard_output_is_refused(capsys):
    """``--json - --markdown -`` is a usage error (exit 2, one line)."""
    assert main(["check", "shape-parameter", "--json", "-", "--markdown", "-"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "only one report" in err
