"""The bang/singular structure of the paper's optima, tested against direct transcription.

The claim ``command-law-numerics`` certifies the optima; their structure is
bang/singular by construction of the solver.  Here it is compared with an
independent solution: CasADi + IPOPT multiple shooting (``benchmarks/direct_transcription.py``)
at ``N = 200``, whose control is free on every interval.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from kalman.checks.figures import care_needed, orientation
from kalman.mintime.search import solve_min_time

pytest.importorskip("casadi", reason="casadi is not installed (optional extra 'bench')")

_PATH = Path(__file__).resolve().parents[2] / "benchmarks" / "direct_transcription.py"
N = 200


def _direct():
    """Import ``benchmarks/direct_transcription.py`` as a module."""
    if "direct_transcription" in sys.modules:
        return sys.modules["direct_transcription"]
    spec = importlib.util.spec_from_file_location("direct_transcription", _PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def _mismatch(problem, arcs, result) -> float:
    """Largest |u_k - u(t_k)| over intervals at least two intervals away from a switch."""
    h = result.T / result.N
    mids = (np.arange(result.N) + 0.5) * h
    ends = np.cumsum([a.duration for a in arcs])
    switches = ends[:-1]
    worst = 0.0
    for k, t in enumerate(mids):
        if switches.size and np.min(np.abs(switches - t)) < 2 * h:
            continue
        arc = arcs[min(int(np.searchsorted(ends, t)), len(arcs) - 1)]
        target = 0.0 if arc.kind == "singular" else problem.bound(arc.kind)
        worst = max(worst, abs(result.u[k] - target))
    return worst / (problem.u_max - problem.u_min)


@pytest.fixture(scope="module", params=["figure3", "appendix_d"])
def case(request):
    """A paper problem, its certified optimum and the best CasADi solution at N = 200."""
    if request.param == "figure3":
        problem = care_needed.figure3_problem(care_needed.NOMINAL)
        solution = solve_min_time(problem)
    else:
        problem = orientation.orientation_problem(orientation.HEADINGS[0])
        family = orientation.orientation_solutions(orientation.ASPECT_RATIO)
        solution = family.solutions[0]
    dt = _direct()
    transcription = dt.transcribe(problem, N, "multiple_shooting")
    results = [r for r in map(transcription.solve, dt.cold_starts(problem)) if r.success]
    return problem, solution, min(results, key=lambda r: r.T)


def test_transcription_finds_the_same_time(case) -> None:
    """CasADi's best T at N = 200 agrees with the certified T to 1e-4 relative, not below it."""
    problem, solution, best = case
    assert abs(best.T - solution.T) <= 1e-4 * solution.T


def test_transcription_control_has_the_same_arcs(case) -> None:
    """Away from switches CasADi's control is at the same bound, or at u = 0 on singular arcs."""
    problem, solution, best = case
    assert _mismatch(problem, solution.arcs, best) < 0.02


def test_structure_test_refutes_exchanged_bounds(case) -> None:
    """The same comparison fails when min and max arcs are exchanged."""
    import dataclasses

    problem, solution, best = case
    swap = {"min": "max", "max": "min", "singular": "singular"}
    wrong = tuple(
        dataclasses.replace(
            a,
            kind=swap[a.kind],
            control=a.control if a.kind == "singular" else problem.bound(swap[a.kind]),
        )
        for a in solution.arcs
    )
    assert _mismatch(problem, wrong, best) > 0.5
