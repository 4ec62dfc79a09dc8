"""Tests of :mod:`kalman.stochastic`, the ``noise-amplification`` check and ``fig:amplification``.

Statistical tests use fixed seeds; each states the level at which it would
reject a correct implementation (so a failure is not bad luck at that level),
and each is also shown to reject a slightly wrong model.
"""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
import sympy as sp
from scipy.stats import binomtest, chi2, norm

import kalman.codegen.kernels as kernels
import kalman.stochastic.ensembles as ensembles
from kalman.checks.experiments.amplification import square_wave
from kalman.checks.experiments.noise_setup import BASE_SEED, paper_noise_setting
from kalman.claims.registry import Verdict, load_registry
from kalman.codegen.kernels import cos_sin, numba_available
from kalman.errors import ModelError, ParameterError
from kalman.simulation.controls import PiecewiseConstant, SmoothControl
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import shape_parameters
from kalman.stochastic.ensembles import euler_maruyama, step_halving
from kalman.stochastic.small_noise import D as D_SYMBOL
from kalman.stochastic.small_noise import T as T_SYMBOL
from kalman.stochastic.small_noise import straight_swimming_variance
from kalman.stochastic.spread import spread, spread_ratio
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

NEEDS_NUMBA = pytest.mark.skipif(
    not numba_available(), reason="numba is not installed (not a CPython platform)"
)

#: two-sided level of the statistical tests: a correct implementation fails with probability 0.001
ALPHA = 1e-3
Z = float(norm.ppf(1 - ALPHA / 2))

SPHERE = shape_parameters(1.0)
START = (0.0, 0.0, math.pi / 4)
T_END = 5 * math.pi


def _ulps(value: float, exact: mpmath.mpf) -> float:
    return float(abs(mpmath.mpf(value) - exact)) / float(np.spacing(abs(float(exact))))


def _max_ulps(x: np.ndarray, c: np.ndarray, s: np.ndarray) -> float:
    with mpmath.workdps(40):
        return max(
            max(_ulps(ci, mpmath.cos(mpmath.mpf(xi))), _ulps(si, mpmath.sin(mpmath.mpf(xi))))
            for xi, ci, si in zip(x, c, s)
        )


def _sample_angles() -> np.ndarray:
    rng = np.random.default_rng(11)
    near = np.arange(-200, 201) * (np.pi / 2)  # the hardest arguments: near multiples of pi/2
    return np.concatenate([rng.uniform(-10, 10, 300), rng.uniform(-1e4, 1e4, 300), near])


# ---------------------------------------------------------------------------
# the shared cos/sin kernel
# ---------------------------------------------------------------------------


def test_cos_sin_within_two_ulps_of_mpmath():
    """The polynomial cos/sin is within 2 ulp of 40-digit values, also near multiples of pi/2."""
    x = _sample_angles()
    c, s = cos_sin(x)
    assert _max_ulps(x, c, s) <= 2.0


def test_cos_sin_accuracy_test_detects_a_three_part_reduction():
    """The same kernel without the last part of pi/2 breaks the 2 ulp bound near k pi/2."""
    namespace = {"floor": np.floor, "select": np.where, **kernels.CONSTANTS, "PIO2_3T": 0.0}
    exec(kernels.COS_SIN_SOURCE, namespace)
    x = np.arange(1, 201) * (np.pi / 2)
    assert _max_ulps(x, *cos_sin(x)) <= 2.0
    assert _max_ulps(x, *namespace["_cos_sin"](x)) > 2.0


# ---------------------------------------------------------------------------
# the simulator
# ---------------------------------------------------------------------------


def _run(**overrides):
    options = dict(
        system=swimmer_in_shear(),
        control=square_wave(T_END),
        z0=START,
        t_span=(0.0, T_END),
        parameters=SPHERE,
        noisy="theta",
        diffusion=0.02,
        n_paths=64,
        seed=5,
        max_step=math.pi / 50,
    )
    options.update(overrides)
    return euler_maruyama(**options)


