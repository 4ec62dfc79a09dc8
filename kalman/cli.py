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
the user's Python code, as a plugin would.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from kalman.errors import KalmanError
from kalman.mintime_command import add_mintime_parser, run_mintime_command
from kalman.paper_option import add_paper_option, apply_paper_option

if TYPE_CHECKING:  # only for the annotations: the command line imports lazily
    from kalman.claims.registry import Claim
    from kalman.claims.report import Destination
    from kalman.export.latex import Notation

__all__ = ["main"]


class UsageError(Exception):
    """Bad usage: one line to stderr, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not the usage block
        raise UsageError(message)


def _destination(path: str, what: str) -> Destination:
    """A checked :class:`kalman.claims.report.Destination` for ``path`` (refused: exit 2)."""
    from kalman.claims.report import open_destination

    return open_destination(path, what)


def _refuse_same(pairs: Sequence[tuple[str, str | None, str, str | None]]) -> None:
    """Refuse two options naming one file (``--json`` over ``--paper`` would overwrite it)."""
    from kalman.claims.report import same_file

    for name_a, a, name_b, b in pairs:
        if a and b and a != "-" and b != "-" and same_file(a, b):
            raise UsageError(f"{name_a} and {name_b}: both name {a}; give two different files")


def _paper():
    """The installed paper (a :class:`kalman.claims.paper.Paper`), or ``None``."""
    from kalman.claims.paper import default_paper

    return default_paper()


def _shape(parsed: object) -> str:
    """What a parsed formula is, in words: a relation, an expression, an m x n matrix."""
    import sympy as sp

    from kalman.export.forms import Approximately

    if isinstance(parsed, sp.MatrixBase):
        return f"a {parsed.rows}x{parsed.cols} matrix"
    if isinstance(parsed, sp.core.relational.Relational | Approximately):
        return "a relation"
    return "an expression"


def _check_printed(
    claim: Claim, texts: Sequence[str], notation: Notation | None
) -> tuple[str, ...]:
    """``--printed`` formulas that have the number and kinds of the claim's registered ones."""
    from kalman.export.latex import LatexParseError, parse_printed

    expected = claim.printed_latex
    if not expected:
        raise UsageError(f"--printed: claim {claim.id} takes no printed formula")
    if len(texts) != len(expected):
        raise UsageError(
            f"--printed: claim {claim.id} expects {len(expected)} formula(s) "
            f"(one --printed each, in registry order), got {len(texts)}"
        )
    for k, (text, registered) in enumerate(zip(texts, expected, strict=True), start=1):
        given = _shape(parse_printed(text, notation))  # a one-line error if unparsable
        try:
            wanted = _shape(parse_printed(registered, notation))
        except LatexParseError:
            continue  # the registered formula is not one the parser reads: nothing to compare
        if given != wanted:
            raise UsageError(
                f"--printed: formula {k} of claim {claim.id} must be {wanted}, got {given}"
            )
    return tuple(" ".join(t.split()) for t in texts)


def _cmd_check(args: argparse.Namespace) -> int:
    from kalman.claims.paper import read_paper_source
    from kalman.claims.registry import Verdict, load_registry
    from kalman.claims.report import (
        paper_transcription_problems,
        render_json,
        render_markdown,
        render_table,
        run_claims,
    )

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
    _refuse_same(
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
        paper = _paper()
        notation = None if paper is None else paper.reading_notation
        printed[ids[0]] = _check_printed(selected.claims[0], args.printed, notation)
    # refuse bad destinations before any work; devices and FIFOs are opened now
    destinations = {
        option: _destination(path, option)
        for option, path in (("--json", args.json), ("--markdown", args.markdown))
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
            scheduler=_scheduler(args),
            on_workers=_report_workers,
        )
        table_stream.write(render_table(results, timings=args.timings))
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


def _system_for(args: argparse.Namespace):
    """The system of ``--model``, else the swimmer in the built-in ``--flow``."""
    from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow

    if args.model:
        from kalman.systems.model_file import load_model_file

        if args.flow is not None:
            raise UsageError("--flow and --model: give one of them")
        return load_model_file(args.model, budget_seconds=_budget(args.budget)).system
    flow = args.flow or "shear"
    if flow not in BUILTIN_FLOWS:
        raise UsageError(f"--flow: unknown flow {flow!r} (one of {', '.join(BUILTIN_FLOWS)})")
    return swimmer_in_flow(flow)


def _scheduler(args: argparse.Namespace) -> str | None:
    """The validated ``--scheduler`` address, or ``None`` for an in-process run."""
    from kalman.numerics.tasks import parse_scheduler

    return parse_scheduler(getattr(args, "scheduler", None)).address


def _report_workers(workers: tuple[str, ...]) -> None:
    """Say on standard error which Dask workers ran the tasks (never in a report)."""
    print(f"ran on {len(workers)} Dask worker(s): {', '.join(workers)}", file=sys.stderr)


def _add_scheduler_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the work on Dask: 'local' (a LocalCluster) or tcp://HOST:PORT",
    )


