"""The README's Python examples run as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[2] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_has_python_examples():
    """The README shows at least the API example and the export example."""
    assert len(BLOCKS) >= 2


@pytest.mark.parametrize("block", BLOCKS, ids=[f"block{i}" for i in range(len(BLOCKS))])
def test_readme_example_runs(block):
    """Each ```python block of the README executes without error."""
    for module in re.findall(r"kalman\.to_(casadi|control)", block):
        pytest.importorskip("casadi" if module == "casadi" else "control")
    exec(compile(block, "README.md", "exec"), {})
