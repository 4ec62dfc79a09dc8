"""Arcs of a bang/singular control and their exact sensitivities.

An extremal of the minimum-time problem ``eq:ocp`` is a concatenation of
arcs (``bangarc``): bang arcs at ``u_min`` or ``u_max`` and singular arcs, on
which ``u`` is the singular control of :func:`kalman.analysis.pontryagin.singular_control`
(``u = 0`` for the swimmer of eq. (2)).  Along an arc the state and costate
``w = (z, p)`` follow the Hamiltonian system ``dz/dt = f``, ``dp/dt = -dH/dz``.

A :class:`Propagator` maps a batch of arc starts ``w_0`` and durations
``tau`` to the arc ends ``w_1``, together with the exact derivatives the
shooting method needs: ``Psi = dw_1/dw_0`` (the transition matrix of the
variational equation) and ``dw_1/dtau``, the Hamiltonian field at the end.
Chaining them gives the derivative of the final state with respect to every
duration: lengthening arc ``i`` adds its field at its end, transported along
the later arcs by their transition matrices.

* :class:`ShearSwimmerArcs` uses the closed forms of :mod:`kalman.numerics.jeffery_arcs`
  (Jeffery arcs and straight singular arcs), with ``Psi`` in closed form.  It
  is chosen by the structure of the equations
  (:func:`kalman.analysis.orientation.shear_arc_structure`), with the turning
  ``w(u)``, shear ``s(u)`` and shape ``epsilon`` derived from the system;
* :class:`IntegratedArcs` serves any other single-input control-affine system:
  the Hamiltonian system and its variational equation, generated with SymPy
  once per system, are integrated with SciPy's ``DOP853`` (the integrator of
  :func:`kalman.numerics.simulate.simulate`) at ``rtol = atol = 1e-12``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import sympy as sp

from kalman.analysis.orientation import shear_arc_structure
from kalman.errors import ModelError
from kalman.numerics.hamiltonian_numerics import (
    HamiltonianNumerics,
    SymbolicHamiltonian,
    _vectorised,
    cached_hamiltonian,
    hamiltonian_numerics,
    symbolic_hamiltonian,
    system_key,
)
from kalman.numerics.integrated_arcs import IntegratedArcs
from kalman.numerics.jeffery_arcs import _jeffery_arc_with_trig, jeffery_arc, jeffery_states
from kalman.numerics.propagation import (
    ARC_KINDS,
    INTEGRATION_TOLERANCE,
    ROUGH_TOLERANCE,
    Arc,
    ArcKind,
    ArcStep,
    Propagator,
    arc_costates,
)
from kalman.systems.system import ControlSystem

__all__ = [
    "ARC_KINDS",
    "INTEGRATION_TOLERANCE",
    "ROUGH_TOLERANCE",
    "Arc",
    "ArcKind",
    "ArcStep",
    "HamiltonianNumerics",
    "IntegratedArcs",
    "Propagator",
    "ShearSwimmerArcs",
    "SymbolicHamiltonian",
    "arc_costates",
    "cached_hamiltonian",
    "hamiltonian_numerics",
    "propagator_for",
    "symbolic_hamiltonian",
    "system_key",
]


class ShearSwimmerArcs(Propagator):
    """Closed-form arcs of a field with the structure of the swimmer in shear.

    The field is ``dtheta/dt = w(u) (epsilon cos 2theta - 1)/2``, ``dy/dt = sin
    theta``, ``dx/dt = cos theta + s(u) y``
    (:func:`kalman.analysis.orientation.shear_arc_structure`).  Arcs with ``w
    != 0`` are Jeffery arcs (:func:`kalman.numerics.jeffery_arcs.jeffery_arc`),
    arcs with ``w = 0`` are straight.  The costate follows from the transition
    matrix, ``p_1 = Phi^{-T} p_0``: ``p_x`` is constant, ``p_y(t) = p_y(0) - s t
    p_x`` and ``p_theta(t) = (omega_0 p_theta(0) - N_13 p_x - N_23
    p_y(t))/omega(t)`` (``omega = dtheta/dt``, ``N_13``, ``N_23`` the numerators
    of ``Phi_13``, ``Phi_23``), which keeps ``H`` constant; on a straight arc
    ``p_theta(t) = p_theta(0) + t (p_x sin theta - p_y cos theta)``.  ``Psi`` is
    the derivative of these formulas.

    Parameters
    ----------
    E_value : float
        The shape ``epsilon``, ``0 <= epsilon < 1``.
    numerics : HamiltonianNumerics
    turning, shear : callable, optional
        ``w`` and ``s`` as functions of the control array; ``None`` is the
        identity (as in the normal form :func:`kalman.analysis.jeffery.normal_form`).
    """

    def __init__(
        self,
        E_value: float,
        numerics: HamiltonianNumerics,
        turning: Callable[[np.ndarray], np.ndarray] | None = None,
        shear: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.E = float(E_value)
        self.numerics = numerics
        self._turning = turning
        self._shear = shear

    def _coefficients(self, control, singular) -> tuple[np.ndarray, np.ndarray]:
        """``(w, s)`` of each arc; singular arcs take the constant singular control."""
        singular = np.asarray(singular, dtype=bool)
        value = self.numerics.singular_value
        if value is None and np.any(singular):
            raise ModelError("singular: this system has no constant singular control")
        u = np.where(singular, 0.0 if value is None else value, np.asarray(control, dtype=float))
        w = u if self._turning is None else self._turning(u)
        s = u if self._shear is None else self._shear(u)
        return w, s

    def states(self, z0, control, singular, times) -> np.ndarray:
        """Closed-form states (:func:`kalman.numerics.jeffery_arcs.jeffery_states`)."""
        w, s = self._coefficients(control, singular)
        return jeffery_states(z0, w, times, self.E, s)

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Closed-form ends, costates, ``Psi`` and end rates (see the class docstring)."""
        E_value = self.E
        w, shear = self._coefficients(control, singular)
        tau = np.asarray(tau, dtype=float)
        arc, (s0, c0, s1, c1) = _jeffery_arc_with_trig(z0, w, tau, E_value, shear)
        z1, Phi = arc.state, arc.transition
        th0, th1 = z0[:, 2], z1[:, 2]
        px, py, pt0 = p0[:, 0], p0[:, 1], p0[:, 2]
        straight = w == 0
        any_straight = bool(straight.any())
        st = Phi[:, 0, 1]  # s tau
        py1 = py - st * px
        om0, om1 = arc.omega0, arc.omega1
        om0s = np.where(straight, 1.0, om0) if any_straight else om0
        om1s = np.where(straight, 1.0, om1) if any_straight else om1
        n13 = Phi[:, 0, 2] * om0
        n23 = Phi[:, 1, 2] * om0
        pt1 = (om0 * pt0 - n13 * px - n23 * py1) / om1s
        ratio = om1 / om0s  # dtheta1/dtheta0
        wE = w * E_value
        sin_2th1 = np.sin(2 * th1)
        d_om0 = -wE * np.sin(2 * th0)
        d_om1 = -wE * sin_2th1
        dn13 = -s1 * ratio + s0 + shear * n23 / om0s - st * c0
        dn23 = c1 * ratio - c0
        d_theta = (d_om0 * pt0 - dn13 * px - dn23 * py1 - pt1 * d_om1 * ratio) / om1s
        d_px = (-n13 + st * n23) / om1s
        d_py = -n23 / om1s
        d_pt = om0 / om1s
        if any_straight:
            pt1 = np.where(straight, pt0 + tau * (px * s0 - py * c0), pt1)
            d_theta = np.where(straight, tau * (px * c0 + py * s0), d_theta)
            d_px = np.where(straight, tau * s0, d_px)
            d_py = np.where(straight, -tau * c0, d_py)
            d_pt = np.where(straight, 1.0, d_pt)
        B = z0.shape[0]
        Psi = np.zeros((B, 6, 6))
        Psi[:, :3, :3] = Phi
        Psi[:, 3, 3] = 1.0
        Psi[:, 4, 3] = -st
        Psi[:, 4, 4] = 1.0
        Psi[:, 5, 2] = d_theta
        Psi[:, 5, 3] = d_px
        Psi[:, 5, 4] = d_py
        Psi[:, 5, 5] = d_pt
        # (state, costate) and its rate; dp/dt = -dH/dz at the end:
        # (0, -s p_x, p_x sin th - p_y cos th + w epsilon p_theta sin 2th)
        out = np.empty((B, 12))
        out[:, :3] = z1
        out[:, 3] = px
        out[:, 4] = py1
        out[:, 5] = pt1
        out[:, 6:9] = arc.rate
        out[:, 9] = 0.0
        out[:, 10] = -shear * px
        out[:, 11] = px * s1 - py1 * c1 + wE * pt1 * sin_2th1
        return ArcStep(z1, out[:, 3:6], Psi, out[:, 6:])

    def state_step(self, z0, control, singular, tau):
        """End states, ``Phi`` and end rates from :func:`kalman.numerics.jeffery_arcs.jeffery_arc`."""
        w, s = self._coefficients(control, singular)
        arc = jeffery_arc(z0, w, np.asarray(tau, dtype=float), self.E, s)
        return arc.state, arc.transition, arc.rate


