"""A singular arc is admissible only while its control stays within the bounds."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from kalman.errors import KalmanError
from kalman.mintime.certificates.certificate import certify
from kalman.mintime.examples import cross_current, cross_current_bounded
from kalman.mintime.propagators.arcs import propagator_for
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs, abandon_band
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions, sample_trajectory

#: the cross-current vehicle with the lower bound raised: Zermelo's u_s = -cos^2 theta
#: reaches -1 on the unconstrained optimum's singular arc, outside [-1/2, 1]
LOW = -0.5


@pytest.fixture(scope="module")
def constrained():
    """The cross-current problem with u in [-1/2, 1], and its unconstrained optimum."""
    free = cross_current()
    problem = cross_current_bounded()
    assert problem.u_min == LOW
    options = SearchOptions(max_arcs=3, starts=4)
    return problem, solve_min_time(free, options), solve_min_time(problem, options)


def _singular_controls(problem, solution) -> np.ndarray:
    """``-cos^2 theta`` sampled on the solution's singular arcs."""
    trajectory = sample_trajectory(problem, solution.arcs, 64)
    starts = np.concatenate([[0.0], np.cumsum([a.duration for a in solution.arcs])])
    on = np.zeros(trajectory.t.shape, dtype=bool)
    for arc, t0, t1 in zip(solution.arcs, starts[:-1], starts[1:]):
        if arc.kind == "singular":
            on |= (trajectory.t >= t0) & (trajectory.t <= t1)
    return -(np.cos(trajectory.z[on, 2]) ** 2)


def test_the_unconstrained_optimum_is_refused_by_the_certificate(constrained) -> None:
    """The unconstrained max-singular optimum fails "singular control within [u_min, u_max]"."""
    problem, free, _ = constrained
    assert free.kinds == ("max", "singular")
    assert _singular_controls(problem, free).min() < LOW - 0.4  # its u_s reaches about -1
    certificate = certify(problem, free.arcs)
    assert not certificate.passed
    failed = [c.name for c in certificate.failed()]
    assert failed == ["singular control within [u_min, u_max] (admissible)"]


def test_the_constrained_answer_keeps_its_singular_control_in_bounds(constrained) -> None:
    """The answer under u >= -1/2 is slower, certified, and its u_s stays within the bounds."""
    problem, free, solution = constrained
    assert solution.certificate.passed
    assert "singular" in solution.kinds
    u_s = _singular_controls(problem, solution)
    assert u_s.size and LOW <= u_s.min() and u_s.max() <= problem.u_max
    assert solution.T > free.T + 1e-3
    admissible = solution.certificate.condition(
        "singular control within [u_min, u_max] (admissible)"
    )
    assert admissible.passed and admissible.value == 0.0


def test_the_constrained_answer_agrees_with_direct_transcription(constrained) -> None:
    """CasADi multiple shooting at N = 100, 200 approaches the certified T from above."""
    pytest.importorskip("casadi")
    from kalman.export.interop.opti import cold_starts, transcribe

    problem, _, solution = constrained
    gaps = []
    for N in (100, 200):
        transcription = transcribe(problem, N, "multiple_shooting")
        results = [transcription.solve(guess) for guess in cold_starts(problem, 4)]
        best = min(r.T for r in results if r.success)
        gaps.append(best - solution.T)
    assert 0 <= gaps[1] < gaps[0] < 1e-4


def test_the_band_widens_the_bounds_by_the_control_range() -> None:
    """``abandon_band((-1/2, 1)) = (-2, 5/2)``."""
    assert abandon_band((LOW, 1.0)) == (-2.0, 2.5)


def test_an_arc_leaving_the_band_is_abandoned() -> None:
    """A singular arc whose u_s leaves the band is nan, alone or in a batch; sampling it raises."""
    from kalman.mintime.propagators.propagation import Arc
    from kalman.mintime.solution import sample_trajectory

    problem = dataclasses.replace(cross_current(), u_min=-0.1, u_max=0.1)
    prop = propagator_for(problem.system, problem.parameters, problem.bounds)
    assert isinstance(prop, IntegratedArcs)
    # from theta = 0, u_s = -cos^2 theta = -1 lies outside the band [-0.3, 0.3]
    z0 = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.4]])
    p0 = np.zeros((2, 3))
    tau = np.array([0.5, 0.5])
    step = prop.step(z0, p0, np.full(2, np.nan), np.ones(2, dtype=bool), tau)
    assert np.all(np.isnan(step.state[0])) and np.all(np.isfinite(step.state[1]))
    alone = prop.step(z0[:1], p0[:1], np.full(1, np.nan), np.ones(1, dtype=bool), tau[:1])
    assert np.all(np.isnan(alone.state))  # a batch of one, as the search may form, is not an error
    with pytest.raises(KalmanError, match="could not be integrated"):
        sample_trajectory(problem, (Arc("singular", 0.5, float("nan")),), 8)
    unbounded = propagator_for(problem.system, problem.parameters)
    free = unbounded.step(z0, p0, np.full(2, np.nan), np.ones(2, dtype=bool), tau)
    assert np.all(np.isfinite(free.state))


