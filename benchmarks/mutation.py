"""Mutation harness over every analytic claim: kill rate of mutants, acceptance of rewrites.

Run ``python benchmarks/mutation.py``; prints one line per claim and the totals
(figures and the meaning of each category in ``docs/mutation.md``).
Single-threaded, deterministic.
"""

from __future__ import annotations

import time
from functools import cache

import sympy as sp

from kalman.analysis.pontryagin import hamiltonian
from kalman.checks.notation import NOTATION
from kalman.claims.mutation import mutation_report
from kalman.claims.registry import Verdict, load_registry
from kalman.latex.forms import PoissonBracket
from kalman.systems.canonical import canonical
from kalman.systems.models import swimmer_in_shear


@cache
def _model_hamiltonian():
    return hamiltonian(swimmer_in_shear())


def _model_value(expr: sp.Basic) -> sp.Expr:
    """A printed bracket expression in ``H_0, H_1`` with every bracket computed from the model."""
    ham = _model_hamiltonian()
    if expr == NOTATION.symbol("H_0"):
        return ham.H0
    if expr == NOTATION.symbol("H_1"):
        return ham.H1
    if isinstance(expr, PoissonBracket):
        return ham.bracket(*(_model_value(a) for a in expr.args))
    if expr.args:
        return expr.func(*(_model_value(a) for a in expr.args))
    return expr


def zero_bracket(bracket: sp.Basic) -> bool:
    """Whether the model's own brackets make a printed bracket identically zero."""
    if bracket.free_symbols - {NOTATION.symbol("H_0"), NOTATION.symbol("H_1")}:
        return False
    return canonical(_model_value(bracket)) == 0


def main() -> None:
    """Print the kill rate per analytic claim and the rewrite acceptance rate."""
    registry = load_registry()
    claims = [c for c in registry.claims if c.source == "analytic.toml" and c.printed_latex]
    killed = counted = accepted = rewrites = equivalent = true = last = off = 0
    start = time.perf_counter()
    print(
        f"{'claim':38} {'baseline':28} {'killed':>10} {'equiv':>5} {'true':>4} {'last':>4} "
        f"{'unread':>6} {'rewrites':>9}"
    )
    for claim in claims:
        m = mutation_report(claim, NOTATION, zero_bracket=zero_bracket)
        total_rewrites = m.accepted + len(m.rejected)
        print(
            f"{m.claim:38} {m.baseline.value if m.baseline else 'error':28} "
            f"{m.killed:>4}/{m.counted:<5} {m.equivalent:>5} {len(m.true):>4} "
            f"{len(m.last_digit):>4} {m.unreadable:>6} {m.accepted:>4}/{total_rewrites:<4}"
        )
        for label, texts in (
            ("survived", m.survived),
            ("refused", m.refused),
            ("true", m.true),
            ("last digit", m.last_digit),
            ("off subj.", m.off_subject),
            ("rejected", m.rejected),
        ):
            for text in texts:
                print(f"    {label:10} {text}")
        if m.baseline in (Verdict.CONFIRMED, Verdict.CONFIRMED_UP_TO_CONVENTION):
            killed, counted = killed + m.killed, counted + m.counted
            equivalent, true, last, off = (
                equivalent + m.equivalent,
                true + len(m.true),
                last + len(m.last_digit),
                off + len(m.off_subject),
            )
        accepted, rewrites = accepted + m.accepted, rewrites + total_rewrites
    print(
        f"\nkill rate (claims whose registered formula is confirmed): {killed}/{counted}"
        f" (not counted: {equivalent} equivalent, {true} true, {last} last digit, "
        f"{off} off subject and refused)"
        f"; rewrites accepted: {accepted}/{rewrites}; {time.perf_counter() - start:.0f} s"
    )


if __name__ == "__main__":
    main()
