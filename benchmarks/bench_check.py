"""Wall time of a full `kalman check` over the analytic claims, and the share spent simplifying.

Run: ``python benchmarks/bench_check.py``.  The run is profiled with cProfile; the
"simplification" share is the cumulative time inside SymPy's simplification and
factorisation entry points (simplify, factor, cancel, TR8, radsimp) as a fraction of the
profiled total.  Both numbers come from the same run.
"""

from __future__ import annotations

import cProfile
import pstats
import time

SIMPLIFIERS = ("simplify", "factor", "cancel", "TR8", "radsimp", "factor_list", "together")


def main() -> None:
    from kalman.claims.registry import load_registry
    from kalman.claims.report import run_claims

    registry = load_registry()
    analytic = registry.select([c.id for c in registry.claims if c.source == "analytic.toml"])
    start = time.perf_counter()
    run_claims(analytic)
    cold = time.perf_counter() - start

    profiler = cProfile.Profile()
    import importlib

    for module_name in ("analytic", "kalman_claims", "hamiltonian_claims", "singular_arcs"):
        module = importlib.import_module(f"kalman.checks.{module_name}")
        for name in dir(module):  # clear per-process caches so the profiled run is also cold
            obj = getattr(module, name)
            if hasattr(obj, "cache_clear"):
                obj.cache_clear()
    from kalman.systems.models import swimmer_in_flow

    swimmer_in_flow.cache_clear()
    profiler.enable()
    run_claims(analytic)
    profiler.disable()
    stats = pstats.Stats(profiler)
    total = stats.total_tt
    simplifying = 0.0
    # cumulative time of the outermost simplifier frames: count a frame only if no caller is one
    for key, (_cc, _nc, _tt, ct, callers) in stats.stats.items():
        if key[2] in SIMPLIFIERS and "sympy" in key[0]:
            if not any(c[2] in SIMPLIFIERS and "sympy" in c[0] for c in callers):
                simplifying += ct
    print(f"analytic claims: {len(analytic.claims)}")
    print(f"wall time of the full analytic check (cold, unprofiled): {cold:.2f} s")
    print(
        f"profiled run: {total:.2f} s, of which simplification {simplifying:.2f} s "
        f"({100 * simplifying / total:.0f} %)"
    )


if __name__ == "__main__":
    main()
