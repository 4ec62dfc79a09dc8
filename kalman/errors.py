"""Every exception raised by :mod:`kalman`, in one place.

Two families, so that a caller can tell bad input from a computation that did not
succeed:

* :class:`InputError` (a :class:`ValueError`): the input is malformed or out of range.
  The message names the offending argument and the rule it broke, in one line.
* :class:`SolverError` (a :class:`RuntimeError`): the input is valid but a computation
  did not reach a result (:class:`InfeasibleError`, :class:`UncertifiedError`), or an
  external tool failed (:class:`LatexCompileError`).

Both derive from :class:`KalmanError`, so ``except kalman.KalmanError`` catches everything
the library raises on purpose.
"""

from __future__ import annotations

__all__ = [
    "ClaimsError",
    "FlowError",
    "InfeasibleError",
    "InputError",
    "KalmanError",
    "LatexCompileError",
    "LatexParseError",
    "ModelError",
    "NotControlAffineError",
    "NotationError",
    "ParameterError",
    "ReportSchemaError",
    "SolverError",
    "UncertifiedError",
    "UsageError",
]


class KalmanError(Exception):
    """Base class of every error raised by the library."""


class InputError(KalmanError, ValueError):
    """Bad input: a value, model, file or formula the library cannot accept."""


class SolverError(KalmanError, RuntimeError):
    """Valid input, but a computation did not reach a result."""


class ParameterError(InputError):
    """A numeric parameter is missing, non-numeric, non-finite or out of range."""


class ModelError(InputError):
    """A control system is malformed (unknown state names, wrong shapes...)."""


class NotControlAffineError(ModelError):
    """The vector field is not affine in the control."""


class FlowError(InputError):
    """A background flow cannot be used with the Faxén laws (non-polynomial, non-planar...)."""


class LatexParseError(InputError):
    """A LaTeX formula cannot be read exactly (syntax, unknown symbol, ambiguity)."""


class NotationError(InputError):
    """A :class:`Notation` is malformed (a key is not one symbol token, a value not a Symbol)."""


class ClaimsError(InputError):
    """A claims file or check is malformed, or an id is unknown."""


class ReportSchemaError(InputError):
    """A report does not follow the schema."""


class UsageError(InputError):
    """Bad usage of the command line: one line to stderr, exit status 2."""


class InfeasibleError(SolverError):
    """No arc sequence of the search reaches the target (within ``t_max``).

    Attributes
    ----------
    order : int or None
        The detected order of the singular arcs.
    global_T : float or None
        Final time of the global step's transcription, where it ran and converged
        (an approximation of the optimum, certified by nothing).
    transcription : object or None
        That transcription (a :class:`kalman.mintime.global_step.Transcription`).
    candidates : tuple of Candidate
        Always empty: no extremal was found.
    """

    def __init__(
        self,
        message: str,
        *,
        order: int | None = None,
        global_T: float | None = None,
        transcription: object | None = None,
    ) -> None:
        super().__init__(message)
        self.order = order
        self.global_T = global_T
        self.transcription = transcription
        self.candidates = ()


class UncertifiedError(SolverError):
    """Extremals reach the target, but none passes the Pontryagin certificate.

    Attributes
    ----------
    order : int or None
        The detected order of the singular arcs (``>= 2``: chattering junctions).
    fastest_T : float or None
        Final time of the fastest extremal found (not an answer).
    global_T : float or None
        Final time of the global step's transcription, where it ran and converged
        (an approximation of the optimum, certified by nothing).
    candidates : tuple of Candidate
        The extremals found, each with its failed certificate.
    transcription : object or None
        The global step's transcription (a :class:`kalman.mintime.global_step.Transcription`).
    """

    def __init__(
        self,
        message: str,
        *,
        order: int | None = None,
        fastest_T: float | None = None,
        global_T: float | None = None,
        candidates: tuple = (),
        transcription: object | None = None,
    ) -> None:
        super().__init__(message)
        self.order = order
        self.fastest_T = fastest_T
        self.global_T = global_T
        self.candidates = candidates
        self.transcription = transcription


class LatexCompileError(SolverError):
    """pdflatex is missing, fails, or stops with a LaTeX error."""
