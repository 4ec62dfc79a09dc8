"""The paper as a client of the library: the :class:`~kalman.claims.paper.Paper` it registers.

``pyproject.toml`` registers :data:`PAPER` under the entry-point group
``kalman.papers``; the command line finds it there.
"""

from __future__ import annotations

from kalman.checks.derivations import derive_paper
from kalman.checks.notation import NOTATION as READING
from kalman.checks.notation import paper_notation
from kalman.claims.paper import Paper
from kalman.export.derive import builtin_systems

__all__ = ["PAPER"]


def _figures() -> tuple:
    from kalman.checks.figures import figure_specs

    return figure_specs()


PAPER = Paper(
    name="moreau2021",
    title="Control and controllability of microswimmers by a shearing flow",
    package="kalman.checks",
    notation=paper_notation(),
    reading=READING,
    systems=builtin_systems,
    records=derive_paper,
    records_title="the small-noise asymptotics of the paper",
    figures=_figures,
)
