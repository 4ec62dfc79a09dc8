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
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import replace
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
from kalman.analysis.linearise import linearise, reference_trajectory
from kalman.analysis.pontryagin import hamiltonian, singular_control
from kalman.analysis.singular import system_singular_feedback
from kalman.errors import KalmanError, NotControlAffineError
from kalman.export.folders import check_out_folder, clean_stale, install_folder, staging_folder
from kalman.export.jeffery_records import JEFFERY_GROUP, jeffery_records
from kalman.export.paper_style import math_title, to_paper_latex
from kalman.export.records import Assumption, Derived, Entry, Skipped
from kalman.latex.notation import Notation
from kalman.runtime.derivation_cache import model_content, run_cached
from kalman.runtime.tasks import progress_bar
from kalman.systems.canonical import canonical_matrix
from kalman.systems.faxen import MEANINGS, E, r
from kalman.systems.models import BUILTIN_FLOWS, swimmer_in_flow
from kalman.systems.system import ControlSystem

__all__ = [
    "builtin_systems",
    "derive_all",
    "derive_system",
    "derivation_steps",
    "paper_derivations",
    "record_meanings",
    "write_derivations",
]


def record_meanings(system: ControlSystem) -> dict[str, str]:
    """The meanings of the symbols a system's records use: the system's own, and the derived.

    The system's :attr:`~kalman.systems.system.ControlSystem.meanings` (the
    user's words, from the model file), and for the symbols the derivations
    introduce: the reference control ``<u>_bar``, the costates ``p_<z>``, the
    initial reference states ``<z>_bar_0`` and, where the period is written in
    the spheroid's aspect ratio ``r`` (a system with the shape parameter
    ``E``), ``r``.  A symbol the user gave no meaning has none: no meaning of
    another model is ever lent.
    """
    derived = {f"{c.name}_bar": "constant reference control" for c in system.controls}
    for s in system.states:
        derived[f"p_{s.name}"] = f"costate of {s.name}"
        derived[f"{s.name}_bar_0"] = f"initial reference {s.name}"
    if E in system.parameters:
        derived[r.name] = MEANINGS[r.name]
    return {**derived, **system.meanings}


# --------------------------------------------------------------------------- notation


# --------------------------------------------------------------------------- records


def _reference_controls(system: ControlSystem) -> tuple[sp.Symbol, ...]:
    """``u_bar`` for a control ``u`` (``<name>_bar`` in general)."""
    return tuple(sp.Symbol(f"{c.name}_bar", real=True) for c in system.controls)


