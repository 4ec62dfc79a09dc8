"""Verdicts do not depend on how busy the machine is; the wall clock is only a safety net."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import time

from kalman.claims.registry import Outcome, Verdict, check, load_registry
from kalman.claims.report import SAFETY_FACTOR, render_json, run_claims, run_one, safety_seconds

#: a numerical claim that integrates trajectories (well under a second on an idle machine)
NUMERICAL = "response-times"

_BUSY = "import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass\n"


@check("test-sleeps-past-its-budget")
def _sleeps(claim, printed):
    time.sleep(3 * safety_seconds(claim))
    return Outcome(Verdict.CONFIRMED, "slept", "slept well")


def test_same_verdict_on_a_loaded_machine():
    """A numerical check run beside CPU-burning processes gives the same report as run alone."""
    registry = load_registry().select([NUMERICAL])
    alone = render_json(run_claims(registry))
    burners = [
        subprocess.Popen([sys.executable, "-c", _BUSY.format(seconds=120)]) for _ in range(2)
    ]
    try:
        time.sleep(0.5)  # let them take the CPUs
        loaded = render_json(run_claims(registry))
    finally:
        for p in burners:
            p.kill()
            p.wait()
    assert loaded == alone
    assert '"inconclusive": 0' in alone  # decided, not stopped by any limit


def test_the_safety_net_is_generous_and_says_so_when_reached():
    """The net is SAFETY_FACTOR budgets long; when hit the reason names it and this machine."""
    (claim,) = load_registry().select(["shape-parameter"]).claims
    assert safety_seconds(claim) == SAFETY_FACTOR * claim.budget_seconds >= 10 * 30
    short = dataclasses.replace(claim, check="test-sleeps-past-its-budget", budget_seconds=0.02)
    result = run_one(short, ())
    assert result.outcome.verdict is Verdict.INCONCLUSIVE
    assert result.outcome.reason == "safety budget of 0.2 s reached on this machine"
    assert result.seconds < 2


def test_a_broad_except_in_a_check_cannot_swallow_the_safety_net():
    """The net's exception is not an Exception, so ``except Exception`` in a check lets it pass."""

    @check("test-catches-everything")
    def _catches(claim, printed):
        end = time.monotonic() + 5
        while time.monotonic() < end:
            try:
                time.sleep(0.01)
            except Exception:  # noqa: BLE001 - the point of the test
                pass
        return Outcome(Verdict.CONFIRMED, "survived", "survived the net")

    (claim,) = load_registry().select(["shape-parameter"]).claims
    short = dataclasses.replace(claim, check="test-catches-everything", budget_seconds=0.02)
    assert run_one(short, ()).outcome.verdict is Verdict.INCONCLUSIVE
