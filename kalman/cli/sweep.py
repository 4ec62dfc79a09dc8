"""The ``kalman sweep`` command: a declared sweep from a TOML file to a CSV table and a figure."""

from __future__ import annotations

import argparse
from pathlib import Path

from kalman.cli.options import add_scheduler_option, out_folder, report_workers
from kalman.cli.options import installed_paper as find_paper
from kalman.cli.options import scheduler_address as scheduler_of
from kalman.errors import UsageError

__all__ = ["add_parser", "run", "shipped_sweeps"]


def _sweep_file(name: str, paper) -> Path:
    """``name`` as a path, or the paper's shipped sweep of that file name."""
    path = Path(name)
    if path.exists():  # a FIFO or a folder is refused by the reader, with what it is
        return path
    shipped = shipped_sweeps(paper)
    stem = path.name if path.suffix == ".toml" else f"{path.name}.toml"
    if stem in shipped:
        return shipped[stem]
    known = ", ".join(sorted(shipped)) or "none"
    raise UsageError(f"no such sweep file {name} (shipped sweeps: {known})")


def shipped_sweeps(paper) -> dict[str, Path]:
    """The sweep files a paper ships in its ``sweeps`` subpackage, by file name."""
    from importlib.resources import files

    if paper is None:
        return {}
    try:
        folder = files(f"{paper.package}.sweeps")
    except ModuleNotFoundError:
        return {}
    return {p.name: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def run(args: argparse.Namespace) -> int:
    """``kalman sweep``: run the sweep ``args.file`` and write its CSV and figure into ``args.out``."""
    from kalman.claims.report import write_atomically
    from kalman.export.folders import claim_files, record_files
    from kalman.runtime.sweep import (
        load_sweep,
        registered_experiments,
        render_csv,
        run_sweep,
        sweep_points,
    )

    paper = find_paper()
    scheduler = scheduler_of(args)
    if args.list:
        for name, path in sorted(shipped_sweeps(paper).items()):
            spec = load_sweep(path)
            print(f"{name}  {len(sweep_points(spec))} points  {spec.title}")
        return 0
    if args.experiments:
        for name, where in registered_experiments().items():
            print(f"{name}  {where}")
        return 0
    if not args.file:
        raise UsageError("sweep: give a sweep file FILE.toml (or --list)")
    spec = load_sweep(_sweep_file(args.file, paper))
    out = out_folder(args.out)
    try:
        from kalman.export.sweep_figure import write_sweep_figure
    except ImportError:
        raise UsageError("sweep figures need matplotlib: pip install 'kalman[plot]'") from None
    names = [f"{spec.name}.csv", f"{spec.name}.png"]
    claim_files(out, names)  # a user's file of the same name is never replaced
    result = run_sweep(spec, scheduler=scheduler)
    out.mkdir(parents=True, exist_ok=True)
    write_atomically(out / names[0], render_csv(result))
    write_sweep_figure(result, out / names[1])
    record_files(out, names)
    print(f"wrote {spec.name}.csv ({len(result.rows)} points) and {spec.name}.png "
          f"to {out.as_posix()}/")  # fmt: skip
    if scheduler is not None:
        report_workers(result.workers)
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``kalman sweep`` to the subcommands ``sub``."""
    parser = sub.add_parser(
        "sweep", help="run a declared parameter sweep: a CSV table and a figure"
    )
    parser.add_argument("file", nargs="?", help="FILE.toml, or the name of a shipped sweep")
    parser.add_argument("--out", default="sweeps", metavar="DIR", help="default: sweeps")
    parser.add_argument("--list", action="store_true", help="list the shipped sweeps and stop")
    parser.add_argument(
        "--experiments",
        action="store_true",
        help="list the registered experiments a sweep file may name, and stop",
    )
    add_scheduler_option(parser)
    parser.set_defaults(run=run)
