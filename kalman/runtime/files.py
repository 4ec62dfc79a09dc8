"""Reading the files a user gives, and replacing files, without blocking or losing permissions.

Two rules, shared by every reader and writer of the library:

* **Reading** (:func:`read_text_file`, :func:`read_bytes_file`): only a
  regular file is read.  The file is opened without blocking and checked with
  :func:`os.fstat` on the open descriptor, so a FIFO, a device or a socket
  given where a file is read is refused at once instead of blocking forever,
  and the check cannot be raced by a rename.  A file larger than
  ``max_bytes`` is refused before it is read.
* **Writing** (:func:`replace_file`, :func:`temporary_beside`): a file is
  written to a temporary file beside it and renamed over it, so a failed run
  never leaves half a file.  A replaced file keeps its permission bits; a new
  file gets those of the user's umask, as ``open()`` would give it.
* **Replacing** (:func:`refuse_foreign`): a file is replaced only if kalman
  wrote it, which its bytes show (each kind of output starts with a marker of
  its own), or if it is empty; any other file is refused before any work.
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

from kalman.errors import InputError

__all__ = [
    "MAX_DATA_BYTES",
    "file_mode",
    "read_bytes_file",
    "read_text_file",
    "refuse_foreign",
    "replace_file",
    "temporary_beside",
]

#: the largest data file read (problem, sweep and claims files, reports, histories)
MAX_DATA_BYTES = 64 * 2**20


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def read_bytes_file(
    path: str | os.PathLike[str],
    what: str = "file",
    *,
    max_bytes: int = MAX_DATA_BYTES,
    error: type[InputError] = InputError,
) -> bytes:
    """The bytes of the regular file ``path``.

    Parameters
    ----------
    path : path
    what : str
        What the file is, for the messages (``"problem file"``).
    max_bytes : int
        Larger files are refused before they are read.
    error : type of InputError
        The exception raised.

    Raises
    ------
    InputError
        (or ``error``) For a missing file, one that is not a regular file (a
        FIFO, a device, a folder: refused at once, never blocking), too large,
        or unreadable; one line naming ``path``.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise error(f"{what}: no such file {os.fspath(path)}") from None
    except OSError as exc:
        if exc.errno == errno.ENXIO:  # a socket, or a device without a driver
            raise error(f"{what}: {os.fspath(path)} is not a regular file; refused") from None
        raise error(f"{what}: cannot read {os.fspath(path)} ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(
                f"{what}: {os.fspath(path)} is {_kind(info.st_mode)}, not a regular file; refused"
            )
        if info.st_size > max_bytes:
            raise error(
                f"{what}: {os.fspath(path)} has {info.st_size} bytes, more than {max_bytes}; refused"
            )
        os.set_blocking(fd, True)
        chunks, total = [], 0
        while chunk := os.read(fd, 1 << 20):
            total += len(chunk)
            if total > max_bytes:  # the file grew while it was read
                raise error(f"{what}: {os.fspath(path)} has more than {max_bytes} bytes; refused")
            chunks.append(chunk)
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"{what}: cannot read {os.fspath(path)} ({exc.strerror})") from None
    finally:
        os.close(fd)


def read_text_file(
    path: str | os.PathLike[str],
    what: str = "file",
    *,
    max_bytes: int = MAX_DATA_BYTES,
    error: type[InputError] = InputError,
) -> str:
    """The UTF-8 text of the regular file ``path`` (rules of :func:`read_bytes_file`).

    Raises
    ------
    InputError
        (or ``error``) As :func:`read_bytes_file`, and for text that is not UTF-8.
    """
    data = read_bytes_file(path, what, max_bytes=max_bytes, error=error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what}: {os.fspath(path)} is not UTF-8 text (byte {exc.start})") from None


def _umask() -> int:
    """The process's umask (read by setting it and putting it back at once)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode(path: str | os.PathLike[str], *, folder: bool = False) -> int:
    """The permission bits ``path`` should get: its own if it exists, else the umask's."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return (0o777 if folder else 0o666) & ~_umask()


@contextlib.contextmanager
def temporary_beside(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A fresh temporary path beside ``path``, renamed over ``path`` when the block succeeds.

    The temporary file gets the mode ``path`` has (or the umask's, for a new
    file) before the rename; on any error it is removed and ``path`` is left
    as it was.  The block writes the temporary path itself (``savefig``).
    """
    path = Path(path)
    mode = file_mode(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        yield temporary
        os.chmod(temporary, mode)
        os.replace(temporary, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


def replace_file(path: str | os.PathLike[str], data: bytes, *, sync: bool = False) -> None:
    """Write ``data`` to ``path`` atomically, keeping the mode of the file it replaces.

    Raises
    ------
    OSError
        If the folder cannot take the temporary file or the rename fails;
        ``path`` is then left as it was.
    """
    with temporary_beside(path) as temporary:
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
            if sync:
                stream.flush()
                os.fsync(stream.fileno())


def refuse_foreign(
    path: str | os.PathLike[str],
    ours: Callable[[bytes], bool],
    what: str,
    *,
    name: str | None = None,
    max_bytes: int = MAX_DATA_BYTES,
) -> None:
    """Refuse ``path`` as a destination if it is a regular file that kalman did not write.

    ``ours`` decides from the file's bytes (at most ``max_bytes`` of them) whether
    it is an output of this kind (a report, a document...); ``name`` is the path
    the messages show (default: ``path``).  A missing path, an
    empty file, or something other than a regular file (a device, a FIFO: handled
    by the caller) passes.

    Raises
    ------
    InputError
        If the file holds bytes that ``ours`` does not recognise; one line naming it.
    """
    try:
        info = os.stat(path)
    except OSError:
        return
    if not stat.S_ISREG(info.st_mode) or info.st_size == 0:
        return
    try:
        with open(path, "rb") as stream:
            head = stream.read(max_bytes)
    except OSError as exc:
        raise InputError(
            f"{what}: cannot read {name or os.fspath(path)} ({exc.strerror})"
        ) from None
    if not ours(head):
        raise InputError(
            f"{what}: {name or os.fspath(path)} exists and was not written by kalman; refused "
            "(it would be replaced): remove it or give another name"
        )
