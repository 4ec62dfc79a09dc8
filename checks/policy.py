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

Where a part has several natural readings and the paper's words support one
(:attr:`Case.supported`), that reading failing at every setting refutes the part
(the others are reported beside it); confirming still needs every reading.

A claim that asserts several things at once (an overshoot *and* an undershoot)
has *parts*: the readings of one part are alternatives, the parts a conjunction,
so a part that fails at every setting refutes the claim.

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

__all__ = [
    "Case",
    "SweepDecision",
    "approximately",
    "decide_sweep",
    "digit_tolerances",
    "other_reading",
    "sweep_outcome",
]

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


def approximately(grid: float | None, step: float | None) -> tuple[float, float]:
    """The tolerances of a number printed as "approximately": ``(deciding, narrow)``.

    The deciding one is half the grid the number was rounded to
    (:func:`kalman.claims.settings.rounding_grid`: "approximately 65 %" was rounded to
    5 %, so +-2.5 %; "30 degrees" to 10, so +-5); the narrow one half a unit in its
    last printed digit (+-0.5), reported beside it.  A number printed exactly (no
    finite decimal form) has neither, and is refused.
    """
    if grid is None or step is None:
        raise ClaimsError("approximately: the number has no printed digits to give a tolerance")
    return 0.5 * grid, 0.5 * step


