"""Small-noise asymptotics of the endpoint spread ``sigma_e = sqrt(Var x_e + Var y_e)``.

With noise ``sqrt(D) dW`` on some states the endpoint covariance is,
to leading order in ``D``,

    Cov z(T) = D * integral_0^T Phi(T, s) b b^T Phi(T, s)^T ds + O(D^2),

with ``Phi`` the state-transition matrix of the variational equations
``d(dz)/dt = A(t) dz`` along the noise-free reference (``A = df/dz`` from
:func:`kalman.analysis.linearise.linearise`) and ``b`` the noise columns.  For the sphere
(``E = 0``) the orientation drift does not depend on ``theta``, so the
orientation is ``theta_bar(t) + sqrt(D) W(t)`` exactly and ``Phi`` is obtained
by successive quadratures.

* :func:`small_noise_covariance` derives the coefficient exactly with SymPy for
  a piecewise-constant control whose variational equations are triangular
  (when ``A(t)`` is a sum of ``t^k exp(lam t)`` on every segment, as for sines and
  cosines of a linear reference, with the exact sums of
  :mod:`kalman.stochastic.exponential_sums`; otherwise by successive quadrature);
* :func:`small_noise_covariance_numeric` integrates the differential Lyapunov
  equation ``C' = A C + C A^T + b b^T`` with SciPy, for any control and shape;
* :func:`small_noise_amplification` is the exact limit ``D -> 0`` of
  ``sigma_e(flow) / sigma_e(no flow)``; :func:`paper_small_noise_amplification`
  evaluates it for the noise-amplification set-up of Moreau et al. (2021);
* :func:`straight_swimming_variance` and :func:`sphere_spread` are exact at any
  ``D`` for the sphere (Gaussian orientation): the former in closed form for
  ``u = 0``, the latter by Gauss--Legendre quadrature for a piecewise-constant flow.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
import sympy as sp

from kalman.analysis.linearise import linearise, u_bar
from kalman.codegen.scalar_functions import lambdified
from kalman.errors import InputError, KalmanError, ModelError, ParameterError
from kalman.latex.plain_text import sympy_value
from kalman.simulation.controls import PiecewiseConstant, as_control
from kalman.simulation.trajectory import numeric_field
from kalman.stochastic.exponential_sums import (
    exponential_basis,
    exponential_gramian,
    exponential_matrix,
)
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "SmallNoiseAmplification",
    "SmallNoiseCovariance",
    "small_noise_amplification",
    "small_noise_covariance",
    "small_noise_covariance_numeric",
    "sphere_spread",
    "straight_swimming_variance",
]

#: the diffusion coefficient and the horizon, as symbols
D = sp.Symbol("D", positive=True)
T = sp.Symbol("T", positive=True)


# ---------------------------------------------------------------------------
# exact leading coefficient
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SmallNoiseCovariance:
    """Leading small-noise coefficient of the endpoint covariance.

    ``Cov(observed at T) = D * covariance + O(D^2)`` and
    ``sigma_e^2 = D * spread_coefficient + O(D^2)`` (``sigma_e^2`` the trace of
    the observed covariance).

    Attributes
    ----------
    system : ControlSystem
        The system with its parameters substituted.
    breaks, values : tuple of sympy expressions
        The piecewise-constant control (``values[i]`` on ``[breaks[i], breaks[i+1])``).
    initial : tuple of sympy expressions
        ``z(0)``.
    noisy, observed : tuple of str
        States receiving the noise and states whose covariance is given.
    covariance : sympy.ImmutableMatrix
        The coefficient of ``D``, ``len(observed)`` square.
    spread_coefficient : sympy.Expr
        Its trace.
    variational : tuple of sympy.ImmutableMatrix
        ``A(t)`` on each segment along the reference (in the time symbol ``t``).
    """

    system: ControlSystem
    breaks: tuple[sp.Expr, ...]
    values: tuple[sp.Expr, ...]
    initial: tuple[sp.Expr, ...]
    noisy: tuple[str, ...]
    observed: tuple[str, ...]
    covariance: sp.ImmutableMatrix
    spread_coefficient: sp.Expr
    variational: tuple[sp.ImmutableMatrix, ...]

    def _repr_latex_(self) -> str:
        return rf"$\sigma_e^2 = D \left({sp.latex(self.spread_coefficient)}\right) + O(D^2)$"


def _exact_tuple(name: str, values: object, symbols: bool = False) -> tuple[sp.Expr, ...]:
    """Exact real entries (real symbols allowed when ``symbols``), else a ParameterError."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise ParameterError(f"{name}: must be a sequence of exact numbers, got {values!r}")
    try:
        out = tuple(sympy_value(v) for v in values)
    except InputError:
        raise ParameterError(f"{name}: entries must be exact numbers, got {values!r}") from None
    for v in out:
        real = v.is_real if v.is_number else symbols and all(s.is_real for s in v.free_symbols)
        if not real or v.has(sp.Float):
            raise ParameterError(f"{name}: entries must be exact real numbers, got {v}")
    return out


