"""Structured minimum-time solver versus direct transcription with CasADi + IPOPT.

Both solve the problem of eq. (``eq:ocp``) for the swimmer of eq. (``eq:motion``):

* Figure 3 (``fig:care_needed``): from the origin with ``theta0 = pi/2`` to
  ``(x, y) = (1, 2)``, ``u in [-1, 1]``, ``r in {1, 1.25, 1.5, 1.75, 2}`` and
  ``E = (r^2 - 1)/(r^2 + 1)``;
* Appendix D (``fig:orientation``): the same endpoints with ``u in [-5, 5]`` and a
  prescribed final heading ``theta_f`` (met modulo ``2 pi``); the paper does not
  state ``r`` there, ``r = 1.5`` (the Figure 3 reference shape) is assumed.

Ours is :func:`kalman.mintime.search.solve_min_time`, timed over the whole solve (arc
search and certificate), best of ``--repeat`` runs; the first solve of each problem is
also printed (the first of the run includes deriving and generating the model's code,
which is done once per model).  Its exactness is checked independently: the optimal
control is re-integrated by :func:`kalman.simulation.simulate.simulate_mpmath` (30 digits)
and the target miss ``delta`` converted to an error in ``T`` to first order,
``|p(T) . delta|`` (``dT/dz_f = p(T)`` for the normal scaling ``p0 = -1``).  CasADi is
:mod:`kalman.export.opti` at ``N`` = 50, 100, 200, 400 intervals, RK4 multiple
shooting (4 substeps) and Gauss-Legendre collocation (degree 3), each from six
constant-control cold starts; IPOPT settings are
``kalman.export.opti.IPOPT_OPTIONS`` (tol = constr_viol_tol = 1e-10).  Times
are measured side by side in this one process, so their ratios do not depend
on the machine; absolute seconds do.

The ratio of issue 11 is CasADi multiple shooting at ``N = 200`` (build and one solve
from its known-good cold start) over ours; collocation, faster here, is the second
column.  For it the three runs are taken in turn ``--repeat`` times and the best time
of each is kept, so that all three see the same load on a shared machine.

A cold start "succeeds" when IPOPT returns ``Solve_Succeeded`` with constraint
residuals <= 1e-8; a successful start "lands on a worse optimum" when its ``T``
exceeds the certified ``T*`` by more than ``REL_GAP * T*``; a ``T`` below
``T* - REL_GAP * T*`` is reported as CasADi beating the certified time.

Run ``python benchmarks/bench_mintime.py [--quick] [--repeat K]``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

from kalman.export.opti import DirectResult, Guess, cold_starts, transcribe
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear

#: Relative gap in ``T`` separating distinct local optima from discretisation error: the
#: latter, at the optimum, was at most about 4e-7 (Figure 3, N = 50) and 1.3e-5 (Appendix D,
#: N = 100) relative in our runs; a start further than ``REL_GAP * T*`` from ``T*`` is
#: counted as a different optimum.
REL_GAP = 1e-4
FIGURE3_RATIOS = (1.0, 1.25, 1.5, 1.75, 2.0)
APPENDIX_D_HEADINGS = (0.0, math.pi / 2, math.pi, 3 * math.pi / 2)
APPENDIX_D_RATIO = 1.5
ALL_N = (50, 100, 200, 400)
RATIO_N = 200
#: issue 11: a Figure 3 solve at least this many times faster than multiple shooting at RATIO_N
TARGET = 30.0
SCHEMES = ("multiple_shooting", "collocation")
SHORT = {"multiple_shooting": "MS", "collocation": "COL"}


@dataclass(frozen=True)
class Ours:
    """The structured solver's answer and its best-of-k wall time."""

    T: float
    certified: bool
    arcs: int
    seconds: float
    first_seconds: float = math.nan
    T_error: float = math.nan


