"""Regenerate the record of derived results: ``kalman derive``.

For each derived quantity a LaTeX fragment (``NAME.tex``) and a
machine-readable record (``NAME.json``: SymPy text, symbols and meanings,
assumptions, the derivation that produced it) are written, plus an index
(``README.md`` for people, ``index.json`` for programs) that also lists the
quantities that do not apply to a system and why.  The whole folder is built
in a temporary sibling and swapped in at the end, so a failing run leaves the
previous record intact.  The output is a function of the library alone
(byte-identical across runs).

The same :class:`Derived` records feed the LaTeX document of
:mod:`kalman.export.document`, so the two cannot drift apart.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import threading
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import cache
from pathlib import Path

import sympy as sp

from kalman.analysis.brackets import accessibility
from kalman.analysis.controllability import (
    kalman_determinant,
    partial_kalman_determinant,
    partial_kalman_rank,
    silverman_meadows,
)
from kalman.analysis.jeffery import jeffery_solution
from kalman.analysis.linearise import linearise, reference_trajectory
from kalman.analysis.orientation import jeffery_orbit, orientation_equation, shear_arc_structure
from kalman.analysis.pontryagin import hamiltonian, singular_control
from kalman.analysis.singular import singular_feedback
from kalman.errors import KalmanError, NotControlAffineError
from kalman.export.folders import check_out_folder, clean_stale, staging_folder, swap_in
from kalman.export.paper_style import math_title, to_paper_latex
from kalman.latex.notation import Notation, notation_for
from kalman.latex.printer import latex_display, to_latex
from kalman.systems.canonical import canonical_matrix, is_zero
from kalman.systems.faxen import MEANINGS, E, r, shape_parameter
from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow
from kalman.systems.system import ControlSystem

__all__ = [
    "Derived",
    "Skipped",
    "builtin_systems",
    "derive_all",
    "derive_system",
    "paper_derivations",
    "write_derivations",
]

_MEANINGS = {
    **MEANINGS,
    "u_bar": "constant reference control",
    "p_x": "costate of x",
    "p_y": "costate of y",
    "p_theta": "costate of theta",
    "x_bar_0": "initial reference x",
    "y_bar_0": "initial reference y",
    "theta_bar_0": "initial reference theta",
}


# --------------------------------------------------------------------------- notation


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class Derived:
    """One derived quantity: a name, the expression and where it came from."""

    name: str
    title: str
    expr: sp.Basic
    derivation: str
    assumptions: tuple[str, ...] = ()
    base: Notation | None = field(default=None, compare=False, repr=False)

    @property
    def notation(self) -> Notation:
        """The notation the record is printed in: :func:`notation_for` over :attr:`base`."""
        return notation_for(self.expr.free_symbols, self.base)

    @property
    def latex(self) -> str:
        """The exported LaTeX: :func:`kalman.latex.printer.to_latex` in :attr:`notation`."""
        return to_latex(self.expr, self.notation)

    def _repr_latex_(self) -> str:
        return latex_display(self.expr, self.notation)


@dataclass(frozen=True)
class Skipped:
    """A quantity that does not apply to a system, and why (listed in the index)."""

    name: str
    title: str
    reason: str


Entry = Derived | Skipped


def _reference_controls(system: ControlSystem) -> tuple[sp.Symbol, ...]:
    """``u_bar`` for a control ``u`` (``<name>_bar`` in general)."""
    return tuple(sp.Symbol(f"{c.name}_bar", real=True) for c in system.controls)


def _kalman_title(n: int) -> str:
    return "det(" + " | ".join(["B", *(f"B{k}" for k in range(1, n))]) + ")"


class _OverBudget(Exception):
    pass


@contextmanager
def _time_budget(seconds: float | None) -> Iterator[None]:
    """Raise :class:`_OverBudget` inside the block after ``seconds`` (Unix main thread only)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if seconds is None or not usable:
        yield
        return

    def _alarm(signum, frame):  # pragma: no cover - signal handler
        raise _OverBudget

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


