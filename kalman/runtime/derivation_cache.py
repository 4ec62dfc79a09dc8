"""An on-disk cache of symbolic derivations, shared by the worker processes of one run.

`kalman check -j N` runs claims in separate processes, and each process would
derive the same Hamiltonian brackets or linearisations of the same model again.
:func:`run_cache` opens a directory for the lifetime of one run (removed at the
end, so nothing stale survives a change of the code); inside it,
:func:`cached_derivation` stores the result of a derivation of a
:class:`~kalman.systems.system.ControlSystem` under a key that is the SHA-256 of
the kind of derivation, the library version and the model's content (its name,
time, states, controls, parameters and field, by ``srepr``).  A changed model
has another key and misses the cache.  Outside a run the decorator only calls
the function.

Entries are pickles written atomically (temporary file, then ``os.replace``), so
two processes deriving the same quantity at once both write a complete file and
a reader never sees half of one; an unreadable entry is derived again.  SymPy's
own pickles rebuild a sum or product by calling its class, which evaluates it:
a product SymPy holds unevaluated (``(E cos 2theta - 1)/2``) would come back as
the sum.  The store therefore writes ``Add``, ``Mul`` and ``Pow`` by their
arguments and reads them back unevaluated, as they were; and an entry stored
with ``exact=True`` (:func:`run_cached`) also holds the ``srepr`` of every SymPy
object in it (:func:`structure`), so a read that does not rebuild exactly the
same trees counts as absent and is computed again.

:func:`run_cached` is the same store for any value with a text describing its
inputs (a minimum-time family, for instance: the problems and the options of its
search).  While a worker computes an entry it holds an advisory lock on it
(:func:`kalman.runtime.file_lock.file_lock`, released if the worker dies), so another worker
needing the same entry waits for the file instead of computing it a second time;
:func:`run_cached_all` first computes the entries of a list that no other worker
holds, so that two workers needing the same list share it out.  A worker waits
only while it holds no lock itself, so waits cannot form a cycle.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import math
import os
import pickle
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import TypeVar

import sympy as sp

from kalman.runtime.file_lock import file_lock
from kalman.systems.system import ControlSystem

__all__ = [
    "CACHE_ENV",
    "cached_derivation",
    "content_hash",
    "library_version",
    "model_content",
    "model_hash",
    "run_cache",
    "run_cached",
    "run_cached_all",
    "structure",
]

#: environment variable holding the directory of the current run's cache (inherited by workers)
CACHE_ENV = "KALMAN_DERIVATION_CACHE"

T = TypeVar("T")

#: errors of reading an entry that make it count as absent (it is then computed again)
_UNREADABLE = (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError)


@functools.cache
def library_version() -> str:
    """The installed version of ``kalman`` (``"unknown"`` when not installed)."""
    try:
        return metadata.version("kalman")
    except metadata.PackageNotFoundError:
        return "unknown"


def content_hash(kind: str, content: str) -> str:
    """SHA-256 of the library version, ``kind`` and the text ``content`` describing the inputs."""
    text = f"kalman {library_version()}\nkind {kind}\n{content}"
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


_CONTENTS: dict[int, tuple[ControlSystem, str]] = {}


def model_content(system: ControlSystem) -> str:
    """The content of ``system`` as text (name, time, states, controls, parameters, field by ``srepr``).

    Remembered per system object (which it keeps alive), since ``srepr`` is not free.
    """
    known = _CONTENTS.get(id(system))
    if known is None or known[0] is not system:
        parts = [
            f"name {system.name}",
            f"time {sp.srepr(system.time)}",
            f"states {sp.srepr(sp.Tuple(*system.states))}",
            f"controls {sp.srepr(sp.Tuple(*system.controls))}",
            f"parameters {sp.srepr(sp.Tuple(*system.parameters))}",
            f"field {sp.srepr(sp.ImmutableMatrix(system.field))}",
        ]
        known = (system, "\n".join(parts))
        _CONTENTS[id(system)] = known
    return known[1]


def model_hash(system: ControlSystem, kind: str) -> str:
    """SHA-256 of ``kind``, the library version and the content of ``system``."""
    return content_hash(kind, model_content(system))


#: values read or computed in this process, by cache file (a new run has a new directory)
_VALUES: dict[Path, object] = {}

#: how many entry locks this process holds (it waits for another lock only when it holds none)
_HELD = [0]


def _entry(kind: str, content: str) -> Path | None:
    """The file of an entry in the current run's directory (``None`` outside a run)."""
    directory = os.environ.get(CACHE_ENV)
    if not directory:
        return None
    return Path(directory) / f"{kind}-{content_hash(kind, content)}.pickle"


def _load(path: Path) -> tuple[bool, object]:
    """``(True, value)`` for a readable entry, ``(False, None)`` otherwise."""
    try:
        with path.open("rb") as stream:
            return True, pickle.load(stream)
    except _UNREADABLE:
        return False, None


def _unevaluated_operation(cls: type, args: tuple) -> sp.Basic:
    """``cls(*args)`` as it was stored: its arguments as they are, nothing evaluated."""
    return cls._from_args(args)


def _unevaluated_power(base: sp.Basic, exponent: sp.Basic) -> sp.Basic:
    """``base**exponent`` as it was stored, not evaluated."""
    return sp.Pow(base, exponent, evaluate=False)


class _StructurePickler(pickle.Pickler):
    """A pickler that writes sums, products and powers so that they read back unevaluated."""

    def reducer_override(self, obj: object) -> object:
        kind = type(obj)
        if kind is sp.Add or kind is sp.Mul:
            return _unevaluated_operation, (kind, obj.args)
        if kind is sp.Pow:
            return _unevaluated_power, obj.args
        return NotImplemented


