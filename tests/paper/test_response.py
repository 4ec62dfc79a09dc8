"""Tests of :mod:`kalman.checks.experiments.response`, the claim ``response-times`` and ``fig:leish``."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
import sympy as sp

from kalman.checks.experiments.leishmania import (
    LEISHMANIA_ASPECT_RATIO,
    LEISHMANIA_SCALES,
    POLICY_INITIAL_ANGLE,
    POLICY_LEVELS,
    POLICY_RAMPS,
    POLICY_SWITCH_TIMES,
)
from kalman.checks.experiments.response import (
    Scales,
    dimensional_trajectory,
    ramped_switching,
    rescale_control,
    response_time_study,
)
from kalman.checks.printed import RESPONSE
from kalman.claims.registry import Claim, Verdict, load_registry
from kalman.errors import ClaimsError, ModelError, ParameterError
from kalman.simulation.controls import PiecewiseConstant, PiecewiseLinear, SmoothControl
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

checks = importlib.import_module("kalman.checks.response_times")
claim_data = importlib.import_module("kalman.checks.claim_data")


def registered(claim_id: str) -> Claim:
    """The registered claim ``claim_id`` (its ``data``, ``printed_latex`` and ``check``)."""
    return load_registry().get(claim_id)


LEISH = shape_parameters(LEISHMANIA_ASPECT_RATIO)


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


def dimensional_model() -> ControlSystem:
    """eq. (2) written in physical units with the speed V as a parameter (built by hand)."""
    X, Y, th, g = sp.symbols("X Y theta gamma", real=True)
    V, E = sp.symbols("V E", real=True)
    return ControlSystem.from_equations(
        "dimensional",
        {X: V * sp.cos(th) + g * Y, Y: V * sp.sin(th), th: g * (E * sp.cos(2 * th) - 1) / 2},
        controls=(g,),
        parameters=(V, E),
    )


@pytest.fixture(scope="module")
def model():
    return swimmer_in_shear()


@pytest.fixture(scope="module")
def claim():
    return registered("response-times")


# -- policies and units ----------------------------------------------------------------------


def test_ramped_switching_levels_and_ramps():
    """Hold, ramp linearly over the response time, hold the next level."""
    u = ramped_switching((0.2, 0.5), (0.0, 10.0, -10.0), 0.01)
    assert u(0.1) == 0.0 and u(0.2) == 0.0
    assert u(0.205) == pytest.approx(5.0)
    assert u(0.21) == pytest.approx(10.0) and u(0.4) == pytest.approx(10.0)
    assert u(0.505) == pytest.approx(0.0, abs=1e-9) and u(0.9) == pytest.approx(-10.0)
    assert isinstance(u, PiecewiseLinear)


def test_ramped_switching_validation():
    """One more level than switches; a ramp shorter than every gap."""
    with pytest.raises(ParameterError, match="levels"):
        ramped_switching((0.2, 0.5), (0.0, 1.0), 0.01)
    with pytest.raises(ParameterError, match="ramp"):
        ramped_switching((0.2, 0.25), (0.0, 1.0, 2.0), 0.05)
    with pytest.raises(ParameterError, match="ramp"):
        ramped_switching((0.2,), (0.0, 1.0), 0.0)


@pytest.mark.parametrize(
    "gamma",
    [
        PiecewiseLinear((0.1, 0.3), (2.0, -4.0)),
        PiecewiseConstant((0.0, 0.25, 1.0), (3.0, -1.0)),
        SmoothControl(lambda t: 5.0 * math.sin(7.0 * t)),
    ],
)
def test_rescale_control(gamma):
    """u(s) = gamma(s T) T for every kind of control."""
    T = 0.5
    u = rescale_control(gamma, T)
    for s in (0.05, 0.3, 0.55, 1.7):
        assert u(s) == pytest.approx(gamma(s * T) * T, abs=1e-12)
    assert type(u) is type(gamma)


def test_scales():
    """The time unit is L/V; non-positive scales are refused."""
    assert Scales(10.0, 20.0).time == 0.5
    assert LEISHMANIA_SCALES.length == 10.0 and LEISHMANIA_SCALES.speed == 20.0
    with pytest.raises(ParameterError, match="speed"):
        Scales(10.0, 0.0)


# -- dimensional simulation ----------------------------------------------------------------------


def test_no_shear_gives_a_straight_line(model):
    """Without flow the cell swims V * duration along its heading."""
    run = dimensional_trajectory(model, 0.0, (1.0, 2.0, 0.4), 1.5, Scales(10, 20), LEISH)
    expected = np.array([1.0, 2.0]) + 30.0 * np.array([math.cos(0.4), math.sin(0.4)])
    assert np.allclose(run.endpoint, expected, atol=1e-9)
    assert run.path_length == pytest.approx(30.0)
    assert run.t[-1] == pytest.approx(1.5)


def test_rescaling_matches_a_dimensional_model(model):
    """The rescaled dimensionless run equals eq. (2) integrated in physical units."""
    from kalman.simulation.simulate import simulate

    gamma = ramped_switching(POLICY_SWITCH_TIMES, POLICY_LEVELS, 0.01)
    run = dimensional_trajectory(model, gamma, (0.0, 0.0, 0.5), 1.0, Scales(10, 20), LEISH)
    direct = simulate(
        dimensional_model(),
        gamma,
        (0.0, 0.0, 0.5),
        (0.0, 1.0),
        {"V": 20.0, **LEISH},
        t_eval=run.t,
    )
    assert np.max(np.abs(direct.z[:, :2] - run.position)) < 1e-8
    assert np.max(np.abs(direct.z[:, 2] - run.angle)) < 1e-10
    slow = dimensional_trajectory(model, gamma, (0.0, 0.0, 0.5), 1.0, Scales(10, 19), LEISH)
    assert np.max(np.abs(direct.z[:, :2] - slow.position)) > 0.1


def test_length_unit_does_not_matter(model):
    """In a linear shear the dimensional path is the same for L = 10 um and L = 5 um."""
    gamma = ramped_switching(POLICY_SWITCH_TIMES, POLICY_LEVELS, 0.05)
    a = dimensional_trajectory(model, gamma, (0.0, 0.0, 0.5), 1.0, Scales(10, 20), LEISH)
    b = dimensional_trajectory(model, gamma, (0.0, 0.0, 0.5), 1.0, Scales(5, 20), LEISH)
    assert np.max(np.abs(a.position - b.position)) < 1e-9


def test_dimensional_trajectory_validation(model):
    """Position and angle must name every state; the duration must be positive."""
    with pytest.raises(ModelError, match="position"):
        dimensional_trajectory(
            model, 0.0, (0, 0, 0), 1.0, LEISHMANIA_SCALES, LEISH, position=("x", "theta")
        )
    with pytest.raises(ParameterError, match="duration"):
        dimensional_trajectory(model, 0.0, (0, 0, 0), 0.0, LEISHMANIA_SCALES, LEISH)


# -- the study and the claim ------------------------------------------------------------------


def _study(system):
    return response_time_study(
        system,
        POLICY_SWITCH_TIMES,
        POLICY_LEVELS,
        POLICY_RAMPS,
        (0.0, 0.0, POLICY_INITIAL_ANGLE),
        1.0,
        LEISHMANIA_SCALES,
        LEISH,
        max_shear=10.0,
    )


def test_endpoint_gaps_are_small_against_the_flow_effect(model):
    """The gaps grow with the ramp but stay far below the flow's deviation of the path."""
    study = _study(model)
    assert 0 < study.endpoint_gap(0, 1) < study.endpoint_gap(0, 2)
    assert study.largest_gap == pytest.approx(study.endpoint_gap(0, 2))
    heading = np.array([math.cos(POLICY_INITIAL_ANGLE), math.sin(POLICY_INITIAL_ANGLE)])
    deviation = np.linalg.norm(study.runs[0].endpoint - 20.0 * heading)
    assert deviation > 50 * study.largest_gap
    positions = study.switch_positions(0)
    assert positions.shape == (3, 2)
    assert np.allclose(positions[0], 0.2 * 20.0 * heading, atol=1e-9)  # no flow before 0.2 s


