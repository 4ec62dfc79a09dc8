"""Textbook problems of time-optimal control and nonlinear controllability, with known answers.

The second client of the library, beside the paper's claims (:mod:`kalman.checks`):
claims as data (``*.toml``), the checks that decide them, a notation and the
:class:`~kalman.claims.paper.Paper` it registers (:mod:`kalman.textbook.client`).
Each claim cites its source by author, title and year and states the known
answer; ``kalman check --paper-package textbook`` decides them.
"""
