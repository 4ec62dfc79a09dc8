"""The minimum-time solver on textbook problems, versus the CasADi baseline, side by side.

The problems: every one of :mod:`kalman.mintime.examples` (state-dependent
singular arcs: the cross-current, the growing current, the swimmers in Poiseuille
flow and in a rotating shear, the jet, ...) and the double integrator
``x' = v, v' = a, |a| <= 1`` to the origin from ``(1, 0)`` and from ``(2, 1)``,
whose minimal times ``2`` and ``1 + 2 sqrt(2.5)`` follow from the switching
curve ``x = -v |v| / 2`` (Pontryagin et al. 1962): :func:`double_integrator_T`;
and the textbook client's harmonic oscillator (from ``(3, 1)``, known from the closed-form
flows of its synthesis: :func:`oscillator_T`) and Dubins' car
(to ``(2, 2)`` and ``(-1, 3)``, heading free, known from the exact CS/CC paths).

For each, measured side by side in this one process, in turn ``--repeat`` times
(best of each kept, so both see the same load):

* ours: :func:`kalman.mintime.search.solve_min_time` called as a user calls
  it, ``solve_min_time(problem)``, with its default options (global step on);
* CasADi: the ``casadi.Opti`` baseline of ``bench_mintime.opti_solve`` (RK4
  multiple shooting, ``N = 200``, IPOPT's defaults, ``expand=True``, its
  default guess; where IPOPT fails from it, the six constant-control cold starts in turn,
  as a user retries), built and solved, failed solves included in its time.

On equal intervals a switch falls inside an interval, and CasADi's ``T`` converges slowly
in ``N`` (on the double integrator from ``(2, 1)`` it stays ``7e-6``, ``4e-6``, ``3.5e-6``
above the closed form at ``N = 200, 400, 800``).  So CasADi's answer is then refined on a
free grid of the same ``N`` (:func:`kalman.export.interop.free_grid.refine_on_free_grid`:
interval lengths free, started from its own equal-interval solution, not from ours), and
the refined control is re-integrated by DOP853 at ``1e-12`` to check it reaches the target.
The refinement is timed apart and is not in CasADi's time.

The targets (issue 22): ours no slower than CasADi's equal-interval solve, and the same
``T`` to ``1e-6`` as CasADi's refined one (its equal-interval ``T`` where the refinement
does not succeed).  Both are printed with the ratio CasADi / ours and the gaps to both of
CasADi's ``T``; ``--check`` exits 1 if one is missed.  ``--detail`` also prints the older table:
the search with ``SearchOptions(max_arcs=3, starts=4)`` against CasADi at
``N = 50, 100, 200`` from four constant-control cold starts.

Run ``python benchmarks/bench_singular.py [--repeat K] [--check] [--detail] [NAME ...]``.
"""

from __future__ import annotations

import argparse
import functools
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import sympy as sp
from bench_mintime import interleaved_seconds, opti_solution, opti_solve, piecewise_miss
from direct_transcription import cold_starts, transcribe

from kalman.analysis.pontryagin import hamiltonian
from kalman.analysis.singular import singular_feedback
from kalman.codegen.hamiltonian import cached_hamiltonian, symbolic_hamiltonian
from kalman.errors import KalmanError
from kalman.export.interop.free_grid import refine_on_free_grid
from kalman.mintime.examples import EXAMPLES
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import SearchOptions
from kalman.systems.system import ControlSystem
from kalman.textbook.dubins import shortest_paths
from kalman.textbook.systems import dubins_car, harmonic_oscillator, zermelo_shear
from kalman.textbook.zermelo import one_arc_transfers

#: the search of the ``--detail`` table (sequences up to 3 arcs, 4 starts, global step on)
SEARCH = SearchOptions(max_arcs=3, starts=4, global_step="on")
SIZES = (50, 100, 200)
COLD_STARTS = 4
#: issue 22: ours no slower than CasADi (ratio CasADi / ours at least this) ...
SPEED_TARGET = 1.0
#: ... and the same T to this
T_TARGET = 1e-6

_x, _v, _a = sp.symbols("x v a", real=True)


