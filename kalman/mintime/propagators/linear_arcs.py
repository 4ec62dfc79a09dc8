"""Exact arcs of a linear time-invariant system ``z' = A z + b u + d``.

When the field is affine in the state and the control with constant
coefficients, the Hamiltonian system of the minimum-time problem on an arc of
constant control ``u`` is affine too:

    z' = A z + b u + d,        p' = -A^T p,

so ``w = (z, p)`` at the end of an arc of length ``tau`` is read off one matrix
exponential of the augmented generator (Van Loan 1978),

    exp(tau [[M, c], [0, 0]]) = [[Psi, g], [0, 1]],   w_1 = Psi w_0 + g,

with ``M = diag(A, -A^T)`` and ``c = (b u + d, 0)``; ``Psi`` is the exact
transition matrix and the end rate is ``M w_1 + c``.  The double integrator,
the harmonic oscillator and every other linear plant with ``|u| <= u_max`` are
propagated this way.  Singular arcs are served when their control is a constant
(then they are arcs of constant control too); a state- or costate-dependent
singular control leaves the system to the integrated propagator.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import sympy as sp

from kalman.codegen.hamiltonian import HamiltonianNumerics
from kalman.mintime.propagators.propagation import ArcStep, Propagator
from kalman.systems.system import ControlSystem

__all__ = ["LinearArcs", "affine_coefficients", "linear_coefficients"]


def affine_coefficients(
    system: ControlSystem, values: Mapping[sp.Symbol, object]
) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix] | None:
    """``(A, b, d)`` as SymPy matrices if the field at the parameter ``values`` is
    ``A z + b u + d`` with coefficients free of every symbol, else ``None``.

    Parameters
    ----------
    system : ControlSystem
        With one control.
    values : mapping of sympy.Symbol to number
        A value for every parameter (floats, or exact numbers for an exact decision).
    """
    if len(system.controls) != 1:
        return None
    field = sp.Matrix(system.field).subs(dict(values))
    z, (u,) = sp.Matrix(system.states), system.controls
    A, b = field.jacobian(z), field.diff(u)
    if A.free_symbols or b.free_symbols:
        return None
    d = field.subs({**dict.fromkeys(system.states, 0), u: 0})
    if d.free_symbols:
        return None
    return A, b, d


def linear_coefficients(
    system: ControlSystem, parameters: Mapping[str, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(A, b, d)`` if the field is ``A z + b u + d`` with constant coefficients, else ``None``.

    Decided symbolically at the parameter values: the Jacobians in the states
    and in the control must be free of every symbol.
    """
    if len(system.controls) != 1:
        return None
    values = dict(zip(system.parameters, system.parameter_values(parameters)))
    coefficients = affine_coefficients(system, values)
    if coefficients is None:
        return None
    A, b, d = coefficients
    return tuple(
        np.array(m.tolist(), dtype=float).reshape(shape)
        for m, shape in ((A, A.shape), (b, (-1,)), (d, (-1,)))
    )


class LinearArcs(Propagator):
    """Arcs of ``z' = A z + b u + d`` in closed form (see the module docstring).

    Parameters
    ----------
    A, b, d : numpy.ndarray
        The coefficients, shapes ``(n, n)``, ``(n,)`` and ``(n,)``.
    numerics : HamiltonianNumerics
        The system's Hamiltonian quantities (for the switching function and
        the singular control, if constant).
    """

    closed_form = True
    costate_form = False

    def __init__(
        self, A: np.ndarray, b: np.ndarray, d: np.ndarray, numerics: HamiltonianNumerics
    ) -> None:
        self.A, self.b, self.d = A, b, d
        self.numerics = numerics
        self.n = n = A.shape[0]
        self.M = np.zeros((2 * n, 2 * n))
        self.M[:n, :n], self.M[n:, n:] = A, -A.T

    def _applied(self, control: np.ndarray, singular: np.ndarray) -> np.ndarray:
        u = np.asarray(control, dtype=float)
        value = self.numerics.singular_value
        if value is None:
            return u
        return np.where(np.asarray(singular, dtype=bool), value, u)

    def _flow(self, generator: np.ndarray, forcing: np.ndarray, tau: np.ndarray):
        """``(Psi, g)`` of ``exp(tau [[generator, forcing], [0, 0]])`` for each row."""
        from scipy.linalg import expm

        k = generator.shape[0]
        G = np.zeros((tau.size, k + 1, k + 1))
        G[:, :k, :k] = generator
        G[:, :k, k] = forcing
        E = expm(G * np.asarray(tau, dtype=float).reshape(-1, 1, 1))
        return E[:, :k, :k], E[:, :k, k]

    def step(self, z0, p0, control, singular, tau) -> ArcStep:
        """Ends, ``Psi`` and end rates of a batch of arcs, exactly."""
        n = self.n
        forcing = np.zeros((len(tau), 2 * n))
        forcing[:, :n] = self._applied(control, singular)[:, None] * self.b + self.d
        Psi, g = self._flow(self.M, forcing, tau)
        w1 = np.einsum("bij,bj->bi", Psi, np.concatenate([z0, p0], axis=1)) + g
        rate = w1 @ self.M.T + forcing
        return ArcStep(w1[:, :n], w1[:, n:], Psi, rate)

    def state_step(self, z0, control, singular, tau, costate=None):
        """End state, ``Phi = exp(A tau)`` and end rate of a batch of arcs, exactly."""
        forcing = self._applied(control, singular)[:, None] * self.b + self.d
        Phi, g = self._flow(self.A, forcing, tau)
        z1 = np.einsum("bij,bj->bi", Phi, z0) + g
        return z1, Phi, z1 @ self.A.T + forcing

    def states(self, z0, control, singular, times, costate=None) -> np.ndarray:
        """States at ``times`` (shape ``(B, m)``) along a batch of arcs, exactly."""
        B, m = np.shape(times)
        z, u, s = (np.repeat(np.asarray(a), m, axis=0) for a in (z0, control, singular))
        z1, _, _ = self.state_step(z, u, s, np.asarray(times).reshape(-1))
        return z1.reshape(B, m, self.n)
