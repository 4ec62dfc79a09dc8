"""Independent work items run in-process, on this machine's cores, or on a Dask cluster.

Why one small module: every long computation of the project (the claims, the
points of a sweep, the chunks of a Monte Carlo ensemble, the figures' data) is
a list of independent items.  :func:`run_tasks` maps a function over such a
list and returns the results *in the order of the items*, whatever ran them
and whatever order they finished in, so a report built from them is
byte-identical under any scheduler.  Randomness is made independent of the
schedule too: :func:`chunk_seeds` derives one seed per chunk from the run's
seed (NumPy's ``SeedSequence.spawn``), so chunk ``k`` draws the same numbers
wherever and whenever it runs.

Schedulers (:func:`parse_scheduler`):

- ``None`` (the default): a plain loop in this process; Dask is not needed.
- ``"local"``: a ``distributed.LocalCluster`` of one single-threaded worker
  process per core, started for the run and closed after it.
- ``"tcp://HOST:PORT"``: an existing ``dask scheduler``, with its workers.
  It is probed before any work (:func:`check_scheduler`): an address where
  nothing listens fails at once, one that sends no Dask handshake within
  :data:`CONNECT_SECONDS` fails then, and a peer that answers in another
  protocol is named as not a Dask scheduler.

The distributed schedulers need the optional extra ``dask``.  Progress goes to
standard error: a tqdm bar redrawn in place on a terminal; anywhere else (a
log, a pipe, a CI job) a plain line such as ``kalman: claims 12/32 after 40 s``
every :data:`PROGRESS_SECONDS`, once a run has lasted that long, so a short run
prints nothing (:class:`ProgressLine`).
"""

from __future__ import annotations

import contextlib
import functools
import os
import re
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TextIO

import numpy as np

from kalman.errors import ParameterError

__all__ = [
    "PROGRESS_SECONDS",
    "WORKER_EXIT_SECONDS",
    "ProgressLine",
    "Scheduler",
    "TaskRun",
    "check_scheduler",
    "chunk_seeds",
    "parse_scheduler",
    "progress_bar",
    "run_tasks",
]

#: how long a scheduler address may take to accept a connection, and then to answer as Dask
CONNECT_SECONDS = 4.0

_ADDRESS = re.compile(r"^tcp://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):(\d{1,5})$")


@dataclass(frozen=True)
class Scheduler:
    """Where :func:`run_tasks` runs its items.

    Attributes
    ----------
    address : str or None
        ``None`` for in-process, ``"local"`` for a LocalCluster, or a
        ``tcp://HOST:PORT`` scheduler address.
    """

    address: str | None = None

    @property
    def distributed(self) -> bool:
        """Whether the items go to Dask workers."""
        return self.address is not None


def parse_scheduler(text: str | Scheduler | None) -> Scheduler:
    """Validate a ``--scheduler`` value: ``None``, ``"local"`` or ``"tcp://HOST:PORT"``.

    Raises
    ------
    ParameterError
        For any other text, naming the argument.

    Examples
    --------
    >>> parse_scheduler("tcp://127.0.0.1:8786").address
    'tcp://127.0.0.1:8786'
    >>> parse_scheduler(None).distributed
    False
    """
    if text is None or isinstance(text, Scheduler):
        return text or Scheduler()
    text = str(text).strip()
    if text == "local":
        return Scheduler("local")
    match = _ADDRESS.match(text)
    if match is None or not 0 < int(match.group(2)) < 65536:
        raise ParameterError(f"--scheduler: expected 'local' or tcp://HOST:PORT, got {text!r}")
    return Scheduler(text)


