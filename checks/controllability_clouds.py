"""Check of Section 3 and Appendix C (``robustness.toml``): the controllability clouds of
fig:controllability, panel by panel.

The printed Appendix C control gives the amplitude and frequency multipliers
(:func:`appendix_c_control`), the printed initial states and shear the set-up
(:class:`CloudSetup`); the clouds are drawn with :mod:`kalman.checks.experiments.clouds`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.analysis.controllability import kalman_determinant
from kalman.analysis.linearise import linearise
from kalman.checks.claim_data import data_value, data_values, fmt
from kalman.checks.experiments.clouds import (
    amplitude_exponent,
    controllability_cloud,
    kalman_range,
    principal_spread,
    subspace_angle,
)
from kalman.checks.policy import Case, sweep_outcome
from kalman.checks.printed import CLOUDS, read, read_given
from kalman.claims.registry import Claim, Outcome, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError
from kalman.latex.plain_text import sympy_value
from kalman.mintime.problem import shift_invariant
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = [
    "CloudSetup",
    "angle_states",
    "appendix_c_control",
    "cloud_setup",
    "decide_clouds",
    "unit_free_ratio",
]


# Figure 2 / Appendix C: controllability clouds
# ---------------------------------------------------------------------------

#: panel -> (reference control: "rest" or "shear", printed initial state, coordinates, shape)
_PANELS = {
    "a": ("rest", 0, ("x", "y"), "covered"),
    "b": ("rest", 0, ("x", "y", "theta"), "thin"),
    "d": ("rest", 1, ("x", "y"), "thin"),
    "e": ("rest", 2, ("x", "y"), "thin"),
    "f": ("shear", 0, ("x", "y", "theta"), "covered"),
}


@dataclass(frozen=True)
class CloudSetup:
    """The settings Section 3 and Appendix C print for the clouds of fig:controllability.

    Attributes
    ----------
    amplitude : float
        The factor of the perturbation (``1/30``).
    frequencies : (float, float)
        The multipliers of ``omega_1 t`` and ``omega_2 t`` (``10``, ``100``).
    starts : tuple of (float, float, float)
        The printed initial states: panels (a), (b), (c), (f); panel (d); panel (e).
    shear : float
        The reference control of panels (c) and (f) (``ubar = 20``).
    """

    amplitude: float
    frequencies: tuple[float, float]
    starts: tuple[tuple[float, float, float], ...]
    shear: float


def _sine_term(term: sp.Expr, amplitude_of: sp.Symbol, frequency_of: sp.Symbol, t: sp.Symbol):
    """``(a, f)`` of a term ``a * amplitude_of * sin(f * frequency_of * t + phase)``, or ``None``."""
    factor = sp.simplify(term / amplitude_of)
    sines = factor.atoms(sp.sin)
    if len(sines) != 1 or factor.free_symbols - sines.pop().free_symbols:
        return None
    (sine,) = factor.atoms(sp.sin)
    a = sp.simplify(factor / sine)
    argument = sp.expand(sine.args[0])
    f = sp.simplify(argument.coeff(frequency_of) / t)
    if not (a.is_number and f.is_number and a.is_real and f.is_real):
        return None
    return a, f


def appendix_c_control(law: sp.Expr, claim_id: str = "") -> tuple[float, tuple[float, float]]:
    """The amplitude and the two frequency multipliers of a printed Appendix C control.

    The printed ``ubar + a (u_1 sin(f_1 omega_1 t + phi_1) + u_2 sin(f_2 omega_2 t + phi_2))``
    must have that form (any arrangement), one amplitude ``a > 0`` for both sines, and
    positive ``f_1``, ``f_2``.

    Raises
    ------
    ClaimsError
        If the formula has another form.
    """
    symbols = {s.name: s for s in law.free_symbols}
    need = ("u_bar", "u_1", "u_2", "omega_1", "omega_2", "phi_1", "phi_2", "t")
    if set(symbols) != set(need):
        missing = sorted(set(need) - set(symbols))
        raise ClaimsError(
            f"{claim_id}: the printed control must be ubar + a (u_1 sin(f_1 omega_1 t + phi_1) "
            f"+ u_2 sin(f_2 omega_2 t + phi_2)); it lacks {', '.join(missing) or 'nothing'} "
            f"and has {', '.join(sorted(set(symbols) - set(need))) or 'nothing'} besides"
        )
    expanded = sp.expand(law)
    if sp.simplify(expanded.coeff(symbols["u_bar"]) - 1) != 0:
        raise ClaimsError(f"{claim_id}: the printed control must be ubar plus the perturbation")
    rest = sp.expand(expanded - symbols["u_bar"])
    found = []
    for k in (1, 2):
        part = sum(
            (term for term in sp.Add.make_args(rest) if symbols[f"u_{k}"] in term.free_symbols),
            sp.Integer(0),
        )
        read = _sine_term(part, symbols[f"u_{k}"], symbols[f"omega_{k}"], symbols["t"])
        phase = (
            None
            if read is None
            else sp.expand(
                sp.expand(part / symbols[f"u_{k}"] / read[0]).atoms(sp.sin).pop().args[0]
                - read[1] * symbols[f"omega_{k}"] * symbols["t"]
            )
        )
        if read is None or phase != symbols[f"phi_{k}"]:
            raise ClaimsError(
                f"{claim_id}: the term in u_{k} must be a u_{k} sin(f omega_{k} t + phi_{k})"
            )
        found.append(read)
        rest = sp.expand(rest - part)
    if rest != 0:
        raise ClaimsError(f"{claim_id}: the printed control has the extra terms {sp.sstr(rest)}")
    (a1, f1), (a2, f2) = found
    if sp.simplify(a1 - a2) != 0 or not a1 > 0 or not (f1 > 0 and f2 > 0):
        raise ClaimsError(
            f"{claim_id}: the two sines need one positive amplitude and positive frequency "
            f"multipliers, got {sp.sstr(a1)}, {sp.sstr(a2)} and {sp.sstr(f1)}, {sp.sstr(f2)}"
        )
    return float(a1), (float(f1), float(f2))


def cloud_setup(settings: PrintedSettings, claim_id: str = "") -> CloudSetup:
    """The clouds' set-up from their printed settings (the control, three starts, the shear)."""
    controls, starts = settings.all("control"), settings.all("initial state")
    shears = settings.all("reference shear")
    if len(controls) != 1 or len(starts) != 3 or len(shears) != 1:
        raise ClaimsError(
            f"{claim_id}: needs the printed control, the three initial states of panels "
            "(a, b, c, f), (d), (e) and the reference shear"
        )
    amplitude, frequencies = appendix_c_control(sympy_value(controls[0].value), claim_id)
    return CloudSetup(
        amplitude=amplitude,
        frequencies=frequencies,
        starts=tuple(s.floats() for s in starts),
        shear=float(shears[0].value),
    )


