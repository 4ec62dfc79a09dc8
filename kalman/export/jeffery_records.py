"""The Jeffery records of a system: its orientation equation, orbit and period.

Written wherever the orientation obeys Jeffery's form ``dtheta/dt = a + b cos
2theta + c sin 2theta`` (recognised from the equations by
:func:`kalman.analysis.orientation.orientation_equation`, never from the
model's name): the coefficients and the discriminant; for a field of the
closed-form arc structure (:func:`kalman.analysis.orientation.shear_arc_structure`)
the closed-form arc of :func:`kalman.analysis.jeffery.jeffery_solution`, a
record whose closed form is undefined for the model (NaN, as for a heading
that turns uniformly) skipped with the reason; otherwise the orbit of
:func:`kalman.analysis.orientation.jeffery_orbit` where the heading can turn
for ever, and the fixed points where it can stop.
"""

from __future__ import annotations

from collections.abc import Iterator

import sympy as sp

from kalman.analysis.jeffery import jeffery_solution
from kalman.analysis.orientation import jeffery_orbit, orientation_equation, shear_arc_structure
from kalman.errors import KalmanError
from kalman.export.records import Assumption, Derived, Entry, Skipped, nonzero
from kalman.systems.canonical import is_zero
from kalman.systems.faxen import E, r, shape_parameter
from kalman.systems.system import ControlSystem

__all__ = ["JEFFERY_GROUP", "jeffery_records"]

_JEFFERY = (
    ("jeffery-ratio", "Jeffery ratio k of tan(theta) = k tan(phi)"),
    ("jeffery-phase-rate", "Jeffery phase rate Omega = dphi/dt at constant u"),
    ("jeffery-initial-phase", "Jeffery phase phi_0 at t = 0, from theta_0"),
    ("jeffery-orbit", "Jeffery orbit theta(phi), phi = phi_0 + Omega t"),
    ("jeffery-y", "Jeffery orbit: Y(phi), y(t) = y_0 + Y(phi(t)) - Y(phi_0)"),
    ("jeffery-cos-integral", "Jeffery orbit: C(phi), int_0^t cos(theta) = C(phi(t)) - C(phi_0)"),
    ("jeffery-period", "Jeffery period of a full turn of theta"),
)
JEFFERY_GROUP = "Jeffery orbit and period (records jeffery-*)"
#: the field of kalman.analysis.jeffery.JefferySolution behind each record of _JEFFERY
_JEFFERY_FIELDS = (
    "ratio", "phase_rate", "initial_phase", "theta_of_phase", "y_of_phase", "cos_of_phase",
    "period",
)  # fmt: skip


def _sentences(angle: sp.Symbol, lateral: sp.Symbol | None) -> dict[str, tuple]:
    """The sentence introducing each record, in the model's own angle (and lateral state)."""
    th = ("$", angle, "$")
    out = {
        "jeffery-coefficients": (
            r"The orientation obeys Jeffery's form $\dot{",
            angle,
            "} = a + b"
            r" \cos 2",
            angle,
            r" + c \sin 2",
            angle,
            "$, with $(a, b, c) =$",
        ),
        "jeffery-discriminant": (
            "Its discriminant, positive where ",
            *th,
            " turns for ever and non-positive where it has fixed points, is $a^2 - b^2 - c^2 =$",
        ),
        "jeffery-ratio": (
            r"The substitution $\tan ",
            angle,
            r" = k \tan\phi$ makes the Jeffery"
            r" phase $\phi$ turn uniformly at a constant control, with the ratio"
            " $k =$",
        ),
        "jeffery-phase-rate": (
            r"The phase turns at the rate $\Omega = \mathrm{d}\phi/"
            r"\mathrm{d}t =$",
        ),
        "jeffery-initial-phase": (
            r"It starts from the phase $\phi_0$ of the initial heading"
            r" $\theta_0$, $\phi_0 =$",
        ),
        "jeffery-orbit": (
            "and along the orbit ",
            *th,
            r" is a function of $\phi = \phi_0 + \Omega"
            r" t$, $\theta(\phi) =$",
        ),
        "jeffery-period": ("A full turn of ", *th, " takes the period $T =$"),
        "jeffery-fixed-points": (
            "Where $a^2 - b^2 - c^2 \\le 0$ the fixed orientations, modulo"
            r" $\pi$, are",
        ),
    }
    if lateral is not None:
        out["jeffery-y"] = (
            "The lateral position is $",
            lateral,
            "(t) = ",
            lateral,
            r"_0 + Y(\phi(t)) - Y(\phi_0)$ with $Y(\phi) =$",
        )
        out["jeffery-cos-integral"] = (
            r"and $\int_0^t \cos ",
            angle,
            r"\,\mathrm{d}s ="
            r" C(\phi(t)) - C(\phi_0)$ with $C(\phi) =$",
        )
    return out


