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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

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
from kalman.checks.experiments.response import Scales, ramped_switching, response_time_study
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
from kalman.checks.printed import APPENDIX_E, CLOUDS, RESPONSE, read, read_given
from kalman.claims.registry import Claim, Outcome, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError, ParameterError
from kalman.mintime.problem import shift_invariant
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.faxen import E as E_symbol
from kalman.systems.faxen import r as r_symbol
from kalman.systems.faxen import shape_parameter
from kalman.systems.faxen import u as u_symbol
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = [
    "FIXED_SET_UP",
    "AppendixE",
    "appendix_e_setup",
    "decide_closed_orbit",
    "decide_clouds",
    "decide_overshoot_undershoot",
    "decide_response_times",
    "heading_offsets",
    "latter_portions",
    "printed_setup",
    "rounding_floor",
]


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
        if not _at_t_star(sp.sympify(end), t_value) > 0:
            raise ClaimsError(f"{claim_id}: the horizon {h.text} must end after t = 0")
        ends.append(sp.sympify(end))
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


def _paper_model() -> ControlSystem:
    return swimmer_in_shear()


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
    details: dict[str, object] = {"initial state": [_fmt(v) for v in z0], "t_star": _fmt(t_star)}
    details["printed rounding of t*, x(0), y(0), theta(0)"] = [_fmt(v) for v in setup.roundings]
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
            f"over {c.setting} the ends are {_fmt(c.value)} apart, "
            + (
                f"{_fmt(c.value / c.threshold)} times the rounding floor"
                if c.threshold > 0
                else "and the printed numbers are exact (no rounding floor)"
            )
            for c in open_
        ]
    )
    return sweep_outcome(
        cases,
        f"simulate (DOP853, rtol = atol = 1e-12) r = {_fmt(r)} on a time-symmetric grid; closure "
        "and the mirror map (x, y, theta)(t) -> (x(0) + x(T) - x, y, -theta)(T - t), each against "
        "the endpoint shift that half a unit in the last printed digit of t* and z(0) causes",
        details=details,
        conclusion=conclusion,
    )


#: the settings Section 4.2 keeps "fixed throughout" (its words): the claims that compare other
#: shapes with the sphere's closed symmetric orbit presuppose them; nonmonotone-closed-orbit,
#: the claim that they give that orbit, reads them
FIXED_SET_UP = {
    key: "Section 4.2 keeps the Appendix E initial state and policy fixed throughout (they give "
    "the sphere's closed, symmetric target path this claim compares with); change them in "
    "nonmonotone-closed-orbit"
    for key in ("initial state", "t*")
}


def _appendix_e_reader(claim: Claim, printed: tuple[str, ...]) -> AppendixE:
    """The reader of the Section 4.2 claims: their settings at the registered positions."""
    fixed = {} if claim.check == "nonmonotone_closed_orbit" else FIXED_SET_UP
    return appendix_e_setup(read(claim, printed, APPENDIX_E, fixed), claim.id)


