"""The ``kalman`` command line.

``kalman check`` (the main job) decides every registered claim of the paper;
``kalman show`` prints the derived model, Kalman determinants and brackets;
``kalman derive`` rewrites the derivations folder (also for a model file);
``kalman latex`` writes (and with ``--pdf`` compiles) the LaTeX document;
``kalman figures`` regenerates the paper's figures as PNG and PDF.
Bad usage or input prints one line and exits with status 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from kalman.errors import KalmanError

__all__ = ["main"]


class UsageError(Exception):
    """Bad usage: one line to stderr, exit status 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not the usage block
        raise UsageError(message)


def _writable(path: str) -> Path:
    p = Path(path)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{path}: the folder {parent} does not exist")
    if p.is_dir():
        raise UsageError(f"{path}: is a folder, not a file")
    return p


def _paper():
    """The installed paper (a :class:`kalman.claims.paper.Paper`), or ``None``."""
    from kalman.claims.paper import default_paper

    return default_paper()


def _cmd_check(args: argparse.Namespace) -> int:
    from kalman.claims.registry import Verdict, load_registry
    from kalman.claims.report import (
        paper_transcription_problems,
        render_json,
        render_markdown,
        render_table,
        run_claims,
        write_atomically,
    )
    from kalman.export.latex import parse_printed

    registry = load_registry(args.claims)
    if args.list:
        width = max(len(i) for i in registry.ids())
        for c in registry.claims:
            print(f"{c.id.ljust(width)}  {c.location}")
        return 0
    if args.jobs < 1:
        raise UsageError(f"-j: must be at least 1, got {args.jobs}")
    selected = registry.select(args.ids) if args.ids else registry
    if args.json == "-" and args.markdown == "-":
        raise UsageError("--json - and --markdown -: only one report can go to standard output")
    for path in (args.json, args.markdown):  # refuse bad destinations before any work
        if path and path != "-":
            _writable(path)
    # a report sent to standard output ("-") moves the table to standard error
    table_stream = sys.stderr if "-" in (args.json, args.markdown) else sys.stdout
    tex = None
    if args.paper:
        paper = Path(args.paper)
        if not paper.is_file():
            raise UsageError(f"--paper: no such file {args.paper}")
        tex = paper.read_text(encoding="utf-8", errors="replace")
    printed = {}
    if args.printed:
        if len(args.ids) != 1:
            raise UsageError("--printed: give exactly one claim id")
        paper = _paper()
        for text in args.printed:
            parse_printed(
                text, None if paper is None else paper.reading_notation
            )  # raises a one-line error if unparsable
        printed[args.ids[0]] = tuple(" ".join(t.split()) for t in args.printed)
    results = run_claims(selected, printed=printed, jobs=args.jobs, folders=tuple(args.claims))
    table_stream.write(render_table(results, timings=args.timings))
    if tex is not None:
        problems = paper_transcription_problems(selected, tex)
        if problems:
            print(
                f"\n{len(problems)} printed formula(s) not found in {Path(args.paper).name}:",
                file=table_stream,
            )
            for claim_id, formula in problems:
                print(f"  {claim_id}: {formula}", file=table_stream)
        else:
            n = sum(len(c.printed_latex) for c in selected.claims)
            print(f"\nall {n} printed formulas found in {Path(args.paper).name}", file=table_stream)
    for path, render in ((args.json, render_json), (args.markdown, render_markdown)):
        if path == "-":
            sys.stdout.write(render(results, timings=args.timings))
        elif path:
            write_atomically(path, render(results, timings=args.timings))
    bad = {Verdict.REFUTED, Verdict.INCONCLUSIVE}
    if args.strict and any(r.outcome.verdict in bad for r in results):
        return 1
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    import sympy as sp

    from kalman.analysis.controllability import kalman_determinant, partial_kalman_determinant
    from kalman.analysis.linearise import linearise
    from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow

    if args.flow not in BUILTIN_FLOWS:
        raise UsageError(f"--flow: unknown flow {args.flow!r} (one of {', '.join(BUILTIN_FLOWS)})")
    system = swimmer_in_flow(args.flow)
    print(f"Equations of motion of the spheroid in the {args.flow} flow (Faxén laws):")
    for s, rate in zip(system.states, system.field):
        print(f"  d{s.name}/dt = {sp.sstr(rate)}")
    lin = linearise(system)
    print("Kalman determinant det(B | B1 | B2) about (zbar, u_bar):")
    print(f"  {sp.sstr(kalman_determinant(lin))}")
    rest = linearise(system, 0)
    print("Partial Kalman determinant for (x, y) at u_bar = 0:")
    print(f"  {sp.sstr(partial_kalman_determinant(rest, ['x', 'y']))}")
    from kalman.analysis.pontryagin import hamiltonian
    from kalman.analysis.singular import singular_feedback

    print("Singular arcs of the minimum-time problem (H1 = 0 on an interval):")
    print(f"  {singular_feedback(hamiltonian(system)).note}")
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    from kalman.numerics.numeric import GENERATED, regenerate

    target = _writable(args.out) if args.out else GENERATED
    print(f"wrote {regenerate(target).name}")
    return 0