# ---------------------------------------------------------------------------
# choosing a propagator
# ---------------------------------------------------------------------------


def _closed_form(
    system: ControlSystem, parameters: Mapping[str, float], numerics: HamiltonianNumerics
) -> ShearSwimmerArcs | None:
    """The closed-form propagator when the structure of ``system`` allows it, else ``None``.

    The structure (:func:`kalman.analysis.orientation.shear_arc_structure`) gives
    ``w(u)``, ``s(u)`` and ``epsilon``; the arcs need ``0 <= epsilon < 1`` at the
    parameter values, a singular control that is absent or constant, and ``s =
    0`` wherever ``w = 0`` (the straight arcs), proved at the real roots of ``w``.
    """
    try:
        structure = shear_arc_structure(system)
    except ModelError:
        return None
    values = dict(zip(system.parameters, system.parameter_values(parameters)))
    epsilon = structure.shape.subs(values)
    if not epsilon.is_number or not (0 <= float(epsilon) < 1):
        return None
    if numerics.singular_feedback is not None and numerics.singular_value is None:
        return None
    if numerics.singular_costate_feedback is not None:
        return None
    (u,) = system.controls
    w, s = structure.turning.subs(values), structure.shear.subs(values)
    try:
        roots = sp.solve(w, u)
    except NotImplementedError:
        return None
    if any(not sp.simplify(s.subs(u, root)).is_zero for root in roots):
        return None

    def generated(expr: sp.Expr) -> Callable[[np.ndarray], np.ndarray] | None:
        if expr == u:
            return None  # the identity: the control array itself
        fn = _vectorised([expr], [u])
        return lambda control: np.broadcast_to(fn(control)[:, 0], np.shape(control)).astype(float)

    return ShearSwimmerArcs(float(epsilon), numerics, generated(w), generated(s))


_PROPAGATORS: dict[tuple, Propagator] = {}


def propagator_for(system: ControlSystem, parameters: Mapping[str, float]) -> Propagator:
    """The closed-form propagator where the structure of the equations allows it, else the integrated one.

    The closed form is chosen by :func:`kalman.analysis.orientation.shear_arc_structure`
    (never by comparison with a built-in model), with coefficients derived from
    ``system``.  Generated once per system and parameter values (cached).
    """
    key = system_key(system, system.parameter_values(parameters))
    if key in _PROPAGATORS:
        return _PROPAGATORS[key]
    numerics = hamiltonian_numerics(system, parameters)
    out: Propagator | None = _closed_form(system, parameters, numerics)
    if out is None:
        out = IntegratedArcs(system, parameters, numerics)
    _PROPAGATORS[key] = out
    return out
