"""Every command the README and the docs show is run by a test, with its output checked.

:data:`COMMANDS` maps each documented ``kalman ...`` line (as printed, comment dropped) to how
it is run: :class:`Run` runs it here, in a fresh folder, and checks its exit status, its
standard output and the files it writes; a line whose work is the whole registry (every
claim, every figure, every derivation, a cluster) is run here restricted to a few claims or
one figure (``narrowed``: the same options on less work) and is run in full by the test
:class:`Run.full` names.  Every documented line is also parsed, exactly as printed, by the
command line's parser.  A line added to the docs without an entry here fails
:func:`test_every_documented_command_has_a_test`.
"""

from __future__ import annotations

import json
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from kalman.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[2]
DOCUMENTS = ("README.md", "docs/derive-and-latex.md")

#: a model file for the documented --model lines
OSCILLATOR = """\
import sympy as sp
from kalman.systems.system import ControlSystem

q, v, a = sp.symbols("q v a", real=True)
SYSTEM = ControlSystem.from_equations("oscillator", {q: v, v: -q + a}, controls=(a,))
"""

#: a small sweep file for ``kalman sweep my_sweep.toml`` (a registered experiment)
MY_SWEEP = """\
[sweep]
name = "my-sweep"
experiment = "amplification-point"
outputs = ["ratio"]
seed = 7

[constants]
n_paths = 8
chunk_paths = 8

[[axis]]
name = "offset"
values = ["0"]

[[axis]]
name = "amplitude"
values = [1.0]

[[axis]]
name = "diffusion"
values = [0.01, 0.02]

[figure]
kind = "line"
x = "diffusion"
series = "amplitude"
facet = "offset"
values = ["ratio"]
"""

#: a few claims that decide in seconds, one of them refuted as printed (kalman-det-partial)
FEW = ("shape-parameter", "kalman-det-partial")


def _readme_problem() -> str:
    """The README's problem file, as printed."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    (block,) = re.findall(r"```toml\n(\[model\].*?)```", text, flags=re.S)
    return block


def _readme_model() -> str:
    """The README's model file (the Python block defining SYSTEM), as printed."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "SYSTEM =" in b]
    return block


def _paper_tex(ids) -> str:
    """A LaTeX source holding the printed formulas of the claims ``ids``."""
    from kalman.claims.registry import load_registry

    registry = load_registry().select(list(ids))
    return "\n".join(f"${p}$" for c in registry.claims for p in c.printed_latex) + "\n"


@dataclass(frozen=True)
class Run:
    """How a documented line is run: files, arguments, exit status, output and files expected.

    ``argv`` is the line's own arguments unless ``narrowed`` says what was narrowed; ``full``
    names the test that runs the unnarrowed line.
    """

    argv: tuple[str, ...] | None = None
    files: dict[str, str] = field(default_factory=dict)
    code: int = 0
    stdout: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    narrowed: str = ""
    full: str = ""


def _covered(test: str, why: str) -> Run:
    """A line run in full by another test (a cluster, pdflatex and the whole registry)."""
    return Run(argv=(), narrowed=why, full=test)