@check("nonmonotone_closed_orbit", reader=_appendix_e_reader)
def nonmonotone_closed_orbit(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The sphere's trajectory under the Appendix E policy closes and is mirror symmetric."""
    _appendix_e_reader(claim, printed)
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
    tag = f"r = {_fmt(other_r)} vs r = {_fmt(reference_r)}"
    for name, mask in latter_portions(t, setup.t_star, t_final).items():
        if mask.any():
            details[f"{tag}: |heading offset| over {name}, mean and max (deg)"] = [
                _fmt(np.mean(offset[mask])),
                _fmt(np.max(offset[mask])),
            ]
    policy = switching_policy(setup.t_star)
    early = t <= t_final / 2
    ys = [
        trajectory_on_grid(system, policy, setup.initial_state, t_final, shape_parameters(q))
        for q in (other_r, reference_r)
    ]
    details[f"{tag}: fraction of the first half with y > 0"] = [
        _fmt(np.mean(run.component("y")[early] > 0)) for run in ys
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
    window = _value(data, "window", claim_id)
    lo, hi, count = _values(data, "sweep", claim_id)
    reference_r = _value(data, "reference_ratio", claim_id)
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
        details[f"{text}: r"] = [_fmt(q) for q in ratios]
        details[f"{text}: signed miss"] = [_fmt(v) for v in value]
        details[f"{text}: reference path length"] = _fmt(misses[0].reference_length)
        details[f"{text}: endpoint shift under the printed rounding (the floor)"] = _fmt(floor)
        signs = np.sign(np.diff(value))
        details[f"{text}: changes of direction of the miss in r"] = int(
            np.sum(signs[1:] != signs[:-1])
        )
        cases.append(
            Case(
                text,
                f"overshoot at r = {_fmt(over)}: miss above the floor",
                at[over],
                floor,
                part="overshoot",
            )
        )
        cases.append(
            Case(
                text,
                f"undershoot at r = {_fmt(under)}: miss below minus the floor",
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
            + f" for r in [{_fmt(lo)}, {_fmt(hi)}]"
        ),
    )


@check("nonmonotone_overshoot_undershoot", reader=_appendix_e_reader)
def nonmonotone_overshoot_undershoot(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Overshoot at r = 1.1 and undershoot at r = 1.7 of the sphere's endpoint."""
    _appendix_e_reader(claim, printed)
    return decide_overshoot_undershoot(_paper_model(), claim.data, printed, claim.id)


# ---------------------------------------------------------------------------
# Figure 2 / Appendix C: controllability clouds
# ---------------------------------------------------------------------------

#: panel -> (reference control: "rest" or "shear", printed initial state, coordinates, shape)
_PANELS = {
    "a": ("rest", 0, ("x", "y"), "covered"),
    "b": ("rest", 0, ("x", "y", "theta"), "thin"),
    "d": ("rest", 1, ("x", "y"), "thin"),
    "e": ("rest", 2, ("x", "y"), "thin"),
    "f": ("shear", 0, ("x", "y", "theta"), "covered"),
}


@dataclass(frozen=True)
class CloudSetup:
    """The settings Section 3 and Appendix C print for the clouds of fig:controllability.

    Attributes
    ----------
    amplitude : float
        The factor of the perturbation (``1/30``).
    frequencies : (float, float)
        The multipliers of ``omega_1 t`` and ``omega_2 t`` (``10``, ``100``).
    starts : tuple of (float, float, float)
        The printed initial states: panels (a), (b), (c), (f); panel (d); panel (e).
    shear : float
        The reference control of panels (c) and (f) (``ubar = 20``).
    """

    amplitude: float
    frequencies: tuple[float, float]
    starts: tuple[tuple[float, float, float], ...]
    shear: float


def _sine_term(term: sp.Expr, amplitude_of: sp.Symbol, frequency_of: sp.Symbol, t: sp.Symbol):
    """``(a, f)`` of a term ``a * amplitude_of * sin(f * frequency_of * t + phase)``, or ``None``."""
    factor = sp.simplify(term / amplitude_of)
    sines = factor.atoms(sp.sin)
    if len(sines) != 1 or factor.free_symbols - sines.pop().free_symbols:
        return None
    (sine,) = factor.atoms(sp.sin)
    a = sp.simplify(factor / sine)
    argument = sp.expand(sine.args[0])
    f = sp.simplify(argument.coeff(frequency_of) / t)
    if not (a.is_number and f.is_number and a.is_real and f.is_real):
        return None
    return a, f


def appendix_c_control(law: sp.Expr, claim_id: str = "") -> tuple[float, tuple[float, float]]:
    """The amplitude and the two frequency multipliers of a printed Appendix C control.

    The printed ``ubar + a (u_1 sin(f_1 omega_1 t + phi_1) + u_2 sin(f_2 omega_2 t + phi_2))``
    must have that form (any arrangement), one amplitude ``a > 0`` for both sines, and
    positive ``f_1``, ``f_2``.

    Raises
    ------
    ClaimsError
        If the formula has another form.
    """
    symbols = {s.name: s for s in law.free_symbols}
    need = ("u_bar", "u_1", "u_2", "omega_1", "omega_2", "phi_1", "phi_2", "t")
    if set(symbols) != set(need):
        missing = sorted(set(need) - set(symbols))
        raise ClaimsError(
            f"{claim_id}: the printed control must be ubar + a (u_1 sin(f_1 omega_1 t + phi_1) "
            f"+ u_2 sin(f_2 omega_2 t + phi_2)); it lacks {', '.join(missing) or 'nothing'} "
            f"and has {', '.join(sorted(set(symbols) - set(need))) or 'nothing'} besides"
        )
    expanded = sp.expand(law)
    if sp.simplify(expanded.coeff(symbols["u_bar"]) - 1) != 0:
        raise ClaimsError(f"{claim_id}: the printed control must be ubar plus the perturbation")
    rest = sp.expand(expanded - symbols["u_bar"])
    found = []
    for k in (1, 2):
        part = sum(
            (term for term in sp.Add.make_args(rest) if symbols[f"u_{k}"] in term.free_symbols),
            sp.Integer(0),
        )
        read = _sine_term(part, symbols[f"u_{k}"], symbols[f"omega_{k}"], symbols["t"])
        phase = (
            None
            if read is None
            else sp.expand(
                sp.expand(part / symbols[f"u_{k}"] / read[0]).atoms(sp.sin).pop().args[0]
                - read[1] * symbols[f"omega_{k}"] * symbols["t"]
            )
        )
        if read is None or phase != symbols[f"phi_{k}"]:
            raise ClaimsError(
                f"{claim_id}: the term in u_{k} must be a u_{k} sin(f omega_{k} t + phi_{k})"
            )
        found.append(read)
        rest = sp.expand(rest - part)
    if rest != 0:
        raise ClaimsError(f"{claim_id}: the printed control has the extra terms {sp.sstr(rest)}")
    (a1, f1), (a2, f2) = found
    if sp.simplify(a1 - a2) != 0 or not a1 > 0 or not (f1 > 0 and f2 > 0):
        raise ClaimsError(
            f"{claim_id}: the two sines need one positive amplitude and positive frequency "
            f"multipliers, got {sp.sstr(a1)}, {sp.sstr(a2)} and {sp.sstr(f1)}, {sp.sstr(f2)}"
        )
    return float(a1), (float(f1), float(f2))


def cloud_setup(settings: PrintedSettings, claim_id: str = "") -> CloudSetup:
    """The clouds' set-up from their printed settings (the control, three starts, the shear)."""
    controls, starts = settings.all("control"), settings.all("initial state")
    shears = settings.all("reference shear")
    if len(controls) != 1 or len(starts) != 3 or len(shears) != 1:
        raise ClaimsError(
            f"{claim_id}: needs the printed control, the three initial states of panels "
            "(a, b, c, f), (d), (e) and the reference shear"
        )
    amplitude, frequencies = appendix_c_control(sp.sympify(controls[0].value), claim_id)
    return CloudSetup(
        amplitude=amplitude,
        frequencies=frequencies,
        starts=tuple(s.floats() for s in starts),
        shear=float(shears[0].value),
    )


def _clouds_reader(claim: Claim, printed: tuple[str, ...]) -> CloudSetup:
    return cloud_setup(read(claim, printed, CLOUDS), claim.id)


def angle_states(system: ControlSystem) -> frozenset[str]:
    """The states that are angles of the model: its field is ``2 pi``-periodic in them."""
    field = sp.ImmutableMatrix(system.field)
    return frozenset(s.name for s in system.states if shift_invariant(field, s, 2 * sp.pi))


def unit_free_ratio(cloud, names: Sequence[str], angles: frozenset[str]) -> float:
    """Smallest over largest principal spread with lengths and angles each on their own scale.

    The lengths among ``names`` are divided by their common RMS spread and the angles by
    theirs, so the ratio is the same in any unit of length and of angle (a ratio of the
    raw spreads mixes metres and radians when both are present); with coordinates of one
    kind only it is the ratio of the raw spreads.
    """
    points = cloud.deviations[:, cloud.columns(names)]
    centred = points - points.mean(axis=0)
    groups = [[i for i, n in enumerate(names) if (n in angles) == kind] for kind in (False, True)]
    for group in groups:
        if group:
            scale = math.sqrt(float(np.mean(centred[:, group] ** 2)))
            if scale > 0:
                centred[:, group] /= scale
    singular = np.linalg.svd(centred, compute_uv=False)
    full = np.zeros(len(names))
    full[: singular.size] = singular
    return float(full[-1] / full[0]) if full[0] > 0 else 0.0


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


def decide_clouds(
    system: ControlSystem,
    data: Mapping[str, object],
    printed: Sequence[str],
    claim_id: str = "",
) -> Outcome:
    """Decide the statements (a)-(f) of ``fig:controllability`` at every declared horizon.

    Each panel's statement is a part of the claim (its two readings, the amplitude
    exponent and the shape of the cloud, are alternatives); the shape is measured
    with lengths and angles each on their own scale (:func:`unit_free_ratio`), so no
    threshold depends on the units.
    """
    setup = cloud_setup(read_given(claim_id, printed, CLOUDS), claim_id)
    r = _value(data, "aspect_ratio", claim_id)
    horizons = _values(data, "t_finals", claim_id)
    count = int(_value(data, "count", claim_id))
    seed = int(_value(data, "seed", claim_id))
    amplitude = setup.amplitude
    factor = _value(data, "amplitude_factor", claim_id)
    exponent_limit = _value(data, "exponent", claim_id)
    references = {"rest": _value(data, "ubar_rest", claim_id), "shear": setup.shear}
    parameters = shape_parameters(r)
    angles = angle_states(system)
    t_max = max(horizons)
    points = int(_value(data, "samples_per_unit_time", claim_id) * t_max) + 1
    clouds = {}
    for key_u, start, _, _ in _PANELS.values():
        key = (key_u, start)
        if key in clouds:
            continue
        ubar, z0 = references[key_u], setup.starts[start]
        common = dict(
            t_final=t_max, count=count, seed=seed, frequencies=setup.frequencies, points=points
        )
        clouds[key] = (ubar,) + tuple(
            controllability_cloud(system, z0, ubar, parameters, amplitude=a, **common)
            for a in (amplitude, amplitude / factor)
        )
    details: dict[str, object] = {}
    cases = []
    for t_final in horizons:
        tag = f"T = {_fmt(t_final)}"
        for panel, (key_u, start, names, expected) in _PANELS.items():
            ubar, full, small = clouds[(key_u, start)]
            full, small = _until(full, t_final), _until(small, t_final)
            spread, spread_small = principal_spread(full, names), principal_spread(small, names)
            exponents = amplitude_exponent(spread, spread_small, factor)
            shape = unit_free_ratio(full, names, angles)
            reach = kalman_range(
                system, ubar, full.reference[-1], parameters, names=names, t=t_final
            )
            setting = f"{tag}, ({panel}) {'/'.join(names)}"
            sense = ">" if expected == "thin" else "<"
            part = f"({panel}) {expected} in {'/'.join(names)}"
            cases.append(
                Case(
                    setting,
                    f"{expected}: thin-axis amplitude exponent {sense} {_fmt(exponent_limit)}",
                    float(exponents[-1]),
                    exponent_limit,
                    sense,
                    part=part,
                )
            )
            cases.append(
                Case(
                    setting,
                    f"{expected}: smallest/largest spread (lengths and angles each on their own "
                    f"scale) {'<' if expected == 'thin' else '>'} the amplitude",
                    shape,
                    amplitude,
                    "<" if expected == "thin" else ">",
                    part=part,
                )
            )
            prefix = (
                f"{tag} ({panel}) ubar={_fmt(ubar)}, theta0={_fmt(full.reference[0, 2])}, "
                f"{'/'.join(names)}"
            )
            details[f"{prefix}: principal std devs"] = [_fmt(v) for v in spread.deviations]
            details[f"{prefix}: amplitude exponents"] = [f"{v:.3f}" for v in exponents]
            details[f"{prefix}: smallest/largest spread, raw and unit-free"] = [
                _fmt(spread.ratio),
                _fmt(shape),
            ]
            details[f"{prefix}: Kalman rank at T"] = f"{reach.rank} of {len(names)}"
            details[f"{prefix}: angle(thin axis, Kalman range) deg"] = (
                f"{math.degrees(subspace_angle(spread.thin_axis, reach.basis)):.3f}"
            )
        for panel, key in (("c", ("shear", 0)), ("a inset", ("rest", 0))):
            full = _until(clouds[key][1], t_final)
            relative = full.largest_deviation() / full.path_length()
            cases.append(
                Case(
                    f"{tag}, ({panel})",
                    "close to the reference: max |z - zbar| / path length < the amplitude",
                    relative,
                    amplitude,
                    "<",
                    part=f"({panel}) close to the reference",
                )
            )
    delta_rest = kalman_determinant(linearise(system, _value(data, "ubar_rest", claim_id)))
    details["Kalman determinant at ubar_rest (exact)"] = sp.sstr(delta_rest)
    details["printed control: amplitude, frequency multipliers"] = [
        _fmt(amplitude),
        [_fmt(f) for f in setup.frequencies],
    ]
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


@check("controllability_clouds", reader=_clouds_reader)
def controllability_clouds(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The caption of ``fig:controllability``, panel by panel."""
    _clouds_reader(claim, printed)
    return decide_clouds(_paper_model(), claim.data, printed, claim.id)


# ---------------------------------------------------------------------------
# Appendix A: flow response times
# ---------------------------------------------------------------------------


def _protocols(
    data: Mapping[str, object], claim_id: str, bound: float
) -> list[tuple[str, tuple, tuple, float]]:
    """The declared switching protocols: ``switch times; levels (in units of the bound); angle``."""
    if "protocols" not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks 'protocols'")
    protocols = []
    for text in data["protocols"]:
        parts = str(text).split(";")
        if len(parts) != 3:
            raise ClaimsError(f"{claim_id}: protocol {text!r} needs 'switch times; levels; angle'")
        times, levels = (_values({"p": p}, "p", claim_id) for p in parts[:2])
        levels = tuple(level * bound for level in levels)
        protocols.append((str(text), times, levels, _value({"p": parts[2]}, "p", claim_id)))
    return protocols


@dataclass(frozen=True)
class ResponseSetup:
    """The settings Appendix A prints: shape, length and speed scales, shear bound, response times."""

    aspect_ratio: float
    body_length: float
    speed: float
    shear_bound: float
    ramps: tuple[float, ...]


def response_setup(settings: PrintedSettings, claim_id: str = "") -> ResponseSetup:
    """The printed Appendix A set-up (micrometres, seconds); every value must be positive."""
    ramps = tuple(float(s.value) / 1000 for s in settings.all("response time"))  # ms -> s
    values = {
        key: float(settings[key].value) for key in ("shape", "body length", "speed", "shear bound")
    }
    bad = [k for k, v in values.items() if not v > 0] + (
        ["response time"] if min(ramps) <= 0 else []
    )
    if bad:
        raise ClaimsError(f"{claim_id}: the printed {', '.join(bad)} must be positive")
    return ResponseSetup(
        values["shape"], values["body length"], values["speed"], values["shear bound"], ramps
    )


def _response_reader(claim: Claim, printed: tuple[str, ...]) -> ResponseSetup:
    setup = response_setup(read(claim, printed, RESPONSE), claim.id)
    for _, times, levels, _ in _protocols(claim.data, claim.id, setup.shear_bound):
        for ramp in setup.ramps:
            try:
                ramped_switching(times, levels, ramp)
            except ParameterError as exc:
                raise ClaimsError(
                    f"{claim.id}: a response time of {1000 * ramp:g} ms does not fit the "
                    f"declared protocols ({str(exc).splitlines()[0]})"
                ) from None
    return setup


def decide_response_times(
    system: ControlSystem,
    data: Mapping[str, object],
    printed: Sequence[str],
    claim_id: str = "",
) -> Outcome:
    """Endpoint gaps between the response times, for every declared protocol, on two scales."""
    setup = response_setup(read_given(claim_id, printed, RESPONSE), claim_id)
    scales = Scales(setup.body_length, setup.speed)
    ramps = setup.ramps
    duration = _value(data, "duration", claim_id)
    parameters = shape_parameters(setup.aspect_ratio)
    max_shear = setup.shear_bound
    cases, details = [], {"ramps (s)": [_fmt(v) for v in ramps]}
    for k, (text, switch_times, levels, angle) in enumerate(
        _protocols(data, claim_id, max_shear), 1
    ):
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


@check("response_times", reader=_response_reader)
def response_times(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Approximately the same endpoint for response times of 1, 10 and 50 ms."""
    _response_reader(claim, printed)
    return decide_response_times(_paper_model(), claim.data, printed, claim.id)
