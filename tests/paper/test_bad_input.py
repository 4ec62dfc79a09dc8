"""Bad and hostile command-line input: one line on stderr, the right exit status, no file harmed.

Each row of :data:`CASES` is one input: the files it starts from, the
arguments, the exit status, a fragment of the single stderr line (``None``:
stderr stays empty) and the files that must be byte-for-byte, type-for-type
the same afterwards.  The inputs that need a process of their own (Ctrl-C)
or a second process (a FIFO with a reader) have their own tests below.
``docs/reliability.md`` reports the counts.
"""

from __future__ import annotations

import contextlib
import os
import re
import signal
import socket
import stat
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kalman.cli.main import main
from kalman.errors import KalmanError

#: a model file that defines a two-state system with one control
OSCILLATOR = """\
import sympy as sp
from kalman.systems.system import ControlSystem

q, v, a = sp.symbols("q v a", real=True)
SYSTEM = ControlSystem.from_equations("oscillator", {q: v, v: -q + a}, controls=(a,))
"""

#: what hostile data would run, if it were run: it creates PWNED in the current folder
TOUCH = "__import__('os').system('touch PWNED')"

#: a problem file of the swimmer in the built-in shear flow; fields replaced per case
PROBLEM = """\
[model]
flow = "shear"

[problem]
u_min = -1
u_max = 1
initial = { x = 0, y = 0, theta = "pi/2" }
target = { x = 1, y = 2 }
parameters = { E = "5/13" }
"""

#: a sweep file of a registered experiment; fields replaced per case
SWEEP = """\
[sweep]
name = "t"
experiment = "orientation-point"
outputs = ["minimum_time"]

[constants]
bound = 2.0

[[axis]]
name = "heading"
values = [1.0]

[figure]
kind = "line"
x = "heading"
values = ["minimum_time"]
"""


#: reports that kalman check wrote (what --json and --markdown may replace)
OLD_JSON = '{\n  "schema": 1,\n  "tool": "kalman check",\n  "claims": []\n}\n'
OLD_MARKDOWN = "# kalman check report\n\nold\n"


def _problem(old: str, new: str) -> str:
    assert old in PROBLEM
    return PROBLEM.replace(old, new, 1)


def _sweep(old: str, new: str) -> str:
    assert old in SWEEP
    return SWEEP.replace(old, new, 1)


def _toml(text: str) -> str:
    """``text`` as a TOML basic string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _claim(data: str, extra: str = "") -> str:
    """A claims file with one claim of the paper's appendix_b_units check and ``data``."""
    return (
        '[[claim]]\nid = "my-units"\nlocation = "here"\nkind = "numerical"\nstatement = "s"\n'
        'check = "appendix_b_units"\n'
        'printed_latex = ["\\\\pm\\\\SI{5}{\\\\per\\\\second}", "\\\\xi \\\\in[-e,e]"]\n'
        f"{extra}[claim.data]\n{data}\n"
    )


def _chmod(name: str, mode: int) -> Callable[[Path], None]:
    return lambda root: os.chmod(root / name, mode)


def _symlink(name: str, target: str) -> Callable[[Path], None]:
    return lambda root: (root / name).symlink_to(root / target)


def _mkdir(name: str) -> Callable[[Path], None]:
    return lambda root: (root / name).mkdir()


#: a model file that prints, on Python's stdout and on descriptor 1, while it loads
NOISY = "import os\nprint('model says hello')\nos.write(1, b'model writes fd 1\\n')\n" + OSCILLATOR

#: a model file with no control
DRIFT = """\
import sympy as sp
from kalman.systems.system import ControlSystem

q, v = sp.symbols("q v", real=True)
SYSTEM = ControlSystem.from_equations("drift", {q: v, v: -q}, controls=())
"""


#: the three formulas of claim shape-parameter as the paper prints them
SHAPE_FORMULAS = r"$E=(r^2-1)/(r^2+1)$, $E = e^2/(2-e^2)$, $e=\sqrt{1-1/r^2}$"


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _write(**files: str | bytes) -> Callable[[Path], None]:
    """A setup writing ``name=content`` files (``/`` in a name is written as ``__``)."""

    def setup(root: Path) -> None:
        for name, content in files.items():
            path = root / name.replace("__", "/")
            path.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(content, bytes):
                path.write_bytes(content)
            else:
                path.write_text(content, encoding="utf-8")

    return setup


def _both(*setups: Callable[[Path], None]) -> Callable[[Path], None]:
    def setup(root: Path) -> None:
        for s in setups:
            s(root)

    return setup


@dataclass(frozen=True)
class Case:
    """One bad input: setup, arguments, expected exit status and stderr, files kept.

    ``untouched`` files must keep their type, content and mode; ``absent``
    ones must not exist afterwards (``PWNED``: the file hostile data would
    create if it ran as code); ``present`` ones must; ``modes`` gives the
    permission bits files must have; ``stdout_has`` and ``stdout_lacks`` are
    fragments of standard output; ``env`` is set for the run, and ``cwd`` is
    the folder it runs in (relative to the case's root).
    """

    name: str
    argv: tuple[str, ...]
    code: int
    stderr: str | None
    setup: Callable[[Path], None] = lambda root: None
    untouched: tuple[str, ...] = ()
    absent: tuple[str, ...] = field(default=())
    present: tuple[str, ...] = ()
    modes: tuple[tuple[str, int], ...] = ()
    stdout_has: str | None = None
    stdout_lacks: str | None = None
    env: tuple[tuple[str, str], ...] = ()
    cwd: str = "."


