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
the user's Python code, as a plugin would.  The help the command prints
(:data:`DESCRIPTION`, :data:`EPILOG`) is plain text, without this docstring's
markup."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

from kalman.errors import KalmanError, UsageError
from kalman.runtime.collector import tune_for_symbolic_work

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    pass
from kalman.cli import check, codegen, derive, figures, latex, mintime, show, sweep
from kalman.cli.options import (
    Parser,
    paper_option,
)

__all__ = ["DESCRIPTION", "EPILOG", "build_parser", "main"]

#: the first line of ``kalman --help``
DESCRIPTION = (
    "kalman: re-derive a paper's control results with SymPy, check each claim it\n"
    "prints, and export the derivations (LaTeX, NumPy, CasADi, python-control)."
)
#: the end of ``kalman --help``: what is slow, what runs the user's code, the exit statuses
EPILOG = """\
Run 'kalman COMMAND --help' for a command's options. The slow commands show a
progress line on standard error after 10 s when it is not a terminal.

exit status: 0 done; 1 a claim refuted or inconclusive (check --strict), or no
certified answer (mintime); 2 bad usage or input (one line on standard error);
130 interrupted. --model FILE.py and --claims DIR run that Python code, as a
plugin would: use only files you trust."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``kalman`` command."""
    parser = Parser(
        prog="kalman",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for command in (check, show, codegen, derive, latex, figures, sweep, mintime):
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``kalman`` console script."""
    tune_for_symbolic_work()  # fewer collector passes over SymPy's short-lived objects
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
    except BrokenPipeError:  # the reader went away (``kalman check --list | head``): stop quietly
        _silence_stdout()
        return 141  # as a shell reports a process ended by SIGPIPE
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


def _silence_stdout() -> None:
    """Point standard output at the null device, so that flushing it at exit raises nothing."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a captured stream: nothing to flush to a pipe
        return
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, fd)
    os.close(null)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
