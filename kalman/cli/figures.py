"""``kalman figures``: regenerate a paper's figures as PNG and PDF."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from kalman.errors import UsageError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    pass
from kalman.cli.options import (
    add_paper_option,
    add_scheduler_option,
    installed_paper,
    out_folder,
    scheduler_address,
)

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    from kalman.export.figures import select_figures, write_figures

    paper = installed_paper()
    specs = select_figures(() if paper is None else paper.figures(), args.names)
    if args.list:
        width = max((len(s.name) for s in specs), default=0)
        for spec in specs:
            print(f"{spec.name.ljust(width)}  {spec.label}  {spec.caption}")
        return 0
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise UsageError("figures need matplotlib: pip install 'kalman[plot]'") from None
    out = out_folder(args.out)
    written = write_figures(out, specs, scheduler=scheduler_address(args))
    print(f"wrote {len(written)} files ({len(specs)} figures) to {out.as_posix()}/")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman figures`` to the subcommands ``sub``."""
    parser = sub.add_parser("figures", help="regenerate the paper's parser (PNG and PDF)")
    parser.add_argument("names", nargs="*", help="figure names or labels (default: all)")
    parser.add_argument("--out", default="figures", metavar="DIR", help="default: figures")
    parser.add_argument("--list", action="store_true", help="list the parser and stop")
    add_scheduler_option(parser)
    add_paper_option(parser)
    parser.set_defaults(run=run)
