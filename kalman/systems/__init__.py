"""Control systems: the one representation, canonical forms, the built-in models."""
