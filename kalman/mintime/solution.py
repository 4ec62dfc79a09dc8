"""Results and options of the minimum-time solver: what was searched, what was found.

:class:`SearchOptions` says how :func:`kalman.mintime.search.solve_min_time`
searches, :class:`MinTimeSolution` holds its answer (the fastest certified
Pontryagin extremal, its runners-up and the :class:`SearchCoverage` record),
and :func:`sample_trajectory`/:func:`states_at` replay an arc sequence.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.mintime.certificates.certificate import Certificate
from kalman.mintime.global_step import Transcription
from kalman.mintime.global_verdict import GlobalStepVerdict
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.arcs import propagator_for
from kalman.mintime.propagators.propagation import Arc, Propagator, arc_costates
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.trajectory import Trajectory
from kalman.systems.system import numeric_parameter

__all__ = [
    "Candidate",
    "MinTimeSolution",
    "OtherReading",
    "SearchCoverage",
    "SearchOptions",
    "SecondOrderCheck",
    "SequenceCoverage",
    "sample_trajectory",
    "spoken_reading",
    "states_at",
]


@dataclass(frozen=True)
class SearchOptions:
    """How :func:`solve_min_time` searches.

    Attributes
    ----------
    max_arcs : int, optional
        Longest arc sequence enumerated; by default two more than the number
        of terminal conditions.
    starts : int, optional
        Seeded starting points per sequence; by default 6 for up to two
        terminal conditions and 30 for more (problems with several local
        optima are better solved as a family, :func:`solve_family`).
    seed : int
        Seed of the starting points (the search is deterministic).
    time_scale : float, optional
        Typical final time used to spread the starts; by default the distance
        to the target over the drift speed at ``z(0)`` (or ``t_max/2``).
    singular_arcs : bool
        Whether sequences may contain singular arcs.
    runners_up : int
        How many other extremals to certify and report.
    samples_per_arc : int
        Samples per arc in the certificate.
    independent_check : bool
        Certificates also re-integrate the control with DOP853.
    global_step : {"on", "auto", "off"}
        Whether to run the coarse direct transcription
        (:mod:`kalman.mintime.global_step`) that seeds the search from cold
        starts and checks its answer from a warm start at the answer's control
        (:attr:`MinTimeSolution.global_step` says what it established).  "on"
        (the default) runs it for every system; "auto" skips it where the arcs
        have closed forms, for speed in sweeps whose members are seeded by their
        neighbours (the answer is then only the fastest extremal among the
        sequences searched, and says so).
    global_intervals : int
        Control intervals of that transcription.
    other_readings : bool
        Also answer the problem with each angle target read the other ways
        the model allows (:func:`kalman.mintime.angle_readings.other_readings`;
        a new search where the answer found does not settle it).
    seeds : tuple of tuple of Arc
        Extra starting points (e.g. the optima of neighbouring problems, for
        continuation); their sequences are searched even when longer than
        ``max_arcs``.
    continuation : bool
        Where the search ends without a certified answer, continue in the target
        from a nearby target it answers (:func:`kalman.mintime.search.solve_min_time`).
    """

    max_arcs: int | None = None
    starts: int | None = None
    seed: int = 0
    time_scale: float | None = None
    singular_arcs: bool = True
    runners_up: int = 6
    samples_per_arc: int = 48
    independent_check: bool = False
    seeds: tuple[tuple[Arc, ...], ...] = ()
    global_step: Literal["auto", "on", "off"] = "on"
    global_intervals: int = 16
    other_readings: bool = True
    continuation: bool = True

    def __post_init__(self) -> None:
        if self.global_step not in ("auto", "on", "off"):
            raise ParameterError(f"global_step: must be auto, on or off, got {self.global_step!r}")
        for name in ("max_arcs", "runners_up", "samples_per_arc", "global_intervals"):
            value = getattr(self, name)
            if value is None and name == "max_arcs":
                continue
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"{name}: must be a positive integer, got {value!r}")
        starts = self.starts
        if starts is not None and (
            isinstance(starts, bool) or not isinstance(starts, int) or starts < 0
        ):
            raise ParameterError(f"starts: must be a non-negative integer, got {starts!r}")
        seeds = tuple(tuple(s) for s in self.seeds)
        for s in seeds:
            if not s or not all(isinstance(a, Arc) for a in s):
                raise ParameterError("seeds: each seed must be a non-empty sequence of Arc")
            if any(a.kind == b.kind for a, b in zip(s, s[1:])):
                raise ParameterError("seeds: neighbouring arcs of a seed must differ in kind")
        if starts == 0 and not seeds:
            raise ParameterError("starts: must be positive when no seeds are given")
        object.__setattr__(self, "seeds", seeds)
        if self.time_scale is not None:
            time_scale = numeric_parameter("time_scale", self.time_scale)  # "pi/2" read as data
            if not time_scale > 0:
                raise ParameterError(f"time_scale: must be positive, got {self.time_scale!r}")
            object.__setattr__(self, "time_scale", time_scale)

    def resolved(self, problem: MinTimeProblem) -> SearchOptions:
        """These options with the defaults of ``max_arcs`` and ``starts`` filled in for ``problem``."""
        m = len(problem.target)
        return dataclasses.replace(
            self,
            max_arcs=m + 2 if self.max_arcs is None else self.max_arcs,
            starts=(6 if m <= 2 else 30) if self.starts is None else self.starts,
        )


@dataclass(frozen=True)
class Candidate:
    """An extremal found by the search.

    Attributes
    ----------
    kinds : tuple of str
        The arc sequence.
    arcs : tuple of Arc
    T : float
        Final time.
    residual : float
        Largest residual of the Pontryagin boundary-value problem at convergence.
    starts : int
        How many starts converged to it.
    certificate : Certificate or None
        ``None`` when it was not certified (beyond the reported runners-up).
    variants : int
        How many distinct extremals of the search it stands for: extremals of the
        same sequence with the same final time and nearly the same durations are
        listed once (:func:`kalman.mintime.search.variant_of`).
    """

    kinds: tuple[str, ...]
    arcs: tuple[Arc, ...]
    T: float
    residual: float
    starts: int
    certificate: Certificate | None = None
    variants: int = 1

    @property
    def passed(self) -> bool | None:
        """The certificate's verdict (``None`` if not certified)."""
        return None if self.certificate is None else self.certificate.passed


