"""Pontryagin certificate of a candidate minimum-time control.

What it proves: that the candidate is a *Pontryagin extremal*, i.e. that it
satisfies the necessary conditions of the maximum principle listed below, to
the stated tolerances.  It does not prove optimality: an extremal may be a
local optimum or not optimal at all.  What is known beyond it is stated by
:attr:`kalman.mintime.solution.MinTimeSolution.optimality` (the comparison
with the global step of :mod:`kalman.mintime.global_step`).

Given a problem and a candidate (its arcs), the certificate rebuilds the
trajectory and the costate independently of the solver that produced the
candidate, fixes the free multipliers from the conditions, and checks every
necessary condition of the maximum principle for a free final time:

* the trajectory meets the terminal conditions, the arcs have positive
  lengths and bang arcs sit at the bounds;
* the costate solves the adjoint equation ``dp/dt = -dH/dz``
  (:func:`kalman.analysis.pontryagin.costate_equations`).  Being linear in ``p``, every
  solution is ``p(t) = G(t) p(T)`` with ``G(T) = I``; for fields with closed-form arcs
  ``G(t)^T`` is the closed-form transition matrix of :mod:`kalman.mintime.propagators.jeffery_arcs`
  (``p_x`` constant, ``p_y`` and ``p_theta`` from the transported conditions),
  for other systems the adjoint equation is integrated backward along the
  trajectory with DOP853;
* the multipliers ``(p(T), p0)`` are the null vector of the linear conditions
  ``p_k(T) = 0`` for free final states (transversality), ``H1 = 0`` at the
  switching times (and at the ends of singular arcs) and ``H(T) = 0``; the
  smallest singular value measures their consistency;
* then, sampled densely along every arc: ``H1`` has the sign the arc needs
  (``u_max`` where ``H1 >= 0``, ``u_min`` where ``H1 <= 0``: the maximum
  condition of Pontryagin's principle), ``H1 = 0`` and ``u`` equals the singular control
  ``-{{H1,H0},H0}/{{H1,H0},H1}`` on singular arcs, lies within ``[u_min,
  u_max]`` there (an admissible control), and those arcs also satisfy the
  generalised Legendre--Clebsch (Kelley) condition ``{{H1,H0},H1} >= 0``;
  ``H = p0 + p . f = 0`` everywhere (constant, free final time); ``p0 <= 0``
  (the extremal is *normal* when ``p0 < 0``, then scaled to ``p0 = -1``,
  *abnormal* when ``p0 = 0``); ``(p, p0)`` never vanishes.

and, where they all hold, that the candidate stands for an extremal that exists
(:mod:`kalman.mintime.certificates.existence`): the terminal miss re-integrated
at the digits the decision needs, at least 100 times below the smallest effect of an arc on the
target, and ``T`` not below a lower bound proved from the equations.

A candidate failing any condition is reported as failing it; one that fails only
the resolution of its arcs is *degenerate* (:attr:`Certificate.kind`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from kalman.codegen.hamiltonian import cached_hamiltonian, symbolic_hamiltonian
from kalman.codegen.scalar_functions import lambdified
from kalman.errors import ParameterError
from kalman.mintime.certificates.existence import (
    BOUND_TOLERANCE,
    RESOLUTION,
    arc_effects,
    digits_needed,
    high_precision_miss,
    time_lower_bound,
)
from kalman.mintime.certificates.multipliers import sign_keeping_multiplier
from kalman.mintime.certificates.reconstruction import (
    adjoint_basis,
    generated_once,
    sample_candidate,
    transition_basis,
)
from kalman.mintime.propagators.arcs import propagator_for
from kalman.mintime.propagators.propagation import Arc, Propagator, arc_costates

if TYPE_CHECKING:
    from kalman.mintime.problem import MinTimeProblem

__all__ = ["Certificate", "Condition", "certify"]

#: default tolerances of the certificate (relative to the scale of each quantity)
TERMINAL_TOLERANCE = 1e-9
CONDITION_TOLERANCE = 1e-9
SINGULAR_TOLERANCE = 1e-8

#: the existence checks (:mod:`kalman.mintime.certificates.existence`), by name
HIGH_PRECISION_TERMINAL = "terminal conditions at high precision (mpmath re-integration)"
ARCS_RESOLVED = f"every arc acts on the target ({RESOLUTION:g} x the high-precision miss)"
LOWER_BOUND = "final time >= proven lower bound"
#: the maximum condition on bang arcs, by name
MAXIMUM_CONDITION = "H1 sign on bang arcs (maximum condition)"


@dataclass(frozen=True)
class Condition:
    """One necessary condition, with the number that decides it.

    Attributes
    ----------
    name : str
    value : float
        The measured quantity (a violation, a residual or a sign-carrying value).
    tolerance : float
    passed : bool
    """

    name: str
    value: float
    tolerance: float
    passed: bool
    measure: str = "largest violation"
    rule: str = "<="
    group: str = "necessary"

    def __str__(self) -> str:
        """``name: measure = value (needs rule tolerance): holds`` (or ``FAILS``)."""
        verdict = "holds" if self.passed else "FAILS"
        return (
            f"{self.name}: {self.measure} = {self.value:.3g} "
            f"(needs {self.rule} {self.tolerance:.0e}): {verdict}"
        )


@dataclass(frozen=True)
class Certificate:
    """The verdict of the maximum principle on a candidate.

    Attributes
    ----------
    passed : bool
        Every condition passed.
    conditions : tuple of Condition
    costate_initial : numpy.ndarray
        ``p(0)`` with the multipliers fixed (``p0 = -1`` when normal).
    costate_final : numpy.ndarray
        ``p(T)``.
    p0 : float
        The cost multiplier (``-1`` normal, ``0`` abnormal after scaling).
    normal : bool
    multipliers_unique : bool
        Whether the conditions fix ``(p(T), p0)`` up to a positive factor.
    method : str
        How the costate was obtained.
    """

    passed: bool
    conditions: tuple[Condition, ...]
    costate_initial: np.ndarray
    costate_final: np.ndarray
    p0: float
    normal: bool
    multipliers_unique: bool
    method: str
    samples: int = field(default=0)

    @property
    def kind(self) -> str:
        """What the certificate establishes.

        ``"Pontryagin extremal"`` (every condition holds); ``"degenerate"`` where the
        necessary conditions hold to their tolerances but an arc is not resolved at the
        precision the target is met (:mod:`kalman.mintime.certificates.existence`; the
        other existence checks may fail too); ``"not an extremal"`` otherwise.
        """
        if self.passed:
            return "Pontryagin extremal"
        failed = self.failed()
        unresolved = any(c.name == ARCS_RESOLVED for c in failed)
        only_existence = all(c.group == "existence" for c in failed)
        return "degenerate" if unresolved and only_existence else "not an extremal"

    def summary(self) -> str:
        """One line: what was established, and the failed conditions if any."""
        if self.passed:
            scaling = "normal, p0 = -1" if self.normal else "abnormal, p0 = 0"
            necessary = sum(c.group == "necessary" for c in self.conditions)
            existence = len(self.conditions) - necessary
            return (
                f"Pontryagin extremal: all {necessary} necessary conditions and {existence} "
                f"existence checks hold ({scaling}); optimality is not implied"
            )
        failed = ", ".join(c.name for c in self.failed())
        if self.kind == "degenerate":
            return (
                f"degenerate: the necessary conditions hold to their tolerances, but fails "
                f"{failed} (an arc is not resolved at the precision the target is met)"
            )
        return f"not an extremal: fails {failed}"

    def __str__(self) -> str:
        """The summary and every condition, one per line."""
        return "\n".join([self.summary(), *(f"  {c}" for c in self.conditions)])

    def failed(self) -> tuple[Condition, ...]:
        """The conditions that failed."""
        return tuple(c for c in self.conditions if not c.passed)

    def condition(self, name: str) -> Condition:
        """The condition called ``name``."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(name)


