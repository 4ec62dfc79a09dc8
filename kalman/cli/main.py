"""The ``kalman`` command line.

``kalman check`` (the main job) decides every registered claim of the paper;
``kalman show`` prints the derived model, Kalman determinants and brackets;
``kalman derive`` rewrites the derivations folder (also for a model file);
``kalman latex`` writes (and with ``--pdf`` compiles) the LaTeX document;
``kalman figures`` regenerates the paper's figures as PNG and PDF;
``kalman sweep`` runs a declared parameter sweep (a CSV table and a figure);
``kalman mintime`` solves a minimum-time problem file and prints its certificate.
Bad usage or input prints one line and exits with status 2; Ctrl-C prints one
line and exits with status 130.  ``--model FILE.py`` and ``--claims DIR`` run
the user's Python code, as a plugin would."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from kalman.errors import KalmanError, UsageError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    pass
from kalman.cli import check, codegen, derive, figures, latex, mintime, show, sweep
from kalman.cli.options import (
    Parser,
    paper_option,
)

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``kalman`` command."""
    parser = Parser(prog="kalman", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for command in (check, show, codegen, derive, latex, figures, sweep, mintime):
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``kalman`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        with paper_option(args):
            return args.run(args)
    except UsageError as exc:
        print(f"kalman: error: {exc}", file=sys.stderr)
        return 2
    except KalmanError as exc:
        print(f"kalman: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"kalman: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kalman: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("kalman: error: out of memory; ask for a smaller computation", file=sys.stderr)
        return 2
    except (ValueError, ArithmeticError, RecursionError) as exc:  # bad input reaching a library
        text = str(exc).strip().splitlines()
        print(f"kalman: error: {text[0] if text else type(exc).__name__}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
