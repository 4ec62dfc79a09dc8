"""The claim records of a ``kalman check`` report: validated, read from a JSON report, or run.

A record is the JSON object :func:`kalman.claims.report.result_record` writes
for one claim (schema 1, ``kalman/claims/report.schema.json``); ``kalman latex``
reads them from ``--report`` or runs the claims to get them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from kalman.claims.registry import load_registry
from kalman.claims.report import result_record, run_claims
from kalman.errors import KalmanError
from kalman.runtime.files import read_text_file

__all__ = ["claim_records", "read_report", "validate_claim_records"]

_REQUIRED = {
    "id": str, "location": str, "kind": str, "statement": str, "verdict": str, "method": str,
    "reason": str, "printed_latex": list, "assumptions": list, "conclusion": str, "details": dict,
}  # fmt: skip


def validate_claim_records(claims: object, source: str) -> list[dict]:
    """``claims`` checked to be a list of claim records of a report (schema 1); else one line."""
    if not isinstance(claims, list):
        raise KalmanError(f"{source}: 'claims' must be a list")
    for k, claim in enumerate(claims, start=1):
        if not isinstance(claim, dict):
            raise KalmanError(f"{source}: claim {k} is not an object")
        for key, kind in _REQUIRED.items():
            if not isinstance(claim.get(key), kind):
                raise KalmanError(f"{source}: claim {k} needs '{key}' of type {kind.__name__}")
        if not all(isinstance(p, str) for p in claim["printed_latex"]):
            raise KalmanError(f"{source}: claim {k}: 'printed_latex' must be a list of strings")
        derived = claim.get("derived_latex")
        if derived is not None and not isinstance(derived, str):
            raise KalmanError(f"{source}: claim {k}: 'derived_latex' must be a string or null")
    return claims


def read_report(path: str | Path) -> list[dict]:
    """The claims of a ``kalman check --json`` report (schema 1), validated."""
    path = Path(path)
    text = read_text_file(path, "report")  # a FIFO or a device is refused at once
    try:
        document = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise KalmanError(f"report: {path.name} is not valid JSON ({exc})") from None
    if not isinstance(document, dict) or document.get("schema") != 1:
        raise KalmanError(f"report: {path.name} is not a kalman check report of schema 1")
    return validate_claim_records(document.get("claims"), f"report: {path.name}")


def claim_records(
    registry=None,
    *,
    jobs: int = 1,
    folders: Sequence[str] = (),
    scheduler: str | None = None,
    on_workers=None,
) -> list[dict]:
    """Run ``registry`` (default: every registered claim) and return the report's claim records.

    ``jobs``, ``scheduler`` and ``on_workers`` are those of
    :func:`kalman.claims.report.run_claims`; the records do not depend on them.
    """
    registry = load_registry(folders) if registry is None else registry
    results = run_claims(
        registry, jobs=jobs, folders=tuple(folders), scheduler=scheduler, on_workers=on_workers
    )
    return [result_record(r, timings=False) for r in results]
