"""What the global step establishes, computed from its numbers; its warm start; one BLAS thread."""

from __future__ import annotations

import math
import os
import threading

import numpy as np
import pytest
import sympy as sp

import kalman
from kalman.mintime import search
from kalman.mintime.global_step import Transcription, interval_controls
from kalman.mintime.global_verdict import AGREEMENT, GLOBAL_GAP, global_verdict
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions
from kalman.runtime.threads import single_threaded, thread_limits
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

N = 16


def _record(T=float("nan"), cold=3, cold_T=float("nan"), warm_T=float("nan"), warm=True):
    """A global-step record with the given numbers (no states needed by the verdict)."""
    best = min((t for t in (cold_T, warm_T) if t == t), default=float("nan"))
    return Transcription(
        N, best if T != T else T, np.zeros(N), np.zeros((N + 1, 3)), best == best or T == T,
        cold + warm, 1, cold_T=cold_T, cold=cold, warm=warm, warm_T=warm_T, reference_T=2.0,
    )  # fmt: skip


def test_not_run_says_so():
    verdict = global_verdict(2.0, None)
    assert verdict.status == "not run" and verdict.text.endswith("no global step was run")
    assert not verdict.no_faster_control


def test_cold_starts_at_the_warm_starts_point_agree():
    """Cold T within the measured error of the warm start's: 'no faster control was found'."""
    warm = 2.0002  # measured error 1e-4
    verdict = global_verdict(2.0, _record(cold_T=warm * (1 + 1e-5), warm_T=warm))
    assert verdict.status == "agrees" and verdict.no_faster_control
    assert "no faster control was found by the direct transcription" in verdict.text
    assert verdict.measured_error == pytest.approx(1e-4)


def test_cold_starts_slower_than_the_extremals_basin_are_no_evidence():
    """Issue 27: a transcription slower than the certified T is said to be no evidence."""
    warm = 2.0002
    resolution = (warm - 2.0) + AGREEMENT * warm
    verdict = global_verdict(2.0, _record(cold_T=warm + 1.01 * resolution, warm_T=warm))
    assert verdict.status == "inconclusive" and not verdict.no_faster_control
    assert "no faster control" not in verdict.text and "no evidence of optimality" in verdict.text
    inside = global_verdict(2.0, _record(cold_T=warm + 0.99 * resolution, warm_T=warm))
    assert inside.status == "agrees"


def test_a_transcription_23_percent_slower_without_a_warm_start_says_nothing_of_optimality():
    verdict = global_verdict(2.0, _record(T=2.46, cold_T=2.46, warm=False))
    assert verdict.status == "inconclusive"
    assert "no faster control" not in verdict.text and "23.0% slower" in verdict.text
    near = global_verdict(2.0, _record(T=2.02, cold_T=2.02, warm=False))
    assert near.status == "agrees" and "no faster control was found" in near.text


def test_a_faster_transcription_beyond_the_allowance_refutes_optimality():
    allowance = GLOBAL_GAP / N
    fast = 2.0 / (1 + 1.01 * allowance)
    verdict = global_verdict(2.0, _record(cold_T=fast, warm_T=2.0001))
    assert verdict.status == "faster control found"
    assert verdict.text.startswith("NOT the global optimum")
    gray = global_verdict(2.0, _record(cold_T=2.0 / (1 + 0.99 * allowance), warm_T=2.0001))
    assert gray.status == "inconclusive" and "no evidence either way" in gray.text


def test_warm_start_alone_agrees_only_locally_and_says_so():
    verdict = global_verdict(2.0, _record(cold=0, warm_T=2.0001))
    assert verdict.status == "agrees locally"
    assert "no cold start was run" in verdict.text and "near it" in verdict.text


def test_an_answer_found_only_from_the_global_steps_seeds_is_credited_to_it():
    record = _record(cold_T=2.0001, warm_T=2.0001)
    verdict = global_verdict(2.0, record, seeded_only=True)
    assert verdict.status == "found a better extremal" and verdict.agreement == "agrees"
    assert "global step found a better extremal" in verdict.text
    again = global_verdict(2.0, record, first_T=2.5)
    assert again.status == "found a better extremal" and "20.00% faster" in again.text
    assert global_verdict(2.0, record).status == "agrees"


