"""``fig:leish``: a Leishmania steered by a shear flow with finite response times (Appendix A).

(a) dimensional paths under the same switching policy with response times
of 1, 10 and 50 ms, with the positions at the switching times (red) and
after 1 s (black) and a caricature of the cell at its start; (b) the three
shear-rate controls, the switching times marked in red.  The policy is ours
(:data:`kalman.checks.experiments.response.POLICY_SWITCH_TIMES`, :data:`~kalman.checks.experiments.response.POLICY_LEVELS`):
the paper does not print it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kalman.checks.experiments.leishmania import (
    LEISHMANIA_ASPECT_RATIO,
    LEISHMANIA_SCALES,
    POLICY_INITIAL_ANGLE,
    POLICY_LEVELS,
    POLICY_RAMPS,
    POLICY_SWITCH_TIMES,
)
from kalman.checks.experiments.response import Scales, ramped_switching, response_time_study
from kalman.export.figures import FigureSpec, Progress, no_progress
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["FIGURE", "LeishmaniaData", "leishmania_data"]

#: colours of the three response times, as in the paper's description (blue, yellow, green)
COLOURS = ("tab:blue", "gold", "tab:green")


@dataclass(frozen=True)
class LeishmaniaData:
    """The plotted paths and controls (dimensional: um, s, 1/s).

    Attributes
    ----------
    ramps : numpy.ndarray
        Response times, shape ``(k,)``.
    t : numpy.ndarray
        Sample times, shape ``(m,)``.
    positions : numpy.ndarray
        Paths, shape ``(k, m, 2)``.
    switch_positions : numpy.ndarray
        Positions at the switching times, shape ``(k, s, 2)``.
    control_times, control_values : numpy.ndarray
        The piecewise-linear shear rates through their knots, from ``0`` to the
        duration, shape ``(k, q)``.
    switch_times, switch_levels : numpy.ndarray
        Switching times and the shear rate there, shape ``(s,)``.
    body : numpy.ndarray
        Outline of the cell at its start, shape ``(p, 2)``.
    """

    ramps: np.ndarray
    t: np.ndarray
    positions: np.ndarray
    switch_positions: np.ndarray
    control_times: np.ndarray
    control_values: np.ndarray
    switch_times: np.ndarray
    switch_levels: np.ndarray
    body: np.ndarray


def _outline(length: float, aspect_ratio: float, angle: float, points: int = 61) -> np.ndarray:
    """An ellipse of major axis ``length`` and aspect ratio ``aspect_ratio``, centred at 0."""
    s = np.linspace(0.0, 2 * np.pi, points)
    a, b = length / 2, length / (2 * aspect_ratio)
    c, d = np.cos(angle), np.sin(angle)
    return np.column_stack(
        (a * np.cos(s) * c - b * np.sin(s) * d, a * np.cos(s) * d + b * np.sin(s) * c)
    )


def leishmania_data(
    system: ControlSystem | None = None,
    switch_times: Sequence[float] = POLICY_SWITCH_TIMES,
    levels: Sequence[float] = POLICY_LEVELS,
    ramps: Sequence[float] = POLICY_RAMPS,
    initial_angle: float = POLICY_INITIAL_ANGLE,
    duration: float = 1.0,
    scales: Scales = LEISHMANIA_SCALES,
    aspect_ratio: float = LEISHMANIA_ASPECT_RATIO,
    progress: Progress = no_progress,
) -> LeishmaniaData:
    """Paths and controls of :func:`kalman.checks.experiments.response.response_time_study` (default: Appendix A)."""
    system = swimmer_in_shear() if system is None else system
    progress(0, 1)
    study = response_time_study(
        system,
        switch_times,
        levels,
        ramps,
        (0.0, 0.0, initial_angle),
        duration,
        scales,
        shape_parameters(aspect_ratio),
        max_shear=10.0,
    )
    progress(1, 1)
    controls = [ramped_switching(switch_times, levels, ramp) for ramp in study.ramps]
    times = [np.array((0.0, *c.knots, duration)) for c in controls]
    return LeishmaniaData(
        ramps=study.ramps,
        t=study.runs[0].t,
        positions=np.stack([run.position for run in study.runs]),
        switch_positions=np.stack([study.switch_positions(i) for i in range(len(study.runs))]),
        control_times=np.stack(times),
        control_values=np.stack([np.asarray(c(t)) for c, t in zip(controls, times)]),
        switch_times=study.switch_times,
        switch_levels=np.asarray(controls[0](study.switch_times)),
        body=_outline(scales.length, aspect_ratio, initial_angle),
    )


def _compute(progress: Progress) -> LeishmaniaData:
    return leishmania_data(progress=progress)


def _draw(data: LeishmaniaData):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 4.0))
    ax_a, ax_b = fig.subplots(1, 2)
    (body,) = ax_a.plot(*data.body.T, color="0.3", lw=1.0)
    body.set_gid("body")
    for k, ramp in enumerate(data.ramps):
        label = f"{1000 * ramp:g} ms"
        (path,) = ax_a.plot(*data.positions[k].T, color=COLOURS[k % 3], lw=1.2, label=label)
        path.set_gid(f"path-{k}")
        (control,) = ax_b.plot(
            data.control_times[k], data.control_values[k], color=COLOURS[k % 3], label=label
        )
        control.set_gid(f"control-{k}")
        switches = ax_a.scatter(*data.switch_positions[k].T, s=12, color="red", zorder=3)
        switches.set_gid(f"switches-{k}")
    ends = ax_a.scatter(*data.positions[:, -1].T, s=12, color="black", zorder=4)
    ends.set_gid("endpoints")
    marks = ax_b.scatter(data.switch_times, data.switch_levels, s=14, color="red", zorder=3)
    marks.set_gid("switch-times")
    ax_a.set_xlabel("x (um)")
    ax_a.set_ylabel("y (um)")
    ax_a.set_aspect("equal", adjustable="datalim")
    ax_a.set_title("(a)", loc="left")
    ax_b.set_xlabel("t (s)")
    ax_b.set_ylabel("shear rate (1/s)")
    ax_b.set_title("(b)", loc="left")
    ax_b.legend(title="response time")
    fig.tight_layout()
    return fig


FIGURE = FigureSpec(
    name="leishmania",
    label="fig:leish",
    caption="Leishmania (r = 5.49, 10 um, 20 um/s) under our switching policy with response times "
    "1, 10, 50 ms: paths with switch and 1 s positions (a), shear-rate controls (b)",
    compute=_compute,
    draw=_draw,
)
