"""An exclusive ``flock`` on a file, taken at once, within a time, or when it comes.

The one locking primitive of the run's caches: the derivation cache
(:mod:`kalman.runtime.derivation_cache`) claims an entry before computing it, and
:mod:`kalman.runtime.compile_lock` holds a function's lock while numba compiles it.  The
system releases a lock whose holder dies.  A lock that cannot be made (no ``fcntl``, a
file that cannot be opened, a file system without locks) is reported as had: to the
callers it is only a chance of doing some work twice, never an error.
"""

from __future__ import annotations

import contextlib
import math
import os
import time
from collections.abc import Iterator
from pathlib import Path

try:  # POSIX; elsewhere nothing is locked
    import fcntl
except ImportError:  # pragma: no cover - not POSIX
    fcntl = None  # type: ignore[assignment]

__all__ = ["file_lock"]


def _take(handle: int, wait: float) -> bool | None:
    """Lock ``handle``: ``True`` when had, ``False`` when another holds it past ``wait``
    seconds, ``None`` when the file system has no locks."""
    blocking = math.isinf(wait)
    deadline = time.monotonic() + (0.0 if blocking else wait)
    delay = 0.005
    while True:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX if blocking else fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if time.monotonic() >= deadline:
                return False
            time.sleep(min(delay, max(deadline - time.monotonic(), 0.0)))
            delay = min(2 * delay, 0.1)
        except OSError:
            return None


@contextlib.contextmanager
def file_lock(path: Path, wait: float = math.inf) -> Iterator[bool]:
    """Hold the exclusive lock of the file ``path``.

    The file is created ``0600`` if absent, and never opened through a link.

    Parameters
    ----------
    path : Path
        The lock file.
    wait : float
        Seconds to wait for another process to release it: ``math.inf`` (the default)
        waits as long as it takes, ``0`` not at all.

    Yields
    ------
    bool
        ``False`` if another process held it for all of ``wait``; ``True`` otherwise
        (held here, or no lock could be made).
    """
    if fcntl is None:
        yield True
        return
    try:
        handle = os.open(path, os.O_CREAT | os.O_RDWR | os.O_NOFOLLOW, 0o600)
    except OSError:
        yield True
        return
    try:
        held = _take(handle, wait)
        try:
            yield held is not False
        finally:
            if held:
                fcntl.flock(handle, fcntl.LOCK_UN)
    finally:
        os.close(handle)
