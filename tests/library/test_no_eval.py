"""Data is never evaluated: no code path of the library or its clients runs text as Python.

The source of ``kalman/`` and of the installed clients (``checks/``, ``textbook/``) is
scanned as a syntax tree.  What would evaluate a string (``eval``, ``exec``, ``compile``,
``__import__``, :func:`sympy.sympify` and its alias ``S(...)``, ``parse_expr``, the
``sympy.parsing.sympy_parser`` module) may appear only at the places listed here, each
with the reason it is not fed data.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import sympy as sp

from kalman.errors import InputError
from kalman.latex.plain_text import sympy_value

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("kalman", "checks", "textbook")

#: builtins that evaluate text (called by name, or as ``builtins.NAME``)
BUILTINS = {"eval", "exec", "compile", "__import__"}
#: SymPy functions that evaluate text, however they are reached (``sp.sympify``, ``S(...)``)
SYMPY = {"sympify", "parse_expr", "S"}

#: (file, function, name called): the only places such a call is allowed, and why
ALLOWED = {
    # the one door to sympify: refuses text, also inside containers, before calling it
    ("kalman/latex/plain_text.py", "sympy_value", "sympify"),
    # Python printed by kalman.codegen from SymPy expressions (or a generated module the
    # user loads, as an import would), never text from a data file
    ("kalman/codegen/kernels.py", "load_function", "exec"),
    ("kalman/codegen/kernels.py", "load_function", "compile"),
    ("kalman/codegen/kernels.py", "_cached_numba_kernel", "exec"),
    ("kalman/codegen/kernels.py", "_cached_numba_kernel", "compile"),
    ("kalman/codegen/modules.py", "load_module", "exec"),
    ("kalman/codegen/modules.py", "load_module", "compile"),
    # a syntax check of printed code before it is written: compiled, never run
    ("kalman/codegen/modules.py", "write_module", "compile"),
}

#: modules that parse Python text into SymPy (``parse_expr`` is ``eval`` underneath)
EVALUATING_MODULES = {
    "sympy.parsing.sympy_parser",
    "sympy.parsing.mathematica",
    "sympy.parsing.maxima",
}


def _sources() -> list[Path]:
    files = [p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))]
    assert len(files) > 50, "the package sources were not found"
    return files


def _called_name(node: ast.Call) -> str | None:
    """The evaluating function ``node`` calls, if it calls one (``re.compile`` is not one)."""
    func = node.func
    if isinstance(func, ast.Name) and func.id in BUILTINS | SYMPY:
        return func.id
    if isinstance(func, ast.Attribute):
        if func.attr in SYMPY:
            return func.attr
        owner = func.value
        if func.attr in BUILTINS and isinstance(owner, ast.Name) and owner.id == "builtins":
            return func.attr
    return None


def _calls(path: Path) -> list[tuple[str, str, int]]:
    """``(enclosing function, name called, line)`` of every evaluating call in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    found = []

    def visit(node: ast.AST, function: str) -> None:
        for child in ast.iter_child_nodes(node):
            inner = (
                child.name
                if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
                else function
            )
            if isinstance(child, ast.Call):
                name = _called_name(child)
                if name is not None:
                    found.append((function, name, child.lineno))
            visit(child, inner)

    visit(tree, "<module>")
    return found


def _imports(path: Path) -> list[tuple[str, int]]:
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            out += [(node.module, node.lineno)]
            out += [(f"{node.module}.{a.name}", node.lineno) for a in node.names]
        elif isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
    return out


def test_no_evaluating_call_outside_the_listed_places():
    """``eval``/``exec``/``sympify``/``parse_expr``/``S(...)`` appear only where listed."""
    offending, used = [], set()
    for path in _sources():
        rel = path.relative_to(ROOT).as_posix()
        for function, name, line in _calls(path):
            if (rel, function, name) in ALLOWED:
                used.add((rel, function, name))
            else:
                offending.append(f"{rel}:{line}: {name}(...) in {function}")
    assert not offending, "calls that could evaluate text:\n" + "\n".join(offending)
    assert used == ALLOWED, f"listed places that no longer exist: {sorted(ALLOWED - used)}"


def test_no_module_that_parses_python_text_is_imported():
    """Nothing imports SymPy's Python-text parsers (``parse_expr`` and friends)."""
    offending = [
        f"{path.relative_to(ROOT).as_posix()}:{line}: {module}"
        for path in _sources()
        for module, line in _imports(path)
        if any(module == m or module.startswith(m + ".") for m in EVALUATING_MODULES)
        or module.endswith(".parse_expr")
        or module in {"sympy.sympify", "sympy.S", "sympy.core.sympify"}
    ]
    assert not offending, "\n".join(offending)


@pytest.mark.parametrize(
    "value",
    [
        "1",
        "__import__('os').system('true')",
        ("__import__('os')",),
        [sp.Integer(1), "x"],
        {"a": "1"},
        b"1",
    ],
)
def test_the_one_door_to_sympify_refuses_text(value):
    """Text, also inside a container (whose items SymPy would ``eval``), is refused."""
    with pytest.raises(InputError, match="got text"):
        sympy_value(value)


def test_the_one_door_converts_numbers_and_keeps_sympy_objects():
    x = sp.Symbol("x")
    assert sympy_value(x + 1) == x + 1
    assert sympy_value(2) == sp.Integer(2) and sympy_value((1, x)) == sp.Tuple(1, x)
    with pytest.raises(InputError, match="NoneType"):
        sympy_value(None)
