"""The order in which ``kalman check -j N`` hands claims to its workers.

With a few claims far costlier than the rest, the wall time of a parallel run
is set by when the costliest one starts.  :func:`submission_order` submits the
claims longest first (the LPT rule: within ``4/3`` of the best makespan), using
the wall times of earlier runs recorded by :func:`record_costs`; claims with
no recorded time go first, in registry order, so that none of them is left to
straggle at the end.  Only the order of submission changes: results are
reported in registry order, so the report does not depend on the history.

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
from collections.abc import Mapping, Sequence
from pathlib import Path

from kalman.errors import InputError
from kalman.runtime.derivation_cache import library_version
from kalman.runtime.files import read_text_file, replace_file

__all__ = ["COSTS_ENV", "cost_file", "load_costs", "record_costs", "submission_order"]

#: environment variable naming the cache directory ("" disables the history)
COSTS_ENV = "KALMAN_CACHE_DIR"
#: a larger history is not read (it holds one number per claim)
MAX_HISTORY_BYTES = 2**20


def cost_file() -> Path | None:
    """The history file of this library version, or ``None`` when disabled."""
    value = os.environ.get(COSTS_ENV)
    if value == "":
        return None
    if value:
        base = Path(value)
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "kalman"
    return base / f"costs-{library_version()}.json"


def load_costs(path: Path | None = None) -> dict[str, float]:
    """Recorded wall times by claim id (empty when there is no readable history)."""
    path = cost_file() if path is None else path
    if path is None:
        return {}
    try:
        data = json.loads(read_text_file(path, "cost history", max_bytes=MAX_HISTORY_BYTES))
    except (InputError, ValueError, RecursionError):  # unreadable, not JSON, nested too deep
        return {}
    if not isinstance(data, dict):
        return {}
    return {str(k): s for k, v in data.items() if (s := _seconds(v)) is not None}


def _seconds(value: object) -> float | None:
    """A recorded wall time as a finite non-negative float, or ``None`` (ignored)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    try:
        seconds = float(value)  # a 400-digit integer overflows: ignored like any bad entry
    except OverflowError:
        return None
    return seconds if math.isfinite(seconds) and seconds >= 0 else None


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
