"""Checks of the numerical claims on the minimum-time problem (``optimal_control.toml``).

Each check recomputes the certified optima with :mod:`kalman.numerics.mintime` (through
the data functions of the figures, cached within a process) and decides the
claim by the rule stated in its ``[claim.data]`` and assumptions.  Verdicts
are ``evidence`` (numerical, not a proof) or ``refuted``.
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp
from kalman.checks.figures import care_needed, orientation

from kalman.analysis.pontryagin import hamiltonian, singular_control
from kalman.claims.registry import Claim, ClaimsError, Outcome, Verdict, check
from kalman.numerics.certificate import certify
from kalman.numerics.mintime import MinTimeProblem, MinTimeSolution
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


def _panel_contrast(data) -> tuple[dict[str, float], dict[str, float]]:
    """The x-spread at the crossing level and the largest path deviation, per panel."""
    spread = {
        k: float(np.nanmax(c) - np.nanmin(c))
        for k, c in (("a", data.crossing_a), ("b", data.crossing_b))
    }
    deviation = {"a": float(np.max(data.distance_a)), "b": float(np.max(data.distance_b))}
    return spread, deviation


def _headings(claim: Claim, key: str) -> tuple[float, ...]:
    text = str(claim.data.get(key, "")).strip()
    return tuple(float(sp.sympify(h)) for h in text.split(",")) if text else ()


@check("robustness_asymmetry")
def robustness_asymmetry(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Spread at ``y = 1.4`` and largest path deviation, panel (b) against panel (a)."""
    _check_figure3_setup(claim)
    factor = _number(claim, "contrast_factor")
    data = care_needed.care_needed_data()
    family = care_needed.care_needed_solutions()
    spread, deviation = _panel_contrast(data)
    miss = {"a": float(np.max(data.miss_a)), "b": float(np.max(data.miss_b))}
    nominal_path = data.path_a[data.nominal]  # r = 1.5 under its own policy (same in panel b)
    length = float(np.sum(np.linalg.norm(np.diff(nominal_path, axis=0), axis=1)))
    local = spread["b"] >= factor * spread["a"]
    whole = deviation["b"] >= factor * deviation["a"]
    certified = all(s.certificate.passed for s in family.solutions)
    holds = local and whole and certified
    ratios = {"spread": spread["b"] / spread["a"], "deviation": deviation["b"] / deviation["a"]}
    sequences = sorted({_sequence(s) for s in family.solutions})
    details: dict[str, object] = {}
    for r, s in zip(data.aspect_ratios, family.solutions):
        details[f"minimum time, r = {r:g}"] = _t(s.T)
    for r, s in zip(data.aspect_ratios, family.solutions):
        details[f"switching times, r = {r:g}"] = _switches(s)
    details.update(
        {
            "arc sequences": sequences,
            "all certified": str(certified),
            "x-spread at y = 1.4, panel (a)": _g(spread["a"]),
            "x-spread at y = 1.4, panel (b)": _g(spread["b"]),
            "spread ratio (b)/(a)": _g(ratios["spread"]),
            "largest path deviation, panel (a)": _g(deviation["a"]),
            "largest path deviation, panel (b)": _g(deviation["b"]),
            "nominal path length": _g(length),
            "deviation ratio (b)/(a)": _g(ratios["deviation"]),
            "largest endpoint miss, panel (a)": _g(miss["a"]),
            "largest endpoint miss, panel (b)": _g(miss["b"]),
            "contrast factor required": _g(factor),
            "search": _family_search(family),
            "continuation": f"{family.rounds} seeding round(s), improved: {list(family.improved)}",
        }
    )
    # does the verdict hinge on the initial heading the paper does not print?
    other_verdicts = []
    for h_text, heading in zip(
        str(claim.data.get("sensitivity_headings", "")).split(","),
        _headings(claim, "sensitivity_headings"),
    ):
        s_h, d_h = _panel_contrast(care_needed.care_needed_data(theta0=heading))
        ratio_s, ratio_d = s_h["b"] / s_h["a"], d_h["b"] / d_h["a"]
        holds_h = ratio_s >= factor and ratio_d >= factor
        other_verdicts.append(holds_h)
        details[f"theta_0 = {h_text.strip()}: spread ratio, deviation ratio (b)/(a)"] = [
            _g(ratio_s),
            _g(ratio_d),
        ]
    reason = (
        f"spread at y = 1.4: (b)/(a) = {ratios['spread']:.3g}; largest path deviation: "
        f"(b)/(a) = {ratios['deviation']:.3g} (required >= {factor:g} for both)"
    )
    conclusion = ""
    if not holds:
        parts = []
        if local:
            parts.append(
                f"the larger spread of panel (b) near y = 1.4 is reproduced (x {ratios['spread']:.2g})"
            )
        if not whole:
            parts.append(
                f"but the whole paths deviate alike in both panels (largest distances "
                f"{deviation['a']:.2g} and {deviation['b']:.2g}, "
                f"{100 * deviation['a'] / length:.2g} % and {100 * deviation['b'] / length:.2g} % "
                f"of the nominal path length)"
            )
        if not certified:
            parts.append("and some optimum failed its certificate")
        parts.append(f"every optimal policy has the arc sequence {', '.join(sequences)}")
        if other_verdicts:
            agree = sum(not v for v in other_verdicts)
            parts.append(
                f"the rule also fails at {agree} of the {len(other_verdicts)} other initial "
                "headings tried (details)"
            )
        conclusion = "; ".join(parts)
    return Outcome(
        Verdict.EVIDENCE if holds else Verdict.REFUTED,
        "certified minimum-time policies (arc-sequence shooting, Pontryagin certificate), "
        "closed-form Jeffery arcs; path metrics on 401 uniform samples",
        reason,
        details=details,
        conclusion=conclusion,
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


@check("orientation_min_time")
def orientation_min_time(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Relative range of the certified minimal times over 16 final orientations."""
    r = _number(claim, "aspect_ratio")
    _same(claim, "u_bound", _number(claim, "u_bound"), orientation.U_BOUND)
    _same(claim, "headings", _number(claim, "headings"), len(orientation.HEADINGS))
    _same(claim, "initial_heading", _number(claim, "initial_heading"), math.pi / 2)
    for key, stated in (("start", (0.0, 0.0)), ("target", (1.0, 2.0))):
        pair = _pair(claim, key)
        _same(claim, key, pair[0], stated[0])
        _same(claim, key, pair[1], stated[1])
    threshold = _number(claim, "relative_range_threshold")
    family = orientation.orientation_solutions(r)
    u_singular = _singular_control_value()
    times = np.array([s.T for s in family.solutions])
    spread = float((times.max() - times.min()) / times.min())
    structure = []
    for heading, s in zip(orientation.HEADINGS, family.solutions):
        ok, _ = _bangarc_structure(orientation.orientation_problem(heading, r), s, u_singular)
        structure.append(ok)
    certified = [s.certificate.passed for s in family.solutions]
    holds = spread >= threshold and all(structure) and all(certified)
    label = lambda h: f"theta_f = {h / math.pi:g} pi"
    details: dict[str, object] = {}
    for field, value in (
        ("minimum time", _t),
        ("arc sequence", _sequence),
        ("switching times", _switches),
    ):
        for h, s in zip(orientation.HEADINGS, family.solutions):
            details[f"{field}, {label(h)}"] = value(s.T) if field == "minimum time" else value(s)
    details.update(
        {
            "shortest time": _t(float(times.min())),
            "longest time": _t(float(times.max())),
            "relative range (max - min)/min": _g(spread),
            "threshold": _g(threshold),
            "all bang/singular (u = 0)": str(all(structure)),
            "all certified": str(all(certified)),
            "search": _family_search(family),
            "continuation": f"{family.rounds} seeding round(s), improved headings: "
            f"{[label(orientation.HEADINGS[i]) for i in family.improved]}",
        }
    )
    return Outcome(
        Verdict.EVIDENCE if holds else Verdict.REFUTED,
        "certified minimum-time solutions (every arc sequence up to 5 arcs, multi-start, "
        "continuation over theta_f), closed-form Jeffery arcs",
        f"minimal times from {times.min():.6g} to {times.max():.6g} "
        f"(relative range {spread:.3g}, threshold {threshold:g}); "
        f"{sum(certified)}/{len(certified)} certified, bang/singular: {all(structure)}",
        details=details,
        conclusion=""
        if holds
        else "the minimal times do not vary by the stated factor, or an optimum is not bang/singular",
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