def _cmd_show(args: argparse.Namespace) -> int:
    import sympy as sp

    from kalman.analysis.controllability import kalman_determinant, partial_kalman_determinant
    from kalman.analysis.linearise import linearise

    system = _system_for(args)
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
    from kalman.analysis.pontryagin import hamiltonian
    from kalman.analysis.singular import singular_feedback

    print("Singular arcs of the minimum-time problem (H1 = 0 on an interval):")
    try:
        print(f"  {singular_feedback(hamiltonian(system)).note}")
    except KalmanError as exc:  # several controls, or not control-affine
        print(f"  not applicable: {exc}")
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    from kalman.numerics.codegen import PrintOptions, print_module, write_module
    from kalman.numerics.numeric import GENERATED, derived_quantities, fresh_text

    if args.model:
        system = _system_for(args)
        default = f"{Path(args.model).stem}_numeric.py"
    else:
        system, default = None, GENERATED.name
    out = args.out or default  # the current folder, never the installed package
    if not out.endswith(".py"):
        raise UsageError(f"--out: {out} must end in .py")
    destination = _destination(out, "--out")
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


#: the largest --budget (about 11 days; a timer much longer overflows the platform's time_t)
_MAX_BUDGET = 1e6


def _budget(value: float | None) -> float | None:
    """A ``--budget`` checked to be a positive number of seconds, at most :data:`_MAX_BUDGET`."""
    if value is not None and not 0 < value <= _MAX_BUDGET:
        raise UsageError(
            f"--budget: must be a positive number of seconds up to {_MAX_BUDGET:g}, got {value:g}"
        )
    return value


def _out_folder(path: str) -> Path:
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{path}: the folder {parent} does not exist")
    if out.exists() and not out.is_dir():
        raise UsageError(f"{path}: exists and is not a folder")
    return out


def _model_systems(path: str | None, budget: float | None = None) -> dict | None:
    """``{label: system}`` of a ``--model`` file, or ``None`` for the built-in models."""
    if not path:
        return None
    from kalman.systems.model_file import load_model_file

    model = load_model_file(path, budget_seconds=budget)
    return {model.label: model.system}


def _cmd_derive(args: argparse.Namespace) -> int:
    from kalman.export.derive import write_derivations
    from kalman.export.folders import check_out_folder

    budget = _budget(args.budget)
    # a bad file stops here, before anything is written
    systems = _model_systems(args.model, budget)
    label = next(iter(systems)) if systems else None
    out = _out_folder(args.out or (f"derivations-{label}" if label else "derivations"))
    check_out_folder(out, force=args.force)  # before the work, not after it
    paper = _paper()
    notation = None if paper is None else paper.notation
    records = () if systems is not None or paper is None else paper.records()
    if systems is None and paper is not None:
        systems = paper.systems()
    names = write_derivations(
        out, systems, records=records, notation=notation, budget_seconds=budget, force=args.force
    )
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    skipped = len(index["skipped"])
    print(
        f"wrote {len(names)} derived quantities to {out.name}/ ({skipped} not applicable, see README.md)"
    )
    return 0


