"""Control systems: construction, control-affine split, and bad input."""

from __future__ import annotations

import pytest
import sympy as sp

from kalman import (
    ControlSystem,
    ModelError,
    ParameterError,
    swimmer_in_shear,
)
from kalman.errors import NotControlAffineError
from kalman.systems.canonical import is_zero

a, b, v, k = sp.symbols("a b v k", real=True)


def test_swimmer_split_is_drift_plus_shear():
    """eq. (2) splits as f0 = (cos, sin, 0) plus u f1 = u (y, 0, (E cos 2theta - 1)/2)."""
    s = swimmer_in_shear()
    split = s.control_affine()
    x, y, th = s.states
    (E,) = s.parameters
    assert list(split.drift) == [sp.cos(th), sp.sin(th), 0]
    assert all(
        is_zero(p - q) for p, q in zip(split.inputs[0], [y, 0, (E * sp.cos(2 * th) - 1) / 2])
    )


def test_not_control_affine_raises():
    """A field quadratic in the control is rejected with a message naming the control."""
    s = ControlSystem.from_equations("sq", {a: v**2, b: a}, controls=[v])
    with pytest.raises(NotControlAffineError, match="not affine in the control v"):
        s.control_affine()


def test_user_system_from_equations():
    """A user's own system is accepted and split, without touching the library."""
    s = ControlSystem.from_equations("osc", {a: b, b: -k * a + v}, controls=[v], parameters=[k])
    split = s.control_affine()
    assert list(split.inputs[0]) == [0, 1]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"field": sp.ImmutableMatrix([a])}, "column of length 2"),
        ({"field": sp.ImmutableMatrix([a, sp.Symbol("q")])}, "undeclared symbols"),
        ({"states": ()}, "at least one state"),
        ({"controls": (a,)}, "names must be distinct"),
    ],
)
def test_malformed_systems_raise(kwargs, message):
    """Malformed systems raise ModelError with the argument and the rule."""
    base = {
        "name": "m",
        "states": (a, b),
        "controls": (v,),
        "parameters": (),
        "field": sp.ImmutableMatrix([b, v]),
    }
    base.update(kwargs)
    with pytest.raises(ModelError, match=message):
        ControlSystem(**base)


def test_unknown_state_name():
    """Asking for an unknown state names it and lists the known ones."""
    with pytest.raises(ModelError, match="unknown state name 'z'.*x, y, theta"):
        swimmer_in_shear().state("z")


@pytest.mark.parametrize(
    ("value", "message"),
    [("abc", "real number"), (float("nan"), "finite"), (float("inf"), "finite")],
)
def test_bad_parameter_values(value, message):
    """Non-numeric and non-finite parameter values raise ParameterError naming the parameter."""
    with pytest.raises(ParameterError, match=f"E: must be .*{message}"):
        swimmer_in_shear().parameter_values({"E": value})


def test_missing_and_extra_parameters():
    """Missing and unknown parameter names are reported."""
    s = swimmer_in_shear()
    with pytest.raises(ParameterError, match="E: a value is required"):
        s.parameter_values({})
    with pytest.raises(ParameterError, match="unknown names"):
        s.parameter_values({"E": 0.1, "zz": 1})


def test_repr_names_the_symbols_not_the_field():
    """``repr`` of a system is one short line: its name and symbols, never the field."""
    from kalman.systems.faxen import Flow, swimmer_system

    x, y, u = sp.symbols("x y u", real=True)
    system = swimmer_system(Flow("poiseuille", sp.ImmutableMatrix([u * (1 - y**2), 0, 0])))
    text = repr(system)
    assert "\n" not in text and len(text) < 120
    assert text.startswith("ControlSystem(") and "states=(x, y, theta)" in text
    assert "controls=(u,)" in text


def test_control_affine_split_is_computed_once_and_not_pickled():
    """The split is kept on the system, equal to a fresh one, and a pickle holds fields only."""
    import pickle

    from kalman.systems.models import swimmer_in_shear

    system = swimmer_in_shear()
    first = system.control_affine()
    assert system.control_affine() is first
    copy = pickle.loads(pickle.dumps(system))
    assert "_control_affine" not in copy.__dict__
    assert copy.control_affine() == first
