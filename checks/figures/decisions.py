"""The sweeps behind two numerical verdicts, drawn from the data their checks decide on.

(a) ``robustness-asymmetry``: the ``x``-spread ratio (b)/(a) of Figure 3 along
``y``, one curve per declared initial heading, with the panel-against-panel
threshold 1 and the printed level ``y = 1.4``.  (b) ``orientation-min-time``:
the certified minimal time against ``theta_f`` under both heading readings
(modulo ``2 pi`` and modulo ``pi``).  Both use the same functions as the checks
(:func:`~kalman.checks.figures.care_needed.asymmetry_profile`,
:func:`~kalman.checks.figures.orientation.times_modulo`) and the declared
ranges of the registered claims.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp
from kalman.checks.figures import FigureSpec, Progress, care_needed, no_progress, orientation

from kalman.claims.registry import load_registry

__all__ = ["DecisionData", "FIGURE", "decision_data"]


def _declared(claim_id: str, key: str) -> list[tuple[str, float]]:
    text = str(load_registry().get(claim_id).data[key])
    return [(p.strip(), float(sp.sympify(p))) for p in text.split(",")]


@dataclass(frozen=True)
class DecisionData:
    """The plotted sweeps.

    Attributes
    ----------
    headings : tuple of str
        The declared initial headings of Figure 3 (as written in the claim).
    levels : numpy.ndarray, shape ``(L,)``
    spread_ratios : numpy.ndarray, shape ``(H, L)``
        ``x``-spread (b)/(a) at each level, per heading.
    crossing_level : float
    periods : tuple of str
        The heading readings of Appendix D.
    theta_f : tuple of numpy.ndarray
        The final orientations of each reading.
    minimum_times : tuple of numpy.ndarray
        The minimal times of each reading.
    figure3_range : float
        The relative range of Figure 3's minimal times (the comparison of panel b).
    """

    headings: tuple[str, ...]
    levels: np.ndarray
    spread_ratios: np.ndarray
    crossing_level: float
    periods: tuple[str, ...]
    theta_f: tuple[np.ndarray, ...]
    minimum_times: tuple[np.ndarray, ...]
    figure3_range: float


def decision_data(progress: Progress = no_progress) -> DecisionData:
    """The sweeps of the two claims over their declared ranges."""
    lo, hi, count = (v for _, v in _declared("robustness-asymmetry", "levels"))
    levels = np.linspace(lo, hi, int(count))
    headings = _declared("robustness-asymmetry", "initial_headings")
    ratios = []
    for _, heading in headings:
        profile = care_needed.asymmetry_profile(heading, levels, progress)
        ratios.append(profile.spread_b / profile.spread_a)
    (r_text, r), *_ = _declared("orientation-min-time", "aspect_ratios")
    family = orientation.orientation_solutions(r, progress=progress)
    times = np.array([s.T for s in family.solutions])
    periods = _declared("orientation-min-time", "heading_periods")
    chosen = [
        orientation.times_modulo(np.array(orientation.HEADINGS), times, p) for _, p in periods
    ]
    figure3 = np.array([s.T for s in care_needed.care_needed_solutions().solutions])
    return DecisionData(
        headings=tuple(t for t, _ in headings),
        levels=levels,
        spread_ratios=np.array(ratios),
        crossing_level=care_needed.CROSSING_LEVEL,
        periods=tuple(t for t, _ in periods),
        theta_f=tuple(c[0] for c in chosen),
        minimum_times=tuple(c[1] for c in chosen),
        figure3_range=float((figure3.max() - figure3.min()) / figure3.min()),
    )


def draw(data: DecisionData):
    """(a) spread ratio along ``y`` per heading; (b) minimal time against ``theta_f`` per reading."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.4))
    ax_a, ax_b = fig.subplots(1, 2)
    for i, heading in enumerate(data.headings):
        ax_a.semilogy(
            data.levels,
            data.spread_ratios[i],
            marker=".",
            label=rf"$\theta_0 = {heading}$",
            gid=f"ratio-{i}",
        )
    ax_a.axhline(1.0, color="k", lw=0.8, ls="--", gid="threshold")
    ax_a.axvline(data.crossing_level, color="0.6", lw=0.8, ls=":", gid="level")
    ax_a.set_xlabel("$y$")
    ax_a.set_ylabel("x-spread (b)/(a)")
    ax_a.set_title("(a) Figure 3: panel (b) against panel (a)", loc="left", fontsize=9)
    ax_a.legend(fontsize=7)
    for i, period in enumerate(data.periods):
        ax_b.plot(
            data.theta_f[i] / math.pi,
            data.minimum_times[i],
            marker="o",
            label=rf"$\theta_f$ modulo {period}",
            gid=f"times-{i}",
        )
    ax_b.set_xlabel(r"$\theta_f / \pi$")
    ax_b.set_ylabel("minimal time")
    ax_b.set_title(
        f"(b) Appendix D (Figure 3's relative range: {data.figure3_range:.2g})",
        loc="left",
        fontsize=9,
    )
    ax_b.legend(fontsize=7)
    return fig


FIGURE = FigureSpec(
    name="decisions",
    label="fig:decisions",
    caption=(
        "The sweeps behind two verdicts: (a) the x-spread ratio (b)/(a) of Figure 3 along y for "
        "each declared initial heading (threshold 1, printed level y = 1.4 dotted); (b) the "
        "certified minimal time of Appendix D against theta_f under both heading readings."
    ),
    compute=decision_data,
    draw=draw,
)
