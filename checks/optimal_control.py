"""Checks of the numerical claims on the minimum-time problem (``optimal_control.toml``).

Each check recomputes the certified optima with :mod:`kalman.mintime` (through
the data functions of the figures, cached within a process) and decides the
claim by the rule stated in its ``[claim.data]`` and assumptions.  Verdicts
are ``evidence`` (numerical, not a proof) or ``refuted``.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from kalman.analysis.pontryagin import hamiltonian, singular_control
from kalman.checks.figures import cached_families, care_needed, orientation
from kalman.checks.policy import Case, approximately, sweep_outcome
from kalman.checks.printed import COMMAND_LAW, FIGURE3, ORIENTATION, read, read_given
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError, ModelError, ParameterError, SolverError
from kalman.mintime.certificate import certify
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import MinTimeSolution, states_at
from kalman.systems.models import swimmer_in_shear

#: significant digits of the minimal times in the details
TIME_DIGITS = 13
#: digits of the other numbers in the details
DIGITS = 6


def _number(claim: Claim, key: str) -> float:
    if key not in claim.data:
        raise ClaimsError(f"{claim.id}: [claim.data] needs {key!r}")
    return float(sp.sympify(str(claim.data[key])))


def _pair(claim: Claim, key: str) -> tuple[float, float]:
    parts = [p.strip() for p in str(claim.data.get(key, "")).split(",")]
    if len(parts) != 2:
        raise ClaimsError(f"{claim.id}: [claim.data] {key!r} must be two numbers 'a, b'")
    return float(sp.sympify(parts[0])), float(sp.sympify(parts[1]))


def _same(claim: Claim, key: str, stated: float, used: float) -> None:
    if not math.isclose(stated, used, rel_tol=0, abs_tol=1e-12):
        raise ClaimsError(f"{claim.id}: {key} = {stated:g} differs from the computation's {used:g}")


def _t(value: float) -> str:
    return f"{value:#.{TIME_DIGITS}g}"


def _g(value: float) -> str:
    return f"{value:.{DIGITS}g}"


def _sequence(solution: MinTimeSolution) -> str:
    return "-".join(solution.kinds)


def _switches(solution: MinTimeSolution) -> list[str]:
    return [_t(t) for t in solution.switching_times]


def _refused(claim_id: str, build):
    """``build()``, a bad printed setting refused in one line (a :class:`ClaimsError`)."""
    try:
        return build()
    except (ParameterError, ModelError) as exc:
        raise ClaimsError(f"{claim_id}: {str(exc).splitlines()[0]}") from None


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
    _refused(claim_id, lambda: care_needed.figure3_problem(setup.nominal, math.pi / 2, setup))
    return setup


def _figure3_reader(claim: Claim, printed: tuple[str, ...]) -> care_needed.Figure3Setup:
    points = int(_number(claim, "grid_points"))
    if points < 2:
        raise ClaimsError(f"{claim.id}: [claim.data] grid_points must be at least 2")
    return figure3_setup(read(claim, printed, FIGURE3), claim.id, points)


def _list(claim: Claim, key: str) -> tuple[tuple[str, float], ...]:
    """A comma-separated list of ``[claim.data]``, each entry as text and as a number."""
    text = str(claim.data.get(key, "")).strip()
    if not text:
        raise ClaimsError(f"{claim.id}: [claim.data] needs {key!r}")
    try:
        return tuple(
            (h.strip(), math.nan if h.strip() == "literal" else float(sp.sympify(h)))
            for h in text.split(",")
        )
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(
            f"{claim.id}: [claim.data] {key} = {text!r} is not a list of numbers"
        ) from None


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
    headings = _list(claim, "initial_headings")
    lo, hi, count = (v for _, v in _list(claim, "levels"))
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
            _g(v) for v in ratio
        ]
        details[f"theta_0 = {text}: largest deviation (a), (b), nominal path length"] = [
            _g(profile.deviation_a),
            _g(profile.deviation_b),
            _g(profile.path_length),
        ]
        details[f"theta_0 = {text}: farthest point of (a), of (b)"] = [
            [_g(v) for v in profile.farthest_a],
            [_g(v) for v in profile.farthest_b],
        ]
    family = care_needed.care_needed_solutions(setup=setup)
    for r, s in zip(setup.aspect_ratios, family.solutions):
        details[f"theta_0 = pi/2: minimum time, r = {r:g}"] = _t(s.T)
    details["theta_0 = pi/2: arc sequences"] = sorted({_sequence(s) for s in family.solutions})
    details["theta_0 = pi/2: search"] = _family_search(family)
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
    """Kendall's tau between the switch-off time of each Figure 3 policy and its path length."""
    from scipy.stats import kendalltau

    setup = _figure3_reader(claim, printed)
    cases: list[Case] = []
    details: dict[str, object] = {}
    if setup != care_needed.DEFAULT_SETUP:
        details["printed settings changed"] = _setup_text(setup)
    headings = _list(claim, "initial_headings")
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
        lengths = {
            f"r = {setup.nominal:g} swimmer under each policy (panel b)": np.array(
                [_length(p) for p in data.path_b]
            ),
            "each policy on its own swimmer": np.array(own),
        }
        details[f"theta_0 = {text}: first switch-off, last time on"] = [
            [_g(a), _g(b)] for a, b in off
        ]
        for path_name, length in lengths.items():
            details[f"theta_0 = {text}: path lengths, {path_name}"] = [_g(v) for v in length]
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