def _lie_reference(
    field: sp.ImmutableMatrix, states: tuple[sp.Symbol, ...], needed: set[int], max_order: int
) -> dict[int, list[sp.Expr]]:
    """Terminating Lie series ``[L^0 z_i, L^1 z_i, ...]`` of the needed states (closed set)."""
    z = sp.Matrix(states)
    series: dict[int, list[sp.Expr]] = {}
    pending = sorted(needed)
    while pending:
        i = pending.pop()
        if i in series:
            continue
        terms, term = [], sympy_value(states[i])
        for _ in range(max_order + 1):
            if term == 0:
                break
            terms.append(term)
            term = sp.expand((sp.Matrix([term]).jacobian(z) * field)[0])
        else:
            raise ModelError(
                f"system: the reference of {states[i].name} has no terminating Lie series "
                f"(order {max_order}); use small_noise_covariance_numeric"
            )
        series[i] = terms
        for s in set().union(*(t.free_symbols for t in terms)) & set(states):
            if states.index(s) not in series:
                pending.append(states.index(s))
    return series


def _triangular_order(A: sp.Matrix) -> list[int]:
    """An order in which ``dz_i' = sum_j A_ij dz_j`` only uses earlier states."""
    n = A.shape[0]
    if any(A[i, i] != 0 for i in range(n)):
        raise ModelError("system: the variational equations have a diagonal term; no closed form")
    order: list[int] = []
    while len(order) < n:
        ready = [
            i
            for i in range(n)
            if i not in order and all(A[i, j] == 0 or j in order for j in range(n))
        ]
        if not ready:
            raise ModelError("system: the variational equations are not triangular; no closed form")
        order += ready
    return order


def _basis_product(a: dict, b: dict) -> dict[tuple[int, sp.Expr], sp.Expr]:
    out: dict[tuple[int, sp.Expr], list[sp.Expr]] = {}
    for (k1, l1), c1 in a.items():
        for (k2, l2), c2 in b.items():
            out.setdefault((k1 + k2, sp.expand(l1 + l2)), []).append(c1 * c2)
    return {key: sp.Add(*terms) for key, terms in out.items()}


def _monomial_integral(k: int, lam: sp.Expr, var: sp.Symbol, lower, upper) -> sp.Expr:
    """``int_lower^upper var^k exp(lam var) dvar``."""
    if lam == 0:
        return (upper ** (k + 1) - lower ** (k + 1)) / (k + 1)
    primitive = sp.exp(lam * var) * sum(
        (
            (-1) ** j * sp.factorial(k) / sp.factorial(k - j) * var ** (k - j) / lam ** (j + 1)
            for j in range(k + 1)
        ),
        sp.S.Zero,
    )
    return primitive.subs(var, upper) - primitive.subs(var, lower)


def _basis_integral(basis: dict, var: sp.Symbol, lower, upper) -> sp.Expr:
    """The integral of a basis expansion, back in real form."""
    total = sum(
        (c * _monomial_integral(k, lam, var, lower, upper) for (k, lam), c in basis.items()),
        sp.S.Zero,
    )
    return sp.expand(sp.expand_complex(sp.expand(total)).rewrite(sp.cos))


def _definite(expr: sp.Expr, var: sp.Symbol, lower: sp.Expr, upper: sp.Expr) -> sp.Expr:
    """``int_lower^upper expr dvar`` for sums of polynomial times sin/cos/exp of linear arguments.

    Each term is integrated in closed form after rewriting ``sin`` and ``cos``
    as exponentials; anything else falls back to :func:`sympy.integrate`.
    """
    basis = exponential_basis(expr, var)
    if basis is None:
        return sp.integrate(expr, (var, lower, upper))
    return _basis_integral(basis, var, lower, upper)