COMMANDS: dict[str, Run] = {
    "kalman check": Run(
        ("check", *FEW), stdout=("2 claims:",), narrowed="two claims",
        full="tests/paper/test_claims.py::test_expected_verdicts"),
    "kalman check --list": Run(stdout=("shape-parameter", "kalman-det-full")),
    "kalman check kalman-det-partial": Run(stdout=("kalman-det-partial", "refuted")),
    "kalman check --json report.json --markdown report.md": Run(
        ("check", *FEW, "--json", "report.json", "--markdown", "report.md"),
        writes=("report.json", "report.md"), narrowed="two claims",
        full="tests/paper/test_claims.py::test_expected_verdicts"),
    "kalman check kalman-det-partial --printed '\\frac{1}{2} (\\bar{y}_0 + t \\sin "
    "\\bar{\\theta}_0) \\cos \\bar{\\theta}_0'": Run(stdout=("kalman-det-partial", "1 claims:")),
    "kalman check kalman-det-zero-at-rest --printed '\\Delta = 0'": Run(
        stdout=("kalman-det-zero-at-rest", "1 claims: 1 confirmed")),
    "kalman check --paper paper.tex": Run(
        ("check", *FEW, "--paper", "paper.tex"), files={"paper.tex": "FEW"},
        stdout=("printed formulas found in paper.tex",), narrowed="two claims and their formulas",
        full="tests/paper/test_claims.py::test_expected_verdicts"),
    "kalman check -j 2 --strict": Run(
        ("check", "-j", "2", "--strict", *FEW), code=1, stdout=("refuted",),
        narrowed="two claims, one refuted as printed: exit status 1",
        full="tests/paper/test_claims.py::test_expected_verdicts"),
    "kalman show --flow poiseuille": Run(
        stdout=("Equations of motion of the spheroid in the poiseuille flow",
                "Kalman determinant")),
    "kalman derive": _covered(
        "tests/paper/test_derive.py::test_committed_derivations_match_a_fresh_run",
        "every derivation of the paper (minutes)"),
    "kalman derive --model my_model.py": Run(
        files={"my_model.py": OSCILLATOR},
        stdout=("derived quantities to derivations-my-model/",),
        writes=("derivations-my-model/index.json", "derivations-my-model/.kalman-manifest.json")),
    "kalman figures --out figures": Run(
        ("figures", "leishmania", "--out", "figures"), stdout=("wrote 2 files (1 figures)",),
        writes=("figures/leishmania.png", "figures/leishmania.pdf",
                "figures/.kalman-manifest.json"),
        narrowed="one figure", full="tests/paper/test_figures_output.py::test_cli_writes_one_figure"),
    "kalman latex --pdf --figures figures --report report.json": _covered(
        "tests/paper/test_document.py::test_full_document_compiles", "every claim, pdflatex"),
    "kalman latex --scheduler local": _covered(
        "tests/paper/test_tasks.py::test_latex_document_claims_on_the_cluster_equal_the_serial_ones",
        "a Dask cluster"),
    "kalman mintime problem.toml --json answer.json": Run(
        files={"problem.toml": "README", "my_swimmer.py": "README_MODEL"},
        stdout=("T = ", "Pontryagin extremal"),
        writes=("answer.json",)),
    "kalman sweep --list": Run(stdout=("figure3.toml  75 points", "orientation.toml  24 points",
                                       "amplification.toml  27 points")),
    "kalman sweep figure3 --out sweeps": _covered(
        "tests/paper/test_documented_commands.py::test_the_shipped_sweeps_run_their_first_point",
        "75 minimum-time solves"),
    "kalman sweep my_sweep.toml": Run(
        files={"my_sweep.toml": MY_SWEEP}, stdout=("wrote my-sweep.csv (2 points)",),
        writes=("sweeps/my-sweep.csv", "sweeps/my-sweep.png", "sweeps/.kalman-manifest.json")),
    "kalman check --scheduler tcp://10.0.0.1:8786 --json report.json": _covered(
        "tests/paper/test_tasks.py::test_check_on_the_cluster_gives_the_serial_report",
        "a Dask cluster"),
    "kalman sweep amplification --scheduler tcp://10.0.0.1:8786": _covered(
        "tests/paper/test_tasks.py::test_sweep_on_the_cluster_gives_the_serial_table",
        "a Dask cluster"),
    "kalman figures --scheduler local": _covered(
        "tests/paper/test_tasks.py::test_figure_data_on_the_cluster_gives_the_same_files",
        "a Dask cluster"),
    "kalman derive --out elsewhere": _covered(
        "tests/paper/test_derive.py::test_committed_derivations_match_a_fresh_run",
        "every derivation of the paper (minutes)"),
    "kalman derive --model my_flow.py": Run(
        files={"my_flow.py": "MY_FLOW"}, stdout=("derived quantities to derivations-my-flow/",),
        writes=("derivations-my-flow/my-flow-field.json",)),
    "kalman derive --model my_flow.py --only jeffery,kalman-det": Run(
        files={"my_flow.py": "MY_FLOW"}, stdout=("derived quantities to derivations-my-flow/",),
        writes=("derivations-my-flow/my-flow-kalman-det.json",)),
    "kalman derive --model my_model.py --only kalman-det,singular-control": Run(
        files={"my_model.py": OSCILLATOR}, stdout=("wrote 1 derived quantities",),
        writes=("derivations-my-model/my-model-kalman-det.json",)),
    "kalman derive --model oscillator.py --out osc --budget 60": Run(
        files={"oscillator.py": OSCILLATOR}, stdout=("derived quantities to osc/",),
        writes=("osc/oscillator-kalman-det.json",)),
    "kalman latex": _covered(
        "tests/paper/test_document.py::test_full_document_compiles", "every claim"),
    "kalman latex --pdf": _covered(
        "tests/paper/test_document.py::test_full_document_compiles", "every claim, pdflatex"),
    "kalman check --json report.json": Run(
        ("check", *FEW, "--json", "report.json"), writes=("report.json",),
        narrowed="two claims", full="tests/paper/test_claims.py::test_expected_verdicts"),
    "kalman latex --report report.json --out doc.tex": Run(
        files={"report.json": "REPORT"}, stdout=("wrote doc.tex",), writes=("doc.tex",)),
    "kalman figures": _covered(
        "tests/paper/test_figures_output.py::test_cli_writes_one_figure", "every figure"),
    "kalman latex --figures figures --pdf": _covered(
        "tests/paper/test_document.py::test_full_document_compiles", "every claim, pdflatex"),
    "kalman latex --model my_flow.py --out my_flow.tex": Run(
        ("latex", "--model", "my_flow.py", "--out", "my_flow.tex", "--report", "report.json"),
        files={"my_flow.py": "MY_FLOW", "report.json": "REPORT"}, stdout=("wrote my_flow.tex",),
        writes=("my_flow.tex",), narrowed="claims from a two-claim report",
        full="tests/paper/test_document.py::test_full_document_compiles"),
}  # fmt: skip