def _bangarc_structure(problem: MinTimeProblem, solution: MinTimeSolution, u_singular: float):
    """Whether every arc is at a bound or singular with the singular control; the worst offset."""
    offsets = []
    for arc in solution.arcs:
        if arc.kind == "singular":
            offsets.append(abs(arc.control - u_singular))
        else:
            offsets.append(abs(arc.control - problem.bound(arc.kind)))
    return max(offsets) == 0.0, max(offsets)


def _singular_control_value() -> float:
    """The singular control of eq. (2) from :func:`kalman.analysis.pontryagin.singular_control`."""
    control = singular_control(hamiltonian(swimmer_in_shear())).control
    if control is None or control.free_symbols:
        raise ClaimsError("command-law-numerics: the singular control of eq. (2) is not a constant")
    return float(control)


def _family_search(family) -> str:
    """The search over a family, summed over its members."""
    first = family.solutions[0].coverage
    totals = [
        sum(getattr(s.coverage, name) for s in family.solutions)
        for name in ("feasible", "extremals", "distinct", "certified")
    ]
    members = len(family.solutions)
    return (
        f"per member: {len(first.sequences)} arc sequences of length <= {first.max_arcs}, "
        f"{first.starts_per_sequence} seeded starts each ({first.attempts} starts); over the "
        f"{members} members: {totals[0]} starts reached the target, {totals[1]} converged to "
        f"extremals, {totals[2]} distinct, {totals[3]} certified; then {family.rounds} round(s) "
        f"seeded by the other members' optima ({members - 1} seeds each)"
    )


def _relative_range(times: np.ndarray) -> float:
    return float((times.max() - times.min()) / times.min())


def orientation_setup(settings: PrintedSettings, claim_id: str) -> orientation.OrientationSetup:
    """The Appendix D set-up the printed settings give.

    Raises
    ------
    ClaimsError
        If the bound is not positive or the target is the start.
    """
    bound = float(settings["bound"].value)
    if bound <= 0:
        raise ClaimsError(f"{claim_id}: the bound +-{bound:g} must be positive")
    setup = orientation.OrientationSetup(
        target=settings["target"].floats(),
        initial_heading=float(settings["initial heading"].value),
        bound=bound,
    )
    _refused(claim_id, lambda: orientation.orientation_problem(0.0, 1.5, setup))
    return setup


