"""The paper's figures, regenerated from computed data.

Each module of this package defines one figure as a :class:`FigureSpec` named
``FIGURE``: a ``compute`` step that returns the plotted data (plain arrays in a
dataclass, so tests can compare a drawn figure with the data it should show)
and a ``draw`` step that turns that data into a Matplotlib figure.  Matplotlib
(the ``plot`` extra) is imported by ``draw`` only, so computing the data needs
no plotting library.

:func:`figure_specs` lists the figures in a fixed order (by module name);
``kalman figures`` draws every one of them as PNG and PDF.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

__all__ = ["FigureSpec", "Progress", "cached_family", "figure_specs", "no_progress"]

#: ``progress(done, total)`` is called as a long computation advances.
Progress = Callable[[int, int], None]


def no_progress(done: int, total: int) -> None:
    """A :data:`Progress` callback that reports nothing."""


@dataclass(frozen=True)
class FigureSpec:
    """One of the paper's figures.

    Attributes
    ----------
    name : str
        File stem of the output (``care_needed`` gives ``care_needed.png`` and ``.pdf``).
    label : str
        The paper's LaTeX label (``fig:care_needed``).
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


_FAMILIES: dict[tuple, Any] = {}


def cached_family(
    key: tuple, make_problems: Callable[[], list], options: Any, progress: Progress
) -> Any:
    """``solve_family(make_problems(), options)``, solved once per ``key`` and then reused.

    Figures and the claims that read their numbers share one computation this way.
    """
    if key not in _FAMILIES:
        from kalman.mintime import solve_family

        _FAMILIES[key] = solve_family(make_problems(), options, progress=progress)
    else:
        progress(1, 1)
    return _FAMILIES[key]


def figure_specs() -> tuple[FigureSpec, ...]:
    """Every ``FIGURE`` defined by a module of this package, ordered by module name."""
    specs = []
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        spec = getattr(module, "FIGURE", None)
        if isinstance(spec, FigureSpec):
            specs.append(spec)
    return tuple(specs)
