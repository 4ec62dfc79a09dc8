"""The double integrator ``x' = v, v' = u``, ``|u| <= 1``: switching curve and minimum time.

Derived here with the library: the maximum principle (:func:`kalman.hamiltonian`)
shows ``d^2 H1/dt^2 = 0`` along extremals, so an extremal control is bang-bang
with at most one switch and no singular arc; the last arc is a bang arc ending
at the origin, whose states (flowed backward exactly, :mod:`kalman.textbook.flows`)
form the switching curve.  From a state right of the curve the extremal is
``u = -1`` to the curve, then ``u = +1``; its switching times solve polynomial
equations, and their sum is ``T*``.  For a normal linear system such an
extremal is the unique time-optimal control (Pontryagin et al. 1962;
LaSalle 1959), which :func:`kalman.solve_min_time` checks numerically.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian, switching_derivatives
from kalman.analysis.singular import singular_feedback
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.systems.canonical import is_zero
from kalman.textbook.flows import polynomial_flow
from kalman.textbook.min_time import cross_check, linear_normal, solve_to_origin
from kalman.textbook.notation import ANSWER_SYMBOLS
from kalman.textbook.reading import combine, decide
from kalman.textbook.systems import double_integrator, u, v, x

__all__ = ["minimum_time_formula", "switching_branches"]

x0, v0 = ANSWER_SYMBOLS["x_0"], ANSWER_SYMBOLS["v_0"]
#: the arc parameter and the radius sqrt(x0 + v0^2/2) of the derivation (positive)
s, r, m = (sp.Symbol(name, positive=True) for name in ("s", "r", "m"))


def _field(control: int) -> list[sp.Expr]:
    return list(double_integrator().field.subs(u, control))


def at_most_one_switch() -> tuple[bool, str]:
    """Whether ``d^2 H1/dt^2`` vanishes identically and there is no singular arc."""
    ham = hamiltonian(double_integrator())
    second = switching_derivatives(ham, 2)[2]
    feedback = singular_feedback(ham)
    holds = is_zero(second) and feedback.order is None
    return holds, (
        f"d^2 H1/dt^2 = {sp.sstr(second)} along extremals and {feedback.note}: "
        "H1 is affine in t, the control bang-bang with at most one switch"
    )


@cache
def switching_branches() -> dict[int, tuple[sp.Expr, sp.Expr]]:
    """``{u: (x(s), v(s))}``: the states ``s > 0`` before the origin on the last arc ``u``."""
    backward = {c: [-f for f in _field(c)] for c in (1, -1)}
    out = {}
    for c, field in backward.items():
        flow = polynomial_flow(field, (x, v), s, {x: 0, v: 0})
        out[c] = (flow[x], flow[v])
    return out


@cache
def minimum_time_formula() -> tuple[sp.Expr, str]:
    """``T*`` right of the curve, in ``(m, r)`` with ``v0 = m - r``, ``x0 = r^2 - v0^2/2``.

    ``r = sqrt(x0 + v0^2/2) > 0`` and ``m = v0 + r > 0`` describe exactly the
    states right of the switching curve (``x0 + v0 |v0| / 2 > 0``).
    """
    t1, t2 = sp.symbols("t_1 t_2", real=True)
    start = {x: r**2 - (m - r) ** 2 / 2, v: m - r}
    first = polynomial_flow(_field(-1), (x, v), t1, start)
    second = polynomial_flow(_field(1), (x, v), t2, first)
    solutions = sp.solve([second[x], second[v]], [t1, t2], dict=True)
    admissible = [
        sol
        for sol in solutions
        if sol[t1].is_nonnegative is True and sol[t2].is_nonnegative is True
    ]
    undecided = [
        sol
        for sol in solutions
        if sol not in admissible and not (sol[t1].is_negative or sol[t2].is_negative)
    ]
    if len(admissible) != 1 or undecided:
        return sp.nan, f"{len(admissible)} admissible switching times, {len(undecided)} undecided"
    sol = admissible[0]
    how = (
        f"u = -1 for t1 = {sp.sstr(sol[t1])}, then u = +1 for t2 = {sp.sstr(sol[t2])} "
        f"(the other {len(solutions) - 1} solution(s) have a negative time)"
    )
    return sp.expand(sol[t1] + sol[t2]), how


def _region_value(point: tuple[sp.Expr, sp.Expr]) -> tuple[sp.Expr, str]:
    """``T*`` at a point, from the formula right of the curve or its mirror image."""
    X, V = point
    field = double_integrator().field
    odd = is_zero(sp.Matrix(field.subs({x: -x, v: -v, u: -u}, simultaneous=True) + field).norm())
    side = sp.simplify(X + V * sp.Abs(V) / 2)
    if side.is_positive is not True:
        if not odd or sp.simplify(-side).is_positive is not True:
            return sp.nan, "the point is on the switching curve"
        X, V = -X, -V  # f(-z, -u) = -f(z, u) and |u| <= 1 is symmetric: T*(z) = T*(-z)
    T, _ = minimum_time_formula()
    radius = sp.sqrt(X + V**2 / 2)
    return sp.simplify(T.subs({m: V + radius, r: radius})), "mirror" if (X, V) != point else "right"


@check("textbook_double_integrator_switching_curve")
def double_integrator_switching_curve(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The switching curve ``x = -v|v|/2``: the two last arcs, compared branch by branch."""
    method = "maximum principle (at most one switch) and the exact last arcs ending at the origin"
    one_switch, note = at_most_one_switch()
    parts = []
    for c, (xs, vs) in switching_branches().items():
        parts.append(
            decide(
                printed[0],
                {x: xs, v: vs},
                what=f"the branch u = {c:+d}, (x, v) = ({sp.sstr(xs)}, {sp.sstr(vs)}), s > 0",
                symbols={"s": "time before reaching the origin"},
            )
        )
    if not one_switch:
        parts.append(Outcome(Verdict.INCONCLUSIVE, method, f"not shown: {note}"))
    curve = sp.Piecewise((switching_branches()[1][0].subs(s, -v), v < 0), (-(v**2) / 2, True))
    return combine(parts, method, "switching curve", curve, structure=note)


