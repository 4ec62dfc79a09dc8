"""Figures computed from data, and writing them to disk: the engine of ``kalman figures``."""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from kalman.errors import KalmanError

__all__ = [
    "FORMATS",
    "FigureSpec",
    "Progress",
    "ProgressBar",
    "no_progress",
    "select_figures",
    "write_figures",
]

#: ``progress(done, total)`` is called as a long computation advances.
Progress = Callable[[int, int], None]


def no_progress(done: int, total: int) -> None:
    """A :data:`Progress` callback that reports nothing."""


@dataclass(frozen=True)
class FigureSpec:
    """One figure: how its data are computed and how they are drawn.

    Attributes
    ----------
    name : str
        File stem of the output (``care_needed`` gives ``care_needed.png`` and ``.pdf``).
    label : str
        The figure's LaTeX label, as the paper that shows it names it.
    caption : str
        One line in our words: what is plotted and from which computation.
    compute : callable
        ``compute(progress) -> data``: runs the computation, calling
        ``progress(done, total)`` as it goes; ``data`` is a dataclass of arrays.
    draw : callable
        ``draw(data) -> matplotlib.figure.Figure``; must plot exactly ``data``.
    """

    name: str
    label: str
    caption: str
    compute: Callable[[Progress], Any]
    draw: Callable[[Any], Any]


#: Output formats, in the order they are written.
FORMATS = ("png", "pdf")

#: Metadata that would make two runs differ (dates, software versions) is blanked.
_METADATA = {
    "png": {"Software": None},
    "pdf": {"CreationDate": None, "Producer": None, "Creator": None},
}


class ProgressBar:
    """A tqdm progress bar on a stream, for ``progress(done, total)`` callbacks.

    On a terminal the bar is redrawn in place; on anything else (a log, a pipe)
    it is off, so logs stay clean.  Without tqdm installed it is always off.
    """

    def __init__(self, name: str, stream: TextIO | None = None) -> None:
        self.name = name
        self.stream = stream if stream is not None else sys.stderr
        self._bar = None
        self._done = 0

    def __call__(self, done: int, total: int) -> None:
        from kalman.runtime.tasks import progress_bar

        total = max(int(total), 1)
        done = min(max(int(done), 0), total)
        if self._bar is None:
            self._bar = progress_bar(total, self.name, self.stream)
        self._bar.update(done - self._done)
        self._done = done
        if done == total:
            self._bar.close()


def _compute(spec: FigureSpec) -> Any:
    """The data of one figure, without progress (one task of a distributed run)."""
    return spec.compute(no_progress)


def select_figures(
    specs: Sequence[FigureSpec], names: Sequence[str] = ()
) -> tuple[FigureSpec, ...]:
    """The figures of ``specs`` named (by file stem or LaTeX label), or all; unknown names raise."""
    specs = tuple(specs)
    if not names:
        return specs
    index = {s.name: s for s in specs} | {s.label: s for s in specs}
    unknown = [n for n in names if n not in index]
    if unknown:
        known = ", ".join(s.name for s in specs)
        raise KalmanError(f"unknown figure {unknown[0]!r}; known figures: {known}")
    chosen = {index[n].name: index[n] for n in names}
    return tuple(s for s in specs if s.name in chosen)


def write_figures(
    out: str | Path,
    specs: Sequence[FigureSpec],
    progress: Callable[[str], Progress] | None = None,
    scheduler: str | None = None,
) -> tuple[Path, ...]:
    """Compute and draw every figure and write ``NAME.png`` and ``NAME.pdf`` into ``out``.

    All files are first written to a staging folder next to ``out``; they are
    moved into place only once every figure has been drawn, so a failing run
    leaves what was in ``out`` untouched.

    Parameters
    ----------
    out : path
        Output folder (created if missing).
    specs : sequence of FigureSpec
        The figures (a paper's ``figures()``).
    progress : callable, optional
        ``progress(name)`` returns the :data:`~Progress` callback
        for the figure ``name`` (default: a :class:`ProgressBar` on stderr).
    scheduler : str, optional
        ``"local"`` or ``"tcp://HOST:PORT"``: compute each figure's data as one
        Dask task (:func:`kalman.runtime.tasks.run_tasks`) and draw here; the
        data, and so the files, are those of an in-process run.

    Returns
    -------
    tuple of Path
        The files written, in order.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    specs = tuple(specs)
    make_progress = progress if progress is not None else ProgressBar
    out.mkdir(parents=True, exist_ok=True)
    if not os.access(out, os.W_OK):
        raise KalmanError(f"cannot write figures to {out}: folder is not writable")
    staging = Path(tempfile.mkdtemp(prefix=".figures-", dir=out))
    try:
        names = []
        if scheduler is None:
            computed = None
        else:
            from kalman.runtime.tasks import run_tasks

            computed = run_tasks(_compute, specs, scheduler=scheduler, description="figures")
        for k, spec in enumerate(specs):
            if computed is None:
                data = spec.compute(make_progress(spec.name))
            else:
                data = computed.results[k]
            figure = spec.draw(data)
            try:
                for fmt in FORMATS:
                    target = staging / f"{spec.name}.{fmt}"
                    figure.savefig(target, format=fmt, metadata=_METADATA[fmt])
                    names.append(target.name)
            finally:
                plt.close(figure)
        written = []
        for name in names:
            os.replace(staging / name, out / name)
            written.append(out / name)
        return tuple(written)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
