"""Generated NumPy code versus hand-written NumPy for the swimmer in shear.

Evaluates, on random points ``(x, y, theta, u)`` with one random shape
parameter ``E``, the field ``f`` of eq. (``eq:motion``), the linearisation
``A = df/dz`` and ``B = df/du`` of eq. (``eq:motion-lin``) and the Kalman
determinant ``det(B | B1 | B2)`` with ``B1 = dB/dt - A B``,
``B2 = dB1/dt - A B1`` along the flow at constant ``u``.  The generated code is
printed in-process by :mod:`kalman.codegen.modules` from the canonical forms
(:mod:`kalman.systems.canonical`) of expressions built from
:func:`kalman.systems.models.swimmer_in_shear`; the hand-written versions below are
typed from the formulas.  Both are checked to agree before timing.

Run ``python benchmarks/bench_codegen.py [--points N] [--repeat R] [--check]``;
``--check`` exits with status 1 unless every ratio generated/hand is <= 1.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.codegen.modules import numpy_module
from kalman.codegen.quantities import NumericQuantity, system_arguments
from kalman.systems.canonical import canonical, canonical_matrix
from kalman.systems.models import swimmer_in_shear

# --------------------------------------------------------------------------- hand-written


def hand_f(x, y, theta, u, E):
    """``f = (cos th + u y, sin th, u (E cos 2th - 1) / 2)``, shape ``(3, N)``."""
    return np.stack([np.cos(theta) + u * y, np.sin(theta), u * (E * np.cos(2 * theta) - 1) / 2])


def hand_A(x, y, theta, u, E):
    """``A = df/dz``, shape ``(3, 3, N)``."""
    out = np.zeros((3, 3) + np.shape(theta))
    out[0, 1] = u
    out[0, 2] = -np.sin(theta)
    out[1, 2] = np.cos(theta)
    out[2, 2] = -E * u * np.sin(2 * theta)
    return out


def hand_B(x, y, theta, u, E):
    """``B = df/du``, shape ``(3, N)``."""
    return np.stack([y, np.zeros_like(y), (E * np.cos(2 * theta) - 1) / 2])


def hand_det(x, y, theta, u, E):
    """``det(B | B1 | B2)`` from its closed form (derived with sympy in :func:`quantities`)."""
    c2 = np.cos(2 * theta)
    return u * (E - 1) * (E * c2 - 1) ** 2 * (E * np.cos(4 * theta) + E + 2 * c2 + 4) / 32


def hand_det_linalg(x, y, theta, u, E):
    """``det(B | B1 | B2)`` with hand-written ``B1``, ``B2`` and :func:`numpy.linalg.det`."""
    s, c = np.sin(theta), np.cos(theta)
    e2 = E * np.cos(2 * theta)
    zero = np.zeros_like(theta)
    b = np.stack([y, zero, (e2 - 1) / 2])
    b1 = np.stack([(e2 + 1) * s / 2, -(e2 - 1) * c / 2, zero])
    b2 = np.stack(
        [
            u * (e2 - 1) * (3 * e2 - 2 * E + 3) * c / 4,
            u * (e2 - 1) * (3 * e2 + 2 * E - 1) * s / 4,
            zero,
        ]
    )
    return np.linalg.det(np.stack([b, b1, b2], axis=-1).transpose(1, 0, 2))


# --------------------------------------------------------------------------- generated


def quantities() -> list[NumericQuantity]:
    """``f``, ``A``, ``B`` and the Kalman determinant of the swimmer in shear, canonical."""
    system = swimmer_in_shear()
    z = sp.Matrix(system.states)
    (u,) = system.controls
    f = system.field
    A = f.jacobian(z)
    B = f.diff(u)
    B1 = B.jacobian(z) * f - A * B
    B2 = B1.jacobian(z) * f - A * B1
    det = sp.Matrix.hstack(B, B1, B2).det()
    groups = system_arguments(system)
    return [
        NumericQuantity("f", sp.Array(list(canonical_matrix(f))), groups, "Field, eq:motion."),
        NumericQuantity("A", canonical_matrix(A), groups, "A = df/dz, eq:motion-lin."),
        NumericQuantity("B", sp.Array(list(canonical_matrix(B))), groups, "B = df/du."),
        NumericQuantity("det", canonical(det), groups, "det(B | B1 | B2)."),
    ]


# --------------------------------------------------------------------------- timing


@dataclass(frozen=True)
class Timing:
    """Best CPU times of one quantity, in seconds.

    ``hand_again`` is the hand-written function timed a second time, as if it were a third
    function: ``hand_again / hand`` (:attr:`resolution`) is what the measurement gives for two
    identical codes, so a ratio within that distance of 1 is a tie, not a verdict.
    """

    name: str
    generated: float
    hand: float
    hand_again: float

    @property
    def ratio(self) -> float:
        """``generated / hand``; at most 1 when the generated code is at least as fast."""
        return self.generated / self.hand

    @property
    def resolution(self) -> float:
        """``hand_again / hand``: the ratio the measurement gives for identical code."""
        return self.hand_again / self.hand


def best_times(
    functions: Sequence[Callable], arguments: tuple, repeat: int, calls: int = 3
) -> list[float]:
    """Minimum CPU time of each function over ``repeat`` rounds of ``calls`` calls in a row.

    Each round calls every function ``calls`` times in a row before the next, so each is timed
    in its own steady state: NumPy hands a large array freed by one function to the next one's
    allocation, and a function timed right after a different one pays for, or gains from, that
    one's memory.  Timed call by call in alternation, the hand-written ``B`` against itself gave
    a ratio of 1.11-1.16; timed in rounds, 0.99-1.00.  The order of the functions alternates
    between rounds.

    CPU time of this process (:func:`time.process_time`) rather than wall-clock
    time, so that other processes sharing the cores do not inflate one side.
    """
    best = [float("inf")] * len(functions)
    for round_ in range(repeat):
        order = range(len(functions)) if round_ % 2 == 0 else reversed(range(len(functions)))
        for k in order:
            for _ in range(calls):
                start = time.process_time()
                functions[k](*arguments)
                best[k] = min(best[k], time.process_time() - start)
    return best


def random_points(points: int, seed: int) -> tuple:
    """``(x, y, theta, u)`` uniform on ``[-1, 1]^2 x [-pi, pi] x [-1, 1]``, ``E`` in ``[0, 1)``."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1.0, 1.0, points)
    y = rng.uniform(-1.0, 1.0, points)
    theta = rng.uniform(-np.pi, np.pi, points)
    u = rng.uniform(-1.0, 1.0, points)
    E = float(rng.uniform(0.0, 1.0))
    return x, y, theta, u, E


