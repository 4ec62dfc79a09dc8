"""Tests of the claims registered for issue 12, each decided over its declared ranges.

For every claim, one declared setting alone reproduces its rows of the full sweep
table, so changing a setting inside its range cannot turn ``confirmed`` into
``refuted``; and each check notices a deliberately wrong statement or model.
"""

from __future__ import annotations

import math

import pytest
import sympy as sp

from kalman.checks import amplification, inaccessibility, non_monotonicity, units
from kalman.claims.registry import Verdict, load_registry
from kalman.errors import ClaimsError
from kalman.systems.faxen import faxen_velocities, poiseuille_flow, shear_flow
from kalman.systems.models import swimmer_in_shear


@pytest.fixture(scope="module")
def registry():
    return load_registry()


def _rows(outcome) -> list[str]:
    return list(outcome.details["sweep table"][1:])


def _sub_sweep(full, part) -> None:
    """``part`` is a restriction of ``full``: its rows are full's rows, and no verdict flips."""
    assert set(_rows(part)) <= set(_rows(full))
    if full.verdict == Verdict.CONFIRMED:
        assert part.verdict == Verdict.CONFIRMED
    if full.verdict == Verdict.REFUTED:
        assert part.verdict == Verdict.REFUTED


def _one_horizon(printed, keep):
    return tuple(p for p in printed if not p.startswith(r"t\in") or keep in p)


# -- Section 4.3 ------------------------------------------------------------------------------


def test_amplification_elsewhere_is_proved_for_every_y0(registry):
    """Exact limit with y0 symbolic: independent of y0, amplified under all three flows."""
    claim = registry.get("amplification-elsewhere")
    model = swimmer_in_shear()
    full = amplification.decide_amplification_elsewhere(model, claim.data, claim.printed_latex)
    assert full.verdict == Verdict.CONFIRMED
    assert full.details["the limit is independent of y0 (exact)"] == "yes"
    assert full.details["square wave eq:noisy_flow: amplification"] == "67.29 %"
    one = {**claim.data, "constant_shears": "1"}
    _sub_sweep(full, amplification.decide_amplification_elsewhere(model, one, claim.printed_latex))


def test_amplification_as_diffusion_rows_and_a_wrong_number(registry):
    """kappa - 1 is 180 %, not 65 %: that part fails everywhere (refuted), a printed 180 % holds."""
    claim = registry.get("amplification-as-diffusion")
    full = amplification.decide_as_diffusion(claim.data, claim.printed_latex)
    assert full.verdict == Verdict.REFUTED
    assert not any(r.endswith("holds") for r in _rows(full) if "kappa - 1 -" in r)
    assert "179.9 %" in full.conclusion
    part = amplification.decide_as_diffusion(
        {**claim.data, "diffusions": "1e-4"}, claim.printed_latex
    )
    _sub_sweep(full, part)
    other = amplification.decide_as_diffusion(claim.data, claim.printed_latex[:3] + ("180\\%",))
    assert any(r.endswith("holds") for r in _rows(other) if r.startswith("D -> 0"))


def test_effective_diffusion_inverts_the_straight_variance():
    """kappa solves sigma^2(no flow, kappa D) = target; a spread beyond the maximum has none."""
    from kalman.stochastic.small_noise import D, T, straight_swimming_variance

    variance = sp.lambdify(D, straight_swimming_variance().subs(T, 5 * sp.pi), "mpmath")
    target = float(variance(2.5e-3))
    assert amplification.effective_diffusion(target, 1e-3, 5 * math.pi) == pytest.approx(2.5)
    assert math.isnan(amplification.effective_diffusion(1e6, 1e-3, 5 * math.pi))


# -- Section 3 --------------------------------------------------------------------------------


def test_heading_bounds_found_from_the_equations():
    """y' = sin(theta) is largest at pi/2 and smallest at -pi/2; nothing is bounded at pi/4."""
    model = swimmer_in_shear()
    (upper,) = inaccessibility.heading_bounds(model, "theta", sp.pi / 2)
    assert (upper.coordinate, upper.sense) == ("y", "<=")
    (lower,) = inaccessibility.heading_bounds(model, "theta", -sp.pi / 2)
    assert lower.sense == ">="
    assert inaccessibility.heading_bounds(model, "theta", sp.pi / 4) == []
    with pytest.raises(ClaimsError, match="not a state"):
        inaccessibility.heading_bounds(model, "phi", 0)


def test_inaccessibility_panel_d_alone_is_confirmed(registry):
    """Panel (d) is proved and second order: confirmed; with (e) the sweep is evidence."""
    claim = registry.get("nonlinear-partial-inaccessibility")
    data = {**claim.data, "count": "12"}
    model = swimmer_in_shear()
    full = inaccessibility.decide_inaccessibility(model, data, claim.printed_latex)
    assert full.verdict == Verdict.EVIDENCE
    part = inaccessibility.decide_inaccessibility(model, data, claim.printed_latex[:1])
    assert part.verdict == Verdict.CONFIRMED
    _sub_sweep(full, part)
    wrong = inaccessibility.decide_inaccessibility(model, data, (r"\vec{z}(0) = [0,0,\pi/4]^T",))
    assert wrong.verdict == Verdict.REFUTED


# -- Section 4.2 ------------------------------------------------------------------------------


