"""Check of the nonlinear reading of Figure 2(d), (e): no partial controllability there.

The linearisation around a straight reference (``ubar = 0``) loses rank in
``(x, y)`` when ``cos theta0 = 0``, or ``sin theta0 = 0`` and ``y0 = 0``
(Section 3).  For the nonlinear system some of this can be proved: if the rate
of a coordinate ``q`` depends on ``theta`` alone and the reference heading
maximises (or minimises) it, then ``q(T) <= qbar(T)`` (or ``>=``) for every
control, so the states reachable at ``T`` lie in a half-space and contain no
neighbourhood of ``zbar(T)``.  :func:`heading_bounds` looks for such
coordinates in the equations of the system (no coordinate is named in advance).
Where none exists, the cloud of Appendix C controls is the evidence: its thin
axis shrinks with the square of the amplitude (second order only).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp
from sympy.calculus.util import maximum, minimum

from kalman.checks.experiments.clouds import (
    amplitude_exponent,
    controllability_cloud,
    principal_spread,
)
from kalman.checks.experiments.clouds_setup import APPENDIX_C_FREQUENCIES
from kalman.checks.policy import Case, sweep_outcome
from kalman.checks.printed import INACCESSIBILITY, read, read_given
from kalman.claims.registry import Claim, Outcome, check
from kalman.errors import ClaimsError
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["HeadingBound", "decide_inaccessibility", "heading_bounds", "printed_starts"]


@dataclass(frozen=True)
class HeadingBound:
    """A coordinate whose rate depends on the heading alone and is extremal at ``theta0``.

    ``sense`` is ``"<="`` (the rate is largest at ``theta0``, so ``q(T) <= qbar(T)``) or
    ``">="``.
    """

    coordinate: str
    rate: sp.Expr
    sense: str


def heading_bounds(system: ControlSystem, heading: str, theta0: sp.Expr) -> list[HeadingBound]:
    """Every coordinate ``q`` with ``q' = g(heading)`` and ``g`` extremal at ``theta0`` (exact)."""
    states = {str(s): s for s in system.states}
    if heading not in states:
        raise ClaimsError(f"heading_bounds: {heading!r} is not a state of the system")
    theta = states[heading]
    others = set(system.states) - {theta} | set(system.controls)
    at_rest = {c: 0 for c in system.controls}
    if sp.simplify(system.field[list(states).index(heading)].subs(at_rest)) != 0:
        return []  # the heading is not constant along the reference u = 0
    found = []
    for name, rate in zip(states, system.field):
        if name == heading or rate.free_symbols & others or theta not in rate.free_symbols:
            continue
        if rate.free_symbols - {theta}:
            continue  # depends on a parameter: not decided here
        window = sp.Interval(0, 2 * sp.pi)
        at = sp.simplify(rate.subs(theta, theta0))
        if sp.simplify(maximum(rate, theta, window) - at) == 0:
            found.append(HeadingBound(name, rate, "<="))
        elif sp.simplify(minimum(rate, theta, window) - at) == 0:
            found.append(HeadingBound(name, rate, ">="))
    return found


def _number(data: Mapping[str, object], key: str, claim_id: str) -> float:
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    return float(sp.sympify(str(data[key])))


def printed_starts(printed: Sequence[str], claim_id: str = "") -> list[tuple[str, tuple]]:
    """The printed initial states ``[x0, y0, theta0]^T``, exactly, each with its formula."""
    states = read_given(claim_id, printed, INACCESSIBILITY).all("initial state")
    if not states:
        raise ClaimsError(f"{claim_id}: needs the printed initial states of panels (d), (e)")
    return [(s.text, tuple(s.numbers())) for s in states]


def _reader(claim: Claim, printed: tuple[str, ...]) -> object:
    return read(claim, printed, INACCESSIBILITY)


