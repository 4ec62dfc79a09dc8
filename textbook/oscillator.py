"""The harmonic oscillator ``x' = v, v' = -x + u``, ``|u| <= 1``: switches and minimum times.

Along extremals ``d^2 H1/dt^2 = -omega^2 H1`` with ``omega`` a constant and the
control absent (:func:`kalman.hamiltonian`, Poisson brackets), so ``H1`` is a
sinusoid whose zeros, the switches, are ``pi / omega`` apart; it never vanishes
on an interval (no singular arc).
"""

from __future__ import annotations

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian
from kalman.analysis.singular import singular_feedback
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.systems.canonical import is_zero
from kalman.textbook.min_time import cross_check, linear_normal, printed_minimum, solve_to_origin
from kalman.textbook.notation import ANSWER_SYMBOLS
from kalman.textbook.reading import (
    PrintedError,
    combine,
    decide,
    negate,
    printed_tolerance,
    printed_value,
)
from kalman.textbook.systems import harmonic_oscillator

__all__ = ["final_arc_time", "switching_interval"]


def switching_interval() -> tuple[sp.Expr, str]:
    """``pi / omega`` from ``d^2 H1/dt^2 = {{H1, H0}, H0} + u {{H1, H0}, H1} = -omega^2 H1``."""
    ham = hamiltonian(harmonic_oscillator())
    first = ham.bracket(ham.H1, ham.H0)
    drift, control = ham.bracket(first, ham.H0), ham.bracket(first, ham.H1)
    ratio = sp.cancel(drift / ham.H1)
    phase = set(ham.costates) | set(ham.system.states)
    if not is_zero(control) or ratio.free_symbols & phase or not ratio.is_negative:
        return sp.nan, (
            f"d^2 H1/dt^2 = {sp.sstr(drift)} + u ({sp.sstr(control)}) is not -omega^2 H1"
        )
    omega = sp.sqrt(-ratio)
    note = singular_feedback(ham).note
    return sp.pi / omega, f"d^2 H1/dt^2 = {sp.sstr(ratio)} H1 for every control; {note}"


def final_arc_time(point) -> tuple[sp.Expr | None, str]:
    """The exact time to the origin from ``point`` on a last arc ``u = +-1`` of at most ``pi``.

    At ``u = c`` the flow is the rotation ``X(t) = X0 cos t + v0 sin t``,
    ``v(t) = -X0 sin t + v0 cos t`` of ``X = x - c`` (checked against the field);
    it reaches the origin at ``t`` with ``(X0, v0) = -c (cos t, sin t)``.  Such an
    arc of length at most ``pi`` is an extremal (``H1`` is a sinusoid with zeros
    ``pi`` apart), hence the unique optimum of this normal linear system.
    """
    system = harmonic_oscillator()
    x, v = system.states
    t = sp.Symbol("t", real=True)
    for c in (1, -1):
        X0, v0 = sp.nsimplify(point[0]) - c, sp.nsimplify(point[1])
        flow = sp.Matrix([X0 * sp.cos(t) + v0 * sp.sin(t) + c, -X0 * sp.sin(t) + v0 * sp.cos(t)])
        rate = system.field.subs({x: flow[0], v: flow[1], system.controls[0]: c})
        if not all(is_zero(e) for e in flow.diff(t) - rate):
            return None, "the rotation is not the flow of the field"
        if not is_zero(X0**2 + v0**2 - 1) or (-c * v0).is_negative:
            continue
        tau = sp.atan2(-c * v0, -c * X0)
        if tau.is_positive and (tau - sp.pi).is_nonpositive:
            return tau, f"on the last arc u = {c:+d}, reached in t = {sp.sstr(tau)} <= pi"
    return None, "not on a last arc"


@check("textbook_oscillator_switching_interval")
def oscillator_switching_interval(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The time between two switches of an extremal control, against the printed one."""
    method = "maximum principle: Poisson brackets of the switching function H1"
    derived, how = switching_interval()
    if derived is sp.nan:
        return Outcome(Verdict.INCONCLUSIVE, method, how)
    outcome = decide(printed[0], {ANSWER_SYMBOLS["t_s"]: derived}, what="time between switches")
    return combine([outcome], method, "switching interval", derived, derivation=how)


@check("textbook_oscillator_min_time")
def oscillator_min_time(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Each printed minimum time against the solver's certified extremal (a normal linear system)."""
    method = (
        "exact time on a last arc where the state lies on one; elsewhere kalman.solve_min_time "
        "(default options), whose certified extremal is the unique optimum of a normal linear "
        "system (Pontryagin et al. 1962)"
    )
    points = [tuple(sp.nsimplify(c) for c in p) for p in claim.data.get("points", [])]
    if len(points) != len(printed):
        return Outcome(Verdict.INCONCLUSIVE, method, "one point per printed value is needed")
    linear = linear_normal(harmonic_oscillator())
    if linear is None:
        return Outcome(Verdict.INCONCLUSIVE, method, "the system is not linear and normal")
    parts, records = [], []
    exact = float(claim.data.get("solver_tolerance", 1e-9))
    for point, text in zip(points, printed):
        derived, where = final_arc_time(point)
        if derived is not None:
            exact_part = decide(text, {ANSWER_SYMBOLS["T"]: derived}, what=f"T*{point} ({where})")
            parts.append(exact_part)
            note = "not run: the exact value refutes the printed one"
            if exact_part.verdict != Verdict.REFUTED:  # a cross-check cannot rescue it
                T, how = solve_to_origin(harmonic_oscillator(), point)
                part, note = cross_check(T, how, point, float(derived), exact)
                parts += [part] if part is not None else []
        else:
            try:
                value, equal = printed_value(text, r"T^{\star}")
            except PrintedError as exc:
                return Outcome(Verdict.INCONCLUSIVE, method, str(exc))
            T, how = solve_to_origin(harmonic_oscillator(), point)
            tolerance = printed_tolerance(text, exact)
            part = printed_minimum(T, how, point, float(value), tolerance, linear)
            parts.append(part if equal else negate(part))
            note = part.reason
        records.append({"point": [str(c) for c in point], "printed": text, "solver": note})
    return combine(parts, method, "minimum times", solver=records, linear_normal=linear)
