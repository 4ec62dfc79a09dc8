"""Declared parameter sweeps: a small TOML file, one independent task per point, a tidy table.

Why a file and not a script: a sweep is data (an experiment, the parameters
with their values, the outputs), so it can be read, diffed and rerun on a
laptop or a cluster unchanged.  A sweep file looks like::

    [sweep]
    name = "figure3-shapes"                  # file stem of the outputs
    title = "Endpoint miss of a policy tailored to another shape"
    experiment = "figure3-point"             # a registered experiment, called once per point
    outputs = ["endpoint_miss", "path_deviation"]
    seed = 20210527                          # optional: one derived seed per point

    [constants]                              # optional keyword arguments of every call
    samples = 401

    [[axis]]                                 # the grid is the product of the axes, in order
    name = "theta0"
    values = ["pi/4", "pi/2"]                # numbers, or formulas of numbers (pi/4, 5/13)

    [[axis]]
    name = "aspect_ratio"
    linspace = [1.0, 2.0, 5]                 # start, stop, count

    [figure]
    kind = "heatmap"                         # or "line"
    x = "aspect_ratio"
    y = "theta0"                             # heatmap: the other axis; line: omitted
    series = "..."                           # line: one curve per value of this axis
    facet = "..."                            # optional: one panel per value of this axis
    values = ["endpoint_miss"]               # one row of panels per output
    log_x = false

A sweep file is data, as safe to open as a CSV: values are read by
:func:`kalman.latex.plain_text.read_number` (never by ``eval``), and the
experiment is a *name* looked up in a registry, never an import path, so a
file cannot call an arbitrary function.  An experiment is registered by the
library (:func:`register_experiment`) or by an installed client package under
the entry-point group :data:`EXPERIMENT_GROUP` in its ``pyproject.toml``::

    [project.entry-points."kalman.experiments"]
    figure3-point = "mypaper.sweeps:figure3_point"

(a file may also name the experiment by that entry point's value,
``"mypaper.sweeps:figure3_point"``, which must then be registered).
``kalman sweep --experiments`` lists them.

The experiment function receives the point's parameters (and constants, and
``seed`` when the sweep declares one) as keyword arguments and returns a
mapping with every declared output (numbers, or short text such as a
status).  Points run through :func:`kalman.runtime.tasks.run_tasks`, so the
table is the same for every scheduler; the seed of point ``k`` is
``chunk_seeds(seed, points)[k]``.  The arguments are checked against the
function's signature before the first point runs, and an exception raised by
the experiment becomes one :class:`~kalman.errors.SolverError` naming the
point.
"""

from __future__ import annotations

import inspect
import itertools
import math
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from kalman.errors import KalmanError, ParameterError, SolverError
from kalman.runtime.files import read_text_file
from kalman.runtime.tasks import Scheduler, chunk_seeds, run_tasks
from kalman.systems.system import numeric_parameter

__all__ = [
    "EXPERIMENT_GROUP",
    "MAX_POINTS",
    "Axis",
    "FigurePlan",
    "SweepResult",
    "SweepSpec",
    "find_experiment",
    "load_sweep",
    "register_experiment",
    "registered_experiments",
    "render_csv",
    "run_sweep",
    "sweep_points",
]

FigureKind = Literal["heatmap", "line"]

#: the most points a sweep may have (checked before any array is made)
MAX_POINTS = 100_000

#: the entry-point group under which installed packages register their sweep experiments
EXPERIMENT_GROUP = "kalman.experiments"

#: experiments registered in code by :func:`register_experiment`, by name
_REGISTERED: dict[str, Callable[..., Mapping[str, Any]]] = {}

_NAME_CHARACTERS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789-_.")


def register_experiment(name: str) -> Callable[[Callable], Callable]:
    """Register the decorated function as the sweep experiment ``name`` (code, not data).

    Examples
    --------
    >>> @register_experiment("doc-square")
    ... def square(x: float) -> dict[str, float]:
    ...     return {"square": x * x}
    >>> find_experiment("doc-square")(x=3.0)
    {'square': 9.0}
    """
    if not isinstance(name, str) or not name or not set(name) <= _NAME_CHARACTERS:
        raise ParameterError(f"experiment name: letters, digits, '-', '_' and '.', got {name!r}")

    def register(function: Callable) -> Callable:
        _REGISTERED[name] = function
        return function

    return register


