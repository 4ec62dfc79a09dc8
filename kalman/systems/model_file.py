"""A user's own model, read from a Python file (``kalman derive --model FILE.py``).

The contract
------------
The file is ordinary Python.  At module level it defines exactly one of

* ``SYSTEM``: a :class:`kalman.systems.system.ControlSystem` (any number of states,
  controls and parameters), or
* ``FLOW``: a :class:`kalman.systems.faxen.Flow`, turned into the spheroidal swimmer
  in that flow by :func:`kalman.systems.faxen.swimmer_system` (states ``x, y,
  theta``, shape parameter ``E``).

and, optionally, ``LABEL``: the prefix of every record name (letters, digits
and ``-``; default: the file name without ``.py``, with ``_`` written ``-``).
Every number in the field must be real: a field holding the imaginary unit, a
complex number or an infinity is refused.

Anything that goes wrong (no such file, an exception while it runs, neither
or both of ``SYSTEM`` and ``FLOW``, a value of the wrong type) raises
:class:`kalman.errors.ModelError` with a one-line message naming the file.

Running apart
-------------
Running the file runs its Python code with the user's rights, as any plugin
(or a ``conftest.py``) does: load only files you trust.  But it cannot derail
the run that loads it.  The file runs in a child process of its own (forked
where that is safe, so the library is already imported there), with
its standard output and error captured (what it prints never reaches the
tool's output, so ``kalman mintime ... --json -`` stays valid JSON), in a
process group of its own.  The budget (``budget_seconds``, default
:data:`RUN_SECONDS`) is enforced from outside: when it runs out the parent
kills the whole group, so a file that loops, ignores signals, starts
threads that never end or subprocesses cannot outlive it, and one that calls
``os._exit`` or is killed only ends its own process.  The system crosses back
as data: the child pickles the validated :class:`ControlSystem` and the
parent unpickles it allowing only SymPy's classes and ``ControlSystem``, so
nothing else of the child's objects enters the parent.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import math
import multiprocessing
import os
import pickle
import re
import signal
import sys
import threading
import traceback
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from kalman.errors import KalmanError, ModelError
from kalman.systems.faxen import Flow, swimmer_system
from kalman.systems.system import ControlSystem

__all__ = ["MAX_OUTPUT_CHARACTERS", "RUN_SECONDS", "ModelFile", "load_model_file"]

#: wall-clock limit on running a model file when no budget is given
RUN_SECONDS = 60.0
#: the most characters of a model file's own printed output kept (:attr:`ModelFile.output`)
MAX_OUTPUT_CHARACTERS = 65_536

_LABEL_RE = re.compile(r"[A-Za-z0-9]+(?:-[A-Za-z0-9]+)*")


@dataclass(frozen=True)
class ModelFile:
    """A model read from a file.

    Attributes
    ----------
    label : str
        Prefix of the record names (``LABEL``, or the file stem).
    system : ControlSystem
        ``SYSTEM``, or the swimmer in ``FLOW``.
    source : str
        Which variable defined it: ``"SYSTEM"`` or ``"FLOW"``.
    output : str
        What the file printed while it ran (Python-level ``print`` and
        ``sys.stdout``/``sys.stderr``; at most :data:`MAX_OUTPUT_CHARACTERS`),
        kept out of the tool's own output.
    """

    label: str
    system: ControlSystem
    source: str
    output: str = ""


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def _default_label(path: Path) -> str:
    label = re.sub(r"[^A-Za-z0-9]+", "-", path.stem).strip("-")
    return label or "model"


# --------------------------------------------------------------------------- the child


def _define(path: Path, namespace: dict[str, object]) -> tuple[str, str, ControlSystem]:
    """``(label, source, system)`` of a file's namespace, checked (runs in the child)."""
    found = [key for key in ("SYSTEM", "FLOW") if key in namespace]
    if len(found) != 1:
        what = "neither SYSTEM nor FLOW" if not found else "both SYSTEM and FLOW"
        raise ModelError(f"model: {path.name} defines {what}; define exactly one of them")
    source = found[0]
    value = namespace[source]
    if source == "SYSTEM":
        if not isinstance(value, ControlSystem):
            raise ModelError(
                f"model: SYSTEM in {path.name} must be a kalman ControlSystem, "
                f"got {type(value).__name__}"
            )
        system = value
    else:
        if not isinstance(value, Flow):
            raise ModelError(
                f"model: FLOW in {path.name} must be a kalman.systems.faxen.Flow, "
                f"got {type(value).__name__}"
            )
        try:
            system = swimmer_system(value)
        except KalmanError as exc:
            raise ModelError(f"model: FLOW in {path.name}: {_first_line(exc)}") from None
    label = namespace.get("LABEL", _default_label(path))
    if not isinstance(label, str) or not _LABEL_RE.fullmatch(label):
        raise ModelError(
            f"model: LABEL in {path.name} must be letters and digits joined by '-', got {label!r}"[
                :300
            ]
        )
    return label, source, system


