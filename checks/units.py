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

import re

import sympy as sp

from kalman.checks.figures import orientation
from kalman.claims.registry import Claim, Outcome, Verdict, check
from kalman.errors import ClaimsError, InputError
from kalman.latex.plain_text import read_formula, read_number
from kalman.systems.faxen import (
    Flow,
    faxen_velocities,
    poiseuille_flow,
    shear_flow,
)

__all__ = ["faxen_translation", "printed_bound", "printed_focal_half_range"]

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


def printed_bound(printed: tuple[str, ...], claim_id: str = "") -> float:
    """The number of a printed ``\\pm\\SI{5}{\\per\\second}``."""
    for text in printed:
        found = re.fullmatch(r"\\pm\\SI\{([0-9.]+)\}\{\\per\\second\}", text.replace(" ", ""))
        if found:
            return float(found.group(1))
    raise ClaimsError(f"{claim_id}: needs a printed bound \\pm\\SI{{...}}{{\\per\\second}}")


def printed_focal_half_range(printed: tuple[str, ...], claim_id: str = "") -> sp.Expr:
    """``c`` of a printed ``\\xi \\in[-c,c]`` (in the eccentricity ``e``)."""
    for text in printed:
        found = re.search(r"\\xi\\in\[-([^,\]]+),([^\]]+)\]", text.replace(" ", ""))
        if found and found.group(1) == found.group(2):
            try:
                return read_formula(found.group(1), claim_id or "printed", symbols={"e": _e})
            except InputError:
                break
    raise ClaimsError(f"{claim_id}: needs a printed symmetric range \\xi \\in[-c,c]")


def _same_symbols(expr: sp.Matrix, reference: sp.Matrix) -> sp.Matrix:
    """``expr`` with its symbols renamed to those of ``reference`` with the same names."""
    names = {s.name: s for s in reference.free_symbols}
    return expr.subs({s: names[s.name] for s in expr.free_symbols if s.name in names})


@check("appendix_b_units")
def appendix_b_units(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """What the library assumes for Appendix B's 'unit major axis' and Appendix D's +-5 /s."""
    details: dict[str, object] = {}
    flows = {"shear (eq:flow)": shear_flow(), "plane Poiseuille": poiseuille_flow()}
    library_is_semi_axis = True
    depends = {}
    for name, flow in flows.items():
        general = faxen_translation(flow)
        library = faxen_velocities(flow).U
        at_one = _same_symbols(general.subs(a, 1), library)
        library_is_semi_axis &= sp.simplify(at_one - sp.Matrix(library)) == sp.zeros(3, 1)
        change = sp.simplify(general.subs(a, 1) - general.subs(a, sp.Rational(1, 2)))
        depends[name] = change != sp.zeros(3, 1)
        details[f"{name}: U for semi-major axis a"] = sp.sstr(list(general))
        details[f"{name}: U(a = 1) - U(a = 1/2) (unit semi-major vs unit major axis)"] = sp.sstr(
            list(change)
        )
    if not library_is_semi_axis:
        raise ClaimsError(f"{claim.id}: the library's Faxen law is not the a = 1 law")
    length, speed = (
        float(read_number(str(claim.data[k]), f"{claim.id}: [claim.data] {k}", error=ClaimsError))
        for k in ("body_length", "speed")
    )
    bound = printed_bound(printed, claim.id)
    half_range = printed_focal_half_range(printed, claim.id)
    details["printed focal half-range, in units of the semi-major axis"] = sp.sstr(half_range / _e)
    if sp.simplify(half_range / _e - 1) != 0:
        raise ClaimsError(f"{claim.id}: the printed focal range is not [-e, e]")
    applied = orientation.orientation_problem(0.0).u_max
    for text, unit in (("body length", length), ("semi-major axis", length / 2)):
        details[f"printed bound in units V/L with L = the {text} (Appendix A scales)"] = (
            f"{bound * unit / speed:g}"
        )
    details["bound the library applies to the dimensionless u"] = f"{applied:g}"
    shear_free = not depends["shear (eq:flow)"]
    reason = (
        "the library's Faxen integrals are those of a unit semi-major axis (equal to the a = 1 law); "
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
        "SymPy: Faxen's translational law for a semi-major axis a, compared with the library's "
        "law and evaluated at a = 1 and a = 1/2; the bound read from the Appendix D problem",
        reason,
        details=details,
        conclusion="'unit major axis' read as a unit semi-major axis; '+-5 per second' read as a "
        "bound on the dimensionless control",
    )
