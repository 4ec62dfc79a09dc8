"""Figure 3 (``fig:care_needed``): robustness of a minimum-time policy to the swimmer's shape.

The problem of Section 4.1: from ``(0, 0)`` to ``(1, 2)`` with ``u in [-1, 1]``
in the shear flow of eq. (2), final orientation free.  The paper does not
print the initial orientation; ``theta_0 = pi/2`` (as in Appendix D) is
assumed.  For every aspect ratio of a grid over ``[1, 2]`` the minimum-time
policy is computed with a Pontryagin certificate
(:func:`kalman.mintime.families.solve_family`).  Panel (a) applies the policy optimal
for ``r = 1.5`` to swimmers of every ``r``; panel (b) applies the policy
optimal for every ``r`` to the swimmer with ``r = 1.5``.  Both panels are
quantified by the endpoint misses, the ``x`` where each path first crosses
``y = 1.4`` and the largest distance of each path to the nominal one (the
``r = 1.5`` swimmer under its own policy, a Hausdorff distance between the
sampled paths, measured to the polyline).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from kalman.checks.figures import FamilyRequest, cached_families
from kalman.errors import ParameterError
from kalman.export.figures import FigureSpec, Progress, no_progress
from kalman.mintime.families import FamilySolution
from kalman.mintime.family_cache import family_content
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import MinTimeSolution, SearchOptions, states_at
from kalman.runtime.derivation_cache import run_cached
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear

__all__ = [
    "ASPECT_RATIOS",
    "AsymmetryProfile",
    "CareNeededData",
    "DEFAULT_SETUP",
    "FIGURE",
    "Figure3Setup",
    "asymmetry_profile",
    "care_needed_data",
    "care_needed_families",
    "care_needed_solutions",
    "figure3_problem",
    "crossing_spreads",
    "family_request",
    "farthest_point",
    "path_distance",
]

#: the aspect ratios of the grid (21 points over [1, 2], including 1, 1.25, 1.5, 1.75, 2)
ASPECT_RATIOS: tuple[float, ...] = tuple(1.0 + k / 20 for k in range(21))
#: the shape the policy of panel (a) is tailored to, and the swimmer of panel (b)
NOMINAL = 1.5
#: the level ``y`` at which the paper compares the paths
CROSSING_LEVEL = 1.4
#: samples of each path (uniform in time)
PATH_SAMPLES = 401
#: the search: arc sequences up to 4 arcs, 6 starts each, then continuation in r
OPTIONS = SearchOptions(max_arcs=4, starts=6, global_step="auto")


@dataclass(frozen=True)
class Figure3Setup:
    """The settings Section 4.1 prints for Figure 3 (each an input of the computation).

    Attributes
    ----------
    nominal : float
        The shape the policy of panel (a) is tailored to, and the swimmer of panel (b).
    aspect_ratios : tuple of float
        The grid of shapes (it contains ``nominal``).
    target : (float, float)
        ``(x, y)`` to reach from ``(0, 0)``.
    u_min, u_max : float
        The bounds of the control.
    crossing_level : float
        The level ``y`` at which the paper compares the paths.
    """

    nominal: float = NOMINAL
    aspect_ratios: tuple[float, ...] = ASPECT_RATIOS
    target: tuple[float, float] = (1.0, 2.0)
    u_min: float = -1.0
    u_max: float = 1.0
    crossing_level: float = CROSSING_LEVEL

    def __post_init__(self) -> None:
        if self.nominal not in self.aspect_ratios:
            raise ParameterError(f"aspect_ratios: must contain the nominal shape {self.nominal}")

    @classmethod
    def printed(
        cls,
        nominal: float,
        shapes: tuple[float, float],
        target: tuple[float, float],
        u_min: float,
        u_max: float,
        crossing_level: float,
        points: int = len(ASPECT_RATIOS),
    ) -> Figure3Setup:
        """The set-up of printed values: ``points`` shapes uniform over ``shapes``, and ``nominal``."""
        lo, hi = (float(v) for v in shapes)
        grid = {lo + k * (hi - lo) / (points - 1) for k in range(points)} | {float(nominal)}
        return cls(
            nominal=float(nominal),
            aspect_ratios=tuple(sorted(grid)),
            target=(float(target[0]), float(target[1])),
            u_min=float(u_min),
            u_max=float(u_max),
            crossing_level=float(crossing_level),
        )


#: the set-up the paper prints (r = 1.5, r in [1, 2], (1, 2), u in [-1, 1], y = 1.4)
DEFAULT_SETUP = Figure3Setup()


def figure3_problem(
    aspect_ratio: float, theta0: float = math.pi / 2, setup: Figure3Setup | None = None
) -> MinTimeProblem:
    """The problem of Section 4.1 (``eq:ocp``): ``(0, 0)`` to ``(1, 2)``, ``|u| <= 1`` by default.

    ``setup`` defaults to :data:`DEFAULT_SETUP` (read when called).
    """
    setup = DEFAULT_SETUP if setup is None else setup
    return MinTimeProblem(
        swimmer_in_shear(),
        u_min=setup.u_min,
        u_max=setup.u_max,
        initial={"x": 0.0, "y": 0.0, "theta": theta0},
        target={"x": setup.target[0], "y": setup.target[1]},
        parameters=shape_parameters(aspect_ratio),
        periodic=("theta",),
    )


_DATA: dict[tuple[Figure3Setup, float], CareNeededData] = {}


def care_needed_solutions(
    aspect_ratios: tuple[float, ...] | None = None,
    progress: Progress = no_progress,
    theta0: float = math.pi / 2,
    setup: Figure3Setup | None = None,
) -> FamilySolution:
    """The certified minimum-time solutions for every aspect ratio (computed once, cached).

    By default the grid of ``setup``, from the initial heading ``theta0``.
    """
    setup = DEFAULT_SETUP if setup is None else setup
    return care_needed_families((theta0,), aspect_ratios, progress, setup)[0]


def care_needed_families(
    headings: Sequence[float],
    aspect_ratios: tuple[float, ...] | None = None,
    progress: Progress = no_progress,
    setup: Figure3Setup | None = None,
) -> list[FamilySolution]:
    """:func:`care_needed_solutions` from every initial heading of ``headings``, in order.

    Solved once per run and shared out with the other workers that need them
    (:func:`kalman.checks.figures.cached_families`).
    """
    setup = DEFAULT_SETUP if setup is None else setup
    return cached_families([family_request(h, aspect_ratios, setup) for h in headings], progress)


def family_request(
    theta0: float = math.pi / 2,
    aspect_ratios: tuple[float, ...] | None = None,
    setup: Figure3Setup | None = None,
) -> FamilyRequest:
    """The Figure 3 family from ``theta0`` as a request for :func:`~kalman.checks.figures.cached_families`."""
    setup = DEFAULT_SETUP if setup is None else setup
    grid = setup.aspect_ratios if aspect_ratios is None else aspect_ratios
    ratios = tuple(float(r) for r in grid)
    theta0 = float(theta0)
    return (lambda: [figure3_problem(r, theta0, setup) for r in ratios]), OPTIONS


@dataclass(frozen=True)
class CareNeededData:
    """The data of Figure 3.

    Attributes
    ----------
    aspect_ratios : numpy.ndarray, shape ``(R,)``
    nominal : int
        Index of ``r = 1.5``.
    minimum_times : numpy.ndarray, shape ``(R,)``
        The minimal time of each shape.
    control_t, control_u : numpy.ndarray, shape ``(R, 2 K)``
        Each optimal policy as a step curve (``NaN``-padded), for the insets.
    path_a, path_b : numpy.ndarray, shape ``(R, M, 2)``
        Panel (a): swimmer ``r_i`` under the nominal policy; panel (b): the
        nominal swimmer under the policy of ``r_i``; ``(x, y)`` at uniform times.
    miss_a, miss_b : numpy.ndarray, shape ``(R,)``
        Distance of each endpoint to the target.
    crossing_a, crossing_b : numpy.ndarray, shape ``(R,)``
        ``x`` where each path first reaches ``y = 1.4`` (``NaN`` if never).
    distance_a, distance_b : numpy.ndarray, shape ``(R,)``
        Largest distance between each path and the nominal path.
    target : numpy.ndarray, shape ``(2,)``
    """

    aspect_ratios: np.ndarray
    nominal: int
    minimum_times: np.ndarray
    control_t: np.ndarray
    control_u: np.ndarray
    path_a: np.ndarray
    path_b: np.ndarray
    miss_a: np.ndarray
    miss_b: np.ndarray
    crossing_a: np.ndarray
    crossing_b: np.ndarray
    distance_a: np.ndarray
    distance_b: np.ndarray
    target: np.ndarray


def control_steps(solutions: tuple[MinTimeSolution, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Step curves ``(t, u)`` of piecewise-constant policies, ``NaN``-padded to one length."""
    width = 2 * max(len(s.arcs) for s in solutions)
    T = np.full((len(solutions), width), np.nan)
    V = np.full((len(solutions), width), np.nan)
    for i, s in enumerate(solutions):
        breaks = np.concatenate([[0.0], np.cumsum([a.duration for a in s.arcs])])
        for k, a in enumerate(s.arcs):
            T[i, 2 * k : 2 * k + 2] = breaks[k : k + 2]
            V[i, 2 * k : 2 * k + 2] = a.control
    return T, V


