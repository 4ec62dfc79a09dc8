"""Replacing an output folder without losing a user's files or the previous output.

``kalman derive`` builds its folder in a hidden staging sibling and swaps it in
at the end.  Three things can go wrong with a naive swap, and this module
handles each:

* the destination may be a user's own folder: a non-empty folder without the
  marker file an earlier run leaves (``index.json``) is refused unless forced
  (:func:`check_out_folder`);
* a run killed half-way leaves its staging (or backup) sibling behind: each is
  named with the process id of its run, and one whose process is gone is
  removed by the next run, or restored when it is the only copy of the output
  (:func:`clean_stale`);
* between moving the old folder away and the new one in, the output is
  missing: on Linux the two are exchanged in one ``renameat2(RENAME_EXCHANGE)``
  call, so there is no such moment.  Where that call is unavailable (another
  system, a file system without it) the two renames leave a window of two
  system calls during which the folder is absent; a run killed inside it
  leaves the old folder as a backup sibling, which the next run restores
  (:func:`swap_in`).
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import shutil
import tempfile
from pathlib import Path

from kalman.errors import KalmanError

__all__ = ["check_out_folder", "clean_stale", "staging_folder", "swap_in"]

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def check_out_folder(out: str | Path, *, marker: str = "index.json", force: bool = False) -> None:
    """Refuse to replace ``out`` when it is a non-empty folder without ``marker``.

    Raises
    ------
    KalmanError
        If ``out`` is a file, or a non-empty folder that an earlier run did not
        write (no ``marker`` in it) and ``force`` is false.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise KalmanError(f"out: {out} exists and is not a folder")
    if force or not out.is_dir() or (out / marker).is_file():
        return
    if any(out.iterdir()):
        raise KalmanError(
            f"out: {out} is a non-empty folder that kalman did not write (it has no {marker}); "
            "choose another folder or give --force to replace its contents"
        )


def _sibling_re(out: Path) -> re.Pattern[str]:
    return re.compile(rf"\.{re.escape(out.name)}\.(staging|old)-(\d+)-.+")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


def clean_stale(out: str | Path) -> None:
    """Remove the staging and backup siblings of ``out`` left by runs that were killed.

    A backup of a dead run is restored as ``out`` when ``out`` is missing (the
    run died between its two renames); otherwise it is removed with the rest.
    """
    out = Path(out)
    pattern = _sibling_re(out)
    stale = []
    for sibling in sorted(out.parent.iterdir()):
        match = pattern.fullmatch(sibling.name)
        if match and sibling.is_dir() and not _alive(int(match.group(2))):
            stale.append((match.group(1), sibling))
    for kind, sibling in stale:
        if kind == "old" and not out.exists():
            sibling.rename(out)
        else:
            shutil.rmtree(sibling, ignore_errors=True)


def staging_folder(out: str | Path) -> Path:
    """A new empty hidden sibling of ``out``, named with this process id."""
    out = Path(out)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-{os.getpid()}-", dir=out.parent))


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one system call; ``False`` where the call is unavailable."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    result = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def swap_in(staging: str | Path, out: str | Path) -> None:
    """Make the finished ``staging`` folder ``out``, then remove the previous ``out``."""
    staging, out = Path(staging), Path(out)
    if not out.exists():
        staging.rename(out)
        return
    if _exchange(staging, out):
        shutil.rmtree(staging, ignore_errors=True)  # it now holds the previous output
        return
    backup = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.parent))
    backup.rmdir()
    out.rename(backup)
    try:
        staging.rename(out)
    except BaseException:
        backup.rename(out)  # put the previous output back
        raise
    shutil.rmtree(backup, ignore_errors=True)