def structure(value: object) -> tuple[str, ...]:
    """The ``srepr`` of every SymPy object in ``value``, in order.

    Walks dataclasses (every field), tuples, lists and dicts; any other object
    contributes its ``repr``.  Two values with the same structure hold the same
    expression trees, as SymPy's printers see them.
    """
    out: list[str] = []

    def walk(item: object) -> None:
        if isinstance(item, sp.Basic | sp.MatrixBase):
            out.append(sp.srepr(item))
        elif dataclasses.is_dataclass(item) and not isinstance(item, type):
            for f in dataclasses.fields(item):
                walk(getattr(item, f.name))
        elif isinstance(item, list | tuple):
            for element in item:
                walk(element)
        elif isinstance(item, dict):
            for key, element in item.items():
                walk(key)
                walk(element)
        else:
            out.append(repr(item))

    walk(value)
    return tuple(out)


def _store(path: Path, value: object) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            _StructurePickler(stream, protocol=pickle.HIGHEST_PROTOCOL).dump(value)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


@contextmanager
def _claimed(path: Path, wait: bool) -> Iterator[bool]:
    """Hold the lock of the entry ``path``; yields whether it was acquired.

    Waits for it only if ``wait`` and this process holds no other lock; otherwise
    yields ``False`` at once when another process holds it.  A lock that cannot be made
    counts as acquired: it is only a chance of computing twice.
    """
    with file_lock(path.with_suffix(".lock"), math.inf if wait and not _HELD[0] else 0.0) as mine:
        if not mine:
            yield False
            return
        _HELD[0] += 1
        try:
            yield True
        finally:
            _HELD[0] -= 1


def _compute_and_store(path: Path, compute: Callable[[], T]) -> T:
    value = compute()
    try:
        _store(path, value)
    except (OSError, pickle.PicklingError, TypeError, AttributeError):
        pass  # a cache that cannot be written is only a slower run
    return value


def run_cached(kind: str, content: str, compute: Callable[[], T], *, exact: bool = False) -> T:
    """``compute()``, stored in the current run's cache under ``kind`` and ``content``.

    Parameters
    ----------
    kind : str
        What is computed (part of the key and of the file name).
    content : str
        A text that determines the value: every input of ``compute``, exactly
        (floats by ``repr``).  A different text is a different entry.
    compute : callable
        Computes the value; called only when no worker of the run has stored it.
    exact : bool
        Store the value's :func:`structure` beside it, and count a read whose
        SymPy objects do not rebuild it as absent (for values whose printed form
        matters, such as derived records).

    Outside a run (no :func:`run_cache`) this is ``compute()``.  Inside one, a
    value stored by any worker is read; one that another worker is computing is
    waited for (unless this process is itself inside a computation holding a
    lock, when it computes the value too).
    """
    path = _entry(kind, content)
    if path is None:
        return compute()
    if path in _VALUES:
        return _VALUES[path]
    read = _exact_load if exact else _load

    def stored() -> object:
        value = compute()
        return (value, structure(value)) if exact else value

    found, value = read(path)
    if not found:
        with _claimed(path, wait=True):
            found, value = read(path)  # stored while this process waited
            if not found:
                value = _compute_and_store(path, stored)
                value = value[0] if exact else value
    _VALUES[path] = value
    return value


def _exact_load(path: Path) -> tuple[bool, object]:
    """:func:`_load` of an entry stored with its structure, kept only if it rebuilds it."""
    found, pair = _load(path)
    if not found or not (isinstance(pair, tuple) and len(pair) == 2):
        return False, None
    value, expected = pair
    return (True, value) if structure(value) == expected else (False, None)


def run_cached_all(entries: Sequence[tuple[str, str, Callable[[], T]]]) -> list[T]:
    """:func:`run_cached` of every ``(kind, content, compute)``, sharing the work with other workers.

    First every entry that is neither stored nor being computed by another
    worker is computed, in order; then the others are read, waiting for those
    still being computed.  Two workers asking for the same list at once thus
    compute about half of it each, and neither computes an entry twice.
    """
    for kind, content, compute in entries:
        path = _entry(kind, content)
        if path is None or path in _VALUES or path.exists():
            continue
        with _claimed(path, wait=False) as mine:
            if mine and not path.exists():
                _VALUES[path] = _compute_and_store(path, compute)
    return [run_cached(kind, content, compute) for kind, content, compute in entries]


def cached_derivation(kind: str) -> Callable[[Callable[[ControlSystem], T]], Callable]:
    """Decorate ``derive(system)`` to read and write the current run's cache.

    Parameters
    ----------
    kind : str
        The name of the derivation, part of the key (one per decorated function).
    """

    def decorate(derive: Callable[[ControlSystem], T]) -> Callable[[ControlSystem], T]:
        @functools.wraps(derive)
        def cached(system: ControlSystem) -> T:
            if not os.environ.get(CACHE_ENV) or not isinstance(system, ControlSystem):
                return derive(system)
            return run_cached(kind, model_content(system), lambda: derive(system))

        return cached

    return decorate


@contextmanager
def run_cache() -> Iterator[Path]:
    """A fresh cache directory for one run, announced to child processes through the environment."""
    previous = os.environ.get(CACHE_ENV)
    with tempfile.TemporaryDirectory(prefix="kalman-derivations-") as directory:
        os.environ[CACHE_ENV] = directory
        try:
            yield Path(directory)
        finally:
            for path in [p for p in _VALUES if p.parent == Path(directory)]:
                del _VALUES[path]
            if previous is None:
                os.environ.pop(CACHE_ENV, None)
            else:
                os.environ[CACHE_ENV] = previous
