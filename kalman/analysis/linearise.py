"""Linearisation about a reference pair and closed-form reference trajectories.

The linearised system is ``dz/dt = A(t) z + B(t) u``
with ``A = df/dz`` and ``B = df/du`` evaluated on the reference pair
``(zbar, ubar)``.  Throughout, the state symbols of the system stand for the
reference state ``zbar(t)``, so ``A`` and ``B`` are expressions in the
reference state; :func:`along_reference` substitutes a reference trajectory.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import sympy as sp

from kalman.errors import ModelError
from kalman.latex.printer import latex_display
from kalman.systems.system import ControlSystem

__all__ = [
    "Linearisation",
    "along_reference",
    "linearise",
    "reference_trajectory",
    "total_derivative",
]

#: the reference control ``u_bar`` of a linearisation
u_bar = sp.Symbol("u_bar", real=True)


@dataclass(frozen=True)
class Linearisation:
    """The linearisation ``(A, B)`` of a system about ``(zbar, ubar)``: ``dz/dt = A z + B u``.

    Attributes
    ----------
    system : ControlSystem
        The nonlinear system.
    reference_control : tuple of sympy expressions
        ``ubar``, one entry per control (constants, symbols or functions of ``t``).
    A : sympy.ImmutableMatrix
        ``df/dz`` at the reference, ``n x n``.
    B : sympy.ImmutableMatrix
        ``df/du`` at the reference, ``n x m``.
    reference_field : sympy.ImmutableMatrix
        ``f(zbar, ubar)``, the velocity of the reference trajectory.
    """

    system: ControlSystem
    reference_control: tuple[sp.Expr, ...]
    A: sp.ImmutableMatrix
    B: sp.ImmutableMatrix
    reference_field: sp.ImmutableMatrix

    def _repr_latex_(self) -> str:
        """The matrix ``(A | B)`` as LaTeX (Jupyter)."""
        return latex_display(sp.ImmutableMatrix.hstack(self.A, self.B))


def linearise(system: ControlSystem, reference_control: object = u_bar) -> Linearisation:
    """Linearise ``system`` about the reference control ``ubar``.

    Parameters
    ----------
    system : ControlSystem
        The nonlinear system ``dz/dt = f(z, u)``.
    reference_control : expression or sequence of expressions
        ``ubar``; a symbol (default ``u_bar``), a number or a function of ``t``;
        a sequence for several controls.
    """
    values = reference_control
    if not isinstance(values, (list, tuple)):
        values = (values,)
    values = tuple(sp.sympify(v) for v in values)
    if len(values) != len(system.controls):
        raise ModelError(
            f"reference_control: needs {len(system.controls)} value(s), got {len(values)}"
        )
    at_reference = dict(zip(system.controls, values))
    z = sp.Matrix(system.states)
    u = sp.Matrix(system.controls)
    A = system.field.jacobian(z).subs(at_reference)
    B = system.field.jacobian(u).subs(at_reference)
    F = system.field.subs(at_reference)
    return Linearisation(
        system, values, sp.ImmutableMatrix(A), sp.ImmutableMatrix(B), sp.ImmutableMatrix(F)
    )


def total_derivative(expr: sp.MatrixBase | sp.Expr, lin: Linearisation) -> sp.Expr:
    """Derivative along the reference flow: ``d/dt = d/dt|explicit + f(zbar, ubar) . grad``."""
    system = lin.system
    z = sp.Matrix(system.states)
    if isinstance(expr, sp.MatrixBase):
        return sp.ImmutableMatrix(expr.applyfunc(lambda c: total_derivative(c, lin)))
    gradient = sp.Matrix([expr]).jacobian(z)
    return sp.expand((gradient * lin.reference_field)[0] + sp.diff(expr, system.time))


def reference_trajectory(
    lin: Linearisation, initial: Mapping[sp.Symbol, sp.Expr] | None = None, max_order: int = 12
) -> sp.ImmutableMatrix:
    """Closed-form reference trajectory ``zbar(t)`` when its Lie series terminates.

    The solution of ``dz/dt = f(z, ubar)`` is ``z(t) = sum_k t^k/k! (L_f^k z)(z0)``
    for an autonomous analytic field; when ``L_f^k z`` vanishes identically
    for some ``k <= max_order`` the sum is finite and exact.  For the swimmer
    with ``ubar = 0`` this gives its straight swimming line.

    Parameters
    ----------
    lin : Linearisation
        Supplies the system and the reference control (which must not depend on ``t``).
    initial : mapping, optional
        ``{state: initial value}``; default ``{x: x_bar_0, ...}`` with new symbols.
    max_order : int
        Highest Lie derivative tried.

    Raises
    ------
    ModelError
        If the series does not terminate by ``max_order`` or the field depends on time.
    """
    system = lin.system
    if lin.reference_field.has(system.time):
        raise ModelError("reference_control: closed form needs a time-independent field")
    if initial is None:
        initial = {s: sp.Symbol(f"{s.name}_bar_0", real=True) for s in system.states}
    t = system.time
    columns = []
    for s in system.states:
        term = sp.sympify(s)
        total = sp.S.Zero
        for k in range(max_order + 1):
            if term == 0:
                break
            total += t**k / sp.factorial(k) * term
            term = sp.simplify(total_derivative(term, lin).subs(t, 0))
        else:
            raise ModelError(
                f"reference_control: the Lie series of {s.name} does not terminate "
                f"by order {max_order}; no closed form"
            )
        columns.append(sp.expand(total.subs(dict(initial), simultaneous=True)))
    return sp.ImmutableMatrix(columns)


def along_reference(expr: sp.Expr | sp.MatrixBase, trajectory: sp.MatrixBase, lin: Linearisation):
    """Substitute a reference trajectory ``zbar(t)`` for the state symbols."""
    return sp.sympify(expr).subs(dict(zip(lin.system.states, trajectory)), simultaneous=True)