def _gram(response: sp.Matrix, var: sp.Symbol, lower, upper) -> sp.Matrix:
    """``int response response^T dvar`` from the exponential bases of the entries."""
    n = response.shape[0]
    bases = [exponential_basis(response[i, 0], var) for i in range(n)]
    out = sp.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            if bases[i] is None or bases[j] is None:
                value = sp.integrate(
                    sp.expand(response[i, 0] * response[j, 0]), (var, lower, upper)
                )
            else:
                value = _basis_integral(_basis_product(bases[i], bases[j]), var, lower, upper)
            out[i, j] = out[j, i] = value
    return out


def _tidy(expr: sp.Expr) -> sp.Expr:
    """Expanded, with trigonometric functions of numbers at their exact values where known."""
    expanded = sp.expand(expr)
    if expanded.free_symbols:
        return sp.expand(sp.trigsimp(expanded))
    return expanded


def _propagate(A: sp.Matrix, order: list[int], start: sp.Expr, v: sp.Matrix, t: sp.Symbol):
    """Solution at time ``t`` of ``dz' = A dz``, ``dz(start) = v``, by successive quadrature."""
    sigma = sp.Dummy("sigma", real=True)
    out: list[sp.Expr | None] = [None] * A.shape[0]
    for i in order:
        rate = sum((A[i, j] * out[j] for j in range(A.shape[0]) if A[i, j] != 0), sp.S.Zero)
        rate = sp.expand(sympy_value(rate).subs(t, sigma))
        out[i] = v[i] + _definite(rate, sigma, start, t)
    return sp.Matrix(out)


def _quadrature_coefficient(segments, breaks, b, watch, t, s) -> sp.Matrix:
    """The coefficient of ``D`` by successive quadrature of expressions (any integrable ``A``)."""
    v = sp.Matrix(sp.symbols(f"v0:{b.shape[0]}", real=True))
    full = []
    for (A, order), (a, bnd) in zip(segments, pairwise(breaks)):
        moved = _propagate(A, order, a, v, t).subs(t, bnd)
        full.append(sp.Matrix(moved.jacobian(v)).applyfunc(sp.expand))
    coefficient = sp.zeros(len(watch), len(watch))
    for k, ((A, order), (a, bnd)) in enumerate(zip(segments, pairwise(breaks))):
        phi = _propagate(A, order, s, v, t).subs(t, bnd).jacobian(v)
        for later in full[k + 1 :]:
            phi = later * phi
        response = (phi * b).extract(list(watch), list(range(b.shape[1])))
        for col in range(response.shape[1]):
            coefficient += _gram(response[:, col], s, a, bnd)
    return coefficient


