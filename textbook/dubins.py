"""Dubins' car ``x' = cos theta, y' = sin theta, theta' = u``, ``|u| <= 1``, to a point.

With the final heading free, a shortest path is a turn followed by a straight
segment (CS) or two turns in opposite senses (CC) (Dubins 1957; Bui, Souères,
Boissonnat & Laumond 1994).  The check reads the speed ``s`` and the turning
rate ``k u`` from the field, so the turning radius is ``rho = s / (k u_max)``,
and enumerates every path of both families to the target exactly:

* CS, turning in the sense ``c``: the circle's centre ``C`` is ``rho`` to the
  side ``c`` of the start; the straight segment is tangent to it, of length
  ``L = sqrt(|P - C|^2 - rho^2)`` (none if the target is inside the circle);
* CC: the second circle's centre ``Q`` is ``2 rho`` from ``C`` and ``rho`` from
  the target ``P``, the intersections of two circles (none, one or two).

Turning angles are taken in ``[0, 2 pi)`` and times are exact SymPy numbers;
``T*`` is the least of them (compared at 30 digits).  The default
:func:`kalman.solve_min_time` is a cross-check of that value and of the family
(a bang arc then a singular one, ``u = 0``, is CS; two bang arcs are CC).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.latex.plain_text import sympy_value
from kalman.systems.canonical import is_zero
from kalman.systems.system import ControlSystem
from kalman.textbook.min_time import cross_check, solve_between
from kalman.textbook.notation import ANSWER_SYMBOLS
from kalman.textbook.reading import combine, decide
from kalman.textbook.systems import dubins_car

__all__ = ["DubinsPath", "car_geometry", "shortest_paths"]

_DIGITS = 30


@dataclass(frozen=True)
class DubinsPath:
    """One path to the target: its family (``"CS"`` or ``"CC"``), turning senses, arc times, time.

    ``arcs`` are the times of its two pieces, in order (the turn and the
    straight segment, or the two turns); ``senses`` the turning directions
    (``+1`` left, ``-1`` right) of its turns.
    """

    family: str
    senses: tuple[int, ...]
    arcs: tuple[sp.Expr, sp.Expr]
    time: sp.Expr


def car_geometry(system: ControlSystem) -> tuple[sp.Expr, sp.Expr] | None:
    """``(speed s, turning gain k)`` if the field is ``(s cos theta, s sin theta, k u)``, else ``None``.

    ``s`` and ``k`` must be positive constants; the position components must not
    depend on the control.
    """
    if len(system.states) != 3 or len(system.controls) != 1:
        return None
    fx, fy, fth = system.field
    theta, (u,) = system.states[2], system.controls
    speed = sp.sqrt(sp.simplify(fx**2 + fy**2))
    gain = sp.simplify(fth.diff(u))
    constant = not (speed.free_symbols | gain.free_symbols)
    if not constant or not (speed.is_positive and gain.is_positive):
        return None
    straight = is_zero(fx - speed * sp.cos(theta)) and is_zero(fy - speed * sp.sin(theta))
    if not straight or not is_zero(fth - gain * u):
        return None
    return speed, gain


def _angle(vector: tuple[sp.Expr, sp.Expr]) -> sp.Expr:
    return sp.atan2(vector[1], vector[0])


def _turn(angle: sp.Expr) -> sp.Expr:
    """``angle`` plus the multiple of ``2 pi`` that puts it in ``[0, 2 pi)`` (exact)."""
    angle = sp.simplify(angle)
    turns = sp.floor(angle.evalf(_DIGITS) / (2 * sp.pi).evalf(_DIGITS))
    reduced = sp.simplify(angle - 2 * sp.pi * turns)
    return sp.Integer(0) if is_zero(reduced) else reduced


def _left_paths(P: tuple[sp.Expr, sp.Expr], rho: sp.Expr) -> list[tuple[str, sp.Expr, sp.Expr]]:
    """``(family, arc length, straight length)`` of the paths starting with a left turn.

    In the start's frame (at the origin, heading along ``x``).  For CC the
    "straight length" is the second (right) turn's arc length.
    """
    C = (sp.Integer(0), rho)
    out = []
    d2 = sp.simplify((P[0] - C[0]) ** 2 + (P[1] - C[1]) ** 2)
    if sp.simplify(d2 - rho**2).is_nonnegative:
        L = sp.sqrt(d2 - rho**2)
        phi = _turn(_angle((P[0] - C[0], P[1] - C[1])) + sp.pi / 2 - sp.atan2(L, rho))
        out.append(("CS", rho * phi, sp.simplify(L)))
    qx, qy = sp.symbols("q_x q_y", real=True)
    circles = [
        (qx - C[0]) ** 2 + (qy - C[1]) ** 2 - 4 * rho**2,
        (qx - P[0]) ** 2 + (qy - P[1]) ** 2 - rho**2,
    ]
    for q in sp.solve(circles, [qx, qy], dict=True):
        Q = (sp.simplify(q[qx]), sp.simplify(q[qy]))
        if not all(c.is_real for c in Q):
            continue
        M = ((C[0] + Q[0]) / 2, (C[1] + Q[1]) / 2)
        first = _turn(_angle((M[0] - C[0], M[1] - C[1])) + sp.pi / 2)
        second = _turn(_angle((M[0] - Q[0], M[1] - Q[1])) - _angle((P[0] - Q[0], P[1] - Q[1])))
        out.append(("CC", rho * first, rho * second))
    return out


def shortest_paths(
    system: ControlSystem, start: tuple, target: tuple, u_max: int | sp.Expr = 1
) -> list[DubinsPath]:
    """Every CS and CC path from ``start = (x, y, theta)`` to ``target = (x, y)``, fastest first.

    Raises
    ------
    ValueError
        If ``system`` is not a Dubins car (see :func:`car_geometry`).
    """
    geometry = car_geometry(system)
    if geometry is None:
        raise ValueError(f"{system.name} is not a car (s cos theta, s sin theta, k u)")
    speed, gain = geometry
    rho = speed / (gain * sympy_value(u_max, "u_max"))
    begin = tuple(sp.nsimplify(c, rational=True) for c in start)
    end = tuple(sp.nsimplify(c, rational=True) for c in target[:2])
    return list(_car_paths(speed, rho, begin, end))


@lru_cache(maxsize=256)
def _car_paths(speed: sp.Expr, rho: sp.Expr, start: tuple, target: tuple) -> tuple[DubinsPath, ...]:
    """The paths of :func:`shortest_paths` for a car of ``speed`` and turning radius ``rho``.

    Exact and deterministic, so computed once per car, start and target in a process (a
    check decides several printed statements against the same paths).
    """
    x0, y0, th0 = start
    dx, dy = target[0] - x0, target[1] - y0
    ahead = sp.simplify(dx * sp.cos(th0) + dy * sp.sin(th0))
    side = sp.simplify(-dx * sp.sin(th0) + dy * sp.cos(th0))
    paths = []
    for sense in (1, -1):  # a right turn first is the left one in the mirrored frame
        for family, first, second in _left_paths((ahead, sense * side), rho):
            senses = (sense,) if family == "CS" else (sense, -sense)
            arcs = (sp.simplify(first / speed), sp.simplify(second / speed))
            paths.append(DubinsPath(family, senses, arcs, sp.simplify(sum(arcs))))
    return tuple(sorted(paths, key=lambda p: (p.time.evalf(_DIGITS), p.family, p.senses)))


def _family(arcs) -> str:
    kinds = [a.kind for a in arcs]
    letters = "".join("S" if k == "singular" else "C" for k in kinds)
    return letters


@check("textbook_dubins_min_time")
def dubins_min_time(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Each printed minimum time to a point against the least CS or CC path, and the family."""
    method = (
        "every CS and CC path to the target, exactly (the families of the optimum, "
        "Dubins 1957; Bui et al. 1994); kalman.solve_min_time (default options) as a cross-check"
    )
    car = dubins_car()
    start = tuple(claim.data.get("start", (0, 0, 0)))
    points = [tuple(p) for p in claim.data.get("points", [])]
    families = list(claim.data.get("families", []))
    if len(points) != len(printed) or len(families) != len(printed):
        return Outcome(Verdict.INCONCLUSIVE, method, "one point and one family per printed value")
    tolerance = float(claim.data.get("solver_tolerance", 1e-9))
    parts, records = [], []
    names = [s.name for s in car.states]
    for point, text, family in zip(points, printed, families):
        paths = shortest_paths(car, start, point)
        if not paths:
            return Outcome(Verdict.INCONCLUSIVE, method, f"no CS or CC path reaches {point}")
        best = paths[0]
        where = f"T* to {point}, the {best.family} path"
        parts.append(decide(text, {ANSWER_SYMBOLS["T"]: best.time}, what=where))
        same_family = best.family == family
        parts.append(
            Outcome(
                Verdict.CONFIRMED if same_family else Verdict.REFUTED,
                method,
                f"the shortest path to {point} is {best.family} (printed {family}); "
                f"the next: {paths[1].family} in {float(paths[1].time):.6g}"
                if len(paths) > 1
                else f"the shortest path to {point} is {best.family} (printed {family})",
            )
        )
        T, how, arcs = solve_between(car, dict(zip(names, start)), dict(zip(names[:2], point)))
        part, note = cross_check(T, how, point, float(best.time), tolerance)
        parts += [part] if part is not None else []
        shape = _family(arcs) if arcs is not None else "none"
        records.append(
            {
                "point": [str(c) for c in point],
                "printed": text,
                "derived": sp.sstr(best.time),
                "family": best.family,
                "paths": [f"{p.family}{p.senses}: {float(p.time):.12g}" for p in paths],
                "solver": f"{note}; arcs {shape}",
            }
        )
        if arcs is not None and shape != best.family:
            parts.append(
                Outcome(
                    Verdict.INCONCLUSIVE,
                    method,
                    f"the solver's arcs to {point} are {shape}, not the derived {best.family}",
                )
            )
    return combine(parts, method, "minimum times", paths=records)
