"""Drawing a sweep's table: heat maps or lines, one panel per facet value and output.

The figure plots exactly the numbers of the table (:class:`kalman.runtime.sweep.SweepResult`);
text cells (a status) and ``NaN`` are left blank.  Writing is atomic and the
PNG carries no date or version, so two runs give the same file.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from kalman.runtime.sweep import SweepResult

__all__ = ["draw_sweep", "write_sweep_figure"]


def _numbers(values: list[float | str]) -> np.ndarray:
    return np.array([math.nan if isinstance(v, str) else float(v) for v in values], dtype=float)


def _label(value: float) -> str:
    return f"{value:.4g}"


def draw_sweep(result: SweepResult):
    """The figure of ``result`` as planned by its sweep file's ``[figure]`` table."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    spec, plan = result.spec, result.spec.figure
    axes_by_name = {a.name: a for a in spec.axes}
    facets = axes_by_name[plan.facet].values if plan.facet else (None,)
    rows, cols = len(plan.values), len(facets)
    fig = Figure(figsize=(max(3.6 * cols + 1.2, 7.0), 3.0 * rows + 0.6), layout="constrained")
    grid = np.atleast_2d(fig.subplots(rows, cols, squeeze=False))
    x_values = axes_by_name[plan.x].values
    x_column = _numbers(result.column(plan.x))
    facet_column = _numbers(result.column(plan.facet)) if plan.facet else None
    for i, output in enumerate(plan.values):
        z = _numbers(result.column(output))
        for j, facet in enumerate(facets):
            ax = grid[i, j]
            keep = np.ones(len(z), bool) if facet is None else facet_column == facet
            if plan.kind == "heatmap":
                y_values = axes_by_name[plan.y].values
                y_column = _numbers(result.column(plan.y))
                image = np.full((len(y_values), len(x_values)), np.nan)
                for k in np.flatnonzero(keep):
                    image[y_values.index(y_column[k]), x_values.index(x_column[k])] = z[k]
                mesh = ax.imshow(image, origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(x_values)), [_label(v) for v in x_values], fontsize=7)
                ax.set_yticks(range(len(y_values)), [_label(v) for v in y_values], fontsize=7)
                ax.set_ylabel(plan.y)
                fig.colorbar(mesh, ax=ax, label=output)
            else:
                series = axes_by_name[plan.series].values if plan.series else (None,)
                s_column = _numbers(result.column(plan.series)) if plan.series else None
                for s in series:
                    chosen = keep if s is None else keep & (s_column == s)
                    order = np.argsort(x_column[chosen], kind="stable")
                    label = None if s is None else f"{plan.series} = {_label(s)}"
                    ax.plot(x_column[chosen][order], z[chosen][order], "o-", ms=3, label=label)
                if plan.log_x:
                    ax.set_xscale("log")
                ax.set_ylabel(output)
                if plan.series:
                    ax.legend(fontsize=7)
            ax.set_xlabel(plan.x)
            if facet is not None:
                ax.set_title(f"{plan.facet} = {_label(facet)}", fontsize=9)
    fig.suptitle(spec.title, fontsize=10)
    return fig


def write_sweep_figure(result: SweepResult, path: str | Path) -> Path:
    """Draw ``result`` and write it as a PNG (metadata blanked) via a temporary file.

    A replaced file keeps its permission bits (:func:`kalman.runtime.files.temporary_beside`).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from kalman.runtime.files import temporary_beside

    path = Path(path)
    figure = draw_sweep(result)
    try:
        with temporary_beside(path) as temporary:
            figure.savefig(temporary, format="png", dpi=120, metadata={"Software": None})
    finally:
        plt.close(figure)
    return path
