"""Monte Carlo ensembles in chunks of paths, each chunk an independent task.

Why chunks: an ensemble of many Euler--Maruyama paths is the largest single
computation of the noise experiments; cut into chunks of ``chunk_paths``
paths, it spreads over the cores of a laptop or the workers of a cluster
(:func:`kalman.runtime.tasks.run_tasks`).  Chunk ``k`` draws from its own
seed, ``chunk_seeds(seed, chunks)[k]``, and the endpoints are stacked in
chunk order, so the ensemble is the same whatever runs the chunks and in
whatever order they finish.  It depends on ``chunk_paths`` (the chunking is
part of the experiment's specification), not on the scheduler.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from kalman.errors import ParameterError
from kalman.runtime.tasks import Scheduler, chunk_seeds, run_tasks
from kalman.stochastic.ensembles import Ensemble

__all__ = ["chunk_sizes", "chunked_ensemble"]


def chunk_sizes(n_paths: int, chunk_paths: int) -> tuple[int, ...]:
    """Sizes of the chunks: ``chunk_paths`` each, the last one the remainder.

    Examples
    --------
    >>> chunk_sizes(250, 100)
    (100, 100, 50)
    """
    for name, value in (("n_paths", n_paths), ("chunk_paths", chunk_paths)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ParameterError(f"{name}: must be a positive integer, got {value!r}")
    full, rest = divmod(int(n_paths), int(chunk_paths))
    return (int(chunk_paths),) * full + ((rest,) if rest else ())


def _chunk(task: tuple[Callable[..., Ensemble], int, int]) -> Ensemble:
    sample, n, seed = task
    return sample(n_paths=n, seed=seed)


def chunked_ensemble(
    sample: Callable[..., Ensemble],
    n_paths: int,
    seed: int,
    *,
    chunk_paths: int = 250,
    scheduler: str | Scheduler | None = None,
) -> Ensemble:
    """``n_paths`` paths of ``sample(n_paths=..., seed=...)``, drawn in independent chunks.

    Parameters
    ----------
    sample : callable
        ``sample(n_paths=n, seed=s) -> Ensemble``, e.g.
        ``functools.partial(kalman.euler_maruyama, system, control, ...)`` or
        ``functools.partial(setting.ensemble, True, D)`` (noise of intensity ``D``).
    n_paths : int
        Total number of paths.
    seed : int
        The run's seed; chunk ``k`` uses ``chunk_seeds(seed, chunks)[k]``.
    chunk_paths : int
        Paths per chunk.
    scheduler : str, Scheduler or None
        Where the chunks run (see :mod:`kalman.runtime.tasks`).

    Returns
    -------
    Ensemble
        The chunks' endpoints (and stored paths) stacked in chunk order, with
        ``seed`` the run's seed.
    """
    sizes = chunk_sizes(n_paths, chunk_paths)
    seeds = chunk_seeds(seed, len(sizes))
    tasks = [(sample, n, s) for n, s in zip(sizes, seeds)]
    parts = run_tasks(_chunk, tasks, scheduler=scheduler, description="paths").results
    first = parts[0]
    return dataclasses.replace(
        first,
        endpoints=np.concatenate([p.endpoints for p in parts], axis=0),
        paths=np.concatenate([p.paths for p in parts], axis=1),
        seed=int(seed),
    )
