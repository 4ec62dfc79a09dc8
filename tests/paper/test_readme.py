"""The README's Python examples run as written."""

from __future__ import annotations

import json
import re
import shlex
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


def _commands() -> list[str]:
    """The README's command lines ``kalman ...``, each without its comment."""
    blocks = re.findall(r"```sh\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    lines = [line for block in blocks for line in block.splitlines()]
    return [
        shlex.join(shlex.split(line, comments=True)) for line in lines if line.startswith("kalman ")
    ]


# The README's commands that take seconds, and what each exits with; the others (every claim,
# derive, figures, latex, show) take minutes and are run by their own tests.
CHEAP = {
    "kalman check --list": 0,
    "kalman check kalman-det-partial": 0,
    "kalman check kalman-det-zero-at-rest --printed '\\Delta = 0'": 0,
    "kalman check kalman-det-partial --printed '\\frac{1}{2} (\\bar{y}_0 + t \\sin \\bar{\\theta}_0)"
    " \\cos \\bar{\\theta}_0'": 0,
    "kalman sweep --list": 0,
}


@pytest.mark.parametrize("command", sorted(CHEAP))
def test_readme_command_runs_as_written(command, capsys, monkeypatch):
    """Each cheap command of the README runs as written and exits as it says; where the README
    shows the output (the --printed example), the command prints exactly that."""
    from kalman.cli.main import main

    assert command in _commands()
    monkeypatch.setenv("COLUMNS", "80")
    assert main(shlex.split(command)[1:]) == CHEAP[command]
    out = capsys.readouterr().out
    text = README.read_text(encoding="utf-8")
    shown = re.search(rf"```sh\n{re.escape(command)}\n```\n+```text\n(.*?)```", text, re.S)
    if shown:
        assert out == shown.group(1)
    assert out


def test_readme_problem_file_runs_as_written(tmp_path, capsys, monkeypatch):
    """The README's model with a parameter and its problem file solve as written (kalman mintime
    problem.toml --json answer.json, in the folder that holds them)."""
    from kalman.cli.main import main

    (tmp_path / "my_swimmer.py").write_text(_block("python", "my_swimmer"), encoding="utf-8")
    problem = tmp_path / "problem.toml"
    problem.write_text(_block("toml", "my_swimmer.py"), encoding="utf-8")
    assert "parameters = {" in problem.read_text(encoding="utf-8")
    command = "kalman mintime problem.toml --json answer.json"
    assert command in _commands()
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(command)[1:]) == 0
    assert json.loads((tmp_path / "answer.json").read_text(encoding="utf-8"))
    out = capsys.readouterr().out
    assert out.startswith("problem.toml: system my_swimmer (file my_swimmer.py)")
    assert "T = 2.0106804" in out
    assert "all 14 necessary conditions and 3 existence checks hold" in out


def test_readme_explains_every_verdict():
    """The verdict table names each verdict of kalman.Verdict once."""
    import kalman

    table = re.findall(r"^\| `([a-z-]+)` \|", README.read_text(encoding="utf-8"), flags=re.M)
    verdicts = [t for t in table if t in {v.value for v in kalman.Verdict}]
    assert sorted(verdicts) == sorted(v.value for v in kalman.Verdict)