def _budget(value: float | None) -> float | None:
    if value is not None and not 0 < value < float("inf"):
        raise UsageError(f"--budget: must be a positive number of seconds, got {value:g}")
    return value


def _out_folder(path: str) -> Path:
    out = Path(path)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"{path}: the folder {parent} does not exist")
    if out.exists() and not out.is_dir():
        raise UsageError(f"{path}: exists and is not a folder")
    return out


def _model_systems(path: str | None) -> dict | None:
    """``{label: system}`` of a ``--model`` file, or ``None`` for the built-in models."""
    if not path:
        return None
    from kalman.systems.model_file import load_model_file

    model = load_model_file(path)
    return {model.label: model.system}


def _cmd_derive(args: argparse.Namespace) -> int:
    from kalman.export.derive import write_derivations

    budget = _budget(args.budget)
    systems = _model_systems(args.model)  # a bad file stops here, before anything is written
    label = next(iter(systems)) if systems else None
    out = _out_folder(args.out or (f"derivations-{label}" if label else "derivations"))
    paper = _paper()
    notation = None if paper is None else paper.notation
    records = () if systems is not None or paper is None else paper.records()
    if systems is None and paper is not None:
        systems = paper.systems()
    names = write_derivations(
        out, systems, records=records, notation=notation, budget_seconds=budget
    )
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    skipped = len(index["skipped"])
    print(
        f"wrote {len(names)} derived quantities to {out.name}/ ({skipped} not applicable, see README.md)"
    )
    return 0


def _cmd_latex(args: argparse.Namespace) -> int:
    from kalman.claims.report import write_atomically
    from kalman.export.document import (
        build_document,
        claim_records,
        derivation_groups,
        find_figures,
        read_report,
    )

    out = _writable(args.out)
    if out.suffix != ".tex":
        raise UsageError(f"--out: {args.out} must end in .tex")
    if args.jobs < 1:
        raise UsageError(f"-j: must be at least 1, got {args.jobs}")
    budget = _budget(args.budget)
    if args.pdf:
        from kalman.export.pdflatex import pdflatex_executable

        pdflatex_executable()  # fail before the work if it is missing
    figures_dir = Path(args.figures) if args.figures else Path("figures")
    if args.figures and not figures_dir.is_dir():
        raise UsageError(f"--figures: no such folder {args.figures}")
    claims = read_report(args.report) if args.report else None
    systems = _model_systems(args.model)
    paper = _paper()
    groups = derivation_groups(systems, paper=paper, budget_seconds=budget)
    if claims is None:
        claims = claim_records(jobs=args.jobs, folders=tuple(args.claims))
    tex_dir = out.resolve().parent
    specs = tuple if paper is None else paper.figures
    figures = find_figures(figures_dir, tex_dir, specs)
    note = f"No figure files were found in {figures_dir.as_posix()}/ (run kalman figures)."
    write_atomically(
        out,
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
    written = write_figures(out, specs)
    print(f"wrote {len(written)} files ({len(specs)} figures) to {out.as_posix()}/")
    return 0


def _add_model_options(parser: argparse.ArgumentParser, model_help: str) -> None:
    parser.add_argument("--model", metavar="FILE.py", help=model_help)
    parser.add_argument(
        "--budget", type=float, metavar="SECONDS", help="time allowed for each derivation step"
    )


def _add_claims_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--claims", action="append", default=[], metavar="DIR", help="also load claims from DIR"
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
    check.set_defaults(run=_cmd_check)
    show = sub.add_parser("show", help="print the derived model and Kalman determinants")
    show.add_argument("--flow", default="shear", help="built-in flow (default: shear)")
    show.set_defaults(run=_cmd_show)
    codegen = sub.add_parser("codegen", help="regenerate the generated NumPy module of the model")
    codegen.add_argument("--out", metavar="FILE", help="write here instead of the package")
    codegen.set_defaults(run=_cmd_codegen)
    derive = sub.add_parser("derive", help="rewrite the derivations folder from scratch")
    derive.add_argument(
        "--out", metavar="DIR", help="default: derivations (derivations-LABEL with --model)"
    )
    _add_model_options(derive, "derive for the SYSTEM or FLOW defined in FILE.py")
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
    latex.set_defaults(run=_cmd_latex)
    figures = sub.add_parser("figures", help="regenerate the paper's figures (PNG and PDF)")
    figures.add_argument("names", nargs="*", help="figure names or labels (default: all)")
    figures.add_argument("--out", default="figures", metavar="DIR", help="default: figures")
    figures.add_argument("--list", action="store_true", help="list the figures and stop")
    figures.set_defaults(run=_cmd_figures)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``kalman`` console script."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        return args.run(args)
    except UsageError as exc:
        print(f"kalman: error: {exc}", file=sys.stderr)
        return 2
    except KalmanError as exc:
        print(f"kalman: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"kalman: error: {exc.filename or ''}: {exc.strerror}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
