"""Exceptions raised by :mod:`kalman`.

Every error is a :class:`ValueError` subclass, so callers that only care about
"bad input" can catch ``ValueError``; the message names the offending argument
and the rule it broke, in one line.
"""

from __future__ import annotations

__all__ = [
    "FlowError",
    "KalmanError",
    "ModelError",
    "NotControlAffineError",
    "ParameterError",
]


class KalmanError(ValueError):
    """Base class of every error raised by the library."""


class ParameterError(KalmanError):
    """A numeric parameter is missing, non-numeric, non-finite or out of range."""


class ModelError(KalmanError):
    """A control system is malformed (unknown state names, wrong shapes...)."""


class NotControlAffineError(ModelError):
    """The vector field is not affine in the control."""


class FlowError(KalmanError):
    """A background flow cannot be used with the Faxén laws (non-polynomial, non-planar...)."""
