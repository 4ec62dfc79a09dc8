"""Checks of Section 4.2 and Appendix E (``robustness.toml``): the sphere's closed orbit and the
overshoot and undershoot of elongated swimmers under the same policy.

Each claim is decided by simulation with :mod:`kalman.simulation.simulate`, measured
with :mod:`kalman.checks.experiments.robustness`, and compared with thresholds from the
printed precision of the set-up (:class:`AppendixE`).  Every check is a thin wrapper around
a ``decide_*`` function taking the control system, so that the same decision can be run on
a deliberately wrong model (tests flip the sign of the flow).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.analysis.jeffery import jeffery_period
from kalman.checks.claim_data import data_value, data_values, fmt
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
from kalman.checks.printed import APPENDIX_E, read, read_given
from kalman.claims.registry import Claim, Outcome, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError
from kalman.latex.plain_text import sympy_value
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.faxen import E as E_symbol
from kalman.systems.faxen import r as r_symbol
from kalman.systems.faxen import shape_parameter
from kalman.systems.faxen import u as u_symbol
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = [
    "AppendixE",
    "appendix_e_reader",
    "appendix_e_setup",
    "decide_closed_orbit",
    "decide_overshoot_undershoot",
    "heading_offsets",
    "latter_portions",
    "printed_setup",
    "rounding_floor",
]


def _at_t_star(expr: sp.Expr, t_star: float) -> float:
    """A printed horizon end with ``t^{\\star}`` (the symbol named ``t_star``) at ``t_star``."""
    return float(expr.subs({s: t_star for s in expr.free_symbols if s.name == "t_star"}))


@dataclass(frozen=True)
class AppendixE:
    """The printed set-up of Appendix E and Section 4.2, read from the claim's formulas.

    Attributes
    ----------
    initial_state : (float, float, float)
        ``(x(0), y(0), theta(0))``.
    t_star : float
    horizons : tuple of str
        The printed horizons ``t\\in[0, T]``, in order (their texts name the settings).
    ends : tuple of sympy expressions
        Their right ends, exact, in ``t_star``.
    roundings : (float, float, float, float)
        Half a unit in the last printed digit of ``t*``, ``x(0)``, ``y(0)``, ``theta(0)``
        (0 for a number printed exactly, such as ``\\pi/4``).
    shapes : tuple of float
        The printed aspect ratios ``r = ...``, in order.
    """

    initial_state: tuple[float, float, float]
    t_star: float
    horizons: tuple[str, ...]
    ends: tuple[sp.Expr, ...]
    roundings: tuple[float, float, float, float]
    shapes: tuple[float, ...] = ()

    def horizon(self, text: str, t_star: float | None = None) -> float:
        """The end ``T`` of the printed horizon ``text``, at ``t_star`` (default: the printed one)."""
        end = self.ends[self.horizons.index(text)]
        return _at_t_star(end, self.t_star if t_star is None else t_star)

    def horizon_ends(self) -> dict[str, float]:
        """Every printed horizon's end ``T``, by its text."""
        return {text: self.horizon(text) for text in self.horizons}


def _half(step: float | None) -> float:
    return 0.0 if step is None else 0.5 * step


