"""Tests of :mod:`kalman.checks.experiments.robustness`, its claims and ``fig:non-monotonicity``."""

from __future__ import annotations

import importlib
import math
from types import SimpleNamespace

import numpy as np
import pytest

from kalman.checks.experiments.nonmonotone import (
    APPENDIX_E_INITIAL_STATE,
    APPENDIX_E_T_STAR,
    nonmonotone_setup,
)
from kalman.checks.experiments.robustness import (
    closure,
    extended_reference,
    mirror_symmetry,
    miss_versus_shape,
    shape_sweep,
    signed_miss,
    switching_policy,
    trajectory_on_grid,
    wrap_angle,
)
from kalman.claims.registry import Claim, Verdict, load_registry, registered_check
from kalman.errors import ClaimsError, ModelError, ParameterError
from kalman.simulation.trajectory import Trajectory, shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

checks = importlib.import_module("kalman.checks.robustness")


def registered(claim_id: str) -> Claim:
    """The registered claim ``claim_id`` (its ``data``, ``printed_latex`` and ``check``)."""
    return load_registry().get(claim_id)


def flipped(system: ControlSystem) -> ControlSystem:
    """The system with the flow's sign reversed (u -> -u in the field): a wrong model."""
    (u,) = system.controls
    return ControlSystem(
        f"{system.name}_flipped",
        system.states,
        system.controls,
        system.parameters,
        system.field.subs(u, -u),
        system.meanings,
    )


@pytest.fixture(scope="module")
def registry():
    return SimpleNamespace(get=registered)


@pytest.fixture(scope="module")
def setup():
    return nonmonotone_setup()


def line(t: np.ndarray, xy: np.ndarray, theta: np.ndarray | None = None) -> Trajectory:
    theta = np.zeros_like(t) if theta is None else theta
    return Trajectory(t, np.column_stack((xy, theta)), ("x", "y", "theta"))


# -- the policy and the measures ------------------------------------------------------


def test_switching_policy_levels():
    """u = +1 before t* + pi, -1 until t* + 2 pi, +1 afterwards (Appendix E)."""
    u = switching_policy(2.0)
    times = np.array([0.0, 2.0 + math.pi - 1e-9, 2.0 + math.pi, 2.0 + 2 * math.pi - 1e-9])
    assert list(u(times)) == [1.0, 1.0, -1.0, -1.0]
    assert u(2.0 + 2 * math.pi) == 1.0 and u(100.0) == 1.0
    assert u.discontinuities() == pytest.approx((2.0 + math.pi, 2.0 + 2 * math.pi))


def test_switching_policy_rejects_bad_period():
    """A non-positive period is refused with a ParameterError."""
    with pytest.raises(ParameterError, match="period"):
        switching_policy(1.0, period=0.0)
    with pytest.raises(ParameterError, match="t_star"):
        switching_policy(-5.0)


def test_wrap_angle():
    """Angles are reduced to (-pi, pi]."""
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert np.allclose(wrap_angle(np.array([0.1 + 2 * math.pi, -0.1])), [0.1, -0.1])


def test_closure_of_a_circle_and_an_arc():
    """A full circle closes (error 0, length 2 pi); a half circle misses by its diameter."""
    s = np.linspace(0.0, 2 * math.pi, 2001)
    full = closure(line(s, np.column_stack((np.cos(s), np.sin(s))), s))
    assert full.planar == pytest.approx(0.0, abs=1e-12)
    assert full.path_length == pytest.approx(2 * math.pi, rel=1e-5)
    assert full.angle == pytest.approx(0.0, abs=1e-12)
    half = closure(line(s / 2, np.column_stack((np.cos(s / 2), np.sin(s / 2))), s / 2))
    assert half.planar == pytest.approx(2.0) and half.angle == pytest.approx(math.pi)


def test_mirror_symmetry_detects_asymmetry():
    """A path symmetric about a vertical line has zero mirror error; a shifted half does not."""
    t = np.linspace(-1.0, 1.0, 201)
    xy = np.column_stack((t, 1 - t**2))
    theta = np.arctan2(-2 * t, np.ones_like(t))  # heading of the path; mirror: theta -> -theta
    sym = mirror_symmetry(line(t, xy, theta))
    assert sym.planar == pytest.approx(0.0, abs=1e-12) and sym.angle == pytest.approx(
        0.0, abs=1e-12
    )
    assert sym.mirror_line == pytest.approx(0.0, abs=1e-12)
    bent = xy + np.column_stack((np.zeros_like(t), 0.1 * (t > 0.5)))
    assert mirror_symmetry(line(t, bent, theta)).planar == pytest.approx(0.1)


