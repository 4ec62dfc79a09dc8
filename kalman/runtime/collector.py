"""The garbage collector of a process that does symbolic work.

SymPy builds and drops millions of small objects (expressions, polynomial terms, the
items of the Earley chart of SymPy's LaTeX parser).  CPython's cyclic collector
runs its youngest generation every 700 net allocations by default, and each run
walks every young object.  Measured with ``gc.callbacks`` (``docs/performance.md``):
the collector took 15 % of the CPU time of Lark parses of derivation records, and
2.5 % of ``kalman derive --model my_flow.py`` (0.82 s in 492 passes; 0.20 s in 21
passes at the thresholds below).  :func:`tune_for_symbolic_work` raises
the youngest generation's threshold, as type checkers that build large trees do
(mypy sets 200 000): cycles are still collected, in fewer and larger passes.

The command line (:func:`kalman.cli.main.main`) and the test suite call it; the
library does not, so importing ``kalman`` leaves a program's collector as it was.
"""

from __future__ import annotations

import gc

__all__ = ["SYMBOLIC_THRESHOLDS", "tune_for_symbolic_work"]

#: the collector's thresholds ``(generation 0, 1, 2)`` for symbolic work (CPython: 700, 10, 10)
SYMBOLIC_THRESHOLDS = (10_000, 10, 10)


def tune_for_symbolic_work() -> None:
    """Set the collector's thresholds to :data:`SYMBOLIC_THRESHOLDS` (never lower them)."""
    current = gc.get_threshold()
    gc.set_threshold(*(max(a, b) for a, b in zip(current, SYMBOLIC_THRESHOLDS)))