def _orientation_reader(claim: Claim, printed: tuple[str, ...]) -> orientation.OrientationSetup:
    return orientation_setup(read(claim, printed, ORIENTATION), claim.id)


def reflection_symmetry() -> tuple[bool, bool]:
    """Two properties of eq:motion, proved with SymPy, behind equal minimal times.

    * The field is invariant under the reflection ``(x, y, theta, u) -> (-x, y, pi - theta, -u)``
      (``d/dt`` of the image is the image of ``d/dt``).
    * ``dx/dt`` is affine in ``y`` and no rate depends on ``x``: moving an arc along ``y``
      changes only its ``x``-displacement, by ``(shift) * integral of u``.
    """
    system = swimmer_in_shear()
    x, y, theta = system.states
    (u,) = system.controls
    f = sp.Matrix(system.field)
    image = {x: -x, theta: sp.pi - theta, u: -u}
    mirrored = f.subs(image, simultaneous=True)
    expected = sp.Matrix([-f[0], f[1], -f[2]])
    reflection = all(sp.simplify(d) == 0 for d in mirrored - expected)
    affine = all(sp.diff(rate, x) == 0 for rate in f) and sp.diff(f[0], y, 2) == 0
    affine = affine and all(sp.diff(rate, y) == 0 for rate in f[1:])
    return reflection, bool(affine)


def _mirror_pair(a: MinTimeSolution, b: MinTimeSolution, tolerance: float = 1e-9) -> bool:
    """Whether two optima are mirror sequences: bang arcs swapped min <-> max with equal
    durations, and the same total time on singular arcs."""
    swap = {"min": "max", "max": "min", "singular": "singular"}
    bangs = lambda s: [(arc.kind, arc.duration) for arc in s.arcs if arc.kind != "singular"]
    straight = lambda s: sum(arc.duration for arc in s.arcs if arc.kind == "singular")
    ba, bb = bangs(a), bangs(b)
    return (
        len(ba) == len(bb)
        and all(swap[k1] == k2 and abs(d1 - d2) < tolerance for (k1, d1), (k2, d2) in zip(ba, bb))
        and abs(straight(a) - straight(b)) < tolerance
    )


def _equal_time_pairs(headings, solutions) -> list[tuple[float, float, bool]]:
    """Pairs ``theta_f``, ``pi - theta_f`` (mod 2 pi) with minimal times equal to 1e-9, and
    whether their optima are mirror sequences."""
    by = {round(h % (2 * math.pi), 9): s for h, s in zip(headings, solutions, strict=True)}
    pairs = []
    for h, s in zip(headings, solutions, strict=True):
        partner = by.get(round((math.pi - h) % (2 * math.pi), 9))
        if partner is None or partner is s or h > (math.pi - h) % (2 * math.pi):
            continue
        if abs(s.T - partner.T) < 1e-9 * s.T:
            pairs.append((h, (math.pi - h) % (2 * math.pi), _mirror_pair(s, partner)))
    return pairs


