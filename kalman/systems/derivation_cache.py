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
a reader never sees half of one; an unreadable entry is derived again.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import TypeVar

import sympy as sp

from kalman.systems.system import ControlSystem

__all__ = ["CACHE_ENV", "cached_derivation", "library_version", "model_hash", "run_cache"]

#: environment variable holding the directory of the current run's cache (inherited by workers)
CACHE_ENV = "KALMAN_DERIVATION_CACHE"

T = TypeVar("T")


@functools.cache
def library_version() -> str:
    """The installed version of ``kalman`` (``"unknown"`` when not installed)."""
    try:
        return metadata.version("kalman")
    except metadata.PackageNotFoundError:
        return "unknown"


def model_hash(system: ControlSystem, kind: str) -> str:
    """SHA-256 of ``kind``, the library version and the content of ``system``."""
    parts = [
        f"kalman {library_version()}",
        f"kind {kind}",
        f"name {system.name}",
        f"time {sp.srepr(system.time)}",
        f"states {sp.srepr(sp.Tuple(*system.states))}",
        f"controls {sp.srepr(sp.Tuple(*system.controls))}",
        f"parameters {sp.srepr(sp.Tuple(*system.parameters))}",
        f"field {sp.srepr(sp.ImmutableMatrix(system.field))}",
    ]
    return hashlib.sha256("\n".join(parts).encode("utf-8")).hexdigest()


_KEYS: dict[tuple[int, str], tuple[ControlSystem, str]] = {}

#: values read or derived in this process, by cache file (a new run has a new directory)
_VALUES: dict[Path, object] = {}


def _key(system: ControlSystem, kind: str) -> str:
    """:func:`model_hash`, remembered per system object (which it keeps alive)."""
    known = _KEYS.get((id(system), kind))
    if known is None or known[0] is not system:
        known = (system, model_hash(system, kind))
        _KEYS[(id(system), kind)] = known
    return known[1]


def _store(path: Path, value: object) -> None:
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            pickle.dump(value, stream, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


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
            directory = os.environ.get(CACHE_ENV)
            if not directory or not isinstance(system, ControlSystem):
                return derive(system)
            path = Path(directory) / f"{kind}-{_key(system, kind)}.pickle"
            if path in _VALUES:
                return _VALUES[path]
            try:
                with path.open("rb") as stream:
                    value = pickle.load(stream)
            except (OSError, pickle.UnpicklingError, EOFError, AttributeError):
                value = derive(system)
                try:
                    _store(path, value)
                except (OSError, pickle.PicklingError, TypeError, AttributeError):
                    pass  # a cache that cannot be written is only a slower run
            _VALUES[path] = value
            return value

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
