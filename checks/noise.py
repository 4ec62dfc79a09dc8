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
from collections.abc import Mapping, Sequence

import numpy as np
import sympy as sp
from scipy.stats import norm

from kalman.checks.experiments.amplification import (
    AmplificationTable,
    amplification_table,
    square_wave,
)
from kalman.checks.experiments.noise_setup import (
    BASE_SEED,
    DIFFUSIONS,
    paper_noise_setting,
    paper_small_noise_amplification,
)
from kalman.checks.policy import Case, approximately, other_reading, sweep_outcome
from kalman.checks.printed import NOISE, read, read_given
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.trajectory import shape_parameters
from kalman.stochastic.small_noise import small_noise_covariance_numeric, sphere_spread
from kalman.systems.faxen import shape_parameter
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = [
    "CHECK_ROWS",
    "FIT_LIMIT",
    "decide_noise_amplification",
    "printed_setting",
    "small_noise_factor",
]

#: rows of the figure's D grid used by the check (1e-4, 1e-3, 1e-2, 1e-1), with their seeds
CHECK_ROWS = (0, 3, 6, 9)

#: the straight-line extrapolation to D = 0 uses the rows with D at most this
FIT_LIMIT = 1e-2

#: Euler--Maruyama steps per half period pi of the flow
STEPS_PER_HALF_PERIOD = 400


def printed_setting(printed: Sequence[str], claim_id: str = "") -> dict[str, sp.Expr]:
    """``r``, ``x0, y0, theta0``, ``t_end`` and (if printed) the amplification, read exactly.

    Raises
    ------
    ClaimsError
        If one is missing or printed twice, the horizon does not start at 0 or does not
        end after it, or the shape is not positive.
    """
    settings = read_given(claim_id, printed, NOISE)
    for key in ("shape", "initial state", "horizon"):
        if len(settings.all(key)) != 1:
            raise ClaimsError(f"{claim_id}: needs one printed {key}, got {len(settings.all(key))}")
    found: dict[str, sp.Expr] = {"r": settings["shape"].value}
    found["x0"], found["y0"], found["theta0"] = settings["initial state"].numbers()
    start, end = settings["horizon"].value
    if start != 0:
        raise ClaimsError(f"{claim_id}: the printed interval must start at 0")
    if not end > 0:
        raise ClaimsError(f"{claim_id}: the printed interval must end after 0")
    if not found["r"] > 0:
        raise ClaimsError(f"{claim_id}: the aspect ratio must be positive")
    found["t_end"] = end
    amplifications = settings.all("amplification")
    if len(amplifications) > 1:
        raise ClaimsError(f"{claim_id}: one printed amplification, got {len(amplifications)}")
    if amplifications:
        a = amplifications[0]
        found["amplification"] = a.value
        found["tolerances"] = approximately(a.grids()[0], a.steps()[0])
    return found


def _reader(claim: Claim, printed: tuple[str, ...]) -> dict[str, sp.Expr]:
    read(claim, printed, NOISE)
    return printed_setting(printed, claim.id)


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


def small_noise_factor(system: ControlSystem, setup: Mapping[str, sp.Expr]):
    """The limit ``D -> 0`` of ``sigma_e(flow) / sigma_e(no flow)`` for the printed set-up.

    Exact (SymPy) for the sphere over whole half periods of the flow; otherwise from
    the differential Lyapunov equation integrated with DOP853 (any shape, any horizon).
    Returns ``(factor, exact expression or None, squared factor, method)``.
    """
    half_periods = setup["t_end"] / sp.pi
    if shape_parameter(setup["r"]) == 0 and half_periods.is_Integer:
        exact = paper_small_noise_amplification(
            system,
            theta0=setup["theta0"],
            half_periods=int(half_periods),
            start=(setup["x0"], setup["y0"]),
        )
        return (
            float(sp.N(exact.factor, 30)),
            exact,
            float(sp.N(exact.factor_squared, 30)),
            "exact small-noise limit (SymPy: variational equations along the noise-free paths, "
            "closed-form quadrature)",
        )
    t_end = float(setup["t_end"])
    flow = square_wave(t_end)
    still = PiecewiseConstant(flow.breaks, tuple(0.0 for _ in flow.values))
    z0 = tuple(float(setup[k]) for k in ("x0", "y0", "theta0"))
    parameters = shape_parameters(float(setup["r"]))
    traces = [
        float(np.trace(small_noise_covariance_numeric(system, c, z0, (0.0, t_end), parameters)))
        for c in (flow, still)
    ]
    squared = traces[0] / traces[1]
    return (
        math.sqrt(squared),
        None,
        squared,
        "small-noise limit from the differential Lyapunov equation (DOP853, rtol 1e-11)",
    )


