"""Section 4.2 and Appendix E: the policy that closes the sphere's orbit, and its set-up."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from kalman.checks.experiments.robustness import switching_policy
from kalman.simulation.controls import PiecewiseConstant
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem, numeric_parameter

#: ``(x(0), y(0), theta(0))`` of ``app:non-monotonicity``, as printed.
APPENDIX_E_INITIAL_STATE = (6.0635, -3.0989, 2.5725)


#: ``t*`` of ``app:non-monotonicity``, as printed.
APPENDIX_E_T_STAR = 3.5742


@dataclass(frozen=True)
class NonmonotoneSetup:
    """Initial state, policy and both stated time intervals of ``sec:results:non-monotonic``.

    Attributes
    ----------
    system : ControlSystem
    initial_state : tuple of float
    control : PiecewiseConstant
    t_final_appendix : float
        ``3 pi + 2 t*``, the interval end stated in ``app:non-monotonicity``.
    t_final_section : float
        ``5 pi``, the interval end stated in ``sec:results:non-monotonic``.
    """

    system: ControlSystem
    initial_state: tuple[float, ...]
    control: PiecewiseConstant
    t_final_appendix: float
    t_final_section: float


def nonmonotone_setup(
    t_star: float = APPENDIX_E_T_STAR,
    initial_state: Sequence[float] = APPENDIX_E_INITIAL_STATE,
    system: ControlSystem | None = None,
) -> NonmonotoneSetup:
    """The experiment of Section 4.2 / Appendix E (default: the paper's swimmer, eq. (2))."""
    t_star = numeric_parameter("t_star", t_star)
    return NonmonotoneSetup(
        system=swimmer_in_shear() if system is None else system,
        initial_state=tuple(numeric_parameter("initial_state", v) for v in initial_state),
        control=switching_policy(t_star),
        t_final_appendix=3 * math.pi + 2 * t_star,
        t_final_section=5 * math.pi,
    )