@pytest.mark.parametrize(
    "overrides",
    [{"n_paths": 10**8}, {"store_every": 1, "max_step": 1e-5}, {"max_step": 1e-10}],
    ids=["paths", "stored", "steps"],
)
def test_runs_too_large_for_memory_are_refused_up_front(overrides):
    """10**8 paths, every step stored on a fine grid, or a tiny step: one-line refusal, no run."""
    with pytest.raises(
        ParameterError, match=r"needs about [0-9.e+]+ GiB .* limit of 2 GiB"
    ) as info:
        _run(**overrides)
    assert "\n" not in str(info.value)


def test_memory_estimate_counts_paths_steps_and_stored_samples():
    """The estimate grows with paths, steps and stored samples; the paper's run fits."""
    base = ensembles.memory_estimate(2000, 1000, 3, 1, 1)
    assert base < ensembles.MEMORY_LIMIT / 100
    assert ensembles.memory_estimate(2000, 2000, 3, 1, 1) > base
    assert ensembles.memory_estimate(4000, 1000, 3, 1, 1) > base
    stored = ensembles.memory_estimate(2000, 1000, 3, 1, 1, store_every=1)
    assert stored - base >= 8 * 2000 * 1000 * 3


def test_same_seed_same_paths_other_seed_other_paths():
    """A seed fixes the ensemble; another seed changes it."""
    a, b, c = _run(), _run(), _run(seed=6)
    assert np.array_equal(a.endpoints, b.endpoints)
    assert not np.array_equal(a.endpoints, c.endpoints)


def test_results_do_not_depend_on_the_block_size_or_storage():
    """One step per block, the default blocks and stored paths give the same endpoints."""
    a = _run(backend="numpy")
    b = _run(backend="numpy", block_steps=1)
    c = _run(backend="numpy", store_every=7)
    assert np.array_equal(a.endpoints, b.endpoints)
    assert np.array_equal(a.endpoints, c.endpoints)
    assert np.array_equal(c.paths[-1], c.endpoints) and c.times[-1] == T_END
    assert np.array_equal(c.paths[0], np.tile(START, (64, 1))) and c.times[0] == 0.0
    assert not np.array_equal(a.endpoints, _run(backend="numpy", seed=4).endpoints)


def _identity_cases():
    swimmer = swimmer_in_shear()
    t = swimmer.time
    x, y, theta = swimmer.states
    (u,) = swimmer.controls
    k = sp.Symbol("k", real=True)
    custom = ControlSystem.from_equations(
        "custom",
        {x: t * sp.cos(theta) + u * y**3, y: sp.sin(2 * theta) / sp.sqrt(1 + x**2), theta: k * u},
        [u],
        [k],
    )
    wave = SmoothControl(lambda s: np.sin(s))
    return [
        (swimmer, square_wave(T_END), SPHERE, "theta", 0.02),
        (swimmer, wave, {"E": 0.3}, ("theta", "x"), {"theta": 0.02, "x": 0.01}),
        (custom, wave, {"k": -0.7}, ("y", "theta"), 0.05),
    ]


@NEEDS_NUMBA
@pytest.mark.parametrize("case", range(3))
def test_numba_and_numpy_give_identical_bits(case):
    """Both backends give bit-identical endpoints and paths for the same seed."""
    system, control, params, noisy, d = _identity_cases()[case]
    runs = [
        _run(
            system=system,
            control=control,
            parameters=params,
            noisy=noisy,
            diffusion=d,
            store_every=9,
            backend=b,
        )
        for b in ("numba", "numpy")
    ]
    assert runs[0].backend == "numba" and runs[1].backend == "numpy"
    assert np.array_equal(runs[0].endpoints, runs[1].endpoints)
    assert np.array_equal(runs[0].paths, runs[1].paths)
    other = _run(
        system=system, control=control, parameters=params, noisy=noisy, diffusion=d, seed=9
    )
    assert not np.array_equal(runs[0].endpoints, other.endpoints)


def test_without_noise_every_path_follows_the_deterministic_solution():
    """D = 0 gives identical paths within O(h) of DOP853; a flipped flow is far away."""
    h = math.pi / 400
    ensemble = _run(diffusion=0.0, n_paths=3, max_step=h)
    assert np.all(ensemble.endpoints == ensemble.endpoints[0])
    exact = simulate(swimmer_in_shear(), square_wave(T_END), START, (0.0, T_END), SPHERE).final()
    assert np.max(np.abs(ensemble.endpoints[0] - exact)) < 2 * h
    flipped = square_wave(T_END, amplitude=-1.0)
    wrong = simulate(swimmer_in_shear(), flipped, START, (0.0, T_END), SPHERE).final()
    assert np.max(np.abs(ensemble.endpoints[0] - wrong)) > 100 * h


