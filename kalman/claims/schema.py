"""The JSON Schema of the ``kalman check --json`` report, shipped with the package.

Why a file: other tools (a CI step, a notebook, another language) validate
reports without importing ``kalman``; ``docs/report-schema.md`` describes the
same fields for people.  :func:`validate_report` checks a report with
``jsonschema`` (a test dependency), naming the first offending field.
"""

from __future__ import annotations

import json
from functools import cache
from importlib.resources import files
from pathlib import Path

from kalman.errors import ReportSchemaError

__all__ = ["report_schema", "report_schema_path", "validate_report"]

#: the file name of the schema inside the package ``kalman.claims``
SCHEMA_FILE = "report.schema.json"


def report_schema_path() -> Path:
    """Where the installed schema file is (``kalman/claims/report.schema.json``)."""
    return Path(str(files("kalman.claims").joinpath(SCHEMA_FILE)))


@cache
def _schema_text() -> str:
    return report_schema_path().read_text(encoding="utf-8")


def report_schema() -> dict:
    """The schema as a new dictionary (JSON Schema draft 2020-12)."""
    return json.loads(_schema_text())


def validate_report(document: object) -> None:
    """Raise :class:`ReportSchemaError` if ``document`` (parsed JSON) breaks the schema.

    Raises
    ------
    ReportSchemaError
        Naming the path of the first offending field and the rule it breaks.
    ImportError
        Without ``jsonschema`` installed (``pip install "kalman[test]"``).
    """
    import jsonschema

    validator = jsonschema.Draft202012Validator(report_schema())
    errors = sorted(validator.iter_errors(document), key=lambda e: list(e.absolute_path))
    if errors:
        first = errors[0]
        where = "/".join(str(p) for p in first.absolute_path) or "(top level)"
        raise ReportSchemaError(f"report: {where}: {first.message}")
