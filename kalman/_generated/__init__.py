"""Generated numeric code (see :mod:`kalman.codegen`); do not edit by hand."""
