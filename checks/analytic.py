"""Checks of the paper's model claims: shape, Faxén laws, the sphere, rotation rate, the
straight reference, the Jeffery period and the noise model (registered in ``analytic.toml``).

Each check re-derives its quantity with the library and decides the printed
statement with :func:`kalman.claims.registry.compare_identity` or an exact argument
spelled out in its docstring.
"""

from __future__ import annotations

from functools import cache

import mpmath
import sympy as sp

from kalman.analysis.jeffery import jeffery_period
from kalman.analysis.linearise import linearise, reference_trajectory
from kalman.claims.parameter_sets import decide_for_every_value, value_set
from kalman.claims.registry import Claim, Outcome, Verdict, check, compare_identity
from kalman.errors import ClaimsError
from kalman.latex.forms import Increment
from kalman.latex.parser import parse_printed
from kalman.systems.canonical import canonical, is_zero
from kalman.systems.faxen import (
    E,
    e,
    faxen_velocities,
    r,
    shape_parameter,
    shear_flow,
    theta,
    u,
)
from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_shear

from .notation import NOTATION, PLAIN_STATES
from .reading import (
    _combine,
    _decide,
    _meanings,
    _need,
    point_of,
    read_formula,
    reference_control,
    with_derived,
)


@check("shape_parameter")
def shape_parameter_check(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """E from r, E from e, and e from r, each compared exactly after substituting r."""
    _need(printed, 3, claim)
    derived_E = shape_parameter(r)
    ecc = sp.sqrt(1 - 1 / r**2)
    read = [read_formula(claim, printed, k).statement for k in range(3)]
    parts = [
        _decide(read[0], E, derived_E, what="E(r)"),
        _decide(read[1], E, derived_E, what="e^2/(2-e^2) at e(r)", at={e: ecc}),
        _decide(read[2], e, ecc, what="e(r)"),
    ]
    return _combine(parts, "shape parameter", derived_E)


@check("faxen_shear")
def faxen_shear(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Faxén integrals evaluated exactly for ``u y e_x``, then eq. (2) in terms of ``E``."""
    _need(printed, 5, claim)
    U_x, omega_z, *motion = (read_formula(claim, printed, k).value for k in range(5))
    vel = faxen_velocities(shear_flow())
    system = swimmer_in_shear()

    def part(value, derived, what, name):
        out = compare_identity(value, derived, what=what)
        return with_derived(out, canonical(derived), name, PLAIN_STATES)

    parts = [
        part(U_x, vel.U[0], "U_x", "U_x"),
        compare_identity(sp.S.Zero, vel.U[1], what="U_y = 0"),
        part(omega_z, vel.omega[2], "omega_z", r"\omega_z"),
    ]
    parts += [
        part(p, d, f"d{s.name}/dt", rf"\dot{{{PLAIN_STATES.token(s)}}}")
        for p, d, s in zip(motion, system.field, system.states)
    ]
    out = _combine(parts, "Faxén shear", sp.ImmutableMatrix(system.field.applyfunc(canonical)))
    return Outcome(
        out.verdict,
        "exact polynomial integration of both Faxén integrals; " + out.method,
        out.reason,
        out.derived,
        out.symbols,
        out.witness,
        details={**out.details, "omega_z (in e)": sp.sstr(vel.omega[2])},
        conclusion=out.conclusion,
    )


@check("sphere_orientation_independent")
def sphere_orientation_independent(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """At every printed ``r``, the Faxén velocities of every built-in flow are free of ``theta``.

    The printed relation on ``r`` is read as a set of aspect ratios
    (:func:`~kalman.claims.parameter_sets.value_set`); a value of it where some
    velocity depends on ``theta`` refutes the statement.
    """
    _need(printed, 1, claim)
    read = value_set(_relation(claim, printed, 0, r), r)
    return decide_for_every_value(read, _sphere_at)


def _relation(claim: Claim, printed: tuple[str, ...], index: int, symbol: sp.Symbol) -> sp.Basic:
    """A printed relation on ``symbol`` (a bare value ``v`` reads as ``symbol = v``)."""
    parsed = parse_printed(printed[index], NOTATION)
    if isinstance(parsed, sp.Expr) and parsed.is_number:
        return sp.Eq(symbol, parsed, evaluate=False)
    return read_formula(claim, printed, index).statement


def _sphere_at(r_value: sp.Expr) -> Outcome:
    """Whether the Faxén velocities of the built-in flows depend on ``theta`` at ``r = r_value``."""
    eccentricity = sp.sqrt(1 - 1 / sp.sympify(r_value) ** 2)
    dependent = []
    for name, make in BUILTIN_FLOWS.items():
        vel = faxen_velocities(make())
        for label, vec in (("U", vel.U), ("omega", vel.omega)):
            for i, comp in enumerate(vec):
                if not is_zero(sp.diff(comp.subs(e, eccentricity), theta)):
                    dependent.append(f"{name}: {label}_{'xyz'[i]}")
    rate = swimmer_in_shear().field[2].subs(E, shape_parameter(sp.sympify(r_value)))
    if dependent:
        return Outcome(
            Verdict.REFUTED,
            "CAS (exact): d/dtheta of the Faxén velocities at the printed r",
            f"velocities depend on theta at r = {r_value}: {', '.join(dependent)}",
            canonical(rate),
            _meanings(rate),
        )
    return Outcome(
        Verdict.CONFIRMED,
        "CAS: d/dtheta of U and omega is exactly 0 for all four built-in flows at the printed r",
        f"at r = {r_value} the flow-induced motion is independent of theta (dtheta/dt = {rate})",
        canonical(rate),
        _meanings(rate),
        details={"flows": sorted(BUILTIN_FLOWS)},
    )


def _second() -> sp.Expr:
    from sympy.physics.units import second

    return second


def _rotation_rate() -> sp.Expr:
    """Rotations per unit time ``1/T`` in ``r`` and ``u``, from the exact Jeffery period."""
    return 1 / jeffery_period(swimmer_in_shear(), {E: shape_parameter(r)})


@check("leishmania_rotation_rate")
def leishmania_rotation_rate(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Rotations per second ``gamma/(2 pi (r + 1/r))`` from the exact Jeffery period.

    The aspect ratio and the shear rate are read from the printed statements
    (``r \\approx 5.49``, ``u = \\SI{100}{\\per\\second}``), not from the data; a
    relation other than ``=`` or ``\\approx`` is read as a set of values
    (:func:`~kalman.claims.parameter_sets.value_set`), and the rate must be
    within the tolerance at every pair of values.
    """
    _need(printed, 2, claim)
    aspect = value_set(_relation(claim, printed, 0, r), r)
    shear = value_set(_relation(claim, printed, 1, u), u, unit=1 / _second())
    formula = _rotation_rate()  # derived once per call, from the model as it is now
    return decide_for_every_value(
        aspect,
        lambda r_value: decide_for_every_value(
            shear, lambda u_value: _rate_at(claim, formula, r_value, u_value)
        ),
    )


def _rate_at(claim: Claim, formula: sp.Expr, aspect: sp.Expr, gamma: sp.Expr) -> Outcome:
    """The rotation rate at one aspect ratio and shear rate against the stated one (40 digits)."""
    data = claim.data
    stated = sp.Rational(str(data["rotations_per_second"]))
    tol = sp.Rational(str(data["relative_tolerance"]))
    rate = sp.N(formula.subs({r: aspect, u: gamma}), 40)
    turning = rate.is_real is not False  # 1/T is imaginary where the discriminant is negative
    with mpmath.workdps(40):
        value = mpmath.mpf(rate if turning else 0)
        rel = abs(value - mpmath.mpf(sp.N(stated, 40))) / mpmath.mpf(sp.N(stated, 40))
    ok = rel <= mpmath.mpf(sp.N(tol, 40))
    text = mpmath.nstr(value, 12)
    return Outcome(
        Verdict.CONFIRMED if ok else Verdict.REFUTED,
        "exact Jeffery period 2 pi (r + 1/r)/|u| of a full turn, evaluated with mpmath at 40 digits",
        f"{text} rotations per second (relative difference {mpmath.nstr(rel, 3)} to {stated})"
        + (
            ""
            if turning
            else ": the Jeffery discriminant is negative there, so the orientation equation "
            "has fixed points and the cell makes no full turn"
        ),
        canonical(formula),
        _meanings(formula),
        details={
            "rotations_per_second": mpmath.nstr(value, 30),
            "period_seconds": mpmath.nstr(1 / value, 30) if value != 0 else "no rotation",
            "half_turns_per_second": mpmath.nstr(2 * value, 30),
        },
        conclusion=""
        if ok
        else "the stated rate is outside the tolerance; the derived rate is given in the details",
    )


@check("straight_reference")
def straight_reference(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The terminating Lie series at ``u_bar = 0`` against the printed line, componentwise."""
    _need(printed, 1, claim)
    line = sp.Matrix(read_formula(claim, printed, 0).value).subs(point_of(claim))
    rest = linearise(swimmer_in_shear(), reference_control(claim))
    derived = reference_trajectory(rest)
    if line.shape != derived.shape:
        return Outcome(
            Verdict.REFUTED,
            "shape comparison",
            f"printed has shape {line.shape}, derived {derived.shape}",
            derived,
            _meanings(derived),
        )
    parts = [
        compare_identity(p, d, what=f"{s.name}(t)")
        for p, d, s in zip(line, derived, rest.system.states)
    ]
    out = _combine(parts, "reference trajectory", derived)
    out = Outcome(
        out.verdict,
        "exact: the Lie series of each state terminates (closed form); " + out.method,
        out.reason,
        derived,
        _meanings(derived),
        out.witness,
        details=out.details,
    )
    return with_derived(out, derived, r"\bar{\vec{z}}(t)")


@cache
@check("jeffery_period_monotone")
def jeffery_period_monotone(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """dT/de of the exact Jeffery period is ``> 0`` on ``0 < e < 1``."""
    period_r = jeffery_period(swimmer_in_shear(), {E: shape_parameter(r)})
    period_e = sp.simplify(period_r.subs(r, 1 / sp.sqrt(1 - e**2)))
    slope = sp.factor(sp.simplify(sp.diff(period_e, e)))
    # e in (0, 1): write e = 1/(1 + s) with s > 0, |u| = w > 0, so positivity is an assumption query
    s, w = sp.Symbol("s", positive=True), sp.Symbol("w", positive=True)
    positive = sp.simplify(slope.subs({e: 1 / (1 + s), u: w})).is_positive
    verdict = Verdict.CONFIRMED if positive else Verdict.INCONCLUSIVE
    return Outcome(
        verdict,
        "exact antiderivative of the Jeffery equation; sign of dT/de by SymPy's assumptions with "
        "e = 1/(1+s), s > 0",
        f"T = {sp.sstr(period_r)}; dT/de = {sp.sstr(slope)} > 0 on (0, 1)"
        if positive
        else "could not decide the sign of dT/de",
        period_e,
        _meanings(period_e),
        details={"period in r": sp.sstr(period_r), "dT/de": sp.sstr(slope)},
    )


def _sde_terms(text: str, claim: Claim) -> tuple[sp.Symbol, sp.Expr, sp.Expr]:
    """State, drift and diffusion of a printed ``d X = a dt + b dW_t``, read term by term."""
    parsed = parse_printed(text, NOTATION)
    time, wiener = NOTATION.symbol("t"), NOTATION.symbol("W_t")
    if isinstance(parsed, sp.Ne):  # read as the equation it denies (the caller decides the '\\neq')
        parsed = sp.Eq(parsed.lhs, parsed.rhs, evaluate=False)
    if isinstance(parsed, sp.Eq) and isinstance(parsed.rhs, Increment):  # a dt + b dW = d X
        parsed = parsed.reversed
    if not (isinstance(parsed, sp.Eq) and isinstance(parsed.lhs, Increment)):
        raise ClaimsError(f"{claim.id}: expects 'd X = a dt + b dW_t'")
    rhs = sp.expand(parsed.rhs)
    drift = rhs.coeff(Increment(time))
    diffusion = rhs.coeff(Increment(wiener))
    rest = canonical(rhs - drift * Increment(time) - diffusion * Increment(wiener))
    if rest != 0 or drift.has(Increment) or diffusion.has(Increment):
        raise ClaimsError(f"{claim.id}: expects 'd X = a dt + b dW_t', with no other terms")
    return parsed.lhs.args[0], canonical(drift), diffusion


@check("ito_stratonovich")
def ito_stratonovich(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The printed SDE read term by term: its drift against the model, its correction exactly 0.

    The increment on the left must be that of a state of the model; the drift
    (coefficient of ``dt``) must equal that state's rate in the model at the
    same control; the Stratonovich-to-Ito correction ``b db/dX / 2`` of the
    diffusion (coefficient of ``dW_t``) must vanish exactly.
    """
    _need(printed, 1, claim)
    read_formula(claim, printed, 0)  # refused if it says nothing about the orientation
    state, drift, diffusion = _sde_terms(printed[0], claim)
    system = swimmer_in_shear()
    if state not in system.states:
        raise ClaimsError(f"{claim.id}: the increment d{state} is not of a state of the model")
    rate = system.field[list(system.states).index(state)]
    drift_outcome = compare_identity(
        drift, rate, what=f"drift of d{state}", symbols=_meanings(rate)
    )
    drift_outcome = with_derived(drift_outcome, canonical(rate), "drift", PLAIN_STATES)
    if isinstance(parse_printed(printed[0], NOTATION), sp.Ne):
        denied = drift_outcome.verdict == Verdict.CONFIRMED
        return Outcome(
            Verdict.REFUTED if denied else Verdict.INCONCLUSIVE,
            "CAS: the drift of the printed equation against the model's rate",
            f"the printed '\\neq' denies d{state} = a dt + b dW_t, whose drift is the model's "
            "own rate, so the model does follow it"
            if denied
            else f"the printed '\\neq' denies an equation the model does not follow "
            f"({drift_outcome.reason}); it states no Ito or Stratonovich reading",
            rate,
            _meanings(rate),
        )
    if drift_outcome.verdict != Verdict.CONFIRMED:
        return drift_outcome
    correction = sp.simplify(sp.expand_trig(diffusion * sp.diff(diffusion, state) / 2))
    if correction == 0:
        return Outcome(
            Verdict.CONFIRMED,
            "CAS: Stratonovich-to-Ito drift correction (1/2) b(theta) b'(theta)",
            f"{drift_outcome.reason}; the correction is exactly 0: both readings give the same process",
            correction,
            {},
            details={"drift": sp.sstr(canonical(drift)), "diffusion": sp.sstr(diffusion)},
        )
    return Outcome(
        Verdict.REFUTED,
        "CAS: Stratonovich-to-Ito drift correction (1/2) b(theta) b'(theta)",
        f"the correction is {sp.sstr(correction)}, not 0",
        correction,
        _meanings(correction),
    )
