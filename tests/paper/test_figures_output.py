"""The figure writer behind ``kalman figures``: selection, atomic output, determinism."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
import pytest

from kalman.checks.figures import figure_specs
from kalman.errors import KalmanError
from kalman.export.figures import FigureSpec, ProgressBar, select_figures, write_figures
from kalman.export.folders import MANIFEST, ownership

pytest.importorskip("matplotlib", reason="the plot extra (matplotlib) is not installed")


@dataclass(frozen=True)
class _Line:
    x: np.ndarray
    y: np.ndarray


def _compute(progress):
    for k in range(3):
        progress(k + 1, 3)
    x = np.linspace(0.0, 1.0, 11)
    return _Line(x, x**2)


def _draw(data):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot(data.x, data.y)
    return fig


def _broken_draw(data):
    raise RuntimeError("drawing failed")


SPEC = FigureSpec("toy", "fig:toy", "a parabola", _compute, _draw)
BROKEN = FigureSpec("broken", "fig:broken", "fails", _compute, _broken_draw)


def test_writes_png_and_pdf(tmp_path):
    """Each figure gives NAME.png and NAME.pdf, and nothing else is left behind but the
    folder's manifest, which names them with their hashes."""
    written = write_figures(tmp_path, [SPEC], progress=lambda name: lambda d, t: None)
    assert [p.name for p in written] == ["toy.png", "toy.pdf"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "toy.pdf", "toy.png"]
    assert ownership(tmp_path).owned == ("toy.pdf", "toy.png") and ownership(tmp_path).ours
    assert (tmp_path / "toy.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "toy.pdf").read_bytes()[:4] == b"%PDF"


def test_output_is_byte_identical(tmp_path):
    """Two runs give byte-identical files (no dates or versions in the metadata)."""
    quiet = lambda name: lambda d, t: None
    write_figures(tmp_path / "a", [SPEC], progress=quiet)
    write_figures(tmp_path / "b", [SPEC], progress=quiet)
    for fmt in ("png", "pdf"):
        a = (tmp_path / "a" / f"toy.{fmt}").read_bytes()
        b = (tmp_path / "b" / f"toy.{fmt}").read_bytes()
        assert a == b


def test_failure_leaves_previous_output(tmp_path):
    """A figure that fails to draw leaves the folder as it was (no half-written set)."""
    quiet = lambda name: lambda d, t: None
    write_figures(tmp_path, [SPEC], progress=quiet)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(RuntimeError):
        write_figures(tmp_path, [SPEC, BROKEN], progress=quiet)
    after = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert after == before


def test_select_unknown_figure():
    """An unknown figure name is a one-line KalmanError listing the known ones."""
    with pytest.raises(KalmanError, match="unknown figure 'nope'"):
        select_figures(figure_specs(), ["nope"])


def test_select_by_label_and_name():
    """Figures can be chosen by file stem or by LaTeX label, in registry order."""
    specs = figure_specs()
    assert len(specs) == len({s.name for s in specs}) >= 6  # names unique; the paper's six
    first = specs[0]
    assert select_figures(specs, [first.label]) == (first,)
    assert select_figures(specs, [first.name]) == (first,)
    assert select_figures(specs, []) == specs


def test_progress_bar_is_off_a_terminal():
    """Off a terminal the (tqdm) bar writes nothing, so logs stay clean."""
    stream = io.StringIO()
    bar = ProgressBar("toy", stream=stream)
    for k in range(1, 5):
        bar(k, 4)
    assert stream.getvalue() == ""


def test_cli_unknown_figure_exits_2(capsys):
    """``kalman figures nope`` is one line on stderr and exit status 2."""
    from kalman.cli.main import main

    assert main(["figures", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown figure 'nope'" in err


def test_cli_lists_every_figure(capsys):
    """``kalman figures --list`` names each registered figure with its label."""
    from kalman.cli.main import main

    assert main(["figures", "--list"]) == 0
    out = capsys.readouterr().out
    for spec in figure_specs():
        assert spec.name in out and spec.label in out


def test_cli_bad_out_exits_2(tmp_path, capsys):
    """An output path inside a missing folder is refused before any work."""
    from kalman.cli.main import main

    assert main(["figures", "leishmania", "--out", str(tmp_path / "no" / "such")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_users_file_of_the_same_name_is_never_replaced(tmp_path):
    """A toy.png kalman did not write stops the run before any work, and is kept."""
    (tmp_path / "toy.png").write_bytes(b"my own picture")
    with pytest.raises(KalmanError, match="already holds toy.png"):
        write_figures(tmp_path, [SPEC], progress=lambda name: lambda d, t: None)
    assert (tmp_path / "toy.png").read_bytes() == b"my own picture"
    assert not (tmp_path / "toy.pdf").exists()


def test_a_replaced_figure_keeps_its_mode(tmp_path):
    """A figure written again keeps the permission bits its file had."""
    quiet = lambda name: lambda d, t: None
    write_figures(tmp_path, [SPEC], progress=quiet)
    (tmp_path / "toy.png").chmod(0o600)
    write_figures(tmp_path, [SPEC], progress=quiet)
    assert (tmp_path / "toy.png").stat().st_mode & 0o777 == 0o600


def test_cli_writes_one_figure(tmp_path, capsys):
    """``kalman figures fig:leish --out DIR`` writes exactly its PNG and PDF."""
    from kalman.cli.main import main

    assert main(["figures", "fig:leish", "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [MANIFEST, "leishmania.pdf", "leishmania.png"]
