"""Numerics: generated code, simulation, noise, arcs, minimum time and its certificate."""
