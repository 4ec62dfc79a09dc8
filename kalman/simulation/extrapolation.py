"""A Gragg--Bulirsch--Stoer extrapolation integrator written on mpmath: :func:`simulate_mpmath`.

It is the independent, high-precision reference for
:func:`kalman.simulation.simulate.simulate` (SciPy): the two share nothing
beyond the symbolic field and the input checks of
:mod:`kalman.simulation.trajectory`.  Like SciPy's, it integrates segment by
segment between control discontinuities.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from itertools import pairwise
from typing import Literal

import mpmath
import numpy as np

from kalman.codegen.scalar_functions import mpfr_number
from kalman.errors import KalmanError, ModelError, ParameterError
from kalman.simulation.controls import Control, PiecewiseConstant, controls_for
from kalman.simulation.trajectory import (
    Trajectory,
    check_output_size,
    checked_system,
    initial_state,
    lambdified_field,
    output_times,
    segment_ends,
    split_outputs,
    time_span,
)
from kalman.systems.system import ControlSystem

__all__ = ["GUARD_DIGITS", "MAX_COLUMNS", "MAX_DPS", "simulate_mpmath"]

#: Largest number of columns of the extrapolation table in :func:`simulate_mpmath`.
MAX_COLUMNS = 12

#: Extra decimal digits carried internally by :func:`simulate_mpmath`.
GUARD_DIGITS = 10

#: Largest ``dps`` accepted by :func:`simulate_mpmath` (the cost grows faster than ``dps**2``).
MAX_DPS = 1000


@cache
def _factor_at(n: int, k: int, precision: int, rounding: str) -> mpmath.mpf:
    """``(n / (n - 2 k))**2 - 1`` in the current context, whose precision and rounding are
    the key (the same operations at the same precision give the same ``mpf``)."""
    return (mpmath.mpf(n) / (n - 2 * k)) ** 2 - 1


def _neville_factor(n: int, k: int) -> mpmath.mpf:
    """``(n / (n - 2 k))**2 - 1`` at the working precision, computed once per precision."""
    return _factor_at(n, k, *mpmath.mp._prec_rounding)


@dataclass(frozen=True)
class _Arithmetic:
    """The numbers of one run: ``number`` builds one (from an int, float, string or, for
    mpmath, an ``mpf``), at the binary precision ``prec`` of the context the run is in."""

    number: Callable[[object], object]
    prec: int
    neville: Callable[[int, int], object]


def _mpmath_arithmetic() -> _Arithmetic:
    """mpmath's ``mpf`` at the current context's precision."""
    return _Arithmetic(mpmath.mpf, mpmath.mp.prec, _neville_factor)


@cache
def _gmpy2():
    """gmpy2, or ``None`` where it is not installed."""
    try:
        import gmpy2
    except ImportError:
        return None
    return gmpy2


@cache
def _mpfr_neville(prec: int) -> dict[tuple[int, int], object]:
    """The factors ``(n / (n - 2 k))**2 - 1`` of the table, in MPFR at ``prec`` bits."""
    gmpy2 = _gmpy2()
    with _mpfr_context(prec):
        return {
            (2 * j, k): (gmpy2.mpfr(2 * j) / (2 * j - 2 * k)) ** 2 - 1
            for j in range(1, MAX_COLUMNS + 1)
            for k in range(1, j)
        }


def _mpfr_context(prec: int):
    """A fresh MPFR context at ``prec`` bits (not the caller's: its rounding, exponent range and
    traps), rounding to nearest, in which an invalid operation (a square root or logarithm
    of a negative number, where mpmath goes complex), a division by zero and an overflow
    raise instead of giving ``nan`` or ``inf``: the run is then made in mpmath."""
    gmpy2 = _gmpy2()
    return gmpy2.context(precision=prec, trap_invalid=True, trap_divzero=True, trap_overflow=True)


def _to_mpfr(value: mpmath.mpf):
    """``value`` as an MPFR number, rounded to nearest at the context's precision (as ``+value``
    rounds an ``mpf`` in mpmath)."""
    if not mpmath.isfinite(value):
        raise ValueError("not a finite number")  # the run is then made in mpmath
    return mpfr_number(value._mpf_)


def _to_mpf(value) -> mpmath.mpf:
    """An MPFR number as the ``mpf`` of the same value (exactly, in a context of at least
    its precision)."""
    man, exp = value.as_mantissa_exp()
    return mpmath.mpf((int(man), int(exp)))


def _extrapolated_step(
    rate: Callable[[mpmath.mpf, list], list],
    t: mpmath.mpf,
    z: list,
    f0: list,
    H: mpmath.mpf,
    tol: mpmath.mpf,
    neville: Callable[[int, int], object],
) -> tuple[list | None, int]:
    """One Gragg--Bulirsch--Stoer step of length ``H`` from ``(t, z)``.

    The modified midpoint rule with ``n_j = 2 j`` substeps and Gragg's
    smoothing has an error expansion in even powers of ``H / n_j``; the
    Aitken--Neville table extrapolates it to ``h -> 0``.  Returns the most
    extrapolated value and its column once two successive diagonal entries
    agree to ``tol`` (relative to ``1 + |z|``), else ``(None, MAX_COLUMNS)``.
    ``neville(n, k)`` is the factor of the table in the arithmetic of the run.
    """
    rows: list[list[list]] = []
    for j in range(1, MAX_COLUMNS + 1):
        n = 2 * j
        h = H / n
        twice = 2 * h  # the same rounding as ``2 * h * b`` evaluated left to right
        previous = z
        current = [a + h * b for a, b in zip(z, f0, strict=True)]
        for m in range(1, n):
            slope = rate(t + m * h, current)
            advanced = [a + twice * b for a, b in zip(previous, slope, strict=True)]
            previous, current = current, advanced
        slope = rate(t + H, current)
        row = [[(a + b + h * c) / 2 for a, b, c in zip(current, previous, slope, strict=True)]]
        for k in range(1, j):
            factor = neville(n, k)
            pairs = zip(row[k - 1], rows[-1][k - 1], strict=True)
            row.append([a + (a - b) / factor for a, b in pairs])
        rows.append(row)
        if j >= 2:
            error = max(abs(a - b) / (1 + abs(a)) for a, b in zip(row[-1], row[-2], strict=True))
            if error <= tol:
                return row[-1], j
    return None, MAX_COLUMNS


def _integrate_segment_mp(
    rate: Callable[[mpmath.mpf, list], list],
    a: mpmath.mpf,
    z: list,
    stops: list,
    tol: mpmath.mpf,
    step: mpmath.mpf,
    arithmetic: _Arithmetic,
) -> tuple[list[list], mpmath.mpf]:
    """States at each of ``stops`` (increasing, the last is the segment end); also the next step."""
    t, out = a, []
    number = arithmetic.number
    smallest = (stops[-1] - a) * number(2) ** (-arithmetic.prec // 2)
    for stop in stops:
        while t < stop:
            h = min(step, stop - t)
            new, column = _extrapolated_step(rate, t, z, rate(t, z), h, tol, arithmetic.neville)
            if new is None:
                step = h / 2
                if step < smallest:
                    raise KalmanError(f"simulate_mpmath: step size underflow at t = {t}")
                continue
            t = stop if h == stop - t else t + h
            z = new
            if column <= MAX_COLUMNS // 2:
                step = max(step, 2 * h)
            elif column >= MAX_COLUMNS - 2:
                step = h * number("0.6")
        out.append(z)
    return out, step


def _segment_rate(
    raw: Callable,
    controls: tuple[Control, ...],
    p: list,
    a: mpmath.mpf,
    b: mpmath.mpf,
) -> Callable[[mpmath.mpf, list], list]:
    """``z -> f(t, z, u(t))`` with ``u`` taken from the interior of ``[a, b]``."""
    scale = max(abs(a), abs(b), b - a)
    nudge = min((b - a) / 4, scale * mpmath.mpf(2) ** (8 - mpmath.mp.prec))
    lo, hi = a + nudge, b - nudge
    midpoint = (a + b) / 2
    for c in controls:
        try:
            mpmath.mpf(c(midpoint))
        except (TypeError, AttributeError, ValueError):
            raise ModelError(
                "control: must accept an mpmath.mpf time for simulate_mpmath "
                "(use mpmath functions in SmoothControl)"
            ) from None

    if all(isinstance(c, PiecewiseConstant) for c in controls):
        # constant inside the segment (segments end at the breaks): evaluated once
        values = [mpmath.mpf(c(midpoint)) for c in controls]
        return lambda t, z: raw(t, z, values, p)

    def rate(t: mpmath.mpf, z: list) -> list:
        inside = min(max(t, lo), hi)
        return raw(t, z, [mpmath.mpf(c(inside)) for c in controls], p)

    return rate


def _samples(
    rates: Callable, z: list, ends: list, times: np.ndarray, dps: int, arithmetic: _Arithmetic
) -> list[list]:
    """The states at ``times``, segment by segment between ``ends`` (``rates(a, b)`` is the
    rate inside ``[a, b]``), in ``arithmetic``, inside the run's context."""
    number = arithmetic.number
    tol = number(10) ** (-(dps + 3))
    step = number(min(ends[-1] - ends[0], 1.0))
    samples = []
    for (a, b), out_times in zip(pairwise(ends), split_outputs(times, ends), strict=True):
        a_n, b_n = number(a), number(b)
        rate = rates(a_n, b_n)
        stops = sorted(set([number(s) for s in out_times if s > a] + [b_n]))
        states, step = _integrate_segment_mp(rate, a_n, z, stops, tol, step, arithmetic)
        at = dict(zip(stops, states, strict=True))
        for s in out_times:
            samples.append(z if s == a else at[number(s)])
        z = states[-1]
    return samples


