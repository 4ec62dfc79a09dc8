"""The command line tunes the garbage collector for symbolic work; importing the library does not."""

from __future__ import annotations

import gc
import subprocess
import sys

from kalman.cli.main import main
from kalman.runtime.collector import SYMBOLIC_THRESHOLDS, tune_for_symbolic_work


def test_a_command_runs_with_the_symbolic_thresholds(monkeypatch, capsys):
    """``kalman`` raises the collector's thresholds to SYMBOLIC_THRESHOLDS, never lowering one."""
    before = gc.get_threshold()
    try:
        gc.set_threshold(700, 10, 10)
        assert main(["check", "--list"]) == 0
        assert gc.get_threshold() == SYMBOLIC_THRESHOLDS
        gc.set_threshold(10**6, 5, 50)
        tune_for_symbolic_work()
        assert gc.get_threshold() == (10**6, 10, 50)
    finally:
        gc.set_threshold(*before)
    capsys.readouterr()


def test_importing_kalman_leaves_the_collector_alone():
    """A program that imports kalman keeps CPython's default thresholds."""
    code = "import gc, kalman; print(gc.get_threshold())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "(700, 10, 10)"
