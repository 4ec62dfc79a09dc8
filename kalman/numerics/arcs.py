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

* :class:`ShearSwimmerArcs` uses the closed forms of :mod:`kalman.analysis.jeffery`
  (Jeffery arcs and straight singular arcs), with ``Psi`` in closed form;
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

from kalman.analysis.jeffery import _jeffery_arc_with_trig, jeffery_arc, jeffery_states
from kalman.analysis.pontryagin import Hamiltonian, costate_equations, hamiltonian, singular_control
from kalman.analysis.singular import SingularFeedback, singular_feedback
from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.numerics.codegen import numpy_function
from kalman.systems.models import swimmer_in_shear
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
    "is_shear_swimmer",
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
    costate: np.ndarray
    jacobian: np.ndarray
    rate: np.ndarray


# ---------------------------------------------------------------------------
# numeric Hamiltonian quantities, generated once per system
# ---------------------------------------------------------------------------


def _vectorised(exprs: list[sp.Expr], args: list[sp.Symbol]) -> Callable[..., np.ndarray]:
    """Generated NumPy code (:func:`kalman.numerics.codegen.numpy_function`) for a list of expressions.

    ``call(*values)`` takes 1-d arrays (or scalars) and returns shape ``(B, len(exprs))``.
    """
    fn = numpy_function(sp.Matrix(exprs), list(args))

    def call(*values: np.ndarray) -> np.ndarray:
        return fn(*values)[:, 0].T

    return call


