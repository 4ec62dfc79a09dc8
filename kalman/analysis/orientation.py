"""The orientation equation of a planar swimmer, read off its own vector field.

A spheroid in any planar linear flow turns as ``dtheta/dt = a + b cos 2theta +
c sin 2theta`` (Jeffery), with ``a, b, c`` functions of the control.  Which
state is the orientation, whether its equation is autonomous at constant
control, and what ``a, b, c`` are, are decided here from the system's field
alone, never by comparing it with a built-in model:

* the orientation is a state ``theta`` in which the whole field is
  ``2 pi``-periodic and whose own rate depends on no other state;
* ``a, b, c`` are the values of the rate at ``theta = 0, pi/4, pi/2``
  combined; the identity ``g(theta) = a + b cos 2theta + c sin 2theta`` is then
  proved by the CAS (the residual's multiple-angle normal form is 0), so a
  rate of another form is rejected, not mis-fitted;
* with ``Delta = a^2 - b^2 - c^2``, the orientation rotates with period
  ``2 pi/sqrt(Delta)`` where ``Delta > 0``; where ``Delta <= 0`` it has fixed
  points ``tan(theta) = (-c +- sqrt(-Delta))/(a - b)`` instead;
* the orbit is ``theta = psi/2 + eta``, ``tan(eta) = k tan(phi)`` with the
  phase ``phi = phi_0 + Omega t`` turning uniformly: ``k^2 = (a + R)/(a - R)``
  and ``Omega = (a + R)/k``.  :func:`jeffery_orbit` proves this normal form
  by the CAS (written in ``k`` and ``R`` it is a rational identity).

:func:`shear_arc_structure` goes one step further, for the closed-form arcs of
:mod:`kalman.mintime.propagators.jeffery_arcs`: it recognises the fields whose constant-
control arcs have closed-form integrals, ``dtheta/dt = w(u) (epsilon cos 2theta
- 1)/2`` with ``epsilon`` free of the control, ``dq/dt = sin theta`` and ``dp/dt
= cos theta + s(u) q`` (affine in ``q``), and derives ``w``, ``epsilon`` and
``s`` from the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import sympy as sp

from kalman.errors import ModelError
from kalman.systems.canonical import is_zero
from kalman.systems.system import TIME, ControlSystem

__all__ = [
    "JefferyOrbit",
    "OrientationEquation",
    "ShearArcStructure",
    "jeffery_orbit",
    "orientation_equation",
    "shear_arc_structure",
]

#: the Jeffery phase and its initial value
phi, phi0 = sp.symbols("phi phi_0", real=True)
#: normal-form symbols: ``k > 0`` of ``tan(eta) = k tan(phi)`` and the amplitude ``R``
k, R = sp.Symbol("k", positive=True), sp.Symbol("R", real=True)


@dataclass(frozen=True)
class OrientationEquation:
    """``dtheta/dt = a + b cos 2theta + c sin 2theta`` at constant control, from the model.

    Attributes
    ----------
    angle : sympy.Symbol
        The orientation state ``theta``.
    rate : sympy expression
        The model's own ``dtheta/dt``, a function of ``theta``, the controls and parameters.
    a, b, c : sympy expressions
        The coefficients, functions of the controls and parameters (proved:
        ``rate - (a + b cos 2theta + c sin 2theta)`` is identically 0).
    """

    angle: sp.Symbol
    rate: sp.Expr
    a: sp.Expr
    b: sp.Expr
    c: sp.Expr

    def _repr_latex_(self) -> str:
        """``dtheta/dt = a + b cos 2theta + c sin 2theta`` with the derived coefficients."""
        q = self.angle
        rhs = self.a + self.b * sp.cos(2 * q) + self.c * sp.sin(2 * q)
        return rf"$\dot{{{sp.latex(q)}}} = {sp.latex(rhs)}$"

    @property
    def discriminant(self) -> sp.Expr:
        """``Delta = a^2 - b^2 - c^2``: rotation where ``> 0``, fixed points where ``<= 0``."""
        return sp.factor(sp.expand(self.a**2 - self.b**2 - self.c**2))

    @property
    def period(self) -> sp.Expr:
        """``2 pi/sqrt(Delta)``, the time of a full turn of ``theta`` (valid where ``Delta > 0``)."""
        return 2 * sp.pi / sp.sqrt(self.discriminant)

    @property
    def rotation_rate(self) -> sp.Expr:
        """Turns per unit time, ``sqrt(Delta)/(2 pi)`` (valid where ``Delta > 0``)."""
        return sp.sqrt(self.discriminant) / (2 * sp.pi)

    def period_in(self, substitutions: dict | None = None) -> sp.Expr:
        """:attr:`period` after ``substitutions`` (e.g. a shape parameter in the aspect ratio), simplified."""
        delta = self.discriminant.subs(substitutions or {})
        return sp.factor(sp.simplify(2 * sp.pi / sp.sqrt(sp.factor(sp.simplify(delta)))))

    @property
    def fixed_points(self) -> tuple[sp.Expr, ...]:
        """The fixed orientations mod ``pi`` (real where ``Delta <= 0``), through ``T = tan(theta)``.

        ``a + b cos 2theta + c sin 2theta = 0`` is ``(a - b) T^2 + 2 c T + (a + b) = 0``,
        so ``theta = atan((-c +- sqrt(-Delta))/(a - b))``; where ``a = b`` identically
        the roots are ``theta = pi/2`` and, if ``c`` does not vanish, ``atan(-a/c)``.
        """
        a, b, c = self.a, self.b, self.c
        if is_zero(a - b):
            return (sp.atan(sp.factor(-a / c)), sp.pi / 2) if not is_zero(c) else (sp.pi / 2,)
        root = sp.sqrt(sp.factor(-self.discriminant))
        return tuple(sp.atan(sp.factor((-c + sign * root) / (a - b))) for sign in (1, -1))


def _periodic_in(field: sp.ImmutableMatrix, angle: sp.Symbol) -> bool:
    """Whether the whole field is ``2 pi``-periodic in ``angle`` and depends on it."""
    if not any(angle in f.free_symbols for f in field):
        return False
    shifted = field.subs(angle, angle + 2 * sp.pi)
    return all(is_zero(d) for d in shifted - field)


def _coefficients(rate: sp.Expr, angle: sp.Symbol) -> tuple[sp.Expr, sp.Expr, sp.Expr] | None:
    """``(a, b, c)`` with ``rate = a + b cos 2angle + c sin 2angle`` (proved), else ``None``."""
    at = lambda value: sp.simplify(rate.subs(angle, value))
    g0, g1, g2 = at(0), at(sp.pi / 4), at(sp.pi / 2)
    a = sp.factor((g0 + g2) / 2)
    b = sp.factor((g0 - g2) / 2)
    c = sp.factor(g1 - (g0 + g2) / 2)
    residual = rate - (a + b * sp.cos(2 * angle) + c * sp.sin(2 * angle))
    return (a, b, c) if is_zero(residual) else None


def _candidates(states: tuple[sp.Symbol, ...], field: sp.ImmutableMatrix) -> list[sp.Symbol]:
    """States whose rate depends on no other state and in which the field is ``2 pi``-periodic."""
    out = []
    for state, rate in zip(states, field, strict=True):
        others = (rate.free_symbols & set(states)) - {state}
        if not others and _periodic_in(field, state):
            out.append(state)
    return out


def orientation_equation(
    system: ControlSystem, angle: sp.Symbol | None = None
) -> OrientationEquation:
    """The orientation equation of ``system`` in Jeffery's form, derived from its field.

    Parameters
    ----------
    system : ControlSystem
        Any system; the orientation is the first state in which the field is
        ``2 pi``-periodic and whose rate depends on no other state, unless ``angle`` names it.
    angle : sympy.Symbol, optional
        The orientation state.

    Returns
    -------
    OrientationEquation

    Raises
    ------
    ModelError
        With the reason in one line: no orientation state, a rate that depends
        on another state (not autonomous at constant control), or a rate not of
        the form ``a + b cos 2theta + c sin 2theta``.
    """
    if angle is not None and angle not in system.states:
        raise ModelError(f"angle: {angle} is not a state of {system.name}")
    return _orientation(tuple(system.states), sp.ImmutableMatrix(system.field), angle)


@cache
def _orientation(
    states: tuple[sp.Symbol, ...], field: sp.ImmutableMatrix, angle: sp.Symbol | None
) -> OrientationEquation:
    """:func:`orientation_equation` on hashable inputs (cached)."""
    if angle is None:
        periodic = [s for s in states if _periodic_in(field, s)]
        if not periodic:
            raise ModelError("system: no orientation state (the field is periodic in no state)")
        found = _candidates(states, field)
        if not found:
            rate = field[states.index(periodic[0])]
            others = sorted(s.name for s in rate.free_symbols & set(states) - {periodic[0]})
            raise ModelError(
                f"system: d{periodic[0]}/dt depends on {', '.join(others)}, so the orientation "
                "equation is not autonomous at constant control"
            )
        angle = found[0]
    rate = field[states.index(angle)]
    others = sorted(s.name for s in rate.free_symbols & set(states) - {angle})
    if others:
        raise ModelError(f"angle: d{angle}/dt depends on {', '.join(others)} (not autonomous)")
    found_abc = _coefficients(rate, angle)
    if found_abc is None:
        raise ModelError(
            f"angle: d{angle}/dt is not of the form a + b cos 2{angle} + c sin 2{angle}"
        )
    return OrientationEquation(angle, rate, *found_abc)


# ---------------------------------------------------------------------------
# the orbit, in the normal form eta' = a + R cos 2 eta
# ---------------------------------------------------------------------------


def _lift(angle: sp.Expr, ratio: sp.Expr) -> sp.Expr:
    """``angle + atan((ratio - 1) sin cos/(cos^2 + ratio sin^2))``: continuous ``atan(ratio tan)``."""
    s, c = sp.sin(angle), sp.cos(angle)
    return angle + sp.atan((ratio - 1) * s * c / (c**2 + ratio * s**2))


def _orbit_residual() -> sp.Expr:
    """``Omega deta/dphi - (a + R cos 2eta)`` for ``eta = lift(phi, k)``, in ``k`` and ``R``.

    With ``k^2 = (a + R)/(a - R)``: ``a = R (k^2 + 1)/(k^2 - 1)`` and
    ``Omega = (a + R)/k = 2 R k/(k^2 - 1)``.  ``cos 2eta`` is written through
    ``cos 2 atan(w) = (1 - w^2)/(1 + w^2)`` and ``sin 2 atan(w) = 2w/(1 + w^2)``,
    so the residual is rational in ``sin phi`` and ``cos phi``.
    """
    s, c = sp.sin(phi), sp.cos(phi)
    w = (k - 1) * s * c / (c**2 + k * s**2)
    a = R * (k**2 + 1) / (k**2 - 1)
    rate = 2 * R * k / (k**2 - 1)
    eta = _lift(phi, k)
    cos_2eta = sp.cos(2 * phi) * (1 - w**2) / (1 + w**2) - sp.sin(2 * phi) * 2 * w / (1 + w**2)
    return rate * sp.diff(eta, phi) - (a + R * cos_2eta)


@dataclass(frozen=True)
class JefferyOrbit:
    """The orbit ``theta(t)`` of an :class:`OrientationEquation` where ``Delta > 0``.

    Attributes
    ----------
    equation : OrientationEquation
    amplitude, shift : sympy expressions
        ``R`` and ``psi`` with ``b cos 2theta + c sin 2theta = R cos(2theta - psi)``
        (``R = b``, ``psi = 0`` when ``c`` vanishes identically).
    ratio : sympy expression
        ``k = sqrt((a + R)/(a - R))`` of ``tan(theta - psi/2) = k tan(phi)``.
    phase_rate : sympy expression
        ``Omega = (a + R)/k``, the uniform rate of the phase ``phi``.
    theta_of_phase : sympy expression
        ``theta(phi)``, continuous in ``phi``; ``theta(t) = theta(phi_0 + Omega t)``.
    theta : sympy expression
        ``theta(t)`` from ``phi_0``.
    period : sympy expression
        ``2 pi/|Omega| = 2 pi/sqrt(Delta)``.
    proof : str
        ``"proved"``: the normal form's residual is 0 (:func:`_orbit_residual`) and
        the model's rate equals ``a + R cos(2theta - psi)`` (for ``R = 0`` the
        residual of the model's own equation is 0); ``"undecided"`` otherwise.
    """

    equation: OrientationEquation
    amplitude: sp.Expr
    shift: sp.Expr
    ratio: sp.Expr
    phase_rate: sp.Expr
    theta_of_phase: sp.Expr
    theta: sp.Expr
    period: sp.Expr
    proof: str


@cache
def _normal_form_proved() -> bool:
    """Whether the CAS proves the normal-form orbit (the residual of :func:`_orbit_residual` is 0)."""
    return is_zero(sp.together(_orbit_residual()))


def jeffery_orbit(equation: OrientationEquation) -> JefferyOrbit:
    """The Jeffery orbit of ``equation``: ``theta(t)`` through the uniformly turning phase.

    Parameters
    ----------
    equation : OrientationEquation
        From :func:`orientation_equation`.

    Returns
    -------
    JefferyOrbit
        Valid where ``Delta = a^2 - b^2 - c^2 > 0``; its ``proof`` says what the CAS proved.

    Raises
    ------
    ModelError
        When ``Delta <= 0`` is proved for all values (only fixed points).
    """
    a, b, c, angle = equation.a, equation.b, equation.c, equation.angle
    if equation.discriminant.is_nonpositive:
        raise ModelError(
            f"equation: a^2 - b^2 - c^2 = {sp.sstr(equation.discriminant)} is never positive: "
            f"{angle} tends to a fixed point and has no orbit"
        )
    if is_zero(c):
        amplitude, shift = b, sp.S.Zero
    else:
        amplitude, shift = sp.sqrt(b**2 + c**2), sp.atan2(c, b)
    same = is_zero(equation.rate - a - amplitude * sp.expand_trig(sp.cos(2 * angle - shift)))
    ratio = sp.sqrt(sp.factor((a + amplitude) / (a - amplitude)))
    rate = sp.factor((a + amplitude) / ratio)
    theta_of_phase = shift / 2 + _lift(phi, ratio)
    if is_zero(amplitude):  # uniform rotation: k = 1, theta = phi, Omega = a; checked directly
        residual = rate * sp.diff(theta_of_phase, phi) - equation.rate.subs(angle, theta_of_phase)
        proved = is_zero(residual)
    else:  # the normal form in (k, R) covers R != 0
        proved = same and _normal_form_proved()
    proof = "proved" if proved else "undecided"
    return JefferyOrbit(
        equation=equation,
        amplitude=amplitude,
        shift=shift,
        ratio=ratio,
        phase_rate=rate,
        theta_of_phase=theta_of_phase,
        theta=theta_of_phase.subs(phi, phi0 + rate * TIME),
        period=equation.period,
        proof=proof,
    )


# ---------------------------------------------------------------------------
# fields with closed-form constant-control arcs
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class ShearArcStructure:
    """A field whose constant-control arcs have closed forms, with its derived coefficients.

    ``dtheta/dt = w(u) (epsilon cos 2theta - 1)/2``, ``dq/dt = sin theta``,
    ``dp/dt = cos theta + s(u) q`` (proved identical to the model's field).

    Attributes
    ----------
    states : tuple of sympy.Symbol
        ``(p, q, theta)``: the coordinate along the flow, across it, the orientation.
    turning, shape, shear : sympy expressions
        ``w(u) = -2a``, ``epsilon = -b/a`` (free of the control) and ``s(u)``.
    equation : OrientationEquation
    """

    states: tuple[sp.Symbol, sp.Symbol, sp.Symbol]
    turning: sp.Expr
    shape: sp.Expr
    shear: sp.Expr
    equation: OrientationEquation


def shear_arc_structure(system: ControlSystem) -> ShearArcStructure:
    """Recognise the closed-form arc structure in ``system``'s field (see the module docstring).

    Raises
    ------
    ModelError
        With the reason, when the field does not have that structure.
    """
    if system.dimension != 3 or len(system.controls) != 1:
        raise ModelError("system: closed-form arcs need three states and one control")
    return _structure(tuple(system.states), system.controls[0], sp.ImmutableMatrix(system.field))


@cache
def _structure(
    states: tuple[sp.Symbol, ...], control: sp.Symbol, field: sp.ImmutableMatrix
) -> ShearArcStructure:
    """:func:`shear_arc_structure` on hashable inputs (cached)."""
    eq = _orientation(states, field, None)
    if not is_zero(eq.c):
        raise ModelError(f"system: d{eq.angle}/dt has a sin 2{eq.angle} term")
    if is_zero(eq.a):
        raise ModelError(f"system: d{eq.angle}/dt has no mean rotation")
    shape = sp.factor(sp.cancel(-eq.b / eq.a))
    if control in shape.free_symbols or set(states) & shape.free_symbols:
        raise ModelError(
            f"system: the ratio of the coefficients of d{eq.angle}/dt varies with the control"
        )
    others = [s for s in states if s != eq.angle]
    rates = {s: field[states.index(s)] for s in others}
    across = [q for q in others if is_zero(rates[q] - sp.sin(eq.angle))]
    if not across:
        raise ModelError(f"system: no state moves as sin {eq.angle} (closed-form arcs need it)")
    q = across[0]
    (p,) = [s for s in others if s != q]
    shear = sp.factor(sp.diff(rates[p], q))
    if set(states) & shear.free_symbols or not is_zero(rates[p] - sp.cos(eq.angle) - shear * q):
        raise ModelError(f"system: d{p}/dt is not cos {eq.angle} + s(u) {q}")
    return ShearArcStructure((p, q, eq.angle), sp.factor(-2 * eq.a), shape, shear, eq)
