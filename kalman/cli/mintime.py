"""The ``kalman mintime`` command: a minimum-time problem from a TOML file, solved and certified."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from kalman.cli.options import budget_seconds as budget_of
from kalman.cli.options import destination_for

__all__ = ["add_parser", "run"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman mintime`` to the subcommands ``sub``."""
    mintime = sub.add_parser(
        "mintime", help="solve a minimum-time problem file, with its certificate"
    )
    mintime.add_argument("file", help="PROBLEM.toml (format in kalman/mintime/problem_file.py)")
    mintime.add_argument(
        "--json", metavar="FILE", help="also write the answer as JSON (- for stdout)"
    )
    mintime.add_argument(
        "--budget", type=float, metavar="SECONDS", help="time allowed for running the model file"
    )
    mintime.set_defaults(run=run)


def _arc_text(arc) -> str:
    """``kind for duration (u = ...)``: the bound, the constant singular value, or its law."""
    if math.isfinite(arc.control):
        law = f"u = {arc.control:.12g}"
    elif arc.costate is not None:
        law = "u = u_s(z, p), costate form"
    else:
        law = "u = u_s(z), state feedback"
    return f"{arc.kind} for {arc.duration:.12g} ({law})"


def run(args: argparse.Namespace) -> int:
    """``kalman mintime``: solve ``args.file``; print the answer, optionally write ``--json``.

    Exit status 0 with a certified Pontryagin extremal, 1 when the search ends
    without one (no arc sequence reaches the target, or none passes the
    certificate: the message says which; ``--json`` then holds the candidates,
    the conditions they fail and the global step's ``T``), 2 for bad input.
    """
    from kalman.claims.report import same_file
    from kalman.errors import InfeasibleError, KalmanError, UncertifiedError
    from kalman.mintime.problem_file import (
        failure_record,
        is_solution_record,
        load_problem_file,
        solution_record,
    )
    from kalman.mintime.search import solve_min_time

    loaded = load_problem_file(args.file, budget_seconds=budget_of(args.budget))
    if args.json and args.json != "-":
        for read in loaded.inputs:
            if same_file(args.json, read):
                raise KalmanError(
                    f"--json: {args.json} is an input ({read.name}); give another file"
                )
    # a file there that kalman mintime did not write is refused, never replaced
    out = destination_for(args.json, "--json", is_solution_record) if args.json else None
    problem = loaded.problem
    try:
        solution = solve_min_time(problem, loaded.options)
    except (InfeasibleError, UncertifiedError) as exc:
        if out is not None:  # the record of what the search found, on this exit too
            out.write(json.dumps(failure_record(problem, exc), indent=2, sort_keys=True) + "\n")
        print(f"kalman: no certified answer: {exc}", file=sys.stderr)
        return 1
    local = solution.second_order
    lines = [
        f"{Path(args.file).name}: system {problem.system.name} ({loaded.model})",
        f"T = {solution.T:.15g}",
        "arcs:",
        *(f"  {_arc_text(a)}" for a in solution.arcs),
        str(solution.certificate),
        f"optimality: {solution.optimality}",
        f"second order: {local.summary()}",
        f"search: {solution.coverage.summary()}",
    ]
    if out is not None:
        out.write(json.dumps(solution_record(solution), indent=2, sort_keys=True) + "\n")
    if out is None or args.json != "-":
        print("\n".join(lines))
    return 0
