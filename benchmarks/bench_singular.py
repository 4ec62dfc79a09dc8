"""The minimum-time solver on textbook problems with state-dependent singular arcs, versus CasADi.

For every problem of :mod:`kalman.mintime.examples`: the singular control
found by :func:`kalman.analysis.singular.singular_feedback` (order, state
feedback or costate form, and the form the solver integrates), the
structured solver's answer
(:func:`kalman.mintime.search.solve_min_time` with ``SEARCH``, global step
included) and its wall time, and direct transcription with CasADi + IPOPT
(:mod:`direct_transcription`, RK4 multiple shooting, 4 substeps) at
``N = 50, 100, 200`` from four constant-control cold starts, best successful
``T`` and the wall time of all starts.  Times are measured side by side in
this one process.

Run ``python benchmarks/bench_singular.py [NAME ...]``; prints a Markdown table.
"""

from __future__ import annotations

import sys
import time

from direct_transcription import cold_starts, transcribe

from kalman.analysis.singular import singular_feedback
from kalman.codegen.hamiltonian import cached_hamiltonian, symbolic_hamiltonian
from kalman.errors import KalmanError
from kalman.mintime.examples import EXAMPLES
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions

#: the search used for every problem (sequences up to 3 arcs, 4 starts, global step on)
SEARCH = SearchOptions(max_arcs=3, starts=4, global_step="on")
SIZES = (50, 100, 200)
COLD_STARTS = 4


def casadi_best(problem, N: int) -> tuple[float | None, float]:
    """Best successful ``T`` over the cold starts and the seconds for all of them."""
    started = time.perf_counter()
    transcription = transcribe(problem, N, "multiple_shooting")
    best = None
    for guess in cold_starts(problem, COLD_STARTS):
        result = transcription.solve(guess)
        if result.success and (best is None or result.T < best):
            best = result.T
    return best, time.perf_counter() - started


def main(names: list[str]) -> None:
    """Print one table row per problem."""
    print(
        "| problem | singular arcs | ours: T, sequence | optimality | ours s | "
        + " | ".join(f"CasADi N={N}: T (ours - CasADi), s" for N in SIZES)
        + " |"
    )
    print("|" + "---|" * (5 + len(SIZES)))
    for name in names or list(EXAMPLES):
        problem = EXAMPLES[name]()
        feedback = singular_feedback(cached_hamiltonian(problem.system))
        order = "none" if feedback.order is None else f"order {feedback.order}"
        form = "state feedback" if feedback.state_feedback else "costate form"
        if feedback.state_feedback and symbolic_hamiltonian(problem.system).singular_costate:
            form += " (integrated in costate form, the smaller formula)"
        started = time.perf_counter()
        try:
            solution = solve_min_time(problem, SEARCH)
            ours_T = solution.T
            ours = f"{solution.T:.10g}, {'-'.join(solution.kinds)}"
            optimality = solution.optimality.split(":")[0].split(",")[0]
        except KalmanError as error:
            ours_T, ours = None, f"{type(error).__name__}"
            optimality = str(error)[:60]
            fastest = getattr(error, "fastest_T", None)
            if fastest is not None:  # extremals were found, none passed the certificate
                failed = ", ".join(c.name for c in error.candidates[0].certificate.failed())
                ours += f" (fastest extremal T = {fastest:.10g} fails: {failed})"
            if getattr(error, "order", None) is not None:
                known = getattr(error, "global_T", None)
                yardstick = "not run" if known is None else f"T = {known:.6g}"
                optimality = (
                    f"no certified answer: singular order {error.order}, global step {yardstick}"
                )
        ours_s = time.perf_counter() - started
        cells = []
        for N in SIZES:
            T, seconds = casadi_best(problem, N)
            if T is None:
                cells.append(f"failed, {seconds:.2f}")
            else:
                gap = "" if ours_T is None else f" ({ours_T - T:+.1e})"
                cells.append(f"{T:.10g}{gap}, {seconds:.2f}")
        print(
            f"| {name} | {order}, {form} | {ours} | {optimality} | {ours_s:.2f} | "
            + " | ".join(cells)
            + " |",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1:])
