"""Shared pytest configuration: the hypothesis profile ``ci``, loaded by default.

``ci`` is derandomized (every run draws the same examples), has no deadline
and keeps ``max_examples`` modest for a small shared machine.  Another
registered profile can be chosen with ``HYPOTHESIS_PROFILE``.
"""

from __future__ import annotations

import os

from hypothesis import settings

# the suite never writes the user's cost history (kalman.claims.schedule); tests that need
# one point KALMAN_CACHE_DIR at a temporary folder themselves
os.environ.setdefault("KALMAN_CACHE_DIR", "")
# subprocesses the tests start (python -c, dask workers) import the installed package, not the
# source folder they happen to run in: that folder's kalman/ lacks kalman.checks (mapped from checks/)
os.environ.setdefault("PYTHONSAFEPATH", "1")

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=15)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
