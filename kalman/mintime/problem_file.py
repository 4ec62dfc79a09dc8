"""A minimum-time problem read from a TOML file, and its solution as a plain record.

Why a file: a problem is data (a model, bounds, two ends, parameter values,
how to search), so ``kalman mintime PROBLEM.toml`` can be rerun, diffed and
shared like a sweep (:mod:`kalman.runtime.sweep`).  A problem file looks like::

    [model]
    file = "vehicle.py"        # a model file (kalman.systems.model_file), relative to
                               # this file; or  flow = "shear"  for the swimmer in a
                               # built-in flow

    [problem]                  # the fields of kalman.MinTimeProblem
    u_min = -1
    u_max = 1
    initial = { x = 0, y = 0, theta = "pi/2" }   # numbers, or text SymPy reads as one
    target = { x = 1, y = 2 }
    parameters = { E = "5/13" }
    # t_max, periodic, ... : any other field of MinTimeProblem

    [search]                   # optional: fields of kalman.SearchOptions (not seeds)
    max_arcs = 3
    global_step = "on"

Every key is checked against the fields of :class:`MinTimeProblem` and
:class:`SearchOptions`, so an option those classes gain is available here
without a change to this module; an unknown key, a missing table or a value of
the wrong type raises :class:`~kalman.errors.ParameterError` with one line.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from kalman.errors import ParameterError
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import MinTimeSolution, SearchOptions

__all__ = ["ProblemFile", "load_problem_file", "solution_record"]


@dataclass(frozen=True)
class ProblemFile:
    """A problem read from a file.

    Attributes
    ----------
    name : str
        The file stem.
    model : str
        Where the system came from (``"file vehicle.py"`` or ``"flow shear"``).
    problem : MinTimeProblem
    options : SearchOptions
    inputs : tuple of pathlib.Path
        The files read: the problem file and the model file, if any.
    """

    name: str
    model: str
    problem: MinTimeProblem
    options: SearchOptions
    inputs: tuple[Path, ...] = ()


def _table(data: Mapping[str, Any], key: str, path: Path, *, required: bool) -> dict[str, Any]:
    value = data.get(key)
    if value is None:
        if required:
            raise ParameterError(f"{path.name}: needs a [{key}] table")
        return {}
    if not isinstance(value, dict):
        raise ParameterError(f"{path.name}: {key} must be a table, got {type(value).__name__}")
    return value


def _fields(cls: type, given: Mapping[str, Any], path: Path, table: str, exclude=()) -> None:
    known = [f.name for f in dataclasses.fields(cls) if f.init and f.name not in exclude]
    unknown = sorted(set(given) - set(known))
    if unknown:
        raise ParameterError(
            f"{path.name}: [{table}] has unknown keys {unknown} (known: {', '.join(known)})"
        )


def _system(model: Mapping[str, Any], path: Path, budget_seconds: float | None):
    from kalman.systems.model_file import load_model_file
    from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow

    unknown = sorted(set(model) - {"file", "flow"})
    if unknown or len(model) != 1:
        raise ParameterError(
            f"{path.name}: [model] needs exactly one of file = 'MODEL.py' or flow = 'NAME'"
            + (f" (unknown keys {unknown})" if unknown else "")
        )
    if "flow" in model:
        flow = model["flow"]
        if flow not in BUILTIN_FLOWS:
            raise ParameterError(
                f"{path.name}: [model] flow: unknown flow {flow!r} "
                f"(one of {', '.join(BUILTIN_FLOWS)})"
            )
        return swimmer_in_flow(flow), f"flow {flow}", None
    file = model["file"]
    if not isinstance(file, str):
        raise ParameterError(f"{path.name}: [model] file must be a path, got {file!r}")
    model_path = Path(file) if Path(file).is_absolute() else path.parent / file
    loaded = load_model_file(model_path, budget_seconds=budget_seconds)
    return loaded.system, f"file {Path(file).name}", model_path


def load_problem_file(path: str | Path, *, budget_seconds: float | None = None) -> ProblemFile:
    """Read a problem file (format in the module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
    budget_seconds : float, optional
        Wall-clock limit on running a model file (:func:`kalman.systems.model_file.load_model_file`).

    Raises
    ------
    ParameterError
        For a missing or unreadable file, malformed TOML, unknown keys or bad values.
    ModelError
        For a model file that cannot be run.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"{path}: no such problem file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read it ({type(exc).__name__})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path.name}: not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"model", "problem", "search"})
    if unknown:
        raise ParameterError(f"{path.name}: unknown tables {unknown} (model, problem, search)")
    system, origin, model_path = _system(
        _table(data, "model", path, required=True), path, budget_seconds
    )
    given = _table(data, "problem", path, required=True)
    _fields(MinTimeProblem, given, path, "problem", exclude=("system",))
    for needed in ("u_min", "u_max", "initial", "target"):
        if needed not in given:
            raise ParameterError(f"{path.name}: [problem] needs {needed}")
    tuples = {k: tuple(v) for k, v in given.items() if isinstance(v, list)}
    problem = MinTimeProblem(system=system, **{**given, **tuples})
    search = _table(data, "search", path, required=False)
    _fields(SearchOptions, search, path, "search", exclude=("seeds",))
    try:
        options = SearchOptions(**search)
    except TypeError as exc:  # a value the dataclass cannot take
        raise ParameterError(f"{path.name}: [search]: {exc}") from None
    inputs = (path,) if model_path is None else (path, model_path)
    return ProblemFile(path.stem, origin, problem, options, inputs)


def _number(value: float) -> float | str:
    """A float for JSON, or its text where JSON has no number (``nan``, ``inf``)."""
    return float(value) if math.isfinite(value) else repr(float(value))


def solution_record(solution: MinTimeSolution) -> dict[str, Any]:
    """The solution as plain data (numbers, text, lists) for a JSON file.

    It holds the final time, the arcs, the switching times, ``z(T)``, ``p(0)``,
    the certificate (its kind and every condition with its measured value),
    the optimality statement, the search record and the runners-up.
    """
    certificate = solution.certificate
    coverage = solution.coverage
    problem = solution.problem
    return {
        "system": problem.system.name,
        "T": float(solution.T),
        "arcs": [
            {"kind": a.kind, "duration": float(a.duration), "control": _number(a.control)}
            for a in solution.arcs
        ],
        "switching_times": list(solution.switching_times),
        "final_state": {k: float(v) for k, v in solution.final_state.items()},
        "costate_initial": [float(v) for v in solution.costate_initial],
        "certificate": {
            "kind": certificate.kind,
            "summary": certificate.summary(),
            "normal": bool(certificate.normal),
            "conditions": [
                {
                    "name": c.name,
                    "measure": c.measure,
                    "value": _number(c.value),
                    "rule": c.rule,
                    "tolerance": float(c.tolerance),
                    "holds": bool(c.passed),
                }
                for c in certificate.conditions
            ],
        },
        "optimality": solution.optimality,
        "global_step": {
            "status": solution.global_step.status,
            "transcription_T": solution.global_step.transcription_T,
            "cold_T": solution.global_step.cold_T,
            "warm_T": solution.global_step.warm_T,
        },
        "second_order": None if solution.second_order is None else solution.second_order.summary(),
        "search": coverage.summary(),
        "runners_up": [
            {
                "kinds": list(c.kinds),
                "T": float(c.T),
                "certificate": None if c.certificate is None else c.certificate.kind,
            }
            for c in solution.runners_up
        ],
    }
