"""``--paper-package NAME``: the installed paper a command works on (``kalman check``, ...).

Kept out of :mod:`kalman.cli` so that the option is one call there: added to the
commands that work on a paper, and applied (:func:`kalman.claims.paper.select_paper`)
before any of them runs.  An unknown name is a :class:`~kalman.errors.KalmanError`:
one line listing the installed papers, exit status 2.
"""

from __future__ import annotations

import argparse

__all__ = ["add_paper_option", "apply_paper_option"]


def add_paper_option(*parsers: argparse.ArgumentParser) -> None:
    """Give each of ``parsers`` the option ``--paper-package NAME``."""
    for parser in parsers:
        parser.add_argument(
            "--paper-package",
            metavar="NAME",
            help="work on the installed paper registered as NAME (default: the first by name)",
        )


def apply_paper_option(args: argparse.Namespace) -> None:
    """Select the paper named by ``--paper-package``, if the command has the option and it is given."""
    name = getattr(args, "paper_package", None)
    if name:
        from kalman.claims.paper import select_paper

        select_paper(name)