def test_a_constant_singular_control_outside_the_bounds_is_not_searched() -> None:
    """A constant u_s outside the bounds: singular arcs are not searched, and the record says why."""
    import sympy as sp

    from kalman.mintime.problem import MinTimeProblem
    from kalman.systems.system import ControlSystem

    x, y, theta, u = sp.symbols("x y theta u", real=True)
    # a Dubins car whose straight (singular) arc needs u = 1/2, above u_max = 1/4
    system = ControlSystem.from_equations(
        "offset_dubins", {x: sp.cos(theta), y: sp.sin(theta), theta: u - sp.Rational(1, 2)}, [u]
    )
    problem = MinTimeProblem(system, -1.0, 0.25, {"x": 0, "y": 0, "theta": 0}, {"x": 1, "y": -2})
    solution = solve_min_time(problem, SearchOptions(max_arcs=3, starts=3, global_step="off"))
    assert "singular" not in solution.kinds
    assert solution.coverage.singular_arcs == (
        "no singular arcs searched: the singular control u_s = 0.5 is outside "
        "[u_min, u_max] = [-1, 0.25]"
    )


@pytest.fixture(scope="module")
def poiseuille(session_derivation_folder):
    """The Poiseuille swimmer solved once (sequences of up to three arcs, four starts each); its
    symbolic Hamiltonian is read from the session's derivation cache when derived there."""
    from kalman.mintime.examples import poiseuille_swimmer
    from kalman.runtime.derivation_cache import CACHE_ENV

    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_ENV, session_derivation_folder)
        problem = poiseuille_swimmer()
    return problem, solve_min_time(problem, SearchOptions(max_arcs=3, starts=4))


def test_poiseuille_entry_beyond_the_bound_is_repaired_by_a_min_arc(poiseuille) -> None:
    """max-singular-min leaves u_min at the singular entry; max-min-singular-min is certified."""
    problem, solution = poiseuille
    assert solution.kinds == ("max", "min", "singular", "min")
    assert solution.certificate.passed
    assert solution.T == pytest.approx(2.01949748099, abs=1e-10)
    refused = [c for c in solution.runners_up if c.kinds == ("max", "singular", "min")]
    assert refused and refused[0].T < solution.T
    failed = [c.name for c in refused[0].certificate.failed()]
    assert failed == ["singular control within [u_min, u_max] (admissible)"]
    # its u_s starts at about -1.13 < u_min = -1: the excess is measured, not assumed
    excess = refused[0].certificate.condition("singular control within [u_min, u_max] (admissible)")
    assert excess.value == pytest.approx(0.127 / 2, abs=5e-3)
    record = {s.kinds: s for s in solution.coverage.sequences}
    assert record[("max", "min", "singular", "min")].extremals >= 1


def test_poiseuille_answer_agrees_with_direct_transcription(poiseuille) -> None:
    """CasADi multiple shooting at N = 100, 200, bounds enforced, approaches T from above."""
    pytest.importorskip("casadi")
    from kalman.export.interop.opti import cold_starts, transcribe

    problem, solution = poiseuille
    gaps = []
    for N in (100, 200):
        transcription = transcribe(problem, N, "multiple_shooting")
        results = [transcription.solve(guess) for guess in cold_starts(problem, 4)]
        gaps.append(min(r.T for r in results if r.success) - solution.T)
    assert 0 <= gaps[1] < gaps[0] < 1e-5


def test_an_extremal_that_cannot_be_integrated_alone_is_skipped_and_said(monkeypatch) -> None:
    """A candidate whose re-integration fails is not certified; the optimality text counts it."""
    import kalman.mintime.certificates.ranking as ranking

    real = ranking.certify
    calls = []

    def failing_first(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:  # the first runner-up, after the answer
            raise KalmanError("arcs: the trajectory could not be integrated")
        return real(*args, **kwargs)

    monkeypatch.setattr(ranking, "certify", failing_first)
    solution = solve_min_time(cross_current(), SearchOptions(max_arcs=3, starts=3))
    assert solution.certificate.passed and len(calls) >= 2
    assert "1 extremal(s) of the search could not be integrated alone" in solution.optimality


def test_extremals_that_none_can_be_integrated_alone_end_in_an_uncertified_error(
    monkeypatch,
) -> None:
    """When every extremal's re-integration fails, the error says so instead of certifying one."""
    import kalman.mintime.certificates.ranking as ranking
    from kalman.errors import UncertifiedError

    def failing(*args, **kwargs):
        raise KalmanError("arcs: the trajectory could not be integrated")

    monkeypatch.setattr(ranking, "certify", failing)
    # no continuation: its nearby problems would fail alike, and the same error is raised
    options = SearchOptions(max_arcs=2, starts=2, continuation=False)
    with pytest.raises(UncertifiedError, match="none could be integrated alone"):
        solve_min_time(cross_current(), options)


def test_closed_form_propagators_are_shared_across_bounds() -> None:
    """The closed form does not depend on the bounds; the integrated propagator does."""
    from kalman.systems.models import swimmer_in_shear

    shear = swimmer_in_shear()
    assert propagator_for(shear, {"E": 0.3}, (-1.0, 1.0)) is propagator_for(
        shear, {"E": 0.3}, (-5.0, 5.0)
    )
    system = cross_current().system
    a = propagator_for(system, {}, (-1.0, 1.0))
    assert a is propagator_for(system, {}, (-1.0, 1.0))
    assert a is not propagator_for(system, {}, (-0.5, 1.0))
    assert a.band == abandon_band((-1.0, 1.0))
