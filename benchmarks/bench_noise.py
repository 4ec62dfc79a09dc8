"""Throughput of the Euler--Maruyama ensembles of :mod:`kalman.stochastic` against drawing alone.

Runs the experiment of ``fig:amplification`` (sphere, square-wave flow of
``eq:noisy_flow``, noise on ``theta`` as in ``eq:sde``) and prints, in
path-steps per second (one step of one path, its normal variate included):

* the simulator with the numba kernel (if numba is installed) and with NumPy;
* drawing the same normal variates alone with ``numpy.random.default_rng``,
  in the same block shapes, which is the floor the simulator cannot beat;

and the ratios of time per path-step to that floor.  The two backends are
checked to give identical endpoints before timing.

Run ``python benchmarks/bench_noise.py [--paths N] [--steps S] [--repeat R] [--check [RATIO]]``;
``--check`` exits with status 1 if the default backend (numba where installed,
else NumPy) is slower than ``RATIO`` (default 1.5) times the draw-only floor.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from kalman.checks.experiments.noise_setup import paper_noise_setting
from kalman.codegen.kernels import numba_available
from kalman.stochastic.ensembles import BLOCK_VARIATES


def best_time(run: Callable[[], object], repeat: int) -> float:
    """Smallest CPU time of this process over ``repeat`` runs.

    CPU time (:func:`time.process_time`), not wall time, so that other processes
    sharing the cores do not inflate one side of a ratio; every part timed here
    runs in one thread.
    """
    best = math.inf
    for _ in range(repeat):
        start = time.process_time()
        run()
        best = min(best, time.process_time() - start)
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


@dataclass(frozen=True)
class NoiseTiming:
    """Best wall times of one ensemble per backend and of drawing its normals alone."""

    paths: int
    steps: int
    floor: float
    seconds: dict[str, float]

    def ratio(self, backend: str) -> float:
        """Time of ``backend`` over the draw-only floor."""
        return self.seconds[backend] / self.floor

    @property
    def default_backend(self) -> str:
        """The backend ``backend="auto"`` picks on this installation."""
        return "numba" if "numba" in self.seconds else "numpy"


def measure(paths: int = 1000, steps: int = 400, repeat: int = 5, seed: int = 1) -> NoiseTiming:
    """Time the ``fig:amplification`` ensemble on every installed backend and the RNG floor.

    The backends are first checked to give identical endpoints (``SystemExit`` otherwise).
    """
    setting = paper_noise_setting(steps_per_half_period=steps)
    d = 0.01
    backends = ["numba", "numpy"] if numba_available() else ["numpy"]
    runs = {b: (lambda b=b: setting.ensemble(True, d, paths, seed, backend=b)) for b in backends}
    results = {b: run() for b, run in runs.items()}  # warm-up (compiles the numba kernel)
    n_steps = results["numpy"].n_steps
    if "numba" in results and not np.array_equal(
        results["numba"].endpoints, results["numpy"].endpoints
    ):
        raise SystemExit("numba and NumPy endpoints differ")
    floor = best_time(lambda: draw_only(n_steps, paths, seed), repeat)
    seconds = {b: best_time(run, repeat) for b, run in runs.items()}
    return NoiseTiming(paths, n_steps, floor, seconds)


#: the target of issue 14: the default install within this factor of the RNG floor
TARGET = 1.5


def main(argv: list[str] | None = None) -> int:
    """Print the throughputs and ratios; see the module docstring for the options."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paths", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=400, help="steps per half period pi")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument(
        "--check",
        type=float,
        nargs="?",
        const=TARGET,
        default=None,
        metavar="RATIO",
        help=f"exit 1 if the default backend exceeds RATIO x the floor (default {TARGET})",
    )
    args = parser.parse_args(argv)
    timing = measure(args.paths, args.steps, args.repeat)
    path_steps = timing.steps * timing.paths
    print(f"{timing.paths} paths x {timing.steps} steps, best of {args.repeat}")
    print(f"{'':24s} {'path-steps/s':>14s} {'ns/path-step':>13s} {'ratio':>7s}")
    floor = timing.floor
    print(f"{'draw normals alone':24s} {path_steps / floor:14.4g} {1e9 * floor / path_steps:13.2f}")
    for b, seconds in timing.seconds.items():
        print(
            f"{'simulator, ' + b:24s} {path_steps / seconds:14.4g} "
            f"{1e9 * seconds / path_steps:13.2f} {timing.ratio(b):7.2f}"
        )
    if not numba_available():
        print("numba is not installed (not a CPython platform?): NumPy only")
    default = timing.ratio(timing.default_backend)
    if args.check is not None and default > args.check:
        print(f"default backend ratio {default:.2f} exceeds {args.check}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
