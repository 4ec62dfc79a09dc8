"""Checks of the paper's numerical claims on robustness and controllability (``robustness.toml``).

Each claim is decided by simulation with :mod:`kalman.simulation.simulate`, measured
with :mod:`kalman.checks.experiments.robustness`, :mod:`kalman.checks.experiments.clouds` or :mod:`kalman.checks.experiments.response`,
and compared with decision thresholds stated in the claim's ``[claim.data]``
and ``assumptions``.  A simulation is evidence, not proof: a claim that meets
its thresholds gets ``evidence``, one that fails them ``refuted``.

Every check is a thin wrapper around a ``decide_*`` function taking the
control system, so that the same decision can be run on a deliberately wrong
model (tests flip the sign of the flow).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp

from kalman.analysis.controllability import kalman_determinant
from kalman.analysis.jeffery import jeffery_period
from kalman.analysis.linearise import linearise
from kalman.checks.experiments.clouds import (
    amplitude_exponent,
    controllability_cloud,
    kalman_range,
    principal_spread,
    subspace_angle,
)
from kalman.checks.experiments.clouds_setup import APPENDIX_C_FREQUENCIES
from kalman.checks.experiments.response import Scales, response_time_study
from kalman.checks.experiments.robustness import (
    closure,
    extended_reference,
    mirror_symmetry,
    miss_versus_shape,
    shape_sweep,
    switching_policy,
    trajectory_on_grid,
    wrap_angle,
)
from kalman.checks.policy import Case, sweep_outcome
from kalman.claims.registry import Claim, Outcome, check
from kalman.errors import ClaimsError, InputError
from kalman.latex.plain_text import read_formula, read_number
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.faxen import E as E_symbol
from kalman.systems.faxen import r as r_symbol
from kalman.systems.faxen import shape_parameter
from kalman.systems.faxen import u as u_symbol
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = [
    "decide_closed_orbit",
    "decide_clouds",
    "decide_overshoot_undershoot",
    "decide_response_times",
    "printed_horizons",
    "printed_initial_state",
    "printed_interval_end",
    "printed_t_star",
]

_NUMBER = r"[-+]?\d+(?:\.\d+)?"


def _fmt(value: float) -> str:
    """A float with 6 significant digits (deterministic report text)."""
    return f"{float(value):.6g}"


def _value(data: Mapping[str, object], key: str, claim_id: str = "") -> float:
    """A number of ``[claim.data]`` (a formula of numbers, e.g. ``"1/30"`` or ``"pi/6"``)."""
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    try:
        value = float(read_number(str(data[key]), key, rational=True, error=ClaimsError))
    except ClaimsError:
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
        value = read_formula(body, "interval", symbols={"t_star": sp.Float(t_star)})
        return float(value)
    except (InputError, TypeError, ValueError):
        raise ClaimsError(f"interval: cannot evaluate {text!r}") from None


def _paper_model() -> ControlSystem:
    return swimmer_in_shear()


# ---------------------------------------------------------------------------
# Section 4.2 / Appendix E: the closed orbit of the sphere
# ---------------------------------------------------------------------------


def printed_horizons(printed: Sequence[str], t_star: float, claim_id: str) -> dict[str, float]:
    """The printed horizons ``t\\in[0, ...]`` (the declared range of ``T``), by their text."""
    texts = [p for p in printed if p.replace(" ", "").startswith(r"t\in[0,")]
    if not texts:
        raise ClaimsError(f"{claim_id}: needs a printed time interval t\\in[0, ...]")
    return {t: printed_interval_end(t, t_star) for t in texts}


def rounding_floor(
    system: ControlSystem,
    z0: Sequence[float],
    t_star: float,
    interval: str,
    rounding: float,
    parameters: Mapping[str, float],
) -> float:
    """How far the endpoint moves when ``t*`` or one entry of ``z0`` moves by ``+-rounding``.

    The printed digits leave the endpoint this uncertain (planar distance, largest
    over the eight perturbations, the horizon re-evaluated with the perturbed ``t*``);
    it is the scale of 'approximately closed' and of a miss that matters.
    """
    base = trajectory_on_grid(
        system, switching_policy(t_star), z0, printed_interval_end(interval, t_star), parameters, 2
    )
    shifts = []
    for k in range(4):
        for sign in (-1.0, 1.0):
            ts, start = t_star, list(z0)
            if k == 0:
                ts += sign * rounding
            else:
                start[k - 1] += sign * rounding
            run = trajectory_on_grid(
                system,
                switching_policy(ts),
                start,
                printed_interval_end(interval, ts),
                parameters,
                2,
            )
            shifts.append(float(np.hypot(*(run.z[-1, :2] - base.z[-1, :2]))))
    return max(shifts)


def decide_closed_orbit(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Closure and mirror symmetry of the sphere over both printed horizons, against the rounding floor."""
    z0 = printed_initial_state(printed, claim_id)
    t_star = printed_t_star(printed, claim_id)
    r = _value(data, "aspect_ratio", claim_id)
    rounding = _value(data, "printed_rounding", claim_id)
    policy = switching_policy(t_star)
    parameters = shape_parameters(r)
    details: dict[str, object] = {"initial state": [_fmt(v) for v in z0], "t_star": _fmt(t_star)}
    cases = []
    for text, t_final in printed_horizons(printed, t_star, claim_id).items():
        run = trajectory_on_grid(system, policy, z0, t_final, parameters)
        c, m = closure(run), mirror_symmetry(run)
        floor = rounding_floor(system, z0, t_star, text, rounding, parameters)
        cases.append(
            Case(
                text,
                "closed: |z(T) - z(0)| in the plane within the rounding floor",
                c.planar,
                floor,
                "<",
            )
        )
        cases.append(
            Case(
                text,
                "mirror symmetric: mirror error within the rounding floor",
                m.planar,
                floor,
                "<",
            )
        )
        details[f"{text}: T"] = _fmt(t_final)
        details[f"{text}: planar closure |z(T)-z(0)|, path length"] = [
            _fmt(c.planar),
            _fmt(c.path_length),
        ]
        details[f"{text}: endpoint shift under the printed rounding (the floor)"] = _fmt(floor)
        details[f"{text}: theta(T) - theta(0) mod 2 pi"] = _fmt(c.angle)
        details[f"{text}: theta(T) + theta(0) mod 2 pi"] = _fmt(
            wrap_angle(run.component("theta")[-1] + run.component("theta")[0])
        )
        details[f"{text}: mirror error in the plane, in theta"] = [_fmt(m.planar), _fmt(m.angle)]
        details[f"{text}: mirror line x"] = _fmt(m.mirror_line)
    closing = [c.setting for c in cases if c.holds and c.reading.startswith("closed")]
    open_ = [c for c in cases if not c.holds and c.reading.startswith("closed")]
    conclusion = "; ".join(
        [
            f"the orbit closes over {', '.join(closing)}"
            if closing
            else "the orbit closes over no printed horizon"
        ]
        + [
            f"over {c.setting} the ends are {_fmt(c.value)} apart, {_fmt(c.value / c.threshold)} times the rounding floor"
            for c in open_
        ]
    )
    return sweep_outcome(
        cases,
        "simulate (DOP853, rtol = atol = 1e-12) on a time-symmetric grid; closure and the mirror "
        "map (x, y, theta)(t) -> (x(0) + x(T) - x, y, -theta)(T - t), each against the endpoint "
        "shift that half a unit in the last printed digit of t* and z(0) causes",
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
    rounding = _value(data, "printed_rounding", claim_id)
    window = _value(data, "window", claim_id)
    lo, hi, count = _values(data, "sweep", claim_id)
    reference_r = _value(data, "reference_ratio", claim_id)
    policy = switching_policy(t_star)
    grid = np.concatenate((np.linspace(lo, hi, int(count)), [reference_r, over, under]))
    ratios = np.unique(np.round(grid, 12))
    details: dict[str, object] = {}
    cases = []
    for text, t_final in printed_horizons(printed, t_star, claim_id).items():
        reference = extended_reference(
            system, policy, z0, t_final, window, shape_parameters(reference_r)
        )
        sweep = shape_sweep(system, policy, z0, t_final, ratios, points=2)
        misses = miss_versus_shape(sweep, reference, t_final, window)
        value = np.array([m.miss for m in misses])
        at = {
            float(q): value[int(np.argmin(np.abs(ratios - q)))] for q in (reference_r, over, under)
        }
        floor = rounding_floor(system, z0, t_star, text, rounding, shape_parameters(reference_r))
        details[f"{text}: r"] = [_fmt(q) for q in ratios]
        details[f"{text}: signed miss"] = [_fmt(v) for v in value]
        details[f"{text}: reference path length"] = _fmt(misses[0].reference_length)
        details[f"{text}: endpoint shift under the printed rounding (the floor)"] = _fmt(floor)
        signs = np.sign(np.diff(value))
        details[f"{text}: changes of direction of the miss in r"] = int(
            np.sum(signs[1:] != signs[:-1])
        )
        cases.append(
            Case(text, f"overshoot at r = {_fmt(over)}: miss above the floor", at[over], floor)
        )
        cases.append(
            Case(
                text,
                f"undershoot at r = {_fmt(under)}: miss below minus the floor",
                at[under],
                -floor,
                "<",
            )
        )
        if "t^{\\star}" in text:
            _orientation_details(system, policy, z0, t_final, t_star, reference_r, under, details)
    slope, positive = _jeffery_slope(system)
    details["Jeffery period T(r)"] = sp.sstr(_jeffery_period(system))
    details["dT/dr"] = sp.sstr(slope)
    details["dT/dr > 0 for r > 1 (exact)"] = "yes" if positive else "undecided"
    return sweep_outcome(
        cases,
        "simulate each shape; arclength position of the closest point of the sphere's path "
        "(extended past T by the same policy, searched within |t - T| <= window) minus that of "
        "the sphere's endpoint, against the endpoint shift the printed rounding causes",
        details=details,
        conclusion=(
            ("the Jeffery period is monotone in r (exact); " if positive else "")
            + "the miss changes direction "
            + ", ".join(
                f"{v} time(s) over {k.split(': ')[0]}"
                for k, v in details.items()
                if k.endswith("changes of direction of the miss in r")
            )
            + f" for r in [{_fmt(lo)}, {_fmt(hi)}]"
        ),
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


def _until(cloud, t: float):
    """The same cloud cut at the sample time ``t`` (the clouds of horizon ``t``)."""
    k = int(np.argmin(np.abs(cloud.t - t)))
    if not math.isclose(cloud.t[k], t, rel_tol=0, abs_tol=1e-12):
        raise ClaimsError(f"clouds: t = {t:g} is not a sample time of the cloud")
    return dataclasses.replace(
        cloud,
        t=cloud.t[: k + 1],
        reference=cloud.reference[: k + 1],
        perturbed=cloud.perturbed[:, : k + 1],
    )


def decide_clouds(system: ControlSystem, data: Mapping[str, object], claim_id: str = "") -> Outcome:
    """Decide the statements (a)-(f) of ``fig:controllability`` at every declared horizon."""
    r = _value(data, "aspect_ratio", claim_id)
    horizons = _values(data, "t_finals", claim_id)
    count = int(_value(data, "count", claim_id))
    seed = int(_value(data, "seed", claim_id))
    amplitude = _value(data, "amplitude", claim_id)
    factor = _value(data, "amplitude_factor", claim_id)
    exponent_limit = _value(data, "exponent", claim_id)
    parameters = shape_parameters(r)
    t_max = max(horizons)
    points = int(_value(data, "samples_per_unit_time", claim_id) * t_max) + 1
    clouds = {}
    for key_u, key_theta, _, _ in _PANELS.values():
        key = (key_u, key_theta)
        if key in clouds:
            continue
        ubar, theta0 = _value(data, key_u, claim_id), _value(data, key_theta, claim_id)
        common = dict(
            t_final=t_max, count=count, seed=seed, frequencies=APPENDIX_C_FREQUENCIES, points=points
        )
        clouds[key] = (ubar,) + tuple(
            controllability_cloud(
                system, (0.0, 0.0, theta0), ubar, parameters, amplitude=a, **common
            )
            for a in (amplitude, amplitude / factor)
        )
    details: dict[str, object] = {}
    cases = []
    for t_final in horizons:
        tag = f"T = {_fmt(t_final)}"
        for panel, (key_u, key_theta, names, expected) in _PANELS.items():
            ubar, full, small = clouds[(key_u, key_theta)]
            full, small = _until(full, t_final), _until(small, t_final)
            spread, spread_small = principal_spread(full, names), principal_spread(small, names)
            exponents = amplitude_exponent(spread, spread_small, factor)
            reach = kalman_range(
                system, ubar, full.reference[-1], parameters, names=names, t=t_final
            )
            setting = f"{tag}, ({panel}) {'/'.join(names)}"
            sense = ">" if expected == "thin" else "<"
            cases.append(
                Case(
                    setting,
                    f"{expected}: thin-axis amplitude exponent {sense} {_fmt(exponent_limit)}",
                    float(exponents[-1]),
                    exponent_limit,
                    sense,
                )
            )
            cases.append(
                Case(
                    setting,
                    f"{expected}: smallest/largest spread {'<' if expected == 'thin' else '>'} the amplitude",
                    spread.ratio,
                    amplitude,
                    "<" if expected == "thin" else ">",
                )
            )
            prefix = f"{tag} ({panel}) ubar={_fmt(ubar)}, theta0={_fmt(full.reference[0, 2])}, {'/'.join(names)}"
            details[f"{prefix}: principal std devs"] = [_fmt(v) for v in spread.deviations]
            details[f"{prefix}: amplitude exponents"] = [f"{v:.3f}" for v in exponents]
            details[f"{prefix}: Kalman rank at T"] = f"{reach.rank} of {len(names)}"
            details[f"{prefix}: angle(thin axis, Kalman range) deg"] = (
                f"{math.degrees(subspace_angle(spread.thin_axis, reach.basis)):.3f}"
            )
        for panel, key in (("c", ("ubar_shear", "theta_f")), ("a inset", ("ubar_rest", "theta_a"))):
            full = _until(clouds[key][1], t_final)
            relative = full.largest_deviation() / full.path_length()
            cases.append(
                Case(
                    f"{tag}, ({panel})",
                    "close to the reference: max |z - zbar| / path length < the amplitude",
                    relative,
                    amplitude,
                    "<",
                )
            )
    delta_rest = kalman_determinant(linearise(system, _value(data, "ubar_rest", claim_id)))
    details["Kalman determinant at ubar_rest (exact)"] = sp.sstr(delta_rest)
    return sweep_outcome(
        cases,
        f"{count} seeded Appendix C controls per panel, r = {_fmt(r)}, clouds cut at each declared "
        "T; principal std devs of z(T) - zbar(T), their scaling under amplitude / "
        f"{_fmt(factor)}, and the Kalman range at zbar(T)",
        details=details,
        conclusion="; ".join(
            f"{c.setting}: {c.reading.split(': ', 1)[1]} fails ({_fmt(c.value)})"
            for c in cases
            if not c.holds
        ),
    )


@check("controllability_clouds")
def controllability_clouds(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The caption of ``fig:controllability``, panel by panel."""
    return decide_clouds(_paper_model(), claim.data, claim.id)


# ---------------------------------------------------------------------------
# Appendix A: flow response times
# ---------------------------------------------------------------------------


def _protocols(data: Mapping[str, object], claim_id: str) -> list[tuple[str, tuple, tuple, float]]:
    """The declared switching protocols: ``switch times; levels; initial angle`` each."""
    if "protocols" not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks 'protocols'")
    protocols = []
    for text in data["protocols"]:
        parts = str(text).split(";")
        if len(parts) != 3:
            raise ClaimsError(f"{claim_id}: protocol {text!r} needs 'switch times; levels; angle'")
        times, levels = (_values({"p": p}, "p", claim_id) for p in parts[:2])
        protocols.append((str(text), times, levels, _value({"p": parts[2]}, "p", claim_id)))
    return protocols


def decide_response_times(
    system: ControlSystem, data: Mapping[str, object], claim_id: str = ""
) -> Outcome:
    """Endpoint gaps between the response times, for every declared protocol, on two scales."""
    scales = Scales(_value(data, "body_length", claim_id), _value(data, "speed", claim_id))
    ramps = _values(data, "ramps", claim_id)
    duration = _value(data, "duration", claim_id)
    parameters = shape_parameters(_value(data, "aspect_ratio", claim_id))
    max_shear = _value(data, "max_shear", claim_id)
    cases, details = [], {"ramps (s)": [_fmt(v) for v in ramps]}
    for k, (text, switch_times, levels, angle) in enumerate(_protocols(data, claim_id), 1):
        args = (system, switch_times, levels, ramps, (0.0, 0.0, angle), duration)
        study = response_time_study(*args, scales, parameters, max_shear=max_shear)
        half = response_time_study(
            *args, Scales(scales.length / 2, scales.speed), parameters, max_shear=max_shear
        )
        free = scales.speed * duration * np.array([math.cos(angle), math.sin(angle)])
        deflection = float(min(np.hypot(*(p - free)) for p in study.endpoints))
        tag = f"protocol {k}"
        details[f"{tag}: switch times (s); levels (1/s); initial angle"] = text
        details[f"{tag}: endpoints (um)"] = [[_fmt(c) for c in p] for p in study.endpoints]
        details[f"{tag}: largest endpoint gap (um)"] = _fmt(study.largest_gap)
        details[f"{tag}: smallest distance from the no-flow endpoint (um)"] = _fmt(deflection)
        details[f"{tag}: largest endpoint shift with L = body length / 2 (um)"] = _fmt(
            float(np.max(np.abs(half.endpoints - study.endpoints)))
        )
        cases.append(
            Case(tag, "gap below the flow's own deflection", study.largest_gap, deflection, "<")
        )
        cases.append(Case(tag, "gap below one body length", study.largest_gap, scales.length, "<"))
    details["time unit L/V (s)"] = _fmt(scales.time)
    details["dimensionless shear bound"] = _fmt(max_shear * scales.time)
    gaps = [c.value for c in cases[::2]]
    ratios = [c.value / c.threshold for c in cases[::2]]
    return sweep_outcome(
        cases,
        "dimensionless eq:motion simulated under piecewise-linear ramps, rescaled by L and L/V; "
        "largest pairwise endpoint distance between the response times",
        details=details,
        conclusion=(
            f"over the declared protocols the endpoints after {_fmt(duration)} s differ by "
            f"{_fmt(min(gaps))} to {_fmt(max(gaps))} um, {_fmt(min(ratios))} to "
            f"{_fmt(max(ratios))} of the deflection the flow itself causes"
        ),
    )


@check("response_times")
def response_times(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Approximately the same endpoint for response times of 1, 10 and 50 ms."""
    return decide_response_times(_paper_model(), claim.data, claim.id)
