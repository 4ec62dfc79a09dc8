"""Jeffery arcs: closed-form constant-control arcs of a swimmer turning in a shear-type field.

The fields with these arcs are recognised from their equations by
:func:`kalman.analysis.orientation.shear_arc_structure`; each is the normal form
:func:`normal_form`, ``dtheta/dt = u (E cos 2theta - 1)/2``, ``dy/dt = sin theta``,
``dx/dt = cos theta + u y``, under a substitution of its derived coefficients
(the swimmer in shear of Moreau et al. (2021) is the normal form itself).

On an arc of constant ``u != 0`` the orientation follows a Jeffery orbit.  The
substitution ``tan(theta) = k tan(phi)`` with ``k = sqrt((1 - E)/(1 + E))``
turns it into a uniform rotation of the *Jeffery phase* ``phi``,
``dphi/dt = -u sqrt(1 - E^2)/2`` (both solved for from the normal form's rate); then

* ``y(t) = y_0 - (asinh(a cos phi) - asinh(a cos phi_0))/(a Omega)`` with
  ``a = sqrt(2E/(1 - E))`` and ``Omega = dphi/dt``;
* ``int_0^t cos(theta) ds = (asin(b sin phi) - asin(b sin phi_0))/(b Omega)`` with
  ``b = sqrt(2E/(1 + E))``;
* ``int_0^t y ds`` needs ``int asinh(a cos phi) dphi``, for which SymPy finds no
  closed form (the numeric code, :mod:`kalman.mintime.propagators.jeffery_arcs`, uses
  Gauss--Legendre quadrature);
* ``x(t) = x_0 + int_0^t cos(theta) ds + u int_0^t y ds``.

The orientation is followed continuously through the lift
``theta = phi + atan((k - 1) sin phi cos phi/(cos^2 phi + k sin^2 phi))``,
whose denominator never vanishes, so ``theta`` and ``phi`` agree at every
multiple of ``pi/2`` and no branch of ``atan(k tan phi)`` has to be tracked.  A
full turn of ``theta`` is a full turn of ``phi``: the Jeffery period is
``2 pi/|Omega|``, for any orientation equation ``a + b cos 2theta + c sin 2theta``
``2 pi/sqrt(a^2 - b^2 - c^2)`` (:func:`jeffery_period`).  The sphere ``E = 0``
(``k = 1``, ``a = b = 0``) is the limit ``theta = theta_0 - u t/2``, handled by
its own closed form.

:func:`jeffery_solution` derives all of this with SymPy and
:func:`verify_jeffery_solution` proves by the CAS that it solves the normal form.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from functools import cache

import mpmath
import sympy as sp

from kalman.analysis.orientation import orientation_equation, shear_arc_structure
from kalman.systems.faxen import E, r, shape_parameter, u
from kalman.systems.system import TIME, ControlSystem

__all__ = [
    "EquationCheck",
    "JefferySolution",
    "SphereArc",
    "jeffery_period",
    "jeffery_solution",
    "normal_form",
    "verify_jeffery_solution",
]

t = TIME
x0, y0, theta0 = sp.symbols("x_0 y_0 theta_0", real=True)
#: the Jeffery phase
phi = sp.Symbol("phi", real=True)
#: ``k = sqrt((1 - E)/(1 + E))``, positive
k = sp.Symbol("k", positive=True)
_s = sp.Symbol("s", real=True)
_c = sp.Symbol("c", real=True)


# ---------------------------------------------------------------------------
# symbolic solution
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SphereArc:
    """The arc of a sphere (``E = 0``): ``theta`` turns uniformly at ``-u/2``.

    Attributes
    ----------
    theta, y, x : sympy expressions
        Functions of ``t`` and the initial state ``(x_0, y_0, theta_0)``.
    """

    theta: sp.Expr
    y: sp.Expr
    x: sp.Expr


@dataclass(frozen=True)
class JefferySolution:
    """Closed-form constant-control arc (``u != 0``) of a field of the normal form.

    Expressions are in the model's symbols (for :func:`normal_form`: ``E``, ``u``, ``t``), the initial
    state ``x_0, y_0, theta_0`` and, for the ``*_of_phase`` fields, the Jeffery
    phase ``phi``; the time-dependent fields are those functions of
    ``phi(t) = phi_0 + Omega t``.

    Attributes
    ----------
    ratio : sympy expression
        ``k = sqrt((1 - E)/(1 + E))`` of ``tan(theta) = k tan(phi)``.
    phase_rate : sympy expression
        ``Omega = dphi/dt = -u sqrt(1 - E^2)/2``.
    asinh_scale, asin_scale : sympy expressions
        ``a = sqrt(2E/(1 - E))`` and ``b = sqrt(2E/(1 + E))``.
    theta_of_phase : sympy expression
        ``theta(phi)``, the continuous lift of ``tan(theta) = k tan(phi)``.
    y_of_phase : sympy expression
        ``Y(phi) = -asinh(a cos phi)/(a Omega)``: ``y(t) = y_0 + Y(phi(t)) - Y(phi_0)``.
    cos_of_phase : sympy expression
        ``C(phi) = asin(b sin phi)/(b Omega)``: ``int_0^t cos(theta) = C(phi(t)) - C(phi_0)``.
    initial_phase : sympy expression
        ``phi_0`` as a continuous function of ``theta_0`` (the inverse lift).
    phase : sympy expression
        ``phi(t) = phi_0 + Omega t``.
    theta, y, cos_integral, y_integral, x : sympy expressions
        ``theta(t)``, ``y(t)``, ``int_0^t cos(theta(s)) ds``, ``int_0^t y(s) ds``
        (an unevaluated ``Integral`` when SymPy finds no antiderivative) and
        ``x(t) = x_0 + int_0^t cos(theta) + u int_0^t y``.
    y_integral_closed_form : bool
        Whether SymPy found an antiderivative of ``asinh(a cos phi)`` (it does not:
        the numeric code uses Gauss--Legendre quadrature).
    period : sympy expression
        The Jeffery period ``2 pi (r + 1/r)/|u|`` of a full turn, in the aspect ratio ``r``.
    sphere : SphereArc
        The limit ``E = 0``.
    """

    ratio: sp.Expr
    phase_rate: sp.Expr
    asinh_scale: sp.Expr
    asin_scale: sp.Expr
    theta_of_phase: sp.Expr
    y_of_phase: sp.Expr
    cos_of_phase: sp.Expr
    initial_phase: sp.Expr
    phase: sp.Expr
    theta: sp.Expr
    y: sp.Expr
    cos_integral: sp.Expr
    y_integral: sp.Expr
    x: sp.Expr
    y_integral_closed_form: bool
    period: sp.Expr
    sphere: SphereArc

    def _repr_latex_(self) -> str:
        rows = [
            ("k", self.ratio),
            (r"\Omega = \dot\phi", self.phase_rate),
            ("a", self.asinh_scale),
            ("b", self.asin_scale),
            (r"\theta(\phi)", self.theta_of_phase),
            (r"\phi_0", self.initial_phase),
            (r"y(t) - y_0", self.y_of_phase - self.y_of_phase.subs(phi, phi0)),
            (
                r"\int_0^t \cos\theta\,\mathrm{d}s",
                self.cos_of_phase - self.cos_of_phase.subs(phi, phi0),
            ),
            (r"x(t) - x_0", self.x - x0),
            (r"T_{\mathrm{Jeffery}}", self.period),
        ]
        body = r" \\ ".join(f"{name} &= {sp.latex(expr)}" for name, expr in rows)
        note = r"\quad \phi = \phi_0 + \Omega t"
        return rf"$\begin{{aligned}} {body} \end{{aligned}}{note}$"


def _lift(angle: sp.Expr, ratio: sp.Expr) -> sp.Expr:
    """``angle + atan((ratio - 1) sin cos/(cos^2 + ratio sin^2))``: continuous ``atan(ratio tan)``."""
    s, c = sp.sin(angle), sp.cos(angle)
    return angle + sp.atan((ratio - 1) * s * c / (c**2 + ratio * s**2))


@cache
def normal_form() -> ControlSystem:
    """The normal form of the closed-form arcs, ``dtheta/dt = u (E cos 2theta - 1)/2``.

    ``dx/dt = cos theta + u y``, ``dy/dt = sin theta``: the field
    :func:`kalman.analysis.orientation.shear_arc_structure` recognises, with
    turning ``w = u``, shear ``s = u`` and shape ``epsilon = E``.  A model of
    that structure is this normal form under ``u -> w(u)``, ``E -> epsilon``
    and ``u y -> s(u) y``.
    """
    angle = sp.Symbol("theta", real=True)
    X, Y = sp.symbols("x y", real=True)
    field = [sp.cos(angle) + u * Y, sp.sin(angle), u * (E * sp.cos(2 * angle) - 1) / 2]
    return ControlSystem(
        "jeffery_normal_form", (X, Y, angle), (u,), (E,), sp.ImmutableMatrix(field)
    )


def _phase_substitution() -> tuple[sp.Expr, sp.Expr]:
    """Solve for ``k > 0`` and ``Omega`` making ``tan(theta) = k tan(phi)`` uniform in ``phi``.

    With ``X = tan(theta)``, ``dtheta/dphi = (k + X^2/k)/(1 + X^2)``,
    ``cos 2theta = (1 - X^2)/(1 + X^2)`` and ``sin 2theta = 2X/(1 + X^2)``;
    equating ``Omega dtheta/dphi`` with the normal form's rate ``a + b cos 2theta
    + c sin 2theta`` (:func:`kalman.analysis.orientation.orientation_equation`)
    for every ``X`` gives polynomial equations.
    """
    eq = orientation_equation(normal_form())
    X, kappa, Om = sp.Symbol("X", real=True), sp.Symbol("kappa", positive=True), sp.Symbol("Om")
    tan_phi = X / kappa
    dtheta_dphi = sp.cancel(kappa * (1 + tan_phi**2) / (1 + kappa**2 * tan_phi**2))
    rate = eq.a + eq.b * (1 - X**2) / (1 + X**2) + eq.c * 2 * X / (1 + X**2)
    numer = sp.numer(sp.cancel(Om * dtheta_dphi - rate))
    equations = sp.Poly(numer, X).coeffs()
    (solution,) = sp.solve(equations, [kappa, Om], dict=True)
    ratio = sp.sqrt((1 - E) / (1 + E))
    if not _vanishes(solution[kappa] - ratio):
        raise ArithmeticError("jeffery: unexpected form of k")  # pragma: no cover
    return ratio, sp.factor(solution[Om])


#: the initial phase as a symbol, in ``_repr_latex_``
phi0 = sp.Symbol("phi_0", real=True)


def jeffery_solution(system: ControlSystem | None = None) -> JefferySolution:
    """The constant-control arc of ``system`` in closed form, derived from its field.

    The normal form (:func:`normal_form`) is solved once with SymPy; for a
    ``system`` of the structure :func:`kalman.analysis.orientation.shear_arc_structure`
    recognises, its derived turning ``w(u)``, shape ``epsilon`` and shear
    ``s(u)`` are substituted (for the swimmer in shear of Moreau et al. (2021) these
    are ``u``, ``E`` and ``u``).  The period is written in the aspect ratio
    ``r`` when the system has the spheroid's shape parameter ``E``.

    Parameters
    ----------
    system : ControlSystem, optional
        Default: the normal form itself.

    Raises
    ------
    ModelError
        When ``system`` does not have that structure (the reason in one line).
    """
    base = _normal_solution()
    if system is None:
        return base
    structure = shear_arc_structure(system)
    into = {E: structure.shape, u: structure.turning}
    sub = lambda expr: expr.xreplace(into)
    fields = {
        name: sub(getattr(base, name))
        for name in (
            "ratio", "phase_rate", "asinh_scale", "asin_scale", "theta_of_phase", "y_of_phase",
            "cos_of_phase", "initial_phase", "phase", "theta", "y", "cos_integral", "y_integral",
        )
    }  # fmt: skip
    fields["x"] = x0 + fields["cos_integral"] + structure.shear * fields["y_integral"]
    sphere = base.sphere
    w_, s_ = structure.turning, structure.shear
    sphere_x = sp.expand(
        x0 + s_ * y0 * t - 2 * s_ * t * sp.cos(theta0) / w_
        - (2 + 4 * s_ / w_) * (sp.sin(sphere.theta.xreplace(into)) - sp.sin(theta0)) / w_
    )  # fmt: skip
    aspect = {E: shape_parameter(r)} if E in system.parameters else {}
    return JefferySolution(
        **fields,
        y_integral_closed_form=base.y_integral_closed_form,
        period=structure.equation.period_in(aspect),
        sphere=SphereArc(sub(sphere.theta), sub(sphere.y), sphere_x),
    )


@cache
def _normal_solution() -> JefferySolution:
    """Derive the constant-control arc of the normal form (:func:`normal_form`) with SymPy.

    ``k`` and ``Omega`` solve the linear conditions of :func:`_phase_substitution`;
    ``y`` and ``int cos(theta)`` are SymPy antiderivatives after the substitutions
    ``c = cos(phi)`` and ``s = sin(phi)``; ``int asinh(a cos(phi)) dphi`` is
    attempted and, SymPy finding none, left as an ``Integral``.

    Returns
    -------
    JefferySolution
        Proved to solve the normal form by :func:`verify_jeffery_solution`.
    """
    ratio, rate = _phase_substitution()
    a = sp.sqrt(2 * E / (1 - E))
    b = sp.sqrt(2 * E / (1 + E))
    A, B = sp.Symbol("A", positive=True), sp.Symbol("B", positive=True)
    # sin(theta) = k sin(phi)/sqrt(k^2 + (1 - k^2) cos^2 phi) = sin(phi)/sqrt(1 + a^2 cos^2 phi):
    # dy = sin(phi) dphi/(Omega sqrt(1 + a^2 c^2)) = -dc/(Omega sqrt(1 + a^2 c^2)), c = cos(phi)
    y_of_phase = (-sp.integrate(1 / sp.sqrt(1 + A**2 * _c**2), _c) / rate).subs(
        {_c: sp.cos(phi), A: a}
    )
    # cos(theta) = cos(phi)/sqrt(1 - b^2 sin^2 phi): dC = ds/(Omega sqrt(1 - b^2 s^2)), s = sin(phi)
    cos_of_phase = (sp.integrate(1 / sp.sqrt(1 - B**2 * _s**2), _s) / rate).subs(
        {_s: sp.sin(phi), B: b}
    )
    theta_of_phase = _lift(phi, ratio)
    initial_phase = _lift(theta0, 1 / ratio)
    phase = initial_phase + rate * t
    at = lambda expr, angle: expr.subs(phi, angle)
    attempt = sp.integrate(sp.asinh(A * sp.cos(phi)), phi)
    closed = not attempt.has(sp.Integral)
    offset = y0 - at(y_of_phase, initial_phase)
    if closed:  # pragma: no cover - SymPy 1.14 finds no antiderivative
        G = attempt.subs(A, a)
        varying = -(at(G, phase) - at(G, initial_phase)) / (a * rate**2)
    else:
        varying = sp.Integral(at(y_of_phase, phase).subs(t, _s), (_s, 0, t))
    y_integral = offset * t + varying
    cos_integral = at(cos_of_phase, phase) - at(cos_of_phase, initial_phase)
    return JefferySolution(
        ratio=ratio,
        phase_rate=rate,
        asinh_scale=a,
        asin_scale=b,
        theta_of_phase=theta_of_phase,
        y_of_phase=y_of_phase,
        cos_of_phase=cos_of_phase,
        initial_phase=initial_phase,
        phase=phase,
        theta=at(theta_of_phase, phase),
        y=offset + at(y_of_phase, phase),
        cos_integral=cos_integral,
        y_integral=y_integral,
        x=x0 + cos_integral + u * y_integral,
        y_integral_closed_form=closed,
        period=jeffery_period(normal_form(), {E: shape_parameter(r)}),
        sphere=_sphere_arc(),
    )


def _sphere_arc() -> SphereArc:
    """Integrate the normal form at ``E = 0`` directly (elementary); ``u != 0``."""
    w = sp.Symbol("w", real=True, nonzero=True)
    theta_t = theta0 - w * t / 2
    y_t = y0 + sp.integrate(sp.sin(theta_t.subs(t, _s)), (_s, 0, t))
    x_t = x0 + sp.integrate(sp.cos(theta_t.subs(t, _s)) + w * y_t.subs(t, _s), (_s, 0, t))
    back = {w: u}
    return SphereArc(theta_t.subs(back), sp.expand(y_t).subs(back), sp.expand(x_t).subs(back))


def jeffery_period(system: ControlSystem, substitutions: dict | None = None) -> sp.Expr:
    """The period ``2 pi/sqrt(a^2 - b^2 - c^2)`` of a full turn, from ``system``'s own field.

    The orientation equation ``dtheta/dt = a + b cos 2theta + c sin 2theta`` is
    derived by :func:`kalman.analysis.orientation.orientation_equation`; a full
    turn of ``theta`` is a full turn of the Jeffery phase.  For the spheroid in
    shear, with ``substitutions = {E: (r^2 - 1)/(r^2 + 1)}``, this is
    ``2 pi (r + 1/r)/|u|``.  Valid where the discriminant is positive.

    Parameters
    ----------
    system : ControlSystem
    substitutions : dict, optional
        Applied to the discriminant before simplification (e.g. a shape parameter
        in the aspect ratio).

    Raises
    ------
    ModelError
        When the orientation equation is not of Jeffery's form.
    """
    return orientation_equation(system).period_in(substitutions)


# ---------------------------------------------------------------------------
# proof that the solution satisfies the normal form
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EquationCheck:
    """The CAS verdict on one residual.

    Attributes
    ----------
    name : str
        Which equation (``"theta"``, ``"y"``, ``"x"``, ``"initial state"``, ...).
    verdict : str
        ``"proved"`` (the residual simplifies to 0), ``"refuted"`` (an mpmath
        witness point where it is not 0), or ``"undecided"``.
    witness : dict or None
        For ``refuted``: the point (rational values as strings) and the residual there.
    """

    name: str
    verdict: str
    witness: dict[str, str] | None = None

    @property
    def proved(self) -> bool:
        """Whether the residual was proved to vanish identically."""
        return self.verdict == "proved"


def _in_k(expr: sp.Expr) -> sp.Expr:
    """Write ``E = (1 - k^2)/(1 + k^2)`` (``0 < k <= 1`` covers ``0 <= E < 1``).

    Every radicand is put over a common denominator and factored, so that the
    positive factors (``k``, ``k^2 + 1``) leave the radicals.
    """
    out = expr.subs(E, (1 - k**2) / (1 + k**2))
    return out.replace(
        lambda e: e.is_Pow and e.exp.is_Rational and e.exp.q == 2,
        lambda e: sp.factor(sp.together(e.base)) ** e.exp,
    )


def _vanishes(expr: sp.Expr) -> bool:
    """Exact zero test: multiple-angle expansion, then ``simplify``."""
    candidate = sp.expand_trig(expr)
    if sp.cancel(sp.together(candidate)) == 0:
        return True
    return sp.simplify(candidate) == 0


def _witness(expr: sp.Expr, seed: int = 20210601, tries: int = 4) -> dict[str, str] | None:
    """A rational point (``0 < k < 1``) where ``expr`` is clearly non-zero (30 digits), else ``None``."""
    rng = random.Random(seed)
    symbols = sorted(expr.free_symbols, key=lambda s: s.name)
    value_of = sp.lambdify(symbols, expr, modules="mpmath")
    for _ in range(tries):
        point = {}
        for s in symbols:
            if s in (k, E):
                point[s] = sp.Rational(rng.randint(5, 95), 100)
            else:
                point[s] = sp.Rational(rng.randint(-300, 300), 97)
        with mpmath.workdps(30):
            try:
                value = value_of(*(mpmath.mpf(v.p) / v.q for v in point.values()))
            except (ZeroDivisionError, ValueError):
                continue
            if abs(value) > mpmath.mpf(10) ** -20:
                out = {s.name: str(v) for s, v in point.items()}
                out["residual"] = mpmath.nstr(value, 20)
                return out
    return None


def _decide(name: str, residual: sp.Expr) -> EquationCheck:
    """A witness is looked for first (cheap); without one the CAS must prove the residual 0."""
    witness = _witness(residual)
    if witness is not None:
        return EquationCheck(name, "refuted", witness)
    return EquationCheck(name, "proved" if _vanishes(residual) else "undecided")


def _at_phase(expr: sp.Expr, solution: JefferySolution) -> sp.Expr:
    """Replace ``phi(t)`` by the phase symbol ``phi`` (``t = (phi - phi_0)/(dphi/dt)``).

    The rate is read off ``solution.phase`` itself, so the time-dependent fields
    are checked with the phase they were built from.
    """
    rate = sp.diff(solution.phase, t)
    start = solution.phase.subs(t, 0)
    return expr.subs(t, (phi - start) / rate)


def verify_jeffery_solution(solution: JefferySolution | None = None) -> tuple[EquationCheck, ...]:
    """Prove by the CAS that ``solution`` solves the normal form (:func:`normal_form`) for constant ``u``.

    The residuals are formed with the rows of the normal form's own field; a
    model reaches the normal form through
    :func:`kalman.analysis.orientation.shear_arc_structure`, which proves its
    field equal to the normal form under the substitution of its coefficients.

    With ``E = (1 - k^2)/(1 + k^2)`` and ``d/dt = Omega d/dphi``, the residuals
    ``Omega theta'(phi) - u (E cos 2theta - 1)/2``, ``Omega Y'(phi) - sin(theta)``
    and ``Omega C'(phi) - cos(theta)`` are simplified to 0; ``dx/dt - cos(theta)
    - u y`` is formed from the time-dependent ``x(t)`` (the derivative of its
    ``Integral`` is its integrand) and written in the phase.  The initial state
    is checked at ``t = 0``, ``theta`` through ``tan(theta(0)) = tan(theta_0)``
    (the lift stays within ``pi/2`` of its argument, so the two agree).  The
    sphere arc is checked against the normal form at ``E = 0``, and as the limit
    ``E -> 0`` of ``y``.

    Parameters
    ----------
    solution : JefferySolution, optional
        Default: :func:`jeffery_solution`.  A perturbed solution is refuted
        with an mpmath witness.

    Returns
    -------
    tuple of EquationCheck
    """
    sol = jeffery_solution() if solution is None else solution
    system = normal_form()
    X, Y, angle = system.states
    f_x, f_y, f_theta = system.field
    rate_theta = f_theta  # the normal form's own rows
    th = sol.theta_of_phase
    Om = sol.phase_rate
    checks = [
        _decide("theta", _in_k(Om * sp.diff(th, phi) - rate_theta.subs(angle, th))),
        _decide("y", _in_k(Om * sp.diff(sol.y_of_phase, phi) - f_y.subs(angle, th))),
        _decide(
            "cos integral",
            _in_k(Om * sp.diff(sol.cos_of_phase, phi) - f_x.subs({angle: th, Y: 0})),
        ),
    ]
    residual_x = (sp.diff(sol.x, t) - f_x.subs({angle: sol.theta, Y: sol.y})).doit()
    checks.append(_decide("x", _in_k(_at_phase(residual_x, sol))))
    at_zero = [
        sp.tan(sol.theta.subs(t, 0)) - sp.tan(theta0),
        sol.y.subs(t, 0) - y0,
        (sol.x.subs(t, 0) - x0).doit(),
    ]
    checks.append(_decide("initial state", _in_k(sum(v**2 for v in at_zero))))
    sphere = sol.sphere
    rates = (
        sp.diff(sphere.theta, t) - rate_theta.subs({angle: sphere.theta, E: 0}),
        sp.diff(sphere.y, t) - f_y.subs(angle, sphere.theta),
        sp.diff(sphere.x, t) - f_x.subs({angle: sphere.theta, Y: sphere.y}),
        sphere.theta.subs(t, 0) - theta0,
        sphere.y.subs(t, 0) - y0,
        sphere.x.subs(t, 0) - x0,
    )
    checks.append(_decide("sphere", sum(v**2 for v in rates)))
    limit = sp.limit(sol.y, E, 0, "+") - sphere.y
    checks.append(_decide("sphere limit of y", limit))
    return tuple(checks)
