"""Running claims checks and writing the report (terminal table, JSON, Markdown).

Every report is a function of the registry and the library alone: claims are
run in registry order, results are gathered in that order whatever the
number of worker processes, and wall times appear only when asked for.
"""

from __future__ import annotations

import dataclasses
import errno
import json
import multiprocessing
import os
import signal
import stat
import textwrap
import threading
import time
import traceback
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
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
from kalman.claims.schedule import known_costs, record_costs, submission_order
from kalman.errors import KalmanError
from kalman.runtime.derivation_cache import run_cache
from kalman.runtime.files import refuse_foreign, replace_file
from kalman.runtime.tasks import progress_bar

__all__ = [
    "JSON_MARK",
    "MARKDOWN_MARK",
    "ClaimResult",
    "Destination",
    "is_json_report",
    "is_markdown_report",
    "open_destination",
    "render_json",
    "render_markdown",
    "render_table",
    "run_claims",
    "same_file",
    "safety_seconds",
    "worker_count",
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


#: the wall-clock safety net of a claim is this many times its ``budget_seconds``
SAFETY_FACTOR = 10


def safety_seconds(claim: Claim) -> float:
    """The wall-clock safety net of ``claim``: :data:`SAFETY_FACTOR` times its budget.

    The net only protects a user from a runaway check.  A check decides with
    machine-independent work limits (step, iteration and sample counts), so
    on any machine that is not grossly overloaded the net is never reached;
    when it is, the verdict is ``inconclusive`` and the reason says so.
    """
    return SAFETY_FACTOR * claim.budget_seconds


#: longer timers overflow the platform's time_t; this one is over three years
_LONGEST_TIMER = 1e8


class _SafetyNet(BaseException):  # a broad except in a check must not swallow it
    pass


def _alarm(signum, frame):  # pragma: no cover - signal handler
    raise _SafetyNet


def run_one(claim: Claim, printed: tuple[str, ...]) -> ClaimResult:
    """Run one check under its wall-clock safety net; any failure becomes ``inconclusive``.

    The safety net (:func:`safety_seconds`) is generous and protects a user from a
    runaway check; no verdict a report or test relies on depends on it.  Signals
    reach only the main thread (a Dask worker runs tasks in a thread pool): there
    the net is applied after the check.
    """
    start = time.perf_counter()
    seconds = safety_seconds(claim)
    use_alarm = (
        hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    )
    if use_alarm:
        previous = signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, min(seconds, _LONGEST_TIMER))
    try:
        outcome = registered_check(claim.check)(claim, printed)
        if not isinstance(outcome, Outcome):
            raise TypeError(f"check {claim.check!r} returned {type(outcome).__name__}")
    except _SafetyNet:
        outcome = _safety_net_reached(seconds)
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
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)
    if not use_alarm and time.perf_counter() - start > seconds:
        outcome = _safety_net_reached(seconds)
    return ClaimResult(claim, outcome, time.perf_counter() - start, printed)


def _safety_net_reached(seconds: float) -> Outcome:
    """The outcome of a check stopped by the wall-clock safety net (says so, names the limit)."""
    return Outcome(
        Verdict.INCONCLUSIVE,
        "wall-clock safety net",
        f"safety budget of {seconds:g} s reached on this machine",
    )


def _run_in_worker(args: tuple[tuple[str, ...], str, tuple[str, ...] | None]) -> ClaimResult:
    folders, claim_id, printed = args
    registry = load_registry(folders)
    claim = registry.get(claim_id)
    result = run_one(claim, printed if printed is not None else claim.printed_latex)
    return dataclasses.replace(result, claim=dataclasses.replace(claim, notation=None))


def _ignore_interrupt() -> None:  # pragma: no cover - runs in the workers
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent alone answers Ctrl-C


def worker_count(jobs: int, claims: int) -> int:
    """``jobs`` capped at the number of claims and of CPUs (at least 1)."""
    return max(1, min(jobs, claims, os.cpu_count() or 1))


