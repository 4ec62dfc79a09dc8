"""Model files run apart: a child process, captured output, a budget enforced from outside."""

from __future__ import annotations

import os
import pickle
import sys
import threading
import time

import pytest
import sympy as sp

import kalman.systems.model_file as model_file
from kalman.errors import ModelError
from kalman.systems.model_file import load_model_file

OSCILLATOR = """\
import sympy as sp
from kalman.systems.system import ControlSystem

q, v, a = sp.symbols("q v a", real=True)
SYSTEM = ControlSystem.from_equations("oscillator", {q: v, v: -q + a}, controls=(a,))
"""


def _model(tmp_path, text: str, name: str = "m.py"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_system_crosses_back_equal_and_what_the_file_prints_is_kept_apart(tmp_path, capfd):
    """The system comes back equal to the one the file built; its prints reach no descriptor."""
    path = _model(tmp_path, "import os\nprint('hello')\nos.write(1, b'raw')\n" + OSCILLATOR)
    loaded = load_model_file(path)
    q, v, a = sp.symbols("q v a", real=True)
    assert loaded.system.field == sp.ImmutableMatrix([v, -q + a])
    assert loaded.system.states == (q, v) and loaded.label == "m" and loaded.source == "SYSTEM"
    assert loaded.output == "hello\n"
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_a_flow_file_gives_the_swimmer_in_that_flow(tmp_path):
    """FLOW is turned into the swimmer in the child; the system crosses back whole."""
    path = _model(tmp_path, "from kalman.systems.faxen import shear_flow\nFLOW = shear_flow()\n")
    from kalman.systems.models import swimmer_in_flow

    assert load_model_file(path).system.field == swimmer_in_flow("shear").field


@pytest.mark.parametrize(
    ("source", "message"),
    [
        ("import os\nos._exit(0)\n", "exited before defining SYSTEM or FLOW"),
        ("import os, signal\nos.kill(os.getpid(), signal.SIGKILL)\n", "was killed by a signal"),
        ("raise SystemExit(3)\n", "failed to run: SystemExit: 3"),
        ("raise KeyboardInterrupt\n", "failed to run: KeyboardInterrupt"),
        ("class Boom(BaseException):\n    pass\nraise Boom('no')\n", "Boom: no (line 3)"),
        ("SYSTEM = 1\n", "must be a kalman ControlSystem"),
        (OSCILLATOR.replace("-q + a", "-q + sp.I * a"), "is not real: dv/dt holds I"),
        (OSCILLATOR.replace("-q + a", "-q + sp.oo * a"), "is not real: dv/dt holds oo"),
        (OSCILLATOR.replace("-q + a", "-q + (1 + 2*sp.I) * a"), "is not real"),
    ],
)
def test_a_file_that_fails_is_one_line(tmp_path, source, message):
    """Exits, signals, BaseExceptions, wrong types and fields that are not real: one ModelError."""
    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace(")", r"\)")) as caught:
        load_model_file(_model(tmp_path, source))
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(
    "source",
    [
        "while True:\n    pass\n",
        "import signal\nsignal.signal(signal.SIGALRM, signal.SIG_IGN)\nwhile True:\n    pass\n",
        "import time\nwhile True:\n    try:\n        time.sleep(10)\n    except BaseException:\n"
        "        pass\n",
        "import subprocess, sys, time\n"
        "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)'])\n"
        "time.sleep(600)\n",
    ],
    ids=["loop", "ignores-alarm", "catches-everything", "subprocess"],
)
def test_the_budget_is_enforced_from_outside(tmp_path, source):
    """Whatever the file does, it is stopped at the budget and nothing of it stays."""
    start = time.perf_counter()
    with pytest.raises(ModelError, match="still running after 1 s"):
        load_model_file(_model(tmp_path, source), budget_seconds=1)
    assert time.perf_counter() - start < 10


def test_a_thread_that_never_ends_does_not_hold_the_run(tmp_path):
    """A non-daemon thread of the file dies with its process, once the system is sent."""
    source = "import threading, time\nthreading.Thread(target=time.sleep, args=(600,)).start()\n"
    start = time.perf_counter()
    load_model_file(_model(tmp_path, source + OSCILLATOR), budget_seconds=30)
    assert time.perf_counter() - start < 15
    assert threading.active_count() == len(threading.enumerate())  # none of ours was added


def test_a_fifo_or_folder_is_not_a_model_file(tmp_path):
    """A model path that is not a regular file is refused at once, never opened."""
    os.mkfifo(tmp_path / "fifo.py")
    (tmp_path / "folder.py").mkdir()
    for name in ("fifo.py", "folder.py"):
        with pytest.raises(ModelError, match="not a regular file"):
            load_model_file(tmp_path / name)


def test_only_sympy_classes_and_control_systems_are_unpickled():
    """The parent's unpickler refuses any other global (a function, os.system...)."""
    import io

    for payload in (pickle.dumps(os.system), pickle.dumps(sp.sympify), pickle.dumps(eval)):
        with pytest.raises(pickle.UnpicklingError):
            model_file._SystemUnpickler(io.BytesIO(payload)).load()
    assert (
        model_file._SystemUnpickler(io.BytesIO(pickle.dumps(sp.Symbol("x") + 1))).load()
        == sp.Symbol("x") + 1
    )


def test_a_process_with_threads_loads_from_the_fork_server(tmp_path):
    """With a thread running here, the child forks from the fork server, which has this module
    imported once: the system comes back equal, and a second file is served by the same server."""
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait, daemon=True)
    worker.start()
    try:
        context = model_file._context()
        assert context.get_start_method() == "forkserver"
        import multiprocessing.forkserver

        server = multiprocessing.forkserver._forkserver
        assert model_file.__name__ in server._preload_modules
        q, v, a = sp.symbols("q v a", real=True)
        first = load_model_file(_model(tmp_path, OSCILLATOR, "one.py"))
        assert first.system.field == sp.ImmutableMatrix([v, -q + a])
        pid = server._forkserver_pid
        second = load_model_file(_model(tmp_path, OSCILLATOR, "two.py"))
        assert second.label == "two" and server._forkserver_pid == pid
    finally:
        stop.set()
        worker.join()


@pytest.mark.skipif(sys.platform != "linux", reason="fork is chosen on Linux only")
def test_a_single_threaded_process_forks(monkeypatch):
    """A command (one thread) forks the child from itself, where the library is imported."""
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert model_file._context().get_start_method() == "fork"
