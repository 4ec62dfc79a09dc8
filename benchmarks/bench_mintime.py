"""Structured minimum-time solver versus direct transcription with CasADi + IPOPT.

Both solve the problem of eq. (``eq:ocp``) for the swimmer of eq. (``eq:motion``):

* Figure 3 (``fig:care_needed``): from the origin with ``theta0 = pi/2`` to
  ``(x, y) = (1, 2)``, ``u in [-1, 1]``, ``r in {1, 1.25, 1.5, 1.75, 2}`` and
  ``E = (r^2 - 1)/(r^2 + 1)``;
* Appendix D (``fig:orientation``): the same endpoints with ``u in [-5, 5]`` and a
  prescribed final heading ``theta_f`` (met modulo ``2 pi``); the paper does not
  state ``r`` there, ``r = 1.5`` (the Figure 3 reference shape) is assumed.

Ours is :func:`kalman.mintime.search.solve_min_time` called as a user calls it, with its
default options (the global step on), timed over the whole solve (arc search, global step,
certificates), best of ``--repeat`` runs; the first solve of each problem is also printed
(the first of the run includes deriving and generating the model's code, which is done
once per model).  A column with ``SearchOptions(global_step="auto")`` (the global step
skipped on closed-form arcs, as the paper's sweeps run) is labelled so.  Its exactness is checked independently: the optimal
control is re-integrated by :func:`kalman.simulation.simulate.simulate_mpmath` (30 digits)
and the target miss ``delta`` converted to an error in ``T`` to first order,
``|p(T) . delta|`` (``dT/dz_f = p(T)`` for the normal scaling ``p0 = -1``).  CasADi is
:mod:`kalman.export.interop.opti` at ``N`` = 50, 100, 200, 400 intervals, RK4 multiple
shooting (4 substeps) and Gauss-Legendre collocation (degree 3), each from six
constant-control cold starts; IPOPT settings are
``kalman.export.interop.opti.IPOPT_OPTIONS`` (tol = constr_viol_tol = 1e-10).  Times
are measured side by side in this one process, so their ratios do not depend
on the machine; absolute seconds do.

The headline ratio (issue 22) is the baseline a CasADi user writes, over ours: a
``casadi.Opti`` with RK4 multiple shooting at ``N = 200``
(:func:`kalman.export.interop.opti.min_time_opti`), IPOPT with its default options and
``expand=True``, built and solved from its default guess, and where IPOPT fails there
from six constant-control cold starts in turn, the failed solves timed too
(:func:`opti_solve`).  The
ratio of issue 11, CasADi multiple shooting and collocation at ``N = 200`` with
``IPOPT_OPTIONS`` from the known-good cold start over ``global_step="auto"``, is printed
too.  The runs are taken in turn ``--repeat`` times and the best time of each is kept,
so that all see the same load.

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

import numpy as np

from kalman.export.interop.opti import DirectResult, Guess, cold_starts, transcribe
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
#: issue 11: a Figure 3 solve with ``global_step="auto"`` at least this many times faster than
#: multiple shooting at RATIO_N (IPOPT_OPTIONS, known-good cold start)
TARGET = 30.0
#: issue 22: the default Figure 3 solve at least this many times faster than the CasADi Opti
#: baseline (multiple shooting, N = RATIO_N, IPOPT defaults, expand=True), error in T <= T_ERROR
DEFAULT_TARGET = 10.0
T_ERROR = 1e-12
#: the Figure 3 shapes of the issue 22 target
TARGET_RATIOS = (1.0, 1.5, 2.0)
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


def _auto_options():
    """The search as issue 11 timed it: ``global_step="auto"``, which skips the global step on
    closed-form arcs (as the paper's sweeps run them); a labelled, non-default column."""
    from kalman.mintime.solution import SearchOptions

    return SearchOptions(global_step="auto")


def opti_problem(problem, N: int = RATIO_N, guess: Guess | None = None):
    """The CasADi baseline a user writes: ``min_time_opti`` with IPOPT's defaults, ``expand=True``.

    :func:`kalman.export.interop.opti.min_time_opti` builds the ``casadi.Opti`` (RK4
    multiple shooting, 4 substeps, its default guess, or ``guess``); its solver is then set
    to IPOPT with no option but silence, and the expression graph expanded to ``SX``.
    """
    from kalman.export.interop.opti import min_time_opti

    built = min_time_opti(problem, N, guess=guess)
    built.opti.solver(
        "ipopt",
        {"expand": True, "print_time": False, "error_on_fail": False},
        {"print_level": 0, "sb": "yes"},
    )
    return built


def _opti_attempt(problem, N: int, guess: Guess | None):
    """``(T, IPOPT status, (u, states))`` of one solve; ``T = nan`` and no values if it failed."""
    built = opti_problem(problem, N, guess)
    try:
        solved = built.opti.solve()
        T = float(solved.value(built.T))
    except RuntimeError:  # a failed solve raises in some CasADi versions
        T = math.nan
    status = str(built.opti.stats().get("return_status", "unknown"))
    if status != "Solve_Succeeded" or not math.isfinite(T):
        return math.nan, status, None
    u = np.asarray(solved.value(built.u), dtype=float).ravel()
    return T, status, (u, np.asarray(solved.value(built.z), dtype=float).T)


def opti_solution(problem, N: int = RATIO_N) -> tuple[float, str, tuple | None]:
    """Build and solve :func:`opti_problem` as a user does: ``(T, IPOPT status, (u, states))``.

    From the default guess first; where IPOPT does not succeed there, from each of the six
    constant-control cold starts of :func:`~kalman.export.interop.opti.cold_starts` in turn
    (a new ``Opti`` each), until one succeeds.  The time of a call includes the failed
    solves; the status says which start succeeded.  ``T = nan`` and no values if none does.
    """
    T, status, values = _opti_attempt(problem, N, None)
    if math.isfinite(T):
        return T, status, values
    first = status
    starts = cold_starts(problem)
    for k, guess in enumerate(starts, 1):
        T, status, values = _opti_attempt(problem, N, guess)
        if math.isfinite(T):
            status = f"{status} from cold start {k} of {len(starts)} (default guess: {first})"
            return T, status, values
    return math.nan, f"{first}, and from every cold start", None


def opti_solve(problem, N: int = RATIO_N) -> tuple[float, str]:
    """``(T, IPOPT status)`` of :func:`opti_solution`, the baseline's call as a user makes it."""
    T, status, _ = opti_solution(problem, N)
    return T, status


def solve_ours(problem, repeat: int) -> Ours:
    """Time the default :func:`kalman.mintime.search.solve_min_time` on ``problem``, best of ``repeat``."""
    from kalman.errors import KalmanError
    from kalman.mintime.search import solve_min_time

    try:
        solution, seconds, first = timed(max(repeat, 2), lambda: solve_min_time(problem))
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
    breaks = tuple(result.T * k / result.N for k in range(result.N + 1))
    return piecewise_miss(problem, breaks, result.u)


def piecewise_miss(problem, breaks: Sequence[float], u: Sequence[float]) -> float:
    """Largest target miss of the control ``u[k]`` on ``[breaks[k], breaks[k + 1])``, integrated
    by DOP853 at 1e-12 (periodic states modulo ``2 pi``): :func:`endpoint_miss` on any grid."""
    system = problem.system
    breaks = tuple(float(b) for b in breaks)
    result_T = breaks[-1]
    z0 = [problem.initial[s.name] for s in system.states]
    trajectory = simulate(
        system,
        PiecewiseConstant(breaks, tuple(float(v) for v in u)),
        z0,
        (0.0, result_T),
        problem.parameters,
        t_eval=(0.0, result_T),
    )
    final = dict(zip(trajectory.names, trajectory.final()))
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


def figure3(ratios: Sequence[float], sizes: Sequence[int], repeat: int) -> list[Ratio]:
    """Print the Figure 3 table and the side-by-side ratios; return the ratios."""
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


@dataclass(frozen=True)
class Ratio:
    """Side-by-side wall times of one Figure 3 shape (best of the interleaved rounds)."""

    r: float
    ours: float
    auto: float
    opti: float
    ms: float
    col: float
    T_error: float
    opti_T: float

    @property
    def default_ratio(self) -> float:
        """The CasADi Opti baseline over the default solve (issue 22)."""
        return self.opti / self.ours

    @property
    def auto_ratio(self) -> float:
        """Multiple shooting (``IPOPT_OPTIONS``, known-good start) over ``global_step="auto"``."""
        return self.ms / self.auto


def _ratio_table(
    rows: list[tuple[float, object, Ours, Direct]], repeat: int, alarms: list[str]
) -> list[Ratio]:
    """Print the CasADi / ours wall-time ratios per r; return them."""
    from kalman.mintime.search import solve_min_time

    print(
        f"Wall time, same process, interleaved, best of {repeat}: ours = solve_min_time(problem) "
        f"with its default options; auto = the same with global_step='auto'; Opti = "
        f"casadi.Opti multiple shooting N = {RATIO_N}, IPOPT defaults, expand=True (build + "
        f"solve from its default guess); MS, COL = N = {RATIO_N} with IPOPT_OPTIONS from the "
        "known-good cold start (build + solve)"
    )
    print(
        f"{'r':>5} {'ours[s]':>8} {'first[s]':>8} {'T err':>7} {'auto[s]':>8} | {'Opti[s]':>7} "
        f"{'Opti/ours':>9} | {'MS[s]':>7} {'MS/auto':>8} | {'COL[s]':>7} {'COL/ours':>8}"
    )
    ratios = []
    for r in dict.fromkeys(row[0] for row in rows):
        chosen = [(p, o, d) for rr, p, o, d in rows if rr == r and d.N == RATIO_N]
        if not chosen or math.isnan(chosen[0][1].T):
            continue
        problem, ours = chosen[0][0], chosen[0][1]
        runs: dict[str, Callable[[], object]] = {
            "ours": partial(solve_min_time, problem),  # the default call
            "auto": partial(solve_min_time, problem, _auto_options()),
            "opti": partial(opti_solve, problem, RATIO_N),
        }
        for _, _, direct in chosen:
            if direct.best is not None:
                runs[direct.scheme] = partial(
                    _build_and_solve, problem, RATIO_N, direct.scheme, direct.best.guess
                )
        best = interleaved_seconds(runs, repeat)
        opti_T, status = opti_solve(problem, RATIO_N)
        if math.isnan(opti_T):
            alarms.append(f"r = {r}: the CasADi Opti baseline failed ({status})")
        ratio = Ratio(
            r, best["ours"], best["auto"], best["opti"], best.get("multiple_shooting", math.nan),
            best.get("collocation", math.nan), ours.T_error, opti_T,
        )  # fmt: skip
        ratios.append(ratio)
        print(
            f"{r:5.2f} {ratio.ours:8.4f} {ours.first_seconds:8.4f} {ours.T_error:7.0e} "
            f"{ratio.auto:8.4f} | {ratio.opti:7.3f} {ratio.default_ratio:9.1f} | {ratio.ms:7.3f} "
            f"{ratio.auto_ratio:8.1f} | {ratio.col:7.3f} {ratio.col / ratio.ours:8.1f}"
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
        default = [q.default_ratio for q in ratios]
        auto = [q.auto_ratio for q in ratios]
        worst = max(q.T_error for q in ratios)
        shapes = ", ".join(f"{q.r:g}" for q in ratios)
        print("=" * 72)
        print(
            f"MACHINE-INDEPENDENT RATIOS over r = {shapes}\n"
            f"  CasADi Opti (MS, N = {RATIO_N}, IPOPT defaults, expand=True) / "
            f"solve_min_time(problem) with default options:\n"
            f"    min {min(default):.1f}   median {statistics.median(default):.1f}   "
            f"max {max(default):.1f}; largest error in T {worst:.1e}"
        )
        met = "met" if min(default) >= DEFAULT_TARGET and worst <= T_ERROR else "NOT met"
        print(f"  target >= {DEFAULT_TARGET:g} at every r, error in T <= {T_ERROR:g}: {met}")
        print(
            f"  CasADi MS (N = {RATIO_N}, IPOPT_OPTIONS, known-good start) / "
            f'SearchOptions(global_step="auto"):\n'
            f"    min {min(auto):.1f}   median {statistics.median(auto):.1f}   "
            f"max {max(auto):.1f}; target >= {TARGET:g}: "
            f"{'met' if min(auto) >= TARGET else 'NOT met'}"
        )
        print("=" * 72)


if __name__ == "__main__":
    main()
