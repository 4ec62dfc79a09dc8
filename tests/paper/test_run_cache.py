"""The run's derivation cache and the longest-first order of ``kalman check -j``."""

from __future__ import annotations

import dataclasses
import json
import os
import pickle

import sympy as sp

import kalman.runtime.derivation_cache as derivation_cache
from kalman.claims.schedule import load_costs, record_costs, submission_order
from kalman.runtime.derivation_cache import (
    CACHE_ENV,
    cached_derivation,
    model_hash,
    run_cache,
    run_cached,
    structure,
)
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

CALLS: list[str] = []


@cached_derivation("test-trace")
def _traced_jacobian(system: ControlSystem) -> sp.Matrix:
    """The Jacobian of the field, recording each real derivation in CALLS."""
    CALLS.append(system.name)
    return sp.ImmutableMatrix(system.field.jacobian(sp.Matrix(system.states)))


def _other_model() -> ControlSystem:
    """The paper's swimmer with the sign of the shear term changed."""
    s = swimmer_in_shear()
    y = s.states[1]
    (u,) = s.controls
    field = sp.ImmutableMatrix([s.field[0] - 2 * u * y, *s.field[1:]])
    return dataclasses.replace(s, field=field)


def test_a_run_derives_once_and_reads_the_disk_afterwards():
    """Inside a run a process that has not derived it reads the pickle, equal to the derivation."""
    CALLS.clear()
    system = swimmer_in_shear()
    with run_cache() as directory:
        first = _traced_jacobian(system)
        derivation_cache._VALUES.clear()  # as in another worker process
        second = _traced_jacobian(system)
        files = sorted(p.name for p in directory.glob("*.pickle"))  # and its lock
    assert CALLS == [system.name]
    assert second == first == system.field.jacobian(sp.Matrix(system.states))
    assert files == [f"test-trace-{model_hash(system, 'test-trace')}.pickle"]


def test_a_changed_model_misses_the_cache():
    """Changing one term of the field changes the key, so it is derived and gives its own value."""
    CALLS.clear()
    system, changed = swimmer_in_shear(), _other_model()
    assert model_hash(system, "test-trace") != model_hash(changed, "test-trace")
    with run_cache():
        original = _traced_jacobian(system)
        other = _traced_jacobian(changed)
    assert len(CALLS) == 2
    assert other != original
    assert other == changed.field.jacobian(sp.Matrix(changed.states))


def test_outside_a_run_nothing_is_cached_and_the_directory_is_removed():
    """Without a run every call derives; a run's directory and variable vanish at its end."""
    CALLS.clear()
    system = swimmer_in_shear()
    with run_cache() as directory:
        assert os.environ[CACHE_ENV] == str(directory)
    assert CACHE_ENV not in os.environ and not directory.exists()
    _traced_jacobian(system)
    _traced_jacobian(system)
    assert len(CALLS) == 2


def test_a_corrupt_entry_is_derived_again():
    """An unreadable pickle is ignored and replaced by a fresh derivation."""
    CALLS.clear()
    system = swimmer_in_shear()
    with run_cache() as directory:
        (directory / f"test-trace-{model_hash(system, 'test-trace')}.pickle").write_bytes(b"junk")
        value = _traced_jacobian(system)
        again = _traced_jacobian(system)
    assert len(CALLS) == 1 and value == again


def _unevaluated_half() -> sp.Expr:
    """``(E cos 2 theta - 1)/2`` held as a product, as the Jeffery rate is printed."""
    E, theta = sp.symbols("E theta")
    return sp.Mul(sp.Rational(1, 2), E * sp.cos(2 * theta) - 1, evaluate=False)


def test_an_unevaluated_product_reads_back_as_it_was_stored():
    """A pickle of SymPy's own evaluates the product into a sum; the run's store does not."""
    half = _unevaluated_half()
    assert sp.srepr(pickle.loads(pickle.dumps(half))) != sp.srepr(half)  # SymPy's own pickle
    calls = []
    with run_cache():
        first = run_cached("test-exact", "half", lambda: calls.append(1) or [half], exact=True)
        derivation_cache._VALUES.clear()  # as in another worker process
        second = run_cached("test-exact", "half", lambda: calls.append(1) or [half], exact=True)
    assert calls == [1]
    assert structure(second) == structure(first) == (sp.srepr(half),)


def test_an_exact_entry_that_reads_back_changed_is_computed_again():
    """An exact entry whose trees differ from the structure stored with it counts as absent."""
    half = _unevaluated_half()
    calls = []
    with run_cache() as directory:
        run_cached("test-exact", "half", lambda: [half], exact=True)
        (path,) = directory.glob("test-exact-*.pickle")
        path.write_bytes(pickle.dumps(([sp.expand(half)], structure([half]))))
        derivation_cache._VALUES.clear()
        value = run_cached("test-exact", "half", lambda: calls.append(1) or [half], exact=True)
    assert calls == [1] and structure(value) == (sp.srepr(half),)


def test_submission_order_is_longest_first_after_unknown_claims():
    """Unknown costs go first in registry order, then known costs longest first, ties in order."""
    ids = ["a", "b", "c", "d", "e"]
    costs = {"a": 1.0, "c": 9.0, "d": 1.0, "e": 3.0}
    assert submission_order(ids, costs) == [1, 2, 4, 0, 3]
    assert submission_order(ids, {}) == [0, 1, 2, 3, 4]


def test_cost_history_merges_and_survives_bad_files(tmp_path):
    """Recorded times merge with older ones; an unreadable history reads as empty."""
    path = tmp_path / "costs.json"
    record_costs({"a": 1.25, "b": 2.0}, path)
    record_costs({"b": 3.0}, path)
    assert load_costs(path) == {"a": 1.25, "b": 3.0}
    assert json.loads(path.read_text()) == {"a": 1.25, "b": 3.0}
    path.write_text("not json")
    assert load_costs(path) == {}
    path.write_text('{"a": "slow", "b": -1, "c": 2}')
    assert load_costs(path) == {"c": 2.0}


def test_reports_do_not_depend_on_the_recorded_history(tmp_path, monkeypatch):
    """-j 2 with a history that reverses the submission order gives the same JSON report."""
    from kalman.claims.registry import load_registry
    from kalman.claims.report import render_json, run_claims

    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))
    ids = ["shape-parameter", "faxen-shear", "command-law"]
    selected = load_registry().select(ids)
    first = render_json(run_claims(selected, jobs=2))
    recorded = load_costs()
    assert set(recorded) == set(ids)
    record_costs({claim: float(i) for i, claim in enumerate(ids)})
    assert submission_order(ids, load_costs()) == [2, 1, 0]
    assert render_json(run_claims(selected, jobs=2)) == first
