"""Bad and hostile command-line input: one line on stderr, the right exit status, no file harmed.

Each row of :data:`CASES` is one input: the files it starts from, the
arguments, the exit status, a fragment of the single stderr line (``None``:
stderr stays empty) and the files that must be byte-for-byte, type-for-type
the same afterwards.  The inputs that need a process of their own (Ctrl-C)
or a second process (a FIFO with a reader) have their own tests below.
``docs/reliability.md`` reports the counts.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from kalman.cli.main import main

#: a model file that defines a two-state system with one control
OSCILLATOR = """\
import sympy as sp
from kalman.systems.system import ControlSystem

q, v, a = sp.symbols("q v a", real=True)
SYSTEM = ControlSystem.from_equations("oscillator", {q: v, v: -q + a}, controls=(a,))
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
    """One bad input: setup, arguments, expected exit status and stderr, files kept."""

    name: str
    argv: tuple[str, ...]
    code: int
    stderr: str | None
    setup: Callable[[Path], None] = lambda root: None
    untouched: tuple[str, ...] = ()
    absent: tuple[str, ...] = field(default=())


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
         "give --force", _write(**{"osc.py": OSCILLATOR, "mine__notes.txt": "mine"}),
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
    Case("unknown-command", ("frobnicate",), 2, "invalid choice"),
    Case("unknown-option", ("check", "--frobnicate"), 2, "unrecognized arguments"),
]  # fmt: skip


def _snapshot(path: Path) -> object:
    """Type, link target and content of ``path`` (recursively for a folder)."""
    if path.is_symlink():
        return ("link", os.readlink(path))
    if path.is_dir():
        return ("dir", {p.name: _snapshot(p) for p in sorted(path.iterdir())})
    if path.is_fifo():
        return ("fifo",)
    if path.is_file():
        return ("file", path.read_bytes())
    return ("missing",)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_is_handled(case, tmp_path, monkeypatch, capsys):
    """The input exits with its status and one stderr line, and leaves its files as they were."""
    monkeypatch.chdir(tmp_path)
    case.setup(tmp_path)
    before = {name: _snapshot(tmp_path / name) for name in case.untouched}
    code = main(list(case.argv))
    err = capsys.readouterr().err
    assert code == case.code
    assert "Traceback" not in err
    if case.stderr is None:
        assert err == ""
    else:
        assert len(err.splitlines()) == 1 and err.startswith("kalman: error: ")
        assert case.stderr in err
    assert {name: _snapshot(tmp_path / name) for name in case.untouched} == before
    assert not any((tmp_path / name).exists() for name in case.absent)
    hidden = [p.name for p in tmp_path.rglob(".*") if ".tmp" in p.name or ".staging-" in p.name]
    assert hidden == []


def test_the_table_covers_every_group_of_the_issue():
    """The table holds at least fifty cases, among them every data-loss input of the issue."""
    names = {c.name for c in CASES}
    assert len(CASES) >= 50
    assert {"json-to-symlinked-device", "json-to-fifo-without-reader", "json-is-the-paper",
            "json-is-the-markdown", "derive-into-users-folder"} <= names  # fmt: skip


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
    (tmp_path / "real.json").write_text("old", encoding="utf-8")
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


def _kalman(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys; from kalman.cli.main import main; sys.exit(main())",
            *args,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # a user's terminal: Ctrl-C has its default action (an earlier in-process test may
        # have left SIGINT ignored in this process, which a child would inherit)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        **kwargs,
    )


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_prints_one_line_and_exits_130(tmp_path, jobs):
    """SIGINT during a long check ends with 'kalman: interrupted', status 130, no traceback."""
    # the whole report (about 15 s with -j 2 on an idle machine), so the signal lands mid-run
    process = _kalman("check", "-j", jobs, "--json", "r.json", cwd=tmp_path)
    time.sleep(5)
    assert process.poll() is None, process.communicate()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130
    assert err.strip() == "kalman: interrupted"
    assert not (tmp_path / "r.json").exists()
