"""The textbook problems as a client of the library: the :class:`~kalman.claims.paper.Paper`.

``pyproject.toml`` registers :data:`PAPER` under the entry-point group
``kalman.papers`` as ``textbook``; ``kalman check --paper-package textbook``
decides its claims, ``kalman derive --paper-package textbook`` records the
derivations of its systems.
"""

from __future__ import annotations

from kalman.claims.paper import Paper
from kalman.textbook.notation import textbook_notation
from kalman.textbook.systems import systems

__all__ = ["PAPER"]

PAPER = Paper(
    name="textbook",
    title="Textbook problems of time-optimal control and nonlinear controllability",
    package="kalman.textbook",
    notation=textbook_notation(),
    systems=systems,
)
