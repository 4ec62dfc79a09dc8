"""The indirect method: arc sequences solved as Pontryagin boundary-value problems.

:mod:`~kalman.mintime.indirect.shooting` holds the residuals and exact Jacobians of
the boundary-value problem of one arc sequence, :mod:`~kalman.mintime.indirect.damped_steps`
the damped Gauss--Newton/Levenberg--Marquardt steps that solve it,
:mod:`~kalman.mintime.indirect.extremal` the record of a converged solution, and
:mod:`~kalman.mintime.indirect.saturation` and :mod:`~kalman.mintime.indirect.refinement`
the sequences derived from a solution (a bound's arc inserted where a singular
control leaves the bounds, arcs proposed where the switching function has the
wrong sign, unresolved arcs dropped).
"""
