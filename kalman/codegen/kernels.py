"""The Euler--Maruyama step kernel, printed once and loaded for NumPy and for numba alike.

The drift of a :class:`~kalman.systems.system.ControlSystem` is printed once
(:class:`~kalman.codegen.printers.KernelPrinter`) as straight-line scalar code
in the names ``t, z<i>, u<i>, p<i>``; every ``cos``/``sin`` pair of one argument
becomes one call of the polynomial kernel :data:`COS_SIN_SOURCE`.  The same text
runs vectorised over paths under NumPy and as a compiled loop under numba, with
the same operations in the same order, so both give identical bits.  This module
prints (:func:`kernel_source`) and loads (:func:`step_kernel`) in separate steps;
:mod:`kalman.codegen.modules` re-exports the loaders as part of the one generator.

numba keeps compiled code only for functions read from a file, so the numba
kernel is written once as a module (:func:`kernel_module_text`) named by the
SHA-256 of its text, in :func:`kernel_folder`, and compiled with
``cache=True``: a later process or run loads the machine code instead of
compiling it again.  Without a writable folder (or a cache location for numba)
the kernel is compiled in memory, as the same text.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import linecache
import math
import os
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Literal

import numpy as np
import sympy as sp

from kalman.codegen.printers import KernelPrinter
from kalman.errors import ModelError
from kalman.latex.plain_text import sympy_value
from kalman.runtime.user_cache import user_cache_folder
from kalman.systems.system import ControlSystem

__all__ = [
    "CONSTANTS",
    "COS_SIN_RANGE",
    "COS_SIN_SOURCE",
    "FUNCTIONS",
    "KERNEL_HEADER",
    "KernelProgram",
    "cos_sin",
    "kernel_folder",
    "kernel_module_text",
    "kernel_program",
    "kernel_source",
    "load_function",
    "numba_available",
    "step_kernel",
]

# Cody--Waite reduction by pi/2 in four parts (the first three have 33 significant
# bits, so k * part is exact for |k| < 2**20) and the minimax polynomials of
# fdlibm's __kernel_sin / __kernel_cos on [-pi/4, pi/4].
CONSTANTS = {
    "TWO_OVER_PI": 6.36619772367581382433e-01,
    "PIO2_1": 1.57079632673412561417e00,
    "PIO2_2": 6.07710050630396597660e-11,
    "PIO2_3": 2.02226624871116645580e-21,
    "PIO2_3T": 8.47842766036889956997e-32,
    "S1": -1.66666666666666324348e-01,
    "S2": 8.33333333332248946124e-03,
    "S3": -1.98412698298579493134e-04,
    "S4": 2.75573137070700676789e-06,
    "S5": -2.50507602534068634195e-08,
    "S6": 1.58969099521155010221e-10,
    "C1": 4.16666666666666019037e-02,
    "C2": -1.38888888888741095749e-03,
    "C3": 2.48015872894767294178e-05,
    "C4": -2.75573143513906633035e-07,
    "C5": 2.08757232129817482790e-09,
    "C6": -1.13596475577881948265e-11,
}

#: arguments beyond this size lose the exactness of the reduction (``|k| < 2**19``)
COS_SIN_RANGE = 2.0**19 * math.pi / 2

COS_SIN_SOURCE = """
def _cos_sin(x):
    k = floor(x * TWO_OVER_PI + 0.5)
    r = (((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3) - k * PIO2_3T
    z = r * r
    s = r + (r * z) * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    c = 1.0 - (0.5 * z - (z * z) * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    q = k - 4.0 * floor(k * 0.25)
    odd = (q == 1.0) | (q == 3.0)
    sine = select(q >= 2.0, -1.0, 1.0) * select(odd, c, s)
    cosine = select((q == 1.0) | (q == 2.0), -1.0, 1.0) * select(odd, s, c)
    return cosine, sine
"""


#: functions allowed in a field besides cos and sin: name -> (scalar, NumPy)
FUNCTIONS: dict[str, tuple[Callable, Callable]] = {
    "exp": (math.exp, np.exp),
    "log": (math.log, np.log),
    "sqrt": (math.sqrt, np.sqrt),
    "tan": (math.tan, np.tan),
    "tanh": (math.tanh, np.tanh),
    "sinh": (math.sinh, np.sinh),
    "cosh": (math.cosh, np.cosh),
    "atan": (math.atan, np.arctan),
    "atan2": (math.atan2, np.arctan2),
}
_ALLOWED = {sp.exp, sp.log, sp.tan, sp.tanh, sp.sinh, sp.cosh, sp.atan, sp.atan2, sp.Abs}


@dataclass(frozen=True)
class KernelProgram:
    """The drift as straight-line code in the names ``t, z<i>, u<i>, p<i>``."""

    lines: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[float, ...]


def _trig_free(expr: sp.Basic) -> bool:
    return not expr.has(sp.sin, sp.cos)


def kernel_program(system: ControlSystem, values: tuple[float, ...]) -> KernelProgram:
    """Straight-line code of ``f``; integer-valued parameters are substituted exactly."""
    names: dict[sp.Symbol, sp.Symbol] = {system.time: sp.Symbol("t")}
    names.update({s: sp.Symbol(f"z{i}") for i, s in enumerate(system.states)})
    names.update({c: sp.Symbol(f"u{i}") for i, c in enumerate(system.controls)})
    kept = []
    for p, v in zip(system.parameters, values):
        if float(v).is_integer():
            names[p] = sp.Integer(int(v))
        else:
            names[p] = sp.Symbol(f"p{len(kept)}")
            kept.append(float(v))
    exprs = [sympy_value(e).xreplace(names) for e in system.field]
    unknown = {
        type(f).__name__
        for e in exprs
        for f in e.atoms(sp.Function)
        if type(f) not in _ALLOWED and not isinstance(f, (sp.sin, sp.cos))
    }
    if unknown:
        raise ModelError(f"system: the field uses functions {sorted(unknown)} with no kernel")
    printer = KernelPrinter()
    lines: list[str] = []
    count = 0
    while not all(_trig_free(e) for e in exprs):
        innermost = {
            f.args[0] for e in exprs for f in e.atoms(sp.sin, sp.cos) if _trig_free(f.args[0])
        }
        replace = {}
        for argument in sorted(innermost, key=sp.default_sort_key):
            c, s = sp.Symbol(f"c{count}"), sp.Symbol(f"s{count}")
            lines.append(f"w{count} = {printer.doprint(argument)}")
            lines.append(f"c{count}, s{count} = _cos_sin(w{count})")
            replace[sp.cos(argument)] = c
            replace[sp.sin(argument)] = s
            count += 1
        exprs = [e.xreplace(replace) for e in exprs]
    shared, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("e"), order="canonical")
    lines += [f"{name} = {printer.doprint(value)}" for name, value in shared]
    return KernelProgram(tuple(lines), tuple(printer.doprint(e) for e in reduced), tuple(kept))


def kernel_source(
    program: KernelProgram, n: int, n_controls: int, noisy: tuple[int, ...], vectorised: bool
) -> str:
    """``kernel(Z, xi, steps, times, controls, amp, params)``: advance ``Z`` over a block."""
    step_pad, path_pad = " " * 8, " " * (8 if vectorised else 12)
    head = [
        "def kernel(Z, xi, times, steps, controls, amp, params):",
        "    for k in range(xi.shape[0]):",
        f"{step_pad}t = times[k]",
        f"{step_pad}h = steps[k]",
    ]
    head += [f"{step_pad}u{i} = controls[k, {i}]" for i in range(n_controls)]
    head += [f"{step_pad}a{j} = amp[k, {j}]" for j in range(len(noisy))]
    head += [f"{step_pad}p{i} = params[{i}]" for i in range(len(program.parameters))]
    at = "" if vectorised else ", j"
    noise = {i: f" + a{j} * xi[k, {j}{at}]" for j, i in enumerate(noisy)}
    body = [] if vectorised else [f"{step_pad}for j in range(Z.shape[1]):"]
    body += [f"{path_pad}z{i} = Z[{i}{at}]" for i in range(n)]
    body += [f"{path_pad}{line}" for line in program.lines]
    body += [f"{path_pad}f{i} = {out}" for i, out in enumerate(program.outputs)]
    body += [f"{path_pad}n{i} = z{i} + h * f{i}{noise.get(i, '')}" for i in range(n)]
    body += [f"{path_pad}Z[{i}{at}] = n{i}" for i in range(n)]
    return "\n".join(head + body) + "\n"


# --------------------------------------------------------------------------- step kernels


def load_function(source: str, namespace: dict[str, object], name: str) -> Callable:
    """Compile ``source`` under an inspectable file name and return its function ``name``.

    The loading step of every generated function: ``inspect.getsource`` and
    tracebacks show the printed text (registered in :mod:`linecache`).
    """
    digest = hashlib.sha256(source.encode("utf-8")).hexdigest()[:16]
    filename = f"<kalman generated {name} {digest}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - printed by kalman
    return namespace[name]


def _build_cos_sin(select: Callable) -> Callable:
    namespace: dict[str, object] = {"floor": np.floor, "select": select, **CONSTANTS}
    return load_function(COS_SIN_SOURCE, namespace, "_cos_sin")


_cos_sin_numpy = _build_cos_sin(np.where)


def cos_sin(x: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos x, sin x)`` from the polynomial kernel used by every Euler--Maruyama backend.

    Within about 1.5 units in the last place of the exact values for
    ``|x| <= 1e4`` (tested against mpmath); the reduction by ``pi/2`` is exact
    for ``|x| < COS_SIN_RANGE`` (:mod:`kalman.codegen.kernels`).  It is written
    once as source text and evaluated by NumPy here and by numba in the compiled
    kernel, with the same operations in the same order, so both give identical bits.
    """
    return _cos_sin_numpy(np.asarray(x, dtype=float))


def numba_available() -> bool:
    """Whether the accelerator ``numba`` can be imported (a dependency on CPython)."""
    return importlib.util.find_spec("numba") is not None


def _kernel_namespace(scalar: bool) -> dict[str, object]:
    """The names a printed kernel may use, as :func:`kernel_module_text` imports them: the
    scalar functions of :data:`FUNCTIONS`, ``pi``, ``e``, ``np`` and ``floor``."""
    names: dict[str, object] = {n: pair[0 if scalar else 1] for n, pair in FUNCTIONS.items()}
    names.update(pi=math.pi, e=math.e, np=np, floor=np.floor)
    return names


@functools.cache
def _numba_cos_sin() -> Callable:
    import numba

    select = numba.njit(inline="always")(lambda cond, a, b: a if cond else b)
    return numba.njit(inline="always", error_model="numpy")(_build_cos_sin(select))


#: the first line of a generated kernel module (a file of another content is never loaded)
KERNEL_HEADER = (
    "# Generated by kalman.codegen.kernels (an Euler--Maruyama step kernel), do not edit."
)


def kernel_module_text(source: str) -> str:
    """A module compiling the kernel ``source`` with numba, cached on disk (``cache=True``).

    The same functions as the in-memory load of :func:`step_kernel`: the scalar
    functions of :data:`FUNCTIONS` from :mod:`math`, ``pi`` and ``e``, and
    ``_cos_sin`` compiled from :data:`COS_SIN_SOURCE` with its constants
    (printed by ``repr``, which reads back to the same float).
    """
    functions = ", ".join(sorted(FUNCTIONS))
    constants = [f"{name} = {value!r}" for name, value in CONSTANTS.items()]
    return "\n".join(
        [
            KERNEL_HEADER,
            "import numba",
            "import numpy as np",
            f"from math import {functions}, e, pi",
            "",
            "floor = np.floor",
            *constants,
            "",
            "",
            '@numba.njit(inline="always")',
            "def select(cond, a, b):",
            "    return a if cond else b",
            "",
            "",
            '@numba.njit(inline="always", error_model="numpy")',
            COS_SIN_SOURCE.strip("\n"),
            "",
            "",
            '@numba.njit(error_model="numpy", fastmath=False, cache=True)',
            source.rstrip("\n"),
            "",
        ]
    )


def kernel_folder() -> Path | None:
    """Where generated kernel modules are kept: ``kernels`` in the user's cache folder.

    With the folder turned off (``KALMAN_CACHE_DIR=""``), ``kalman-kernels`` in
    ``$NUMBA_CACHE_DIR`` when that is set, else ``None`` (kernels are then
    compiled in memory, once per process).
    """
    base = user_cache_folder()
    if base is not None:
        return base / "kernels"
    numba_folder = os.environ.get("NUMBA_CACHE_DIR")
    return Path(numba_folder) / "kalman-kernels" if numba_folder else None


def _kernel_file(text: str, folder: Path) -> Path | None:
    """The file holding ``text`` in ``folder``, written if absent; ``None`` if that fails.

    The name is the SHA-256 of the text, a file is created once (a temporary file
    linked into place, so no reader sees half of one and an existing file is never
    replaced) and it is used only if it holds exactly ``text``.
    """
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]
    path = folder / f"em_kernel_{digest}.py"
    data = text.encode("utf-8")
    try:
        if not path.exists():
            folder.mkdir(parents=True, exist_ok=True)
            handle, temporary = tempfile.mkstemp(dir=folder, prefix=".em_kernel.", suffix=".tmp")
            try:
                with os.fdopen(handle, "wb") as stream:
                    stream.write(data)
                try:
                    os.link(temporary, path)
                except FileExistsError:  # written by another process meanwhile
                    pass
            finally:
                os.unlink(temporary)
        return path if path.read_bytes() == data else None
    except OSError:
        return None


def _cached_numba_kernel(source: str) -> Callable | None:
    """The numba kernel of ``source`` from a generated module on disk, or ``None``.

    numba's file cache then keeps the compiled code across processes and runs.
    ``None`` when there is no kernel folder, it cannot be written, or numba finds
    no cache location for the module.
    """
    folder = kernel_folder()
    if folder is None:
        return None
    text = kernel_module_text(source)
    path = _kernel_file(text, folder)
    if path is None:
        return None
    name = f"kalman_generated_{path.stem}"
    module = sys.modules.get(name)
    if module is None:
        # registered under its name: numba imports it by name when it loads the cached code
        module = ModuleType(name)
        module.__file__ = str(path)
        try:
            exec(compile(text, str(path), "exec"), module.__dict__)  # noqa: S102 - printed by kalman
        except RuntimeError:  # numba: no cache location for the file
            return None
        sys.modules[name] = module
    return module.kernel


@functools.cache
def step_kernel(source: str, backend: Literal["numpy", "numba"]) -> Callable:
    """Load the step kernel printed by :func:`kalman.codegen.kernels.kernel_source`.

    ``"numpy"`` runs the vectorised text with NumPy ufuncs and :func:`cos_sin`;
    ``"numba"`` compiles the loop over paths (``error_model="numpy"``, no
    fastmath, so the roundings are those of the NumPy text).  Cached by the text
    in this process; the compiled numba kernel is also cached on disk, from a
    module written to :func:`kernel_folder` (:func:`kernel_module_text`), so
    that another process or run loads it instead of compiling it again.
    """
    if backend == "numba":
        import numba

        cached = _cached_numba_kernel(source)
        if cached is not None:
            return cached
        namespace = {**_kernel_namespace(True), "_cos_sin": _numba_cos_sin()}
        kernel = load_function(source, namespace, "kernel")
        return numba.njit(error_model="numpy", fastmath=False)(kernel)
    if backend != "numpy":
        raise ModelError(f"backend: must be 'numpy' or 'numba', got {backend!r}")
    namespace = {**_kernel_namespace(False), "_cos_sin": _cos_sin_numpy}
    return load_function(source, namespace, "kernel")