def _execute(path: Path) -> dict[str, object]:  # pragma: no cover - runs in the child
    """Run the file as a fresh module (the user's code, as documented); its namespace."""
    name = f"_kalman_model_{re.sub(r'[^A-Za-z0-9_]', '_', path.stem)}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ModelError(f"model: cannot load {path.name} as a Python module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses in the file look themselves up here
    spec.loader.exec_module(module)
    return vars(module)


def _child(path: Path, sender) -> None:  # pragma: no cover - runs in the child process
    """Run the file, send ``("ok", label, source, system, output)`` or ``("error", line)``."""
    os.setpgid(0, 0)  # a group of its own: the parent kills it whole
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    devnull = os.open(os.devnull, os.O_RDWR)
    for fd in (0, 1, 2):  # what the file writes to the descriptors goes nowhere
        os.dup2(devnull, fd)
    captured = io.StringIO()
    sys.stdin, sys.stdout, sys.stderr = io.StringIO(), captured, captured
    try:
        label, source, system = _define(path, _execute(path))
        message = ("ok", label, source, system, captured.getvalue()[-MAX_OUTPUT_CHARACTERS:])
        payload = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    except ModelError as exc:
        payload = pickle.dumps(("error", str(exc)))
    except BaseException as exc:  # the user's code may raise anything, SystemExit too
        where = ""
        frames = [f for f in traceback.extract_tb(exc.__traceback__) if f.filename == str(path)]
        if frames:
            where = f" (line {frames[-1].lineno})"
        payload = pickle.dumps(
            ("error", f"model: {path.name} failed to run: {_first_line(exc)}"[:300] + where)
        )
    try:
        sender.send_bytes(payload)
    finally:
        os._exit(0)  # now: threads the file started, atexit handlers and buffers end here


# --------------------------------------------------------------------------- the parent


#: modules whose classes a model's system may be built from (SymPy's expression types)
_ALLOWED_MODULES = re.compile(r"sympy\.(core|functions|matrices|sets|logic|polys|tensor)(\.|$)")
_ALLOWED_BUILTINS = {"frozenset", "set", "tuple", "list", "dict", "complex", "slice"}


class _SystemUnpickler(pickle.Unpickler):
    """Unpickles a model's message allowing only SymPy classes and :class:`ControlSystem`."""

    def find_class(self, module: str, name: str) -> object:
        if (module, name) == ("kalman.systems.system", "ControlSystem"):
            return ControlSystem
        if module == "builtins" and name in _ALLOWED_BUILTINS:
            return super().find_class(module, name)
        if _ALLOWED_MODULES.match(module):
            found = super().find_class(module, name)
            if isinstance(found, type):  # classes only: no function is called while loading
                return found
        raise pickle.UnpicklingError(f"{module}.{name}")


def _not_real(system: ControlSystem) -> str | None:
    """Where the field is not real (the imaginary unit, a complex number, an infinity), or ``None``."""
    for state, rate in zip(system.states, system.field):
        bad = [a for a in sp.preorder_traversal(rate) if a is sp.I or a in (sp.zoo, sp.nan)]
        bad += [a for a in rate.atoms(sp.Number) if a.is_real is False or a.is_finite is False]
        if bad or rate.has(sp.oo, -sp.oo):
            return f"d{state.name}/dt holds {sp.sstr(bad[0]) if bad else 'oo'}"
    return None