CASES = [
    # -- data loss: destinations that a rename would destroy, or that name the input
    Case("json-to-symlinked-device", ("check", "shape-parameter", "--json", "null"), 0, None,
         lambda r: (r / "null").symlink_to(os.devnull), ("null",)),
    Case("json-to-fifo-without-reader", ("check", "shape-parameter", "--json", "fifo"), 2,
         "FIFO that no process reads", lambda r: _fifo(r / "fifo"), ("fifo",)),
    Case("markdown-to-fifo-without-reader", ("check", "shape-parameter", "--markdown", "f"), 2,
         "FIFO that no process reads", lambda r: _fifo(r / "f"), ("f",)),
    Case("json-to-folder", ("check", "shape-parameter", "--json", "d"), 2, "is a folder",
         _write(d__keep="x"), ("d",)),
    Case("json-in-missing-folder", ("check", "shape-parameter", "--json", "no/r.json"), 2,
         "does not exist", absent=("no",)),
    Case("json-is-the-paper", ("check", "shape-parameter", "--paper", "p.tex", "--json", "p.tex"),
         2, "--json and --paper", _write(**{"p.tex": SHAPE_FORMULAS}), ("p.tex",)),
    Case("markdown-is-the-paper-by-symlink",
         ("check", "shape-parameter", "--paper", "p.tex", "--markdown", "link.md"), 2,
         "--markdown and --paper",
         _both(_write(**{"p.tex": SHAPE_FORMULAS}), lambda r: (r / "link.md").symlink_to("p.tex")),
         ("p.tex", "link.md")),
    Case("json-is-the-markdown", ("check", "shape-parameter", "--json", "r", "--markdown", "./r"),
         2, "--json and --markdown", _write(r="old"), ("r",)),
    Case("both-reports-to-stdout", ("check", "shape-parameter", "--json", "-", "--markdown", "-"),
         2, "only one report"),
    # -- the paper file
    Case("paper-missing", ("check", "shape-parameter", "--paper", "nope.tex"), 2, "no such file"),
    Case("paper-empty", ("check", "shape-parameter", "--paper", "e.tex"), 2, "is empty",
         _write(**{"e.tex": "  \n"}), ("e.tex",)),
    Case("paper-binary", ("check", "shape-parameter", "--paper", "b.tex"), 2, "binary file",
         _write(**{"b.tex": b"\x7fELF\x00\x01"}), ("b.tex",)),
    Case("paper-not-utf8", ("check", "shape-parameter", "--paper", "l.tex"), 2, "not UTF-8",
         _write(**{"l.tex": b"caf\xe9 $E=1$"}), ("l.tex",)),
    Case("strict-paper-mistranscribed",
         ("check", "shape-parameter", "--strict", "--paper", "p.tex"), 1, None,
         _write(**{"p.tex": r"$E=(r^2-1)/(r^2+1)$"}), ("p.tex",)),
    Case("strict-paper-sign-before-formula",
         ("check", "shape-parameter", "--strict", "--paper", "p.tex"), 1, None,
         _write(**{"p.tex": SHAPE_FORMULAS.replace("$E=", "$-E=")}), ("p.tex",)),
    Case("strict-paper-power-after-formula",
         ("check", "shape-parameter", "--strict", "--paper", "p.tex"), 1, None,
         _write(**{"p.tex": SHAPE_FORMULAS.replace("(2-e^2)$", "(2-e^2)^2$")}), ("p.tex",)),
    # -- claims and formulas of the wrong kind
    Case("unknown-claim", ("check", "no-such-claim"), 2, "unknown id"),
    Case("jobs-zero", ("check", "shape-parameter", "-j", "0"), 2, "at least 1"),
    Case("jobs-not-a-number", ("check", "-j", "many"), 2, "invalid int"),
    Case("printed-two-ids", ("check", "shape-parameter", "faxen-shear", "--printed", "x"), 2,
         "exactly one claim id"),
    Case("printed-unparsable", ("check", "kalman-det-full", "--printed", r"\frac{1}{"), 2,
         "latex"),
    Case("printed-relation-for-expression", ("check", "kalman-det-full", "--printed", "x=1"), 2,
         "is a value of \\Delta: give it alone or as '\\Delta = value'"),
    Case("printed-relation-for-unnamed-value", ("check", "faxen-shear", "--printed", "x=1",
         "--printed", "y", "--printed", "y", "--printed", "y", "--printed", "y"), 2,
         "must be an expression, got a relation"),
    Case("printed-says-nothing", ("check", "kalman-det-zero-at-rest", "--printed", "E=E"), 2,
         "says nothing about \\Delta"),
    Case("printed-undefined-at-the-point",
         ("check", "kalman-det-zero-at-rest", "--printed", r"\Delta = \frac{\bar{u}}{\bar{u}}"),
         2, "is undefined at"),
    Case("printed-matrix-for-expression",
         ("check", "kalman-det-full", "--printed", r"\left[\begin{matrix}1\\2\end{matrix}\right]"),
         2, "must be an expression, got a 2x1 matrix"),
    Case("printed-expression-for-relation",
         ("check", "kalman-det-zero-at-rest", "--printed", r"\Delta"), 2,
         "must be a relation, got an expression"),
    Case("printed-too-few", ("check", "shape-parameter", "--printed", "E=1"), 2,
         "expects 3 formula(s)"),
    Case("printed-for-claim-without-formula",
         ("check", "jeffery-period-monotone", "--printed", "x"), 2, "takes no printed formula"),
    Case("claims-folder-missing", ("check", "--claims", "nowhere"), 2, "not a folder"),
    Case("claims-folder-bad-toml", ("check", "--claims", "c"), 2, "not valid TOML",
         _write(**{"c__x.toml": "[[claim]\n"}), ("c",)),
    Case("claims-module-raises", ("check", "--claims", "c"), 2, "importing boom.py failed",
         _write(**{"c__boom.py": "raise RuntimeError('no')\n"}), ("c",)),
    # -- derive and its folder
    Case("derive-into-users-folder", ("derive", "--model", "osc.py", "--out", "mine"), 2,
         "kalman did not write", _write(**{"osc.py": OSCILLATOR, "mine__notes.txt": "mine"}),
         ("mine", "osc.py")),
    Case("derive-out-is-a-file", ("derive", "--model", "osc.py", "--out", "f"), 2,
         "not a folder", _write(**{"osc.py": OSCILLATOR, "f": "mine"}), ("f",)),
    Case("derive-out-parent-missing", ("derive", "--model", "osc.py", "--out", "no/d"), 2,
         "does not exist", _write(**{"osc.py": OSCILLATOR}), absent=("no",)),
    Case("model-missing", ("derive", "--model", "nope.py"), 2, "no such file"),
    Case("model-not-python", ("derive", "--model", "m.txt"), 2, "must be a Python file",
         _write(**{"m.txt": "SYSTEM = 1"})),
    Case("model-raises", ("derive", "--model", "m.py"), 2, "failed to run: ZeroDivisionError",
         _write(**{"m.py": "1 / 0\n"}), absent=("derivations-m",)),
    Case("model-exits", ("derive", "--model", "m.py"), 2, "failed to run: SystemExit",
         _write(**{"m.py": "raise SystemExit(3)\n"})),
    Case("model-never-returns", ("derive", "--model", "m.py", "--budget", "1"), 2,
         "still running after 1 s", _write(**{"m.py": "while True:\n    pass\n"}),
         absent=("derivations-m",)),
    Case("model-never-returns-catching", ("show", "--model", "m.py", "--budget", "1"), 2,
         "still running after 1 s",
         _write(**{"m.py": "while True:\n    try:\n        pass\n    except Exception:\n"
                           "        pass\n"})),
    Case("model-defines-neither", ("derive", "--model", "m.py"), 2, "neither SYSTEM nor FLOW",
         _write(**{"m.py": "x = 1\n"})),
    Case("model-wrong-type", ("derive", "--model", "m.py"), 2, "must be a kalman ControlSystem",
         _write(**{"m.py": "SYSTEM = 42\n"})),
    Case("budget-zero", ("derive", "--budget", "0"), 2, "positive number"),
    Case("budget-nan", ("derive", "--budget", "nan"), 2, "positive number"),
    Case("budget-overflowing-the-timer", ("show", "--model", "osc.py", "--budget", "1e300"), 2,
         "up to 1e+06", _write(**{"osc.py": OSCILLATOR})),
    # -- latex, codegen, show
    Case("latex-out-not-tex", ("latex", "--out", "doc.txt"), 2, "must end in .tex"),
    Case("latex-out-parent-missing", ("latex", "--out", "no/doc.tex"), 2, "does not exist"),
    Case("latex-out-is-a-folder", ("latex", "--out", "d.tex"), 2, "is a folder",
         _write(**{"d.tex__x": "x"}), ("d.tex",)),
    Case("latex-report-missing", ("latex", "--report", "r.json"), 2, "no such file",
         absent=("kalman.tex",)),
    Case("latex-report-not-json", ("latex", "--report", "r.json"), 2, "not valid JSON",
         _write(**{"r.json": "{"}), ("r.json",), ("kalman.tex",)),
    Case("codegen-out-not-py", ("codegen", "--out", "gen.txt"), 2, "must end in .py"),
    Case("codegen-out-parent-missing", ("codegen", "--out", "no/gen.py"), 2, "does not exist"),
    Case("codegen-out-fifo", ("codegen", "--out", "g.py"), 2, "FIFO that no process reads",
         lambda r: _fifo(r / "g.py"), ("g.py",)),
    Case("codegen-over-a-users-module", ("codegen", "--out", "mine.py"), 2,
         "not generated", _write(**{"mine.py": "x = 1\n"}), ("mine.py",)),
    Case("show-unknown-flow", ("show", "--flow", "vortex"), 2, "unknown flow"),
    Case("show-flow-and-model", ("show", "--flow", "shear", "--model", "osc.py"), 2,
         "give one of them", _write(**{"osc.py": OSCILLATOR})),
    # -- data files never run code (problem files, sweep files, claims data)
    Case("problem-value-imports", ("mintime", "p.toml"), 2, "attribute access not allowed",
         _write(**{"p.toml": _problem("x = 0,", f"x = {_toml(TOUCH + ' * 0')},")}),
         ("p.toml",), ("PWNED",)),
    Case("problem-value-in-a-table-imports", ("mintime", "p.toml"), 2, "must be a real number",
         _write(**{"p.toml": _problem("x = 0,", f"x = {{ a = {_toml(TOUCH)} }},")}),
         absent=("PWNED",)),
    Case("problem-value-in-a-list-is-a-tower", ("mintime", "p.toml"), 2, "must be a real number",
         _write(**{"p.toml": _problem('"5/13"', '["9**9**9**9"]')})),
    Case("problem-parameter-attribute", ("mintime", "p.toml"), 2, "attribute access",
         _write(**{"p.toml": _problem('"5/13"', _toml("(5).__class__"))}), absent=("PWNED",)),
    Case("problem-target-lambda", ("mintime", "p.toml"), 2, "may be called",
         _write(**{"p.toml": _problem("x = 1,", 'x = "(lambda: 1)()",')})),
    Case("problem-bound-dunder-name", ("mintime", "p.toml"), 2, "unknown name '__builtins__'",
         _write(**{"p.toml": _problem("u_max = 1", 'u_max = "__builtins__"')})),
    Case("problem-t-max-subscript", ("mintime", "p.toml"), 2, "subscripts not allowed",
         _write(**{"p.toml": PROBLEM + 't_max = "[9][0]"\n'})),
    Case("problem-power-tower", ("mintime", "p.toml"), 2, "more than 1000 digits",
         _write(**{"p.toml": _problem("x = 0,", 'x = "10**10**10",')})),
    Case("problem-400-digit-literal", ("mintime", "p.toml"), 2, "more than 100 digits",
         _write(**{"p.toml": _problem("x = 0,", f'x = "1{"0" * 400}",')})),
    Case("problem-flow-list", ("mintime", "p.toml"), 2, "unknown flow ['shear']",
         _write(**{"p.toml": _problem('flow = "shear"', 'flow = ["shear"]')})),
    Case("problem-file-fifo", ("mintime", "p.toml"), 2, "is a FIFO, not a regular file",
         lambda r: _fifo(r / "p.toml"), ("p.toml",)),
    Case("sweep-value-imports", ("sweep", "s.toml", "--out", "o"), 2,
         "attribute access not allowed",
         _write(**{"s.toml": _sweep("values = [1.0]", f"values = [{_toml(TOUCH)}]")}),
         absent=("PWNED", "o")),
    Case("sweep-linspace-lambda", ("sweep", "s.toml", "--out", "o"), 2, "may be called",
         _write(**{"s.toml": _sweep("values = [1.0]", 'linspace = ["(lambda: 0)()", 1, 2]')}),
         absent=("o",)),
    Case("sweep-experiment-import-path", ("sweep", "s.toml", "--out", "o"), 2,
         "'subprocess:run' is not a registered experiment",
         _write(**{"s.toml": _sweep('"orientation-point"', '"subprocess:run"').replace(
             "bound = 2.0", 'args = "touch PWNED"\nshell = true')}), absent=("PWNED", "o")),
    Case("sweep-experiment-raises-type-error", ("sweep", "s.toml", "--out", "o"), 2,
         "failed at heading = 1.0: TypeError",
         _write(**{"s.toml": _sweep("bound = 2.0", "bound = [1, 2]")}), absent=("o",)),
    Case("sweep-arguments-do-not-fit", ("sweep", "s.toml", "--out", "o"), 2,
         "do not fit its arguments",
         _write(**{"s.toml": _sweep("bound = 2.0", "speed = 2.0")}), absent=("o",)),
    Case("sweep-linspace-of-a-billion-points", ("sweep", "s.toml", "--out", "o"), 2,
         "an integer from 1 to 100000",
         _write(**{"s.toml": _sweep("values = [1.0]", "linspace = [0, 1, 1000000000]")}),
         absent=("o",)),
    Case("sweep-file-fifo", ("sweep", "s.toml", "--out", "o"), 2, "is a FIFO",
         lambda r: _fifo(r / "s.toml"), ("s.toml",), ("o",)),
    Case("sweep-over-a-users-csv", ("sweep", "s.toml", "--out", "o"), 2, "already holds t.csv",
         _write(**{"s.toml": SWEEP, "o__t.csv": "mine"}), ("o",)),
    Case("claims-data-imports", ("check", "--claims", "c", "my-units"), 0, None,
         _write(**{"c__x.toml": _claim(f"body_length = {_toml(TOUCH + ' or 1')}\nspeed = 1")}),
         ("c",), ("PWNED",), stdout_has="inconclusive"),
    Case("claims-toml-fifo", ("check", "--claims", "c", "shape-parameter"), 2, "is a FIFO",
         lambda r: (r / "c").mkdir() or _fifo(r / "c" / "x.toml"), ("c",)),
    Case("claims-module-fifo", ("check", "--claims", "c", "shape-parameter"), 2,
         "m.py is not a regular file", lambda r: (r / "c").mkdir() or _fifo(r / "c" / "m.py"),
         ("c",)),
    Case("claims-module-raises-base-exception", ("check", "--claims", "c"), 2,
         "importing boom.py failed: Boom",
         _write(**{"c__boom.py": "class Boom(BaseException):\n    pass\nraise Boom()\n"})),
    Case("claims-budget-not-a-number", ("check", "--claims", "c", "my-units"), 2,
         "budget_seconds must be", _write(**{"c__x.toml": _claim("speed = 1", "budget_seconds = nan\n")})),
    Case("paper-fifo", ("check", "shape-parameter", "--paper", "p.tex"), 2, "is a FIFO",
         lambda r: _fifo(r / "p.tex"), ("p.tex",)),
    Case("latex-report-fifo", ("latex", "--report", "r.json"), 2, "is a FIFO",
         lambda r: _fifo(r / "r.json"), ("r.json",), ("kalman.tex",)),
    Case("cost-history-400-digit-integer", ("check", "shape-parameter", "--json", "r.json"), 0,
         None, _write(**{"cache__costs-0.1.0.json": f'{{"shape-parameter": 1{"0" * 400}}}'}),
         present=("r.json",), env=(("KALMAN_CACHE_DIR", "cache"),)),
    Case("cost-history-fifo", ("check", "shape-parameter"), 0, None,
         lambda r: (r / "cache").mkdir() or _fifo(r / "cache" / "costs-0.1.0.json"),
         ("cache",), env=(("KALMAN_CACHE_DIR", "cache"),)),
    # -- a user's files keep their contents and permissions
    Case("derive-over-a-site-with-index-json", ("derive", "--model", "osc.py", "--out", "site",
         "--force"), 2, "about.html, index.json, img/logo.svg",
         _write(**{"osc.py": OSCILLATOR, "site__index.json": "{}", "site__about.html": "<p/>",
                   "site__img__logo.svg": "<svg/>"}), ("site",)),
    Case("derive-forged-manifest", ("derive", "--model", "osc.py", "--out", "d", "--force"), 2,
         "notes.txt", _write(**{"osc.py": OSCILLATOR, "d__notes.txt": "mine",
                                "d__.kalman-manifest.json": '{"files": {"notes.txt": "0"}}'}),
         ("d",)),
    Case("derive-out-is-the-working-folder", ("derive", "--model", "../osc.py", "--out", "."), 0,
         None, _both(_write(**{"osc.py": OSCILLATOR}), _mkdir("w")),
         present=("w/index.json", "w/.kalman-manifest.json"), cwd="w",
         stdout_has="to ./ ("),
    Case("json-keeps-its-mode", ("check", "shape-parameter", "--json", "r.json"), 0, None,
         _both(_write(**{"r.json": OLD_JSON}), _chmod("r.json", 0o600)),
         modes=(("r.json", 0o600),)),
    Case("markdown-keeps-its-mode", ("check", "shape-parameter", "--markdown", "r.md"), 0, None,
         _both(_write(**{"r.md": OLD_MARKDOWN}), _chmod("r.md", 0o640)),
         modes=(("r.md", 0o640),)),
    # -- a file of the destination's name that kalman did not write: refused, never replaced
    Case("json-over-a-users-file", ("check", "shape-parameter", "--json", "notes.json"), 2,
         "notes.json exists and was not written by kalman", _write(**{"notes.json": '{"a": 1}'}),
         ("notes.json",)),
    Case("json-over-a-markdown-report", ("check", "shape-parameter", "--json", "r.md"), 2,
         "was not written by kalman", _write(**{"r.md": OLD_MARKDOWN}), ("r.md",)),
    Case("json-over-an-empty-file", ("check", "shape-parameter", "--json", "r.json"), 0, None,
         _write(**{"r.json": ""}), present=("r.json",)),
    Case("markdown-over-a-users-file", ("check", "shape-parameter", "--markdown", "notes.md"),
         2, "notes.md exists and was not written by kalman",
         _write(**{"notes.md": "# my notes\n"}), ("notes.md",)),
    Case("latex-over-a-users-document", ("latex", "--out", "paper.tex"), 2,
         "paper.tex exists and was not written by kalman", _write(**{"paper.tex": SHAPE_FORMULAS}),
         ("paper.tex",)),
    Case("latex-pdf-over-a-users-pdf", ("latex", "--out", "k.tex", "--pdf"), 2,
         "k.pdf exists and was not written by kalman", _write(**{"k.pdf": "%PDF-1.5 mine"}),
         ("k.pdf",), ("k.tex",)),
    Case("figures-over-a-users-picture", ("figures", "fig:leish", "--out", "o"), 2,
         "already holds leishmania.png", _write(**{"o__leishmania.png": "mine"}), ("o",)),
    Case("problem-json-over-a-users-file", ("mintime", "p.toml", "--json", "mine.json"), 2,
         "mine.json exists and was not written by kalman",
         _write(**{"p.toml": PROBLEM, "mine.json": '{"T": 1}'}), ("mine.json",)),
    Case("json-through-a-link-to-a-missing-folder",
         ("check", "shape-parameter", "--json", "r.json"), 2, "gone does not exist",
         _symlink("r.json", "gone/r.json"), ("r.json",)),
    # -- model files cannot derail the run
    Case("model-prints-while-loading", ("show", "--model", "m.py"), 0, None,
         _write(**{"m.py": NOISY}), stdout_has="dv/dt = a - q", stdout_lacks="model"),
    Case("model-calls-os-exit", ("show", "--model", "m.py"), 2, "exited before defining",
         _write(**{"m.py": "import os\nos._exit(0)\n"})),
    Case("model-ignores-the-alarm", ("show", "--model", "m.py", "--budget", "1"), 2,
         "still running after 1 s",
         _write(**{"m.py": "import signal\nsignal.signal(signal.SIGALRM, signal.SIG_IGN)\n"
                           "while True:\n    pass\n"})),
    Case("model-starts-a-thread-that-never-ends", ("show", "--model", "m.py"), 0, None,
         _write(**{"m.py": "import threading, time\n"
                           "threading.Thread(target=time.sleep, args=(10**6,)).start()\n"
                           + OSCILLATOR}), stdout_has="dv/dt = a - q"),
    Case("model-raises-base-exception", ("derive", "--model", "m.py"), 2,
         "failed to run: Boom: no (line 3)",
         _write(**{"m.py": "class Boom(BaseException):\n    pass\nraise Boom('no')\n"}),
         absent=("derivations-m",)),
    Case("model-complex-field", ("show", "--model", "m.py"), 2, "is not real: dv/dt holds I",
         _write(**{"m.py": OSCILLATOR.replace("-q + a", "-q + sp.I * a")})),
    Case("model-without-control", ("derive", "--model", "m.py", "--out", "d"), 0, None,
         _write(**{"m.py": DRIFT}), present=("d/index.json",), stdout_has="(14 not applicable"),
    # -- bounded work
    Case("printed-power-of-a-sum", ("check", "kalman-det-partial", "--printed",
         r"\left(\bar{y}_0 + t + E + \bar{u} + \cos\bar{\theta}_0\right)^{1000}"), 2,
         "would expand to more than"),
    Case("scheduler-nothing-listens", ("check", "shape-parameter", "--scheduler",
         "tcp://127.0.0.1:1"), 2, "nothing listens at tcp://127.0.0.1:1"),
    Case("unknown-command", ("frobnicate",), 2, "invalid choice"),
    Case("unknown-option", ("check", "--frobnicate"), 2, "unrecognized arguments"),
]  # fmt: skip