def decide_inaccessibility(
    system: ControlSystem, data: Mapping[str, object], printed: tuple[str, ...], claim_id: str = ""
) -> Outcome:
    """Panels (d) and (e): a proved half-space bound where one exists, else the cloud's exponent."""
    panels = printed_starts(printed, claim_id)
    amplitude = _number(data, "amplitude", claim_id)
    factor = _number(data, "amplitude_factor", claim_id)
    exponent_limit = _number(data, "exponent", claim_id)
    r = _number(data, "aspect_ratio", claim_id)
    t_final = _number(data, "t_final", claim_id)
    common = dict(
        t_final=t_final,
        count=int(_number(data, "count", claim_id)),
        seed=int(_number(data, "seed", claim_id)),
        frequencies=APPENDIX_C_FREQUENCIES,
        points=2,
    )
    cases, details = [], {}
    proved = []
    for _, start in panels:
        theta0 = start[2]
        setting = f"z(0) = {', '.join(sp.sstr(v) for v in start)}, ubar = 0"
        bounds = heading_bounds(system, "theta", theta0)
        cases.append(
            Case(
                setting,
                "a coordinate bounded by the reference (proved)",
                len(bounds),
                0.5,
                part=f"not partially controllable from {setting}",
            )
        )
        z0 = tuple(float(v) for v in start)
        clouds = [
            controllability_cloud(system, z0, 0.0, shape_parameters(r), amplitude=a, **common)
            for a in (amplitude, amplitude / factor)
        ]
        spreads = [principal_spread(c, ("x", "y")) for c in clouds]
        thin = float(amplitude_exponent(*spreads, factor)[-1])
        cases.append(
            Case(
                setting,
                "cloud's thin axis is second order: amplitude exponent",
                thin,
                exponent_limit,
                part=f"not partially controllable from {setting}",
            )
        )
        details[f"{setting}: principal std devs of (x, y)(T) - (xbar, ybar)(T)"] = [
            f"{v:.6g}" for v in spreads[0].deviations
        ]
        details[f"{setting}: amplitude exponents"] = [
            f"{v:.3f}" for v in amplitude_exponent(*spreads, factor)
        ]
        for b in bounds:
            col = clouds[0].states.index(b.coordinate)
            worst = float(np.max(clouds[0].deviations[:, col] * (1 if b.sense == "<=" else -1)))
            proved.append(f"{b.coordinate}(T) {b.sense} {b.coordinate}bar(T) at {setting}")
            details[f"{setting}: proved"] = (
                f"{b.coordinate}' = {sp.sstr(b.rate)} depends on theta alone and is extremal at "
                f"theta0, so {b.coordinate}(T) {b.sense} {b.coordinate}bar(T) for every control, "
                "shape and horizon"
            )
            details[f"{setting}: largest signed excess over the bound in the cloud"] = (
                f"{worst:.3e}"
            )
    missing = [c.setting for c in cases if c.reading.startswith("a coordinate") and not c.holds]
    conclusion = (
        (
            "proved: " + "; ".join(proved) + ", so no neighbourhood of the reference endpoint is "
            "reachable there"
        )
        if proved
        else "no half-space bound found"
    ) + (
        f"; at {', '.join(missing)} no coordinate's rate depends on the heading alone with an "
        "extremum there, and the evidence is the cloud's second-order thin axis"
        if missing
        else ""
    )
    return sweep_outcome(
        cases,
        "exact: rates that depend on theta alone, extremal at theta0 (SymPy maximum/minimum on "
        f"[0, 2 pi]); numerical: Appendix C clouds (r = {r:g}, T = {t_final:g}) and the scaling "
        f"of their principal spreads under amplitude / {factor:g}",
        details=details,
        conclusion=conclusion,
    )


@check("nonlinear_partial_inaccessibility", reader=_reader)
def nonlinear_partial_inaccessibility(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Panels (d), (e) of fig:controllability for the nonlinear system."""
    _reader(claim, printed)
    return decide_inaccessibility(swimmer_in_shear(), claim.data, printed, claim.id)
