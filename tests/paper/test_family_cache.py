"""Minimum-time families shared through the run's cache, and the sharing of entries between workers."""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import sys

import numpy as np
import pytest

import kalman.mintime.family_cache as family_cache
import kalman.runtime.derivation_cache as derivation_cache
from kalman.mintime.families import solve_family
from kalman.mintime.family_cache import family_content, shared_families, shared_family
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.solution import SearchOptions
from kalman.runtime.derivation_cache import run_cache, run_cached, run_cached_all
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear

OPTIONS = SearchOptions(max_arcs=4, starts=6)


def _problem(aspect_ratio: float, x_f: float = 1.0) -> MinTimeProblem:
    """From (0, 0, pi/2) to (x_f, 2) with |u| <= 1, final heading free."""
    return MinTimeProblem(
        swimmer_in_shear(),
        u_min=-1.0,
        u_max=1.0,
        initial={"x": 0.0, "y": 0.0, "theta": math.pi / 2},
        target={"x": x_f, "y": 2.0},
        parameters=shape_parameters(aspect_ratio),
        periodic=("theta",),
    )


def _same(a: object, b: object, where: str = "") -> None:
    """Recursive equality of solutions: dataclasses field by field, arrays and floats exactly."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            if f.name != "wall_time":  # the wall time of the solving process, not a result
                _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert np.array_equal(a, b, equal_nan=True), where
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, float) and math.isnan(a):
        assert isinstance(b, float) and math.isnan(b), where
    else:
        assert a == b, where


def _forget_in_process() -> None:
    """Drop what this process holds, as a fresh worker process would start."""
    family_cache._SOLVED.clear()
    derivation_cache._VALUES.clear()


@pytest.fixture
def counted(monkeypatch):
    """Count the real solves made by the family cache."""
    calls: list[int] = []

    def counting(problems, options, **kwargs):
        calls.append(len(problems))
        return solve_family(problems, options, **kwargs)

    monkeypatch.setattr(family_cache, "solve_family", counting)
    _forget_in_process()
    yield calls
    _forget_in_process()


def test_a_cached_family_equals_a_freshly_solved_one(counted):
    """A family read back from the run's disk cache equals solve_family's, field by field."""
    problems = [_problem(1.0), _problem(1.5)]
    fresh = solve_family(problems, OPTIONS)
    with run_cache() as directory:
        stored = shared_family(problems, OPTIONS)
        _forget_in_process()  # another worker of the run
        read = shared_family([_problem(1.0), _problem(1.5)], OPTIONS)
        entries = [p.name for p in directory.glob(f"{family_cache.KIND}-*.pickle")]
    assert counted == [2] and len(entries) == 1
    assert read is not stored  # unpickled from the file, not this process's object
    _same(read, fresh)
    _same(stored, fresh)


def test_a_changed_problem_or_option_misses_the_cache(counted):
    """Moving the target, changing a shape or the search gives another key and its own solve."""
    base = [_problem(1.0), _problem(1.5)]
    variants = [
        ([_problem(1.0), _problem(1.5, x_f=1.1)], OPTIONS),
        ([_problem(1.0), _problem(1.6)], OPTIONS),
        (base, dataclasses.replace(OPTIONS, seed=1)),
    ]
    contents = {family_content(p, o) for p, o in [(base, OPTIONS), *variants]}
    assert len(contents) == 4
    with run_cache():
        original = shared_family(base, OPTIONS)
        _forget_in_process()
        moved = shared_family(*variants[0])
        again = shared_family(base, OPTIONS)
    assert counted == [2, 2]  # the original was read back, the moved target solved
    assert moved.solutions[1].T != original.solutions[1].T
    _same(again, original)


def test_outside_a_run_a_family_is_solved_once_per_process(counted):
    """Without a run directory the in-process memo still shares a family between callers."""
    pair = [_problem(1.0), _problem(1.5)]
    first, second = shared_families([(pair, OPTIONS), (list(pair), OPTIONS)])
    assert counted == [2] and first is second


def _hold_then_store(directory: str, content: str, locked, release) -> None:
    """In another process: hold the entry's lock, then store ``value-of-<content>`` and let go."""
    import os

    os.environ[derivation_cache.CACHE_ENV] = directory
    path = derivation_cache._entry("test-share", content)
    with derivation_cache._claimed(path, wait=True) as mine:
        assert mine
        locked.set()
        release.wait(30)
        derivation_cache._store(path, f"value-of-{content}")


