"""kalman: symbolic re-derivation and checking of microswimmer control theory."""

from kalman.errors import (
    FlowError,
    KalmanError,
    ModelError,
    NotControlAffineError,
    ParameterError,
)
from kalman.faxen import (
    Flow,
    extensional_flow,
    faxen_velocities,
    poiseuille_flow,
    rotational_flow,
    shape_parameter,
    shear_flow,
    swimmer_system,
)
from kalman.models import swimmer_in_flow, swimmer_in_shear
from kalman.system import ControlAffineSplit, ControlSystem

__all__ = [
    "ControlAffineSplit",
    "ControlSystem",
    "Flow",
    "FlowError",
    "KalmanError",
    "ModelError",
    "NotControlAffineError",
    "ParameterError",
    "extensional_flow",
    "faxen_velocities",
    "poiseuille_flow",
    "rotational_flow",
    "shape_parameter",
    "shear_flow",
    "swimmer_in_flow",
    "swimmer_in_shear",
    "swimmer_system",
]