#: one step of a derivation: the (name suffix, title) pairs it may produce, and the step
_Step = tuple[tuple[tuple[str, str], ...], Callable[[], Iterator[Entry]]]


def derive_system(
    system: ControlSystem,
    label: str,
    *,
    budget_seconds: float | None = None,
    notation: Notation | None = None,
) -> Iterator[Entry]:
    """Every derived quantity of ``system`` that applies to it, under the names ``label-*``.

    Linearisation about ``(zbar, u_bar)`` (``dz/dt = A z + B u``), the
    Silverman-Meadows blocks ``B_1 .. B_{n-1}`` (Silverman & Meadows 1967) and,
    for one control, the Kalman determinant; the partial Kalman determinant for
    ``(x, y)`` at ``u_bar = 0`` and the reference trajectory at rest; the
    maximal minors of the accessibility matrix (brackets up to depth 3); the
    minimum-time Hamiltonian's (``H = p0 + p . f``) switching function and
    brackets and the singular control; Jeffery's orbit (Jeffery 1922) where the
    orientation obeys ``dtheta/dt = u (E cos 2theta - 1)/2``.  A quantity
    that does not apply (several controls, no ``x, y`` states, a field that is
    not control-affine, a Lie series that does not terminate...) is yielded as :class:`Skipped` with
    the reason.

    Parameters
    ----------
    system : ControlSystem
        Any system ``dz/dt = f(z, u)``.
    label : str
        Prefix of the record names.
    budget_seconds : float, optional
        Time allowed for each step (Unix, main thread); a step that takes
        longer is recorded as :class:`Skipped`.  ``None`` (default): no limit,
        so the output depends on the system alone.
    notation : Notation, optional
        Tokens the records are printed with (a paper's notation); a symbol
        it lacks gets a token from its name (:func:`notation_for`).
    """
    if budget_seconds is not None and not (
        isinstance(budget_seconds, int | float) and 0 < budget_seconds < math.inf
    ):
        raise KalmanError(f"budget_seconds: must be a positive number, got {budget_seconds!r}")
    for names, step in _steps(system, label):
        try:
            with _time_budget(budget_seconds):
                entries = list(step())
        except _OverBudget:
            reason = f"took longer than the time budget of {budget_seconds:g} s"
            entries = [Skipped(f"{label}-{suffix}", title, reason) for suffix, title in names]
        for entry in entries:
            yield replace(entry, base=notation) if isinstance(entry, Derived) else entry