def _straight(d: float, n: int, seed: int = 17):
    still = PiecewiseConstant((0.0, T_END), (0.0,))
    return _run(control=still, diffusion=d, n_paths=n, seed=seed, max_step=math.pi / 200)


def test_orientation_variance_is_D_T_chi_square():
    """Var theta_e = D T (two-sided chi-square at level 0.001); 2 D is rejected."""
    d, n = 0.05, 4000
    theta = _straight(d, n).component("theta")
    statistic = lambda variance: (n - 1) * np.var(theta, ddof=1) / variance
    lo, hi = chi2.ppf(ALPHA / 2, n - 1), chi2.ppf(1 - ALPHA / 2, n - 1)
    assert lo <= statistic(d * T_END) <= hi
    assert not lo <= statistic(2 * d * T_END) <= hi


def test_mean_of_x_e_matches_exp_minus_D_t_over_2():
    """E x_e = cos(theta0) int exp(-D t/2) dt (z-test at 0.001); exp(-D t) is rejected."""
    d, n = 0.05, 4000
    x = _straight(d, n).component("x")
    se = np.std(x, ddof=1) / math.sqrt(n)
    mean = lambda rate: math.cos(START[2]) * (1 - math.exp(-rate * T_END)) / rate
    assert abs(x.mean() - mean(d / 2)) <= Z * se
    assert abs(x.mean() - mean(d)) > Z * se


def test_sigma_e_without_flow_matches_the_exact_straight_swimming_variance():
    """The 0.999 interval of sigma_e holds the exact value; the value for 2 D is outside."""
    d, n = 0.05, 4000
    positions = _straight(d, n).positions()
    s = spread(positions, confidence=1 - ALPHA)
    exact = lambda value: math.sqrt(
        float(
            sp.N(
                straight_swimming_variance().subs(
                    {D_SYMBOL: sp.Rational(str(value)), T_SYMBOL: 5 * sp.pi}
                ),
                30,
            )
        )
    )
    assert s.low <= exact(d) <= s.high
    assert not s.low <= exact(2 * d) <= s.high


def test_step_halving_shares_the_brownian_path():
    """Coarse and fine runs end with the same orientation (exact for E = 0); another seed does not."""
    still = PiecewiseConstant((0.0, T_END), (0.0,))
    options = dict(
        system=swimmer_in_shear(),
        control=still,
        z0=START,
        t_span=(0.0, T_END),
        parameters=SPHERE,
        noisy="theta",
        diffusion=0.05,
        n_paths=50,
        max_step=math.pi / 40,
    )
    pair = step_halving(**options, seed=3)
    assert pair.fine.n_steps == 2 * pair.coarse.n_steps
    coarse, fine = pair.coarse.component("theta"), pair.fine.component("theta")
    assert np.allclose(coarse, fine, rtol=0, atol=1e-12)
    other = step_halving(**options, seed=4).fine.component("theta")
    assert not np.allclose(coarse, other, rtol=0, atol=1e-3)
    gap = np.abs(pair.coarse.positions() - pair.fine.positions()).max()
    assert 0 < gap < 1.0  # the O(h) strong difference of the positions only


def test_invalid_arguments_raise_library_errors(monkeypatch):
    """Unknown states, negative D, bad counts, unsupported functions and a missing numba."""
    with pytest.raises(ModelError):
        _run(noisy="phi")
    with pytest.raises(ParameterError):
        _run(diffusion=-1.0)
    with pytest.raises(ParameterError):
        _run(diffusion={"x": 1.0})
    with pytest.raises(ParameterError):
        _run(n_paths=0)
    with pytest.raises(ParameterError):
        _run(max_step=0.0)
    with pytest.raises(ModelError):
        _run(z0=(0.0, 0.0))
    with pytest.raises(ModelError):
        _run(control=(1.0, 2.0))
    x, theta, u = sp.symbols("x theta u", real=True)
    odd = ControlSystem.from_equations("odd", {x: sp.gamma(theta), theta: u}, [u])
    with pytest.raises(ModelError):
        _run(system=odd, z0=(0.0, 0.0), parameters={})
    monkeypatch.setattr(ensembles, "numba_available", lambda: False)
    with pytest.raises(ParameterError):
        _run(backend="numba")
    assert _run(backend="auto", n_paths=2).backend == "numpy"


