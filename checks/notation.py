"""How the paper's LaTeX notation maps to the library's symbols.

A bar denotes the reference trajectory; the library writes the reference
state with the plain state symbols, so ``\\bar{\\theta}`` is ``theta``.
"""

from __future__ import annotations

import sympy as sp

from kalman.faxen import E, e, r, theta, u, x, y
from kalman.latex import Notation
from kalman.linearise import u_bar
from kalman.pontryagin import costate, p0
from kalman.system import TIME

__all__ = ["PAPER", "SYMBOL_MEANINGS", "x_bar_0", "y_bar_0", "theta_bar_0"]

x_bar_0 = sp.Symbol("x_bar_0", real=True)
y_bar_0 = sp.Symbol("y_bar_0", real=True)
theta_bar_0 = sp.Symbol("theta_bar_0", real=True)
D = sp.Symbol("D", positive=True)

PAPER = Notation(
    symbols={
        r"\bar{x}_0": x_bar_0,
        r"\bar{y}_0": y_bar_0,
        r"\bar{\theta}_0": theta_bar_0,
        r"\bar{u}": u_bar,
        r"\bar{x}": x,
        r"\bar{y}": y,
        r"\bar{\theta}": theta,
        r"\theta": theta,
        "x": x,
        "y": y,
        "u": u,
        "t": TIME,
        "E": E,
        "e": e,
        "r": r,
        "D": D,
        r"p^0": p0,
        r"p_x": costate(x),
        r"p_y": costate(y),
        r"p_{\theta}": costate(theta),
        r"\Delta": sp.Symbol("Delta", real=True),
        "H_0": sp.Symbol("H_0", real=True),
        "H_1": sp.Symbol("H_1", real=True),
    }
)

SYMBOL_MEANINGS = {
    "x": "reference (or current) position x",
    "y": "reference (or current) position y",
    "theta": "reference (or current) orientation angle",
    "u": "shear rate (the control)",
    "u_bar": "constant reference control",
    "E": "shape parameter (r^2-1)/(r^2+1)",
    "e": "eccentricity sqrt(1-1/r^2)",
    "r": "aspect ratio",
    "t": "time",
    "x_bar_0": "initial reference position x",
    "y_bar_0": "initial reference position y",
    "theta_bar_0": "initial reference orientation",
    "p_x": "costate of x",
    "p_y": "costate of y",
    "p_theta": "costate of theta",
    "p_0": "cost multiplier p^0",
    "D": "rotational diffusion coefficient",
}