def _clouds_reader(claim: Claim, printed: tuple[str, ...]) -> CloudSetup:
    return cloud_setup(read(claim, printed, CLOUDS), claim.id)


def angle_states(system: ControlSystem) -> frozenset[str]:
    """The states that are angles of the model: its field is ``2 pi``-periodic in them."""
    field = sp.ImmutableMatrix(system.field)
    return frozenset(s.name for s in system.states if shift_invariant(field, s, 2 * sp.pi))


def unit_free_ratio(cloud, names: Sequence[str], angles: frozenset[str]) -> float:
    """Smallest over largest principal spread with lengths and angles each on their own scale.

    The lengths among ``names`` are divided by their common RMS spread and the angles by
    theirs, so the ratio is the same in any unit of length and of angle (a ratio of the
    raw spreads mixes metres and radians when both are present); with coordinates of one
    kind only it is the ratio of the raw spreads.
    """
    points = cloud.deviations[:, cloud.columns(names)]
    centred = points - points.mean(axis=0)
    groups = [[i for i, n in enumerate(names) if (n in angles) == kind] for kind in (False, True)]
    for group in groups:
        if group:
            scale = math.sqrt(float(np.mean(centred[:, group] ** 2)))
            if scale > 0:
                centred[:, group] /= scale
    singular = np.linalg.svd(centred, compute_uv=False)
    full = np.zeros(len(names))
    full[: singular.size] = singular
    return float(full[-1] / full[0]) if full[0] > 0 else 0.0


def _until(cloud, t: float):
    """The same cloud cut at the sample time ``t`` (the clouds of horizon ``t``)."""
    k = int(np.argmin(np.abs(cloud.t - t)))
    if not math.isclose(cloud.t[k], t, rel_tol=0, abs_tol=1e-12):
        raise ClaimsError(f"clouds: t = {t:g} is not a sample time of the cloud")
    return dataclasses.replace(
        cloud,
        t=cloud.t[: k + 1],
        reference=cloud.reference[: k + 1],
        perturbed=cloud.perturbed[:, : k + 1],
    )


