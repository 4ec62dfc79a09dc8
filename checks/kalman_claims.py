"""Checks of the Kalman-criterion claims of Section 3: the recursion, the determinants of
(B | B1 | B2) and of the partial matrix, and the controllability they decide."""

from __future__ import annotations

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
from kalman.analysis.linearise import along_reference, linearise, reference_trajectory, u_bar
from kalman.analysis.zero_set_witness import separating_point
from kalman.claims.parameter_sets import decide_for_every_value, value_set
from kalman.claims.registry import Claim, Outcome, Verdict, Witness, check, compare_identity
from kalman.errors import ClaimsError
from kalman.latex.printer import to_latex
from kalman.systems.canonical import canonical, is_zero
from kalman.systems.faxen import (
    E,
    theta,
    y,
)
from kalman.systems.models import swimmer_in_shear

from .notation import NOTATION, theta_0, theta_bar_0, x_0, x_bar_0, y_0, y_bar_0
from .reading import (
    C,
    _decide,
    _meanings,
    _need,
    named_first,
    point_of,
    read_formula,
    reference_control,
    with_derived,
)
from .zero_sets import compare_zero_sets


@cache
def _shear_linearisation():
    return linearise(swimmer_in_shear())


@cache
def _delta() -> sp.Expr:
    return kalman_determinant(_shear_linearisation())


def _definition(statement: sp.Basic, block: str) -> sp.Expr | str:
    """The right-hand side of a printed ``block = ...`` (either side may hold it), or what is wrong."""
    parsed = named_first(statement, NOTATION.symbol(block))
    if not isinstance(parsed, sp.Eq) or parsed.lhs != NOTATION.symbol(block):
        return f"the statement is not a definition of {block}"
    return parsed.rhs


def _first_recursion(rhs: sp.Expr) -> tuple[sp.Expr, sp.Expr] | str:
    """``(c1, c2)`` of a printed ``B_1 = c1 dB/dt + c2 A B``, or what is wrong."""
    d, q = sp.symbols("d q")
    A, B = NOTATION.symbol("A"), NOTATION.symbol("B")
    expanded = sp.expand(rhs).subs(A * B, q).subs(NOTATION.symbol(r"\dot{B}"), d)
    if not expanded.free_symbols <= {d, q} or not sp.Poly(expanded, d, q).is_linear:
        return "B_1 is not built from dB/dt and A B alone"
    poly = sp.Poly(expanded, d, q)
    if poly.coeff_monomial(1) != 0:
        return "B_1 has a term besides dB/dt and A B"
    return poly.coeff_monomial(d), poly.coeff_monomial(q)


