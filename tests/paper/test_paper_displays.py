r"""Each registered formula, as it stands in the paper's LaTeX source, is read and decided.

A claim registers each printed formula as a transcription (``printed_latex``); the paper
prints it inside a statement: an inline formula, a display (``\Delta = ...``), a row of a
system (``\dot{x} & = \cos \theta + u(t) y\,,``), one of several equations on a line,
or a percentage in running text (``65\%``).
For every registered formula this test finds the statements of the source that hold it
whole, either exactly or as the last member of an equation (``lhs = formula``), and runs
the claim with each of them, pasted as printed, in place of the transcription: the
command line's reading must accept it and the check must give the registered formula's
verdict and reason.  A formula that stands only inside a larger term (a component of a
vector equation) is skipped with the statement it stands in.  Without the source beside
the project (``../shared/seed/``, relative to the repository) every case is skipped.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

from kalman.checks.notation import NOTATION
from kalman.claims.registry import load_registry
from kalman.claims.report import run_one
from kalman.claims.source_match import latex_tokens
from kalman.claims.statements import read_printed

SEED = Path(__file__).resolve().parents[3] / "shared" / "seed" / "000_887f87a3c2a62c23.txt"
REGISTRY = load_registry()
CASES = [(c.id, k) for c in REGISTRY.claims for k in range(len(c.printed_latex))]

#: tokens that only space a formula, and punctuation that ends a sentence around it
_SPACING = frozenset({r"\,", r"\;", r"\!", r"\:", "\\ ", r"\quad", r"\qquad", "~"})
_TRAILING = frozenset({",", ".", ";"})
_MATH = re.compile(
    r"\\\[(?P<display>.*?)\\\]"
    r"|\\begin\{(?P<env>equation\*?|align\*?)\}(?P<body>.*?)\\end\{(?P=env)\}"
    r"|(?<!\\)\$(?P<inline>.+?)(?<!\\)\$"
    r"|(?P<quantity>\\SI\{[^{}]*\}\{[^{}]*\})"
    r"|(?<![\w.$])(?P<percent>\d+(?:\.\d+)?\\%)",
    re.S,
)
_ARRAY = re.compile(r"\\begin\{array\}\{[^{}]*\}(?P<rows>.*?)\\end\{array\}", re.S)


def _tokens(text: str) -> list[str]:
    """The tokens of ``text`` without spacing and without punctuation at its end."""
    tokens = [t for t in latex_tokens(text) if t not in _SPACING]
    while tokens and tokens[-1] in _TRAILING:
        tokens.pop()
    return tokens


def _top_level_split(text: str, separators: tuple[str, ...]) -> list[str]:
    """``text`` cut at the separators that stand outside every brace, bracket and group."""
    parts, depth, start, i = [], 0, 0, 0
    while i < len(text):
        if text[i] in "{([":
            depth += 1
        elif text[i] in "})]":
            depth -= 1
        for sep in separators:
            if depth == 0 and text.startswith(sep, i) and not text[i + len(sep) :][:1].isalpha():
                parts.append(text[start:i])
                start = i + len(sep)
                i = start - 1
                break
        i += 1
    parts.append(text[start:])
    return [p for p in parts if p.strip()]


@cache
def _statements() -> tuple[str, ...]:
    """Every statement of the paper: its formulas, the parts of a line of several, array rows."""
    source = re.sub(r"(?<!\\)%.*", "", SEED.read_text(encoding="utf-8"))
    found: list[str] = []
    for match in _MATH.finditer(source):
        body = next(g for g in match.group("display", "body", "inline", "quantity", "percent") if g)
        body = " ".join(re.sub(r"\\label\{[^{}]*\}", "", body).split())
        found += [body, *_top_level_split(body, (r"\qquad", r"\quad"))]
        for array in _ARRAY.finditer(body):
            rows = array.group("rows").split(r"\\")
            found += [" ".join(row.replace("&", " ").split()) for row in rows if row.strip()]
    return tuple(dict.fromkeys(found))


def _last_member(tokens: list[str]) -> list[str]:
    """The tokens after the last '=' outside every group (the whole formula if there is none)."""
    depth, cut = 0, -1
    for i, tok in enumerate(tokens):
        depth += {"{": 1, "(": 1, "[": 1, "}": -1, ")": -1, "]": -1}.get(tok, 0)
        if tok == "=" and depth == 0:
            cut = i
    return tokens[cut + 1 :]


def where_it_stands(formula: str) -> tuple[list[str], list[str]]:
    """``(statements holding the formula whole, statements holding it inside a larger term)``."""
    wanted = _tokens(formula)
    whole, inside = [], []
    for statement in _statements():
        tokens = _tokens(statement)
        if tokens == wanted or _last_member(tokens) == wanted:
            whole.append(statement)
        elif " ".join(wanted) in " ".join(tokens):
            inside.append(statement)
    return whole, inside


@cache
def _registered_outcome(claim_id: str):
    claim = REGISTRY.get(claim_id)
    return run_one(claim, claim.printed_latex).outcome


@pytest.mark.parametrize(("claim_id", "index"), CASES, ids=[f"{c}-{k + 1}" for c, k in CASES])
def test_each_formula_is_decided_as_the_paper_prints_it(claim_id, index):
    """The statements holding a registered formula whole are read and keep its verdict."""
    if not SEED.is_file():
        pytest.skip("the paper's LaTeX source (../shared/seed/) is not beside the project")
    claim = REGISTRY.get(claim_id)
    formula = claim.printed_latex[index]
    whole, inside = where_it_stands(formula)
    if not whole:
        assert inside, f"{formula!r} does not stand in the paper at all"
        pytest.skip(f"stands only inside a larger term: {inside[0][:120]}")
    pasted = [s for s in whole if _tokens(s) != _tokens(formula)]
    for statement in pasted:  # the same formula with more around it, e.g. '\Delta = ...'
        printed = (*claim.printed_latex[:index], statement, *claim.printed_latex[index + 1 :])
        read_printed(claim, index, statement, NOTATION)  # what `kalman check --printed` reads
        outcome = run_one(claim, printed).outcome
        registered = _registered_outcome(claim_id)
        assert (outcome.verdict, outcome.reason) == (registered.verdict, registered.reason), (
            statement
        )


def test_the_displays_named_by_the_issue_are_among_the_pasted_statements():
    """The determinant's display, the rows of eq:motion and the reference line are found."""
    if not SEED.is_file():
        pytest.skip("the paper's LaTeX source (../shared/seed/) is not beside the project")
    det = REGISTRY.get("kalman-det-full").printed_latex[0]
    assert any(s.startswith(r"\Delta =") for s in where_it_stands(det)[0])
    rows = REGISTRY.get("faxen-shear").printed_latex[2:]
    for formula, name in zip(rows, (r"\dot{x}", r"\dot{y}", r"\dot{\theta}"), strict=True):
        assert any(s.startswith(name) for s in where_it_stands(formula)[0])
    line = REGISTRY.get("straight-reference").printed_latex[0]
    assert any(s.startswith(r"\bar{\vec{z}}(t) =") for s in where_it_stands(line)[0])
