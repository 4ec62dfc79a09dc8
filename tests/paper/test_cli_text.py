"""The command line's text: plain-text help, tables that fit the terminal, progress off a
terminal, the mintime header, and --printed showing the derived formula."""

from __future__ import annotations

import io
import subprocess
import sys

import pytest

from kalman.claims.registry import Outcome, Verdict, load_registry
from kalman.claims.report import ClaimResult, render_markdown, render_table
from kalman.cli.main import build_parser, main
from kalman.runtime.tasks import ProgressLine


def test_help_is_plain_text(capsys):
    """kalman --help and every command's --help: no reStructuredText markup, no stale words."""
    parser = build_parser()
    texts = [parser.format_help()]
    for command in ("check", "show", "codegen", "derive", "latex", "figures", "sweep", "mintime"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        texts.append(capsys.readouterr().out)
    for text in texts:
        assert "``" not in text and ":func:" not in text and ":mod:" not in text
    assert "figures             regenerate the paper's figures" in texts[0]
    assert texts[0].splitlines()[2].startswith("kalman: re-derive a paper's control results")


def _results(reason_length: int) -> list[ClaimResult]:
    registry = load_registry()
    claims = registry.claims[:3]
    reason = " ".join(["word"] * (reason_length // 5))
    return [
        ClaimResult(c, Outcome(Verdict.EVIDENCE, "a method", f"{c.id}: {reason}"), 0.0, ())
        for c in claims
    ]


@pytest.mark.parametrize("width", [60, 80, 132])
def test_table_fits_the_terminal(width):
    """Every line of the terminal table fits the width; no word of a reason is lost."""
    results = _results(1200)
    table = render_table(results, width=width)
    assert max(len(line) for line in table.splitlines()) <= width
    assert table.count("word") == sum(r.outcome.reason.count("word") for r in results)
    assert max(len(line) for line in render_table(results).splitlines()) > 1000  # unwrapped


def test_markdown_summary_cells_are_short_and_sections_whole():
    """The Markdown summary's reason cells are cut, the claim sections keep the whole reason."""
    results = _results(1200)
    text = render_markdown(results)
    summary = [line for line in text.splitlines() if line.startswith("| `")]
    assert summary and max(len(line) for line in summary) < 250
    assert all(f"- Reason: {r.outcome.reason}" in text for r in results)


def test_progress_line_only_for_a_long_run():
    """Off a terminal: nothing for a short run; a line per interval and a last one for a long run."""
    quiet = io.StringIO()
    line = ProgressLine(3, "claims", quiet, every=5.0)
    line.update(3)
    line.close()
    assert quiet.getvalue() == ""
    loud = io.StringIO()
    line = ProgressLine(2, "claims", loud, every=0.05)
    line.update(1)
    import time

    time.sleep(0.2)
    line.update(1)
    line.close()
    lines = loud.getvalue().splitlines()
    assert lines[0].startswith("kalman: claims 1/2 after ") and lines[-1].startswith(
        "kalman: claims 2/2 done in "
    )


def test_printed_shows_the_derived_formula(capsys):
    """kalman check --printed prints the derived formula it compared with, and the witness."""
    code = main(["check", "shape-parameter", "--printed", "E = (r^2 - 1)/(r^2 + 2)",
                 "--printed", "E = e^2/(2 - e^2)", "--printed", r"e = \sqrt{1 - 1/r^2}"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0 and "refuted" in out
    assert "derived (shape-parameter): " in out and "SymPy: " in out


def test_a_closed_pipe_ends_quietly():
    """``kalman check --list | true``: the reader closes the pipe; exit 141, nothing on stderr."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "kalman.cli.main", "check", "--list"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    proc.stdout.close()
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert (proc.returncode, err) == (141, b"")


def test_printed_witness_values_to_six_digits(capsys):
    """A refuted --printed formula shows its witness point and both values, rounded to 6 digits."""
    import re

    claim = load_registry().get("kalman-det-full")
    wrong = claim.printed_latex[0].replace(r"\frac{1}{32}", r"\frac{1}{16}", 1)
    main(["check", "kalman-det-full", "--printed", wrong])
    out = capsys.readouterr().out
    line = next(s for s in out.splitlines() if s.startswith("  at "))
    printed, derived = re.search(r"printed = (\S+), derived = (\S+)$", line).groups()
    assert float(printed) != float(derived)
    digits = [
        re.sub("e.*", "", v).lstrip("-").replace(".", "").lstrip("0") for v in (printed, derived)
    ]
    assert all(0 < len(d) <= 6 for d in digits)
