"""Checks of Section 4.3: flow amplification of rotational noise (``noise.toml``).

The decision rests on the exact small-noise limit of the ratio of spreads
(:mod:`kalman.stochastic.small_noise`); the Euler--Maruyama ensembles of
:mod:`kalman.stochastic` must agree with it, and their time-step effect must be
negligible, for the verdict to stand.  :func:`decide_noise_amplification`
takes the control system so that the same decision can be run on a
deliberately wrong model (the tests flip the sign of the flow).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp
from scipy.stats import norm

from kalman.checks.experiments.amplification import AmplificationTable, amplification_table
from kalman.checks.experiments.noise_setup import (
    BASE_SEED,
    DIFFUSIONS,
    paper_noise_setting,
    paper_small_noise_amplification,
)
from kalman.checks.policy import Case, sweep_outcome
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError, InputError
from kalman.latex.plain_text import read_formula
from kalman.stochastic.small_noise import sphere_spread
from kalman.systems.faxen import shape_parameter
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["CHECK_ROWS", "FIT_LIMIT", "decide_noise_amplification", "printed_setting"]

#: rows of the figure's D grid used by the check (1e-4, 1e-3, 1e-2, 1e-1), with their seeds
CHECK_ROWS = (0, 3, 6, 9)

#: the straight-line extrapolation to D = 0 uses the rows with D at most this
FIT_LIMIT = 1e-2

#: Euler--Maruyama steps per half period pi of the flow
STEPS_PER_HALF_PERIOD = 400


def _exact(text: str, claim_id: str) -> sp.Expr:
    body = text.replace(r"\pi", "*pi").replace(" ", "")
    body = re.sub(r"(^|[,(+\-/*])\*", r"\1", body)
    try:
        value = read_formula(body, claim_id)
    except InputError:
        raise ClaimsError(f"{claim_id}: cannot read the printed value {text!r}") from None
    if not (value.is_number and value.is_real):
        raise ClaimsError(f"{claim_id}: the printed value {text!r} is not a real number")
    return value


def printed_setting(printed: Sequence[str], claim_id: str = "") -> dict[str, sp.Expr]:
    """``r``, ``x0, y0, theta0`` and ``t_end`` read exactly from the printed formulas."""
    found: dict[str, sp.Expr] = {}
    for text in printed:
        flat = text.replace(" ", "")
        if flat.startswith("r="):
            found["r"] = _exact(flat[2:], claim_id)
        elif flat.startswith(r"(x(0),y(0),\theta(0))="):
            inside = flat.split("=", 1)[1].strip("()").split(",")
            if len(inside) != 3:
                raise ClaimsError(f"{claim_id}: the printed initial state needs three values")
            found["x0"], found["y0"], found["theta0"] = (_exact(v, claim_id) for v in inside)
        elif match := re.fullmatch(r"t\\in\[(.+),(.+)\]", flat):
            if _exact(match.group(1), claim_id) != 0:
                raise ClaimsError(f"{claim_id}: the printed interval must start at 0")
            found["t_end"] = _exact(match.group(2), claim_id)
    missing = sorted({"r", "x0", "y0", "theta0", "t_end"} - set(found))
    if missing:
        raise ClaimsError(f"{claim_id}: the printed formulas lack {missing}")
    return found


def _number(data: Mapping[str, object], key: str, claim_id: str) -> float:
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    return float(str(data[key]))


def _numbers(data: Mapping[str, object], key: str, claim_id: str) -> tuple[float, ...]:
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    try:
        return tuple(float(v) for v in str(data[key]).split(","))
    except ValueError:
        raise ClaimsError(f"{claim_id}: [claim.data] {key} is not a list of numbers") from None


@dataclasses.dataclass(frozen=True)
class _Fit:
    intercept: float
    low: float
    high: float
    slope: float


def _extrapolate(table: AmplificationTable, z: float) -> _Fit:
    """Weighted least squares ``ratio = a + b D`` over ``D <= FIT_LIMIT``; interval for ``a``."""
    rows = [r for r in table.rows if r.diffusion <= FIT_LIMIT * (1 + 1e-9)]
    if len(rows) < 2:
        raise ClaimsError("noise-amplification: the fit needs at least two rows")
    d = np.array([r.diffusion for r in rows])
    y = np.array([r.ratio.value for r in rows])
    se = np.array([r.ratio.value * math.log(r.ratio.high / r.ratio.value) / z for r in rows])
    X = np.column_stack([np.ones_like(d), d])
    W = np.diag(1.0 / se**2)
    cov = np.linalg.inv(X.T @ W @ X)
    a, b = cov @ X.T @ W @ y
    half = z * math.sqrt(cov[0, 0])
    return _Fit(float(a), float(a - half), float(a + half), float(b))


def _interval(value: float, low: float, high: float, digits: int = 5) -> str:
    return f"{value:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def decide_noise_amplification(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Decide "about 65 %" for ``system`` from the exact limit, checked by Monte Carlo."""
    setup = printed_setting(printed, claim_id)
    stated = _number(data, "amplification", claim_id)
    tolerances = _numbers(data, "tolerances", claim_id)
    fraction = _number(data, "step_fraction", claim_id)
    n_paths = int(_number(data, "realisations", claim_id))
    if shape_parameter(setup["r"]) != 0:
        raise ClaimsError(f"{claim_id}: the exact limit is derived for the sphere (r = 1)")
    half_periods = setup["t_end"] / sp.pi
    if not half_periods.is_Integer:
        raise ClaimsError(f"{claim_id}: t_end must be a whole number of half periods pi")
    exact = paper_small_noise_amplification(
        system, theta0=setup["theta0"], half_periods=int(half_periods)
    )
    factor = float(sp.N(exact.factor, 30))
    amplification = factor - 1
    setting = paper_noise_setting(
        system,
        aspect_ratio=float(setup["r"]),
        theta0=float(setup["theta0"]),
        t_end=float(setup["t_end"]),
        steps_per_half_period=STEPS_PER_HALF_PERIOD,
    )
    setting = dataclasses.replace(
        setting, z0=(float(setup["x0"]), float(setup["y0"]), float(setup["theta0"]))
    )
    table = amplification_table(
        [DIFFUSIONS[i] for i in CHECK_ROWS],
        [BASE_SEED + i for i in CHECK_ROWS],
        n_paths=n_paths,
        setting=setting,
    )
    z = float(norm.ppf(0.5 + table.confidence / 2))
    fit = _extrapolate(table, z)
    consistent = fit.low <= factor <= fit.high
    step_ok = True
    details: dict[str, object] = {
        "small-noise factor (exact)": sp.sstr(exact.factor),
        "small-noise factor": str(sp.N(exact.factor, 20)),
        "small-noise amplification": f"{amplification:.6f}",
        "sigma_e^2 / D as D -> 0, with flow": sp.sstr(exact.with_flow.spread_coefficient),
        "sigma_e^2 / D as D -> 0, without flow": sp.sstr(exact.without_flow.spread_coefficient),
        "effective-diffusion reading (sigma_e^2 ratio - 1)": f"{float(sp.N(exact.factor_squared, 30)) - 1:.6f}",
        "Monte Carlo": (
            f"{n_paths} paths per case, time step pi/{STEPS_PER_HALF_PERIOD}, "
            f"95 % paired delta-method intervals, seeds {BASE_SEED} + row index"
        ),
        "extrapolated ratio at D = 0": _interval(fit.intercept, fit.low, fit.high),
        "fitted slope d(ratio)/dD": f"{fit.slope:.4f}",
    }
    paper_model = system == swimmer_in_shear()
    for row in table.rows:
        key = f"D = {row.diffusion:.0e}"
        r = row.ratio
        details[f"{key}: ratio"] = _interval(r.value, r.low, r.high)
        details[f"{key}: sigma_e with / without flow"] = (
            f"{_interval(row.with_flow.sigma, row.with_flow.low, row.with_flow.high, 4)} / "
            f"{_interval(row.without_flow.sigma, row.without_flow.low, row.without_flow.high, 4)}"
        )
        sigma_half = min(
            (s.high - s.low) / (2 * s.sigma) for s in (row.with_flow, row.without_flow)
        )
        ratio_half = (r.high - r.low) / (2 * r.value)
        details[f"{key}: step effect / half-width (sigma_e, ratio)"] = (
            f"{row.step_effect / sigma_half:.3f}, {row.ratio_step_effect / ratio_half:.3f}"
        )
        step_ok &= row.step_effect <= fraction * sigma_half
        step_ok &= row.ratio_step_effect <= fraction * ratio_half
        if paper_model:
            flow = sphere_spread(setting.flow, setting.z0[2], setting.t_end, row.diffusion)
            still = sphere_spread(setting.still, setting.z0[2], setting.t_end, row.diffusion)
            inside = "inside" if r.low <= flow / still <= r.high else "outside"
            details[f"{key}: exact finite-D ratio"] = f"{flow / still:.5f} ({inside} the interval)"
    method = (
        "exact small-noise limit (SymPy: variational equations along the noise-free paths, "
        "closed-form quadrature) cross-checked by Euler-Maruyama Monte Carlo"
    )
    factors = ", ".join(
        f"{_interval(r.ratio.value, r.ratio.low, r.ratio.high, 3)} at D = {r.diffusion:.0e}"
        for r in table.rows
    )
    summary = (
        f"exact small-noise amplification {100 * amplification:.2f} % "
        f"(factor {factor:.6f}); Monte Carlo factors {factors}, extrapolated to D = 0: "
        f"{_interval(fit.intercept, fit.low, fit.high, 4)}"
    )
    if not consistent or not step_ok:
        why = "Monte Carlo does not extrapolate to the exact limit" if not consistent else ""
        why = why or "the time-step effect is not negligible"
        return Outcome(
            Verdict.INCONCLUSIVE, method, f"{why}: {summary}", exact.factor, {}, details=details
        )
    settings = [("D -> 0 (exact)", factor)] + [
        (f"D = {r.diffusion:.0e} (Monte Carlo)", r.ratio.value) for r in table.rows
    ]
    cases = [
        Case(
            setting, f"|{name} - 1 - {stated:g}| within {tol:g}", abs(value - 1 - stated), tol, "<"
        )
        for tol in tolerances
        for name, power in (("sigma_e ratio", 1), ("sigma_e^2 ratio", 2))
        for setting, ratio in settings
        for value in (ratio**power,)
    ]
    squared = float(sp.N(exact.factor_squared, 30)) - 1
    conclusion = (
        f"the paper prints {100 * stated:g} %; the exact small-noise value is "
        f"{100 * amplification:.2f} % as a ratio of sigma_e and {100 * squared:.1f} % as a ratio "
        f"of sigma_e^2 (an effective diffusion coefficient); Monte Carlo gives "
        + ", ".join(
            f"{100 * (r.ratio.value - 1):.1f} % at D = {r.diffusion:.0e}" for r in table.rows
        )
    )
    outcome = sweep_outcome(
        cases,
        method,
        details={**details, "summary": summary},
        conclusion=conclusion,
        prefix=f"exact small-noise amplification {100 * amplification:.2f} %; ",
    )
    return dataclasses.replace(outcome, derived=exact.factor)


@check("noise_amplification")
def noise_amplification(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The paper's model: exact small-noise amplification against the stated 65 %."""
    return decide_noise_amplification(swimmer_in_shear(), claim.data, printed, claim.id)