@dataclass(frozen=True)
class SequenceCoverage:
    """What the search did with one arc sequence.

    Attributes
    ----------
    kinds : tuple of str
    starts : int
        Starting points tried.
    feasible : int
        Starts whose durations were brought to the target.
    extremals : int
        Starts that converged to a solution of the boundary-value problem with
        positive durations.
    distinct : int
        Distinct extremals among them.
    best_T : float or None
        Shortest final time among them.
    """

    kinds: tuple[str, ...]
    starts: int
    feasible: int
    extremals: int
    distinct: int
    best_T: float | None


@dataclass(frozen=True)
class SearchCoverage:
    """The record of a search.

    Attributes
    ----------
    max_arcs, starts_per_sequence : int
    sequences : tuple of SequenceCoverage
        Every sequence enumerated, in order.
    attempts, feasible, extremals, distinct, certified : int
        Totals: starts, starts reaching the target, converged extremals,
        distinct extremals, distinct extremals passing the certificate
        (among those certified).
    singular_arcs : str
        Whether and with which control singular arcs were searched.
    propagation : str
        "closed form" (the fields of Jeffery arcs) or "integrated".
    time_scale : float
        The time scale of the starts.
    seeds : int
        Seeds among the starts.
    global_step : str
        The global step's summary, or "not run".
    continuation : str
        How the answer was reached by continuation in the target (empty when not).
    """

    max_arcs: int
    starts_per_sequence: int
    sequences: tuple[SequenceCoverage, ...]
    attempts: int
    feasible: int
    extremals: int
    distinct: int
    certified: int
    singular_arcs: str
    propagation: str
    time_scale: float
    seeds: int = 0
    global_step: str = "not run"
    continuation: str = ""

    def summary(self) -> str:
        """One line describing the search."""
        return (
            f"{len(self.sequences)} arc sequences of length <= {self.max_arcs}, "
            f"{self.starts_per_sequence} starts each and {self.seeds} seeds "
            f"({self.attempts} starts): "
            f"{self.feasible} reached the target, {self.extremals} converged to extremals, "
            f"{self.distinct} distinct, {self.certified} certified; {self.singular_arcs}; "
            f"{self.propagation} arcs; global step: {self.global_step}"
            + (f"; {self.continuation}" if self.continuation else "")
        )


