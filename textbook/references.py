"""The independent references of the harmonic oscillator's minimum times (CasADi, N = 400).

Not run by the checks: it recomputes the values recorded in ``time_optimal.toml``
(``casadi_T``), by direct transcription with CasADi and IPOPT
(:func:`kalman.export.opti.transcribe`: RK4 multiple shooting, four
RK4 steps per interval, the control constant on ``N = 400`` equal intervals,
IPOPT ``tol = 1e-10``), keeping the smallest ``T`` among the converged solves
from the six cold starts of :func:`kalman.export.opti.cold_starts`.
Run it as ``python -m kalman.textbook.references`` (needs the ``casadi`` extra).
"""

from __future__ import annotations

#: the states of the claim ``oscillator-min-time``, in its order
POINTS = ((1, -1), (3, 1), (1, 1), (0, 2))
#: control intervals of the transcription
N = 400


def casadi_minimum_time(point, N: int = N) -> tuple[float, int]:
    """``(T, converged)``: the smallest ``T`` of the converged cold starts, and how many converged."""
    from kalman.export.opti import cold_starts, transcribe
    from kalman.mintime.problem import MinTimeProblem
    from kalman.textbook.systems import harmonic_oscillator

    system = harmonic_oscillator()
    names = [s.name for s in system.states]
    problem = MinTimeProblem(
        system, -1.0, 1.0, dict(zip(names, map(float, point))), dict.fromkeys(names, 0.0)
    )
    transcription = transcribe(problem, N)
    results = [transcription.solve(guess) for guess in cold_starts(problem, 6)]
    converged = [r.T for r in results if r.success]
    if not converged:
        raise RuntimeError(f"no cold start converged from {point}")
    return min(converged), len(converged)


def main() -> None:
    """Print one line per state: the state, ``T`` to 12 digits and the converged starts."""
    for point in POINTS:
        T, converged = casadi_minimum_time(point)
        print(f"{point}: T = {T:.12g} ({converged} of 6 cold starts converged)")


if __name__ == "__main__":  # pragma: no cover
    main()
