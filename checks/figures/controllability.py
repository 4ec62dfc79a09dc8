"""``fig:controllability``: clouds of perturbed trajectories (Section 3, Appendix C).

Deviations ``z(t) - zbar(t)`` under 100 seeded Appendix C controls:
(a) in ``(x, y)`` and (b) in ``(x, y, theta)`` around ``ubar = 0`` from
``(0, 0, pi/4)`` (inset of (a): the paths themselves); (d) and (e) in
``(x, y)`` from ``(0, 0, pi/2)`` and ``(0, 0, 0)``; (c) the paths and (f) the
deviations in ``(x, y, theta)`` around ``ubar = 20`` from ``(0, 0, pi/4)``.
The paper states neither the final time nor the shape; we use ``T = 1`` and
``r = 2``, as in the claim ``controllability-clouds``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from kalman.checks.experiments.clouds import Cloud, controllability_cloud
from kalman.checks.experiments.clouds_setup import APPENDIX_C_AMPLITUDE, APPENDIX_C_FREQUENCIES
from kalman.export.figures import FigureSpec, Progress, no_progress
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["CASES", "FIGURE", "ControllabilityData", "controllability_data"]

#: case name -> (reference control, initial angle)
CASES = {
    "rest_quarter": (0.0, math.pi / 4),
    "rest_half": (0.0, math.pi / 2),
    "rest_zero": (0.0, 0.0),
    "shear_quarter": (20.0, math.pi / 4),
}


@dataclass(frozen=True)
class ControllabilityData:
    """The plotted clouds.

    Attributes
    ----------
    t : numpy.ndarray
        Times, shape ``(m,)``.
    references : numpy.ndarray
        ``zbar`` for each case of :data:`CASES` in order, shape ``(4, m, 3)``.
    perturbed : numpy.ndarray
        ``z`` for each case and control, shape ``(4, k, m, 3)``.
    """

    t: np.ndarray
    references: np.ndarray
    perturbed: np.ndarray

    def deviations(self, case: str) -> np.ndarray:
        """``z(t) - zbar(t)`` of one case, shape ``(k, m, 3)``."""
        i = list(CASES).index(case)
        return self.perturbed[i] - self.references[i][None]


def controllability_data(
    system: ControlSystem | None = None,
    aspect_ratio: float = 2.0,
    t_final: float = 1.0,
    count: int = 100,
    seed: int = 0,
    amplitude: float = APPENDIX_C_AMPLITUDE,
    progress: Progress = no_progress,
) -> ControllabilityData:
    """The four clouds of :data:`CASES` (default: the paper's swimmer, eq. (2))."""
    system = swimmer_in_shear() if system is None else system
    parameters = shape_parameters(aspect_ratio)
    clouds: list[Cloud] = []
    progress(0, len(CASES))
    for k, (ubar, theta0) in enumerate(CASES.values()):
        clouds.append(
            controllability_cloud(
                system,
                (0.0, 0.0, theta0),
                ubar,
                parameters,
                t_final=t_final,
                count=count,
                seed=seed,
                amplitude=amplitude,
                frequencies=APPENDIX_C_FREQUENCIES,
            )
        )
        progress(k + 1, len(CASES))
    return ControllabilityData(
        t=clouds[0].t,
        references=np.stack([c.reference for c in clouds]),
        perturbed=np.stack([c.perturbed for c in clouds]),
    )


def _compute(progress: Progress) -> ControllabilityData:
    return controllability_data(progress=progress)


def _planar(ax, deviations: np.ndarray, title: str) -> None:
    for k, curve in enumerate(deviations):
        (line,) = ax.plot(curve[:, 0], curve[:, 1], color="0.6", lw=0.5)
        line.set_gid(f"deviation-{k}")
    ends = ax.scatter(deviations[:, -1, 0], deviations[:, -1, 1], s=6, color="black", zorder=3)
    ends.set_gid("endpoints")
    ax.set_xlabel("x - xbar")
    ax.set_ylabel("y - ybar")
    ax.set_aspect("equal", adjustable="datalim")  # a thin cloud must look thin
    ax.set_title(title, loc="left")


def _spatial(ax, deviations: np.ndarray, title: str, equal: bool) -> None:
    for k, curve in enumerate(deviations):
        (line,) = ax.plot(curve[:, 0], curve[:, 1], curve[:, 2], color="0.6", lw=0.5)
        line.set_gid(f"deviation-{k}")
    end = deviations[:, -1]
    ends = ax.scatter(end[:, 0], end[:, 1], end[:, 2], s=6, color="black")
    ends.set_gid("endpoints")
    ax.set_xlabel("x - xbar")
    ax.set_ylabel("y - ybar")
    ax.set_zlabel("theta - thetabar")
    if equal:  # a flat cloud must look flat
        ax.set_aspect("equal")
    ax.set_title(title, loc="left")


def _paths(ax, reference: np.ndarray, perturbed: np.ndarray) -> None:
    for k, path in enumerate(perturbed):
        (line,) = ax.plot(path[:, 0], path[:, 1], color="0.6", lw=0.5)
        line.set_gid(f"path-{k}")
    (ref,) = ax.plot(reference[:, 0], reference[:, 1], color="red", lw=1.0)
    ref.set_gid("reference")


def _draw(data: ControllabilityData):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.0, 7.5))
    names = list(CASES)
    ax_a = fig.add_subplot(2, 3, 1)
    _planar(ax_a, data.deviations("rest_quarter"), "(a) ubar = 0, theta0 = pi/4")
    inset = ax_a.inset_axes((0.62, 0.62, 0.35, 0.35))
    i = names.index("rest_quarter")
    _paths(inset, data.references[i], data.perturbed[i])
    inset.set_gid("inset")
    inset.tick_params(labelsize=6)
    ax_b = fig.add_subplot(2, 3, 2, projection="3d")
    _spatial(ax_b, data.deviations("rest_quarter"), "(b) ubar = 0, theta0 = pi/4", True)
    ax_c = fig.add_subplot(2, 3, 3)
    j = names.index("shear_quarter")
    _paths(ax_c, data.references[j], data.perturbed[j])
    ax_c.set_xlabel("x")
    ax_c.set_ylabel("y")
    ax_c.set_aspect("equal", adjustable="datalim")
    ax_c.set_title("(c) ubar = 20, theta0 = pi/4", loc="left")
    _planar(fig.add_subplot(2, 3, 4), data.deviations("rest_half"), "(d) ubar = 0, theta0 = pi/2")
    _planar(fig.add_subplot(2, 3, 5), data.deviations("rest_zero"), "(e) ubar = 0, theta0 = 0")
    ax_f = fig.add_subplot(2, 3, 6, projection="3d")
    _spatial(ax_f, data.deviations("shear_quarter"), "(f) ubar = 20, theta0 = pi/4", False)
    fig.tight_layout()
    return fig


FIGURE = FigureSpec(
    name="controllability",
    label="fig:controllability",
    caption="z - zbar under 100 seeded Appendix C controls (T = 1, r = 2): ubar = 0 from "
    "theta0 = pi/4 (a, b), pi/2 (d), 0 (e); ubar = 20 from pi/4 (c paths, f deviations)",
    compute=_compute,
    draw=_draw,
)
