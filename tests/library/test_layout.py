"""The layout: a library that knows no paper, layers that hold, no import cycles, a short API."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import kalman

# the source tree next to these tests (an installed copy nests the paper in kalman/checks)
ROOT = Path(__file__).resolve().parents[2] / "kalman"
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


def test_library_does_not_import_a_client():
    """No module of kalman/ imports a client package (the paper's kalman.checks, or another)."""
    clients = ("kalman.checks", "kalman.textbook")
    offenders = {
        _module_name(p): sorted(m for m in _imports(p) if m.startswith(clients))
        for p in _library_files()
    }
    assert {k: v for k, v in offenders.items() if v} == {}


#: the library's packages, bottom to top; a package imports only from its own layer or below
LAYERS = (
    "errors",
    "latex",
    "systems",
    "runtime",
    "analysis",
    "codegen",
    "simulation",
    "stochastic",
    "mintime",
    "claims",
    "export",
    "cli",
)


def _package(module: str) -> str | None:
    """The top-level package of the library a module belongs to (``kalman.mintime.search`` ->
    ``mintime``), or ``None`` for ``kalman`` itself (the public API, above every layer)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "kalman" else None


def _module_imports(path: Path) -> set[str]:
    """The modules (not names) ``path`` imports from the library."""
    names = {_module_name(p) for p in _library_files()}
    out = set()
    for m in _imports(path):
        while m and m not in names:
            m = m.rpartition(".")[0]
        if m:
            out.add(m)
    return out


def test_every_library_package_has_a_layer():
    """Each folder of kalman/ is one of the layers drawn in docs/architecture.md."""
    packages = {_package(_module_name(p)) for p in _library_files()} - {None, "_generated"}
    assert packages <= set(LAYERS), packages - set(LAYERS)
    drawing = (ROOT.parent / "docs" / "architecture.md").read_text(encoding="utf-8")
    assert all(f"{name}/" in drawing or name == "errors" for name in LAYERS)


def test_no_package_imports_one_above_it():
    """Imports between the library's packages point down the layers, never up."""
    rank = {name: i for i, name in enumerate(LAYERS)}
    upward = sorted(
        f"{_module_name(p)} -> {m}"
        for p in _library_files()
        if (me := _package(_module_name(p))) in rank
        for m in _module_imports(p)
        if (other := _package(m)) in rank and rank[other] > rank[me]
    )
    assert upward == []


def test_no_private_name_crosses_a_module():
    """No module imports another module's ``_private`` name: what a sibling uses is public."""
    crossing = []
    for p in _library_files():
        tree = ast.parse(p.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("kalman"):
                crossing += [
                    f"{_module_name(p)} <- {node.module}.{a.name}"
                    for a in node.names
                    if a.name.startswith("_") and not a.name.startswith("__")
                ]
    assert crossing == []


def test_every_name_has_one_home():
    """Only kalman/__init__.py re-exports: a name in a module's ``__all__`` is defined there."""
    borrowed = []
    for p in _library_files():
        if p == ROOT / "__init__.py":
            continue
        tree = ast.parse(p.read_text(encoding="utf-8"))
        imported = {
            a.asname or a.name
            for node in tree.body
            if isinstance(node, ast.ImportFrom | ast.Import)
            for a in node.names
        }
        for node in tree.body:
            if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
            ):
                borrowed += [
                    f"{_module_name(p)}.{e.value}" for e in node.value.elts if e.value in imported
                ]
    assert borrowed == []


def test_folders_hold_a_concept_each():
    """No folder of the library holds more than about 15 modules."""
    sizes = {}
    for p in _library_files():
        if p.name != "__init__.py":
            sizes[p.parent.relative_to(ROOT.parent).as_posix()] = (
                sizes.get(p.parent.relative_to(ROOT.parent).as_posix(), 0) + 1
            )
    assert {k: v for k, v in sizes.items() if v > 15} == {}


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
    """kalman/__init__.py exports at most about 70 sorted names (60 and the errors), all importable."""
    assert len(kalman.__all__) <= 70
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
