"""The checked-in generated code is fresh, and agrees with the symbolic expressions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import sympy as sp

from kalman.analysis.controllability import kalman_determinant
from kalman.analysis.linearise import linearise, u_bar
from kalman.codegen.model_module import fresh_text, numeric_model
from kalman.systems.faxen import E, theta, y
from kalman.systems.models import swimmer_in_shear

CHECKED_IN = Path(__file__).resolve().parents[2] / "kalman" / "_generated" / "swimmer_shear.py"


def test_checked_in_module_matches_a_fresh_regeneration():
    """`kalman codegen` would not change the checked-in module."""
    assert CHECKED_IN.read_text(encoding="utf-8") == fresh_text()


def test_generated_determinant_equals_symbolic():
    """kalman_det from generated code equals the symbolic determinant at random points."""
    rng = np.random.default_rng(7)
    th, yy, ub, ee = (
        rng.uniform(-3, 3, 50),
        rng.uniform(-2, 2, 50),
        rng.uniform(-3, 3, 50),
        rng.uniform(0, 0.95, 50),
    )
    numeric = numeric_model(swimmer_in_shear()).kalman_det(0.0, yy, th, ub, ee)
    symbolic = sp.lambdify((y, theta, u_bar, E), kalman_determinant(linearise(swimmer_in_shear())))
    np.testing.assert_allclose(numeric, symbolic(yy, th, ub, ee), rtol=1e-12, atol=1e-14)
    assert not np.allclose(numeric, -symbolic(yy, th, ub, ee))
