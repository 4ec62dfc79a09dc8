"""Model-mutation harness: perturb one model quantity in a copy and see which verdicts change.

Each perturbation (a Faxén coefficient of the rotation rate, the shape relation
``E(r)``, the sign of the Silverman-Meadows recursion, the sign of the Poisson
bracket) is applied by patching the function the checks call, for the duration
of one run of the analytic claims; the checks that declare a dependency on it
(``kalman.checks.reading.MODEL_DEPENDENCIES``) must change verdict, or, for a claim
already refuted, its derived quantity.
Run ``python benchmarks/model_mutation.py``.
"""

from __future__ import annotations

import importlib
from contextlib import ExitStack
from unittest import mock

import sympy as sp

from kalman.analysis import controllability, pontryagin
from kalman.analysis.linearise import total_derivative
from kalman.checks.reading import MODEL_DEPENDENCIES
from kalman.claims.registry import load_registry, registered_check
from kalman.systems.models import clear_cache as clear_model_cache
from kalman.systems.models import swimmer_in_shear
from kalman.systems.system import ControlSystem

CHECK_MODULES = ("analytic", "kalman_claims", "hamiltonian_claims", "singular_arcs")


def _faxen_mutated() -> ControlSystem:
    system = swimmer_in_shear()
    (E,) = system.parameters
    field = sp.Matrix(system.field)
    field[2] = field[2].subs(E, sp.Rational(11, 10) * E)
    return ControlSystem(
        system.name, system.states, system.controls, system.parameters, sp.ImmutableMatrix(field)
    )


def _signed_recursion(lin, order):
    blocks = [controllability.canonical_matrix(lin.B)]
    for _ in range(order):
        nxt = total_derivative(blocks[-1], lin) + lin.A * blocks[-1]
        blocks.append(controllability.canonical_matrix(nxt))
    return tuple(blocks)


_bracket = pontryagin.poisson_bracket

MUTATIONS = {
    "Faxén coefficient": [
        (f"kalman.checks.{m}.swimmer_in_shear", _faxen_mutated) for m in CHECK_MODULES
    ],
    "shape relation": [
        ("kalman.checks.analytic.shape_parameter", lambda r: (r**2 - 1) / (r**2 + 2)),
    ],
    "recursion sign": [("kalman.analysis.controllability.silverman_meadows", _signed_recursion)],
    "bracket sign": [
        ("kalman.analysis.pontryagin.poisson_bracket", lambda F, G, z, p: -_bracket(F, G, z, p)),
    ],
}


def _clear_caches() -> None:
    clear_model_cache()
    for name in CHECK_MODULES:
        module = importlib.import_module(f"kalman.checks.{name}")
        for attribute in vars(module).values():
            if hasattr(attribute, "cache_clear"):
                attribute.cache_clear()


def _verdicts(claims) -> dict[str, str]:
    _clear_caches()
    out = {}
    for claim in claims:
        try:
            outcome = registered_check(claim.check)(claim, claim.printed_latex)
            out[claim.id] = (
                outcome.verdict.value,
                sp.sstr(outcome.derived),
                repr(sorted(outcome.details.items())),
            )
        except Exception as exc:  # noqa: BLE001 -- a check broken by a mutation is a change too
            out[claim.id] = (f"error: {type(exc).__name__}", "", "")
    return out


def main() -> None:
    """Print, per mutation, the claims whose verdict changed and those expected to."""
    registry = load_registry()
    claims = [c for c in registry.claims if c.check in MODEL_DEPENDENCIES]
    baseline = _verdicts(claims)
    caught = expected_total = verdicts = 0
    for mutation, patches in MUTATIONS.items():
        with ExitStack() as stack:
            for target, replacement in patches:
                stack.enter_context(mock.patch(target, replacement))
            mutated = _verdicts(claims)
        changed = {c.id for c in claims if mutated[c.id] != baseline[c.id]}
        verdict_changed = {c.id for c in claims if mutated[c.id][0] != baseline[c.id][0]}
        expected = {c.id for c in claims if mutation in MODEL_DEPENDENCIES[c.check]}
        caught += len(changed & expected)
        verdicts += len(verdict_changed & expected)
        expected_total += len(expected)
        print(
            f"{mutation}: {len(changed & expected)}/{len(expected)} dependent claims changed "
            f"({len(verdict_changed & expected)} in verdict)"
        )
        for claim_id in sorted(expected | changed):
            if claim_id in verdict_changed:
                mark = "verdict"
            elif claim_id in changed:
                mark = "derived"  # same verdict, different derived quantity or details
            else:
                mark = "UNCHANGED"
            note = "" if claim_id in expected else " (not declared dependent)"
            print(
                f"    {mark:9} {claim_id}: {baseline[claim_id][0]} -> {mutated[claim_id][0]}{note}"
            )
    _clear_caches()
    print(
        f"\ndependent claims that changed: {caught}/{expected_total}, "
        f"of them in verdict: {verdicts}"
    )


if __name__ == "__main__":
    main()