def _claim_folders(folders: Sequence[str]) -> list:
    """The folders the claims come from: the installed paper's package, then ``folders``."""
    from importlib import resources

    from kalman.claims.paper import default_paper

    paper = default_paper()
    return [*([resources.files(paper.package)] if paper else []), *map(Path, folders)]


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
    ``jobs`` is capped by :func:`worker_count`; the results do not depend on it.
    With ``jobs > 1`` the claims are submitted longest first by the recorded
    history (:mod:`kalman.claims.schedule`) and the workers share one derivation
    cache for the run (:func:`kalman.runtime.derivation_cache.run_cache`).
    ``scheduler`` (``"local"`` or ``"tcp://HOST:PORT"``) runs one Dask task per
    claim instead (:func:`kalman.runtime.tasks.run_tasks`), and ``on_workers``
    receives the addresses of the workers that ran them.  The results, and so the
    reports, are gathered in registry order and are the same in any order of running.
    On Ctrl-C the workers are stopped and :class:`KeyboardInterrupt` propagates.
    """
    printed = dict(printed or {})
    claims = list(registry.claims)
    tasks = [(tuple(folders), c.id, printed.get(c.id)) for c in claims]
    jobs = worker_count(jobs, len(claims))
    if scheduler is not None:
        from kalman.runtime.tasks import run_tasks

        run = run_tasks(_run_in_worker, tasks, scheduler=scheduler, description="claims")
        if on_workers is not None:
            on_workers(run.workers)
        results = [
            dataclasses.replace(r, claim=c) for r, c in zip(run.results, claims, strict=True)
        ]
    elif jobs <= 1:
        bar = progress_bar(len(claims), "claims")
        try:
            results = []
            for c in claims:
                results.append(run_one(c, printed.get(c.id, c.printed_latex)))
                bar.update(1)
        finally:
            bar.close()
    else:
        order = submission_order([c.id for c in claims], known_costs(_claim_folders(folders)))
        bar = progress_bar(len(claims), "claims")
        with run_cache():
            pool = multiprocessing.Pool(jobs, initializer=_ignore_interrupt)
            try:
                ran = []
                for result in pool.imap(_run_in_worker, [tasks[i] for i in order], chunksize=1):
                    ran.append(result)
                    bar.update(1)
                pool.close()
            except BaseException:
                pool.terminate()
                raise
            finally:
                pool.join()
                bar.close()
        done = dict(zip(order, ran, strict=True))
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
    from kalman.latex.printer import to_latex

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


#: how :func:`render_json` and :func:`render_markdown` begin (what shows a report is kalman's)
JSON_MARK = b'"tool": "kalman check"'
MARKDOWN_MARK = b"# kalman check report\n"


def is_json_report(data: bytes) -> bool:
    """Whether ``data`` is a JSON report of ``kalman check`` (its tool named at the top)."""
    return data.lstrip().startswith(b"{") and JSON_MARK in data[:200]


def is_markdown_report(data: bytes) -> bool:
    """Whether ``data`` is a Markdown report of ``kalman check`` (by its first line)."""
    return data.startswith(MARKDOWN_MARK)


#: the narrowest reason column a wrapped table keeps, and the widest location column
_REASON_MIN, _LOCATION_MAX = 24, 28


def render_table(
    results: Sequence[ClaimResult], timings: bool = False, width: int | None = None
) -> str:
    """The terminal table: id, location, verdict, one-line reason; then the summary.

    With ``width`` (the terminal's columns) the location and reason cells are
    wrapped so that no line is wider, as far as the id and verdict columns
    allow; the full text is in the JSON and Markdown reports.  Without it each
    row is one line.
    """
    rows = [("id", "location", "verdict", "reason")]
    for r in results:
        reason = r.outcome.reason
        if timings:
            reason += f" [{r.seconds:.2f} s]"
        rows.append((r.claim.id, r.claim.location, r.outcome.verdict.value, reason))
    widths = [max(len(row[i]) for row in rows) for i in range(3)]
    reason_width = None
    if width is not None:
        widths[1] = min(widths[1], _LOCATION_MAX)
        reason_width = width - sum(widths) - 6
        if reason_width < _REASON_MIN:  # too narrow for columns: one block per claim
            return _blocks(rows[1:], results, width)
    lines = []
    for i, row in enumerate(rows):
        location = _wrapped(row[1], widths[1] if width is not None else None)
        reason = _wrapped(row[3], reason_width)
        for k in range(max(len(location), len(reason))):
            cells = (row[0] if k == 0 else "", location[k] if k < len(location) else "",
                     row[2] if k == 0 else "")  # fmt: skip
            text = "  ".join(c.ljust(w) for c, w in zip(cells, widths))
            lines.append((text + "  " + (reason[k] if k < len(reason) else "")).rstrip())
        if i == 0:
            lines.append("  ".join("-" * w for w in widths) + "  " + "-" * 6)
    counts = verdict_counts(results)
    lines.append("")
    summary = f"{len(results)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items() if n)
    lines += _wrapped(summary, width)
    return "\n".join(lines) + "\n"


def _blocks(rows, results: Sequence[ClaimResult], width: int) -> str:
    """The table of a narrow terminal: ``id  verdict``, then location and reason indented."""
    lines = []
    for claim_id, location, verdict, reason in rows:
        lines += _wrapped(f"{claim_id}  {verdict}", width)
        lines += ["    " + line for line in _wrapped(location, width - 4)]
        lines += ["    " + line for line in _wrapped(reason, width - 4)]
    counts = verdict_counts(results)
    summary = f"{len(results)} claims: " + ", ".join(f"{n} {v}" for v, n in counts.items() if n)
    return "\n".join([*lines, "", *_wrapped(summary, width)]) + "\n"


def _wrapped(text: str, width: int | None) -> list[str]:
    """``text`` as lines of at most ``width`` characters (one line for ``None``)."""
    if width is None or len(text) <= width:
        return [text]
    return textwrap.wrap(text, width, break_long_words=True, break_on_hyphens=False) or [""]


#: the longest reason shown in a cell of the Markdown summary (the full one is in its section)
MARKDOWN_CELL = 120


def _cell(text: str) -> str:
    short = text if len(text) <= MARKDOWN_CELL else text[: MARKDOWN_CELL - 1].rstrip() + "…"
    return short.replace("|", chr(92) + "|")


def render_markdown(results: Sequence[ClaimResult], timings: bool = False) -> str:
    """The Markdown report: a summary table, then one section per claim."""
    out = ["# kalman check report", "", "| id | location | verdict | reason |", "|---|---|---|---|"]
    for r in results:
        out.append(
            f"| `{r.claim.id}` | {_cell(r.claim.location)} "
            f"| **{r.outcome.verdict.value}** | {_cell(r.outcome.reason)} |"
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


class Destination:
    """Where a report goes, checked before any work (see :func:`open_destination`).

    A missing path or a regular file (also behind a symbolic link, which is
    kept) is written atomically: a temporary file beside it, then
    :func:`os.replace`, so a failed run never leaves half a file; a replaced
    file keeps its permission bits, a new one gets the umask's
    (:func:`kalman.runtime.files.replace_file`).  A character
    device (``/dev/null``, a terminal) or a FIFO with a reader is written
    straight through the descriptor opened by :func:`open_destination`, never
    renamed over.  Everything else is refused.
    """

    def __init__(self, given: str | Path, target: Path, fd: int | None) -> None:
        self.given = str(given)
        self.target = target
        self._fd = fd

    @property
    def through(self) -> bool:
        """Whether the bytes go straight through to a device or FIFO (not a regular file)."""
        return self._fd is not None

    def write(self, text: str) -> None:
        """Write ``text`` (UTF-8) and close; errors name the path the user gave."""
        data = text.encode("utf-8")
        if self._fd is not None:
            fd, self._fd = self._fd, None
            try:
                with os.fdopen(fd, "wb") as stream:
                    stream.write(data)
            except OSError as exc:
                raise KalmanError(f"{self.given}: cannot write ({exc.strerror})") from None
            return
        try:
            replace_file(self.target, data)
        except OSError as exc:
            raise KalmanError(f"{self.given}: cannot write ({exc.strerror})") from None

    def close(self) -> None:
        """Release a descriptor that was never written to."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def open_destination(
    path: str | Path, what: str = "output", ours: Callable[[bytes], bool] | None = None
) -> Destination:
    """Check that ``path`` can take a file written by ``kalman`` and return its :class:`Destination`.

    Parameters
    ----------
    path : str or pathlib.Path
        The destination the user gave.
    what : str
        The option it came from, for the messages (``--json``).
    ours : callable, optional
        Whether the bytes of an existing regular file show that kalman wrote it
        (:func:`is_json_report`, :func:`is_markdown_report`...); a file that is
        not empty and not kalman's is refused, never replaced.  ``None``: any file.

    Raises
    ------
    KalmanError
        A folder, a block device, a socket, a FIFO nobody reads, a missing
        parent folder, an unwritable place, or a file kalman did not write;
        the message names ``path``.
    """
    given = Path(path)
    target = Path(os.path.realpath(given))  # follow symbolic links: the link itself stays
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        # through a symbolic link, the folder that matters is that of the link's target
        folder = target.parent if given.is_symlink() else given.parent
        link = f" (a symbolic link to {os.readlink(given)})" if given.is_symlink() else ""
        if not target.parent.is_dir():
            raise KalmanError(f"{what}: {path}{link}: the folder {folder} does not exist") from None
        if not os.access(target.parent, os.W_OK):
            raise KalmanError(
                f"{what}: {path}{link}: the folder {folder} is not writable"
            ) from None
        return Destination(path, target, None)
    except OSError as exc:
        raise KalmanError(f"{what}: {path}: {exc.strerror}") from None
    if stat.S_ISREG(mode):
        if not os.access(target, os.W_OK) or not os.access(target.parent, os.W_OK):
            raise KalmanError(f"{what}: {path}: not writable")
        if ours is not None:
            refuse_foreign(target, ours, what, name=str(path))
        return Destination(path, target, None)
    if stat.S_ISDIR(mode):
        raise KalmanError(f"{what}: {path}: is a folder, not a file")
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        flags = os.O_WRONLY | (os.O_NONBLOCK if stat.S_ISFIFO(mode) else 0)
        try:
            fd = os.open(target, flags)
        except OSError as exc:
            if exc.errno == errno.ENXIO:
                raise KalmanError(f"{what}: {path}: a FIFO that no process reads") from None
            raise KalmanError(f"{what}: {path}: {exc.strerror}") from None
        os.set_blocking(fd, True)
        return Destination(path, target, fd)
    raise KalmanError(f"{what}: {path}: not a regular file, character device or FIFO; refused")


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name the same file (after symbolic links), existing or not."""
    a, b = Path(a), Path(b)
    if a.exists() and b.exists():
        return os.path.samefile(a, b)
    return os.path.realpath(a) == os.path.realpath(b)


def write_atomically(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` by the rules of :class:`Destination`."""
    open_destination(path).write(text)


# --------------------------------------------------------------------------- reading a report
