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
from typing import Any

from kalman.export.figures import FigureSpec, Progress, no_progress

__all__ = ["FigureSpec", "Progress", "cached_family", "figure_specs", "no_progress"]


_FAMILIES: dict[tuple, Any] = {}


def cached_family(
    key: tuple, make_problems: Callable[[], list], options: Any, progress: Progress
) -> Any:
    """``solve_family(make_problems(), options)``, solved once per ``key`` and then reused.

    Figures and the claims that read their numbers share one computation this way.
    """
    if key not in _FAMILIES:
        from kalman.numerics.mintime import solve_family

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
