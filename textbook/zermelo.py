"""Zermelo's problem in a linear shear with free headings: the arc structure of the optimum.

For ``x' = cos theta, y' = sin theta + x, theta' = u``, ``|u| <= 1``, the
transfer between two points with the initial and final headings free.  The
check derives, with the library:

* the singular control, :func:`kalman.analysis.singular.singular_feedback`
  (order 1, state feedback);
* the switching function ``H1`` of :func:`kalman.analysis.pontryagin.hamiltonian`:
  when it is the costate of the heading, an arc on which ``H1 = 0``
  (a singular arc) meets the transversality condition of a free heading,
  ``p_theta = 0``, at each of its ends;
* for every one-arc law (the singular feedback, ``u = u_max``, ``u = u_min``), the
  transfers of one arc from a free initial heading: the roots ``(theta_0, T)``
  of the terminal conditions, by Newton's method from a fixed grid of starts on
  the flow integrated at tolerance ``1e-12``;

and then solves the problem from the fastest transfer's initial heading with
:func:`kalman.solve_min_time` (default options, final heading free), whose
certified extremal must have the printed arcs and the same time.  A printed
control law that is not the derived one is refuted; a printed arc structure
that is not the fastest transfer found is not confirmed, and the printed one is
evidence, not proved (the root search is a grid, and the solver certifies a
Pontryagin extremal, a necessary condition).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from kalman.analysis.pontryagin import hamiltonian
from kalman.analysis.singular import singular_feedback
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.systems.system import ControlSystem
from kalman.textbook.min_time import solve_between
from kalman.textbook.reading import combine, decide
from kalman.textbook.systems import zermelo_shear

__all__ = ["one_arc_transfers"]

#: starting headings of the root search (a fixed grid over the circle) and final times
START_HEADINGS = 8
START_TIMES = (1.0, 2.0)
#: a root: terminal residual at most this, after Newton's method
ROOT = 1e-10


def _flow(system: ControlSystem, law: sp.Expr):
    """``f(z, law(z))`` as a NumPy function of the state (the control replaced by ``law``)."""
    (u,) = system.controls
    field = sp.Matrix(system.field).subs(u, law)
    return sp.lambdify([sp.Matrix(system.states)], list(field), "numpy")


def one_arc_transfers(
    system: ControlSystem,
    law: sp.Expr,
    start: dict[str, float],
    target: dict[str, float],
    heading: str,
) -> list[tuple[float, float]]:
    """The roots ``(theta_0, T)``, ``T > 0``, of one arc of ``law`` from ``start`` to ``target``.

    ``start`` fixes every state but ``heading``; ``target`` fixes two states
    (the other ends free).  Newton's method (:func:`scipy.optimize.fsolve`) from
    :data:`START_HEADINGS` headings times :data:`START_TIMES` (scaled by the
    distance), the flow integrated by :func:`scipy.integrate.solve_ivp` (DOP853,
    tolerance ``1e-12``).  Distinct roots, fastest first.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import fsolve

    names = [s.name for s in system.states]
    field = _flow(system, law)
    fixed = [names.index(k) for k in target]
    goal = np.array([float(v) for v in target.values()])
    scale = float(np.linalg.norm(goal - np.array([float(start[k]) for k in target])))

    def rhs(_t, z):
        return np.asarray(field(z), dtype=float)

    def end(theta0: float, T: float) -> np.ndarray:
        z0 = np.array([float(start[k]) if k != heading else theta0 for k in names])
        if T <= 0:
            return z0
        return solve_ivp(rhs, (0.0, T), z0, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]

    def residual(v: np.ndarray) -> np.ndarray:
        return end(v[0], v[1])[fixed] - goal

    roots: list[tuple[float, float]] = []
    for k in range(START_HEADINGS):
        for t in START_TIMES:
            guess = np.array([-math.pi + 2 * math.pi * k / START_HEADINGS, t * max(scale, 1.0)])
            with np.errstate(all="ignore"):
                found, _, flag, _ = fsolve(residual, guess, full_output=True, xtol=1e-13)
            theta0, T = math.remainder(float(found[0]), 2 * math.pi), float(found[1])
            if flag != 1 or T <= 0 or np.max(np.abs(residual(np.array([theta0, T])))) > ROOT:
                continue
            if all(abs(T - s) > 1e-9 or abs(theta0 - h) > 1e-9 for h, s in roots):
                roots.append((theta0, T))
    return sorted(roots, key=lambda r: r[1])