@dataclass(frozen=True)
class Direct:
    """Six cold starts of one transcription (one ``N``, one scheme)."""

    N: int
    scheme: str
    results: tuple[DirectResult, ...]
    build_seconds: float

    @property
    def solved(self) -> tuple[DirectResult, ...]:
        """The starts IPOPT solved."""
        return tuple(r for r in self.results if r.success)

    @property
    def best(self) -> DirectResult | None:
        """The solved start with the smallest ``T`` (``None`` if none solved)."""
        return min(self.solved, key=lambda r: r.T, default=None)

    @property
    def total_seconds(self) -> float:
        """Build plus all six solves."""
        return self.build_seconds + sum(r.wall_seconds for r in self.results)

    def counts(self, T_star: float) -> tuple[int, int, int]:
        """``(failed, worse, better)`` starts relative to the certified ``T_star``."""
        gap = REL_GAP * T_star
        failed = len(self.results) - len(self.solved)
        worse = sum(r.T > T_star + gap for r in self.solved)
        better = sum(r.T < T_star - gap for r in self.solved)
        return failed, worse, better


def problem_for(r: float, u_bound: float, target: dict[str, float]):
    """The minimum-time problem of eq. (``eq:ocp``) for aspect ratio ``r``."""
    from kalman.mintime.problem import MinTimeProblem

    return MinTimeProblem(
        swimmer_in_shear(),
        u_min=-u_bound,
        u_max=u_bound,
        initial={"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        target=target,
        parameters=shape_parameters(r),
        t_max=None,
        periodic=("theta",),
    )


def timed(repeat: int, run: Callable[[], object]) -> tuple[object, float, float]:
    """The last result of ``run``, its smallest wall time over ``repeat`` calls, and the first's."""
    times = []
    out = None
    for _ in range(repeat):
        start = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - start)
    return out, min(times), times[0]


def best_of(repeat: int, run: Callable[[], object]) -> tuple[object, float]:
    """The last result of ``run`` and its smallest wall time over ``repeat`` calls."""
    out, best, _ = timed(repeat, run)
    return out, best


def T_error(problem, solution) -> float:
    """``|p(T) . delta|``: the error in ``T`` to first order, ``delta`` the target miss at 30 digits.

    The control is re-integrated by :func:`kalman.simulation.simulate.simulate_mpmath`
    (independent of the closed forms); periodic states are compared modulo ``2 pi``.
    Returns ``nan`` when a singular arc has a state-dependent control.
    """
    from kalman.errors import ModelError
    from kalman.simulation.extrapolation import simulate_mpmath

    try:
        control = solution.control
    except ModelError:
        return math.nan
    final = simulate_mpmath(
        problem.system, control, list(problem.initial_state), (0.0, solution.T),
        problem.parameters, dps=30,
    ).final()  # fmt: skip
    names = problem.state_names
    error = 0.0
    for name, value in problem.target.items():
        k = names.index(name)
        gap = float(final[k] - value)
        if name in getattr(problem, "periodic", ()):
            gap = math.remainder(gap, 2 * math.pi)
        error += float(solution.certificate.costate_final[k]) * gap
    return abs(error)


def _ours_options():
    """The search as issue 11 times it (search + certificates): the global step off, as the
    paper's sweeps run closed-form arcs (``global_step="auto"``); it is timed apart."""
    from kalman.mintime.solution import SearchOptions

    return SearchOptions(global_step="auto")


def solve_ours(problem, repeat: int) -> Ours:
    """Time :func:`kalman.mintime.search.solve_min_time` on ``problem``, best of ``repeat``."""
    from kalman.errors import KalmanError
    from kalman.mintime.search import solve_min_time

    try:
        options = _ours_options()
        solution, seconds, first = timed(max(repeat, 2), lambda: solve_min_time(problem, options))
    except KalmanError as error:  # no certified extremal: report it, keep benchmarking
        print(f"solve_min_time failed: {error}")
        return Ours(T=math.nan, certified=False, arcs=0, seconds=math.nan)
    return Ours(
        T=float(solution.T),
        certified=bool(solution.certificate.passed),
        arcs=len(solution.arcs),
        seconds=seconds,
        first_seconds=first,
        T_error=T_error(problem, solution),
    )