def _steps(system: ControlSystem, label: str) -> list[_Step]:
    n, m = system.dimension, len(system.controls)
    lin = cache(lambda: linearise(system, _reference_controls(system)))
    rest = cache(lambda: linearise(system, (0,) * m))
    name = lambda suffix: f"{label}-{suffix}"  # noqa: E731

    def field() -> Iterator[Entry]:
        yield Derived(name("field"), "equations of motion f(z, u)", canonical_matrix(system.field),
                      "kalman.systems.faxen.swimmer_system / ControlSystem.field")  # fmt: skip

    def jacobians() -> Iterator[Entry]:
        yield Derived(
            name("A"), "A = df/dz at (zbar, u_bar)", canonical_matrix(lin().A),
            "kalman.analysis.linearise.linearise",
        )  # fmt: skip
        yield Derived(
            name("B"), "B = df/du at (zbar, u_bar)", canonical_matrix(lin().B),
            "kalman.analysis.linearise.linearise",
        )  # fmt: skip

    def blocks() -> Iterator[Entry]:
        for k, block in enumerate(silverman_meadows(lin(), n - 1)[1:], start=1):
            yield Derived(name(f"B{k}"), f"Silverman-Meadows B_{k}", block,
                          "kalman.analysis.controllability.silverman_meadows")  # fmt: skip

    def kalman_det() -> Iterator[Entry]:
        if m != 1:
            yield Skipped(name("kalman-det"), _kalman_title(n),
                          f"needs exactly one control, the system has {m}; see the accessibility minors")  # fmt: skip
            return
        yield Derived(name("kalman-det"), _kalman_title(n), kalman_determinant(lin()),
                      "kalman.analysis.controllability.kalman_determinant")  # fmt: skip

    def partial() -> Iterator[Entry]:
        title = "partial Kalman determinant for x, y at u_bar = 0"
        if not {"x", "y"} <= {s.name for s in system.states} or n < 3:
            reason = "needs position states named x and y and at least one more state"
            yield Skipped(name("partial-kalman-det"), title, reason)
            yield Skipped(name("partial-kalman-rank"), _PARTIAL_RANK_TITLE, reason)
        elif m != 1:
            reason = f"needs exactly one control, the system has {m}"
            yield Skipped(name("partial-kalman-det"), title, reason)
            yield Skipped(name("partial-kalman-rank"), _PARTIAL_RANK_TITLE, reason)
        else:
            yield Derived(name("partial-kalman-det"), title,
                          partial_kalman_determinant(rest(), ["x", "y"]),
                          "kalman.analysis.controllability.partial_kalman_determinant")  # fmt: skip
            position = partial_kalman_rank(lin(), ["x", "y"])
            yield Derived(name("partial-kalman-rank"), f"{_PARTIAL_RANK_TITLE} (rank {position.rank})",
                          sp.ImmutableMatrix(list(position.minors) or [0]),
                          "kalman.analysis.controllability.partial_kalman_rank: the rank is lower "
                          "exactly where every listed minor vanishes")  # fmt: skip

    def at_rest() -> Iterator[Entry]:
        title = "reference trajectory at u_bar = 0"
        try:
            line = reference_trajectory(rest())
        except KalmanError as exc:
            yield Skipped(name("reference-at-rest"), title, str(exc))
            return
        yield Derived(name("reference-at-rest"), title, line,
                      "kalman.analysis.linearise.reference_trajectory (terminating Lie series)")  # fmt: skip

    def minors() -> Iterator[Entry]:
        title = "maximal minors of the accessibility matrix"
        try:
            acc = accessibility(system, 3)
        except NotControlAffineError as exc:
            yield Skipped(name("accessibility-minors"), title, str(exc))
            return
        yield Derived(name("accessibility-minors"), f"{title} (rank {acc.rank.rank})",
                      sp.ImmutableMatrix(list(acc.rank.minors)),
                      "kalman.analysis.brackets.accessibility, depth 3")  # fmt: skip

    field_step: _Step = ((("field", "equations of motion f(z, u)"),), field)
    if m == 0:
        return [field_step]
    return [
        field_step,
        ((("A", "A = df/dz at (zbar, u_bar)"), ("B", "B = df/du at (zbar, u_bar)")), jacobians),
        (tuple((f"B{k}", f"Silverman-Meadows B_{k}") for k in range(1, n)), blocks),
        ((("kalman-det", _kalman_title(n)),), kalman_det),
        (
            (
                ("partial-kalman-det", "partial Kalman determinant for x, y at u_bar = 0"),
                ("partial-kalman-rank", _PARTIAL_RANK_TITLE),
            ),
            partial,
        ),  # fmt: skip
        ((("reference-at-rest", "reference trajectory at u_bar = 0"),), at_rest),
        ((("accessibility-minors", "maximal minors of the accessibility matrix"),), minors),
        (_PONTRYAGIN, lambda: _pontryagin(system, label)),
        ((("jeffery", _JEFFERY_GROUP),), lambda: _jeffery(system, label)),
    ]


_PARTIAL_RANK_TITLE = "maximal minors of the x, y rows of (B | B1 | ... | B_{n-1})"

_PONTRYAGIN = (
    ("H1", "switching function H1"),
    ("H10", "{H1, H0}"),
    ("H100", "{{H1, H0}, H0}"),
    ("H101", "{{H1, H0}, H1}"),
    ("singular-control", "singular control"),
)


