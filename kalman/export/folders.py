"""Output folders: which files are kalman's, and replacing them without touching anyone else's.

The ownership rule
------------------
A file in an output folder is *kalman's* only if the folder's manifest
(:data:`MANIFEST`, written by kalman beside its files) names it with the
SHA-256 of its bytes and the file still has those bytes.  A folder is
kalman's when its manifest names every file in it.  Nothing else is taken on
trust: a folder that merely looks like an output (it holds an ``index.json``)
is not kalman's.

* ``kalman derive`` replaces a whole folder: one that is kalman's (or is
  empty, or missing) is replaced; any other is refused
  (:func:`check_out_folder`).  ``--force`` also replaces files kalman wrote
  that were edited since, but even then a file the manifest does not name is
  never deleted: such files are listed and the run refuses.
* ``kalman figures`` and ``kalman sweep`` add files to a folder: a file of
  the same name that is not kalman's is never replaced (:func:`claim_files`),
  and the manifest is updated with what was written (:func:`record_files`).
* A replaced folder keeps its permission bits; a new one gets the umask's.
* A run never swaps out its own working folder: when the folder holds the
  current directory (``kalman derive --out .``) its files are replaced one by
  one, in place (:func:`replace_in_place`).

Swapping a folder
-----------------
``kalman derive`` builds its folder in a hidden staging sibling and swaps it in
at the end:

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
  (:func:`swap_in`).  The previous folder's files are then removed one by
  one, only those its manifest names; a file that appeared in it during the
  run is kept, in a visible ``NAME.kept-PID`` folder, and the run says so.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import os
import re
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

from kalman.errors import InputError, KalmanError
from kalman.runtime.files import file_mode, read_text_file, replace_file

__all__ = [
    "MANIFEST",
    "Ownership",
    "check_out_folder",
    "claim_files",
    "clean_stale",
    "file_digest",
    "holds_working_folder",
    "install_folder",
    "ownership",
    "record_files",
    "replace_in_place",
    "staging_folder",
    "swap_in",
    "write_manifest",
]

#: the marker kalman writes into every output folder: the names and hashes of its files
MANIFEST = ".kalman-manifest.json"
#: what the manifest says it is (a file of that name without it is not a manifest)
_KIND = "kalman output manifest"

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def file_digest(path: str | Path) -> str:
    """The SHA-256 of a file's bytes, in hexadecimal."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _read_manifest(folder: Path) -> dict[str, str] | None:
    """The files a folder's manifest names, with their hashes (``None``: no valid manifest)."""
    path = folder / MANIFEST
    if path.is_symlink() or not path.is_file():
        return None
    try:
        data = json.loads(read_text_file(path, "manifest", max_bytes=16 * 2**20))
    except (InputError, ValueError, RecursionError):
        return None
    files = data.get("files") if isinstance(data, dict) and data.get("kind") == _KIND else None
    if not isinstance(files, dict):
        return None
    return {k: v for k, v in files.items() if isinstance(k, str) and isinstance(v, str)}


def write_manifest(folder: str | Path, files: Mapping[str, str]) -> None:
    """Write the manifest of ``folder`` naming ``files`` (name -> SHA-256), sorted."""
    text = json.dumps({"kind": _KIND, "files": dict(sorted(files.items()))}, indent=1) + "\n"
    replace_file(Path(folder) / MANIFEST, text.encode("utf-8"))


@dataclass(frozen=True)
class Ownership:
    """Which files of a folder are kalman's (see the module docstring).

    Attributes
    ----------
    manifest : bool
        Whether the folder holds a valid manifest.
    owned : tuple of str
        Files (relative paths) the manifest names with their current hashes.
    changed : tuple of str
        Files the manifest names whose bytes changed since kalman wrote them.
    foreign : tuple of str
        Everything else: files, links, FIFOs and folders kalman did not write.
    """

    manifest: bool
    owned: tuple[str, ...]
    changed: tuple[str, ...]
    foreign: tuple[str, ...]

    @property
    def ours(self) -> bool:
        """Whether every file of the folder is kalman's, unchanged."""
        return not self.changed and not self.foreign


