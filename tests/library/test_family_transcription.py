"""Each certified optimum of the textbook family against CasADi multiple shooting as N grows."""

from __future__ import annotations

import pytest

from kalman.mintime.examples import EXAMPLES
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions

#: the benchmark's search (``benchmarks/bench_singular.py``)
SEARCH = SearchOptions(max_arcs=3, starts=4)
#: the family members with a certified answer that no other test compares with CasADi
CERTIFIED = ("cross_current", "zermelo_ramp", "shear_rotation_swimmer")


@pytest.mark.parametrize("name", CERTIFIED)
def test_transcription_approaches_the_certified_optimum_from_above(name: str) -> None:
    """At N = 50, 100 CasADi's best T is above ours (to 1e-9) and closer at the larger N."""
    pytest.importorskip("casadi")
    from kalman.export.interop.opti import cold_starts, transcribe

    problem = EXAMPLES[name]()
    solution = solve_min_time(problem, SEARCH)
    assert solution.certificate.passed
    gaps = []
    for N in (50, 100):
        transcription = transcribe(problem, N, "multiple_shooting")
        results = [transcription.solve(guess) for guess in cold_starts(problem, 4)]
        best = min(r.T for r in results if r.success)
        gaps.append((best - solution.T) / solution.T)
    assert -1e-9 <= gaps[1] < gaps[0] < 1e-4
