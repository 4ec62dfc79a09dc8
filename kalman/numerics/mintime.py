"""Minimum-time control (``eq:ocp``): the solver's public names in one place.

The solver is split by concept: :mod:`kalman.numerics.problem` (the problem),
:mod:`kalman.numerics.solution` (options and results),
:mod:`kalman.numerics.shooting` (batched shooting on arc sequences),
:mod:`kalman.numerics.search` (:func:`solve_min_time`),
:mod:`kalman.numerics.global_step` (the global step),
:mod:`kalman.numerics.certificate` (the Pontryagin certificate) and
:mod:`kalman.numerics.families` (continuation over parameter sweeps).
"""

from __future__ import annotations

from kalman.numerics.families import FamilySolution, solve_family
from kalman.numerics.problem import MinTimeProblem
from kalman.numerics.search import solve_min_time
from kalman.numerics.shooting import _batch_of, _Shooting, arc_sequences
from kalman.numerics.solution import (
    Candidate,
    InfeasibleError,
    MinTimeSolution,
    OtherReading,
    SearchCoverage,
    SearchOptions,
    SequenceCoverage,
    UncertifiedError,
    sample_trajectory,
    states_at,
)

__all__ = [
    "Candidate",
    "FamilySolution",
    "InfeasibleError",
    "MinTimeProblem",
    "MinTimeSolution",
    "OtherReading",
    "SearchCoverage",
    "SearchOptions",
    "SequenceCoverage",
    "UncertifiedError",
    "arc_sequences",
    "sample_trajectory",
    "solve_family",
    "solve_min_time",
    "states_at",
]

# the shooting internals, for tests that exercise them directly
_INTERNALS = (_batch_of, _Shooting)