def _condition(
    name: str,
    value: float,
    tolerance: float,
    passed: bool | None = None,
    measure: str = "largest violation",
    rule: str = "<=",
    group: str = "necessary",
) -> Condition:
    value = float(value)
    ok = bool(value <= tolerance) if passed is None else bool(passed)
    return Condition(name, value, float(tolerance), ok, measure, rule, group)


def _singular_formula(system):
    """``d^{2q} H1/dt^{2q} = A(z, p) + u B(z, p)`` on singular arcs of order ``q``, lambdified.

    ``A, B`` are ``{D_k, H0}, {D_k, H1}`` of :func:`kalman.analysis.singular.singular_feedback`
    (for ``q = 1``: ``{{H1,H0},H0}`` and ``{{H1,H0},H1}`` of
    :func:`kalman.analysis.pontryagin.singular_control`), derived once per system
    when the problem is built; also the order and the Kelley sign ``(-1)^(q+1)``.
    """
    ham = cached_hamiltonian(system)
    sing = symbolic_hamiltonian(system)
    feedback = sing.feedback
    args = [*system.states, *ham.costates, *system.parameters]
    if feedback is None or feedback.order is None or feedback.order == 1:
        drift, inputs, order, sign = sing.h100, sing.h101, 1, 1
    else:
        drift, inputs = feedback.bracket_drift, feedback.bracket_input
        order, sign = feedback.order, feedback.kelley_sign
    h100 = lambdified(args, drift, backend="numpy")
    h101 = lambdified(args, inputs, backend="numpy")
    return h100, h101, order, sign


