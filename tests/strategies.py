"""Hypothesis strategies for the property tests: shapes, states, costates, controls, times.

The ranges follow the paper's model (eq. (2), ``eq:motion``): aspect ratios
``r`` in ``[1, 4]`` (sphere to a slender prolate spheroid), positions and
costates of order one, shear rates ``|u| <= 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp
from hypothesis import strategies as st

__all__ = [
    "GridAngle",
    "aspect_ratios",
    "controls",
    "costates",
    "grid_angles",
    "headings",
    "latex_token_streams",
    "observation_times",
    "positions",
    "states",
]

#: Largest magnitude of a drawn position or costate component.
COORDINATE_BOUND = 2.0

#: Largest magnitude of a drawn control (shear rate).
CONTROL_BOUND = 2.0


def aspect_ratios(min_value: float = 1.0, max_value: float = 4.0) -> st.SearchStrategy[float]:
    """Aspect ratios ``r >= 1`` of the spheroid (``E = (r^2 - 1)/(r^2 + 1)``)."""
    return st.floats(min_value=min_value, max_value=max_value)


def positions(bound: float = COORDINATE_BOUND) -> st.SearchStrategy[float]:
    """One position coordinate ``x`` or ``y``, with ``|x| <= bound``."""
    return st.floats(min_value=-bound, max_value=bound)


def headings(min_value: float = -math.pi, max_value: float = math.pi) -> st.SearchStrategy[float]:
    """Orientation angles ``theta``."""
    return st.floats(min_value=min_value, max_value=max_value)


def states(theta: st.SearchStrategy[float] | None = None) -> st.SearchStrategy[tuple]:
    """States ``(x, y, theta)``; ``theta`` drawn by :func:`headings` unless given."""
    return st.tuples(positions(), positions(), headings() if theta is None else theta)


def costates() -> st.SearchStrategy[tuple]:
    """Costates ``(p_x, p_y, p_theta)``."""
    component = st.floats(min_value=-COORDINATE_BOUND, max_value=COORDINATE_BOUND)
    return st.tuples(component, component, component)


def controls(
    min_magnitude: float = 0.0, max_magnitude: float = CONTROL_BOUND
) -> st.SearchStrategy[float]:
    """Constant controls ``u`` with ``min_magnitude <= |u| <= max_magnitude``."""
    if min_magnitude == 0.0:
        return st.floats(min_value=-max_magnitude, max_value=max_magnitude)
    magnitude = st.floats(min_value=min_magnitude, max_value=max_magnitude)
    return st.builds(lambda sign, m: sign * m, st.sampled_from((-1.0, 1.0)), magnitude)


def observation_times(min_value: float = 0.2, max_value: float = 1.5) -> st.SearchStrategy[float]:
    """Times along a trajectory at which derivatives are compared."""
    return st.floats(min_value=min_value, max_value=max_value)


@dataclass(frozen=True)
class GridAngle:
    """The angle ``numerator * pi / denominator``, known exactly and as a float.

    Exact angles let a symbolic verdict see the exceptional orientations
    (``cos theta = 0``) that no float angle hits exactly.
    """

    numerator: int
    denominator: int

    @property
    def exact(self) -> sp.Expr:
        """The angle as a SymPy expression."""
        return sp.pi * sp.Rational(self.numerator, self.denominator)

    @property
    def value(self) -> float:
        """The angle as the nearest float."""
        return float(self.exact)


def grid_angles(denominator: int = 12) -> st.SearchStrategy[GridAngle]:
    """Angles ``k pi / denominator`` in ``[-pi, pi]``."""
    return st.builds(
        GridAngle, st.integers(min_value=-denominator, max_value=denominator), st.just(denominator)
    )


#: tokens a LaTeX formula of the paper is made of, and a few it is not
LATEX_TOKENS = (
    "x", "y", r"\theta", "u", "E", "t", "r", "H_1", "H_0", "B", "A", r"\bar{u}", "0", "1",
    "2", "10", "5.49", "+", "-", "/", "^", "_", "=", "<", ">", r"\neq", r"\approx", r"\in",
    "(", ")", "[", "]", "{", "}", r"\{", r"\}", ",", "&", r"\\", r"\frac", r"\sqrt",
    r"\cos", r"\sin", r"\cdot", r"\left(", r"\right)", r"\left.", r"\mathrm{d}",
    r"\int", r"\SI", r"\per", r"\second", r"\pm", r"\text{if }", r"\begin{array}{l l}",
    r"\end{array}", r"\begin{matrix}", r"\end{matrix}", r"\dot", r"\ddot", "^T", "|",
    r"\pi", "'", "!", "%",
)  # fmt: skip


def latex_token_streams(max_size: int = 40) -> st.SearchStrategy[str]:
    """Random sequences of LaTeX tokens joined by spaces (well-formed or not)."""
    return st.lists(st.sampled_from(LATEX_TOKENS), max_size=max_size).map(" ".join)