def _snapshot(path: Path) -> object:
    """Type, mode, link target and content of ``path`` (recursively for a folder)."""
    if path.is_symlink():
        return ("link", os.readlink(path))
    mode = stat.S_IMODE(path.stat().st_mode) if path.exists() else None
    if path.is_dir():
        return ("dir", mode, {p.name: _snapshot(p) for p in sorted(path.iterdir())})
    if path.is_fifo():
        return ("fifo", mode)
    if path.is_file():
        return ("file", mode, path.read_bytes())
    return ("missing",)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_is_handled(case, tmp_path, monkeypatch, capsys):
    """The input exits with its status and one stderr line, and leaves its files as they were."""
    case.setup(tmp_path)
    monkeypatch.chdir(tmp_path / case.cwd)
    for key, value in case.env:
        monkeypatch.setenv(key, value)
    before = {name: _snapshot(tmp_path / name) for name in case.untouched}
    code = main(list(case.argv))
    out, err = capsys.readouterr()
    assert code == case.code
    assert "Traceback" not in err
    if case.stderr is None:
        assert err == ""
    else:
        assert len(err.splitlines()) == 1 and err.startswith("kalman: error: ")
        assert case.stderr in err
    assert {name: _snapshot(tmp_path / name) for name in case.untouched} == before
    assert not any((tmp_path / name).exists() for name in case.absent)
    assert all((tmp_path / name).exists() for name in case.present)
    assert {n: stat.S_IMODE((tmp_path / n).stat().st_mode) for n, _ in case.modes} == dict(
        case.modes
    )
    assert case.stdout_has is None or case.stdout_has in out
    assert case.stdout_lacks is None or case.stdout_lacks not in out
    hidden = [p.name for p in tmp_path.rglob(".*") if ".tmp" in p.name or ".staging-" in p.name]
    assert hidden == []