def _mpfr_samples(
    system: ControlSystem,
    controls: tuple[Control, ...],
    entries: Sequence,
    values: Sequence[float],
    ends: list,
    times: np.ndarray,
    dps: int,
) -> list[list] | None:
    """:func:`_samples` in MPFR (gmpy2) at the precision mpmath would work at, as ``mpf``.

    ``None`` (the run is then made in mpmath) without gmpy2, for a control that is not
    piecewise constant, where the field uses a name the ``mpfr`` backend lacks, and where
    anything fails: an operation whose result is not a finite real number raises in the
    context of :func:`_mpfr_context`, and a step that underflows raises; mpmath's own run
    then decides what happens (so a failing run is made twice).
    """
    gmpy2 = _gmpy2()
    if gmpy2 is None or not all(isinstance(c, PiecewiseConstant) for c in controls):
        return None
    prec = mpmath.libmp.dps_to_prec(dps + GUARD_DIGITS)
    try:
        raw = lambdified_field(system, "mpfr")
        with mpmath.workdps(dps + GUARD_DIGITS):  # the inputs as the mpmath run rounds them
            z_mp = [v if isinstance(v, mpmath.mpf) else mpmath.mpf(float(v)) for v in entries]
            z_mp = [+v for v in z_mp]
            inputs = {
                (a, b): [mpmath.mpf(c((mpmath.mpf(a) + mpmath.mpf(b)) / 2)) for c in controls]
                for a, b in pairwise(ends)
            }
        with _mpfr_context(prec):
            z = [_to_mpfr(v) for v in z_mp]
            p = [gmpy2.mpfr(float(v)) for v in values]
            known = {(gmpy2.mpfr(a), gmpy2.mpfr(b)): [_to_mpfr(v) for v in u]
                     for (a, b), u in inputs.items()}  # fmt: skip

            def rates(a, b) -> Callable:
                u = known[(a, b)]
                return lambda t, z: raw(t, z, u, p)

            table = _mpfr_neville(prec)
            arithmetic = _Arithmetic(gmpy2.mpfr, prec, lambda n, k: table[(n, k)])
            samples = _samples(rates, z, ends, times, dps, arithmetic)
        with mpmath.workprec(prec):  # exact: the values have ``prec`` bits
            return [[_to_mpf(v) for v in row] for row in samples]
    except Exception:  # noqa: BLE001 - the mpmath run decides what a failure is
        return None


