"""Running claims checks and writing the report (terminal table, JSON, Markdown).

Every report is a function of the registry and the library alone: claims are
run in registry order, results are gathered in that order whatever the
number of worker processes, and wall times appear only when asked for.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from kalman.claims.registry import (
    Claim,
    Outcome,
    Registry,
    Verdict,
    load_registry,
    registered_check,
)
from kalman.claims.schedule import load_costs, record_costs, submission_order
from kalman.systems.derivation_cache import run_cache

__all__ = [
    "ClaimResult",
    "paper_transcription_problems",
    "render_json",
    "render_markdown",
    "render_table",
    "run_claims",
    "write_atomically",
]

SCHEMA_VERSION = 1


@dataclass(frozen=True)
class ClaimResult:
    """A claim, what its check found, and the measured wall time."""

    claim: Claim
    outcome: Outcome
    seconds: float
    printed: tuple[str, ...]


class _Budget(Exception):
    pass


def _alarm(signum, frame):  # pragma: no cover - signal handler
    raise _Budget


def run_one(claim: Claim, printed: tuple[str, ...]) -> ClaimResult:
    """Run one check within its time budget; any failure becomes ``inconclusive``.

    The budget counts the CPU time of this process (``ITIMER_PROF``), not wall
    time, so that the load of the machine or the number of workers does not
    decide a verdict.
    """
    start = time.perf_counter()
    cpu_start = time.thread_time()
    # signals reach only the main thread (a Dask worker runs tasks in a thread pool): there
    # the budget is applied after the check, to the CPU time of its thread, so the verdict is
    # the one an interrupted run would give
    use_alarm = (
        hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    )
    if use_alarm:
        previous = signal.signal(signal.SIGPROF, _alarm)
        signal.setitimer(signal.ITIMER_PROF, claim.budget_seconds)
    try:
        outcome = registered_check(claim.check)(claim, printed)
        if not isinstance(outcome, Outcome):
            raise TypeError(f"check {claim.check!r} returned {type(outcome).__name__}")
    except _Budget:
        outcome = _over_budget(claim)
    except Exception as exc:  # a failing check must not stop the run
        where = traceback.extract_tb(exc.__traceback__)[-1]
        outcome = Outcome(
            Verdict.INCONCLUSIVE,
            "the check raised an error",
            f"check raised {type(exc).__name__}: {exc}".splitlines()[0][:200],
            details={"raised_at": f"{Path(where.filename).name}:{where.lineno}"},
        )
    finally:
        if use_alarm:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.signal(signal.SIGPROF, previous)
    if not use_alarm and time.thread_time() - cpu_start > claim.budget_seconds:
        outcome = _over_budget(claim)
    return ClaimResult(claim, outcome, time.perf_counter() - start, printed)


def _over_budget(claim: Claim) -> Outcome:
    """The outcome of a check that exceeded its time budget."""
    return Outcome(
        Verdict.INCONCLUSIVE,
        "time budget exceeded",
        f"CPU time budget of {claim.budget_seconds:g} s exceeded",
    )


def _run_in_worker(args: tuple[tuple[str, ...], str, tuple[str, ...] | None]) -> ClaimResult:
    folders, claim_id, printed = args
    registry = load_registry(folders)
    claim = registry.get(claim_id)
    result = run_one(claim, printed if printed is not None else claim.printed_latex)
    return dataclasses.replace(result, claim=dataclasses.replace(claim, notation=None))


def run_claims(
    registry: Registry,
    *,
    printed: Mapping[str, tuple[str, ...]] | None = None,
    jobs: int = 1,
    folders: Sequence[str] = (),
    scheduler: str | None = None,
    on_workers: Callable[[tuple[str, ...]], None] | None = None,
) -> list[ClaimResult]:
    """Run every claim of ``registry``, optionally over ``jobs`` processes; results in order.

    ``printed`` maps a claim id to replacement printed formulas (``--printed``).
    With ``jobs > 1`` the claims are submitted longest first by the recorded
    history (:mod:`kalman.claims.schedule`) and the workers share one derivation
    cache for the run (:func:`kalman.systems.derivation_cache.run_cache`).
    ``scheduler`` (``"local"`` or ``"tcp://HOST:PORT"``) runs one Dask task per
    claim instead (:func:`kalman.numerics.tasks.run_tasks`), and ``on_workers``
    receives the addresses of the workers that ran them.  The results, and so the
    reports, are gathered in registry order and are the same in any order of running.
    """
    printed = dict(printed or {})
    claims = list(registry.claims)
    tasks = [(tuple(folders), c.id, printed.get(c.id)) for c in claims]
    if scheduler is not None:
        from kalman.numerics.tasks import run_tasks

        run = run_tasks(_run_in_worker, tasks, scheduler=scheduler, description="claims")
        if on_workers is not None:
            on_workers(run.workers)
        results = [
            dataclasses.replace(r, claim=c) for r, c in zip(run.results, claims, strict=True)
        ]
    elif jobs <= 1:
        results = [run_one(c, printed.get(c.id, c.printed_latex)) for c in claims]
    else:
        order = submission_order([c.id for c in claims], load_costs())
        with run_cache(), ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {i: pool.submit(_run_in_worker, tasks[i]) for i in order}
            done = {i: future.result() for i, future in futures.items()}
        # the claims as loaded here (a notation does not cross processes)
        results = [dataclasses.replace(done[i], claim=c) for i, c in enumerate(claims)]
    record_costs({r.claim.id: r.seconds for r in results})
    return results


def _sympy_text(obj: object) -> str | None:
    if obj is None:
        return None
    if isinstance(obj, sp.MatrixBase):
        return sp.sstr(sp.ImmutableMatrix(obj).tolist(), order="lex")
    return sp.sstr(obj, order="lex")


def _latex(obj: object, notation: object = None) -> str | None:
    if obj is None:
        return None
    from kalman.export.latex import to_latex

    return to_latex(obj, notation)


def _free_symbols(obj: object) -> list[sp.Symbol]:
    if obj is None or not isinstance(obj, sp.Basic):
        return []
    return sorted(obj.free_symbols, key=lambda s: s.name)


def result_record(result: ClaimResult, timings: bool) -> dict:
    """The JSON record of one claim (schema in ``docs/report-schema.md``)."""
    c, o = result.claim, result.outcome
    symbols = [
        {"name": s.name, "meaning": o.symbols.get(s.name, "")} for s in _free_symbols(o.derived)
    ]
    return {
        "id": c.id,
        "location": c.location,
        "kind": c.kind.value,
        "statement": c.statement,
        "verdict": o.verdict.value,
        "method": o.method,
        "reason": o.reason,
        "printed_latex": list(result.printed),
        "derived_latex": _latex(o.derived, c.notation),
        "derived_sympy": _sympy_text(o.derived),
        "symbols": symbols,
        "witness": None
        if o.witness is None
        else {
            "point": dict(sorted(o.witness.point.items())),
            "printed": o.witness.printed,
            "derived": o.witness.derived,
        },
        "assumptions": [*c.assumptions, *o.assumptions],
        "conclusion": o.conclusion,
        "details": _jsonable(o.details),
        "seconds": round(result.seconds, 3) if timings else None,
    }


def _jsonable(value: object) -> object:
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    if isinstance(value, float):
        return float(f"{value:.15g}")
    if isinstance(value, sp.Basic):
        return _sympy_text(value)
    return str(value)


def verdict_counts(results: Sequence[ClaimResult]) -> dict[str, int]:
    """Number of claims per verdict, every verdict listed."""
    counts = Counter(r.outcome.verdict for r in results)
    return {v.value: counts.get(v, 0) for v in Verdict}


def render_json(results: Sequence[ClaimResult], timings: bool = False) -> str:
    """The machine-readable report."""
    document = {
        "schema": SCHEMA_VERSION,
        "tool": "kalman check",
        "claims": [result_record(r, timings) for r in results],
        "summary": verdict_counts(results),
    }
    return json.dumps(document, indent=2, ensure_ascii=False, sort_keys=False) + "\n"


def render_table(results: Sequence[ClaimResult], timings: bool = False) -> str:
    """The terminal table: id, location, verdict, one-line reason; then the summary."""
    rows = [("id", "location", "verdict", "reason")]
    for r in results:
        reason = r.outcome.reason
        if timings:
            reason += f" [{r.seconds:.2f} s]"
        rows.append((r.claim.id, r.claim.location, r.outcome.verdict.value, reason))
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    lines = []
    for i, row in enumerate(rows):
        lines.append("  ".join(cell.ljust(w) for cell, w in zip(row[:3], widths)) + "  " + row[3])
        if i == 0:
            lines.append("  ".join("-" * w for w in widths) + "  " + "-" * 6)
    counts = verdict_counts(results)
    lines.append("")
    lines.append(f"{len(results)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items() if n))
    return "\n".join(lines) + "\n"


def render_markdown(results: Sequence[ClaimResult], timings: bool = False) -> str:
    """The Markdown report: a summary table, then one section per claim."""
    out = ["# kalman check report", "", "| id | location | verdict | reason |", "|---|---|---|---|"]
    for r in results:
        out.append(
            f"| `{r.claim.id}` | {r.claim.location.replace('|', chr(92) + '|')} "
            f"| **{r.outcome.verdict.value}** | {r.outcome.reason.replace('|', chr(92) + '|')} |"
        )
    counts = verdict_counts(results)
    out += ["", "Summary: " + ", ".join(f"{n} {v}" for v, n in counts.items()), ""]
    for r in results:
        rec = result_record(r, timings)
        out += [
            f"## `{rec['id']}` — {rec['verdict']}",
            "",
            f"*{rec['location']}.* {rec['statement']}",
        ]
        out += ["", f"- Method: {rec['method']}", f"- Reason: {rec['reason']}"]
        for p in rec["printed_latex"]:
            out.append(f"- Printed: $${p}$$")
        if rec["derived_latex"]:
            out.append(f"- Derived: $${rec['derived_latex']}$$")
            out.append(f"- Derived (SymPy): `{rec['derived_sympy']}`")
        if rec["witness"]:
            w = rec["witness"]
            point = ", ".join(f"{k} = {v}" for k, v in w["point"].items())
            out.append(f"- Witness at {point}: printed = {w['printed']}, derived = {w['derived']}")
        for a in rec["assumptions"]:
            out.append(f"- Assumption: {a}")
        if rec["conclusion"]:
            out.append(f"- Conclusion: {rec['conclusion']}")
        for k, v in rec["details"].items():
            out.append(f"- {k}: {json.dumps(v, ensure_ascii=False)}")
        if timings:
            out.append(f"- Seconds: {rec['seconds']}")
        out.append("")
    return "\n".join(out)


def write_atomically(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and ``os.replace``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _squash(text: str) -> str:
    return "".join(text.split())


def paper_transcription_problems(registry: Registry, tex: str) -> list[tuple[str, str]]:
    """``(id, formula)`` for every printed formula not found in the paper (whitespace-insensitive)."""
    source = _squash(tex)
    return [(c.id, p) for c in registry.claims for p in c.printed_latex if _squash(p) not in source]
