"""Wall time of the README's test command on a fresh clone with cold caches.

Clones the repository's committed ``HEAD`` into a temporary folder, makes a virtual
environment there, and times the README's two steps separately::

    pip install ".[test,plot]"
    pytest --durations=N

with an empty numba cache and an empty user cache (``NUMBA_CACHE_DIR`` and
``XDG_CACHE_HOME`` point at fresh folders of the clone), as CI runs it.  It prints
both wall times, the load average before and after, pytest's last line and its
slowest tests.  A timing is a measurement, never an assertion: the target (the test
command under 6 minutes on the 2-core machine) is read off the printed figure.

Run from the repository root: ``python benchmarks/suite_time.py [--durations N]
[--keep] [-- PYTEST ARGS ...]`` (arguments after ``--`` go to pytest, e.g.
``-- tests/library -x`` for a subset).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _load() -> str:
    """The 1, 5 and 15 minute load averages (empty where the system has none)."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return ""


def _timed(command: list[str], cwd: Path, env: dict[str, str], log: Path) -> tuple[float, int]:
    """Run ``command`` with its output in ``log``; ``(wall seconds, exit status)``."""
    start = time.perf_counter()
    with log.open("w", encoding="utf-8") as stream:
        done = subprocess.run(command, cwd=cwd, env=env, stdout=stream, stderr=subprocess.STDOUT)
    return time.perf_counter() - start, done.returncode


def main(argv: list[str] | None = None) -> int:
    """Clone, install and test; print the timings."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=int, default=30, help="slowest tests to list")
    parser.add_argument("--keep", action="store_true", help="keep the clone (its path is printed)")
    parser.add_argument("pytest_args", nargs="*", help="extra arguments for pytest (after --)")
    args = parser.parse_args(argv)
    root = Path(__file__).resolve().parents[1]
    work = Path(tempfile.mkdtemp(prefix="kalman-test-time-"))
    try:
        clone = work / "clone"
        subprocess.run(["git", "clone", "--quiet", str(root), str(clone)], check=True)
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "VIRTUAL_ENV")}
        env["XDG_CACHE_HOME"] = str(work / "cache")
        env["NUMBA_CACHE_DIR"] = str(work / "numba")
        env["TMPDIR"] = str(work / "tmp")
        (work / "tmp").mkdir()
        subprocess.run([sys.executable, "-m", "venv", str(work / "venv")], check=True)
        bin_dir = work / "venv" / ("Scripts" if os.name == "nt" else "bin")
        env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
        print(f"load average before: {_load()}")
        install, status = _timed(
            [str(bin_dir / "pip"), "install", "-q", ".[test,plot]"], clone, env, work / "pip.log"
        )
        print(f'pip install ".[test,plot]": {install:.0f} s wall (exit {status})')
        if status != 0:
            print((work / "pip.log").read_text(encoding="utf-8")[-2000:])
            return 1
        command = [str(bin_dir / "pytest"), f"--durations={args.durations}", *args.pytest_args]
        tests, status = _timed(command, clone, env, work / "pytest.log")
        print(f"pytest: {tests:.0f} s wall (exit {status}); load average after: {_load()}")
        lines = (work / "pytest.log").read_text(encoding="utf-8").splitlines()
        start = next((i for i, line in enumerate(lines) if "slowest" in line), len(lines))
        print("\n".join(lines[start : start + args.durations + 1]))
        print(lines[-1] if lines else "")
        return status
    finally:
        if args.keep:
            print(f"kept {work}")
        else:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