# ---------------------------------------------------------------------------
# sigma_e and its intervals
# ---------------------------------------------------------------------------


def test_spread_is_the_square_root_of_the_summed_sample_variances():
    """sigma_e^2 = Var x + Var y (ddof 1); a ddof-0 value differs."""
    rng = np.random.default_rng(2)
    p = rng.normal(size=(50, 2)) * [1.0, 3.0]
    s = spread(p)
    assert math.isclose(s.variance, p[:, 0].var(ddof=1) + p[:, 1].var(ddof=1), rel_tol=1e-13)
    assert not math.isclose(s.variance, p[:, 0].var() + p[:, 1].var(), rel_tol=1e-3)
    assert s.low < s.sigma < s.high and s.n == 50


def _coverage(confidence: float, paired: bool) -> tuple[int, int]:
    """How often the spread and ratio intervals hold the true values, over 400 samples."""
    rng = np.random.default_rng(8)
    hits_spread = hits_ratio = 0
    scale = np.array([1.0, 2.0])
    truth = math.sqrt(float(np.sum(scale**2)))
    for _ in range(400):
        w = rng.normal(size=(300, 2))
        a = w * scale
        b = 0.8 * w + 0.6 * rng.normal(size=(300, 2))  # correlated with a; sigma_b^2 = 2
        s = spread(a, confidence)
        r = spread_ratio(a, b, confidence, paired=paired)
        hits_spread += s.low <= truth <= s.high
        hits_ratio += r.low <= truth / math.sqrt(2.0) <= r.high
    return hits_spread, hits_ratio


def test_intervals_have_their_nominal_coverage():
    """95 % intervals cover 95 % of the time (binomial test at 0.001); 50 % ones are rejected."""
    for hits in _coverage(0.95, paired=True):
        assert binomtest(hits, 400, 0.95).pvalue > ALPHA
    for hits in _coverage(0.5, paired=True):
        assert binomtest(hits, 400, 0.95).pvalue < ALPHA


def test_unpaired_ratio_interval_is_too_wide_for_shared_noise():
    """Ignoring the pairing over-covers (binomial test at 0.001 against 95 %)."""
    _, hits = _coverage(0.95, paired=False)
    assert binomtest(hits, 400, 0.95).pvalue < ALPHA and hits > 0.95 * 400


def test_spread_rejects_bad_input():
    """Too few rows, non-finite values and a bad confidence raise ParameterError."""
    with pytest.raises(ParameterError):
        spread(np.zeros((1, 2)))
    with pytest.raises(ParameterError):
        spread(np.array([[0.0, np.nan], [1.0, 2.0]]))
    with pytest.raises(ParameterError):
        spread(np.ones((5, 2)), confidence=1.5)
    with pytest.raises(ParameterError):
        spread_ratio(np.ones((5, 2)), np.arange(10.0).reshape(5, 2))


# ---------------------------------------------------------------------------
# the experiment of Section 4.3
# ---------------------------------------------------------------------------


def test_square_wave_is_eq_noisy_flow():
    """+1 on [2n pi, (2n+1) pi), -1 on the next half period, up to 5 pi."""
    wave = square_wave(T_END)
    assert wave.breaks == tuple(k * math.pi for k in range(6))
    assert wave.values == (1.0, -1.0, 1.0, -1.0, 1.0)
    assert wave(math.pi) == -1.0 and wave(math.pi - 1e-9) == 1.0


def test_flow_and_no_flow_share_their_noise():
    """With one seed, theta_e(flow) - theta_e(no flow) is the noise-free -pi/2 for every path."""
    setting = paper_noise_setting(steps_per_half_period=50)
    flow = setting.ensemble(True, 0.05, 20, 1).component("theta")
    still = setting.ensemble(False, 0.05, 20, 1).component("theta")
    assert np.allclose(flow - still, -math.pi / 2, atol=1e-11)
    other = setting.ensemble(False, 0.05, 20, 2).component("theta")
    assert not np.allclose(flow - other, -math.pi / 2, atol=1e-3)


