"""Zermelo's problem in a linear shear with free headings: one singular arc, decided by computation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from kalman.claims.paper import installed_papers
from kalman.claims.registry import Verdict, load_registry, registered_check
from kalman.textbook.systems import zermelo_shear
from kalman.textbook.zermelo import one_arc_transfers


@pytest.fixture(scope="module")
def claim():
    return load_registry(paper=installed_papers()["textbook"]).get("zermelo-shear-free-headings")


def decide(claim, printed=None, **data):
    if data:
        claim = dataclasses.replace(claim, data={**claim.data, **data})
    return registered_check(claim.check)(claim, tuple(printed or claim.printed_latex))


def test_one_arc_transfers_find_the_exact_bang_arc():
    """u = -1 from heading 0: x = sin t, y = 0, so (1, 0) is reached at t = pi/2."""
    roots = one_arc_transfers(
        zermelo_shear(), -1, {"x": 0.0, "y": 0.0, "theta": 0.0}, {"x": 1.0, "y": 0.0}, "theta"
    )
    assert any(abs(h) < 1e-6 and T == pytest.approx(math.pi / 2, abs=1e-5) for h, T in roots)


def test_the_free_heading_optimum_is_one_singular_arc(claim):
    """Evidence, not a proof: a grid of one-arc transfers and a certified (necessary) extremal."""
    outcome = decide(claim)
    assert outcome.verdict == Verdict.EVIDENCE, outcome.reason
    assert outcome.reason.startswith("Zermelo with free headings: evidence, not a proof")
    assert "one singular arc" in outcome.reason and "p_theta = 0 at both ends" in outcome.reason


def test_a_wrong_control_law_is_refuted(claim):
    outcome = decide(claim, [r"u = \cos^2\theta"])
    assert outcome.verdict == Verdict.REFUTED and outcome.witness is not None


@pytest.mark.parametrize("arcs", [["min"], ["max"], ["max", "singular"]])
def test_a_wrong_structure_is_not_confirmed(claim, arcs):
    """Another structure is never confirmed: the fastest transfer found is one singular arc."""
    outcome = decide(claim, arcs=arcs)
    assert outcome.verdict == Verdict.INCONCLUSIVE
    assert "the fastest transfer found is one singular arc" in outcome.reason


@pytest.mark.parametrize("printed", [r"u_s = \cos^2\theta", r"\cos^2\theta = u_s"])
def test_a_wrong_law_is_refuted_with_the_printed_value_as_printed(printed):
    """The witness gives the printed formula's value as printed and the derived one as derived."""
    import sympy as sp

    from kalman.textbook.reading import decide
    from kalman.textbook.singular import U_S

    theta = zermelo_shear().states[2]
    outcome = decide(printed, {U_S: sp.sin(theta) ** 2}, what="singular control")
    assert outcome.verdict == Verdict.REFUTED
    at = float(sp.Rational(outcome.witness.point["theta"]))
    assert float(outcome.witness.printed) == pytest.approx(math.cos(at) ** 2, rel=1e-5)
    assert float(outcome.witness.derived) == pytest.approx(math.sin(at) ** 2, rel=1e-5)
