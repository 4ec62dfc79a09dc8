"""Tests of the decision policy for numerical claims (``checks/policy.py``, ``docs/claims.md``)."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from kalman.checks.policy import Case, decide_sweep, sweep_outcome
from kalman.claims.registry import Verdict
from kalman.errors import ClaimsError


def _cases(values: dict[tuple[str, str], float], threshold: float = 1.0) -> list[Case]:
    return [Case(s, r, v, threshold) for (s, r), v in values.items()]


def test_all_hold_is_confirmed_with_the_smallest_margin():
    """Every case above its threshold: confirmed, and the reason names the tightest case."""
    decision = decide_sweep(_cases({("a", "x"): 3.0, ("b", "x"): 1.5}))
    assert decision.verdict == Verdict.CONFIRMED
    assert "0.5" in decision.reason and "b" in decision.reason
    assert decision.witness is None


def test_none_hold_is_refuted_with_the_closest_case_as_witness():
    """Every case below: refuted, the witness is the case nearest to holding."""
    decision = decide_sweep(_cases({("a", "x"): 0.2, ("b", "x"): 0.9}))
    assert decision.verdict == Verdict.REFUTED
    assert decision.witness.point == {"setting": "b", "reading": "x"}
    assert decision.witness.derived == "0.9"


def test_some_hold_is_evidence_naming_where():
    """A mixed sweep is evidence and the reason says at which settings each reading holds."""
    decision = decide_sweep(
        _cases({("a", "x"): 2.0, ("b", "x"): 0.5, ("a", "y"): 0.5, ("b", "y"): 0.5})
    )
    assert decision.verdict == Verdict.EVIDENCE
    assert "x: holds at a" in decision.reason
    assert "y: holds at no setting" in decision.reason


def test_the_supported_reading_refutes_when_it_fails_everywhere():
    """A reading the paper's words support, failing at every setting, refutes its part whatever
    the other reading gives (reported beside it); confirming still needs every reading."""

    def cases(supported: float, other: float) -> list[Case]:
        return [Case(s, "order", supported, 1.0, supported=True) for s in ("T = 0.5", "T = 1")] + [
            Case(s, "shape", other, 1.0) for s in ("T = 0.5", "T = 1")
        ]

    refuted = decide_sweep(cases(0.5, 2.0))
    assert refuted.verdict == Verdict.REFUTED
    assert refuted.witness.point["reading"] == "order"
    assert "paper's words support" in refuted.reason and "shape: holds at every setting" in (
        refuted.reason
    )
    assert decide_sweep(cases(2.0, 0.5)).verdict == Verdict.EVIDENCE  # not confirmed
    assert decide_sweep(cases(2.0, 2.0)).verdict == Verdict.CONFIRMED
    mixed = cases(2.0, 0.5)[:1] + cases(0.5, 0.5)[1:]
    assert decide_sweep(mixed).verdict == Verdict.EVIDENCE  # holds at one setting


def test_no_setting_makes_the_conjunction_true_is_refuted():
    """Parts decided at one declared setting (an unprinted heading) are one experiment: when at
    each heading some part fails, no heading makes the statement true, though each part holds
    at some heading; one heading where every part holds keeps it evidence."""

    def cases(a: tuple[float, float], b: tuple[float, float]) -> list[Case]:
        return [
            Case(s, "level", v, 1.0, part="A") for s, v in zip(("pi/2", "0"), a, strict=True)
        ] + [Case(s, "spread", v, 1.0, part="B") for s, v in zip(("pi/2", "0"), b, strict=True)]

    crossed = decide_sweep(cases((2.0, 0.5), (0.5, 2.0)))
    assert crossed.verdict == Verdict.REFUTED
    assert "no setting of the sweep makes the conjunction true" in crossed.reason
    assert crossed.witness.point["setting"] in ("pi/2", "0")
    assert decide_sweep(cases((2.0, 0.5), (2.0, 0.5))).verdict == Verdict.EVIDENCE
    apart = [
        Case("T = 1, (a)", "x", 2.0, 1.0, part="A"),
        Case("T = 1, (b)", "x", 0.5, 1.0, part="B"),
    ]
    assert decide_sweep(apart + [Case("T = 2, (b)", "x", 2.0, 1.0, part="B")]).verdict == (
        Verdict.EVIDENCE
    )  # no setting shared by the parts: each part decided on its own


def test_sense_below_and_margins():
    """A '<' case holds below its threshold; the margin is positive on the holding side."""
    case = Case("s", "r", 0.3, 0.5, "<")
    assert case.holds and case.margin == pytest.approx(0.2)
    assert not Case("s", "r", 0.7, 0.5, "<").holds
    with pytest.raises(ClaimsError, match="sense"):
        Case("s", "r", 1.0, 0.0, ">=")
    with pytest.raises(ClaimsError, match="at least one"):
        decide_sweep([])


def test_the_table_is_in_the_outcome():
    """sweep_outcome puts one table row per case in the details, header first."""
    cases = _cases({("a", "x"): 2.0, ("b", "x"): 0.5})
    outcome = sweep_outcome(cases, "method")
    table = outcome.details["sweep table"]
    assert len(table) == 3 and table[0].startswith("setting")
    assert outcome.verdict == Verdict.EVIDENCE


@given(
    st.lists(st.floats(-5, 5, allow_nan=False), min_size=1, max_size=6),
    st.integers(0, 5),
)
def test_restricting_a_confirmed_range_never_refutes(values, keep):
    """A sub-range of a confirmed sweep is confirmed; of any sweep, refuted only if all fail."""
    cases = [Case(f"s{i}", "r", v, 0.0) for i, v in enumerate(values)]
    full = decide_sweep(cases).verdict
    part = decide_sweep([cases[keep % len(cases)]]).verdict
    if full == Verdict.CONFIRMED:
        assert part == Verdict.CONFIRMED
    if full == Verdict.REFUTED:
        assert part == Verdict.REFUTED
    for subset in itertools.combinations(cases, min(2, len(cases))):
        sub = decide_sweep(list(subset)).verdict
        assert not (full == Verdict.CONFIRMED and sub == Verdict.REFUTED)
