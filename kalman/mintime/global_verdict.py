"""What the global step established about a certified extremal, decided from computed predicates.

The global step (:mod:`kalman.mintime.global_step`) solves a coarse direct
transcription of the minimum-time problem from cold starts (constant
controls) and from the certified extremal's own control (a warm start).  Its
optimum is not the continuous one: the trapezoidal rule on ``N`` intervals
has an error in ``T``.  Two measures of that error are used:

* the a-priori allowance ``GLOBAL_GAP / N`` (relative), generous, for an
  extremal compared with a transcription that was not started from it;
* the error measured at this extremal, ``warm_T - T``: the warm start stays in
  the extremal's basin, so a cold start whose ``T`` lies within that error
  (plus the cold starts' own accuracy, :data:`AGREEMENT`) of the warm start's
  has found nothing faster at the transcription's resolution, and one that
  reaches a lower ``T`` has found another point.

A transcription slower than the extremal is no evidence that the extremal is
optimal (its starts may simply have missed the faster basin), so the verdict
says the transcription "found no faster control" only when its resolution
could have found one: when a cold start reached the extremal's own basin
(measured), or, without a warm start, when its ``T`` lies within the
allowance of the extremal's.  Otherwise it says nothing about optimality.

Statuses (:attr:`GlobalStepVerdict.status`):

``"not run"``
    No global step (``SearchOptions(global_step="off")``, or ``"auto"`` on
    closed-form arcs).
``"not needed"``
    Not run: the extremal is proved the unique optimum by a theorem whose
    hypotheses were decided for the problem (a normal linear system steered
    to an equilibrium, :mod:`kalman.mintime.linear_optimality`), so no start
    could find a faster control.
``"agrees"``
    Its cold starts reached this extremal's basin (or, without a warm
    start, a ``T`` within the allowance): no faster control was found.
``"agrees locally"``
    Only the warm start ran, and it stayed at this extremal (within the
    allowance): no faster control near it; nothing is said about others.
``"found a better extremal"``
    The answer was reached only from the transcription's seeds (the search's
    own starts did not reach it), or a second search seeded by a faster
    transcription point certified a faster extremal than the first answer;
    :attr:`GlobalStepVerdict.agreement` still says how the transcription
    compares with it.
``"faster control found"``
    The transcription reached a ``T`` below the extremal's beyond the
    allowance: the extremal is not the global optimum.
``"inconclusive"``
    It ran, but no start converged, or its points were slower than the
    extremal's basin, or faster but within the allowance: no evidence
    either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from kalman.mintime.global_step import Transcription

__all__ = ["AGREEMENT", "GLOBAL_GAP", "GlobalStepVerdict", "global_verdict"]

#: an extremal slower than the transcription by more than ``GLOBAL_GAP / N`` (relative)
#: is not the global optimum (the transcription's own error in ``T`` is ``O(1/N)``)
GLOBAL_GAP = 2.0
#: how far (relative) the ``T`` of a cold start may lie from the warm start's beyond the
#: measured error ``|warm_T - T|`` and still count as the same point: the cold starts stop at
#: :data:`kalman.mintime.global_step.COLD_TOLERANCE`, where their ``T`` was within ``2e-5``
#: of the converged one on the problems of ``benchmarks/bench_singular.py`` and Figure 3
AGREEMENT = 1e-4

Status = Literal[
    "not run",
    "not needed",
    "agrees",
    "agrees locally",
    "found a better extremal",
    "faster control found",
    "inconclusive",
]
EXTREMAL = "Pontryagin extremal (necessary conditions checked)"


@dataclass(frozen=True)
class GlobalStepVerdict:
    """What the global step established about the returned extremal.

    Attributes
    ----------
    status : str
        One of the statuses of the module docstring.
    text : str
        The sentence of :attr:`MinTimeSolution.optimality` on the global step,
        built from the numbers below.
    T : float or None
        The extremal's final time (``None`` in the placeholder of a solution built by hand).
    transcription_T : float or None
        Best ``T`` of the transcription (``None``: not run or nothing converged).
    cold_T, warm_T : float or None
        Best ``T`` of its cold starts, and ``T`` from the extremal's control.
    allowance : float or None
        ``GLOBAL_GAP / N``, relative.
    measured_error : float or None
        ``(warm_T - T) / T``: the transcription's error at this extremal.
    first_T : float or None
        With ``"found a better extremal"`` after a second search: the first answer's ``T``.
    agreement : str
        The comparison alone (``"agrees"``, ``"agrees locally"``, ``"inconclusive"``, ...),
        whether or not the extremal was found through the global step.
    """

    status: Status
    text: str
    T: float | None
    transcription_T: float | None = None
    cold_T: float | None = None
    warm_T: float | None = None
    allowance: float | None = None
    measured_error: float | None = None
    first_T: float | None = None
    agreement: Status = "not run"

    def __str__(self) -> str:
        """The sentence."""
        return self.text

    @property
    def no_faster_control(self) -> bool:
        """Whether the transcription, where it could have, found no faster control."""
        return self.agreement in ("agrees", "agrees locally")


def _starts(count: int) -> str:
    return "1 cold start" if count == 1 else f"{count} cold starts"


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def global_verdict(
    T: float,
    transcription: Transcription | None,
    *,
    seeded_only: bool = False,
    first_T: float | None = None,
) -> GlobalStepVerdict:
    """The verdict on the extremal of final time ``T`` (see the module docstring).

    Parameters
    ----------
    T : float
        The certified extremal's final time.
    transcription : Transcription or None
        The global step's record (``None``: not run).
    seeded_only : bool
        The extremal was reached only from the transcription's seeds.
    first_T : float, optional
        The first answer's ``T`` when a second search, seeded by a faster
        transcription point, certified this one.
    """
    if transcription is None:
        return GlobalStepVerdict(
            "not run",
            f"{EXTREMAL}, fastest among the arc sequences searched; no global step was run",
            T,
        )
    tr = transcription
    N = tr.N
    allowance = GLOBAL_GAP / N
    numbers = {
        "transcription_T": _finite(tr.T) if tr.success else None,
        "cold_T": _finite(tr.cold_T),
        "warm_T": _finite(tr.warm_T),
        "allowance": allowance,
    }
    if not tr.success:
        text = (
            f"{EXTREMAL}, fastest among the arc sequences searched; the global step found no "
            f"feasible point ({tr.summary()})"
        )
        return GlobalStepVerdict("inconclusive", text, T, agreement="inconclusive", **numbers)
    gap = (T - tr.T) / tr.T  # > 0: the transcription is faster
    if gap > allowance:
        text = (
            f"NOT the global optimum: the direct transcription (N = {N}) reached "
            f"T = {tr.T:.6g}, {gap:.1%} faster than this extremal (T = {T:.6g}), "
            f"beyond its discretisation allowance of {allowance:.1%}"
        )
        return GlobalStepVerdict(
            "faster control found", text, T, agreement="faster control found", **numbers
        )
    better = ""
    if first_T is not None:
        better = (
            f"; global step found a better extremal: a second search from its control profile "
            f"certified this one, {(first_T - T) / first_T:.2%} faster than the first answer "
            f"(T = {first_T:.12g})"
        )
    elif seeded_only:
        better = (
            "; global step found a better extremal: only the starts seeded by its control "
            "profile reached this one"
        )
    status: Status
    if tr.warm and math.isfinite(tr.warm_T):
        measured = (tr.warm_T - T) / T
        numbers["measured_error"] = measured
        resolution = abs(tr.warm_T - T) + AGREEMENT * tr.warm_T
        warm = (
            f"T = {tr.warm_T:.9g} from this extremal's control ({measured:+.2e} relative to "
            f"it: the transcription's error here)"
        )
        if abs(measured) > allowance:
            status = "inconclusive"
            text = (
                f"{EXTREMAL}; the direct transcription (N = {N}) does not resolve it: it reached "
                f"{warm}, beyond its allowance of {allowance:.1%}: no evidence either way"
            )
        elif tr.cold == 0:
            status = "agrees locally"
            text = (
                f"{EXTREMAL}; no faster control was found near it by the direct transcription "
                f"(N = {N}: {warm}); no cold start was run, so nothing is said about controls "
                f"far from it"
            )
        elif not math.isfinite(tr.cold_T):
            status = "agrees locally"
            text = (
                f"{EXTREMAL}; no faster control was found near it by the direct transcription "
                f"(N = {N}: {warm}); none of its {_starts(tr.cold)} converged, so nothing "
                f"is said about controls far from it"
            )
        elif abs(tr.cold_T - tr.warm_T) <= resolution:
            status = "agrees"
            text = (
                f"{EXTREMAL}, and no faster control was found by the direct transcription "
                f"(N = {N}): from {_starts(tr.cold)} it reached T = {tr.cold_T:.9g}, within its "
                f"resolution ({resolution / T:.1e} relative) of {warm}"
            )
        elif tr.cold_T > tr.warm_T:
            status = "inconclusive"
            text = (
                f"{EXTREMAL}; the direct transcription (N = {N}) is no evidence of optimality: "
                f"from {_starts(tr.cold)} it reached only T = {tr.cold_T:.6g}, slower than "
                f"{warm}"
            )
        else:
            status = "inconclusive"
            text = (
                f"{EXTREMAL}; the direct transcription (N = {N}) reached T = {tr.cold_T:.6g} "
                f"from {_starts(tr.cold)}, below {warm}, but within its discretisation "
                f"allowance of {allowance:.1%}: no evidence either way"
            )
    elif gap > 0:
        status = "inconclusive"
        text = (
            f"{EXTREMAL}; the direct transcription (N = {N}) reached "
            f"T = {tr.T:.6g}, {gap:.2%} below this extremal but within its "
            f"discretisation allowance of {allowance:.1%}: no evidence of a faster control"
        )
    elif (tr.T - T) / T <= allowance:
        status = "agrees"
        text = (
            f"{EXTREMAL}, and no faster control was found by the direct transcription "
            f"(N = {N}: T = {tr.T:.6g}, {(tr.T - T) / T:+.2%} relative to this "
            f"extremal, allowance {allowance:.1%})"
        )
    else:
        status = "inconclusive"
        text = (
            f"{EXTREMAL}; the direct transcription (N = {N}) is no evidence of optimality: "
            f"it reached only T = {tr.T:.6g}, {(tr.T - T) / T:.1%} slower than this extremal, "
            f"beyond its "
            f"discretisation allowance of {allowance:.1%}"
        )
    final: Status = "found a better extremal" if better else status
    return GlobalStepVerdict(final, text + better, T, agreement=status, first_T=first_T, **numbers)
