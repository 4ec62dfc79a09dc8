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


def _block(language: str, containing: str) -> str:
    blocks = re.findall(rf"```{language}\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    (found,) = [b for b in blocks if containing in b]
    return found


def test_readme_problem_file_runs_as_written(tmp_path, capsys):
    """The README's model with a parameter and its problem file solve as written (kalman mintime)."""
    from kalman.cli.main import main

    (tmp_path / "my_swimmer.py").write_text(_block("python", "my_swimmer"), encoding="utf-8")
    problem = tmp_path / "problem.toml"
    problem.write_text(_block("toml", "my_swimmer.py"), encoding="utf-8")
    assert "parameters = {" in problem.read_text(encoding="utf-8")
    assert main(["mintime", str(problem)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("problem.toml: system my_swimmer (file my_swimmer.py)")
    assert "T = 2.0106804" in out and "all 14 necessary conditions hold" in out


def test_readme_explains_every_verdict():
    """The verdict table names each verdict of kalman.Verdict once."""
    import kalman

    table = re.findall(r"^\| `([a-z-]+)` \|", README.read_text(encoding="utf-8"), flags=re.M)
    verdicts = [t for t in table if t in {v.value for v in kalman.Verdict}]
    assert sorted(verdicts) == sorted(v.value for v in kalman.Verdict)
