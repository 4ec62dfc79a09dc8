"""No library module cites a paper's TeX labels: equations by what they are, references by author and year.

A label such as ``eq:ocp`` or ``bangarc`` means something only next to the
LaTeX source of one paper; the library (``kalman/``, generated module included)
knows no paper.  The labels of the paper the client package checks are listed
here, so the test needs no paper: none may appear anywhere in a module, and no
docstring or comment may cite a label of the usual forms (``eq:...``,
``fig:...``, ``sec:...``, ``app:...``, ...) or ``\\ref``/``\\eqref``.  Labels the
export writes into its own LaTeX output (``eq:claim:...``, ``sec:errata``) are
code, not citations, and are not the paper's.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

# the source tree next to these tests (an installed copy nests the paper in kalman/checks)
ROOT = Path(__file__).resolve().parents[2] / "kalman"

#: every \label of the paper (Moreau, Ishimoto, Gaffney & Walker 2021)
PAPER_LABELS = (
    "app:controllability", "app:derivation", "app:leish", "app:non-monotonicity",
    "app:orientation", "bangarc", "eq:flow", "eq:hamiltonian", "eq:motion-lin", "eq:motion",
    "eq:noisy_flow", "eq:ocp", "eq:sde", "eq:sigma_e", "fig:amplification", "fig:care_needed",
    "fig:controllability", "fig:leish", "fig:non-monotonicity", "fig:orientation", "fig:setup",
    "sec:controllability", "sec:methods", "sec:results:non-monotonic", "sec:results",
)  # fmt: skip

#: a paper label anywhere (not inside a longer name)
PAPER_LABEL = re.compile(
    r"(?<![\w:-])(?:" + "|".join(re.escape(label) for label in PAPER_LABELS) + r")(?![\w-])"
)
#: a TeX label of the usual forms, or a reference to one
ANY_LABEL = re.compile(
    r"(?<![\w:/.-])(?:eq|eqn|fig|sec|subsec|app|tab|thm|lem):[A-Za-z][\w:-]*"
    r"|\\(?:eq)?ref\{"
)


def _library_files() -> list[Path]:
    return sorted(p for p in ROOT.rglob("*.py") if "checks" not in p.relative_to(ROOT).parts)


def _docstrings_and_comments(text: str) -> list[tuple[int, str]]:
    """``(line, text)`` of every docstring (module, class, function) and comment of a module."""
    out = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            if node.body and isinstance(node.body[0], ast.Expr):
                value = node.body[0].value
                if isinstance(value, ast.Constant) and isinstance(value.value, str):
                    out.append((value.lineno, value.value))
    for token in tokenize.generate_tokens(io.StringIO(text).readline):
        if token.type == tokenize.COMMENT:
            out.append((token.start[0], token.string))
    return out


def citations(text: str) -> list[str]:
    """``"line: label"`` of the paper's labels anywhere in ``text`` and of any label its docstrings or comments cite."""
    found = {(text.count("\n", 0, m.start()) + 1, m.group()) for m in PAPER_LABEL.finditer(text)}
    for line, doc in _docstrings_and_comments(text):
        found |= {
            (line + doc.count("\n", 0, m.start()), m.group()) for m in ANY_LABEL.finditer(doc)
        }
    return [f"{line}: {label}" for line, label in sorted(found)]


@pytest.mark.parametrize("path", _library_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_library_module_cites_a_tex_label(path: Path) -> None:
    """Docstrings and comments cite equations by what they are, references by author and year."""
    assert citations(path.read_text(encoding="utf-8")) == []


def test_the_detector_finds_labels() -> None:
    """A docstring, a comment or code with a label is caught; author-year citations and code labels are not."""
    cited = '"""The problem ``eq:ocp``."""\nx = 1  # see fig:setup\n'
    assert len(citations(cited)) == 2
    assert citations('"""Arcs (``bangarc``)."""\n')
    assert citations('label = "sec:methods"\n')
    assert citations('def f():\n    """As in Section \\ref{sec:x}."""\n')
    assert citations('"""A Jeffery orbit (Jeffery 1922); ``dz/dt = A z + B u``."""\n') == []
    assert citations('label = f"eq:claim:{name}"\nout = "\\\\label{sec:errata}"\n') == []
