"""The noise experiment of ``fig:amplification``: spreads with and without a square-wave flow.

:func:`square_wave` is the flow of ``eq:noisy_flow``; :class:`NoiseSetting`
holds a system, its start, horizon and step; :func:`amplification_table` runs
the ensembles of :mod:`kalman.stochastic.ensembles` on common random numbers for
several ``D`` and measures the time-step effect by step halving.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from kalman.errors import ParameterError
from kalman.simulation.controls import PiecewiseConstant
from kalman.stochastic.ensembles import (
    STEP_SLACK,
    Ensemble,
    StepHalving,
    euler_maruyama,
    positive_int,
    step_halving,
)
from kalman.stochastic.spread import Spread, SpreadRatio, spread, spread_ratio
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "HALVING_SEED_OFFSET",
    "AmplificationRow",
    "AmplificationTable",
    "NoiseSetting",
    "amplification_table",
    "square_wave",
]


def square_wave(
    t_end: float, half_period: float = math.pi, amplitude: float = 1.0
) -> PiecewiseConstant:
    """The flow of ``eq:noisy_flow``: ``+amplitude`` then ``-amplitude``, each for ``half_period``.

    Breaks at ``0, half_period, 2 half_period, ...`` up to the first one at or after ``t_end``.
    """
    t_end, half = numeric_parameter("t_end", t_end), numeric_parameter("half_period", half_period)
    if t_end <= 0 or half <= 0:
        raise ParameterError(f"t_end, half_period: must be positive, got {t_end}, {half}")
    pieces = max(1, math.ceil(t_end / half * (1 - STEP_SLACK)))
    a = numeric_parameter("amplitude", amplitude)
    return PiecewiseConstant(
        tuple(k * half for k in range(pieces + 1)),
        tuple(a if k % 2 == 0 else -a for k in range(pieces)),
    )


@dataclass(frozen=True)
class NoiseSetting:
    """The set-up of ``fig:amplification``: sphere, flow, start, horizon, step.

    Attributes
    ----------
    system : ControlSystem
    parameters : Mapping[str, float]
    z0 : tuple of float
    t_end : float
    flow : PiecewiseConstant
        ``eq:noisy_flow`` on ``[0, t_end]``.
    still : PiecewiseConstant
        Zero on the same breaks (no flow), so both share one time grid.
    max_step : float
    """

    system: ControlSystem
    parameters: Mapping[str, float]
    z0: tuple[float, ...]
    t_end: float
    flow: PiecewiseConstant
    still: PiecewiseConstant
    max_step: float

    def _run(self, simulate, with_flow: bool, diffusion: float, n_paths: int, seed: int, **options):
        """``simulate`` (:func:`euler_maruyama` or :func:`step_halving`) of this setting."""
        return simulate(
            self.system,
            self.flow if with_flow else self.still,
            self.z0,
            (0.0, self.t_end),
            self.parameters,
            noisy="theta",
            diffusion=diffusion,
            n_paths=n_paths,
            seed=seed,
            max_step=self.max_step,
            **options,
        )

    def ensemble(
        self, with_flow: bool, diffusion: float, n_paths: int, seed: int, **options: object
    ) -> Ensemble:
        """:func:`euler_maruyama` of this setting with noise on ``theta``."""
        return self._run(euler_maruyama, with_flow, diffusion, n_paths, seed, **options)

    def halving(self, with_flow: bool, diffusion: float, n_paths: int, seed: int) -> StepHalving:
        """:func:`step_halving` of this setting."""
        return self._run(step_halving, with_flow, diffusion, n_paths, seed)


@dataclass(frozen=True)
class AmplificationRow:
    """Spreads with and without flow at one ``D`` on shared noise, and the step effect.

    Attributes
    ----------
    diffusion : float
    with_flow, without_flow : Spread
        ``sigma_e`` of ``eq:sigma_e`` from the same seed (common random numbers).
    ratio : SpreadRatio
        ``with_flow / without_flow``, paired interval.
    step_effect : float
        ``max |sigma_e(h) - sigma_e(h/2)| / sigma_e(h/2)`` over both cases
        (:func:`step_halving`, seed ``seed + HALVING_SEED_OFFSET``).
    ratio_step_effect : float
        The same for the ratio.
    seed : int
    """

    diffusion: float
    with_flow: Spread
    without_flow: Spread
    ratio: SpreadRatio
    step_effect: float
    ratio_step_effect: float
    seed: int


#: offset of the seeds of the step-halving ensembles
HALVING_SEED_OFFSET = 10**6


@dataclass(frozen=True)
class AmplificationTable:
    """:class:`AmplificationRow` for several ``D`` (``fig:amplification`` e)."""

    rows: tuple[AmplificationRow, ...]
    n_paths: int
    max_step: float
    confidence: float

    @property
    def diffusion(self) -> np.ndarray:
        """The ``D`` values."""
        return np.array([r.diffusion for r in self.rows])


def _row(
    setting: NoiseSetting, d: float, seed: int, n_paths: int, confidence: float
) -> AmplificationRow:
    flow = setting.ensemble(True, d, n_paths, seed).positions()
    still = setting.ensemble(False, d, n_paths, seed).positions()
    pairs = [setting.halving(w, d, n_paths, seed + HALVING_SEED_OFFSET) for w in (True, False)]
    coarse = [spread(p.coarse.positions()) for p in pairs]
    fine = [spread(p.fine.positions()) for p in pairs]
    effect = max(abs(c.sigma - f.sigma) / f.sigma for c, f in zip(coarse, fine))
    ratio_coarse = coarse[0].sigma / coarse[1].sigma
    ratio_fine = fine[0].sigma / fine[1].sigma
    return AmplificationRow(
        d,
        spread(flow, confidence),
        spread(still, confidence),
        spread_ratio(flow, still, confidence),
        effect,
        abs(ratio_coarse - ratio_fine) / ratio_fine,
        seed,
    )


def amplification_table(
    diffusions: Sequence[float],
    seeds: Sequence[int] | None = None,
    *,
    setting: NoiseSetting,
    n_paths: int = 1000,
    base_seed: int = 0,
    confidence: float = 0.95,
    progress: Callable[[int, int], None] | None = None,
) -> AmplificationTable:
    """Monte Carlo ``sigma_e`` with and without the flow of ``eq:noisy_flow`` for each ``D``.

    Parameters
    ----------
    diffusions : sequence of float
        Positive ``D`` values.
    seeds : sequence of int, optional
        One seed per ``D``, used by both cases (default ``base_seed + i``).
    n_paths : int
        Realisations per case and ``D`` (the paper uses 1000).
    setting : NoiseSetting
        The system, controls with and without flow, start and horizon.
    base_seed : int
        The seed of the first ``D`` when ``seeds`` is not given.
    confidence : float
        Level of the intervals.
    progress : callable, optional
        ``progress(done, total)`` after each ``D``.
    """
    values = [numeric_parameter("diffusions", d) for d in diffusions]
    if not values or any(d <= 0 for d in values):
        raise ParameterError(f"diffusions: must be positive numbers, got {values}")
    seeds = [base_seed + i for i in range(len(values))] if seeds is None else list(seeds)
    if len(seeds) != len(values):
        raise ParameterError(f"seeds: needs one seed per D ({len(values)}), got {len(seeds)}")
    n_paths = positive_int("n_paths", n_paths, 2)
    rows = []
    for i, (d, s) in enumerate(zip(values, seeds)):
        rows.append(_row(setting, d, positive_int("seeds", s, 0), n_paths, confidence))
        if progress is not None:
            progress(i + 1, len(values))
    return AmplificationTable(tuple(rows), n_paths, setting.max_step, confidence)
