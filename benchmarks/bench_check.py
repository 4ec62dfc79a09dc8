"""Wall time of the whole ``kalman check``, serial and over two workers.

Each run is a fresh ``kalman check`` process, as a user starts it, timed from
here, with the CPU time of all its processes (user plus system, workers
included); the load average of the machine before and after each run is
printed with it, because on a shared machine the wall time depends on what
else runs.
The JSON reports of the runs are compared: they must be byte-identical (the
verdicts do not depend on the number of workers), and ``--check`` fails if not.

Each run starts as on a fresh install: ``KALMAN_CACHE_DIR`` points at a new empty
folder, so there is no history of earlier runs (the claims are ordered by the
estimate the paper ships, ``checks/claim-costs.json``) and no compiled step kernel;
``--cold-numba`` also gives numba an empty cache (``NUMBA_CACHE_DIR``), so that the
minimum-time kernels are compiled too.

``--warm`` runs the last command once more on the cache the first run of it left (its
cost history and compiled kernels), as a user's second run.

Run ``python benchmarks/bench_check.py [--jobs 1 2] [--cold-numba] [--warm] [--check [SECONDS]]``;
``--check`` exits with status 1 if the run with the most workers takes longer
than ``SECONDS`` (default 20, the target of issues 14 and 22).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

#: the target of issues 14 and 22 for ``kalman check -j 2`` on two cores, in seconds
TARGET = 20.0


@dataclass(frozen=True)
class CheckRun:
    """One timed ``kalman check -j jobs`` and the load average around it."""

    jobs: int
    warm: bool
    seconds: float
    cpu_seconds: float
    load_before: float
    load_after: float
    report: bytes


def _kalman() -> list[str]:
    found = shutil.which("kalman", path=str(Path(sys.executable).parent))
    return [found] if found else [sys.executable, "-m", "kalman.cli.main"]


def time_check(
    jobs: int, cold_numba: bool = False, cache: Path | None = None, warm: bool = False
) -> CheckRun:
    """Run ``kalman check -j jobs --json FILE`` in a fresh process, as on a fresh install.

    ``cache`` is the user cache folder to use (by default a new empty one); ``warm``
    labels a run on a folder an earlier run filled.
    """
    with tempfile.TemporaryDirectory() as directory:
        report = Path(directory) / "report.json"
        folder = cache if cache is not None else Path(directory) / "cache"
        env = {**os.environ, "KALMAN_CACHE_DIR": str(folder)}
        if cold_numba:
            env["NUMBA_CACHE_DIR"] = str(Path(directory) / "numba")
        before = os.getloadavg()[0]
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        done = subprocess.run(
            [*_kalman(), "check", "-j", str(jobs), "--json", str(report)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            check=False,
            env=env,
        )
        seconds = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - usage.ru_utime) + (after.ru_stime - usage.ru_stime)
        if done.returncode != 0:
            raise SystemExit(f"kalman check -j {jobs} failed: {done.stderr.strip()[-300:]}")
        return CheckRun(jobs, warm, seconds, cpu, before, os.getloadavg()[0], report.read_bytes())


def measure(
    jobs: Sequence[int] = (1, 2),
    keep: Path | None = None,
    cold_numba: bool = False,
    warm: bool = False,
) -> list[CheckRun]:
    """Time one run per entry of ``jobs``; ``keep`` receives the last JSON report.

    With ``warm``, the last entry runs twice on one cache folder: empty, then as the
    first run left it.
    """
    runs = [time_check(j, cold_numba) for j in jobs[:-1]] if warm else []
    if warm and jobs:
        with tempfile.TemporaryDirectory() as directory:
            cache = Path(directory) / "cache"
            runs.append(time_check(jobs[-1], cold_numba, cache))
            runs.append(time_check(jobs[-1], cold_numba, cache, warm=True))
    elif not warm:
        runs = [time_check(j, cold_numba) for j in jobs]
    if keep is not None and runs:
        keep.write_bytes(runs[-1].report)
    return runs


def identical(runs: Sequence[CheckRun]) -> bool:
    """Whether every run wrote the same JSON report."""
    return len({r.report for r in runs}) <= 1


def main(argv: list[str] | None = None) -> int:
    """Print the wall times; with ``--check``, fail when the last run misses the target."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--check", type=float, nargs="?", const=TARGET, default=None)
    parser.add_argument("--cold-numba", action="store_true", help="an empty numba cache too")
    parser.add_argument("--warm", action="store_true", help="the last run again, cache kept")
    args = parser.parse_args(argv)
    runs = measure(args.jobs, cold_numba=args.cold_numba, warm=args.warm)
    print(f"{'run':<22}{'wall (s)':>10}{'CPU (s)':>9}{'load before':>13}{'load after':>12}")
    for r in runs:
        label = f"kalman check -j {r.jobs}" + (", warm" if r.warm else "")
        print(f"{label:<22}{r.seconds:>10.1f}{r.cpu_seconds:>9.1f}"
              f"{r.load_before:>13.2f}{r.load_after:>12.2f}")  # fmt: skip
    same = identical(runs)
    print(f"{os.cpu_count()} logical cores; reports identical across runs: {same}")
    last = max((r for r in runs if not r.warm), key=lambda r: r.jobs)
    if args.check is not None and (last.seconds > args.check or not same):
        print(f"-j {last.jobs}: {last.seconds:.1f} s (target {args.check:g} s), "
              f"identical reports: {same}", file=sys.stderr)  # fmt: skip
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