@check("orientation_min_time", reader=_orientation_reader)
def orientation_min_time(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Minimal times over the final orientations, under every heading reading, against Figure 3."""
    setup = _orientation_reader(claim, printed)
    _same(claim, "headings", _number(claim, "headings"), len(orientation.HEADINGS))
    readings = _list(claim, "heading_readings")
    shapes = _list(claim, "aspect_ratios")
    requests = [care_needed.family_request()] + [
        orientation.family_request(r, None, setup) for _, r in shapes
    ]
    try:
        cached_families(requests)  # solved once per run, shared out with the other workers
    except SolverError as exc:
        return Outcome(
            Verdict.INCONCLUSIVE,
            "certified minimum-time solutions",
            f"target ({setup.target[0]:g}, {setup.target[1]:g}), theta_0 = "
            f"{setup.initial_heading:g}, |u| <= {setup.bound:g}: no certified optimum "
            f"({str(exc).splitlines()[0]})",
        )
    u_singular = _singular_control_value()
    figure3 = np.array([s.T for s in care_needed.care_needed_solutions().solutions])
    scale = _relative_range(figure3)
    cases: list[Case] = []
    details: dict[str, object] = {
        "Figure 3 minimal times over r in [1, 2], relative range (the comparison)": _g(scale)
    }
    if setup != orientation.DEFAULT_SETUP:
        details["printed settings changed"] = (
            f"target ({setup.target[0]:g}, {setup.target[1]:g}); theta_0 = "
            f"{setup.initial_heading:.6g}; |u| <= {setup.bound:g}"
        )
    label = lambda h: f"theta_f = {h / math.pi:g} pi"
    for r_text, r in shapes:
        family = orientation.orientation_solutions(r, setup=setup)
        certified = [s.certificate.passed for s in family.solutions]
        if not all(certified):
            return Outcome(
                Verdict.INCONCLUSIVE,
                "certified minimum-time solutions",
                f"r = {r_text}: {certified.count(False)} optima failed their certificate",
            )
        problems = [orientation.orientation_problem(h, r, setup) for h in orientation.HEADINGS]
        off_law = sum(
            not _bangarc_structure(p, s, u_singular)[0] for p, s in zip(problems, family.solutions)
        )
        times = np.array([s.T for s in family.solutions])
        literal = orientation.literal_solutions(r, setup)
        for reading_text, period in readings:
            setting = f"r = {r_text}, theta_f {_heading_reading(reading_text)}"
            if math.isnan(period):  # the literal reading
                kept = [f for f in literal if f.solution is not None]
                chosen = np.array([f.theta_f for f in kept])
                best = np.array([f.solution.T for f in kept])
                law = sum(
                    not _bangarc_structure(
                        orientation.orientation_problem(f.theta_f, r, setup, literal=True),
                        f.solution,
                        u_singular,
                    )[0]
                    for f in kept
                )
                missing = [label(f.theta_f) for f in literal if f.solution is None]
                if missing:
                    details[
                        f"{setting}: no certified extremal (left out; the range is then a "
                        "lower bound)"
                    ] = missing
                details[f"{setting}: modulo-2 pi optimum already literal"] = [
                    label(f.theta_f) for f in literal if f.reused
                ]
            else:
                chosen, best = orientation.times_modulo(
                    np.array(orientation.HEADINGS), times, period
                )
                law = off_law
            spread = _relative_range(best)
            cases.append(
                Case(
                    setting,
                    "relative range of T over theta_f vs Figure 3's over r",
                    spread,
                    scale,
                    part="the minimal time varies strongly with theta_f",
                )
            )
            cases.append(
                Case(
                    setting,
                    "arcs off the command law (bang at the bounds or u = 0)",
                    law,
                    0.5,
                    "<",
                    part="bang-bang/singular controls",
                )
            )
            details[f"{setting}: minimal times"] = [
                f"{label(h)}: {_t(t)}" for h, t in zip(chosen, best)
            ]
            details[f"{setting}: relative range (max - min)/min"] = _g(spread)
        for field, value in (("arc sequence", _sequence), ("switching times", _switches)):
            for h, s in zip(orientation.HEADINGS, family.solutions):
                details[f"r = {r_text}: {field}, {label(h)}"] = value(s)
        for f in literal:
            if f.solution is not None and not f.reused:
                details[f"r = {r_text}, literal: arc sequence, {label(f.theta_f)}"] = _sequence(
                    f.solution
                )
        details[f"r = {r_text}: search"] = _family_search(family)
        pairs = _equal_time_pairs(orientation.HEADINGS, family.solutions)
        if pairs:
            reflection, affine = reflection_symmetry()
            mirrored = [p for p in pairs if p[2]]
            details[
                f"r = {r_text}: equal minimal times modulo 2 pi at theta_f and pi - theta_f"
            ] = [
                f"{label(a)} and {label(b)}: {'mirror sequences' if m else 'not mirror sequences'}"
                for a, b, m in pairs
            ]
            details[f"r = {r_text}: why the times are equal"] = (
                (
                    "eq:motion is invariant under (x, y, theta, u) -> (-x, y, pi - theta, -u) "
                    "(proved, SymPy)"
                    if reflection
                    else "the reflection (x, theta, u) -> (-x, pi - theta, -u) is NOT a symmetry"
                )
                + (
                    " and dx/dt is affine in y with no rate depending on x (proved), so an arc "
                    "moved along y only changes its x-displacement; "
                    if affine
                    else "; "
                )
                + f"{len(mirrored)} of {len(pairs)} pair(s) are mirror sequences (bang arcs "
                "min <-> max of equal durations, the same total time on straight u = 0 arcs, "
                "computed to 1e-9): the reflection maps the last turn to theta_f onto the "
                "last turn to pi - theta_f and the straight arcs are only shared out "
                "differently, so the equal times are a symmetry of the problem, not a bug; "
                "read literally the headings differ by a turn and so do the times"
            )
    best_case = max((c for c in cases if "range" in c.reading), key=lambda c: c.value)
    low_case = min((c for c in cases if "range" in c.reading), key=lambda c: c.value)
    conclusion = (
        f"the minimal time varies over theta_f by {low_case.value:.3g} ({low_case.setting}) to "
        f"{best_case.value:.3g} ({best_case.setting}) of its shortest value, against "
        f"{scale:.2g} over the shapes of Figure 3"
    )
    return sweep_outcome(
        cases,
        "certified minimum-time solutions (every arc sequence up to 5 arcs, multi-start, "
        "continuation over theta_f), closed-form Jeffery arcs; the literal reading searched "
        "where the modulo-2 pi optimum ends elsewhere",
        details=details,
        conclusion=conclusion,
    )


def _heading_reading(text: str) -> str:
    return "literally" if text == "literal" else f"modulo {text}"


#: the values of H1 at which a printed law is read: a small positive and negative value (every
#: bang arc that starts or ends at a switch takes them, since H1 = 0 there) and 0 (singular arcs)
_H1_PROBES = {
    "max": sp.Rational(1, 10**6),
    "min": -sp.Rational(1, 10**6),
    "singular": sp.Integer(0),
}


def printed_command_law(printed: tuple[str, ...], claim: Claim):
    """The printed command law ``u(t) = ...`` as a function of ``H_1`` and the bounds.

    Raises
    ------
    ClaimsError
        If the formula is not ``u = ...`` in ``H_1``, ``u_min`` and ``u_max`` only.
    """
    law = read(claim, printed, COMMAND_LAW)["command law"].value
    symbols = {s.name: s for s in sp.sympify(law).free_symbols}
    if "H_1" not in symbols:
        raise ClaimsError(f"{claim.id}: the printed law does not depend on H_1")
    return law, symbols


def _law_control(law, symbols, kind: str, problem: MinTimeProblem) -> float | None:
    """The control the printed law prescribes on an arc of ``kind`` (``None``: none, or not a number)."""
    values = {symbols["H_1"]: _H1_PROBES[kind]}
    for name, bound in (("u_min", problem.u_min), ("u_max", problem.u_max)):
        if name in symbols:
            values[symbols[name]] = sp.nsimplify(bound)
    value = sp.sympify(law).subs(values)
    return float(value) if value.is_number and value.is_real else None


@check("command_law_numerics", reader=lambda claim, printed: printed_command_law(printed, claim))
def command_law_numerics(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The printed command law against every computed optimum (``bangarc``), with certificates.

    Each optimum's certificate establishes the sign of ``H1`` on each arc (the maximum
    condition: ``H1 > 0`` on arcs at ``u_max``, ``< 0`` at ``u_min``, ``= 0`` on
    singular arcs); the printed law is evaluated at that sign (``H1 = +-1e-6`` and 0:
    every bang arc next to a switch takes these values, since ``H1 = 0`` at a switch)
    and must give the arc's control.  So the law is read by its meaning (``-H_1 < 0``
    is ``H_1 > 0``), not its form.  The arc structure itself holds by construction of
    the solver (tested against a direct transcription in ``tests/paper/test_command_law_structure.py``).
    """
    law, symbols = printed_command_law(printed, claim)
    u_singular = _singular_control_value()
    cases = []
    cached_families([care_needed.family_request(), orientation.family_request()])  # shared out
    fig3 = care_needed.care_needed_solutions()
    for r, s in zip(care_needed.DEFAULT_SETUP.aspect_ratios, fig3.solutions):
        cases.append((f"Figure 3, r = {r:g}", care_needed.figure3_problem(r), s))
    appd = orientation.orientation_solutions(orientation.ASPECT_RATIO)
    for h, s in zip(orientation.HEADINGS, appd.solutions):
        problem = orientation.orientation_problem(h, orientation.ASPECT_RATIO)
        cases.append((f"Appendix D, theta_f = {h / math.pi:g} pi", problem, s))
    failures, law_failures = [], []
    worst_offset = 0.0
    worst_gap = 0.0
    arcs_read = 0
    for name, problem, solution in cases:
        ok, offset = _bangarc_structure(problem, solution, u_singular)
        worst_offset = max(worst_offset, offset)
        cert = certify(problem, solution.arcs, independent=True)
        gap = cert.condition("independent integration (DOP853)").value
        worst_gap = max(worst_gap, gap)
        if not ok:
            failures.append(f"{name}: an arc is neither at a bound nor singular with u = 0")
        if not cert.passed:
            failures.append(f"{name}: fails {', '.join(c.name for c in cert.failed())}")
            continue
        for k, arc in enumerate(solution.arcs, 1):
            arcs_read += 1
            prescribed = _law_control(law, symbols, arc.kind, problem)
            if prescribed is None or abs(prescribed - arc.control) > 1e-12:
                sign = {"max": "H1 > 0", "min": "H1 < 0", "singular": "H1 = 0"}[arc.kind]
                law_failures.append(
                    f"{name}, arc {k} ({arc.kind}, {sign} certified): the printed law gives "
                    + ("no control" if prescribed is None else f"u = {prescribed:g}")
                    + f", the optimum uses u = {arc.control:g}"
                )
    holds = not failures and not law_failures
    details = {
        "optima checked": str(len(cases)),
        "arcs read against the printed law": str(arcs_read),
        "singular control from singular_control": _g(u_singular),
        "largest offset of an arc control from the command law (zero by construction)": _g(
            worst_offset
        ),
        "largest final-state gap to the DOP853 re-integration": f"{worst_gap:.3e}",
        "failures": failures,
        "arcs the printed law does not give": law_failures[:10],
    }
    if law_failures:
        verdict = Verdict.REFUTED
        reason = (
            f"the printed law disagrees with {len(law_failures)} of {arcs_read} certified arcs; "
            f"first: {law_failures[0]}"
        )
    elif failures:
        verdict = Verdict.REFUTED
        reason = (
            f"{len({f.split(':')[0] for f in failures})}/{len(cases)} optima fail their certificate"
        )
    else:
        verdict = Verdict.EVIDENCE
        reason = (
            f"{len(cases)}/{len(cases)} optima are Pontryagin extremals (certificate passed) and "
            f"the printed law gives the control of each of their {arcs_read} arcs; structure "
            "bang/singular by construction"
        )
    return Outcome(
        verdict,
        "certificate of the maximum principle (costate, multipliers, H1 signs, H = 0, "
        "transversality, Kelley) for each optimum, with an independent DOP853 re-integration; "
        "the printed law evaluated at the certified sign of H1 on every arc; the bang/singular "
        "structure holds by construction of the solver and is only bookkept here",
        reason,
        details=details,
        conclusion="" if holds else "; ".join((law_failures + failures)[:3]),
    )
