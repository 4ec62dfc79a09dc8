"""Minimum times from :func:`kalman.solve_min_time`, compared with printed or derived values.

The solver's answer is an admissible control reaching the target (its
certificate re-integrates it), so its time ``T`` bounds the minimum from above:
a printed minimum time larger than ``T`` by more than the printed precision is
refuted.  For a linear system ``z' = A z + b u`` that is normal
(``rank(b | A b | ...) = n``) with the origin as target and ``|u| <= 1``, an
extremal steering to the origin is the unique time-optimal control (Pontryagin
et al. 1962; LaSalle 1959), so a printed time below the certified extremal's by
more than the printed precision is refuted too.  Against a value derived
exactly the solver is a cross-check: faster than the derived minimum is a
contradiction (inconclusive), slower is the solver's own error, reported.
"""

from __future__ import annotations

import sympy as sp

from kalman.claims.registry import Outcome, Verdict
from kalman.errors import KalmanError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.systems.system import ControlSystem

__all__ = [
    "cross_check",
    "linear_normal",
    "printed_minimum",
    "solve_between",
    "solve_to_origin",
]

METHOD = "kalman.solve_min_time, default options"


def linear_normal(system: ControlSystem) -> str | None:
    """How ``system`` is linear and normal (``None`` if it is not both), from its field."""
    z, (u,) = sp.Matrix(system.states), system.controls
    field = sp.Matrix(system.field)
    A, b = field.jacobian(z), field.diff(u)
    constant = not (A.free_symbols | b.free_symbols) & (set(system.states) | {u})
    if not constant or any(e != 0 for e in field.subs({**dict.fromkeys(z, 0), u: 0})):
        return None
    columns = [b]
    for _ in range(len(z) - 1):
        columns.append(A * columns[-1])
    rank = sp.Matrix.hstack(*columns).rank()
    if rank < len(z):
        return None
    return f"linear z' = A z + b u with rank(b | A b | ...) = {rank} = n: normal"


#: solver answers already computed in this process, by system, start and target (deterministic)
_SOLVED: dict[tuple, tuple[float | None, str, tuple | None]] = {}


def solve_between(
    system: ControlSystem, start: dict[str, float], target: dict[str, float]
) -> tuple[float | None, str, tuple | None]:
    """``(T, how, arcs)`` of :func:`kalman.solve_min_time` (default options), ``|u| <= 1``.

    ``target`` names the states it fixes (the others are free); ``T`` and
    ``arcs`` are ``None`` when there is no certified answer (``how`` says why).
    Computed once per system, start and target in a process (the solver is
    deterministic).
    """
    key = (system.name, tuple(sorted(start.items())), tuple(sorted(target.items())))
    if key not in _SOLVED:
        problem = MinTimeProblem(
            system,
            -1.0,
            1.0,
            {k: float(c) for k, c in start.items()},
            {k: float(c) for k, c in target.items()},
        )
        try:
            solution = solve_min_time(problem)
        except KalmanError as exc:
            _SOLVED[key] = (None, f"no certified answer: {str(exc).splitlines()[0][:160]}", None)
        else:
            _SOLVED[key] = (solution.T, solution.optimality.split(";")[0], tuple(solution.arcs))
    return _SOLVED[key]


def solve_to_origin(system: ControlSystem, point) -> tuple[float | None, str]:
    """``(T, how)`` of :func:`solve_between` from ``point`` to the origin."""
    names = [s.name for s in system.states]
    T, how, _ = solve_between(system, dict(zip(names, point)), dict.fromkeys(names, 0))
    return T, how


def _where(T: float, point, value: float) -> str:
    return f"solver T = {T:.12g} from {tuple(point)}, {T - value:+.1e} from {value:.12g}"


def printed_minimum(T: float | None, how: str, point, value: float, tolerance: float, linear):
    """The verdict on a printed minimum time ``value`` given the solver's ``T``."""
    if T is None:
        return Outcome(Verdict.INCONCLUSIVE, METHOD, f"from {tuple(point)}: {how}")
    where = _where(T, point, value)
    if abs(T - value) <= tolerance:
        return Outcome(Verdict.CONFIRMED, METHOD, f"{where}, within {tolerance:g}")
    if T < value:
        return Outcome(
            Verdict.REFUTED, METHOD, f"{where}: an admissible control is faster than printed"
        )
    if linear is not None:
        return Outcome(
            Verdict.REFUTED,
            METHOD,
            f"{where}: the certified extremal of a normal linear system is the unique optimum",
        )
    return Outcome(Verdict.INCONCLUSIVE, METHOD, f"{where}: no control as fast as printed found")


def cross_check(T: float | None, how: str, point, value: float, tolerance: float):
    """``(outcome or None, note)``: the solver against an exactly derived minimum time.

    Only a solver faster than the derived minimum contradicts it (an inconclusive
    part); a slower one is the solver's error, reported in the note.
    """
    if T is None:
        return None, f"from {tuple(point)}: {how}"
    where = _where(T, point, value)
    if T < value - tolerance:
        return Outcome(Verdict.INCONCLUSIVE, METHOD, f"{where}: faster than derived"), where
    if T > value + tolerance:
        return None, f"{where}: the solver's extremal is slower than the derived minimum"
    return None, f"{where}, within {tolerance:g}"
