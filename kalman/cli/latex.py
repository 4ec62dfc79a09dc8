"""``kalman latex``: write, and with ``--pdf`` compile, the LaTeX document."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from kalman.errors import UsageError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    from kalman.claims.report import Destination
from kalman.cli.options import (
    add_claims_option,
    add_model_options,
    add_paper_option,
    add_scheduler_option,
    budget_seconds,
    destination_for,
    installed_paper,
    model_systems,
    refuse_same,
    report_workers,
    scheduler_address,
)

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    if not args.out.endswith(".tex"):
        raise UsageError(f"--out: {args.out} must end in .tex")
    refuse_same([("--out", args.out, "--report", args.report)])
    destination = destination_for(args.out, "--out")
    try:
        return _write_latex(args, destination)
    finally:
        destination.close()


def _write_latex(args: argparse.Namespace, destination: Destination) -> int:
    """The work of ``kalman latex`` once its destination is known to be writable."""
    from kalman.export.document import (
        build_document,
        claim_records,
        derivation_groups,
        find_figures,
        read_report,
    )

    out = Path(args.out)
    if args.pdf and destination.through:
        raise UsageError(f"--pdf: {args.out} must be a regular file for pdflatex")
    if args.jobs < 1:
        raise UsageError(f"-j: must be at least 1, got {args.jobs}")
    budget = budget_seconds(args.budget)
    scheduler = scheduler_address(args)  # refused before any work
    if args.pdf:
        from kalman.export.pdflatex import pdflatex_executable

        pdflatex_executable()  # fail before the work if it is missing
    figures_dir = Path(args.figures) if args.figures else Path("figures")
    if args.figures and not figures_dir.is_dir():
        raise UsageError(f"--figures: no such folder {args.figures}")
    claims = read_report(args.report) if args.report else None
    systems = model_systems(args.model, budget)
    paper = installed_paper()
    groups = derivation_groups(systems, paper=paper, budget_seconds=budget)
    if claims is None:
        claims = claim_records(
            jobs=args.jobs,
            folders=tuple(args.claims),
            scheduler=scheduler,
            on_workers=report_workers,
        )
    tex_dir = out.resolve().parent
    specs = tuple if paper is None else paper.figures
    figures = find_figures(figures_dir, tex_dir, specs)
    note = f"No figure files were found in {figures_dir.as_posix()}/ (run kalman figures)."
    destination.write(
        build_document(
            groups,
            claims,
            figures,
            figures_note=note,
            notation=None if paper is None else paper.notation,
        ),
    )
    print(f"wrote {out.name}: {sum(len(e) for _, e in groups)} derivation entries, "
          f"{len(claims)} claims, {len(figures)} figures")  # fmt: skip
    if args.pdf:
        from kalman.export.pdflatex import compile_pdf

        print(f"wrote {compile_pdf(out).name}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman latex`` to the subcommands ``sub``."""
    parser = sub.add_parser("latex", help="write a LaTeX document of derivations, claims, figures")
    parser.add_argument(
        "--out", default="kalman.tex", metavar="FILE.tex", help="default: kalman.tex"
    )
    parser.add_argument("--pdf", action="store_true", help="also compile it with pdflatex")
    parser.add_argument(
        "--report", metavar="REPORT.json", help="take verdicts from kalman check --json output"
    )
    parser.add_argument(
        "--figures", metavar="DIR", help="include the PDF/PNG figures of DIR (default: figures)"
    )
    add_model_options(parser, "derivations of FILE.py instead of the built-in flows")
    parser.add_argument("-j", "--jobs", type=int, default=1, help="worker processes for the checks")
    add_claims_option(parser)
    add_scheduler_option(parser)
    add_paper_option(parser)
    parser.set_defaults(run=run)