@pytest.fixture(scope="module")
def claim():
    return load_registry().get("noise-amplification")


@pytest.fixture(scope="module")
def paper_outcome(claim):
    from kalman.checks.noise import decide_noise_amplification

    return decide_noise_amplification(swimmer_in_shear(), claim.data, claim.printed_latex)


def test_noise_amplification_under_its_readings(paper_outcome):
    """Evidence: 65 % is rounded to 5 % (+-2.5): the sigma_e ratio holds up to D = 1e-2, not at
    1e-1 (58.6 %); the sigma_e^2 reading and the narrow tolerance are refuted, beside it."""
    outcome = paper_outcome
    assert outcome.verdict == Verdict.EVIDENCE
    value = float(outcome.details["small-noise amplification"])
    assert 0.67 < value < 0.675
    rows = outcome.details["sweep table"][1:]
    assert all("within 0.025" in r for r in rows)
    assert [r.endswith("holds") for r in rows] == [True, True, True, True, False]
    assert outcome.details["other reading: sigma_e^2 ratio (an effective diffusion coefficient)"]
    assert "refuted" in outcome.details["narrow tolerance: half a unit in the last printed digit"]
    assert "67.29 %" in outcome.conclusion and "65 %" in outcome.conclusion
    for key, text in outcome.details.items():
        if key.endswith("exact finite-D ratio") and not key.startswith("D = 1e-02"):
            assert "inside" in text


def test_noise_amplification_refutes_the_short_horizon(claim):
    """Over [0, pi] the small-noise value is 58.6 %, outside every case of 65 +- 2.5 %: refuted."""
    from kalman.checks.noise import decide_noise_amplification

    printed = claim.printed_latex[:2] + (r"t\in[0,\pi]",) + claim.printed_latex[3:]
    outcome = decide_noise_amplification(swimmer_in_shear(), claim.data, printed)
    assert outcome.verdict == Verdict.REFUTED
    assert "58.59 %" in outcome.reason


def test_noise_amplification_decides_on_the_small_noise_factor(claim):
    """Over [0, 6 pi] the small-noise value is 68.05 %, outside 65 +- 2.5 %: refuted, although
    the ratio at D = 1e-2 happens to fall inside (the part of the plotted D is evidence)."""
    from kalman.checks.noise import decide_noise_amplification

    printed = claim.printed_latex[:2] + (r"t\in[0,6\pi]",) + claim.printed_latex[3:]
    outcome = decide_noise_amplification(swimmer_in_shear(), claim.data, printed)
    assert outcome.verdict == Verdict.REFUTED
    assert "68.05 %" in outcome.reason and "'at the plotted D' (evidence)" in outcome.reason


def test_noise_amplification_printed_value_is_read(claim, paper_outcome):
    """A printed 70 % (rounded to 10 %: +-5 %) holds wherever 65 % did: no row turns to refuted."""
    from kalman.checks.noise import decide_noise_amplification

    seventy = decide_noise_amplification(
        swimmer_in_shear(), claim.data, claim.printed_latex[:3] + ("70\\%",)
    )
    assert seventy.verdict != Verdict.REFUTED
    held = [
        r.split(" | ")[0] for r in paper_outcome.details["sweep table"][1:] if r.endswith("holds")
    ]
    kept = [r.split(" | ")[0] for r in seventy.details["sweep table"][1:] if r.endswith("holds")]
    assert set(held) <= set(kept)


def test_a_flipped_flow_sign_changes_the_verdict(claim):
    """With u -> -u the exact factor drops to about 1.28: every sigma-reading row fails."""
    from kalman.checks.noise import decide_noise_amplification

    system = swimmer_in_shear()
    (u,) = system.controls
    wrong = ControlSystem(
        "flipped", system.states, system.controls, system.parameters, system.field.subs(u, -u)
    )
    outcome = decide_noise_amplification(wrong, claim.data, claim.printed_latex)
    assert outcome.verdict != Verdict.CONFIRMED
    assert abs(float(outcome.details["small-noise amplification"]) - 0.65) > 0.3
    rows = outcome.details["sweep table"][1:]
    assert not any(r.endswith("holds") for r in rows if "sigma_e ratio" in r)