def double_integrator(x0: float, v0: float) -> MinTimeProblem:
    """``x' = v, v' = a``, ``|a| <= 1``, from ``(x0, v0)`` to the origin."""
    system = ControlSystem.from_equations("double_integrator", {_x: _v, _v: _a}, [_a])
    return MinTimeProblem(system, -1.0, 1.0, {"x": x0, "v": v0}, {"x": 0.0, "v": 0.0})


def double_integrator_T(x0: float, v0: float) -> float:
    """The minimal time to the origin: one switch on the curve ``x = -v |v| / 2``."""
    s = x0 + v0 * abs(v0) / 2
    if s == 0:
        return abs(v0)
    return v0 + 2 * math.sqrt(x0 + v0**2 / 2) if s > 0 else -v0 + 2 * math.sqrt(v0**2 / 2 - x0)


def oscillator(x0: float, v0: float) -> MinTimeProblem:
    """``x' = v, v' = -x + u``, ``|u| <= 1``, from ``(x0, v0)`` to the origin (the textbook client)."""
    system = harmonic_oscillator()
    return MinTimeProblem(system, -1.0, 1.0, {"x": x0, "v": v0}, {"x": 0.0, "v": 0.0})


def oscillator_T(x0: float, v0: float, first: int, arcs: int) -> float:
    """The minimal time to the origin along the synthesis' bang arcs, from their closed-form flows.

    With ``u = c`` constant the state turns clockwise about ``(c, 0)`` at unit rate,
    ``(x - c) + i v -> ((x - c) + i v) e^{-i t}``; the optimal control alternates between
    the bounds, starting at ``first``, with every inner arc exactly ``pi`` long (``H1 = p_v``
    solves ``p_v'' = -p_v``: Pontryagin et al. 1962).  The two end arcs ``t_1, t_k`` in
    ``(0, pi]`` that end at rest solve two equations, found by ``mpmath.findroot`` at 30
    digits from ``(1, 1)``; ``T = t_1 + (k - 2) pi + t_k``.
    """
    import mpmath

    mpmath.mp.dps = 30

    def end(t1, tk):
        z, c = mpmath.mpc(x0, v0), first
        for t in [t1, *[mpmath.pi] * (arcs - 2), tk]:
            z = c + (z - c) * mpmath.exp(-1j * t)
            c = -c
        return [z.real, z.imag]

    t1, tk = mpmath.findroot(end, (mpmath.mpf(1), mpmath.mpf(1)))
    if not (0 < t1 <= mpmath.pi and 0 < tk <= mpmath.pi):
        raise ValueError(f"end arcs outside (0, pi]: {t1}, {tk}")
    return float(t1 + (arcs - 2) * mpmath.pi + tk)


def dubins(x: float, y: float) -> MinTimeProblem:
    """Dubins' car from ``(0, 0, 0)`` to ``(x, y)``, heading free (the textbook client)."""
    start = {"x": 0.0, "y": 0.0, "theta": 0.0}
    return MinTimeProblem(dubins_car(), -1.0, 1.0, start, {"x": x, "y": y})


def dubins_T(x: float, y: float) -> float:
    """The least CS or CC path (:func:`kalman.textbook.dubins.shortest_paths`, exact)."""
    return float(shortest_paths(dubins_car(), (0, 0, 0), (x, y))[0].time)


@functools.cache
def zermelo_transfer_root() -> tuple[float, float]:
    """``(theta_0, T)`` of the fastest one-arc singular transfer of Zermelo's problem in a
    linear shear from ``(0, 0)`` to ``(1, 0)`` (:func:`kalman.textbook.zermelo.one_arc_transfers`:
    Newton's method on the singular flow ``u = sin^2 theta``, integrated at ``1e-12``)."""
    system = zermelo_shear()
    law = singular_feedback(hamiltonian(system)).control
    roots = one_arc_transfers(
        system, law, {"x": 0.0, "y": 0.0, "theta": 0.0}, {"x": 1.0, "y": 0.0}, "theta"
    )
    return roots[0]


def zermelo_transfer() -> MinTimeProblem:
    """The textbook client's Zermelo transfer: from ``(0, 0)`` at the fastest one-arc heading
    to ``(1, 0)``, the final heading free (``textbook/zermelo.py``)."""
    theta0, _ = zermelo_transfer_root()
    start = {"x": 0.0, "y": 0.0, "theta": theta0}
    return MinTimeProblem(zermelo_shear(), -1.0, 1.0, start, {"x": 1.0, "y": 0.0})


