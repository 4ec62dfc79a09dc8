"""Shared pytest configuration: the hypothesis profile ``ci``, loaded by default.

``ci`` is derandomized (every run draws the same examples), has no deadline
and keeps ``max_examples`` modest for a small shared machine.  Another
registered profile can be chosen with ``HYPOTHESIS_PROFILE``.
"""

from __future__ import annotations

import os
import tempfile

# BLAS and OpenMP run one thread per process: the suite's matrices are tiny, and a thread per
# core on each of them, beside the suite's own worker processes, only oversubscribes the cores.
# Set before NumPy loads, and inherited by every subprocess and worker the tests start.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")
# one numba cache for the whole run, shared by every process it starts (workers, subprocesses),
# so each kernel is compiled once per run, not once per process
os.environ.setdefault(
    "NUMBA_CACHE_DIR", os.path.join(tempfile.gettempdir(), f"kalman-numba-{os.getuid()}")
)

from hypothesis import settings  # noqa: E402

# the suite never writes the user's cost history (kalman.claims.schedule); tests that need
# one point KALMAN_CACHE_DIR at a temporary folder themselves
os.environ.setdefault("KALMAN_CACHE_DIR", "")
# subprocesses the tests start (python -c, dask workers) import the installed package, not the
# source folder they happen to run in: that folder's kalman/ lacks kalman.checks (mapped from checks/)
os.environ.setdefault("PYTHONSAFEPATH", "1")

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=15)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
