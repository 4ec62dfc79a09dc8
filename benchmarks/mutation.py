"""Mutation harness over every analytic claim: kill rate of mutants, acceptance of rewrites.

Run ``python benchmarks/mutation.py``; prints one line per claim and the totals
(figures in ``docs/mutation.md``).  Single-threaded, deterministic.
"""

from __future__ import annotations

import time

from kalman.checks.notation import PAPER
from kalman.claims.mutation import mutation_report
from kalman.claims.registry import Verdict, load_registry


def main() -> None:
    """Print the kill rate per analytic claim and the rewrite acceptance rate."""
    registry = load_registry()
    claims = [c for c in registry.claims if c.source == "analytic.toml" and c.printed_latex]
    killed = counted = accepted = rewrites = 0
    start = time.perf_counter()
    print(f"{'claim':38} {'baseline':28} {'killed':>10} {'equiv':>5} {'unread':>6} {'rewrites':>9}")
    for claim in claims:
        m = mutation_report(claim, PAPER)
        total_rewrites = m.accepted + len(m.rejected)
        print(
            f"{m.claim:38} {m.baseline.value if m.baseline else 'error':28} "
            f"{m.killed:>4}/{m.counted:<5} {m.equivalent:>5} {m.unreadable:>6} "
            f"{m.accepted:>4}/{total_rewrites:<4}"
        )
        for text in m.survived:
            print(f"    survived  {text}")
        for text in m.rejected:
            print(f"    rejected  {text}")
        if m.baseline in (Verdict.CONFIRMED, Verdict.CONFIRMED_UP_TO_CONVENTION):
            killed, counted = killed + m.killed, counted + m.counted
        accepted, rewrites = accepted + m.accepted, rewrites + total_rewrites
    print(
        f"\nkill rate (claims whose registered formula is confirmed): {killed}/{counted}"
        f"; rewrites accepted: {accepted}/{rewrites}; {time.perf_counter() - start:.0f} s"
    )


if __name__ == "__main__":
    main()