def ownership(folder: str | Path) -> Ownership:
    """Sort the files of ``folder`` into kalman's, changed and foreign (empty for no folder)."""
    folder = Path(folder)
    if not folder.is_dir():
        return Ownership(False, (), (), ())
    listed = _read_manifest(folder)
    owned, changed, foreign = [], [], []
    for root, dirs, files in os.walk(folder):
        base = Path(root)
        for name in sorted(files) + sorted(d for d in dirs if (base / d).is_symlink()):
            path = base / name
            relative = path.relative_to(folder).as_posix()
            if relative == MANIFEST and listed is not None:
                continue
            if listed is None or relative not in listed or path.is_symlink() or not path.is_file():
                foreign.append(relative)
            elif file_digest(path) == listed[relative]:
                owned.append(relative)
            else:
                changed.append(relative)
        for name in sorted(dirs):  # an empty folder kalman did not make is someone's too
            path = base / name
            if not path.is_symlink() and not any(path.iterdir()):
                foreign.append(path.relative_to(folder).as_posix() + "/")
    return Ownership(listed is not None, tuple(owned), tuple(changed), tuple(foreign))


def _listing(names: Iterable[str], limit: int = 5) -> str:
    names = list(names)
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def check_out_folder(out: str | Path, *, force: bool = False) -> Ownership:
    """Refuse to replace ``out`` unless every file in it is kalman's (the rule above).

    Returns
    -------
    Ownership
        The files of ``out`` (empty when ``out`` is missing or empty).

    Raises
    ------
    KalmanError
        If ``out`` is a file; if it holds files kalman did not write (never
        deleted, even with ``force``); or, without ``force``, files kalman
        wrote that were changed since.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise KalmanError(f"out: {out} exists and is not a folder")
    found = ownership(out)
    if found.foreign:
        why = (
            "it has no kalman manifest" if not found.manifest else "its manifest does not name them"
        )
        raise KalmanError(
            f"out: {out} holds files kalman did not write ({_listing(found.foreign)}; {why}); "
            "they are never replaced or deleted, even with --force: choose another folder"
        )
    if found.changed and not force:
        raise KalmanError(
            f"out: {out} holds files kalman wrote that were changed since "
            f"({_listing(found.changed)}); give --force to replace them, or choose another folder"
        )
    return found


def claim_files(out: str | Path, names: Iterable[str], *, force: bool = False) -> None:
    """Refuse to write ``names`` into ``out`` where a file of that name is not kalman's.

    A missing file may be written; an existing one only if the manifest of
    ``out`` names it with its current hash (or, with ``force``, names it at
    all: a file kalman wrote and someone edited).

    Raises
    ------
    KalmanError
        Listing the files that would be replaced and are not kalman's.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise KalmanError(f"out: {out} exists and is not a folder")
    listed = _read_manifest(out) if out.is_dir() else None
    blocked = []
    for name in names:
        path = out / name
        if not (path.exists() or path.is_symlink()):
            continue
        if listed is None or name not in listed or path.is_symlink() or not path.is_file():
            blocked.append(name)
        elif not force and file_digest(path) != listed[name]:
            blocked.append(name)
    if blocked:
        raise KalmanError(
            f"out: {out} already holds {_listing(blocked)}, which kalman did not write "
            "(or which changed since); it is never replaced: move it or choose another folder"
        )


def record_files(out: str | Path, names: Iterable[str]) -> None:
    """Add ``names`` (just written into ``out``) to its manifest, with their hashes.

    Entries of the manifest whose file is gone are dropped.
    """
    out = Path(out)
    files = {k: v for k, v in (_read_manifest(out) or {}).items() if (out / k).is_file()}
    files.update({name: file_digest(out / name) for name in names})
    write_manifest(out, files)