def _entry_points() -> dict[str, Any]:
    from importlib.metadata import entry_points

    return {ep.name: ep for ep in entry_points(group=EXPERIMENT_GROUP)}


def registered_experiments() -> dict[str, str]:
    """Every registered experiment's name and where it comes from, sorted by name."""
    found = {name: f"{f.__module__}:{f.__qualname__}" for name, f in _REGISTERED.items()}
    found |= {name: ep.value for name, ep in _entry_points().items()}
    return dict(sorted(found.items()))


def find_experiment(name: str) -> Callable[..., Mapping[str, Any]]:
    """The registered experiment ``name`` (or the entry point whose value is ``name``).

    Raises
    ------
    ParameterError
        For a name nobody registered, naming the registered ones; an import
        path that is not registered is refused like any other unknown name.
    """
    if name in _REGISTERED:
        return _REGISTERED[name]
    points = _entry_points()
    chosen = points.get(name) or next((ep for ep in points.values() if ep.value == name), None)
    if chosen is None:
        known = ", ".join(registered_experiments()) or "none"
        raise ParameterError(
            f"experiment: {name!r} is not a registered experiment (registered: {known}); "
            f"an experiment is registered by an installed package, never named by import path"
        )
    try:
        target = chosen.load()
    except Exception as exc:  # an installed package that fails to import
        raise ParameterError(
            f"experiment {chosen.name!r}: cannot load {chosen.value} ({exc})"
        ) from None
    if not callable(target):
        raise ParameterError(f"experiment {chosen.name!r}: {chosen.value} is not callable")
    return target


@dataclass(frozen=True)
class Axis:
    """One swept parameter and its values, in order."""

    name: str
    values: tuple[float, ...]


@dataclass(frozen=True)
class FigurePlan:
    """How the table is drawn (see the module docstring)."""

    kind: FigureKind
    x: str
    values: tuple[str, ...]
    y: str | None = None
    series: str | None = None
    facet: str | None = None
    log_x: bool = False


@dataclass(frozen=True)
class SweepSpec:
    """A sweep file, validated.

    Attributes
    ----------
    name, title : str
    experiment : str
        The name of a registered experiment (:func:`find_experiment`).
    axes : tuple of Axis
        The grid is their product, the last axis varying fastest.
    outputs : tuple of str
    constants : Mapping[str, object]
    seed : int or None
    figure : FigurePlan
    """

    name: str
    title: str
    experiment: str
    axes: tuple[Axis, ...]
    outputs: tuple[str, ...]
    figure: FigurePlan
    constants: Mapping[str, Any] = field(default_factory=dict)
    seed: int | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        """The table's columns: the axes, then the outputs."""
        return (*(a.name for a in self.axes), *self.outputs)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _table(data: Mapping[str, Any], key: str, where: str) -> Mapping[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, Mapping):
        raise ParameterError(f"{where}: [{key}] must be a table")
    return value


def _text(table: Mapping[str, Any], key: str, where: str, default: str | None = None) -> str:
    value = table.get(key, default)
    if not isinstance(value, str) or not value.strip():
        raise ParameterError(f"{where}: '{key}' must be a non-empty string")
    return value


def _names(table: Mapping[str, Any], key: str, where: str) -> tuple[str, ...]:
    value = table.get(key)
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ParameterError(f"{where}: '{key}' must be a non-empty list of names")
    return tuple(value)


