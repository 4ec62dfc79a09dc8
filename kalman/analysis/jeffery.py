"""Jeffery arcs: the swimmer of eq. (2) (``eq:motion``) under a constant shear ``u``.

On an arc of constant ``u != 0`` the orientation follows a Jeffery orbit.  The
substitution ``tan(theta) = k tan(phi)`` with ``k = sqrt((1 - E)/(1 + E))``
turns it into a uniform rotation of the *Jeffery phase* ``phi``,
``dphi/dt = -u sqrt(1 - E^2)/2``; then

* ``y(t) = y_0 - (asinh(a cos phi) - asinh(a cos phi_0))/(a Omega)`` with
  ``a = sqrt(2E/(1 - E))`` and ``Omega = dphi/dt``;
* ``int_0^t cos(theta) ds = (asin(b sin phi) - asin(b sin phi_0))/(b Omega)`` with
  ``b = sqrt(2E/(1 + E))``;
* ``int_0^t y ds`` needs ``int asinh(a cos phi) dphi``, for which SymPy finds no
  closed form.  Numerically it is evaluated by Gauss--Legendre quadrature of
  the analytic integrand: ``G(phi) = int_0^phi asinh(a cos s) ds`` is odd and
  ``G(phi + pi) = -G(phi)``, so every value reduces to one panel
  ``|phi| <= pi/2`` whose node count is chosen from the distance of the
  integrand's complex singularities to the real axis, for an error below
  ``1e-17`` (machine precision);
* ``x(t) = x_0 + int_0^t cos(theta) ds + u int_0^t y ds``.

The orientation is followed continuously through the lift
``theta = phi + atan((k - 1) sin phi cos phi/(cos^2 phi + k sin^2 phi))``,
whose denominator never vanishes, so ``theta`` and ``phi`` agree at every
multiple of ``pi/2`` and no branch of ``atan(k tan phi)`` has to be tracked.  A
full turn of ``theta`` is a full turn of ``phi``: the Jeffery period is
``2 pi/|Omega| = 2 pi (r + 1/r)/|u|``.  The sphere ``E = 0`` (``k = 1``,
``a = b = 0``) is the limit ``theta = theta_0 - u t/2``, handled by its own
closed form.

:func:`jeffery_solution` derives all of this with SymPy and
:func:`verify_jeffery_solution` proves by the CAS that it solves eq. (2);
:func:`jeffery_states` and :func:`jeffery_arc` are the vectorised NumPy
propagation used by :mod:`kalman.numerics.arcs`, with the transition matrix of the
variational equation in closed form.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from functools import cache

import mpmath
import numpy as np
import sympy as sp

from kalman.analysis.faxen import E, r, shape_parameter, u
from kalman.errors import ParameterError
from kalman.systems.system import TIME

__all__ = [
    "EquationCheck",
    "JefferyArc",
    "JefferySolution",
    "SphereArc",
    "jeffery_arc",
    "jeffery_period",
    "jeffery_solution",
    "jeffery_states",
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
    """Closed-form solution of eq. (2) (``eq:motion``) for constant ``u != 0``.

    Expressions are in the symbols of eq. (2) (``E``, ``u``, ``t``), the initial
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


def _phase_substitution() -> tuple[sp.Expr, sp.Expr]:
    """Solve for ``k > 0`` and ``Omega`` making ``tan(theta) = k tan(phi)`` uniform in ``phi``.

    With ``X = tan(theta)``, ``dtheta/dphi = (k + X^2/k)/(1 + X^2)`` and
    ``cos 2theta = (1 - X^2)/(1 + X^2)``; equating ``Omega dtheta/dphi`` with
    ``u (E cos 2theta - 1)/2`` for every ``X`` gives two equations.
    """
    X, kappa, Om = sp.Symbol("X", real=True), sp.Symbol("kappa", positive=True), sp.Symbol("Om")
    tan_phi = X / kappa
    dtheta_dphi = sp.cancel(kappa * (1 + tan_phi**2) / (1 + kappa**2 * tan_phi**2))
    rate = u * (E * (1 - X**2) / (1 + X**2) - 1) / 2
    numer = sp.numer(sp.cancel(Om * dtheta_dphi - rate))
    equations = sp.Poly(numer, X).coeffs()
    (solution,) = sp.solve(equations, [kappa, Om], dict=True)
    ratio = sp.sqrt((1 - E) / (1 + E))
    if not _vanishes(solution[kappa] - ratio):
        raise ArithmeticError("jeffery: unexpected form of k")  # pragma: no cover
    return ratio, sp.factor(solution[Om])


