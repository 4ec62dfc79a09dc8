"""Symbolic analysis: Faxén laws, linearisation, Kalman tests, Lie and Poisson brackets, Jeffery orbits."""
