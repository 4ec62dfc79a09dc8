"""Canonical models, shared by tests, documentation and the claims registry.

Every model here is built by the general machinery (:mod:`kalman.analysis.faxen`),
never typed in by hand.
"""

from __future__ import annotations

from functools import cache

from kalman.analysis.faxen import (
    extensional_flow,
    poiseuille_flow,
    rotational_flow,
    shear_flow,
    swimmer_system,
)
from kalman.systems.system import ControlSystem

__all__ = ["BUILTIN_FLOWS", "swimmer_in_flow", "swimmer_in_shear"]

BUILTIN_FLOWS = {
    "shear": shear_flow,
    "poiseuille": poiseuille_flow,
    "extension": extensional_flow,
    "rotation": rotational_flow,
}


@cache
def swimmer_in_flow(name: str) -> ControlSystem:
    """The spheroidal swimmer (shape parameter ``E``) in a built-in flow."""
    if name not in BUILTIN_FLOWS:
        raise KeyError(name)
    return swimmer_system(BUILTIN_FLOWS[name]())


def swimmer_in_shear() -> ControlSystem:
    """The paper's model, eq. (2) (``eq:motion``): states ``(x, y, theta)``, control ``u``, parameter ``E``."""
    return swimmer_in_flow("shear")
