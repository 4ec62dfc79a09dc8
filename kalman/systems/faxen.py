"""Faxén laws for a force- and torque-free prolate spheroid (Faxén 1922; as used by Moreau et al. 2021).

The spheroid has unit semi-major axis, eccentricity ``e = sqrt(1 - 1/r^2)``
and axis direction ``d = (cos(theta), sin(theta), 0)``; its centre is
``(x, y, 0)``.  For a background flow polynomial in space the two
line integrals over the focal segment ``xi in [-e, e]`` are evaluated exactly,
including the Laplacian terms, and the planar equations of motion are formed
by adding self-propulsion along ``d``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import sympy as sp

from kalman.errors import FlowError
from kalman.latex.printer import latex_display
from kalman.systems.system import TIME, ControlSystem

__all__ = [
    "Flow",
    "FaxenVelocities",
    "eccentricity_from_shape",
    "extensional_flow",
    "faxen_velocities",
    "poiseuille_flow",
    "rotational_flow",
    "shape_parameter",
    "shear_flow",
    "swimmer_system",
]

# Cartesian coordinates of the flow and of the swimmer's centre.
x, y, z = sp.symbols("x y z", real=True)
theta = sp.Symbol("theta", real=True)
xi = sp.Symbol("xi", real=True)
#: eccentricity of the spheroid
e = sp.Symbol("e", nonnegative=True)
#: shape parameter E = (r^2 - 1)/(r^2 + 1) of a spheroid of aspect ratio r (Bretherton 1962)
E = sp.Symbol("E", nonnegative=True)
#: aspect ratio r >= 1
r = sp.Symbol("r", positive=True)
#: the control: the flow amplitude (shear rate for the paper's flow)
u = sp.Symbol("u", real=True)

SPACE = (x, y, z)

#: Open intervals of the physical values of the shape symbols (``0 <= E, e < 1`` for a
#: spheroid of finite aspect ratio), used where values are sampled (mpmath witnesses).
PARAMETER_RANGES: dict[sp.Symbol, tuple[sp.Rational, sp.Rational]] = {
    E: (sp.Integer(0), sp.Integer(1)),
    e: (sp.Integer(0), sp.Integer(1)),
    r: (sp.Integer(1), sp.Integer(10)),
}

#: The physical values of the shape symbols: a spheroid of finite aspect ratio ``r >= 1``
#: has ``0 <= E, e < 1`` (``E = 1`` is the infinitely thin needle).
SHAPE_DOMAINS: dict[sp.Symbol, sp.Set] = {
    E: sp.Interval.Ropen(0, 1),
    e: sp.Interval.Ropen(0, 1),
    r: sp.Interval(1, sp.oo),
}

MEANINGS = {
    "x": "centre position along e_x",
    "y": "centre position along e_y",
    "theta": "angle of the major axis to e_x",
    "u": "flow amplitude (shear rate), the control",
    "E": "shape parameter (r^2-1)/(r^2+1)",
    "e": "eccentricity sqrt(1-1/r^2)",
    "r": "aspect ratio (major/minor axis)",
    "t": "dimensionless time",
}


def _same_named(symbols: Iterable[sp.Symbol], library: Iterable[sp.Symbol]) -> dict:
    """A user's ``x, y, z, t`` (e.g. from ``sp.symbols("x y")``, other assumptions) -> ours."""
    by_name = {s.name: s for s in library}
    return {
        s: by_name[s.name]
        for s in symbols
        if isinstance(s, sp.Symbol) and s.name in by_name and s != by_name[s.name]
    }


def shape_parameter(aspect_ratio: sp.Expr) -> sp.Expr:
    """Shape parameter ``E = (r^2 - 1)/(r^2 + 1)`` of a spheroid of aspect ratio ``r`` (Bretherton 1962)."""
    return (aspect_ratio**2 - 1) / (aspect_ratio**2 + 1)


def eccentricity_from_shape(aspect_ratio: sp.Expr) -> sp.Expr:
    """Eccentricity ``e = sqrt(1 - 1/r^2)`` of a prolate spheroid of aspect ratio ``r``."""
    return sp.sqrt(1 - 1 / aspect_ratio**2)


