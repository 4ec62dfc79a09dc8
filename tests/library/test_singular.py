"""Singular arcs in state-feedback form, the global step and the truthful certificate."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from kalman.analysis.pontryagin import hamiltonian
from kalman.analysis.singular import singular_feedback
from kalman.codegen.hamiltonian import cached_hamiltonian
from kalman.errors import ParameterError, UncertifiedError
from kalman.mintime.examples import EXAMPLES, cross_current, jet
from kalman.mintime.global_step import arcs_from_transcription, transcribe_min_time
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.propagation import Arc
from kalman.mintime.search import _optimality, _unanswered, solve_min_time
from kalman.mintime.solution import SearchOptions
from kalman.systems.models import swimmer_in_flow, swimmer_in_shear

THETA = sp.Symbol("theta", real=True)
#: a small search: sequences of up to two arcs, two starts each (the global step seeds it)
SMALL = SearchOptions(max_arcs=2, starts=2)


@pytest.fixture(scope="module")
def cross():
    """The cross-current vehicle solved once, with singular arcs and without."""
    problem = cross_current()
    return problem, solve_min_time(problem, SMALL)


def test_cross_current_singular_control_is_zermelo() -> None:
    """Eliminating the costate gives u_s = -cos^2 theta, order 1, and refutes -sin^2 theta."""
    feedback = singular_feedback(cached_hamiltonian(cross_current().system))
    assert feedback.order == 1 and feedback.state_feedback
    assert sp.simplify(feedback.control + sp.cos(THETA) ** 2) == 0
    assert sp.simplify(feedback.control + sp.sin(THETA) ** 2) != 0
    assert "costate eliminated" in feedback.note


def test_swimmer_singular_control_is_zero_without_elimination() -> None:
    """For eq. (2) the costate cancels from -H100/H101: u_s = 0, order 1."""
    feedback = singular_feedback(hamiltonian(swimmer_in_shear()))
    assert feedback.order == 1 and feedback.control == 0
    assert "the costate cancels" in feedback.note


def test_jet_has_an_order_two_singular_arc() -> None:
    """The jet's control first appears in d^4 H1/dt^4; on its axis (y = w = 0) u_s = 0."""
    feedback = singular_feedback(cached_hamiltonian(jet().system))
    assert feedback.order == 2
    assert len(feedback.derivatives) == 4
    y, w = sp.symbols("y w", real=True)
    assert feedback.control.subs({y: 0, w: 0}) == 0
    assert feedback.kelley_sign == -1


def test_rotation_has_no_singular_control() -> None:
    """In solid-body rotation the control never appears in the derivatives of H1."""
    feedback = singular_feedback(hamiltonian(swimmer_in_flow("rotation")))
    assert feedback.order is None and feedback.control is None
    assert "no singular control" in feedback.note


def test_state_feedback_matches_costate_form_numerically() -> None:
    """At random states, u_s(z) equals the costate form at p solving H0 = 1, H1 = H10 = 0."""
    problem = EXAMPLES["zermelo_ramp"]()
    ham = cached_hamiltonian(problem.system)
    feedback = singular_feedback(ham)
    c = problem.system.parameters[0]
    rows = [ham.H0, ham.H1, feedback.derivatives[1]]
    rng = np.random.default_rng(11)
    for z in rng.uniform(-1.0, 1.0, size=(5, 3)):
        at = dict(zip(problem.system.states, z)) | {c: 0.5}
        A = np.array([[float(sp.diff(r, q).subs(at)) for q in ham.costates] for r in rows])
        p = np.linalg.solve(A, [1.0, 0.0, 0.0])
        costate = float(feedback.costate_form.subs(at | dict(zip(ham.costates, p))))
        assert float(feedback.control.subs(at)) == pytest.approx(costate, abs=1e-12)


def test_cross_current_optimum_is_bang_then_singular(cross) -> None:
    """The textbook failure is fixed: bang then singular, a Pontryagin extremal, not bang-bang."""
    problem, solution = cross
    assert solution.kinds == ("max", "singular")
    assert solution.certificate.passed
    assert solution.certificate.summary().startswith("Pontryagin extremal")
    assert "no faster control was found" in solution.optimality
    assert solution.T == pytest.approx(4.33487, abs=2e-5)


def test_cross_current_agrees_with_transcription_as_N_grows(cross) -> None:
    """The SciPy transcription's T approaches the arc solver's T as N doubles."""
    problem, solution = cross
    gaps = []
    for N in (6, 12, 24):
        result = transcribe_min_time(problem, N, solution.T)
        assert result.success
        gaps.append(abs(result.T - solution.T))
    assert gaps[2] < gaps[1] < gaps[0]
    seed = arcs_from_transcription(problem, transcribe_min_time(problem, 16, solution.T))
    assert tuple(a.kind for a in seed) == solution.kinds


def test_bang_bang_only_is_not_called_optimal(cross) -> None:
    """Without singular arcs a bang-bang extremal (a detour) may pass, but is said NOT optimal."""
    problem, solution = cross
    bang = solve_min_time(problem, SearchOptions(max_arcs=3, starts=3, singular_arcs=False))
    assert "singular" not in bang.kinds and bang.certificate.passed
    assert bang.T > 2 * solution.T
    assert bang.optimality.startswith("NOT the global optimum")