def test_mirror_symmetry_needs_symmetric_times():
    """Sample times not symmetric about the middle are refused."""
    t = np.array([0.0, 0.2, 1.0])
    with pytest.raises(ModelError, match="symmetric"):
        mirror_symmetry(line(t, np.zeros((3, 2))))


@pytest.mark.parametrize("r", [1.0, 1.7])
def test_mirror_map_is_a_symmetry_of_the_model(setup, r):
    """(x, y, theta)(t) -> (a - x, y, -theta)(T - t) maps solutions to solutions (symmetric policy)."""
    T = setup.t_final_appendix
    z0 = (0.3, -0.4, 1.1)
    run = trajectory_on_grid(setup.system, setup.control, z0, T, shape_parameters(r), points=201)
    end = run.final()
    a = 2.0
    mirrored_start = (a - end[0], end[1], -end[2])
    again = trajectory_on_grid(
        setup.system, setup.control, mirrored_start, T, shape_parameters(r), points=201
    )
    expected = np.column_stack((a - run.z[::-1, 0], run.z[::-1, 1], -run.z[::-1, 2]))
    assert np.max(np.abs(again.z - expected)) < 1e-8
    wrong = trajectory_on_grid(  # the same map without reversing the heading is not a symmetry
        setup.system, setup.control, (a - end[0], end[1], end[2]), T, shape_parameters(r), 201
    )
    assert np.max(np.abs(wrong.z - expected)) > 0.1


def test_signed_miss_on_a_straight_reference():
    """Along the x axis with endpoint at x = 1: beyond is positive, short is negative."""
    t = np.linspace(0.0, 2.0, 201)
    reference = line(t, np.column_stack((t, np.zeros_like(t))))
    over = signed_miss((1.3, 0.1), reference, 1.0, 1.0)
    under = signed_miss((0.6, -0.2), reference, 1.0, 1.0)
    assert over.miss == pytest.approx(0.3) and over.distance == pytest.approx(0.1)
    assert under.miss == pytest.approx(-0.4) and under.closest_time == pytest.approx(0.6)
    assert over.reference_length == pytest.approx(1.0)
    clipped = signed_miss((0.2, 0.0), reference, 1.0, 0.5)  # the window starts at t = 0.5
    assert clipped.miss == pytest.approx(-0.5) and clipped.distance == pytest.approx(0.3)


def test_signed_miss_validation():
    """t_end must be a sample time; the window must be positive."""
    t = np.linspace(0.0, 2.0, 5)
    reference = line(t, np.column_stack((t, np.zeros_like(t))))
    with pytest.raises(ParameterError, match="t_end"):
        signed_miss((1.0, 0.0), reference, 0.7, 1.0)
    with pytest.raises(ParameterError, match="window"):
        signed_miss((1.0, 0.0), reference, 1.0, 0.0)


# -- the paper's experiment -------------------------------------------------------------


def test_sphere_orbit_closes_over_the_appendix_interval_only(setup):
    """r = 1 closes over [0, 3 pi + 2 t*] (to 1e-4) but misses by more than 3 over [0, 5 pi]."""
    args = (setup.system, setup.control, setup.initial_state)
    appendix = closure(trajectory_on_grid(*args, setup.t_final_appendix, shape_parameters(1)))
    section = closure(trajectory_on_grid(*args, setup.t_final_section, shape_parameters(1)))
    assert appendix.planar < 1e-4
    assert section.planar > 3.0


def test_sphere_heading_is_reversed_exactly(setup):
    """For E = 0, theta(T) = theta0 - t* - pi/2, so theta(T) = -theta(0) up to printed rounding."""
    run = trajectory_on_grid(
        setup.system, setup.control, setup.initial_state, setup.t_final_appendix, {"E": 0.0}, 3
    )
    theta0 = APPENDIX_E_INITIAL_STATE[2]
    expected = theta0 - APPENDIX_E_T_STAR - math.pi / 2
    assert run.final()[2] == pytest.approx(expected, abs=1e-10)
    assert abs(expected + theta0) < 1e-5


def test_miss_changes_sign_between_the_printed_shapes(setup):
    """The signed miss is 0 at r = 1, positive at 1.1 and negative at 1.7."""
    T = setup.t_final_appendix
    args = (setup.system, setup.control, setup.initial_state, T)
    reference = extended_reference(*args, math.pi, shape_parameters(1.0))
    misses = miss_versus_shape(shape_sweep(*args, [1.0, 1.1, 1.7], points=2), reference, T, math.pi)
    assert abs(misses[0].miss) < 1e-9
    assert misses[1].miss > 1.0 > -1.0 > misses[2].miss