#: the verdict of a solution built without a global step
NOT_RUN = GlobalStepVerdict("not run", "no global step was run", None)

#: samples per arc for the strict bang-bang property of :class:`SecondOrderCheck`
SAMPLES = 64


@dataclass(frozen=True)
class SecondOrderCheck:
    """What the second-order test of the switching-time problem established.

    Computed by :func:`kalman.mintime.certificates.second_order.second_order_check`.

    Attributes
    ----------
    holds : bool
        The second-order sufficient condition of the induced problem holds (numerically).
    scope : str
        What that implies for this extremal, in words.
    tangent_dimension : int
        ``dim ker(dg/dtau)``: durations minus independent terminal conditions.
    eigenvalues : tuple of float
        Eigenvalues of the Hessian of ``L`` on the tangent space (relative to ``T``).
    first_order : float
        ``|1 + (dg/dtau)^T lambda|``, the first-order residual of the induced problem.
    difference_error : float
        Asymmetry of the difference Hessian, an estimate of its error.
    strict_bang_bang : bool or None
        The strict bang-bang property on the samples (``None`` with singular arcs).
    switching_margin : float
        Smallest ``sign * H1 / scale`` on the samples of bang arcs away from switches.
    switch_slope : float
        Smallest ``|{H1, H0}| / scale`` at the switching times (``inf`` without switches).
    """

    holds: bool
    scope: str
    tangent_dimension: int
    eigenvalues: tuple[float, ...]
    first_order: float
    difference_error: float
    strict_bang_bang: bool | None
    switching_margin: float
    switch_slope: float

    def summary(self) -> str:
        """One line: the scope, and the numbers that decided it."""
        eig = ", ".join(f"{v:.3g}" for v in self.eigenvalues) or "none (tangent space {0})"
        bang = (
            "singular arcs present"
            if self.strict_bang_bang is None
            else f"strict bang-bang property {'holds' if self.strict_bang_bang else 'FAILS'} "
            f"on {SAMPLES} samples per arc (margin {self.switching_margin:.3g}, "
            f"smallest |{{H1,H0}}| at a switch {self.switch_slope:.3g})"
        )
        return (
            f"{self.scope}; reduced Hessian of the switching-time problem: eigenvalues {eig} "
            f"(tangent dimension {self.tangent_dimension}, difference error "
            f"{self.difference_error:.1e}, first-order residual {self.first_order:.1e}); {bang}"
        )


def spoken_reading(reading: str) -> str:
    """``literally``, ``modulo 2 pi`` or ``modulo pi``."""
    return "literally" if reading == "literal" else f"modulo {'2 pi' if reading == '2pi' else 'pi'}"


@dataclass(frozen=True)
class OtherReading:
    """The answer of the problem with one angle target read another way.

    Attributes
    ----------
    state : str
        The angle.
    reading : {"literal", "2pi", "pi"}
        The other reading.
    T : float or None
        Its minimal time found (``None`` when the search failed).
    kinds : tuple of str or None
        Its arc sequence.
    final_angle : float or None
        ``state(T)`` of its answer.
    same : bool
        Whether the answer of the chosen reading is also the answer of this one.
    note : str
        One line built from the computation.
    """

    state: str
    reading: str
    T: float | None
    kinds: tuple[str, ...] | None
    final_angle: float | None
    same: bool
    note: str

    def __str__(self) -> str:
        """``theta read modulo pi: ...``."""
        return f"{self.state} read {spoken_reading(self.reading)}: {self.note}"


