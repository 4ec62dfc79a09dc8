"""Checks of the two further statements of Section 4.3 on flow-amplified noise (``noise.toml``).

``amplification-elsewhere``: the amplification is "qualitatively unchanged" away
from the axis ``y = 0`` and under a constant shear.  The exact small-noise
limit (:func:`kalman.stochastic.small_noise.small_noise_covariance`) is derived with
the initial ``y0`` as a symbol, so its independence of ``y0`` is proved, not
sampled; each declared flow is then one exact number.

``amplification-as-diffusion``: the flow is "tantamount to increasing the
diffusion coefficient" by about 65 %.  The coefficient ``kappa D`` that gives
the swimmer without flow the spread the flow gives at ``D`` solves
``sigma_e^2(no flow, kappa D) = sigma_e^2(flow, D)``, with the exact no-flow
variance :func:`kalman.stochastic.small_noise.straight_swimming_variance` and the
exact finite-``D`` sphere spread :func:`kalman.stochastic.small_noise.sphere_spread`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mpmath
import numpy as np
import sympy as sp
from scipy.optimize import brentq

from kalman.checks.experiments.amplification import square_wave
from kalman.checks.experiments.noise_setup import paper_small_noise_amplification
from kalman.checks.noise import printed_setting
from kalman.checks.policy import Case, sweep_outcome
from kalman.checks.printed import NOISE, read
from kalman.claims.registry import Claim, Outcome, check
from kalman.errors import ClaimsError
from kalman.simulation.controls import PiecewiseConstant
from kalman.stochastic.small_noise import (
    D,
    T,
    small_noise_amplification,
    small_noise_covariance,
    sphere_spread,
    straight_swimming_variance,
)
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["decide_amplification_elsewhere", "decide_as_diffusion", "effective_diffusion"]


def _list(data: Mapping[str, object], key: str, claim_id: str) -> tuple[tuple[str, float], ...]:
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    try:
        return tuple(
            (p.strip(), float(sp.sympify(p))) for p in str(data[key]).split(",") if p.strip()
        )
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(f"{claim_id}: [claim.data] {key} is not a list of numbers") from None


def _half_periods(t_end: sp.Expr, claim_id: str) -> int:
    n = t_end / sp.pi
    if not n.is_Integer or n < 1:
        raise ClaimsError(
            f"{claim_id}: the horizon must be a whole number of half periods pi of the flow "
            f"(the exact spreads are derived there), got t_end = {sp.sstr(t_end)}"
        )
    return int(n)


def _square_wave(n: int) -> tuple[sp.Integer, ...]:
    """eq:noisy_flow on ``n`` half periods."""
    return tuple(sp.Integer(1 if k % 2 == 0 else -1) for k in range(n))


def _flows(n: int, shears: Sequence[str]) -> dict[str, tuple[sp.Expr, ...]]:
    """The declared flows on ``n`` half periods: eq:noisy_flow and each constant shear."""
    flows = {"square wave eq:noisy_flow": _square_wave(n)}
    for text in shears:
        flows[f"constant shear u = {text}"] = (sp.Rational(sp.sympify(text)),) * n
    return flows


def _sphere_setting(printed: Sequence[str], claim_id: str) -> dict[str, sp.Expr]:
    """The printed set-up, refused unless it is the sphere over whole half periods."""
    setup = printed_setting(printed, claim_id)
    if setup["r"] != 1:
        raise ClaimsError(
            f"{claim_id}: r = {sp.sstr(setup['r'])} cannot be set here: the claim is decided "
            "exactly, and the exact spreads are derived for the sphere (r = 1) only"
        )
    _half_periods(setup["t_end"], claim_id)
    return setup


def _reader(claim: Claim, printed: tuple[str, ...]) -> dict[str, sp.Expr]:
    read(claim, printed, NOISE)
    return _sphere_setting(printed, claim.id)


def decide_amplification_elsewhere(
    system: ControlSystem, data: Mapping[str, object], printed: tuple[str, ...], claim_id: str = ""
) -> Outcome:
    """The small-noise amplification for every ``y0`` (a symbol) under each declared flow."""
    setup = _sphere_setting(printed, claim_id)
    n = _half_periods(setup["t_end"], claim_id)
    y0 = sp.Symbol("y_0", real=True)
    breaks = tuple(k * sp.pi for k in range(n + 1))
    start = (setup["x0"], y0, setup["theta0"])
    shape = {"E": sp.Integer(0)} if setup["r"] == 1 else None
    if shape is None:
        raise ClaimsError(f"{claim_id}: the statement is about the sphere (r = 1)")
    still = small_noise_covariance(system, breaks, (sp.Integer(0),) * n, start, shape)
    cases, details = [], {}
    details["sigma_e^2 / D as D -> 0, no flow"] = sp.sstr(still.spread_coefficient)
    free_of_y0 = y0 not in still.spread_coefficient.free_symbols
    shears = [t for t, _ in _list(data, "constant_shears", claim_id)]
    for name, values in _flows(n, shears).items():
        flow = small_noise_covariance(system, breaks, values, start, shape)
        ratio = small_noise_amplification(flow, still)
        free_of_y0 &= y0 not in ratio.factor_squared.free_symbols
        factor = float(sp.N(ratio.factor.subs(y0, 0), 30))
        cases.append(Case(f"{name}, any y0", "sigma_e(flow) / sigma_e(no flow) > 1", factor, 1.0))
        details[f"{name}: factor^2 (exact)"] = sp.sstr(ratio.factor_squared)
        details[f"{name}: amplification"] = f"{100 * (factor - 1):.2f} %"
    details["the limit is independent of y0 (exact)"] = "yes" if free_of_y0 else "no"
    if not free_of_y0:
        raise ClaimsError(f"{claim_id}: the limit depends on y0; declare the y0 values to sweep")
    amounts = ", ".join(f"{100 * (c.value - 1):.1f} % ({c.setting})" for c in cases)
    return sweep_outcome(
        cases,
        "exact small-noise limit D -> 0 with y0 a real symbol (SymPy: variational equations, "
        "closed-form quadrature); independence of y0 proved symbolically",
        details=details,
        conclusion=f"the flow amplifies the spread in every declared case: {amounts}",
    )


@check("amplification_elsewhere", reader=_reader)
def amplification_elsewhere(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Amplification away from ``y = 0`` and under a constant shear, in the small-noise limit."""
    _reader(claim, printed)
    return decide_amplification_elsewhere(swimmer_in_shear(), claim.data, printed, claim.id)