@dataclass(frozen=True)
class HamiltonianNumerics:
    """The minimum-time Hamiltonian quantities of one system as batched NumPy functions.

    All functions take state arrays ``z`` of shape ``(B, n)`` (and costates
    ``p`` of the same shape) with the parameters already bound.

    Attributes
    ----------
    n : int
        Number of states.
    drift, input_field : callable
        ``f0(z)`` and ``f1(z)``, shape ``(B, n)`` (``eq:hamiltonian``: ``f = f0 + u f1``).
    drift_jacobian, input_jacobian : callable
        ``df0/dz`` and ``df1/dz``, shape ``(B, n, n)``.
    h10, h101 : callable
        ``{H1, H0}(z, p)`` and ``{{H1, H0}, H1}(z, p)``, shape ``(B,)``.
    singular_feedback : callable or None
        The singular control ``u_s(z)`` when it is free of the costates (for
        the swimmer ``u_s = 0``), else ``None``.
    singular_value : float or None
        ``u_s`` when it is a constant.
    singular_note : str
        Why singular arcs are or are not searched.
    """

    n: int
    drift: Callable[[np.ndarray], np.ndarray]
    input_field: Callable[[np.ndarray], np.ndarray]
    drift_jacobian: Callable[[np.ndarray], np.ndarray]
    input_jacobian: Callable[[np.ndarray], np.ndarray]
    h10: Callable[[np.ndarray, np.ndarray], np.ndarray]
    h101: Callable[[np.ndarray, np.ndarray], np.ndarray]
    singular_feedback: Callable[[np.ndarray], np.ndarray] | None
    singular_value: float | None
    singular_note: str

    def field(self, z: np.ndarray, control: np.ndarray) -> np.ndarray:
        """``f(z, u) = f0(z) + u f1(z)``."""
        return self.drift(z) + np.asarray(control)[..., None] * self.input_field(z)

    def switching(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The switching function ``H1 = p . f1(z)`` (``eq:hamiltonian``)."""
        return np.einsum("...i,...i->...", p, self.input_field(z))

    def switching_gradient(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``(dH1/dz, dH1/dp)``, shape ``(B, 2n)``."""
        gz = np.einsum("...ij,...i->...j", self.input_jacobian(z), p)
        return np.concatenate([gz, self.input_field(z)], axis=-1)

    def hamiltonian(self, z: np.ndarray, p: np.ndarray, control: np.ndarray) -> np.ndarray:
        """``p . f(z, u)`` (the Hamiltonian without ``p0``)."""
        return np.einsum("...i,...i->...", p, self.field(z, control))

    def hamiltonian_gradient(self, z: np.ndarray, p: np.ndarray, control: np.ndarray) -> np.ndarray:
        """``(d(p . f)/dz, f)``, shape ``(B, 2n)``, ``u`` held fixed."""
        jac = self.drift_jacobian(z) + np.asarray(control)[..., None, None] * self.input_jacobian(z)
        gz = np.einsum("...ij,...i->...j", jac, p)
        return np.concatenate([gz, self.field(z, control)], axis=-1)

    def costate_rate(self, z: np.ndarray, p: np.ndarray, control: np.ndarray) -> np.ndarray:
        """``dp/dt = -dH/dz`` (:func:`kalman.analysis.pontryagin.costate_equations`), ``u`` held fixed."""
        jac = self.drift_jacobian(z) + np.asarray(control)[..., None, None] * self.input_jacobian(z)
        return -np.einsum("...ij,...i->...j", jac, p)


_NUMERICS: dict[tuple, HamiltonianNumerics] = {}


_KEYS: dict[int, tuple[ControlSystem, tuple]] = {}


def system_key(system: ControlSystem, values: tuple[float, ...]) -> tuple:
    """A hashable key for a system and its parameter values (the field's ``srepr``, cached)."""
    known = _KEYS.get(id(system))
    if known is None or known[0] is not system:
        names = tuple(s.name for s in (*system.states, *system.controls, *system.parameters))
        known = (system, (system.name, names, sp.srepr(system.field)))
        _KEYS[id(system)] = known
    return (*known[1], tuple(values))


@dataclass(frozen=True)
class SymbolicHamiltonian:
    """The symbolic minimum-time quantities of a system, derived once per system.

    Attributes
    ----------
    drift, input_field : sympy.Matrix
        ``f0`` and ``f1``.
    h10, h100, h101 : sympy expressions
        ``{H1, H0}``, ``{{H1, H0}, H0}``, ``{{H1, H0}, H1}`` (:func:`kalman.analysis.pontryagin.singular_control`).
    singular : sympy expression or None
        The singular control ``u_s(z)`` in state-feedback form
        (:func:`kalman.analysis.singular.singular_feedback`), ``None`` when the
        costate cannot be eliminated.
    singular_note : str
    costate_rhs : sympy.Matrix
        ``dp/dt = -dH/dz`` (:func:`kalman.analysis.pontryagin.costate_equations`).
    """

    drift: sp.Matrix
    input_field: sp.Matrix
    h10: sp.Expr
    h100: sp.Expr
    h101: sp.Expr
    singular: sp.Expr | None
    singular_note: str
    costate_rhs: sp.Matrix
    feedback: SingularFeedback | None = None


_HAMILTONIANS: dict[tuple, Hamiltonian] = {}


def cached_hamiltonian(system: ControlSystem) -> Hamiltonian:
    """:func:`kalman.analysis.pontryagin.hamiltonian` of ``system``, formed once per system."""
    key = system_key(system, ())
    if key not in _HAMILTONIANS:
        _HAMILTONIANS[key] = hamiltonian(system)
    return _HAMILTONIANS[key]


_SYMBOLIC: dict[tuple, SymbolicHamiltonian] = {}


def symbolic_hamiltonian(system: ControlSystem) -> SymbolicHamiltonian:
    """The Hamiltonian quantities of ``system`` (cached per system)."""
    key = system_key(system, ())
    if key in _SYMBOLIC:
        return _SYMBOLIC[key]
    if len(system.controls) != 1:
        raise ModelError("system: the minimum-time solver needs exactly one control")
    split = system.control_affine()
    ham = cached_hamiltonian(system)
    sing = singular_control(ham)
    feedback = singular_feedback(ham)
    singular = feedback.control
    note = feedback.note
    if feedback.order is not None and singular is None:
        note += "; the solver does not search singular arcs in costate form"
    elif feedback.order is not None and feedback.order > 1:
        note += "; junctions with bang arcs chatter (Fuller), singular arcs are searched as arcs"
    out = SymbolicHamiltonian(
        drift=sp.Matrix(split.drift),
        input_field=sp.Matrix(split.inputs[0]),
        h10=sing.H10,
        h100=sing.H100,
        h101=sing.H101,
        singular=singular,
        singular_note=note,
        costate_rhs=sp.Matrix(costate_equations(ham)),
        feedback=feedback,
    )
    _SYMBOLIC[key] = out
    return out


_GENERATED: dict[tuple, tuple] = {}


def _generated(system: ControlSystem) -> tuple:
    """NumPy code of the Hamiltonian quantities, arguments ``(states[, costates], parameters)``."""
    key = system_key(system, ())
    if key in _GENERATED:
        return _GENERATED[key]
    sym = symbolic_hamiltonian(system)
    z, params = list(system.states), list(system.parameters)
    p = list(cached_hamiltonian(system).costates)
    f0, f1 = sym.drift, sym.input_field
    out = (
        _vectorised(list(f0), z + params),
        _vectorised(list(f1), z + params),
        _vectorised(list(f0.jacobian(z)), z + params),
        _vectorised(list(f1.jacobian(z)), z + params),
        _vectorised([sym.h10], z + p + params),
        _vectorised([sym.h101], z + p + params),
        None if sym.singular is None else _vectorised([sym.singular], z + params),
    )
    _GENERATED[key] = out
    return out


def hamiltonian_numerics(
    system: ControlSystem, parameters: Mapping[str, float]
) -> HamiltonianNumerics:
    """The numeric Hamiltonian quantities of ``system`` at the given parameter values.

    The symbolic derivation and the code generation happen once per system;
    the values are bound here (cached per system and values).

    Parameters
    ----------
    system : ControlSystem
        A single-input control-affine system.
    parameters : Mapping[str, float]
        A value for every parameter.
    """
    values = system.parameter_values(parameters)
    key = system_key(system, values)
    if key in _NUMERICS:
        return _NUMERICS[key]
    sym = symbolic_hamiltonian(system)
    f0_fn, f1_fn, j0_fn, j1_fn, h10_fn, h101_fn, sing_fn = _generated(system)
    n = system.dimension

    def columns(fn: Callable, *arrays: np.ndarray) -> np.ndarray:
        """Evaluate on ``(..., n)`` arrays, flattened to 2-d and reshaped back."""
        first = arrays[0]
        if all(isinstance(a, np.ndarray) and a.ndim == 2 and a.dtype == np.float64 for a in arrays):
            return fn(*(c for a in arrays for c in a.T), *values)
        lead = np.shape(first)[:-1]
        flat = [np.asarray(a, dtype=float).reshape(-1, np.shape(a)[-1]) for a in arrays]
        out = fn(*(c for a in flat for c in a.T), *values)
        return out.reshape(lead + out.shape[-1:])

    feedback = value = None
    note = sym.singular_note
    if sym.singular is not None:
        if sym.singular.free_symbols & set(system.states):

            def feedback(zz: np.ndarray) -> np.ndarray:
                return columns(sing_fn, zz)[..., 0]

            note = sym.singular_note
        else:
            value = float(sym.singular.subs(dict(zip(system.parameters, values))))

            def feedback(zz: np.ndarray) -> np.ndarray:
                return np.full(np.shape(zz)[:-1], value)

            note = f"singular control u = {value:g}"
    out = HamiltonianNumerics(
        n=n,
        drift=lambda zz: columns(f0_fn, zz),
        input_field=lambda zz: columns(f1_fn, zz),
        drift_jacobian=lambda zz: columns(j0_fn, zz).reshape(np.shape(zz)[:-1] + (n, n)),
        input_jacobian=lambda zz: columns(j1_fn, zz).reshape(np.shape(zz)[:-1] + (n, n)),
        h10=lambda zz, pp: columns(h10_fn, zz, pp)[..., 0],
        h101=lambda zz, pp: columns(h101_fn, zz, pp)[..., 0],
        singular_feedback=feedback,
        singular_value=value,
        singular_note=note,
    )
    _NUMERICS[key] = out
    return out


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

    def arc_controls(self, z: np.ndarray, control: np.ndarray, singular: np.ndarray) -> np.ndarray:
        """The control actually applied at states ``z`` (``(B, m, n)``) of each arc."""
        feedback = self.numerics.singular_feedback
        u = np.broadcast_to(np.asarray(control, dtype=float)[:, None], z.shape[:-1])
        if feedback is None or not np.any(singular):
            return np.array(u)
        return np.where(np.asarray(singular)[:, None], feedback(z), u)


class ShearSwimmerArcs(Propagator):
    """Closed-form arcs of the swimmer in shear (eq. (2), ``eq:motion``).

    Bang arcs are Jeffery arcs (:func:`kalman.analysis.jeffery.jeffery_arc`), singular
    arcs are straight (``u = 0``).  The costate follows from the transition
    matrix, ``p_1 = Phi^{-T} p_0``: ``p_x`` is constant,
    ``p_y(t) = p_y(0) - u t p_x`` and
    ``p_theta(t) = (omega_0 p_theta(0) - N_13 p_x - N_23 p_y(t))/omega(t)``
    (``omega = dtheta/dt``, ``N_13``, ``N_23`` the numerators of ``Phi_13``,
    ``Phi_23``), which keeps ``H`` constant; on a straight arc
    ``p_theta(t) = p_theta(0) + t (p_x sin theta - p_y cos theta)``.  ``Psi``
    is the derivative of these formulas.
    """

    def __init__(self, E_value: float, numerics: HamiltonianNumerics) -> None:
        self.E = float(E_value)
        self.numerics = numerics

    def states(self, z0, control, singular, times) -> np.ndarray:
        """Closed-form states (:func:`kalman.analysis.jeffery.jeffery_states`)."""
        u = np.where(np.asarray(singular), 0.0, np.asarray(control, dtype=float))
        return jeffery_states(z0, u, times, self.E)

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Closed-form ends, costates, ``Psi`` and end rates (see the class docstring)."""
        E_value = self.E
        u = np.where(singular, 0.0, control)
        tau = np.asarray(tau, dtype=float)
        arc, (s0, c0, s1, c1) = _jeffery_arc_with_trig(z0, u, tau, E_value)
        z1, Phi = arc.state, arc.transition
        th0, th1 = z0[:, 2], z1[:, 2]
        px, py, pt0 = p0[:, 0], p0[:, 1], p0[:, 2]
        straight = u == 0
        any_straight = bool(straight.any())
        ut = Phi[:, 0, 1]  # u tau
        py1 = py - ut * px
        om0, om1 = arc.omega0, arc.omega1
        om0s = np.where(straight, 1.0, om0) if any_straight else om0
        om1s = np.where(straight, 1.0, om1) if any_straight else om1
        n13 = Phi[:, 0, 2] * om0
        n23 = Phi[:, 1, 2] * om0
        pt1 = (om0 * pt0 - n13 * px - n23 * py1) / om1s
        ratio = om1 / om0s  # dtheta1/dtheta0
        uE = u * E_value
        sin_2th1 = np.sin(2 * th1)
        d_om0 = -uE * np.sin(2 * th0)
        d_om1 = -uE * sin_2th1
        dn13 = -s1 * ratio + s0 + u * n23 / om0s - ut * c0
        dn23 = c1 * ratio - c0
        d_theta = (d_om0 * pt0 - dn13 * px - dn23 * py1 - pt1 * d_om1 * ratio) / om1s
        d_px = (-n13 + ut * n23) / om1s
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
        Psi[:, 4, 3] = -ut
        Psi[:, 4, 4] = 1.0
        Psi[:, 5, 2] = d_theta
        Psi[:, 5, 3] = d_px
        Psi[:, 5, 4] = d_py
        Psi[:, 5, 5] = d_pt
        # (state, costate) and its rate; dp/dt = -dH/dz at the end:
        # (0, -u p_x, p_x sin th - p_y cos th + u E p_theta sin 2th)
        out = np.empty((B, 12))
        out[:, :3] = z1
        out[:, 3] = px
        out[:, 4] = py1
        out[:, 5] = pt1
        out[:, 6:9] = arc.rate
        out[:, 9] = 0.0
        out[:, 10] = -u * px
        out[:, 11] = px * s1 - py1 * c1 + uE * pt1 * sin_2th1
        return ArcStep(z1, out[:, 3:6], Psi, out[:, 6:])

    def state_step(self, z0, control, singular, tau):
        """End states, ``Phi`` and end rates from :func:`kalman.analysis.jeffery.jeffery_arc`."""
        u = np.where(np.asarray(singular), 0.0, np.asarray(control, dtype=float))
        arc = jeffery_arc(z0, u, np.asarray(tau, dtype=float), self.E)
        return arc.state, arc.transition, arc.rate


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


_SWIMMER: dict[tuple, bool] = {}


def is_shear_swimmer(system: ControlSystem) -> bool:
    """Whether ``system`` is the paper's model, eq. (2), with states ``x, y, theta``, control ``u``."""
    key = system_key(system, ())
    if key not in _SWIMMER:
        _SWIMMER[key] = _same_as_swimmer(system)
    return _SWIMMER[key]


def _same_as_swimmer(system: ControlSystem) -> bool:
    reference = swimmer_in_shear()
    names = lambda s: tuple(v.name for v in s)
    if (names(system.states), names(system.controls), names(system.parameters)) != (
        names(reference.states),
        names(reference.controls),
        names(reference.parameters),
    ):
        return False
    rename = {
        a: b
        for a, b in zip(
            (*system.states, *system.controls, *system.parameters),
            (*reference.states, *reference.controls, *reference.parameters),
        )
    }
    difference = system.field.subs(rename) - reference.field
    return all(sp.simplify(sp.expand_trig(d)) == 0 for d in difference)


_PROPAGATORS: dict[tuple, Propagator] = {}


def propagator_for(system: ControlSystem, parameters: Mapping[str, float]) -> Propagator:
    """The closed-form propagator for eq. (2) (``eq:motion``), else the integrated one.

    Generated once per system and parameter values (cached).
    """
    key = system_key(system, system.parameter_values(parameters))
    if key in _PROPAGATORS:
        return _PROPAGATORS[key]
    numerics = hamiltonian_numerics(system, parameters)
    out: Propagator | None = None
    if is_shear_swimmer(system):
        (E_value,) = system.parameter_values(parameters)
        if 0.0 <= E_value < 1.0:
            out = ShearSwimmerArcs(E_value, numerics)
    if out is None:
        out = IntegratedArcs(system, parameters, numerics)
    _PROPAGATORS[key] = out
    return out
