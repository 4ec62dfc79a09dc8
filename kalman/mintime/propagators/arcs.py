"""Arcs of a bang/singular control and their exact sensitivities.

An extremal of the minimum-time problem (Pontryagin's maximum principle,
Pontryagin et al. 1962) is a concatenation of arcs: bang arcs at ``u_min`` or
``u_max`` and singular arcs, on which ``u`` is the singular control of
:func:`kalman.analysis.pontryagin.singular_control` (``u = 0`` for
the swimmer in shear of Moreau et al. (2021)).  Along an arc the state and costate
``w = (z, p)`` follow the Hamiltonian system ``dz/dt = f``, ``dp/dt = -dH/dz``.

A :class:`Propagator` maps a batch of arc starts ``w_0`` and durations
``tau`` to the arc ends ``w_1``, together with the exact derivatives the
shooting method needs: ``Psi = dw_1/dw_0`` (the transition matrix of the
variational equation) and ``dw_1/dtau``, the Hamiltonian field at the end.
Chaining them gives the derivative of the final state with respect to every
duration: lengthening arc ``i`` adds its field at its end, transported along
the later arcs by their transition matrices.

* :class:`ShearSwimmerArcs` uses the closed forms of :mod:`kalman.mintime.propagators.jeffery_arcs`
  (Jeffery arcs and straight singular arcs), with ``Psi`` in closed form.  It
  is chosen by the structure of the equations
  (:func:`kalman.analysis.orientation.shear_arc_structure`), with the turning
  ``w(u)``, shear ``s(u)`` and shape ``epsilon`` derived from the system;
* :class:`IntegratedArcs` serves any other single-input control-affine system:
  the Hamiltonian system and its variational equation, generated with SymPy
  once per system, are integrated with SciPy's ``DOP853`` (the integrator of
  :func:`kalman.simulation.simulate.simulate`) at ``rtol = atol = 1e-12``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import sympy as sp

from kalman.analysis.orientation import shear_arc_structure
from kalman.codegen.hamiltonian import (
    HamiltonianNumerics,
    hamiltonian_numerics,
    system_key,
    vectorised,
)
from kalman.codegen.kernels import numba_available
from kalman.errors import ModelError, ParameterError
from kalman.mintime.propagators.integrated_arcs import IntegratedArcs
from kalman.mintime.propagators.jeffery_arcs import (
    jeffery_arc_with_trig,
    jeffery_costate,
    jeffery_states,
)
from kalman.mintime.propagators.jeffery_kernels import compiled_chains, jeffery_constants
from kalman.mintime.propagators.propagation import (
    ArcStep,
    Propagator,
)
from kalman.systems.system import ControlSystem

__all__ = [
    "ShearSwimmerArcs",
    "propagator_for",
]


class ShearSwimmerArcs(Propagator):
    """Closed-form arcs of a field with the structure of the swimmer in shear.

    The field is ``dtheta/dt = w(u) (epsilon cos 2theta - 1)/2``, ``dy/dt = sin
    theta``, ``dx/dt = cos theta + s(u) y``
    (:func:`kalman.analysis.orientation.shear_arc_structure`).  Arcs with ``w
    != 0`` are Jeffery arcs (:func:`kalman.mintime.propagators.jeffery_arcs.jeffery_arc`),
    arcs with ``w = 0`` are straight.  The costate follows from the transition
    matrix, ``p_1 = Phi^{-T} p_0`` (:func:`kalman.mintime.propagators.jeffery_arcs.jeffery_costate`),
    and ``Psi`` is the derivative of those formulas.  Along a :meth:`chain` the
    trigonometric values of ``theta`` at each junction are computed once.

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
        #: whether the compiled chains may be used (where numba is installed)
        self.compiled = numba_available()
        self._compiled: tuple | None = None

    def _coefficients(self, control, singular) -> tuple[np.ndarray, np.ndarray]:
        """``(w, s)`` of each arc; singular arcs take the constant singular control.

        With generated ``w`` or ``s``, ``s = 0`` wherever ``w = 0`` is checked here,
        so the closed forms can skip that check.
        """
        singular = np.asarray(singular, dtype=bool)
        value = self.numerics.singular_value
        if value is None and np.any(singular):
            raise ModelError("singular: this system has no constant singular control")
        u = np.where(singular, 0.0 if value is None else value, np.asarray(control, dtype=float))
        if self._turning is None and self._shear is None:
            return u, u
        w = u if self._turning is None else self._turning(u)
        s = u if self._shear is None else self._shear(u)
        if np.any((w == 0) & (s != 0)):
            raise ParameterError(
                "shear: must vanish on straight arcs (where the turning rate is 0)"
            )
        return w, s

    def states(self, z0, control, singular, times) -> np.ndarray:
        """Closed-form states (:func:`kalman.mintime.propagators.jeffery_arcs.jeffery_states`)."""
        w, s = self._coefficients(control, singular)
        return jeffery_states(z0, w, times, self.E, s)

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Closed-form ends, costates, ``Psi`` and end rates (see the class docstring)."""
        return self._link(z0, p0, control, singular, tau, False, None)[0]

    def state_step(self, z0, control, singular, tau):
        """End states, ``Phi`` and end rates from :func:`kalman.mintime.propagators.jeffery_arcs.jeffery_arc`."""
        step = self._link(z0, None, control, singular, tau, False, None)[0]
        return step.state, step.jacobian, step.rate

    def terminal_sensitivity(self, z0, control, singular, tau, lengths, rough=False):
        """:meth:`Propagator.terminal_sensitivity`, compiled where numba is installed.

        The compiled chain is :func:`kalman.mintime.propagators.jeffery_kernels.terminal_chain`.
        """
        kernel = self._kernel()
        if kernel is None:
            return super().terminal_sensitivity(z0, control, singular, tau, lengths, rough)
        chains, constants, series = kernel
        n = z0.shape[1]
        w, s = self._table(control, singular)
        lengths = np.asarray(lengths, dtype=np.int64)
        z, D = chains.terminal_chain(
            np.ascontiguousarray(z0, dtype=float), w, s, np.ascontiguousarray(tau, dtype=float),
            lengths, constants, series,
        )  # fmt: skip
        return z, D[:, :, :n], D[:, :, n:]

    def boundary_sensitivity(self, z0, p0, control, singular, tau, lengths):
        """:meth:`Propagator.boundary_sensitivity`, compiled where numba is installed.

        The compiled chain is :func:`kalman.mintime.propagators.jeffery_kernels.boundary_chain`.
        """
        kernel = self._kernel()
        if kernel is None:
            return super().boundary_sensitivity(z0, p0, control, singular, tau, lengths)
        chains, constants, series = kernel
        w, s = self._table(control, singular)
        return chains.boundary_chain(
            np.ascontiguousarray(z0, dtype=float), np.ascontiguousarray(p0, dtype=float), w, s,
            np.ascontiguousarray(tau, dtype=float), np.asarray(lengths, dtype=np.int64),
            constants, series,
        )  # fmt: skip

    def _table(self, control, singular) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_coefficients` of ``(B, N)`` arrays, as contiguous ``(B, N)`` arrays."""
        if self._turning is None and self._shear is None:  # w = s = u: elementwise
            w = self._coefficients(control, singular)[0]
            return w, w
        shape = np.shape(control)
        w, s = self._coefficients(np.ravel(control), np.ravel(singular))
        return (
            np.ascontiguousarray(np.reshape(w, shape), dtype=float),
            np.ascontiguousarray(np.reshape(s, shape), dtype=float),
        )

    def _kernel(self):
        """``(chains, constants, series)`` of the compiled chains, or ``None`` (NumPy path).

        ``None`` without numba, or where the Chebyshev series of ``G`` fails its
        check (:func:`kalman.mintime.propagators.asinh_cos_series.asinh_cos_series`).
        """
        if not self.compiled:
            return None
        if self._compiled is None:
            self._compiled = _compiled_chain(self.E)
        return self._compiled or None

    def _link(self, z0, p0, control, singular, tau, rough, carry):
        """One closed-form arc; ``carry`` is the ``_Trig`` of ``theta`` at its start, or ``None``."""
        w, s = self._coefficients(control, singular)
        tau = np.asarray(tau, dtype=float)
        arc, trig0, trig1 = jeffery_arc_with_trig(z0, w, tau, self.E, s, start=carry, checked=True)
        if p0 is None:
            return ArcStep(arc.state, None, arc.transition, arc.rate), trig1
        costate, Psi, rate = jeffery_costate(arc, trig0, trig1, p0, w, s, tau, self.E)
        return ArcStep(arc.state, costate, Psi, rate), trig1


