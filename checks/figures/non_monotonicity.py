"""``fig:non-monotonicity``: one policy, several shapes (Section 4.2, Appendix E).

(a) the sphere's closed, mirror-symmetric path; (b) the paths for
``r in [1, 2]``; (c) ``r = 1.1`` overshoots the sphere's endpoint; (d)
``r = 1.7`` undershoots it.  Computed over the Appendix E interval
``[0, 3 pi + 2 t*]`` (the one over which the sphere's path closes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kalman.checks.experiments.nonmonotone import NonmonotoneSetup, nonmonotone_setup
from kalman.checks.experiments.robustness import shape_sweep
from kalman.export.figures import FigureSpec, Progress, no_progress

__all__ = ["FIGURE", "NonMonotonicityData", "non_monotonicity_data"]

#: the shapes of panel (b)
SWEEP = tuple(np.linspace(1.0, 2.0, 21))

#: the shapes highlighted in panels (c) and (d)
HIGHLIGHTED = (1.1, 1.7)


@dataclass(frozen=True)
class NonMonotonicityData:
    """The plotted paths.

    Attributes
    ----------
    t : numpy.ndarray
        Times, shape ``(m,)``.
    reference : numpy.ndarray
        ``(x, y)`` of the sphere, shape ``(m, 2)``.
    aspect_ratios : numpy.ndarray
        Shapes of panel (b), shape ``(k,)``.
    sweep : numpy.ndarray
        ``(x, y)`` for every shape of panel (b), shape ``(k, m, 2)``.
    highlighted_ratios : numpy.ndarray
        The shapes of panels (c) and (d), shape ``(2,)``.
    highlighted : numpy.ndarray
        Their ``(x, y)``, shape ``(2, m, 2)``.
    """

    t: np.ndarray
    reference: np.ndarray
    aspect_ratios: np.ndarray
    sweep: np.ndarray
    highlighted_ratios: np.ndarray
    highlighted: np.ndarray


def non_monotonicity_data(
    setup: NonmonotoneSetup | None = None,
    t_final: float | None = None,
    aspect_ratios: Sequence[float] = SWEEP,
    highlighted: Sequence[float] = HIGHLIGHTED,
    reference_ratio: float = 1.0,
    progress: Progress = no_progress,
) -> NonMonotonicityData:
    """Paths of ``setup`` (default: Appendix E) for the reference, the sweep and two highlighted shapes.

    ``t_final`` defaults to ``setup.t_final_appendix``.
    """
    setup = nonmonotone_setup() if setup is None else setup
    T = setup.t_final_appendix if t_final is None else t_final
    args = (setup.system, setup.control, setup.initial_state, T)
    xy = list(setup.system.state_indices(("x", "y")))
    progress(0, 3)
    reference = shape_sweep(*args, [reference_ratio])
    progress(1, 3)
    sweep = shape_sweep(*args, aspect_ratios)
    progress(2, 3)
    marked = shape_sweep(*args, highlighted)
    progress(3, 3)
    return NonMonotonicityData(
        t=reference.t,
        reference=reference.z[0][:, xy],
        aspect_ratios=sweep.aspect_ratios,
        sweep=sweep.z[:, :, xy],
        highlighted_ratios=marked.aspect_ratios,
        highlighted=marked.z[:, :, xy],
    )


def _compute(progress: Progress) -> NonMonotonicityData:
    return non_monotonicity_data(progress=progress)


def _arrowhead(ax, path: np.ndarray, color: str) -> None:
    """An arrowhead showing the direction of traversal, a quarter of the way along."""
    k = len(path) // 4
    ax.annotate(
        "",
        xy=path[k + 1],
        xytext=path[k],
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 0},
    )


def _draw(data: NonMonotonicityData):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 7.0))
    axes = fig.subplots(2, 2)
    grey = "0.6"
    panels = {
        "a": (axes[0, 0], [], "r = 1"),
        "b": (axes[0, 1], list(range(len(data.aspect_ratios))), "r in [1, 2]"),
        "c": (axes[1, 0], None, f"r = {data.highlighted_ratios[0]:g}"),
        "d": (axes[1, 1], None, f"r = {data.highlighted_ratios[1]:g}"),
    }
    for label, (ax, indices, title) in panels.items():
        (ref,) = ax.plot(*data.reference.T, color=grey, lw=2.0, zorder=1)
        ref.set_gid("reference")
        if label == "b":
            for k in indices:
                (line,) = ax.plot(*data.sweep[k].T, color="black", lw=0.8, zorder=2)
                line.set_gid(f"sweep-{k}")
        elif label in ("c", "d"):
            k = 0 if label == "c" else 1
            (line,) = ax.plot(*data.highlighted[k].T, color="black", lw=1.2, zorder=2)
            line.set_gid(f"highlighted-{k}")
            _arrowhead(ax, data.highlighted[k], "black")
        else:
            _arrowhead(ax, data.reference, grey)
        start = ax.scatter(*data.reference[0], s=40, color=grey, zorder=3)
        start.set_gid("start")
        ax.set_title(f"({label}) {title}", loc="left")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_aspect("equal", adjustable="datalim")
    fig.tight_layout()
    return fig


FIGURE = FigureSpec(
    name="non_monotonicity",
    label="fig:non-monotonicity",
    caption="Paths under the Appendix E policy over [0, 3 pi + 2 t*]: the sphere (grey), "
    "r in [1, 2], r = 1.1 (overshoot) and r = 1.7 (undershoot), simulated with kalman.simulation.simulate",
    compute=_compute,
    draw=_draw,
)
