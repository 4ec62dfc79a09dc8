"""The user's cache folder of ``kalman``: where files that outlive one run are kept.

``$KALMAN_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/kalman``, else
``~/.cache/kalman``; ``KALMAN_CACHE_DIR=""`` turns every such file off.  It holds
the wall times of earlier ``kalman check`` runs (:mod:`kalman.claims.schedule`)
and the generated modules of the compiled step kernels
(:mod:`kalman.codegen.kernels`).  Nothing kept there changes a result: each
file is only a faster way to the same one, and a folder that cannot be read or
written is treated as absent.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CACHE_DIR_ENV", "user_cache_folder"]

#: environment variable naming the cache folder ("" turns the folder off)
CACHE_DIR_ENV = "KALMAN_CACHE_DIR"


def user_cache_folder() -> Path | None:
    """The cache folder (not created here), or ``None`` when turned off or there is no home."""
    value = os.environ.get(CACHE_DIR_ENV)
    if value == "":
        return None
    if value:
        return Path(value)
    base = os.environ.get("XDG_CACHE_HOME")
    if base:
        return Path(base) / "kalman"
    try:
        return Path.home() / ".cache" / "kalman"
    except RuntimeError:  # no home directory to be found
        return None