def test_symmetry_broken_one_shape(registry):
    """One declared shape alone reproduces its rows; every shape breaks Appendix E's symmetry."""
    claim = registry.get("symmetry-broken-elongated")
    model = swimmer_in_shear()
    full = non_monotonicity.decide_symmetry_broken(model, claim.data, claim.printed_latex)
    appendix = [r for r in _rows(full) if r.startswith(r"t\in[0,3\pi") and "r = " in r]
    assert appendix and all(r.endswith("holds") for r in appendix)
    part = non_monotonicity.decide_symmetry_broken(
        model, {**claim.data, "shapes": "1.7"}, claim.printed_latex
    )
    assert set(_rows(part)) - set(_rows(full)) == {
        r for r in _rows(part) if "all r" in r
    }  # the range over one shape is a new row (zero spread)
    sphere = {**claim.data, "shapes": "1"}
    out = non_monotonicity.decide_symmetry_broken(model, sphere, claim.printed_latex)
    assert out.verdict == Verdict.REFUTED


def test_symmetry_broken_needs_the_spheres_symmetry(registry):
    """The statement breaks the sphere's mirror symmetry: over the Appendix E horizon the
    sphere's path has it (within the rounding floor), over a horizon where it has none the
    part fails, and with both printed horizons changed so the claim is refuted."""
    claim = registry.get("symmetry-broken-elongated")
    model = swimmer_in_shear()
    full = non_monotonicity.decide_symmetry_broken(model, claim.data, claim.printed_latex)
    sphere = [r for r in _rows(full) if "the symmetry to break" in r]
    assert [r.rsplit(" | ", 1)[1] for r in sphere] == ["holds", "fails"]
    assert full.verdict == Verdict.EVIDENCE
    printed = list(claim.printed_latex)
    printed[2] = r"t\in[0,4\pi+2t^{\star}]"
    out = non_monotonicity.decide_symmetry_broken(model, claim.data, printed)
    assert out.verdict == Verdict.REFUTED, out.reason
    assert out.witness.point["reading"].startswith("the symmetry to break")


def test_initial_rotation_one_horizon_and_the_printed_angle(registry):
    """Either horizon alone gives rows of the full table; 30 deg is rounded to 10 (+-5 deg)."""
    claim = registry.get("overshoot-initial-rotation")
    model = swimmer_in_shear()
    full = non_monotonicity.decide_initial_rotation(model, claim.data, claim.printed_latex)
    assert full.verdict == Verdict.REFUTED  # the sustained offset is 14 to 16 deg, not 30
    assert full.details["S3, other reading (the peak offset over the latter portion)"].startswith(
        "peak: confirmed"
    )
    part = non_monotonicity.decide_initial_rotation(
        model, claim.data, _one_horizon(claim.printed_latex, "5\\pi")
    )
    _sub_sweep(full, part)
    assert non_monotonicity.printed_degrees([r"\SI{30}{\degree}"]) == (30.0, (5.0, 0.5))
    assert non_monotonicity.printed_degrees([r"\SI{15}{\degree}"]) == (15.0, (2.5, 0.5))
    printed = tuple(p.replace("30", "15") if "degree" in p else p for p in claim.printed_latex)
    other = non_monotonicity.decide_initial_rotation(model, claim.data, printed)
    assert any(r.endswith("holds") for r in _rows(other) if r.split(" | ")[1].startswith("S3"))


# -- Appendix B and D -------------------------------------------------------------------------


def test_faxen_translation_matches_the_library_at_unit_semi_axis():
    """The general-a law at a = 1 is the library's; shear is a-free, Poiseuille is not."""
    for flow in (shear_flow(), poiseuille_flow()):
        general = units.faxen_translation(flow)
        library = faxen_velocities(flow).U
        assert sp.simplify(units._same_symbols(general.subs(units.a, 1), library) - library) == (
            sp.zeros(3, 1)
        )
    assert units.a not in units.faxen_translation(shear_flow()).free_symbols
    assert units.a in units.faxen_translation(poiseuille_flow()).free_symbols


def test_units_claim_reads_the_printed_range_and_bound(registry):
    """The check reads [-e, e] and 5 from the printed text; a range [-2e, 2e] is refuted."""
    claim = registry.get("appendix-b-units")
    assert units.printed_bound(claim.printed_latex) == 5.0
    from kalman.claims.registry import registered_check

    outcome = registered_check(claim.check)(claim, claim.printed_latex)
    assert outcome.verdict == Verdict.CONFIRMED_UP_TO_CONVENTION
    assert "2.5" in outcome.reason
    wide = tuple(p.replace("[-e,e]", "[-2*e,2*e]") for p in claim.printed_latex)
    refuted = registered_check(claim.check)(claim, wide)
    assert refuted.verdict == Verdict.REFUTED
    assert "semi-major axis 2" in refuted.reason


NEW = (
    "amplification-elsewhere",
    "amplification-as-diffusion",
    "nonlinear-partial-inaccessibility",
    "early-switch-off-shorter-paths",
    "symmetry-broken-elongated",
    "overshoot-initial-rotation",
    "appendix-b-units",
)


def test_the_new_claims_are_registered_with_their_ranges(registry):
    """Each new claim has a registered check and states its declared ranges and readings."""
    from kalman.claims.registry import registered_check

    for claim_id in NEW:
        claim = registry.get(claim_id)
        assert registered_check(claim.check)
        assert claim.assumptions and claim.printed_latex


def test_the_new_transcriptions_are_in_the_paper(registry):
    """Every printed formula of the new claims occurs in the paper's source (whitespace aside)."""
    from pathlib import Path

    from kalman.claims.source_match import paper_transcription_problems

    seed = Path(__file__).resolve().parents[3] / "shared" / "seed" / "000_887f87a3c2a62c23.txt"
    if not seed.exists():
        pytest.skip("the paper's source is not next to the project")
    problems = paper_transcription_problems(registry, seed.read_text(encoding="utf-8"))
    assert [p for p in problems if p[0] in NEW] == []
