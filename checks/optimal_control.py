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
from kalman.checks.policy import Case, digit_tolerances, sweep_outcome
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError
from kalman.mintime.certificates.certificate import certify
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


def _check_figure3_setup(claim: Claim) -> None:
    """The claim's stated setup must be the one the data function computes."""
    problem = care_needed.figure3_problem(care_needed.NOMINAL)
    ratios = care_needed.ASPECT_RATIOS
    _same(claim, "aspect_ratio_min", _number(claim, "aspect_ratio_min"), min(ratios))
    _same(claim, "aspect_ratio_max", _number(claim, "aspect_ratio_max"), max(ratios))
    _same(claim, "grid_points", _number(claim, "grid_points"), len(ratios))
    _same(
        claim, "nominal_aspect_ratio", _number(claim, "nominal_aspect_ratio"), care_needed.NOMINAL
    )
    _same(claim, "crossing_level", _number(claim, "crossing_level"), care_needed.CROSSING_LEVEL)
    _same(claim, "u_min", _number(claim, "u_min"), problem.u_min)
    _same(claim, "u_max", _number(claim, "u_max"), problem.u_max)
    for key, (a, b) in (
        ("start", (problem.initial["x"], problem.initial["y"])),
        ("target", (problem.target["x"], problem.target["y"])),
    ):
        stated = _pair(claim, key)
        _same(claim, key, stated[0], a)
        _same(claim, key, stated[1], b)


def _list(claim: Claim, key: str) -> tuple[tuple[str, float], ...]:
    """A comma-separated list of ``[claim.data]``, each entry as text and as a number."""
    text = str(claim.data.get(key, "")).strip()
    if not text:
        raise ClaimsError(f"{claim.id}: [claim.data] needs {key!r}")
    try:
        return tuple((h.strip(), float(sp.sympify(h))) for h in text.split(","))
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(
            f"{claim.id}: [claim.data] {key} = {text!r} is not a list of numbers"
        ) from None


def printed_level(printed: tuple[str, ...], claim_id: str) -> tuple[float, float]:
    """The level of a printed ``y\\approx1.4`` and half a unit in its last printed digit."""
    matches = [p for p in printed if p.replace(" ", "").startswith("y\\approx")]
    if len(matches) != 1:
        raise ClaimsError(f"{claim_id}: needs one printed formula 'y\\approx ...'")
    text = matches[0].replace(" ", "")[len("y\\approx") :]
    try:
        value = float(text)
    except ValueError:
        raise ClaimsError(f"{claim_id}: cannot read the printed level {matches[0]!r}") from None
    return value, digit_tolerances(text)[0]


def _asymmetry_cases(profile, level: float, half_unit: float, setting: str) -> list[Case]:
    """The four readings of the panel contrast at one initial heading."""
    at = care_needed.crossing_spreads
    data = care_needed.care_needed_data(theta0=profile.theta0)
    at_level = at(data.path_b, np.array([level]))[0] / at(data.path_a, np.array([level]))[0]
    along = profile.spread_b / profile.spread_a
    return [
        Case(setting, f"x-spread at y = {level:g}, (b)/(a)", float(at_level), 1.0),
        Case(
            setting,
            "x-spread along the path, smallest (b)/(a) over the levels",
            float(np.nanmin(along)),
            1.0,
        ),
        Case(
            setting,
            "largest path deviation, (b)/(a)",
            profile.deviation_b / profile.deviation_a,
            1.0,
        ),
        Case(
            setting,
            f"|y - {level:g}| at the largest deviation of (b)",
            abs(float(profile.farthest_b[1]) - level),
            half_unit,
            "<",
        ),
    ]