def test_study_refuses_levels_above_the_bound(model):
    """A level above the stated 10 /s bound is refused."""
    with pytest.raises(ParameterError, match="levels"):
        response_time_study(
            model,
            (0.2,),
            (0.0, 12.0),
            (0.01,),
            (0, 0, 0),
            1.0,
            LEISHMANIA_SCALES,
            LEISH,
            max_shear=10.0,
        )


def test_claim_data_is_the_module_policy(claim):
    """The first declared protocol is the one the figure draws."""
    data = claim.data
    setup = checks.response_setup(checks.read_given(claim.id, claim.printed_latex, RESPONSE))
    text, times, levels, angle = checks._protocols(data, claim.id, setup.shear_bound)[0]
    assert times == POLICY_SWITCH_TIMES
    assert levels == POLICY_LEVELS
    assert setup.ramps == POLICY_RAMPS
    assert angle == pytest.approx(POLICY_INITIAL_ANGLE)
    assert setup.aspect_ratio == LEISHMANIA_ASPECT_RATIO


def test_response_claim_both_sides(model, claim):
    """Confirmed over the declared protocols; a 700 ms ramp against 1 ms is refuted."""
    outcome = checks.decide_response_times(model, claim.data, claim.printed_latex)
    assert outcome.verdict == Verdict.CONFIRMED
    assert (
        float(outcome.details["protocol 1: largest endpoint shift with L = body length / 2 (um)"])
        < 1e-9
    )
    slow = {**claim.data, "protocols": ["0.1; 0, -1; 0"]}
    ramps = (r"\SI{1}{\milli\second}", r"\SI{700}{\milli\second}")
    refuted = checks.decide_response_times(model, slow, claim.printed_latex[:4] + ramps)
    assert refuted.verdict == Verdict.REFUTED
    assert refuted.witness is not None


