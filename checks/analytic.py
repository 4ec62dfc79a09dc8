"""Checks of the paper's analytic claims (registered in ``analytic.toml``).

Each check re-derives its quantity with the library and decides the printed
statement with :func:`kalman.claims.registry.compare_identity` or an exact argument
spelled out in its docstring.
"""

from __future__ import annotations

import re
from dataclasses import replace
from functools import cache

import mpmath
import sympy as sp

from kalman.analysis.controllability import (
    kalman_determinant,
    kalman_rank,
    partial_kalman_determinant,
    partial_kalman_matrix,
    silverman_meadows,
)
from kalman.analysis.faxen import (
    E,
    e,
    faxen_velocities,
    r,
    shape_parameter,
    shear_flow,
    theta,
    u,
    y,
)
from kalman.analysis.jeffery import jeffery_period
from kalman.analysis.linearise import along_reference, linearise, reference_trajectory, u_bar
from kalman.analysis.pontryagin import hamiltonian, p0, singular_control
from kalman.claims.registry import (
    Claim,
    ClaimsError,
    Outcome,
    Verdict,
    Witness,
    check,
    compare_identity,
)
from kalman.export.forms import Approximately, Increment
from kalman.export.latex import parse_printed
from kalman.systems.canonical import canonical, is_zero
from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_shear

from .notation import PAPER, SYMBOL_MEANINGS, theta_bar_0, y_bar_0

C = sp.Symbol("C", real=True)  # stands for cos(2 theta) in positivity arguments


def _meanings(expr: object) -> dict[str, str]:
    if not isinstance(expr, sp.Basic):
        return {}
    return {s.name: SYMBOL_MEANINGS.get(s.name, "") for s in expr.free_symbols}


def _expr(text: str) -> sp.Expr:
    """Parse a printed formula; an equation ``lhs = rhs`` gives ``rhs`` (its lhs is a name)."""
    parsed = parse_printed(text, PAPER)
    if isinstance(parsed, sp.Equality):
        return parsed.rhs
    return parsed


def _need(printed: tuple[str, ...], count: int, claim: Claim) -> None:
    if len(printed) != count:
        raise ClaimsError(f"{claim.id}: expects {count} printed formula(s), got {len(printed)}")


def _combine(outcomes: list[Outcome], what: str, derived: object) -> Outcome:
    """The weakest verdict of several sub-comparisons, with their reasons."""
    order = [
        Verdict.REFUTED,
        Verdict.INCONCLUSIVE,
        Verdict.EVIDENCE,
        Verdict.CONFIRMED_UP_TO_CONVENTION,
        Verdict.CONFIRMED,
    ]
    worst = min(outcomes, key=lambda o: order.index(o.verdict))
    details = {f"part {i + 1}": o.reason for i, o in enumerate(outcomes)}
    for o in outcomes:
        details.update(o.details)
    return Outcome(
        worst.verdict,
        worst.method,
        f"{what}: {worst.reason}"
        if worst.verdict != Verdict.CONFIRMED
        else f"{what}: all parts equal",
        derived,
        _meanings(derived),
        witness=worst.witness,
        details=details,
        conclusion=worst.conclusion,
    )


@cache
def _shear_linearisation():
    return linearise(swimmer_in_shear())


@cache
def _delta() -> sp.Expr:
    return kalman_determinant(_shear_linearisation())


