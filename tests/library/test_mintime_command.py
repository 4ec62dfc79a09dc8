"""``kalman mintime PROBLEM.toml``: a user's own problem file, solved and certified, bad input refused."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from kalman.cli.main import main
from kalman.errors import ParameterError
from kalman.mintime.problem_file import load_problem_file

VEHICLE = """
import sympy as sp
from kalman.systems.system import ControlSystem

x, y, theta, u = sp.symbols("x y theta u", real=True)
SYSTEM = ControlSystem.from_equations(
    "cross_current", {x: sp.cos(theta) + y, y: sp.sin(theta), theta: u}, [u]
)
"""

CROSS = """
[model]
file = "vehicle.py"

[problem]
u_min = -1
u_max = 1
initial = { x = 0, y = 0, theta = 0 }
target = { x = 4, y = -1 }

[search]
max_arcs = 3
starts = 4
"""


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


@pytest.fixture
def cross(tmp_path: Path) -> Path:
    """The cross-current vehicle as a model file and a problem file beside it."""
    _write(tmp_path, "vehicle.py", VEHICLE)
    return _write(tmp_path, "cross.toml", CROSS)


def test_a_model_file_problem_gets_the_bang_singular_optimum_with_its_certificate(
    cross, tmp_path, capsys
):
    """The vehicle in a cross-current: max then a state-feedback singular arc, T = 4.33487068."""
    out = tmp_path / "answer.json"
    assert main(["mintime", str(cross), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "u = u_s(z), state feedback" in text
    assert "Pontryagin extremal: all" in text and "optimality is not implied" in text
    record = json.loads(out.read_text(encoding="utf-8"))
    assert [a["kind"] for a in record["arcs"]] == ["max", "singular"]
    assert record["T"] == pytest.approx(4.33487068, abs=1e-7)
    assert record["certificate"]["kind"] == "Pontryagin extremal"
    assert all(c["holds"] for c in record["certificate"]["conditions"])
    assert "no faster control was found by the direct transcription" in record["optimality"]
    assert record["global_step"]["status"] in ("agrees", "found a better extremal")
    assert record["global_step"]["cold_T"] > 0 and record["global_step"]["warm_T"] > 0
    assert record["second_order"].startswith("strict local minimum among controls with this")
    assert record["optimality"].endswith(record["second_order"].split(";")[0])


def test_a_built_in_flow_problem_reads_sympy_numbers(tmp_path):
    """flow = 'shear' with theta = 'pi/2' and E = '5/13' is the README's problem."""
    path = _write(
        tmp_path,
        "fig3.toml",
        """
        [model]
        flow = "shear"
        [problem]
        u_min = -1
        u_max = 1
        initial = { x = 0, y = 0, theta = "pi/2" }
        target = { x = 1, y = 2 }
        parameters = { E = "5/13" }
        """,
    )
    loaded = load_problem_file(path)
    assert loaded.problem.initial["theta"] == pytest.approx(1.5707963267948966, abs=0)
    assert loaded.problem.parameters["E"] == pytest.approx(5 / 13, abs=0)
    assert loaded.model == "flow shear" and loaded.inputs == (path,)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[problem]\nu_min = -1\n", "needs a [model] table"),
        ('[model]\nflow = "couette"\n[problem]\n', "unknown flow 'couette'"),
        ('[model]\nflow = "shear"\nfile = "a.py"\n', "exactly one of file"),
        ('[model]\nflow = "shear"\n', "needs a [problem] table"),
        ('[model]\nflow = "shear"\n[problem]\nu_min = -1\nfoo = 1\n', "unknown keys ['foo']"),
        ('[model]\nflow = "shear"\n[problem]\nu_min = -1\nu_max = 1\n', "needs initial"),
        ("x = [", "not valid TOML"),
        ('[model]\nflow = "shear"\n[extra]\n', "unknown tables ['extra']"),
    ],
)
def test_a_malformed_problem_file_is_one_line_and_exit_2(tmp_path, capsys, text, message):
    """Missing tables, unknown keys or flows and malformed TOML: exit 2, one line, no traceback."""
    path = _write(tmp_path, "bad.toml", text)
    with pytest.raises(ParameterError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load_problem_file(path)
    assert main(["mintime", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("kalman: error:") and err.count("\n") == 1


def test_unknown_search_options_are_refused(cross, capsys):
    """A [search] key that SearchOptions does not have is named in the error."""
    cross.write_text(CROSS + "bogus = 1\n", encoding="utf-8")
    assert main(["mintime", str(cross)]) == 2
    assert "[search] has unknown keys ['bogus']" in capsys.readouterr().err


@pytest.mark.parametrize("which", ["cross.toml", "vehicle.py"])
def test_json_never_overwrites_an_input(cross, tmp_path, capsys, which):
    """--json naming the problem file or its model file is refused before anything is written."""
    before = (tmp_path / which).read_bytes()
    assert main(["mintime", str(cross), "--json", str(tmp_path / which)]) == 2
    assert "is an input" in capsys.readouterr().err
    assert (tmp_path / which).read_bytes() == before


def test_an_unreachable_target_is_exit_1_not_a_traceback(tmp_path, capsys):
    """A target out of reach within t_max ends with 'no certified answer' and status 1."""
    path = _write(
        tmp_path,
        "far.toml",
        """
        [model]
        flow = "shear"
        [problem]
        u_min = -1
        u_max = 1
        initial = { x = 0, y = 0, theta = 0 }
        target = { x = 1, y = 0 }
        parameters = { E = 0.3 }
        t_max = 0.1
        """,
    )
    assert main(["mintime", str(path)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("kalman: no certified answer:") and "t_max = 0.1" in err


def test_a_costate_form_singular_arc_is_not_called_state_feedback(tmp_path, capsys):
    """The vehicle with a free log (n = 4): its singular arc is printed as u_s(z, p)."""
    _write(
        tmp_path,
        "logged.py",
        "from kalman.mintime.examples import cross_current_log\n"
        "SYSTEM = cross_current_log().system\n",
    )
    problem = CROSS.replace("vehicle.py", "logged.py").replace(
        "theta = 0 }", "theta = 0, log = 0 }"
    )
    path = _write(tmp_path, "logged.toml", problem.replace("max_arcs = 3", "max_arcs = 2"))
    assert main(["mintime", str(path)]) == 0
    out = capsys.readouterr().out
    assert "u = u_s(z, p), costate form" in out and "state feedback" not in out
