"""``fig:amplification``: rotational noise amplified by the square-wave flow (Section 4.3).

(a)--(d) 100 Euler--Maruyama paths of a sphere from ``(0, 0, pi/4)`` over
``[0, 5 pi]`` with (dash-dotted) and without (solid) the flow of
``eq:noisy_flow``, at four values of ``D`` (the first is 0), endpoints marked;
(e) ``sigma_e`` of ``eq:sigma_e`` from 1000 paths per case against ``D`` with
95 % intervals, and the small-noise asymptotes ``sqrt(c D)`` of
:mod:`kalman.stochastic.small_noise`; (f) the ratio of the two spreads with its paired
95 % interval, the exact finite-``D`` ratio of the sphere and the exact
small-noise factor.  Panel (f) is ours: the paper states the ratio in the text.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.checks.experiments.amplification import amplification_table
from kalman.checks.experiments.noise_setup import (
    BASE_SEED,
    DIFFUSIONS,
    paper_noise_setting,
    paper_small_noise_amplification,
)
from kalman.export.figures import FigureSpec, Progress, no_progress
from kalman.stochastic.small_noise import sphere_spread

__all__ = ["FIGURE", "PANEL_DIFFUSIONS", "AmplificationData", "amplification_data"]

#: ``D`` of panels (a)--(d)
PANEL_DIFFUSIONS = (0.0, 1e-3, 1e-2, 1e-1)

#: seed of the paths of panel ``k`` (both cases share it)
PANEL_SEED = 4300

#: paths per case in panels (a)--(d), and the storage stride in steps
PANEL_PATHS = 100
PANEL_STRIDE = 20

#: colours of the endpoints without and with flow, as in the paper's caption
COLOURS = {"still": "tab:blue", "flow": "tab:red"}


@dataclass(frozen=True)
class AmplificationData:
    """The plotted data of ``fig:amplification``.

    Attributes
    ----------
    panel_diffusion : numpy.ndarray
        ``D`` of panels (a)--(d), shape ``(4,)``.
    times : numpy.ndarray
        Stored times of the paths, shape ``(k,)``.
    flow_paths, still_paths : numpy.ndarray
        ``(x, y)`` along the paths, shape ``(4, k, paths, 2)``.
    diffusion : numpy.ndarray
        ``D`` of panel (e), shape ``(m,)``.
    sigma_flow, sigma_still : numpy.ndarray
        ``sigma_e`` and its interval, shape ``(m, 3)`` (estimate, low, high).
    ratio : numpy.ndarray
        ``sigma_flow / sigma_still`` and its interval, shape ``(m, 3)``.
    curve_diffusion : numpy.ndarray
        ``D`` of the exact curves, shape ``(p,)``.
    asymptote_flow, asymptote_still : numpy.ndarray
        ``sqrt(c D)`` with the exact small-noise coefficients ``c``, shape ``(p,)``.
    exact_ratio : numpy.ndarray
        The exact finite-``D`` ratio of the sphere, shape ``(p,)``.
    small_noise_factor : numpy.ndarray
        The exact limit ``D -> 0`` of the ratio, shape ``()``.
    step_effect : numpy.ndarray
        Relative change of ``sigma_e`` when the step is halved, shape ``(m,)``.
    """

    panel_diffusion: np.ndarray
    times: np.ndarray
    flow_paths: np.ndarray
    still_paths: np.ndarray
    diffusion: np.ndarray
    sigma_flow: np.ndarray
    sigma_still: np.ndarray
    ratio: np.ndarray
    curve_diffusion: np.ndarray
    asymptote_flow: np.ndarray
    asymptote_still: np.ndarray
    exact_ratio: np.ndarray
    small_noise_factor: np.ndarray
    step_effect: np.ndarray


def amplification_data(
    panel_diffusions: Sequence[float] = PANEL_DIFFUSIONS,
    diffusions: Sequence[float] = DIFFUSIONS,
    *,
    n_paths: int = 1000,
    panel_paths: int = PANEL_PATHS,
    curve_points: int = 61,
    progress: Progress = no_progress,
) -> AmplificationData:
    """Compute every panel of ``fig:amplification`` with the library (defaults: the paper's)."""
    setting = paper_noise_setting()
    total = len(panel_diffusions) + len(diffusions) + 1
    panels = []
    for k, d in enumerate(panel_diffusions):
        pair = [
            setting.ensemble(w, d, panel_paths, PANEL_SEED + k, store_every=PANEL_STRIDE)
            for w in (True, False)
        ]
        panels.append(pair)
        progress(k + 1, total)
    times = panels[0][0].times
    done = len(panel_diffusions)

    def step(i: int, _: int) -> None:
        progress(done + i, total)

    table = amplification_table(
        diffusions, n_paths=n_paths, setting=setting, base_seed=BASE_SEED, progress=step
    )
    exact = paper_small_noise_amplification()
    c_flow = float(sp.N(exact.with_flow.spread_coefficient, 20))
    c_still = float(sp.N(exact.without_flow.spread_coefficient, 20))
    lo, hi = math.log10(min(diffusions)), math.log10(max(diffusions))
    curve = np.logspace(lo, hi, curve_points)
    theta0 = setting.z0[2]
    finite = np.array(
        [
            sphere_spread(setting.flow, theta0, setting.t_end, d)
            / sphere_spread(setting.still, theta0, setting.t_end, d)
            for d in curve
        ]
    )
    progress(total, total)

    def xy(ensemble) -> np.ndarray:
        return np.stack([ensemble.path_component("x"), ensemble.path_component("y")], axis=-1)

    def triple(s) -> list[float]:
        return [s.sigma, s.low, s.high]

    return AmplificationData(
        panel_diffusion=np.array(panel_diffusions, dtype=float),
        times=times,
        flow_paths=np.stack([xy(p[0]) for p in panels]),
        still_paths=np.stack([xy(p[1]) for p in panels]),
        diffusion=table.diffusion,
        sigma_flow=np.array([triple(r.with_flow) for r in table.rows]),
        sigma_still=np.array([triple(r.without_flow) for r in table.rows]),
        ratio=np.array([[r.ratio.value, r.ratio.low, r.ratio.high] for r in table.rows]),
        curve_diffusion=curve,
        asymptote_flow=np.sqrt(c_flow * curve),
        asymptote_still=np.sqrt(c_still * curve),
        exact_ratio=finite,
        small_noise_factor=np.array(float(sp.N(exact.factor, 20))),
        step_effect=np.array([r.step_effect for r in table.rows]),
    )


def _compute(progress: Progress) -> AmplificationData:
    return amplification_data(progress=progress)


def _paths_panel(ax, data: AmplificationData, k: int) -> None:
    from matplotlib.collections import LineCollection

    for case, paths, style in (
        ("still", data.still_paths[k], "solid"),
        ("flow", data.flow_paths[k], "dashdot"),
    ):
        lines = LineCollection(
            list(np.swapaxes(paths, 0, 1)), colors="0.45", linewidths=0.5, linestyles=style
        )
        lines.set_gid(f"paths-{case}-{k}")
        ax.add_collection(lines)
        ends = ax.scatter(*paths[-1].T, s=6, color=COLOURS[case], zorder=3)
        ends.set_gid(f"ends-{case}-{k}")
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"({'abcd'[k]}) D = {data.panel_diffusion[k]:g}", loc="left")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def _with_band(ax, x: np.ndarray, triple: np.ndarray, colour: str, gid: str, label: str):
    (line,) = ax.plot(x, triple[:, 0], "o", color=colour, ms=4, label=label)
    line.set_gid(gid)
    bars = ax.vlines(x, triple[:, 1], triple[:, 2], color=colour, lw=1.0)
    bars.set_gid(f"{gid}-interval")


