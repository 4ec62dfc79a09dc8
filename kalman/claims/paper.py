"""A paper as a client of the library: its claims, notation, systems, records and figures.

The library knows no paper.  A paper is a package that builds a :class:`Paper`
and registers it under the entry-point group ``kalman.papers`` in its
``pyproject.toml``::

    [project.entry-points."kalman.papers"]
    mypaper = "mypaper.client:PAPER"

The command line then checks its claims (``kalman check``), writes its
derivations (``kalman derive``), figures and document.  See
``docs/architecture.md`` for the layout of such a package.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from kalman.errors import KalmanError
from kalman.latex.notation import Notation

__all__ = [
    "ENTRY_POINT_GROUP",
    "PAPER_VARIABLE",
    "Paper",
    "default_paper",
    "installed_papers",
    "read_paper_source",
    "selected_paper",
]

#: the entry-point group under which installed papers register their :class:`Paper`
ENTRY_POINT_GROUP = "kalman.papers"
#: the environment variable holding the entry-point name of the selected paper
#: (an environment variable, so that worker processes and Dask workers see the choice)
PAPER_VARIABLE = "KALMAN_PAPER"


def _nothing() -> tuple[()]:
    return ()


@dataclass(frozen=True)
class Paper:
    """One paper: what the command line needs to check, derive and draw it.

    Attributes
    ----------
    name : str
        Short name (the entry point's name).
    title : str
        The paper's title, for reports and the document.
    package : str
        Import path of the package holding the claims (``*.toml``) and the
        modules that register their checks.
    notation : Notation
        How the library's symbols print in the paper's LaTeX (derivations,
        report, document).
    reading : Notation, optional
        How the paper's printed tokens read as the library's symbols, where
        that differs from ``notation`` (a paper may write the reference
        state ``\\bar{x}`` for the state ``x``); default ``notation``.
    systems : callable
        ``systems() -> {label: ControlSystem}``, the systems ``kalman derive``
        records by default.
    records : callable
        ``records() -> iterable of derivation entries`` outside any one system.
    records_title : str
        The heading of those records in the document.
    figures : callable
        ``figures() -> sequence of figure specs`` for ``kalman figures``.
    """

    name: str
    title: str
    package: str
    notation: Notation
    reading: Notation | None = None
    systems: Callable[[], Mapping[str, Any]] = dict
    records: Callable[[], Iterable[Any]] = _nothing
    records_title: str = "records outside any one system"
    figures: Callable[[], Sequence[Any]] = _nothing

    @property
    def reading_notation(self) -> Notation:
        """:attr:`reading`, or :attr:`notation` where the paper gives none."""
        return self.notation if self.reading is None else self.reading


@cache
def installed_papers() -> dict[str, Paper]:
    """Every installed :class:`Paper`, by entry-point name (sorted)."""
    out: dict[str, Paper] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        paper = ep.load()
        if not isinstance(paper, Paper):
            raise KalmanError(f"entry point {ep.name!r}: {ep.value} is not a kalman Paper")
        out[ep.name] = paper
    return out


def _paper_named(name: str, option: str) -> Paper:
    papers = installed_papers()
    if name not in papers:
        known = ", ".join(papers) if papers else "none"
        raise KalmanError(f"{option}: no installed paper {name!r} (installed: {known})")
    return papers[name]


@contextmanager
def selected_paper(name: str | None) -> Iterator[Paper | None]:
    """Within the block, make the installed paper ``name`` the one :func:`default_paper` gives.

    The choice is kept in the environment variable :data:`PAPER_VARIABLE`, so
    the processes started inside the block (``-j``, ``--scheduler local``)
    work on the same paper; the variable's former value is restored on exit,
    so a command run in-process (``kalman.cli.main.main``) leaves no choice
    behind.  ``None`` selects nothing and yields ``None``.

    Raises
    ------
    KalmanError
        If no installed paper has that entry-point name (the message lists them).
    """
    if not name:
        yield None
        return
    paper = _paper_named(name, "--paper-package")
    before = os.environ.get(PAPER_VARIABLE)
    os.environ[PAPER_VARIABLE] = name
    try:
        yield paper
    finally:
        if before is None:
            os.environ.pop(PAPER_VARIABLE, None)
        else:
            os.environ[PAPER_VARIABLE] = before


def default_paper() -> Paper | None:
    """The installed paper the command line works on, or ``None``.

    The one named by :data:`PAPER_VARIABLE` (see :func:`selected_paper`), else
    the first installed paper by name.
    """
    chosen = os.environ.get(PAPER_VARIABLE)
    if chosen:
        return _paper_named(chosen, PAPER_VARIABLE)
    papers = installed_papers()
    return papers[min(papers)] if papers else None


def read_paper_source(path: str) -> str:
    """The text of a paper's LaTeX source (``kalman check --paper``).

    Raises
    ------
    KalmanError
        If ``path`` is not a file, is binary, is not UTF-8 or is empty.
    """
    paper = Path(path)
    if not paper.is_file():
        raise KalmanError(f"--paper: no such file {path}")
    data = paper.read_bytes()
    if b"\0" in data:
        raise KalmanError(f"--paper: {path} is a binary file, not LaTeX source")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise KalmanError(f"--paper: {path} is not UTF-8 text (byte {exc.start})") from None
    if not text.strip():
        raise KalmanError(f"--paper: {path} is empty")
    return text