def simulate_mpmath(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    dps: int = 30,
    t_eval: Sequence[float] | np.ndarray | None = None,
    arithmetic: Literal["mpmath", "mpfr"] = "mpmath",
) -> Trajectory:
    """Integrate ``dz/dt = f(z, u(t))`` in ``dps``-digit arithmetic with mpmath.

    An adaptive Gragg--Bulirsch--Stoer extrapolation (modified midpoint rule,
    step sequence ``2, 4, 6, ...``, up to :data:`MAX_COLUMNS` columns) is run
    with :data:`GUARD_DIGITS` extra digits; a step is accepted when the last two
    extrapolants agree to ``10**-(dps + 3)`` and halved otherwise.  The scheme
    shares nothing with :func:`simulate` beyond the symbolic field.

    Parameters
    ----------
    system, control, z0, t_span, parameters
        As for :func:`simulate`; entries of ``z0`` that are ``mpmath.mpf`` are
        used at full precision, other numbers through ``float``.
    dps : int
        Decimal digits of the result (from 5 to :data:`MAX_DPS`).
    t_eval : array_like, optional
        Output times (strictly increasing, inside ``t_span``); by default the
        segment ends only, to keep the cost low.
    arithmetic : {"mpmath", "mpfr"}
        ``"mpfr"`` runs the same scheme, at the same binary precision, on gmpy2's MPFR
        numbers (3.3 to 3.7 times faster on the swimmer's arcs).  Their operations are
        rounded as mpmath's; their elementary functions are correctly rounded and
        mpmath's accurate to about an ulp, so a function value may differ in its last
        bit, which the guard digits absorb: the results were the same ``mpf`` values in
        every case tested, but that is not guaranteed.  It falls back to mpmath without
        gmpy2, for a control that is not piecewise constant, for a field using a name
        outside :data:`kalman.codegen.scalar_functions.MPFR_FUNCTIONS` (``pi``, ``e``),
        and wherever a value is not a finite real number.

    Returns
    -------
    Trajectory
        With ``z`` an object array of ``mpmath.mpf`` at ``dps`` digits and
        float times (which are exact binary fractions).
    """
    system = checked_system(system)
    controls = controls_for(system, control)
    entries = initial_state(system, z0)
    t0, tf = time_span(t_span)
    if isinstance(dps, bool) or not isinstance(dps, int) or not 5 <= dps <= MAX_DPS:
        raise ParameterError(f"dps: must be an integer from 5 to {MAX_DPS}, got {dps!r}")
    if arithmetic not in ("mpmath", "mpfr"):
        raise ParameterError(f"arithmetic: must be 'mpmath' or 'mpfr', got {arithmetic!r}")
    values = system.parameter_values(parameters)
    ends = segment_ends(controls, t0, tf)
    times = np.asarray(ends) if t_eval is None else output_times(t_eval, t0, tf)
    # an mpf holds a Python integer mantissa of about dps / 2.4 bytes plus ~200 bytes of objects
    check_output_size(len(times), system.dimension, 200 + dps // 2, "an mpmath trajectory")
    samples = None
    if arithmetic == "mpfr":
        samples = _mpfr_samples(system, controls, entries, values, ends, times, dps)
    if samples is None:
        raw = lambdified_field(system, "mpmath")
        with mpmath.workdps(dps + GUARD_DIGITS):
            z = [v if isinstance(v, mpmath.mpf) else mpmath.mpf(float(v)) for v in entries]
            z = [+v for v in z]
            p = [mpmath.mpf(v) for v in values]

            def rates(a: mpmath.mpf, b: mpmath.mpf) -> Callable:
                return _segment_rate(raw, controls, p, a, b)

            samples = _samples(rates, z, ends, times, dps, _mpmath_arithmetic())
    with mpmath.workdps(dps):
        rounded = [[+v for v in row] for row in samples]
    z_out = np.empty((len(rounded), system.dimension), dtype=object)
    for i, row in enumerate(rounded):
        z_out[i, :] = row
    return Trajectory(
        t=np.asarray(times, dtype=float),
        z=z_out,
        names=tuple(s.name for s in system.states),
        restarts=ends[1:-1],
    )