def run(points: int, repeat: int, seed: int) -> list[Timing]:
    """Generate the module, check agreement with the hand-written code, time both."""
    module = numpy_module(quantities())
    arguments = random_points(points, seed)
    pairs = [
        ("f", module.f, hand_f),
        ("A", module.A, hand_A),
        ("B", module.B, hand_B),
        ("det", module.det, hand_det),
        ("det (np.linalg.det)", module.det, hand_det_linalg),
    ]
    timings = []
    for name, generated, hand in pairs:
        g, h = generated(*arguments), hand(*arguments)
        scale = max(1.0, float(np.max(np.abs(h))))
        if g.shape != h.shape or not np.allclose(g, h, rtol=1e-12, atol=1e-12 * scale):
            raise SystemExit(f"{name}: generated and hand-written values disagree")
        again = lambda *a, hand=hand: hand(*a)  # noqa: E731 - the same code, timed apart
        timings.append(Timing(name, *best_times((generated, hand, again), arguments, repeat)))
    return timings


def main(argv: list[str] | None = None) -> int:
    """Print a table of times and ratios; with ``--check``, fail if a ratio exceeds 1."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=10**6)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--seed", type=int, default=20210101)
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args(argv)
    timings = run(args.points, args.repeat, args.seed)
    print(f"{args.points} points, best CPU time of {args.repeat} rounds of 3 calls")
    print(f"{'quantity':<22}{'generated (ms)':>16}{'hand (ms)':>12}{'ratio':>8}{'hand/hand':>11}")
    for t in timings:
        print(
            f"{t.name:<22}{1e3 * t.generated:>16.2f}{1e3 * t.hand:>12.2f}{t.ratio:>8.3f}"
            f"{t.resolution:>11.3f}"
        )
    slower = [t.name for t in timings if t.ratio > 1.0]
    if slower:
        print(f"generated code slower for: {', '.join(slower)}")
    return 1 if args.check and slower else 0


if __name__ == "__main__":
    sys.exit(main())
