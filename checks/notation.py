"""How the paper's LaTeX notation maps to the library's symbols.

A bar denotes the reference trajectory; the library writes the reference
state with the plain state symbols, so ``\\bar{\\theta}`` is ``theta``.
"""

from __future__ import annotations

from functools import cache

import sympy as sp

from kalman.analysis.linearise import u_bar
from kalman.analysis.pontryagin import costate, p0
from kalman.latex.notation import Notation
from kalman.systems.faxen import E, e, r, theta, u, x, y
from kalman.systems.system import TIME

__all__ = [
    "NOTATION",
    "paper_notation",
    "SYMBOL_MEANINGS",
    "x_bar_0",
    "y_bar_0",
    "theta_bar_0",
    "x_0",
    "y_0",
    "theta_0",
    "PLAIN_STATES",
]

x_bar_0 = sp.Symbol("x_bar_0", real=True)
y_bar_0 = sp.Symbol("y_bar_0", real=True)
theta_bar_0 = sp.Symbol("theta_bar_0", real=True)
# the initial state z_0 = [x_0, y_0, theta_0] of a controlled trajectory (sec:controllability)
x_0 = sp.Symbol("x_0", real=True)
y_0 = sp.Symbol("y_0", real=True)
theta_0 = sp.Symbol("theta_0", real=True)
D = sp.Symbol("D", positive=True)

NOTATION = Notation(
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
        # the axis of the spheroid in the Faxén laws (app:derivation)
        r"\vec{x}": sp.Symbol("x_vec", real=True),
        r"\vec{x}_c": sp.Symbol("x_c", real=True),
        r"\vec{d}": sp.Symbol("d_vec", real=True),
        r"\xi": sp.Symbol("xi", real=True),
        r"p^0": p0,
        r"p_x": costate(x),
        r"p_y": costate(y),
        r"p_{\theta}": costate(theta),
        r"\Delta": sp.Symbol("Delta", real=True),
        # "a dot denotes a derivative with respect to time" (after eq:motion)
        r"\dot{x}": sp.Symbol("x_dot", real=True),
        r"\dot{y}": sp.Symbol("y_dot", real=True),
        r"\dot{\theta}": sp.Symbol("theta_dot", real=True),
        "x_0": x_0,
        "y_0": y_0,
        r"\theta_0": theta_0,
        "H_0": sp.Symbol("H_0", real=True),
        "H_1": sp.Symbol("H_1", real=True),
        r"\dot{H_1}": sp.Symbol("H_1_dot", real=True),
        r"\ddot{H_1}": sp.Symbol("H_1_ddot", real=True),
        # matrices of the linearisation (eq:motion-lin): products do not commute
        "A": sp.Symbol("A", commutative=False),
        "B": sp.Symbol("B", commutative=False),
        "B_1": sp.Symbol("B_1", commutative=False),
        "B_2": sp.Symbol("B_2", commutative=False),
        r"\dot{A}": sp.Symbol("A_dot", commutative=False),
        r"\dot{B}": sp.Symbol("B_dot", commutative=False),
        r"\ddot{B}": sp.Symbol("B_ddot", commutative=False),
        r"\dot{B_1}": sp.Symbol("B_1_dot", commutative=False),
        r"u_{\text{min}}": sp.Symbol("u_min", real=True),
        r"u_{\text{max}}": sp.Symbol("u_max", real=True),
        # eq:sde: the orientation process and the Wiener process
        r"\theta_t": theta,
        "W_t": sp.Symbol("W_t", real=True),
        # the numerical experiments (Section 4, Appendices C and E)
        r"\vec{z}": sp.Symbol("z", commutative=False),
        # the reference trajectory [x_bar, y_bar, theta_bar]^T of sec:controllability
        r"\bar{\vec{z}}": sp.Symbol("z_bar", commutative=False),
        r"\theta_{\mathrm{f}}": sp.Symbol("theta_f", real=True),
        r"t^{\star}": sp.Symbol("t_star", positive=True),
        **{
            f"{name}_{k}": sp.Symbol(f"{name.lstrip(chr(92))}_{k}", real=True)
            for name in ("u", r"\omega", r"\phi")
            for k in (1, 2)
        },
    }
)

#: the reading notation with the plain state tokens first, so a derived formula of the model
#: (the Hamiltonian, the Faxén velocities) prints ``\theta``, ``x``, ``y`` rather than the
#: barred reference tokens that print the determinants of Section 3
PLAIN_STATES = Notation({r"\theta": theta, "x": x, "y": y, **NOTATION.symbols})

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


@cache
def paper_notation() -> Notation:
    r"""The notation of the paper, over the symbols of :func:`kalman.swimmer_in_shear`.

    Returns
    -------
    Notation
        States ``x, y, \theta``, control ``u``, shape parameter ``E``, time
        ``t``, aspect ratio ``r``, eccentricity ``e`` and ``\xi`` (those of
        :mod:`kalman.systems.faxen`); the reference quantities of Section 3
        (``\bar{u}``, ``\bar{x}``, ``\bar{x}_0``...: ``u_bar``, ``x_bar``,
        ``x_bar_0``...); ``x_0, y_0, \theta_0``; the rates ``\dot{x}``...
        (``x_dot``...); the adjoint ``p^0, p_x, p_y, p_{\theta}`` (``p_0``,
        ``p_x``, ``p_y``, ``p_theta``) and ``H, H_0, H_1`` of eq.
        ``eq:hamiltonian``; ``\Delta``, the final time ``T`` and the
        diffusion coefficient ``D`` of eq. ``eq:sde``.
    """
    from kalman.systems import faxen
    from kalman.systems.models import swimmer_in_shear

    system = swimmer_in_shear()
    x, y, theta = system.states
    (u,) = system.controls
    (E,) = system.parameters
    real = lambda name: sp.Symbol(name, real=True)
    table: dict[str, sp.Symbol] = {
        "x": x, "y": y, r"\theta": theta, "u": u, "E": E, "t": system.time,
        "r": faxen.r, "e": faxen.e, r"\xi": faxen.xi,
        r"\bar{u}": real("u_bar"), r"\bar{x}": real("x_bar"), r"\bar{y}": real("y_bar"),
        r"\bar{\theta}": real("theta_bar"), r"\bar{x}_0": real("x_bar_0"),
        r"\bar{y}_0": real("y_bar_0"), r"\bar{\theta}_0": real("theta_bar_0"),
        "x_0": real("x_0"), "y_0": real("y_0"), r"\theta_0": real("theta_0"),
        r"\dot{x}": real("x_dot"), r"\dot{y}": real("y_dot"), r"\dot{\theta}": real("theta_dot"),
        "p^0": real("p_0"), "p_x": real("p_x"), "p_y": real("p_y"),
        r"p_{\theta}": real("p_theta"), "H": real("H"), "H_0": real("H_0"), "H_1": real("H_1"),
        r"\Delta": real("Delta"), "T": sp.Symbol("T", positive=True),
        "D": sp.Symbol("D", nonnegative=True),
    }  # fmt: skip
    return Notation(table, time="t")
