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

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

from kalman.analysis.orientation import shear_arc_structure
from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.numerics.hamiltonian_numerics import (
    HamiltonianNumerics,
    SymbolicHamiltonian,
    _vectorised,
    cached_hamiltonian,
    hamiltonian_numerics,
    symbolic_hamiltonian,
    system_key,
)
from kalman.numerics.jeffery_arcs import _jeffery_arc_with_trig, jeffery_costate, jeffery_states
from kalman.systems.system import ControlSystem

__all__ = [
    "Arc",
    "ArcKind",
    "ArcStep",
    "HamiltonianNumerics",
    "IntegratedArcs",
    "Propagator",
    "ShearSwimmerArcs",
    "SymbolicHamiltonian",
    "cached_hamiltonian",
    "hamiltonian_numerics",
    "propagator_for",
    "symbolic_hamiltonian",
    "system_key",
]

ArcKind = Literal["min", "max", "singular"]
ARC_KINDS: tuple[str, ...] = ("min", "max", "singular")

#: tolerances of the integrated arcs (those of :func:`kalman.numerics.simulate.simulate`)
INTEGRATION_TOLERANCE = 1e-12
#: tolerance of the integrations that only produce starting points (polished at the above)
ROUGH_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Arc:
    """One arc of a bang/singular control (``bangarc``).

    Attributes
    ----------
    kind : {"min", "max", "singular"}
        Bang at ``u_min`` or ``u_max``, or singular.
    duration : float
        Length of the arc, ``> 0``.
    control : float
        The control on the arc (the bound, or the singular control's value
        where it is constant; ``nan`` for a state-dependent singular control).
    """

    kind: ArcKind
    duration: float
    control: float

    def __post_init__(self) -> None:
        if self.kind not in ARC_KINDS:
            raise ParameterError(f"kind: must be one of {ARC_KINDS}, got {self.kind!r}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ParameterError(f"duration: must be positive and finite, got {self.duration!r}")


@dataclass(frozen=True)
class ArcStep:
    """The ends of a batch of arcs.

    Attributes
    ----------
    state, costate : numpy.ndarray, shape ``(B, n)``
    jacobian : numpy.ndarray, shape ``(B, 2n, 2n)``
        ``Psi = d(state, costate)_end / d(state, costate)_start``.
    rate : numpy.ndarray, shape ``(B, 2n)``
        ``d(state, costate)_end / d duration``, the Hamiltonian field at the end.
    """

    state: np.ndarray
    costate: np.ndarray | None
    jacobian: np.ndarray
    rate: np.ndarray


# ---------------------------------------------------------------------------
# propagators
# ---------------------------------------------------------------------------


class Propagator:
    """Maps batches of arc starts and durations to arc ends (see the module docstring).

    ``control`` holds the control value of each arc and ``singular`` marks
    singular arcs (their control is then the singular control).
    """

    numerics: HamiltonianNumerics

    def step(
        self,
        z0: np.ndarray,
        p0: np.ndarray,
        control: np.ndarray,
        singular: np.ndarray,
        tau: np.ndarray,
    ) -> ArcStep:  # pragma: no cover - interface
        """Ends, ``Psi`` and end rates of a batch of arcs."""
        raise NotImplementedError

    def states(
        self, z0: np.ndarray, control: np.ndarray, singular: np.ndarray, times: np.ndarray
    ) -> np.ndarray:  # pragma: no cover - interface
        """States at ``times`` (shape ``(B, m)``, within each arc) along a batch of arcs."""
        raise NotImplementedError

    def state_step(
        self, z0: np.ndarray, control: np.ndarray, singular: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """End state, state transition matrix ``Phi`` and end rate ``f`` of a batch of arcs."""
        n = z0.shape[-1]
        out = self.step(z0, np.zeros_like(z0), control, singular, tau)
        return out.state, out.jacobian[:, :n, :n], out.rate[:, :n]

    def rough_state_step(
        self, z0: np.ndarray, control: np.ndarray, singular: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`state_step` at a looser tolerance, for starting points only (default: the same)."""
        return self.state_step(z0, control, singular, tau)

    def chain(
        self,
        z0: np.ndarray,
        p0: np.ndarray | None,
        control: np.ndarray,
        singular: np.ndarray,
        tau: np.ndarray,
        rough: bool = False,
    ) -> list[ArcStep]:
        """The steps of a sequence of arcs (``(B, N)`` controls, flags and durations), in order.

        Arc ``j`` starts where arc ``j - 1`` ends.  With ``p0 = None`` only the
        states are propagated: each step's ``costate`` is ``None``, its
        ``jacobian`` is ``Phi`` and its ``rate`` is ``f`` (:meth:`state_step`, or
        :meth:`rough_state_step` when ``rough``).
        """
        z, p, carry, out = z0, p0, None, []
        for j in range(tau.shape[1]):
            step, carry = self._link(z, p, control[:, j], singular[:, j], tau[:, j], rough, carry)
            z, p = step.state, step.costate
            out.append(step)
        return out

    def _link(self, z0, p0, control, singular, tau, rough: bool, carry):
        """One arc of :meth:`chain` and what the next arc may reuse (``carry``; here nothing)."""
        if p0 is None:
            state_step = self.rough_state_step if rough else self.state_step
            z1, Phi, f = state_step(z0, control, singular, tau)
            return ArcStep(z1, None, Phi, f), None
        return self.step(z0, p0, control, singular, tau), None

    def arc_controls(self, z: np.ndarray, control: np.ndarray, singular: np.ndarray) -> np.ndarray:
        """The control actually applied at states ``z`` (``(B, m, n)``) of each arc."""
        feedback = self.numerics.singular_feedback
        u = np.broadcast_to(np.asarray(control, dtype=float)[:, None], z.shape[:-1])
        if feedback is None or not np.any(singular):
            return np.array(u)
        return np.where(np.asarray(singular)[:, None], feedback(z), u)


class ShearSwimmerArcs(Propagator):
    """Closed-form arcs of a field with the structure of the swimmer in shear.

    The field is ``dtheta/dt = w(u) (epsilon cos 2theta - 1)/2``, ``dy/dt = sin
    theta``, ``dx/dt = cos theta + s(u) y``
    (:func:`kalman.analysis.orientation.shear_arc_structure`).  Arcs with ``w
    != 0`` are Jeffery arcs (:func:`kalman.numerics.jeffery_arcs.jeffery_arc`),
    arcs with ``w = 0`` are straight.  The costate follows from the transition
    matrix, ``p_1 = Phi^{-T} p_0`` (:func:`kalman.numerics.jeffery_arcs.jeffery_costate`),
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
        """Closed-form states (:func:`kalman.numerics.jeffery_arcs.jeffery_states`)."""
        w, s = self._coefficients(control, singular)
        return jeffery_states(z0, w, times, self.E, s)

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Closed-form ends, costates, ``Psi`` and end rates (see the class docstring)."""
        return self._link(z0, p0, control, singular, tau, False, None)[0]

    def state_step(self, z0, control, singular, tau):
        """End states, ``Phi`` and end rates from :func:`kalman.numerics.jeffery_arcs.jeffery_arc`."""
        step = self._link(z0, None, control, singular, tau, False, None)[0]
        return step.state, step.jacobian, step.rate

    def _link(self, z0, p0, control, singular, tau, rough, carry):
        """One closed-form arc; ``carry`` is the ``_Trig`` of ``theta`` at its start, or ``None``."""
        w, s = self._coefficients(control, singular)
        tau = np.asarray(tau, dtype=float)
        arc, trig0, trig1 = _jeffery_arc_with_trig(z0, w, tau, self.E, s, start=carry, checked=True)
        if p0 is None:
            return ArcStep(arc.state, None, arc.transition, arc.rate), trig1
        costate, Psi, rate = jeffery_costate(arc, trig0, trig1, p0, w, s, tau, self.E)
        return ArcStep(arc.state, costate, Psi, rate), trig1


_AUGMENTED: dict[tuple, tuple] = {}


def _augmented(system: ControlSystem) -> tuple:
    """NumPy code of ``F(w)`` and ``DF(w)`` of the Hamiltonian system, generated once per system.

    Arguments ``(w, u, parameters)`` on bang arcs and ``(w, parameters)`` on singular
    arcs (``u = u_s(z)`` substituted after the costate equations are formed).
    """
    key = system_key(system, ())
    if key in _AUGMENTED:
        return _AUGMENTED[key]
    sym = symbolic_hamiltonian(system)
    ham = cached_hamiltonian(system)
    z, p = list(system.states), list(ham.costates)
    (u,) = system.controls
    w = z + p
    params = list(system.parameters)
    rhs = sp.Matrix([*system.field, *sym.costate_rhs])

    def generate(expr: sp.Matrix, extra: list) -> tuple[Callable, Callable]:
        return (
            _vectorised(list(expr), w + extra + params),
            _vectorised(list(expr.jacobian(w)), w + extra + params),
        )

    def generate_states(expr: sp.Matrix, extra: list) -> tuple[Callable, Callable]:
        return (
            _vectorised(list(expr), z + extra + params),
            _vectorised(list(expr.jacobian(z)), z + extra + params),
        )

    field = sp.Matrix(system.field)
    bang = (generate(rhs, [u]), generate_states(field, [u]))
    singular = None
    if sym.singular is not None:
        singular = (
            generate(rhs.subs(u, sym.singular), []),
            generate_states(field.subs(u, sym.singular), []),
        )
    _AUGMENTED[key] = (bang, singular)
    return bang, singular


def _nan_safe(fields, finite: np.ndarray, B: int, m: int):
    """The field evaluator of a batch of which only the ``finite`` elements were integrated."""

    def evaluate(w: np.ndarray, jacobian: bool = True):
        F = np.full((B, m), np.nan)
        DF = np.full((B, m, m), np.nan) if jacobian else None
        if fields is not None:
            F_sub, DF_sub = fields(w[finite], jacobian)
            F[finite] = F_sub
            if jacobian:
                DF[finite] = DF_sub
        return F, DF

    return evaluate


class IntegratedArcs(Propagator):
    """Arcs of a general system, integrated numerically with their variational equation.

    The Hamiltonian field ``F(w) = (f(z, u), -(df/dz)^T p)`` and its Jacobian
    ``DF`` are generated with SymPy once per system (with ``u`` the bound, or
    the singular control ``u_s(z)`` substituted after differentiation); the
    batch ``(w, Psi)`` is integrated as one system in the normalised time
    ``s = t/tau`` with DOP853.  Where only the state is needed (reaching the
    target, sampling) the state ``z`` and its transition matrix ``Phi`` are
    integrated alone.
    """

    def __init__(
        self, system: ControlSystem, parameters: Mapping[str, float], numerics: HamiltonianNumerics
    ) -> None:
        self.numerics = numerics
        self.values = system.parameter_values(parameters)
        self._bang, self._singular = _augmented(system)
        if numerics.singular_feedback is None:
            self._singular = None
        self.n = system.dimension

    def _integrate(
        self,
        w0,
        control,
        singular,
        tau,
        s_eval,
        part: int = 0,
        variational=True,
        tolerance=None,
        quiet=False,
    ):
        """Integrate ``(w, Psi)`` for every element over ``s in [0, 1]``; values at ``s_eval``.

        ``part`` 0 is the Hamiltonian system in ``w = (z, p)``, 1 the state
        equation alone; without ``variational`` the transition matrix is skipped.
        When the batch fails (an arc runs into a singularity of its field, e.g.
        a singular control leaving its domain), its elements are integrated one
        by one and those that fail are ``nan`` (rejected by the search); a
        single element that fails raises :class:`KalmanError` unless ``quiet``.
        """
        B, m = w0.shape
        tau = np.asarray(tau, dtype=float)
        sing = np.asarray(singular, dtype=bool)
        u = np.asarray(control, dtype=float)
        finite = np.all(np.isfinite(w0), axis=1) & np.isfinite(tau)
        if not finite.all():  # elements already lost (nan) stay nan; the others are integrated
            ws = np.full((len(s_eval), B, m), np.nan)
            Psis = np.full((len(s_eval), B, m, m), np.nan) if variational else None
            fields = None
            if finite.any():
                sub = self._integrate(
                    w0[finite], u[finite], sing[finite], tau[finite],
                    s_eval, part, variational, tolerance, quiet=True,
                )  # fmt: skip
                ws[:, finite] = sub[0]
                if variational:
                    Psis[:, finite] = sub[1]
            return ws, Psis, _nan_safe(sub[2] if finite.any() else None, finite, B, m)

        def fields(w: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
            cols = list(w.T)
            F = np.empty((B, m))
            DF = np.empty((B, m, m)) if jacobian else None
            bang = ~sing
            if np.any(bang):
                F_fn, DF_fn = self._bang[part]
                args = (*(c[bang] for c in cols), u[bang], *self.values)
                F[bang] = F_fn(*args)
                if jacobian:
                    DF[bang] = DF_fn(*args).reshape(-1, m, m)
            if np.any(sing):
                if self._singular is None:
                    raise ModelError("singular: this system has no state-feedback singular control")
                F_fn, DF_fn = self._singular[part]
                args = (*(c[sing] for c in cols), *self.values)
                F[sing] = F_fn(*args)
                if jacobian:
                    DF[sing] = DF_fn(*args).reshape(-1, m, m)
            return F, DF

        def rhs(s: float, y: np.ndarray) -> np.ndarray:
            w = y[: B * m].reshape(B, m)
            if not variational:
                return (tau[:, None] * fields(w, False)[0]).ravel()
            Psi = y[B * m :].reshape(B, m, m)
            F, DF = fields(w)
            dw = tau[:, None] * F
            dPsi = tau[:, None, None] * (DF @ Psi)
            return np.concatenate([dw.ravel(), dPsi.ravel()])

        y0 = w0.ravel()
        if variational:
            y0 = np.concatenate([y0, np.broadcast_to(np.eye(m), (B, m, m)).ravel()])
        sol = solve_ivp(
            rhs,
            (0.0, 1.0),
            y0,
            method="DOP853",
            rtol=tolerance or INTEGRATION_TOLERANCE,
            atol=tolerance or INTEGRATION_TOLERANCE,
            t_eval=s_eval,
        )
        if not sol.success:
            if B == 1 and not quiet:
                raise KalmanError(
                    f"arcs: the integration of the Hamiltonian system failed: {sol.message}"
                )
            if B == 1:
                ys = np.full((len(s_eval), y0.size), np.nan)
            else:  # integrate element by element; the elements that fail become nan
                parts = [
                    self._integrate(
                        w0[b : b + 1], control[b : b + 1], singular[b : b + 1], tau[b : b + 1],
                        s_eval, part, variational, tolerance, quiet=True,
                    )
                    for b in range(B)
                ]  # fmt: skip
                ws = np.concatenate([q[0] for q in parts], axis=1)
                Psis = np.concatenate([q[1] for q in parts], axis=1) if variational else None
                return ws, Psis, fields
        else:
            ys = sol.y.T  # (len(s_eval), size)
        ws = ys[:, : B * m].reshape(-1, B, m)
        Psis = ys[:, B * m :].reshape(-1, B, m, m) if variational else None
        return ws, Psis, fields

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Integrate ``(w, Psi)`` over each arc (DOP853)."""
        w0 = np.concatenate([z0, p0], axis=-1)
        ws, Psis, fields = self._integrate(w0, control, singular, tau, np.array([1.0]))
        w1 = ws[-1]
        F, _ = fields(w1)
        n = self.n
        return ArcStep(w1[:, :n], w1[:, n:], Psis[-1], F)

    def states(self, z0, control, singular, times) -> np.ndarray:
        """Integrated states at ``times``; every arc must use the same relative grid."""
        times = np.asarray(times, dtype=float)
        tau = times[:, -1]
        if np.any(tau <= 0):
            raise ParameterError("times: the last sample of every arc must be at a positive time")
        fractions = times / tau[:, None]
        s_eval = fractions[0]
        if not np.allclose(fractions, s_eval):
            raise ParameterError("times: integrated arcs need the same relative sample grid")
        ws, _, _ = self._integrate(z0, control, singular, tau, s_eval, 1, False)
        return np.moveaxis(ws, 0, 1)

    def state_step(self, z0, control, singular, tau):
        """End states, ``Phi`` and end rates from the state equation alone (DOP853)."""
        ws, Phis, fields = self._integrate(z0, control, singular, tau, np.array([1.0]), 1)
        z1 = ws[-1]
        return z1, Phis[-1], fields(z1, False)[0]

    def rough_state_step(self, z0, control, singular, tau):
        """:meth:`state_step` at ``ROUGH_TOLERANCE`` (the starting points of the shooting)."""
        ws, Phis, fields = self._integrate(
            z0, control, singular, tau, np.array([1.0]), 1, True, ROUGH_TOLERANCE
        )
        z1 = ws[-1]
        return z1, Phis[-1], fields(z1, False)[0]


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
