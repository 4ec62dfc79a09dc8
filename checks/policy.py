"""The decision policy for the paper's numerical and qualitative claims (``docs/claims.md``).

A numerical claim rarely states every setting it rests on: the initial heading,
the shape, the horizon, the protocol, or what a word such as "similar" or
"approximately" means.  Fixing one value for each would let an invented number
decide the verdict.  Instead every unprinted setting is a *declared range* (a
finite list of values in the claim's ``[claim.data]``) and every reading of a
word is a *reading* (a named test with a threshold).  The check evaluates each
reading at each setting of the sweep, and :func:`decide_sweep` turns the table
into a verdict:

- ``confirmed``: every reading holds at every declared setting (over the
  declared, finite sweep, which the method names);
- ``refuted``: every reading fails at every declared setting; the witness is
  the case closest to holding;
- ``evidence``: some cases hold and some fail; the reason names which.

A threshold comes from the paper's own numbers where it prints one, otherwise
from a scale-free comparison (one panel against the other, a noise floor); the
margin of every case is reported.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from kalman.claims.registry import Outcome, Verdict, Witness
from kalman.errors import ClaimsError

__all__ = ["Case", "SweepDecision", "decide_sweep", "digit_tolerances", "sweep_outcome"]

#: significant digits of the numbers in a sweep table
DIGITS = 4


def _g(value: float) -> str:
    return f"{float(value):.{DIGITS}g}"


def digit_tolerances(text: str) -> tuple[float, ...]:
    """The tolerances a printed number's digits allow, narrowest first.

    Half a unit in the last printed digit (``"65"`` gives ``0.5``, ``"1.4"`` gives
    ``0.05``) and, when the number ends in zeros before the point (``"30"`` may have
    one significant digit), also half a unit in its last nonzero digit (``5``).

    Examples
    --------
    >>> digit_tolerances("1.4")
    (0.05,)
    >>> digit_tolerances("30")
    (0.5, 5.0)
    """
    body = text.strip().lstrip("+-")
    if not body or body.count(".") > 1 or not body.replace(".", "").isdigit():
        raise ClaimsError(f"digit_tolerances: {text!r} is not a printed decimal number")
    if "." in body:
        return (0.5 * 10.0 ** -len(body.split(".")[1]),)
    zeros = len(body) - len(body.rstrip("0"))
    if zeros and zeros < len(body):
        return (0.5, 0.5 * 10.0**zeros)
    return (0.5,)


@dataclass(frozen=True)
class Case:
    """One reading of a claim evaluated at one declared setting.

    Attributes
    ----------
    setting : str
        The declared setting, e.g. ``"theta_0 = pi/2"``.
    reading : str
        The reading of the claim's words, e.g. ``"x-spread at y = 1.4, (b)/(a)"``.
    value : float
        The computed quantity.
    threshold : float
        The value the reading compares it with.
    sense : {">", "<"}
        ``">"``: holds if ``value > threshold``; ``"<"``: holds if ``value < threshold``.
    """

    setting: str
    reading: str
    value: float
    threshold: float
    sense: Literal[">", "<"] = ">"

    def __post_init__(self) -> None:
        if self.sense not in (">", "<"):
            raise ClaimsError(f"Case: sense must be '>' or '<', got {self.sense!r}")

    @property
    def margin(self) -> float:
        """How far the value is on the holding side of the threshold (negative: fails)."""
        gap = self.value - self.threshold
        return float(gap if self.sense == ">" else -gap)

    @property
    def relative_margin(self) -> float:
        """The margin in units of the threshold (the margin itself if the threshold is 0)."""
        return self.margin / abs(self.threshold) if self.threshold else self.margin

    @property
    def holds(self) -> bool:
        """Whether the reading holds at this setting."""
        return self.margin > 0

    def row(self) -> str:
        """One line of the sweep table."""
        return (
            f"{self.setting} | {self.reading} | {_g(self.value)} {self.sense} {_g(self.threshold)}"
            f" | margin {_g(self.margin)} | {'holds' if self.holds else 'fails'}"
        )


@dataclass(frozen=True)
class SweepDecision:
    """The verdict of a sweep, its one-line reason, its table and the witness of a refutation."""

    verdict: Verdict
    reason: str
    table: tuple[str, ...]
    witness: Witness | None
    held: tuple[Case, ...]
    failed: tuple[Case, ...]


def _names(cases: Iterable[Case], attribute: str) -> list[str]:
    seen: list[str] = []
    for c in cases:
        name = getattr(c, attribute)
        if name not in seen:
            seen.append(name)
    return seen


def _describe(cases: Sequence[Case]) -> str:
    """Per reading, the settings at which it holds ('every setting' or 'none' when so)."""
    parts = []
    for reading in _names(cases, "reading"):
        mine = [c for c in cases if c.reading == reading]
        good = [c.setting for c in mine if c.holds]
        where = (
            "every setting"
            if len(good) == len(mine)
            else "no setting"
            if not good
            else ", ".join(good)
        )
        parts.append(f"{reading}: holds at {where}")
    return "; ".join(parts)


def decide_sweep(cases: Sequence[Case]) -> SweepDecision:
    """The verdict of ``docs/claims.md`` for a table of cases (all hold, none hold, or some)."""
    if not cases:
        raise ClaimsError("decide_sweep: needs at least one case")
    held = tuple(c for c in cases if c.holds)
    failed = tuple(c for c in cases if not c.holds)
    table = ("setting | reading | value vs threshold | margin | outcome",) + tuple(
        c.row() for c in cases
    )
    settings, readings = _names(cases, "setting"), _names(cases, "reading")
    size = f"{len(readings)} reading(s) x {len(settings)} setting(s)"
    witness = None
    if not failed:
        verdict = Verdict.CONFIRMED
        worst = min(cases, key=lambda c: c.relative_margin)
        reason = (
            f"holds in all {len(cases)} cases of the declared sweep ({size}); smallest margin "
            f"{_g(worst.margin)} on {_g(worst.threshold)} ({worst.reading}, {worst.setting})"
        )
    elif not held:
        verdict = Verdict.REFUTED
        best = max(cases, key=lambda c: c.relative_margin)
        witness = Witness(
            {"setting": best.setting, "reading": best.reading},
            f"{best.sense} {_g(best.threshold)}",
            _g(best.value),
        )
        reason = (
            f"fails in all {len(cases)} cases of the declared sweep ({size}); closest: "
            f"{best.reading} at {best.setting}, {_g(best.value)} vs {best.sense} "
            f"{_g(best.threshold)}"
        )
    else:
        verdict = Verdict.EVIDENCE
        reason = f"holds in {len(held)} of {len(cases)} cases ({size}); {_describe(cases)}"
    return SweepDecision(verdict, reason, table, witness, held, failed)


def sweep_outcome(
    cases: Sequence[Case],
    method: str,
    *,
    details: dict[str, object] | None = None,
    conclusion: str = "",
    prefix: str = "",
) -> Outcome:
    """An :class:`~kalman.claims.registry.Outcome` from :func:`decide_sweep`, table in the details."""
    decision = decide_sweep(cases)
    merged: dict[str, object] = {"sweep table": list(decision.table)}
    merged.update(details or {})
    return Outcome(
        decision.verdict,
        f"{method}; decided over the declared sweep (docs/claims.md, decision policy)",
        f"{prefix}{decision.reason}",
        witness=decision.witness,
        details=merged,
        conclusion=conclusion,
    )
