"""Every benchmark of the project, one table of ratios, written to ``docs/performance.md``.

Runs, in this one process (the ``kalman check`` runs as timed child processes):

* :mod:`bench_codegen` -- generated NumPy code against hand-written NumPy (CPU time);
* :mod:`bench_noise` -- Euler--Maruyama ensembles against drawing their normals alone
  (CPU time), on the default backend and on the NumPy fallback;
* :mod:`bench_mintime` -- the default ``solve_min_time(problem)`` on Figure 3 against the
  CasADi Opti baseline (multiple shooting, ``N = 200``, IPOPT defaults, ``expand=True``),
  with the error in ``T``; and ``global_step="auto"`` (labelled) against multiple shooting
  with ``IPOPT_OPTIONS`` (wall time, side by side);
* :mod:`bench_singular` -- the default solve on the textbook problems and the double
  integrator against the same CasADi baseline (wall time, side by side, best of
  ``SINGULAR_REPEAT``; the same ``T`` as CasADi's answer refined on a free grid), and on
  the problems with a known answer that answer to ``1e-10`` in under 0.5 s (issue 26);
* :mod:`bench_claims` -- every claim alone in a forked child (CPU time): the
  costliest one and the sum;
* :mod:`bench_check` -- the whole ``kalman check``, serial and ``-j 2`` (wall time).

It prints one table (measure, value, target, met) and writes it to
``docs/performance.md`` with a description of the machine and its load.  Every
number in the table and in the closing note comes from this run.

The prose of that file, above its marker line, is kept; everything below the
marker is replaced.  Run it from the repository root so that the sibling
benchmark modules import (``python benchmarks/run_all.py``):
``[--quick] [--check] [--no-write] [--skip NAME ...] [--singular NAME ...]``;
``--check`` exits with status 1 if a measured value misses its target.
"""

from __future__ import annotations

import argparse
import datetime as dt
import importlib
import importlib.metadata as metadata
import os
import platform
import statistics
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import bench_check
import bench_claims
import bench_codegen
import bench_noise

HERE = Path(__file__).resolve().parent
DOC = HERE.parent / "docs" / "performance.md"

#: the line of ``docs/performance.md`` after which this script writes; the text above is prose
MARKER = "<!-- measured: everything below is written by benchmarks/run_all.py -->"
NAMES = ("codegen", "noise", "mintime", "singular", "claims", "check")


@dataclass(frozen=True)
class Row:
    """One line of the table: a measured value and its target (``None``: no target)."""

    measure: str
    value: float
    unit: str
    target: str
    met: bool | None

    def cells(self) -> list[str]:
        """The row as table cells."""
        mark = {True: "yes", False: "no", None: "-"}[self.met]
        return [self.measure, f"{self.value:.3g}{self.unit}", self.target, mark]


def codegen_rows(quick: bool) -> list[Row]:
    """The slowest generated/hand-written ratio and the one per quantity."""
    timings = bench_codegen.run(10**5 if quick else 10**6, 5 if quick else 15, 20210101)
    rows = [Row(f"codegen {t.name}: generated / hand", t.ratio, " x", "<= 1", t.ratio <= 1)
            for t in timings]  # fmt: skip
    return rows


def noise_rows(quick: bool) -> list[Row]:
    """Ensemble / RNG floor on the default backend and on the NumPy fallback."""
    timing = bench_noise.measure(paths=1000, steps=400, repeat=2 if quick else 5)
    default = timing.default_backend
    rows = [
        Row(
            f"Euler-Maruyama 1000 paths, default install ({default}) / RNG floor",
            timing.ratio(default),
            " x",
            f"<= {bench_noise.TARGET:g}",
            timing.ratio(default) <= bench_noise.TARGET,
        )
    ]
    if default != "numpy":
        rows.append(
            Row(
                "Euler-Maruyama 1000 paths, NumPy fallback / RNG floor",
                timing.ratio("numpy"),
                " x",
                "-",
                None,
            )  # fmt: skip
        )
    return rows


def _casadi_bench(name: str, what: str):
    """The benchmark module ``name``, or ``None`` (said) when CasADi, the "bench" extra, is missing."""
    try:
        return importlib.import_module(name)
    except ImportError as error:
        print(f"{what} skipped: {error}")
        return None


