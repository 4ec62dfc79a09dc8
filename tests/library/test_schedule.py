"""Tests of the costs that order ``kalman check -j N`` (:mod:`kalman.claims.schedule`)."""

from __future__ import annotations

import json

from kalman.claims.schedule import (
    SHIPPED_COSTS,
    known_costs,
    record_costs,
    shipped_costs,
    submission_order,
)
from kalman.runtime.user_cache import user_cache_folder


def _ship(folder, seconds) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    data = {"generated_by": "a test", "seconds": seconds}
    (folder / SHIPPED_COSTS).write_text(json.dumps(data), encoding="utf-8")


def test_shipped_costs_are_read_from_each_folder(tmp_path):
    _ship(tmp_path / "one", {"a": 3.0, "b": 1.5})
    _ship(tmp_path / "two", {"c": 2, "bad": "slow", "negative": -1})
    (tmp_path / "three").mkdir()
    (tmp_path / "four").mkdir()
    (tmp_path / "four" / SHIPPED_COSTS).write_text("not json", encoding="utf-8")
    folders = [tmp_path / name for name in ("one", "two", "three", "four", "absent")]
    assert shipped_costs(folders) == {"a": 3.0, "b": 1.5, "c": 2.0}


def test_a_recorded_time_replaces_the_shipped_one(tmp_path, monkeypatch):
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path / "cache"))
    _ship(tmp_path / "claims", {"a": 3.0, "b": 1.0, "c": 2.0})
    assert submission_order(["a", "b", "c", "d"], known_costs([tmp_path / "claims"])) == [
        3,
        0,
        2,
        1,
    ]
    record_costs({"b": 9.0})
    costs = known_costs([tmp_path / "claims"])
    assert costs == {"a": 3.0, "b": 9.0, "c": 2.0}
    assert submission_order(["a", "b", "c"], costs) == [1, 0, 2]


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))
    assert user_cache_folder() == tmp_path
    monkeypatch.setenv("KALMAN_CACHE_DIR", "")
    assert user_cache_folder() is None
    monkeypatch.delenv("KALMAN_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert user_cache_folder() == tmp_path / "xdg" / "kalman"