#: every problem, with its known minimal time where there is a closed form (or, for the
#: Zermelo transfer, an independent root of its one-arc problem, computed when compared)
PROBLEMS: dict[str, tuple[Callable[[], MinTimeProblem], float | Callable[[], float] | None]] = {
    **{name: (make, None) for name, make in EXAMPLES.items()},
    "double_integrator (1, 0)": (partial(double_integrator, 1.0, 0.0), double_integrator_T(1, 0)),
    "double_integrator (2, 1)": (partial(double_integrator, 2.0, 1.0), double_integrator_T(2, 1)),
    # (3, 1) lies above the switching curve: u = -1, +1, -1 (the synthesis of Pontryagin et al.)
    "oscillator (3, 1)": (partial(oscillator, 3.0, 1.0), oscillator_T(3.0, 1.0, -1, 3)),
    "dubins (2, 2)": (partial(dubins, 2.0, 2.0), dubins_T(2, 2)),
    "dubins (-1, 3)": (partial(dubins, -1.0, 3.0), dubins_T(-1, 3)),
    "zermelo_shear (0, 0) -> (1, 0)": (zermelo_transfer, lambda: zermelo_transfer_root()[1]),
}


@dataclass(frozen=True)
class Comparison:
    """One problem, side by side."""

    name: str
    ours_T: float
    ours_seconds: float
    status: str
    casadi_T: float
    casadi_status: str
    casadi_seconds: float
    known_T: float | None
    order: int | None = None
    #: CasADi's answer refined on a free grid (nan if its equal-interval solve failed)
    refined_T: float = math.nan
    refined_status: str = "not run"
    refined_seconds: float = math.nan
    #: the refined control's largest target miss, re-integrated by DOP853 at 1e-12
    refined_miss: float = math.nan

    @property
    def refined(self) -> bool:
        """Whether IPOPT solved the free-grid refinement (``Solve_Succeeded``)."""
        return self.refined_status == "Solve_Succeeded"

    @property
    def reference_T(self) -> float:
        """CasADi's ``T`` the agreement target reads: the refined one, else the equal-interval one."""
        return self.refined_T if self.refined else self.casadi_T

    @property
    def ratio(self) -> float:
        """CasADi seconds over ours (``>= 1``: ours no slower)."""
        return self.casadi_seconds / self.ours_seconds

    @property
    def gap(self) -> float:
        """``|T - T_CasADi|`` to :attr:`reference_T` (``nan`` if either failed)."""
        return abs(self.ours_T - self.reference_T)

    @property
    def uniform_gap(self) -> float:
        """``|T - T_CasADi|`` to CasADi's equal-interval ``T``."""
        return abs(self.ours_T - self.casadi_T)

    @property
    def refused(self) -> bool:
        """Whether ours refused by naming singular arcs of order ``>= 2`` (the error's
        ``order``), where the optimum chatters and neither target applies (CasADi's ``T``
        is its grid's approximation of a chattering control)."""
        return self.order is not None and self.order >= 2

    @property
    def met(self) -> bool:
        """Both targets met, or refused by name (:attr:`refused`)."""
        return self.refused or (self.ratio >= SPEED_TARGET and self.gap <= T_TARGET)


def _ours(problem: MinTimeProblem) -> tuple[float, str, int | None]:
    """``(T, what the global step established, None)`` of the default solve; on failure
    ``(nan, why, the order of the singular arcs the error names)``."""
    try:
        solution = solve_min_time(problem)
    except KalmanError as error:
        order = getattr(error, "order", None)
        if order is not None and order >= 2:
            return math.nan, f"refused: singular arcs of order {order} (chattering)", order
        return math.nan, type(error).__name__, order
    return solution.T, solution.global_step.status, None