def holds_working_folder(out: str | Path) -> bool:
    """Whether ``out`` is the current working folder or one of its ancestors."""
    try:
        here = Path(os.getcwd()).resolve()
    except OSError:
        return False
    out = Path(out).resolve()
    return here == out or out in here.parents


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

    A staging folder holds only what its run wrote; a backup holds a previous
    output, whose files are removed only as far as its manifest names them.
    A backup of a dead run is restored as ``out`` when ``out`` is missing (the
    run died between its two renames).
    """
    out = Path(out)
    pattern = _sibling_re(out)
    stale = []
    for sibling in sorted(out.parent.iterdir()):
        match = pattern.fullmatch(sibling.name)
        if match and sibling.is_dir() and not sibling.is_symlink():
            if not _alive(int(match.group(2))):
                stale.append((match.group(1), sibling))
    for kind, sibling in stale:
        if kind == "old" and not out.exists():
            sibling.rename(out)
        elif kind == "staging":
            shutil.rmtree(sibling, ignore_errors=True)
        else:
            _remove_owned(sibling, out)


def staging_folder(out: str | Path) -> Path:
    """A new empty hidden sibling of ``out``, named with this process id.

    It has the permission bits ``out`` has (or the umask's, for a new folder),
    so the folder swapped in keeps them.
    """
    out = Path(out)
    mode = file_mode(out, folder=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.staging-{os.getpid()}-", dir=out.parent))
    os.chmod(staging, mode)
    return staging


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


def _remove_owned(previous: Path, out: Path, force: bool = False) -> None:
    """Remove the files of a replaced output that its manifest names; keep anything else.

    Raises
    ------
    KalmanError
        If files that kalman did not write were left (they appeared during the
        run): the folder holding them is renamed ``NAME.kept-PID`` beside
        ``out`` and named in the message.
    """
    found = ownership(previous)
    for name in found.owned + (found.changed if force else ()):
        with contextlib.suppress(FileNotFoundError):
            (previous / name).unlink()
    with contextlib.suppress(FileNotFoundError):
        if found.manifest:
            (previous / MANIFEST).unlink()
    for root, dirs, _ in os.walk(previous, topdown=False):
        for name in dirs:
            with contextlib.suppress(OSError):
                (Path(root) / name).rmdir()  # only empty folders go
    try:
        previous.rmdir()
    except OSError:
        kept = out.with_name(f"{out.name}.kept-{os.getpid()}")
        previous.rename(kept)
        raise KalmanError(
            f"out: files kalman did not write appeared in {out.name} during the run; "
            f"they are kept in {kept.name}"
        ) from None


def swap_in(staging: str | Path, out: str | Path, *, force: bool = False) -> None:
    """Make the finished ``staging`` folder ``out``, then remove the previous ``out``'s files.

    Only the files the previous manifest names are removed (with ``force``,
    also those changed since); see :func:`_remove_owned` for anything else.
    """
    staging, out = Path(staging), Path(out)
    if not out.exists():
        staging.rename(out)
        return
    if _exchange(staging, out):
        _remove_owned(staging, out, force)  # it now holds the previous output
        return
    backup = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.parent))
    backup.rmdir()
    out.rename(backup)
    try:
        staging.rename(out)
    except BaseException:
        backup.rename(out)  # put the previous output back
        raise
    _remove_owned(backup, out, force)


def replace_in_place(staging: str | Path, out: str | Path, *, force: bool = False) -> None:
    """Move the files of ``staging`` into the existing folder ``out`` one by one.

    For a folder that must stay where it is (it holds the current working
    folder).  Each file is renamed over its old version (keeping that one's
    mode), then the previous output's files that the new one lacks are
    removed (only those the old manifest names), and the new manifest is
    moved in last.
    """
    staging, out = Path(staging), Path(out)
    previous = ownership(out)
    written = _read_manifest(staging) or {}
    for name in sorted(written):
        target = out / name
        mode = file_mode(target)
        os.chmod(staging / name, mode)
        os.replace(staging / name, target)
    for name in previous.owned + (previous.changed if force else ()):
        if name not in written:
            with contextlib.suppress(FileNotFoundError):
                (out / name).unlink()
    os.chmod(staging / MANIFEST, file_mode(out / MANIFEST))
    os.replace(staging / MANIFEST, out / MANIFEST)
    shutil.rmtree(staging, ignore_errors=True)


def install_folder(staging: str | Path, out: str | Path, *, force: bool = False) -> None:
    """Seal the finished ``staging`` folder with its manifest and make it ``out``.

    The manifest names every file of ``staging`` with its SHA-256; then the
    folder is swapped in (:func:`swap_in`), or, when ``out`` holds the current
    working folder, its files are moved in one by one (:func:`replace_in_place`).
    """
    staging = Path(staging)
    files = {p.name: file_digest(p) for p in sorted(staging.iterdir()) if p.name != MANIFEST}
    write_manifest(staging, files)
    if Path(out).exists() and holds_working_folder(out):  # never swap out the working folder
        replace_in_place(staging, out, force=force)
    else:
        swap_in(staging, out, force=force)
