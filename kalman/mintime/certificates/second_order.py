r"""Second-order sufficient conditions for a minimum-time extremal: the switching-time problem.

The certificate (:mod:`kalman.mintime.certificates.certificate`) shows that a candidate
satisfies the maximum principle, which is necessary only.  For a control made
of arcs with fixed laws, the final time is a function of the arc durations
``tau``, and the candidate is a point of the *induced problem*

.. math::  \min_{\tau > 0} \sum_j \tau_j \quad\text{subject to}\quad g(\tau) = C z(T; \tau) - z_f = 0 .

Its Lagrangian ``L = sum(tau) + lambda . g`` has ``grad L = 0`` at an
extremal (``lambda = -p_C(T)`` with ``p0 = -1``), and the second-order
sufficient condition is that the Hessian of ``L`` is positive definite on the
tangent space ``ker(dg/dtau)``.  For a **bang-bang** extremal with the *strict
bang-bang property* (``H1 != 0`` except at the switching times, and
``dH1/dt = {H1, H0} != 0`` at each switch), these conditions imply a strict
strong local minimum (Agrachev, Stefani & Zezza 2002; Maurer & Osmolovskii
2004).  Where the control has singular arcs, the same conditions only show a
strict local minimum among controls with the same arc sequence and arc laws,
and :class:`SecondOrderCheck` says so.

The Hessian is a central difference of the exact Jacobian ``dg/dtau``
(transported end rates, :mod:`kalman.mintime.indirect.shooting`); the strict
bang-bang property is tested on samples of every arc.  Both are numerical:
the check says "holds numerically", with its measured margins, not "proved".
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from kalman.errors import ParameterError
from kalman.mintime.indirect.shooting import Batch, Shooting
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.arcs import propagator_for
from kalman.mintime.propagators.propagation import Arc, Propagator
from kalman.mintime.solution import SAMPLES, SecondOrderCheck

__all__ = ["second_order_check"]

#: relative step of the central difference of dg/dtau
STEP = 1e-5
#: largest terminal miss of a candidate the test accepts
FEASIBLE = 1e-9
#: smallest relative |H1| off the switches and |{H1, H0}| at a switch for the strict property
REGULAR_SWITCH = 1e-6


def _jacobians(problem: MinTimeProblem, prop: Propagator, arcs: Sequence[Arc], tau: np.ndarray):
    """``g(tau)``'s largest entry, ``dg/dtau`` at ``tau`` and ``tau +- h e_j`` (one batch), ``h``."""
    shooting = Shooting(problem, prop)
    N = tau.size
    h = STEP * float(np.sum(tau))
    h = min(h, 0.5 * float(np.min(tau)))
    taus = np.tile(tau, (1 + 2 * N, 1))
    for j in range(N):
        taus[1 + 2 * j, j] += h
        taus[2 + 2 * j, j] -= h
    B = taus.shape[0]
    U = np.tile([a.control for a in arcs], (B, 1)).astype(float)
    S = np.tile([a.kind == "singular" for a in arcs], (B, 1))
    batch = Batch(np.zeros(B, dtype=int), U, S, np.full(B, N), taus)
    r, J, _ = shooting.terminal(batch, taus)
    return float(np.max(np.abs(r[0]))), J, h


def _bang_bang_margins(problem, prop, arcs, costate_initial) -> tuple[float, float]:
    """Smallest ``sign H1`` away from switches and smallest ``|{H1, H0}|`` at switches (scaled)."""
    num = prop.numerics
    z = problem.initial_state[None, :]
    p = np.asarray(costate_initial, dtype=float)[None, :]
    fractions = np.arange(1, SAMPLES) / SAMPLES
    margins, slopes, scale = [], [], 1e-300
    for j, arc in enumerate(arcs):
        control, singular = np.array([arc.control]), np.array([arc.kind == "singular"])
        if j > 0:
            slopes.append(abs(float(num.h10(z, p)[0])))
        k = fractions.size
        inner = prop.step(
            np.repeat(z, k, 0), np.repeat(p, k, 0), np.repeat(control, k),
            np.repeat(singular, k), arc.duration * fractions,
        )  # fmt: skip
        sign = 1.0 if arc.kind == "max" else -1.0
        h1 = num.switching(inner.state, inner.costate)
        f1 = np.linalg.norm(num.input_field(inner.state), axis=-1)
        scale = max(scale, float(np.max(np.linalg.norm(inner.costate, axis=-1) * f1)))
        margins.append(float(np.min(sign * h1)))
        end = prop.step(z, p, control, singular, np.array([arc.duration]))
        z, p = end.state, end.costate
    ends = [abs(float(num.switching(problem.initial_state[None, :], costate_initial[None, :])[0]))]
    ends.append(abs(float(num.switching(z, p)[0])))
    margin = min(min(margins), min(ends))  # H1 must not vanish at t = 0 or t = T either
    slope = min(slopes) if slopes else math.inf
    return margin / scale, slope / scale


