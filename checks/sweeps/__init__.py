"""The paper's sweeps: the experiment of each point, called by ``kalman sweep FILE.toml``.

Each function computes one point of a sweep declared in a TOML file next to
this module (``figure3.toml``, ``orientation.toml``, ``amplification.toml``)
from the library's numerics, and returns the declared outputs.  The points
are independent, so a sweep runs unchanged in-process or on a Dask cluster.
"""

from __future__ import annotations

import math
from functools import cache, partial

import numpy as np

from kalman.checks.experiments.amplification import square_wave
from kalman.checks.experiments.noise_setup import paper_noise_setting
from kalman.checks.figures.care_needed import figure3_problem, path_distance
from kalman.checks.figures.orientation import orientation_problem
from kalman.errors import KalmanError
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import MinTimeSolution, SearchOptions, states_at
from kalman.stochastic.chunks import chunked_ensemble
from kalman.stochastic.spread import spread, spread_ratio

__all__ = ["amplification_point", "figure3_point", "orientation_point"]

#: the search of Figure 3 (Section 4.1): sequences of up to 4 arcs, 6 starts each
FIGURE3_OPTIONS = SearchOptions(max_arcs=4, starts=6, global_step="auto")


@cache
def _figure3_policy(policy_shape: float, theta0: float) -> MinTimeSolution:
    """The certified minimum-time policy of one shape and heading (once per process)."""
    return solve_min_time(figure3_problem(policy_shape, theta0), FIGURE3_OPTIONS)


def figure3_point(
    policy_shape: float, swimmer_shape: float, theta0: float, samples: int = 401
) -> dict[str, float]:
    """The policy optimal for ``r = policy_shape`` applied to the swimmer ``r = swimmer_shape``.

    Both start at ``(0, 0, theta0)`` and aim at ``(1, 2)`` (Section 4.1,
    ``fig:care_needed``).  ``endpoint_miss`` is the distance of the swimmer's
    endpoint to the target; ``path_deviation`` the Hausdorff distance of its
    path to the intended one (the policy's own shape under it), both sampled
    at ``samples`` uniform times; ``minimum_time`` is the policy's ``T``.
    """
    policy = _figure3_policy(float(policy_shape), float(theta0))
    times = np.linspace(0.0, policy.T, int(samples))
    intended = states_at(policy.problem, policy.arcs, times)[:, :2]
    actual = states_at(figure3_problem(swimmer_shape, theta0), policy.arcs, times)[:, :2]
    return {
        "minimum_time": policy.T,
        "endpoint_miss": float(np.linalg.norm(actual[-1] - np.array([1.0, 2.0]))),
        "path_deviation": path_distance(actual, intended),
    }


def orientation_point(
    heading: float, bound: float, aspect_ratio: float = 1.5, max_arcs: int = 5, starts: int = 20
) -> dict[str, float | str]:
    """Appendix D: minimum time to ``(1, 2, heading)`` from ``(0, 0, pi/2)`` with ``|u| <= bound``.

    Each point is searched on its own (no re-search from the other headings,
    unlike ``fig:orientation``), so ``minimum_time`` is the best certified
    extremal found; ``status`` says ``certified`` or why there is none.
    """
    problem = orientation_problem(heading, aspect_ratio)
    problem = type(problem)(
        problem.system, -float(bound), float(bound), problem.initial, problem.target,
        problem.parameters, periodic=problem.periodic,
    )  # fmt: skip
    try:
        solution = solve_min_time(
            problem,
            SearchOptions(
                max_arcs=max_arcs, starts=starts, other_readings=False, global_step="auto"
            ),
        )
    except KalmanError as exc:
        return {"minimum_time": math.nan, "arcs": math.nan, "status": type(exc).__name__}
    return {"minimum_time": solution.T, "arcs": len(solution.arcs), "status": "certified"}


def amplification_point(
    diffusion: float,
    amplitude: float,
    offset: float,
    seed: int,
    n_paths: int = 200,
    chunk_paths: int = 100,
) -> dict[str, float]:
    """Section 4.3: spreads with the square-wave flow of ``amplitude`` and without, paired.

    The sphere starts at ``(0, 0, pi/4 + offset)``; both ensembles share the
    seed (common random numbers), drawn in chunks of ``chunk_paths`` paths
    (:func:`kalman.stochastic.chunks.chunked_ensemble`).  ``ratio`` is ``sigma_e`` with flow over
    ``sigma_e`` without (``eq:sigma_e``), with its 95 % interval.
    """
    setting = paper_noise_setting(theta0=math.pi / 4 + float(offset))
    flow = square_wave(setting.t_end, amplitude=float(amplitude))
    with_flow = type(setting)(
        setting.system, setting.parameters, setting.z0, setting.t_end, flow, setting.still,
        setting.max_step,
    )  # fmt: skip
    a = chunked_ensemble(
        partial(with_flow.ensemble, True, float(diffusion)), n_paths, seed, chunk_paths=chunk_paths
    )
    b = chunked_ensemble(partial(setting.ensemble, False, float(diffusion)), n_paths, seed,
                         chunk_paths=chunk_paths)  # fmt: skip
    ends_a, ends_b = a.endpoints[:, :2], b.endpoints[:, :2]
    ratio = spread_ratio(ends_a, ends_b)
    return {
        "sigma_flow": spread(ends_a).sigma,
        "sigma_still": spread(ends_b).sigma,
        "ratio": ratio.value,
        "ratio_low": ratio.low,
        "ratio_high": ratio.high,
    }