def _cmd_latex(args: argparse.Namespace) -> int:
    if not args.out.endswith(".tex"):
        raise UsageError(f"--out: {args.out} must end in .tex")
    _refuse_same([("--out", args.out, "--report", args.report)])
    destination = _destination(args.out, "--out")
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
    budget = _budget(args.budget)
    scheduler = _scheduler(args)  # refused before any work
    if args.pdf:
        from kalman.export.pdflatex import pdflatex_executable

        pdflatex_executable()  # fail before the work if it is missing
    figures_dir = Path(args.figures) if args.figures else Path("figures")
    if args.figures and not figures_dir.is_dir():
        raise UsageError(f"--figures: no such folder {args.figures}")
    claims = read_report(args.report) if args.report else None
    systems = _model_systems(args.model, budget)
    paper = _paper()
    groups = derivation_groups(systems, paper=paper, budget_seconds=budget)
    if claims is None:
        claims = claim_records(
            jobs=args.jobs,
            folders=tuple(args.claims),
            scheduler=scheduler,
            on_workers=_report_workers,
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


def _cmd_figures(args: argparse.Namespace) -> int:
    from kalman.export.figures import select_figures, write_figures

    paper = _paper()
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
    out = _out_folder(args.out)
    written = write_figures(out, specs, scheduler=_scheduler(args))
    print(f"wrote {len(written)} files ({len(specs)} figures) to {out.as_posix()}/")
    return 0


#: said wherever an option runs a user's Python, as for any plugin
_RUNS_CODE = "runs the file's Python code, like a plugin: use only files you trust"


def _cmd_sweep(args: argparse.Namespace) -> int:
    from kalman.sweep_command import run_sweep_command

    return run_sweep_command(
        args,
        paper=_paper(),
        scheduler=_scheduler(args),
        out_folder=_out_folder,
        report_workers=_report_workers,
    )


def _cmd_mintime(args: argparse.Namespace) -> int:
    return run_mintime_command(args, budget=_budget(args.budget), destination=_destination)


def _add_model_options(parser: argparse.ArgumentParser, model_help: str) -> None:
    parser.add_argument("--model", metavar="FILE.py", help=f"{model_help} ({_RUNS_CODE})")
    parser.add_argument(
        "--budget",
        type=float,
        metavar="SECONDS",
        help="time allowed for running --model and for each derivation step",
    )


def _add_claims_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--claims",
        action="append",
        default=[],
        metavar="DIR",
        help="also load claims from DIR (imports its *.py check modules: use only folders you trust)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``kalman`` command."""
    parser = _Parser(prog="kalman", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    check = sub.add_parser("check", help="check the paper's claims (the main job)")
    check.add_argument("ids", nargs="*", help="claim ids (default: all)")
    check.add_argument("--list", action="store_true", help="list claim ids and locations")
    check.add_argument(
        "--printed", action="append", help="check this LaTeX instead of the printed one"
    )
    check.add_argument(
        "--json", metavar="FILE", help="write a machine-readable report (- for standard output)"
    )
    check.add_argument(
        "--markdown", metavar="FILE", help="write a Markdown report (- for standard output)"
    )
    check.add_argument("--paper", metavar="FILE.tex", help="check transcriptions against the paper")
    check.add_argument(
        "--strict", action="store_true", help="exit 1 if any claim is refuted or inconclusive"
    )
    check.add_argument("-j", "--jobs", type=int, default=1, help="worker processes")
    check.add_argument("--timings", action="store_true", help="include wall times in the reports")
    _add_claims_option(check)
    _add_scheduler_option(check)
    check.set_defaults(run=_cmd_check)
    show = sub.add_parser("show", help="print the derived model and Kalman determinants")
    show.add_argument("--flow", help="built-in flow (default: shear)")
    _add_model_options(show, "show the SYSTEM or FLOW defined in FILE.py")
    show.set_defaults(run=_cmd_show)
    codegen = sub.add_parser("codegen", help="write the generated NumPy module of a model")
    codegen.add_argument(
        "--out",
        metavar="FILE.py",
        help="default: swimmer_shear.py (FILE_numeric.py with --model) in the current folder; "
        "a source checkout refreshes its copy with --out kalman/_generated/swimmer_shear.py",
    )
    _add_model_options(codegen, "generate for the SYSTEM or FLOW defined in FILE.py")
    codegen.set_defaults(run=_cmd_codegen, flow=None)
    derive = sub.add_parser("derive", help="rewrite the derivations folder from scratch")
    derive.add_argument(
        "--out", metavar="DIR", help="default: derivations (derivations-LABEL with --model)"
    )
    _add_model_options(derive, "derive for the SYSTEM or FLOW defined in FILE.py")
    derive.add_argument(
        "--force",
        action="store_true",
        help="replace a non-empty --out folder that is not an earlier kalman derive output",
    )
    derive.set_defaults(run=_cmd_derive)
    latex = sub.add_parser("latex", help="write a LaTeX document of derivations, claims, figures")
    latex.add_argument(
        "--out", default="kalman.tex", metavar="FILE.tex", help="default: kalman.tex"
    )
    latex.add_argument("--pdf", action="store_true", help="also compile it with pdflatex")
    latex.add_argument(
        "--report", metavar="REPORT.json", help="take verdicts from kalman check --json output"
    )
    latex.add_argument(
        "--figures", metavar="DIR", help="include the PDF/PNG figures of DIR (default: figures)"
    )
    _add_model_options(latex, "derivations of FILE.py instead of the built-in flows")
    latex.add_argument("-j", "--jobs", type=int, default=1, help="worker processes for the checks")
    _add_claims_option(latex)
    _add_scheduler_option(latex)
    latex.set_defaults(run=_cmd_latex)
    figures = sub.add_parser("figures", help="regenerate the paper's figures (PNG and PDF)")
    figures.add_argument("names", nargs="*", help="figure names or labels (default: all)")
    figures.add_argument("--out", default="figures", metavar="DIR", help="default: figures")
    figures.add_argument("--list", action="store_true", help="list the figures and stop")
    _add_scheduler_option(figures)
    figures.set_defaults(run=_cmd_figures)
    sweep = sub.add_parser("sweep", help="run a declared parameter sweep: a CSV table and a figure")
    sweep.add_argument("file", nargs="?", help="FILE.toml, or the name of a shipped sweep")
    sweep.add_argument("--out", default="sweeps", metavar="DIR", help="default: sweeps")
    sweep.add_argument("--list", action="store_true", help="list the shipped sweeps and stop")
    _add_scheduler_option(sweep)
    sweep.set_defaults(run=_cmd_sweep)
    add_mintime_parser(sub, _cmd_mintime)
    add_paper_option(check, derive, latex, figures)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``kalman`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        apply_paper_option(args)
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