@check("robustness_asymmetry")
def robustness_asymmetry(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Panel (b) against panel (a) under four readings, from every declared initial heading."""
    _check_figure3_setup(claim)
    level, half_unit = printed_level(printed, claim.id)
    headings = _list(claim, "initial_headings")
    lo, hi, count = (v for _, v in _list(claim, "levels"))
    levels = np.linspace(lo, hi, int(count))
    cases: list[Case] = []
    details: dict[str, object] = {}
    profiles = {}
    care_needed.care_needed_families([heading for _, heading in headings])  # shared out in a run
    for text, heading in headings:
        profile = care_needed.asymmetry_profile(heading, levels)
        if not profile.certified:
            return Outcome(
                Verdict.INCONCLUSIVE,
                "certified minimum-time policies",
                f"theta_0 = {text}: an optimum failed its Pontryagin certificate",
            )
        profiles[text] = profile
        cases += _asymmetry_cases(profile, level, half_unit, f"theta_0 = {text}")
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
    family = care_needed.care_needed_solutions()
    for r, s in zip(care_needed.ASPECT_RATIOS, family.solutions):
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


@check("early_switch_off_shorter_paths")
def early_switch_off_shorter_paths(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Kendall's tau between the switch-off time of each Figure 3 policy and its path length."""
    from scipy.stats import kendalltau

    cases: list[Case] = []
    details: dict[str, object] = {}
    headings = _list(claim, "initial_headings")
    care_needed.care_needed_families([heading for _, heading in headings])  # shared out in a run
    for text, heading in headings:
        data = care_needed.care_needed_data(theta0=heading)
        family = care_needed.care_needed_solutions(theta0=heading)
        off = np.array([switch_off_times(s) for s in family.solutions])
        own = []
        for r, s in zip(care_needed.ASPECT_RATIOS, family.solutions):
            times = np.linspace(0.0, s.T, care_needed.PATH_SAMPLES)
            problem = care_needed.figure3_problem(r, heading)
            own.append(_length(states_at(problem, s.arcs, times)[:, :2]))
        lengths = {
            "r = 1.5 swimmer under each policy (panel b)": np.array(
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


@check("orientation_min_time")
def orientation_min_time(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Minimal times over the final orientations, under both heading readings, against Figure 3."""
    _same(claim, "u_bound", _number(claim, "u_bound"), orientation.U_BOUND)
    _same(claim, "headings", _number(claim, "headings"), len(orientation.HEADINGS))
    _same(claim, "initial_heading", _number(claim, "initial_heading"), math.pi / 2)
    for key, stated in (("start", (0.0, 0.0)), ("target", (1.0, 2.0))):
        pair = _pair(claim, key)
        _same(claim, key, pair[0], stated[0])
        _same(claim, key, pair[1], stated[1])
    periods = _list(claim, "heading_periods")
    shapes = _list(claim, "aspect_ratios")
    requests = [care_needed.family_request()] + [orientation.family_request(r) for _, r in shapes]
    cached_families(requests)  # solved once per run, shared out with the other workers
    u_singular = _singular_control_value()
    figure3 = np.array([s.T for s in care_needed.care_needed_solutions().solutions])
    scale = _relative_range(figure3)
    cases: list[Case] = []
    details: dict[str, object] = {
        "Figure 3 minimal times over r in [1, 2], relative range (the comparison)": _g(scale)
    }
    label = lambda h: f"theta_f = {h / math.pi:g} pi"
    for r_text, r in shapes:
        family = orientation.orientation_solutions(r)
        certified = [s.certificate.passed for s in family.solutions]
        if not all(certified):
            return Outcome(
                Verdict.INCONCLUSIVE,
                "certified minimum-time solutions",
                f"r = {r_text}: {certified.count(False)} optima failed their certificate",
            )
        off_law = sum(
            not _bangarc_structure(orientation.orientation_problem(h, r), s, u_singular)[0]
            for h, s in zip(orientation.HEADINGS, family.solutions)
        )
        times = np.array([s.T for s in family.solutions])
        for p_text, period in periods:
            setting = f"r = {r_text}, theta_f modulo {p_text}"
            chosen, best = orientation.times_modulo(np.array(orientation.HEADINGS), times, period)
            spread = _relative_range(best)
            cases.append(
                Case(
                    setting, "relative range of T over theta_f vs Figure 3's over r", spread, scale
                )
            )
            cases.append(
                Case(setting, "arcs off the command law (bang at +-5 or u = 0)", off_law, 0.5, "<")
            )
            details[f"{setting}: minimal times"] = [
                f"{label(h)}: {_t(t)}" for h, t in zip(chosen, best)
            ]
            details[f"{setting}: relative range (max - min)/min"] = _g(spread)
        for field, value in (("arc sequence", _sequence), ("switching times", _switches)):
            for h, s in zip(orientation.HEADINGS, family.solutions):
                details[f"r = {r_text}: {field}, {label(h)}"] = value(s)
        details[f"r = {r_text}: search"] = _family_search(family)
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
        "continuation over theta_f), closed-form Jeffery arcs",
        details=details,
        conclusion=conclusion,
    )


@check("command_law_numerics")
def command_law_numerics(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """A passed Pontryagin certificate for every computed optimum (``bangarc``).

    The arc structure itself holds by construction: the solver only builds bang
    arcs at the bounds and singular arcs with the singular control, so the
    offset computed here can only expose a bookkeeping error.  The content of
    the check is the certificate (the necessary conditions, with an independent
    DOP853 re-integration); the structure is tested against an independent
    direct transcription in ``tests/test_command_law_structure.py``.
    """
    u_singular = _singular_control_value()
    cases = []
    cached_families([care_needed.family_request(), orientation.family_request()])  # shared out
    fig3 = care_needed.care_needed_solutions()
    for r, s in zip(care_needed.ASPECT_RATIOS, fig3.solutions):
        cases.append((f"Figure 3, r = {r:g}", care_needed.figure3_problem(r), s))
    appd = orientation.orientation_solutions(orientation.ASPECT_RATIO)
    for h, s in zip(orientation.HEADINGS, appd.solutions):
        problem = orientation.orientation_problem(h, orientation.ASPECT_RATIO)
        cases.append((f"Appendix D, theta_f = {h / math.pi:g} pi", problem, s))
    failures = []
    worst_offset = 0.0
    worst_gap = 0.0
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
    holds = not failures
    details = {
        "optima checked": str(len(cases)),
        "singular control from singular_control": _g(u_singular),
        "largest offset of an arc control from the command law (zero by construction)": _g(
            worst_offset
        ),
        "largest final-state gap to the DOP853 re-integration": f"{worst_gap:.3e}",
        "failures": failures,
    }
    return Outcome(
        Verdict.EVIDENCE if holds else Verdict.REFUTED,
        "certificate of the maximum principle (costate, multipliers, H1 signs, H = 0, "
        "transversality, Kelley) for each optimum, with an independent DOP853 re-integration; "
        "the bang/singular structure holds by construction of the solver and is only "
        "bookkept here",
        f"{len(cases) - len({f.split(':')[0] for f in failures})}/{len(cases)} optima are "
        "Pontryagin extremals (certificate passed); structure bang/singular by construction",
        details=details,
        conclusion="" if holds else "; ".join(failures),
    )