def _pontryagin(system: ControlSystem, label: str) -> Iterator[Entry]:
    try:
        ham = hamiltonian(system)
    except KalmanError as exc:  # several controls, or not control-affine
        for suffix, title in _PONTRYAGIN:
            yield Skipped(f"{label}-{suffix}", title, str(exc))
        return
    sing = singular_control(ham)
    yield Derived(
        f"{label}-H1", "switching function H1", ham.H1, "kalman.analysis.pontryagin.hamiltonian"
    )
    yield Derived(
        f"{label}-H10", "{H1, H0}", sing.H10, "kalman.analysis.pontryagin.singular_control"
    )
    yield Derived(
        f"{label}-H100", "{{H1, H0}, H0}", sing.H100, "kalman.analysis.pontryagin.singular_control"
    )
    yield Derived(
        f"{label}-H101", "{{H1, H0}, H1}", sing.H101, "kalman.analysis.pontryagin.singular_control"
    )
    feedback = singular_feedback(ham)
    if feedback.order is None:
        yield Skipped(f"{label}-singular-control", "singular control", feedback.note)
    else:
        shown = feedback.control if feedback.state_feedback else feedback.costate_form
        form = "state feedback u_s(z)" if feedback.state_feedback else "costate form u_s(z, p)"
        notes = [f"order {feedback.order}, {form}", f"valid where {sp.sstr(feedback.validity)}"]
        if feedback.surface:
            notes.append(
                f"on the surface {', '.join(f'{sp.sstr(g)} = 0' for g in feedback.surface)}"
            )
        if not feedback.state_feedback:
            notes.append("the costate is not determined by the state: integrated jointly")
        sign = "" if feedback.kelley_sign == 1 else "-"
        notes.append(f"Kelley: {sign}({sp.sstr(feedback.bracket_input)}) >= 0 on the arc")
        yield Derived(f"{label}-singular-control", "singular control", shown,
                      "kalman.analysis.singular.singular_feedback", tuple(notes))  # fmt: skip


# --------------------------------------------------------------------------- Jeffery, small noise


_JEFFERY = (
    ("jeffery-ratio", "Jeffery ratio k of tan(theta) = k tan(phi)"),
    ("jeffery-phase-rate", "Jeffery phase rate Omega = dphi/dt at constant u"),
    ("jeffery-initial-phase", "Jeffery phase phi_0 at t = 0, from theta_0"),
    ("jeffery-orbit", "Jeffery orbit theta(phi), phi = phi_0 + Omega t"),
    ("jeffery-y", "Jeffery orbit: Y(phi), y(t) = y_0 + Y(phi(t)) - Y(phi_0)"),
    ("jeffery-cos-integral", "Jeffery orbit: C(phi), int_0^t cos(theta) = C(phi(t)) - C(phi_0)"),
    ("jeffery-period", "Jeffery period of a full turn of theta"),
)
_JEFFERY_GROUP = "Jeffery orbit and period (records jeffery-*)"
#: the field of kalman.analysis.jeffery.JefferySolution behind each record of _JEFFERY
_JEFFERY_FIELDS = (
    "ratio", "phase_rate", "initial_phase", "theta_of_phase", "y_of_phase", "cos_of_phase",
    "period",
)  # fmt: skip