def appendix_e_setup(settings: PrintedSettings, claim_id: str = "") -> AppendixE:
    """The set-up a claim of Section 4.2 prints (its initial state, t*, horizons and shapes).

    Raises
    ------
    ClaimsError
        If the initial state, ``t*`` or a horizon is missing or printed twice, a
        horizon does not start at 0 or does not end after it, or a shape is not positive.
    """
    for key in ("initial state", "t*"):
        if len(settings.all(key)) != 1:
            raise ClaimsError(f"{claim_id}: needs one printed {key}, got {len(settings.all(key))}")
    horizons = settings.all("horizon")
    if not horizons:
        raise ClaimsError(f"{claim_id}: needs a printed time interval t\\in[0, ...]")
    state, t_star = settings["initial state"], settings["t*"]
    t_value = float(t_star.value)
    ends = []
    for h in horizons:
        start, end = h.value
        if start != 0:
            raise ClaimsError(
                f"{claim_id}: the horizon {h.text} must start at t = 0, where the printed "
                "initial state is given"
            )
        if not _at_t_star(sympy_value(end), t_value) > 0:
            raise ClaimsError(f"{claim_id}: the horizon {h.text} must end after t = 0")
        ends.append(sympy_value(end))
    shapes = tuple(float(s.value) for s in settings.all("shape"))
    if any(r <= 0 for r in shapes):
        raise ClaimsError(f"{claim_id}: an aspect ratio must be positive, got {shapes}")
    if t_value + math.pi <= 0:
        raise ClaimsError(f"{claim_id}: the first switch t* + pi must be after t = 0")
    return AppendixE(
        initial_state=state.floats(),
        t_star=t_value,
        horizons=tuple(h.text for h in horizons),
        ends=tuple(ends),
        roundings=(_half(t_star.steps()[0]),) + tuple(_half(s) for s in state.steps()),
        shapes=shapes,
    )


def printed_setup(printed: Sequence[str], claim_id: str = "") -> AppendixE:
    """:func:`appendix_e_setup` of formulas given in any order and number (each read by its form)."""
    return appendix_e_setup(read_given(claim_id, printed, APPENDIX_E), claim_id)


# ---------------------------------------------------------------------------
# Section 4.2 / Appendix E: the closed orbit of the sphere
# ---------------------------------------------------------------------------


def rounding_floor(
    system: ControlSystem,
    setup: AppendixE,
    interval: str,
    parameters: Mapping[str, float],
) -> float:
    """How far the endpoint moves when ``t*`` or one entry of ``z0`` moves by its printed rounding.

    Each of ``t*``, ``x(0)``, ``y(0)``, ``theta(0)`` moves by ``+-`` half a unit in its
    last printed digit (:attr:`AppendixE.roundings`; an exactly printed number does not
    move); the printed digits leave the endpoint this uncertain (planar distance,
    largest over the perturbations, the horizon re-evaluated with the perturbed
    ``t*``).  It is the scale of 'approximately closed' and of a miss that matters.
    """
    z0, t_star = setup.initial_state, setup.t_star
    base = trajectory_on_grid(
        system, switching_policy(t_star), z0, setup.horizon(interval), parameters, 2
    )
    shifts = [0.0]
    for k, rounding in enumerate(setup.roundings):
        if rounding == 0:
            continue
        for sign in (-1.0, 1.0):
            ts, start = t_star, list(z0)
            if k == 0:
                ts += sign * rounding
            else:
                start[k - 1] += sign * rounding
            run = trajectory_on_grid(
                system, switching_policy(ts), start, setup.horizon(interval, ts), parameters, 2
            )
            shifts.append(float(np.hypot(*(run.z[-1, :2] - base.z[-1, :2]))))
    return max(shifts)


def _one_shape(setup: AppendixE, claim_id: str) -> float:
    if len(setup.shapes) != 1:
        raise ClaimsError(f"{claim_id}: needs one printed shape r = ..., got {len(setup.shapes)}")
    return setup.shapes[0]