def documented_commands() -> list[str]:
    """Every ``kalman ...`` command of the ```sh blocks of :data:`DOCUMENTS`, in order."""
    found = []
    for name in DOCUMENTS:
        text = (ROOT / name).read_text(encoding="utf-8")
        for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
            for line in block.splitlines():
                command = re.split(r"\s#\s|\s{2,}#", line)[0].strip()
                found += [p.strip() for p in command.split("&&") if p.strip().startswith("kalman")]
    return list(dict.fromkeys(found))


def test_every_documented_command_has_a_test():
    """The table covers every documented command line, and nothing else."""
    assert sorted(documented_commands()) == sorted(COMMANDS)


@pytest.mark.parametrize("line", sorted(COMMANDS))
def test_every_documented_command_parses_as_printed(line):
    """Each documented line, exactly as printed, is accepted by the command line's parser."""
    args = build_parser().parse_args(shlex.split(line)[1:])
    assert args.command == shlex.split(line)[1]


@pytest.mark.parametrize(
    "line", sorted(k for k, v in COMMANDS.items() if v.full), ids=lambda line: line[:60]
)
def test_the_full_runs_are_tests_that_exist(line):
    """Each line run in full elsewhere names a test that exists."""
    path, name = COMMANDS[line].full.split("::")
    source = (ROOT / path).read_text(encoding="utf-8")
    assert re.search(rf"^def {re.escape(name)}\(", source, flags=re.M), COMMANDS[line].full


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> str:
    """A ``kalman check --json`` report of :data:`FEW`."""
    path = tmp_path_factory.mktemp("report") / "report.json"
    assert main(["check", *FEW, "--json", str(path)]) == 0
    return path.read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "line", sorted(k for k, v in COMMANDS.items() if v.argv != ()), ids=lambda line: line[:60]
)
def test_every_documented_command_runs(
    line, tmp_path, monkeypatch, capsys, request, shared_derivations
):
    """The line (or its narrowed form) exits as documented, prints and writes what it says."""
    if "figures" in line or "sweep my_sweep" in line:
        pytest.importorskip("matplotlib")
    run = COMMANDS[line]
    monkeypatch.chdir(tmp_path)
    for name, text in run.files.items():
        if text == "README":
            text = _readme_problem()
        elif text == "README_MODEL":
            text = _readme_model()
        elif text == "FEW":
            text = _paper_tex(FEW)
        elif text == "REPORT":
            text = request.getfixturevalue("report")
        elif text == "MY_FLOW":  # the file as docs/derive-and-latex.md prints it
            text = request.getfixturevalue("documented_flow")
        (tmp_path / name).write_text(text, encoding="utf-8")
    argv = list(run.argv) if run.argv is not None else shlex.split(line)[1:]
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == run.code, err
    assert "Traceback" not in err
    for fragment in run.stdout:
        assert fragment in out, (fragment, out[-2000:])
    for name in run.writes:
        assert (tmp_path / name).is_file(), name
    if "report.json" in run.writes:
        assert json.loads((tmp_path / "report.json").read_text(encoding="utf-8"))["schema"] == 1
    if "answer.json" in run.writes:
        answer = json.loads((tmp_path / "answer.json").read_text(encoding="utf-8"))
        assert answer["certificate"]["kind"] and answer["T"] > 0