# -- the registered checks ----------------------------------------------------------------


def _one_horizon(printed, keep):
    """The printed formulas with only the horizon containing ``keep``."""
    return tuple(p for p in printed if not p.startswith(r"t\in") or keep in p)


def test_closed_orbit_claim(registry):
    """Closed and symmetric over Appendix E's horizon, not over 5 pi: evidence, 5 pi named."""
    claim = registry.get("nonmonotone-closed-orbit")
    outcome = checks.decide_closed_orbit(swimmer_in_shear(), claim.data, claim.printed_latex)
    assert outcome.verdict == Verdict.EVIDENCE
    assert "5\\pi" in outcome.conclusion
    key = "t\\in[0,3\\pi+2t^{\\star}]: planar closure |z(T)-z(0)|, path length"
    floor = "t\\in[0,3\\pi+2t^{\\star}]: endpoint shift under the printed rounding (the floor)"
    assert float(outcome.details[key][0]) < float(outcome.details[floor])


def test_closed_orbit_one_horizon_cannot_be_refuted(registry):
    """Restricted to either declared horizon the verdict follows that horizon's rows, never a flip."""
    claim = registry.get("nonmonotone-closed-orbit")
    appendix = _one_horizon(claim.printed_latex, "t^{\\star}]")
    section = _one_horizon(claim.printed_latex, "5\\pi")
    model = swimmer_in_shear()
    assert checks.decide_closed_orbit(model, claim.data, appendix).verdict == Verdict.CONFIRMED
    assert checks.decide_closed_orbit(model, claim.data, section).verdict == Verdict.REFUTED


def test_closed_orbit_claim_fails_for_a_finer_rounding(registry):
    """Printed to eight decimals (the same values) the floor falls below the closure: refuted."""
    claim = registry.get("nonmonotone-closed-orbit")
    finer = (
        r"(x(0),y(0),\theta(0)) = (6.06350000, -3.09890000, 2.57250000)",
        r"t^{\star}=3.57420000",
    ) + claim.printed_latex[2:]
    outcome = checks.decide_closed_orbit(swimmer_in_shear(), claim.data, finer)
    assert outcome.verdict == Verdict.REFUTED
    assert outcome.witness is not None
    rounding = outcome.details["printed rounding of t*, x(0), y(0), theta(0)"]
    assert [float(v) for v in rounding] == [5e-9] * 4


def test_closed_orbit_claim_fails_for_a_flipped_flow(registry):
    """With u -> -u in the field the sphere's path no longer closes: refuted."""
    claim = registry.get("nonmonotone-closed-orbit")
    outcome = checks.decide_closed_orbit(
        flipped(swimmer_in_shear()), claim.data, claim.printed_latex
    )
    assert outcome.verdict == Verdict.REFUTED


def test_overshoot_claim_both_sides(registry):
    """Overshoot at 1.1 and undershoot at 1.7 beyond the rounding floor on both horizons."""
    claim = registry.get("nonmonotone-overshoot-undershoot")
    model = swimmer_in_shear()
    outcome = checks.decide_overshoot_undershoot(model, claim.data, claim.printed_latex)
    assert outcome.verdict == Verdict.CONFIRMED
    assert outcome.details["dT/dr > 0 for r > 1 (exact)"] == "yes"
    miss = outcome.details["t\\in[0,3\\pi+2t^{\\star}]: signed miss"]
    r = [float(v) for v in outcome.details["t\\in[0,3\\pi+2t^{\\star}]: r"]]
    assert len(r) == len(set(r)) == 21
    assert float(miss[r.index(1.1)]) > 1.0 > -1.0 > float(miss[r.index(1.7)])
    swapped = claim.printed_latex[:4] + ("r=1.7", "r=1.1")
    refuted = checks.decide_overshoot_undershoot(model, claim.data, swapped)
    assert refuted.verdict == Verdict.REFUTED


def test_overshoot_one_horizon_stays_confirmed(registry):
    """Either declared horizon alone is still confirmed (a sub-range cannot flip to refuted)."""
    claim = registry.get("nonmonotone-overshoot-undershoot")
    for keep in ("t^{\\star}]", "5\\pi"):
        printed = _one_horizon(claim.printed_latex, keep)
        outcome = checks.decide_overshoot_undershoot(swimmer_in_shear(), claim.data, printed)
        assert outcome.verdict == Verdict.CONFIRMED


