"""Regenerate the record of derived results: ``kalman derive``.

For each derived quantity a LaTeX fragment (``NAME.tex``) and a
machine-readable record (``NAME.json``: SymPy text, symbols and meanings,
assumptions, the derivation that produced it) are written, plus an index
``README.md``.  The whole folder is built in a temporary sibling and swapped
in at the end, so a failing run leaves the previous record intact.  The
output is a function of the library alone (byte-identical across runs).
"""

from __future__ import annotations

import json
import shutil
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from kalman.brackets import accessibility
from kalman.canonical import canonical_matrix
from kalman.controllability import kalman_determinant, partial_kalman_determinant, silverman_meadows
from kalman.errors import KalmanError
from kalman.faxen import MEANINGS
from kalman.latex import to_latex
from kalman.linearise import linearise, reference_trajectory
from kalman.models import BUILTIN_FLOWS, swimmer_in_flow
from kalman.pontryagin import hamiltonian, singular_control
from kalman.system import ControlSystem

__all__ = ["Derived", "derive_system", "write_derivations"]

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


@dataclass(frozen=True)
class Derived:
    """One derived quantity: a name, the expression and where it came from."""

    name: str
    title: str
    expr: sp.Basic
    derivation: str
    assumptions: tuple[str, ...] = ()

    def _repr_latex_(self) -> str:
        return f"$${to_latex(self.expr)}$$"


def derive_system(system: ControlSystem, label: str) -> Iterator[Derived]:
    """Every derived quantity of a single-input, control-affine system."""
    yield Derived(f"{label}-field", "equations of motion f(z, u)", canonical_matrix(system.field),
                  "kalman.faxen.swimmer_system / ControlSystem.field")  # fmt: skip
    lin = linearise(system)
    yield Derived(
        f"{label}-A",
        "A = df/dz at (zbar, u_bar)",
        canonical_matrix(lin.A),
        "kalman.linearise.linearise",
    )
    yield Derived(
        f"{label}-B",
        "B = df/du at (zbar, u_bar)",
        canonical_matrix(lin.B),
        "kalman.linearise.linearise",
    )
    for k, block in enumerate(silverman_meadows(lin, 2)[1:], start=1):
        yield Derived(
            f"{label}-B{k}",
            f"Silverman-Meadows B_{k}",
            block,
            "kalman.controllability.silverman_meadows",
        )
    yield Derived(
        f"{label}-kalman-det",
        "det(B | B1 | B2)",
        kalman_determinant(lin),
        "kalman.controllability.kalman_determinant",
    )
    rest = linearise(system, 0)
    names = [s.name for s in system.states][:2]
    yield Derived(f"{label}-partial-kalman-det", f"partial Kalman determinant for {', '.join(names)} at u_bar = 0",
                  partial_kalman_determinant(rest, names), "kalman.controllability.partial_kalman_determinant")  # fmt: skip
    try:
        line = reference_trajectory(rest)
        yield Derived(f"{label}-reference-at-rest", "reference trajectory at u_bar = 0", line,
                      "kalman.linearise.reference_trajectory (terminating Lie series)")  # fmt: skip
    except KalmanError:
        pass
    acc = accessibility(system, 3)
    yield Derived(f"{label}-accessibility-minors", f"maximal minors of the accessibility matrix (rank {acc.rank.rank})",
                  sp.ImmutableMatrix(list(acc.rank.minors)), "kalman.brackets.accessibility, depth 3")  # fmt: skip
    ham = hamiltonian(system)
    sing = singular_control(ham)
    yield Derived(f"{label}-H1", "switching function H1", ham.H1, "kalman.pontryagin.hamiltonian")
    yield Derived(f"{label}-H10", "{H1, H0}", sing.H10, "kalman.pontryagin.singular_control")
    yield Derived(
        f"{label}-H100", "{{H1, H0}, H0}", sing.H100, "kalman.pontryagin.singular_control"
    )
    yield Derived(
        f"{label}-H101", "{{H1, H0}, H1}", sing.H101, "kalman.pontryagin.singular_control"
    )
    if sing.control is not None:
        yield Derived(f"{label}-singular-control", "singular control", sing.control,
                      "kalman.pontryagin.singular_control", ("valid where {{H1, H0}, H1} != 0",))  # fmt: skip


def _record(d: Derived) -> dict:
    symbols = sorted(d.expr.free_symbols, key=lambda s: s.name)
    text = sp.sstr(d.expr.tolist() if isinstance(d.expr, sp.MatrixBase) else d.expr, order="lex")
    return {
        "name": d.name,
        "title": d.title,
        "sympy": text,
        "latex": to_latex(d.expr),
        "symbols": [{"name": s.name, "meaning": _MEANINGS.get(s.name, "")} for s in symbols],
        "assumptions": list(d.assumptions),
        "derivation": d.derivation,
    }


def write_derivations(
    out: str | Path, systems: dict[str, ControlSystem] | None = None
) -> list[str]:
    """Rewrite ``out`` from scratch; returns the names written."""
    out = Path(out)
    if systems is None:
        systems = {f"spheroid-{name}": swimmer_in_flow(name) for name in BUILTIN_FLOWS}
    parent = out.resolve().parent
    if not parent.is_dir():
        raise KalmanError(f"out: the folder {parent.name} does not exist")
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=parent))
    names = []
    try:
        index = ["# Derived results", "", "Regenerated by `kalman derive`; do not edit.", "",
                 "| quantity | title | files |", "|---|---|---|"]  # fmt: skip
        for label, system in systems.items():
            for d in derive_system(system, label):
                record = _record(d)
                (staging / f"{d.name}.json").write_text(
                    json.dumps(record, indent=2) + "\n", encoding="utf-8"
                )
                (staging / f"{d.name}.tex").write_text(f"% {d.title}\n\\begin{{equation}}\n{record['latex']}\n\\end{{equation}}\n", encoding="utf-8")  # fmt: skip
                index.append(
                    f"| `{d.name}` | {d.title} | [tex]({d.name}.tex), [json]({d.name}.json) |"
                )
                names.append(d.name)
        (staging / "README.md").write_text("\n".join(index) + "\n", encoding="utf-8")
        backup = parent / f".{out.name}.old"
        if out.exists():
            shutil.rmtree(backup, ignore_errors=True)
            out.rename(backup)
        staging.rename(out)
        shutil.rmtree(backup, ignore_errors=True)
    finally:
        if staging.exists():
            shutil.rmtree(staging, ignore_errors=True)
    return names
