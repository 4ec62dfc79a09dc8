"""A user's own model, read from a Python file (``kalman derive --model FILE.py``).

The contract
------------
The file is ordinary Python, run once with :mod:`importlib`.  At module level
it defines exactly one of

* ``SYSTEM``: a :class:`kalman.systems.system.ControlSystem` (any number of states,
  controls and parameters), or
* ``FLOW``: a :class:`kalman.systems.faxen.Flow`, turned into the spheroidal swimmer
  in that flow by :func:`kalman.systems.faxen.swimmer_system` (states ``x, y,
  theta``, shape parameter ``E``).

and, optionally, ``LABEL``: the prefix of every record name (letters, digits
and ``-``; default: the file name without ``.py``, with ``_`` written ``-``).

Anything that goes wrong (no such file, an exception while it runs, neither
or both of ``SYSTEM`` and ``FLOW``, a value of the wrong type) raises
:class:`kalman.errors.ModelError` with a one-line message naming the file.

Running the file runs its Python code with the user's rights, as any plugin
does: load only files you trust.  The run is bounded by a wall-clock limit
(``budget_seconds``, default :data:`RUN_SECONDS`; Unix, main thread), so a
file that never returns ends in a :class:`ModelError` instead of a hang.
"""

from __future__ import annotations

import importlib.util
import math
import re
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from kalman.errors import KalmanError, ModelError
from kalman.systems.faxen import Flow, swimmer_system
from kalman.systems.system import ControlSystem

__all__ = ["RUN_SECONDS", "ModelFile", "load_model_file"]

#: wall-clock limit on running a model file when no budget is given
RUN_SECONDS = 60.0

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
    """

    label: str
    system: ControlSystem
    source: str


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


#: longer timers overflow the platform's time_t; this one is over three years
_LONGEST_TIMER = 1e8


class _TooLong(BaseException):  # not caught by a broad except in the file
    pass


@contextmanager
def _limit(seconds: float) -> Iterator[None]:
    """Raise :class:`_TooLong` inside the block after ``seconds`` (Unix main thread only)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def _alarm(signum, frame):  # pragma: no cover - signal handler
        raise _TooLong

    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, min(seconds, _LONGEST_TIMER))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _run(path: Path, seconds: float) -> dict[str, object]:
    """Execute the file as a fresh module within ``seconds`` and return its namespace."""
    name = f"_kalman_model_{re.sub(r'[^A-Za-z0-9_]', '_', path.stem)}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ModelError(f"model: cannot load {path.name} as a Python module")
    module = importlib.util.module_from_spec(spec)
    previous = sys.modules.get(name)
    sys.modules[name] = module  # dataclasses in the file look themselves up here
    try:
        with _limit(seconds):
            spec.loader.exec_module(module)
    except _TooLong:
        raise ModelError(
            f"model: {path.name} was still running after {seconds:g} s; "
            "a model file should only define SYSTEM or FLOW (see --budget)"
        ) from None
    except (Exception, SystemExit) as exc:  # the user's code may raise anything
        raise ModelError(f"model: {path.name} failed to run: {_first_line(exc)}") from None
    finally:
        if previous is None:
            sys.modules.pop(name, None)
        else:
            sys.modules[name] = previous
    return vars(module)


def _default_label(path: Path) -> str:
    label = re.sub(r"[^A-Za-z0-9]+", "-", path.stem).strip("-")
    return label or "model"


def load_model_file(path: str | Path, *, budget_seconds: float | None = None) -> ModelFile:
    """Run a model file and return the system it defines (contract in the module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        A ``.py`` file defining ``SYSTEM`` or ``FLOW`` (and optionally ``LABEL``).
    budget_seconds : float, optional
        Wall-clock limit on running the file (default :data:`RUN_SECONDS`).

    Raises
    ------
    ModelError
        If the file does not exist, is not a ``.py`` file, fails to run,
        defines neither or both of ``SYSTEM`` and ``FLOW``, or defines one of
        the wrong type, or runs longer than ``budget_seconds``; also if
        ``FLOW`` does not give a planar swimmer.
    """
    seconds = RUN_SECONDS if budget_seconds is None else budget_seconds
    if not (isinstance(seconds, int | float) and 0 < seconds < math.inf):
        raise ModelError(f"budget_seconds: must be a positive number, got {budget_seconds!r}")
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"model: no such file {path}")
    if path.suffix != ".py":
        raise ModelError(f"model: {path.name} must be a Python file ending in .py")
    namespace = _run(path, seconds)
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
                f"model: FLOW in {path.name} must be a kalman.systems.faxen.Flow, got {type(value).__name__}"
            )
        try:
            system = swimmer_system(value)
        except KalmanError as exc:
            raise ModelError(f"model: FLOW in {path.name}: {_first_line(exc)}") from None
    label = namespace.get("LABEL", _default_label(path))
    if not isinstance(label, str) or not _LABEL_RE.fullmatch(label):
        raise ModelError(
            f"model: LABEL in {path.name} must be letters and digits joined by '-', got {label!r}"
        )
    return ModelFile(label, system, source)