def decide_clouds(
    system: ControlSystem,
    data: Mapping[str, object],
    printed: Sequence[str],
    claim_id: str = "",
) -> Outcome:
    """Decide the statements (a)-(f) of ``fig:controllability`` at every declared horizon.

    Each panel's statement is a part of the claim (its two readings, the amplitude
    exponent and the shape of the cloud, are alternatives); the shape is measured
    with lengths and angles each on their own scale (:func:`unit_free_ratio`), so no
    threshold depends on the units.  The amplitude exponent is the reading the paper's
    words support (:attr:`~kalman.checks.policy.Case.supported`): the figure illustrates
    local (partial) controllability, whose test is whether a direction is reached at
    first order in the control (exponent 1) or only at second order (exponent 2), and it
    names the lack of partial controllability by the linearisation's own conditions
    (cos theta0 = 0, or sin theta0 = 0 and y0 = 0).  A panel whose exponent fails at every
    horizon is refuted whatever its shape gives; confirming it needs both readings.
    """
    setup = cloud_setup(read_given(claim_id, printed, CLOUDS), claim_id)
    r = data_value(data, "aspect_ratio", claim_id)
    horizons = data_values(data, "t_finals", claim_id)
    count = int(data_value(data, "count", claim_id))
    seed = int(data_value(data, "seed", claim_id))
    amplitude = setup.amplitude
    factor = data_value(data, "amplitude_factor", claim_id)
    exponent_limit = data_value(data, "exponent", claim_id)
    references = {"rest": data_value(data, "ubar_rest", claim_id), "shear": setup.shear}
    parameters = shape_parameters(r)
    angles = angle_states(system)
    t_max = max(horizons)
    points = int(data_value(data, "samples_per_unit_time", claim_id) * t_max) + 1
    clouds = {}
    for key_u, start, _, _ in _PANELS.values():
        key = (key_u, start)
        if key in clouds:
            continue
        ubar, z0 = references[key_u], setup.starts[start]
        common = dict(
            t_final=t_max, count=count, seed=seed, frequencies=setup.frequencies, points=points
        )
        clouds[key] = (ubar,) + tuple(
            controllability_cloud(system, z0, ubar, parameters, amplitude=a, **common)
            for a in (amplitude, amplitude / factor)
        )
    details: dict[str, object] = {}
    cases = []
    for t_final in horizons:
        tag = f"T = {fmt(t_final)}"
        for panel, (key_u, start, names, expected) in _PANELS.items():
            ubar, full, small = clouds[(key_u, start)]
            full, small = _until(full, t_final), _until(small, t_final)
            spread, spread_small = principal_spread(full, names), principal_spread(small, names)
            exponents = amplitude_exponent(spread, spread_small, factor)
            shape = unit_free_ratio(full, names, angles)
            reach = kalman_range(
                system, ubar, full.reference[-1], parameters, names=names, t=t_final
            )
            setting = f"{tag}, ({panel}) {'/'.join(names)}"
            sense = ">" if expected == "thin" else "<"
            part = f"({panel}) {expected} in {'/'.join(names)}"
            cases.append(
                Case(
                    setting,
                    f"{expected}: thin-axis amplitude exponent {sense} {fmt(exponent_limit)}",
                    float(exponents[-1]),
                    exponent_limit,
                    sense,
                    part=part,
                    supported=True,
                )
            )
            cases.append(
                Case(
                    setting,
                    f"{expected}: smallest/largest spread (lengths and angles each on their own "
                    f"scale) {'<' if expected == 'thin' else '>'} the amplitude",
                    shape,
                    amplitude,
                    "<" if expected == "thin" else ">",
                    part=part,
                )
            )
            prefix = (
                f"{tag} ({panel}) ubar={fmt(ubar)}, theta0={fmt(full.reference[0, 2])}, "
                f"{'/'.join(names)}"
            )
            details[f"{prefix}: principal std devs"] = [fmt(v) for v in spread.deviations]
            details[f"{prefix}: amplitude exponents"] = [f"{v:.3f}" for v in exponents]
            details[f"{prefix}: smallest/largest spread, raw and unit-free"] = [
                fmt(spread.ratio),
                fmt(shape),
            ]
            details[f"{prefix}: Kalman rank at T"] = f"{reach.rank} of {len(names)}"
            details[f"{prefix}: angle(thin axis, Kalman range) deg"] = (
                f"{math.degrees(subspace_angle(spread.thin_axis, reach.basis)):.3f}"
            )
        for panel, key in (("c", ("shear", 0)), ("a inset", ("rest", 0))):
            full = _until(clouds[key][1], t_final)
            relative = full.largest_deviation() / full.path_length()
            cases.append(
                Case(
                    f"{tag}, ({panel})",
                    "close to the reference: max |z - zbar| / path length < the amplitude",
                    relative,
                    amplitude,
                    "<",
                    part=f"({panel}) close to the reference",
                )
            )
    delta_rest = kalman_determinant(linearise(system, data_value(data, "ubar_rest", claim_id)))
    details["Kalman determinant at ubar_rest (exact)"] = sp.sstr(delta_rest)
    details["printed control: amplitude, frequency multipliers"] = [
        fmt(amplitude),
        [fmt(f) for f in setup.frequencies],
    ]
    return sweep_outcome(
        cases,
        f"{count} seeded Appendix C controls per panel, r = {fmt(r)}, clouds cut at each declared "
        "T; principal std devs of z(T) - zbar(T), their scaling under amplitude / "
        f"{fmt(factor)}, and the Kalman range at zbar(T)",
        details=details,
        conclusion="; ".join(
            f"{c.setting}: {c.reading.split(': ', 1)[1]} fails ({fmt(c.value)})"
            for c in cases
            if not c.holds
        ),
    )


@check("controllability_clouds", reader=_clouds_reader)
def controllability_clouds(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """The caption of ``fig:controllability``, panel by panel."""
    _clouds_reader(claim, printed)
    return decide_clouds(swimmer_in_shear(), claim.data, printed, claim.id)