@check("shape_parameter")
def shape_parameter_check(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """E from r, E from e, and e from r, each compared exactly after substituting r."""
    _need(printed, 3, claim)
    E_of_r, E_of_e, e_of_r = (_expr(p) for p in printed)
    derived_E = shape_parameter(r)
    ecc = sp.sqrt(1 - 1 / r**2)
    parts = [
        compare_identity(E_of_r, derived_E, what="E(r)"),
        compare_identity(E_of_e.subs(e, ecc), derived_E, what="e^2/(2-e^2) at e(r)"),
        compare_identity(e_of_r, ecc, what="e(r)"),
    ]
    return _combine(parts, "shape parameter", derived_E)


@check("faxen_shear")
def faxen_shear(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Faxén integrals evaluated exactly for ``u y e_x``, then eq. (2) in terms of ``E``."""
    _need(printed, 5, claim)
    U_x, omega_z, *motion = (_expr(p) for p in printed)
    vel = faxen_velocities(shear_flow())
    system = swimmer_in_shear()
    parts = [
        compare_identity(U_x, vel.U[0], what="U_x"),
        compare_identity(sp.S.Zero, vel.U[1], what="U_y = 0"),
        compare_identity(omega_z, vel.omega[2], what="omega_z"),
    ]
    parts += [
        compare_identity(p, d, what=f"d{s.name}/dt")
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
    """At the printed ``r``, the Faxén velocities of every built-in flow are free of ``theta``."""
    _need(printed, 1, claim)
    value = parse_printed(printed[0], PAPER)
    r_value = value.rhs if isinstance(value, sp.Equality) else value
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
            "CAS: d/dtheta of the Faxén velocities at the printed r",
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


def _printed_value(text: str, symbol: sp.Symbol, claim: Claim, unit: sp.Expr = sp.S.One) -> sp.Expr:
    """The number ``v`` of a printed ``symbol = v`` or ``symbol \\approx v`` (in ``unit``)."""
    parsed = parse_printed(text, PAPER)
    if not isinstance(parsed, sp.Eq | Approximately) or parsed.lhs != symbol:
        raise ClaimsError(f"{claim.id}: expects '{symbol} = value' or '{symbol} \\approx value'")
    value = sp.simplify(parsed.rhs / unit)
    if not value.is_number or not value.is_positive:
        raise ClaimsError(f"{claim.id}: {text!r} does not give a positive number in {unit}")
    return value


@check("leishmania_rotation_rate")
def leishmania_rotation_rate(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Rotations per second ``gamma/(2 pi (r + 1/r))`` from the exact Jeffery period.

    The aspect ratio and the shear rate are read from the printed statements
    (``r \\approx 5.49``, ``u = \\SI{100}{\\per\\second}``), not from the data.
    """
    _need(printed, 2, claim)
    data = claim.data
    aspect = _printed_value(printed[0], r, claim)
    gamma = _printed_value(printed[1], u, claim, unit=1 / _second())
    stated = sp.Rational(str(data["rotations_per_second"]))
    tol = sp.Rational(str(data["relative_tolerance"]))
    period = jeffery_period()
    T = period.subs({r: aspect, u: gamma})
    rate = 1 / T
    with mpmath.workdps(40):
        value = mpmath.mpf(sp.N(rate, 40))
        rel = abs(value - mpmath.mpf(sp.N(stated, 40))) / mpmath.mpf(sp.N(stated, 40))
    ok = rel <= mpmath.mpf(sp.N(tol, 40))
    text = mpmath.nstr(value, 12)
    return Outcome(
        Verdict.CONFIRMED if ok else Verdict.REFUTED,
        "exact Jeffery period 2 pi (r + 1/r)/|u| of a full turn, evaluated with mpmath",
        f"{text} rotations per second (relative difference {mpmath.nstr(rel, 3)} to {stated})",
        canonical(1 / period),
        _meanings(period),
        details={
            "rotations_per_second": mpmath.nstr(value, 30),
            "period_seconds": mpmath.nstr(1 / value, 30),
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
    line = sp.Matrix(_expr(printed[0]))
    rest = linearise(swimmer_in_shear(), 0)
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
    return Outcome(
        out.verdict,
        "exact: the Lie series of each state terminates (closed form); " + out.method,
        out.reason,
        derived,
        _meanings(derived),
        out.witness,
        details=out.details,
    )


def _recursion_sign(text: str) -> int:
    """+1 for ``dot{B} - A B``, -1 for ``dot{B} + A B``, from a printed definition."""
    body = "".join(text.split("=", 1)[-1].split())
    match = re.fullmatch(r"\\dot\{B(?:_\d)?\}([+-])AB(?:_\d)?", body)
    if match is None:
        raise ClaimsError(f"kalman-criterion: cannot read the recursion {text!r}")
    return 1 if match.group(1) == "-" else -1


@check("kalman_criterion")
def kalman_criterion(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The rank test with the printed recursion, against exact controllability.

    Test case 1, a system where the sign matters: ``A = [[0, 1], [0, 0]]``,
    ``B = (t, 1)``; ``x1 - t x2`` is conserved, so it is not controllable.
    Test case 2, the paper's swimmer: at ``u_bar = 0`` every ``B_k`` with
    ``k >= 2`` vanishes (so, the data being analytic, the reachable space
    has dimension 2: not controllable); at ``u_bar != 0`` ``Delta`` never
    vanishes (see ``full-controllability-nonzero-shear``).
    """
    _need(printed, 2, claim)
    signs = {_recursion_sign(p) for p in printed}
    if len(signs) != 1:
        raise ClaimsError("kalman-criterion: the two printed recursions use different signs")
    sign = signs.pop()
    t = sp.Symbol("t", real=True)
    A = sp.Matrix([[0, 1], [0, 0]])
    B = sp.Matrix([t, 1])
    seq = [B]
    for _ in range(3):
        seq.append(sp.diff(seq[-1], t) - sign * A * seq[-1])
    rank_claimed = kalman_rank(sp.Matrix.hstack(*seq[:2])).rank
    # x1 - t x2 is conserved iff (1, -t) B = 0 and d/dt(1, -t) + (1, -t) A = 0.
    row = sp.Matrix([[1, -t]])
    is_conserved = sp.simplify(row * B)[0] == 0 and sp.simplify(row.diff(t) + row * A) == sp.zeros(
        1, 2
    )
    if rank_claimed == 2 and is_conserved:
        return Outcome(
            Verdict.REFUTED,
            "exact counterexample: rank test with the printed recursion vs a conserved quantity",
            "with this recursion the test calls a non-controllable system controllable",
            sp.ImmutableMatrix(sp.Matrix.hstack(*seq[:2])),
            {"t": "time"},
            conclusion="the correct recursion is B_{k+1} = dB_k/dt - A B_k",
        )
    rest = linearise(swimmer_in_shear(), 0)
    higher = silverman_meadows(rest, 4)[2:]
    vanish = all(b == sp.zeros(3, 1) for b in higher)
    delta = _delta()
    nonvanishing = _delta_never_zero(delta)
    decided = vanish and nonvanishing
    return Outcome(
        Verdict.CONFIRMED if decided else Verdict.INCONCLUSIVE,
        "theorem (Silverman & Meadows; Chang) + CAS: B_k = 0 for k >= 2 at u_bar = 0; Delta != 0 at u_bar != 0",
        "holds as stated for analytic data (true here); for merely smooth data only 'if' holds"
        if decided
        else "could not decide the paper's two cases",
        delta,
        _meanings(delta),
        assumptions=(
            "the reference pair is real-analytic (the field is polynomial in y, trigonometric in theta, u_bar constant)",
        ),
        details={
            "sufficiency": "rank (B | B1 | B2) = 3 at one t implies controllability for C^2 data",
            "necessity": "for analytic data, rank < 3 for all t implies B_k in a fixed proper "
            "span for all k, so not controllable; for smooth data it can fail (B = bump "
            "functions with disjoint supports)",
            "u_bar = 0: B_2, B_3, B_4": [sp.sstr(b.T) for b in higher],
            "u_bar != 0: Delta": sp.sstr(delta),
            "u_bar != 0: Delta has no zero for 0 <= E < 1": nonvanishing,
            "sign check": "the recursion's sign was tested on A = [[0,1],[0,0]], B = (t, 1)",
        },
    )


def _delta_never_zero(delta: sp.Expr) -> bool:
    """Exact: for u_bar != 0 and 0 <= E < 1, every factor of Delta is non-zero for all theta.

    Delta is a polynomial in ``C = cos 2 theta`` (``cos 4 theta = 2 C^2 - 1``);
    each factor is shown to have no zero on ``0 <= E < 1, -1 <= C <= 1``.
    """
    in_C = sp.expand(delta.subs({sp.cos(4 * theta): 2 * C**2 - 1, sp.cos(2 * theta): C}))
    if in_C.has(theta):
        return False
    _, factors = sp.factor_list(in_C)
    return all(f == u_bar or _nonzero_on_domain(f) for f, _ in factors)


def _no_root_in_shape_range(poly: sp.Expr) -> bool:
    """A polynomial in ``E`` alone has constant non-zero sign on ``[0, 1)``."""
    roots = sp.Poly(poly, E).real_roots()
    return all(not (0 <= rt < 1) for rt in roots) and poly.subs(E, sp.Rational(1, 2)) != 0


def _nonzero_on_domain(factor: sp.Expr) -> bool:
    """Exact: ``factor(E, C)`` has no zero on ``0 <= E < 1, -1 <= C <= 1``.

    Constant in ``C``: its real roots in ``E``.  Linear in ``C``: it is monotone
    in ``C``, so it suffices that both ends ``C = -1, 1`` keep one sign on
    ``[0, 1)``.  Otherwise: a positive (or negative) lower bound by exact
    rational interval bisection on the closed box, which proves more.
    """
    degree = sp.Poly(factor, C).degree()
    if degree == 0:
        return _no_root_in_shape_range(factor)
    if degree == 1:
        ends = [sp.expand(factor.subs(C, c)) for c in (-1, 1)]
        signs = {sp.sign(end.subs(E, sp.Rational(1, 2))) for end in ends}
        return all(_no_root_in_shape_range(end) for end in ends) and len(signs) == 1
    return _positive_on_box(factor) or _positive_on_box(-factor)


def _positive_on_box(poly: sp.Expr, depth: int = 12) -> bool:
    """Prove ``poly(E, C) > 0`` on ``[0, 1] x [-1, 1]`` by exact interval bisection.

    Each monomial is bounded below on a rational sub-box exactly; a positive
    sum of lower bounds on every sub-box proves positivity.
    """
    p = sp.Poly(sp.expand(poly), E, C)

    def lower(e_lo, e_hi, c_lo, c_hi) -> sp.Rational:
        total = sp.S.Zero
        for (i, j), coeff in p.terms():
            e_rng = sorted([e_lo**i, e_hi**i])
            c_vals = [c_lo**j, c_hi**j] + ([0] if j % 2 == 0 and c_lo < 0 < c_hi else [])
            c_rng = (min(c_vals), max(c_vals))
            total += min(coeff * a * b for a in e_rng for b in c_rng)
        return total

    boxes = [(sp.S.Zero, sp.S.One, -sp.S.One, sp.S.One, 0)]
    while boxes:
        e_lo, e_hi, c_lo, c_hi, level = boxes.pop()
        if lower(e_lo, e_hi, c_lo, c_hi) > 0:
            continue
        if level >= depth:
            return False
        e_mid, c_mid = (e_lo + e_hi) / 2, (c_lo + c_hi) / 2
        boxes += [
            (e_lo, e_mid, c_lo, c_mid, level + 1),
            (e_mid, e_hi, c_lo, c_mid, level + 1),
            (e_lo, e_mid, c_mid, c_hi, level + 1),
            (e_mid, e_hi, c_mid, c_hi, level + 1),
        ]
    return True


def _determinant_conclusion(printed: sp.Expr, derived: sp.Expr, zero_free: bool | None) -> str:
    """Sentences on what survives a wrong printed determinant, each from a computed predicate."""
    facts = []
    if is_zero(printed + derived):
        facts.append(
            "the printed determinant is the negative of the derived one, a sign the paper's own "
            "definitions (B_{k+1} = dB_k/dt - A B_k, columns in the order B, B_1, ...) fix; "
            "the zero set, and so every controllability conclusion drawn from it, is unchanged"
        )
    if zero_free is not None and not derived.has(y):
        facts.append("the derived determinant does not depend on y")
    if zero_free is True:
        facts.append(
            "it has no zero for u_bar != 0 and 0 <= E < 1 (exact proof), so local "
            "controllability for u_bar != 0 survives, at every time"
        )
    elif zero_free is False:
        facts.append("no proof was found that it has no zero for u_bar != 0")
    return "; ".join(facts)


@check("kalman_det_full")
def kalman_det_full(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Delta = det(B | B1 | B2) derived and compared exactly (the column order is the paper's)."""
    _need(printed, 1, claim)
    delta = _delta()
    value = _expr(printed[0])
    out = compare_identity(value, delta, what="Delta", symbols=_meanings(delta))
    if out.verdict != Verdict.REFUTED:
        return out
    conclusion = _determinant_conclusion(value, delta, _delta_never_zero(delta))
    return replace(out, conclusion=conclusion[0].upper() + conclusion[1:] + ".")


@check("kalman_det_zero_at_rest")
def kalman_det_zero_at_rest(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Delta with u_bar = 0, from the linearisation at rest (not by substituting in a formula)."""
    _need(printed, 1, claim)
    derived = kalman_determinant(linearise(swimmer_in_shear(), 0))
    return compare_identity(_expr(printed[0]), derived, what="Delta at u_bar = 0")


@check("kalman_det_partial")
def kalman_det_partial(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """det of the (x, y) rows of (B | B1) at u_bar = 0, along the straight reference."""
    _need(printed, 1, claim)
    rest = linearise(swimmer_in_shear(), 0)
    det = partial_kalman_determinant(rest, ["x", "y"])
    derived = canonical(along_reference(det, reference_trajectory(rest), rest))
    value = _expr(printed[0])
    out = compare_identity(
        value, derived, what="partial Kalman determinant", symbols=_meanings(derived)
    )
    if out.verdict != Verdict.REFUTED:
        return out
    conclusion = _determinant_conclusion(value, derived, None)
    return replace(
        out, conclusion=conclusion[0].upper() + conclusion[1:] + "." if conclusion else ""
    )


@check("partial_controllability_exceptions")
def partial_controllability_exceptions(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Exceptional set of the (x, y) rank at u_bar = 0, for every r in [1, inf) and the limit.

    Along the straight reference the (x, y) rows of ``(B | B1 | B2)`` have
    rank 2 at some ``t`` iff the 2 x 2 minor
    ``-(y0 + t sin th0) cos th0 (E cos 2 th0 - 1)/2`` is not identically zero
    in ``t`` (the other minors vanish since ``B2 = 0``).  A polynomial in
    ``t`` vanishes identically iff its coefficients do.
    """
    _need(printed, 3, claim)
    cos_zero, sin_zero, y_zero = (parse_printed(p, PAPER) for p in printed)
    rest = linearise(swimmer_in_shear(), 0)
    P = partial_kalman_matrix(rest, ["x", "y"])
    rank = kalman_rank(P)
    line = reference_trajectory(rest)
    t = rest.system.time
    minors = [canonical(along_reference(m, line, rest)) for m in rank.minors]
    conditions = []
    for m in minors:
        _, factors = sp.factor_list(m)
        for f, _ in factors:
            if f.has(t):
                coeffs = sp.Poly(f, t).all_coeffs()
                conditions.append(sp.And(*[sp.Eq(c, 0) for c in coeffs]))
            else:
                conditions.append(sp.Eq(f, 0))
    derived_set = sp.Or(*conditions)
    printed_set = sp.Or(cos_zero, sp.And(sin_zero, y_zero))
    angles = [sp.Rational(k, 24) * sp.pi for k in range(48)]
    shapes = [sp.S.Zero, sp.Rational(1, 3), sp.Rational(99, 100), sp.S.One]
    mismatches = []
    for E_value in shapes:
        for th0 in angles:
            for y0 in (sp.S.Zero, sp.Rational(1, 3)):
                point = {theta_bar_0: th0, y_bar_0: y0, E: E_value}
                d = bool(derived_set.subs(point))
                p = bool(printed_set.subs(point))
                if d != p:
                    mismatches.append((E_value, th0, y0))
    factor_note = (
        "(E cos 2 theta_bar_0 - 1) = 0 needs E cos 2 theta_bar_0 = 1, impossible for 0 <= E < 1"
    )
    in_range = [m for m in mismatches if m[0] < 1]
    at_limit = [m for m in mismatches if m[0] == 1]
    if in_range:
        E_value, th0, y0 = in_range[0]
        return Outcome(
            Verdict.REFUTED,
            "exact zero set of the maximal minors, compared on a grid of exact angles",
            f"sets differ, e.g. at E = {E_value}, theta_bar_0 = {th0}, y_bar_0 = {y0}",
            derived_set,
            _meanings(derived_set),
        )
    limit_note = (
        "at the needle limit r -> infinity (E = 1) the set is larger: sin theta_bar_0 = 0 "
        "fails for every y_bar_0, since E cos 2 theta_bar_0 - 1 = 0 there"
        if at_limit
        else "the limit E = 1 adds no exceptions"
    )
    return Outcome(
        Verdict.CONFIRMED,
        "exact: factor the maximal minors along the reference; a factor polynomial in t vanishes "
        "identically iff its coefficients do; " + factor_note,
        "exceptional set is exactly as printed for every r in [1, inf); "
        + limit_note.split(":")[0],
        derived_set,
        _meanings(derived_set),
        details={
            "minors along the reference": [sp.sstr(m) for m in minors],
            "limit E = 1": limit_note,
            "grid": "48 exact angles k pi/24, y_bar_0 in {0, 1/3}, E in {0, 1/3, 99/100, 1}",
        },
    )


@check("full_controllability_nonzero_shear")
def full_controllability_nonzero_shear(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The printed hypothesis on u_bar read as a set; Delta decided on it.

    The printed relation (``\\bar{u} \\neq 0``) is solved for ``u_bar`` over the
    reals.  If the set holds ``u_bar = 0``, where the linearisation gives
    ``Delta = 0`` identically, the claim is refuted with that witness.  Otherwise
    the set lies in ``u_bar != 0`` and the exact proof that Delta has no zero
    there decides it; if the proof fails the verdict is ``inconclusive`` (a
    failed proof is not a refutation).
    """
    _need(printed, 1, claim)
    hypothesis = parse_printed(printed[0], PAPER)
    if not isinstance(hypothesis, sp.core.relational.Relational) or hypothesis.free_symbols != {
        u_bar
    }:
        raise ClaimsError(
            f"{claim.id}: expects a relation on \\bar{{u}}, such as \\bar{{u}} \\neq 0"
        )
    allowed = sp.solveset(hypothesis, u_bar, sp.S.Reals)
    delta = _delta()
    at_rest = kalman_determinant(linearise(swimmer_in_shear(), 0))
    if sp.S.Zero in allowed:
        witness_point = {s.name: "1/3" for s in sorted(delta.free_symbols - {u_bar}, key=str)}
        return Outcome(
            Verdict.REFUTED,
            "solveset of the printed hypothesis; Delta of the linearisation at u_bar = 0",
            f"the hypothesis allows u_bar = 0, where Delta = {sp.sstr(at_rest)} identically",
            delta,
            _meanings(delta),
            witness=Witness(
                point={"u_bar": "0", **witness_point},
                printed="non-zero Delta",
                derived=mpmath.nstr(mpmath.mpf(sp.N(at_rest, 30)), 30),
            ),
        )
    if not _delta_never_zero(delta):
        return Outcome(
            Verdict.INCONCLUSIVE,
            "exact factor analysis of Delta (a proof that did not conclude)",
            "could not prove that Delta has no zero for u_bar != 0; this is no refutation",
            delta,
            _meanings(delta),
            details={"hypothesis set": sp.sstr(allowed)},
        )
    at_needle = canonical(delta.subs(E, 1))
    needle_never_zero = _delta_never_zero(at_needle) and at_needle != 0
    return Outcome(
        Verdict.CONFIRMED,
        "exact: factors of Delta in C = cos 2 theta; the quadratic factor is bounded below on "
        "[0, 1] x [-1, 1] by exact rational interval bisection; the linear factors solved",
        "Delta != 0 at every time for u_bar != 0 (stronger than 'not identically zero')",
        delta,
        _meanings(delta),
        details={
            "paper's argument": "'analytic, hence not identically zero' is not valid by itself "
            "(an analytic function can vanish identically); the conclusion holds because "
            "Delta has no zero at all",
            "needle limit E = 1": f"Delta = {sp.sstr(at_needle)}",
            "hypothesis set": sp.sstr(allowed),
        },
        conclusion="conclusion survives and is stronger (Delta has no zero for 0 <= E < 1); "
        + (
            "at the needle limit E = 1 the same proof also gives no zero"
            if needle_never_zero
            else "at the needle limit E = 1 the proof does not conclude"
        ),
    )


@cache
def _hamiltonian():
    return hamiltonian(swimmer_in_shear())


@check("hamiltonian_split")
def hamiltonian_split(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """H0 and H1 compared exactly; H - (H0 + u H1) computed to name the p0 convention."""
    _need(printed, 2, claim)
    ham = _hamiltonian()
    H0, H1 = (_expr(p) for p in printed)
    parts = [
        compare_identity(H0, ham.H0, what="H0"),
        compare_identity(H1, ham.H1, what="H1"),
    ]
    rest = canonical(ham.H - (H0 + u * H1))
    out = _combine(parts, "Hamiltonian split", sp.ImmutableMatrix([ham.H0, ham.H1]))
    if out.verdict == Verdict.CONFIRMED and rest != 0:
        if rest == p0:
            return Outcome(
                Verdict.CONFIRMED_UP_TO_CONVENTION,
                out.method + "; H - (H0 + u H1) = p0 computed",
                "H0, H1 as printed; H = p0 + H0 + u H1 (p0 is folded out of H0)",
                out.derived,
                out.symbols,
                details={
                    "convention": "the constant p0 is omitted from H0; brackets are unaffected"
                },
            )
        return Outcome(
            Verdict.REFUTED,
            "CAS",
            f"H - (H0 + u H1) = {rest}",
            out.derived,
            out.symbols,
        )
    return out


_BRANCH = re.compile(
    r"([^&\\]+?|\\?u_\{\\text\{(?:min|max)\}\}|0)\s*&\s*\\text\{if\s*\}\s*H_1\s*([<>=])\s*0"
)


@check("command_law")
def command_law(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Maximise H0 + u H1 over [u_min, u_max]: H(u*) - H(u) = (u* - u) H1 >= 0 decides each branch."""
    _need(printed, 1, claim)
    u_min, u_max = sp.symbols("u_min u_max", real=True)
    names = {r"u_{\text{min}}": u_min, r"u_{\text{max}}": u_max, "0": sp.S.Zero}
    branches = {}
    for value, relation in _BRANCH.findall(printed[0]):
        key = " ".join(value.split())
        if key not in names:
            raise ClaimsError(f"command-law: cannot read the branch value {value!r}")
        branches[relation] = names[key]
    if set(branches) != {"<", ">", "="}:
        raise ClaimsError("command-law: expected three branches H_1 < 0, H_1 > 0, H_1 = 0")
    h1 = sp.Symbol("H_1", real=True)
    w = sp.Symbol("w", real=True)  # any admissible control
    derived = {}
    for relation, sign in (("<", -1), (">", 1)):
        # choose the endpoint whose excess (u* - w) H1 is >= 0 for every w in [u_min, u_max]
        for candidate in (u_min, u_max):
            excess = (candidate - w) * sign
            worst = [excess.subs(w, u_min), excess.subs(w, u_max)]
            if all(
                sp.simplify(x).is_nonnegative or _nonneg_given_bounds(x, u_min, u_max)
                for x in worst
            ):
                derived[relation] = candidate
                break
    derived["="] = singular_control(_hamiltonian()).control
    law = sp.Piecewise((derived["<"], h1 < 0), (derived[">"], h1 > 0), (derived["="], True))
    wrong = [rel for rel in ("<", ">", "=") if sp.simplify(branches[rel] - derived[rel]) != 0]
    if wrong:
        return Outcome(
            Verdict.REFUTED,
            "exact maximisation of the affine Hamiltonian; singular control from the brackets",
            f"branch H_1 {wrong[0]} 0 should be u = {derived[wrong[0]]}, printed {branches[wrong[0]]}",
            law,
            {"H_1": "switching function", "u_min": "lower bound", "u_max": "upper bound"},
        )
    return Outcome(
        Verdict.CONFIRMED,
        "exact maximisation of the affine Hamiltonian over [u_min, u_max]; singular branch from "
        "{{H1,H0},H0} = 0",
        "bang arcs as printed; u = 0 on singular arcs (H1 = 0 on an interval)",
        law,
        {"H_1": "switching function", "u_min": "lower bound", "u_max": "upper bound"},
        details={
            "note": "the branch H_1 = 0 applies on intervals where H1 vanishes (singular arcs); "
            "at isolated zeros of H1 the value of u is immaterial"
        },
    )


def _nonneg_given_bounds(expr: sp.Expr, u_min: sp.Symbol, u_max: sp.Symbol) -> bool:
    """Is ``expr >= 0`` whenever ``u_min < 0 < u_max``?  Exact for affine ``expr``."""
    a, b = sp.symbols("a b", positive=True)
    return sp.simplify(expr.subs({u_min: -a, u_max: b})).is_nonnegative is True


@cache
@check("jeffery_period_monotone")
def jeffery_period_monotone(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """dT/de of the exact Jeffery period is ``> 0`` on ``0 < e < 1``."""
    period_e = sp.simplify(jeffery_period().subs(r, 1 / sp.sqrt(1 - e**2)))
    slope = sp.factor(sp.simplify(sp.diff(period_e, e)))
    # e in (0, 1): write e = 1/(1 + s) with s > 0, |u| = w > 0, so positivity is an assumption query
    s, w = sp.Symbol("s", positive=True), sp.Symbol("w", positive=True)
    positive = sp.simplify(slope.subs({e: 1 / (1 + s), u: w})).is_positive
    verdict = Verdict.CONFIRMED if positive else Verdict.INCONCLUSIVE
    return Outcome(
        verdict,
        "exact antiderivative of the Jeffery equation; sign of dT/de by SymPy's assumptions with "
        "e = 1/(1+s), s > 0",
        f"T = {sp.sstr(jeffery_period())}; dT/de = {sp.sstr(slope)} > 0 on (0, 1)"
        if positive
        else "could not decide the sign of dT/de",
        period_e,
        _meanings(period_e),
        details={"period in r": sp.sstr(jeffery_period()), "dT/de": sp.sstr(slope)},
    )


def _sde_terms(text: str, claim: Claim) -> tuple[sp.Symbol, sp.Expr, sp.Expr]:
    """State, drift and diffusion of a printed ``d X = a dt + b dW_t``, read term by term."""
    parsed = parse_printed(text, PAPER)
    time, wiener = PAPER.symbol("t"), PAPER.symbol("W_t")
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
    state, drift, diffusion = _sde_terms(printed[0], claim)
    system = swimmer_in_shear()
    if state not in system.states:
        raise ClaimsError(f"{claim.id}: the increment d{state} is not of a state of the model")
    rate = system.field[list(system.states).index(state)]
    drift_outcome = compare_identity(
        drift, rate, what=f"drift of d{state}", symbols=_meanings(rate)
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
