"""The sweeps behind three numerical verdicts, drawn from the data their checks decide on.

(a) ``robustness-asymmetry``: the ``x``-spread ratio (b)/(a) of Figure 3 along
``y``, one curve per declared initial heading, with the panel-against-panel
threshold 1 and the printed level ``y = 1.4``.  (b) ``orientation-min-time``:
the certified minimal time against ``theta_f`` under both heading readings
(modulo ``2 pi`` and modulo ``pi``).  Both use the same functions as the checks
(:func:`~kalman.checks.figures.care_needed.asymmetry_profile`,
:func:`~kalman.checks.figures.orientation.times_modulo`) and the declared
ranges of the registered claims.  (c) ``noise-amplification``: both readings of
the amplification (ratio of ``sigma_e`` and of ``sigma_e^2``, exact finite-``D``
sphere spreads and the exact limit) against the printed 65 % and its declared
tolerances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.checks.figures import care_needed, orientation
from kalman.claims.registry import load_registry
from kalman.export.figures import FigureSpec, Progress, no_progress

__all__ = ["DecisionData", "FIGURE", "decision_data"]


def _declared(claim_id: str, key: str) -> list[tuple[str, float]]:
    text = str(load_registry().get(claim_id).data[key])
    return [(p.strip(), float(sp.sympify(p))) for p in text.split(",") if p.strip() != "literal"]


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
    diffusions : numpy.ndarray, shape ``(K,)``
        The ``D`` of fig:amplification e.
    sigma_amplification, variance_amplification : numpy.ndarray, shape ``(K,)``
        ``sigma_e`` ratio - 1 and ``sigma_e^2`` ratio - 1 (exact finite-``D`` sphere spreads).
    limits : tuple of float
        The same two readings in the exact limit ``D -> 0``.
    printed, tolerances : float, tuple of float
        The printed 65 % and its tolerances (half the grid it was rounded to, half its
        last digit).
    """

    headings: tuple[str, ...]
    levels: np.ndarray
    spread_ratios: np.ndarray
    crossing_level: float
    periods: tuple[str, ...]
    theta_f: tuple[np.ndarray, ...]
    minimum_times: tuple[np.ndarray, ...]
    figure3_range: float
    diffusions: np.ndarray
    sigma_amplification: np.ndarray
    variance_amplification: np.ndarray
    limits: tuple[float, float]
    printed: float
    tolerances: tuple[float, ...]


def _noise_readings() -> tuple:
    """Both readings of the amplification, exact, at the figure's ``D`` and as ``D -> 0``."""
    from kalman.checks.experiments.noise_setup import (
        DIFFUSIONS,
        paper_noise_setting,
        paper_small_noise_amplification,
    )
    from kalman.stochastic.small_noise import sphere_spread

    setting = paper_noise_setting()
    ratios = np.array(
        [
            sphere_spread(setting.flow, setting.z0[2], setting.t_end, d)
            / sphere_spread(setting.still, setting.z0[2], setting.t_end, d)
            for d in DIFFUSIONS
        ]
    )
    exact = paper_small_noise_amplification()
    limit = float(sp.N(exact.factor, 30))
    from kalman.checks.noise import printed_setting

    claim = load_registry().get("noise-amplification")
    printed = printed_setting(claim.printed_latex, claim.id)
    return (
        np.array(DIFFUSIONS),
        ratios - 1,
        ratios**2 - 1,
        (limit - 1, limit**2 - 1),
        float(printed["amplification"]),
        tuple(float(t) for t in printed["tolerances"]),
    )


def decision_data(progress: Progress = no_progress) -> DecisionData:
    """The sweeps of the two claims over their declared ranges."""
    lo, hi, count = (v for _, v in _declared("robustness-asymmetry", "levels"))
    height = care_needed.DEFAULT_SETUP.target[1]  # the levels are fractions of the target's y
    levels = np.linspace(lo * height, hi * height, int(count))
    headings = _declared("robustness-asymmetry", "initial_headings")
    ratios = []
    for _, heading in headings:
        profile = care_needed.asymmetry_profile(heading, levels, progress)
        ratios.append(profile.spread_b / profile.spread_a)
    (r_text, r), *_ = _declared("orientation-min-time", "aspect_ratios")
    family = orientation.orientation_solutions(r, progress=progress)
    times = np.array([s.T for s in family.solutions])
    periods = _declared("orientation-min-time", "heading_readings")  # the modulo readings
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
        **dict(
            zip(
                (
                    "diffusions",
                    "sigma_amplification",
                    "variance_amplification",
                    "limits",
                    "printed",
                    "tolerances",
                ),
                _noise_readings(),
            )
        ),
    )


def draw(data: DecisionData):
    """(a) spread ratio along ``y`` per heading; (b) minimal time against ``theta_f`` per reading."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(15, 4.4))
    ax_a, ax_b, ax_c = fig.subplots(1, 3)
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
    for values, limit, label, gid in (
        (data.sigma_amplification, data.limits[0], r"$\sigma_e$ ratio $- 1$", "sigma"),
        (data.variance_amplification, data.limits[1], r"$\sigma_e^2$ ratio $- 1$", "variance"),
    ):
        (line,) = ax_c.semilogx(data.diffusions, 100 * values, marker=".", label=label, gid=gid)
        ax_c.axhline(100 * limit, color=line.get_color(), lw=0.7, ls=":", gid=f"{gid}-limit")
    for k, tol in enumerate(sorted(data.tolerances, reverse=True)):
        ax_c.axhspan(
            100 * (data.printed - tol),
            100 * (data.printed + tol),
            color="0.85",
            alpha=0.5,
            gid=f"band-{k}",
        )
    ax_c.set_xlabel("$D$")
    ax_c.set_ylabel("amplification (%)")
    ax_c.set_title(
        f"(c) Section 4.3: printed {100 * data.printed:g} % and its readings",
        loc="left",
        fontsize=9,
    )
    ax_c.legend(fontsize=7)
    return fig


FIGURE = FigureSpec(
    name="decisions",
    label="fig:decisions",
    caption=(
        "The sweeps behind three verdicts: (a) the x-spread ratio (b)/(a) of Figure 3 along y for "
        "each declared initial heading (threshold 1, printed level y = 1.4 dotted); (b) the "
        "certified minimal time of Appendix D against theta_f under both heading readings; (c) the "
        "flow's amplification of sigma_e and of sigma_e^2 (exact, finite D; dotted: D -> 0) "
        "against the printed 65 % and the declared tolerances (bands)."
    ),
    compute=decision_data,
    draw=draw,
)