def compare(name: str, repeat: int) -> Comparison:
    """Time the default solve and the CasADi Opti baseline on problem ``name``, in turn."""
    make, known = PROBLEMS[name]
    known = known() if callable(known) else known
    problem = make()
    ours_T, status, order = _ours(problem)  # also the first solve: derivation, code generation
    casadi_T, casadi_status, values = opti_solution(problem)
    refined = {}
    if values is not None:  # from CasADi's own solution, timed apart
        result = refine_on_free_grid(problem, casadi_T, *values)
        refined = {
            "refined_T": result.T,
            "refined_status": result.status,
            "refined_seconds": result.seconds,
            "refined_miss": piecewise_miss(problem, result.breaks, result.u),
        }
    best = interleaved_seconds(
        {"ours": partial(_ours, problem), "casadi": partial(opti_solve, problem)}, repeat
    )
    return Comparison(
        name, ours_T, best["ours"], status, casadi_T, casadi_status, best["casadi"], known, order,
        **refined,
    )  # fmt: skip


def measure(names: Sequence[str], repeat: int) -> list[Comparison]:
    """:func:`compare` every problem of ``names``, printing a table row as each finishes."""
    print(
        "| problem | ours: T (default solve_min_time) | global step | ours s | "
        "CasADi Opti N=200: T | CasADi s | CasADi / ours | abs(T - T_CasADi) | "
        "CasADi on a free grid: T (status, s, miss) | abs(T - T_CasADi free) | "
        "known T (errors) | met |"
    )
    print("|" + "---|" * 12)
    out = []
    for name in names:
        c = compare(name, repeat)
        known = (
            "-"
            if c.known_T is None
            else f"{c.known_T:.12g} (ours {abs(c.ours_T - c.known_T):.1e}, "
            f"CasADi {abs(c.casadi_T - c.known_T):.1e}, free grid {abs(c.refined_T - c.known_T):.1e})"
        )
        casadi = (
            f"{c.casadi_T:.10g}"
            + ("" if c.casadi_status == "Solve_Succeeded" else f" ({c.casadi_status})")
            if math.isfinite(c.casadi_T)
            else f"failed ({c.casadi_status})"
        )
        print(
            f"| {name} | {c.ours_T:.12g} | {c.status} | {c.ours_seconds:.3g} | {casadi} | "
            f"{c.casadi_seconds:.3g} | {c.ratio:.2f} | {c.uniform_gap:.1e} | "
            f"{c.refined_T:.10g} ({c.refined_status}, {c.refined_seconds:.3g}, "
            f"{c.refined_miss:.1e}) | {abs(c.ours_T - c.refined_T):.1e} | {known} | "
            f"{'yes' if c.met else 'no'} |",
            flush=True,
        )
        out.append(c)
    return out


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


def detail(names: Sequence[str]) -> None:
    """The older table: ``SEARCH`` (labelled) against CasADi at ``SIZES`` from cold starts."""
    print(
        "| problem | singular arcs | ours (SearchOptions(max_arcs=3, starts=4)): T, sequence "
        "| optimality | ours s | "
        + " | ".join(f"CasADi N={N}: T (ours - CasADi), s" for N in SIZES)
        + " |"
    )
    print("|" + "---|" * (5 + len(SIZES)))
    for name in names:
        problem = PROBLEMS[name][0]()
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
            optimality = solution.global_step.status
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


def main(argv: Sequence[str] | None = None) -> int:
    """Print the side-by-side table (and ``--detail``); with ``--check``, 1 if a target is missed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"of {sorted(PROBLEMS)}")
    parser.add_argument("--repeat", type=int, default=1, help="best-of-k timing (default 1)")
    parser.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    parser.add_argument("--detail", action="store_true", help="also the older detailed table")
    args = parser.parse_args(argv)
    unknown = sorted(set(args.names) - set(PROBLEMS))
    if unknown:
        parser.error(f"unknown problem(s) {unknown}; known: {sorted(PROBLEMS)}")
    if args.repeat < 1:
        parser.error(f"--repeat: must be a positive integer, got {args.repeat}")
    names = args.names or list(PROBLEMS)
    rows = measure(names, args.repeat)
    missed = [c.name for c in rows if not c.met]
    print(f"targets (CasADi / ours >= {SPEED_TARGET:g}, |T - T_CasADi| <= {T_TARGET:g}, "
          "T_CasADi refined on a free grid where IPOPT solves it): " + (
        "met by every problem" if not missed else "missed by " + ", ".join(missed)
    ))  # fmt: skip
    if args.detail:
        detail(names)
    return 1 if args.check and missed else 0


if __name__ == "__main__":
    sys.exit(main())
