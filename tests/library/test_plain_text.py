"""Formulas in data files are read by walking their syntax tree, never by ``eval``."""

from __future__ import annotations

import ast
import time
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from kalman.errors import InputError, ParameterError
from kalman.latex.plain_text import MAX_LENGTH, read_formula, read_number
from kalman.systems.system import numeric_parameter

ROOT = Path(__file__).resolve().parents[2]

#: text that would run code, or reach objects, if it were evaluated
HOSTILE = [
    "__import__('os').system('touch PWNED')",
    "().__class__.__bases__[0].__subclasses__()",
    "(1).__class__",
    "(lambda: 1)()",
    "[c for c in ()]",
    "open('PWNED', 'w')",
    "exec('1')",
    "eval('1')",
    "getattr(1, 'real')",
    "__builtins__",
    "__name__",
    "sin.__globals__",
    "sqrt(x=4)",
    "sqrt(*[4])",
    "'text'",
    "b'bytes'",
    "f'{1}'",
    "1 if 1 else 2",
    "1 < 2",
    "not 1",
    "1 and 2",
    "(x := 1)",
    "[1][0]",
    "{1: 2}",
    "{1}",
    "(1, 2)",
    "...",
    "None",
    "True",
    "1j",
    "1 @ 2",
    "7 // 2",
    "7 % 2",
    "1 << 3",
    "~1",
    "1; 2",
    "import os",
    "",
]


