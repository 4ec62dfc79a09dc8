"""Options and helpers shared by the commands of the command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from contextlib import AbstractContextManager
from pathlib import Path
from typing import TYPE_CHECKING

from kalman.errors import UsageError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    from kalman.claims.report import Destination

__all__ = [
    "add_paper_option",
    "paper_option",
    "MAX_BUDGET",
    "Parser",
    "RUNS_CODE",
    "add_claims_option",
    "add_model_options",
    "add_scheduler_option",
    "budget_seconds",
    "destination_for",
    "model_systems",
    "out_folder",
    "installed_paper",
    "refuse_same",
    "report_workers",
    "scheduler_address",
    "system_for",
]


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not the usage block
        raise UsageError(message)


def destination_for(path: str, what: str) -> Destination:
    """A checked :class:`kalman.claims.report.Destination` for ``path`` (refused: exit 2)."""
    from kalman.claims.report import open_destination

    return open_destination(path, what)


def refuse_same(pairs: Sequence[tuple[str, str | None, str, str | None]]) -> None:
    """Refuse two options naming one file (``--json`` over ``--paper`` would overwrite it)."""
    from kalman.claims.report import same_file

    for name_a, a, name_b, b in pairs:
        if a and b and a != "-" and b != "-" and same_file(a, b):
            raise UsageError(f"{name_a} and {name_b}: both name {a}; give two different files")


def installed_paper():
    """The installed paper (a :class:`kalman.claims.paper.Paper`), or ``None``."""
    from kalman.claims.paper import default_paper

    return default_paper()


def system_for(args: argparse.Namespace):
    """The system of ``--model``, else the swimmer in the built-in ``--flow``."""
    from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow

    if args.model:
        from kalman.systems.model_file import load_model_file

        if args.flow is not None:
            raise UsageError("--flow and --model: give one of them")
        return load_model_file(args.model, budget_seconds=budget_seconds(args.budget)).system
    flow = args.flow or "shear"
    if flow not in BUILTIN_FLOWS:
        raise UsageError(f"--flow: unknown flow {flow!r} (one of {', '.join(BUILTIN_FLOWS)})")
    return swimmer_in_flow(flow)


def scheduler_address(args: argparse.Namespace) -> str | None:
    """The validated ``--scheduler`` address, or ``None`` for an in-process run."""
    from kalman.runtime.tasks import parse_scheduler

    return parse_scheduler(getattr(args, "scheduler", None)).address


def report_workers(workers: tuple[str, ...]) -> None:
    """Say on standard error which Dask workers ran the tasks (never in a report)."""
    print(f"ran on {len(workers)} Dask worker(s): {', '.join(workers)}", file=sys.stderr)


def add_scheduler_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the work on Dask: 'local' (a LocalCluster) or tcp://HOST:PORT",
    )


#: the largest --budget (about 11 days; a timer much longer overflows the platform's time_t)
MAX_BUDGET = 1e6


def budget_seconds(value: float | None) -> float | None:
    """A ``--budget`` checked to be a positive number of seconds, at most :data:`MAX_BUDGET`."""
    if value is not None and not 0 < value <= MAX_BUDGET:
        raise UsageError(
            f"--budget: must be a positive number of seconds up to {MAX_BUDGET:g}, got {value:g}"
        )
    return value


def out_folder(path: str) -> Path:
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{path}: the folder {parent} does not exist")
    if out.exists() and not out.is_dir():
        raise UsageError(f"{path}: exists and is not a folder")
    return out


def model_systems(path: str | None, budget: float | None = None) -> dict | None:
    """``{label: system}`` of a ``--model`` file, or ``None`` for the built-in models."""
    if not path:
        return None
    from kalman.systems.model_file import load_model_file

    model = load_model_file(path, budget_seconds=budget)
    return {model.label: model.system}


#: said wherever an option runs a user's Python, as for any plugin
RUNS_CODE = "runs the file's Python code, like a plugin: use only files you trust"


def add_model_options(parser: argparse.ArgumentParser, model_help: str) -> None:
    parser.add_argument("--model", metavar="FILE.py", help=f"{model_help} ({RUNS_CODE})")
    parser.add_argument(
        "--budget",
        type=float,
        metavar="SECONDS",
        help="time allowed for running --model and for each derivation step",
    )


def add_claims_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--claims",
        action="append",
        default=[],
        metavar="DIR",
        help="also load claims from DIR (imports its *.py check modules: use only folders you trust)",
    )


def add_paper_option(*parsers: argparse.ArgumentParser) -> None:
    """Give each of ``parsers`` the option ``--paper-package NAME``."""
    for parser in parsers:
        parser.add_argument(
            "--paper-package",
            metavar="NAME",
            help="work on the installed paper registered as NAME (default: the first by name)",
        )


def paper_option(args: argparse.Namespace) -> AbstractContextManager[object]:
    """The paper named by ``--paper-package`` selected for the command's run (restored after)."""
    from kalman.claims.paper import selected_paper

    return selected_paper(getattr(args, "paper_package", None))