def jeffery_records(system: ControlSystem, label: str) -> Iterator[Entry]:
    """Jeffery records wherever the orientation equation has Jeffery's form (chosen by structure).

    Every such system gets the coefficients ``(a, b, c)`` and the discriminant;
    a field of the closed-form arc structure gets the closed-form arc of
    :func:`kalman.analysis.jeffery.jeffery_solution`, any other the orbit of
    :func:`kalman.analysis.orientation.jeffery_orbit` where it can rotate and
    the fixed points where it can stop.
    """
    try:
        eq = orientation_equation(system)
    except KalmanError as exc:
        yield Skipped(f"{label}-jeffery", JEFFERY_GROUP, f"no Jeffery orbit: {exc}")
        return
    here = "kalman.analysis.orientation.orientation_equation"
    form = f"d{eq.angle}/dt = a + b cos 2{eq.angle} + c sin 2{eq.angle}"
    try:
        lateral = shear_arc_structure(system).states[1]
    except KalmanError:
        lateral = None
    said = _sentences(eq.angle, lateral)
    yield Derived(f"{label}-jeffery-coefficients", f"Jeffery coefficients (a, b, c) of {form}",
                  sp.ImmutableMatrix([eq.a, eq.b, eq.c]), f"{here}, proved by the CAS",
                  sentence=said["jeffery-coefficients"])  # fmt: skip
    delta = eq.discriminant
    yield Derived(f"{label}-jeffery-discriminant", "Jeffery discriminant a^2 - b^2 - c^2",
                  delta, f"{here}: rotation where > 0, fixed points where <= 0",
                  sentence=said["jeffery-discriminant"])  # fmt: skip
    controls = ", ".join(c.name for c in system.controls)
    try:
        solution = jeffery_solution(system)
    except KalmanError:
        solution = None
    if solution is not None:
        st = shear_arc_structure(system)
        (u,) = system.controls
        moved = {"E": st.shape, u.name: st.turning, f"{u.name}*y": st.shear * st.states[1]}
        under = ", ".join(f"{k} -> {sp.sstr(v)}" for k, v in moved.items() if sp.sstr(v) != k)
        under = f" under {under}" if under else ""
        turning: str | Assumption = (
            f"{u.name} constant and non-zero"
            if st.turning == u
            else Assumption((f"{u.name} constant, ", nonzero(st.turning)))
        )
        for (suffix, title), attribute in zip(_JEFFERY, _JEFFERY_FIELDS, strict=True):
            expr = getattr(solution, attribute)
            how = f"kalman.analysis.jeffery.jeffery_solution().{attribute}{under}"
            if _undefined(expr):
                reason = (f"the closed form {attribute} of the normal form is undefined here "
                          f"(it evaluates to {sp.sstr(expr)}{under})")  # fmt: skip
                yield Skipped(f"{label}-{suffix}", title, reason)
                continue
            if expr.has(sp.asinh):  # printed as log, which both LaTeX parsers read
                expr, how = expr.rewrite(sp.log), f"{how}, asinh(z) = log(z + sqrt(z^2 + 1))"
            yield Derived(f"{label}-{suffix}", title, expr, how, (turning,), sentence=said[suffix])
        return
    rotating = f"{controls} constant, a^2 - b^2 - c^2 > 0"
    if not delta.is_nonpositive:
        orbit = jeffery_orbit(eq)
        how = f"kalman.analysis.orientation.jeffery_orbit ({orbit.proof})"
        if not is_zero(orbit.shift):  # the phase is measured from the axis psi/2
            said["jeffery-ratio"] = (r"The substitution $\tan(", eq.angle, r" - \psi/2) = k \tan\phi$,"
                                     r" with $\psi = ", orbit.shift, r"$, makes the Jeffery phase"
                                     r" $\phi$ turn uniformly at a constant control, with $k =$")  # fmt: skip
        for (suffix, title), expr in zip(
            _JEFFERY[:2] + _JEFFERY[3:4],
            (orbit.ratio, orbit.phase_rate, orbit.theta_of_phase),
            strict=True,
        ):
            yield Derived(f"{label}-{suffix}", title, expr, how, (rotating,), sentence=said[suffix])
        aspect = {E: shape_parameter(r)} if E in system.parameters else {}
        yield Derived(f"{label}-jeffery-period", _JEFFERY[6][1], eq.period_in(aspect),
                      f"{here}: 2 pi/sqrt(a^2 - b^2 - c^2)", (rotating,),
                      sentence=said["jeffery-period"])  # fmt: skip
    if not delta.is_positive and not is_zero(eq.b**2 + eq.c**2):
        yield Derived(f"{label}-jeffery-fixed-points",
                      f"fixed orientations mod pi of {form}",
                      sp.ImmutableMatrix(eq.fixed_points), f"{here}.fixed_points",
                      (f"{controls} constant, a^2 - b^2 - c^2 <= 0",),
                      sentence=said["jeffery-fixed-points"])  # fmt: skip


def _undefined(expr: sp.Basic) -> bool:
    """Whether ``expr`` is, or contains, NaN or a complex or real infinity."""
    return bool(expr.has(sp.nan, sp.zoo, sp.oo, -sp.oo))