def test_overshoot_claim_fails_for_a_flipped_flow(registry):
    """With u -> -u in the field the printed shapes no longer over- and undershoot alike."""
    claim = registry.get("nonmonotone-overshoot-undershoot")
    outcome = checks.decide_overshoot_undershoot(
        flipped(swimmer_in_shear()), claim.data, claim.printed_latex
    )
    assert outcome.verdict != Verdict.CONFIRMED


def test_printed_numbers_are_read_from_the_latex(registry):
    """z(0), t*, both interval ends and the shape come from the printed formulas."""
    printed = registry.get("nonmonotone-closed-orbit").printed_latex
    setup = checks.printed_setup(printed)
    assert setup.initial_state == APPENDIX_E_INITIAL_STATE
    assert setup.t_star == APPENDIX_E_T_STAR
    assert setup.horizon(r"t\in[0,5\pi]") == pytest.approx(5 * math.pi)
    end = setup.horizon(r"t\in[0,3\pi+2t^{\star}]", 1.5)
    assert end == pytest.approx(3 * math.pi + 3.0)
    assert setup.shapes == (1.0,)
    assert setup.roundings == (5e-5,) * 4
    with pytest.raises(ClaimsError, match="start at t = 0"):
        checks.printed_setup(printed[:2] + (r"t\in[1,2]",))
    with pytest.raises(ClaimsError, match="none of the claim's settings"):
        checks.printed_setup(printed[:2] + (r"t\in(0,1)",))


def test_printed_horizons_are_the_settings(registry):
    """A printed horizon changed to 4 pi becomes a row of the sweep table; none is an error."""
    claim = registry.get("nonmonotone-closed-orbit")
    printed = tuple(p.replace("3\\pi+2t^{\\star}", "4\\pi") for p in claim.printed_latex)
    outcome = checks.decide_closed_orbit(swimmer_in_shear(), claim.data, printed)
    assert any(row.startswith("t\\in[0,4\\pi]") for row in outcome.details["sweep table"])
    with pytest.raises(ClaimsError, match="interval"):
        checks.decide_closed_orbit(
            swimmer_in_shear(), claim.data, tuple(p for p in printed if "t\\in" not in p)
        )


def test_registered_claims_run_through_the_registry(registry):
    """The check functions are registered under the names the TOML file gives."""
    assert registered_check("nonmonotone_closed_orbit") is checks.nonmonotone_closed_orbit
    claim = registry.get("nonmonotone-closed-orbit")
    assert claim.check == "nonmonotone_closed_orbit"
    assert registry.get("nonmonotone-overshoot-undershoot").check == (
        "nonmonotone_overshoot_undershoot"
    )


# -- the figure -----------------------------------------------------------------------------


def _lines(fig) -> dict[str, np.ndarray]:
    out = {}
    for ax in fig.axes:
        for k, line_ in enumerate(ax.get_lines()):
            out[f"{fig.axes.index(ax)}:{line_.get_gid() or k}"] = line_.get_xydata()
    return out


def test_figure_plots_the_computed_paths(setup):
    """Every drawn path equals the computed one, and a wrong data set is detected."""
    pytest.importorskip("matplotlib", reason="the plot extra (matplotlib) is not installed")
    from kalman.checks.figures.non_monotonicity import FIGURE, non_monotonicity_data

    assert FIGURE.label == "fig:non-monotonicity"
    data = non_monotonicity_data(setup, aspect_ratios=(1.0, 1.5, 2.0))
    fig = FIGURE.draw(data)
    drawn = _lines(fig)
    for panel in range(4):
        assert np.array_equal(drawn[f"{panel}:reference"], data.reference)
    for k in range(3):
        assert np.array_equal(drawn[f"1:sweep-{k}"], data.sweep[k])
    assert np.array_equal(drawn["2:highlighted-0"], data.highlighted[0])
    assert np.array_equal(drawn["3:highlighted-1"], data.highlighted[1])
    assert list(data.highlighted_ratios) == [1.1, 1.7]
    start = fig.axes[0].collections[0].get_offsets()
    assert np.array_equal(np.asarray(start)[0], data.reference[0])
    wrong = non_monotonicity_data(setup, aspect_ratios=(1.0, 1.5, 2.0), reference_ratio=1.05)
    assert not np.allclose(drawn["0:reference"], wrong.reference)
    assert not np.allclose(data.highlighted[0], data.highlighted[1])