@dataclass(frozen=True)
class Flow:
    """A background flow ``u_inf(x, y, z, t)``, polynomial in space.

    Parameters
    ----------
    name : str
        Short name (``"shear"``...).
    velocity : sympy.ImmutableMatrix
        Three components in the module's symbols ``x, y, z`` (and ``t``).
    controls : tuple of sympy.Symbol
        Symbols of the velocity that are controls (default: ``u``).
    parameters : tuple of sympy.Symbol
        Other constant symbols of the velocity.
    meanings : Mapping[str, str]
        Meanings of the symbols the flow introduces.
    """

    name: str
    velocity: sp.ImmutableMatrix
    controls: tuple[sp.Symbol, ...] = (u,)
    parameters: tuple[sp.Symbol, ...] = ()
    meanings: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            v = sp.ImmutableMatrix(self.velocity)
        except (TypeError, ValueError, sp.SympifyError):
            raise FlowError("velocity: must be a list of three SymPy expressions") from None
        if v.shape == (1, 3):
            v = v.T
        if v.shape != (3, 1):
            raise FlowError(
                f"velocity: needs three components (u_x, u_y, u_z), got shape {v.shape}"
            )
        if v == sp.zeros(3, 1):
            raise FlowError("velocity: the flow is empty (identically zero)")
        v = v.xreplace(_same_named(v.free_symbols, (*SPACE, TIME)))
        allowed = {*SPACE, TIME, *self.controls, *self.parameters}
        unknown = sorted(str(s) for s in v.free_symbols - allowed)
        if unknown:
            raise FlowError(
                f"velocity: undeclared symbols {unknown}; declare them as controls or parameters"
            )
        for i, comp in enumerate(v):
            if not sp.sympify(comp).is_polynomial(*SPACE):
                raise FlowError(
                    f"velocity: component {'xyz'[i]} is not polynomial in x, y, z: {comp}"
                )
        if v[2] != 0 or any(sp.diff(c, z) != 0 for c in v):
            raise FlowError(
                "velocity: the flow is not planar (needs u_z = 0 and no dependence on z)"
            )
        object.__setattr__(self, "velocity", v)
        object.__setattr__(self, "meanings", dict(self.meanings))

    def _repr_latex_(self) -> str:
        """The velocity ``u_inf`` as LaTeX (Jupyter)."""
        return latex_display(self.velocity)


def shear_flow() -> Flow:
    """The shear flow ``u(t) y e_x`` with the shear rate ``u(t)`` as control (Moreau et al. 2021)."""
    return Flow("shear", sp.ImmutableMatrix([u * y, 0, 0]))


def poiseuille_flow() -> Flow:
    """Plane Poiseuille flow ``u(t) (1 - y^2) e_x`` between walls at ``y = +-1``."""
    return Flow("poiseuille", sp.ImmutableMatrix([u * (1 - y**2), 0, 0]))


def extensional_flow() -> Flow:
    """Planar extension ``u(t) (x e_x - y e_y)``."""
    return Flow("extension", sp.ImmutableMatrix([u * x, -u * y, 0]))


def rotational_flow() -> Flow:
    """Solid-body rotation ``u(t) (-y e_x + x e_y)`` at angular speed ``u``."""
    return Flow("rotation", sp.ImmutableMatrix([-u * y, u * x, 0]))


def _laplacian(v: sp.MatrixBase) -> sp.Matrix:
    return v.applyfunc(lambda c: sum(sp.diff(c, s, 2) for s in SPACE))


def _curl(v: sp.MatrixBase) -> sp.Matrix:
    return sp.Matrix(
        [
            sp.diff(v[2], y) - sp.diff(v[1], z),
            sp.diff(v[0], z) - sp.diff(v[2], x),
            sp.diff(v[1], x) - sp.diff(v[0], y),
        ]
    )


def _along_axis(v: sp.MatrixBase, direction: sp.Matrix) -> sp.Matrix:
    """Evaluate a field at ``x_c + xi d`` on the focal segment."""
    point = {x: x + xi * direction[0], y: y + xi * direction[1], z: 0}
    return v.subs(point, simultaneous=True)


def _segment_integral(integrand: sp.MatrixBase) -> sp.Matrix:
    return integrand.applyfunc(
        lambda c: sp.integrate(sp.expand(c), (xi, -e, e)) if c != 0 else sp.S.Zero
    )


@dataclass(frozen=True)
class FaxenVelocities:
    """Translational and angular velocity of the spheroid from the Faxén laws.

    Attributes
    ----------
    U : sympy.ImmutableMatrix
        Linear velocity, three components, in ``x, y, theta, e`` and the flow's symbols.
    omega : sympy.ImmutableMatrix
        Angular velocity, three components.
    """

    U: sp.ImmutableMatrix
    omega: sp.ImmutableMatrix

    def _repr_latex_(self) -> str:
        """The matrix ``(U | omega)`` as LaTeX (Jupyter)."""
        return latex_display(sp.ImmutableMatrix.hstack(self.U, self.omega))