def test_response_one_protocol_stays_confirmed(model, claim):
    """Each declared protocol alone is still confirmed (a sub-range cannot flip to refuted)."""
    for protocol in claim.data["protocols"]:
        one = {**claim.data, "protocols": [protocol]}
        outcome = checks.decide_response_times(model, one, claim.printed_latex)
        assert outcome.verdict == Verdict.CONFIRMED


def test_response_claim_numbers_change_for_a_flipped_flow(model, claim):
    """u -> -u moves every endpoint (the verdict, a statement about gaps, may stay)."""
    right = checks.decide_response_times(model, claim.data, claim.printed_latex)
    wrong = checks.decide_response_times(flipped(model), claim.data, claim.printed_latex)
    assert (
        right.details["protocol 1: endpoints (um)"] != wrong.details["protocol 1: endpoints (um)"]
    )


def test_a_bad_protocol_is_a_clear_error(model, claim):
    """A protocol without its three parts is refused with a message naming it."""
    with pytest.raises(ClaimsError, match="protocol"):
        bad = {**claim.data, "protocols": ["0.2; 0, 10"]}
        checks.decide_response_times(model, bad, claim.printed_latex)


# -- the figure ----------------------------------------------------------------------------------


def test_figure_plots_the_computed_paths_and_controls(model):
    """Drawn paths, controls and markers equal the computed data; other data is detected."""
    pytest.importorskip("matplotlib", reason="the plot extra (matplotlib) is not installed")
    from kalman.checks.figures.leishmania import FIGURE, leishmania_data

    assert FIGURE.label == "fig:leish"
    data = leishmania_data(model)
    fig = FIGURE.draw(data)
    ax_a, ax_b = fig.axes
    paths = {ln.get_gid(): ln.get_xydata() for ln in ax_a.get_lines()}
    controls = {ln.get_gid(): ln.get_xydata() for ln in ax_b.get_lines()}
    for k in range(3):
        assert np.array_equal(paths[f"path-{k}"], data.positions[k])
        expected = np.column_stack((data.control_times[k], data.control_values[k]))
        assert np.array_equal(controls[f"control-{k}"], expected)
    assert np.array_equal(paths["body"], data.body)
    scatter = {c.get_gid(): np.asarray(c.get_offsets()) for c in ax_a.collections}
    assert np.array_equal(scatter["endpoints"], data.positions[:, -1])
    assert np.array_equal(scatter["switches-1"], data.switch_positions[1])
    marks = np.asarray(ax_b.collections[0].get_offsets())
    assert np.array_equal(marks, np.column_stack((data.switch_times, data.switch_levels)))
    assert list(data.switch_levels) == [0.0, 10.0, -10.0]
    assert np.max(np.abs(data.control_values)) <= 10.0
    other = leishmania_data(model, levels=(0.0, 10.0, -5.0, 0.0))
    assert not np.allclose(paths["path-2"], other.positions[2])
