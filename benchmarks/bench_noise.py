"""Throughput of the Euler--Maruyama ensembles of :mod:`kalman.numerics.noise` against drawing alone.

Runs the experiment of ``fig:amplification`` (sphere, square-wave flow of
``eq:noisy_flow``, noise on ``theta`` as in ``eq:sde``) and prints, in
path-steps per second (one step of one path, its normal variate included):

* the simulator with the numba kernel (if numba is installed) and with NumPy;
* drawing the same normal variates alone with ``numpy.random.default_rng``,
  in the same block shapes, which is the floor the simulator cannot beat;

and the ratios of time per path-step to that floor.  The two backends are
checked to give identical endpoints before timing.

Run ``python benchmarks/bench_noise.py [--paths N] [--steps S] [--repeat R] [--check RATIO]``;
``--check`` exits with status 1 if the fastest backend is slower than ``RATIO``
times the draw-only floor.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable

import numpy as np

from kalman.checks.experiments.noise_setup import paper_noise_setting
from kalman.numerics.noise import BLOCK_VARIATES, numba_available


def best_time(run: Callable[[], object], repeat: int) -> float:
    """Smallest wall time of ``repeat`` runs."""
    best = math.inf
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best


def draw_only(n_steps: int, n_paths: int, seed: int) -> None:
    """The normal variates of one ensemble, drawn in the simulator's block shapes."""
    rng = np.random.default_rng(seed)
    block = max(1, BLOCK_VARIATES // n_paths)
    done = 0
    while done < n_steps:
        count = min(block, n_steps - done)
        rng.standard_normal((count, 1, 1, n_paths))
        done += count


def main(argv: list[str] | None = None) -> int:
    """Print the throughputs and ratios; see the module docstring for the options."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paths", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=400, help="steps per half period pi")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--check", type=float, default=None, metavar="RATIO")
    args = parser.parse_args(argv)
    setting = paper_noise_setting(steps_per_half_period=args.steps)
    seed, d = 1, 0.01
    backends = ["numba", "numpy"] if numba_available() else ["numpy"]
    runs = {
        b: (lambda b=b: setting.ensemble(True, d, args.paths, seed, backend=b)) for b in backends
    }
    results = {b: run() for b, run in runs.items()}  # warm-up (compiles the numba kernel)
    n_steps = results["numpy"].n_steps
    if "numba" in results and not np.array_equal(
        results["numba"].endpoints, results["numpy"].endpoints
    ):
        print("numba and NumPy endpoints differ", file=sys.stderr)
        return 1
    path_steps = n_steps * args.paths
    floor = best_time(lambda: draw_only(n_steps, args.paths, seed), args.repeat)
    print(f"{args.paths} paths x {n_steps} steps, best of {args.repeat}")
    print(f"{'':24s} {'path-steps/s':>14s} {'ns/path-step':>13s} {'ratio':>7s}")
    print(f"{'draw normals alone':24s} {path_steps / floor:14.4g} {1e9 * floor / path_steps:13.2f}")
    ratios = {}
    for b, run in runs.items():
        seconds = best_time(run, args.repeat)
        ratios[b] = seconds / floor
        print(
            f"{'simulator, ' + b:24s} {path_steps / seconds:14.4g} "
            f"{1e9 * seconds / path_steps:13.2f} {ratios[b]:7.2f}"
        )
    if not numba_available():
        print("numba is not installed (extra 'fast'): NumPy only")
    if args.check is not None and min(ratios.values()) > args.check:
        print(f"fastest ratio {min(ratios.values()):.2f} exceeds {args.check}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
