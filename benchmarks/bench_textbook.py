"""The textbook minimum-time problems: kalman.solve_min_time (default options) against CasADi.

For each problem of the textbook client (``kalman.textbook``) it solves, in this one
process and side by side: :func:`kalman.solve_min_time` with its default options
(the call a user makes; the first call of a system includes its one-off symbolic
and compilation work, so each problem is solved twice and both walls are shown),
and the CasADi direct transcription of :mod:`kalman.export.opti` at
``N = 400`` (RK4 multiple shooting, the default cold start, build and solve).
It prints one line per problem: the times ``T`` found, the known ``T`` where it is
known in closed form, and the wall times.  Run from the repository root:
``python benchmarks/bench_textbook.py``.
"""

from __future__ import annotations

import math
import time

from kalman.export.opti import cold_starts, transcribe
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.textbook.systems import double_integrator, harmonic_oscillator

#: (label, system, initial state, known T or None)
PROBLEMS = (
    ("double integrator (1, 0)", double_integrator, (1, 0), 2.0),
    ("double integrator (2, 1)", double_integrator, (2, 1), 1 + 2 * math.sqrt(2.5)),
    ("oscillator (1, -1)", harmonic_oscillator, (1, -1), math.pi / 2),
    ("oscillator (3, 1)", harmonic_oscillator, (3, 1), None),
    ("oscillator (1, 1)", harmonic_oscillator, (1, 1), None),
    ("oscillator (0, 2)", harmonic_oscillator, (0, 2), None),
)


def problem(build, point) -> MinTimeProblem:
    system = build()
    names = [s.name for s in system.states]
    return MinTimeProblem(
        system, -1.0, 1.0, dict(zip(names, map(float, point))), dict.fromkeys(names, 0.0)
    )


def timed(call, *args):
    start = time.perf_counter()
    try:
        value = call(*args)
    except Exception as exc:  # a benchmark reports a failure and goes on
        value = exc
    return value, time.perf_counter() - start


def casadi_solve(p: MinTimeProblem):
    """Build the N = 400 transcription and solve it from the default cold start."""
    return transcribe(p, 400).solve(cold_starts(p, 1)[0])


def main() -> None:
    print(
        "problem | solver T | first wall s | second wall s | CasADi N=400 T | CasADi wall s | known T"
    )
    for label, build, point, known in PROBLEMS:
        p = problem(build, point)
        first, wall1 = timed(solve_min_time, p)
        _, wall2 = timed(solve_min_time, p)
        direct, wall_c = timed(casadi_solve, p)
        T = f"{first.T:.12g}" if hasattr(first, "T") else type(first).__name__
        Tc = (
            f"{direct.T:.10g} ({'converged' if direct.success else direct.status})"
            if hasattr(direct, "T")
            else type(direct).__name__
        )
        exact = "" if known is None else f"{known:.12g}"
        print(f"{label} | {T} | {wall1:.2f} | {wall2:.2f} | {Tc} | {wall_c:.2f} | {exact}")


if __name__ == "__main__":  # pragma: no cover
    main()