def _draw(data: AmplificationData):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13.0, 7.5))
    axes = fig.subplots(2, 3)
    for k, ax in enumerate((axes[0, 0], axes[0, 1], axes[1, 0], axes[1, 1])):
        _paths_panel(ax, data, k)
    ax_e, ax_f = axes[0, 2], axes[1, 2]
    _with_band(ax_e, data.diffusion, data.sigma_flow, COLOURS["flow"], "sigma-flow", "flow")
    _with_band(ax_e, data.diffusion, data.sigma_still, COLOURS["still"], "sigma-still", "no flow")
    for gid, values, colour in (
        ("asymptote-flow", data.asymptote_flow, COLOURS["flow"]),
        ("asymptote-still", data.asymptote_still, COLOURS["still"]),
    ):
        (line,) = ax_e.plot(data.curve_diffusion, values, "--", color=colour, lw=1.0)
        line.set_gid(gid)
    ax_e.set_xscale("log")
    ax_e.set_yscale("log")
    ax_e.set_xlabel("D")
    ax_e.set_ylabel("sigma_e")
    ax_e.set_title("(e)", loc="left")
    ax_e.legend()
    _with_band(ax_f, data.diffusion, data.ratio, "black", "ratio", "Monte Carlo")
    (line,) = ax_f.plot(data.curve_diffusion, data.exact_ratio, "-", color="0.5", label="exact")
    line.set_gid("exact-ratio")
    limit = float(data.small_noise_factor)
    (line,) = ax_f.plot(
        data.curve_diffusion[[0, -1]], [limit, limit], ":", color="black", label="D -> 0"
    )
    line.set_gid("small-noise-factor")
    ax_f.set_xscale("log")
    ax_f.set_xlabel("D")
    ax_f.set_ylabel("sigma_e(flow) / sigma_e(no flow)")
    ax_f.set_title("(f)", loc="left")
    ax_f.legend()
    fig.tight_layout()
    return fig


FIGURE = FigureSpec(
    name="amplification",
    label="fig:amplification",
    caption="Sphere with rotational noise, with and without the square-wave flow: 100 paths at "
    "D = 0, 1e-3, 1e-2, 1e-1 (a-d); sigma_e from 1000 paths per D with small-noise asymptotes "
    "(e); the ratio with the exact finite-D curve and the exact D -> 0 factor (f)",
    compute=_compute,
    draw=_draw,
)
