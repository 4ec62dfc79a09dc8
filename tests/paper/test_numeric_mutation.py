"""The numerical claims read what they print: the mutation harness held (issue 23).

The full harness is ``benchmarks/numeric_mutation.py``; its last ``--write`` run is the
committed report ``benchmarks/numeric_mutation.json``.  Here the report must be the corpus
the generators make now (every claim, every variant), add up and hold the kill rate, and
a sample of it, re-run, must give what it records; a few mutants of the cheap claims must
be refuted, their rewrites keep the verdict, the Appendix E set-up is read, and junk in any
printed formula of any registered claim is refused in one line or refuted.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from kalman.claims.registry import load_registry


def _harness():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "numeric_mutation.py"
    spec = importlib.util.spec_from_file_location("kalman_numeric_mutation", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


HARNESS = _harness()
CLAIMS = {c.id: c for c in HARNESS.numeric_claims()}
EVERY_CLAIM = {c.id: c for c in load_registry().claims if c.printed_latex}


def _replaced(claim_id: str, k: int, text: str) -> tuple[str, ...]:
    printed = CLAIMS[claim_id].printed_latex
    return printed[:k] + (text,) + printed[k + 1 :]


def _verdict(claim_id: str, texts) -> tuple[int, str, str]:
    code, verdict, reason, *_ = HARNESS.run_printed(claim_id, texts)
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


@pytest.mark.parametrize(
    ("k", "text"),
    [(0, r"(x(0),y(0),\theta(0)) = (6.0635, -3.0989, 3.5725)"), (1, r"t^{\star}=4.5742")],
)
def test_the_appendix_e_set_up_is_read(k, text):
    """Section 4.2 keeps the Appendix E set-up "fixed throughout" for its figures; a statement
    printed with another initial state or t* is run there (the sphere too), not refused."""
    claim_id = "overshoot-initial-rotation"
    _, _, registered = _verdict(claim_id, CLAIMS[claim_id].printed_latex)
    code, verdict, reason = _verdict(claim_id, _replaced(claim_id, k, text))
    assert code == 0 and verdict and reason != registered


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
    beyond = {
        text: [t for kind, t in HARNESS.setting_mutants(text) if kind == "beyond precision"]
        for text in ("65\\%", "y\\approx1.4", r"\SI{30}{\degree}", "r=1.5")
    }
    assert beyond == {
        "65\\%": ["55\\%"],  # 75 % is the leading-digit mutant already
        "y\\approx1.4": ["y\\approx1.2", "y\\approx1.6"],
        r"\SI{30}{\degree}": [r"\SI{10}{\degree}", r"\SI{50}{\degree}"],
        "r=1.5": [],  # a setting, not a printed result
    }
    exchanged = list(HARNESS.exchanges(("r=1.1", "t^{\\star}=3", "r=1.7")))
    assert exchanged == [("exchanged settings", 1, ("r=1.7", "t^{\\star}=3", "r=1.1"))]
    assert (
        dict(HARNESS.rewrites(r"t^{\star}=3.5742"))["fraction"] == r"t^{\star}=\frac{17871}{5000}"
    )
    assert dict(HARNESS.rewrites(r"\SI{10}{\micro\metre}"))["unit"] == r"\SI{0.01}{\milli\metre}"


@pytest.mark.parametrize("claim_id", sorted(EVERY_CLAIM))
def test_junk_in_any_formula_is_refused(claim_id):
    """x^2+7 in place of any printed formula (or of an entry of it) of any registered claim,
    numerical or analytic, exits 2 with one line or is refuted."""
    for kind, k, texts in HARNESS.variants(EVERY_CLAIM[claim_id].printed_latex, HARNESS.junk):
        code, verdict, reason = _verdict(claim_id, texts)
        assert code == 2 or verdict == "refuted", (kind, k, verdict, reason)
        if code == 2:
            assert reason and "\n" not in reason


# The committed report of the full harness (``--write``): it is today's corpus, it holds the
# kill rate, and a sample of it is what the checks give now.

REPORT = HARNESS.load_report()
#: the shares of counted setting mutants killed, and killed or refused in one line, that the
#: report must hold, raw and over the mutants not shown equivalent (the figures of the last
#: full run, rounded down; raise them with it)
KILLED = 0.37
KILLED_OR_REFUSED = 0.58
NON_EQUIVALENT_KILLED = 0.57
NON_EQUIVALENT_KILLED_OR_REFUSED = 0.90
#: the sample re-run live: (claim, bucket, index in the bucket), cheap claims only
SAMPLE = (
    ("nonmonotone-closed-orbit", "mutants", 0),
    ("overshoot-initial-rotation", "mutants", 0),
    ("overshoot-initial-rotation", "mutants", 5),
    ("appendix-b-units", "mutants", 0),
    ("appendix-b-units", "rewrites", 0),
    ("noise-amplification", "mutants", 5),  # [0, 6 pi]: 68.05 %, refuted on the limit
    ("noise-amplification", "mutants", 8),  # 55 %: a result moved beyond its precision
)


def _corpus(claim_id: str, bucket: str) -> list[tuple[str, int, str]]:
    printed = CLAIMS[claim_id].printed_latex
    made = {
        "mutants": HARNESS.mutant_variants(printed),
        "rewrites": HARNESS.variants(printed, HARNESS.rewrites),
        "junk": HARNESS.variants(printed, HARNESS.junk),
    }[bucket]
    return [(kind, k, texts[k - 1]) for kind, k, texts in made]


@pytest.mark.parametrize("claim_id", sorted(CLAIMS))
def test_the_committed_report_is_todays_corpus(claim_id):
    """Every numerical claim is in the report with its printed formulas as registered, and the
    report ran exactly the mutants, rewrites and junk the generators make of them now."""
    entry = REPORT["claims"][claim_id]
    assert entry["printed"] == list(CLAIMS[claim_id].printed_latex)
    for bucket in ("mutants", "rewrites", "junk"):
        ran = [(e["kind"], e["formula"], e["text"]) for e in entry[bucket]]
        assert ran == _corpus(claim_id, bucket), bucket


def test_the_committed_report_holds_the_kill_rate():
    """The report's totals are its entries', every rewrite keeps its verdict, all junk is
    refused or refuted, and the setting mutants are killed or refused at the held rate."""
    claims = REPORT["claims"]
    assert REPORT["totals"] == HARNESS.totals(claims)
    t = REPORT["totals"]
    assert t["accepted"] == t["rewrites"] > 0 and t["junk_ok"] == t["junk"] > 0
    assert t["killed"] + t["refused"] + t["survived"] == t["mutants"]
    assert t["counted_killed"] / t["counted"] >= KILLED
    assert (t["counted_killed"] + t["counted_refused"]) / t["counted"] >= KILLED_OR_REFUSED
    rest = t["non_equivalent"]
    assert rest + sum(t["equivalent"].values()) == t["counted"]
    assert t["non_equivalent_killed"] / rest >= NON_EQUIVALENT_KILLED
    assert (
        t["non_equivalent_killed"] + t["non_equivalent_refused"]
    ) / rest >= NON_EQUIVALENT_KILLED_OR_REFUSED
    assert t["beyond_precision"] > 0
    for claim_id, entry in claims.items():
        for e in entry["mutants"]:
            # an equivalent mutant carries the argument computed for it, and only a survivor
            assert e["equivalent"] == HARNESS.equivalence(
                e, entry["printed"], entry["registered"], entry["registered_cases"]
            ), e["text"]
            assert not e["equivalent"] or (
                e["outcome"] == "survived" and e["equivalent"]["argument"]
            )
            if e["kind"] == "beyond precision":
                assert e["outcome"] != "survived" or entry["registered"] == "refuted", e
            expected = (
                "killed"
                if e["verdict"] == "refuted"
                or (e["verdict"] == "inconclusive" and not e["reason"].startswith("check raised"))
                else "refused"
                if e["exit"] == 2 and "\n" not in e["reason"].strip()
                else "survived"
            )
            assert e["outcome"] == expected, (claim_id, e["text"])


@pytest.mark.parametrize(("claim_id", "bucket", "index"), SAMPLE)
def test_a_sample_of_the_report_is_current(claim_id, bucket, index):
    """A few entries of the report, re-run now, give the exit status and verdict it records."""
    entry = REPORT["claims"][claim_id][bucket][index]
    texts = _replaced(claim_id, entry["formula"] - 1, entry["text"])
    code, verdict, reason = _verdict(claim_id, texts)
    assert (code, verdict) == (entry["exit"], entry["verdict"]), reason


def test_an_equivalent_mutant_carries_its_argument():
    """A survivor is equivalent by a symmetry proved from the model's field (x occurs in no
    rate; y enters affinely, d f / d y = (u, 0, 0), only in the rate of x) with the
    registered run's numbers, by holding at a mutated setting that is re-run, or by the
    registered verdict with every case of its sweep holding or failing as registered; a
    moved result, a killed mutant or unchanged numbers without a symmetry never are."""
    assert HARNESS.translation_states() == ("x",)
    assert set(HARNESS.shift_states()) == {"x", "y"}
    assert "(u, 0, 0)" in HARNESS.shift_states()["y"]
    printed = ("r=1", r"(x(0),y(0),\theta(0)) = (0,0,\pi/4)", "65\\%")

    def entry(text, unchanged=True, outcome="survived", verdict="evidence", formula=2):
        return dict(
            outcome=outcome,
            unchanged=unchanged,
            table_unchanged=unchanged,
            formula=formula,
            text=text,
            verdict=verdict,
            reason="holds in all 3 cases",
        )

    def why(*args, **kwargs):
        argued = HARNESS.equivalence(entry(*args, **kwargs), printed)
        return argued and argued["class"]

    assert why(r"(x(0),y(0),\theta(0)) = (1,0,\pi/4)") == "symmetry"
    assert why(r"(x(0),y(0),\theta(0)) = (0,1,\pi/4)") == "symmetry"
    assert why(r"(x(0),y(0),\theta(0)) = (0,0,\pi/3)") is None  # theta occurs in the field
    assert why(r"(x(0),y(0),\theta(0)) = (1,0,\pi/4)", False) is None  # numbers changed
    assert why(r"(x(0),y(0),\theta(0)) = (1,0,\pi/4)", outcome="killed") is None
    # a translation needs the sweep table unchanged, a shift along y every number
    moved = dict(entry(r"(x(0),y(0),\theta(0)) = (1,0,\pi/4)", False), table_unchanged=True)
    assert HARNESS.equivalence(moved, printed)["class"] == "symmetry"
    moved = dict(entry(r"(x(0),y(0),\theta(0)) = (0,1,\pi/4)", False), table_unchanged=True)
    assert HARNESS.equivalence(moved, printed) is None
    assert why(r"(x(0),y(0),\theta(0)) = (0,0,\pi/3)", False, verdict="confirmed") == (
        "holds there"
    )
    assert why(r"(x(0),y(0),\theta(0)) = (0,0,\pi/3)", True, verdict="confirmed") is None
    assert why("r=2", True, verdict="confirmed", formula=1) is None  # unchanged, unexplained
    assert why("75\\%", False, verdict="confirmed", formula=3) is None  # a moved result
    # the same verdict with every case holding or failing as registered, the setting re-run
    same = dict(entry("r=2", False, formula=1), cases="+-+")
    assert HARNESS.equivalence(same, printed, "evidence", "+-+")["class"] == "same cases"
    assert HARNESS.equivalence(same, printed, "evidence", "++-") is None  # other cases hold
    # one more case holds and none that held fails: no case lost; one lost: not equivalent
    more = dict(same, cases="+++")
    assert HARNESS.equivalence(more, printed, "evidence", "+-+")["class"] == "no case lost"
    assert HARNESS.equivalence(dict(same, cases="+--"), printed, "evidence", "+-+") is None
    assert HARNESS.equivalence(more, printed, "refuted", "+-+") is None  # another verdict
    assert HARNESS.equivalence(more, printed, "evidence", "+-++") is None  # another sweep
    assert HARNESS.equivalence(same, printed, "refuted", "+-+") is None  # another verdict
    assert HARNESS.equivalence({**same, "unchanged": True}, printed, "evidence", "+-+") is None
    moved = dict(entry("55\\%", False, formula=3), cases="+-+")
    assert HARNESS.equivalence(moved, printed, "evidence", "+-+") is None  # a moved result
