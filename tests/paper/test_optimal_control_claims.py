"""Tests of the minimum-time claims (``checks/optimal_control``) and of their two figures."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import kalman.mintime.family_cache as family_cache
from kalman.checks.figures import care_needed, figure_specs, orientation
from kalman.claims.registry import Verdict, load_registry, registered_check
from kalman.errors import ClaimsError

IDS = ("robustness-asymmetry", "orientation-min-time", "command-law-numerics")


@pytest.fixture(scope="module")
def registry():
    """The embedded claims registry."""
    return load_registry()


@pytest.fixture
def small_grids(monkeypatch):
    """Figure 3 on r in {1, 1.5, 2} and Appendix D on four headings, with empty caches."""
    monkeypatch.setattr(care_needed, "ASPECT_RATIOS", (1.0, 1.5, 2.0))
    small = care_needed.Figure3Setup(aspect_ratios=(1.0, 1.5, 2.0))
    monkeypatch.setattr(care_needed, "DEFAULT_SETUP", small)
    monkeypatch.setattr(care_needed, "_DATA", {})
    monkeypatch.setattr(family_cache, "_SOLVED", {})
    headings = (0.0, 3 * math.pi / 8, math.pi, 3 * math.pi / 2)
    monkeypatch.setattr(orientation, "HEADINGS", headings)
    monkeypatch.setattr(orientation, "_DATA", {})
    monkeypatch.setattr(orientation, "_LITERAL", {})
    return headings


def _with_data(claim, **changes):
    return dataclasses.replace(claim, data={**claim.data, **changes})


def _run(claim):
    return registered_check(claim.check)(claim, claim.printed_latex)


def test_claims_are_registered(registry) -> None:
    """The three claims load, with their checks registered and budgets set."""
    for claim_id in IDS:
        claim = registry.get(claim_id)
        assert registered_check(claim.check)
        assert 0 < claim.budget_seconds <= 300
        assert claim.assumptions


def _rows(outcome, setting: str) -> list[str]:
    return [r for r in outcome.details["sweep table"][1:] if r.startswith(setting + " |")]


def test_robustness_sweep_decomposes_by_heading(registry, small_grids) -> None:
    """Each declared heading alone reproduces its rows of the full sweep: no verdict can flip."""
    claim = _with_data(registry.get("robustness-asymmetry"), grid_points="3")
    full = _run(claim)
    assert len(full.details["sweep table"]) == 1 + 4 * 4
    for text in ("pi/2", "0", "pi/4", "3*pi/4"):
        alone = _run(_with_data(claim, initial_headings=text))
        assert alone.details["sweep table"][1:] == _rows(full, f"theta_0 = {text}")
        if full.verdict == Verdict.CONFIRMED:
            assert alone.verdict == Verdict.CONFIRMED
    assert "theta_0 = pi/2: minimum time, r = 1.5" in full.details


def test_robustness_reads_the_printed_level(registry, small_grids) -> None:
    """The level comes from the printed y\\approx1.4; its tolerance from the grid it was rounded to."""
    from kalman.checks.optimal_control import printed_level

    claim = _with_data(registry.get("robustness-asymmetry"), grid_points="3")
    assert printed_level(claim.printed_latex, claim.id) == (1.4, pytest.approx(0.05))
    moved = tuple(p.replace("1.4", "0.40") for p in claim.printed_latex)
    assert printed_level(moved, claim.id) == (0.4, pytest.approx(0.025))  # 0.40: a multiple of 0.05
    out = registered_check(claim.check)(claim, moved)
    assert any("y = 0.4" in r for r in out.details["sweep table"])


def test_robustness_printed_target_is_the_target(registry, small_grids) -> None:
    """A printed target (1, 3) is the one the policies are computed for; junk is refused."""
    claim = _with_data(registry.get("robustness-asymmetry"), grid_points="3")
    printed = tuple(p.replace("(1,2)", "(1,3)") for p in claim.printed_latex)
    moved = registered_check(claim.check)(claim, printed)
    assert "target (1, 3)" in moved.details["printed settings changed"]
    assert moved.details != _run(claim).details
    junk = tuple(p.replace("(1,2)", "(x^2+7,2)") for p in claim.printed_latex)
    with pytest.raises(ClaimsError, match="unknown symbol"):
        registered_check(claim.check)(claim, junk)


def test_orientation_sweep_by_heading_reading(registry, small_grids, monkeypatch) -> None:
    """Confirmed on four headings; each heading reading alone too; a wrong singular u is caught."""
    import kalman.checks.appendix_d as module

    claim = _with_data(registry.get("orientation-min-time"), headings=str(len(small_grids)))
    out = _run(claim)
    assert out.verdict == Verdict.CONFIRMED
    for reading in ("literal", "2*pi", "pi"):
        alone = _run(_with_data(claim, heading_readings=reading))
        assert alone.verdict == Verdict.CONFIRMED
    times = out.details["r = 1.5, theta_f modulo 2*pi: minimal times"]
    assert len(times) == len(small_grids)
    assert all(len(t.split(": ")[1].replace(".", "").lstrip("0")) >= 12 for t in times)
    monkeypatch.setattr(module, "singular_control_value", lambda: 1.0)
    assert _run(claim).verdict != Verdict.CONFIRMED


def test_early_switch_off_decomposes_by_heading(registry, small_grids) -> None:
    """Kendall's tau per heading: each heading alone reproduces its rows of the full sweep."""
    claim = registry.get("early-switch-off-shorter-paths")
    full = _run(claim)
    assert len(full.details["sweep table"]) == 1 + 4 * 4
    alone = _run(_with_data(claim, initial_headings="pi/2"))
    assert alone.details["sweep table"][1:] == _rows(full, "theta_0 = pi/2")


