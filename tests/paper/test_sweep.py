"""Sweep files: validation with clear errors, the grid in order, a tidy CSV and a figure."""

from __future__ import annotations

import math

import pytest

from kalman.errors import ParameterError
from kalman.runtime.sweep import load_sweep, render_csv, run_sweep, sweep_points

SMALL_AMPLIFICATION = """
[sweep]
name = "tiny"
experiment = "amplification-point"
outputs = ["ratio", "sigma_flow"]
seed = 7

[constants]
n_paths = 20

[[axis]]
name = "offset"
values = ["0", "pi/8"]

[[axis]]
name = "amplitude"
values = [1.0]

[[axis]]
name = "diffusion"
linspace = [0.01, 0.02, 2]

[figure]
kind = "line"
x = "diffusion"
series = "amplitude"
facet = "offset"
values = ["ratio"]
"""


def _write(tmp_path, text, name="sweep.toml"):
    """Write a sweep file into ``tmp_path`` and return its path."""
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_grid_is_the_product_of_the_axes_in_order(tmp_path):
    """Values read as numbers (pi/8 too); the last axis varies fastest."""
    spec = load_sweep(_write(tmp_path, SMALL_AMPLIFICATION))
    points = sweep_points(spec)
    assert [p["offset"] for p in points] == [0.0, 0.0, math.pi / 8, math.pi / 8]
    assert [p["diffusion"] for p in points] == [0.01, 0.02, 0.01, 0.02]
    assert spec.columns == ("offset", "amplitude", "diffusion", "ratio", "sigma_flow")


def test_csv_has_one_row_per_point_and_repeats_exactly(tmp_path):
    """Two runs give the same CSV; another seed gives another one."""
    spec = load_sweep(_write(tmp_path, SMALL_AMPLIFICATION))
    text = render_csv(run_sweep(spec))
    lines = text.splitlines()
    assert lines[0] == "offset,amplitude,diffusion,ratio,sigma_flow" and len(lines) == 5
    assert render_csv(run_sweep(spec)) == text
    reseeded = load_sweep(_write(tmp_path, SMALL_AMPLIFICATION.replace("seed = 7", "seed = 8")))
    assert render_csv(run_sweep(reseeded)) != text


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (("seed = 7", "seed = -1"), "'seed' must be a non-negative integer"),
        (("values = [1.0]", "values = []"), "axis 'amplitude': 'values' must be a non-empty"),
        (("values = [1.0]", 'values = ["one"]'), "must be a real number"),
        (('kind = "line"', 'kind = "pie"'), "kind must be 'heatmap' or 'line'"),
        (('facet = "offset"\n', ""), r"does not place the axes \['offset'\]"),
        (('values = ["ratio"]', 'values = ["speed"]'), r"values \['speed'\] are not outputs"),
        (("linspace = [0.01, 0.02, 2]", "linspace = [0.01, 0.02]"), r"\[start, stop, count\]"),
        (
            ('"amplification-point"', '"kalman.checks.sweeps:amplification"'),
            "is not a registered experiment",
        ),
        (('"amplification-point"', '"subprocess:run"'), "never named by import path"),
        (("n_paths = 20", "paths = 20"), "do not fit its arguments"),
    ],
)
def test_bad_sweep_files_are_refused(tmp_path, change, match):
    """Each invalid entry is one ParameterError naming the file and the key."""
    old, new = change
    path = _write(tmp_path, SMALL_AMPLIFICATION.replace(old, new, 1))
    with pytest.raises(ParameterError, match=match):
        run_sweep(load_sweep(path))


def test_cli_bad_sweep_file_exits_2(tmp_path, capsys):
    """A missing file or bad TOML is one line on stderr and exit status 2, nothing written."""
    from kalman.cli.main import main

    assert main(["sweep", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")]) == 2
    assert main(["sweep", str(_write(tmp_path, "[sweep\n")), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and "no such sweep file" in err[0] and "not valid TOML" in err[1]
    assert not (tmp_path / "o").exists()


def test_cli_writes_the_table_and_the_figure(tmp_path, capsys):
    """``kalman sweep FILE --out DIR`` writes NAME.csv and NAME.png, the same on a rerun."""
    pytest.importorskip("matplotlib")
    from kalman.cli.main import main

    path = _write(tmp_path, SMALL_AMPLIFICATION)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 0
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == [".kalman-manifest.json", "tiny.csv", "tiny.png"]
    assert (tmp_path / "out" / "tiny.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sweep", str(path), "--out", str(tmp_path / "again")]) == 0
    for name in ("tiny.csv", "tiny.png"):  # byte-identical files from a second run
        assert (tmp_path / "again" / name).read_bytes() == (tmp_path / "out" / name).read_bytes()


def test_shipped_sweeps_are_valid():
    """The three shipped sweeps load, and each places every axis in its figure."""
    from kalman.claims.paper import default_paper
    from kalman.cli.sweep import shipped_sweeps

    shipped = shipped_sweeps(default_paper())
    assert sorted(shipped) == ["amplification.toml", "figure3.toml", "orientation.toml"]
    sizes = {name: len(sweep_points(load_sweep(path))) for name, path in shipped.items()}
    assert sizes == {"amplification.toml": 27, "figure3.toml": 75, "orientation.toml": 24}
