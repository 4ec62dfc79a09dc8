"""``kalman derive``'s output folder: a user's folder is kept, killed runs are cleaned, no gap."""

from __future__ import annotations

import json
import os
import stat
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


def test_a_users_folder_is_refused_even_when_forced(tmp_path):
    """A non-empty folder without kalman's manifest is left alone, with or without --force."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work", encoding="utf-8")
    for force in (False, True):
        with pytest.raises(KalmanError, match=r"did not write \(thesis.tex; it has no kalman"):
            write_derivations(out, OSCILLATOR, force=force)
        assert (out / "thesis.tex").read_text(encoding="utf-8") == "years of work"
        assert _hidden(tmp_path) == []


def test_an_index_json_does_not_make_a_folder_ours(tmp_path):
    """A folder that merely holds an index.json (and a user's site) is not kalman's."""
    out = tmp_path / "site"
    (out / "img").mkdir(parents=True)
    (out / "index.json").write_text("{}", encoding="utf-8")
    (out / "about.html").write_text("<p>mine</p>", encoding="utf-8")
    (out / "img" / "logo.svg").write_text("<svg/>", encoding="utf-8")
    with pytest.raises(KalmanError, match="about.html, index.json, img/logo.svg"):
        write_derivations(out, OSCILLATOR, force=True)
    assert sorted(p.name for p in out.rglob("*")) == ["about.html", "img", "index.json", "logo.svg"]


def test_a_forged_or_stale_manifest_protects_nothing_it_does_not_hash(tmp_path):
    """A manifest naming a file with another hash, or not naming it, does not let it go."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(KalmanError, match="notes.txt; its manifest does not name them"):
        write_derivations(out, OSCILLATOR, force=True)
    manifest = json.loads((out / folders.MANIFEST).read_text(encoding="utf-8"))
    manifest["files"]["notes.txt"] = "0" * 64
    (out / folders.MANIFEST).write_text(json.dumps(manifest), encoding="utf-8")
    with pytest.raises(KalmanError, match="changed since"):
        write_derivations(out, OSCILLATOR)
    assert (out / "notes.txt").read_text(encoding="utf-8") == "mine"


def test_an_edited_output_needs_force(tmp_path):
    """A file kalman wrote and someone edited is replaced only with force."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    (out / "osc-A.tex").write_text("edited", encoding="utf-8")
    with pytest.raises(KalmanError, match=r"changed since \(osc-A.tex\); give --force"):
        write_derivations(out, OSCILLATOR)
    write_derivations(out, OSCILLATOR, force=True)
    assert (out / "osc-A.tex").read_text(encoding="utf-8") != "edited"
    assert folders.ownership(out).ours


def test_the_manifest_names_every_file_with_its_hash(tmp_path):
    """After a run the folder is provably kalman's: every file named, every hash right."""
    out = tmp_path / "d"
    write_derivations(out, OSCILLATOR)
    manifest = json.loads((out / folders.MANIFEST).read_text(encoding="utf-8"))
    names = sorted(p.name for p in out.iterdir() if p.name != folders.MANIFEST)
    assert sorted(manifest["files"]) == names
    assert all(folders.file_digest(out / n) == manifest["files"][n] for n in names)


def test_the_folder_keeps_its_mode_and_a_new_one_follows_the_umask(tmp_path):
    """A replaced folder keeps 751; a new one gets 777 & ~umask (not mkdtemp's 700)."""
    out = tmp_path / "d"
    old = os.umask(0o022)
    try:
        write_derivations(out, OSCILLATOR)
        assert stat.S_IMODE(out.stat().st_mode) == 0o755
        assert stat.S_IMODE((out / "index.json").stat().st_mode) == 0o644
        out.chmod(0o751)
        write_derivations(out, OSCILLATOR)
        assert stat.S_IMODE(out.stat().st_mode) == 0o751
    finally:
        os.umask(old)


def test_the_working_folder_is_updated_in_place(tmp_path, monkeypatch):
    """``--out .`` never swaps out the current folder: the files are replaced where they are."""
    out = tmp_path / "here"
    out.mkdir()
    monkeypatch.chdir(out)
    write_derivations(".", OSCILLATOR)
    inode = out.stat().st_ino
    write_derivations(".", OSCILLATOR)
    assert out.stat().st_ino == inode and os.getcwd() == str(out)
    assert (out / "index.json").is_file() and folders.ownership(out).ours
    assert _hidden(tmp_path) == []


def test_figures_and_sweeps_never_replace_a_users_file(tmp_path):
    """claim_files refuses a name held by a file kalman did not write; record_files adds ours."""
    (tmp_path / "mine.png").write_bytes(b"mine")
    with pytest.raises(KalmanError, match="already holds mine.png"):
        folders.claim_files(tmp_path, ["mine.png", "new.png"])
    (tmp_path / "new.png").write_bytes(b"ours")
    folders.record_files(tmp_path, ["new.png"])
    folders.claim_files(tmp_path, ["new.png"])  # ours now: may be replaced
    (tmp_path / "new.png").write_bytes(b"edited")
    with pytest.raises(KalmanError, match="already holds new.png"):
        folders.claim_files(tmp_path, ["new.png"])


def test_an_earlier_output_is_replaced_and_nothing_hidden_remains(tmp_path):
    """A folder kalman wrote is rewritten from scratch (records it no longer makes go), with
    no staging or backup left."""
    out = tmp_path / "d"
    two = {**OSCILLATOR, "other": OSCILLATOR["osc"]}
    write_derivations(out, two)
    assert (out / "other-field.json").is_file()
    write_derivations(out, OSCILLATOR)
    assert not (out / "other-field.json").exists() and (out / "osc-field.json").is_file()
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