def _segment_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance of every point to a polyline, shape ``(len(points),)``.

    The foot of each point on each segment is clipped to the segment; the
    coordinates are kept apart (arrays of shape ``(points, segments)``) and the
    square root is taken after the minimum, which gives the same numbers as the
    norm of every difference at a third of the cost.
    """
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    ax, ay, abx, aby = a[:, 0], a[:, 1], ab[:, 0], ab[:, 1]
    px, py = points[:, 0:1], points[:, 1:2]
    w = (px - ax) * abx
    w += (py - ay) * aby
    w /= length2
    np.clip(w, 0.0, 1.0, out=w)
    dx = px - (ax + w * abx)
    dy = py - (ay + w * aby)
    dx *= dx
    dy *= dy
    dx += dy
    return np.sqrt(np.min(dx, axis=1))


def farthest_point(path: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The sample of ``path`` farthest from the polyline ``reference``, shape ``(2,)``."""
    return path[int(np.argmax(_segment_distance(path, reference)))]


def crossing_spreads(paths: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """``max - min`` over the paths of ``x`` where each first reaches ``y = level``, per level.

    ``paths`` has shape ``(R, M, 2)``; the crossing is interpolated linearly between the
    samples (paths that never reach a level are left out of its spread; ``NaN`` if none do).
    """
    spreads = np.full(len(levels), np.nan)
    for k, level in enumerate(levels):
        xs = []
        for path in paths:
            y = path[:, 1]
            up = np.flatnonzero((y[:-1] < level) & (y[1:] >= level))
            if up.size:
                i = int(up[0])
                w = (level - y[i]) / (y[i + 1] - y[i])
                xs.append(path[i, 0] + w * (path[i + 1, 0] - path[i, 0]))
        if xs:
            spreads[k] = max(xs) - min(xs)
    return spreads


def path_distance(path: np.ndarray, reference: np.ndarray) -> float:
    """Hausdorff distance between two sampled paths, each point measured to the other polyline."""
    return float(
        max(np.max(_segment_distance(path, reference)), np.max(_segment_distance(reference, path)))
    )


def _crossing(problem: MinTimeProblem, solution: MinTimeSolution, times, ys, level) -> float:
    """``x`` at the first time ``y = level`` (root refined on the closed-form trajectory)."""
    above = np.flatnonzero((ys[:-1] < level) & (ys[1:] >= level))
    if above.size == 0:
        return math.nan
    k = int(above[0])
    y_at = lambda t: states_at(problem, solution.arcs, np.array([t]))[0, 1] - level
    t_cross = brentq(y_at, times[k], times[k + 1], xtol=1e-15, rtol=1e-15)
    return float(states_at(problem, solution.arcs, np.array([t_cross]))[0, 0])


def care_needed_data(
    progress: Progress = no_progress,
    theta0: float = math.pi / 2,
    setup: Figure3Setup | None = None,
) -> CareNeededData:
    """Compute Figure 3: the optimal policies of every shape and their cross-applications (cached).

    ``theta0`` is the initial heading, which the paper does not print (default pi/2);
    ``setup`` the printed settings (by default those of the paper).
    """
    setup = DEFAULT_SETUP if setup is None else setup
    key = (setup, float(theta0))
    if key in _DATA:
        progress(1, 1)
        return _DATA[key]
    family = care_needed_solutions(None, progress, theta0, setup)
    make_problems, options = family_request(theta0, None, setup)
    content = "\n".join(
        [
            family_content(make_problems(), options),
            f"nominal {setup.nominal!r}, level {setup.crossing_level!r}, samples {PATH_SAMPLES!r}",
        ]
    )  # what the data depend on: the family, the set-up and this module's constants
    data = run_cached("figure3-data", content, lambda: _cross_applications(family, theta0, setup))
    _DATA[key] = data
    return data


def _cross_applications(
    family: FamilySolution, theta0: float, setup: Figure3Setup
) -> CareNeededData:
    """The data of Figure 3 from its solved family (see :func:`care_needed_data`)."""
    solutions = family.solutions
    ratios = np.array(setup.aspect_ratios)
    nominal = setup.aspect_ratios.index(setup.nominal)
    policy = solutions[nominal]
    control_t, control_u = control_steps(solutions)
    target = np.array(setup.target)
    panels = {}
    for name in ("a", "b"):
        paths, misses, crossings = [], [], []
        for i, r in enumerate(ratios):
            shape = float(r) if name == "a" else float(ratios[nominal])
            problem = figure3_problem(shape, theta0, setup)
            chosen = policy if name == "a" else solutions[i]
            times = np.linspace(0.0, chosen.T, PATH_SAMPLES)
            z = states_at(problem, chosen.arcs, times)
            paths.append(z[:, :2])
            misses.append(float(np.linalg.norm(z[-1, :2] - target)))
            crossings.append(_crossing(problem, chosen, times, z[:, 1], setup.crossing_level))
        panels[name] = (np.array(paths), np.array(misses), np.array(crossings))
    reference = panels["a"][0][nominal]
    distances = {
        name: np.array([path_distance(p, reference) for p in panels[name][0]]) for name in panels
    }
    return CareNeededData(
        aspect_ratios=ratios,
        nominal=nominal,
        minimum_times=np.array([s.T for s in solutions]),
        control_t=control_t,
        control_u=control_u,
        path_a=panels["a"][0],
        path_b=panels["b"][0],
        miss_a=panels["a"][1],
        miss_b=panels["b"][1],
        crossing_a=panels["a"][2],
        crossing_b=panels["b"][2],
        distance_a=distances["a"],
        distance_b=distances["b"],
        target=target,
    )


@dataclass(frozen=True)
class AsymmetryProfile:
    """The panel contrast of Figure 3 from one initial heading (the data of its decision).

    Attributes
    ----------
    theta0 : float
    levels : numpy.ndarray, shape ``(L,)``
        The levels ``y`` of the along-path reading.
    spread_a, spread_b : numpy.ndarray, shape ``(L,)``
        ``x``-spread of the first crossings of each level, per panel.
    deviation_a, deviation_b : float
        Largest Hausdorff distance to the nominal path, per panel.
    farthest_a, farthest_b : numpy.ndarray, shape ``(2,)``
        The point of the most deviating path of each panel farthest from the nominal path.
    endpoint_is_farthest_a : bool
        Whether that point of panel (a) is its path's endpoint.
    path_length : float
        Length of the nominal path.
    certified : bool
        Whether every optimum passed its Pontryagin certificate.
    """

    theta0: float
    levels: np.ndarray
    spread_a: np.ndarray
    spread_b: np.ndarray
    deviation_a: float
    deviation_b: float
    farthest_a: np.ndarray
    farthest_b: np.ndarray
    endpoint_is_farthest_a: bool
    path_length: float
    certified: bool


def asymmetry_profile(
    theta0: float,
    levels: np.ndarray,
    progress: Progress = no_progress,
    setup: Figure3Setup | None = None,
) -> AsymmetryProfile:
    """Spreads along ``y`` and largest deviations of both panels, from the initial heading ``theta0``."""
    setup = DEFAULT_SETUP if setup is None else setup
    data = care_needed_data(progress, theta0=theta0, setup=setup)
    family = care_needed_solutions(None, progress, theta0, setup)
    levels = np.asarray(levels, dtype=float)
    reference = data.path_a[data.nominal]
    worst = {k: int(np.argmax(getattr(data, f"distance_{k}"))) for k in "ab"}
    farthest = {k: farthest_point(getattr(data, f"path_{k}")[worst[k]], reference) for k in "ab"}
    end_a = data.path_a[worst["a"]][-1]
    return AsymmetryProfile(
        theta0=float(theta0),
        levels=levels,
        spread_a=crossing_spreads(data.path_a, levels),
        spread_b=crossing_spreads(data.path_b, levels),
        deviation_a=float(np.max(data.distance_a)),
        deviation_b=float(np.max(data.distance_b)),
        farthest_a=farthest["a"],
        farthest_b=farthest["b"],
        endpoint_is_farthest_a=bool(np.array_equal(farthest["a"], end_a)),
        path_length=float(np.sum(np.linalg.norm(np.diff(reference, axis=0), axis=1))),
        certified=all(s.certificate.passed for s in family.solutions),
    )


def _compute(progress: Progress) -> CareNeededData:
    return care_needed_data(progress)


def draw(data: CareNeededData):
    """Panels (a) and (b): paths coloured by ``r``, with the policies as insets."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import cm, colors
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.6))
    axes = fig.subplots(1, 2, sharex=True, sharey=True)
    ratios = data.aspect_ratios
    norm = colors.Normalize(vmin=float(ratios.min()), vmax=float(ratios.max()))
    cmap = matplotlib.colormaps["viridis"]
    for ax, paths, label, insets in (
        (axes[0], data.path_a, "(a)", [data.nominal]),
        (axes[1], data.path_b, "(b)", list(range(ratios.size))),
    ):
        for i, path in enumerate(paths):
            ax.plot(path[:, 0], path[:, 1], color=cmap(norm(ratios[i])), lw=1.0, gid=f"path-{i}")
        ax.plot([data.target[0]], [data.target[1]], "k*", ms=9, gid="target")
        ax.axhline(CROSSING_LEVEL, color="0.7", lw=0.6, ls=":", gid="crossing-level")
        ax.set_xlabel("$x$")
        ax.set_title(label, loc="left")
        inset = ax.inset_axes([0.52, 0.1, 0.43, 0.38])
        for i in insets:
            inset.plot(
                data.control_t[i],
                data.control_u[i],
                color=cmap(norm(ratios[i])),
                lw=0.9,
                gid=f"control-{i}",
            )
        inset.set_xlabel("$t$", fontsize=7)
        inset.set_ylabel("$u$", fontsize=7)
        inset.tick_params(labelsize=6)
        inset.set_ylim(-1.2, 1.2)
    axes[0].set_ylabel("$y$")
    bar = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(bar, ax=axes, label="$r$", shrink=0.85)
    return fig


FIGURE = FigureSpec(
    name="care_needed",
    label="fig:care_needed",
    caption=(
        "Minimum-time policies from (0,0) to (1,2), |u| <= 1, theta_0 = pi/2 (assumed): "
        "(a) the r = 1.5 policy applied to r in [1, 2]; (b) the policies of r in [1, 2] "
        "applied to r = 1.5; insets: the policies (certified bang/singular arcs)."
    ),
    compute=_compute,
    draw=draw,
)
