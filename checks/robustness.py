"""Checks of the paper's numerical claims on robustness and controllability (``robustness.toml``).

Each claim is decided by simulation with :mod:`kalman.numerics.simulate`, measured
with :mod:`kalman.numerics.robustness`, :mod:`kalman.numerics.clouds` or :mod:`kalman.numerics.response`,
and compared with decision thresholds stated in the claim's ``[claim.data]``
and ``assumptions``.  A simulation is evidence, not proof: a claim that meets
its thresholds gets ``evidence``, one that fails them ``refuted``.

Every check is a thin wrapper around a ``decide_*`` function taking the
control system, so that the same decision can be run on a deliberately wrong
model (tests flip the sign of the flow).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp
from kalman.checks.experiments.clouds_setup import APPENDIX_C_FREQUENCIES

from kalman.analysis.controllability import kalman_determinant
from kalman.analysis.faxen import E as E_symbol
from kalman.analysis.faxen import r as r_symbol
from kalman.analysis.faxen import shape_parameter
from kalman.analysis.faxen import u as u_symbol
from kalman.analysis.jeffery import jeffery_period
from kalman.analysis.linearise import linearise
from kalman.claims.registry import Claim, ClaimsError, Outcome, Verdict, check
from kalman.numerics.clouds import (
    amplitude_exponent,
    controllability_cloud,
    kalman_range,
    principal_spread,
    subspace_angle,
)
from kalman.numerics.response import Scales, response_time_study
from kalman.numerics.robustness import (
    closure,
    extended_reference,
    mirror_symmetry,
    miss_versus_shape,
    shape_sweep,
    switching_policy,
    trajectory_on_grid,
    wrap_angle,
)
from kalman.numerics.simulate import PiecewiseConstant, shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = [
    "decide_closed_orbit",
    "decide_clouds",
    "decide_overshoot_undershoot",
    "decide_response_times",
    "printed_initial_state",
    "printed_interval_end",
    "printed_t_star",
]

_NUMBER = r"[-+]?\d+(?:\.\d+)?"


def _fmt(value: float) -> str:
    """A float with 6 significant digits (deterministic report text)."""
    return f"{float(value):.6g}"


def _value(data: Mapping[str, object], key: str, claim_id: str = "") -> float:
    """A number of ``[claim.data]`` (a string SymPy can read, e.g. ``"1/30"`` or ``"pi/6"``)."""
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    try:
        value = float(sp.sympify(str(data[key]), rational=True))
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(
            f"{claim_id}: [claim.data] {key} = {data[key]!r} is not a number"
        ) from None
    return value


def _values(data: Mapping[str, object], key: str, claim_id: str = "") -> tuple[float, ...]:
    """A comma-separated list of numbers of ``[claim.data]``."""
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    parts = [p for p in str(data[key]).split(",") if p.strip()]
    return tuple(_value({key: p}, key, claim_id) for p in parts)


def _printed(printed: Sequence[str], needle: str, claim_id: str) -> str:
    matches = [p for p in printed if needle in p]
    if len(matches) != 1:
        raise ClaimsError(f"{claim_id}: needs one printed formula containing {needle!r}")
    return matches[0]


def printed_initial_state(printed: Sequence[str], claim_id: str = "") -> tuple[float, ...]:
    """``(x(0), y(0), theta(0))`` read from the printed ``(x(0),y(0),\\theta(0)) = (...)``."""
    text = _printed(printed, r"(x(0),y(0),\theta(0))", claim_id)
    numbers = re.findall(_NUMBER, text.split("=", 1)[1])
    if len(numbers) != 3:
        raise ClaimsError(f"{claim_id}: the printed initial state needs three numbers")
    return tuple(float(n) for n in numbers)


def printed_t_star(printed: Sequence[str], claim_id: str = "") -> float:
    """``t*`` read from the printed ``t^{\\star}=...``."""
    text = _printed(printed, r"t^{\star}=", claim_id)
    return float(re.findall(_NUMBER, text.split("=", 1)[1])[0])


def printed_interval_end(text: str, t_star: float) -> float:
    """The right end of a printed ``t\\in[0, ...]``, with ``\\pi`` and ``t^{\\star}`` evaluated."""
    found = re.fullmatch(r"t\\in\[0,(.+)\]", text.replace(" ", ""))
    if found is None:
        raise ClaimsError(f"interval: cannot read {text!r}")
    body = found.group(1).replace(r"\pi", "*pi").replace(r"t^{\star}", "*t_star")
    body = re.sub(r"(^|[+\-(])\*", r"\1", body)
    try:
        value = sp.sympify(body).subs(sp.Symbol("t_star"), sp.Float(t_star))
        return float(value)
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(f"interval: cannot evaluate {text!r}") from None


def _paper_model() -> ControlSystem:
    return swimmer_in_shear()


# ---------------------------------------------------------------------------
# Section 4.2 / Appendix E: the closed orbit of the sphere
# ---------------------------------------------------------------------------


def _intervals(printed: Sequence[str], t_star: float, claim_id: str) -> dict[str, float]:
    texts = [p for p in printed if p.replace(" ", "").startswith(r"t\in[0,")]
    if len(texts) != 2:
        raise ClaimsError(f"{claim_id}: needs the two printed time intervals")
    return {t: printed_interval_end(t, t_star) for t in texts}


def decide_closed_orbit(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Closure and mirror symmetry of the ``r = data["aspect_ratio"]`` trajectory, both intervals."""
    z0 = printed_initial_state(printed, claim_id)
    t_star = printed_t_star(printed, claim_id)
    r = _value(data, "aspect_ratio", claim_id)
    limit = _value(data, "relative_tolerance", claim_id)
    rounding = _value(data, "printed_rounding", claim_id)
    policy = switching_policy(t_star)
    parameters = shape_parameters(r)
    details: dict[str, object] = {"initial state": [_fmt(v) for v in z0], "t_star": _fmt(t_star)}
    closes: dict[str, bool] = {}
    chosen = None
    for text, t_final in _intervals(printed, t_star, claim_id).items():
        run = trajectory_on_grid(system, policy, z0, t_final, parameters)
        c, m = closure(run), mirror_symmetry(run)
        ok = c.relative <= limit and m.planar / c.path_length <= limit
        closes[text] = ok
        details[f"{text}: T"] = _fmt(t_final)
        details[f"{text}: planar closure |z(T)-z(0)|"] = _fmt(c.planar)
        details[f"{text}: path length"] = _fmt(c.path_length)
        details[f"{text}: closure / path length"] = _fmt(c.relative)
        details[f"{text}: theta(T) - theta(0) mod 2 pi"] = _fmt(c.angle)
        details[f"{text}: theta(T) + theta(0) mod 2 pi"] = _fmt(
            wrap_angle(run.component("theta")[-1] + run.component("theta")[0])
        )
        details[f"{text}: mirror error in the plane"] = _fmt(m.planar)
        details[f"{text}: mirror error / path length"] = _fmt(m.planar / c.path_length)
        details[f"{text}: mirror error in theta"] = _fmt(m.angle)
        details[f"{text}: mirror line x"] = _fmt(m.mirror_line)
        if "t^{\\star}" in text:
            chosen = (text, t_final, c)
    if chosen is None:
        raise ClaimsError(f"{claim_id}: needs the Appendix E interval t in [0, 3 pi + 2 t*]")
    text, t_final, base = chosen
    # how much of the closure error the printed rounding of t* and z0 can explain
    shifts = []
    for k in range(4):
        for sign in (-1.0, 1.0):
            ts, start = t_star, list(z0)
            if k == 0:
                ts += sign * rounding
            else:
                start[k - 1] += sign * rounding
            run = trajectory_on_grid(
                system, switching_policy(ts), start, 3 * math.pi + 2 * ts, parameters, points=2
            )
            shifts.append(closure(run).planar)
    details["closure range under printed rounding (+-half a last digit)"] = [
        _fmt(min(shifts)),
        _fmt(max(shifts)),
    ]
    verdict = Verdict.EVIDENCE if closes[text] else Verdict.REFUTED
    others = [t for t, ok in closes.items() if t != text and not ok]
    conclusion = (
        f"over {others[0]} (the interval stated in Section 4.2) the orbit does not close; "
        f"it closes over {text} (Appendix E)"
        if others
        else ""
    )
    return Outcome(
        verdict,
        "simulate (DOP853, rtol = atol = 1e-12) on a time-symmetric grid; closure and the mirror "
        "map (x, y, theta)(t) -> (x(0) + x(T) - x, y, -theta)(T - t)",
        f"r = {_fmt(r)}, T = 3 pi + 2 t*: closure {_fmt(base.planar)} "
        f"({_fmt(base.relative)} of the path), "
        + ("closed and mirror symmetric" if closes[text] else "not closed or not symmetric")
        + (f"; not closed over {others[0]}" if others else ""),
        details=details,
        conclusion=conclusion,
    )


