"""Tests of :mod:`kalman.checks.experiments.clouds`, the claim ``controllability-clouds`` and ``fig:controllability``."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

from kalman._generated import swimmer_shear
from kalman.checks.experiments.clouds import (
    Cloud,
    RandomControl,
    amplitude_exponent,
    controllability_cloud,
    kalman_range,
    principal_spread,
    subspace_angle,
    uniform_draws,
)
from kalman.checks.experiments.clouds_setup import APPENDIX_C_AMPLITUDE, APPENDIX_C_FREQUENCIES
from kalman.checks.printed import CLOUDS
from kalman.claims.registry import Claim, Verdict, load_registry
from kalman.errors import ModelError, ParameterError
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

checks = importlib.import_module("kalman.checks.controllability_clouds")
claim_data = importlib.import_module("kalman.checks.claim_data")


def registered(claim_id: str) -> Claim:
    """The registered claim ``claim_id`` (its ``data``, ``printed_latex`` and ``check``)."""
    return load_registry().get(claim_id)


E2 = shape_parameters(2.0)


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


def synthetic(points: np.ndarray) -> Cloud:
    """A cloud whose final deviations are ``points`` (reference at the origin)."""
    k = points.shape[0]
    perturbed = np.stack([np.zeros((k, 3)), points], axis=1)
    return Cloud(np.array([0.0, 1.0]), np.zeros((2, 3)), perturbed, ("x", "y", "theta"), 0.0)


APPENDIX_C = {"amplitude": APPENDIX_C_AMPLITUDE, "frequencies": APPENDIX_C_FREQUENCIES}


@pytest.fixture(scope="module")
def model():
    return swimmer_in_shear()


# -- the random controls ----------------------------------------------------------------------


def test_random_control_formula():
    """u = ubar + (u1 sin(10 w1 t + phi1) + u2 sin(100 w2 t + phi2))/30, scalar and vectorised."""
    draw = (0.5, -0.25, 0.3, -0.7, 0.1, 0.9)
    c = RandomControl(2.0, draw, 1 / 30, (10.0, 100.0))
    t = 0.37
    expected = 2.0 + (0.5 * math.sin(3.0 * t + 0.1) - 0.25 * math.sin(-70.0 * t + 0.9)) / 30
    assert c(t) == pytest.approx(expected, abs=1e-15)
    times = np.linspace(0.0, 1.0, 7)
    assert np.allclose(c(times), [c(float(s)) for s in times], rtol=0, atol=1e-15)
    assert c.control()(t) == pytest.approx(expected, abs=1e-15)
    assert RandomControl(2.0, draw, 0.1, (10.0, 100.0))(t) != pytest.approx(expected)


def test_random_control_validation():
    """A draw needs six numbers."""
    with pytest.raises(ParameterError, match="draw"):
        RandomControl(0.0, (1.0, 2.0), 1 / 30, (10.0, 100.0))


def test_draws_are_seeded_and_uniform():
    """The same seed gives the same draws, another seed others; all lie in [-1, 1]."""
    a, b, c = uniform_draws(50, 3), uniform_draws(50, 3), uniform_draws(50, 4)
    assert a.shape == (50, 6) and np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.min() >= -1.0 and a.max() <= 1.0 and a.min() < -0.9 and a.max() > 0.9
    with pytest.raises(ParameterError, match="count"):
        uniform_draws(0, 1)


# -- measuring a cloud -------------------------------------------------------------------------


def test_principal_spread_of_a_flat_and_a_round_cloud():
    """Points on a plane give a zero smallest deviation along its normal; a box gives none."""
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(2, 200))
    normal = np.array([1.0, -1.0, 1.0]) / math.sqrt(3)
    e1 = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    e2 = np.cross(normal, e1)
    flat = synthetic(np.outer(a, e1) + np.outer(0.5 * b, e2))
    spread = principal_spread(flat, ("x", "y", "theta"))
    assert spread.ratio < 1e-12
    assert abs(abs(spread.thin_axis @ normal) - 1) < 1e-12
    assert spread.deviations[0] == pytest.approx(np.std(a, ddof=1), rel=0.2)
    round_ = synthetic(rng.uniform(-1, 1, size=(200, 3)))
    assert principal_spread(round_, ("x", "y", "theta")).ratio > 0.5


def test_amplitude_exponent_separates_first_and_second_order():
    """Deviations linear in the amplitude give exponent 1, quadratic ones 2."""
    rng = np.random.default_rng(8)
    p = rng.normal(size=(100, 2))

    def cloud(a):
        return synthetic(np.column_stack((a * p[:, 0], a * p[:, 1], a**2 * p[:, 0] * p[:, 1])))

    big = principal_spread(cloud(0.1), ("x", "y", "theta"))
    small = principal_spread(cloud(0.05), ("x", "y", "theta"))
    exponents = amplitude_exponent(big, small, 2.0)
    assert exponents[:2] == pytest.approx([1.0, 1.0], abs=1e-3)
    assert exponents[2] == pytest.approx(2.0, abs=1e-3)
    with pytest.raises(ParameterError, match="factor"):
        amplitude_exponent(big, small, 1.0)


def test_subspace_angle():
    """A vector in a plane has angle 0 to it, the normal pi/2, a diagonal pi/4."""
    plane = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert subspace_angle((1.0, 2.0, 0.0), plane) == pytest.approx(0.0, abs=1e-12)
    assert subspace_angle((0.0, 0.0, 3.0), plane) == pytest.approx(math.pi / 2)
    assert subspace_angle((1.0, 0.0, 1.0), plane) == pytest.approx(math.pi / 4)


# -- the Kalman range ----------------------------------------------------------------------------


def test_kalman_range_at_rest_is_the_plane_of_b_and_b1(model):
    """At ubar = 0 the range has rank 2 with normal B x B1 (the generated numeric B, B1)."""
    state = (0.2, 0.7, 0.78)
    reach = kalman_range(model, 0.0, state, E2)
    assert reach.rank == 2
    b = swimmer_shear.B(*state, 0.0, E2["E"])[:, 0]
    b1 = swimmer_shear.B1(*state, 0.0, E2["E"])[:, 0]
    normal = np.cross(b, b1) / np.linalg.norm(np.cross(b, b1))
    assert abs(abs(reach.normal() @ normal) - 1) < 1e-12
    assert kalman_range(model, 20.0, state, E2).rank == 3


@pytest.mark.parametrize(("theta0", "rank"), [(math.pi / 4, 2), (math.pi / 2, 1), (0.0, 1)])
def test_partial_kalman_rank_in_the_plane(model, theta0, rank):
    """At ubar = 0 from (0, 0, theta0) the (x, y) rank at T = 1 drops exactly where sin cos = 0."""
    state = (math.cos(theta0), math.sin(theta0), theta0)  # the straight reference at t = 1
    assert kalman_range(model, 0.0, state, E2, names=("x", "y")).rank == rank


def test_kalman_range_validation(model):
    """A state of the wrong length and a normal of a full range are refused."""
    with pytest.raises(ModelError, match="state"):
        kalman_range(model, 0.0, (0.0, 0.0), E2)
    with pytest.raises(ModelError, match="rank"):
        kalman_range(model, 20.0, (0.0, 0.1, 0.3), E2).normal()


# -- clouds of the paper's swimmer --------------------------------------------------------------


def test_cloud_is_seeded(model):
    """The same seed gives identical clouds; another seed a different one."""
    a = controllability_cloud(model, (0, 0, 0.5), 0.0, E2, count=3, seed=1, points=3, **APPENDIX_C)
    b = controllability_cloud(model, (0, 0, 0.5), 0.0, E2, count=3, seed=1, points=3, **APPENDIX_C)
    c = controllability_cloud(model, (0, 0, 0.5), 0.0, E2, count=3, seed=2, points=3, **APPENDIX_C)
    assert np.array_equal(a.perturbed, b.perturbed)
    assert not np.allclose(a.deviations, c.deviations)
    assert a.deviations.shape == (3, 3)


def test_thin_direction_is_second_order_and_normal_to_the_kalman_range(model):
    """At ubar = 0 from pi/4 the thinnest axis scales as amplitude^2 and is the Kalman normal."""
    args = (model, (0.0, 0.0, math.pi / 4), 0.0, E2)
    full = controllability_cloud(*args, count=20, seed=5, points=2, **APPENDIX_C)
    half = controllability_cloud(
        *args,
        count=20,
        seed=5,
        points=2,
        amplitude=APPENDIX_C_AMPLITUDE / 2,
        frequencies=APPENDIX_C_FREQUENCIES,
    )
    names = ("x", "y", "theta")
    exponents = amplitude_exponent(principal_spread(full, names), principal_spread(half, names), 2)
    assert exponents[-1] == pytest.approx(2.0, abs=0.05)
    assert exponents[0] == pytest.approx(1.0, abs=0.05)
    reach = kalman_range(model, 0.0, full.reference[-1], E2)
    thin = principal_spread(full, names).thin_axis
    assert subspace_angle(thin, reach.basis) > math.radians(89)
    planar = amplitude_exponent(
        principal_spread(full, ("x", "y")), principal_spread(half, ("x", "y")), 2
    )
    assert planar[-1] == pytest.approx(1.0, abs=0.05)  # (x, y) is covered at first order


PRINTED = registered("controllability-clouds").printed_latex


@pytest.fixture(scope="module")
def small_claim_data():
    data = dict(registered("controllability-clouds").data)
    data["count"] = "12"
    return data


def _rows(outcome, text):
    return [row for row in outcome.details["sweep table"][1:] if text in row]


def test_clouds_claim_with_few_controls(model, small_claim_data):
    """With 12 controls the order reading holds at every panel and horizon, the shape reading not."""
    outcome = checks.decide_clouds(model, small_claim_data, PRINTED)
    assert outcome.verdict == Verdict.EVIDENCE, outcome.reason
    assert all(r.endswith("holds") for r in _rows(outcome, "exponent"))
    assert any(r.endswith("fails") for r in _rows(outcome, "smallest/largest"))
    key = "T = 1 (b) ubar=0, theta0=0.785398, x/y/theta: amplitude exponents"
    assert float(outcome.details[key][-1]) > 1.9
    assert outcome.details["Kalman determinant at ubar_rest (exact)"] == "0"


def test_clouds_one_horizon_cannot_be_refuted(model, small_claim_data):
    """Each declared horizon alone is decided without a refutation (the full sweep is evidence)."""
    for t in ("0.5", "1"):
        outcome = checks.decide_clouds(model, {**small_claim_data, "t_finals": t}, PRINTED)
        assert outcome.verdict != Verdict.REFUTED


def test_clouds_claim_fails_for_a_wrong_initial_angle(model, small_claim_data):
    """Panel (d) from pi/4 instead of pi/2 is covered in (x, y): its thin rows fail."""
    printed = tuple(p.replace(r"\pi/2", r"\pi/4") for p in PRINTED)
    outcome = checks.decide_clouds(model, small_claim_data, printed)
    assert outcome.verdict == Verdict.REFUTED, outcome.reason  # its order reading fails throughout
    assert all(r.endswith("fails") for r in _rows(outcome, "(d) x/y | thin"))


def test_panel_e_off_the_midline_is_refuted(model, small_claim_data):
    """The paper names the lack of partial control at sin theta0 = 0 *and* y0 = 0: from
    [0, 1, 0] the thin axis of panel (e) is first order, the reading the paper's words
    support fails at every horizon, and the claim is refuted whatever the shape gives."""
    printed = PRINTED[:3] + ("[0,1,0]^T",) + PRINTED[4:]
    outcome = checks.decide_clouds(model, small_claim_data, printed)
    assert outcome.verdict == Verdict.REFUTED, outcome.reason
    assert outcome.witness.point["reading"].startswith("thin: thin-axis amplitude exponent")
    assert all(r.endswith("fails") for r in _rows(outcome, "(e) x/y | thin: thin-axis"))


def test_clouds_claim_numbers_change_for_a_flipped_flow(model, small_claim_data):
    """u -> -u changes the ubar = 20 cloud (a different reference orbit); the verdict is sign-blind."""
    right = checks.decide_clouds(model, small_claim_data, PRINTED)
    wrong = checks.decide_clouds(flipped(model), small_claim_data, PRINTED)
    key = "T = 1 (f) ubar=20, theta0=0.785398, x/y/theta: principal std devs"
    assert right.details[key] != wrong.details[key]
    assert wrong.verdict == right.verdict


# -- the figure -------------------------------------------------------------------------------


def test_figure_plots_the_computed_clouds(model):
    """Drawn deviation curves, paths and endpoint markers equal the computed data."""
    pytest.importorskip("matplotlib", reason="the plot extra (matplotlib) is not installed")
    from kalman.checks.figures.controllability import CASES, FIGURE, controllability_data

    assert FIGURE.label == "fig:controllability"
    data = controllability_data(model, count=3)
    fig = FIGURE.draw(data)
    ax_a, ax_b, ax_c, ax_d, ax_e, ax_f = fig.axes
    (inset,) = ax_a.child_axes
    assert inset.get_gid() == "inset"
    names = list(CASES)
    for ax, case in ((ax_a, "rest_quarter"), (ax_d, "rest_half"), (ax_e, "rest_zero")):
        dev = data.deviations(case)
        lines = {ln.get_gid(): ln.get_xydata() for ln in ax.get_lines()}
        for k in range(3):
            assert np.array_equal(lines[f"deviation-{k}"], dev[k][:, :2])
        assert np.array_equal(np.asarray(ax.collections[0].get_offsets()), dev[:, -1, :2])
    for ax, case in ((ax_b, "rest_quarter"), (ax_f, "shear_quarter")):
        dev = data.deviations(case)
        lines = {ln.get_gid(): np.array(ln.get_data_3d()).T for ln in ax.get_lines()}
        for k in range(3):
            assert np.allclose(lines[f"deviation-{k}"], dev[k], rtol=0, atol=0)
    for ax, case in ((inset, "rest_quarter"), (ax_c, "shear_quarter")):
        i = names.index(case)
        lines = {ln.get_gid(): ln.get_xydata() for ln in ax.get_lines()}
        assert np.array_equal(lines["reference"], data.references[i][:, :2])
        assert np.array_equal(lines["path-2"], data.perturbed[i, 2][:, :2])
    other = controllability_data(model, count=3, seed=1)
    lines = {ln.get_gid(): ln.get_xydata() for ln in ax_a.get_lines()}
    assert not np.allclose(lines["deviation-0"], other.deviations("rest_quarter")[0][:, :2])


def test_figure_defaults_are_the_claim_data():
    """The figure draws the clouds the claim decides (same r, T, count, seed, amplitude)."""
    import inspect

    from kalman.checks.figures.controllability import CASES, controllability_data

    data = registered("controllability-clouds").data
    defaults = inspect.signature(controllability_data).parameters
    assert defaults["aspect_ratio"].default == claim_data.data_value(data, "aspect_ratio")
    assert defaults["t_final"].default in claim_data.data_values(data, "t_finals")
    assert defaults["count"].default == int(claim_data.data_value(data, "count"))
    assert defaults["seed"].default == int(claim_data.data_value(data, "seed"))
    setup = checks.cloud_setup(checks.read_given("clouds", PRINTED, CLOUDS))
    assert defaults["amplitude"].default == pytest.approx(setup.amplitude)
    assert CASES["rest_half"] == (claim_data.data_value(data, "ubar_rest"), setup.starts[1][2])
    assert CASES["shear_quarter"][0] == setup.shear


def _one_by_one(system, draws, times, rtol, atol):
    """The perturbed trajectories of a cloud, each integrated alone by ``simulate``."""
    from kalman.simulation.simulate import simulate

    z0 = (0.0, 0.0, math.pi / 4)
    runs = [
        simulate(
            system,
            RandomControl(0.0, tuple(d), APPENDIX_C_AMPLITUDE, APPENDIX_C_FREQUENCIES).control(),
            z0,
            (0.0, float(times[-1])),
            E2,
            t_eval=times,
            rtol=rtol,
            atol=atol,
        ).z
        for d in draws
    ]
    return np.stack(runs)


@pytest.mark.parametrize("rtol", [1e-12, 5e-14], ids=["one stack", "stacks of five"])
def test_batched_trajectories_agree_with_separate_integrations(rtol):
    """simulate_batch gives each trajectory to its tolerance (also when cut into stacks)."""
    from kalman.checks.experiments.clouds import _appendix_c_control
    from kalman.simulation.batched import SMALLEST_RTOL, simulate_batch

    system = swimmer_in_shear()
    draws = uniform_draws(10, 3)
    times = np.linspace(0.0, 1.0, 11)
    columns = tuple(draws.T)
    batched = simulate_batch(
        system,
        lambda t: _appendix_c_control(
            0.0, columns, APPENDIX_C_AMPLITUDE, APPENDIX_C_FREQUENCIES, t, np.sin
        ),
        np.repeat([[0.0, 0.0, math.pi / 4]], len(draws), axis=0),
        times,
        E2,
        rtol=rtol,
        atol=rtol,
    )
    alone = _one_by_one(system, draws, times, rtol, rtol)
    assert batched.shape == alone.shape == (10, 11, 3)
    assert int((rtol / SMALLEST_RTOL) ** 2) == (2028 if rtol == 1e-12 else 5)
    assert np.max(np.abs(batched - alone)) < 1e-11
    assert np.array_equal(batched[:, 0], alone[:, 0])  # the initial states exactly
    assert np.max(np.abs(batched[:, -1] - batched[0, -1])) > 1e-4  # the controls differ


def test_batched_trajectories_reject_bad_shapes():
    """simulate_batch names the argument of a wrong initial state or time grid."""
    from kalman.simulation.batched import simulate_batch

    system = swimmer_in_shear()
    zero = lambda t: np.zeros(2)
    with pytest.raises(ParameterError, match=r"z0: must have shape \(K, 3\)"):
        simulate_batch(system, zero, np.zeros((2, 2)), [0.0, 1.0], E2)
    with pytest.raises(ParameterError, match="t_eval: must be at least two"):
        simulate_batch(system, zero, np.zeros((2, 3)), [1.0, 0.0], E2)
    with pytest.raises(ParameterError, match="rtol: must be a positive number"):
        simulate_batch(system, zero, np.zeros((2, 3)), [0.0, 1.0], E2, rtol=0.0)
