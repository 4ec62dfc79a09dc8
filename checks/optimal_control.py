"""Checks of the Figure 3 claims on the minimum-time problem (``optimal_control.toml``).

Each check recomputes the certified optima with :mod:`kalman.mintime` (through
the data functions of the figures, cached within a process) and decides the
claim by the rule stated in its ``[claim.data]`` and assumptions.  Verdicts
are ``evidence`` (numerical, not a proof) or ``refuted``.
"""

from __future__ import annotations

import math

import numpy as np

from kalman.checks.figures import care_needed
from kalman.checks.optima import (
    arc_sequence,
    claim_list,
    claim_number,
    family_search,
    number_text,
    refused,
    time_text,
)
from kalman.checks.policy import Case, approximately, sweep_outcome
from kalman.checks.printed import FIGURE3, read, read_given
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError, SolverError
from kalman.mintime.solution import MinTimeSolution, states_at


def _setup_text(setup: care_needed.Figure3Setup) -> str:
    """The printed settings of a Figure 3 set-up, for the details of a changed run."""
    return (
        f"tailored shape r = {setup.nominal:g}; {len(setup.aspect_ratios)} shapes in "
        f"[{min(setup.aspect_ratios):g}, {max(setup.aspect_ratios):g}]; target "
        f"({setup.target[0]:g}, {setup.target[1]:g}); u in [{setup.u_min:g}, {setup.u_max:g}]; "
        f"level y = {setup.crossing_level:g}"
    )


def _unsolved(setup: care_needed.Figure3Setup, exc: Exception) -> Outcome:
    """``inconclusive``: a minimum-time problem of the (printed) set-up has no certified optimum."""
    return Outcome(
        Verdict.INCONCLUSIVE,
        "certified minimum-time policies (arc-sequence shooting, Pontryagin certificate)",
        f"{_setup_text(setup)}: no certified optimum ({str(exc).splitlines()[0]})",
    )


def figure3_setup(
    settings: PrintedSettings, claim_id: str, points: int | None = None
) -> care_needed.Figure3Setup:
    """The Figure 3 set-up the printed settings give (defaults for those not printed).

    ``points`` shapes are spread uniformly over the printed range (default: as many as
    the default grid has), and the tailored shape is added to them.

    Raises
    ------
    ClaimsError
        If a shape is not positive, or the bounds or target make no minimum-time problem.
    """
    printed = {s.key: s for s in settings.settings}
    default = care_needed.DEFAULT_SETUP
    shapes = (
        printed["shapes"].floats()
        if "shapes" in printed
        else (min(default.aspect_ratios), max(default.aspect_ratios))
    )
    nominal = float(printed["tailored shape"].value) if "tailored shape" in printed else None
    nominal = default.nominal if nominal is None else nominal
    if min(shapes) <= 0 or nominal <= 0:
        raise ClaimsError(f"{claim_id}: aspect ratios must be positive")
    level = printed.get("crossing level")
    setup = care_needed.Figure3Setup.printed(
        nominal=nominal,
        shapes=shapes,
        target=printed["target"].floats() if "target" in printed else default.target,
        u_min=float(printed["lower bound"].value) if "lower bound" in printed else default.u_min,
        u_max=float(printed["upper bound"].value) if "upper bound" in printed else default.u_max,
        crossing_level=float(level.value) if level is not None else default.crossing_level,
        points=len(default.aspect_ratios) if points is None else points,
    )
    refused(claim_id, lambda: care_needed.figure3_problem(setup.nominal, math.pi / 2, setup))
    return setup


def _figure3_reader(claim: Claim, printed: tuple[str, ...]) -> care_needed.Figure3Setup:
    points = int(claim_number(claim, "grid_points"))
    if points < 2:
        raise ClaimsError(f"{claim.id}: [claim.data] grid_points must be at least 2")
    return figure3_setup(read(claim, printed, FIGURE3), claim.id, points)


def printed_level(printed: tuple[str, ...], claim_id: str) -> tuple[float, float]:
    """The level of a printed ``y\\approx1.4`` and its tolerance (half the grid it was rounded to)."""
    levels = read_given(claim_id, printed, FIGURE3).all("crossing level")
    if len(levels) != 1:
        raise ClaimsError(f"{claim_id}: needs one printed formula 'y\\approx ...'")
    level = levels[0]
    tolerance, _ = approximately(level.grids()[0], level.steps()[0])
    return float(level.value), tolerance


#: the parts of the claim: the panels' contrast, the contrast at the printed level, and that
#: the variation of (b) is largest there ("in particular ... around y = 1.4")
_CONTRAST = "(b) differs more than (a)"
_AT_LEVEL = "in contrast to (a) at the printed level"
_WHERE = "notably around the printed level"