@pytest.mark.parametrize("name", ["check", "figures", "sweep"])
def test_each_list_prints_what_it_lists(name, capsys):
    """``kalman check --list``, ``figures --list`` and ``sweep --list`` print every entry."""
    from kalman.claims.paper import default_paper
    from kalman.claims.registry import load_registry

    assert main([name, "--list"]) == 0
    out = capsys.readouterr().out.splitlines()
    paper = default_paper()
    expected = {
        "check": list(load_registry().ids()),
        "figures": [s.name for s in paper.figures()],
        "sweep": ["amplification.toml", "figure3.toml", "orientation.toml"],
    }[name]
    entries = [line.split()[0] for line in out if line and not line[0].isspace()]
    assert entries == expected  # wrapped descriptions continue on indented lines


def test_sweep_lists_the_registered_experiments(capsys):
    """``kalman sweep --experiments`` lists each registered experiment and where it lives."""
    assert main(["sweep", "--experiments"]) == 0
    out = capsys.readouterr().out
    for name in ("amplification-point", "figure3-point", "orientation-point"):
        assert f"{name}  kalman.checks.sweeps:" in out


def test_the_shipped_sweeps_run_their_first_point():
    """Each shipped sweep file (an example file) loads, names a registered experiment, and the
    first point of its grid runs with its constants and gives every declared output."""
    import dataclasses

    from kalman.claims.paper import default_paper
    from kalman.cli.sweep import shipped_sweeps
    from kalman.runtime.sweep import Axis, load_sweep, run_sweep

    for path in shipped_sweeps(default_paper()).values():
        spec = load_sweep(path)
        first = tuple(Axis(a.name, a.values[:1]) for a in spec.axes)
        constants = dict(spec.constants)
        if "n_paths" in constants or spec.experiment == "amplification-point":
            constants.update(n_paths=8, chunk_paths=8)  # the Monte Carlo size, not the code path
        result = run_sweep(dataclasses.replace(spec, axes=first, constants=constants))
        assert len(result.rows) == 1 and len(result.rows[0]) == len(spec.columns)
