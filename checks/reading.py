"""Reading a printed statement for the analytic checks: parsing, arity and combined verdicts."""

from __future__ import annotations

from dataclasses import replace

import sympy as sp

from kalman.claims.registry import Claim, Outcome, Verdict, compare_identity
from kalman.claims.statements import PrintedFormula, claim_point, read_printed
from kalman.errors import ClaimsError
from kalman.export.paper_style import to_paper_latex
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.systems.canonical import is_zero

from .notation import NOTATION, SYMBOL_MEANINGS

C = sp.Symbol("C", real=True)  # stands for cos(2 theta) in positivity arguments


def _meanings(expr: object) -> dict[str, str]:
    if not isinstance(expr, sp.Basic):
        return {}
    return {s.name: SYMBOL_MEANINGS.get(s.name, "") for s in expr.free_symbols}


def named_first(parsed: sp.Basic, name: sp.Basic) -> sp.Basic:
    """A printed ``value R name`` as ``name R' value`` (sides exchanged); anything else as is."""
    if (
        isinstance(parsed, sp.core.relational.Relational)
        and parsed.rhs == name
        and parsed.lhs != name
    ):
        return parsed.reversed
    return parsed


def read_formula(claim: Claim, printed: tuple[str, ...], index: int) -> PrintedFormula:
    """Printed formula ``index`` read in the paper's notation; refused in one line if it says
    nothing, names another quantity or is undefined at the claim's point
    (:func:`kalman.claims.statements.read_printed`)."""
    return read_printed(claim, index, printed[index], NOTATION)


def point_of(claim: Claim) -> dict[sp.Symbol, sp.Expr]:
    """The claim's point (``at``), e.g. ``{u_bar: 0}``."""
    return claim_point(claim, NOTATION)


def reference_control(claim: Claim) -> sp.Expr:
    """The constant reference control ``\\bar{u}`` of the claim's point."""
    point = point_of(claim)
    u_bar = NOTATION.symbol(r"\bar{u}")
    if u_bar not in point:
        raise ClaimsError(f"{claim.id}: its point (at) must give \\bar{{u}}")
    return point[u_bar]


def derived_formula(derived: object, name: str = "", notation: Notation = NOTATION) -> str:
    """``derived NAME = <formula>``, the formula in the paper's notation and style."""
    formula = to_paper_latex(derived, notation)
    return f"derived: {name} = {formula}" if name else f"derived: {formula}"


def with_derived(
    outcome: Outcome, derived: object, name: str = "", notation: Notation = NOTATION
) -> Outcome:
    """A refuted ``outcome`` whose reason ends with the derived formula (others unchanged)."""
    if outcome.verdict != Verdict.REFUTED or derived is None:
        return outcome
    return replace(outcome, reason=f"{outcome.reason}; {derived_formula(derived, name, notation)}")


def _decide(
    text: str | sp.Basic,
    name: sp.Symbol,
    derived: sp.Expr,
    *,
    what: str,
    at: dict | None = None,
    notation: Notation = NOTATION,
    **options: object,
) -> Outcome:
    """Decide a printed ``name = value`` (or a bare ``value``) against ``derived``.

    Both sides are read: the statement ``lhs = rhs`` holds when ``lhs`` and
    ``rhs``, with ``name`` replaced by ``derived``, are identically equal; so
    ``E^2 = ...`` is refuted, not read as ``E = ...``.  ``at`` substitutes
    further values (``e`` as a function of ``r``) on both sides.  ``text`` is
    the printed formula or the statement read from it; a refutation ends with
    the derived ``name = ...`` in ``notation``.
    """
    parsed = parse_printed(text, NOTATION) if isinstance(text, str) else text
    if isinstance(parsed, sp.Equality):
        lhs = parsed.lhs.subs(name, derived).subs(at or {})
        rhs = parsed.rhs.subs(name, derived).subs(at or {})
        out = compare_identity(rhs, lhs, what=what, **options)
        return with_derived(out, derived, NOTATION.token(name), notation)
    if isinstance(parsed, sp.Unequality):  # "not identically equal"
        difference = (parsed.lhs - parsed.rhs).subs(name, derived).subs(at or {})
        equal = is_zero(difference)
        out = Outcome(
            Verdict.REFUTED if equal else Verdict.CONFIRMED,
            "CAS: multiple-angle normal form of lhs - rhs",
            f"{what}: the two sides are {'identically equal' if equal else 'not identically equal'}",
            derived,
            _meanings(derived),
        )
        return with_derived(out, derived, NOTATION.token(name), notation)
    if isinstance(parsed, sp.core.relational.Relational | sp.logic.boolalg.Boolean):
        raise ClaimsError(f"{what}: expects '{name} = value' or a value, got {parsed}")
    out = compare_identity(parsed.subs(at or {}), derived, what=what, **options)
    return with_derived(out, derived, NOTATION.token(name), notation)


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


#: the model quantities each analytic check depends on (the model-mutation harness,
#: ``benchmarks/model_mutation.py``, perturbs each one and expects exactly these checks to react)
MODEL_DEPENDENCIES: dict[str, frozenset[str]] = {
    "shape_parameter": frozenset({"shape relation"}),
    "faxen_shear": frozenset({"Faxén coefficient"}),
    "kalman_det_full": frozenset({"Faxén coefficient", "recursion sign"}),
    "kalman_det_partial": frozenset({"Faxén coefficient", "recursion sign"}),
    "hamiltonian_split": frozenset({"Faxén coefficient"}),
    "singular_arc_brackets": frozenset({"bracket sign", "Faxén coefficient"}),
    "ito_stratonovich": frozenset({"Faxén coefficient"}),
    "leishmania_rotation_rate": frozenset({"Faxén coefficient", "shape relation"}),
    "jeffery_period_monotone": frozenset({"Faxén coefficient", "shape relation"}),
}
