"""``kalman derive``: rewrite a derivations folder (also for a model file)."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    from collections.abc import Mapping

    from kalman.systems.system import ControlSystem
from kalman.cli.options import (
    add_model_options,
    add_paper_option,
    budget_seconds,
    installed_paper,
    model_systems,
    out_folder,
)

__all__ = ["add_parser", "run"]


def _only(given: list[str], systems: Mapping[str, ControlSystem]) -> tuple[str, ...]:
    """The steps named by ``--only`` (repeated or comma-separated), each a step of some system."""
    from kalman.errors import KalmanError
    from kalman.export.derive import derivation_steps

    keys = [key.strip() for text in given for key in text.split(",") if key.strip()]
    known = list(dict.fromkeys(s for system in systems.values() for s in derivation_steps(system)))
    unknown = [key for key in keys if key not in known]
    if unknown or not keys:
        raise KalmanError(
            f"--only: no derivation step {', '.join(unknown) or '(none given)'}; "
            f"the steps are {', '.join(known)}"
        )
    return tuple(dict.fromkeys(keys))


def run(args: argparse.Namespace) -> int:
    from kalman.export.derive import builtin_systems, write_derivations
    from kalman.export.folders import check_out_folder

    budget = budget_seconds(args.budget)
    # a bad file stops here, before anything is written
    systems = model_systems(args.model, budget)
    label = next(iter(systems)) if systems else None
    out = out_folder(args.out or (f"derivations-{label}" if label else "derivations"))
    check_out_folder(out, force=args.force)  # before the work, not after it
    paper = installed_paper()
    notation = None if paper is None else paper.notation
    records = () if systems is not None or paper is None else paper.records()
    if systems is None and paper is not None:
        systems = paper.systems()
    only = None
    if args.only:
        only = _only(args.only, builtin_systems() if systems is None else systems)
    names = write_derivations(
        out,
        systems,
        records=records,
        notation=notation,
        budget_seconds=budget,
        force=args.force,
        only=only,
    )
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    skipped = len(index["skipped"])
    print(
        f"wrote {len(names)} derived quantities to {out.as_posix()}/ "
        f"({skipped} not applicable, see README.md)"
    )
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman derive`` to the subcommands ``sub``."""
    parser = sub.add_parser("derive", help="rewrite the derivations folder from scratch")
    parser.add_argument(
        "--out", metavar="DIR", help="default: derivations (derivations-LABEL with --model)"
    )
    add_model_options(parser, "derive for the SYSTEM or FLOW defined in FILE.py")
    parser.add_argument(
        "--force",
        action="store_true",
        help="also replace files of an earlier run that were edited since (files kalman did "
        "not write are never replaced)",
    )
    parser.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="STEP",
        help="derive only these steps of each system (repeat it, or separate them by commas): "
        "field, A, B, B1, ..., kalman-det, partial-kalman-det, partial-kalman-rank, "
        "reference-at-rest, accessibility-minors, H1, H10, H100, H101, singular-control, "
        "jeffery; the records outside any one system are then left out",
    )
    add_paper_option(parser)
    parser.set_defaults(run=run)