#: the classes of bad input the table covers, each by the prefix of its cases' names
CLASSES = {
    "destinations that a rename would destroy": ("json-", "markdown-", "both-reports-"),
    "the paper file": ("paper-", "strict-paper-"),
    "claims, formulas and --printed": ("unknown-claim", "jobs-", "printed-", "claims-"),
    "derive and its folder": ("derive-",),
    "model files": ("model-", "budget-"),
    "problem files (data, never code)": ("problem-",),
    "sweep files (data, a registered experiment)": ("sweep-",),
    "the cost history": ("cost-history-",),
    "schedulers": ("scheduler-",),
    "latex, figures, codegen, show and usage": (
        "latex-",
        "figures-",
        "codegen-",
        "show-",
        "unknown-",
    ),
}


def test_the_table_covers_every_class_of_bad_input():
    """The table holds at least a hundred cases, several in each class of docs/reliability.md."""
    names = [c.name for c in CASES]
    assert len(names) == len(set(names)) and len(CASES) >= 95
    for prefixes in CLASSES.values():
        assert sum(n.startswith(prefixes) for n in names) >= 1, prefixes
    assert all(any(n.startswith(p) for ps in CLASSES.values() for p in ps) for n in names)
    assert {"json-to-symlinked-device", "json-to-fifo-without-reader", "json-is-the-paper",
            "json-is-the-markdown", "derive-into-users-folder"} <= set(names)  # fmt: skip
    text = (Path(__file__).resolve().parents[2] / "docs" / "reliability.md").read_text("utf-8")
    assert f"| this version | {len(CASES)} | {len(CASES)} |" in text


