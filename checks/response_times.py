"""Check of Appendix A (``robustness.toml``): flow response times for a Leishmania cell.

The printed shape, length and speed scales, shear bound and response times are the set-up
(:class:`ResponseSetup`); the declared protocols (levels in units of the printed bound) are
simulated with :mod:`kalman.checks.experiments.response`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from kalman.checks.claim_data import data_value, data_values, fmt
from kalman.checks.experiments.response import Scales, ramped_switching, response_time_study
from kalman.checks.policy import Case, sweep_outcome
from kalman.checks.printed import RESPONSE, read, read_given
from kalman.claims.registry import Claim, Outcome, check
from kalman.claims.settings import PrintedSettings
from kalman.errors import ClaimsError, ParameterError
from kalman.simulation.trajectory import shape_parameters
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

__all__ = ["ResponseSetup", "decide_response_times", "response_setup"]


# Appendix A: flow response times
# ---------------------------------------------------------------------------


def _protocols(
    data: Mapping[str, object], claim_id: str, bound: float
) -> list[tuple[str, tuple, tuple, float]]:
    """The declared switching protocols: ``switch times; levels (in units of the bound); angle``."""
    if "protocols" not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks 'protocols'")
    protocols = []
    for text in data["protocols"]:
        parts = str(text).split(";")
        if len(parts) != 3:
            raise ClaimsError(f"{claim_id}: protocol {text!r} needs 'switch times; levels; angle'")
        times, levels = (data_values({"p": p}, "p", claim_id) for p in parts[:2])
        levels = tuple(level * bound for level in levels)
        protocols.append((str(text), times, levels, data_value({"p": parts[2]}, "p", claim_id)))
    return protocols


@dataclass(frozen=True)
class ResponseSetup:
    """The settings Appendix A prints: shape, length and speed scales, shear bound, response times."""

    aspect_ratio: float
    body_length: float
    speed: float
    shear_bound: float
    ramps: tuple[float, ...]


def response_setup(settings: PrintedSettings, claim_id: str = "") -> ResponseSetup:
    """The printed Appendix A set-up (micrometres, seconds); every value must be positive."""
    ramps = tuple(float(s.value) / 1000 for s in settings.all("response time"))  # ms -> s
    values = {
        key: float(settings[key].value) for key in ("shape", "body length", "speed", "shear bound")
    }
    bad = [k for k, v in values.items() if not v > 0] + (
        ["response time"] if min(ramps) <= 0 else []
    )
    if bad:
        raise ClaimsError(f"{claim_id}: the printed {', '.join(bad)} must be positive")
    return ResponseSetup(
        values["shape"], values["body length"], values["speed"], values["shear bound"], ramps
    )


def _response_reader(claim: Claim, printed: tuple[str, ...]) -> ResponseSetup:
    setup = response_setup(read(claim, printed, RESPONSE), claim.id)
    for _, times, levels, _ in _protocols(claim.data, claim.id, setup.shear_bound):
        for ramp in setup.ramps:
            try:
                ramped_switching(times, levels, ramp)
            except ParameterError as exc:
                raise ClaimsError(
                    f"{claim.id}: a response time of {1000 * ramp:g} ms does not fit the "
                    f"declared protocols ({str(exc).splitlines()[0]})"
                ) from None
    return setup


def decide_response_times(
    system: ControlSystem,
    data: Mapping[str, object],
    printed: Sequence[str],
    claim_id: str = "",
) -> Outcome:
    """Endpoint gaps between the response times, for every declared protocol, on two scales."""
    setup = response_setup(read_given(claim_id, printed, RESPONSE), claim_id)
    scales = Scales(setup.body_length, setup.speed)
    ramps = setup.ramps
    duration = data_value(data, "duration", claim_id)
    parameters = shape_parameters(setup.aspect_ratio)
    max_shear = setup.shear_bound
    cases, details = [], {"ramps (s)": [fmt(v) for v in ramps]}
    for k, (text, switch_times, levels, angle) in enumerate(
        _protocols(data, claim_id, max_shear), 1
    ):
        args = (system, switch_times, levels, ramps, (0.0, 0.0, angle), duration)
        study = response_time_study(*args, scales, parameters, max_shear=max_shear)
        half = response_time_study(
            *args, Scales(scales.length / 2, scales.speed), parameters, max_shear=max_shear
        )
        free = scales.speed * duration * np.array([math.cos(angle), math.sin(angle)])
        deflection = float(min(np.hypot(*(p - free)) for p in study.endpoints))
        tag = f"protocol {k}"
        details[f"{tag}: switch times (s); levels (1/s); initial angle"] = text
        details[f"{tag}: endpoints (um)"] = [[fmt(c) for c in p] for p in study.endpoints]
        details[f"{tag}: largest endpoint gap (um)"] = fmt(study.largest_gap)
        details[f"{tag}: smallest distance from the no-flow endpoint (um)"] = fmt(deflection)
        details[f"{tag}: largest endpoint shift with L = body length / 2 (um)"] = fmt(
            float(np.max(np.abs(half.endpoints - study.endpoints)))
        )
        cases.append(
            Case(tag, "gap below the flow's own deflection", study.largest_gap, deflection, "<")
        )
        cases.append(Case(tag, "gap below one body length", study.largest_gap, scales.length, "<"))
    details["time unit L/V (s)"] = fmt(scales.time)
    details["dimensionless shear bound"] = fmt(max_shear * scales.time)
    gaps = [c.value for c in cases[::2]]
    ratios = [c.value / c.threshold for c in cases[::2]]
    return sweep_outcome(
        cases,
        "dimensionless eq:motion simulated under piecewise-linear ramps, rescaled by L and L/V; "
        "largest pairwise endpoint distance between the response times",
        details=details,
        conclusion=(
            f"over the declared protocols the endpoints after {fmt(duration)} s differ by "
            f"{fmt(min(gaps))} to {fmt(max(gaps))} um, {fmt(min(ratios))} to "
            f"{fmt(max(ratios))} of the deflection the flow itself causes"
        ),
    )


@check("response_times", reader=_response_reader)
def response_times(claim: Claim, printed: tuple[str, ...]) -> Outcome:
    """Approximately the same endpoint for response times of 1, 10 and 50 ms."""
    _response_reader(claim, printed)
    return decide_response_times(swimmer_in_shear(), claim.data, printed, claim.id)
