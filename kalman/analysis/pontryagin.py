"""Pontryagin's maximum principle for minimum-time problems (Pontryagin et al. 1962).

For ``dz/dt = f0(z) + u f1(z)`` the Hamiltonian is
``H = p0 + p . f = p0 + H0 + u H1`` with ``H0 = p . f0`` and ``H1 = p . f1``
(the paper folds the constant ``p0`` out of ``H0``).  Poisson brackets use
the convention ``{F, G} = sum_i dF/dz_i dG/dp_i - dF/dp_i dG/dz_i``, so that
``dF/dt = {F, H}`` along extremals and
``d^2 H1/dt^2 = {{H1, H0}, H0} + u {{H1, H0}, H1}``.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from kalman.errors import ModelError
from kalman.latex.printer import latex_display
from kalman.systems.canonical import canonical
from kalman.systems.system import ControlSystem

__all__ = [
    "Hamiltonian",
    "SingularControl",
    "command_law",
    "costate_equations",
    "hamiltonian",
    "poisson_bracket",
    "singular_control",
    "switching_derivatives",
]

#: the cost multiplier of the minimum-time Hamiltonian
p0 = sp.Symbol("p_0", real=True)


def costate(state: sp.Symbol) -> sp.Symbol:
    """The costate symbol ``p_<state>`` paired with ``state``."""
    return sp.Symbol(f"p_{state.name}", real=True)


@dataclass(frozen=True)
class Hamiltonian:
    """The minimum-time Hamiltonian ``H = p0 + H0 + u H1``.

    Attributes
    ----------
    system : ControlSystem
    costates : tuple of sympy.Symbol
        ``p``, ordered as ``system.states``.
    H : sympy expression
        ``p0 + p . f(z, u)``.
    H0 : sympy expression
        ``p . f0`` (drift part, without ``p0``).
    H1 : sympy expression
        ``p . f1``, the switching function.
    """

    system: ControlSystem
    costates: tuple[sp.Symbol, ...]
    H: sp.Expr
    H0: sp.Expr
    H1: sp.Expr

    def bracket(self, F: sp.Expr, G: sp.Expr) -> sp.Expr:
        """Canonical Poisson bracket ``{F, G}`` on this phase space."""
        return poisson_bracket(F, G, self.system.states, self.costates)

    def _repr_latex_(self) -> str:
        """The Hamiltonian ``H`` as LaTeX (Jupyter)."""
        return latex_display(self.H)


def hamiltonian(system: ControlSystem) -> Hamiltonian:
    """Hamiltonian of the minimum-time problem for a single-input affine system."""
    if len(system.controls) != 1:
        raise ModelError("system: the minimum-time Hamiltonian here needs exactly one control")
    split = system.control_affine()
    p = tuple(costate(s) for s in system.states)
    pv = sp.Matrix(p)
    H0 = canonical((pv.T * split.drift)[0], collect=p)
    H1 = canonical((pv.T * split.inputs[0])[0], collect=p)
    H = p0 + (pv.T * system.field)[0]
    return Hamiltonian(system, p, sp.expand(H), H0, H1)


def poisson_bracket(F: sp.Expr, G: sp.Expr, states, costates) -> sp.Expr:
    """``{F, G} = sum_i dF/dz_i dG/dp_i - dF/dp_i dG/dz_i``, in canonical form."""
    if len(states) != len(costates):
        raise ModelError("costates: need one costate per state")
    total = sum(
        sp.diff(F, z) * sp.diff(G, q) - sp.diff(F, q) * sp.diff(G, z)
        for z, q in zip(states, costates)
    )
    return canonical(total, collect=tuple(costates))


def costate_equations(ham: Hamiltonian) -> sp.ImmutableMatrix:
    """``dp/dt = -dH/dz``, ordered as the states."""
    return sp.ImmutableMatrix([-sp.diff(ham.H, s) for s in ham.system.states])


def switching_derivatives(ham: Hamiltonian, order: int = 2) -> tuple[sp.Expr, ...]:
    """``(H1, dH1/dt, ..., d^order H1/dt^order)`` along extremals, with ``u`` kept symbolic.

    Each derivative is ``{F, H}``; the control is treated as constant on the arc.
    """
    u = ham.system.controls[0]
    H = ham.H0 + u * ham.H1
    out = [ham.H1]
    for _ in range(order):
        out.append(ham.bracket(out[-1], H))
    return tuple(canonical(d, collect=ham.costates) for d in out)


@dataclass(frozen=True)
class SingularControl:
    """The singular control from ``d^2 H1/dt^2 = 0``.

    Attributes
    ----------
    H10, H100, H101 : sympy expressions
        ``{H1, H0}``, ``{{H1, H0}, H0}`` and ``{{H1, H0}, H1}``.
    control : sympy expression or None
        ``-H100/H101`` (``None`` where ``H101`` vanishes identically).
    condition : sympy expression
        The singular arc is of order one, and the formula valid, where
        ``H101 != 0`` on ``H1 = {H1, H0} = 0``.
    """

    H10: sp.Expr
    H100: sp.Expr
    H101: sp.Expr
    control: sp.Expr | None
    condition: sp.Expr

    def _repr_latex_(self) -> str:
        """The singular control (or, if undetermined, ``H10, H100, H101``) as LaTeX."""
        return latex_display(
            self.control
            if self.control is not None
            else sp.ImmutableMatrix([self.H10, self.H100, self.H101])
        )


def singular_control(ham: Hamiltonian) -> SingularControl:
    """Solve ``{{H1, H0}, H0} + u {{H1, H0}, H1} = 0`` for ``u``: the singular control."""
    H10 = ham.bracket(ham.H1, ham.H0)
    H100 = ham.bracket(H10, ham.H0)
    H101 = ham.bracket(H10, ham.H1)
    control = None if H101 == 0 else canonical(-H100 / H101)
    return SingularControl(H10, H100, H101, control, sp.Ne(H101, 0))


def command_law(ham: Hamiltonian, u_min: sp.Expr, u_max: sp.Expr) -> sp.Piecewise:
    """The control maximising ``H`` over ``[u_min, u_max]``: bang where ``H1 != 0``.

    Bang arcs where ``H1 != 0``; where ``H1`` vanishes on an interval the
    singular control of :func:`singular_control` applies.
    """
    sing = singular_control(ham)
    on_arc = sing.control if sing.control is not None else sp.nan
    return sp.Piecewise((u_min, ham.H1 < 0), (u_max, ham.H1 > 0), (on_arc, True))
