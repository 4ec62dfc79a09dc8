"""The order in which ``kalman check -j N`` hands claims to its workers.

With a few claims far costlier than the rest, the wall time of a parallel run
is set by when the costliest one starts.  :func:`submission_order` submits the
claims longest first (the LPT rule: within ``4/3`` of the best makespan), using
the wall times of earlier runs recorded by :func:`record_costs`; claims with
no recorded time go first, in registry order, so that none of them is left to
straggle at the end.  Only the order of submission changes: results are
reported in registry order, so the report does not depend on the history.

Before any run has been recorded (a fresh install), the costs a claims package
ships beside its ``*.toml`` files are used instead (:func:`shipped_costs`, a
file :data:`SHIPPED_COSTS` written by ``benchmarks/claim_costs.py`` from a
measured run); a recorded time replaces the shipped one of its claim.

The history is a JSON file ``costs-<version>.json`` in the user's cache
directory (``$KALMAN_CACHE_DIR``, else ``$XDG_CACHE_HOME/kalman``, else
``~/.cache/kalman``); ``KALMAN_CACHE_DIR=""`` turns it off.  A history that
cannot be read or written is ignored: a missing file, a FIFO or other
non-regular file (never opened for a blocking read), one over a megabyte,
text that is not JSON, and any entry that is not a finite non-negative
number (a 400-digit integer, ``Infinity``).
"""

from __future__ import annotations

import json
import math
import os
import stat
from collections.abc import Iterable, Mapping, Sequence
from importlib.resources.abc import Traversable
from pathlib import Path

from kalman.errors import InputError
from kalman.runtime.derivation_cache import library_version
from kalman.runtime.files import read_text_file, replace_file
from kalman.runtime.user_cache import CACHE_DIR_ENV, user_cache_folder

__all__ = [
    "COSTS_ENV",
    "SHIPPED_COSTS",
    "cost_file",
    "known_costs",
    "load_costs",
    "record_costs",
    "shipped_costs",
    "submission_order",
]

#: environment variable naming the cache directory ("" disables the history)
COSTS_ENV = CACHE_DIR_ENV
#: a larger history (or shipped file) is not read (it holds one number per claim)
MAX_HISTORY_BYTES = 2**20
#: the file of measured costs a claims package or folder may ship beside its ``*.toml`` claims
SHIPPED_COSTS = "claim-costs.json"


def cost_file() -> Path | None:
    """The history file of this library version, or ``None`` when disabled."""
    base = user_cache_folder()
    return None if base is None else base / f"costs-{library_version()}.json"


def _seconds(value: object) -> float | None:
    """A recorded wall time as a finite non-negative float, or ``None`` (ignored)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        seconds = float(value)  # a 400-digit integer overflows: ignored like any bad entry
    except OverflowError:
        return None
    return seconds if math.isfinite(seconds) and seconds >= 0 else None


def _costs(data: object) -> dict[str, float]:
    """The valid wall times of a JSON object, by key (nothing for anything else)."""
    if not isinstance(data, dict):
        return {}
    return {str(k): s for k, v in data.items() if (s := _seconds(v)) is not None}


def load_costs(path: Path | None = None) -> dict[str, float]:
    """Recorded wall times by claim id (empty when there is no readable history)."""
    path = cost_file() if path is None else path
    if path is None:
        return {}
    try:
        data = json.loads(read_text_file(path, "cost history", max_bytes=MAX_HISTORY_BYTES))
    except (InputError, ValueError, RecursionError):  # unreadable, not JSON, nested too deep
        return {}
    return _costs(data)


def _shipped(folder: Path | Traversable) -> object:
    """The JSON of a folder's :data:`SHIPPED_COSTS`, or ``None`` (missing, unreadable, too big)."""
    path = folder / SHIPPED_COSTS
    try:
        if isinstance(path, Path):
            text = read_text_file(path, "shipped costs", max_bytes=MAX_HISTORY_BYTES)
        else:  # a resource of an installed package
            text = path.read_text(encoding="utf-8")
        return json.loads(text)
    except (InputError, OSError, ValueError, RecursionError):
        return None


def shipped_costs(folders: Iterable[Path | Traversable]) -> dict[str, float]:
    """Shipped costs by claim id: the ``"seconds"`` of :data:`SHIPPED_COSTS` in each folder.

    A folder without the file, or a file that cannot be read, contributes nothing.
    """
    out: dict[str, float] = {}
    for folder in folders:
        data = _shipped(folder)
        out.update(_costs(data.get("seconds") if isinstance(data, dict) else None))
    return out


def known_costs(folders: Iterable[Path | Traversable]) -> dict[str, float]:
    """The costs the scheduler uses: shipped ones, replaced by recorded ones where there are."""
    return {**shipped_costs(folders), **load_costs()}


def record_costs(seconds: Mapping[str, float], path: Path | None = None) -> None:
    """Merge measured wall times into the history (atomically; errors are ignored)."""
    path = cost_file() if path is None else path
    if path is None or not seconds:
        return
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode):
            return  # a FIFO, a link or a folder where the history goes: not ours to replace
    except FileNotFoundError:
        pass
    except OSError:
        return
    merged = {**load_costs(path), **{k: round(float(v), 3) for k, v in seconds.items()}}
    text = json.dumps(dict(sorted(merged.items())), indent=1) + "\n"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        replace_file(path, text.encode("utf-8"))
    except OSError:
        pass


def submission_order(ids: Sequence[str], costs: Mapping[str, float]) -> list[int]:
    """Indices of ``ids``: unknown costs first (in order), then known costs longest first.

    Ties keep registry order, so the order is a function of ``ids`` and ``costs``.
    """
    unknown = [i for i, c in enumerate(ids) if c not in costs]
    known = sorted((i for i, c in enumerate(ids) if c in costs), key=lambda i: (-costs[ids[i]], i))
    return unknown + known