def faxen_velocities(flow: Flow) -> FaxenVelocities:
    r"""Evaluate both Faxén integrals over the spheroid exactly.

    .. math::
        U = \frac{1}{2e}\int_{-e}^{e}\Big[1 + (e^2-\xi^2)\frac{1-e^2}{4e^2}\nabla^2\Big]u^\infty d\xi,

        \omega = \frac{3}{8e^3}\int_{-e}^{e}(e^2-\xi^2)\nabla\wedge u^\infty d\xi
        + \frac{3}{4e(2-e^2)}\int_{-e}^{e}(e^2-\xi^2)\Big[1+(e^2-\xi^2)
        \frac{1-e^2}{8e^2}\nabla^2\Big] d\wedge(e^\infty d)\, d\xi.

    The result is a polynomial in ``e`` (the ``1/e`` prefactors cancel), so it
    holds at ``e = 0`` by continuity.
    """
    v = flow.velocity
    d = sp.Matrix([sp.cos(theta), sp.sin(theta), 0])
    weight = e**2 - xi**2
    lap_v = _laplacian(v)
    U = _segment_integral(
        _along_axis(v, d) + weight * (1 - e**2) / (4 * e**2) * _along_axis(lap_v, d)
    ) / (2 * e)
    grad = v.jacobian(sp.Matrix(SPACE))
    strain = (grad + grad.T) / 2
    stresslet = d.cross(strain * d)
    rotation = _segment_integral(weight * _along_axis(_curl(v), d)) * sp.Rational(3, 8) / e**3
    straining = (
        _segment_integral(
            weight * _along_axis(stresslet, d)
            + weight**2 * (1 - e**2) / (8 * e**2) * _along_axis(_laplacian(stresslet), d)
        )
        * sp.Rational(3, 4)
        / (e * (2 - e**2))
    )
    omega = rotation + straining
    tidy = lambda c: sp.factor_terms(sp.expand(sp.cancel(c)))  # noqa: E731
    return FaxenVelocities(
        sp.ImmutableMatrix(U.applyfunc(tidy)), sp.ImmutableMatrix(omega.applyfunc(tidy))
    )


def _to_shape(expr: sp.Expr, shape: Literal["E", "e", "r"]) -> sp.Expr:
    if shape == "e":
        return expr
    if shape == "E":
        replaced = expr.subs(e, sp.sqrt(2 * E / (1 + E)))
    else:
        replaced = expr.subs(e, eccentricity_from_shape(r))
    return sp.factor_terms(sp.expand(sp.cancel(sp.expand(replaced))))


def swimmer_system(
    flow: Flow,
    *,
    shape: Literal["E", "e", "r"] = "E",
    speed: sp.Expr = sp.S.One,
    extra_parameters: Iterable[sp.Symbol] = (),
) -> ControlSystem:
    """Planar equations of motion of a self-propelled spheroid in ``flow``.

    The Faxén velocities plus self-propulsion at ``speed`` along ``d``; for
    :func:`shear_flow` this is the swimmer in shear of Moreau et al. (2021).
    States are ``(x, y, theta)``.

    Parameters
    ----------
    flow : Flow
        A planar background flow, polynomial in space.
    shape : {"E", "e", "r"}
        Which shape parameter the result is written in.
    speed : sympy expression
        Propulsion speed (1 in the paper's units); its symbols become parameters.
    extra_parameters : iterable of sympy.Symbol
        Further parameters to declare (in this order, after the shape).
    """
    if shape not in ("E", "e", "r"):
        raise FlowError(f"shape: must be 'E', 'e' or 'r', got {shape!r}")
    vel = faxen_velocities(flow)
    if vel.omega[0] != 0 or vel.omega[1] != 0:
        raise FlowError("flow: the angular velocity leaves the plane; planar motion is not closed")
    speed = sp.sympify(speed)
    rates = [
        vel.U[0] + speed * sp.cos(theta),
        vel.U[1] + speed * sp.sin(theta),
        vel.omega[2],
    ]
    rates = [_to_shape(c, shape) for c in rates]
    shape_symbol = {"E": E, "e": e, "r": r}[shape]
    params = [shape_symbol, *flow.parameters, *extra_parameters]
    params += sorted(speed.free_symbols - set(params), key=lambda s: s.name)
    meanings = {**MEANINGS, **flow.meanings}
    used = {s.name for s in (x, y, theta, *flow.controls, *params)} | {"t"}
    return ControlSystem(
        name=f"spheroid_{flow.name}",
        states=(x, y, theta),
        controls=flow.controls,
        parameters=tuple(params),
        field=sp.ImmutableMatrix(rates),
        meanings={k: v for k, v in meanings.items() if k in used},
        ranges={shape_symbol.name: SHAPE_DOMAINS[shape_symbol]},
    )
