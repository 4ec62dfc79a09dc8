"""``kalman show``: print the derived model, its Kalman determinants and brackets."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from kalman.errors import KalmanError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    pass
from kalman.cli.options import (
    add_model_options,
    system_for,
)

__all__ = ["add_parser", "run"]


def run(args: argparse.Namespace) -> int:
    import sympy as sp

    from kalman.analysis.controllability import kalman_determinant, partial_kalman_determinant
    from kalman.analysis.linearise import linearise

    system = system_for(args)
    if args.model:
        print(f"Equations of motion of {system.name} ({Path(args.model).name}):")
    else:
        print(
            f"Equations of motion of the spheroid in the {args.flow or 'shear'} flow (Faxén laws):"
        )
    for s, rate in zip(system.states, system.field):
        print(f"  d{s.name}/dt = {sp.sstr(rate)}")
    blocks = " | ".join(["B", *(f"B{k}" for k in range(1, len(system.states)))])
    sections = (
        (f"Kalman determinant det({blocks}) about (zbar, u_bar):",
         lambda: kalman_determinant(linearise(system))),
        ("Partial Kalman determinant for (x, y) at u_bar = 0:",
         lambda: partial_kalman_determinant(linearise(system, 0), ["x", "y"])),
    )  # fmt: skip
    for title, derive in sections:
        print(title)
        try:
            print(f"  {sp.sstr(derive())}")
        except KalmanError as exc:  # a model it does not apply to (several controls, no x, y)
            print(f"  not applicable: {exc}")
    from kalman.analysis.singular import system_singular_feedback

    print("Singular arcs of the minimum-time problem (H1 = 0 on an interval):")
    try:
        print(f"  {system_singular_feedback(system).note}")
    except KalmanError as exc:  # several controls, or not control-affine
        print(f"  not applicable: {exc}")
    from kalman.analysis.stlc import stlc

    print("Small-time local controllability at the origin (an equilibrium of the drift):")
    try:
        print(f"  {stlc(system).reason}")
    except KalmanError as exc:  # not an equilibrium, parameters without values, time-dependent
        print(f"  not applicable: {exc}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman show`` to the subcommands ``sub``."""
    parser = sub.add_parser("show", help="print the derived model and Kalman determinants")
    parser.add_argument("--flow", help="built-in flow (default: shear)")
    add_model_options(parser, "show the SYSTEM or FLOW defined in FILE.py")
    parser.set_defaults(run=run)