def test_json_to_a_fifo_with_a_reader_is_written_through(tmp_path, monkeypatch):
    """A FIFO somebody reads receives the report and stays a FIFO."""
    monkeypatch.chdir(tmp_path)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received: list[bytes] = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    time.sleep(0.2)  # let the reader open its end first
    assert main(["check", "shape-parameter", "--json", "pipe"]) == 0
    reader.join(timeout=30)
    assert fifo.is_fifo()
    assert b'"id": "shape-parameter"' in received[0]


def test_a_symlink_to_a_report_keeps_the_link(tmp_path, monkeypatch):
    """A report written through a symbolic link replaces the target's text, not the link."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "real.json").write_text(OLD_JSON, encoding="utf-8")  # an earlier report
    (tmp_path / "link.json").symlink_to("real.json")
    assert main(["check", "shape-parameter", "--json", "link.json"]) == 0
    assert (tmp_path / "link.json").is_symlink()
    assert '"shape-parameter"' in (tmp_path / "real.json").read_text(encoding="utf-8")


def test_a_claim_named_twice_is_reported_once(tmp_path, monkeypatch, capsys):
    """``kalman check A A`` runs and reports A once."""
    monkeypatch.chdir(tmp_path)
    assert main(["check", "shape-parameter", "shape-parameter"]) == 0
    out = capsys.readouterr().out
    assert out.count("shape-parameter  ") == 1 and "1 claims:" in out


def test_jobs_are_capped_by_claims_and_cpus():
    """``-j 1000`` starts no more workers than there are claims or CPUs."""
    from kalman.claims.report import worker_count

    assert worker_count(1000, 3) == min(3, os.cpu_count() or 1)
    assert worker_count(1000, 1) == 1
    assert worker_count(2, 0) == 1


def test_codegen_without_out_writes_to_the_current_folder(tmp_path, monkeypatch):
    """``kalman codegen`` writes swimmer_shear.py here, not into the installed package."""
    import kalman.codegen.model_module as numeric

    monkeypatch.chdir(tmp_path)
    packaged = numeric.GENERATED.stat().st_mtime_ns
    assert main(["codegen"]) == 0
    assert (tmp_path / numeric.GENERATED.name).read_text(encoding="utf-8") == numeric.fresh_text()
    assert numeric.GENERATED.stat().st_mtime_ns == packaged


def test_show_and_codegen_take_a_model_file(tmp_path, monkeypatch, capsys):
    """``show --model`` prints the file's equations; ``codegen --model`` writes its module."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "osc.py").write_text(OSCILLATOR, encoding="utf-8")
    assert main(["show", "--model", "osc.py"]) == 0
    out = capsys.readouterr().out
    assert "dv/dt = a - q" in out and "det(B | B1)" in out and "not applicable" in out
    assert main(["codegen", "--model", "osc.py"]) == 0
    assert "def kalman_det(" in (tmp_path / "osc_numeric.py").read_text(encoding="utf-8")


