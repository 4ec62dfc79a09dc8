"""A user's own objects work where the library's do: symbols, flows, linearisations."""

from __future__ import annotations

import pytest
import sympy as sp

import kalman
from kalman.errors import FlowError


def test_flow_with_the_users_own_symbols():
    """A flow written with sp.symbols("x y") (no assumptions) gives the built-in swimmer."""
    x, y = sp.symbols("x y")
    u = kalman.swimmer_in_shear().controls[0]
    flow = kalman.Flow("my shear", sp.Matrix([u * y, 0, 0]), controls=(u,))
    mine = kalman.swimmer_in_flow(flow)
    assert mine.field == kalman.swimmer_in_shear().field
    assert x not in flow.velocity.free_symbols and y not in flow.velocity.free_symbols


def test_swimmer_in_flow_takes_a_flow_or_a_name():
    """swimmer_in_flow accepts a Flow or a built-in name; anything else is a one-line FlowError."""
    assert kalman.swimmer_in_flow("shear") == kalman.swimmer_in_flow(kalman.shear_flow())
    with pytest.raises(FlowError, match="one of shear, poiseuille, extension, rotation"):
        kalman.swimmer_in_flow("couette")


def test_kalman_rank_and_determinant_take_the_same_object():
    """kalman_rank(lin) is the rank of kalman_matrix(lin), whose determinant is kalman_determinant."""
    lin = kalman.linearise(kalman.swimmer_in_shear())
    rank = kalman.kalman_rank(lin)
    assert rank.rank == kalman.kalman_rank(kalman.kalman_matrix(lin)).rank == 3
    assert kalman.canonical(rank.minors[0] ** 2 - kalman.kalman_determinant(lin) ** 2) == 0
    with pytest.raises(kalman.ModelError, match="Linearisation or a sympy Matrix"):
        kalman.kalman_rank("B | B1")
