"""`kalman derive`: the committed derivations are fresh, a failing run changes nothing,
and a user's own model file is derived with the quantities that do not apply skipped."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
import sympy as sp

import kalman.export.derive as derive
from kalman.cli.main import main
from kalman.export.derive import derive_system
from kalman.export.folders import MANIFEST
from kalman.export.records import Derived, Skipped
from kalman.latex.notation import notation_for
from kalman.latex.printer import parse_with_sympy, to_latex
from kalman.systems.canonical import is_zero
from kalman.systems.system import ControlSystem

COMMITTED = Path(__file__).resolve().parents[2] / "derivations"

#: a hand-written 2-state system: a forced oscillator with a control a
OSCILLATOR = """\
import sympy as sp
from kalman.systems.system import ControlSystem
q, v, a = sp.symbols("q v a", real=True)
omega = sp.Symbol("omega", positive=True)
SYSTEM = ControlSystem.from_equations(
    "oscillator", {q: v, v: -omega**2 * q + a}, controls=(a,), parameters=(omega,)
)
"""


#: a swimmer in a user-defined polynomial flow u k y^2 e_x
def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def _record(folder: Path, name: str) -> dict:
    return json.loads((folder / f"{name}.json").read_text(encoding="utf-8"))


#: the assumptions of the symbols the records use (all others are real)
_SYMBOLS = {"E": sp.Symbol("E", nonnegative=True), "r": sp.Symbol("r", positive=True),
            "k": sp.Symbol("k", positive=True), "omega": sp.Symbol("omega", positive=True)}  # fmt: skip


def _expr(folder: Path, name: str) -> sp.Basic:
    """A record's expression, read back from its SymPy text (a matrix for a list)."""
    record = _record(folder, name)
    table = {s["name"]: _SYMBOLS.get(s["name"], sp.Symbol(s["name"], real=True))
             for s in record["symbols"]}  # fmt: skip
    value = sp.sympify(record["sympy"], locals=table)
    return sp.ImmutableMatrix(value) if isinstance(value, list) else value


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def test_committed_derivations_match_a_fresh_run(tmp_path, shared_derivations):
    """A fresh `kalman derive` reproduces the committed derivations/ byte for byte."""
    assert main(["derive", "--out", str(tmp_path / "d")]) == 0
    assert _snapshot(tmp_path / "d") == _snapshot(COMMITTED)