def mintime_rows(quick: bool) -> list[Row]:
    """Figure 3: the default solve against the CasADi Opti baseline, and the error in ``T``."""
    bench_mintime = _casadi_bench("bench_mintime", "minimum time")
    if bench_mintime is None:
        return []
    ratios = bench_mintime.figure3(bench_mintime.TARGET_RATIOS, (bench_mintime.RATIO_N,),
                                   2 if quick else 3)  # fmt: skip
    if not ratios:
        return []
    N, target = bench_mintime.RATIO_N, bench_mintime.DEFAULT_TARGET
    rows = []
    for q in ratios:
        rows.append(Row(
            f"Figure 3, r = {q.r:g}: CasADi Opti (MS, N = {N}, IPOPT defaults, expand=True) / "
            "solve_min_time(problem), default options", q.default_ratio, " x", f">= {target:g}",
            q.default_ratio >= target,
        ))  # fmt: skip
    worst = max(q.T_error for q in ratios)
    limit = bench_mintime.T_ERROR
    rows.append(Row("Figure 3: largest error in T of the default solve (30-digit re-integration)",
                    worst, "", f"<= {limit:g}", worst <= limit))  # fmt: skip
    auto = statistics.median(q.auto_ratio for q in ratios)
    rows.append(Row(
        f'Figure 3 with SearchOptions(global_step="auto"): CasADi MS (N = {N}, IPOPT_OPTIONS, '
        "known-good start) / ours, median over r", auto, " x", f">= {bench_mintime.TARGET:g}",
        auto >= bench_mintime.TARGET,
    ))  # fmt: skip
    return rows


def singular_rows(quick: bool) -> list[Row]:
    """Textbook problems and the double integrator: the default solve against CasADi Opti."""
    bench_singular = _casadi_bench("bench_singular", "textbook problems")
    if bench_singular is None:
        return []
    unknown = sorted(set(SINGULAR) - set(bench_singular.PROBLEMS))
    if unknown:
        raise SystemExit(
            f"--singular: unknown problem(s) {unknown}; known: {sorted(bench_singular.PROBLEMS)}"
        )
    names = SINGULAR[:] or list(bench_singular.PROBLEMS)
    if quick:
        names = [n for n in names if n.startswith("double_integrator")]
    rows = []
    for c in bench_singular.measure(names, SINGULAR_REPEAT):
        if c.refused:  # the optimum chatters: no finite arc sequence, no T to compare
            rows.append(Row(f"{c.name}: solve_min_time(problem) {c.status}, seconds to refuse "
                            f"(CasADi Opti N = 200: T = {c.casadi_T:.6g}, a chattering "
                            "control's grid approximation)", c.ours_seconds, " s", "-", None))  # fmt: skip
            continue
        retried = "" if c.casadi_status == "Solve_Succeeded" else f"; CasADi: {c.casadi_status}"
        rows.append(Row(f"{c.name}: CasADi Opti (MS, N = 200, IPOPT defaults) / "
                        f"solve_min_time(problem), default options{retried}", c.ratio, " x",
                        f">= {bench_singular.SPEED_TARGET:g}",
                        c.ratio >= bench_singular.SPEED_TARGET))  # fmt: skip
        reference = (
            f"CasADi refined on a free grid, N = 200, from its own solve (target miss "
            f"{c.refined_miss:.0e} re-integrated; equal intervals: {c.uniform_gap:.1e})"
            if c.refined
            else f"CasADi Opti N = 200 (its free-grid refinement: {c.refined_status})"
        )
        rows.append(Row(f"{c.name}: abs(T - T_CasADi), {reference}", c.gap, "",
                        f"<= {bench_singular.T_TARGET:g}",
                        bool(c.gap <= bench_singular.T_TARGET)))  # fmt: skip
        if c.known_T is not None:  # a textbook answer: issue 26's targets, and CasADi's error
            casadi_error = abs(c.casadi_T - c.known_T)
            error = abs(c.ours_T - c.known_T)
            rows.append(Row(f"{c.name}: abs(T - T_known) (CasADi's: {casadi_error:.1e}, "
                            f"refined: {abs(c.refined_T - c.known_T):.1e})",
                            error, "", f"<= {TEXTBOOK_T:g}", bool(error <= TEXTBOOK_T)))  # fmt: skip
            rows.append(Row(f"{c.name}: solve_min_time(problem), default options, wall",
                            c.ours_seconds, " s", f"< {TEXTBOOK_SECONDS:g} s",
                            c.ours_seconds < TEXTBOOK_SECONDS))  # fmt: skip
    return rows


def claims_rows(quick: bool) -> list[Row]:
    """The CPU time of the costliest claim run alone, and of all claims each alone."""
    if not hasattr(os, "fork"):
        print("claims skipped: needs os.fork (POSIX)")
        return []
    costs = bench_claims.measure()
    worst = max(costs, key=lambda i: costs[i][0])
    seconds = costs[worst][0]
    total = sum(cpu for cpu, _ in costs.values())
    return [Row(f"costliest claim alone ({worst}), CPU", seconds, " s",
                f"<= {bench_claims.TARGET:g} s", seconds <= bench_claims.TARGET),
            Row(f"all {len(costs)} claims, each alone, CPU", total, " s", "-", None)]  # fmt: skip


#: worker counts of the timed ``kalman check`` runs (``--check-jobs``)
CHECK_JOBS: list[int] = [1, 2]

#: where to copy the last ``kalman check`` JSON report (``--keep-report``)
KEEP: list[Path] = []