def _context():
    """How the child starts, with the library already imported where that is safe.

    * Fork on Linux when this process is single-threaded (no lock held elsewhere), as a
      command is.
    * Where this process has threads (a notebook's kernel, a test runner, a Dask worker),
      fork from the fork server: one single-threaded process, started once, that has
      imported this module (added to the server's preloaded modules before it starts).
    * Otherwise a fresh interpreter, which imports the library for every file.
    """
    methods = multiprocessing.get_all_start_methods()
    if sys.platform == "linux" and "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    if "forkserver" not in methods:
        return multiprocessing.get_context("spawn")
    from multiprocessing import forkserver  # POSIX only

    context = multiprocessing.get_context("forkserver")
    server = forkserver._forkserver  # the one server of this process
    preload = list(getattr(server, "_preload_modules", ()))
    if __name__ not in preload:  # no effect once the server runs, which is then as it was
        context.set_forkserver_preload([*preload, __name__])
    return context


def _kill(process) -> None:
    """End the child and everything it started (its process group), then reap it."""
    if process.pid is not None:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(process.pid, signal.SIGKILL)
        with contextlib.suppress(ProcessLookupError):
            process.kill()
    process.join(5)


def _run_apart(path: Path, seconds: float) -> tuple:
    """The message of a child that ran ``path`` within ``seconds``."""
    context = _context()
    receiver, sender = context.Pipe(duplex=False)
    process = context.Process(target=_child, args=(path, sender), daemon=True)
    try:
        process.start()
        sender.close()
        if not receiver.poll(seconds):
            raise ModelError(
                f"model: {path.name} was still running after {seconds:g} s; "
                "a model file should only define SYSTEM or FLOW (see --budget)"
            )
        try:
            payload = receiver.recv_bytes()
        except (EOFError, OSError):
            process.join(1)
            code = process.exitcode
            how = "was killed by a signal" if code is not None and code < 0 else "exited"
            raise ModelError(
                f"model: {path.name} {how} before defining SYSTEM or FLOW"
                + (f" (status {code})" if code is not None else "")
            ) from None
    finally:
        receiver.close()
        _kill(process)
    try:
        return _SystemUnpickler(io.BytesIO(payload)).load()
    except (pickle.UnpicklingError, AttributeError, ImportError, EOFError, TypeError) as exc:
        raise ModelError(
            f"model: {path.name}: its system holds objects that are not SymPy's ({exc}); "
            "build it from SymPy expressions and kalman's ControlSystem or Flow"
        ) from None


def load_model_file(path: str | Path, *, budget_seconds: float | None = None) -> ModelFile:
    """Run a model file apart and return the system it defines (contract in the module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.py`` file defining ``SYSTEM`` or ``FLOW`` (and optionally ``LABEL``).
    budget_seconds : float, optional
        Wall-clock limit on running the file (default :data:`RUN_SECONDS`),
        enforced from outside the child process that runs it.

    Raises
    ------
    ModelError
        If the file does not exist or is not a regular ``.py`` file, fails to
        run (any exception, ``SystemExit`` or ``os._exit`` included), defines
        neither or both of ``SYSTEM`` and ``FLOW``, or one of the wrong type,
        has a field that is not real, or runs longer than ``budget_seconds``;
        also if ``FLOW`` does not give a planar swimmer.
    """
    seconds = RUN_SECONDS if budget_seconds is None else budget_seconds
    if not (isinstance(seconds, int | float) and 0 < seconds < math.inf):
        raise ModelError(f"budget_seconds: must be a positive number, got {budget_seconds!r}")
    path = Path(path)
    if not path.is_file():
        what = "not a regular file" if path.exists() else "no such file"
        raise ModelError(f"model: {what} {path}")
    if path.suffix != ".py":
        raise ModelError(f"model: {path.name} must be a Python file ending in .py")
    message = _run_apart(path.resolve(), seconds)
    if message[0] == "error":
        raise ModelError(str(message[1]))
    _, label, source, system, output = message
    if not isinstance(system, ControlSystem):
        raise ModelError(f"model: {path.name}: the child process sent no ControlSystem")
    where = _not_real(system)
    if where is not None:
        raise ModelError(f"model: the field of {source} in {path.name} is not real: {where}")
    return ModelFile(label, system, source, output)
