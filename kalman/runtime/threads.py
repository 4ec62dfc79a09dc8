"""One BLAS/OpenMP thread while a small dense computation runs.

The minimum-time solver works on matrices of a few dozen rows (Jacobians of
arc chains, the SLSQP subproblems of the global step).  At that size a BLAS
that starts one thread per core spends more time waking and synchronising its
threads than computing, and on a machine whose cores are busy with other work
it waits for them: on two busy cores a Figure 3 solve took about 15 times
longer with OpenBLAS free to use both (``docs/performance.md``).
:func:`single_threaded` limits the BLAS and OpenMP libraries loaded in the
process to one thread (threadpoolctl, Grisel et al.) and restores their
previous limits afterwards.

The limits are process-wide, so the context is reference-counted under a lock:
the first of several concurrent entries (threads of one Dask worker, say)
sets the limit and the last one out restores it, and a nested entry (a solve
inside a family) costs a counter increment.  The controller, whose
construction inspects every loaded library (about 2 ms), is built again only
when modules were imported since it was built (or after a fork): NumPy and
SciPy each ship their own OpenBLAS, and SciPy's loads only when
``scipy.linalg`` or ``scipy.optimize`` is first imported, often after the first
solve began.  An entry that finds such a library while a limit holds limits it
too, and the last one out restores every limit it set, newest first.  Without
threadpoolctl the context does nothing.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Iterator

__all__ = ["single_threaded", "thread_limits"]

_LOCK = threading.Lock()
_STATE: dict[str, object] = {
    "pid": None, "modules": -1, "controller": None, "depth": 0, "limiters": [],
}  # fmt: skip


def _controller():
    """The process's ThreadpoolController (``None`` without threadpoolctl) and whether it was
    built anew (first use, a forked child, or modules imported since it was built)."""
    if _STATE["pid"] != os.getpid():  # first use, or a forked child: its own libraries and count
        _STATE.update(pid=os.getpid(), modules=-1, controller=None, depth=0, limiters=[])
    if _STATE["modules"] == len(sys.modules):
        return _STATE["controller"], False
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        controller = None
    else:
        controller = ThreadpoolController()
    _STATE.update(modules=len(sys.modules), controller=controller)
    return controller, True


@contextlib.contextmanager
def single_threaded() -> Iterator[None]:
    """Run the block with every BLAS and OpenMP pool of the process limited to one thread."""
    with _LOCK:
        controller, built = _controller()
        limiters: list = _STATE["limiters"]  # type: ignore[assignment]
        if controller is not None and (_STATE["depth"] == 0 or built):
            limiters.append(controller.limit(limits=1))  # a library loaded since: limited too
        _STATE["depth"] = int(_STATE["depth"]) + 1
    try:
        yield
    finally:
        with _LOCK:
            _STATE["depth"] = int(_STATE["depth"]) - 1
            if _STATE["depth"] == 0:
                limiters = _STATE["limiters"]  # type: ignore[assignment]
                while limiters:  # newest first: each restores what it found
                    limiters.pop().restore_original_limits()


def thread_limits() -> dict[str, int]:
    """``{library: threads}`` of the BLAS and OpenMP pools loaded now (for tests and benchmarks)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
        return {}
    return {info["filepath"]: int(info["num_threads"]) for info in threadpool_info()}