#: issue 26: a textbook problem with a known answer is solved by the default call in under
#: this many seconds, with the known T to TEXTBOOK_T
TEXTBOOK_SECONDS = 0.5
TEXTBOOK_T = 1e-10
#: best of this many interleaved runs of ours and CasADi on each problem of ``bench_singular``
SINGULAR_REPEAT = 2

#: the problems of ``bench_singular`` to time (``--singular``; empty: all of them)
SINGULAR: list[str] = []


def check_rows(quick: bool) -> list[Row]:
    """Wall times of ``kalman check`` serial and ``-j 2``, and whether the reports agree."""
    runs = bench_check.measure(CHECK_JOBS, KEEP[0] if KEEP else None)
    rows = []
    for run in runs:
        load = f" (load {run.load_before:.1f} -> {run.load_after:.1f})"
        target = f"< {bench_check.TARGET:g} s" if run.jobs == 2 else "-"
        met = run.seconds < bench_check.TARGET if run.jobs == 2 else None
        rows.append(Row(f"kalman check -j {run.jobs}, wall{load}", run.seconds, " s", target, met))
        rows.append(Row(f"kalman check -j {run.jobs}, CPU of all its processes",
                        run.cpu_seconds, " s", "-", None))  # fmt: skip
    if sorted(r.jobs for r in runs) == [1, 2]:
        serial, parallel = sorted(runs, key=lambda r: r.jobs)
        rows.append(Row("kalman check: -j 2 / serial", parallel.seconds / serial.seconds,
                        " x", "-", None))  # fmt: skip
    if len(runs) >= 2:
        same = bench_check.identical(runs)
        rows.append(Row("kalman check: reports identical across -j", float(same), "", "1", same))
    return rows


RUNNERS: dict[str, Callable[[bool], list[Row]]] = {
    "codegen": codegen_rows,
    "noise": noise_rows,
    "mintime": mintime_rows,
    "singular": singular_rows,
    "claims": claims_rows,
    "check": check_rows,
}


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "not installed"


def machine() -> list[str]:
    """A description of this machine and installation, one item per line."""
    model = platform.processor() or "unknown processor"
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    packages = ", ".join(
        f"{p} {_version(p)}" for p in ("numpy", "scipy", "sympy", "numba", "casadi")
    )
    return [
        f"{model}, {os.cpu_count()} logical cores, {platform.system()} {platform.machine()}",
        f"Python {platform.python_version()}; {packages}",
        f"load average (1, 5, 15 min) at the end of the run: {load}",
    ]


def table(rows: list[Row]) -> str:
    """The rows as a Markdown table."""
    lines = ["| Measure | Value | Target | Met |", "|---|---|---|---|"]
    lines += ["| " + " | ".join(r.cells()) + " |" for r in rows]
    return "\n".join(lines)


def document(old: str, rows: list[Row], date: str, quick: bool) -> str:
    """``docs/performance.md``: its prose up to :data:`MARKER`, then this run's numbers."""
    header = old.split(MARKER, 1)[0].rstrip() + "\n\n" + MARKER
    missed = [r.measure for r in rows if r.met is False]
    note = "every target met" if not missed else "targets missed: " + "; ".join(missed)
    return "\n".join([
        header, "", f"## Measured on {date}{' (quick settings)' if quick else ''}", "",
        *(f"- {line}" for line in machine()), "", table(rows), "",
        f"Closing note: {len(rows)} measures, {note}.", "",
    ])  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Run the selected benchmarks, print the table, write the document."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer points, repeats and runs")
    parser.add_argument("--check", action="store_true", help="exit 1 if a target is missed")
    parser.add_argument("--no-write", action="store_true", help=f"do not write {DOC.name}")
    parser.add_argument("--skip", nargs="*", default=[], choices=NAMES)
    parser.add_argument("--check-jobs", type=int, nargs="+", default=[1, 2],
                        help="worker counts of the timed kalman check runs")  # fmt: skip
    parser.add_argument("--keep-report", type=Path, default=None, metavar="FILE")
    parser.add_argument("--singular", nargs="+", default=[], metavar="NAME",
                        help="time only these problems of bench_singular (default: all)")  # fmt: skip
    args = parser.parse_args(argv)
    CHECK_JOBS[:] = args.check_jobs
    SINGULAR[:] = args.singular
    KEEP[:] = [args.keep_report] if args.keep_report else []
    rows: list[Row] = []
    for name in NAMES:
        if name not in args.skip:
            print(f"== {name}", flush=True)
            rows += RUNNERS[name](args.quick)
    print()
    print(table(rows))
    for line in machine():
        print(line)
    if not args.no_write:
        date = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d")
        old = DOC.read_text(encoding="utf-8") if DOC.exists() else "# Performance\n"
        DOC.write_text(document(old, rows, date, args.quick), encoding="utf-8")
        print(f"wrote {DOC.relative_to(HERE.parent)}")
    return 1 if args.check and any(r.met is False for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