def solve_direct(problem, N: int, scheme: str) -> Direct:
    """Build one transcription and solve it from the six cold starts."""
    transcription = transcribe(problem, N, scheme)
    results = tuple(transcription.solve(g) for g in cold_starts(problem))
    return Direct(N, scheme, results, transcription.build_seconds)


def endpoint_miss(problem, result: DirectResult) -> float:
    """Largest target miss of ``result``'s control re-integrated by DOP853 at 1e-12.

    Periodic states are compared modulo ``2 pi``; this checks the transcription's
    answer independently of its own discretisation.
    """
    system = problem.system
    breaks = tuple(result.T * k / result.N for k in range(result.N + 1))
    z0 = [problem.initial[s.name] for s in system.states]
    trajectory = simulate(
        system,
        PiecewiseConstant(breaks, tuple(float(v) for v in result.u)),
        z0,
        (0.0, result.T),
        problem.parameters,
        t_eval=(0.0, result.T),
    )
    final = dict(zip(trajectory.states, trajectory.final()))
    misses = []
    for name, value in problem.target.items():
        gap = final[name] - value
        if name in getattr(problem, "periodic", ()):
            gap = math.remainder(gap, 2 * math.pi)
        misses.append(abs(gap))
    return max(misses)


def _build_and_solve(problem, N: int, scheme: str, guess: Guess) -> DirectResult:
    """Build the transcription and solve it from ``guess`` (the work timed for CasADi)."""
    return transcribe(problem, N, scheme).solve(guess)


def _fmt_T(value: float | None) -> str:
    return f"{value:.15g}" if value is not None else "-"


def _fmt_gap(value: float | None, T_star: float) -> str:
    return f"{abs(value - T_star):.1e}" if value is not None else "-"


def _fmt_miss(problem, best: DirectResult | None) -> str:
    return f"{endpoint_miss(problem, best):.0e}" if best is not None else "-"


def figure3(ratios: Sequence[float], sizes: Sequence[int], repeat: int) -> list[float]:
    """Print the Figure 3 table; return the ratios CasADi multiple shooting (N = RATIO_N)/ours."""
    print("Figure 3: (0,0), theta0 = pi/2 -> (1,2), u in [-1,1]")
    header = (
        f"{'r':>5} {'T* (certified)':>18} {'cert':>4} {'arcs':>4} {'T err':>7} {'ours[s]':>8} | "
        f"{'N':>4} {'sch':>3} {'best T':>18} {'|T-T*|':>8} {'miss':>7} {'ok/6':>4} {'worse':>5} "
        f"{'build[s]':>8} {'best[s]':>7} {'all6[s]':>7}"
    )
    print(header)
    print("-" * len(header))
    alarms: list[str] = []
    rows: list[tuple[float, object, Ours, Direct]] = []
    for r in ratios:
        problem = problem_for(r, 1.0, {"x": 1.0, "y": 2.0})
        ours = solve_ours(problem, repeat)
        lead = (
            f"{r:5.2f} {ours.T:18.15g} {('yes' if ours.certified else 'NO'):>4} {ours.arcs:4d} "
            f"{ours.T_error:7.0e} {ours.seconds:8.4f}"
        )
        for N in sizes:
            for scheme in SCHEMES:
                direct = solve_direct(problem, N, scheme)
                rows.append((r, problem, ours, direct))
                best = direct.best
                failed, worse, better = direct.counts(ours.T)
                best_s = best.build_seconds + best.wall_seconds if best else math.nan
                print(
                    f"{lead} | {N:4d} {SHORT[scheme]:>3} {_fmt_T(best and best.T):>18} "
                    f"{_fmt_gap(best and best.T, ours.T):>8} {_fmt_miss(problem, best):>7} "
                    f"{len(direct.solved):2d}/6 {worse:5d} "
                    f"{direct.build_seconds:8.3f} {best_s:7.3f} {direct.total_seconds:7.3f}"
                )
                lead = " " * len(lead)
                if better:
                    alarms.append(
                        f"r = {r}: CasADi N = {N} {scheme} found T = {best.T:.15g} < certified "
                        f"T* = {ours.T:.15g} (gap {ours.T - best.T:.3e})"
                    )
    print()
    return _ratio_table(rows, repeat, alarms)