@check("textbook_zermelo_free_headings")
def zermelo_free_headings(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The control law on the arc and the arc structure of the free-heading optimum."""
    method = (
        "kalman.analysis.singular.singular_feedback; one-arc transfers by Newton's method on "
        "the integrated flow; kalman.solve_min_time (default options) from the fastest one's heading"
    )
    system = zermelo_shear()
    ham = hamiltonian(system)
    feedback = singular_feedback(ham)
    if feedback.order != 1 or feedback.control is None:
        return Outcome(Verdict.INCONCLUSIVE, method, feedback.note)
    names = [s.name for s in system.states]
    start = dict(zip(("x", "y"), map(float, claim.data["start"])))
    target = dict(zip(("x", "y"), map(float, claim.data["target"])))
    heading = "theta"
    arcs = tuple(str(k) for k in claim.data["arcs"])
    tolerance = float(claim.data["solver_tolerance"])
    (u,) = system.controls
    parts = [decide(printed[0], {u: feedback.control}, what="control on the arc")]
    # H1 is the costate of the heading: on a singular arc (H1 = 0) p_theta = 0 at both ends,
    # the transversality condition of a free heading at the start and at the end
    p_heading = ham.costates[names.index(heading)]
    transversal = sp.simplify(ham.H1 - p_heading) == 0
    laws = {"singular": feedback.control, "max": sp.Integer(1), "min": sp.Integer(-1)}
    fastest = {}
    for kind, law in laws.items():
        roots = one_arc_transfers(system, law, {**start, heading: 0.0}, target, heading)
        if roots:
            fastest[kind] = roots[0]
    found = ", ".join(
        f"{k}: T = {T:.6f} from theta_0 = {h:+.6f}" for k, (h, T) in sorted(fastest.items())
    )
    if not fastest:
        parts.append(Outcome(Verdict.INCONCLUSIVE, method, "no one-arc transfer found"))
        return combine(parts, method, "Zermelo with free headings", None, transfers=found)
    best = min(fastest, key=lambda k: fastest[k][1])
    theta0, T_arc = fastest[best]
    T, how, solved = solve_between(system, {**start, heading: theta0}, target)
    kinds = tuple(a.kind for a in solved) if solved else ()
    where = f"from theta_0 = {theta0:.9g} (the fastest one-arc transfer, {best}, T = {T_arc:.12g})"
    if T is None:
        parts.append(Outcome(Verdict.INCONCLUSIVE, method, f"{where}: {how}"))
    elif kinds != (best,) or abs(T - T_arc) > tolerance:
        parts.append(Outcome(
            Verdict.INCONCLUSIVE, method,
            f"{where}: the solver's certified extremal is {'-'.join(kinds)} in T = {T:.12g}",
        ))  # fmt: skip
    elif arcs != (best,):
        parts.append(Outcome(
            Verdict.INCONCLUSIVE, method,
            f"printed arcs {'-'.join(arcs)}; the fastest transfer found is one {best} arc, "
            f"T = {T:.12g} {where}, certified by the solver: the printed structure is not it",
        ))  # fmt: skip
    elif best == "singular" and not transversal:
        parts.append(Outcome(
            Verdict.INCONCLUSIVE, method,
            "H1 is not the heading's costate: the transversality of the free headings is not shown",
        ))  # fmt: skip
    else:
        ends = (
            "H1 = p_theta vanishes on it, so p_theta = 0 at both ends (free headings)"
            if best == "singular"
            else "a bang arc"
        )
        parts.append(Outcome(
            Verdict.EVIDENCE, method,
            "evidence, not a proof (the one-arc transfers come from a grid of starts, and a "
            "certified extremal is a necessary condition): "
            f"one {best} arc {where}; kalman.solve_min_time certifies the same extremal "
            f"({how}), T = {T:.12g}, within {tolerance:g}; {ends}; other one-arc laws: {found}",
        ))  # fmt: skip
    return combine(
        parts,
        method,
        "Zermelo with free headings",
        feedback.control,
        transfers=found,
        derivation=feedback.note,
    )