def other_reading(name: str, cases: Sequence[Case]) -> str:
    """The verdict and one-line reason of a reading reported beside the deciding one."""
    decision = decide_sweep(cases)
    return f"{name}: {decision.verdict.value} ({decision.reason})"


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
    part : str
        The part of the statement the case tests, where a claim asserts several things
        at once (``"overshoot"`` and ``"undershoot"``); the readings of one part are
        alternatives, the parts a conjunction (:func:`decide_sweep`).  Empty: the claim
        is one statement.
    supported : bool
        Whether this is the reading the paper's words support, where a part has several
        natural readings.  Such a reading failing at every setting refutes the part, whatever
        the other readings give (they are reported beside it); confirming the part still
        needs every reading to hold (:func:`decide_sweep`).
    """

    setting: str
    reading: str
    value: float
    threshold: float
    sense: Literal[">", "<"] = ">"
    part: str = ""
    supported: bool = False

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


def _closest(cases: Iterable[Case]) -> tuple[Case, Witness]:
    """The case closest to holding (largest relative margin), and it as a witness."""
    best = max(cases, key=lambda c: c.relative_margin)
    witness = Witness(
        {"setting": best.setting, "reading": best.reading},
        f"{best.sense} {_g(best.threshold)}",
        _g(best.value),
    )
    return best, witness


def _decide_one(cases: Sequence[Case]) -> tuple[Verdict, str, Witness | None]:
    """The verdict of one statement over its readings and settings."""
    held = [c for c in cases if c.holds]
    failed = [c for c in cases if not c.holds]
    supported = [c for c in cases if c.supported]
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
    elif supported and not any(c.holds for c in supported):
        verdict = Verdict.REFUTED
        best, witness = _closest(supported)
        others = [c for c in cases if not c.supported]
        beside = f"; reported beside it: {_describe(others)}" if others else ""
        reason = (
            f"the reading the paper's words support fails in all {len(supported)} of its cases "
            f"({size}); closest: {best.reading} at {best.setting}, {_g(best.value)} vs "
            f"{best.sense} {_g(best.threshold)}{beside}"
        )
    elif not held:
        verdict = Verdict.REFUTED
        best, witness = _closest(cases)
        reason = (
            f"fails in all {len(cases)} cases of the declared sweep ({size}); closest: "
            f"{best.reading} at {best.setting}, {_g(best.value)} vs {best.sense} "
            f"{_g(best.threshold)}"
        )
    else:
        verdict = Verdict.EVIDENCE
        reason = f"holds in {len(held)} of {len(cases)} cases ({size}); {_describe(cases)}"
    return verdict, reason, witness


def _part_fails(cases: Sequence[Case]) -> bool:
    """Whether one part fails at one setting: every reading fails, or every supported one."""
    supported = [c for c in cases if c.supported]
    return not any(c.holds for c in (supported or cases))


def _fails_at_every_common_setting(cases: Sequence[Case], parts: Sequence[str]) -> dict[str, Case]:
    """Per setting, the failing part's case closest to holding, if every part is decided at
    every setting (the sweep crosses its settings with the parts) and some part fails at
    each (:func:`_part_fails`); else empty."""
    common = _names(cases, "setting")
    if not all(any(c.setting == s and c.part == p for c in cases) for s in common for p in parts):
        return {}
    found: dict[str, Case] = {}
    for setting in common:
        failing: list[Case] = []
        for part in parts:
            mine = [c for c in cases if c.setting == setting and c.part == part]
            if _part_fails(mine):
                failing += [c for c in mine if c.supported] or mine
        if not failing:
            return {}
        found[setting] = max(failing, key=lambda c: c.relative_margin)
    return found


def decide_sweep(cases: Sequence[Case]) -> SweepDecision:
    """The verdict of ``docs/claims.md`` for a table of cases (all hold, none hold, or some).

    Where the cases test several parts of a statement (:attr:`Case.part`), each part
    is decided on its own and the statement is their conjunction: ``refuted`` if a part
    fails at every setting under every reading (that part's closest case is the
    witness), ``confirmed`` if every part is, ``evidence`` otherwise.

    Where every part is decided at every setting (declared values crossed with the parts,
    such as an initial heading the paper does not print), a setting is one experiment and
    the statement there is the conjunction of its parts: when at each setting some part
    fails (under every reading, or under every reading the paper's words support), no
    declared value makes the statement true, and it is ``refuted``; the witness is the
    failing case closest to holding over those settings.
    """
    if not cases:
        raise ClaimsError("decide_sweep: needs at least one case")
    held = tuple(c for c in cases if c.holds)
    failed = tuple(c for c in cases if not c.holds)
    table = ("setting | reading | value vs threshold | margin | outcome",) + tuple(
        c.row() for c in cases
    )
    parts = _names(cases, "part")
    if len(parts) == 1:
        verdict, reason, witness = _decide_one(cases)
        return SweepDecision(verdict, reason, table, witness, held, failed)
    decided = {p: _decide_one([c for c in cases if c.part == p]) for p in parts}
    refuted = [p for p in parts if decided[p][0] == Verdict.REFUTED]
    if refuted:
        first = refuted[0]
        verdict, witness = Verdict.REFUTED, decided[first][2]
        others = [p for p in parts if p != first]
        reason = (
            f"part '{first}' {decided[first][1]}; the statement asserts it together with "
            + ", ".join(f"'{p}' ({decided[p][0].value})" for p in others)
        )
    elif joint := _fails_at_every_common_setting(cases, parts):
        verdict = Verdict.REFUTED
        best, witness = _closest(joint.values())
        reason = (
            f"at each of the {len(joint)} settings at which every part is decided, some part "
            "fails (under every reading, or every reading the paper's words support), so no "
            "setting of the sweep makes the conjunction true: "
            + "; ".join(
                f"{s}: '{c.part}' {c.reading} {_g(c.value)} vs {c.sense} {_g(c.threshold)}"
                for s, c in joint.items()
            )
            + "; per part: "
            + "; ".join(f"'{p}' ({decided[p][0].value})" for p in parts)
        )
    elif all(decided[p][0] == Verdict.CONFIRMED for p in parts):
        verdict, witness = Verdict.CONFIRMED, None
        reason = f"every part ({len(parts)}) " + "; ".join(f"'{p}' {decided[p][1]}" for p in parts)
    else:
        verdict, witness = Verdict.EVIDENCE, None
        reason = "; ".join(f"part '{p}' ({decided[p][0].value}): {decided[p][1]}" for p in parts)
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
