"""Appendix D (``fig:orientation``): minimum time with the final orientation prescribed.

The problem ``eq:ocp`` with the extra terminal condition ``theta(T) = theta_f``
(modulo ``2 pi``): from ``(0, 0)`` with ``theta_0 = pi/2`` to ``(1, 2)``,
``u in [-5, 5]``.  The paper does not print the swimmer's shape; ``r = 1.5``
is assumed (the data function takes ``r`` as an argument).  The final
orientations are the 16 multiples of ``pi/8`` in ``[0, 2 pi)``.  Each problem
has several local optima: every arc sequence of up to 5 arcs is started from
20 seeded points, and the family is then re-searched from the optima of the
other headings until no heading improves (:func:`kalman.mintime.families.solve_family`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from kalman.checks.figures import FamilyRequest, cached_families
from kalman.checks.figures.care_needed import control_steps
from kalman.errors import SolverError
from kalman.export.figures import FigureSpec, Progress, no_progress
from kalman.mintime.families import FamilySolution
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import MinTimeSolution, SearchOptions, states_at
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear

__all__ = [
    "ASPECT_RATIO",
    "DEFAULT_SETUP",
    "FIGURE",
    "HEADINGS",
    "LiteralOptimum",
    "OrientationData",
    "OrientationSetup",
    "family_request",
    "literal_solutions",
    "orientation_data",
    "orientation_problem",
    "orientation_solutions",
    "times_modulo",
]

#: the assumed aspect ratio
ASPECT_RATIO = 1.5
#: the prescribed final orientations: the 16 multiples of pi/8 in [0, 2 pi)
HEADINGS: tuple[float, ...] = tuple(k * math.pi / 8 for k in range(16))
#: the control bound (|u| <= 5)
U_BOUND = 5.0
#: the search of each heading (the claim reads the headings modulo 2 pi and pi itself, from
#: the whole family: :func:`times_modulo`)
OPTIONS = SearchOptions(max_arcs=5, starts=20, other_readings=False, global_step="auto")
#: samples of each path (uniform in time)
PATH_SAMPLES = 301


@dataclass(frozen=True)
class OrientationSetup:
    """The settings Appendix D prints (each an input of the computation).

    Attributes
    ----------
    target : (float, float)
        ``(x, y)`` to reach from ``(0, 0)``.
    initial_heading : float
        ``theta(0)``.
    bound : float
        ``|u| <= bound`` (the printed +-5 per second, applied to the dimensionless control).
    """

    target: tuple[float, float] = (1.0, 2.0)
    initial_heading: float = math.pi / 2
    bound: float = U_BOUND


#: the set-up the paper prints ((1, 2), pi/2, +-5)
DEFAULT_SETUP = OrientationSetup()


def orientation_problem(
    theta_f: float,
    aspect_ratio: float = ASPECT_RATIO,
    setup: OrientationSetup = DEFAULT_SETUP,
    *,
    literal: bool = False,
) -> MinTimeProblem:
    """The problem of Appendix D: ``(0, 0, pi/2)`` to ``(1, 2, theta_f)``, ``|u| <= 5`` by default.

    ``theta(T) = theta_f`` modulo ``2 pi`` (the heading), or literally with ``literal``
    (the number ``theta(T)``, as a direct transcription imposes it).
    """
    reading = {"angles": {"theta": "literal"}} if literal else {"periodic": ("theta",)}
    return MinTimeProblem(
        swimmer_in_shear(),
        u_min=-setup.bound,
        u_max=setup.bound,
        initial={"x": 0.0, "y": 0.0, "theta": setup.initial_heading},
        target={"x": setup.target[0], "y": setup.target[1], "theta": theta_f},
        parameters=shape_parameters(aspect_ratio),
        **reading,
    )


_DATA: dict[tuple, OrientationData] = {}


def orientation_solutions(
    aspect_ratio: float = ASPECT_RATIO,
    headings: tuple[float, ...] | None = None,
    progress: Progress = no_progress,
    setup: OrientationSetup = DEFAULT_SETUP,
) -> FamilySolution:
    """The certified minimum-time solutions for every heading (computed once, cached).

    By default the headings :data:`HEADINGS`.
    """
    return cached_families([family_request(aspect_ratio, headings, setup)], progress)[0]


def family_request(
    aspect_ratio: float = ASPECT_RATIO,
    headings: tuple[float, ...] | None = None,
    setup: OrientationSetup = DEFAULT_SETUP,
) -> FamilyRequest:
    """The Appendix D family as a request for :func:`~kalman.checks.figures.cached_families`."""
    chosen = tuple(float(h) for h in (HEADINGS if headings is None else headings))
    return (lambda: [orientation_problem(h, aspect_ratio, setup) for h in chosen]), OPTIONS


@dataclass(frozen=True)
class LiteralOptimum:
    """The minimum-time answer of Appendix D with ``theta(T) = theta_f`` read literally.

    Attributes
    ----------
    theta_f : float
    solution : MinTimeSolution or None
        The fastest certified extremal found (``None``: none passed its certificate).
    reused : bool
        Whether it is the modulo-``2 pi`` optimum, which already ends at ``theta_f``
        literally (the literal targets are a subset of the modulo ones, so it is
        then the literal optimum too).
    failure : str
        Why no certified extremal was found (empty otherwise).
    """

    theta_f: float
    solution: MinTimeSolution | None
    reused: bool
    failure: str = ""


_LITERAL: dict[tuple, tuple[LiteralOptimum, ...]] = {}


def literal_solutions(
    aspect_ratio: float = ASPECT_RATIO,
    setup: OrientationSetup = DEFAULT_SETUP,
    progress: Progress = no_progress,
) -> tuple[LiteralOptimum, ...]:
    """The Appendix D optima under the literal reading ``theta(T) = theta_f``, per heading.

    Where the modulo-``2 pi`` optimum ends at ``theta_f`` itself it is kept; the other
    headings are searched as in the figure, seeded by the modulo optima, then once
    more by the literal optima of the other headings (continuation).  Cached per
    shape and set-up within a process.
    """
    key = (float(aspect_ratio), setup)
    if key in _LITERAL:
        return _LITERAL[key]
    family = orientation_solutions(aspect_ratio, HEADINGS, progress, setup)
    seeds = tuple(s.arcs for s in family.solutions)
    found: list[LiteralOptimum] = []
    for heading, modular in zip(HEADINGS, family.solutions, strict=True):
        problem = orientation_problem(heading, aspect_ratio, setup, literal=True)
        end = states_at(problem, modular.arcs, np.array([modular.T]))[0]
        if abs(end[2] - heading) < 1e-9:
            found.append(LiteralOptimum(heading, modular, True))
            continue
        try:
            options = dataclasses.replace(OPTIONS, seeds=seeds)
            found.append(LiteralOptimum(heading, solve_min_time(problem, options), False))
        except SolverError as exc:
            found.append(LiteralOptimum(heading, None, False, str(exc).splitlines()[0]))
    others = tuple(f.solution.arcs for f in found if f.solution is not None)
    improved = []
    for f in found:
        if f.reused:
            improved.append(f)
            continue
        problem = orientation_problem(f.theta_f, aspect_ratio, setup, literal=True)
        options = dataclasses.replace(OPTIONS, starts=0, seeds=others)
        try:
            candidate = solve_min_time(problem, options)
        except SolverError:
            candidate = None
        if candidate is not None and (
            f.solution is None or candidate.T < f.solution.T * (1 - 1e-12)
        ):
            f = LiteralOptimum(f.theta_f, candidate, False)
        improved.append(f)
    _LITERAL[key] = tuple(improved)
    return _LITERAL[key]


@dataclass(frozen=True)
class OrientationData:
    """The data of the Appendix D figure.

    Attributes
    ----------
    aspect_ratio : float
    headings : numpy.ndarray, shape ``(H,)``
        The prescribed ``theta_f``.
    minimum_times : numpy.ndarray, shape ``(H,)``
    paths : numpy.ndarray, shape ``(H, M, 2)``
        ``(x, y)`` of each optimal trajectory at uniform times.
    control_t, control_u : numpy.ndarray, shape ``(H, 2 K)``
        The optimal controls as step curves (``NaN``-padded).
    start, target : numpy.ndarray, shape ``(2,)``
    initial_heading : float
    """

    aspect_ratio: float
    headings: np.ndarray
    minimum_times: np.ndarray
    paths: np.ndarray
    control_t: np.ndarray
    control_u: np.ndarray
    start: np.ndarray
    target: np.ndarray
    initial_heading: float


def orientation_data(
    aspect_ratio: float = ASPECT_RATIO, progress: Progress = no_progress
) -> OrientationData:
    """Compute the Appendix D figure for a swimmer of aspect ratio ``aspect_ratio`` (cached)."""
    key = float(aspect_ratio)
    if (key, HEADINGS) in _DATA:
        progress(1, 1)
        return _DATA[key, HEADINGS]
    family = orientation_solutions(key, HEADINGS, progress)
    paths = []
    for heading, solution in zip(HEADINGS, family.solutions, strict=True):
        times = np.linspace(0.0, solution.T, PATH_SAMPLES)
        paths.append(states_at(orientation_problem(heading, key), solution.arcs, times)[:, :2])
    control_t, control_u = control_steps(family.solutions)
    data = OrientationData(
        aspect_ratio=key,
        headings=np.array(HEADINGS),
        minimum_times=np.array([s.T for s in family.solutions]),
        paths=np.array(paths),
        control_t=control_t,
        control_u=control_u,
        start=np.array([0.0, 0.0]),
        target=np.array([1.0, 2.0]),
        initial_heading=math.pi / 2,
    )
    _DATA[key, HEADINGS] = data
    return data


def times_modulo(headings: np.ndarray, times: np.ndarray, period: float) -> tuple:
    """Minimal times when ``theta(T) = theta_f`` is read modulo ``period`` (``2 pi`` or ``pi``).

    Modulo ``pi`` (the axis of the body rather than its heading) the minimal time of
    ``theta_f`` is the smaller of those of ``theta_f`` and ``theta_f + pi``; ``headings``
    must contain both.  Returns the headings in ``[0, period)`` and their times.
    """
    headings, times = np.asarray(headings, dtype=float), np.asarray(times, dtype=float)
    wrapped = np.mod(headings, period)
    keys = np.round(wrapped, 12)
    chosen = np.unique(keys)
    best = np.array([times[keys == k].min() for k in chosen])
    return chosen, best


def _compute(progress: Progress) -> OrientationData:
    return orientation_data(ASPECT_RATIO, progress)


def draw(data: OrientationData):
    """(a) the optimal paths, coloured by ``theta_f``; (b) the controls, dashed at the minimal times."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import cm, colors
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.6))
    ax_a, ax_b = fig.subplots(1, 2)
    norm = colors.Normalize(vmin=0.0, vmax=2 * math.pi)
    cmap = matplotlib.colormaps["twilight"]
    for i, heading in enumerate(data.headings):
        colour = cmap(norm(heading))
        ax_a.plot(data.paths[i, :, 0], data.paths[i, :, 1], color=colour, lw=1.0, gid=f"path-{i}")
        ax_b.plot(data.control_t[i], data.control_u[i], color=colour, lw=0.9, gid=f"control-{i}")
        ax_b.axvline(data.minimum_times[i], color=colour, ls="--", lw=0.8, gid=f"time-{i}")
    ends = np.vstack([data.start, data.target])
    ax_a.plot(ends[:, 0], ends[:, 1], "k.", ms=10, gid="ends")
    length = 0.25
    ax_a.annotate(
        "",
        xy=(
            data.start[0] + length * math.cos(data.initial_heading),
            data.start[1] + length * math.sin(data.initial_heading),
        ),
        xytext=tuple(data.start),
        arrowprops={"arrowstyle": "->", "color": "k"},
    )
    ax_a.set_xlabel("$x$")
    ax_a.set_ylabel("$y$")
    ax_a.set_title("(a)", loc="left")
    ax_b.set_xlabel("$t$")
    ax_b.set_ylabel("$u$")
    ax_b.set_title("(b)", loc="left")
    bar = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(bar, ax=[ax_a, ax_b], label=r"$\theta_{\mathrm{f}}$", shrink=0.85)
    return fig


FIGURE = FigureSpec(
    name="orientation",
    label="fig:orientation",
    caption=(
        "Minimum-time paths (a) and controls (b) from (0,0), theta_0 = pi/2, to (1,2) with "
        "theta(T) = theta_f for 16 headings, |u| <= 5, r = 1.5 (assumed); dashed: the "
        "certified minimal times."
    ),
    compute=_compute,
    draw=draw,
)
