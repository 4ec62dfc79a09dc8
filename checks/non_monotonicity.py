"""Checks of the side statements of Section 4.2 on the shapes ``r > 1`` (``robustness.toml``).

``symmetry-broken-elongated``: the mirror symmetry of the sphere's path under the
Appendix E policy is broken "to varying degrees" for ``r > 1``.
``overshoot-initial-rotation``: the ``r = 1.1`` swimmer rotates more at first than
the sphere, the ``r = 1.7`` one "only briefly enters ``y > 0``" in the first
half, and later it is oriented "approximately 30 degrees" away from the sphere.

Both run over the two printed horizons (Appendix E's ``[0, 3 pi + 2 t*]`` and
Section 4.2's ``[0, 5 pi]``) and decide by :mod:`kalman.checks.policy`; the
sphere's own numbers are the scale of every comparison the paper gives no
number for.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from kalman.checks.experiments.robustness import (
    closure,
    mirror_symmetry,
    switching_policy,
    trajectory_on_grid,
)
from kalman.checks.policy import Case, approximately, other_reading, sweep_outcome
from kalman.checks.printed import APPENDIX_E, read_given
from kalman.checks.robustness import (
    appendix_e_reader,
    heading_offsets,
    latter_portions,
    printed_setup,
    rounding_floor,
)
from kalman.claims.registry import Claim, Outcome, check
from kalman.errors import ClaimsError
from kalman.latex.plain_text import read_number
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["decide_initial_rotation", "decide_symmetry_broken", "printed_degrees"]


def _numbers(data: Mapping[str, object], key: str, claim_id: str) -> tuple[float, ...]:
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    try:
        return tuple(
            float(read_number(p, key, error=ClaimsError))
            for p in str(data[key]).split(",")
            if p.strip()
        )
    except ClaimsError:
        raise ClaimsError(f"{claim_id}: [claim.data] {key} is not a list of numbers") from None


def decide_symmetry_broken(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Mirror error of each shape against the sphere's, and its spread over the shapes.

    The statement breaks "the symmetry of the r = 1 trajectory", the symmetric path the
    section sets the sphere on: that the sphere's path is mirror symmetric (its mirror
    error within the rounding floor of the printed digits, as ``nonmonotone-closed-orbit``
    decides it) is a part of the statement, so at a start or horizon where the sphere's
    path has no such symmetry there is none to break.
    """
    setup = printed_setup(printed, claim_id)
    z0, t_star = setup.initial_state, setup.t_star
    reference = _numbers(data, "reference_ratio", claim_id)[0]
    shapes = _numbers(data, "shapes", claim_id)
    policy = switching_policy(t_star)
    cases, details = [], {}
    for text, t_final in setup.horizon_ends().items():
        runs = {
            r: trajectory_on_grid(system, policy, z0, t_final, shape_parameters(r))
            for r in (reference, *shapes)
        }
        errors = {
            r: mirror_symmetry(run).planar / closure(run).path_length for r, run in runs.items()
        }
        floor = errors[reference]
        sphere = runs[reference]
        rounding = rounding_floor(system, setup, text, shape_parameters(reference))
        details[f"{text}: the sphere's mirror error in the plane, rounding floor"] = [
            f"{mirror_symmetry(sphere).planar:.4g}",
            f"{rounding:.4g}",
        ]
        cases.append(
            Case(
                f"{text}, r = {reference:g}",
                "the symmetry to break: the sphere's mirror error within the rounding floor",
                mirror_symmetry(sphere).planar,
                rounding,
                "<",
                part="the sphere's path symmetric",
            )
        )
        details[f"{text}: mirror error / path length, r = {reference:g} then {list(shapes)}"] = [
            f"{errors[r]:.4g}" for r in (reference, *shapes)
        ]
        for r in shapes:
            cases.append(
                Case(
                    f"{text}, r = {r:g}",
                    "broken: mirror error above the sphere's",
                    errors[r],
                    floor,
                    part="broken",
                )
            )
        spread = max(errors[r] for r in shapes) - min(errors[r] for r in shapes)
        cases.append(
            Case(
                f"{text}, all r",
                "to varying degrees: range over r above the sphere's error",
                spread,
                floor,
                part="to varying degrees",
            )
        )
    floors = [c.threshold for c in cases if c.part == "to varying degrees"]
    conclusion = (
        "the sphere's own mirror error is "
        + ", ".join(f"{f:.2g}" for f in floors)
        + " of its path length over the printed horizons (in that order), the scale each shape "
        "is compared with"
    )
    return sweep_outcome(
        cases,
        conclusion=conclusion,
        method="simulate (DOP853) each shape under the Appendix E policy on a time-symmetric grid; "
        "mirror map (x, y, theta)(t) -> (x(0) + x(T) - x, y, -theta)(T - t), error over the "
        "path length; the sphere's error is the scale",
        details=details,
    )


