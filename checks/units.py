"""Check of the units the library reads into Appendix B and Appendix D (``units.toml``).

Appendix B states the Faxén laws for a spheroid "with unit major axis" but
integrates over the focal segment ``[-e, e]``, which is that of a unit
*semi*-major axis (the foci of a spheroid of semi-major axis ``a`` are at
``+-a e``).  :func:`faxen_translation` evaluates the translational law for any
``a``; the check shows that the library's law is the ``a = 1`` case, that for the
paper's shear flow nothing depends on ``a`` (so eq:motion holds under either
reading), and that for a quadratic flow it does.  Appendix D bounds the control
by "+-5 per second" although ``u`` in eq:motion is dimensionless; the check
reports what the library applies and what the printed bound would be in the
time unit ``L/V`` of Appendix A.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import sympy as sp

from kalman.checks.figures import orientation
from kalman.checks.printed import UNITS, read, read_given
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError
from kalman.systems.faxen import (
    Flow,
    faxen_velocities,
    poiseuille_flow,
    shear_flow,
)

__all__ = [
    "PrintedAxis",
    "faxen_translation",
    "printed_axis",
    "printed_bound",
    "printed_translation",
]

#: the spheroid's semi-major axis, the eccentricity, the focal coordinate and the position
a = sp.Symbol("a", positive=True)
_e = sp.Symbol("e", positive=True)
_xi = sp.Symbol("xi", real=True)


def faxen_translation(flow: Flow, semi_major_axis: sp.Expr = a) -> sp.Matrix:
    r"""Faxén's translational law for a prolate spheroid of semi-major axis ``a`` (Appendix B).

    .. math:: U = \frac{1}{2c}\int_{-c}^{c}\Big[1 + (c^2-\xi^2)\frac{1-e^2}{4e^2}\nabla^2\Big]
              u^\infty(x_c + \xi d)\,d\xi, \qquad c = a e.
    """
    x, y, z = sp.symbols("x y z", real=True)
    theta = sp.Symbol("theta", real=True)
    free = {s.name: s for s in flow.velocity.free_symbols}
    x, y, z = (free.get(n, s) for n, s in zip("xyz", (x, y, z)))
    c = semi_major_axis * _e
    v = flow.velocity
    lap = v.applyfunc(lambda comp: sum(sp.diff(comp, s, 2) for s in (x, y, z)))
    at = {x: x + _xi * sp.cos(theta), y: y + _xi * sp.sin(theta), z: 0}
    integrand = v.subs(at, simultaneous=True) + (c**2 - _xi**2) * (1 - _e**2) / (
        4 * _e**2
    ) * lap.subs(at, simultaneous=True)
    return integrand.applyfunc(
        lambda comp: sp.simplify(sp.integrate(sp.expand(comp), (_xi, -c, c)) / (2 * c))
    )


@dataclass(frozen=True)
class PrintedAxis:
    """The major axis as Appendix B prints it: ``x(xi) = x_c + k xi d`` for ``xi`` in ``[lo, hi]``.

    ``k``, ``lo`` and ``hi`` are exact (``lo``, ``hi`` in the eccentricity ``e``); the
    paper prints ``k = 1`` and ``[-e, e]``, the focal segment of a unit semi-major axis.
    """

    scale: sp.Expr
    lower: sp.Expr
    upper: sp.Expr


def _to_e(expr: sp.Expr) -> sp.Expr:
    return expr.subs({s: _e for s in expr.free_symbols if s.name == "e"})


def printed_axis(printed: Sequence[str], claim_id: str = "") -> tuple[PrintedAxis, float]:
    """The printed axis ``x_c + k xi d``, its range ``[lo, hi]`` and the bound ``+-b`` per second.

    Raises
    ------
    ClaimsError
        If the axis is not ``x_c + k xi d`` with a number ``k != 0``, the range is not
        a multiple of ``e`` at each end, or the bound is not positive.
    """
    settings = read_given(claim_id, printed, UNITS)
    for key in ("major axis", "focal range", "bound"):
        if len(settings.all(key)) != 1:
            raise ClaimsError(f"{claim_id}: needs one printed {key}, got {len(settings.all(key))}")
    axis = sp.sympify(settings["major axis"].value)
    names = {s.name: s for s in axis.free_symbols}
    if set(names) != {"x_c", "xi", "d_vec"}:
        raise ClaimsError(f"{claim_id}: the printed axis must be x_c + k xi d, got {sp.sstr(axis)}")
    x_c, xi, d = names["x_c"], names["xi"], names["d_vec"]
    scale = sp.simplify(sp.expand(axis - x_c).coeff(xi * d))
    rest = sp.simplify(axis - x_c - scale * xi * d)
    if rest != 0 or not scale.is_number or scale == 0:
        raise ClaimsError(
            f"{claim_id}: the printed axis must be x_c + k xi d with a number k != 0, "
            f"got {sp.sstr(axis)}"
        )
    lower, upper = (_to_e(sp.sympify(v)) for v in settings["focal range"].value)
    for end in (lower, upper):
        if not sp.simplify(end / _e).is_number:
            raise ClaimsError(f"{claim_id}: the ends of the range must be multiples of e")
    bound = float(settings["bound"].value)
    if not bound > 0:
        raise ClaimsError(f"{claim_id}: the bound +-{bound:g} per second must be positive")
    return PrintedAxis(scale, lower, upper), bound


def printed_bound(printed: Sequence[str], claim_id: str = "") -> float:
    """The number of a printed ``\\pm\\SI{5}{\\per\\second}``."""
    return printed_axis(printed, claim_id)[1]


def printed_translation(flow: Flow, axis: PrintedAxis) -> sp.Matrix:
    """Faxén's translational law as Appendix B prints it, on the printed axis and range.

    ``U = (1/2e) int_lo^hi [1 + (e^2 - xi^2) (1 - e^2)/(4 e^2) nabla^2] u(x_c + k xi d) dxi``;
    with ``k = 1`` and ``[-e, e]`` it is :func:`faxen_translation` at ``a = 1``.
    """
    x, y, z = sp.symbols("x y z", real=True)
    theta = sp.Symbol("theta", real=True)
    free = {s.name: s for s in flow.velocity.free_symbols}
    x, y, z = (free.get(n, s) for n, s in zip("xyz", (x, y, z)))
    v = flow.velocity
    lap = v.applyfunc(lambda comp: sum(sp.diff(comp, s, 2) for s in (x, y, z)))
    k = axis.scale
    at = {x: x + k * _xi * sp.cos(theta), y: y + k * _xi * sp.sin(theta), z: 0}
    integrand = v.subs(at, simultaneous=True) + (_e**2 - _xi**2) * (1 - _e**2) / (
        4 * _e**2
    ) * lap.subs(at, simultaneous=True)
    return integrand.applyfunc(
        lambda comp: sp.simplify(
            sp.integrate(sp.expand(comp), (_xi, axis.lower, axis.upper)) / (2 * _e)
        )
    )


def _same_symbols(expr: sp.Matrix, reference: sp.Matrix) -> sp.Matrix:
    """``expr`` with its symbols renamed to those of ``reference`` with the same names."""
    names = {s.name: s for s in reference.free_symbols}
    return expr.subs({s: names[s.name] for s in expr.free_symbols if s.name in names})


def _reader(claim: Claim, printed: tuple[str, ...]) -> object:
    read(claim, printed, UNITS)
    return printed_axis(printed, claim.id)


@check("appendix_b_units", reader=_reader)
def appendix_b_units(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """What the library assumes for Appendix B's 'unit major axis' and Appendix D's +-5 /s.

    The printed axis and range give a Faxén law (:func:`printed_translation`); it must
    equal the library's for every flow tried (the shear of eq:flow and plane Poiseuille,
    whose curvature makes the axis length matter), and the printed bound must be the one
    the library applies to the dimensionless control of Appendix D.  Both hold: the
    library reads 'unit major axis' as a unit semi-major axis (confirmed up to that
    convention); otherwise the differing part is the witness.
    """
    _reader(claim, printed)
    axis, bound = printed_axis(printed, claim.id)
    details: dict[str, object] = {}
    flows = {"shear (eq:flow)": shear_flow(), "plane Poiseuille": poiseuille_flow()}
    library_is_semi_axis = True
    depends, differs = {}, {}
    for name, flow in flows.items():
        general = faxen_translation(flow)
        library = faxen_velocities(flow).U
        at_one = _same_symbols(general.subs(a, 1), library)
        library_is_semi_axis &= sp.simplify(at_one - sp.Matrix(library)) == sp.zeros(3, 1)
        change = sp.simplify(general.subs(a, 1) - general.subs(a, sp.Rational(1, 2)))
        depends[name] = change != sp.zeros(3, 1)
        as_printed = _same_symbols(printed_translation(flow, axis), library)
        gap = sp.simplify(as_printed - sp.Matrix(library))
        differs[name] = gap != sp.zeros(3, 1)
        details[f"{name}: U for semi-major axis a"] = sp.sstr(list(general))
        details[f"{name}: U(a = 1) - U(a = 1/2) (unit semi-major vs unit major axis)"] = sp.sstr(
            list(change)
        )
        details[f"{name}: U on the printed axis and range minus the library's U"] = sp.sstr(
            list(gap)
        )
    if not library_is_semi_axis:
        raise ClaimsError(f"{claim.id}: the library's Faxen law is not the a = 1 law")
    length, speed = (float(sp.sympify(str(claim.data[k]))) for k in ("body_length", "speed"))
    segment = (sp.simplify(axis.scale * axis.lower), sp.simplify(axis.scale * axis.upper))
    centred = sp.simplify(segment[0] + segment[1]) == 0
    details["printed focal segment k [lo, hi], in units of e"] = sp.sstr(
        [sp.simplify(v / _e) for v in segment]
    )
    applied = orientation.orientation_problem(0.0).u_max
    for text, unit in (("body length", length), ("semi-major axis", length / 2)):
        details[f"printed bound in units V/L with L = the {text} (Appendix A scales)"] = (
            f"{bound * unit / speed:g}"
        )
    details["bound the library applies to the dimensionless u"] = f"{applied:g}"
    wrong = [name for name, d in differs.items() if d]
    method = (
        "SymPy: Faxen's translational law on the printed axis and range, and for a "
        "semi-major axis a, compared with the library's law at a = 1 and a = 1/2; the bound "
        "read from the Appendix D problem"
    )
    if wrong or bound != applied:
        parts = []
        if wrong:
            half = sp.simplify(segment[1] / _e) if centred else None
            parts.append(
                f"the printed axis x_c + {sp.sstr(axis.scale)} xi d on [{sp.sstr(axis.lower)}, "
                f"{sp.sstr(axis.upper)}] gives a Faxen law that differs from the library's for "
                f"{', '.join(wrong)}"
                + (
                    f" (its segment is that of a semi-major axis {sp.sstr(half)}, the "
                    "library's is 1)"
                    if centred
                    else " (its segment is not centred on x_c)"
                )
            )
        if bound != applied:
            parts.append(
                f"the library applies |u| <= {applied:g} in Appendix D, not the printed +-{bound:g}"
            )
        return Outcome(
            Verdict.REFUTED,
            method,
            "; ".join(parts),
            details=details,
            conclusion="the library's reading of Appendix B is the unit semi-major axis "
            "[-e, e] and of Appendix D the bound |u| <= 5",
        )
    shear_free = not depends["shear (eq:flow)"]
    reason = (
        "the library's Faxen integrals are those of the printed axis and range, a unit "
        "semi-major axis (equal to the a = 1 law); "
        + (
            "for the shear flow U does not depend on a, so eq:motion holds under either reading"
            if shear_free
            else "for the shear flow U depends on a"
        )
        + (
            "; for plane Poiseuille it does"
            if depends["plane Poiseuille"]
            else "; nor for plane Poiseuille"
        )
        + f"; Appendix D's bound is applied as |u| <= {applied:g} in dimensionless time "
        f"(in the time unit L/V of Appendix A it would be {bound * length / speed:g} or "
        f"{bound * length / 2 / speed:g})"
    )
    return Outcome(
        Verdict.CONFIRMED_UP_TO_CONVENTION,
        method,
        reason,
        details=details,
        conclusion="'unit major axis' read as a unit semi-major axis; '+-5 per second' read as a "
        "bound on the dimensionless control",
    )
