"""Shared pytest configuration: the hypothesis profile ``ci``, loaded by default.

``ci`` is derandomized (every run draws the same examples), has no deadline
and keeps ``max_examples`` modest for a small shared machine.  Another
registered profile can be chosen with ``HYPOTHESIS_PROFILE``.
"""

from __future__ import annotations

import dataclasses
import fcntl
import os
import pickle
import re
import tempfile
from pathlib import Path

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

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

from kalman.runtime.collector import tune_for_symbolic_work  # noqa: E402

# the suite's processes collect garbage as a ``kalman`` command does (kalman.runtime.collector)
tune_for_symbolic_work()

# the suite never writes the user's cost history (kalman.claims.schedule); tests that need
# one point KALMAN_CACHE_DIR at a temporary folder themselves
os.environ.setdefault("KALMAN_CACHE_DIR", "")
# subprocesses the tests start (python -c, dask workers) import the installed package, not the
# source folder they happen to run in: that folder's kalman/ lacks kalman.checks (mapped from checks/)
os.environ.setdefault("PYTHONSAFEPATH", "1")

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=15)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


def _shared_folder(tmp_path_factory) -> Path:
    """A folder of this test session that every pytest-xdist worker of the session sees."""
    base = tmp_path_factory.getbasetemp()
    # a worker's base folder (popen-gwN) sits in the session's; without xdist it is the session's
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base


def session_value(tmp_path_factory, name: str, compute):
    """``compute()``, computed once per test session and shared by its xdist workers.

    The first worker to ask computes it holding a lock on ``name`` and stores it (a pickle,
    written whole then renamed); the others wait for the lock and read it.
    """
    folder = _shared_folder(tmp_path_factory)
    stored = folder / f"{name}.pickle"
    with open(folder / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if stored.exists():
                with stored.open("rb") as stream:
                    return pickle.load(stream)
            value = compute()
            partial = folder / f".{name}.pickle.{os.getpid()}"
            with partial.open("wb") as stream:
                pickle.dump(value, stream, protocol=pickle.HIGHEST_PROTOCOL)
            partial.replace(stored)
            return value
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture(scope="session")
def registry_results(tmp_path_factory):
    """The results of every registered claim (``run_claims`` of the whole registry, serially),
    run once per test session: the tests that need the whole registry's verdicts share them."""
    from kalman.claims.registry import load_registry
    from kalman.claims.report import run_claims

    registry = load_registry()

    def run() -> list:  # stored without the claims (their notation does not pickle)
        return [(r.claim.id, dataclasses.replace(r, claim=None)) for r in run_claims(registry)]

    stored = session_value(tmp_path_factory, "registry-results", run)
    return [dataclasses.replace(r, claim=registry.get(claim_id)) for claim_id, r in stored]


@pytest.fixture(scope="session")
def session_derivation_folder(tmp_path_factory) -> str:
    """The folder of the session's derivation cache, shared by its xdist workers."""
    folder = _shared_folder(tmp_path_factory) / "derivation-cache"
    folder.mkdir(exist_ok=True)
    return str(folder)


@pytest.fixture
def shared_derivations(session_derivation_folder, monkeypatch):
    """The test session as one run of the derivation cache (``kalman.runtime.derivation_cache``).

    The tests that derive the paper's systems and print their records in the paper style (the
    document, the exports, the documented commands) take it: each derivation step and each
    paper-style form is computed by the first of them and read by the others, as the worker
    processes of one ``kalman`` run share them.  Tests of determinism, of budgets or of a patched
    library do not take it, so they compute everything themselves.
    """
    from kalman.runtime.derivation_cache import CACHE_ENV

    monkeypatch.setenv(CACHE_ENV, session_derivation_folder)


@pytest.fixture(scope="session")
def documented_flow() -> str:
    """``my_flow.py`` as ``docs/derive-and-latex.md`` prints it (a swimmer's user flow ``u k y^2``).

    The documented ``kalman derive --model my_flow.py`` and ``kalman latex --model my_flow.py``
    lines run it, and so does the test of a swimmer in a user's flow: one file, derived once
    in a session that shares its derivations (``shared_derivations``).
    """
    docs = Path(__file__).resolve().parents[1] / "docs" / "derive-and-latex.md"
    match = re.search(r"```python\n# my_flow\.py\n(.*?)```", docs.read_text(encoding="utf-8"), re.S)
    assert match, "docs/derive-and-latex.md no longer shows my_flow.py"
    return match.group(1)