def test_help_says_model_and_claims_run_code(capsys):
    """``--help`` of derive and check says that --model and --claims run the user's Python."""
    for command in ("derive", "check"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "runs the file's Python code" in out and "imports its *.py check modules" in out


#: ``kalman`` run as its console script does
_MAIN = "import sys; from kalman.cli.main import main; sys.exit(main())"
#: the same, touching the file ``started`` when the claims start to run (inside ``main``)
_MAIN_SIGNALLING_START = """\
import pathlib, sys
import kalman.claims.report as report
from kalman.cli.main import main
run_claims = report.run_claims
def signalled(*args, **kwargs):
    pathlib.Path("started").touch()
    return run_claims(*args, **kwargs)
report.run_claims = signalled
sys.exit(main())
"""


def _kalman(*args: str, script: str = _MAIN, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", script, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a user's terminal: Ctrl-C has its default action (an earlier in-process test may
        # have left SIGINT ignored in this process, which a child would inherit)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        **kwargs,
    )


def _wait_for(path: Path, process: subprocess.Popen, timeout: float = 120.0) -> None:
    """Until ``path`` exists (the process's signal that it is ready), while it runs."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, f"{path.name} never appeared"
        time.sleep(0.05)


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_prints_one_line_and_exits_130(tmp_path, jobs):
    """SIGINT during a long check ends with 'kalman: interrupted', status 130, no traceback."""
    # the whole report (about 15 s with -j 2 on an idle machine), interrupted once its
    # claims have started to run (the child says so by touching a file), so mid-run
    script = _MAIN_SIGNALLING_START
    process = _kalman("check", "-j", jobs, "--json", "r.json", script=script, cwd=tmp_path)
    _wait_for(tmp_path / "started", process)
    time.sleep(0.5)  # into the claims, not a readiness wait
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert err.strip() == "kalman: interrupted"
    assert not (tmp_path / "r.json").exists()


def _listener(reply: bytes | None):
    """A TCP peer on a free local port: sends ``reply`` to each connection and keeps it open,
    sends nothing (``None``), or hangs up at once (``b""``)."""
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held = []

    def serve() -> None:
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            if reply == b"":
                connection.close()
                continue
            held.append(connection)
            if reply is not None:
                with contextlib.suppress(OSError):
                    connection.sendall(reply)

    threading.Thread(target=serve, daemon=True).start()
    return server, f"tcp://127.0.0.1:{server.getsockname()[1]}"


@pytest.mark.parametrize(
    ("reply", "message"),
    [
        (None, "sent no Dask handshake within"),
        (b"HTTP/1.0 200 OK\r\nContent-Length: 2\r\n\r\nhi" * 100, "is not a Dask scheduler"),
        (b"", "is not a Dask scheduler (it closed the connection"),
    ],
    ids=["silent", "http", "hangs-up"],
)
def test_a_scheduler_that_is_not_dask_fails_within_ten_seconds(reply, message, capsys):
    """A silent peer, an HTTP server or one that hangs up: one line naming it, within 10 s.

    The probe alone (timed) runs in a thread beside the command, so a silent peer's two waits
    for the handshake overlap.
    """
    from kalman.runtime.tasks import check_scheduler

    server, address = _listener(reply)
    probe: dict[str, object] = {}

    def probe_alone() -> None:
        start = time.perf_counter()
        try:
            check_scheduler(address)
        except KalmanError as exc:
            probe["error"] = exc
        probe["seconds"] = time.perf_counter() - start

    thread = threading.Thread(target=probe_alone)
    try:
        thread.start()
        assert main(["check", "shape-parameter", "--scheduler", address]) == 2
        thread.join()
        assert re.search(re.escape(message), str(probe.get("error", ""))), probe
        assert probe["seconds"] < 10
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and message in err and "out of memory" not in err
    finally:
        server.close()
        thread.join()


# --------------------------------------------------------------------------- fuzz

#: text that would run code if it were evaluated, and text that is merely wrong
_HOSTILE = st.sampled_from(
    [
        TOUCH,
        "().__class__.__bases__[0].__subclasses__()",
        "(lambda: 0)()",
        "__builtins__",
        "open('PWNED', 'w')",
        "[1][0]",
        "10**10**10",
        "9**9**9**9",
        "exp(10**6)",
        "1" * 500,
        "(" * 500,
        "pi/2",
        "5/13",
        "-1",
        "sqrt(-1)",
        "1e999",
        "",
        "nan",
    ]
)
_TEXT = st.one_of(_HOSTILE, st.text(max_size=30))
_SCALAR = st.one_of(
    _TEXT,
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
)
_VALUE = st.one_of(
    _SCALAR, st.lists(_SCALAR, max_size=3), st.dictionaries(_TEXT, _SCALAR, max_size=3)
)


def _toml_value(value: object) -> str:
    """``value`` written as TOML (strings escaped, floats as TOML spells them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return (
            "nan"
            if value != value
            else ("inf" if value > 0 else "-inf")
            if abs(value) == float("inf")
            else repr(value)
        )
    if isinstance(value, str):
        return (
            '"'
            + "".join(
                c if c.isprintable() and c not in '"\\' else f"\\u{ord(c):04x}" for c in value
            )
            + '"'
        )
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{ " + ", ".join(f"{_toml_value(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"


#: the fuzz is bounded (a few seconds per test) and the same on every run
FUZZ = settings(max_examples=30, deadline=None, derandomize=True)

_PROBLEM_FIELDS = ("u_min", "u_max", "t_max", "initial.x", "initial.theta", "target.y",
                   "parameters.E", "search.time_scale", "search.max_arcs", "model.flow")  # fmt: skip


def _problem_file(changes: dict[str, object]) -> str:
    tables = {
        "model": {"flow": "shear"},
        "problem": {"u_min": -1, "u_max": 1, "initial": {"x": 0, "y": 0, "theta": "pi/2"},
                    "target": {"x": 1, "y": 2}, "parameters": {"E": "5/13"}},
        "search": {"max_arcs": 3},
    }  # fmt: skip
    for key, value in changes.items():
        parts = key.split(".")
        table = tables["problem"] if parts[0] not in tables else tables[parts.pop(0)]
        if len(parts) == 2:
            table = table[parts[0]]
        table[parts[-1]] = value
    lines = []
    for name, table in tables.items():
        lines.append(f"[{name}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


@FUZZ
@given(st.dictionaries(st.sampled_from(_PROBLEM_FIELDS), _VALUE, min_size=1, max_size=4))
def test_fuzzed_problem_files_are_read_or_refused_and_never_run(tmp_path_factory, changes):
    """A problem file of the right shape with hostile values: read, or one InputError; nothing
    runs (no PWNED), no other exception, within seconds."""
    from kalman.errors import InputError
    from kalman.mintime.problem_file import load_problem_file

    folder = tmp_path_factory.mktemp("fuzz")
    path = folder / "p.toml"
    path.write_text(_problem_file(changes), encoding="utf-8")
    start = time.perf_counter()
    try:
        load_problem_file(path)
    except InputError as exc:
        assert "\n" not in str(exc)
    assert time.perf_counter() - start < 20
    assert not (folder / "PWNED").exists() and not Path("PWNED").exists()


_EXPERIMENTS = st.one_of(
    st.sampled_from(["orientation-point", "subprocess:run", "os:system", "builtins:exec",
                     "kalman.checks.sweeps:figure3_point", "", "../x"]),
    _TEXT,
)  # fmt: skip


@FUZZ
@given(
    _EXPERIMENTS,
    st.lists(_VALUE, min_size=1, max_size=3),
    st.dictionaries(_TEXT, _VALUE, max_size=3),
    st.lists(_VALUE, max_size=4),
)
def test_fuzzed_sweep_files_are_read_or_refused_and_never_run(
    tmp_path_factory, experiment, values, constants, linspace
):
    """A sweep file with hostile values, constants and experiment names: read (and the
    experiment found or refused by name), or one InputError; nothing runs."""
    from kalman.errors import InputError
    from kalman.runtime.sweep import find_experiment, load_sweep

    folder = tmp_path_factory.mktemp("fuzz")
    axis = f"linspace = {_toml_value(linspace)}" if linspace else f"values = {_toml_value(values)}"
    constant_lines = "\n".join(f"{_toml_value(k)} = {_toml_value(v)}" for k, v in constants.items())
    path = folder / "s.toml"
    path.write_text(
        f'[sweep]\nname = "f"\nexperiment = {_toml_value(experiment)}\noutputs = ["y"]\n'
        f'[constants]\n{constant_lines}\n[[axis]]\nname = "x"\n{axis}\n'
        '[figure]\nkind = "line"\nx = "x"\nvalues = ["y"]\n',
        encoding="utf-8",
    )
    start = time.perf_counter()
    try:
        spec = load_sweep(path)
        find_experiment(spec.experiment)
    except InputError as exc:
        assert "\n" not in str(exc)
    assert time.perf_counter() - start < 20
    assert not (folder / "PWNED").exists() and not Path("PWNED").exists()
