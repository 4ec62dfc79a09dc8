"""What one minimum-time solve carries from the problem to the certificate.

A :class:`SolveContext` is built once by
:func:`kalman.mintime.search.solve_min_time` and handed to every stage of
the solve: the search's passes, the indirect method
(:mod:`kalman.mintime.indirect`), the ranking and certificates of the extremals
(:mod:`kalman.mintime.certificates`), and the continuation and the other
angle readings, which solve nearby problems with the same system.  It holds the
problem, the resolved options, the propagator (closed-form or integrated,
chosen once by :func:`kalman.mintime.propagators.arcs.propagator_for` from the
structure of the equations) and the residuals of the boundary-value problem,
so no stage looks them up again.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kalman.mintime.indirect.shooting import Shooting, sequence_arcs
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.propagators.arcs import propagator_for
from kalman.mintime.propagators.propagation import Arc, Propagator
from kalman.mintime.solution import SearchOptions

__all__ = ["SolveContext"]


@dataclass(frozen=True)
class SolveContext:
    """The problem, options and propagator of one solve, built once.

    Attributes
    ----------
    problem : MinTimeProblem
    options : SearchOptions
        Resolved for ``problem`` (:meth:`SearchOptions.resolved`).
    propagator : Propagator
        Propagates every arc of the solve (closed-form or integrated).
    shooting : Shooting
        The residuals and exact Jacobians of the boundary-value problems.
    started : float
        ``time.perf_counter()`` when the solve began (for the reported wall time only).
    """

    problem: MinTimeProblem
    options: SearchOptions
    propagator: Propagator
    shooting: Shooting
    started: float

    @classmethod
    def of(
        cls,
        problem: MinTimeProblem,
        options: SearchOptions | None = None,
        started: float | None = None,
    ) -> SolveContext:
        """The context of a solve of ``problem`` with ``options`` (the defaults when ``None``)."""
        prop = propagator_for(problem.system, problem.parameters, problem.bounds)
        return cls(
            problem,
            (SearchOptions() if options is None else options).resolved(problem),
            prop,
            Shooting(problem, prop),
            time.perf_counter() if started is None else started,
        )

    def with_options(self, options: SearchOptions) -> SolveContext:
        """The same solve with other options (resolved for the problem)."""
        return dataclasses.replace(self, options=options.resolved(self.problem))

    def for_problem(
        self, problem: MinTimeProblem, options: SearchOptions | None = None
    ) -> SolveContext:
        """A solve of a nearby ``problem`` (moved initial state or target, another reading).

        The propagator is kept when the system, its parameter values and the bounds
        are the same, else chosen again.
        """
        same = (
            problem.system is self.problem.system
            and problem.parameters == self.problem.parameters
            and problem.bounds == self.problem.bounds
        )
        prop = (
            self.propagator
            if same
            else propagator_for(problem.system, problem.parameters, problem.bounds)
        )
        return SolveContext(
            problem,
            (self.options if options is None else options).resolved(problem),
            prop,
            Shooting(problem, prop),
            self.started,
        )

    @property
    def singular_value(self) -> float:
        """The singular control's constant value, ``nan`` where it depends on the state."""
        value = self.propagator.numerics.singular_value
        return math.nan if value is None else float(value)

    @property
    def singular_admissible(self) -> bool:
        """Whether a constant singular control lies within the bounds (true where it is not constant)."""
        value = self.propagator.numerics.singular_value
        return value is None or self.problem.u_min <= value <= self.problem.u_max

    @property
    def singular_arcs(self) -> bool:
        """Whether the search enumerates singular arcs: asked for, admissible and derived."""
        num = self.propagator.numerics
        return (
            self.options.singular_arcs
            and self.singular_admissible
            and (num.singular_feedback is not None or num.singular_costate_feedback is not None)
        )

    @property
    def global_step(self) -> bool:
        """Whether the global step runs: ``"on"``, or ``"auto"`` without closed-form arcs."""
        step = self.options.global_step
        return step == "on" or (step == "auto" and not self.propagator.closed_form)

    def arcs(
        self, kinds: Sequence[str], tau: np.ndarray, costates: Sequence | None = None
    ) -> tuple[Arc, ...]:
        """The arcs of the sequence ``kinds`` with durations ``tau`` (and arc-start costates)."""
        return sequence_arcs(self.problem, kinds, tau, self.singular_value, costates)

    def elapsed(self) -> float:
        """Seconds since the solve began (not deterministic; reported, never decided on)."""
        return time.perf_counter() - self.started