def effective_diffusion(sigma_squared: float, diffusion: float, t_end: float) -> float:
    """The smallest ``kappa`` with ``sigma_e^2(no flow, kappa D) = sigma_squared``, or ``nan``.

    The straight-swimming variance (exact) rises with ``D`` to a maximum and then falls
    (the swimmer turns over before it gets far); a spread above that maximum has no
    equivalent coefficient, and ``nan`` is returned.
    """
    variance = sp.lambdify(D, straight_swimming_variance().subs(T, t_end), "mpmath")

    def g(k: float) -> float:
        with mpmath.workdps(60):  # the closed form cancels badly for small D t
            return float(variance(mpmath.mpf(k) * mpmath.mpf(diffusion))) - float(sigma_squared)

    grid = np.geomspace(1e-6, 1e6 / diffusion, 241)
    values = np.array([g(k) for k in grid])
    up = np.flatnonzero((values[:-1] < 0) & (values[1:] >= 0))
    if up.size == 0:
        return float("nan")
    i = int(up[0])
    return float(brentq(g, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-13))


def decide_as_diffusion(
    data: Mapping[str, object], printed: tuple[str, ...], claim_id: str = ""
) -> Outcome:
    """Whether the flow acts as ``D -> kappa D`` with ``kappa - 1`` about 65 %, at each declared ``D``."""
    setup = _sphere_setting(printed, claim_id)
    if "amplification" not in setup:
        raise ClaimsError(f"{claim_id}: needs the printed amplification (65\\%)")
    stated = float(setup["amplification"])
    tolerance = setup["tolerances"][0]
    t_end, theta0 = float(setup["t_end"]), float(setup["theta0"])
    flow = square_wave(t_end)
    still = PiecewiseConstant(flow.breaks, tuple(0.0 for _ in flow.values))
    n = _half_periods(setup["t_end"], claim_id)
    # the sphere's spreads do not depend on (x0, y0) (the finite-D spread is translation
    # invariant; amplification-elsewhere proves the limit independent of y0), but the limit
    # is derived from the printed start all the same
    exact = paper_small_noise_amplification(
        theta0=setup["theta0"], half_periods=n, start=(setup["x0"], setup["y0"])
    )
    kappa0 = float(sp.N(exact.factor_squared, 30))
    rows = [("D -> 0 (exact)", kappa0, float(sp.N(exact.factor, 30)))]
    for text, d in _list(data, "diffusions", claim_id):
        s_flow, s_still = (sphere_spread(c, theta0, t_end, d) for c in (flow, still))
        rows.append((f"D = {text}", effective_diffusion(s_flow**2, d, t_end), s_flow / s_still))
    cases, details = [], {}
    for setting, kappa, ratio in rows:
        kappa = kappa if np.isfinite(kappa) else float("inf")
        cases.append(
            Case(
                setting,
                f"|kappa - 1 - {stated:g}| within {tolerance:g}",
                abs(kappa - 1 - stated),
                tolerance,
                "<",
                part=f"by approximately {100 * stated:g} %",
            )
        )
        if setting == rows[0][0]:
            details[f"{setting}: kappa, sigma_e ratio"] = [f"{kappa:.6f}", f"{ratio:.6f}"]
            continue
        cases.append(
            Case(
                setting,
                f"|kappa / kappa(0) - 1| within {tolerance:g} (a fixed rescaling of D)",
                abs(kappa / kappa0 - 1),
                tolerance,
                "<",
                part="tantamount to increasing the diffusion coefficient",
            )
        )
        details[f"{setting}: kappa, sigma_e ratio"] = [f"{kappa:.6f}", f"{ratio:.6f}"]
    kappas = np.array([k for _, k, _ in rows if np.isfinite(k)])
    missing = [setting for setting, k, _ in rows if not np.isfinite(k)]
    conclusion = (
        f"the paper prints {100 * stated:g} %; the diffusion coefficient that reproduces the "
        f"flow's spread without flow is larger by {100 * (kappas.min() - 1):.1f} % to "
        f"{100 * (kappas.max() - 1):.1f} % over the declared D ({100 * (kappa0 - 1):.1f} % as "
        f"D -> 0), while sigma_e itself grows by {100 * (rows[0][2] - 1):.2f} % as D -> 0"
        + (
            f"; at {', '.join(missing)} no coefficient reproduces the flow's spread (it exceeds "
            "the largest spread the swimmer reaches without flow at any D)"
            if missing
            else ""
        )
    )
    near = {
        "the ratio of spreads": abs(rows[0][2] - 1 - stated) < tolerance,
        "the ratio of diffusion coefficients": abs(kappa0 - 1 - stated) < tolerance,
    }
    matching = [name for name, ok in near.items() if ok]
    conclusion += (
        f"; within {tolerance:g}, the printed value matches "
        + (" and ".join(matching) if matching else "neither")
        + " in the limit D -> 0"
    )
    return sweep_outcome(
        cases,
        "effective coefficient kappa from sigma_e^2(no flow, kappa D) = sigma_e^2(flow, D): exact "
        "straight-swimming variance (SymPy) and exact finite-D sphere spreads (Gauss-Legendre)",
        details=details,
        conclusion=conclusion,
    )


@check("amplification_as_diffusion", reader=_reader)
def amplification_as_diffusion(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The flow read as an increase of the diffusion coefficient, against the printed 65 %."""
    _reader(claim, printed)
    return decide_as_diffusion(claim.data, printed, claim.id)