def _compiled_chain(E_value: float) -> tuple:
    """``(chains, constants, series)`` for :class:`ShearSwimmerArcs`, or ``()`` if unavailable.

    ``chains`` are :func:`kalman.mintime.propagators.jeffery_kernels.compiled_chains`.
    """
    from kalman.mintime.propagators.asinh_cos_series import asinh_cos_series

    k, a, b, half_root = jeffery_constants(E_value)
    series = np.zeros(1)
    if E_value != 0.0:
        fitted = asinh_cos_series(a)
        if fitted is None:
            return ()
        series = np.ascontiguousarray(fitted.coefficients)
    chains = compiled_chains()
    if chains is None:
        return ()
    return chains, np.array([E_value, k, a, b, half_root]), series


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
        fn = vectorised([expr], [u])
        return lambda control: np.broadcast_to(fn(control)[:, 0], np.shape(control)).astype(float)

    return ShearSwimmerArcs(float(epsilon), numerics, generated(w), generated(s))


#: the closed form (or, where there is none, the system's numerics) per system and
#: parameter values
_PROPAGATORS: dict[tuple, Propagator | HamiltonianNumerics] = {}
#: integrated propagators per system, parameter values and bounds
_INTEGRATED: dict[tuple, IntegratedArcs] = {}


def propagator_for(
    system: ControlSystem,
    parameters: Mapping[str, float],
    bounds: tuple[float, float] | None = None,
) -> Propagator:
    """The closed-form propagator where the structure of the equations allows it, else the integrated one.

    The closed form is chosen by :func:`kalman.analysis.orientation.shear_arc_structure`
    (never by comparison with a built-in model), with coefficients derived from
    ``system``.  Generated once per system, parameter values and ``bounds``
    (cached; a closed form does not depend on the bounds).  ``bounds = (u_min,
    u_max)`` lets the integrated propagator abandon singular arcs whose control
    leaves them far behind (:func:`kalman.mintime.propagators.integrated_arcs.abandon_band`).
    """
    band = None if bounds is None else (float(bounds[0]), float(bounds[1]))
    key = system_key(system, system.parameter_values(parameters))
    if key not in _PROPAGATORS:
        numerics = hamiltonian_numerics(system, parameters)
        _PROPAGATORS[key] = _closed_form(system, parameters, numerics) or numerics
    found = _PROPAGATORS[key]
    if isinstance(found, Propagator):
        return found
    if (key, band) not in _INTEGRATED:
        _INTEGRATED[(key, band)] = IntegratedArcs(system, parameters, found, band)
    return _INTEGRATED[(key, band)]
