"""Small-time local controllability with known answers, decided by :func:`kalman.stlc`.

A claim names its systems (functions of :mod:`kalman.textbook.systems`) and
states the answers: STLC or not at the origin, the rank of the linearisation's
Kalman matrix there, and whether the system is accessible.  Each is decided from
the computation: the verdict and the theorem of :func:`kalman.stlc` (a proof or
an obstruction), the rank it computed, and the Lie algebra rank condition at the
origin (which implies accessibility, Sussmann & Jurdjevic 1972).
"""

from __future__ import annotations

from kalman.analysis.stlc import STLCVerdict, stlc
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.textbook import systems as textbook_systems
from kalman.textbook.reading import combine

__all__: list[str] = []

#: the answers a claim may state
ANSWERS = {"STLC": STLCVerdict.STLC, "not STLC": STLCVerdict.NOT_STLC}


def _part(what: str, printed: object, derived: object, method: str, why: str) -> Outcome:
    if printed == derived:
        return Outcome(Verdict.CONFIRMED, method, f"{what}: {derived} ({why})")
    return Outcome(Verdict.REFUTED, method, f"{what}: stated {printed}, computed {derived} ({why})")


def _decide(name: str, data) -> tuple[list[Outcome], dict]:
    builder = getattr(textbook_systems, name, None)
    if builder is None or name not in textbook_systems.__all__:
        return [Outcome(Verdict.INCONCLUSIVE, "none", f"no textbook system {name!r}")], {}
    result = stlc(builder())
    record = {
        "verdict": str(result.verdict),
        "method": result.method,
        "reason": result.reason,
        "brackets": [b.label for b in result.brackets],
        "accessibility_index": result.accessibility_index,
    }
    parts = []
    stated = data.get("answer")
    if stated is not None:
        if stated not in ANSWERS:
            parts.append(Outcome(Verdict.INCONCLUSIVE, "none", f"unknown answer {stated!r}"))
        elif result.verdict == STLCVerdict.INCONCLUSIVE:
            parts.append(Outcome(Verdict.INCONCLUSIVE, result.method, f"{name}: {result.reason}"))
        else:
            parts.append(
                _part(
                    f"{name} at the origin",
                    stated,
                    str(result.verdict),
                    result.method,
                    result.reason,
                )
            )
    if "linearisation_rank" in data:
        parts.append(
            _part(
                f"{name}: Kalman rank of the linearisation at the origin",
                int(data["linearisation_rank"]),
                result.kalman_rank,
                "exact rank of (B | A B | ...)",
                f"of {builder().dimension}",
            )
        )
    if "accessible" in data:
        tests = {t.name: t for t in result.tests}
        larc = (
            tests["linearisation"] if tests["linearisation"].outcome == "holds" else tests["LARC"]
        )
        if larc.outcome == "holds":
            parts.append(
                _part(
                    f"{name}: accessible",
                    bool(data["accessible"]),
                    True,
                    "LARC at the origin",
                    larc.note,
                )
            )
        else:
            parts.append(Outcome(Verdict.INCONCLUSIVE, "LARC", f"{name}: {larc.note}"))
    return parts, record


@check("textbook_stlc")
def textbook_stlc(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Every stated answer on every named system, against :func:`kalman.stlc`."""
    names = claim.data.get("systems", [])
    if not names:
        return Outcome(Verdict.INCONCLUSIVE, "none", "the claim names no system")
    parts, records = [], {}
    for name in names:
        found, record = _decide(str(name), claim.data)
        parts += found
        records[str(name)] = record
    method = "kalman.stlc: linearisation, Sussmann's condition, Hermes' condition, obstructions"
    return combine(parts, method, "STLC", stlc_results=records)
