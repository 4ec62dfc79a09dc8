"""Every report follows the JSON Schema shipped in the package; a broken one does not."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

from kalman.claims.registry import load_registry
from kalman.claims.report import render_json, run_claims
from kalman.claims.schema import report_schema_path, validate_report
from kalman.errors import ReportSchemaError

pytest.importorskip("jsonschema", reason="jsonschema is not installed (extra 'test')")

#: fast claims with each verdict the registry gives quickly: confirmed, refuted, up to convention
CLAIMS = ["shape-parameter", "kalman-det-full", "hamiltonian-split", "jeffery-period-monotone"]


@cache
def _report(timings: bool) -> dict:
    """The JSON report of the fast claims (run once per setting)."""
    results = run_claims(load_registry().select(CLAIMS))
    return json.loads(render_json(results, timings=timings))


@pytest.mark.parametrize("timings", [False, True])
def test_reports_follow_the_schema(timings):
    """The report of real checks, with and without wall times, validates."""
    report = _report(timings)
    assert {c["verdict"] for c in report["claims"]} >= {"confirmed", "refuted"}
    validate_report(report)


@pytest.mark.parametrize(
    ("corrupt", "match"),
    [
        (lambda r: r["claims"][0].update(verdict="maybe"), "claims/0/verdict"),
        (lambda r: r["claims"][1].pop("witness"), "'witness' is a required property"),
        (lambda r: r["summary"].update(refuted=-1), "summary/refuted"),
        (lambda r: r.update(schema=2), "schema"),
        (lambda r: r["claims"][1]["witness"].update(point={"E": 1}), "claims/1/witness"),
    ],
)
def test_a_broken_report_is_refused(corrupt, match):
    """A wrong verdict, a missing field, a negative count or a wrong version is named."""
    report = json.loads(json.dumps(_report(False)))
    corrupt(report)
    with pytest.raises(ReportSchemaError, match=match):
        validate_report(report)


def test_schema_file_ships_in_the_package_and_is_documented():
    """The schema is package data, and docs/report-schema.md gives its path."""
    path = report_schema_path()
    assert path.is_file() and path.parent.name == "claims"
    docs = Path(__file__).resolve().parents[2] / "docs" / "report-schema.md"
    docs = docs.read_text(encoding="utf-8")
    assert "kalman/claims/report.schema.json" in docs