def second_order_check(
    problem: MinTimeProblem,
    arcs: Sequence[Arc],
    costate_initial: np.ndarray,
    *,
    normal: bool,
    propagator: Propagator | None = None,
) -> SecondOrderCheck:
    """Test the second-order sufficient conditions of the switching-time problem.

    Parameters
    ----------
    problem : MinTimeProblem
    arcs : sequence of Arc
        A Pontryagin extremal (e.g. ``solution.arcs``).
    costate_initial : numpy.ndarray
        ``p(0)`` in the normal scaling ``p0 = -1`` (``solution.certificate.costate_initial``).
    normal : bool
        Whether the extremal is normal; for an abnormal one nothing is established.
    propagator : Propagator, optional
        The propagator of ``problem`` (a solve passes its own); by default
        :func:`~kalman.mintime.propagators.arcs.propagator_for`.

    Returns
    -------
    SecondOrderCheck
    """
    arcs = tuple(arcs)
    if not arcs or not all(isinstance(a, Arc) for a in arcs):
        raise ParameterError("arcs: need a non-empty sequence of Arc")
    tau = np.array([a.duration for a in arcs])
    if any(a.kind == "singular" and a.costate is not None for a in arcs):
        # the terminal map of the durations needs the costate on these arcs: not this test
        return SecondOrderCheck(
            holds=False,
            scope="no local optimality established (singular arcs in costate form are not "
            "covered by the switching-time test)",
            tangent_dimension=0, eigenvalues=(), first_order=math.nan,
            difference_error=math.nan, strict_bang_bang=None,
            switching_margin=math.nan, switch_slope=math.nan,
        )  # fmt: skip
    T = float(np.sum(tau))
    prop = (
        propagator_for(problem.system, problem.parameters, problem.bounds)
        if propagator is None
        else propagator
    )
    miss, J, h = _jacobians(problem, prop, arcs, tau)
    J0 = J[0]
    lam, *_ = np.linalg.lstsq(J0.T, -np.ones(tau.size), rcond=None)
    first_order = float(np.max(np.abs(1.0 + J0.T @ lam)))
    dJ = (J[1::2] - J[2::2]) / (2 * h)  # (N, m, N): d/dtau_j of dg/dtau
    hessian = np.einsum("k,jki->ji", lam, dJ)
    asymmetry = float(np.max(np.abs(hessian - hessian.T)))
    hessian = (hessian + hessian.T) / 2
    _, sigma, Vt = np.linalg.svd(J0)
    rank = int(np.sum(sigma > 1e-9 * max(float(sigma[0]) if sigma.size else 0.0, 1e-300)))
    Z = Vt[rank:].T
    eigenvalues = np.linalg.eigvalsh(Z.T @ hessian @ Z) * T if Z.shape[1] else np.array([])
    allowance = 10 * asymmetry * T + 1e-8 * max(1.0, float(np.max(np.abs(hessian))) * T)
    feasible = miss < FEASIBLE
    second_order = feasible and bool(np.all(eigenvalues > allowance)) and first_order < 1e-6
    singular = any(a.kind == "singular" for a in arcs)
    if singular:
        strict, margin, slope = None, math.nan, math.nan
    else:
        margin, slope = _bang_bang_margins(problem, prop, arcs, np.asarray(costate_initial))
        strict = margin > REGULAR_SWITCH and slope > REGULAR_SWITCH
    if not feasible:
        scope = f"no local optimality established (the arcs miss the target by {miss:.1e})"
    elif not normal:
        scope = "no local optimality established (abnormal extremal)"
    elif first_order >= 1e-6:
        scope = (
            "no local optimality established (not a stationary point of the switching-time "
            f"problem: first-order residual {first_order:.1e})"
        )
    elif not second_order:
        scope = "no local optimality established (second-order condition not met)"
    elif singular:
        why = (
            "the terminal conditions fix the durations locally"
            if Z.shape[1] == 0
            else "second-order condition of the switching-time problem, numerically"
        )
        scope = f"strict local minimum among controls with this arc sequence and arc laws ({why})"
    elif strict:
        scope = (
            "strict strong local minimum (second-order sufficient conditions for bang-bang "
            "controls, Maurer & Osmolovskii 2004, numerically)"
        )
    else:
        scope = (
            "strict local minimum among bang-bang controls with this arc sequence only "
            "(the strict bang-bang property fails on the samples)"
        )
    return SecondOrderCheck(
        holds=second_order and normal,
        scope=scope,
        tangent_dimension=int(Z.shape[1]),
        eigenvalues=tuple(float(v) for v in eigenvalues),
        first_order=first_order,
        difference_error=asymmetry * T,
        strict_bang_bang=strict,
        switching_margin=margin,
        switch_slope=slope,
    )