def small_noise_covariance(
    system: ControlSystem,
    breaks: Sequence[object],
    values: Sequence[object],
    initial: Sequence[object],
    parameters: Mapping[str, object],
    *,
    noisy: str | Sequence[str] = "theta",
    observed: Sequence[str] = ("x", "y"),
    max_order: int = 8,
) -> SmallNoiseCovariance:
    """Exact leading small-noise covariance for a piecewise-constant control.

    Parameters
    ----------
    system : ControlSystem
        A single-input system, e.g. :func:`kalman.systems.models.swimmer_in_shear`.
    breaks, values : sequences of exact numbers
        ``values[i]`` is the control on ``[breaks[i], breaks[i+1])``; the
        horizon is ``[breaks[0], breaks[-1]]``.
    initial : sequence of exact numbers or real symbols
        The initial state.
    parameters : Mapping[str, object]
        Exact values of every parameter (``{"E": 0}`` for the sphere).
    noisy : str or sequence of str
        States with independent unit-intensity noise ``sqrt(D) dW``.
    observed : sequence of str
        States of the endpoint covariance (the spread of a swimmer's endpoint uses ``x, y``).
    max_order : int
        Highest Lie derivative tried for the reference on each segment.

    Raises
    ------
    ModelError
        If the reference has no terminating Lie series on a segment, or the
        variational equations are not triangular (use
        :func:`small_noise_covariance_numeric` then).
    """
    breaks, values = _exact_tuple("breaks", breaks), _exact_tuple("values", values)
    initial = _exact_tuple("initial", initial, symbols=True)
    if len(breaks) < 2 or len(values) != len(breaks) - 1:
        raise ParameterError("breaks, values: need n + 1 breaks and n values")
    if any(not (b - a).is_positive for a, b in pairwise(breaks)):
        raise ParameterError(f"breaks: must be strictly increasing, got {breaks}")
    if len(system.controls) != 1:
        raise ModelError(
            f"system: needs a single control, {system.name} has {len(system.controls)}"
        )
    exact = system.substitute(dict(parameters))  # text is read as data there
    if exact.parameters:
        missing = [p.name for p in exact.parameters]
        raise ParameterError(f"parameters: a value is required for {missing}")
    if len(initial) != exact.dimension:
        raise ModelError(f"initial: needs {exact.dimension} values, got {len(initial)}")
    noisy_names = (noisy,) if isinstance(noisy, str) else tuple(noisy)
    b = sp.zeros(exact.dimension, len(noisy_names))
    for col, i in enumerate(exact.state_indices(noisy_names)):
        b[i, col] = 1
    watch = exact.state_indices(observed)
    lin = linearise(exact, u_bar)
    t, s = exact.time, sp.Dummy("s", real=True)
    states, (u,) = exact.states, exact.controls
    needed = {i for i, z in enumerate(states) if lin.A.has(z)}
    start = dict(zip(states, initial))
    segments = []  # (A(t), order) per segment
    for (a, _), c in zip(pairwise(breaks), values):
        field = exact.field.subs(u, c)
        series = _lie_reference(field, states, needed, max_order)
        reference = {
            states[i]: sum(
                ((t - a) ** k / sp.factorial(k) * term.subs(start) for k, term in enumerate(terms)),
                sp.S.Zero,
            )
            for i, terms in series.items()
        }
        A = sp.Matrix(lin.A.subs(u_bar, c).subs(reference))
        segments.append((A, _triangular_order(A)))
        end = breaks[len(segments)]
        start = {**start, **{z: sp.expand(r.subs(t, end)) for z, r in reference.items()}}
    sums = [exponential_matrix(A, t) for A, _ in segments]
    if all(entries is not None for entries in sums):
        coefficient = exponential_gramian(
            [(entries, order) for entries, (_, order) in zip(sums, segments)], breaks, b, watch
        )
    else:
        coefficient = _quadrature_coefficient(segments, breaks, b, watch, t, s)
    coefficient = sp.ImmutableMatrix(coefficient.applyfunc(lambda e: _tidy(e)))
    return SmallNoiseCovariance(
        system=exact,
        breaks=breaks,
        values=values,
        initial=initial,
        noisy=noisy_names,
        observed=tuple(observed),
        covariance=coefficient,
        spread_coefficient=_tidy(coefficient.trace()),
        variational=tuple(sp.ImmutableMatrix(A) for A, _ in segments),
    )


@dataclass(frozen=True)
class SmallNoiseAmplification:
    """The exact limit ``lim_{D -> 0} sigma_e(flow) / sigma_e(no flow)``.

    Attributes
    ----------
    with_flow, without_flow : SmallNoiseCovariance
    factor_squared : sympy.Expr
        ``spread_coefficient(flow) / spread_coefficient(no flow)``, exact.
    factor : sympy.Expr
        Its square root.
    """

    with_flow: SmallNoiseCovariance
    without_flow: SmallNoiseCovariance
    factor_squared: sp.Expr
    factor: sp.Expr

    def decimal(self, digits: int = 20) -> str:
        """``factor`` to ``digits`` significant digits."""
        return str(sp.N(self.factor, digits))

    def _repr_latex_(self) -> str:
        return (
            r"$\lim_{D\to 0}\frac{\sigma_e(\mathrm{flow})}{\sigma_e(\mathrm{no\ flow})} = "
            rf"\sqrt{{{sp.latex(self.factor_squared)}}} \approx {self.decimal(12)}$"
        )