def test_slower_than_the_global_step_is_said_not_optimal(cross) -> None:
    """An extremal beyond the transcription's allowance is reported as NOT the global optimum."""
    problem, solution = cross
    coarse = transcribe_min_time(problem, 16, solution.T)
    assert "no faster control" in _optimality(solution.T, coarse)
    verdict = _optimality(2.6 * solution.T, coarse)
    assert verdict.startswith("NOT the global optimum")
    assert f"T = {coarse.T:.6g}" in verdict


def test_singular_seed_is_accepted(cross) -> None:
    """A user's bang+singular seed, without random starts, leads to the same optimum."""
    problem, solution = cross
    seed = (Arc("max", 0.8, 1.0), Arc("singular", 3.5, math.nan))
    seeded = solve_min_time(problem, SearchOptions(starts=0, seeds=(seed,), global_step="off"))
    assert seeded.T == pytest.approx(solution.T, rel=1e-10)
    assert "no global step" in seeded.optimality


def test_certificate_reads_as_sentences(cross) -> None:
    """Conditions print their measure, rule and verdict, e.g. the shortest arc > 0."""
    _, solution = cross
    text = str(solution.certificate)
    assert "durations positive: shortest arc = " in text
    assert "(needs > 0e+00): holds" in text
    assert "FAILS" not in text


@pytest.mark.parametrize("E", [1.0, 2.0, -0.5])
def test_shape_outside_its_range_is_refused(E: float) -> None:
    """E = 1 (a needle), E = 2 and E < 0 are refused with a one-line error naming E."""
    with pytest.raises(ParameterError, match=r"E: .* outside its range \[0, 1\)"):
        MinTimeProblem(
            swimmer_in_shear(), -1, 1, {"x": 0, "y": 0, "theta": 0}, {"x": 1, "y": 1}, {"E": E}
        )


def test_global_step_runs_by_default_and_auto_skips_closed_forms(cross) -> None:
    """By default the global step runs for every system; "auto" skips eq. (2)'s closed forms."""
    _, solution = cross
    assert solution.coverage.global_step.startswith("direct transcription (N = 16")
    swimmer = MinTimeProblem(
        swimmer_in_shear(), -1, 1, {"x": 0, "y": 0, "theta": math.pi / 2}, {"x": 1, "y": 2},
        {"E": 5 / 13},
    )  # fmt: skip
    default = solve_min_time(swimmer)
    assert default.transcription is not None and default.transcription.success
    closed = solve_min_time(swimmer, SearchOptions(global_step="auto"))
    assert closed.coverage.global_step == "not run"
    assert closed.transcription is None
    assert "no global step was run" in closed.optimality
    assert closed.T == pytest.approx(default.T, rel=1e-12)


def test_order_two_failure_names_the_order_and_the_global_step() -> None:
    """Without an answer, the jet's error says order 2, chattering, and the global step's T."""
    order = singular_feedback(cached_hamiltonian(jet().system)).order
    coarse = transcribe_min_time(jet(), 8, 3.0)
    assert coarse.success
    text = _unanswered(order, coarse, True)
    assert "order 2" in text and "chatters (Fuller)" in text
    assert f"T = {coarse.T:.6g}" in text and "not certified" in text
    assert "chatters" not in _unanswered(1, coarse, True)
    assert "chatters" not in _unanswered(order, None, False)
    assert _unanswered(order, None, True).endswith("no global step was run")


@pytest.mark.slow
def test_jet_is_not_certified_and_the_error_says_why() -> None:
    """The order-2 jet: no certified answer, and the error carries the order and the global T."""
    # no continuation: its nearby problems end alike and the search's own error is raised
    # (the same error; with continuation the test took 480 of its 522 s in 83 more searches)
    options = SearchOptions(max_arcs=3, starts=4, global_step="on", continuation=False)
    with pytest.raises(UncertifiedError, match="order 2") as info:
        solve_min_time(jet(), options)
    error = info.value
    assert error.order == 2 and error.global_T is not None and error.global_T > 0
    assert f"T = {error.global_T:.6g}" in str(error) and "\n" not in str(error)


def test_one_run_derives_a_systems_singular_feedback_once(monkeypatch):
    """In one run (its derivation cache), derive's singular-control record, the solver's symbolic
    Hamiltonian and ``kalman show`` share one elimination, and give what it gives."""
    import kalman.analysis.singular as singular
    from kalman.analysis.singular import system_singular_feedback
    from kalman.codegen.hamiltonian import symbolic_hamiltonian
    from kalman.export.derive import derive_system
    from kalman.runtime.derivation_cache import run_cache
    from kalman.systems.system import ControlSystem

    x, y, th, u = sp.symbols("x y theta u", real=True)
    c = sp.Rational(7, 5)  # a current of its own, so no earlier test derived this system
    system = ControlSystem.from_equations(
        "boat", {x: sp.cos(th) + c * (1 - y**2), y: sp.sin(th), th: u}, controls=(u,)
    )
    calls = []  # the elimination's tests of a bracket, counted however it is reached
    vanishes = singular._vanishes
    monkeypatch.setattr(singular, "_vanishes", lambda e: calls.append(1) or vanishes(e))
    expected = singular_feedback(hamiltonian(system))
    once = len(calls)
    with run_cache():
        records = {e.name: e for e in derive_system(system, "boat", only=("singular-control",))}
        assert symbolic_hamiltonian(system).feedback == system_singular_feedback(system)
    assert once > 0 and len(calls) == 2 * once  # the elimination above, and one in the run
    assert records["boat-singular-control"].expr == expected.control
