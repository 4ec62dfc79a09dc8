"""The library's systems and problems in other tools: CasADi, CasADi Opti, python-control.

Each module imports its tool lazily (an optional extra): ``to_casadi``,
``min_time_opti`` and ``to_state_space`` / ``to_control`` are reached from
:mod:`kalman` without importing the tool until they are called.
"""
