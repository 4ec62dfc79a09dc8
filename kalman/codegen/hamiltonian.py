"""The minimum-time Hamiltonian of a system, derived once and generated as batched NumPy code.

The shooting method and its certificate evaluate the same quantities many
times: the drift and input fields and their Jacobians, the brackets
``{H1, H0}`` and ``{{H1, H0}, H1}`` and the singular control
(:mod:`kalman.analysis.pontryagin`).  They are derived symbolically once per
system (:func:`symbolic_hamiltonian`) and generated once through
:func:`kalman.codegen.modules.numpy_function`; the parameter values are bound
in :func:`hamiltonian_numerics`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.analysis.pontryagin import Hamiltonian, costate_equations, hamiltonian, singular_control
from kalman.analysis.singular import SingularFeedback, system_singular_feedback
from kalman.codegen.modules import numpy_function
from kalman.errors import ModelError
from kalman.runtime.derivation_cache import cached_derivation
from kalman.systems.system import ControlSystem

__all__ = [
    "HamiltonianNumerics",
    "SymbolicHamiltonian",
    "cached_hamiltonian",
    "hamiltonian_numerics",
    "symbolic_hamiltonian",
    "system_key",
]


def vectorised(exprs: list[sp.Expr], args: list[sp.Symbol]) -> Callable[..., np.ndarray]:
    """Generated NumPy code (:func:`kalman.codegen.modules.numpy_function`) for a list of expressions.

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
        ``f0(z)`` and ``f1(z)``, shape ``(B, n)`` (the field is ``f = f0 + u f1``).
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
    singular_costate_feedback : callable or None
        ``u_s(z, p)`` in costate form, where the costate cannot be eliminated
        (then ``singular_feedback`` is ``None`` and singular arcs are integrated
        jointly with the costate equations).
    junction : callable or None
        ``(D_1, ..., D_k)(z, p)``, shape ``(B, k)``: with ``H1 = 0`` the conditions
        at the entry of a singular arc in costate form (order 1: ``{H1, H0} = 0``).
    junction_gradient : callable or None
        Their gradients ``(d/dz, d/dp)``, shape ``(B, k, 2n)``.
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
    singular_costate_feedback: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    junction: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    junction_gradient: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None

    def field(self, z: np.ndarray, control: np.ndarray) -> np.ndarray:
        """``f(z, u) = f0(z) + u f1(z)``."""
        return self.drift(z) + np.asarray(control)[..., None] * self.input_field(z)

    def switching(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The switching function ``H1 = p . f1(z)`` of the Hamiltonian ``p0 + p . f``."""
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
    feedback : SingularFeedback or None
    singular_costate : sympy expression or None
        ``u_s(z, p)`` where singular arcs are integrated in costate form: the
        costate cannot be eliminated (``singular`` is then ``None``), or the
        eliminated ``u_s(z)`` is the larger formula (:func:`_larger_than_costate_form`).
    junction : tuple of sympy expressions
        ``D_1, ..., D_k`` (:attr:`SingularFeedback.derivatives`), which vanish with
        ``H1`` at the entry of a singular arc in costate form.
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
    singular_costate: sp.Expr | None = None
    junction: tuple[sp.Expr, ...] = ()


_HAMILTONIANS: dict[tuple, Hamiltonian] = {}


def cached_hamiltonian(system: ControlSystem) -> Hamiltonian:
    """:func:`kalman.analysis.pontryagin.hamiltonian` of ``system``, formed once per system."""
    key = system_key(system, ())
    if key not in _HAMILTONIANS:
        _HAMILTONIANS[key] = hamiltonian(system)
    return _HAMILTONIANS[key]


_SYMBOLIC: dict[tuple, SymbolicHamiltonian] = {}


def _larger_than_costate_form(feedback: SingularFeedback) -> tuple[int, int] | None:
    """Operation counts ``(u_s(z), u_s(z, p))`` where the eliminated state feedback is the larger.

    Integrating a singular arc jointly with the costate equations under the costate
    form gives the same arc as the state feedback on the singular surface; where the
    eliminated formula is the larger (the elimination multiplies determinants), the
    smaller formula is integrated, and its derivatives are generated, instead.
    """
    if feedback.control is None or feedback.costate_form is None:
        return None
    if not feedback.control.free_symbols:
        return None  # a constant: nothing to integrate
    eliminated, costate = sp.count_ops(feedback.control), sp.count_ops(feedback.costate_form)
    return (int(eliminated), int(costate)) if eliminated > costate else None


@cached_derivation("symbolic-hamiltonian")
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
    feedback = system_singular_feedback(system)
    singular = feedback.control
    note = feedback.note
    costate_form = None
    larger = _larger_than_costate_form(feedback)
    if feedback.order is not None and (singular is None or larger):
        costate_form = feedback.costate_form
        entry = (
            "{H1, H0} = 0" if feedback.order == 1 else f"D_1 = ... = D_{2 * feedback.order - 1} = 0"
        )
        why = (
            "" if singular is None else f" (u_s(z, p): {larger[1]} operations, u_s(z): {larger[0]})"
        )
        note += (
            f"; singular arcs are integrated in costate form{why} with the costate equations, "
            f"entered where H1 = 0 and {entry}"
        )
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
        singular_costate=costate_form,
        junction=tuple(feedback.derivatives[1:]) if costate_form is not None else (),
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
        vectorised(list(f0), z + params),
        vectorised(list(f1), z + params),
        vectorised(list(f0.jacobian(z)), z + params),
        vectorised(list(f1.jacobian(z)), z + params),
        vectorised([sym.h10], z + p + params),
        vectorised([sym.h101], z + p + params),
        None
        if sym.singular is None or sym.singular_costate is not None
        else vectorised([sym.singular], z + params),
        None
        if sym.singular_costate is None
        else vectorised([sym.singular_costate], z + p + params),
        None if not sym.junction else vectorised(list(sym.junction), z + p + params),
        None
        if not sym.junction
        else vectorised(list(sp.Matrix(sym.junction).jacobian(z + p)), z + p + params),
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
    f0_fn, f1_fn, j0_fn, j1_fn, h10_fn, h101_fn, sing_fn, costate_fn, d_fn, dd_fn = _generated(
        system
    )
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
    if sym.singular is not None and sym.singular_costate is None:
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
        singular_costate_feedback=None
        if costate_fn is None
        else (lambda zz, pp: columns(costate_fn, zz, pp)[..., 0]),
        junction=None if d_fn is None else (lambda zz, pp: columns(d_fn, zz, pp)),
        junction_gradient=None
        if dd_fn is None
        else (
            lambda zz, pp: columns(dd_fn, zz, pp).reshape(
                np.shape(zz)[:-1] + (len(sym.junction), 2 * n)
            )
        ),
    )
    _NUMERICS[key] = out
    return out
