"""``kalman check``: decide the registered claims of a paper and write its reports."""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from kalman.errors import UsageError

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    from kalman.claims.registry import Claim
    from kalman.latex.notation import Notation
from kalman.cli.options import (
    add_claims_option,
    add_paper_option,
    add_scheduler_option,
    destination_for,
    installed_paper,
    refuse_same,
    report_workers,
    scheduler_address,
)

__all__ = ["add_parser", "run"]


def _check_printed(
    claim: Claim, texts: Sequence[str], notation: Notation | None
) -> tuple[str, ...]:
    """``--printed`` formulas the claim can decide, or a one-line error before any work.

    Each must have the kind of its registered formula, name the claim's own
    quantity where it is given as ``Q = value``, depend on that quantity where
    it is a relation, and be defined at the claim's point
    (:func:`kalman.claims.statements.read_printed`); the claim's check then reads
    the settings it prints (:func:`kalman.claims.registry.read_printed`).
    """
    from kalman.claims.registry import read_printed as read_settings
    from kalman.claims.statements import read_printed
    from kalman.errors import ClaimsError

    expected = claim.printed_latex
    if not expected:
        raise UsageError(f"--printed: claim {claim.id} takes no printed formula")
    if len(texts) != len(expected):
        raise UsageError(
            f"--printed: claim {claim.id} expects {len(expected)} formula(s) "
            f"(one --printed each, in registry order), got {len(texts)}"
        )
    for k, text in enumerate(texts):
        try:
            read_printed(claim, k, text, notation)  # a one-line error if unparsable
        except ClaimsError as exc:
            raise UsageError(f"--printed: {exc}") from None
    normalised = tuple(" ".join(t.split()) for t in texts)
    try:
        read_settings(claim, normalised)  # the check's own reading: its settings and their form
    except ClaimsError as exc:
        raise UsageError(f"--printed: {str(exc).splitlines()[0]}") from None
    return normalised


def _derived_lines(results) -> str:
    """The derived formula each ``--printed`` formula was checked against, and the witness."""
    from kalman.claims.report import result_record
    from kalman.export.paper_style import to_paper_latex
    from kalman.export.prose import rounded

    lines = []
    for result in results:
        record = result_record(result, timings=False)
        if record["derived_sympy"]:
            latex = to_paper_latex(result.outcome.derived, result.claim.notation)
            lines += [
                "",
                f"derived ({record['id']}): {latex}",
                f"  SymPy: {record['derived_sympy']}",
            ]
        witness = record["witness"]
        if witness:
            point = ", ".join(f"{k} = {v}" for k, v in witness["point"].items())
            printed, derived = (rounded(witness[k]) or witness[k] for k in ("printed", "derived"))
            lines.append(f"  at {point}: printed = {printed}, derived = {derived}")
    return "\n".join(lines) + "\n" if lines else ""


def run(args: argparse.Namespace) -> int:
    from kalman.claims.paper import read_paper_source
    from kalman.claims.registry import Verdict, load_registry
    from kalman.claims.report import (
        is_json_report,
        is_markdown_report,
        render_json,
        render_markdown,
        render_table,
        run_claims,
    )
    from kalman.claims.source_match import paper_transcription_problems

    scheduler = scheduler_address(args)  # refused in seconds, before any work
    registry = load_registry(args.claims)
    if args.list:
        width = max(len(i) for i in registry.ids())
        for c in registry.claims:
            print(f"{c.id.ljust(width)}  {c.location}")
        return 0
    if args.jobs < 1:
        raise UsageError(f"-j: must be at least 1, got {args.jobs}")
    ids = list(dict.fromkeys(args.ids))  # a claim named twice is run once
    selected = registry.select(ids) if ids else registry
    if args.json == "-" and args.markdown == "-":
        raise UsageError("--json - and --markdown -: only one report can go to standard output")
    refuse_same(
        [
            ("--json", args.json, "--markdown", args.markdown),
            ("--json", args.json, "--paper", args.paper),
            ("--markdown", args.markdown, "--paper", args.paper),
        ]
    )
    tex = None if not args.paper else read_paper_source(args.paper)
    printed = {}
    if args.printed:
        if len(ids) != 1:
            raise UsageError("--printed: give exactly one claim id")
        paper = installed_paper()
        notation = None if paper is None else paper.reading_notation
        printed[ids[0]] = _check_printed(selected.claims[0], args.printed, notation)
    # refuse bad destinations before any work; devices and FIFOs are opened now
    # and a file there that is not a report of kalman check is refused, never replaced
    destinations = {
        option: destination_for(path, option, ours)
        for option, path, ours in (
            ("--json", args.json, is_json_report),
            ("--markdown", args.markdown, is_markdown_report),
        )
        if path and path != "-"
    }
    try:
        # a report sent to standard output ("-") moves the table to standard error
        table_stream = sys.stderr if "-" in (args.json, args.markdown) else sys.stdout
        results = run_claims(
            selected,
            printed=printed,
            jobs=args.jobs,
            folders=tuple(args.claims),
            scheduler=scheduler,
            on_workers=report_workers,
        )
        columns = shutil.get_terminal_size().columns  # COLUMNS, the terminal, else 80
        table_stream.write(render_table(results, timings=args.timings, width=columns))
        if printed:  # what the given formula was compared with
            table_stream.write(_derived_lines(results))
        problems = []
        if tex is not None:
            name = Path(args.paper).name
            problems = paper_transcription_problems(selected, tex)
            if problems:
                print(
                    f"\n{len(problems)} printed formula(s) not found in {name}:", file=table_stream
                )
                for claim_id, formula in problems:
                    print(f"  {claim_id}: {formula}", file=table_stream)
            else:
                n = sum(len(c.printed_latex) for c in selected.claims)
                print(f"\nall {n} printed formulas found in {name}", file=table_stream)
        for option, path, render in (
            ("--json", args.json, render_json),
            ("--markdown", args.markdown, render_markdown),
        ):
            if path == "-":
                sys.stdout.write(render(results, timings=args.timings))
            elif path:
                destinations.pop(option).write(render(results, timings=args.timings))
    finally:
        for destination in destinations.values():
            destination.close()
    bad = {Verdict.REFUTED, Verdict.INCONCLUSIVE}
    if args.strict and (problems or any(r.outcome.verdict in bad for r in results)):
        return 1
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman check`` to the subcommands ``sub``."""
    parser = sub.add_parser("check", help="check the paper's claims (the main job)")
    parser.add_argument("ids", nargs="*", help="claim ids (default: all)")
    parser.add_argument("--list", action="store_true", help="list claim ids and locations")
    parser.add_argument(
        "--printed", action="append", help="check this LaTeX instead of the printed one"
    )
    parser.add_argument(
        "--json", metavar="FILE", help="write a machine-readable report (- for standard output)"
    )
    parser.add_argument(
        "--markdown", metavar="FILE", help="write a Markdown report (- for standard output)"
    )
    parser.add_argument(
        "--paper", metavar="FILE.tex", help="check transcriptions against the paper"
    )
    parser.add_argument(
        "--strict", action="store_true", help="exit 1 if any claim is refuted or inconclusive"
    )
    parser.add_argument("-j", "--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--timings", action="store_true", help="include wall times in the reports")
    add_claims_option(parser)
    add_scheduler_option(parser)
    add_paper_option(parser)
    parser.set_defaults(run=run)
