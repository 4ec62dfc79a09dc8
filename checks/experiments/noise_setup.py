"""Section 4.3: the set-up of the rotational-noise experiment (fig:amplification)."""

from __future__ import annotations

import math

import numpy as np
import sympy as sp

from kalman.checks.experiments.amplification import NoiseSetting, square_wave
from kalman.errors import ParameterError
from kalman.runtime.derivation_cache import content_hash, model_content, run_cached
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.trajectory import shape_parameters
from kalman.stochastic.ensembles import positive_int
from kalman.stochastic.small_noise import (
    SmallNoiseAmplification,
    small_noise_amplification,
    small_noise_covariance,
)
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem, numeric_parameter


def paper_noise_setting(
    system: ControlSystem | None = None,
    *,
    aspect_ratio: float = 1.0,
    theta0: float = math.pi / 4,
    t_end: float = 5 * math.pi,
    steps_per_half_period: int = 400,
) -> NoiseSetting:
    """Section 4.3: a sphere (``r = 1``) from ``(0, 0, pi/4)`` over ``[0, 5 pi]`` (defaults).

    ``system`` defaults to :func:`kalman.systems.models.swimmer_in_shear`; the flow is
    :func:`square_wave` (``eq:noisy_flow``) and the time step is at most
    ``pi / steps_per_half_period`` (so every switch of the flow is a grid point).
    """
    system = swimmer_in_shear() if system is None else system
    steps = positive_int("steps_per_half_period", steps_per_half_period)
    t_end = numeric_parameter("t_end", t_end)
    flow = square_wave(t_end)
    still = PiecewiseConstant(flow.breaks, tuple(0.0 for _ in flow.values))
    z0 = (0.0, 0.0, numeric_parameter("theta0", theta0))
    return NoiseSetting(
        system, shape_parameters(aspect_ratio), z0, t_end, flow, still, math.pi / steps
    )


#: the ``D`` values of ``fig:amplification`` e: ten, log-spaced over ``[1e-4, 1e-1]``
DIFFUSIONS = tuple(float(d) for d in np.logspace(-4.0, -1.0, 10))


#: seed of the row for ``DIFFUSIONS[i]`` is ``BASE_SEED + i``
BASE_SEED = 20210


def paper_small_noise_amplification(
    system: ControlSystem | None = None,
    *,
    theta0: object = sp.pi / 4,
    half_periods: int = 5,
    start: tuple[object, object] = (0, 0),
) -> SmallNoiseAmplification:
    """The limit for ``fig:amplification``: sphere, ``eq:noisy_flow``, ``z0 = (0, 0, theta0)``.

    The horizon is ``[0, half_periods * pi]`` (``5 pi`` in the paper) and
    ``theta0`` may be a number or a real symbol.  ``system`` defaults to
    :func:`kalman.systems.models.swimmer_in_shear` with ``E = 0``; another system must
    have the states ``x, y, theta`` and the parameter ``E``.  ``start`` is ``(x0, y0)``.
    """
    system = swimmer_in_shear() if system is None else system
    if isinstance(half_periods, bool) or not isinstance(half_periods, int) or half_periods < 1:
        raise ParameterError(f"half_periods: must be a positive integer, got {half_periods!r}")
    theta0 = sp.sympify(theta0)
    x0, y0 = (sp.sympify(v) for v in start)
    content = f"{model_content(system)}\ntheta0 {sp.srepr(theta0)}\nhalf_periods {half_periods}"
    if (x0, y0) != (0, 0):
        content += f"\nstart {sp.srepr(x0)} {sp.srepr(y0)}"
    key = content_hash(_KIND, content)
    if key not in _PAPER_CACHE:  # and across the workers of a run, through its cache
        _PAPER_CACHE[key] = run_cached(
            _KIND, content, lambda: _paper_amplification(system, theta0, half_periods, x0, y0)
        )
    return _PAPER_CACHE[key]


_KIND = "paper-small-noise-amplification"

#: results of :func:`paper_small_noise_amplification` in this process, by content hash
_PAPER_CACHE: dict[str, SmallNoiseAmplification] = {}


def _paper_amplification(
    system: ControlSystem,
    theta0: sp.Expr,
    half_periods: int,
    x0: sp.Expr = sp.S.Zero,
    y0: sp.Expr = sp.S.Zero,
) -> SmallNoiseAmplification:
    breaks = tuple(k * sp.pi for k in range(half_periods + 1))
    flow = tuple(sp.Integer(1 if k % 2 == 0 else -1) for k in range(half_periods))
    start = (x0, y0, theta0)
    cases = [
        small_noise_covariance(system, breaks, v, start, {"E": 0})
        for v in (flow, (sp.Integer(0),) * half_periods)
    ]
    return small_noise_amplification(*cases)
