"""Check of Appendix D (``optimal_control.toml``): minimal times with a prescribed final heading.

The printed target, initial heading and bound are the set-up
(:class:`~kalman.checks.figures.orientation.OrientationSetup`); the minimal times are
compared under each reading of ``theta(T) = theta_f`` (literally, modulo ``2 pi``, modulo
``pi``), and equal times at ``theta_f`` and ``pi - theta_f`` are explained by the
reflection symmetry of eq:motion (:func:`reflection_symmetry`).
"""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from kalman.checks.figures import cached_families, care_needed, orientation
from kalman.checks.optima import (
    arc_sequence,
    bangarc_structure,
    claim_list,
    claim_number,
    family_search,
    number_text,
    refused,
    relative_range,
    same_setting,
    singular_control_value,
    switching_texts,
    time_text,
)
from kalman.checks.policy import Case, sweep_outcome
from kalman.checks.printed import ORIENTATION, read
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError, SolverError
from kalman.mintime.solution import MinTimeSolution
from kalman.systems.models import swimmer_in_shear

__all__ = ["orientation_setup", "reflection_symmetry"]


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
    refused(claim_id, lambda: orientation.orientation_problem(0.0, 1.5, setup))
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
    same_setting(claim, "headings", claim_number(claim, "headings"), len(orientation.HEADINGS))
    readings = claim_list(claim, "heading_readings")
    shapes = claim_list(claim, "aspect_ratios")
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
    u_singular = singular_control_value()
    figure3 = np.array([s.T for s in care_needed.care_needed_solutions().solutions])
    scale = relative_range(figure3)
    cases: list[Case] = []
    details: dict[str, object] = {
        "Figure 3 minimal times over r in [1, 2], relative range (the comparison)": number_text(
            scale
        )
    }
    if setup != orientation.DEFAULT_SETUP:
        details["printed settings changed"] = (
            f"target ({setup.target[0]:g}, {setup.target[1]:g}); theta_0 = "
            f"{setup.initial_heading:.6g}; |u| <= {setup.bound:g}"
        )
    label = lambda h: f"theta_f = {h / math.pi:g} pi"
    symmetry_note = ""  # the reason's note on equal times at theta_f and pi - theta_f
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
            not bangarc_structure(p, s, u_singular)[0] for p, s in zip(problems, family.solutions)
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
                    not bangarc_structure(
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
            spread = relative_range(best)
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
                f"{label(h)}: {time_text(t)}" for h, t in zip(chosen, best)
            ]
            details[f"{setting}: relative range (max - min)/min"] = number_text(spread)
        for field, value in (("arc sequence", arc_sequence), ("switching times", switching_texts)):
            for h, s in zip(orientation.HEADINGS, family.solutions):
                details[f"r = {r_text}: {field}, {label(h)}"] = value(s)
        for f in literal:
            if f.solution is not None and not f.reused:
                details[f"r = {r_text}, literal: arc sequence, {label(f.theta_f)}"] = arc_sequence(
                    f.solution
                )
        details[f"r = {r_text}: search"] = family_search(family)
        pairs = _equal_time_pairs(orientation.HEADINGS, family.solutions)
        if pairs:
            reflection, affine = reflection_symmetry()
            mirrored = [p for p in pairs if p[2]]
            literal_t = {
                round(f.theta_f, 9): f.solution.T for f in literal if f.solution is not None
            }
            literally = [
                f"{label(a)}: {time_text(literal_t[round(a, 9)])}, {label(b)}: "
                f"{time_text(literal_t[round(b, 9)])}"
                for a, b, _ in pairs
                if round(a, 9) in literal_t and round(b, 9) in literal_t
            ]
            explained = reflection and affine and len(mirrored) == len(pairs)
            symmetry_note = (
                f"T(theta_f) = T(pi - theta_f) modulo 2 pi at {len(pairs)} pair(s), "
                + (
                    "a proved reflection symmetry of eq:motion with mirror optima, not a bug; "
                    if explained
                    else "NOT explained by the reflection symmetry (see the details); "
                )
            )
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
                "differently, so the equal times are a symmetry of the problem, not a bug"
            )
            details[f"r = {r_text}: the same pairs read literally"] = literally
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
        prefix=symmetry_note,
    )


def _heading_reading(text: str) -> str:
    return "literally" if text == "literal" else f"modulo {text}"
