"""Singular arcs in costate form: kept where the costate cannot be eliminated, and solved."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kalman.analysis.singular import singular_feedback
from kalman.codegen.hamiltonian import cached_hamiltonian
from kalman.errors import ParameterError
from kalman.mintime.certificates.certificate import certify
from kalman.mintime.examples import cross_current, cross_current_log
from kalman.mintime.propagators.propagation import Arc
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions, sample_trajectory

#: sequences of up to two arcs, four starts each, the global step seeding them
SEARCH = SearchOptions(max_arcs=2, starts=4, global_step="on")


@pytest.fixture(scope="module")
def logged():
    """The cross-current vehicle with a free log (n = 4) and, as the reference, without it."""
    problem = cross_current_log()
    reference = solve_min_time(cross_current(), SearchOptions(max_arcs=2, starts=2))
    return problem, solve_min_time(problem, SEARCH), reference


def test_four_states_keep_the_costate_form():
    """H = 0, H1 = 0, {H1, H0} = 0 are 3 conditions on 4 costates: no state feedback, order 1."""
    feedback = singular_feedback(cached_hamiltonian(cross_current_log().system))
    assert feedback.order == 1
    assert feedback.control is None and not feedback.state_feedback
    assert "3 of 4 conditions independent" in feedback.note
    costates = set(cached_hamiltonian(cross_current_log().system).costates)
    assert feedback.costate_form.free_symbols & costates


def test_costate_form_reaches_the_state_feedback_optimum(logged):
    """The free log does not act on the motion: same arcs and T as the 3-state problem."""
    problem, solution, reference = logged
    assert solution.kinds == reference.kinds == ("max", "singular")
    assert solution.T == pytest.approx(reference.T, abs=1e-8)
    assert solution.certificate.passed
    assert "no faster control was found" in solution.optimality
    assert "costate form" in solution.coverage.singular_arcs
    singular = solution.arcs[1]
    assert singular.costate is not None and len(singular.costate) == 4


def test_the_singular_arc_follows_zermelo_law(logged):
    """Along the costate-form arc the control equals the eliminated 3-state law -cos(theta)^2."""
    problem, solution, _ = logged
    trajectory = sample_trajectory(problem, solution.arcs, 400)
    on_arc = trajectory.t > solution.switching_times[0] + 1e-9
    theta = trajectory.z[on_arc, 2]
    # d theta/dt = u on the arc: compare finite differences with -cos^2(theta)
    rate = np.gradient(theta, trajectory.t[on_arc])
    assert np.max(np.abs(rate[1:-1] + np.cos(theta[1:-1]) ** 2)) < 1e-4


def test_a_wrong_starting_costate_fails_the_certificate(logged):
    """Tilting the singular arc's costate by 1 % changes its control: the certificate refuses it."""
    problem, solution, _ = logged
    bang, singular = solution.arcs
    p = np.array(singular.costate)
    p[1] *= 1.01
    tilted = (bang, Arc("singular", singular.duration, math.nan, tuple(p)))
    assert certify(problem, solution.arcs).passed
    assert not certify(problem, tilted).passed


def test_a_costate_form_arc_needs_its_costate(logged):
    """A singular arc without Arc.costate cannot be propagated: a one-line ParameterError."""
    problem, solution, _ = logged
    bare = (solution.arcs[0], Arc("singular", solution.arcs[1].duration, math.nan))
    with pytest.raises(ParameterError, match="needs its starting costate") as info:
        sample_trajectory(problem, bare)
    assert "\n" not in str(info.value)


def test_casadi_converges_to_the_costate_form_optimum(logged):
    """CasADi RK4 multiple shooting approaches our T from above as N doubles."""
    transcription = pytest.importorskip("kalman.export.interop.opti")
    problem, solution, _ = logged
    gaps = []
    for N in (25, 50):
        nlp = transcription.transcribe(problem, N, "multiple_shooting")
        results = [nlp.solve(g) for g in transcription.cold_starts(problem, 4)]
        best = min(r.T for r in results if r.success)
        gaps.append(best - solution.T)
    assert gaps[1] < gaps[0] and gaps[1] > -1e-7