def test_switch_off_times_of_an_arc_sequence(small_grids) -> None:
    """The first u = 0 arc starts at the end of the first bang; the last bang ends at T."""
    from kalman.checks.optimal_control import switch_off_times

    solution = care_needed.care_needed_solutions().solutions[1]
    assert [a.control for a in solution.arcs] == [-1.0, 0.0, 1.0]
    first, last = switch_off_times(solution)
    arcs = solution.arcs
    assert first == pytest.approx(arcs[0].duration) and last == pytest.approx(solution.T)


def test_decisions_figure_plots_the_swept_data(small_grids) -> None:
    """The decision figure draws exactly the spread ratios, minimal times and amplifications."""
    from kalman.checks.figures import decisions

    data = decisions.FIGURE.compute(lambda done, total: None)
    fig = decisions.FIGURE.draw(data)
    lines_a, lines_b = _lines(fig.axes[0]), _lines(fig.axes[1])
    for i in range(len(data.headings)):
        drawn = lines_a[f"ratio-{i}"]
        assert _same(drawn, np.column_stack([data.levels, data.spread_ratios[i]]))
    for i in range(len(data.periods)):
        expected = np.column_stack([data.theta_f[i] / math.pi, data.minimum_times[i]])
        assert _same(lines_b[f"times-{i}"], expected)
        assert not _same(lines_b[f"times-{i}"], expected + 1e-6)
    full = orientation.orientation_solutions(1.5)
    assert data.minimum_times[0].min() == pytest.approx(min(s.T for s in full.solutions))
    lines_c = _lines(fig.axes[2])
    assert _same(
        lines_c["sigma"], np.column_stack([data.diffusions, 100 * data.sigma_amplification])
    )
    assert _same(
        lines_c["variance"],
        np.column_stack([data.diffusions, 100 * data.variance_amplification]),
    )
    assert data.limits[0] == pytest.approx(0.6729454865, abs=1e-9)


def test_command_law_check_fails_for_a_wrong_singular_control(registry, small_grids, monkeypatch):
    """With u = 0 from singular_control the optima pass; a pretended u_s = 1 refutes."""
    claim = registry.get("command-law-numerics")
    import kalman.checks.command_law_numerics as module

    assert _run(claim).verdict == Verdict.EVIDENCE
    monkeypatch.setattr(module, "singular_control_value", lambda: 1.0)
    assert _run(claim).verdict == Verdict.REFUTED