def _existence(problem, prop, arcs, U, S, tau, starts, P) -> list[Condition]:
    """The existence checks of :mod:`kalman.mintime.certificates.existence` as conditions.

    ``starts`` are the costates at the arc starts rebuilt by the certificate; a
    costate-form singular arc keeps its own (``P``).
    """
    costates = None
    if P is not None:
        costates = np.where(np.isnan(P), starts, P)[None]
    effects, _ = arc_effects(
        problem, prop, U[None], S[None], tau[None], np.array([tau.size]), costates
    )
    smallest = float(np.min(effects))
    digits = digits_needed(TERMINAL_TOLERANCE, smallest)
    miss = high_precision_miss(problem, prop, arcs, digits)
    ratio = miss / smallest if smallest > 0 else np.inf
    T = float(np.sum(tau))
    bound = time_lower_bound(problem)
    shortfall, measure = -1.0, "(0 - T)/T, no speed bound proved"
    if bound is not None:
        shortfall = (bound.value - T) / bound.value
        measure = (
            f"(bound - T)/bound, T >= {bound.value:.12g} from |d{bound.state}/dt| <= "
            f"{bound.speed:.6g}"
        )
    return [
        _condition(
            HIGH_PRECISION_TERMINAL,
            miss,
            TERMINAL_TOLERANCE,
            measure=f"largest violation, re-integrated at {digits} digits",
            group="existence",
        ),
        _condition(
            ARCS_RESOLVED,
            ratio,
            1 / RESOLUTION,
            measure=f"miss / smallest effect ({smallest:.3g})",
            group="existence",
        ),  # fmt: skip
        _condition(LOWER_BOUND, shortfall, BOUND_TOLERANCE, measure=measure, group="existence"),
    ]


