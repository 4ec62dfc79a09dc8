"""Canonical models, shared by tests, documentation and the claims registry.

Every model here is built by the general machinery (:mod:`kalman.systems.faxen`),
never typed in by hand.
"""

from __future__ import annotations

from functools import cache

from kalman.errors import FlowError
from kalman.systems.faxen import (
    Flow,
    extensional_flow,
    poiseuille_flow,
    rotational_flow,
    shear_flow,
    swimmer_system,
)
from kalman.systems.system import ControlSystem

__all__ = ["BUILTIN_FLOWS", "clear_cache", "swimmer_in_flow", "swimmer_in_shear"]

BUILTIN_FLOWS = {
    "shear": shear_flow,
    "poiseuille": poiseuille_flow,
    "extension": extensional_flow,
    "rotation": rotational_flow,
}


def swimmer_in_flow(flow: Flow | str) -> ControlSystem:
    """The spheroidal swimmer (shape parameter ``E``) in ``flow``.

    Parameters
    ----------
    flow : Flow or str
        A :class:`~kalman.systems.faxen.Flow`, or the name of a built-in
        flow (one of :data:`BUILTIN_FLOWS`: ``shear``, ``poiseuille``,
        ``extension``, ``rotation``).
    """
    if isinstance(flow, Flow):
        return swimmer_system(flow)
    if not isinstance(flow, str) or flow not in BUILTIN_FLOWS:
        raise FlowError(f"flow: must be a Flow or one of {', '.join(BUILTIN_FLOWS)}, got {flow!r}")
    return _builtin(flow)


@cache
def _builtin(name: str) -> ControlSystem:
    return swimmer_system(BUILTIN_FLOWS[name]())


def swimmer_in_shear() -> ControlSystem:
    """The spheroidal swimmer in shear (Moreau et al. 2021): states ``(x, y, theta)``, control ``u``, parameter ``E``."""
    return swimmer_in_flow("shear")


def clear_cache() -> None:
    """Forget the built-in systems derived so far (they are derived again on next use)."""
    _builtin.cache_clear()
