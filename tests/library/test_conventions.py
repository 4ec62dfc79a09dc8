"""The API speaks the ecosystem's conventions: python-control's and SciPy's array layout, one
type for a state, names as strings or Symbols, the optional exports at the top level."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import kalman
from kalman.errors import ParameterError

SYSTEM = kalman.swimmer_in_shear()
X, Y, TH = SYSTEM.states
(U,) = SYSTEM.controls
PARAMETERS = {"E": 5 / 13}


def test_trajectory_states_are_shaped_like_python_control_and_scipy():
    """.t is (n_times,), .states is (n_states, n_times) like solve_ivp's y; .z its transpose."""
    run = kalman.simulate(SYSTEM, 0.3, [0.0, 0.0, 1.0], (0.0, 2.0), PARAMETERS, t_eval=[0, 1, 2])
    assert run.t.shape == (3,) and run.states.shape == (3, 3) and run.z.shape == (3, 3)
    assert np.array_equal(run.states, run.z.T) and run.names == ("x", "y", "theta")
    assert np.array_equal(run.states[2], run.component("theta"))
    assert np.array_equal(run.component(TH), run.component("theta"))  # a Symbol names it too
    assert repr(run) == "Trajectory(x, y, theta; 3 times, t in [0, 2])"
    with pytest.raises(ValueError):
        run.states[0, 0] = 1.0  # read-only, like the trajectory itself


def test_a_state_is_a_mapping_by_name_or_a_sequence_in_state_order():
    """simulate, MinTimeProblem and to_state_space take the same state either way."""
    as_list = kalman.simulate(SYSTEM, 0.3, [0.1, 0.2, 1.0], (0.0, 1.0), PARAMETERS)
    by_name = kalman.simulate(SYSTEM, 0.3, {"x": 0.1, "y": 0.2, "theta": 1.0}, (0, 1), PARAMETERS)
    by_symbol = kalman.simulate(SYSTEM, 0.3, {TH: 1.0, X: 0.1, Y: 0.2}, (0, 1), PARAMETERS)
    assert np.array_equal(as_list.z, by_name.z) and np.array_equal(as_list.z, by_symbol.z)
    with pytest.raises(ParameterError, match="missing"):
        kalman.simulate(SYSTEM, 0.3, {"x": 0.1, "y": 0.2}, (0, 1), PARAMETERS)
    named = kalman.MinTimeProblem(SYSTEM, -1, 1, {"x": 0, "y": 0, "theta": 1.5}, {"x": 1, "y": 2},
                                  PARAMETERS)  # fmt: skip
    ordered = kalman.MinTimeProblem(SYSTEM, -1, 1, [0, 0, 1.5], [1, 2, None], {"E": 5 / 13})
    assert named.initial == ordered.initial and named.target == ordered.target
    with pytest.raises(ParameterError, match="3 values in the order"):
        kalman.MinTimeProblem(SYSTEM, -1, 1, [0, 0], {"x": 1}, PARAMETERS)
    lin = kalman.to_state_space(SYSTEM, {"x": 0, "y": 0.5, "theta": 1.0}, [0.2], PARAMETERS)
    same = kalman.to_state_space(SYSTEM, [0, 0.5, 1.0], [0.2], {sp.Symbol("E", real=True): 5 / 13})
    assert np.array_equal(lin.A, same.A) and np.array_equal(lin.B, same.B)


def test_names_are_strings_or_symbols():
    """State names given as strings or as the system's Symbols mean the same states."""
    lin = kalman.linearise(SYSTEM, 0)
    assert kalman.partial_kalman_determinant(lin, [X, Y]) == kalman.partial_kalman_determinant(
        lin, ["x", "y"]
    )
    f0, f1 = SYSTEM.control_affine().drift, SYSTEM.control_affine().inputs[0]
    by_name = kalman.lie_bracket(f0, f1, ["x", "y", "theta"])
    assert by_name == kalman.lie_bracket(f0, f1, SYSTEM.states) and by_name != sp.zeros(3, 1)
    assert SYSTEM.state(TH) is SYSTEM.state("theta")


def test_the_optional_exports_are_top_level_and_lazy():
    """to_state_space, min_time_opti and refine_on_free_grid sit beside to_casadi and
    to_control, outside __all__."""
    for name in (
        "to_casadi",
        "to_control",
        "to_state_space",
        "min_time_opti",
        "refine_on_free_grid",
    ):
        assert name in dir(kalman) and name not in kalman.__all__
    assert kalman.to_state_space.__module__ == "kalman.export.interop.control"
    assert kalman.min_time_opti.__module__ == "kalman.export.interop.opti"
    assert kalman.refine_on_free_grid.__module__ == "kalman.export.interop.free_grid"
