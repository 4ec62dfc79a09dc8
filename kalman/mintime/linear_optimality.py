"""Sufficiency of the maximum principle for a normal linear system steered to an equilibrium.

For ``z' = A z + b u + d`` with constant coefficients, ``u_min <= u <= u_max``,
and a target that fixes every state at a point ``z_f`` held by a constant
control strictly inside the bounds (``A z_f + b u_f + d = 0``, ``u_min < u_f <
u_max``), an extremal of the minimum-time problem that reaches ``z_f`` at ``T``
is the unique time-optimal control when the system is *normal*: ``rank(b | A b
| ... | A^{n-1} b) = n`` (Pontryagin et al. 1962, ch. 3; LaSalle 1959).

The argument.  The set reachable at ``T`` is convex and compact, and the
extremal's costate ``eta(t) = exp(A^T (T - t)) eta(T) != 0`` makes its
control maximise ``eta(t) . b u`` at almost every time, so its end point
maximises ``eta(T) . z`` over that set; by normality ``eta(t) . b`` has
isolated zeros, so that maximiser is unique and bang-bang.  Were ``z_f``
reachable at some ``t_1 < T``, holding it with ``u_f`` on ``[t_1, T]`` would
reach the same maximising point with a control that is not bang-bang there:
a contradiction.  So no control reaches the target sooner.

:func:`linear_sufficiency` decides the hypotheses symbolically (SymPy, exact
arithmetic at the parameter values and the target, the floats read as the
binary rationals they are); :func:`kalman.mintime.global_order.own_starts_first`
then skips the global step's cold starts, which cannot find a faster control,
and says so (:func:`sufficiency_verdict`).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from kalman.mintime.global_verdict import EXTREMAL, GlobalStepVerdict
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.linear_arcs import affine_coefficients

__all__ = ["LinearSufficiency", "linear_sufficiency", "sufficiency_verdict"]


@dataclass(frozen=True)
class LinearSufficiency:
    """The hypotheses of the sufficiency theorem, as decided for one problem.

    Attributes
    ----------
    rank : int
        ``rank(b | A b | ... | A^{n-1} b)``, equal to the dimension ``n``.
    equilibrium_control : sympy.Expr
        The exact ``u_f`` with ``A z_f + b u_f + d = 0``, strictly inside the bounds.
    """

    rank: int
    equilibrium_control: sp.Expr

    @property
    def reason(self) -> str:
        """The hypotheses in one clause."""
        return (
            f"z' = A z + b u + d with constant coefficients, rank(b | A b | ...) = {self.rank} = n "
            f"(normal), and the target is a point held by the interior constant control "
            f"u = {self.equilibrium_control}"
        )


def _exact(value: float) -> sp.Rational:
    """The binary rational a float is (no rounding)."""
    return sp.Rational(float(value))


def linear_sufficiency(problem: MinTimeProblem) -> LinearSufficiency | None:
    """The hypotheses of the module's theorem when ``problem`` meets them all, else ``None``.

    ``None`` also where one of them cannot be decided (a comparison SymPy
    leaves open): the theorem is then not used.
    """
    system = problem.system
    if len(system.controls) != 1 or problem.free_indices or problem.angle_periods:
        return None
    values = {p: _exact(problem.parameters[p.name]) for p in system.parameters}
    coefficients = affine_coefficients(system, values)
    if coefficients is None:
        return None
    A, b, d = coefficients
    n = len(system.states)
    columns = [b]
    for _ in range(n - 1):
        columns.append(A * columns[-1])
    rank = sp.Matrix.hstack(*columns).rank(simplify=True)
    if rank < n:
        return None
    target = sp.Matrix([_exact(problem.target[s.name]) for s in system.states])
    rest = -(A * target + d)  # b u_f must equal this
    pivot = next(i for i in range(n) if b[i] != 0)  # b != 0: the rank is n >= 1
    u_f = sp.simplify(rest[pivot] / b[pivot])
    if any(sp.simplify(b[i] * u_f - rest[i]) != 0 for i in range(n)):
        return None
    inside = sp.And(_exact(problem.u_min) < u_f, u_f < _exact(problem.u_max))
    if inside is not sp.true:
        return None
    return LinearSufficiency(int(rank), u_f)


def sufficiency_verdict(T: float, hypotheses: LinearSufficiency) -> GlobalStepVerdict:
    """The verdict of an extremal of final time ``T`` proved optimal by the theorem.

    Its status is ``"not needed"``: the global step was not run, its cold starts
    being unable to find a faster control.
    """
    text = (
        f"{EXTREMAL}, and the unique time-optimal control: {hypotheses.reason}, so an extremal "
        "reaching it is optimal (Pontryagin et al. 1962; LaSalle 1959); the global step was "
        "not run, no faster control existing"
    )
    return GlobalStepVerdict("not needed", text, T, agreement="not needed")