def small_noise_amplification(
    with_flow: SmallNoiseCovariance, without_flow: SmallNoiseCovariance
) -> SmallNoiseAmplification:
    """The exact small-noise ratio of two spreads."""
    ratio = sp.expand(sp.simplify(with_flow.spread_coefficient / without_flow.spread_coefficient))
    return SmallNoiseAmplification(with_flow, without_flow, ratio, sp.sqrt(ratio))


# ---------------------------------------------------------------------------
# numerical counterpart: the differential Lyapunov equation
# ---------------------------------------------------------------------------


def small_noise_covariance_numeric(
    system: ControlSystem,
    control: object,
    initial: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    noisy: str | Sequence[str] = "theta",
    observed: Sequence[str] = ("x", "y"),
    rtol: float = 1e-11,
    atol: float = 1e-12,
) -> np.ndarray:
    """Leading coefficient of ``Cov(observed at T)`` from ``C' = A C + C A^T + b b^T``.

    The reference ``z' = f(z, u(t))`` and the Lyapunov equation are integrated
    together with SciPy's DOP853, restarting at every control discontinuity;
    ``A = df/dz`` is lambdified from :func:`kalman.analysis.linearise.linearise`.
    Works for any shape parameter and any control.
    """
    from scipy.integrate import solve_ivp

    control = as_control(control)
    f = numeric_field(system, parameters)
    values = dict(zip((p.name for p in system.parameters), system.parameter_values(parameters)))
    lin = linearise(system, u_bar)
    jac = lambdified(
        [system.states, u_bar],
        lin.A.subs({p: values[p.name] for p in system.parameters}),
        backend="numpy",
    )
    n = system.dimension
    noisy_names = (noisy,) if isinstance(noisy, str) else tuple(noisy)
    b = np.zeros((n, len(noisy_names)))
    for col, i in enumerate(system.state_indices(noisy_names)):
        b[i, col] = 1.0
    q = b @ b.T
    t0, tf = (numeric_parameter("t_span", v) for v in t_span)
    inside = sorted(d for d in control.discontinuities() if t0 < d < tf)
    y = np.concatenate([np.asarray(initial, dtype=float), np.zeros(n * n)])
    for a, c in pairwise((t0, *inside, tf)):
        lo, hi = np.nextafter(a, c), np.nextafter(c, a)

        def rhs(t: float, w: np.ndarray, lo: float = lo, hi: float = hi) -> np.ndarray:
            u = float(control(min(max(t, lo), hi)))
            z, C = w[:n], w[n:].reshape(n, n)
            A = np.asarray(jac(z, u), dtype=float)
            return np.concatenate([f(t, z, np.array([u])), (A @ C + C @ A.T + q).ravel()])

        solution = solve_ivp(rhs, (a, c), y, method="DOP853", rtol=rtol, atol=atol)
        if not solution.success:
            raise KalmanError(f"small_noise_covariance_numeric: {solution.message}")
        y = solution.y[:, -1]
    watch = list(system.state_indices(observed))
    return y[n:].reshape(n, n)[np.ix_(watch, watch)]


# ---------------------------------------------------------------------------
# exact spread of the sphere at any D
# ---------------------------------------------------------------------------


@functools.cache
def straight_swimming_variance() -> sp.Expr:
    """``Var x_e + Var y_e`` for ``u = 0``, ``theta = theta0 + sqrt(D) W``, exact in ``D`` and ``T``.

    ``x_e + i y_e = int_0^T exp(i theta) dt``, so the variance is
    ``E|Z|^2 - |E Z|^2`` with ``E exp(i (theta_t - theta_s)) = exp(-D |t - s| / 2)``
    and ``E exp(i theta_t) = exp(i theta0 - D t / 2)``; both integrals are done by SymPy
    (once per process: the expression is immutable).
    """
    s, t = sp.symbols("s t", nonnegative=True)
    second = 2 * sp.integrate(sp.integrate(sp.exp(-D * (t - s) / 2), (s, 0, t)), (t, 0, T))
    mean = sp.integrate(sp.exp(-D * t / 2), (t, 0, T))
    return sp.simplify(second - mean**2)


def _segment_nodes(a: float, b: float, nodes: np.ndarray, weights: np.ndarray):
    return a + (b - a) * nodes, (b - a) * weights