# ---------------------------------------------------------------------------
# the figure
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_figure():
    from kalman.checks.figures.amplification import FIGURE, amplification_data

    data = amplification_data(
        (0.0, 1e-3, 1e-2, 1e-1), (1e-3, 1e-2), n_paths=40, panel_paths=5, curve_points=4
    )
    return FIGURE, data, FIGURE.draw(data)


def _by_gid(fig, gid):
    found = [a for ax in fig.axes for a in ax.get_children() if a.get_gid() == gid]
    assert len(found) == 1, gid
    return found[0]


def _drawn_matches(fig, data) -> bool:
    """Whether every artist of the figure shows exactly the given data."""
    checks = []
    for k in range(len(data.panel_diffusion)):
        for case, paths in (("flow", data.flow_paths[k]), ("still", data.still_paths[k])):
            segments = _by_gid(fig, f"paths-{case}-{k}").get_segments()
            checks.append(np.array_equal(np.stack(segments), np.swapaxes(paths, 0, 1)))
            checks.append(np.array_equal(_by_gid(fig, f"ends-{case}-{k}").get_offsets(), paths[-1]))
    for gid, triple in (
        ("sigma-flow", data.sigma_flow),
        ("sigma-still", data.sigma_still),
        ("ratio", data.ratio),
    ):
        points = _by_gid(fig, gid).get_xydata()
        checks.append(np.array_equal(points, np.column_stack([data.diffusion, triple[:, 0]])))
        bars = np.stack(_by_gid(fig, f"{gid}-interval").get_segments())
        checks.append(np.array_equal(bars[:, :, 1], triple[:, 1:]))
    for gid, values in (
        ("asymptote-flow", data.asymptote_flow),
        ("asymptote-still", data.asymptote_still),
        ("exact-ratio", data.exact_ratio),
    ):
        points = _by_gid(fig, gid).get_xydata()
        checks.append(np.array_equal(points, np.column_stack([data.curve_diffusion, values])))
    limit = _by_gid(fig, "small-noise-factor").get_xydata()[:, 1]
    checks.append(np.all(limit == float(data.small_noise_factor)))
    return all(checks)


def test_figure_draws_exactly_the_computed_data(small_figure):
    """Every path, endpoint, spread, interval and curve drawn equals the computed data."""
    spec, data, fig = small_figure
    assert spec.label == "fig:amplification"
    assert _drawn_matches(fig, data)


def test_figure_comparison_detects_wrong_data(small_figure):
    """A perturbed path, spread or asymptote is not what the figure shows."""
    import dataclasses

    _, data, fig = small_figure
    paths = data.flow_paths.copy()
    paths[1, 3, 2, 0] += 1e-9
    sigma = data.sigma_still.copy()
    sigma[0, 2] *= 1.001
    for wrong in (
        dataclasses.replace(data, flow_paths=paths),
        dataclasses.replace(data, sigma_still=sigma),
        dataclasses.replace(data, asymptote_flow=data.asymptote_flow * 1.01),
    ):
        assert not _drawn_matches(fig, wrong)


def test_figure_data_come_from_the_library(small_figure):
    """Panel (e) rows equal amplification_table and the asymptotes use the exact coefficients."""
    from kalman.checks.experiments.amplification import amplification_table
    from kalman.checks.experiments.noise_setup import paper_small_noise_amplification

    _, data, _ = small_figure
    table = amplification_table(
        (1e-3, 1e-2), n_paths=40, setting=paper_noise_setting(), base_seed=BASE_SEED
    )
    assert np.array_equal(data.sigma_flow[:, 0], [r.with_flow.sigma for r in table.rows])
    assert np.array_equal(data.ratio[:, 2], [r.ratio.high for r in table.rows])
    c = float(sp.N(paper_small_noise_amplification().with_flow.spread_coefficient, 20))
    assert np.allclose(data.asymptote_flow**2 / data.curve_diffusion, c, rtol=1e-14)
    assert np.all(data.flow_paths[0] == data.flow_paths[0][:, :1])  # D = 0: identical paths