def _kalman_tex(n: int) -> str:
    """``\\det(B \\mid B_1 \\mid B_2)`` for ``n = 3``."""
    return r"\det(" + r" \mid ".join(["B", *(f"B_{{{k}}}" for k in range(1, n))]) + ")"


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
    only: Collection[str] | None = None,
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
    only : collection of str, optional
        Derive only these steps (names of :func:`derivation_steps`): a step
        runs if it gives one of them, and only the entries named ``label-NAME``
        or ``label-NAME-*`` for a selected ``NAME`` are yielded.  ``None``
        (default): every step.

    Notes
    -----
    Inside a run of the derivation cache
    (:func:`kalman.runtime.derivation_cache.run_cache`) each step's records are
    stored under the system's content, so the processes of one run derive a
    system once.  They are stored ``exact``: a record read back holds the very
    expression trees that were derived (an unevaluated ``(E cos 2theta - 1)/2``
    stays a product), or it is derived again.
    """
    if budget_seconds is not None and not (
        isinstance(budget_seconds, int | float) and 0 < budget_seconds < math.inf
    ):
        raise KalmanError(f"budget_seconds: must be a positive number, got {budget_seconds!r}")
    selected = None if only is None else frozenset(only)
    for names, step in _steps(system, label):
        if selected is not None and not selected & {suffix for suffix, _ in names}:
            continue
        try:
            with _time_budget(budget_seconds):
                entries = run_cached(
                    "derive-step",
                    f"label {label}\nnames {names!r}\n{model_content(system)}",
                    lambda step=step: list(step()),
                    exact=True,
                )
        except _OverBudget:
            reason = f"took longer than the time budget of {budget_seconds:g} s"
            entries = [Skipped(f"{label}-{suffix}", title, reason) for suffix, title in names]
        for entry in entries:
            if selected is not None and not _selected(entry.name, label, selected):
                continue
            yield replace(entry, base=notation) if isinstance(entry, Derived) else entry


def _selected(name: str, label: str, selected: frozenset[str]) -> bool:
    """Whether the entry ``name`` is ``label-KEY`` or ``label-KEY-...`` for a key in ``selected``."""
    suffix = name.removeprefix(f"{label}-")
    return any(suffix == key or suffix.startswith(f"{key}-") for key in selected)


def derivation_steps(system: ControlSystem) -> tuple[str, ...]:
    """The names of the derivation steps of ``system``, in the order they run.

    Each is the suffix of a record name (``field``, ``A``, ``B``, ``B1``, ...,
    ``kalman-det``, ..., ``singular-control``, ``jeffery``): what the ``only``
    of :func:`derive_system` and ``kalman derive --only`` select.
    """
    return tuple(suffix for names, _ in _steps(system, "") for suffix, _ in names)


def _steps(system: ControlSystem, label: str) -> list[_Step]:
    n, m = system.dimension, len(system.controls)
    lin = cache(lambda: linearise(system, _reference_controls(system)))
    rest = cache(lambda: linearise(system, (0,) * m))
    name = lambda suffix: f"{label}-{suffix}"  # noqa: E731
    states, controls = system.states, system.controls
    bar = _reference_controls(system)
    one = lambda group: group[0] if len(group) == 1 else group  # noqa: E731

    def field() -> Iterator[Entry]:
        said = (r"With the state $z = ", states, "$", *((" and the control $", one(controls), "$")
                if m else ()), r", the model's equations of motion are $\dot{z} =$")  # fmt: skip
        yield Derived(name("field"), "equations of motion f(z, u)", canonical_matrix(system.field),
                      "ControlSystem.field, the model's own equations", sentence=said)  # fmt: skip

    def jacobians() -> Iterator[Entry]:
        along = (r"Along a reference trajectory $\bar{z}(t)$ of the constant control $", one(bar))
        yield Derived(
            name("A"), "A = df/dz at (zbar, u_bar)", canonical_matrix(lin().A),
            "kalman.analysis.linearise.linearise",
            sentence=(*along, r"$, the linearisation $\dot{\zeta} = A \zeta + B v$ has"
                      r" the Jacobian $A = \partial f/\partial z =$"),
        )  # fmt: skip
        yield Derived(
            name("B"), "B = df/du at (zbar, u_bar)", canonical_matrix(lin().B),
            "kalman.analysis.linearise.linearise",
            sentence=(r"and the input matrix $B = \partial f/\partial u =$",),
        )  # fmt: skip

    def blocks() -> Iterator[Entry]:
        for k, block in enumerate(silverman_meadows(lin(), n - 1)[1:], start=1):
            said = (("Then" if k > 1 else "The Silverman--Meadows sequence starts from $B_0 = B$:")
                    + f" $B_{{{k}}} = \\dot{{B}}_{{{k - 1}}} - A B_{{{k - 1}}} =$",)  # fmt: skip
            yield Derived(name(f"B{k}"), f"Silverman-Meadows B_{k}", block,
                          "kalman.analysis.controllability.silverman_meadows", sentence=said)  # fmt: skip

    def kalman_det() -> Iterator[Entry]:
        if m != 1:
            yield Skipped(name("kalman-det"), _kalman_title(n),
                          f"needs exactly one control, the system has {m}; see the accessibility minors")  # fmt: skip
            return
        said = ("Where the Kalman determinant does not vanish at some time, the linearisation is"
                f" controllable, and the system locally so: ${_kalman_tex(n)} =$",)  # fmt: skip
        yield Derived(name("kalman-det"), _kalman_title(n), kalman_determinant(lin()),
                      "kalman.analysis.controllability.kalman_determinant", sentence=said)  # fmt: skip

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
            xy = tuple(system.state(q) for q in ("x", "y"))
            said = ("At $", bar[0], " = 0$ the rows of $", xy, r"$ in $(B \mid B_1)$ make the partial"
                    " Kalman matrix of the position, of determinant")  # fmt: skip
            yield Derived(name("partial-kalman-det"), title,
                          partial_kalman_determinant(rest(), ["x", "y"]),
                          "kalman.analysis.controllability.partial_kalman_determinant",
                          sentence=said)  # fmt: skip
            position = partial_kalman_rank(lin(), ["x", "y"])
            said = ("The rows of $", xy, f"$ in ${_kalman_tex(n)[4:]}$ have rank {position.rank};"
                    " the rank is lower exactly where all the maximal minors vanish:")  # fmt: skip
            yield Derived(name("partial-kalman-rank"), f"{_PARTIAL_RANK_TITLE} (rank {position.rank})",
                          sp.ImmutableMatrix(list(position.minors) or [0]),
                          "kalman.analysis.controllability.partial_kalman_rank: the rank is lower "
                          "exactly where every listed minor vanishes", sentence=said)  # fmt: skip

    def at_rest() -> Iterator[Entry]:
        title = "reference trajectory at u_bar = 0"
        try:
            line = reference_trajectory(rest())
        except KalmanError as exc:
            yield Skipped(name("reference-at-rest"), title, str(exc))
            return
        said = (
            "At $",
            one(bar),
            r" = 0$ the reference trajectory from $\bar{z}_0$ is $\bar{z}(t) =$",
        )
        yield Derived(name("reference-at-rest"), title, line,
                      "kalman.analysis.linearise.reference_trajectory (terminating Lie series)",
                      sentence=said)  # fmt: skip

    def minors() -> Iterator[Entry]:
        title = "maximal minors of the accessibility matrix"
        try:
            acc = accessibility(system, 3)
        except NotControlAffineError as exc:
            yield Skipped(name("accessibility-minors"), title, str(exc))
            return
        said = (f"The fields of the model and their Lie brackets up to depth 3 span rank {acc.rank.rank};"
                " the accessibility rank is lower exactly where all the maximal minors vanish:",)  # fmt: skip
        yield Derived(name("accessibility-minors"), f"{title} (rank {acc.rank.rank})",
                      sp.ImmutableMatrix(list(acc.rank.minors)),
                      "kalman.analysis.brackets.accessibility, depth 3", sentence=said)  # fmt: skip

    field_step: _Step = ((("field", "equations of motion f(z, u)"),), field)
    steps: list[_Step] = [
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
        ((("jeffery", JEFFERY_GROUP),), lambda: jeffery_records(system, label)),
    ]
    if m == 0:  # every other quantity needs a control: each is listed as not applicable
        reason = "the system has no control"
        return [field_step] + [
            (names, lambda names=names: (Skipped(name(sx), title, reason) for sx, title in names))
            for names, _ in steps[1:]
        ]
    return steps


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
    here = "kalman.analysis.pontryagin.singular_control"
    said = (r"The minimum-time Hamiltonian is $H = p^0 + p \cdot f_0(z) + u\, p \cdot f_1(z)"
            r" = H_0 + u H_1$, with the switching function $H_1 = p \cdot f_1 =$",)  # fmt: skip
    yield Derived(f"{label}-H1", "switching function H1", ham.H1,
                  "kalman.analysis.pontryagin.hamiltonian", sentence=said)  # fmt: skip
    said = (r"Along an extremal, $\dot{H}_1 = \{H_1, H_0\} =$",)
    yield Derived(f"{label}-H10", "{H1, H0}", sing.H10, here, sentence=said)
    said = (r"and $\ddot{H}_1 = \{\{H_1, H_0\}, H_0\} + u \{\{H_1, H_0\}, H_1\}$ with"
            r" $\{\{H_1, H_0\}, H_0\} =$",)  # fmt: skip
    yield Derived(f"{label}-H100", "{{H1, H0}, H0}", sing.H100, here, sentence=said)
    yield Derived(
        f"{label}-H101",
        "{{H1, H0}, H1}",
        sing.H101,
        here,
        sentence=(r"and $\{\{H_1, H_0\}, H_1\} =$",),
    )
    feedback = system_singular_feedback(system)
    if feedback.order is None:
        yield Skipped(f"{label}-singular-control", "singular control", feedback.note)
    else:
        shown = feedback.control if feedback.state_feedback else feedback.costate_form
        form = "state feedback u_s(z)" if feedback.state_feedback else "costate form u_s(z, p)"
        notes: list[str | Assumption] = [
            f"order {feedback.order}, {form}",
            Assumption(("valid where ", feedback.validity)),
        ]
        if feedback.surface:
            on: list[str | sp.Basic] = ["on the surface "]
            for k, g in enumerate(feedback.surface):
                on += [", "] * (k > 0) + [sp.Eq(g, 0, evaluate=False)]
            notes.append(Assumption(tuple(on)))
        if not feedback.state_feedback:
            notes.append("the costate is not determined by the state: integrated jointly")
        kelley = feedback.kelley_sign * feedback.bracket_input
        notes.append(Assumption(("Kelley: ", sp.Ge(kelley, 0, evaluate=False), " on the arc")))
        q = feedback.order
        law = (r"$\{\{H_1, H_0\}, H_1\}\, u = -\{\{H_1, H_0\}, H_0\}$" if q == 1 else
               f"$\\{{D_{{{2 * q - 1}}}, H_1\\}}\\, u = -\\{{D_{{{2 * q - 1}}}, H_0\\}}$ with"
               r" $D_0 = H_1$, $D_{k+1} = \{D_k, H_0\}$")  # fmt: skip
        said = (f"On a singular arc $H_1$ vanishes on an interval; the singular control, from {law},"
                " is " + ("$u_s(z) =$" if feedback.state_feedback else "$u_s(z, p) =$"),)  # fmt: skip
        yield Derived(f"{label}-singular-control", "singular control", shown,
                      "kalman.analysis.singular.singular_feedback", tuple(notes), sentence=said)  # fmt: skip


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
    only: Collection[str] | None = None,
) -> Iterator[tuple[Entry, Mapping[str, str]]]:
    """Every entry of every system, each with the meanings of its system's symbols.

    ``systems`` defaults to :func:`builtin_systems`; ``records`` (entries
    outside any one system, such as a paper's) follow them, except with
    ``only``, which selects steps of the systems alone.  ``notation``,
    ``budget_seconds`` and ``only`` are passed to :func:`derive_system`.
    """
    systems = builtin_systems() if systems is None else systems
    bar = progress_bar(len(systems), "systems derived")  # a line now and then on a long run
    try:
        for label, system in systems.items():
            entries = derive_system(
                system, label, budget_seconds=budget_seconds, notation=notation, only=only
            )
            for entry in entries:
                yield entry, record_meanings(system)
            bar.update(1)
    finally:
        bar.close()
    for entry in records if only is None else ():
        yield (replace(entry, base=notation) if isinstance(entry, Derived) else entry), {}


def _record(d: Derived, meanings: Mapping[str, str]) -> dict:
    symbols = sorted(d.expr.free_symbols, key=lambda s: s.name)
    text = sp.sstr(d.expr.tolist() if isinstance(d.expr, sp.MatrixBase) else d.expr, order="lex")
    return {
        "name": d.name,
        "title": d.title,
        "sympy": text,
        "latex": d.latex,
        "symbols": [{"name": s.name, "meaning": meanings.get(s.name, "")} for s in symbols],
        "assumptions": [str(a) for a in d.assumptions],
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
    only: Collection[str] | None = None,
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
        Also replace files of an earlier run edited since.  A file kalman did
        not write is never deleted, even with ``force`` (the ownership rule of
        :mod:`kalman.export.folders`, which also keeps the folder's mode).
    only : collection of str, optional
        Derive only these steps of each system (see :func:`derive_system`;
        ``records`` are then left out).  The index says which were chosen.

    Raises
    ------
    KalmanError
        If the parent of ``out`` is missing, ``out`` is a file, or ``out``
        holds files kalman did not write (or, without ``force``, edited ones).
    """
    given, out = out, Path(os.path.realpath(out))  # a symbolic link to the folder is kept
    if not out.parent.is_dir():
        raise KalmanError(f"out: the folder {out.parent.name} does not exist")
    check_out_folder(out, force=force)
    clean_stale(out)
    staging = staging_folder(out)
    names, skipped = [], []
    try:
        index = ["# Derived results", "", "Regenerated by `kalman derive`; do not edit.", "",
                 "| quantity | title | files |", "|---|---|---|"]  # fmt: skip
        if only is not None:
            steps = ", ".join(f"`{key}`" for key in only)
            which = "step" if len(only) == 1 else "steps"
            index[2:2] = [f"Only the {which} {steps} were derived (`kalman derive --only`).", ""]
        for entry, meanings in derive_all(
            systems, records=records, notation=notation, budget_seconds=budget_seconds, only=only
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
        if only is not None:
            machine["only"] = list(only)
        (staging / "index.json").write_text(json.dumps(machine, indent=2) + "\n", encoding="utf-8")
        install_folder(staging, out, force=force)  # sealed with its manifest, then swapped in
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