#: the parts of "by approximately 65 %": the one number the paper gives is the small-noise
#: amplification (at leading order in D both spreads grow as sqrt(D), so the two curves of
#: fig:amplification e are parallel and their ratio is the D-independent factor derived here),
#: which must hold; the ratios at the plotted D say how far that number carries over the range
LIMIT_PART = "the amplification (the small-noise factor)"
PLOTTED_PART = "at the plotted D"


def decide_noise_amplification(
    system: ControlSystem, data: Mapping[str, object], printed: Sequence[str], claim_id: str = ""
) -> Outcome:
    """Decide "about 65 %" for ``system`` from the small-noise limit and the finite-``D`` ratios.

    The deciding reading is the ratio of ``sigma_e`` (the gap between the two curves of
    fig:amplification e, the quantity the paper plots), within half the grid the printed
    number was rounded to (65 % to a multiple of 5 %: +-2.5 %); the ratio of ``sigma_e^2``
    and the narrow tolerance (half the last digit) are reported with their verdicts.  The
    statement has two parts (``LIMIT_PART``, ``PLOTTED_PART``): the small-noise factor, the one
    number the parallel curves share, must be within the tolerance (else refuted, whatever
    the finite-``D`` rows say); the plotted ``D`` show how far it carries.  The
    finite-``D`` ratios are exact for the sphere, Monte Carlo otherwise; Monte Carlo must
    extrapolate to the limit within its 95 % interval widened by its time-step effect.
    """
    setup = printed_setting(printed, claim_id)
    if "amplification" not in setup:
        raise ClaimsError(f"{claim_id}: needs the printed amplification (65\\%)")
    stated = float(setup["amplification"])
    tolerance, narrow = setup["tolerances"]
    n_paths = int(_number(data, "realisations", claim_id))
    factor, exact, squared_factor, limit_method = small_noise_factor(system, setup)
    amplification = factor - 1
    # the exact finite-D spread is the closed form of the paper's sphere (not of another model)
    sphere = shape_parameter(setup["r"]) == 0 and system == swimmer_in_shear()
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
    slack = max(r.ratio_step_effect for r in table.rows if r.diffusion <= FIT_LIMIT * (1 + 1e-9))
    consistent = fit.low - slack <= factor <= fit.high + slack
    details: dict[str, object] = {}
    if exact is not None:
        details["small-noise factor (exact)"] = sp.sstr(exact.factor)
        details["small-noise factor"] = str(sp.N(exact.factor, 20))
    else:
        details["small-noise factor (Lyapunov equation)"] = f"{factor:.12g}"
    details["small-noise amplification"] = f"{amplification:.6f}"
    if exact is not None:
        details["sigma_e^2 / D as D -> 0, with flow"] = sp.sstr(exact.with_flow.spread_coefficient)
        details["sigma_e^2 / D as D -> 0, without flow"] = sp.sstr(
            exact.without_flow.spread_coefficient
        )
    details["effective-diffusion reading (sigma_e^2 ratio - 1)"] = f"{squared_factor - 1:.6f}"
    details["the printed amplification and its tolerances (deciding, narrow)"] = [
        f"{stated:g}",
        f"{tolerance:g}",
        f"{narrow:g}",
    ]
    details["Monte Carlo"] = (
        f"{n_paths} paths per case, time step pi/{STEPS_PER_HALF_PERIOD}, "
        f"95 % paired delta-method intervals, seeds {BASE_SEED} + row index"
    )
    details["extrapolated ratio at D = 0"] = _interval(fit.intercept, fit.low, fit.high)
    details["fitted slope d(ratio)/dD"] = f"{fit.slope:.4f}"
    details["largest time-step effect on the ratio (widens the interval)"] = f"{slack:.3g}"
    finite = {}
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
        if sphere:
            flow = sphere_spread(setting.flow, setting.z0[2], setting.t_end, row.diffusion)
            still = sphere_spread(setting.still, setting.z0[2], setting.t_end, row.diffusion)
            inside = "inside" if r.low <= flow / still <= r.high else "outside"
            details[f"{key}: exact finite-D ratio"] = f"{flow / still:.5f} ({inside} the interval)"
            finite[f"D = {row.diffusion:.0e} (exact)"] = flow / still
        else:
            finite[f"D = {row.diffusion:.0e} (Monte Carlo)"] = r.value
    method = (
        f"{limit_method} and "
        + (
            "exact finite-D sphere spreads (Gauss-Legendre)"
            if sphere
            else "Monte Carlo at finite D"
        )
        + ", cross-checked by Euler-Maruyama Monte Carlo"
    )
    factors = ", ".join(
        f"{_interval(r.ratio.value, r.ratio.low, r.ratio.high, 3)} at D = {r.diffusion:.0e}"
        for r in table.rows
    )
    summary = (
        f"small-noise amplification {100 * amplification:.2f} % "
        f"(factor {factor:.6f}); Monte Carlo factors {factors}, extrapolated to D = 0: "
        f"{_interval(fit.intercept, fit.low, fit.high, 4)}"
    )
    if not consistent:
        return Outcome(
            Verdict.INCONCLUSIVE,
            method,
            f"Monte Carlo does not extrapolate to the small-noise limit: {summary}",
            exact.factor if exact is not None else None,
            {},
            details=details,
        )
    settings = [("D -> 0 (limit)", factor), *finite.items()]

    def cases_for(power: int, tol: float) -> list[Case]:
        name = "sigma_e ratio" if power == 1 else "sigma_e^2 ratio"
        return [
            Case(
                setting,
                f"|{name} - 1 - {stated:g}| within {tol:g}",
                abs(ratio**power - 1 - stated),
                tol,
                "<",
                part=LIMIT_PART if k == 0 else PLOTTED_PART,
            )
            for k, (setting, ratio) in enumerate(settings)
        ]

    details["other reading: sigma_e^2 ratio (an effective diffusion coefficient)"] = other_reading(
        "sigma_e^2 ratio", cases_for(2, tolerance)
    )
    details["narrow tolerance: half a unit in the last printed digit"] = other_reading(
        "narrow", cases_for(1, narrow)
    )
    conclusion = (
        f"the paper prints {100 * stated:g} % (rounded to a multiple of {200 * tolerance:g} %: "
        f"+-{100 * tolerance:g} %); the small-noise value is {100 * amplification:.2f} % as a "
        f"ratio of sigma_e and {100 * (squared_factor - 1):.1f} % as a ratio of sigma_e^2 (an "
        "effective diffusion coefficient); at finite D the ratio of sigma_e gives "
        + ", ".join(f"{100 * (v - 1):.1f} % at {k}" for k, v in finite.items())
    )
    outcome = sweep_outcome(
        cases_for(1, tolerance),
        method,
        details={**details, "summary": summary},
        conclusion=conclusion,
        prefix=f"small-noise amplification {100 * amplification:.2f} %; ",
    )
    return dataclasses.replace(outcome, derived=exact.factor if exact is not None else None)


@check("noise_amplification", reader=_reader)
def noise_amplification(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The paper's model: exact small-noise amplification against the stated 65 %."""
    _reader(claim, printed)
    return decide_noise_amplification(swimmer_in_shear(), claim.data, printed, claim.id)