def _second_recursion(rhs: sp.Expr, c1: sp.Expr, c2: sp.Expr) -> sp.Expr:
    """Printed ``B_2`` minus ``c1 dB_1/dt + c2 A B_1``, both in ``A, dA/dt, B, dB/dt, d2B/dt2``.

    ``B_1`` is the first printed definition ``c1 dB/dt + c2 A B``, so
    ``dB_1/dt = c1 d2B/dt2 + c2 (dA/dt B + A dB/dt)`` by the product rule;
    the printed ``B_2`` follows the same recursion iff the difference is 0 as
    a polynomial in non-commuting matrices (so ``d2B/dt2 - A B_1`` is read for
    what it is, and refuted).
    """
    s = NOTATION.symbol
    A, B, B_1 = s("A"), s("B"), s("B_1")
    B_dot, B_ddot, A_dot, B_1_dot = s(r"\dot{B}"), s(r"\ddot{B}"), s(r"\dot{A}"), s(r"\dot{B_1}")
    first = c1 * B_dot + c2 * A * B
    first_rate = c1 * B_ddot + c2 * (A_dot * B + A * B_dot)
    printed = rhs.subs(B_1_dot, first_rate).subs(B_1, first)
    return sp.expand(printed - (c1 * first_rate + c2 * A * first))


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
    definitions = [
        _definition(read_formula(claim, printed, k).statement, block)
        for k, block in enumerate(("B_1", "B_2"))
    ]
    first = definitions[0] if isinstance(definitions[0], str) else _first_recursion(definitions[0])
    wrong = [r for r in (first, definitions[1]) if isinstance(r, str)]
    if wrong:
        return Outcome(
            Verdict.REFUTED,
            "reading of the printed recursion",
            wrong[0],
            None,
            {},
            conclusion="the recursion is B_{k+1} = dB_k/dt - A B_k",
        )
    c1, c2 = first
    rest = _second_recursion(definitions[1], c1, c2)
    if rest != 0:
        s = NOTATION.symbol
        stated = c1 * s(r"\dot{B_1}") + c2 * s("A") * s("B_1")
        first_text = to_latex(c1 * s(r"\dot{B}") + c2 * s("A") * s("B"), NOTATION)
        return Outcome(
            Verdict.REFUTED,
            "reading of the printed recursion: both definitions in A, dA/dt, B, dB/dt, d2B/dt2 "
            "(non-commuting), B_1 and its rate from the first",
            f"the two printed recursions differ: with B_1 = {first_text}, B_2 - "
            f"({to_latex(stated, NOTATION)}) = {to_latex(rest, NOTATION)}, not 0",
            None,
            {},
        )
    t = sp.Symbol("t", real=True)
    A = sp.Matrix([[0, 1], [0, 0]])
    B = sp.Matrix([t, 1])
    seq = [B]
    for _ in range(3):
        seq.append(c1 * sp.diff(seq[-1], t) + c2 * A * seq[-1])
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
    if (c1, c2) != (1, -1):
        return Outcome(
            Verdict.REFUTED,
            "reading of the printed recursion against the Silverman-Meadows recursion of the library",
            f"the printed recursion is B_(k+1) = {c1} dB_k/dt + {c2} A B_k, not dB_k/dt - A B_k",
            None,
            {},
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
    value = read_formula(claim, printed, 0).value
    out = compare_identity(value, delta, what="Delta", symbols=_meanings(delta))
    if out.verdict != Verdict.REFUTED:
        return out
    conclusion = _determinant_conclusion(value, delta, _delta_never_zero(delta))
    out = with_derived(out, delta, r"\Delta")
    return replace(out, conclusion=conclusion[0].upper() + conclusion[1:] + ".")


@check("kalman_det_zero_at_rest")
def kalman_det_zero_at_rest(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Delta at the claim's point u_bar = 0, from the linearisation there (not by substituting
    in a formula); the printed statement is read at the same point."""
    _need(printed, 1, claim)
    statement = read_formula(claim, printed, 0).statement
    derived = kalman_determinant(linearise(swimmer_in_shear(), reference_control(claim)))
    return _decide(
        statement,
        NOTATION.symbol(r"\Delta"),
        derived,
        what="Delta at u_bar = 0",
        at=point_of(claim),
    )


@check("kalman_det_partial")
def kalman_det_partial(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """det of the (x, y) rows of (B | B1) at u_bar = 0, along the straight reference."""
    _need(printed, 1, claim)
    value = read_formula(claim, printed, 0).value.subs(point_of(claim))
    rest = linearise(swimmer_in_shear(), reference_control(claim))
    det = partial_kalman_determinant(rest, ["x", "y"])
    derived = canonical(along_reference(det, reference_trajectory(rest), rest))
    out = compare_identity(
        value, derived, what="partial Kalman determinant", symbols=_meanings(derived)
    )
    if out.verdict != Verdict.REFUTED:
        return out
    conclusion = _determinant_conclusion(value, derived, None)
    reason = out.reason
    if is_zero(value + derived):
        reason += (
            "; printed = -derived, a sign the paper's definitions (B1 = dB/dt - A B, columns "
            "(B | B1)) fix, so no convention applies; the zero set is unchanged"
        )
    return with_derived(
        replace(
            out,
            reason=reason,
            conclusion=conclusion[0].upper() + conclusion[1:] + "." if conclusion else "",
        ),
        derived,
    )


def _proved_nonzero(factor: sp.Expr) -> bool:
    """A factor in ``E`` and ``theta_bar_0`` proved to have no zero for ``0 <= E < 1``."""
    in_C = sp.expand(canonical(factor).subs(sp.cos(2 * theta_bar_0), C))
    if in_C.has(theta_bar_0) or not in_C.free_symbols <= {E, C}:
        return False
    return _nonzero_on_domain(in_C)


def _proved_nonzero_at_needle(factor: sp.Expr) -> bool:
    """A factor free of E proved non-zero (a non-zero number)."""
    return factor.is_number and not is_zero(factor)


#: the shape at which a witness of two different exceptional sets is sought (r = sqrt 3)
WITNESS_SHAPE = sp.Rational(1, 2)


def _separating_witness(printed_set, derived_set, minors, t) -> Outcome | None:
    """A proved point of one exceptional set not in the other, at ``E = 1/2``, as a refutation.

    For descriptions the exact comparison cannot take (a factor that is no
    trigonometric polynomial, a relation ``\\neq``): the printed set does not
    depend on the shape, so a difference at one shape refutes the claim for
    every ``r``.  Angles are scanned over one period, positions over [-2, 2].
    """
    shape = {E: WITNESS_SHAPE}
    found = separating_point(
        printed_set.subs(shape),
        derived_set.subs(shape),
        (theta_bar_0, y_bar_0),
        {theta_bar_0: (sp.S.Zero, 2 * sp.pi), y_bar_0: (-sp.Integer(2), sp.Integer(2))},
    )
    if found is None:
        return None
    point = {
        s.name: f"in [{sp.sstr(v[0])}, {sp.sstr(v[1])}]" if isinstance(v, tuple) else sp.sstr(v)
        for s, v in found.point.items()
    }
    where = "printed set only" if found.in_first else "derived set only"
    return Outcome(
        Verdict.REFUTED,
        "rigorous witness of difference: mpmath interval arithmetic at 30 digits "
        "(a sign change proves a zero; an enclosure excluding 0 proves a non-zero)",
        f"the sets differ at E = {WITNESS_SHAPE}, {point} ({where}): {found.how}",
        witness=Witness(
            point={**point, "E": sp.sstr(WITNESS_SHAPE)},
            printed="in the set" if found.in_first else "not in the set",
            derived="not in the set" if found.in_first else "in the set",
        ),
        details={"minors along the reference": [sp.sstr(m) for m in minors]},
    )


@check("partial_controllability_exceptions")
def partial_controllability_exceptions(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Exceptional set of the (x, y) rank at u_bar = 0, compared exactly, for r in [1, inf) and the limit.

    Along the straight reference the (x, y) rows of ``(B | B1 | B2)`` have
    rank 2 at some ``t`` iff some maximal minor is not identically zero in
    ``t``; a polynomial in ``t`` vanishes identically iff its coefficients do.
    The exceptional set is compared with the printed one by
    :func:`~kalman.checks.zero_sets.compare_zero_sets` (irreducible factors
    solved exactly on one period), for ``0 <= E < 1`` (every finite ``r``,
    factors in ``E`` proved non-zero) and at the needle limit ``E = 1``.
    """
    _need(printed, 3, claim)
    point = point_of(claim)
    read = [read_formula(claim, printed, k).statement.subs(point) for k in range(3)]
    # Section 3 also prints the cases in the initial state z_0 of the controlled trajectories,
    # which start at the reference's (Fig. 2: z(0) = zbar(0)); read so, and say so
    start = {x_0: x_bar_0, y_0: y_bar_0, theta_0: theta_bar_0}
    at_start = [c.xreplace(start) for c in read]
    outcome = _exceptional_sets(claim, *at_start)
    if at_start == read:
        return outcome
    return replace(outcome, assumptions=(*outcome.assumptions, START_AS_REFERENCE))


#: the assumption under which conditions printed in x_0, y_0, theta_0 are read
START_AS_REFERENCE = (
    "the conditions in the initial state z_0 = [x_0, y_0, theta_0] are read at the reference's "
    "initial state z_0 = zbar_0, where the paper's controlled trajectories start (Fig. 2)"
)


def _exceptional_sets(claim: Claim, cos_zero, sin_zero, y_zero) -> Outcome:
    """The printed exceptional set ``cos_zero or (sin_zero and y_zero)`` against the derived one."""
    if not all(isinstance(c, sp.Eq | sp.Ne) for c in (cos_zero, sin_zero, y_zero)):
        raise ClaimsError(f"{claim.id}: expects three relations '=' or '\\neq'")
    rest = linearise(swimmer_in_shear(), reference_control(claim))
    rank = kalman_rank(partial_kalman_matrix(rest, ["x", "y"]))
    line = reference_trajectory(rest)
    t = rest.system.time
    minors = [canonical(along_reference(m, line, rest)) for m in rank.minors]
    vanishing = []  # the rank drops where every maximal minor vanishes identically in t
    for m in minors:
        coeffs = sp.Poly(m, t).all_coeffs()
        vanishing.append(sp.And(*[sp.Eq(canonical(c), 0) for c in coeffs]))
    derived_set = sp.And(*vanishing)
    printed_set = sp.Or(cos_zero, sp.And(sin_zero, y_zero))
    finite = compare_zero_sets(printed_set, derived_set, theta_bar_0, y_bar_0, _proved_nonzero)
    needle = compare_zero_sets(
        printed_set.subs(E, 1),
        derived_set.subs(E, 1),
        theta_bar_0,
        y_bar_0,
        _proved_nonzero_at_needle,
    )
    details = {"minors along the reference": [sp.sstr(m) for m in minors]}
    if finite is None:
        witness = _separating_witness(printed_set, derived_set, minors, t)
        if witness is not None:
            return replace(witness, derived=derived_set, symbols=_meanings(derived_set))
        return Outcome(
            Verdict.INCONCLUSIVE,
            "exact zero-set comparison out of reach (a factor in both variables or an infinite solution set)",
            "could not compare the exceptional sets exactly",
            derived_set,
            _meanings(derived_set),
            details=details,
        )
    if not finite.equal:
        point = {s.name: sp.sstr(v) for s, v in finite.point.items()}
        values = {
            "printed": "in the set" if finite.in_first else "not in the set",
            "derived": "not in the set" if finite.in_first else "in the set",
        }
        minor_value = mpmath.nstr(
            mpmath.mpf(sp.N(minors[0].subs(finite.point).subs({E: sp.Rational(1, 2), t: 1}), 30)),
            30,
        )
        return Outcome(
            Verdict.REFUTED,
            "exact: irreducible factors of the printed and derived conditions solved on one period",
            f"sets differ at {point} (printed: {values['printed']}, derived: {values['derived']})",
            derived_set,
            _meanings(derived_set),
            witness=Witness(
                point={**point, "E": "1/2", "t": "1"},
                printed=values["printed"],
                derived=f"{values['derived']}; minor = {minor_value}",
            ),
            details=details,
        )
    if needle is None:
        limit_note = "at the needle limit E = 1 the exact comparison is out of reach"
    elif needle.equal:
        limit_note = "at the needle limit E = 1 the sets are also equal"
    else:
        point = {s.name: sp.sstr(v) for s, v in needle.point.items()}
        limit_note = f"at the needle limit E = 1 the sets differ, e.g. at {point}"
    return Outcome(
        Verdict.CONFIRMED,
        "exact: irreducible factors of the conditions solved on one period; factors in E proved "
        "non-zero for 0 <= E < 1; slices compared at every solution angle and a generic one",
        "the exceptional set equals the printed one for every r in [1, inf); " + limit_note,
        derived_set,
        _meanings(derived_set),
        details={**details, "limit E = 1": limit_note},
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
    read = value_set(read_formula(claim, printed, 0).statement, u_bar)
    return decide_for_every_value(read, _full_rank_at, on_set=_full_rank_on)


def _full_rank_at(value: sp.Expr) -> Outcome:
    """Delta at one constant shear ``u_bar = value``: identically 0 at rest, else proved zero-free."""
    delta = _delta()
    if value == 0:
        at_rest = kalman_determinant(linearise(swimmer_in_shear(), 0))
        witness_point = {s.name: "1/3" for s in sorted(delta.free_symbols - {u_bar}, key=str)}
        return Outcome(
            Verdict.REFUTED,
            "exact: Delta of the linearisation at u_bar = 0",
            f"Delta = {sp.sstr(at_rest)} identically at u_bar = 0",
            delta,
            _meanings(delta),
            witness=Witness(
                point={"u_bar": "0", **witness_point},
                printed="non-zero Delta",
                derived=mpmath.nstr(mpmath.mpf(sp.N(at_rest, 30)), 30),
            ),
        )
    if _delta_never_zero(canonical(delta.subs(u_bar, value))):
        return Outcome(
            Verdict.CONFIRMED,
            "exact factor analysis of Delta at the printed u_bar",
            f"Delta has no zero at u_bar = {sp.sstr(value)}",
            delta,
            _meanings(delta),
        )
    return Outcome(
        Verdict.INCONCLUSIVE,
        "exact factor analysis of Delta (a proof that did not conclude)",
        f"could not prove that Delta has no zero at u_bar = {sp.sstr(value)}; this is no refutation",
        delta,
        _meanings(delta),
    )


def _full_rank_on(allowed: sp.Set) -> Outcome | None:
    """The proof that Delta has no zero for every ``u_bar != 0``, if ``allowed`` excludes 0."""
    if allowed.contains(0) is not sp.false:
        return None
    delta = _delta()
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