@check("nonmonotone_closed_orbit")
def nonmonotone_closed_orbit(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The sphere's trajectory under the Appendix E policy closes and is mirror symmetric."""
    return decide_closed_orbit(_paper_model(), claim.data, printed, claim.id)


# ---------------------------------------------------------------------------
# Section 4.2: overshoot at r = 1.1, undershoot at r = 1.7
# ---------------------------------------------------------------------------


def _jeffery_period(system: ControlSystem) -> sp.Expr:
    """The Jeffery period of ``system``'s own orientation equation, in the aspect ratio."""
    return jeffery_period(system, {E_symbol: shape_parameter(r_symbol)})


def _jeffery_slope(system: ControlSystem) -> tuple[sp.Expr, bool]:
    """``dT/dr`` of the exact Jeffery period and whether it is positive for ``r > 1``."""
    slope = sp.simplify(sp.diff(_jeffery_period(system), r_symbol))
    s, w = sp.Symbol("s", positive=True), sp.Symbol("w", positive=True)
    numerator, denominator = sp.fraction(sp.together(slope.subs({r_symbol: 1 + s, u_symbol: w})))
    positive = sp.expand(numerator).is_positive and sp.expand(denominator).is_positive
    return slope, bool(positive)


def _orientation_details(
    system: ControlSystem,
    policy: PiecewiseConstant,
    z0: Sequence[float],
    t_final: float,
    t_star: float,
    reference_r: float,
    other_r: float,
    details: dict[str, object],
) -> None:
    """The paper's two side remarks on ``r = 1.7``: heading offset late on, ``y > 0`` early on."""
    base = trajectory_on_grid(system, policy, z0, t_final, shape_parameters(reference_r))
    other = trajectory_on_grid(system, policy, z0, t_final, shape_parameters(other_r))
    offset = np.degrees(wrap_angle(other.component("theta") - base.component("theta")))
    late = base.t >= t_star + 2 * math.pi
    early = base.t <= t_final / 2
    tag = f"r = {_fmt(other_r)} vs r = {_fmt(reference_r)}"
    details[f"{tag}: heading offset over the last +1 phase, mean and max (deg)"] = [
        _fmt(np.mean(offset[late])),
        _fmt(np.max(np.abs(offset[late]))),
    ]
    details[f"{tag}: fraction of the first half with y > 0"] = [
        _fmt(np.mean(other.component("y")[early] > 0)),
        _fmt(np.mean(base.component("y")[early] > 0)),
    ]


def decide_overshoot_undershoot(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Signed along-path miss against the sphere's path at the two printed shapes, and the sweep."""
    z0 = printed_initial_state(printed, claim_id)
    t_star = printed_t_star(printed, claim_id)
    over, under = (
        _value(data, "overshoot_ratio", claim_id),
        _value(data, "undershoot_ratio", claim_id),
    )
    threshold = _value(data, "relative_miss", claim_id)
    window = _value(data, "window", claim_id)
    lo, hi, count = _values(data, "sweep", claim_id)
    reference_r = _value(data, "reference_ratio", claim_id)
    policy = switching_policy(t_star)
    grid = np.concatenate((np.linspace(lo, hi, int(count)), [reference_r, over, under]))
    ratios = np.unique(np.round(grid, 12))
    details: dict[str, object] = {}
    decided = None
    for text, t_final in _intervals(printed, t_star, claim_id).items():
        reference = extended_reference(
            system, policy, z0, t_final, window, shape_parameters(reference_r)
        )
        sweep = shape_sweep(system, policy, z0, t_final, ratios, points=2)
        misses = miss_versus_shape(sweep, reference, t_final, window)
        rel = np.array([m.relative for m in misses])
        at = {float(q): rel[int(np.argmin(np.abs(ratios - q)))] for q in (reference_r, over, under)}
        details[f"{text}: r"] = [_fmt(q) for q in ratios]
        details[f"{text}: signed miss"] = [_fmt(m.miss) for m in misses]
        details[f"{text}: signed miss / reference path length"] = [_fmt(v) for v in rel]
        details[f"{text}: distance of endpoint to reference path"] = [
            _fmt(m.distance) for m in misses
        ]
        details[f"{text}: reference path length"] = _fmt(misses[0].reference_length)
        details[f"{text}: r of the largest overshoot"] = _fmt(ratios[int(np.argmax(rel))])
        signs = np.sign(np.diff(rel))
        details[f"{text}: changes of direction of the miss in r"] = int(
            np.sum(signs[1:] != signs[:-1])
        )
        ok = at[over] >= threshold and at[under] <= -threshold
        details[f"{text}: decision"] = (
            f"miss(r={_fmt(over)})/L = {_fmt(at[over])} vs +{_fmt(threshold)}, "
            f"miss(r={_fmt(under)})/L = {_fmt(at[under])} vs -{_fmt(threshold)}: "
            + ("overshoot then undershoot" if ok else "not both")
        )
        if "t^{\\star}" in text:
            decided = (ok, at)
            _orientation_details(system, policy, z0, t_final, t_star, reference_r, under, details)
    if decided is None:
        raise ClaimsError(f"{claim_id}: needs the Appendix E interval t in [0, 3 pi + 2 t*]")
    slope, positive = _jeffery_slope(system)
    details["Jeffery period T(r)"] = sp.sstr(_jeffery_period(system))
    details["dT/dr"] = sp.sstr(slope)
    details["dT/dr > 0 for r > 1 (exact)"] = "yes" if positive else "undecided"
    ok, at = decided
    verdict = Verdict.EVIDENCE if ok else Verdict.REFUTED
    return Outcome(
        verdict,
        "simulate each shape; arclength position of the closest point of the sphere's path "
        "(extended past T by the same policy, searched within |t - T| <= window) minus that of "
        "the sphere's endpoint",
        f"T = 3 pi + 2 t*: miss/L = {_fmt(at[over])} at r = {_fmt(over)}, {_fmt(at[under])} at "
        f"r = {_fmt(under)} "
        + ("(overshoot, then undershoot: non-monotone in r)" if ok else "(no sign reversal)")
        + ("; the Jeffery period is monotone in r" if positive else ""),
        details=details,
    )


@check("nonmonotone_overshoot_undershoot")
def nonmonotone_overshoot_undershoot(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Overshoot at r = 1.1 and undershoot at r = 1.7 of the sphere's endpoint."""
    return decide_overshoot_undershoot(_paper_model(), claim.data, printed, claim.id)


# ---------------------------------------------------------------------------
# Figure 2 / Appendix C: controllability clouds
# ---------------------------------------------------------------------------

#: panel -> (reference control key, initial angle key, coordinates, expected shape)
_PANELS = {
    "a": ("ubar_rest", "theta_a", ("x", "y"), "covered"),
    "b": ("ubar_rest", "theta_a", ("x", "y", "theta"), "thin"),
    "d": ("ubar_rest", "theta_d", ("x", "y"), "thin"),
    "e": ("ubar_rest", "theta_e", ("x", "y"), "thin"),
    "f": ("ubar_shear", "theta_f", ("x", "y", "theta"), "covered"),
}


def _shape_of(ratio: float, exponent: float, ratio_limit: float, exponent_limit: float) -> str:
    """``covered``, ``thin`` or ``mixed`` from the spread ratio and the amplitude exponent."""
    if ratio >= ratio_limit and exponent < exponent_limit:
        return "covered"
    if ratio < ratio_limit and exponent >= exponent_limit:
        return "thin"
    return "mixed"


def decide_clouds(system: ControlSystem, data: Mapping[str, object], claim_id: str = "") -> Outcome:
    """Decide the statements (a)-(f) of ``fig:controllability`` from computed clouds."""
    r = _value(data, "aspect_ratio", claim_id)
    t_final = _value(data, "t_final", claim_id)
    count = int(_value(data, "count", claim_id))
    seed = int(_value(data, "seed", claim_id))
    amplitude = _value(data, "amplitude", claim_id)
    factor = _value(data, "amplitude_factor", claim_id)
    ratio_limit = _value(data, "spread_ratio", claim_id)
    exponent_limit = _value(data, "exponent", claim_id)
    deviation_limit = _value(data, "relative_deviation", claim_id)
    parameters = shape_parameters(r)
    clouds = {}
    for key_u, key_theta, _, _ in _PANELS.values():
        key = (key_u, key_theta)
        if key in clouds:
            continue
        ubar, theta0 = _value(data, key_u, claim_id), _value(data, key_theta, claim_id)
        common = dict(t_final=t_final, count=count, seed=seed)
        full = controllability_cloud(
            system,
            (0.0, 0.0, theta0),
            ubar,
            parameters,
            amplitude=amplitude,
            frequencies=APPENDIX_C_FREQUENCIES,
            **common,
        )
        small = controllability_cloud(
            system,
            (0.0, 0.0, theta0),
            ubar,
            parameters,
            amplitude=amplitude / factor,
            frequencies=APPENDIX_C_FREQUENCIES,
            points=2,
            **common,
        )
        clouds[key] = (ubar, full, small)
    details: dict[str, object] = {}
    failures = []
    mixed = []
    for panel, (key_u, key_theta, names, expected) in _PANELS.items():
        ubar, full, small = clouds[(key_u, key_theta)]
        spread, spread_small = principal_spread(full, names), principal_spread(small, names)
        exponents = amplitude_exponent(spread, spread_small, factor)
        found = _shape_of(spread.ratio, float(exponents[-1]), ratio_limit, exponent_limit)
        reach = kalman_range(system, ubar, full.reference[-1], parameters, names=names, t=t_final)
        prefix = (
            f"({panel}) ubar={_fmt(ubar)}, theta0={_fmt(full.reference[0, 2])}, {'/'.join(names)}"
        )
        details[f"{prefix}: principal std devs"] = [_fmt(v) for v in spread.deviations]
        details[f"{prefix}: smallest/largest"] = _fmt(spread.ratio)
        details[f"{prefix}: amplitude exponents"] = [f"{v:.3f}" for v in exponents]
        details[f"{prefix}: cloud shape"] = f"{found} (expected {expected})"
        details[f"{prefix}: Kalman rank at T"] = f"{reach.rank} of {len(names)}"
        details[f"{prefix}: angle(thin axis, Kalman range) deg"] = (
            f"{math.degrees(subspace_angle(spread.thin_axis, reach.basis)):.3f}"
        )
        details[f"{prefix}: angle(main axis, Kalman range) deg"] = (
            f"{math.degrees(subspace_angle(spread.main_axis, reach.basis)):.3f}"
        )
        if found == "mixed":
            mixed.append(panel)
        elif found != expected:
            failures.append(panel)
    for panel, key in (("c", ("ubar_shear", "theta_f")), ("a inset", ("ubar_rest", "theta_a"))):
        _, full, _ = clouds[key]
        relative = full.largest_deviation() / full.path_length()
        details[f"({panel}) max |z - zbar| in the plane / path length"] = _fmt(relative)
        if relative > deviation_limit:
            failures.append(panel)
    delta_rest = kalman_determinant(linearise(system, _value(data, "ubar_rest", claim_id)))
    details["Kalman determinant at ubar_rest (exact)"] = sp.sstr(delta_rest)
    if failures:
        verdict, reason = Verdict.REFUTED, f"panels {', '.join(failures)} do not look as stated"
    elif mixed:
        verdict, reason = (
            Verdict.INCONCLUSIVE,
            f"panels {', '.join(mixed)}: ratio and exponent disagree",
        )
    else:
        verdict, reason = (
            Verdict.EVIDENCE,
            "(a) covered in (x, y), (b) flat in (x, y, theta), (d), (e) lines in (x, y), "
            "(f) full in (x, y, theta), (c) small deviations",
        )
    return Outcome(
        verdict,
        f"{count} seeded Appendix C controls per panel, T = {_fmt(t_final)}, r = {_fmt(r)}; "
        "principal std devs of z(T) - zbar(T) and their scaling under amplitude / "
        f"{_fmt(factor)}; Kalman range at zbar(T)",
        reason,
        details=details,
    )


@check("controllability_clouds")
def controllability_clouds(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The caption of ``fig:controllability``, panel by panel."""
    return decide_clouds(_paper_model(), claim.data, claim.id)


# ---------------------------------------------------------------------------
# Appendix A: flow response times
# ---------------------------------------------------------------------------


def decide_response_times(
    system: ControlSystem, data: Mapping[str, object], claim_id: str = ""
) -> Outcome:
    """Endpoint differences after the stated duration between the stated response times."""
    scales = Scales(_value(data, "body_length", claim_id), _value(data, "speed", claim_id))
    ramps = _values(data, "ramps", claim_id)
    duration = _value(data, "duration", claim_id)
    limit = _value(data, "relative_gap", claim_id)
    args = (
        system,
        _values(data, "switch_times", claim_id),
        _values(data, "levels", claim_id),
        ramps,
        (0.0, 0.0, _value(data, "initial_angle", claim_id)),
        duration,
    )
    parameters = shape_parameters(_value(data, "aspect_ratio", claim_id))
    max_shear = _value(data, "max_shear", claim_id)
    study = response_time_study(*args, scales, parameters, max_shear=max_shear)
    half = response_time_study(
        *args, Scales(scales.length / 2, scales.speed), parameters, max_shear=max_shear
    )
    relative = study.largest_gap / study.shortest_path
    angle = _value(data, "initial_angle", claim_id)
    free = scales.speed * duration * np.array([math.cos(angle), math.sin(angle)])
    details: dict[str, object] = {
        "ramps (s)": [_fmt(v) for v in ramps],
        "endpoints (um)": [[_fmt(c) for c in p] for p in study.endpoints],
        "path lengths (um)": [_fmt(run.path_length) for run in study.runs],
        "largest endpoint gap (um)": _fmt(study.largest_gap),
        "largest gap / shortest path": _fmt(relative),
        "distance of each endpoint from the no-flow endpoint (um)": [
            _fmt(np.hypot(*(p - free))) for p in study.endpoints
        ],
        "time unit L/V (s)": _fmt(scales.time),
        "dimensionless shear bound": _fmt(max_shear * scales.time),
        "endpoints with L = body length / 2, largest shift (um)": _fmt(
            float(np.max(np.abs(half.endpoints - study.endpoints)))
        ),
    }
    for i in range(len(ramps)):
        for j in range(i + 1, len(ramps)):
            details[f"gap {_fmt(ramps[i])} s vs {_fmt(ramps[j])} s (um)"] = _fmt(
                study.endpoint_gap(i, j)
            )
    ok = relative <= limit
    return Outcome(
        Verdict.EVIDENCE if ok else Verdict.REFUTED,
        "dimensionless eq:motion simulated under piecewise-linear ramps, rescaled by L and L/V; "
        "largest pairwise endpoint distance over the shortest path",
        f"endpoints after {_fmt(duration)} s differ by at most {_fmt(study.largest_gap)} um, "
        f"{_fmt(relative)} of the path ({'within' if ok else 'above'} {_fmt(limit)})",
        details=details,
    )


@check("response_times")
def response_times(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Approximately the same endpoint for response times of 1, 10 and 50 ms."""
    return decide_response_times(_paper_model(), claim.data, claim.id)