@check("textbook_double_integrator_min_time")
def double_integrator_min_time(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """``T*`` in closed form right of the curve, its values at the printed points, and the solver."""
    method = (
        "closed form from the exact bang arcs (u = -1 then +1) and its mirror image; "
        "kalman.solve_min_time (default options) at each point"
    )
    points = [tuple(sp.nsimplify(c) for c in p) for p in claim.data.get("points", [])]
    if len(points) != len(printed) - 1:
        return Outcome(Verdict.INCONCLUSIVE, method, "one point per printed value is needed")
    T_formula, how_formula = minimum_time_formula()
    if T_formula is sp.nan:
        return Outcome(Verdict.INCONCLUSIVE, method, f"no unique extremal: {how_formula}")
    T = ANSWER_SYMBOLS["T"]
    region = {x0: r**2 - (m - r) ** 2 / 2, v0: m - r, T: T_formula}
    parts = [
        decide(
            printed[0],
            region,
            what="T* right of the switching curve (v0 = m - r, x0 = r^2 - v0^2/2, m, r > 0)",
            symbols={"r": "sqrt(x0 + v0^2/2)", "m": "v0 + r"},
        )
    ]
    solver = []
    tolerance = float(claim.data.get("solver_tolerance", 1e-9))
    for point, text in zip(points, printed[1:]):
        derived, side = _region_value(point)
        parts.append(decide(text, {T: derived}, what=f"T*{point} ({side} of the curve)"))
        if derived is sp.nan or parts[-1].verdict == Verdict.REFUTED:
            continue  # a cross-check cannot rescue a refuted value
        found, how = solve_to_origin(double_integrator(), point)
        part, note = cross_check(found, how, point, float(derived), tolerance)
        solver.append(note)
        parts += [part] if part is not None else []
    linear = linear_normal(double_integrator())
    return combine(
        parts, method, "T*", T_formula, extremal=how_formula, solver=solver, linear_normal=linear
    )
