"""Tests of ``kalman show`` (:mod:`kalman.cli.show`) on a user's model file."""

from __future__ import annotations

from kalman.cli.main import main

BROCKETT = """
import sympy as sp
from kalman import ControlSystem
x, y, z, u, v = sp.symbols("x y z u v", real=True)
SYSTEM = ControlSystem.from_equations("brockett", {x: u, y: v, z: x * v - y * u}, controls=(u, v))
"""


def test_show_decides_stlc_where_it_applies(tmp_path, capsys):
    """Brockett's integrator is STLC at the origin; show says so with the proving theorem."""
    model = tmp_path / "brockett.py"
    model.write_text(BROCKETT, encoding="utf-8")
    assert main(["show", "--model", str(model)]) == 0
    out = capsys.readouterr().out.splitlines()
    at = out.index("Small-time local controllability at the origin (an equilibrium of the drift):")
    assert out[at + 1].strip().endswith(": STLC")


def test_show_says_where_stlc_does_not_apply(capsys):
    """The swimmer's parameters have no values, so STLC is not applicable, and show says why."""
    assert main(["show"]) == 0
    out = capsys.readouterr().out.splitlines()
    at = out.index("Small-time local controllability at the origin (an equilibrium of the drift):")
    assert out[at + 1].strip().startswith("not applicable: ")