@pytest.mark.parametrize("text", HOSTILE)
def test_hostile_text_is_refused_with_one_line(text, tmp_path, monkeypatch):
    """Code, attributes, subscripts, lambdas, dunders, strings...: one-line InputError, nothing run."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(InputError) as caught:
        read_number(text, "value")
    message = str(caught.value)
    assert message.startswith("value: must be a real number") and "\n" not in message
    assert not (tmp_path / "PWNED").exists()


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("pi/2", sp.pi / 2),
        ("5/13", sp.Rational(5, 13)),
        ("3*pi/4", 3 * sp.pi / 4),
        ("-1", -1),
        ("+2", 2),
        ("2**10", 1024),
        ("sqrt(2)/2", sp.sqrt(2) / 2),
        ("exp(1) - E", 0),
        ("atan2(1, 1)", sp.pi / 4),
        ("abs(-3)", 3),
        ("1_000", 1000),
        (" 7 ", 7),
        ("10**1000 / 10**999", 10),
    ],
)
def test_numbers_are_read_exactly(text, value):
    """Numbers, pi, E, operators and the whitelisted functions give the exact SymPy value."""
    assert sp.simplify(read_number(text) - value) == 0


def test_decimals_keep_their_digits_or_become_rationals():
    """``0.1`` is the Float of its text, or exactly 1/10 with ``rational``."""
    assert read_number("0.1") == sp.Float("0.1", 15)
    assert read_number("0.1", rational=True) == sp.Rational(1, 10)
    assert read_number("1e-3", rational=True) == sp.Rational(1, 1000)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("10**10**10", "more than 1000 digits"),
        ("9**9**9", "more than 1000 digits"),
        ("2**-5000", "more than 1000 digits"),
        ("E**E**E**E", "more than 1000 digits"),
        ("exp(10**5)", "exp of a number larger than"),
        ("cosh(exp(exp(3)))", "cosh of a number larger than"),
        ("(10**600)*(10**600)", "more than 1000 digits"),
        ("1" * 101, "more than 100 digits"),
        ("1e999", "not a finite number"),
        ("1/0", "does not evaluate to a finite number"),
        ("log(0)", "does not evaluate to a finite number"),
        ("(" * 300 + "1" + ")" * 300, "not a formula"),
        ("-" * 200 + "1", "nested deeper than"),
    ],
)
def test_bombs_are_refused_before_they_are_evaluated(text, reason):
    """Towers of powers, huge exponentials, long literals and deep nesting: refused at once."""
    start = time.perf_counter()
    with pytest.raises(InputError, match=reason):
        read_number(text)
    assert time.perf_counter() - start < 5


def test_long_text_is_refused():
    """Text longer than MAX_LENGTH is refused before it is parsed."""
    with pytest.raises(InputError, match=f"at most {MAX_LENGTH} characters"):
        read_number("1+" * MAX_LENGTH + "1")


def test_a_formula_uses_only_the_names_it_is_given():
    """Symbols are those passed in; any other name is refused, naming the known ones."""
    r = sp.Symbol("r", positive=True)
    assert read_formula("sqrt(1 - 1/r**2)", symbols={"r": r}) == sp.sqrt(1 - 1 / r**2)
    with pytest.raises(InputError, match=r"unknown name 's' \(known names: E, pi, r\)"):
        read_formula("s + 1", symbols={"r": r})


def test_numbers_that_are_not_real_are_refused():
    """``sqrt(-4)`` is a number but not a real one."""
    with pytest.raises(InputError, match="finite real number"):
        read_number("sqrt(-4)")


def test_numeric_parameter_reads_text_as_data():
    """The one entry of numbers into the library reads text with the formula reader."""
    assert numeric_parameter("E", "5/13") == pytest.approx(5 / 13)
    with pytest.raises(ParameterError, match=r"^E: must be a real number, got '\(1\)\.__class__'"):
        numeric_parameter("E", "(1).__class__")
    for value in (True, None, [1], {"a": 1}, sp.I, sp.Symbol("x"), 10**400):
        with pytest.raises(ParameterError, match="^E: must be"):
            numeric_parameter("E", value)


#: leaves and operators of random formulas, hostile ones among them
_ATOMS = st.sampled_from(["1", "2.5", "pi", "E", "x", "__class__", "'s'", "()", "[]", "1e308"])
_UNARY = st.sampled_from(["-{}", "+{}", "sqrt({})", "exp({})", "({}).real", "({})[0]", "~{}"])
_BINARY = st.sampled_from(
    ["{} + {}", "{} * {}", "{} / {}", "{} ** {}", "{}({})", "{} if 1 else {}"]
)


def _formulas() -> st.SearchStrategy[str]:
    return st.recursive(
        _ATOMS,
        lambda inner: st.one_of(
            st.tuples(_UNARY, inner).map(lambda t: t[0].format(t[1])),
            st.tuples(_BINARY, inner, inner).map(lambda t: t[0].format(t[1], t[2])),
        ),
        max_leaves=12,
    )


@given(st.one_of(_formulas(), st.text(max_size=40)))
def test_any_text_is_read_or_refused_quickly(text):
    """Random formulas and random text: a finite real number or an InputError, within seconds."""
    start = time.perf_counter()
    try:
        value = read_number(text)
    except InputError:
        pass
    else:
        assert value.is_number and value.is_real is not False
    assert time.perf_counter() - start < 5


#: the modules that read data files (and the paper's checks, which read claims data)
_DATA_READERS = [
    "kalman/mintime/problem_file.py",
    "kalman/runtime/sweep.py",
    "kalman/runtime/files.py",
    "kalman/claims/registry.py",
    "kalman/claims/schedule.py",
    "kalman/claims/records.py",
    "kalman/export/document.py",
    "kalman/export/folders.py",
    "kalman/systems/system.py",
    "kalman/latex/plain_text.py",
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "checks").rglob("*.py")),
]


@pytest.mark.parametrize("path", _DATA_READERS)
def test_no_data_reader_evaluates_text(path):
    """No module that reads data calls eval, exec, parse_expr or a sympify that parses text."""
    tree = ast.parse((ROOT / path).read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name = getattr(node.func, "attr", getattr(node.func, "id", ""))
        strict = any(
            k.arg == "strict" and isinstance(k.value, ast.Constant) and k.value.value is True
            for k in node.keywords
        )
        if name in ("eval", "exec", "parse_expr", "S") or (name == "sympify" and not strict):
            found.append(f"{name} at line {node.lineno}")
    assert found == []
