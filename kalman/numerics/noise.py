"""Stochastic simulation of control systems with additive noise: one import for its parts.

The noise machinery is split by concept: :mod:`kalman.numerics.kernels` prints
the Euler--Maruyama step, :mod:`kalman.numerics.codegen` loads it (NumPy or
numba, bit-identical), :mod:`kalman.numerics.ensembles` runs the ensembles,
:mod:`kalman.numerics.spread` measures ``sigma_e`` of ``eq:sigma_e`` and
:mod:`kalman.numerics.amplification` sets up ``fig:amplification``.  This
module gathers their public names.
"""

from __future__ import annotations

from kalman.numerics.amplification import (
    HALVING_SEED_OFFSET,
    AmplificationRow,
    AmplificationTable,
    NoiseSetting,
    amplification_table,
    square_wave,
)
from kalman.numerics.codegen import cos_sin, numba_available
from kalman.numerics.ensembles import (
    BLOCK_VARIATES,
    MEMORY_LIMIT,
    STEP_SLACK,
    Backend,
    Ensemble,
    StepHalving,
    euler_maruyama,
    memory_estimate,
    positive_int,
    step_halving,
)
from kalman.numerics.kernels import COS_SIN_RANGE
from kalman.numerics.spread import SPREAD_METHOD, Spread, SpreadRatio, spread, spread_ratio

#: the former private name, still imported by the paper's noise set-up
_positive_int = positive_int

__all__ = [
    "BLOCK_VARIATES",
    "COS_SIN_RANGE",
    "HALVING_SEED_OFFSET",
    "MEMORY_LIMIT",
    "SPREAD_METHOD",
    "STEP_SLACK",
    "AmplificationRow",
    "AmplificationTable",
    "Backend",
    "Ensemble",
    "NoiseSetting",
    "Spread",
    "SpreadRatio",
    "StepHalving",
    "amplification_table",
    "cos_sin",
    "euler_maruyama",
    "memory_estimate",
    "numba_available",
    "positive_int",
    "spread",
    "spread_ratio",
    "square_wave",
    "step_halving",
]