@check("symmetry_broken_elongated", reader=appendix_e_reader)
def symmetry_broken_elongated(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The sphere's mirror symmetry broken to varying degrees for r > 1."""
    appendix_e_reader(claim, printed)
    return decide_symmetry_broken(swimmer_in_shear(), claim.data, printed, claim.id)


def printed_degrees(
    printed: Sequence[str], claim_id: str = ""
) -> tuple[float, tuple[float, float]]:
    """A printed ``\\SI{30}{\\degree}`` and its tolerances ``(deciding, narrow)``.

    "Approximately 30 degrees" was rounded to a multiple of 10: the deciding tolerance
    is half that grid (5 degrees), the narrow one half a unit in the last digit (0.5);
    see :func:`kalman.checks.policy.approximately`.
    """
    angles = read_given(claim_id, printed, APPENDIX_E).all("heading offset")
    if len(angles) != 1:
        raise ClaimsError(f"{claim_id}: needs one printed angle \\SI{{...}}{{\\degree}}")
    angle = angles[0]
    return float(angle.value), approximately(angle.grids()[0], angle.steps()[0])


def _rotation(run, until: float) -> float:
    """``|theta(t) - theta(0)|`` at the last sample ``t <= until``."""
    theta = run.component("theta")
    k = int(np.searchsorted(run.t, until, side="right") - 1)
    return float(abs(theta[k] - theta[0]))


def decide_initial_rotation(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """The three sub-statements on r = 1.1 and r = 1.7, each under its declared readings.

    S3, "in the latter portion of the motion [the swimmer] is oriented approximately
    30 degrees away from the spherical body", is decided on the sustained reading: the
    mean ``|heading offset|`` over each reading of the latter portion, because the
    sentence states how the swimmer is oriented during a portion of the motion and
    gives it as the cause of the difference in final position, which the heading
    makes over time.  The peak reading (the largest offset over the same portion) is
    computed from the same offsets and reported with its verdict.
    """
    setup = printed_setup(printed, claim_id)
    z0, t_star = setup.initial_state, setup.t_star
    reference = _numbers(data, "reference_ratio", claim_id)[0]
    if len(setup.shapes) != 2:
        raise ClaimsError(
            f"{claim_id}: needs two printed shapes (the overshooting one, then the "
            f"undershooting one), got {len(setup.shapes)}"
        )
    over, under = setup.shapes
    angle, (tolerance, narrow) = printed_degrees(printed, claim_id)
    policy = switching_policy(t_star)
    cases, peaks, narrows, details = [], [], [], {}
    for text, t_final in setup.horizon_ends().items():
        runs = {
            r: trajectory_on_grid(system, policy, z0, t_final, shape_parameters(r))
            for r in (reference, over, under)
        }
        windows = {
            "initial = [0, t*]": t_star,
            "initial = the first u = +1 arc, [0, t* + pi]": t_star + math.pi,
            "initial = the first half, [0, T/2]": t_final / 2,
        }
        for name, until in windows.items():
            turned = _rotation(runs[over], until), _rotation(runs[reference], until)
            cases.append(
                Case(
                    text,
                    f"S1: r = {over:g} turns more than the sphere, {name}",
                    turned[0],
                    turned[1],
                    part="S1",
                )
            )
            details[
                f"{text}: |theta - theta(0)| at the end of {name}, r = {over:g} and {reference:g} (rad)"
            ] = [f"{v:.5g}" for v in turned]
        half = runs[reference].t <= t_final / 2
        share = {r: float(np.mean(runs[r].component("y")[half] > 0)) for r in (reference, under)}
        details[
            f"{text}: fraction of the first half with y > 0, r = {under:g} and {reference:g}"
        ] = [
            f"{share[under]:.4g}",
            f"{share[reference]:.4g}",
        ]
        cases.append(
            Case(
                text,
                f"S2: r = {under:g} enters y > 0 in the first half",
                share[under],
                0.0,
                part="S2 enters",
            )
        )
        cases.append(
            Case(
                text,
                "S2: briefly, less of the first half than the sphere",
                share[under],
                share[reference],
                "<",
                part="S2 briefly",
            )
        )
        t, offset = heading_offsets(system, setup, t_final, reference, under)
        for name, mask in latter_portions(t, t_star, t_final).items():
            if not mask.any():
                continue
            mean, peak = float(np.mean(offset[mask])), float(np.max(offset[mask]))
            details[
                f"{text}: |heading offset| r = {under:g} vs {reference:g} over {name}, "
                "mean and max (deg)"
            ] = [f"{mean:.4g}", f"{peak:.4g}"]
            cases.append(
                Case(
                    text,
                    f"S3: mean |offset| over {name}, |mean - {angle:g} deg| < {tolerance:g} deg",
                    abs(mean - angle),
                    tolerance,
                    "<",
                    part="S3",
                )
            )
            peaks.append(
                Case(
                    text,
                    f"S3 peak: max |offset| over {name}, |max - {angle:g} deg| < {tolerance:g} deg",
                    abs(peak - angle),
                    tolerance,
                    "<",
                    part="S3",
                )
            )
            narrows.append(
                Case(
                    text,
                    f"S3: mean |offset| over {name}, |mean - {angle:g} deg| < {narrow:g} deg",
                    abs(mean - angle),
                    narrow,
                    "<",
                    part="S3",
                )
            )
        details[f"{text}: |heading offset| r = {under:g} vs {reference:g} at t = T (deg)"] = (
            f"{offset[-1]:.4g}"
        )
    details["S3, other reading (the peak offset over the latter portion)"] = other_reading(
        "peak", peaks
    )
    details["S3, narrow tolerance (half a unit in the last printed digit)"] = other_reading(
        "narrow", narrows
    )
    mean_values = [
        float(v[0]) for k, v in details.items() if "|heading offset|" in k and "mean and max" in k
    ]
    peak_values = [
        float(v[1]) for k, v in details.items() if "|heading offset|" in k and "mean and max" in k
    ]
    conclusion = (
        f"the printed offset is {angle:g} deg (rounded to a multiple of {2 * tolerance:g}: "
        f"+-{tolerance:g} deg); the computed |heading offset| of r = {under:g} from the sphere "
        f"averages {min(mean_values):.3g} to {max(mean_values):.3g} deg over the readings of "
        f"'latter portion' and the horizons, and peaks at {max(peak_values):.3g} deg"
    )
    return sweep_outcome(
        cases,
        conclusion=conclusion,
        method="simulate (DOP853) the three shapes under the Appendix E policy; heading turned in each "
        "reading of 'initial', time share with y > 0, mean |heading offset| in each reading of "
        "'latter portion' (sustained reading; the peak reading is reported beside it)",
        details=details,
    )


@check("overshoot_initial_rotation", reader=appendix_e_reader)
def overshoot_initial_rotation(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Initial rotation of r = 1.1, brief y > 0 and 30 degree offset of r = 1.7."""
    appendix_e_reader(claim, printed)
    return decide_initial_rotation(swimmer_in_shear(), claim.data, printed, claim.id)
