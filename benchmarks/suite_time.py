"""Wall time of the README's test command on a fresh clone with cold caches.

Clones the repository's committed ``HEAD`` into a temporary folder, makes a virtual
environment there, and times the README's two steps separately::

    pip install ".[test,plot]"
    pytest --durations=N

with an empty numba cache and an empty user cache (``NUMBA_CACHE_DIR`` and
``XDG_CACHE_HOME`` point at fresh folders of the clone), as CI runs it.  It prints
both wall times and the CPU time of their processes, the load average before and
after, pytest's last line and its slowest tests.  A timing is a measurement, never an
assertion: the target (the test command under 6 minutes on the 2-core machine) is read
off the printed figure.

The same machine has run the same commit's pytest in 5 min 24 s and in 6 min 50 s within
an hour, so a fixed reference workload (:data:`REFERENCE`: SymPy simplification and
factoring, and SymPy's Lark parser, the suite's two largest costs) is timed in the new
environment just before and just after pytest.  ``pytest / reference`` compares
commits measured at different times: a change of code moves it, a change of the
machine's speed moves both.

Run from the repository root: ``python benchmarks/suite_time.py [--durations N]
[--keep] [-- PYTEST ARGS ...]`` (arguments after ``--`` go to pytest, e.g.
``-- tests/library -x`` for a subset).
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
from pathlib import Path


def _load() -> str:
    """The 1, 5 and 15 minute load averages (empty where the system has none)."""
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return ""


#: the reference workload, run by the new environment's interpreter (a fixed computation)
REFERENCE = r"""
import time
import sympy as sp
from sympy.parsing.latex import parse_latex
start = time.perf_counter()
x, y, t = sp.symbols("x y t", real=True)
e = sp.expand((x + y * sp.cos(t) + 2) ** 7 * (x - sp.sin(t)) ** 4)
sp.factor(e)
sp.trigsimp(sp.expand((sp.cos(t) ** 2 - sp.sin(t) ** 2) ** 3 * (1 + x * sp.cos(2 * t))))
text = " + ".join(
    rf"\frac{{{k} \cdot x^{{{k}}}}}{{{k + 1}}} \cdot {{\cos{{\left({k} \cdot y \right)}}}}"
    for k in range(1, 25)
)
assert parse_latex(text, backend="lark").has(sp.cos)
print(f"{time.perf_counter() - start:.3f}")
"""


def _cpu() -> float:
    """CPU seconds (user and system) of the waited-for child processes so far."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed(
    command: list[str], cwd: Path, env: dict[str, str], log: Path
) -> tuple[float, float, int]:
    """Run ``command`` with its output in ``log``; ``(wall seconds, CPU seconds, exit status)``."""
    start, cpu = time.perf_counter(), _cpu()
    with log.open("w", encoding="utf-8") as stream:
        done = subprocess.run(command, cwd=cwd, env=env, stdout=stream, stderr=subprocess.STDOUT)
    return time.perf_counter() - start, _cpu() - cpu, done.returncode


def _reference(python: Path, cwd: Path, env: dict[str, str]) -> float:
    """Seconds of :data:`REFERENCE` in the environment of ``python``."""
    done = subprocess.run(
        [str(python), "-c", REFERENCE], cwd=cwd, env=env, capture_output=True, text=True, check=True
    )
    return float(done.stdout.strip().splitlines()[-1])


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
        if env.get("PYTHONDONTWRITEBYTECODE"):
            print(
                "PYTHONDONTWRITEBYTECODE is set: pytest rewrites every test module in each worker"
            )
        install, cpu, status = _timed(
            [str(bin_dir / "pip"), "install", "-q", ".[test,plot]"], clone, env, work / "pip.log"
        )
        print(f'pip install ".[test,plot]": {install:.0f} s wall, {cpu:.0f} s CPU (exit {status})')
        if status != 0:
            print((work / "pip.log").read_text(encoding="utf-8")[-2000:])
            return 1
        python = bin_dir / "python"
        before = _reference(python, work, env)
        command = [str(bin_dir / "pytest"), f"--durations={args.durations}", *args.pytest_args]
        tests, cpu, status = _timed(command, clone, env, work / "pytest.log")
        after = _reference(python, work, env)
        print(f"pytest: {tests:.0f} s wall, {cpu:.0f} s CPU (exit {status}); "
              f"load average after: {_load()}")  # fmt: skip
        print(f"reference workload: {before:.2f} s before pytest, {after:.2f} s after; "
              f"pytest / reference: {tests / ((before + after) / 2):.0f}")  # fmt: skip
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