#: the initial phase as a symbol, in ``_repr_latex_``
phi0 = sp.Symbol("phi_0", real=True)


@cache
def jeffery_solution() -> JefferySolution:
    """Derive the constant-control arc of eq. (2) (``eq:motion``) with SymPy.

    ``k`` and ``Omega`` solve the linear conditions of :func:`_phase_substitution`;
    ``y`` and ``int cos(theta)`` are SymPy antiderivatives after the substitutions
    ``c = cos(phi)`` and ``s = sin(phi)``; ``int asinh(a cos(phi)) dphi`` is
    attempted and, SymPy finding none, left as an ``Integral``.

    Returns
    -------
    JefferySolution
        Proved to solve eq. (2) by :func:`verify_jeffery_solution`.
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
        period=jeffery_period(),
        sphere=_sphere_arc(),
    )


def _sphere_arc() -> SphereArc:
    """Integrate eq. (2) at ``E = 0`` directly (elementary); ``u != 0``."""
    w = sp.Symbol("w", real=True, nonzero=True)
    theta_t = theta0 - w * t / 2
    y_t = y0 + sp.integrate(sp.sin(theta_t.subs(t, _s)), (_s, 0, t))
    x_t = x0 + sp.integrate(sp.cos(theta_t.subs(t, _s)) + w * y_t.subs(t, _s), (_s, 0, t))
    back = {w: u}
    return SphereArc(theta_t.subs(back), sp.expand(y_t).subs(back), sp.expand(x_t).subs(back))


@cache
def jeffery_period() -> sp.Expr:
    """The Jeffery period ``2 pi (r + 1/r)/|u|`` of a full turn of ``theta``.

    A full turn of ``theta`` is a full turn of the phase ``phi`` (``theta - phi`` is
    bounded and ``pi``-periodic), so the period is ``2 pi/|Omega|``, written in
    the aspect ratio with ``E = (r^2 - 1)/(r^2 + 1)``.
    """
    _, rate = _phase_substitution()
    rate_r = sp.factor(sp.simplify(rate.subs(E, shape_parameter(r))))
    return sp.factor(sp.simplify(2 * sp.pi / sp.Abs(rate_r)))


# ---------------------------------------------------------------------------
# proof that the solution satisfies eq. (2)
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
    """Prove by the CAS that ``solution`` solves eq. (2) (``eq:motion``) for constant ``u``.

    With ``E = (1 - k^2)/(1 + k^2)`` and ``d/dt = Omega d/dphi``, the residuals
    ``Omega theta'(phi) - u (E cos 2theta - 1)/2``, ``Omega Y'(phi) - sin(theta)``
    and ``Omega C'(phi) - cos(theta)`` are simplified to 0; ``dx/dt - cos(theta)
    - u y`` is formed from the time-dependent ``x(t)`` (the derivative of its
    ``Integral`` is its integrand) and written in the phase.  The initial state
    is checked at ``t = 0``, ``theta`` through ``tan(theta(0)) = tan(theta_0)``
    (the lift stays within ``pi/2`` of its argument, so the two agree).  The
    sphere arc is checked against eq. (2) at ``E = 0``, and as the limit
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
    angle = sp.Dummy("angle")
    rate_theta = u * (E * sp.cos(2 * angle) - 1) / 2  # eq. (2), theta component
    th = sol.theta_of_phase
    Om = sol.phase_rate
    checks = [
        _decide("theta", _in_k(Om * sp.diff(th, phi) - rate_theta.subs(angle, th))),
        _decide("y", _in_k(Om * sp.diff(sol.y_of_phase, phi) - sp.sin(th))),
        _decide("cos integral", _in_k(Om * sp.diff(sol.cos_of_phase, phi) - sp.cos(th))),
    ]
    residual_x = (sp.diff(sol.x, t) - sp.cos(sol.theta) - u * sol.y).doit()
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
        sp.diff(sphere.y, t) - sp.sin(sphere.theta),
        sp.diff(sphere.x, t) - sp.cos(sphere.theta) - u * sphere.y,
        sphere.theta.subs(t, 0) - theta0,
        sphere.y.subs(t, 0) - y0,
        sphere.x.subs(t, 0) - x0,
    )
    checks.append(_decide("sphere", sum(v**2 for v in rates)))
    limit = sp.limit(sol.y, E, 0, "+") - sphere.y
    checks.append(_decide("sphere limit of y", limit))
    return tuple(checks)