def sphere_spread(
    control: PiecewiseConstant,
    theta0: float,
    t_end: float,
    diffusion: float,
    nodes: int = 24,
) -> float:
    """Exact ``sigma_e`` of the sphere (``E = 0``) in a piecewise-constant shear, any ``D``.

    With ``E = 0`` the noisy orientation is ``theta = phi(t) + sqrt(D) W(t)`` with
    ``phi' = -u/2``, and the equations of motion give ``y_e = int sin theta`` and
    ``x_e = int (cos theta + U sin theta)`` with ``U(s) = int_s^T u`` (after
    exchanging the order in ``int u y``).  The covariances of ``cos theta`` and
    ``sin theta`` at two times are Gaussian characteristic functions, so
    ``sigma_e^2`` is a double integral of smooth functions on each pair of
    segments, evaluated here by Gauss--Legendre quadrature (``nodes`` per
    direction, triangles mapped to squares).  The start ``x0, y0`` does not matter.
    """
    d = numeric_parameter("diffusion", diffusion)
    tf = numeric_parameter("t_end", t_end)
    th0 = numeric_parameter("theta0", theta0)
    if d < 0 or tf <= 0:
        raise ParameterError(f"diffusion, t_end: need D >= 0 and t_end > 0, got {d}, {tf}")
    ends = np.array([0.0, *(x for x in control.discontinuities() if 0 < x < tf), tf])
    rates = np.array([float(control(0.5 * (a + b))) for a, b in pairwise(ends)])
    phi_at = np.concatenate([[th0], th0 - 0.5 * np.cumsum(rates * np.diff(ends))])
    tail = np.concatenate([np.cumsum((rates * np.diff(ends))[::-1])[::-1], [0.0]])

    def phase(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = np.clip(np.searchsorted(ends, x, side="right") - 1, 0, rates.size - 1)
        phi = phi_at[k] - 0.5 * rates[k] * (x - ends[k])
        U = tail[k + 1] + rates[k] * (ends[k + 1] - x)
        return phi, U

    def kernel(s: np.ndarray, t: np.ndarray) -> np.ndarray:
        """``Cov(g_x(s), g_x(t)) + Cov(g_y(s), g_y(t))`` for ``s <= t``."""
        ps, us = phase(s)
        pt, ut = phase(t)
        near, far = np.exp(-d * (t - s) / 2), np.exp(-d * (t + 3 * s) / 2)
        dif, tot = ps - pt, ps + pt
        cc = 0.5 * (np.cos(dif) * near + np.cos(tot) * far)
        ss = 0.5 * (np.cos(dif) * near - np.cos(tot) * far)
        cs = 0.5 * (np.sin(tot) * far - np.sin(dif) * near)  # E cos(theta_s) sin(theta_t)
        sc = 0.5 * (np.sin(tot) * far + np.sin(dif) * near)  # E sin(theta_s) cos(theta_t)
        ms, mt = np.exp(-d * s / 2), np.exp(-d * t / 2)
        cs_, ss_ = np.cos(ps) * ms, np.sin(ps) * ms
        ct_, st_ = np.cos(pt) * mt, np.sin(pt) * mt
        cov_cc, cov_ss = cc - cs_ * ct_, ss - ss_ * st_
        cov_cs, cov_sc = cs - cs_ * st_, sc - ss_ * ct_
        gx = cov_cc + ut * cov_cs + us * cov_sc + us * ut * cov_ss
        return gx + cov_ss

    x, w = np.polynomial.legendre.leggauss(int(nodes))
    x, w = 0.5 * (x + 1), 0.5 * w
    total = 0.0
    for i, (a, b) in enumerate(pairwise(ends)):
        tv, tw = _segment_nodes(a, b, x, w)
        # triangle a <= s <= t <= b: s = a + (t - a) x
        T_, X_ = np.meshgrid(tv, x, indexing="ij")
        S_ = a + (T_ - a) * X_
        weight = np.outer(tw, w) * (T_ - a)
        total += float(np.sum(weight * kernel(S_, T_)))
        for a2, b2 in list(pairwise(ends))[i + 1 :]:
            sv, sw = tv, tw
            uv, uw = _segment_nodes(a2, b2, x, w)
            S2, U2 = np.meshgrid(sv, uv, indexing="ij")
            total += float(np.sum(np.outer(sw, uw) * kernel(S2, U2)))
    return math.sqrt(max(2.0 * total, 0.0))
