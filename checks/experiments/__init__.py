"""The paper's numerical experiments: its set-ups, as data, run by the library's numerics.

Each module holds the settings the paper prints for one experiment (initial
states, policies, horizons, constants) and builds them with the general
functions of :mod:`kalman.numerics`; nothing here is needed by the library.
"""