def decide_closed_orbit(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Closure and mirror symmetry of the printed shape over the printed horizons, against the rounding floor."""
    setup = printed_setup(printed, claim_id)
    z0, t_star = setup.initial_state, setup.t_star
    r = _one_shape(setup, claim_id)
    policy = switching_policy(t_star)
    parameters = shape_parameters(r)
    details: dict[str, object] = {"initial state": [fmt(v) for v in z0], "t_star": fmt(t_star)}
    details["printed rounding of t*, x(0), y(0), theta(0)"] = [fmt(v) for v in setup.roundings]
    cases = []
    for text, t_final in setup.horizon_ends().items():
        run = trajectory_on_grid(system, policy, z0, t_final, parameters)
        c, m = closure(run), mirror_symmetry(run)
        floor = rounding_floor(system, setup, text, parameters)
        cases.append(
            Case(
                text,
                "closed: |z(T) - z(0)| in the plane within the rounding floor",
                c.planar,
                floor,
                "<",
                part="closed",
            )
        )
        cases.append(
            Case(
                text,
                "mirror symmetric: mirror error within the rounding floor",
                m.planar,
                floor,
                "<",
                part="mirror symmetric",
            )
        )
        details[f"{text}: T"] = fmt(t_final)
        details[f"{text}: planar closure |z(T)-z(0)|, path length"] = [
            fmt(c.planar),
            fmt(c.path_length),
        ]
        details[f"{text}: endpoint shift under the printed rounding (the floor)"] = fmt(floor)
        details[f"{text}: theta(T) - theta(0) mod 2 pi"] = fmt(c.angle)
        details[f"{text}: theta(T) + theta(0) mod 2 pi"] = fmt(
            wrap_angle(run.component("theta")[-1] + run.component("theta")[0])
        )
        details[f"{text}: mirror error in the plane, in theta"] = [fmt(m.planar), fmt(m.angle)]
        details[f"{text}: mirror line x"] = fmt(m.mirror_line)
    closing = [c.setting for c in cases if c.holds and c.reading.startswith("closed")]
    open_ = [c for c in cases if not c.holds and c.reading.startswith("closed")]
    conclusion = "; ".join(
        [
            f"the orbit closes over {', '.join(closing)}"
            if closing
            else "the orbit closes over no printed horizon"
        ]
        + [
            f"over {c.setting} the ends are {fmt(c.value)} apart, "
            + (
                f"{fmt(c.value / c.threshold)} times the rounding floor"
                if c.threshold > 0
                else "and the printed numbers are exact (no rounding floor)"
            )
            for c in open_
        ]
    )
    return sweep_outcome(
        cases,
        f"simulate (DOP853, rtol = atol = 1e-12) r = {fmt(r)} on a time-symmetric grid; closure "
        "and the mirror map (x, y, theta)(t) -> (x(0) + x(T) - x, y, -theta)(T - t), each against "
        "the endpoint shift that half a unit in the last printed digit of t* and z(0) causes",
        details=details,
        conclusion=conclusion,
    )


def appendix_e_reader(claim: Claim, printed: tuple[str, ...]) -> AppendixE:
    """The reader of the Section 4.2 claims: every setting at its registered position.

    The initial state and ``t*`` are settings like the horizons and shapes: Section 4.2
    keeps them "fixed throughout" for its figures, but a statement printed with other
    values is a statement about the experiment at those values, and the check runs it there
    (the sphere it compares with is simulated at the same values).
    """
    return appendix_e_setup(read(claim, printed, APPENDIX_E), claim.id)


@check("nonmonotone_closed_orbit", reader=appendix_e_reader)
def nonmonotone_closed_orbit(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The sphere's trajectory under the Appendix E policy closes and is mirror symmetric."""
    appendix_e_reader(claim, printed)
    return decide_closed_orbit(swimmer_in_shear(), claim.data, printed, claim.id)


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


def heading_offsets(
    system: ControlSystem,
    setup: AppendixE,
    t_final: float,
    reference_r: float,
    other_r: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Sample times and ``|theta_other - theta_reference|`` in degrees (wrapped to ``[0, 180]``)."""
    policy = switching_policy(setup.t_star)
    z0 = setup.initial_state
    base = trajectory_on_grid(system, policy, z0, t_final, shape_parameters(reference_r))
    other = trajectory_on_grid(system, policy, z0, t_final, shape_parameters(other_r))
    offset = np.degrees(np.abs(wrap_angle(other.component("theta") - base.component("theta"))))
    return base.t, offset


def latter_portions(t: np.ndarray, t_star: float, t_final: float) -> dict[str, np.ndarray]:
    """The readings of 'the latter portion of the motion', as masks of the sample times."""
    return {
        "the last u = +1 arc": t >= t_star + 2 * math.pi,
        "the second half": t >= t_final / 2,
    }


def _orientation_details(
    system: ControlSystem,
    setup: AppendixE,
    t_final: float,
    reference_r: float,
    other_r: float,
    details: dict[str, object],
) -> None:
    """The paper's two side remarks on ``r = 1.7``: heading offset late on, ``y > 0`` early on.

    The offset is the same quantity ``overshoot-initial-rotation`` decides on
    (:func:`heading_offsets`, :func:`latter_portions`).
    """
    t, offset = heading_offsets(system, setup, t_final, reference_r, other_r)
    tag = f"r = {fmt(other_r)} vs r = {fmt(reference_r)}"
    for name, mask in latter_portions(t, setup.t_star, t_final).items():
        if mask.any():
            details[f"{tag}: |heading offset| over {name}, mean and max (deg)"] = [
                fmt(np.mean(offset[mask])),
                fmt(np.max(offset[mask])),
            ]
    policy = switching_policy(setup.t_star)
    early = t <= t_final / 2
    ys = [
        trajectory_on_grid(system, policy, setup.initial_state, t_final, shape_parameters(q))
        for q in (other_r, reference_r)
    ]
    details[f"{tag}: fraction of the first half with y > 0"] = [
        fmt(np.mean(run.component("y")[early] > 0)) for run in ys
    ]


def decide_overshoot_undershoot(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Signed along-path miss against the sphere's path at the two printed shapes, and the sweep."""
    setup = printed_setup(printed, claim_id)
    z0, t_star = setup.initial_state, setup.t_star
    if len(setup.shapes) != 2:
        raise ClaimsError(
            f"{claim_id}: needs two printed shapes (the overshooting one, then the "
            f"undershooting one), got {len(setup.shapes)}"
        )
    over, under = setup.shapes
    window = data_value(data, "window", claim_id)
    lo, hi, count = data_values(data, "sweep", claim_id)
    reference_r = data_value(data, "reference_ratio", claim_id)
    policy = switching_policy(t_star)
    grid = np.concatenate((np.linspace(lo, hi, int(count)), [reference_r, over, under]))
    ratios = np.unique(np.round(grid, 12))
    details: dict[str, object] = {}
    cases = []
    for text, t_final in setup.horizon_ends().items():
        reference = extended_reference(
            system, policy, z0, t_final, window, shape_parameters(reference_r)
        )
        sweep = shape_sweep(system, policy, z0, t_final, ratios, points=2)
        misses = miss_versus_shape(sweep, reference, t_final, window)
        value = np.array([m.miss for m in misses])
        at = {
            float(q): value[int(np.argmin(np.abs(ratios - q)))] for q in (reference_r, over, under)
        }
        floor = rounding_floor(system, setup, text, shape_parameters(reference_r))
        details[f"{text}: r"] = [fmt(q) for q in ratios]
        details[f"{text}: signed miss"] = [fmt(v) for v in value]
        details[f"{text}: reference path length"] = fmt(misses[0].reference_length)
        details[f"{text}: endpoint shift under the printed rounding (the floor)"] = fmt(floor)
        signs = np.sign(np.diff(value))
        details[f"{text}: changes of direction of the miss in r"] = int(
            np.sum(signs[1:] != signs[:-1])
        )
        cases.append(
            Case(
                text,
                f"overshoot at r = {fmt(over)}: miss above the floor",
                at[over],
                floor,
                part="overshoot",
            )
        )
        cases.append(
            Case(
                text,
                f"undershoot at r = {fmt(under)}: miss below minus the floor",
                at[under],
                -floor,
                "<",
                part="undershoot",
            )
        )
        if "t^{\\star}" in text:
            _orientation_details(system, setup, t_final, reference_r, under, details)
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
            + f" for r in [{fmt(lo)}, {fmt(hi)}]"
        ),
    )


@check("nonmonotone_overshoot_undershoot", reader=appendix_e_reader)
def nonmonotone_overshoot_undershoot(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Overshoot at r = 1.1 and undershoot at r = 1.7 of the sphere's endpoint."""
    appendix_e_reader(claim, printed)
    return decide_overshoot_undershoot(swimmer_in_shear(), claim.data, printed, claim.id)


# ---------------------------------------------------------------------------
