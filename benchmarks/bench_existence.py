"""The cost of the existence checks of the certificate in a default Figure 3 solve.

The certificate (:mod:`kalman.mintime.certificates.certificate`) checks, where the
necessary conditions hold, that the candidate stands for an extremal that exists
(:mod:`kalman.mintime.certificates.existence`): the terminal miss re-integrated at
high precision with mpmath, the effect of every arc on the target, and the proved
lower bound on ``T``.  This benchmark times ``solve_min_time(problem)`` with its
default options on the Figure 3 problems (``r in {1, 1.25, 1.5, 1.75, 2}``, the
problems of :mod:`bench_mintime`) as a user calls it, and the same solve with the
existence checks replaced by none (patched out for the measurement only), in turn
in this one process, best of ``--repeat`` rounds, in CPU time of this process (the
solve runs on one thread; wall time on a shared machine varies with the load by
more than the difference measured).  The ratio is the price of the checks; the
answers are compared (same sequence, same ``T``).

Run ``python benchmarks/bench_existence.py [--repeat K]`` from the repository root.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Sequence
from unittest import mock

from bench_mintime import problem_for

import kalman.mintime.certificates.certificate as certificate
from kalman.mintime.search import solve_min_time

#: the aspect ratios of Figure 3 and its target
RATIOS = (1.0, 1.25, 1.5, 1.75, 2.0)
TARGET = {"x": 1.0, "y": 2.0}


def _solve_all(problems) -> list:
    return [solve_min_time(p) for p in problems]


def _solve_all_unchecked(problems) -> list:
    with mock.patch.object(certificate, "_existence", lambda *args: []):
        return _solve_all(problems)


def interleaved_cpu_seconds(runs: dict, repeat: int) -> dict[str, float]:
    """Best-of-``repeat`` CPU time of each run, the runs taken in turn in every round."""
    best = dict.fromkeys(runs, math.inf)
    for _ in range(repeat):
        for name, run in runs.items():
            start = time.process_time()
            run()
            best[name] = min(best[name], time.process_time() - start)
    return best


def main(argv: Sequence[str] | None = None) -> float:
    """Print the side-by-side times and return the ratio (with checks / without)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    problems = [problem_for(r, 1.0, TARGET) for r in RATIOS]
    checked = _solve_all(problems)  # code generation, once per model
    unchecked = _solve_all_unchecked(problems)
    for a, b in zip(checked, unchecked, strict=True):
        if a.kinds != b.kinds or abs(a.T - b.T) > 1e-12 * a.T:
            raise SystemExit(f"answers differ: {a.kinds} T = {a.T!r} vs {b.kinds} T = {b.T!r}")
    best = interleaved_cpu_seconds(
        {
            "with existence checks": lambda: _solve_all(problems),
            "without": lambda: _solve_all_unchecked(problems),
        },
        args.repeat,
    )
    ratio = best["with existence checks"] / best["without"]
    print(
        f"Figure 3, {len(problems)} default solves, CPU time, best of {args.repeat} interleaved "
        f"rounds: "
        f"with existence checks {best['with existence checks']:.3f} s, without "
        f"{best['without']:.3f} s, ratio {ratio:.3f}"
    )
    return ratio


if __name__ == "__main__":
    main()