def _ratio(b: float, a: float) -> float:
    """``b / a``, infinite for ``a = 0 < b`` and ``nan`` where either is undefined."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.float64(b) / np.float64(a))


def _asymmetry_cases(
    profile, level: float, half_unit: float, setting: str, setup: care_needed.Figure3Setup
) -> list[Case]:
    """The four readings of the panel contrast at one initial heading, in their two parts."""
    at = care_needed.crossing_spreads
    data = care_needed.care_needed_data(theta0=profile.theta0, setup=setup)
    at_level = _ratio(at(data.path_b, np.array([level]))[0], at(data.path_a, np.array([level]))[0])
    along = profile.spread_b / profile.spread_a
    smallest = float(np.nanmin(along)) if np.isfinite(along).any() else math.nan
    return [
        Case(setting, f"x-spread at y = {level:g}, (b)/(a)", at_level, 1.0, part=_AT_LEVEL),
        Case(
            setting,
            "x-spread along the path, smallest (b)/(a) over the levels",
            smallest,
            1.0,
            part=_CONTRAST,
        ),
        Case(
            setting,
            "largest path deviation, (b)/(a)",
            profile.deviation_b / profile.deviation_a,
            1.0,
            part=_CONTRAST,
        ),
        Case(
            setting,
            f"|y - {level:g}| at the largest deviation of (b)",
            abs(float(profile.farthest_b[1]) - level),
            half_unit,
            "<",
            part=_WHERE,
        ),
    ]


@check("robustness_asymmetry", reader=_figure3_reader)
def robustness_asymmetry(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Panel (b) against panel (a) under four readings, from every declared initial heading."""
    setup = _figure3_reader(claim, printed)
    level, half_unit = printed_level(printed, claim.id)
    headings = claim_list(claim, "initial_headings")
    lo, hi, count = (v for _, v in claim_list(claim, "levels"))
    height = setup.target[1]
    levels = np.linspace(lo * height, hi * height, int(count))
    lo, hi = lo * height, hi * height
    cases: list[Case] = []
    details: dict[str, object] = {}
    if setup != care_needed.DEFAULT_SETUP:
        details["printed settings changed"] = _setup_text(setup)
    profiles = {}
    try:
        # solved once per run and shared out with the other workers
        care_needed.care_needed_families([heading for _, heading in headings], setup=setup)
    except SolverError as exc:
        return _unsolved(setup, exc)
    for text, heading in headings:
        profile = care_needed.asymmetry_profile(heading, levels, setup=setup)
        if not profile.certified:
            return Outcome(
                Verdict.INCONCLUSIVE,
                "certified minimum-time policies",
                f"theta_0 = {text}: an optimum failed its Pontryagin certificate",
            )
        profiles[text] = profile
        cases += _asymmetry_cases(profile, level, half_unit, f"theta_0 = {text}", setup)
        ratio = profile.spread_b / profile.spread_a
        details[f"theta_0 = {text}: spread ratio (b)/(a) at y = {lo:g}..{hi:g}"] = [
            number_text(v) for v in ratio
        ]
        details[f"theta_0 = {text}: largest deviation (a), (b), nominal path length"] = [
            number_text(profile.deviation_a),
            number_text(profile.deviation_b),
            number_text(profile.path_length),
        ]
        details[f"theta_0 = {text}: farthest point of (a), of (b)"] = [
            [number_text(v) for v in profile.farthest_a],
            [number_text(v) for v in profile.farthest_b],
        ]
    family = care_needed.care_needed_solutions(setup=setup)
    for r, s in zip(setup.aspect_ratios, family.solutions):
        details[f"theta_0 = pi/2: minimum time, r = {r:g}"] = time_text(s.T)
    details["theta_0 = pi/2: arc sequences"] = sorted({arc_sequence(s) for s in family.solutions})
    details["theta_0 = pi/2: search"] = family_search(family)
    first_text, first = next(iter(profiles.items()))
    ratio = first.spread_b / first.spread_a
    others = [p for t, p in profiles.items() if t != first_text]
    largest = max((max(p.deviation_a, p.deviation_b) / p.path_length for p in others), default=0)
    conclusion = (
        f"from theta_0 = {first_text}: the x-spread of panel (b) exceeds that of panel (a) by a "
        f"factor {np.nanmin(ratio):.2g} to {np.nanmax(ratio):.2g} for y in [{lo:g}, {hi:g}], and "
        f"the point of (b) farthest from the nominal path is at y = {first.farthest_b[1]:.3g}; "
        f"the largest deviations are {first.deviation_a:.3g} in (a)"
        + (" (its endpoint miss)" if first.endpoint_is_farthest_a else "")
        + f" and {first.deviation_b:.3g} in (b), "
        f"{100 * max(first.deviation_a, first.deviation_b) / first.path_length:.2g} % of the "
        "nominal path at most, so as a whole the paths of (b) deviate "
        + ("less than" if first.deviation_b < first.deviation_a else "more than")
        + " those of (a)"
        + (
            f"; from the other headings the deviations reach {100 * largest:.2g} % of the path "
            "and the contrast changes with the heading (sweep table)"
            if others
            else ""
        )
    )
    return sweep_outcome(
        cases,
        "certified minimum-time policies (arc-sequence shooting, Pontryagin certificate), "
        "closed-form Jeffery arcs; path metrics on 401 uniform samples, crossings interpolated",
        details=details,
        conclusion=conclusion,
    )


