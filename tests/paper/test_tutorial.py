"""docs/tutorial.md runs as a notebook: each Python cell in order, in an empty folder, prints
exactly the output shown under it."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

TUTORIAL = Path(__file__).resolve().parents[2] / "docs" / "tutorial.md"
CELLS = re.findall(
    r"```python\n(.*?)```\n+(?:```text\n(.*?)```)?", TUTORIAL.read_text("utf-8"), re.S
)


def test_tutorial_has_the_steps():
    """The tutorial covers the model file, derivation, a check, minimum time, export, LaTeX."""
    text = TUTORIAL.read_text(encoding="utf-8")
    for step in ("load_model_file", "derive_system", "compare_identity", "solve_min_time",
                 "to_control", "build_document"):  # fmt: skip
        assert step in text
    assert len(CELLS) >= 6 and all(shown for _, shown in CELLS)


@pytest.mark.slow
def test_tutorial_runs_and_prints_what_it_shows(tmp_path, monkeypatch):
    """Every cell runs, in one namespace, and prints the text block that follows it."""
    pytest.importorskip("control")
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    for k, (code, shown) in enumerate(CELLS, start=1):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, f"tutorial cell {k}", "exec"), namespace)
        assert out.getvalue() == shown, f"cell {k}"