def test_figures_are_registered() -> None:
    """Both figures are found by figure_specs with the paper's labels."""
    labels = {spec.name: spec.label for spec in figure_specs()}
    assert labels["care_needed"] == "fig:care_needed"
    assert labels["orientation"] == "fig:orientation"


def _lines(ax) -> dict[str, np.ndarray]:
    return {line.get_gid(): line.get_xydata() for line in ax.get_lines() if line.get_gid()}


def _same(drawn: np.ndarray, expected: np.ndarray) -> bool:
    return drawn.shape == expected.shape and np.allclose(
        drawn, expected, rtol=0, atol=1e-12, equal_nan=True
    )


def test_care_needed_figure_plots_the_computed_data(small_grids) -> None:
    """Every path and inset control of both panels is the computed array; a shifted one is not."""
    calls = []
    data = care_needed.FIGURE.compute(lambda done, total: calls.append((done, total)))
    assert calls and calls[-1][0] == calls[-1][1]
    fig = care_needed.FIGURE.draw(data)
    panel_a, panel_b = fig.axes[0], fig.axes[1]
    lines_a, lines_b = _lines(panel_a), _lines(panel_b)
    for i in range(data.aspect_ratios.size):
        assert _same(lines_a[f"path-{i}"], data.path_a[i])
        assert _same(lines_b[f"path-{i}"], data.path_b[i])
        assert not _same(lines_b[f"path-{i}"], data.path_b[i] + 1e-3)
    inset_a, inset_b = _lines(panel_a.child_axes[0]), _lines(panel_b.child_axes[0])
    assert set(inset_a) == {f"control-{data.nominal}"}
    for i in range(data.aspect_ratios.size):
        expected = np.column_stack([data.control_t[i], data.control_u[i]])
        assert _same(inset_b[f"control-{i}"], expected)
    nominal = np.column_stack([data.control_t[data.nominal], data.control_u[data.nominal]])
    assert _same(inset_a[f"control-{data.nominal}"], nominal)
    assert data.minimum_times[data.nominal] == pytest.approx(2.0106804262, abs=1e-9)


def test_orientation_figure_plots_the_computed_data(small_grids) -> None:
    """Paths, controls and the dashed minimal times are exactly the computed data."""
    data = orientation.FIGURE.compute(lambda done, total: None)
    fig = orientation.FIGURE.draw(data)
    lines_a, lines_b = _lines(fig.axes[0]), _lines(fig.axes[1])
    for i in range(data.headings.size):
        assert _same(lines_a[f"path-{i}"], data.paths[i])
        expected = np.column_stack([data.control_t[i], data.control_u[i]])
        assert _same(lines_b[f"control-{i}"], expected)
        assert np.all(lines_b[f"time-{i}"][:, 0] == data.minimum_times[i])
        assert not np.all(lines_b[f"time-{i}"][:, 0] == data.minimum_times[i] + 1e-6)
    assert np.allclose(data.paths[:, -1], data.target, atol=1e-9)


@pytest.mark.slow
def test_the_registered_claims_run(registry_results) -> None:
    """The full claims: Appendix D confirmed, the command law evidence, Figure 3 evidence
    (from the session's run of the registry, ``registry_results`` in conftest.py)."""
    outcomes = {r.claim.id: r.outcome for r in registry_results if r.claim.id in IDS}
    assert sorted(outcomes) == sorted(IDS)
    assert outcomes["orientation-min-time"].verdict == Verdict.CONFIRMED
    assert outcomes["command-law-numerics"].verdict == Verdict.EVIDENCE
    assert outcomes["robustness-asymmetry"].verdict == Verdict.EVIDENCE
    details = outcomes["robustness-asymmetry"].details
    for r in (1, 1.25, 1.5, 1.75, 2):
        assert len(details[f"theta_0 = pi/2: minimum time, r = {r:g}"].replace(".", "")) >= 12