@dataclass(frozen=True)
class MinTimeSolution:
    """The certified minimum-time control among the sequences searched.

    Attributes
    ----------
    problem : MinTimeProblem
    T : float
        The minimal time.
    arcs : tuple of Arc
    final_state : dict
        ``z(T)`` by state name.
    certificate : Certificate
        Passed.
    runners_up : tuple of Candidate
        Other extremals (slower, or failing the certificate), by final time.
    coverage : SearchCoverage
    costate_initial : numpy.ndarray
        ``p(0)`` from the shooting (normal scaling ``p0 = -1``).
    optimality : str
        What this run established beyond the necessary conditions: whether
        the global step (:mod:`kalman.mintime.global_step`) ran, and whether
        it found a faster control (then the answer is said not to be optimal).
    transcription : Transcription or None
        The global step's best point, when it ran.
    global_step : GlobalStepVerdict
        What the global step established (``"agrees"``, ``"found a better
        extremal"``, ``"not run"``, ...), computed from its numbers by
        :func:`kalman.mintime.global_verdict.global_verdict`; its sentence
        opens :attr:`optimality`.
    second_order : SecondOrderCheck or None
        The second-order test of the switching-time problem
        (:func:`kalman.mintime.certificates.second_order.second_order_check`): what it
        establishes about local optimality is the last clause of ``optimality``.
    readings : tuple of OtherReading
        The answers with the angle targets read the other ways the model
        allows (``SearchOptions.other_readings``; empty without angle targets).
    wall_time : float
        Seconds spent (search and certificates); not deterministic.
    """

    problem: MinTimeProblem
    T: float
    arcs: tuple[Arc, ...]
    final_state: dict[str, float]
    certificate: Certificate
    runners_up: tuple[Candidate, ...]
    coverage: SearchCoverage
    costate_initial: np.ndarray
    optimality: str = ""
    transcription: Transcription | None = None
    global_step: GlobalStepVerdict = NOT_RUN
    second_order: SecondOrderCheck | None = None
    readings: tuple[OtherReading, ...] = ()
    wall_time: float = field(default=0.0, compare=False)

    def summary(self) -> str:
        """What was found: ``T``, the arcs, the optimality statement and the other readings."""
        lines = [
            f"T = {self.T:.12g}, arcs {'-'.join(self.kinds)}",
            f"certificate: {self.certificate.summary()}",
            f"optimality: {self.optimality}",
        ]
        lines += [f"  {r}" for r in self.readings]
        return "\n".join(lines)

    def __repr__(self) -> str:
        status = "certified" if self.certificate.passed else "not certified"
        return (
            f"MinTimeSolution(T={self.T:.6g}, arcs={'-'.join(self.kinds)}, {status}, "
            f"system={self.problem.system.name!r})"
        )

    def _repr_latex_(self) -> str:
        """The minimal time and the control arc by arc, ``u(t)`` as cases (Jupyter)."""
        ends = (0.0, *self.switching_times, self.T)
        rows = []
        for k, arc in enumerate(self.arcs):
            if math.isfinite(arc.control):
                law = f"{arc.control:.6g}"
            else:
                law = r"u_s(z, p)" if arc.costate is not None else r"u_s(z)"
            kind = "singular" if arc.kind == "singular" else "bang at $u_{\\" + arc.kind + "}$"
            up_to = r"\le" if k == len(self.arcs) - 1 else "<"
            where = rf"{ends[k]:.6g} \le t {up_to} {ends[k + 1]:.6g}"
            rows.append(rf"{law} & \text{{{kind}, }} {where}")
        body = r" \\ ".join(rows)
        return rf"$$T = {self.T:.6g}, \quad u(t) = \begin{{cases}} {body} \end{{cases}}$$"

    @property
    def kinds(self) -> tuple[str, ...]:
        """The arc sequence."""
        return tuple(a.kind for a in self.arcs)

    @property
    def switching_times(self) -> tuple[float, ...]:
        """The times where the control changes, ``0 < t_1 < ... < T``."""
        return tuple(float(t) for t in np.cumsum([a.duration for a in self.arcs])[:-1])

    @property
    def control(self) -> PiecewiseConstant:
        """The optimal control on ``[0, T]`` as a :class:`~kalman.simulation.simulate.PiecewiseConstant`."""
        if any(not math.isfinite(a.control) for a in self.arcs):
            raise ModelError("control: a singular arc has a state-dependent control")
        breaks = (0.0, *self.switching_times, self.T)
        return PiecewiseConstant(breaks, tuple(a.control for a in self.arcs))

    def trajectory(self, samples_per_arc: int = 64) -> Trajectory:
        """The optimal trajectory, sampled on every arc (in closed form for Jeffery arcs)."""
        return sample_trajectory(self.problem, self.arcs, samples_per_arc)


