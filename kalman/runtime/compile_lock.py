"""One process at a time compiles a given numba function; the others load what it cached.

numba keeps what it compiles in a cache on disk, and a process that finds a function there
loads it in milliseconds instead of compiling it for seconds.  Two processes that miss the
cache at the same moment both compile: the two workers of ``kalman check -j 2`` on a fresh
install, or the worker processes of the test suite, start the same solvers together.
:func:`compile_lock` makes the second one wait for the first, then load its entry.

The locks are :func:`kalman.runtime.file_lock.file_lock` locks on files in a folder of
the system's temporary directory (``kalman-compile-locks-<uid>``, used only if it is this
user's and writable by no one else), released by the system if their holder dies.  A lock
that cannot be made or is not had within :data:`WAIT_SECONDS` is only a chance of compiling
twice, never an error: the wait is a safety net, and the compiled code is the same either
way.  Without ``fcntl`` (Windows) nothing is locked.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from kalman.runtime.file_lock import file_lock

__all__ = ["WAIT_SECONDS", "compile_lock", "dispatcher_lock", "function_key", "locked_first_call"]

#: the longest a process waits for another's compile before compiling itself
WAIT_SECONDS = 120.0


def _lock_folder() -> Path | None:
    """The folder of the locks, made if absent; ``None`` unless it is this user's own.

    In a temporary directory other users share, a folder of that name made by someone else
    (or a link to one) could hold locks for ever or point the lock files elsewhere, so
    only a real folder owned by this user and writable by no one else is used.
    """
    uid = os.getuid()
    folder = Path(tempfile.gettempdir()) / f"kalman-compile-locks-{uid}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        info = os.lstat(folder)
    except OSError:
        return None
    own = stat.S_ISDIR(info.st_mode) and info.st_uid == uid
    return folder if own and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH) else None


@contextlib.contextmanager
def compile_lock(key: str) -> Iterator[None]:
    """Hold the machine-wide lock of ``key`` (a function's identity) while it compiles.

    Parameters
    ----------
    key : str
        What is compiled: the same text in every process that compiles the same function
        (its module file and name, or the digest of a generated kernel's text).
    """
    folder = _lock_folder()
    if folder is None:  # no folder of this user's own for the locks: perhaps two compiles
        yield
        return
    name = hashlib.sha256(key.encode("utf-8")).hexdigest()[:32] + ".lock"
    with file_lock(folder / name, WAIT_SECONDS):  # not had in time: compile all the same
        yield


def function_key(function: Callable[..., Any]) -> str:
    """``module file:qualified name`` of a Python function, the key of its compile lock."""
    code = getattr(function, "__code__", None)
    where = code.co_filename if code is not None else getattr(function, "__module__", "")
    return f"{where}:{getattr(function, '__qualname__', repr(function))}"


def _caches_on_disk(dispatcher: Any) -> bool:
    """Whether numba keeps what ``dispatcher`` compiles on disk (``cache=True`` and a location)."""
    cache = getattr(dispatcher, "_cache", None)
    return cache is not None and type(cache).__name__ != "NullCache"


def dispatcher_lock(dispatcher: Any) -> contextlib.AbstractContextManager[None]:
    """:func:`compile_lock` of a numba dispatcher's function, or no lock if it is not cached
    on disk (then a process waiting for another's compile would only have to compile again)."""
    if not _caches_on_disk(dispatcher):
        return contextlib.nullcontext()
    return compile_lock(function_key(dispatcher.py_func))


class _LockedFirstCall:
    """A numba dispatcher compiled, at its first call, for that call's types under its lock."""

    __slots__ = ("_dispatcher", "_compiled")

    def __init__(self, dispatcher: Any) -> None:
        self._dispatcher = dispatcher
        self._compiled = False

    def __call__(self, *args: Any) -> Any:
        if not self._compiled:
            from numba import typeof

            signature = tuple(typeof(a) for a in args)
            with dispatcher_lock(self._dispatcher):
                self._dispatcher.compile(signature)  # or load what another process cached
            self._compiled = True
        return self._dispatcher(*args)


def locked_first_call(dispatcher: Any) -> Callable[..., Any]:
    """``dispatcher`` (a lazily compiling ``numba.njit`` function), compiled under its lock.

    numba compiles such a function at its first call, for the types of that call's
    arguments.  Here the first call compiles it for those types first, holding
    :func:`dispatcher_lock` (only the compile, not the call), so a process that asks at the
    same time as another waits, then loads the other's cache entry.  Every call, the first
    included, then goes to the dispatcher as before.
    """
    return _LockedFirstCall(dispatcher)