def chunk_seeds(seed: int, count: int) -> tuple[int, ...]:
    """``count`` independent 64-bit seeds derived from ``seed``, one per chunk.

    Chunk ``k`` always gets the same seed for the same ``(seed, count)``,
    whatever runs it: the seeds are ``SeedSequence(seed).spawn(count)``, each
    reduced to one ``uint64`` word.

    Examples
    --------
    >>> chunk_seeds(1, 3) == chunk_seeds(1, 3)
    True
    >>> len(set(chunk_seeds(1, 100)))
    100
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ParameterError(f"seed: must be a non-negative integer, got {seed!r}")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise ParameterError(f"count: must be a non-negative integer, got {count!r}")
    children = np.random.SeedSequence(int(seed)).spawn(int(count))
    return tuple(int(c.generate_state(1, dtype=np.uint64)[0]) for c in children)


@dataclass(frozen=True)
class TaskRun:
    """The results of :func:`run_tasks`, in item order, and where they ran.

    Attributes
    ----------
    results : tuple
        ``function(item)`` for each item, in the order of the items.
    workers : tuple of str
        The sorted addresses of the Dask workers that ran at least one item;
        empty for an in-process run.
    scheduler : Scheduler
        The scheduler used.
    """

    results: tuple[Any, ...]
    workers: tuple[str, ...]
    scheduler: Scheduler


#: seconds a worker of ``--scheduler local`` is given to exit when the run ends
WORKER_EXIT_SECONDS = 60.0

#: seconds a run lasts before a plain progress line is printed, and between two lines
PROGRESS_SECONDS = 10.0


class ProgressLine:
    """Progress as plain lines on a stream that is not a terminal (a log, a pipe).

    Nothing is printed during the first ``every`` seconds; after that a line
    such as ``kalman: claims 12/32 after 40 s`` at ``every``, ``2 every``,
    ``4 every`` ... seconds apart, at most ``6 every`` (from a background
    thread, so a run of a few long steps is reported too), and one line when
    the run ends, ``kalman: claims 32/32 done in 95 s``.  A run shorter than
    ``every`` prints nothing.

    Parameters
    ----------
    total : int
        The number of steps.
    description : str
        What is counted (``claims``, ``figures``, the name of a sweep).
    stream : text stream
        Where the lines go (standard error).
    every : float
        Seconds before the first line and between two lines (default
        :data:`PROGRESS_SECONDS`).
    """

    def __init__(
        self, total: int, description: str, stream: TextIO, every: float = PROGRESS_SECONDS
    ) -> None:
        self.total, self.description, self.stream, self.every = (
            int(total),
            description,
            stream,
            every,
        )
        self._start = time.monotonic()
        self._done = 0
        self._spoke = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._beat, name="kalman-progress", daemon=True)
        self._thread.start()

    def _say(self, text: str) -> None:
        with self._lock:
            print(f"kalman: {self.description} {self._done}/{self.total} {text}", file=self.stream)
            with contextlib.suppress(OSError, ValueError):
                self.stream.flush()
            self._spoke = True

    def _beat(self) -> None:
        wait = self.every  # then twice as long each time, up to six times as long
        while not self._stop.wait(wait):
            self._say(f"after {time.monotonic() - self._start:.0f} s")
            wait = min(2 * wait, 6 * self.every)

    def update(self, n: int = 1) -> None:
        """Count ``n`` more steps done."""
        with self._lock:
            self._done += n

    def close(self) -> None:
        """Stop the lines; say how long a run that printed any took."""
        if self._stop.is_set():
            return
        self._stop.set()
        self._thread.join()
        if self._spoke:
            self._say(f"done in {time.monotonic() - self._start:.0f} s")


def progress_bar(total: int, description: str, stream: TextIO | None = None):
    """Progress of ``total`` steps on ``stream`` (standard error).

    A tqdm bar on a terminal (when tqdm is installed); otherwise a
    :class:`ProgressLine`, which prints a plain line now and then once the run
    has lasted :data:`PROGRESS_SECONDS`.  Either has ``update(n)`` and ``close()``.
    """
    stream = sys.stderr if stream is None else stream
    live = bool(getattr(stream, "isatty", lambda: False)())
    if live:
        try:
            from tqdm import tqdm
        except ImportError:  # the bar is cosmetic; tqdm is an optional extra
            pass
        else:
            return tqdm(total=total, desc=description, file=stream, leave=False)
    return ProgressLine(total, description, stream)


def _on_worker(function: Callable[[Any], Any], item: Any) -> tuple[Any, str]:
    """Run one item on a Dask worker and report which worker ran it."""
    from distributed import get_worker

    return function(item), get_worker().address


@contextlib.contextmanager
def _client(scheduler: Scheduler) -> Iterator[Any]:
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError(
            "--scheduler: needs dask.distributed: pip install 'kalman[dask]'"
        ) from None
    if scheduler.address == "local":
        cluster = LocalCluster(
            n_workers=os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",  # this machine only
            dashboard_address=None,
        )
        try:
            with Client(cluster) as client:
                yield client
        finally:
            # each worker process is given time to exit on its own: the cluster's own close
            # allows 4 s, after which it kills the process with a warning on a loaded machine
            for nanny in list(cluster.workers.values()):
                with contextlib.suppress(Exception):
                    cluster.sync(nanny.close, timeout=WORKER_EXIT_SECONDS)
            cluster.close()
        return
    check_scheduler(scheduler.address)
    try:
        client = Client(scheduler.address, timeout=CONNECT_SECONDS)
    except TimeoutError:  # it listens, but no Dask handshake came back in time
        raise ParameterError(
            f"--scheduler: {scheduler.address} accepts connections but did not answer as a Dask "
            f"scheduler within {CONNECT_SECONDS:g} s"
        ) from None
    except Exception as exc:  # another protocol: garbage frames, huge lengths, a closed line
        raise ParameterError(
            f"--scheduler: {scheduler.address} is not a Dask scheduler "
            f"(its answer is not the Dask protocol: {type(exc).__name__})"
        ) from None
    with client:
        yield client


#: the largest first message of a Dask scheduler's handshake (it is a few hundred bytes)
_LARGEST_HANDSHAKE = 2**20


def check_scheduler(address: str) -> None:
    """Refuse, within :data:`CONNECT_SECONDS`, an address that is not a Dask scheduler.

    Dask's own client waits for a scheduler's handshake without a time limit,
    so the address is probed first: nothing listening (connection refused,
    unknown host, no answer) fails at once; a peer that accepts but sends no
    handshake fails after :data:`CONNECT_SECONDS`; a peer whose first bytes
    are not a Dask message (an HTTP server, say) is named as not a Dask
    scheduler.  A scheduler on the address logs the probe as a connection
    closed before its handshake completed.

    Raises
    ------
    ParameterError
        Saying which of these it is, naming the address.
    """
    match = _ADDRESS.match(address)
    if match is None:
        raise ParameterError(f"--scheduler: expected tcp://HOST:PORT, got {address!r}")
    host, port = match.group(1).strip("[]"), int(match.group(2))
    try:
        connection = socket.create_connection((host, port), timeout=CONNECT_SECONDS)
    except socket.gaierror:
        raise ParameterError(f"--scheduler: {address}: unknown host {host!r}") from None
    except ConnectionRefusedError:
        raise ParameterError(
            f"--scheduler: nothing listens at {address} (connection refused); "
            "is the Dask scheduler running?"
        ) from None
    except OSError as exc:
        raise ParameterError(
            f"--scheduler: no answer from {address} within {CONNECT_SECONDS:g} s "
            f"({exc.strerror or type(exc).__name__})"
        ) from None
    with connection:
        first = b""
        try:
            while len(first) < 8 and (chunk := connection.recv(8 - len(first))):
                first += chunk
        except TimeoutError:
            raise ParameterError(
                f"--scheduler: {address} accepts connections but sent no Dask handshake within "
                f"{CONNECT_SECONDS:g} s; is it a Dask scheduler?"
            ) from None
        except OSError as exc:
            raise ParameterError(f"--scheduler: {address}: {exc.strerror or exc}") from None
    if len(first) < 8:
        raise ParameterError(
            f"--scheduler: {address} is not a Dask scheduler (it closed the connection "
            "without a Dask handshake)"
        )
    (size,) = struct.unpack("<Q", first)
    if not 0 < size <= _LARGEST_HANDSHAKE:
        raise ParameterError(
            f"--scheduler: {address} is not a Dask scheduler (it answered {first!r}, "
            "which does not start a Dask message)"
        )


def run_tasks(
    function: Callable[[Any], Any],
    items: Sequence[Any],
    *,
    scheduler: str | Scheduler | None = None,
    description: str = "tasks",
    stream: TextIO | None = None,
) -> TaskRun:
    """``function(item)`` for every item, in item order, on the chosen scheduler.

    Parameters
    ----------
    function : callable
        A function of one item; for Dask it and its items must pickle
        (cloudpickle), and its module must be importable on the workers.
    items : sequence
        The independent work items.
    scheduler : str, Scheduler or None
        See the module docstring; ``None`` runs in this process.
    description : str
        The progress bar's label.
    stream : text stream, optional
        Where the progress bar goes (default: standard error).

    Returns
    -------
    TaskRun
        The results in item order, whatever order the tasks finished in.

    Raises
    ------
    ParameterError
        For a bad scheduler, a missing ``dask`` extra or an unreachable address.
    Exception
        Whatever ``function`` raised for the first failing item.
    """
    scheduler = parse_scheduler(scheduler)
    items = list(items)
    bar = progress_bar(len(items), description, stream)
    try:
        if not scheduler.distributed:
            results = []
            for item in items:
                results.append(function(item))
                bar.update(1)
            return TaskRun(tuple(results), (), scheduler)
        from distributed import as_completed

        with _client(scheduler) as client:
            futures = client.map(functools.partial(_on_worker, function), items, pure=False)
            index = {f.key: k for k, f in enumerate(futures)}
            done: list[Any] = [None] * len(items)
            for future in as_completed(futures):
                done[index[future.key]] = future.result()
                bar.update(1)
        results = tuple(r for r, _ in done)
        workers = tuple(sorted({w for _, w in done}))
        return TaskRun(results, workers, scheduler)
    finally:
        bar.close()