def switch_off_times(solution: MinTimeSolution) -> tuple[float, float]:
    """When the flow is first switched off (start of the first ``u = 0`` arc, ``nan`` if none)
    and when it is last on (end of the last arc with ``u != 0``)."""
    ends = np.cumsum([a.duration for a in solution.arcs])
    starts = ends - np.array([a.duration for a in solution.arcs])
    off = [i for i, a in enumerate(solution.arcs) if a.control == 0.0]
    on = [i for i, a in enumerate(solution.arcs) if a.control != 0.0]
    first = float(starts[off[0]]) if off else math.nan
    last = float(ends[on[-1]]) if on else 0.0
    return first, last


def _length(path: np.ndarray) -> float:
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


@check("early_switch_off_shorter_paths", reader=_figure3_reader)
def early_switch_off_shorter_paths(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Kendall's tau between the switch-off time of each Figure 3 policy and its path length.

    The paths of the readings the paper's words support are panel (b)'s: "policies that
    switched off the background flow at earlier times resulting in shorter swimmer
    trajectories" compares the trajectories the figure draws under different policies, and
    those are the nominal swimmer's under each policy; both readings of "switch off" are
    natural.  Those two failing at every heading refute the claim
    (:attr:`~kalman.checks.policy.Case.supported`); confirming needs all four.
    """
    from scipy.stats import kendalltau

    setup = _figure3_reader(claim, printed)
    cases: list[Case] = []
    details: dict[str, object] = {}
    if setup != care_needed.DEFAULT_SETUP:
        details["printed settings changed"] = _setup_text(setup)
    headings = claim_list(claim, "initial_headings")
    try:
        # solved once per run and shared out with the other workers
        care_needed.care_needed_families([heading for _, heading in headings], setup=setup)
    except SolverError as exc:
        return _unsolved(setup, exc)
    for text, heading in headings:
        data = care_needed.care_needed_data(theta0=heading, setup=setup)
        family = care_needed.care_needed_solutions(theta0=heading, setup=setup)
        off = np.array([switch_off_times(s) for s in family.solutions])
        own = []
        for r, s in zip(setup.aspect_ratios, family.solutions):
            times = np.linspace(0.0, s.T, care_needed.PATH_SAMPLES)
            problem = care_needed.figure3_problem(r, heading, setup)
            own.append(_length(states_at(problem, s.arcs, times)[:, :2]))
        # path name -> (lengths, whether the paper's words support the reading): the
        # trajectories Figure 3 draws under different policies are panel (b)'s; a policy on
        # its own swimmer is drawn for r = nominal only
        lengths = {
            f"r = {setup.nominal:g} swimmer under each policy (panel b)": (
                np.array([_length(p) for p in data.path_b]),
                True,
            ),
            "each policy on its own swimmer": (np.array(own), False),
        }
        details[f"theta_0 = {text}: first switch-off, last time on"] = [
            [number_text(a), number_text(b)] for a, b in off
        ]
        for path_name, (length, supported) in lengths.items():
            details[f"theta_0 = {text}: path lengths, {path_name}"] = [
                number_text(v) for v in length
            ]
            for k, off_name in enumerate(("first switch-off", "last time on")):
                times = off[:, k]
                keep = np.isfinite(times)
                tau = (
                    kendalltau(times[keep], length[keep]).statistic if keep.sum() > 2 else math.nan
                )
                tau = -1.0 if not np.isfinite(tau) else float(tau)
                cases.append(
                    Case(
                        f"theta_0 = {text}",
                        f"Kendall tau({off_name}, length of {path_name})",
                        tau,
                        0.0,
                        supported=supported,
                    )
                )
    return sweep_outcome(
        cases,
        "certified minimum-time policies of Figure 3; switch-off times from the arc sequences; "
        "path lengths on 401 samples; Kendall's tau (positive: earlier switch-off, shorter path; "
        "a constant or missing switch-off time counts as -1)",
        details=details,
        conclusion="; ".join(
            f"{heading}: tau = "
            + ", ".join(f"{c.value:.2g}" for c in cases if c.setting == heading)
            for heading in dict.fromkeys(c.setting for c in cases)
        )
        + " (readings in the order of the sweep table)",
    )
