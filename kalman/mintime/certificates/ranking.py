"""The extremals of one search ranked: certified in increasing final time, variants merged.

:class:`Ranking` holds the distinct extremals of a pass of
:func:`kalman.mintime.search.solve_min_time` and certifies them
(:func:`kalman.mintime.certificates.certificate.certify`) in increasing final
time until the fastest certified one is found and the runners-up are listed.
Extremals of one sequence with the same final time and nearly the same
durations are variants of one extremal (:func:`variant_of`): listed once, their
starts added.  Extremals found later (switching-function proposals) join the
order; certificates already computed are not computed again.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from kalman.errors import KalmanError
from kalman.mintime.certificates.certificate import MAXIMUM_CONDITION, certify
from kalman.mintime.context import SolveContext
from kalman.mintime.indirect.extremal import Extremal
from kalman.mintime.indirect.shooting import arc_start_costates
from kalman.mintime.solution import Candidate

__all__ = ["EQUAL_T", "VARIANT_DURATIONS", "VARIANT_T", "Ranking", "variant_of"]

#: extremals of one sequence whose final times agree to this (relative) and durations to
#: VARIANT_DURATIONS times T are variants of one extremal, listed once
VARIANT_T = 1e-8
VARIANT_DURATIONS = 1e-2
#: final times that agree to this (relative) are equal as far as a search establishes them
EQUAL_T = 1e-12


def variant_of(candidate: Candidate, kinds: tuple[str, ...], tau: np.ndarray) -> bool:
    """Whether the extremal ``(kinds, tau)`` is a variant of ``candidate`` (same sequence, same T)."""
    if candidate.kinds != kinds:
        return False
    T = float(np.sum(tau))
    durations = np.array([a.duration for a in candidate.arcs])
    return abs(T - candidate.T) <= VARIANT_T * candidate.T and bool(
        np.max(np.abs(durations - tau)) <= VARIANT_DURATIONS * candidate.T
    )


class Ranking:
    """The distinct extremals of one pass, certified in increasing final time.

    Certificates are computed once per extremal, when the extremal is first among
    the answer and the runners-up; extremals added later (proposals) join the order.
    """

    def __init__(self, context: SolveContext, sequences) -> None:
        self.context = context
        self.sequences = sequences
        self.found: dict[tuple, Extremal] = {}
        self._certificates: dict[tuple, tuple | None] = {}

    def add(self, entries: list[Extremal]) -> None:
        """Add extremals; one found again adds its starts (:meth:`Extremal.found_again`)."""
        for entry in entries:
            known = self.found.get(entry.key)
            self.found[entry.key] = entry if known is None else known.found_again(entry)

    def ordered(self) -> list[tuple[tuple, Extremal]]:
        """``(key, extremal)`` by final time, then sequence; final times within ``EQUAL_T``
        (relative) of the first of their group count as equal, so the lower sequence index
        comes first there: round-off does not choose between equal optima (mirror images)."""
        by_time = sorted(self.found.items(), key=lambda kv: (kv[1].T, kv[1].sequence))
        out: list[tuple[tuple, Extremal]] = []
        while len(out) < len(by_time):
            first = by_time[len(out)][1].T
            group = [kv for kv in by_time[len(out) :] if kv[1].T <= first + EQUAL_T * abs(first)]
            out += sorted(group, key=lambda kv: (kv[1].sequence, kv[1].T))
        return out

    def fails_maximum_condition(self, key: tuple) -> bool:
        """Whether the extremal was certified and fails the maximum condition."""
        known = self._certificates.get(key)
        if not known or known[1] is None:
            return False
        return any(c.name == MAXIMUM_CONDITION for c in known[1].failed())

    def _certificate(self, key: tuple, entry: Extremal, need: bool):
        """``(arcs, certificate or None)``, or ``None`` where the arcs cannot be integrated alone."""
        known = self._certificates.get(key, ())
        if known == () or (need and known is not None and known[1] is None):
            context = self.context
            kinds = self.sequences[entry.sequence]
            try:  # alone, an arc may fail where its batch did not (other steps)
                costates = arc_start_costates(context.shooting, kinds, entry.tau, entry.q)
                arcs = context.arcs(kinds, entry.tau, costates)
                cert = (
                    certify(
                        context.problem,
                        arcs,
                        samples_per_arc=context.options.samples_per_arc,
                        independent=context.options.independent_check,
                        propagator=context.propagator,
                    )
                    if need
                    else None
                )
                known = (arcs, cert)
            except KalmanError:
                known = None
            self._certificates[key] = known
        return known

    def certified(self) -> tuple[tuple | None, list[Candidate], int, int]:
        """The fastest certified extremal ``(candidate, extremal)``, the others, counts.

        Returns ``(best, candidates, certified, unintegrable)``: ``candidates`` are the
        other extremals by final time (variants of one listed once), ``certified`` how
        many distinct extremals passed, ``unintegrable`` how many could not be
        integrated alone for a certificate.
        """
        candidates: list[Candidate] = []
        best = None
        certified = unintegrable = 0
        for key, entry in self.ordered():
            kinds = self.sequences[entry.sequence]
            kept = ([best[0]] if best is not None else []) + candidates
            same = next((k for k, c in enumerate(kept) if variant_of(c, kinds, entry.tau)), None)
            if same is not None:  # a variant of an extremal already listed: counted there
                merged = dataclasses.replace(
                    kept[same], starts=kept[same].starts + entry.starts,
                    variants=kept[same].variants + 1,
                )  # fmt: skip
                if best is not None and same == 0:
                    best = (merged, best[1])
                else:
                    candidates[same - (best is not None)] = merged
                continue
            need = best is None or len(candidates) < self.context.options.runners_up
            known = self._certificate(key, entry, need)
            if known is None:
                unintegrable += 1
                continue
            arcs, cert = known
            if not need:
                cert = None
            T = float(sum(a.duration for a in arcs))
            if cert is not None and cert.passed:
                certified += 1
            candidate = Candidate(kinds, arcs, T, entry.residual, entry.starts, cert)
            if best is None and cert is not None and cert.passed:
                best = (candidate, entry)
            else:
                candidates.append(candidate)
        return best, candidates, certified, unintegrable
