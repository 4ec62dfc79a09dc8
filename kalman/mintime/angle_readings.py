"""The same minimum-time problem with its angle targets read another way.

A terminal condition ``theta(T) = theta_f`` on an angle can be read
literally, modulo ``2 pi`` (the same heading) or, where the field is
unchanged by ``theta -> theta + pi``, modulo ``pi``
(:class:`kalman.mintime.problem.MinTimeProblem`, ``angles``).  The target
sets are nested: literal within modulo ``2 pi`` within modulo ``pi``, so the
minimal times can only decrease from one to the next.  A prescribed final
heading of the swimmer in shear (Moreau et al. 2021) is an example: modulo ``2
pi`` the headings ``0`` and ``pi`` are different targets, read as the axis of
the body they are one.

:func:`other_readings` lists each other reading of each angle target of a
solved problem.  A finer reading (a smaller target set) is settled without a
new search when the answer found already ends in it; otherwise, and for every
coarser reading, it is a :class:`PendingReading`: the problem in that reading,
which the search solves and :meth:`PendingReading.answered` reports.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import sympy as sp

from kalman.errors import KalmanError
from kalman.mintime.problem import ANGLE_READINGS, MinTimeProblem, shift_invariant
from kalman.mintime.solution import MinTimeSolution, OtherReading, spoken_reading

__all__ = ["PendingReading", "admissible_readings", "other_readings"]

#: a final angle within this of a target of the finer reading meets it
MEETS = 1e-9
#: relative difference in ``T`` below which two readings have the same minimal time
SAME_T = 1e-9


def _meets(angle: float, target: float, reading: str) -> bool:
    """Whether ``angle`` meets ``target`` read as ``reading``."""
    period = ANGLE_READINGS[reading]
    delta = angle - target
    if period is not None:
        delta = (delta + period / 2) % period - period / 2
    return abs(delta) <= MEETS * max(1.0, abs(target))


def admissible_readings(problem: MinTimeProblem, state: str) -> tuple[str, ...]:
    """The readings the model allows for the target on ``state`` (``pi`` only where proved)."""
    symbol = {s.name: s for s in problem.system.states}[state]
    field = sp.ImmutableMatrix(problem.system.field)
    allowed = ["literal", "2pi"]
    if shift_invariant(field, symbol, sp.pi):
        allowed.append("pi")
    return tuple(allowed)


@dataclass(frozen=True)
class PendingReading:
    """An other reading of an angle target that needs a search of its own.

    Attributes
    ----------
    state : str
        The angle.
    reading : {"literal", "2pi", "pi"}
    problem : MinTimeProblem
        The problem with ``state`` read as ``reading``.
    finer : bool
        Whether ``reading`` is finer (a smaller target set) than the chosen one.
    """

    state: str
    reading: str
    problem: MinTimeProblem
    finer: bool

    def answered(
        self, solution: MinTimeSolution, answer: MinTimeSolution | KalmanError
    ) -> OtherReading:
        """The reading answered by ``answer`` (or the error its search ended with)."""
        state, reading = self.state, self.reading
        if isinstance(answer, KalmanError):
            return OtherReading(
                state, reading, None, None, None, False,
                f"no answer: {type(answer).__name__}: {answer}",
            )  # fmt: skip
        final = float(solution.final_state[state])
        end = float(answer.final_state[state])
        if not self.finer and answer.T >= solution.T * (1 - SAME_T):
            note = (
                f"no faster control was found, T = {solution.T:.12g} as in the chosen "
                f"reading (the search in this reading reached T = {answer.T:.12g})"
            )
            return OtherReading(state, reading, solution.T, solution.kinds, final, True, note)
        relative = (answer.T - solution.T) / solution.T
        return OtherReading(
            state, reading, answer.T, answer.kinds, end, False,
            f"T = {answer.T:.12g} ({relative:+.3%} relative to the chosen reading), "
            f"{'-'.join(answer.kinds)}, ending at {state}(T) = {end:.12g}",
        )  # fmt: skip


def other_readings(
    problem: MinTimeProblem, solution: MinTimeSolution
) -> tuple[OtherReading | PendingReading, ...]:
    """Every other reading of every angle target of ``problem``: settled, or to be searched.

    Parameters
    ----------
    problem : MinTimeProblem
    solution : MinTimeSolution
        The answer in the readings of ``problem.angles``.

    Returns
    -------
    tuple of OtherReading or PendingReading
        One per state and other reading, in state order and from the finest
        reading to the coarsest: an :class:`OtherReading` where the answer found
        settles it (it already ends in the finer target), else a
        :class:`PendingReading` that the search answers
        (:meth:`PendingReading.answered`).
    """
    order = list(ANGLE_READINGS)
    given = problem.given_target
    out: list[OtherReading | PendingReading] = []
    for state, chosen in problem.angles.items():
        final = float(solution.final_state[state])
        for reading in admissible_readings(problem, state):
            if reading == chosen:
                continue
            finer = order.index(reading) < order.index(chosen)
            if finer and _meets(final, given[state], reading):
                out.append(
                    OtherReading(
                        state, reading, solution.T, solution.kinds, final, True,
                        f"the same answer, T = {solution.T:.12g}: it ends at {state}(T) = "
                        f"{final:.12g}, which meets {state} = {given[state]:.12g} "
                        f"{spoken_reading(reading)} as well",
                    )
                )  # fmt: skip
                continue
            angles = {**problem.angles, state: reading}
            periodic = tuple(n for n in problem.periodic if n != state)
            other = dataclasses.replace(problem, target=given, angles=angles, periodic=periodic)
            out.append(PendingReading(state, reading, other, finer))
    return tuple(out)
