"""One compile of a numba function at a time (:mod:`kalman.runtime.compile_lock`).

``flock`` locks belong to an open file, so two threads that each open the lock are two
holders, as two processes are.
"""

from __future__ import annotations

import os
import stat
import threading
import uuid

import numba
import pytest

from kalman.runtime import compile_lock as locks


def _holder(key: str, inside: threading.Event, release: threading.Event) -> threading.Thread:
    def hold() -> None:
        with locks.compile_lock(key):
            inside.set()
            release.wait(30)

    thread = threading.Thread(target=hold, daemon=True)
    thread.start()
    return thread


def test_a_second_compile_waits_for_the_first():
    """While one holder compiles, another asking for the same key waits; then it goes on."""
    key = f"test-{uuid.uuid4()}"
    first_in, release = threading.Event(), threading.Event()
    first = _holder(key, first_in, release)
    assert first_in.wait(30)
    second_in, never = threading.Event(), threading.Event()
    second = _holder(key, second_in, never)
    assert not second_in.wait(0.3)  # still held by the first
    other_in = threading.Event()
    other = _holder(f"{key}-other", other_in, never)  # another function: not held up
    assert other_in.wait(30)
    release.set()
    assert second_in.wait(30)
    never.set()
    for thread in (first, second, other):
        thread.join(30)


def test_a_lock_not_had_in_time_is_a_chance_of_compiling_twice(monkeypatch):
    """Past the wait, the second holder compiles anyway: never a hang."""
    monkeypatch.setattr(locks, "WAIT_SECONDS", 0.0)
    key = f"test-{uuid.uuid4()}"
    first_in, release = threading.Event(), threading.Event()
    first = _holder(key, first_in, release)
    assert first_in.wait(30)
    with locks.compile_lock(key):
        pass  # reached although the first still holds it
    release.set()
    first.join(30)


def _square(x):
    return x * x


def test_the_first_call_holds_the_lock_of_a_cached_function(monkeypatch):
    """A function numba caches on disk compiles at its first call under its lock, once."""
    keys = []
    real = locks.compile_lock

    def recorded(key):
        keys.append(key)
        return real(key)

    monkeypatch.setattr(locks, "compile_lock", recorded)
    cached = numba.njit(cache=True)(_square)
    square = locks.locked_first_call(cached)
    assert square(3.0) == 9.0 and square(4.0) == 16.0
    assert keys == [locks.function_key(_square)]
    assert keys[0].endswith("test_compile_lock.py:_square")


def test_a_function_numba_does_not_cache_is_not_locked(monkeypatch):
    """Waiting for another process's compile of an uncached function would only delay its own."""
    monkeypatch.setattr(locks, "compile_lock", lambda key: pytest.fail("locked"))
    square = locks.locked_first_call(numba.njit(_square))
    assert square(3.0) == 9.0


@pytest.mark.parametrize("made_by", ["a link", "a shared folder"])
def test_a_lock_folder_that_is_not_the_users_own_is_not_used(made_by, tmp_path, monkeypatch):
    """A link, or a folder others may write to, in its place: nothing is locked or written."""
    monkeypatch.setattr(locks.tempfile, "gettempdir", lambda: str(tmp_path))
    folder = tmp_path / f"kalman-compile-locks-{os.getuid()}"
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    if made_by == "a link":
        folder.symlink_to(elsewhere, target_is_directory=True)
    else:
        folder.mkdir()
        folder.chmod(0o777)
    with locks.compile_lock("anything"):
        pass
    assert list(elsewhere.iterdir()) == []
    assert made_by == "a link" or list(folder.iterdir()) == []


def test_the_users_own_folder_holds_the_lock_files(tmp_path, monkeypatch):
    """Made fresh, the folder is private (0700) and holds one lock file per key."""
    monkeypatch.setattr(locks.tempfile, "gettempdir", lambda: str(tmp_path))
    with locks.compile_lock("one"), locks.compile_lock("two"):
        pass
    folder = tmp_path / f"kalman-compile-locks-{os.getuid()}"
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    assert len(list(folder.glob("*.lock"))) == 2


def test_file_lock_waits_as_long_as_asked_and_no_longer(tmp_path):
    """Held by another holder: ``wait=0`` is refused at once, a short wait times out, and
    once the other lets go the lock is had; a link in the lock's place is not followed."""
    import math
    import time

    from kalman.runtime.file_lock import file_lock

    path = tmp_path / "entry.lock"
    inside, release = threading.Event(), threading.Event()

    def hold() -> None:
        with file_lock(path) as mine:
            assert mine
            inside.set()
            release.wait(30)

    holder = threading.Thread(target=hold, daemon=True)
    holder.start()
    assert inside.wait(30)
    with file_lock(path, 0.0) as mine:
        assert mine is False
    start = time.monotonic()
    with file_lock(path, 0.3) as mine:
        assert mine is False
    assert 0.25 < time.monotonic() - start < 5
    release.set()
    holder.join(30)
    with file_lock(path, math.inf) as mine:
        assert mine is True
    (tmp_path / "link.lock").symlink_to(tmp_path / "elsewhere")
    with file_lock(tmp_path / "link.lock", 0.0) as mine:  # not opened: nothing locked
        assert mine is True
    assert not (tmp_path / "elsewhere").exists()