def test_failing_run_leaves_previous_record_intact(tmp_path, monkeypatch):
    """An error half-way through leaves the previous folder untouched and no staging folder."""
    out = tmp_path / "d"
    out.mkdir()
    (out / "old.txt").write_text("previous")

    def broken(system, label, **options):
        yield from []
        raise derive.KalmanError("boom")

    monkeypatch.setattr(derive, "derive_system", broken)
    with pytest.raises(derive.KalmanError):
        derive.write_derivations(out)
    assert _snapshot(out) == {"old.txt": b"previous"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d"]


def test_unwritable_destination_exits_2(capsys):
    """A destination in a missing folder: one-line error, exit status 2."""
    assert main(["derive", "--out", "no/such/place/derivations"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_committed_index_records_what_does_not_apply():
    """index.json lists every record and, with a reason, each quantity that does not apply."""
    index = json.loads((COMMITTED / "index.json").read_text(encoding="utf-8"))
    skipped = {s["name"]: s["reason"] for s in index["skipped"]}
    assert "identically" in skipped["spheroid-rotation-singular-control"]
    assert (
        "spheroid-shear-jeffery" not in skipped
        and "spheroid-shear-jeffery-period" in index["records"]
    )
    assert "Jeffery" in skipped["spheroid-poiseuille-jeffery"]
    assert {"paper-small-noise-amplification", "paper-small-noise-covariance-flow"} <= set(
        index["records"]
    )
    records = {p.stem for p in COMMITTED.glob("*.json") if p.name != MANIFEST}
    assert set(index["records"]) == records - {"index"}
    readme = (COMMITTED / "README.md").read_text(encoding="utf-8")
    assert "## Not derived" in readme and r"det(B \| B1 \| B2)" in readme


def test_jeffery_period_and_small_noise_records_are_computed():
    """The Jeffery period is 2 pi (r + 1/r)/|u| (not 2 pi r/|u|); straight swimming gives T^3/3."""
    r, u = _SYMBOLS["r"], sp.Symbol("u", real=True)
    period = _expr(COMMITTED, "spheroid-shear-jeffery-period")
    assert sp.simplify(period - 2 * sp.pi * (r + 1 / r) / sp.Abs(u)) == 0
    assert sp.simplify(period - 2 * sp.pi * r / sp.Abs(u)) != 0
    factor = _expr(COMMITTED, "paper-small-noise-amplification")
    assert not factor.free_symbols and float(factor) > 1
    spread = _expr(COMMITTED, "paper-small-noise-spread-no-flow")
    assert sp.simplify(spread - 125 * sp.pi**3 / 3) == 0  # T^3/3 with T = 5 pi
    assert sp.simplify(spread - 125 * sp.pi**3 / 2) != 0


# --------------------------------------------------------------------------- user models


@pytest.fixture(scope="module")
def oscillator_out(tmp_path_factory):
    """`kalman derive --model oscillator.py` into a fresh folder."""
    folder = tmp_path_factory.mktemp("osc")
    model = _write(folder, "oscillator.py", OSCILLATOR)
    out = folder / "out"
    assert main(["derive", "--model", str(model), "--out", str(out)]) == 0
    return out


def test_two_state_system_is_derived(oscillator_out):
    """The 2-state oscillator: det(B | B1) = 1, H1 = p_v, partial Kalman and Jeffery skipped."""
    index = json.loads((oscillator_out / "index.json").read_text(encoding="utf-8"))
    skipped = {s["name"]: s["reason"] for s in index["skipped"]}
    assert "oscillator-B1" in index["records"] and "oscillator-B2" not in index["records"]
    assert _record(oscillator_out, "oscillator-kalman-det")["sympy"] == "1"
    assert _record(oscillator_out, "oscillator-kalman-det")["sympy"] != "0"
    assert _record(oscillator_out, "oscillator-H1")["sympy"] == "p_v"
    assert "states named x and y" in skipped["oscillator-partial-kalman-det"]
    assert skipped["oscillator-jeffery"] == (
        "no Jeffery orbit: system: no orientation state (the field is periodic in no state)"
    )
    assert "does not terminate" in skipped["oscillator-reference-at-rest"]
    assert "identically" in skipped["oscillator-singular-control"]
    a_matrix = _record(oscillator_out, "oscillator-A")
    assert a_matrix["sympy"] == "[[0, 1], [-omega**2, 0]]"
    assert a_matrix["latex"] == r"\left[\begin{matrix}0 & 1\\- \omega^{2} & 0\end{matrix}\right]"


def test_only_derives_the_chosen_steps_and_says_so(tmp_path, oscillator_out, capsys):
    """`--only kalman-det,B` writes those records, byte-identical to the full run's, and the
    index names the steps; a name that is no step exits 2 and writes nothing."""
    model = _write(tmp_path, "oscillator.py", OSCILLATOR)
    out = tmp_path / "only"
    argv = ["derive", "--model", str(model), "--out", str(out)]
    assert main([*argv, "--only", "kalman-det,B", "--only", "singular-control"]) == 0
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    assert index["only"] == ["kalman-det", "B", "singular-control"]
    assert index["records"] == ["oscillator-B", "oscillator-kalman-det"]  # not A of the same step
    assert [s["name"] for s in index["skipped"]] == ["oscillator-singular-control"]
    for name in index["records"]:
        for ext in ("json", "tex"):
            assert (out / f"{name}.{ext}").read_bytes() == (
                oscillator_out / f"{name}.{ext}"
            ).read_bytes()
    assert "Only the steps `kalman-det`, `B`, `singular-control` were derived" in (
        out / "README.md"
    ).read_text(encoding="utf-8")
    capsys.readouterr()
    wrong = tmp_path / "wrong"
    assert main([*argv[:3], "--out", str(wrong), "--only", "kalman"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no derivation step kalman; the steps are field, A, B" in err
    assert not wrong.exists()


def test_user_model_records_round_trip(oscillator_out):
    """Every record of the user model parses back from its LaTeX, in its own notation (omega, p_v)."""
    names = json.loads((oscillator_out / "index.json").read_text(encoding="utf-8"))["records"]
    for name in names:
        expected = _expr(oscillator_out, name)
        notation = notation_for(expected.free_symbols)
        parsed = parse_with_sympy(_record(oscillator_out, name)["latex"], notation)
        assert sp.simplify(parsed - expected) == (
            0 if not expected.is_Matrix else sp.zeros(*expected.shape)
        ), name
    h1 = _expr(oscillator_out, "oscillator-H1")
    assert (
        parse_with_sympy(r"p_{q}", notation_for(h1.free_symbols | {sp.Symbol("p_q", real=True)}))
        != h1
    )


def test_swimmer_in_a_user_flow(tmp_path, documented_flow, shared_derivations):
    """A swimmer in the user's flow u k y^2 (the documented my_flow.py): the Faxén x-rate,
    meanings kept, Jeffery skipped."""
    model = _write(tmp_path, "my_flow.py", documented_flow)
    out = tmp_path / "quad"
    assert main(["derive", "--model", str(model), "--out", str(out)]) == 0
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    wanted = {"my-flow-field", "my-flow-kalman-det", "my-flow-partial-kalman-det"}
    assert wanted | {"my-flow-singular-control"} <= set(index["records"])
    field = _record(out, "my-flow-field")
    assert {"name": "k", "meaning": "curvature of the flow"} in field["symbols"]
    x_rate = _expr(out, "my-flow-field")[0]
    k, E = _SYMBOLS["k"], _SYMBOLS["E"]
    y, u, th = (sp.Symbol(n, real=True) for n in ("y", "u", "theta"))
    # Appendix B for u_inf = u k y^2 e_x: the segment mean of (y + xi sin theta)^2 is
    # y^2 + e^2 sin^2(theta)/3, the Laplacian term adds (1 - e^2)/3; e^2 = 2E/(1 + E)
    e2 = 2 * E / (1 + E)
    expected = sp.cos(th) + k * u * (y**2 + e2 * sp.sin(th) ** 2 / 3 + (1 - e2) / 3)
    assert is_zero(x_rate - expected)
    assert not is_zero(x_rate - (expected - k * u * (1 - e2) / 3))  # without the Laplacian term
    assert any(s["name"] == "my-flow-jeffery" for s in index["skipped"])


#: a car with drift: it always moves forward at unit speed, the control turns it
CAR = """\
import sympy as sp
from kalman import ControlSystem
x, y, theta, u = sp.symbols("x y theta u", real=True)
SYSTEM = ControlSystem.from_equations(
    "car", {x: sp.cos(theta), y: sp.sin(theta), theta: u}, controls=[u],
    meanings={"theta": "heading of the car"},
)
"""


def test_a_car_is_not_a_swimmer(tmp_path):
    """The car: no NaN record, the undefined Jeffery closed forms skipped with the reason in
    index.json, its own meanings or none (never the swimmer's), assumptions as typed."""
    model = _write(tmp_path, "car.py", CAR)
    out = tmp_path / "car"
    assert main(["derive", "--model", str(model), "--out", str(out)]) == 0
    index = json.loads((out / "index.json").read_text(encoding="utf-8"))
    records = [_record(out, name) for name in index["records"]]
    assert all("nan" not in r["sympy"].lower() and "NaN" not in r["latex"] for r in records)
    skipped = {s["name"]: s["reason"] for s in index["skipped"]}
    assert {"car-jeffery-y", "car-jeffery-cos-integral"} <= set(skipped)
    assert "undefined" in skipped["car-jeffery-y"]
    assert "car-jeffery-orbit" in index["records"]  # theta(phi) = phi is defined
    meanings = {s["name"]: s["meaning"] for r in records for s in r["symbols"]}
    assert meanings["theta"] == "heading of the car" and meanings["u"] == ""
    assert meanings["p_theta"] == "costate of theta" and meanings["u_bar"] == (
        "constant reference control"
    )
    assumptions = [a for r in records for a in r["assumptions"]]
    assert "u constant, u != 0" in assumptions
    assert not any("-2*u" in a or "Ne(" in a for a in assumptions)
    assert "valid where p_x*cos(theta) + p_y*sin(theta) != 0" in assumptions


def test_multi_control_system_skips_single_input_quantities():
    """Two controls: Kalman determinant and Hamiltonian skipped with a reason, no crash."""
    x, y, th, v, w = sp.symbols("x y theta v w", real=True)
    unicycle = ControlSystem.from_equations(
        "unicycle", {x: v * sp.cos(th), y: v * sp.sin(th), th: w}, controls=(v, w)
    )
    entries = {e.name: e for e in derive_system(unicycle, "uni")}
    assert isinstance(entries["uni-kalman-det"], Skipped)
    assert "the system has 2" in entries["uni-kalman-det"].reason
    assert isinstance(entries["uni-H1"], Skipped) and "one control" in entries["uni-H1"].reason
    b = entries["uni-B"]
    assert isinstance(b, Derived) and b.expr.shape == (3, 2)
    assert isinstance(entries["uni-accessibility-minors"], Derived)
    assert entries["uni-accessibility-minors"].expr == sp.ImmutableMatrix([1])  # full rank


def test_only_selects_steps_and_leaves_out_the_records_outside_any_system():
    """``derive_all(only=...)``: the named steps' entries, in step order, and none of ``records``;
    ``derivation_steps`` lists every step ``only`` may name."""
    x, y, th, v, w = sp.symbols("x y theta v w", real=True)
    unicycle = ControlSystem.from_equations(
        "unicycle", {x: v * sp.cos(th), y: v * sp.sin(th), th: w}, controls=(v, w)
    )
    steps = derive.derivation_steps(unicycle)
    assert steps[:5] == ("field", "A", "B", "B1", "B2") and steps[-1] == "jeffery"
    assert {"kalman-det", "partial-kalman-rank", "H101", "singular-control"} <= set(steps)
    extra = Derived("paper-extra", "a record outside any system", sp.Integer(1), "a test")
    chosen = [e.name for e, _ in derive.derive_all({"uni": unicycle}, records=[extra],
                                                   only=("kalman-det", "field"))]  # fmt: skip
    assert chosen == ["uni-field", "uni-kalman-det"]
    everything = [e.name for e, _ in derive.derive_all({"uni": unicycle}, records=[extra])]
    assert everything[-1] == "paper-extra" and {"uni-field", "uni-kalman-det"} < set(everything)


def test_non_affine_system_skips_brackets():
    """A field not affine in the control: brackets and Hamiltonian skipped, linearisation kept."""
    x, y, u = sp.symbols("x y u", real=True)
    system = ControlSystem.from_equations("na", {x: y, y: sp.sin(u) + x}, controls=(u,))
    entries = {e.name: e for e in derive_system(system, "na")}
    assert "not affine" in entries["na-accessibility-minors"].reason
    assert "not affine" in entries["na-H1"].reason
    assert isinstance(entries["na-kalman-det"], Derived)
    assert is_zero(entries["na-kalman-det"].expr - sp.cos(sp.Symbol("u_bar", real=True)) ** 2)


def test_step_over_budget_is_skipped(monkeypatch):
    """A step that exceeds --budget is recorded as skipped; the other steps are still derived."""

    def slow(lin):
        time.sleep(5)

    monkeypatch.setattr(derive, "kalman_determinant", slow)
    x, v, a = sp.symbols("x v a", real=True)
    system = ControlSystem.from_equations("dbl", {x: v, v: a}, controls=(a,))
    entries = {e.name: e for e in derive_system(system, "dbl", budget_seconds=0.3)}
    assert "time budget of 0.3 s" in entries["dbl-kalman-det"].reason
    assert isinstance(entries["dbl-B1"], Derived) and isinstance(entries["dbl-H1"], Derived)
    with pytest.raises(derive.KalmanError, match="budget_seconds: must be a positive"):
        list(derive_system(system, "dbl", budget_seconds=-1))


@pytest.mark.parametrize(
    ("source", "message"),
    [
        (None, "no such file"),
        ("raise ValueError('bad\\nsecond line')", "failed to run: ValueError: bad"),
        ("import no_such_module_anywhere", "failed to run: ModuleNotFoundError"),
        ("x = 1", "defines neither SYSTEM nor FLOW"),
        ("SYSTEM = 3", "must be a kalman ControlSystem, got int"),
        ("FLOW = 'shear'", "must be a kalman.systems.faxen.Flow"),
        (OSCILLATOR + "from kalman.systems.faxen import shear_flow\nFLOW = shear_flow()\n", "both SYSTEM and FLOW"),
        (OSCILLATOR + "LABEL = 'bad label!'\n", "LABEL"),
        ("import sys\nsys.exit(3)", "failed to run: SystemExit"),
    ],
)  # fmt: skip
def test_bad_model_file_exits_2_and_writes_nothing(tmp_path, source, message, capsys):
    """Each bad model file: one line on stderr, exit 2, nothing written, old folder intact."""
    model = tmp_path / "model.py"
    if source is not None:
        model.write_text(source, encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("previous")
    assert main(["derive", "--model", str(model), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert _snapshot(out) == {"old.txt": b"previous"}
    assert sorted(p.name for p in tmp_path.iterdir()) == (
        ["model.py", "out"] if source else ["out"]
    )


def test_unwritable_output_for_a_model(tmp_path, capsys):
    """--out that is a file, or inside a file: one-line error, exit 2, the file untouched."""
    model = _write(tmp_path, "oscillator.py", OSCILLATOR)
    blocker = _write(tmp_path, "blocker", "keep")
    for out in (blocker, blocker / "inside"):
        assert main(["derive", "--model", str(model), "--out", str(out)]) == 2
        assert capsys.readouterr().err.count("\n") == 1
    assert blocker.read_text() == "keep"
    assert main(["derive", "--model", str(tmp_path / "model.txt")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_model_label_names_the_default_folder(tmp_path, monkeypatch, capsys):
    """Without --out the records of LABEL go to derivations-LABEL/ (never over derivations/)."""
    model = _write(tmp_path, "osc.py", OSCILLATOR + "LABEL = 'my-osc'\n")
    monkeypatch.chdir(tmp_path)
    assert main(["derive", "--model", str(model)]) == 0
    assert (tmp_path / "derivations-my-osc" / "my-osc-field.json").is_file()
    assert not (tmp_path / "derivations").exists()
    assert "derivations-my-osc/" in capsys.readouterr().out


def test_notation_for_user_symbols():
    """Tokens from names: omega, x1, x1_bar_0, p_x1, vel; the paper's own tokens are kept."""
    omega, x1, vel = (sp.Symbol(n, real=True) for n in ("omega", "x1", "vel"))
    x1_bar_0, p_x1 = sp.Symbol("x1_bar_0", real=True), sp.Symbol("p_x1", real=True)
    theta = sp.Symbol("theta", real=True)
    n = notation_for([omega, x1, vel, x1_bar_0, p_x1, theta])
    assert [n.token(s) for s in (omega, x1, vel, x1_bar_0, p_x1, theta)] == [
        r"\omega",
        "x_{1}",
        r"\mathrm{vel}",
        r"\bar{x_{1}}_0",
        r"p_{x_{1}}",
        r"\theta",
    ]
    expr = omega * x1 - vel * p_x1 + x1_bar_0**2
    assert parse_with_sympy(to_latex(expr, n), n) == expr
    assert parse_with_sympy(to_latex(expr, n), n) != expr + omega
    plain = sp.Symbol("theta")  # the paper's name without its assumption: another token
    both = notation_for([plain, theta])
    assert both.token(theta) == r"\theta" and both.token(plain) == r"\mathrm{theta}"
    assert parse_with_sympy(to_latex(plain - theta, both), both) == plain - theta
