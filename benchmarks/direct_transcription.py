"""The CasADi direct-transcription baseline, now in the package.

The translator and the transcription moved to :mod:`kalman.export.interop.casadi` and
:mod:`kalman.export.interop.opti`; this module re-exports them so that
``bench_mintime.py`` and older scripts keep working.  Requires the optional
extra ``casadi``.
"""

from __future__ import annotations

from kalman.export.interop.casadi import (
    CASADI_FUNCTIONS,
    casadi_expression,
    casadi_field,
    to_casadi,
)
from kalman.export.interop.opti import (
    IPOPT_OPTIONS,
    DirectResult,
    Guess,
    MinTimeOpti,
    OptiTranscription,
    Scheme,
    cold_starts,
    direct_min_time,
    min_time_opti,
    straight_line_time,
    transcribe,
)

__all__ = [
    "CASADI_FUNCTIONS",
    "IPOPT_OPTIONS",
    "DirectResult",
    "Guess",
    "MinTimeOpti",
    "Scheme",
    "OptiTranscription",
    "casadi_expression",
    "casadi_field",
    "cold_starts",
    "direct_min_time",
    "min_time_opti",
    "straight_line_time",
    "to_casadi",
    "transcribe",
]
