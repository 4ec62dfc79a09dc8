"""The numerical claims read what they print: a fixed subset of the mutation harness (issue 23).

The full harness is ``benchmarks/numeric_mutation.py``; here a few mutants of the cheap
claims must be refuted, their rewrites keep the verdict, a setting the claim keeps fixed
is refused in one line, and junk in any printed formula of any numerical claim is
refused before any work.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest


def _harness():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "numeric_mutation.py"
    spec = importlib.util.spec_from_file_location("kalman_numeric_mutation", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


HARNESS = _harness()
CLAIMS = {c.id: c for c in HARNESS.numeric_claims()}


def _replaced(claim_id: str, k: int, text: str) -> tuple[str, ...]:
    printed = CLAIMS[claim_id].printed_latex
    return printed[:k] + (text,) + printed[k + 1 :]


def _verdict(claim_id: str, texts) -> tuple[int, str, str]:
    code, verdict, reason, _ = HARNESS.run_printed(claim_id, texts)
    return code, verdict, reason


@pytest.mark.parametrize(
    ("claim_id", "k", "text"),
    [
        ("nonmonotone-closed-orbit", 0, r"(x(0),y(0),\theta(0)) = (6.0635, -3.0989, 3.5725)"),
        ("nonmonotone-closed-orbit", 1, r"t^{\star}=4.5742"),
        ("nonmonotone-closed-orbit", 2, r"t\in[0,4\pi+2t^{\star}]"),
        ("nonmonotone-closed-orbit", 4, r"r=2"),
        ("nonmonotone-overshoot-undershoot", 4, r"r=1.9"),
        ("nonmonotone-overshoot-undershoot", 5, r"r=1.05"),
        ("appendix-b-units", 0, r"\vec{x}(\xi) = \vec{x}_c + 2\xi \vec{d}"),
        ("appendix-b-units", 2, r"\pm\SI{6}{\per\second}"),
    ],
)
def test_setting_mutants_are_refuted(claim_id, k, text):
    """A changed setting runs the experiment with it, and the claim fails there."""
    code, verdict, reason = _verdict(claim_id, _replaced(claim_id, k, text))
    assert code == 0 and verdict == "refuted", reason


def test_rewrites_keep_the_verdict():
    """The same values in another form (a fraction, the sides exchanged) give the same verdict."""
    claim_id = "nonmonotone-closed-orbit"
    _, registered, _ = _verdict(claim_id, CLAIMS[claim_id].printed_latex)
    for k, text in ((1, r"t^{\star}=\frac{17871}{5000}"), (4, r"1=r")):
        code, verdict, reason = _verdict(claim_id, _replaced(claim_id, k, text))
        assert (code, verdict) == (0, registered), reason
    claim_id = "appendix-b-units"
    _, registered, _ = _verdict(claim_id, CLAIMS[claim_id].printed_latex)
    code, verdict, _ = _verdict(
        claim_id, _replaced(claim_id, 2, r"\pm\SI{0.005}{\per\milli\second}")
    )
    assert (code, verdict) == (0, registered)


def test_a_fixed_setting_is_refused_in_one_line():
    """Section 4.2 keeps the Appendix E set-up fixed: a changed t* is refused with the reason."""
    claim_id = "nonmonotone-overshoot-undershoot"
    code, _, reason = _verdict(claim_id, _replaced(claim_id, 1, r"t^{\star}=4.5742"))
    assert code == 2 and "fixed throughout" in reason and "\n" not in reason


def test_the_generators_cover_the_kinds():
    """Numbers, signs, bounds, targets and swaps are mutated; rewrites keep the values."""
    kinds = {
        kind
        for text in (
            r"(x(0),y(0),\theta(0)) = (6.0635, -3.0989, 2.5725)",
            r"r\in[1,2]",
            r"(x,y)=(1,2)",
            r"\SI{10}{\micro\metre}",
        )
        for kind, _ in HARNESS.setting_mutants(text)
    }
    assert {"number", "sign", "swapped bounds", "moved target", "swap"} <= kinds
    assert (
        dict(HARNESS.rewrites(r"t^{\star}=3.5742"))["fraction"] == r"t^{\star}=\frac{17871}{5000}"
    )
    assert dict(HARNESS.rewrites(r"\SI{10}{\micro\metre}"))["unit"] == r"\SI{0.01}{\milli\metre}"


@pytest.mark.parametrize("claim_id", sorted(CLAIMS))
def test_junk_in_any_formula_is_refused(claim_id):
    """x^2+7 in place of any printed formula (or of an entry of it) exits 2 with one line."""
    for kind, k, texts in HARNESS.variants(CLAIMS[claim_id].printed_latex, HARNESS.junk):
        code, verdict, reason = _verdict(claim_id, texts)
        assert code == 2 or verdict == "refuted", (kind, k, verdict, reason)
        if code == 2:
            assert reason and "\n" not in reason