# ---------------------------------------------------------------------------
# numeric propagation (NumPy, vectorised)
# ---------------------------------------------------------------------------

#: target error of the Gauss--Legendre panel for ``G(phi)`` (below float64 resolution)
QUADRATURE_ERROR = 1e-17


def _shape(E_value: float) -> float:
    value = float(E_value)
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        raise ParameterError(f"E: must satisfy 0 <= E < 1 (a prolate spheroid), got {E_value!r}")
    return value


@cache
def _gauss_legendre(a: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes in ``[0, 1]`` and weights for ``int_0^phi asinh(a cos s) ds``, ``|phi| <= pi/2``.

    The integrand is analytic except where ``1 + a^2 cos^2 s = 0``, nearest at
    ``s = pi/2 +- i asinh(1/a)``; for the panel ``[0, pi/2]`` mapped to
    ``[-1, 1]`` that point has Bernstein-ellipse parameter ``rho`` and the
    ``n``-point rule errs by about ``rho^(-2n)``.
    """
    d = math.asinh(1.0 / a) if a > 0 else math.inf
    if math.isinf(d):
        n = 8
    else:
        z = complex(1.0, d / (math.pi / 4))
        w = np.sqrt(z * z - 1)
        rho = max(abs(z + w), abs(z - w))
        n = int(math.ceil(-math.log(QUADRATURE_ERROR) / (2 * math.log(rho)))) + 2
        n = min(max(n, 8), 400)
    nodes, weights = np.polynomial.legendre.leggauss(n)
    return (nodes + 1) / 2, weights / 2


def _asinh_cos_integral(phase: np.ndarray, a: float) -> np.ndarray:
    """``G(phi) = int_0^phi asinh(a cos s) ds`` by one Gauss--Legendre panel after reduction.

    ``G`` is odd with ``G(phi + pi) = -G(phi)``, so ``G(phi_r + j pi) = (-1)^j G(phi_r)``
    with ``|phi_r| <= pi/2``.
    """
    j = np.round(phase / np.pi)
    reduced = phase - j * np.pi
    sign = np.where(np.mod(j, 2) == 0, 1.0, -1.0)
    nodes, weights = _gauss_legendre(a)
    values = np.arcsinh(a * np.cos(reduced[..., None] * nodes))
    return sign * reduced * (values @ weights)


def _phase_of(
    theta_value: np.ndarray,
    ratio: float,
    sin_cos: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The continuous inverse lift: ``tan(phi) = tan(theta)/k``, ``phi = theta`` at multiples of pi/2.

    ``sin_cos`` may pass ``(sin theta, cos theta)`` when already computed.
    """
    s, c = (np.sin(theta_value), np.cos(theta_value)) if sin_cos is None else sin_cos
    return theta_value + np.arctan((1 / ratio - 1) * s * c / (c * c + s * s / ratio))


def _theta_of(phase: np.ndarray, ratio: float) -> np.ndarray:
    """The continuous lift of ``tan(theta) = k tan(phi)``."""
    s, c = np.sin(phase), np.cos(phase)
    return phase + np.arctan((ratio - 1) * s * c / (c * c + ratio * s * s))


def jeffery_states(
    state0: np.ndarray, control: np.ndarray, times: np.ndarray, E_value: float
) -> np.ndarray:
    """States of eq. (2) (``eq:motion``) at ``times`` under a constant control, in closed form.

    Parameters
    ----------
    state0 : array_like, shape ``(..., 3)``
        ``(x, y, theta)`` at time 0.
    control : array_like, shape ``(...)``
        The constant ``u`` of each arc; ``u = 0`` gives the straight (singular) arc.
    times : array_like, shape ``(..., m)`` or broadcastable
        Times since the start of the arc (any sign).
    E_value : float
        The shape parameter, ``0 <= E < 1``.

    Returns
    -------
    numpy.ndarray, shape ``(..., m, 3)``
    """
    Ev = _shape(E_value)
    z0 = np.asarray(state0, dtype=float)
    uu = np.asarray(control, dtype=float)[..., None]
    tt = np.asarray(times, dtype=float)
    x_0, y_0, th_0 = (z0[..., i, None] for i in range(3))
    straight = uu == 0
    w = np.where(straight, 1.0, uu)
    if Ev == 0.0:
        th = th_0 - w * tt / 2
        y_t = y_0 + 2 * (np.cos(th) - np.cos(th_0)) / w
        x_t = x_0 + w * y_0 * tt - 2 * tt * np.cos(th_0) - 6 * (np.sin(th) - np.sin(th_0)) / w
    else:
        k_ = math.sqrt((1 - Ev) / (1 + Ev))
        a = math.sqrt(2 * Ev / (1 - Ev))
        b = math.sqrt(2 * Ev / (1 + Ev))
        Om = -w * math.sqrt(1 - Ev * Ev) / 2
        ph0 = _phase_of(th_0, k_)
        ph = ph0 + Om * tt
        th = _theta_of(ph, k_)
        Y = lambda p: -np.arcsinh(a * np.cos(p)) / (a * Om)
        C = lambda p: np.arcsin(b * np.sin(p)) / (b * Om)
        y_t = y_0 + Y(ph) - Y(ph0)
        G = _asinh_cos_integral(ph, a) - _asinh_cos_integral(ph0 + 0 * ph, a)
        y_int = (y_0 - Y(ph0)) * tt - G / (a * Om * Om)
        x_t = x_0 + C(ph) - C(ph0) + w * y_int
    x_s = x_0 + tt * np.cos(th_0)
    y_s = y_0 + tt * np.sin(th_0)
    out = np.stack(
        np.broadcast_arrays(
            np.where(straight, x_s, x_t), np.where(straight, y_s, y_t), np.where(straight, th_0, th)
        ),
        axis=-1,
    )
    return out


@dataclass(frozen=True)
class JefferyArc:
    """The end of a batch of constant-control arcs of eq. (2) (``eq:motion``).

    Attributes
    ----------
    state : numpy.ndarray, shape ``(B, 3)``
        ``(x, y, theta)`` at the end of each arc.
    transition : numpy.ndarray, shape ``(B, 3, 3)``
        ``Phi = d state / d state0``, the transition matrix of the variational
        equation along the arc, in closed form (see :func:`jeffery_arc`).
    rate : numpy.ndarray, shape ``(B, 3)``
        ``f(state, u)``, the derivative of the end state with respect to the duration.
    omega0, omega1 : numpy.ndarray, shape ``(B,)``
        ``dtheta/dt`` at the start and the end.
    """

    state: np.ndarray
    transition: np.ndarray
    rate: np.ndarray
    omega0: np.ndarray
    omega1: np.ndarray


def angular_rate(theta_value: np.ndarray, control: np.ndarray, E_value: float) -> np.ndarray:
    """``dtheta/dt = u (E cos 2theta - 1)/2`` of eq. (2)."""
    return control * (E_value * np.cos(2 * theta_value) - 1) / 2


def _columns3(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``np.stack([a, b, c], axis=-1)`` for three 1-d arrays of one length, without the overhead."""
    out = np.empty((a.shape[0], 3))
    out[:, 0] = a
    out[:, 1] = b
    out[:, 2] = c
    return out


def _arc_ends(
    z0: np.ndarray,
    u: np.ndarray,
    tau: np.ndarray,
    Ev: float,
    sin_cos: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """End states of a batch (``(B, 3)``, ``(B,)``, ``(B,)``) of arcs; ``u != 0`` only.

    ``sin_cos`` may pass ``(sin theta_0, cos theta_0)`` when already computed.
    """
    x_0, y_0, th_0 = z0[:, 0], z0[:, 1], z0[:, 2]
    if Ev == 0.0:
        th = th_0 - u * tau / 2
        y_t = y_0 + 2 * (np.cos(th) - np.cos(th_0)) / u
        x_t = x_0 + u * y_0 * tau - 2 * tau * np.cos(th_0) - 6 * (np.sin(th) - np.sin(th_0)) / u
        return _columns3(x_t, y_t, th)
    k_ = math.sqrt((1 - Ev) / (1 + Ev))
    a = math.sqrt(2 * Ev / (1 - Ev))
    b = math.sqrt(2 * Ev / (1 + Ev))
    Om = -u * (math.sqrt(1 - Ev * Ev) / 2)
    ph0 = _phase_of(th_0, k_, sin_cos)
    ph = ph0 + Om * tau
    both = np.concatenate([ph0, ph])
    c_both, s_both = np.cos(both), np.sin(both)
    B = th_0.size
    th = ph + np.arctan(
        (k_ - 1) * s_both[B:] * c_both[B:] / (c_both[B:] ** 2 + k_ * s_both[B:] ** 2)
    )
    A_both = np.arcsinh(a * c_both)
    G_both = _asinh_cos_integral(both, a)
    aOm = a * Om
    y_t = y_0 - (A_both[B:] - A_both[:B]) / aOm
    y_int = (y_0 + A_both[:B] / aOm) * tau - (G_both[B:] - G_both[:B]) / (aOm * Om)
    C_both = np.arcsin(b * s_both)
    x_t = x_0 + (C_both[B:] - C_both[:B]) / (b * Om) + u * y_int
    return _columns3(x_t, y_t, th)


def jeffery_arc(
    state0: np.ndarray, control: np.ndarray, duration: np.ndarray, E_value: float
) -> JefferyArc:
    """End state, transition matrix and end rate of constant-control arcs of eq. (2).

    Since ``theta`` obeys an autonomous equation, a change ``d theta_0`` moves
    the orbit along itself: ``d theta(t) = (omega(t)/omega_0) d theta_0`` with
    ``omega = dtheta/dt``; integrating ``dy = cos(theta) d theta`` and
    ``dx = -sin(theta) d theta + u dy`` gives the closed form

    ``Phi = [[1, u t, (cos th - cos th_0 + u (y - y_0) - u t sin th_0)/omega_0],
    [0, 1, (sin th - sin th_0)/omega_0], [0, 0, omega/omega_0]]``

    for ``u != 0``, and ``[[1, 0, -t sin th_0], [0, 1, t cos th_0], [0, 0, 1]]``
    on a straight arc (``u = 0``).

    Parameters
    ----------
    state0 : array_like, shape ``(B, 3)``
    control, duration : array_like, shape ``(B,)``
    E_value : float

    Returns
    -------
    JefferyArc
    """
    return _jeffery_arc_with_trig(state0, control, duration, E_value)[0]


def _jeffery_arc_with_trig(
    state0: np.ndarray, control: np.ndarray, duration: np.ndarray, E_value: float
) -> tuple[JefferyArc, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """:func:`jeffery_arc` and ``(sin theta_0, cos theta_0, sin theta_1, cos theta_1)``.

    The Jeffery formulas are evaluated on the arcs with ``u != 0`` only; the
    straight arcs take their closed form.
    """
    Ev = _shape(E_value)
    z0 = np.asarray(state0, dtype=float)
    uu = np.asarray(control, dtype=float)
    tau = np.asarray(duration, dtype=float)
    straight = uu == 0
    any_straight = bool(straight.any())
    th_0 = z0[:, 2]
    s0, c0 = np.sin(th_0), np.cos(th_0)
    if any_straight:
        z1 = _columns3(z0[:, 0] + tau * c0, z0[:, 1] + tau * s0, th_0)
        bang = ~straight
        if bang.any():
            z1[bang] = _arc_ends(z0[bang], uu[bang], tau[bang], Ev, (s0[bang], c0[bang]))
    else:
        z1 = _arc_ends(z0, uu, tau, Ev, (s0, c0))
    y_0, y_1, th_1 = z0[:, 1], z1[:, 1], z1[:, 2]
    s1, c1 = np.sin(th_1), np.cos(th_1)
    om0 = angular_rate(th_0, uu, Ev)
    om1 = angular_rate(th_1, uu, Ev)
    safe = np.where(straight, 1.0, om0) if any_straight else om0
    transition = np.zeros(z0.shape[:-1] + (3, 3))
    transition[:, 0, 0] = 1.0
    transition[:, 1, 1] = 1.0
    transition[:, 0, 1] = uu * tau
    phi13 = (c1 - c0 + uu * (y_1 - y_0) - uu * tau * s0) / safe
    phi23 = (s1 - s0) / safe
    phi33 = om1 / safe
    if any_straight:
        phi13 = np.where(straight, -tau * s0, phi13)
        phi23 = np.where(straight, tau * c0, phi23)
        phi33 = np.where(straight, 1.0, phi33)
    transition[:, 0, 2] = phi13
    transition[:, 1, 2] = phi23
    transition[:, 2, 2] = phi33
    rate = _columns3(c1 + uu * y_1, s1, om1)
    return JefferyArc(z1, transition, rate, om0, om1), (s0, c0, s1, c1)