def interleaved_seconds(runs: dict[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Best-of-``repeat`` wall time of each run, the runs taken in turn in every round.

    Interleaving puts every side under the same load, so the ratios of the best
    times hold on a shared machine better than times measured minutes apart.
    """
    best = dict.fromkeys(runs, math.inf)
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.perf_counter()
            run()
            best[name] = min(best[name], time.perf_counter() - start)
    return best


def _ratio_table(
    rows: list[tuple[float, object, Ours, Direct]], repeat: int, alarms: list[str]
) -> list[float]:
    """Print CasADi(N = RATIO_N)/ours per scheme and r; return the multiple-shooting ratios."""
    from kalman.mintime.search import solve_min_time

    print(
        f"Wall-time ratio CasADi + IPOPT (N = {RATIO_N}, build + one solve from its known-good "
        f"cold start) / ours (search + certificates), same process, interleaved, best of {repeat}"
    )
    print(
        f"{'r':>5} {'ours[s]':>8} {'first[s]':>8} {'+global':>8} | {'MS[s]':>7} {'MS/ours':>8} | "
        f"{'COL[s]':>7} {'COL/ours':>8}"
    )
    ratios = []
    for r in dict.fromkeys(row[0] for row in rows):
        chosen = [(p, o, d) for rr, p, o, d in rows if rr == r and d.N == RATIO_N]
        if not chosen or math.isnan(chosen[0][1].T):
            continue
        problem, ours = chosen[0][0], chosen[0][1]
        runs: dict[str, Callable[[], object]] = {
            "ours": partial(solve_min_time, problem, _ours_options()),
            "ours+global": partial(solve_min_time, problem),  # the default: global step on
        }
        for _, _, direct in chosen:
            if direct.best is not None:
                runs[direct.scheme] = partial(
                    _build_and_solve, problem, RATIO_N, direct.scheme, direct.best.guess
                )
        best = interleaved_seconds(runs, repeat)
        ms = best.get("multiple_shooting", math.nan)
        col = best.get("collocation", math.nan)
        if math.isfinite(ms):
            ratios.append(ms / best["ours"])
        print(
            f"{r:5.2f} {best['ours']:8.4f} {ours.first_seconds:8.4f} {best['ours+global']:8.4f} | "
            f"{ms:7.3f} "
            f"{ms / best['ours']:8.1f} | {col:7.3f} {col / best['ours']:8.1f}"
        )
    for line in alarms:
        print("ALERT:", line)
    print()
    return ratios


def appendix_d(headings: Sequence[float], sizes: Sequence[int], repeat: int) -> None:
    """Print the Appendix D table: failed / worse / matching cold starts per heading."""
    print(
        f"Appendix D: (0,0), theta0 = pi/2 -> (1,2, theta_f), u in [-5,5], r = {APPENDIX_D_RATIO}"
    )
    header = (
        f"{'theta_f':>8} {'T* (certified)':>18} {'cert':>4} {'ours[s]':>8} | {'N':>4} {'sch':>3} "
        f"{'best T':>18} {'|T-T*|':>8} {'miss':>7} {'fail':>4} {'worse':>5} {'match':>5} {'better':>6} "
        f"{'all6[s]':>7}"
    )
    print(header)
    print("-" * len(header))
    failed_total = worse_total = starts_total = better_total = compared_total = 0
    statuses: dict[str, int] = {}
    alarms: list[str] = []
    for theta_f in headings:
        problem = problem_for(APPENDIX_D_RATIO, 5.0, {"x": 1.0, "y": 2.0, "theta": theta_f})
        ours = solve_ours(problem, repeat)
        lead = f"{theta_f:8.4f} {ours.T:18.15g} {('yes' if ours.certified else 'NO'):>4} {ours.seconds:8.4f}"
        for N in sizes:
            for scheme in SCHEMES:
                direct = solve_direct(problem, N, scheme)
                failed, worse, better = direct.counts(ours.T)
                match = len(direct.results) - failed - worse - better
                best = direct.best
                classified = f"{worse:5d} {match:5d} {better:6d}"
                if math.isnan(ours.T):  # no certified T* to compare with
                    worse = better = 0
                    classified = f"{'-':>5} {'-':>5} {'-':>6}"
                failed_total += failed
                worse_total += worse
                starts_total += len(direct.results)
                compared_total += 0 if math.isnan(ours.T) else len(direct.results)
                better_total += better
                for result in direct.results:
                    if not result.success:
                        statuses[result.status] = statuses.get(result.status, 0) + 1
                print(
                    f"{lead} | {N:4d} {SHORT[scheme]:>3} {_fmt_T(best and best.T):>18} "
                    f"{_fmt_gap(best and best.T, ours.T):>8} {_fmt_miss(problem, best):>7} "
                    f"{failed:4d} {classified} {direct.total_seconds:7.3f}"
                )
                lead = " " * len(lead)
                if better:
                    alarms.append(
                        f"theta_f = {theta_f:.4f}: CasADi N = {N} {scheme} found "
                        f"T = {best.T:.15g} < certified T* = {ours.T:.15g} "
                        f"(gap {ours.T - best.T:.3e}, re-integrated miss "
                        f"{endpoint_miss(problem, best):.0e})"
                    )
                elif not ours.certified and best is not None:
                    alarms.append(
                        f"theta_f = {theta_f:.4f}: no certified T*, CasADi N = {N} {scheme} "
                        f"reaches the target in T = {best.T:.15g} (re-integrated miss "
                        f"{endpoint_miss(problem, best):.0e})"
                    )
    print(f"cold starts: {starts_total}, failed (IPOPT did not solve) {failed_total}")
    print(
        f"with a certified T* ({compared_total} starts): worse optimum {worse_total}, "
        f"below the certified T* (CasADi faster) {better_total}"
    )
    print("failures by IPOPT status:", ", ".join(f"{k} {v}" for k, v in sorted(statuses.items())))
    for line in alarms:
        print("ALERT:", line)
    print()


def main(argv: Sequence[str] | None = None) -> None:
    """Run both tables and print the machine-independent ratios."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="r in {1, 1.5}, N in {50, 200}")
    parser.add_argument("--repeat", type=int, default=3, help="best-of-k timing (default 3)")
    args = parser.parse_args(argv)
    repeat = args.repeat
    if repeat < 1:
        parser.error(f"--repeat: must be a positive integer, got {repeat}")
    ratios_r = (1.0, 1.5) if args.quick else FIGURE3_RATIOS
    sizes = (50, RATIO_N) if args.quick else ALL_N
    headings = APPENDIX_D_HEADINGS[:2] if args.quick else APPENDIX_D_HEADINGS
    print(f"REL_GAP = {REL_GAP:g}; timings best of {repeat}\n")
    ratios = figure3(ratios_r, sizes, repeat)
    appendix_d(headings, (100, RATIO_N) if not args.quick else (RATIO_N,), repeat)
    if ratios:
        print("=" * 72)
        print(
            f"MACHINE-INDEPENDENT RATIO  CasADi(N = {RATIO_N}, multiple shooting, one known-good "
            "cold start) / ours"
        )
        print(
            f"  min {min(ratios):.1f}   median {statistics.median(ratios):.1f}   "
            f"max {max(ratios):.1f}   over r = {', '.join(f'{r:g}' for r in ratios_r)}"
        )
        met = "met" if min(ratios) >= TARGET else "NOT met"
        print(f"  target >= {TARGET:g} at every r: {met}")
        print("=" * 72)


if __name__ == "__main__":
    main()
