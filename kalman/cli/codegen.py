"""``kalman codegen``: print or write the generated NumPy module of a model."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from kalman.errors import UsageError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    pass
from kalman.cli.options import (
    add_model_options,
    destination_for,
    system_for,
)

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    from kalman.codegen.model_module import GENERATED, derived_quantities, fresh_text
    from kalman.codegen.modules import print_module, write_module
    from kalman.codegen.quantities import PrintOptions

    if args.model:
        system = system_for(args)
        default = f"{Path(args.model).stem}_numeric.py"
    else:
        system, default = None, GENERATED.name
    out = args.out or default  # the current folder, never the installed package
    if not out.endswith(".py"):
        raise UsageError(f"--out: {out} must end in .py")
    destination = destination_for(out, "--out")
    destination.close()
    if destination.through:
        raise UsageError(f"--out: {out} is not a regular file; a module must be one")
    if system is None:
        text = fresh_text()
    else:
        title = f"Derived quantities of {system.name}, as vectorised NumPy code."
        text = print_module(derived_quantities(system), PrintOptions(title=title))
    try:
        written = write_module(text, destination.target)
    except OSError as exc:  # name the user's file, not the temporary one beside it
        raise UsageError(f"--out: cannot write {out} ({exc.strerror or exc})") from None
    print(f"wrote {written.name}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman codegen`` to the subcommands ``sub``."""
    parser = sub.add_parser("codegen", help="write the generated NumPy module of a model")
    parser.add_argument(
        "--out",
        metavar="FILE.py",
        help="default: swimmer_shear.py (FILE_numeric.py with --model) in the current folder; "
        "a source checkout refreshes its copy with --out kalman/_generated/swimmer_shear.py",
    )
    add_model_options(parser, "generate for the SYSTEM or FLOW defined in FILE.py")
    parser.set_defaults(run=run, flow=None)
