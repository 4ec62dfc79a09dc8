"""Every exported expression parses back to itself; a corrupted export does not.

The exports are the records of ``kalman derive`` (the strict ``latex`` field of
each ``NAME.json``, parsed with SymPy's own LaTeX parser,
``kalman.latex.parse_with_sympy``, Lark backend), the paper-style body
of each ``NAME.tex`` and every equation of the LaTeX document (its lines
joined), both parsed with the project's own ``parse_printed``.  Each is read
in the record's notation and compared exactly with the record's expression
(``kalman.systems.canonical.is_zero`` of the difference).

The tests read the session's derivation cache (``shared_derivations``), so the paper-style
form of a record that ``kalman derive`` or the document chose in this session is read, not
chosen again.
"""

from __future__ import annotations

import json
import random
import re
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from kalman.checks.client import PAPER
from kalman.errors import LatexParseError
from kalman.export.derive import paper_derivations
from kalman.export.equations import record_equations
from kalman.export.paper_style import to_paper_latex
from kalman.export.records import Derived
from kalman.export.texlayout import joined
from kalman.latex.parser import parse_printed
from kalman.latex.printer import parse_with_sympy
from kalman.runtime.derivation_cache import CACHE_ENV
from kalman.systems.canonical import is_zero

COMMITTED = Path(__file__).resolve().parents[2] / "derivations"
NAMES = json.loads((COMMITTED / "index.json").read_text(encoding="utf-8"))["records"]
#: exports longer than this take SymPy's Earley parser several seconds: run them in CI (slow)
LONG = 1000


def _by_name() -> list:
    """One parameter per record; the long ones are marked slow."""
    params = []
    for name in NAMES:
        size = len(json.loads((COMMITTED / f"{name}.json").read_text(encoding="utf-8"))["latex"])
        marks = [pytest.mark.slow] if size > LONG else []
        params.append(pytest.param(name, marks=marks, id=name))
    return params


BY_NAME = _by_name()


@pytest.fixture(scope="module")
def records(session_derivation_folder) -> dict[str, Derived]:
    """Every record of a fresh derivation (the same set as the committed folder), derived once
    in the session's derivation cache (``shared_derivations`` in conftest.py)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_ENV, session_derivation_folder)
        return {e.name: e for e, _ in paper_derivations(PAPER) if isinstance(e, Derived)}


def _equal(parsed: object, expected: object) -> bool:
    """Exact equality of expressions or matrices (same shape, every entry)."""
    if isinstance(expected, sp.MatrixBase):
        return (
            isinstance(parsed, sp.MatrixBase)
            and parsed.shape == expected.shape
            and all(_equal(p, q) for p, q in zip(parsed, expected, strict=True))
        )
    if isinstance(parsed, sp.MatrixBase):
        return False
    difference = sp.sympify(parsed - expected)
    if difference == 0:
        return True
    # the seeded numerical disproof first: expanding a long wrong difference takes a minute
    if _clearly_nonzero(difference):
        return False
    return sp.expand(difference) == 0 or is_zero(difference)


def _clearly_nonzero(expr: sp.Expr, seed: int = 6) -> bool:
    """``expr`` is far from 0 at a seeded random rational point in (0, 1) (a disproof)."""
    rng = random.Random(seed)
    point = {s: sp.Rational(rng.randint(11, 89), 101) for s in expr.free_symbols}
    value = sp.N(expr.xreplace(point), 30)
    return bool(value.is_number and value.is_finite and abs(value) > 1e-15)


@cache
def _parse(latex: str, notation) -> object:
    """SymPy's reading of ``latex`` (memoised: the same export is parsed once)."""
    try:
        return parse_with_sympy(latex, notation)
    except LatexParseError as exc:
        return exc


def _reads_as_printed(latex: str, expected: object, notation) -> bool:
    """The project's own parser (the paper style's reader) gives back ``expected``."""
    try:
        parsed = parse_printed(latex, notation, max_terms=None)  # the library's own output
    except LatexParseError:
        return False
    return _equal(parsed, expected)


def _flip_first_sign(latex: str) -> str | None:
    """``latex`` with its first binary sign flipped, or None if it has none."""
    match = re.search(r" ([+-]) ", latex)
    if match is None:
        return None
    flipped = "-" if match.group(1) == "+" else "+"
    return latex[: match.start(1)] + flipped + latex[match.end(1) :]


def test_index_lists_every_record(records):
    """The committed index names exactly the records a fresh derivation yields."""
    assert sorted(NAMES) == sorted(records)


@pytest.mark.parametrize("name", BY_NAME)
def test_record_round_trips(name, records, shared_derivations):
    """The record's LaTeX (committed .json and .tex) parses back to the derived expression."""
    record = records[name]
    committed = json.loads((COMMITTED / f"{name}.json").read_text(encoding="utf-8"))
    assert committed["latex"] == record.latex
    paper = to_paper_latex(record.expr, record.notation)  # people get the paper style
    assert paper in (COMMITTED / f"{name}.tex").read_text(encoding="utf-8")
    assert _reads_as_printed(paper, record.expr, record.notation)
    parsed = _parse(record.latex, record.notation)
    assert not isinstance(parsed, LatexParseError), parsed
    if isinstance(record.expr, sp.MatrixBase):  # entry by entry, so a failure names the entry
        assert isinstance(parsed, sp.MatrixBase) and parsed.shape == record.expr.shape
        for (i, j), entry in np.ndenumerate(np.array(record.expr.tolist(), dtype=object)):
            assert _equal(parsed[i, j], entry), f"entry ({i + 1}, {j + 1})"
    else:
        assert _equal(parsed, record.expr)


@pytest.mark.parametrize("name", BY_NAME)
def test_document_equations_round_trip(name, records, shared_derivations):
    """Each equation the document shows for the record (lines joined) parses back exactly."""
    record = records[name]
    shown = record_equations(record)
    assert shown
    for eq in shown:
        assert _reads_as_printed(joined(eq.lines), eq.expr, eq.notation), eq.label
    if isinstance(record.expr, sp.MatrixBase) and shown[0].caption:
        rebuilt = sp.zeros(*record.expr.shape)
        for eq in shown:
            index = tuple(int(k) - 1 for k in eq.label.rsplit(":", 1)[1].split("-"))
            rebuilt[index if len(index) == 2 else (index[0], 0)] = eq.expr
        assert rebuilt == record.expr  # the non-zero entries shown, and only those


@pytest.mark.parametrize("name", BY_NAME)
def test_corrupted_export_fails(name, records, shared_derivations):
    """Flipping the first sign of the exported LaTeX (or scaling it) no longer round-trips.

    The corrupted copy must be read, by the project's own parser (it reads the strict form as
    well as the paper style), and what it reads must differ from the record: a comparison that
    accepted it fails the test, and so does a reader that refused it.  SymPy's Earley parser
    reads every uncorrupted record in :func:`test_record_round_trips`.
    """
    record = records[name]
    flipped = _flip_first_sign(record.latex)
    if flipped is None:  # no binary sign: corrupt by doubling instead
        flipped = rf"2 \cdot \left({record.latex}\right)"
        if record.expr == 0 or (
            isinstance(record.expr, sp.MatrixBase) and record.expr == sp.zeros(*record.expr.shape)
        ):
            flipped = "1"
    parsed = parse_printed(flipped, record.notation, max_terms=None)  # raises if unread
    assert not _equal(parsed, record.expr)