def _jeffery(system: ControlSystem, label: str) -> Iterator[Entry]:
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
        yield Skipped(f"{label}-jeffery", _JEFFERY_GROUP, f"no Jeffery orbit: {exc}")
        return
    here = "kalman.analysis.orientation.orientation_equation"
    form = f"d{eq.angle}/dt = a + b cos 2{eq.angle} + c sin 2{eq.angle}"
    yield Derived(f"{label}-jeffery-coefficients", f"Jeffery coefficients (a, b, c) of {form}",
                  sp.ImmutableMatrix([eq.a, eq.b, eq.c]), f"{here}, proved by the CAS")  # fmt: skip
    delta = eq.discriminant
    yield Derived(f"{label}-jeffery-discriminant", "Jeffery discriminant a^2 - b^2 - c^2",
                  delta, f"{here}: rotation where > 0, fixed points where <= 0")  # fmt: skip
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
        nonzero = (f"{u.name} constant and non-zero" if st.turning == u
                   else f"{u.name} constant, {sp.sstr(st.turning)} != 0")  # fmt: skip
        for (suffix, title), attribute in zip(_JEFFERY, _JEFFERY_FIELDS, strict=True):
            expr = getattr(solution, attribute)
            how = f"kalman.analysis.jeffery.jeffery_solution().{attribute}{under}"
            if expr.has(sp.asinh):  # printed as log, which both LaTeX parsers read
                expr, how = expr.rewrite(sp.log), f"{how}, asinh(z) = log(z + sqrt(z^2 + 1))"
            yield Derived(f"{label}-{suffix}", title, expr, how, (nonzero,))
        return
    rotating = f"{controls} constant, a^2 - b^2 - c^2 > 0"
    if not delta.is_nonpositive:
        orbit = jeffery_orbit(eq)
        how = f"kalman.analysis.orientation.jeffery_orbit ({orbit.proof})"
        for (suffix, title), expr in zip(
            _JEFFERY[:2] + _JEFFERY[3:4],
            (orbit.ratio, orbit.phase_rate, orbit.theta_of_phase),
            strict=True,
        ):
            yield Derived(f"{label}-{suffix}", title, expr, how, (rotating,))
        aspect = {E: shape_parameter(r)} if E in system.parameters else {}
        yield Derived(f"{label}-jeffery-period", _JEFFERY[6][1], eq.period_in(aspect),
                      f"{here}: 2 pi/sqrt(a^2 - b^2 - c^2)", (rotating,))  # fmt: skip
    if not delta.is_positive and not is_zero(eq.b**2 + eq.c**2):
        yield Derived(f"{label}-jeffery-fixed-points",
                      f"fixed orientations mod pi of {form}",
                      sp.ImmutableMatrix(eq.fixed_points), f"{here}.fixed_points",
                      (f"{controls} constant, a^2 - b^2 - c^2 <= 0",))  # fmt: skip


# --------------------------------------------------------------------------- the folder


def builtin_systems() -> dict[str, ControlSystem]:
    """The spheroid in every built-in flow, labelled ``spheroid-<flow>``."""
    return {f"spheroid-{name}": swimmer_in_flow(name) for name in BUILTIN_FLOWS}


def derive_all(
    systems: Mapping[str, ControlSystem] | None = None,
    *,
    records: Iterable[Entry] = (),
    notation: Notation | None = None,
    budget_seconds: float | None = None,
) -> Iterator[tuple[Entry, Mapping[str, str]]]:
    """Every entry of every system, each with the meanings of its system's symbols.

    ``systems`` defaults to :func:`builtin_systems`; ``records`` (entries
    outside any one system, such as a paper's) follow them.  ``notation`` and
    ``budget_seconds`` are passed to :func:`derive_system`.
    """
    for label, system in (builtin_systems() if systems is None else systems).items():
        entries = derive_system(system, label, budget_seconds=budget_seconds, notation=notation)
        for entry in entries:
            yield entry, system.meanings
    for entry in records:
        yield (replace(entry, base=notation) if isinstance(entry, Derived) else entry), {}


def _record(d: Derived, meanings: Mapping[str, str]) -> dict:
    symbols = sorted(d.expr.free_symbols, key=lambda s: s.name)
    text = sp.sstr(d.expr.tolist() if isinstance(d.expr, sp.MatrixBase) else d.expr, order="lex")
    return {
        "name": d.name,
        "title": d.title,
        "sympy": text,
        "latex": d.latex,
        "symbols": [
            {"name": s.name, "meaning": meanings.get(s.name, _MEANINGS.get(s.name, ""))}
            for s in symbols
        ],
        "assumptions": list(d.assumptions),
        "derivation": d.derivation,
    }


def _cell(text: str) -> str:
    return text.replace("|", r"\|")


