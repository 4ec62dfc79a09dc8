"""`kalman derive`: the committed derivations are fresh, and a failing run changes nothing."""

from __future__ import annotations

from pathlib import Path

import pytest

import kalman.derive as derive
from kalman.cli import main

COMMITTED = Path(__file__).resolve().parents[1] / "derivations"


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_committed_derivations_match_a_fresh_run(tmp_path):
    """A fresh `kalman derive` reproduces the committed derivations/ byte for byte."""
    assert main(["derive", "--out", str(tmp_path / "d")]) == 0
    assert _snapshot(tmp_path / "d") == _snapshot(COMMITTED)


def test_failing_run_leaves_previous_record_intact(tmp_path, monkeypatch):
    """An error half-way through leaves the previous folder untouched and no staging folder."""
    out = tmp_path / "d"
    out.mkdir()
    (out / "old.txt").write_text("previous")

    def broken(system, label):
        yield from []
        raise derive.KalmanError("boom")

    monkeypatch.setattr(derive, "derive_system", broken)
    with pytest.raises(derive.KalmanError):
        derive.write_derivations(out)
    assert _snapshot(out) == {"old.txt": b"previous"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_unwritable_destination_exits_2(capsys):
    """A destination in a missing folder: one-line error, exit status 2."""
    assert main(["derive", "--out", "no/such/place/derivations"]) == 2
    assert capsys.readouterr().err.count("\n") == 1