def sample_trajectory(
    problem: MinTimeProblem,
    arcs: Sequence[Arc],
    samples_per_arc: int = 64,
    propagator: Propagator | None = None,
) -> Trajectory:
    """The trajectory of ``problem.system`` under ``arcs`` from ``problem.initial``.

    Each arc is sampled at ``samples_per_arc`` times from its start (its end is
    the next arc's start; the final time is added).  The parameters of
    ``problem`` are used, so a policy can be applied to another swimmer by
    building a problem with other parameters.  ``propagator`` is the problem's
    propagator where the caller holds it (a solve's own), by default
    :func:`~kalman.mintime.propagators.arcs.propagator_for`.
    """
    if samples_per_arc < 2:
        raise ParameterError(f"samples_per_arc: must be >= 2, got {samples_per_arc!r}")
    prop = (
        propagator_for(problem.system, problem.parameters, problem.bounds)
        if propagator is None
        else propagator
    )
    U = np.array([a.control for a in arcs], dtype=float)
    S = np.array([a.kind == "singular" for a in arcs])
    tau = np.array([a.duration for a in arcs])
    P = arc_costates(prop, arcs)
    z = arc_starts(prop, problem.initial_state, U, S, tau, P)
    fractions = np.linspace(0.0, 1.0, samples_per_arc + 1)[:-1]
    local = tau[:, None] * fractions
    if P is None:
        states = prop.states(np.array(z[:-1]), U, S, local)
    else:
        states = prop.states(np.array(z[:-1]), U, S, local, costate=P)
    starts = np.concatenate([[0.0], np.cumsum(tau)[:-1]])
    times = (starts[:, None] + local).reshape(-1)
    states = states.reshape(-1, len(z[0]))
    require_finite(states)
    return Trajectory(
        t=np.append(times, float(np.sum(tau))),
        z=np.vstack([states, z[-1][None, :]]),
        names=problem.state_names,
        restarts=tuple(float(s) for s in starts[1:]),
    )


def require_finite(states: np.ndarray) -> None:
    """Raise :class:`KalmanError` where an integrated arc came back ``nan``."""
    if not np.all(np.isfinite(states)):
        raise KalmanError(
            "arcs: the trajectory could not be integrated (an integration failed, or a "
            "singular control left its admissible range)"
        )


def states_at(problem: MinTimeProblem, arcs: Sequence[Arc], times: np.ndarray) -> np.ndarray:
    """States of ``problem.system`` under ``arcs`` from ``problem.initial`` at ``times``.

    ``times`` lie in ``[0, T]``; each is propagated from the start of its arc
    (in closed form for Jeffery arcs, else integrated one time at a time).
    """
    times = np.asarray(times, dtype=float)
    prop = propagator_for(problem.system, problem.parameters, problem.bounds)
    U = np.array([a.control for a in arcs], dtype=float)
    S = np.array([a.kind == "singular" for a in arcs])
    tau = np.array([a.duration for a in arcs])
    ends = np.cumsum(tau)
    if np.any(times < 0) or np.any(times > ends[-1] * (1 + 1e-12)):
        raise ParameterError("times: must lie in [0, T]")
    starts = ends - tau
    P = arc_costates(prop, arcs)
    z = arc_starts(prop, problem.initial_state, U, S, tau, P)
    arc = np.minimum(np.searchsorted(ends, times, side="right"), len(arcs) - 1)
    local = np.clip(times - starts[arc], 0.0, tau[arc])
    z_start = np.array(z[:-1])[arc]
    if prop.closed_form:
        return prop.states(z_start, U[arc], S[arc], local[:, None])[:, 0, :]
    out = np.empty((times.size, len(z[0])))
    for k in range(times.size):
        if local[k] == 0.0:
            out[k] = z_start[k]
        else:
            extra = {} if P is None else {"costate": P[arc[k] : arc[k] + 1]}
            out[k] = prop.states(
                z_start[k : k + 1],
                U[arc[k] : arc[k] + 1],
                S[arc[k] : arc[k] + 1],
                local[k : k + 1, None],
                **extra,
            )[0, -1]
    require_finite(out)
    return out


def arc_starts(prop, z0: np.ndarray, U, S, tau, P) -> list[np.ndarray]:
    """The states at the arc boundaries, ``z(0)`` to ``z(T)`` (``P``: costate-form arcs' costates)."""
    z = [z0]
    for i in range(len(tau)):
        extra = {} if P is None else {"costate": P[i : i + 1]}
        z1, _, _ = prop.state_step(
            z[-1][None, :], U[i : i + 1], S[i : i + 1], tau[i : i + 1], **extra
        )
        z.append(z1[0])
    return z