def write_derivations(
    out: str | Path,
    systems: Mapping[str, ControlSystem] | None = None,
    *,
    records: Iterable[Entry] = (),
    notation: Notation | None = None,
    budget_seconds: float | None = None,
    force: bool = False,
) -> list[str]:
    """Rewrite the folder ``out`` from scratch; returns the names written.

    Parameters
    ----------
    out : str or pathlib.Path
        The folder; its parent must exist.  It is built in a hidden staging
        sibling and swapped in only once every record has been derived and
        written, so on any error or interruption the previous folder is left
        as it was (:mod:`kalman.export.folders`: staging folders of killed
        runs are removed by the next run; on Linux the swap is one atomic
        exchange).
    systems : mapping of label to ControlSystem, optional
        Default: :func:`builtin_systems`.
    records : iterable of entries
        Further records (a paper's own), written after the systems'.
    notation : Notation, optional
        The tokens records are printed with (see :func:`derive_system`).
    budget_seconds : float, optional
        Time allowed for each derivation step (see :func:`derive_system`).
    force : bool
        Replace ``out`` even when it is a non-empty folder without the
        ``index.json`` of an earlier run (a user's own folder is refused
        otherwise, before any work).

    Raises
    ------
    KalmanError
        If the parent of ``out`` is missing, ``out`` is a file, or ``out`` is
        a user's non-empty folder and ``force`` is false.
    """
    given, out = out, Path(os.path.realpath(out))  # a symbolic link to the folder is kept
    if not out.parent.is_dir():
        raise KalmanError(f"out: the folder {out.parent.name} does not exist")
    check_out_folder(out, marker="index.json", force=force)
    clean_stale(out)
    staging = staging_folder(out)
    names, skipped = [], []
    try:
        index = ["# Derived results", "", "Regenerated by `kalman derive`; do not edit.", "",
                 "| quantity | title | files |", "|---|---|---|"]  # fmt: skip
        for entry, meanings in derive_all(
            systems, records=records, notation=notation, budget_seconds=budget_seconds
        ):
            if isinstance(entry, Skipped):
                skipped.append(entry)
                continue
            d = entry
            record = _record(d, meanings)
            (staging / f"{d.name}.json").write_text(
                json.dumps(record, indent=2) + "\n", encoding="utf-8"
            )
            # the paper style for people (the JSON keeps the strict style for machines)
            tex = to_paper_latex(d.expr, d.notation)
            (staging / f"{d.name}.tex").write_text(f"% {math_title(d.title)}\n\\begin{{equation}}\n{tex}\n\\end{{equation}}\n", encoding="utf-8")  # fmt: skip
            index.append(
                f"| `{d.name}` | {_cell(d.title)} | [tex]({d.name}.tex), [json]({d.name}.json) |"
            )
            names.append(d.name)
        if skipped:
            index += ["", "## Not derived", "", "| quantity | title | reason |", "|---|---|---|"]
            index += [f"| `{s.name}` | {_cell(s.title)} | {_cell(s.reason)} |" for s in skipped]
        (staging / "README.md").write_text("\n".join(index) + "\n", encoding="utf-8")
        machine = {
            "records": names,
            "skipped": [{"name": s.name, "title": s.title, "reason": s.reason} for s in skipped],
        }
        (staging / "index.json").write_text(json.dumps(machine, indent=2) + "\n", encoding="utf-8")
        swap_in(staging, out)
    except OSError as exc:  # name the user's folder, not the hidden staging one
        raise KalmanError(f"out: cannot write {given} ({exc.strerror or exc})") from None
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return names


def paper_derivations(paper, budget_seconds: float | None = None):
    """Every derivation entry of a client paper, as :func:`derive_all` gives.

    The paper's systems, then its records outside any one system, printed in its notation.

    Parameters
    ----------
    paper : kalman.Paper
        An installed client paper.
    budget_seconds : float, optional
        As in :func:`derive_all`.
    """
    return derive_all(
        paper.systems(),
        records=paper.records(),
        notation=paper.notation,
        budget_seconds=budget_seconds,
    )
