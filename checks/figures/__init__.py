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
from collections.abc import Callable, Sequence
from typing import Any

from kalman.export.figures import FigureSpec, Progress, no_progress

__all__ = [
    "FamilyRequest",
    "cached_families",
    "figure_specs",
]


#: a family as a figure module describes it: a function making its problems, and the options
FamilyRequest = tuple[Callable[[], list], Any]


def cached_families(requests: Sequence[FamilyRequest], progress: Progress = no_progress) -> list:
    """``solve_family(make_problems(), options)`` of every request, each solved once and reused.

    Figures and the claims that read their numbers share one computation this
    way, in one process and across the workers of a run, keyed by the content of
    the problems and options (:mod:`kalman.mintime.family_cache`).  The families
    no other worker is solving are solved first, so a claim needing several
    families does not wait for one while another is still to be solved.
    """
    from kalman.mintime.family_cache import shared_families

    return shared_families([(make(), options) for make, options in requests], progress=progress)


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