def _axis(entry: object, where: str) -> Axis:
    if not isinstance(entry, Mapping):
        raise ParameterError(f"{where}: each [[axis]] must be a table")
    name = _text(entry, "name", where)
    label = f"{where}: axis {name!r}"
    if ("values" in entry) == ("linspace" in entry):
        raise ParameterError(f"{label}: give exactly one of 'values' or 'linspace'")
    if "values" in entry:
        raw = entry["values"]
        if not isinstance(raw, list) or not raw:
            raise ParameterError(f"{label}: 'values' must be a non-empty list")
        values = tuple(numeric_parameter(f"{label} values", v) for v in raw)
    else:
        raw = entry["linspace"]
        if not isinstance(raw, list) or len(raw) != 3 or isinstance(raw[2], bool):
            raise ParameterError(f"{label}: 'linspace' must be [start, stop, count]")
        start, stop = (numeric_parameter(f"{label} linspace", v) for v in raw[:2])
        if not isinstance(raw[2], int) or not 1 <= raw[2] <= MAX_POINTS:
            raise ParameterError(
                f"{label}: the count of 'linspace' must be an integer from 1 to {MAX_POINTS}"
            )
        values = tuple(float(v) for v in np.linspace(start, stop, raw[2]))
    if len(set(values)) != len(values):
        raise ParameterError(f"{label}: values must be distinct")
    return Axis(name, values)


def _figure(table: Mapping[str, Any], axes: tuple[str, ...], outputs: tuple[str, ...], where: str):
    kind = table.get("kind")
    if kind not in ("heatmap", "line"):
        raise ParameterError(f"{where}: [figure] kind must be 'heatmap' or 'line', got {kind!r}")
    values = _names(table, "values", f"{where}: [figure]")
    unknown = sorted(set(values) - set(outputs))
    if unknown:
        raise ParameterError(f"{where}: [figure] values {unknown} are not outputs")
    roles = {"x": table.get("x"), "y": table.get("y"), "series": table.get("series"),
             "facet": table.get("facet")}  # fmt: skip
    for role, name in roles.items():
        if name is not None and name not in axes:
            raise ParameterError(f"{where}: [figure] {role} = {name!r} is not an axis")
    if roles["x"] is None or (kind == "heatmap") != (roles["y"] is not None):
        raise ParameterError(f"{where}: [figure] needs x, and y exactly for a heatmap")
    used = [n for n in roles.values() if n is not None]
    if len(used) != len(set(used)):
        raise ParameterError(f"{where}: [figure] uses one axis twice")
    if sorted(used) != sorted(axes):
        free = sorted(set(axes) - set(used))
        raise ParameterError(f"{where}: [figure] does not place the axes {free}")
    log_x = table.get("log_x", False)
    if not isinstance(log_x, bool):
        raise ParameterError(f"{where}: [figure] log_x must be true or false")
    return FigurePlan(kind, roles["x"], values, roles["y"], roles["series"], roles["facet"], log_x)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file.

    Raises
    ------
    ParameterError
        For a missing or unreadable file, bad TOML, or any invalid entry,
        with the file name and the key in the message.
    """
    path = Path(path)
    where = path.name
    text = read_text_file(path, "sweep file", error=ParameterError)
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise ParameterError(f"{where}: not valid TOML ({_first_line(exc)})") from None
    sweep = _table(data, "sweep", where)
    name = _text(sweep, "name", where)
    if not all(c.isalnum() or c in "-_" for c in name):
        raise ParameterError(f"{where}: 'name' may hold letters, digits, '-' and '_' only")
    experiment = _text(sweep, "experiment", where)
    outputs = _names(sweep, "outputs", where)
    seed = sweep.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ParameterError(f"{where}: 'seed' must be a non-negative integer")
    entries = data.get("axis")
    if not isinstance(entries, list) or not entries:
        raise ParameterError(f"{where}: needs at least one [[axis]]")
    axes = tuple(_axis(e, where) for e in entries)
    if math.prod(len(a.values) for a in axes) > MAX_POINTS:
        raise ParameterError(f"{where}: the grid has more than {MAX_POINTS} points; sweep less")
    axis_names = tuple(a.name for a in axes)
    constants = dict(_table(data, "constants", where))
    clash = sorted(set(axis_names) & set(constants) | ({"seed"} & set(constants)))
    if len(set(axis_names)) != len(axis_names) or clash or len(set(outputs)) != len(outputs):
        raise ParameterError(f"{where}: axis, constant and output names must be distinct")
    figure = _figure(_table(data, "figure", where), axis_names, outputs, where)
    title = _text(sweep, "title", where, default=name)
    return SweepSpec(name, title, experiment, axes, outputs, figure, constants, seed)


def sweep_points(spec: SweepSpec) -> list[dict[str, float]]:
    """The grid's points in table order (the product of the axes, last axis fastest)."""
    names = [a.name for a in spec.axes]
    return [dict(zip(names, combo)) for combo in itertools.product(*(a.values for a in spec.axes))]