@pytest.mark.skipif(sys.platform == "win32", reason="entry locks need fcntl")
def test_workers_share_out_entries_and_wait_instead_of_recomputing():
    """run_cached_all computes the entry no one holds, then reads the one another process stored."""
    computed: list[str] = []

    def entry(content: str):
        return ("test-share", content, lambda: computed.append(content) or f"mine-{content}")

    context = multiprocessing.get_context("fork")
    locked, release = context.Event(), context.Event()
    with run_cache() as directory:
        other = context.Process(
            target=_hold_then_store, args=(str(directory), "b", locked, release)
        )
        other.start()
        assert locked.wait(30)
        run_cached_all([entry("a")])  # computed here: no one holds it
        release.set()
        values = run_cached_all([entry("b"), entry("a")])  # b: waited for, then read
        other.join(30)
    assert computed == ["a"]
    assert values == ["value-of-b", "mine-a"]


@pytest.mark.skipif(sys.platform == "win32", reason="entry locks need fcntl")
def test_an_entry_needed_while_holding_a_lock_is_computed_not_waited_for():
    """Inside a computation holding a lock, an entry another process holds is computed at once."""
    context = multiprocessing.get_context("fork")
    locked, release = context.Event(), context.Event()
    with run_cache() as directory:
        other = context.Process(
            target=_hold_then_store, args=(str(directory), "inner", locked, release)
        )
        other.start()
        assert locked.wait(30)
        try:
            value = run_cached(
                "test-share", "outer", lambda: run_cached("test-share", "inner", lambda: "own")
            )
        finally:
            release.set()
            other.join(30)
    assert value == "own"  # no wait (which would deadlock if the other waited for "outer")


def test_two_workers_sharing_families_report_as_one(monkeypatch, tmp_path):
    """-j 2 on the two claims sharing the Figure 3 families solves each once, as the serial run."""
    import kalman.claims.report as report
    from kalman.checks.figures import care_needed
    from kalman.claims.registry import load_registry
    from kalman.claims.report import render_json, run_claims

    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))  # a history of this test only
    monkeypatch.setattr(care_needed, "ASPECT_RATIOS", (1.0, 1.5, 2.0))  # inherited by the workers
    monkeypatch.setattr(care_needed, "_DATA", {})
    registry = load_registry()
    ids = ["robustness-asymmetry", "early-switch-off-shorter-paths"]
    claims = [  # both claims read the printed range r in [1, 2] on a grid of 3
        dataclasses.replace(c, data={**c.data, "grid_points": "3"})
        for c in registry.select(ids).claims
    ]
    selected = dataclasses.replace(registry.select(ids), claims=tuple(claims))
    monkeypatch.setattr(report, "load_registry", lambda folders=(): selected)  # in the workers
    log = tmp_path / "solves"

    def logged(problems, options, **kwargs):
        with log.open("a") as stream:  # one line per real solve, from any process
            stream.write(f"{len(problems)}\n")
        return solve_family(problems, options, **kwargs)

    monkeypatch.setattr(family_cache, "solve_family", logged)
    _forget_in_process()
    parallel = render_json(run_claims(selected, jobs=2))
    assert log.read_text().split() == ["3"] * 4  # four headings, each solved once by one worker
    _forget_in_process()
    monkeypatch.setattr(care_needed, "_DATA", {})
    serial = render_json(run_claims(selected, jobs=1))
    assert parallel == serial
    assert '"verdict": "inconclusive"' not in serial
