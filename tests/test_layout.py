"""The layout: a library that knows no paper, no import cycles, small modules, a short API."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import kalman

# the source tree next to these tests (an installed copy nests the paper in kalman/checks)
ROOT = Path(__file__).resolve().parents[1] / "kalman"
PAPER = ROOT.parent / "checks"


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    if parts[0] == "checks":
        parts = ("kalman", *parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _library_files() -> list[Path]:
    return [p for p in sorted(ROOT.rglob("*.py")) if "_generated" not in p.parts]


def _imports(path: Path) -> set[str]:
    """Modules imported by ``path`` at module level or in functions (not under TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out: set[str] = set()
    package = _module_name(path)
    if path.name != "__init__.py":
        package = package.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                module = ".".join([*base, node.module] if node.module else base)
            else:
                module = node.module or ""
            out.add(module)
            out |= {f"{module}.{a.name}" for a in node.names}
    return {m for m in out if m.startswith("kalman")}


def _graph(files: list[Path]) -> dict[str, set[str]]:
    names = {_module_name(p) for p in files}
    return {_module_name(p): {m for m in _imports(p) if m in names} for p in files}


def test_library_does_not_import_the_paper():
    """No module of kalman/ imports the paper's package kalman.checks."""
    offenders = {
        _module_name(p): sorted(m for m in _imports(p) if m.startswith("kalman.checks"))
        for p in _library_files()
    }
    assert {k: v for k, v in offenders.items() if v} == {}


def test_no_import_cycles():
    """The import graph of the library and the paper, modules only, is acyclic."""
    files = _library_files() + sorted(PAPER.rglob("*.py"))
    graph = _graph(files)
    # a package's __init__ importing its own submodule is not a cycle through that submodule
    state: dict[str, int] = {}
    cycle: list[str] = []

    def visit(node: str, stack: list[str]) -> bool:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if nxt == node or node.startswith(nxt + "."):
                continue  # a module importing its own package
            if state.get(nxt) == 1:
                cycle.extend([*stack[stack.index(nxt) :], nxt] if nxt in stack else [node, nxt])
                return True
            if state.get(nxt) is None and visit(nxt, [*stack, nxt]):
                return True
        state[node] = 2
        return False

    for start in sorted(graph):
        if state.get(start) is None and visit(start, [start]):
            break
    assert cycle == []


@pytest.mark.parametrize(
    "path", _library_files() + sorted(PAPER.rglob("*.py")), ids=lambda p: p.name
)
def test_modules_are_small(path):
    """Every module of the library and the paper stays under 600 lines."""
    assert len(path.read_text(encoding="utf-8").splitlines()) <= 600


def test_public_api_fits_on_a_screen():
    """kalman/__init__.py exports at most about 60 sorted names, all importable."""
    assert len(kalman.__all__) <= 60
    assert list(kalman.__all__) == sorted(kalman.__all__)
    assert all(hasattr(kalman, name) for name in kalman.__all__)


def test_linearize_is_linearise():
    """The American spelling of SymPy mechanics and python-control is the same function."""
    assert kalman.linearize is kalman.linearise


def test_the_paper_is_an_installed_client():
    """The paper registers itself under the kalman.papers entry-point group."""
    from kalman.claims.paper import installed_papers

    papers = installed_papers()
    assert "moreau2021" in papers and papers["moreau2021"].package == "kalman.checks"