def _cell(output: str, value: object) -> float | int | str:
    if isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value)).lower()
    if isinstance(value, (int, np.integer)):
        return int(value)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"output {output!r}: not a number or text, got {value!r}") from None


def _point_text(arguments: Mapping[str, Any], axes: tuple[str, ...]) -> str:
    return ", ".join(f"{k} = {arguments[k]!r}" for k in axes)


def _run_point(task) -> tuple[float | str, ...]:
    """One point: call the experiment and return its outputs in declared order."""
    name, function, outputs, axes, arguments = task
    try:
        result = function(**arguments)
    except KalmanError:
        raise  # already one line naming what is wrong
    except Exception as exc:  # the experiment's own failure: one line, naming the point
        first = str(exc).strip().splitlines()
        reason = f"{type(exc).__name__}: {first[0]}" if first else type(exc).__name__
        raise SolverError(
            f"experiment {name!r} failed at {_point_text(arguments, axes)}: {reason[:200]}"
        ) from None
    if not isinstance(result, Mapping):
        raise ParameterError(f"experiment {name!r}: must return a mapping of outputs")
    missing = [o for o in outputs if o not in result]
    if missing:
        raise ParameterError(f"experiment {name!r}: did not return the outputs {missing}")
    return tuple(_cell(o, result[o]) for o in outputs)


def _check_arguments(name: str, function: Callable, arguments: Mapping[str, Any]) -> None:
    """Refuse, before any point runs, arguments the experiment does not take."""
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):  # a builtin without a signature: let the call decide
        return
    try:
        signature.bind(**arguments)
    except TypeError as exc:
        raise ParameterError(
            f"experiment {name!r}: the sweep's axes and constants do not fit its arguments "
            f"({exc}; it takes {', '.join(signature.parameters) or 'none'})"
        ) from None


@dataclass(frozen=True)
class SweepResult:
    """The table of a sweep (one row per point, in grid order) and where it ran."""

    spec: SweepSpec
    rows: tuple[tuple[float | str, ...], ...]
    workers: tuple[str, ...]

    def column(self, name: str) -> list[float | str]:
        """The values of one column, in row order."""
        return [row[self.spec.columns.index(name)] for row in self.rows]


def run_sweep(spec: SweepSpec, *, scheduler: str | Scheduler | None = None) -> SweepResult:
    """Run every point of ``spec`` as an independent task; rows come in grid order."""
    function = find_experiment(spec.experiment)  # fail before any work if unknown
    axes = tuple(a.name for a in spec.axes)
    points = sweep_points(spec)
    seeds = chunk_seeds(spec.seed, len(points)) if spec.seed is not None else None
    tasks = []
    for k, point in enumerate(points):
        arguments = {**spec.constants, **point}
        if seeds is not None:
            arguments["seed"] = seeds[k]
        tasks.append((spec.experiment, function, spec.outputs, axes, arguments))
    _check_arguments(spec.experiment, function, tasks[0][-1])
    run = run_tasks(_run_point, tasks, scheduler=scheduler, description=spec.name)
    rows = tuple(
        (*point.values(), *outputs) for point, outputs in zip(points, run.results, strict=True)
    )
    return SweepResult(spec, rows, run.workers)


def _csv_cell(value: float | int | str) -> str:
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        if any(c in value for c in ',"\n'):
            return '"' + value.replace('"', '""') + '"'
        return value
    if math.isnan(value):
        return "nan"
    return repr(float(value))


def render_csv(result: SweepResult) -> str:
    """The tidy table as CSV: a header, then one row per point (shortest round-trip floats)."""
    lines = [",".join(result.spec.columns)]
    lines += [",".join(_csv_cell(v) for v in row) for row in result.rows]
    return "\n".join(lines) + "\n"
