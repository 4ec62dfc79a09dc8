"""CPU seconds of every claim run alone: where the time of ``kalman check`` goes.

The claims are imported once in this process; each is then run in a forked
child (POSIX only), so that it pays for its own computations and shares none
with the claims before it (no in-process cache, no run cache).  The CPU time of
the child (user plus system, ``resource.RUSAGE_CHILDREN``) is the cost of the
claim; on a shared machine it depends little on the load, unlike wall time.

The sum is the cost of a run in which no claim shares anything; ``kalman check
-j N`` shares the minimum-time families and the small-noise limit between
claims and workers, so its total is lower (``bench_check.py`` measures it).

Run ``python benchmarks/bench_claims.py [ID ...] [--check SECONDS]``;
``--check`` exits with status 1 if a claim alone takes more CPU than
``SECONDS`` (default 15, the largest single claim that lets two workers finish
under 20 s).
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
from collections.abc import Sequence

#: the largest CPU time of a single claim (seconds)
TARGET = 15.0


def claim_cpu(claim_id: str) -> tuple[float, str]:
    """CPU seconds of ``claim_id`` run alone in a forked child, and its verdict."""
    from kalman.claims.registry import load_registry
    from kalman.claims.report import run_one

    claim = load_registry().get(claim_id)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        os.close(read)
        verdict = run_one(claim, claim.printed_latex).outcome.verdict.value
        os.write(write, verdict.encode())
        os._exit(0)
    os.close(write)
    with os.fdopen(read) as stream:
        verdict = stream.read()
    os.waitpid(pid, 0)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, verdict


def measure(ids: Sequence[str] | None = None) -> dict[str, tuple[float, str]]:
    """CPU seconds and verdict of every claim of ``ids`` (default: all), each run alone."""
    from kalman.claims.registry import load_registry

    return {i: claim_cpu(i) for i in (list(ids) if ids else load_registry().ids())}


def main(argv: Sequence[str] | None = None) -> int:
    """Print the CPU time of every claim (costliest first) and the total."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ids", nargs="*", help="claims to time (default: every claim)")
    parser.add_argument("--check", type=float, nargs="?", const=TARGET, default=None)
    args = parser.parse_args(argv)
    if not hasattr(os, "fork"):
        print("bench_claims: needs os.fork (POSIX)", file=sys.stderr)
        return 2
    from kalman.claims.registry import load_registry

    registry = load_registry()
    ids = list(args.ids) or list(registry.ids())
    unknown = [i for i in ids if i not in registry.ids()]
    if unknown:
        print(f"bench_claims: unknown claim ids {unknown}", file=sys.stderr)
        return 2
    costs = measure(ids)
    width = max(len(i) for i in ids)
    for claim_id, (cpu, verdict) in sorted(costs.items(), key=lambda kv: -kv[1][0]):
        print(f"{claim_id:<{width}}  {cpu:7.2f} s CPU  {verdict}")
    total = sum(cpu for cpu, _ in costs.values())
    print(f"{'total':<{width}}  {total:7.2f} s CPU over {len(ids)} claims, each alone")
    worst = max(costs, key=lambda i: costs[i][0])
    if args.check is not None and costs[worst][0] > args.check:
        print(f"{worst}: {costs[worst][0]:.2f} s CPU (target {args.check:g} s)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