def certify(
    problem: MinTimeProblem,
    arcs: Sequence[Arc],
    *,
    samples_per_arc: int = 48,
    method: Literal["auto", "closed-form", "integrate"] = "auto",
    independent: bool = False,
    propagator: Propagator | None = None,
) -> Certificate:
    """Check every necessary condition of the maximum principle for a candidate.

    Parameters
    ----------
    problem : MinTimeProblem
    arcs : sequence of Arc
        The candidate (bang and singular arcs, in order).
    samples_per_arc : int
        Samples of each arc (ends included) for the sign and ``H`` checks.
    method : {"auto", "closed-form", "integrate"}
        How the costate is rebuilt: from the closed-form transition matrices
        (the fields of Jeffery arcs) or by integrating the adjoint equation; "auto"
        uses the closed form when available.
    independent : bool
        Also integrate the candidate control with :func:`kalman.simulation.simulate.simulate`
        (DOP853) and compare the terminal state.
    propagator : Propagator, optional
        The propagator of ``problem`` (a solve passes its own,
        :class:`~kalman.mintime.context.SolveContext`); by default
        :func:`~kalman.mintime.propagators.arcs.propagator_for`.

    Returns
    -------
    Certificate
    """
    arcs = tuple(arcs)
    if not arcs or not all(isinstance(a, Arc) for a in arcs):
        raise ParameterError("arcs: need a non-empty sequence of Arc")
    if samples_per_arc < 2:
        raise ParameterError(f"samples_per_arc: must be >= 2, got {samples_per_arc!r}")
    if method not in ("auto", "closed-form", "integrate"):
        raise ParameterError(f"method: must be auto, closed-form or integrate, got {method!r}")
    prop = (
        propagator_for(problem.system, problem.parameters, problem.bounds)
        if propagator is None
        else propagator
    )
    numerics = prop.numerics
    closed = prop.closed_form
    if method == "closed-form" and not closed:
        raise ParameterError("method: no closed-form costate for this system (use 'integrate')")
    use_closed = closed and method != "integrate"
    S = np.array([a.kind == "singular" for a in arcs])
    U = np.array([a.control for a in arcs], dtype=float)
    tau = np.array([a.duration for a in arcs])
    P = arc_costates(prop, arcs)
    sampled = sample_candidate(prop, problem.initial_state, U, S, tau, samples_per_arc, P)
    N, m, n = sampled.states.shape
    zT = sampled.boundaries[-1]
    conditions = []
    flat_z = sampled.states.reshape(-1, n)
    f0_flat, f1_flat = numerics.drift(flat_z), numerics.input_field(flat_z)  # evaluated once

    miss = float(np.max(np.abs(problem.terminal_residual(zT[None, :])[0])))
    conditions.append(_condition("terminal conditions", miss, TERMINAL_TOLERANCE))
    conditions.append(
        _condition(
            "durations positive",
            float(np.min(tau)),
            0.0,
            bool(np.all(tau > 0)),
            "shortest arc",
            ">",
        )
    )
    bang_offset = max(
        (abs(a.control - problem.bound(a.kind)) for a in arcs if a.kind != "singular"),
        default=0.0,
    )
    conditions.append(_condition("bang arcs at the bounds", bang_offset, 0.0))

    G = (
        transition_basis(prop, sampled, U, S)
        if use_closed
        else adjoint_basis(problem, prop, sampled, U, S)
    )
    method_text = (
        "closed-form transition matrices (p_x constant; p_y, p_theta transported)"
        if use_closed
        else "adjoint equation integrated backward (DOP853)"
    )

    # -- linear conditions on v = (p(T), p0) --------------------------------------------
    rows = []
    for k in problem.free_indices:
        row = np.zeros(n + 1)
        row[k] = 1.0
        rows.append(row)
    boundary_G = [G[i, 0] for i in range(N)] + [G[N - 1, -1]]
    switch_points = [
        j
        for j in range(N + 1)
        if 0 < j < N or (j < N and S[j]) or (j > 0 and S[j - 1])  # interior, or singular end
    ]
    if switch_points:
        f1_switch = numerics.input_field(sampled.boundaries[switch_points])
        for j, f1 in zip(switch_points, f1_switch):
            rows.append(np.concatenate([f1 @ boundary_G[j], [0.0]]))
    fT = f0_flat[-1] + sampled.controls[-1, -1] * f1_flat[-1]  # f(z(T)): the last sample
    rows.append(np.concatenate([fT, [1.0]]))
    M = np.array(rows)
    M = M / np.maximum(np.linalg.norm(M, axis=1, keepdims=True), 1e-300)
    _, sigma, Vt = np.linalg.svd(M)
    sigma_full = np.concatenate([sigma, np.zeros(max(0, n + 1 - sigma.size))])
    v = Vt[-1]
    consistency = float(sigma_full[n])

    # -- sign and scale of the multipliers ---------------------------------------------------
    def dense(p_T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.einsum("amij,j->ami", G, p_T)
        h1 = np.einsum("...i,...i->...", p.reshape(-1, n), f1_flat).reshape(N, m)  # p . f1
        return p, h1

    kind_sign = np.array(
        [1.0 if a.kind == "max" else -1.0 if a.kind == "min" else 0.0 for a in arcs]
    )
    f1_norm = np.linalg.norm(f1_flat, axis=-1).reshape(N, m)
    bang = kind_sign != 0

    def scaled(v: np.ndarray):
        """``(p(T), p0, normal, p, H1, scale of H1, worst sign violation)`` of ``v``."""
        p_T, p0 = v[:n], float(v[n])
        normal = abs(p0) > 1e-9 * max(1.0, float(np.max(np.abs(p_T))))
        if normal:
            p_T, p0 = p_T / -p0, -1.0
        else:
            p_T, p0 = p_T / np.linalg.norm(p_T), 0.0
            _, h1 = dense(p_T)
            if np.sum(np.minimum(kind_sign[:, None] * h1, 0)) < np.sum(
                np.minimum(-kind_sign[:, None] * h1, 0)
            ):
                p_T = -p_T
        p, h1 = dense(p_T)
        scale1 = max(float(np.max(np.linalg.norm(p, axis=-1) * f1_norm)), 1e-300)
        violation = np.maximum(-kind_sign[:, None] * h1, 0.0)
        worst = float(np.max(violation[bang])) / scale1 if np.any(bang) else 0.0
        return p_T, p0, normal, p, h1, scale1, worst

    p_T, p0, normal, p, h1, scale1, worst_sign = scaled(v)
    # the multipliers the conditions leave free: the singular directions within their tolerance
    null = Vt[[j for j in range(n + 1) if sigma_full[j] <= CONDITION_TOLERANCE]]
    unique = null.shape[0] <= 1
    if worst_sign > CONDITION_TOLERANCE and not unique:  # the member that best keeps the sign
        g = np.einsum("amij,ami->amj", G, f1_flat.reshape(N, m, n))
        better = sign_keeping_multiplier(null, g, kind_sign, S, v)
        chosen = None if better is None else scaled(better / np.linalg.norm(better))
        if chosen is not None and chosen[-1] < worst_sign:
            v = better / np.linalg.norm(better)
            consistency = max(consistency, float(np.linalg.norm(M @ v)))
            method_text += (
                f"; the multipliers form a {null.shape[0]}-dimensional set: the member that best "
                "keeps the sign of H1 on the bang arcs (a linear programme, HiGHS)"
            )
            p_T, p0, normal, p, h1, scale1, worst_sign = chosen
    conditions.append(
        _condition(
            "multipliers consistent (transversality, H1 = 0 at switches, H(T) = 0)",
            consistency,
            CONDITION_TOLERANCE,
        )
    )
    flat_p = p.reshape(-1, n)
    p_norm = np.linalg.norm(p, axis=-1)

    switch_values = [abs(h1[j, 0]) if j < N else abs(h1[N - 1, -1]) for j in switch_points]
    conditions.append(
        _condition(
            "H1 = 0 at switching times",
            max(switch_values, default=0.0) / scale1,
            CONDITION_TOLERANCE,
        )
    )
    conditions.append(_condition(MAXIMUM_CONDITION, worst_sign, CONDITION_TOLERANCE))
    h100_fn, h101_fn, order, sign = generated_once("singular", problem, _singular_formula)
    if np.any(S):
        zs, ps = sampled.states[S].reshape(-1, n), p[S].reshape(-1, n)
        on_singular = float(np.max(np.abs(h1[S]))) / scale1
        values = problem.parameter_tuple
        h100 = np.broadcast_to(
            np.asarray(h100_fn(*zs.T, *ps.T, *values), dtype=float), zs.shape[:1]
        )
        h101 = np.broadcast_to(
            np.asarray(h101_fn(*zs.T, *ps.T, *values), dtype=float), zs.shape[:1]
        )
        declared = np.repeat(U[S], m)
        u_arc = np.where(np.isfinite(declared), declared, sampled.controls[S].reshape(-1))
        scale101 = max(float(np.max(np.abs(h101))), 1e-300)
        regular = np.abs(h101) > 1e-6 * scale101
        if np.any(regular):
            mismatch = float(np.max(np.abs(h100[regular] + u_arc[regular] * h101[regular])))
            mismatch /= scale101
        else:
            mismatch = np.inf
        kelley = float(np.max(np.maximum(-sign * h101, 0.0))) / max(scale101, scale1)
        beyond = np.maximum(np.maximum(u_arc - problem.u_max, problem.u_min - u_arc), 0.0)
        outside = float(np.max(np.where(np.isfinite(u_arc), beyond, np.inf)))
        outside /= problem.u_max - problem.u_min
    else:
        on_singular = mismatch = kelley = outside = 0.0
    conditions.append(_condition("H1 = 0 on singular arcs", on_singular, SINGULAR_TOLERANCE))
    conditions.append(_condition("singular control on singular arcs", mismatch, SINGULAR_TOLERANCE))
    conditions.append(
        _condition(
            "singular control within [u_min, u_max] (admissible)", outside, CONDITION_TOLERANCE
        )
    )
    kelley_name = (
        "Kelley condition {{H1,H0},H1} >= 0 on singular arcs"
        if order == 1
        else f"Kelley condition (-1)^{order} d/du d^{2 * order}H1/dt^{2 * order} <= 0 on singular arcs"
    )
    conditions.append(_condition(kelley_name, kelley, SINGULAR_TOLERANCE))
    f_flat = f0_flat + sampled.controls.reshape(-1)[:, None] * f1_flat  # f = f0 + u f1
    H = p0 + np.einsum("...i,...i->...", flat_p, f_flat)
    f_norm = np.linalg.norm(f_flat, axis=-1)
    h_scale = max(abs(p0), float(np.max(p_norm.reshape(-1) * f_norm)), 1e-300)
    conditions.append(
        _condition(
            "H = 0 along the extremal", float(np.max(np.abs(H))) / h_scale, CONDITION_TOLERANCE
        )
    )
    free = list(problem.free_indices)
    transversality = (
        float(np.max(np.abs(p_T[free]))) / max(float(np.max(np.abs(p_T))), 1e-300) if free else 0.0
    )
    conditions.append(
        _condition("transversality p(T) = 0 on free states", transversality, CONDITION_TOLERANCE)
    )
    conditions.append(_condition("p0 <= 0", p0, 0.0, measure="p0"))
    nontrivial = float(np.min(np.sqrt(np.sum(p**2, axis=-1) + p0**2)))
    conditions.append(
        _condition(
            "nontriviality (p, p0) != 0",
            nontrivial,
            1e-9,
            nontrivial > 1e-9,
            "smallest |(p, p0)|",
            ">",
        )
    )
    if all(c.passed for c in conditions):  # existence, where the necessary conditions hold
        conditions += _existence(problem, prop, arcs, U, S, tau, p[:, 0], P)
    if independent:
        from kalman.simulation.controls import PiecewiseConstant
        from kalman.simulation.simulate import simulate

        if np.any(np.isnan(U)):
            raise ParameterError("independent: needs constant controls on every arc")
        breaks = tuple(np.concatenate([[0.0], np.cumsum(tau)]))
        control = PiecewiseConstant(breaks, tuple(float(c) for c in U))
        trajectory = simulate(
            problem.system,
            control,
            list(problem.initial_state),
            (0.0, breaks[-1]),
            problem.parameters,
            t_eval=[breaks[-1]],
        )
        gap = float(np.max(np.abs(trajectory.final() - zT)))
        conditions.append(_condition("independent integration (DOP853)", gap, 1e-8))
    p_initial = G[0, 0] @ p_T
    return Certificate(
        passed=all(c.passed for c in conditions),
        conditions=tuple(conditions),
        costate_initial=p_initial,
        costate_final=p_T,
        p0=p0,
        normal=bool(normal),
        multipliers_unique=unique,
        method=method_text,
        samples=N * m,
    )
