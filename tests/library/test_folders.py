"""``kalman derive``'s output folder: a user's folder is kept, killed runs are cleaned, no gap."""

from __future__ import annotations

import subprocess
import sys

import pytest
import sympy as sp

import kalman.export.derive as derive
from kalman.errors import KalmanError
from kalman.export import folders
from kalman.export.derive import write_derivations
from kalman.systems.system import ControlSystem

q, v, a = sp.symbols("q v a", real=True)
OSCILLATOR = {"osc": ControlSystem.from_equations("osc", {q: v, v: -q + a}, controls=(a,))}


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def _hidden(root):
    return sorted(p.name for p in root.iterdir() if p.name.startswith("."))


def test_a_users_folder_is_refused_unless_forced(tmp_path):
    """A non-empty folder without index.json is left alone; --force replaces it."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work", encoding="utf-8")
    with pytest.raises(KalmanError, match="give --force"):
        write_derivations(out, OSCILLATOR)
    assert (out / "thesis.tex").read_text(encoding="utf-8") == "years of work"
    assert _hidden(tmp_path) == []
    write_derivations(out, OSCILLATOR, force=True)
    assert (out / "index.json").is_file() and not (out / "thesis.tex").exists()


def test_an_earlier_output_is_replaced_and_nothing_hidden_remains(tmp_path):
    """A folder with index.json is rewritten from scratch, with no staging or backup left."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    (out / "stale.json").write_text("{}", encoding="utf-8")
    write_derivations(out, OSCILLATOR)
    assert not (out / "stale.json").exists() and (out / "osc-field.json").is_file()
    assert _hidden(tmp_path) == []


def test_the_fallback_swap_also_leaves_nothing_behind(tmp_path, monkeypatch):
    """Without renameat2 the two-rename swap gives the same folder and no backup."""
    monkeypatch.setattr(folders, "_exchange", lambda a, b: False)
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    write_derivations(out, OSCILLATOR)
    assert (out / "index.json").is_file() and _hidden(tmp_path) == []


def test_the_exchange_swaps_two_folders_in_one_call(tmp_path):
    """On Linux renameat2(RENAME_EXCHANGE) swaps two folders (skipped where unavailable)."""
    first, second = tmp_path / "a", tmp_path / "b"
    first.mkdir()
    second.mkdir()
    (first / "one").touch()
    (second / "two").touch()
    if not folders._exchange(first, second):
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available here")
    assert (first / "two").exists() and (second / "one").exists()


def test_stale_staging_of_a_killed_run_is_removed(tmp_path):
    """Staging and backup folders of a dead process go; those of a live process stay."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    dead = _dead_pid()
    (tmp_path / f".d.staging-{dead}-abc").mkdir()
    (tmp_path / f".d.old-{dead}-abc").mkdir()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / f".d.staging-{live.pid}-xyz").mkdir()
        write_derivations(out, OSCILLATOR)
        assert _hidden(tmp_path) == [f".d.staging-{live.pid}-xyz"]
    finally:
        live.kill()
        live.wait()


def test_a_run_killed_between_the_renames_is_repaired(tmp_path):
    """If only the backup of a dead run exists, the next run restores it before its own work."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    backup = tmp_path / f".d.old-{_dead_pid()}-abc"
    out.rename(backup)
    folders.clean_stale(out)
    assert (out / "index.json").is_file() and not backup.exists()


def test_a_failed_run_keeps_the_previous_folder(tmp_path, monkeypatch):
    """An error (or Ctrl-C) during the derivation leaves the old folder and no staging."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    before = sorted(p.name for p in out.iterdir())

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
        yield

    monkeypatch.setattr(derive, "derive_all", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_derivations(out, OSCILLATOR)
    assert sorted(p.name for p in out.iterdir()) == before and _hidden(tmp_path) == []


def test_a_symlinked_output_folder_keeps_its_link(tmp_path):
    """``--out`` naming a symbolic link to a folder rewrites the folder and keeps the link."""
    real = tmp_path / "real"
    write_derivations(real, OSCILLATOR)
    link = tmp_path / "link"
    link.symlink_to("real")
    write_derivations(link, OSCILLATOR)
    assert link.is_symlink() and (real / "index.json").is_file()
