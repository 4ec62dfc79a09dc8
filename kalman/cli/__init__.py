"""The ``kalman`` command line: one module per command, :mod:`kalman.cli.main` dispatches."""
