r"""Mutation harness over every numerical claim: do printed settings decide the verdict?

For each claim decided by an experiment (every claim outside ``analytic.toml``),
each printed formula is mutated one setting at a time and rewritten in another
form, and every variant is run through ``kalman check CLAIM --printed ...`` in
this process (the user's path: the command line's reading, the check's reader,
the check, the report):

* *setting mutants* (:func:`setting_mutants`): a number changed at its leading
  digit, a sign flipped, the ends of an interval or the entries of a point
  swapped, ``min``/``max``, ``<``/``>``, ``\sin``/``\cos`` exchanged, a unit prefix
  changed; and two formulas of one name exchanged (the two shapes ``r=1.1`` and
  ``r=1.7``, the starts of two panels);
* *rewrites* (:func:`rewrites`): the same value in another form (a decimal as a
  fraction, ``\pi/2`` as ``\frac{\pi}{2}``, the sides of an equation exchanged, a
  quantity in another unit, a percentage as a decimal);
* *junk*: the formula replaced by ``x^2+7`` (and, in a point or vector, its first
  entry).

A mutant is *killed* when the run is ``refuted``, or ``inconclusive`` with a
reason from the computation (not a raised error); *refused* when the command
exits 2 with one line (a setting of another form, or one the claim cannot
change); it *survives* otherwise (``confirmed``, ``evidence``), and survivors are
listed with their reason, so that a reader can tell a true mutant (a setting at
which the claim holds too) from a check that ignores its input.  A rewrite is
*accepted* when it keeps the registered formulas' verdict.  Junk must be refused
or refuted.

Run ``python benchmarks/numeric_mutation.py [--write] [CLAIM ...]``; prints one line
per claim, the survivors and the totals.  With ``--write`` the runs of the named claims
(all by default) replace theirs in the committed report ``numeric_mutation.json`` beside
this file (:func:`record`), so that one slow claim can be re-run alone; the report holds
no timing, and the test that holds the kill rate (``tests/paper/test_numeric_mutation.py``)
checks it against the corpus the generators make now and re-runs a sample of it.
Single-threaded, deterministic.
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import re
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import cache
from pathlib import Path

__all__ = [
    "JUNK",
    "REPORT",
    "annotated",
    "ClaimReport",
    "Run",
    "beyond_precision",
    "equivalence",
    "is_result",
    "exchanges",
    "junk",
    "load_report",
    "main",
    "mutant_variants",
    "numeric_claims",
    "outcome",
    "rates",
    "record",
    "report",
    "rewrites",
    "run_printed",
    "setting_mutants",
    "shift_states",
    "totals",
    "translation_states",
    "variants",
]

#: the junk formula of the issue
JUNK = "x^2+7"
#: the committed report of the last ``--write`` run
REPORT = Path(__file__).resolve().with_name("numeric_mutation.json")
#: characters of a reason kept in the report
_REASON = 240

#: a printed number (see :func:`_numbers` for the ones that are not settings)
_NUMERAL = re.compile(r"\d+(?:\.\d+)?")
#: exchanges that change a setting's meaning
_SWAPS = (
    (r"u_{\text{min}} &", r"u_{\text{max}} &"),
    (r"H_1 < 0", r"H_1 > 0"),
    (r"\sin(10", r"\cos(10"),
    (r"\micro\metre", r"\milli\metre"),
    (r"{\milli\second}", r"{\second}"),
    (r"\pi/4", r"\pi/3"),
    (r"\pi/2", r"\pi/3"),
    (r"+ \xi", r"+ 2\xi"),
    (r"[-e,e]", r"[-2e,2e]"),
)


def _is_setting(text: str, match: re.Match) -> bool:
    """Whether a printed number is a value: not a subscript or superscript (``u_1``,
    ``H_{1}``), not a digit of a name, not the time of ``x(0)``, not a divisor after ``/``."""
    start, end = match.start(), match.end()
    before = text[:start].rstrip()
    if before.endswith(("_", "^", "_{", "^{", "/", ".")) or (before and before[-1].isdigit()):
        return False
    if before and before[-1].isalpha():
        letters = len(before)
        while letters and before[letters - 1].isalpha():
            letters -= 1
        if not (letters and before[letters - 1] == "\\"):
            return False  # a digit glued to a name, not after a command such as \approx
    argument = (
        before.endswith("(") and len(before) > 1 and (before[-2].isalpha() or before[-2] == "}")
    )
    return not (argument and text[end : end + 1] == ")")


def _numbers(text: str) -> Iterator[re.Match]:
    for match in _NUMERAL.finditer(text):
        if _is_setting(text, match):
            yield match


def _leading_bumped(numeral: str) -> str:
    """``numeral`` with its first nonzero digit raised by one (9 lowered to 8); 0 becomes 1."""
    for k, char in enumerate(numeral):
        if char in "123456789":
            digit = str(int(char) + 1) if char != "9" else "8"
            return numeral[:k] + digit + numeral[k + 1 :]
    return "1"


#: a printed result (a value the claim reports, not a setting of its experiment)
_RESULT = re.compile(r"\\approx|\\%|\\degree")


def is_result(text: str) -> bool:
    """Whether a printed formula is a value the claim reports (``y\\approx1.4``, ``65\\%``,
    ``\\SI{30}{\\degree}``), not a setting of its experiment."""
    return bool(_RESULT.search(text))


def beyond_precision(text: str) -> list[str]:
    """A printed result moved two steps of the grid it was rounded to, either way
    (:func:`kalman.claims.settings.rounding_grid`: 65 % to 55 % and 75 %, 1.4 to 1.2 and
    1.6, 30 degrees to 10 and 50).  Where the registered value holds within half a grid,
    the moved one is at least one and a half grids away: false by construction."""
    import sympy as sp

    from kalman.claims.settings import rounding_grid

    if not is_result(text):
        return []
    moved = []
    for match in _numbers(text):
        value = Fraction(match.group())
        grid = rounding_grid(sp.Rational(value.numerator, value.denominator), match.group())
        if grid is None:
            continue
        places = len(match.group().split(".")[1]) if "." in match.group() else 0
        for sign in (-1, 1):
            new = value + sign * 2 * Fraction(grid).limit_denominator(10**places)
            if new > 0:
                numeral = f"{float(new):.{places}f}"
                moved.append(text[: match.start()] + numeral + text[match.end() :])
    return moved


def setting_mutants(text: str) -> list[tuple[str, str]]:
    """``(kind, mutated formula)`` for every single change of a printed setting of ``text``,
    and every printed result moved beyond its printed precision (:func:`beyond_precision`)."""
    seen, found = {text}, []

    def add(kind: str, mutated: str) -> None:
        if mutated not in seen:
            seen.add(mutated)
            found.append((kind, mutated))

    for match in _numbers(text):
        add("number", text[: match.start()] + _leading_bumped(match.group()) + text[match.end() :])
        if text[: match.start()].rstrip().endswith("-"):
            minus = text[: match.start()].rstrip()
            add("sign", minus[:-1] + text[match.start() :])
    plus = re.search(r"(?<![_^{(\[=])\+", text)
    if plus and r"\begin" not in text:
        add("sign", text[: plus.start()] + "-" + text[plus.end() :])
    for pair in re.finditer(r"\[([^\[\],]+),([^\[\],]+)\]", text):
        a, b = pair.group(1), pair.group(2)
        add("swapped bounds", text[: pair.start()] + f"[{b},{a}]" + text[pair.end() :])
    for pair in re.finditer(r"=\s*\(([^(),]+),([^(),]+)\)$", text):
        a, b = pair.group(1), pair.group(2)
        add("moved target", text[: pair.start()] + f"=({b},{a})")
    for old, new in _SWAPS:
        if old in text:
            add("swap", text.replace(old, "\0").replace(new, old).replace("\0", new))
        elif new in text and old not in text and old.startswith(("u_", "H_")):
            add("swap", text.replace(new, old))
    for mutated in beyond_precision(text):
        add("beyond precision", mutated)
    return found


def _fraction(numeral: str) -> str:
    value = Fraction(numeral)
    return (
        rf"\frac{{{value.numerator}}}{{{value.denominator}}}"
        if value.denominator != 1
        else rf"\frac{{{2 * value.numerator}}}{{2}}"
    )


_UNITS = (
    (r"\micro\metre}", r"\milli\metre}", Fraction(1, 1000)),
    (r"\milli\second}", r"\micro\second}", Fraction(1000)),
    (r"\per\second}", r"\per\milli\second}", Fraction(1, 1000)),
    (r"\degree}", r"\degree}", Fraction(1)),
)


def _decimal(value: Fraction) -> str:
    text = f"{float(value):.12g}"
    return text if Fraction(text) == value else str(value)


def rewrites(text: str) -> list[tuple[str, str]]:
    """``(kind, formula)``: ``text`` with the same values in another form."""
    seen, found = {text}, []

    def add(kind: str, rewritten: str) -> None:
        if rewritten not in seen:
            seen.add(rewritten)
            found.append((kind, rewritten))

    si = re.search(r"\\SI\{([0-9.]+)\}\{([^{}]*\})", text)
    if si:
        for old, new, factor in _UNITS:
            if si.group(2).endswith(old) and old != new:
                value = Fraction(si.group(1)) * factor
                unit = si.group(2)[: -len(old)] + new
                add(
                    "unit",
                    text[: si.start()] + rf"\SI{{{_decimal(value)}}}{{{unit}" + text[si.end() :],
                )
                break
    else:
        for match in _numbers(text):
            numeral = match.group()
            if "\\frac" in text[max(0, match.start() - 6) : match.start()]:
                continue
            add("fraction", text[: match.start()] + _fraction(numeral) + text[match.end() :])
            break
    if r"\pi/" in text:
        add("fraction", re.sub(r"\\pi/(\d+)", r"\\frac{\\pi}{\1}", text, count=1))
    percent = re.fullmatch(r"(\d+(?:\.\d+)?)\\%", text.strip())
    if percent:
        add("decimal", _decimal(Fraction(percent.group(1)) / 100))
    sides = text.split("=")
    if len(sides) == 2 and r"\begin" not in text and "(" not in sides[0].replace("(0)", ""):
        add("sides", f"{sides[1].strip()}={sides[0].strip()}")
    return found


def junk(text: str) -> list[tuple[str, str]]:
    """``x^2+7`` in place of ``text``, and in place of the first entry of a point or vector."""
    found = [("junk", JUNK)]
    entry = re.search(r"([(\[])\s*([^,()\[\]]+),", text.split("=")[-1])
    if entry:
        start = text.rfind(entry.group(0))
        open_ = entry.group(1)
        found.append(
            ("junk entry", text[:start] + f"{open_}{JUNK}," + text[start + len(entry.group(0)) :])
        )
    return found


@dataclass(frozen=True)
class Run:
    """One ``kalman check CLAIM --printed ...`` run."""

    kind: str
    formula: int
    texts: tuple[str, ...]
    exit_code: int
    verdict: str
    reason: str
    values: tuple[str, ...] = ()
    table: tuple[str, ...] = ()
    cases: tuple[str, ...] = ()

    @property
    def refused(self) -> bool:
        """Exit status 2 with one line (the formula's form, or a setting the claim cannot change)."""
        return self.exit_code == 2 and "\n" not in self.reason.strip()

    @property
    def killed(self) -> bool:
        """Refuted, or inconclusive for a reason of the computation (not a raised error)."""
        if self.verdict == "refuted":
            return True
        return self.verdict == "inconclusive" and not self.reason.startswith("check raised")


def _table(record: dict) -> tuple[str, ...]:
    """The computed numbers of a report's sweep table (the 'value vs threshold' column)."""
    rows = record.get("details", {}).get("sweep table", [])[1:]
    return tuple(row.split(" | ")[2] for row in rows if row.count(" | ") >= 4)


def _cases(record: dict) -> tuple[str, ...]:
    """The outcome of every case of a report's sweep table, in its order (``holds``/``fails``)."""
    rows = record.get("details", {}).get("sweep table", [])[1:]
    return tuple(row.split(" | ")[-1] for row in rows if row.count(" | ") >= 4)


def _values(record: dict) -> tuple[str, ...]:
    """The computed numbers of a report: its sweep table's (:func:`_table`), then every other
    entry of its details in order (their values, not their names, which name the setting).
    Empty when the report has no sweep table."""
    table = _table(record)
    if not table:
        return ()
    details = record["details"].items()
    return table + tuple(json.dumps(v, sort_keys=True) for k, v in details if k != "sweep table")


def run_printed(
    claim_id: str, texts: Sequence[str]
) -> tuple[int, str, str, tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """``(exit code, verdict, reason, computed numbers, sweep-table numbers, case outcomes)`` of
    ``kalman check claim_id --printed ...``, run in this process (:func:`_values`,
    :func:`_table`, :func:`_cases`)."""
    from kalman.cli.main import main

    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "report.json"
        argv = ["check", claim_id, "--json", str(target)]
        argv += [f"--printed={text}" for text in texts]  # a formula may start with "-"
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        if code != 0 or not target.exists():
            return code, "", err.getvalue().strip(), (), (), ()
        record = json.loads(target.read_text(encoding="utf-8"))["claims"][0]
        return (
            code,
            record["verdict"],
            record["reason"],
            _values(record),
            _table(record),
            _cases(record),
        )


@dataclass
class ClaimReport:
    """The runs of one claim: its registered verdict, mutants, rewrites and junk."""

    claim: str
    baseline: str
    values: tuple[str, ...] = ()
    table: tuple[str, ...] = ()
    cases: tuple[str, ...] = ()
    mutants: list[Run] = field(default_factory=list)
    rewrites: list[Run] = field(default_factory=list)
    junk: list[Run] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def killed(self) -> int:
        return sum(r.killed for r in self.mutants)

    @property
    def refused(self) -> int:
        return sum(r.refused for r in self.mutants)

    @property
    def survivors(self) -> list[Run]:
        return [r for r in self.mutants if not (r.killed or r.refused)]

    def unchanged(self, run: Run) -> bool:
        """Whether a survivor's computed numbers (:func:`_values`: its sweep table and every
        detail) are those of the registered run (its setting changed nothing the check
        computes: an invariance of the model, or an unread setting)."""
        return bool(run.values) and run.values == self.values

    def table_unchanged(self, run: Run) -> bool:
        """Whether a survivor's sweep table holds the registered run's numbers (the quantities
        the claim is decided on; the details, such as absolute positions, may differ)."""
        return bool(run.table) and run.table == self.table

    @property
    def accepted(self) -> int:
        return sum(r.verdict == self.baseline for r in self.rewrites)

    @property
    def junk_ok(self) -> int:
        return sum(r.refused or r.verdict == "refuted" for r in self.junk)


def numeric_claims() -> list:
    """Every claim decided by an experiment (the claims outside ``analytic.toml``)."""
    from kalman.claims.registry import load_registry

    return [c for c in load_registry().claims if c.source != "analytic.toml" and c.printed_latex]


def variants(printed: tuple[str, ...], make) -> Iterator[tuple[str, int, tuple[str, ...]]]:
    """``(kind, formula number, printed formulas)`` with one formula replaced by each ``make(text)``."""
    for k, text in enumerate(printed):
        for kind, new in make(text):
            yield kind, k + 1, printed[:k] + (new,) + printed[k + 1 :]


def exchanges(printed: tuple[str, ...]) -> Iterator[tuple[str, int, tuple[str, ...]]]:
    """``("exchanged settings", i, printed formulas)`` with two different formulas of one name
    exchanged (``r=1.1`` and ``r=1.7``: the overshooting and the undershooting shape; the
    starts of two panels), formula ``i`` the first of the two."""
    names = [t.split("=")[0].strip() if t.count("=") == 1 else "" for t in printed]
    for i, j in itertools.combinations(range(len(printed)), 2):
        if names[i] and names[i] == names[j] and printed[i] != printed[j]:
            texts = list(printed)
            texts[i], texts[j] = printed[j], printed[i]
            yield "exchanged settings", i + 1, tuple(texts)


def mutant_variants(printed: tuple[str, ...]) -> Iterator[tuple[str, int, tuple[str, ...]]]:
    """Every setting mutant of a claim's printed formulas: one formula changed
    (:func:`setting_mutants`), then two of one name exchanged (:func:`exchanges`)."""
    yield from variants(printed, setting_mutants)
    yield from exchanges(printed)


def report(
    claim, *, mutants: bool = True, rewritten: bool = True, junked: bool = True
) -> ClaimReport:
    """Run every variant of ``claim``'s printed formulas; the registered ones first."""
    start = time.perf_counter()
    code, verdict, reason, values, table, cases = run_printed(claim.id, claim.printed_latex)
    out = ClaimReport(
        claim.id, verdict if code == 0 else f"exit {code}: {reason}", values, table, cases
    )
    printed = claim.printed_latex
    for flag, corpus, bucket in (
        (mutants, mutant_variants(printed), out.mutants),
        (rewritten, variants(printed, rewrites), out.rewrites),
        (junked, variants(printed, junk), out.junk),
    ):
        if not flag:
            continue
        for kind, k, texts in corpus:
            bucket.append(Run(kind, k, texts, *run_printed(claim.id, texts)))
    out.seconds = time.perf_counter() - start
    return out


def outcome(run: Run) -> str:
    """``"killed"``, ``"refused"`` or ``"survived"`` (see :class:`Run`)."""
    return "killed" if run.killed else "refused" if run.refused else "survived"


def _entry(run: Run, **extra: object) -> dict[str, object]:
    return {
        "kind": run.kind,
        "formula": run.formula,
        "text": run.texts[run.formula - 1],
        "exit": run.exit_code,
        "verdict": run.verdict,
        "reason": run.reason[:_REASON],
        **extra,
    }


def _pattern(cases: Sequence[str]) -> str:
    """The outcomes of a sweep table's cases as one string, ``+`` holds and ``-`` fails."""
    return "".join("+" if c == "holds" else "-" for c in cases)


def record(m: ClaimReport, printed: Sequence[str]) -> dict[str, object]:
    """The report entry of one claim: its printed formulas, registered verdict and every run,
    each mutant with its ``equivalent`` argument (:func:`annotated`)."""
    entry = {
        "printed": list(printed),
        "registered": m.baseline,
        "registered_cases": _pattern(m.cases),
        "mutants": [
            _entry(
                r,
                outcome=outcome(r),
                unchanged=bool(not (r.killed or r.refused)) and m.unchanged(r),
                table_unchanged=bool(not (r.killed or r.refused)) and m.table_unchanged(r),
                cases=_pattern(r.cases),
            )
            for r in m.mutants
        ],
        "rewrites": [_entry(r, accepted=r.verdict == m.baseline) for r in m.rewrites],
        "junk": [_entry(r, refused_or_refuted=r.refused or r.verdict == "refuted") for r in m.junk],
    }
    return annotated({m.claim: entry})[m.claim]


def _model():
    from kalman.systems.models import swimmer_in_shear

    return swimmer_in_shear()


@cache
def translation_states() -> tuple[str, ...]:
    """The states on which no rate of the paper's model depends (proved from its field: the
    symbol does not occur), so that moving the start along one translates the trajectory."""
    system = _model()
    free = set().union(*(f.free_symbols for f in system.field))
    return tuple(s.name for s in system.states if s not in free)


@cache
def shift_states() -> dict[str, str]:
    """Per state along which moving the start moves every path of a given control rigidly,
    the argument, proved from the model's field with SymPy.

    A translation state (:func:`translation_states`) occurs in no rate.  A *shift* state
    ``s`` enters the field affinely, with a column ``df/ds`` free of every state and nonzero
    only in the rates of translation states: moving ``s(0)`` by ``c`` then adds ``c`` to
    ``s`` and ``c`` times the integral of that column to those states along every path of
    one control (``y`` of ``u y + cos theta``: ``c`` in ``y``, ``c`` times the integral of
    ``u`` in ``x``), so that a spread about the paths of one control is unchanged.
    """
    import sympy as sp

    system = _model()
    states = list(system.states)
    moved = set(translation_states())
    argued = {
        name: f"no rate of {system.name} depends on {name} (the symbol is absent from its field)"
        for name in moved
    }
    for state in states:
        if state.name in moved:
            continue
        column = system.field.diff(state)
        rows = [i for i, entry in enumerate(column) if sp.simplify(entry) != 0]
        if not rows or any(column[i].free_symbols & set(states) for i in rows):
            continue
        if all(states[i].name in moved for i in rows):
            shown = ", ".join(sp.sstr(e) for e in column)
            argued[state.name] = (
                f"d f / d {state.name} = ({shown}) is free of the states and enters only the "
                f"rate of {', '.join(states[i].name for i in rows)}, on which no rate depends: "
                f"moving {state.name}(0) moves every path of one control rigidly"
            )
    return argued


#: a printed initial state: the point at the end of the formula
_POINT = re.compile(r"([(\[])([^()\[\]]*)([)\]])(\^T)?\s*$")

#: the verdicts under which a claim holds (every case of its sweep, or proved)
_HOLDS = ("confirmed", "confirmed-up-to-convention")


def _moved_state(original: str, mutated: str) -> str | None:
    """The one state whose entry differs between two printed initial states, if so."""
    a, b = _POINT.search(original), _POINT.search(mutated)
    if not (a and b) or original[: a.start()] != mutated[: b.start()]:
        return None
    old, new = a.group(2).split(","), b.group(2).split(",")
    names = [s.name for s in _model().states]
    if len(old) != len(names) or len(new) != len(names):
        return None
    moved = [k for k, (u, v) in enumerate(zip(old, new, strict=True)) if u.strip() != v.strip()]
    return names[moved[0]] if len(moved) == 1 else None


def equivalence(
    entry: dict[str, object],
    printed: Sequence[str],
    registered: str = "",
    registered_cases: str = "",
) -> dict[str, str] | None:
    """Why a surviving mutant is equivalent (the statement is as true at its setting), or
    ``None``: ``{"class": ..., "argument": ...}``, the argument computed, never assumed.

    - ``symmetry``: the mutant only moves the start along a state of :func:`shift_states`
      (proved from the model's field), and the run's numbers are the registered run's: its
      sweep table for a translation (every path of every control moves alike, so the
      details may hold moved absolute positions), every number it reports for a shift
      (which moves the paths of different controls by different amounts);
    - ``holds there``: the mutated formula is a setting, not a printed result
      (:func:`is_result`), the run's numbers differ from the registered run's (the setting
      is read and the experiment re-run), and the claim holds at the mutated setting under
      its own readings (``confirmed``: every case of its sweep holds, or it is proved);
    - ``same cases``: as for ``holds there`` (a setting, re-run, numbers differ), and the
      run's verdict is the ``registered`` one with every case of its sweep table holding or
      failing as the registered run's does, position by position (``registered_cases``,
      :func:`_pattern`): every part that held holds, every part that failed fails, so the
      mutated statement is exactly as true as the registered one;
    - ``no case lost``: as for ``same cases``, but some case that fails in the registered run
      holds here and none that holds there fails: by the check's own sweep the mutated
      statement is true wherever the printed one is, and somewhere else besides, so it is not
      a wrong statement the check failed to refute.

    A result moved beyond its precision is never equivalent, nor a survivor whose numbers
    are unchanged without a symmetry to say why (the setting may be unread).
    """
    if entry["outcome"] != "survived":
        return None
    original, mutated = printed[int(entry["formula"]) - 1], str(entry["text"])
    state = _moved_state(original, mutated)
    # a translation moves every path of every control alike: the decided quantities (the
    # sweep table) must be the registered ones; a shift moves the paths of one control
    # alike, by an amount that depends on the control: every number must be unchanged
    same = entry["table_unchanged"] if state in translation_states() else entry["unchanged"]
    if same and state in shift_states():
        return {
            "class": "symmetry",
            "argument": f"moves the start along {state}: {shift_states()[state]}; "
            + (
                "the run's sweep table is the registered run's"
                if state in translation_states()
                else "every number the run reports is the registered run's"
            ),
        }
    if not (entry["unchanged"] or is_result(original)) and entry["verdict"] in _HOLDS:
        return {
            "class": "holds there",
            "argument": "re-run at the mutated setting (its sweep table, where it has one, "
            f"differs from the registered run's) and {entry['verdict']} there: "
            f"{str(entry['reason'])[:160]}",
        }
    cases = str(entry.get("cases", ""))
    if (
        not (entry["unchanged"] or is_result(original))
        and cases
        and len(cases) == len(registered_cases)
        and entry["verdict"] == registered
    ):
        held = cases.count("+")
        if cases == registered_cases:
            return {
                "class": "same cases",
                "argument": f"re-run at the mutated setting (its numbers differ from the "
                f"registered run's) and {registered} as registered, each of the {len(cases)} "
                f"cases of its sweep table holding or failing as in the registered run ({held} "
                f"hold, {len(cases) - held} fail, position by position: {cases})",
            }
        gained = [k for k, (a, b) in enumerate(zip(cases, registered_cases)) if a == "+" != b]
        lost = [k for k, (a, b) in enumerate(zip(cases, registered_cases)) if b == "+" != a]
        if gained and not lost:
            return {
                "class": "no case lost",
                "argument": f"re-run at the mutated setting (its numbers differ from the "
                f"registered run's) and {registered} as registered; every case that holds in "
                f"the registered run holds here, and {len(gained)} more (position(s) "
                f"{', '.join(map(str, gained))}: {cases} against {registered_cases}): no part "
                "the check decides is made false by the mutation",
            }
    return None


def load_report(path: Path = REPORT) -> dict[str, object]:
    """The committed report (an empty one when there is none yet)."""
    if not path.exists():
        return {"claims": {}}
    return json.loads(path.read_text(encoding="utf-8"))


def totals(claims: dict[str, dict]) -> dict[str, object]:
    """The counts of a report's claims: mutants by outcome, rewrites accepted, junk refused.

    ``counted``, ``counted_killed`` and ``counted_refused`` are the raw kill rate's: every
    mutant of the claims whose registered formulas are not refuted (a mutant of a wrong
    statement is expected to stay refuted, as in the analytic harness).  ``equivalent``
    counts the counted survivors that :func:`equivalence` shows equivalent, by class, and
    ``non_equivalent*`` the kill rate over the rest.
    """
    mutants = [e for c in claims.values() for e in c["mutants"]]
    rewritten = [e for c in claims.values() for e in c["rewrites"]]
    junked = [e for c in claims.values() for e in c["junk"]]
    counted = [
        (e, equivalence(e, c["printed"], c["registered"], c.get("registered_cases", "")))
        for c in claims.values()
        if c["registered"] != "refuted"
        for e in c["mutants"]
    ]
    classes: dict[str, int] = {}
    for _, why in counted:
        if why:
            classes[why["class"]] = classes.get(why["class"], 0) + 1
    rest = [e for e, why in counted if not why]
    return {
        "mutants": len(mutants),
        "killed": sum(e["outcome"] == "killed" for e in mutants),
        "refused": sum(e["outcome"] == "refused" for e in mutants),
        "survived": sum(e["outcome"] == "survived" for e in mutants),
        "unchanged": sum(e["unchanged"] for e in mutants),
        "beyond_precision": sum(e["kind"] == "beyond precision" for e in mutants),
        "counted": len(counted),
        "counted_killed": sum(e["outcome"] == "killed" for e, _ in counted),
        "counted_refused": sum(e["outcome"] == "refused" for e, _ in counted),
        "equivalent": dict(sorted(classes.items())),
        "non_equivalent": len(rest),
        "non_equivalent_killed": sum(e["outcome"] == "killed" for e in rest),
        "non_equivalent_refused": sum(e["outcome"] == "refused" for e in rest),
        "rewrites": len(rewritten),
        "accepted": sum(e["accepted"] for e in rewritten),
        "junk": len(junked),
        "junk_ok": sum(e["refused_or_refuted"] for e in junked),
    }


def annotated(claims: dict[str, dict]) -> dict[str, dict]:
    """The claims with every mutant's ``equivalent`` (:func:`equivalence`) written beside it."""
    return {
        k: {
            **c,
            "mutants": [
                {
                    **e,
                    "equivalent": equivalence(
                        e, c["printed"], c["registered"], c.get("registered_cases", "")
                    ),
                }
                for e in c["mutants"]
            ],
        }
        for k, c in claims.items()
    }


def rates(t: dict[str, object]) -> str:
    """The raw kill rate and the one over non-equivalent mutants, as one line."""

    def share(killed: int, refused: int, n: int) -> str:
        n = max(n, 1)
        return (
            f"killed {killed}/{n} ({killed / n:.0%}), killed or refused {killed + refused}/{n} "
            f"({(killed + refused) / n:.0%})"
        )

    classes = ", ".join(f"{v} {k}" for k, v in t["equivalent"].items()) or "none"
    return (
        f"raw (claims not registered refuted): "
        f"{share(t['counted_killed'], t['counted_refused'], t['counted'])}; over the "
        f"{t['non_equivalent']} non-equivalent (equivalent: {classes}): "
        f"{share(t['non_equivalent_killed'], t['non_equivalent_refused'], t['non_equivalent'])}"
    )


def _write(entries: dict[str, dict], path: Path = REPORT) -> None:
    known = {c.id for c in numeric_claims()}
    claims = {k: v for k, v in load_report(path)["claims"].items() if k in known}
    claims.update(entries)
    claims = annotated(dict(sorted(claims.items())))
    text = json.dumps(
        {
            "generated_by": "python benchmarks/numeric_mutation.py --write [CLAIM ...]",
            "totals": totals(claims),
            "claims": claims,
        },
        indent=1,
        ensure_ascii=False,
    )
    path.write_text(text + "\n", encoding="utf-8")


def main(argv: Sequence[str] | None = None) -> None:
    """Print the kill rate per numerical claim, the survivors, rewrites and junk, and the totals."""
    ids = list(argv if argv is not None else sys.argv[1:])
    write = "--write" in ids
    ids = [i for i in ids if i != "--write"]
    entries: dict[str, dict] = {}
    claims = [c for c in numeric_claims() if not ids or c.id in ids]
    print(
        f"{'claim':36} {'registered':28} {'killed':>7} {'refused':>7} {'survived':>8} "
        f"{'rewrites':>8} {'junk':>6} {'s':>5}"
    )
    sums = dict(
        mutants=0, killed=0, refused=0, unchanged=0, rewrites=0, accepted=0, junk=0, junk_ok=0
    )
    started = time.perf_counter()
    for claim in claims:
        m = report(claim)
        entries[claim.id] = record(m, claim.printed_latex)
        print(
            f"{m.claim:36} {m.baseline[:28]:28} {m.killed:>3}/{len(m.mutants):<3} {m.refused:>7} "
            f"{len(m.survivors):>8} {m.accepted:>3}/{len(m.rewrites):<4} "
            f"{m.junk_ok:>2}/{len(m.junk):<3} {m.seconds:>5.0f}"
        )
        why = {
            (e["kind"], e["formula"], e["text"]): e["equivalent"]
            for e in entries[claim.id]["mutants"]
        }
        for run in m.survivors:
            same = " (numbers unchanged)" if m.unchanged(run) else ""
            argued = why[run.kind, run.formula, run.texts[run.formula - 1]]
            label = f"equivalent ({argued['class']})" if argued else "survived"
            print(
                f"    {label}  [{run.kind}, formula {run.formula}] "
                f"{run.texts[run.formula - 1]}{same}"
            )
            print(f"              {run.verdict}: {run.reason[:300]}")
        for run in m.rewrites:
            if run.verdict != m.baseline:
                print(
                    f"    rejected  [{run.kind}, formula {run.formula}] {run.texts[run.formula - 1]}"
                )
                print(
                    f"              {run.verdict or 'exit ' + str(run.exit_code)}: {run.reason[:300]}"
                )
        for run in m.junk:
            if not (run.refused or run.verdict == "refuted"):
                print(
                    f"    junk kept [{run.kind}, formula {run.formula}] {run.verdict}: {run.reason[:200]}"
                )
        sums["mutants"] += len(m.mutants)
        sums["killed"] += m.killed
        sums["refused"] += m.refused
        sums["unchanged"] += sum(m.unchanged(r) for r in m.survivors)
        sums["rewrites"] += len(m.rewrites)
        sums["accepted"] += m.accepted
        sums["junk"] += len(m.junk)
        sums["junk_ok"] += m.junk_ok
    t = sums
    print(
        f"\nmutants: {t['killed']}/{t['mutants']} killed (refuted or inconclusive from the "
        f"computation), {t['refused']} refused in one line, "
        f"{t['mutants'] - t['killed'] - t['refused']} survived ({t['unchanged']} with the "
        f"registered run's numbers); killed or refused: {t['killed'] + t['refused']}/{t['mutants']}"
        f"\nrewrites accepted: {t['accepted']}/{t['rewrites']}; junk refused or refuted: "
        f"{t['junk_ok']}/{t['junk']}; {time.perf_counter() - started:.0f} s"
    )
    print(f"kill rate of these claims: {rates(totals(entries))}")
    if write:
        _write(entries)
        print(f"wrote {REPORT.name}: {', '.join(entries)}")
        print(f"kill rate of the whole report: {rates(load_report()['totals'])}")


if __name__ == "__main__":
    main()
