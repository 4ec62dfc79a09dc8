"""That a certified extremal exists, not only that a control comes close to one.

The certificate (:mod:`kalman.mintime.certificates.certificate`) checks the
necessary conditions of the maximum principle to tolerances.  A candidate can
meet every one of them and still stand for no extremal at all.  An example
(Bryson--Ho style, four states): ``x' = cos theta``, ``y' = sin theta + x``,
``theta' = w``, ``w' = u``, ``|u| <= 1``, from rest at the origin to ``(x, y)
= (1, 0.5)``.  Its minimum time is exactly 1 (``x' <= 1``, and ``u = 0`` attains
it).  A sequence ``singular``--``max`` with a last arc of length ``b = 0.0022``
meets the target to ``9e-10``, inside a ``1e-9`` tolerance, with ``T`` below 1;
but the last arc moves the end by about ``b^3/6 = 2e-9``, the same scale as the
miss, and no exact solution exists in that sequence.  Three checks decide
existence instead of closeness:

* **the terminal miss at high precision**: the arcs are re-integrated at the
  digits the decision needs (:func:`digits_needed`: three digits below the
  smaller of the terminal tolerance and the smallest arc effect over
  :data:`RESOLUTION`, at least :data:`DIGITS`) by
  :func:`kalman.simulation.extrapolation.simulate_mpmath`
  (a Gragg--Bulirsch--Stoer extrapolation that shares nothing with the solver
  but the symbolic field, run on MPFR numbers through gmpy2 where it can be, mpmath's
  otherwise; singular arcs under their own law, in costate form
  jointly with the costate equations from the arc's starting costate);
* **the effect of every arc on the target**: how far the end of the same
  control moves when that arc's law is replaced by a neighbour's, its duration
  kept (the smaller over the two neighbours; for a single arc, the miss at ``t = 0``).  The
  smallest effect must be at least :data:`RESOLUTION` times the high-precision
  miss: otherwise the presence of the arc cannot be told from its absence at
  the precision the target is met, and the arc is *unresolved* (the search then
  removes it and solves the shorter sequence, :mod:`kalman.mintime.indirect.refinement`);
* **a lower bound on the final time proved from the equations**
  (:func:`time_lower_bound`): where the rate of a targeted coordinate is
  enclosed, ``|dx_k/dt| <= c_k`` for every state and every admissible control
  (interval arithmetic on the symbolic rate, every state unbounded), every
  control needs ``T >= |x_k,f - x_k(0)| / c_k``.  A final time below the largest
  such bound (by more than :data:`BOUND_TOLERANCE`, relative) is refused.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mpmath
import numpy as np
import sympy as sp

from kalman.analysis.zero_set_witness import interval_enclosure
from kalman.codegen.hamiltonian import cached_hamiltonian, symbolic_hamiltonian, system_key
from kalman.latex.plain_text import sympy_value
from kalman.mintime.propagators.propagation import Arc, Propagator
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.extrapolation import simulate_mpmath
from kalman.systems.system import ControlSystem

if TYPE_CHECKING:
    from kalman.mintime.problem import MinTimeProblem

__all__ = [
    "ARC_ENDS_KEPT",
    "BOUND_TOLERANCE",
    "DIGITS",
    "MAX_DIGITS",
    "RESOLUTION",
    "TimeBound",
    "arc_effects",
    "digits_needed",
    "high_precision_miss",
    "time_lower_bound",
]

#: fewest and most digits of the high-precision re-integration of the terminal miss (the
#: integrator carries its guard digits beyond them: at 12 digits it works at 22)
DIGITS = 12
MAX_DIGITS = 30
#: digits beyond the accuracy a decision needs (a margin of a factor 1000)
MARGIN_DIGITS = 3
#: the smallest effect of an arc on the target must be this many times the terminal miss
RESOLUTION = 100.0
#: a final time below a proven lower bound by more than this (relative) is refused
BOUND_TOLERANCE = 1e-12


@dataclass(frozen=True)
class TimeBound:
    """A lower bound on the final time of every admissible control, proved from the equations.

    Attributes
    ----------
    value : float
        ``T >= value`` for every control reaching the target.
    state : str
        The targeted coordinate whose speed bound gives it.
    speed : float
        ``c`` with ``|d state/dt| <= c`` for every state and admissible control.
    rate : str
        The rate of that coordinate, as the model writes it.
    """

    value: float
    state: str
    speed: float
    rate: str

    def __str__(self) -> str:
        """``T >= 1, since |dx/dt| = |cos(theta)| <= 1 (interval enclosure)``."""
        return (
            f"T >= {self.value:.12g}, since |d{self.state}/dt| = |{self.rate}| <= "
            f"{self.speed:.12g} for every state and u in [u_min, u_max] (interval enclosure)"
        )


def time_lower_bound(problem: MinTimeProblem) -> TimeBound | None:
    """The largest speed bound ``|x_k,f - x_k(0)| / c_k`` over the targeted coordinates.

    ``c_k`` is the larger end of an interval enclosure
    (:func:`kalman.analysis.zero_set_witness.interval_enclosure`) of the rate
    ``dx_k/dt`` with every state in ``(-inf, inf)``, the control in ``[u_min,
    u_max]`` and the parameters at their values: a bound proved for every state and
    control, not sampled.  The distance is the terminal residual at ``t = 0`` (read
    modulo the period of an angle target).  ``None`` where no rate is bounded.

    Parameters
    ----------
    problem : MinTimeProblem
    """
    system = problem.system
    speeds = _speed_bounds(system, problem.bounds, problem.parameter_tuple)
    distance = np.abs(problem.terminal_residual(problem.initial_state[None, :])[0])
    best = None
    for k, i in enumerate(problem.constrained_indices):
        speed = speeds[i]
        if speed is None:
            continue
        value = float(distance[k]) / speed
        if value > 0 and (best is None or value > best.value):
            best = TimeBound(value, system.states[i].name, speed, sp.sstr(system.field[i]))
    return best


_SPEEDS: dict[tuple, tuple[float | None, ...]] = {}


def _speed_bounds(
    system: ControlSystem, bounds: tuple[float, float], values: tuple[float, ...]
) -> tuple[float | None, ...]:
    """``max |dz_i/dt|`` over every state and control in ``bounds`` (interval enclosure).

    ``None`` for a rate without a finite enclosure; computed once per system,
    bounds and parameter values.
    """
    key = (system_key(system, ()), tuple(map(float, bounds)), tuple(map(float, values)))
    if key not in _SPEEDS:
        iv = mpmath.iv
        box = {s: iv.mpf(["-inf", "inf"]) for s in system.states}
        box.update({c: iv.mpf([bounds[0], bounds[1]]) for c in system.controls})
        box.update({p: iv.mpf(v) for p, v in zip(system.parameters, values)})
        speeds: list[float | None] = []
        for rate in system.field:
            enclosure = interval_enclosure(rate, box)
            speed = None if enclosure is None else float(max(abs(enclosure.a), abs(enclosure.b)))
            speeds.append(speed if speed is not None and np.isfinite(speed) and speed > 0 else None)
        _SPEEDS[key] = tuple(speeds)
    return _SPEEDS[key]


# -- the terminal miss at high precision -----------------------------------------------

_CLOSED_LOOP: dict[tuple, ControlSystem] = {}


def _closed_loop(system: ControlSystem, costate_form: bool) -> ControlSystem:
    """The system on a singular arc: ``u -> u_s + u`` (then run at ``u = 0``).

    In costate form the states are ``(z, p)`` and the field holds the costate
    equations too.  Built once per system.
    """
    key = (system_key(system, ()), costate_form)
    if key not in _CLOSED_LOOP:
        sym = symbolic_hamiltonian(system)
        (u,) = system.controls
        law = sym.singular_costate if costate_form else sym.singular
        rates = list(system.field)
        states = list(system.states)
        if costate_form:
            rates += list(sym.costate_rhs)
            states += list(cached_hamiltonian(system).costates)
        field = {s: sympy_value(r).subs(u, law + u) for s, r in zip(states, rates)}
        _CLOSED_LOOP[key] = ControlSystem.from_equations(
            f"{system.name}_singular", field, [u], system.parameters
        )
    return _CLOSED_LOOP[key]


def digits_needed(tolerance: float, smallest_effect: float) -> int:
    """Digits at which the miss decides ``miss <= tolerance`` and ``miss * RESOLUTION <= effect``.

    :data:`MARGIN_DIGITS` digits below the smaller of the two thresholds (an
    absolute accuracy: the targeted coordinates are of order one or smaller),
    from :data:`DIGITS` to :data:`MAX_DIGITS`.

    Parameters
    ----------
    tolerance : float
        The terminal tolerance of the certificate.
    smallest_effect : float
        The smallest effect of an arc on the target (:func:`arc_effects`).
    """
    threshold = min(tolerance, smallest_effect / RESOLUTION)
    if not (np.isfinite(threshold) and threshold > 0):
        return MAX_DIGITS
    return int(min(MAX_DIGITS, max(DIGITS, math.ceil(-math.log10(threshold)) + MARGIN_DIGITS)))


#: the end of an arc integrated at high precision, by system, start, control, duration,
#: parameters and digits (extremals found again, by other searches or passes, share them)
_ARC_ENDS: dict[tuple, tuple] = {}

#: entries of ``_ARC_ENDS`` kept before it is emptied
ARC_ENDS_KEPT = 4096


def _arc_end(
    run: ControlSystem,
    start: list,
    control: float,
    duration: float,
    problem: MinTimeProblem,
    digits: int,
) -> tuple:
    """The state at the end of one arc run at a constant ``control``, at ``digits`` digits.

    Computed by :func:`kalman.simulation.extrapolation.simulate_mpmath` once per key: the
    same inputs give the same ``mpmath.mpf`` values, so a repeated call reads them.
    """
    values = tuple(run.parameter_values(problem.parameters))
    key = (system_key(run, values), tuple(start), control, duration, digits)
    known = _ARC_ENDS.get(key)
    if known is None:
        span = (0.0, duration)
        trajectory = simulate_mpmath(
            run, PiecewiseConstant(span, (control,)), start, span, problem.parameters,
            dps=digits, arithmetic="mpfr",
        )  # fmt: skip
        known = tuple(trajectory.z[-1])
        if len(_ARC_ENDS) >= ARC_ENDS_KEPT:
            _ARC_ENDS.clear()
        _ARC_ENDS[key] = known
    return known


def high_precision_miss(
    problem: MinTimeProblem, prop: Propagator, arcs: Sequence[Arc], digits: int = DIGITS
) -> float:
    """The largest terminal residual of ``arcs``, re-integrated at ``digits`` digits.

    Bang arcs and constant singular arcs run the model at their control; other
    singular arcs run their law ``u_s(z)``, or ``u_s(z, p)`` jointly with the
    costate equations from :attr:`Arc.costate`.  Angle targets read modulo a
    period are wrapped with the exact period (``2 pi`` or ``pi``).

    Parameters
    ----------
    problem : MinTimeProblem
    prop : Propagator
        The problem's propagator (which singular law its arcs follow).
    arcs : sequence of Arc
    digits : int
        Decimal digits of the re-integration (:func:`digits_needed`).
    """
    system = problem.system
    numerics = prop.numerics
    n = system.dimension
    z: list = [mpmath.mpf(float(v)) for v in problem.initial_state]
    for arc in arcs:
        run, start, control = system, z, arc.control
        if arc.kind == "singular" and numerics.singular_value is None:
            costate_form = numerics.singular_costate_feedback is not None
            run, control = _closed_loop(system, costate_form), 0.0
            if costate_form:
                start = [*z, *(mpmath.mpf(c) for c in arc.costate)]
        z = list(_arc_end(run, start, float(control), float(arc.duration), problem, digits)[:n])
    worst = mpmath.mpf(0)
    periods = {"2pi": 2 * mpmath.pi, "pi": mpmath.pi}
    with mpmath.workdps(digits):
        for i in problem.constrained_indices:
            name = system.states[i].name
            delta = z[i] - mpmath.mpf(problem.target[name])
            period = periods.get(problem.angles.get(name, "literal"))
            if period is not None:
                delta -= period * mpmath.floor((delta + period / 2) / period)
            worst = max(worst, abs(delta))
    return float(worst)


# -- the effect of every arc on the target ------------------------------------------------


def arc_effects(
    problem: MinTimeProblem,
    prop: Propagator,
    control: np.ndarray,
    singular: np.ndarray,
    tau: np.ndarray,
    lengths: np.ndarray,
    costates: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """The effect of every arc of a batch of controls on the target, and their terminal misses.

    The effect of arc ``j`` is how far the end moves (largest change of a targeted
    coordinate, angles read modulo their period) when arc ``j``'s law is replaced by a
    neighbour's, its duration kept (the smaller over the two neighbours); for a
    control of one arc it is the largest terminal residual at ``t = 0``.

    Parameters
    ----------
    problem : MinTimeProblem
    prop : Propagator
    control, singular, tau : numpy.ndarray, shape ``(B, N)``
        Padded as in :class:`kalman.mintime.indirect.shooting.Batch` (empty arcs have duration 0).
    lengths : numpy.ndarray, shape ``(B,)``
        Real arcs of each member.
    costates : numpy.ndarray, shape ``(B, N, n)``, optional
        The costate at the start of every arc (where singular arcs are in costate
        form: they are propagated from it, including a bang arc replaced by one).

    Returns
    -------
    effects : numpy.ndarray, shape ``(B, N)``
        ``inf`` on the empty arcs.
    misses : numpy.ndarray, shape ``(B,)``
        The largest terminal residual of each control as given.
    """
    B, N = tau.shape
    rows = [(b, -1, -1) for b in range(B)]  # (member, replaced arc, by the law of arc)
    for b in range(B):
        for j in range(int(lengths[b])):
            rows += [(b, j, k) for k in (j - 1, j + 1) if 0 <= k < lengths[b]]
    member = np.array([r[0] for r in rows])
    U, S, D = control[member].astype(float), singular[member].copy(), tau[member].astype(float)
    P = None if costates is None else costates[member].copy()
    for r, (_, j, k) in enumerate(rows):
        if j >= 0:
            U[r, j], S[r, j] = U[r, k], S[r, k]
    z = np.broadcast_to(problem.initial_state, (len(rows), problem.system.dimension)).copy()
    for i in range(N):
        extra = {} if P is None else {"costate": P[:, i]}
        z, _, _ = prop.state_step(z, U[:, i], S[:, i], D[:, i], **extra)
    misses = np.max(np.abs(problem.terminal_residual(z[:B])), axis=1)
    C = list(problem.constrained_indices)
    change = z[:, C] - z[member][:, C]  # the end moved by the replacement, angles wrapped
    names = [problem.state_names[i] for i in C]
    period = np.array([problem.angle_periods.get(name, np.inf) for name in names])
    wrapped = np.isfinite(period)
    change[:, wrapped] -= period[wrapped] * np.round(change[:, wrapped] / period[wrapped])
    moved = np.max(np.abs(change), axis=1)
    effects = np.full((B, N), np.inf)
    start = float(np.max(np.abs(problem.terminal_residual(problem.initial_state[None, :]))))
    for r, (b, j, _) in enumerate(rows):
        if j >= 0:
            effects[b, j] = min(effects[b, j], moved[r])
    effects[np.asarray(lengths) == 1, 0] = start
    return effects, misses
