"""Euler--Maruyama ensembles of a control system with additive noise on some states.

Rotational noise replaces the orientation equation of a swimmer (as in Moreau
et al. 2021) by the stochastic differential equation ``d theta = f_theta dt +
sqrt(D) dW``.  :func:`euler_maruyama` integrates any
:class:`~kalman.systems.system.ControlSystem` with independent Wiener noise of
intensity ``D_i`` added to the named states, for many paths at once:

* the time grid splits every segment between control discontinuities into
  equal steps no longer than ``max_step``;
* the normal variates are drawn with ``numpy.random.default_rng(seed)`` in
  blocks of steps, in the order ``(step, noisy state, path)``, so a run is
  reproducible and does not depend on the block size;
* the update ``z + h f(t, z, u) + sqrt(D h) xi`` is printed once as source text
  (:mod:`kalman.codegen.kernels`) and loaded by the one generator
  (:func:`kalman.codegen.modules.step_kernel`), run by numba (a dependency on
  CPython) or by NumPy (the fallback).  Both evaluate the same text in the same
  order, and ``cos``/``sin`` come from one shared polynomial kernel
  (:func:`kalman.codegen.modules.cos_sin`), so the two backends give
  bit-identical results for the same seed;
* the memory a run needs is estimated before anything is allocated
  (:func:`memory_estimate`), and a run above :data:`MEMORY_LIMIT` is refused.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import Literal

import numpy as np

from kalman.codegen.kernels import (
    KernelProgram,
    kernel_program,
    kernel_source,
    numba_available,
    step_kernel,
)
from kalman.errors import ModelError, ParameterError
from kalman.runtime.compile_lock import locked_first_call
from kalman.simulation.controls import Control, as_control
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "BLOCK_VARIATES",
    "MEMORY_LIMIT",
    "STEP_SLACK",
    "Backend",
    "Ensemble",
    "StepHalving",
    "euler_maruyama",
    "memory_estimate",
    "positive_int",
    "step_halving",
]

#: normal variates drawn per block (the block holds whole steps)
BLOCK_VARIATES = 1 << 16

#: relative slack when counting steps, so a segment of exactly ``k max_step`` gets ``k`` steps
STEP_SLACK = 1e-12

Backend = Literal["auto", "numba", "numpy"]


#: largest number of bytes a single ensemble may need (arrays of the run together)
MEMORY_LIMIT = 2 * 1024**3

# ---------------------------------------------------------------------------
# time grid and inputs
# ---------------------------------------------------------------------------


def _controls(system: ControlSystem, control: object) -> tuple[Control, ...]:
    items = tuple(control) if isinstance(control, (list, tuple)) else (control,)
    if len(items) != len(system.controls):
        raise ModelError(
            f"control: {system.name} has {len(system.controls)} control(s), got {len(items)}"
        )
    return tuple(as_control(c) for c in items)


@dataclass(frozen=True)
class _Grid:
    """Step boundaries, step lengths and the control on each step."""

    times: np.ndarray  # (N + 1,)
    controls: np.ndarray  # (N, m)

    @property
    def steps(self) -> np.ndarray:
        return np.diff(self.times)


def _segments(
    controls: tuple[Control, ...], t0: float, tf: float, max_step: float, split: int
) -> list[tuple[float, float, float]]:
    """``(a, b, steps)`` for each segment between control discontinuities (``steps`` a float)."""
    inside = sorted({d for c in controls for d in c.discontinuities() if t0 < d < tf})
    ends = (t0, *inside, tf)
    out = []
    for a, b in pairwise(ends):
        ratio = (b - a) / max_step * (1 - STEP_SLACK)
        steps = max(1.0, float(math.ceil(ratio)) if math.isfinite(ratio) else math.inf) * split
        out.append((a, b, steps))
    return out


def _grid(segments: list[tuple[float, float, float]], controls: tuple[Control, ...]) -> _Grid:
    """Equal steps on each segment (sizes from :func:`_segments`), the control from inside."""
    times, where = [], []
    for a, b, steps in segments:
        count = int(steps)
        local = a + (b - a) * np.arange(count) / count
        times.append(local)
        where.append(np.maximum(local, np.nextafter(a, b)))  # the control from inside
    points = np.concatenate(where)
    values = np.zeros((points.size, len(controls)))
    for i, c in enumerate(controls):
        values[:, i] = np.asarray(c(points), dtype=float)
    return _Grid(np.append(np.concatenate(times), segments[-1][1]), values)


def memory_estimate(
    n_steps: float,
    n_paths: int,
    n_states: int,
    n_noisy: int,
    n_controls: int,
    *,
    store_every: int = 0,
    draws_per_step: int = 1,
) -> float:
    """Bytes held at once by an ensemble of ``n_paths`` paths over ``n_steps`` steps.

    Counts the time grid (times, sample points, steps, controls and noise
    amplitudes, with their temporaries), the states of all paths, one block of
    normal draws and, when ``store_every > 0``, the stored samples (kept in a
    list and then stacked, so twice).  An upper estimate of the arrays only:
    the interpreter and the libraries come on top.
    """
    word = 8.0
    grid = word * (n_steps + 1) * 4 + word * n_steps * (n_controls + n_noisy) * 2
    states = word * n_states * n_paths * 3
    per_step = max(1, n_noisy * n_paths * draws_per_step)
    draws = word * max(1, BLOCK_VARIATES // per_step) * per_step * 2
    stored = 0.0
    if store_every:
        stored = word * (n_steps // store_every + 2) * n_paths * n_states * 2
    return grid + states + draws + stored


def _check_memory(setup: _Setup, segments, n_paths: int, store_every: int, draws: int) -> None:
    """Refuse, in one line, a run whose :func:`memory_estimate` exceeds :data:`MEMORY_LIMIT`."""
    n_steps = sum(steps for _, _, steps in segments)
    need = memory_estimate(
        n_steps,
        n_paths,
        setup.system.dimension,
        len(setup.noisy_index),
        len(setup.controls),
        store_every=store_every,
        draws_per_step=draws,
    )
    if need > MEMORY_LIMIT:
        stored = f", store_every={store_every}" if store_every else ""
        raise ParameterError(
            f"n_paths, max_step, store_every: the run needs about {need / 1024**3:.3g} GiB "
            f"({n_paths} paths x {n_steps:.4g} steps{stored}), more than the limit of "
            f"{MEMORY_LIMIT / 1024**3:.3g} GiB; use fewer paths, a larger max_step or store_every"
        )


def positive_int(name: str, value: object, minimum: int = 1) -> int:
    """``value`` as an ``int >= minimum``, or a :class:`ParameterError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _diffusions(noisy: tuple[str, ...], diffusion: object) -> tuple[float, ...]:
    if isinstance(diffusion, Mapping):
        extra = sorted(set(diffusion) - set(noisy))
        if extra or set(noisy) - set(diffusion):
            raise ParameterError(f"diffusion: needs exactly the keys {list(noisy)}, got {extra}")
        values = tuple(numeric_parameter(f"diffusion[{n}]", diffusion[n]) for n in noisy)
    else:
        values = (numeric_parameter("diffusion", diffusion),) * len(noisy)
    if any(v < 0 for v in values):
        raise ParameterError(f"diffusion: must be >= 0, got {values}")
    return values


# ---------------------------------------------------------------------------
# ensembles
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Ensemble:
    """Endpoints (and optionally sampled paths) of an Euler--Maruyama ensemble.

    Attributes
    ----------
    states : tuple of str
        State names, the column order of ``endpoints`` and ``paths``.
    endpoints : numpy.ndarray
        ``(n_paths, n)``, the states at ``t_final``.
    times : numpy.ndarray
        ``(k,)``, times at which ``paths`` are stored (empty if none).
    paths : numpy.ndarray
        ``(k, n_paths, n)``, the states at ``times``.
    t_final : float
    n_steps : int
        Number of Euler--Maruyama steps.
    noisy : tuple of str
        States that receive noise.
    diffusion : tuple of float
        ``D`` of each noisy state.
    seed : int
    backend : str
        ``"numba"`` or ``"numpy"`` (same results either way).
    """

    states: tuple[str, ...]
    endpoints: np.ndarray
    times: np.ndarray
    paths: np.ndarray
    t_final: float
    n_steps: int
    noisy: tuple[str, ...]
    diffusion: tuple[float, ...]
    seed: int
    backend: str

    def _index(self, name: str) -> int:
        if name not in self.states:
            raise ModelError(f"name: unknown state {name!r} (states are {', '.join(self.states)})")
        return self.states.index(name)

    def component(self, name: str) -> np.ndarray:
        """The endpoints of the state called ``name``, shape ``(n_paths,)``."""
        return self.endpoints[:, self._index(name)]

    def positions(self, names: Sequence[str] = ("x", "y")) -> np.ndarray:
        """Endpoints of the named states, shape ``(n_paths, len(names))``."""
        return self.endpoints[:, [self._index(n) for n in names]]

    def path_component(self, name: str) -> np.ndarray:
        """Stored samples of one state, shape ``(len(times), n_paths)``."""
        return self.paths[:, :, self._index(name)]


def _resolve_backend(backend: str) -> str:
    if backend not in ("auto", "numba", "numpy"):
        raise ParameterError(f"backend: must be 'auto', 'numba' or 'numpy', got {backend!r}")
    if backend == "numba" and not numba_available():
        raise ParameterError(
            "backend: 'numba' requested but numba is not installed (it installs on CPython only)"
        )
    if backend == "auto":
        return "numba" if numba_available() else "numpy"
    return backend


@dataclass(frozen=True)
class _Setup:
    system: ControlSystem
    controls: tuple[Control, ...]
    z0: np.ndarray
    t0: float
    tf: float
    noisy_index: tuple[int, ...]
    diffusion: tuple[float, ...]
    program: KernelProgram


def _setup(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    noisy: str | Sequence[str],
    diffusion: object,
) -> _Setup:
    if not isinstance(system, ControlSystem):
        raise ModelError(f"system: must be a ControlSystem, got {type(system).__name__}")
    controls = _controls(system, control)
    start = np.array([numeric_parameter("z0", v) for v in np.ravel(z0)], dtype=float)
    if start.size != system.dimension:
        raise ModelError(f"z0: needs {system.dimension} values, got {start.size}")
    if isinstance(t_span, (str, bytes)) or not isinstance(t_span, Sequence) or len(t_span) != 2:
        raise ParameterError(f"t_span: must be a pair (t0, tf), got {t_span!r}")
    t0, tf = (numeric_parameter("t_span", v) for v in t_span)
    if not t0 < tf:
        raise ParameterError(f"t_span: must be increasing (t0 < tf), got ({t0}, {tf})")
    names = (noisy,) if isinstance(noisy, str) else tuple(noisy)
    if not names or len(set(names)) != len(names):
        raise ModelError(f"noisy: must name distinct states, got {names!r}")
    index = system.state_indices(names)
    values = system.parameter_values(parameters)
    return _Setup(
        system,
        controls,
        start,
        t0,
        tf,
        index,
        _diffusions(names, diffusion),
        kernel_program(system, values),
    )


def _run(
    setup: _Setup,
    grid: _Grid,
    *,
    n_paths: int,
    seed: int,
    draws_per_step: int,
    store_every: int,
    backend: str,
    block_steps: int | None,
) -> Ensemble:
    """The Euler--Maruyama loop over blocks; each step sums ``draws_per_step`` normal draws."""
    system, n, m = setup.system, setup.system.dimension, len(setup.noisy_index)
    source = kernel_source(
        setup.program, n, len(setup.controls), setup.noisy_index, vectorised=backend == "numpy"
    )
    kernel = step_kernel(source, backend)
    if backend == "numba":  # compiled at its first call: one process compiles, the others load
        kernel = locked_first_call(kernel)
    steps, n_steps = grid.steps, grid.steps.size
    amp = np.sqrt(np.outer(steps / draws_per_step, np.asarray(setup.diffusion)))
    amp = amp.reshape(n_steps, m)
    params = np.array(setup.program.parameters, dtype=float)
    per_step = max(1, m * n_paths * draws_per_step)
    block = block_steps if block_steps is not None else max(1, BLOCK_VARIATES // per_step)
    stops = set(range(block, n_steps, block)) | {n_steps}
    if store_every:
        stops |= set(range(store_every, n_steps, store_every))
    rng = np.random.default_rng(seed)
    Z = np.ascontiguousarray(np.repeat(setup.z0[:, None], n_paths, axis=1))
    stored_t, stored = ([grid.times[0]], [Z.T.copy()]) if store_every else ([], [])
    start = 0
    for stop in sorted(stops):
        count = stop - start
        draws = rng.standard_normal((count, draws_per_step, m, n_paths))
        xi = draws[:, 0] if draws_per_step == 1 else draws.sum(axis=1)
        kernel(
            Z,
            np.ascontiguousarray(xi),
            np.ascontiguousarray(grid.times[start:stop]),
            np.ascontiguousarray(steps[start:stop]),
            np.ascontiguousarray(grid.controls[start:stop]),
            np.ascontiguousarray(amp[start:stop]),
            params,
        )
        if store_every and (stop % store_every == 0 or stop == n_steps):
            stored_t.append(grid.times[stop])
            stored.append(Z.T.copy())
        start = stop
    paths = np.array(stored, dtype=float).reshape(len(stored), n_paths, n)
    return Ensemble(
        states=tuple(s.name for s in system.states),
        endpoints=Z.T.copy(),
        times=np.array(stored_t, dtype=float),
        paths=paths,
        t_final=setup.tf,
        n_steps=n_steps,
        noisy=tuple(system.states[i].name for i in setup.noisy_index),
        diffusion=setup.diffusion,
        seed=seed,
        backend=backend,
    )


def _sampling(n_paths: object, seed: object, max_step: object) -> tuple[int, int, float]:
    """Validated ``n_paths >= 1``, ``seed >= 0`` and ``max_step > 0``."""
    max_step = numeric_parameter("max_step", max_step)
    if max_step <= 0:
        raise ParameterError(f"max_step: must be positive, got {max_step!r}")
    return positive_int("n_paths", n_paths), positive_int("seed", seed, 0), max_step


def euler_maruyama(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    noisy: str | Sequence[str],
    diffusion: float | Mapping[str, float],
    n_paths: int,
    seed: int,
    max_step: float,
    store_every: int = 0,
    backend: Backend = "auto",
    block_steps: int | None = None,
) -> Ensemble:
    """Euler--Maruyama paths of ``dz = f(t, z, u(t)) dt + sum_i sqrt(D_i) e_i dW_i``.

    For the swimmer in shear this is ``d theta = f_theta dt + sqrt(D) dW``
    (noise on ``theta`` only).  The noise is additive, so the Ito and
    Stratonovich readings coincide and Euler--Maruyama converges to both.

    Parameters
    ----------
    system : ControlSystem
        The drift ``f``.
    control : control, number, callable, or sequence of them
        One control per input, coerced with :func:`kalman.simulation.simulate.as_control`.
    z0 : sequence of float
        Initial state (the same for every path).
    t_span : (float, float)
        ``(t0, tf)``.
    parameters : Mapping[str, float]
        Parameter values by name.
    noisy : str or sequence of str
        Names of the states that receive independent noise.
    diffusion : float or Mapping[str, float]
        ``D >= 0``, one value for all noisy states or one per name.
    n_paths : int
        Number of independent paths.
    seed : int
        Seed of ``numpy.random.default_rng``.
    max_step : float
        Largest step; each segment between control discontinuities is split
        into the fewest equal steps not longer than this.
    store_every : int
        Keep the states every ``store_every`` steps (and at both ends) in
        ``paths``; ``0`` keeps the endpoints only.
    backend : {"auto", "numba", "numpy"}
        ``"auto"`` uses numba when it is installed; results are identical.
    block_steps : int, optional
        Steps per block of random draws (default: about ``BLOCK_VARIATES``
        variates); results do not depend on it.

    Returns
    -------
    Ensemble
    """
    setup = _setup(system, control, z0, t_span, parameters, noisy, diffusion)
    n_paths, seed, max_step = _sampling(n_paths, seed, max_step)
    store_every = positive_int("store_every", store_every, 0)
    if block_steps is not None:
        block_steps = positive_int("block_steps", block_steps)
    segments = _segments(setup.controls, setup.t0, setup.tf, max_step, 1)
    _check_memory(setup, segments, n_paths, store_every, 1)
    grid = _grid(segments, setup.controls)
    return _run(
        setup,
        grid,
        n_paths=n_paths,
        seed=seed,
        draws_per_step=1,
        store_every=store_every,
        backend=_resolve_backend(backend),
        block_steps=block_steps,
    )


@dataclass(frozen=True)
class StepHalving:
    """Two ensembles on one Brownian path per realisation, with steps ``h`` and ``h/2``.

    ``coarse`` sums the two half-step increments that ``fine`` uses, so the
    difference of any statistic between them is the time-step effect alone
    (plus a Monte Carlo error far smaller than that of the statistic itself).
    """

    coarse: Ensemble
    fine: Ensemble


def step_halving(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    noisy: str | Sequence[str],
    diffusion: float | Mapping[str, float],
    n_paths: int,
    seed: int,
    max_step: float,
    backend: Backend = "auto",
) -> StepHalving:
    """Euler--Maruyama with steps ``h`` (at most ``max_step``) and ``h/2`` on shared noise.

    Arguments as for :func:`euler_maruyama`.  The random stream differs from
    that of :func:`euler_maruyama` with the same seed (two draws per coarse step).
    """
    setup = _setup(system, control, z0, t_span, parameters, noisy, diffusion)
    n_paths, seed, max_step = _sampling(n_paths, seed, max_step)
    backend = _resolve_backend(backend)
    options = dict(n_paths=n_paths, seed=seed, store_every=0, backend=backend, block_steps=None)
    coarse_segments = _segments(setup.controls, setup.t0, setup.tf, max_step, 1)
    fine_segments = _segments(setup.controls, setup.t0, setup.tf, max_step, 2)
    _check_memory(setup, fine_segments, n_paths, 0, 1)
    coarse, fine = _grid(coarse_segments, setup.controls), _grid(fine_segments, setup.controls)
    return StepHalving(
        coarse=_run(setup, coarse, draws_per_step=2, **options),
        fine=_run(setup, fine, draws_per_step=1, **options),
    )