def figure3(r: float = 1.5) -> MinTimeProblem:
    return MinTimeProblem(
        swimmer_in_shear(), -1.0, 1.0, {"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        {"x": 1.0, "y": 2.0}, shape_parameters(r), periodic=("theta",),
    )  # fmt: skip


def test_default_figure3_solve_states_what_its_global_step_established():
    """Default options: cold starts and the warm start from the answer agree; auto: not run."""
    solution = solve_min_time(figure3())
    verdict = solution.global_step
    assert verdict.status == "agrees" and verdict.T == solution.T
    assert solution.optimality.startswith(verdict.text)
    assert solution.transcription.warm and solution.transcription.cold == 3
    assert abs(verdict.measured_error) < GLOBAL_GAP / N
    assert verdict.cold_T == pytest.approx(verdict.warm_T, rel=2 * abs(verdict.measured_error))
    auto = solve_min_time(figure3(), SearchOptions(global_step="auto"))
    assert auto.global_step.status == "not run" and auto.T == pytest.approx(solution.T, rel=1e-12)


def _double_integrator(x0: float, v0: float, v_final: float = 0.0) -> MinTimeProblem:
    x, v, a = sp.symbols("x v a", real=True)
    system = ControlSystem.from_equations("double_integrator", {x: v, v: a}, [a])
    return MinTimeProblem(system, -1.0, 1.0, {"x": x0, "v": v0}, {"x": 0, "v": v_final})


@pytest.mark.parametrize(
    ("start", "known"), [((1.0, 0.0), 2.0), ((2.0, 1.0), 1 + 2 * math.sqrt(2.5))]
)
def test_double_integrator_default_solve_is_the_textbook_answer(start, known):
    """One switch on x = -v|v|/2: T = 2 from (1, 0), 1 + 2 sqrt(2.5) from (2, 1)."""
    solution = solve_min_time(_double_integrator(*start))
    assert solution.kinds == ("min", "max")
    assert solution.T == pytest.approx(known, abs=1e-12)
    # a normal linear system steered to rest: the extremal is the unique optimum, no global step
    assert solution.global_step.status == "not needed"


def test_the_search_runs_first_and_the_global_step_checks_its_answer():
    """The search's own starts first; the cold starts then climb their ladder from the time scale.

    From (2, 1) to (0, 1/2), a target that is no equilibrium (so the global step runs), the
    time scale (distance / speed) is 2.06, below the minimum 1.5 + 2 sqrt(2.625) = 4.74.  The
    ladder starts there all the same (started at the answer's T alone, the cold starts stay
    in its basin: a faster basin below it is missed), and the answer stands, without seeds
    from the transcription, when no cold start beats it.
    """
    solution = solve_min_time(_double_integrator(2.0, 1.0, 0.5))
    record = solution.transcription
    assert record.cold == 6 and record.warm and record.converged == 2
    assert solution.global_step.status == "agrees"
    assert solution.coverage.seeds == 0
    assert solution.T == pytest.approx(1.5 + 2 * math.sqrt(2.625), abs=1e-12)
    assert "from 6 cold starts" in solution.optimality


def test_interval_controls_read_the_bound_on_a_bang_trajectory():
    """x' = v, v' = a under a = -1 then +1: the fitted interval controls are the bounds."""
    problem = _double_integrator(1.0, 0.0)
    t = np.linspace(0.0, 2.0, N + 1)
    v = np.where(t <= 1, -t, t - 2)
    x = np.where(t <= 1, 1 - t**2 / 2, (t - 2) ** 2 / 2)
    u = interval_controls(problem, np.column_stack([x, v]), 2.0)
    assert np.allclose(u, np.where(np.arange(N) < N // 2, -1.0, 1.0), atol=1e-12)


def test_single_threaded_limits_blas_and_restores_it_across_threads():
    """Nested and concurrent entries: one thread inside, the previous limits after the last exit."""
    before = thread_limits()
    inside, release = threading.Event(), threading.Event()
    seen = []

    def worker():
        with single_threaded():
            seen.append(set(thread_limits().values()))
            inside.set()
            release.wait(10)
            seen.append(set(thread_limits().values()))

    other = threading.Thread(target=worker)
    other.start()
    inside.wait(10)
    with single_threaded(), single_threaded():
        seen.append(set(thread_limits().values()))
    seen.append(set(thread_limits().values()))  # the worker is still inside
    release.set()
    other.join(10)
    assert all(s <= {1} for s in seen)
    assert thread_limits() == before


LOADED_LATER = """
import sys
import numpy
from kalman.runtime.threads import single_threaded, thread_limits
assert "scipy.linalg" not in sys.modules
with single_threaded():  # built when NumPy's BLAS alone is loaded
    import scipy.linalg  # SciPy's own OpenBLAS loads now
    with single_threaded():  # a nested entry finds it and limits it too
        inside = thread_limits()
print(len(inside), sorted(set(inside.values())))
with single_threaded():  # the next block limits every library from the start
    print(sorted(set(thread_limits().values())))
print(sorted(thread_limits().items()))
"""

#: the libraries' own limits, nothing limited
ORIGINAL = "import numpy, scipy.linalg\nfrom kalman.runtime.threads import thread_limits\nprint(sorted(thread_limits().items()))"


def test_a_library_loaded_after_the_first_block_is_limited_too():
    """SciPy's OpenBLAS, loaded inside a block (after the controller was built), is limited by
    the next entry, nested or not, and every library's own limit is back after the last exit."""
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}

    def run(code: str) -> list[str]:
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
        )
        return done.stdout.splitlines()

    out = run(LOADED_LATER)
    libraries, limits = out[0].split(" ", 1)
    assert int(libraries) >= 1 and limits == "[1]"
    assert out[1] == "[1]"
    assert out[2] == run(ORIGINAL)[0]


def test_solve_min_time_runs_single_threaded(monkeypatch):
    """The whole solve runs inside single_threaded()."""
    seen = []

    def record(context):
        seen.append(set(thread_limits().values()))
        return "solved"

    monkeypatch.setattr(search, "_passes", record)
    assert solve_min_time(figure3()) == "solved"
    assert seen and seen[0] <= {1}


def test_the_cold_ladder_finds_a_faster_basin_below_the_answers():
    """The swimmer (E = 0) from (0, 0, 0) to (0.5, 0.5, 0): the search's own starts reach
    only a slow max-min-max extremal (T = 34.74); the cold starts, climbing from the time
    scale, reach T = 24.62 and their readings seed the search to the faster one."""
    problem = kalman.MinTimeProblem(
        kalman.swimmer_in_shear(), -1.0, 1.0, {"x": 0, "y": 0, "theta": 0.0},
        {"x": 0.5, "y": 0.5, "theta": 0.0}, parameters={"E": 0.0},
    )  # fmt: skip
    solution = solve_min_time(problem, SearchOptions(other_readings=False))
    assert solution.T < 25.0 and solution.certificate.passed
    assert solution.kinds == ("max", "min", "max")
