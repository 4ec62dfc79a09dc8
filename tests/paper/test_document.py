"""`kalman latex`: the document escapes text, breaks long equations, compiles, and bad input fails.

Compiling needs pdflatex; without it those tests are skipped with the reason.
"""

from __future__ import annotations

import json
import random
import re
import shutil
from pathlib import Path

import pytest
import sympy as sp

from kalman.checks.derivations import derive_paper
from kalman.checks.notation import paper_notation
from kalman.claims.records import claim_records, read_report
from kalman.claims.registry import load_registry
from kalman.claims.report import render_json, result_record
from kalman.cli.main import main
from kalman.errors import KalmanError, LatexCompileError
from kalman.export.derive import derive_system
from kalman.export.document import build_document, iter_equations
from kalman.export.equations import displayed_equations, equation_lines, render_equation
from kalman.export.errata import errata_section
from kalman.export.figures import find_figures
from kalman.export.pdflatex import compile_pdf
from kalman.export.records import Derived, Skipped
from kalman.export.texlayout import (
    LINE_WIDTH,
    break_lines,
    display_lines,
    display_printed,
    estimated_width,
    joined,
)
from kalman.latex.parser import parse_printed
from kalman.latex.printer import parse_with_sympy
from kalman.latex.tex_text import is_safe_math, tex_escape
from kalman.systems.models import swimmer_in_shear

HAVE_PDFLATEX = shutil.which("pdflatex") is not None
needs_pdflatex = pytest.mark.skipif(not HAVE_PDFLATEX, reason="pdflatex is not installed")

SYSTEM = swimmer_in_shear()
X, Y, TH = SYSTEM.states
(U,) = SYSTEM.controls
(E,) = SYSTEM.parameters
SUBSET = ("shape-parameter", "kalman-det-full", "command-law", "leishmania-rotation-rate")

#: a claim record whose every text field is full of LaTeX specials and non-ASCII characters
NASTY = {
    "id": "nasty_id#1",
    "location": "Section 3 & eq:motion_lin, 100% {sure}",
    "kind": "identity",
    "statement": r"a_b^c ~ $x$ \alpha {θ ≈ π/4} <x> |y| — “quoted” café ☃",
    "verdict": "refuted",
    "method": r"CAS: f(x)=x^2 # comment % not a comment \\ end",
    "reason": "sign_flip_in_{B_1}: " + "v" * 120,
    "printed_latex": [
        r"\frac{1}{2} u(t) \left ( -1 +  E \cos 2 \theta \right )\,,",
        r"\dot{x} & = \cos \theta + u(t) y\,, \\",
        r"\frac{1}{2",  # unbalanced: shown as source
        r"\undefinedmacro{x}",  # unknown: shown as source
    ],
    "derived_latex": r"x \cdot y",
    "derived_sympy": "x*y",
    "symbols": [],
    "witness": {"point": {"E_bar": "1/3"}, "printed": "-2.5e-1", "derived": "0.5"},
    "assumptions": ["r >= 1 & E_max = 1", "100%"],
    "conclusion": "survives_{maybe}",
    "details": {"k_1 & k_2": ["1.0", "2^3"], "note": "a\\b"},
    "seconds": None,
}


@pytest.fixture(scope="module")
def shear_groups():
    """Entries of the shear swimmer and of the paper's small-noise records."""
    return [("spheroid-shear", list(derive_system(SYSTEM, "spheroid-shear"))),
            ("paper", list(derive_paper()))]  # fmt: skip


@pytest.fixture(scope="module")
def subset_claims():
    """Claim records of a few fast claims (one refuted with a witness, one Piecewise)."""
    return claim_records(load_registry().select(list(SUBSET)))


@pytest.fixture(scope="module")
def report_file(tmp_path_factory, subset_claims):
    """A `kalman check --json` report of the subset, written by the CLI."""
    path = tmp_path_factory.mktemp("report") / "report.json"
    assert main(["check", *SUBSET, "--json", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    """A small user model (a 2-state oscillator) so the CLI derives quickly."""
    path = tmp_path_factory.mktemp("model") / "oscillator.py"
    path.write_text(
        "import sympy as sp\n"
        "from kalman.systems.system import ControlSystem\n"
        "q, v, a = sp.symbols('q v a', real=True)\n"
        "omega = sp.Symbol('omega', positive=True)\n"
        "SYSTEM = ControlSystem.from_equations(\n"
        "    'oscillator', {q: v, v: -omega**2 * q + a}, controls=(a,), parameters=(omega,))\n",
        encoding="utf-8",
    )
    return path


def _figures(folder: Path) -> Path:
    """A PDF and a PNG figure drawn with matplotlib (seeded data)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    rng = random.Random(3)
    fig, ax = plt.subplots(figsize=(3, 2))
    ax.plot(range(10), [rng.random() for _ in range(10)])
    fig.savefig(folder / "demo_plot.pdf")
    fig.savefig(folder / "demo_plot.png")
    fig.savefig(folder / "second-plot.png")
    fig.savefig(folder / "bad name.png")  # left out: a space in the name
    plt.close(fig)
    return folder


def _errors(log: Path) -> list[str]:
    return [line for line in log.read_text(errors="replace").splitlines() if line.startswith("!")]


# --------------------------------------------------------------------------- text


@pytest.mark.parametrize(
    ("text", "expected"),
    [("a_b", r"a\_b"), ("50%", r"50\%"), ("x^2", r"x\textasciicircum{}2"), ("#", r"\#"),
     ("&", r"\&"), ("$", r"\$"), ("{}", r"\{\}"), ("\\", r"\textbackslash{}"),
     ("~", r"\textasciitilde{}"), ("θ", r"\ensuremath{\theta}"), ("Δ", r"\ensuremath{\Delta}"),
     ("≈", r"\ensuremath{\approx}"), ("é", r"\'{e}"), ("☃", r"\texttt{[U+2603]}")],
)  # fmt: skip
def test_tex_escape(text, expected):
    """Each special or non-ASCII character becomes its LaTeX text form."""
    assert tex_escape(text) == expected
    assert tex_escape(f"q{text}q") == f"q{expected}q"


def test_tex_escape_leaves_no_special_unescaped():
    """After escaping, no bare _ ^ % & # $ remains, and no raw brace or backslash of the input."""
    out = tex_escape(NASTY["statement"] + NASTY["method"] + NASTY["location"])
    stripped = re.sub(
        r"\\[A-Za-z]+\{[^{}]*\}|\\[A-Za-z]+|\\[_%&#${}]|\\['\"`^~=.]\{\w\}|\{\}", "", out
    )
    assert not re.search(r"[_^%&#$\\]", stripped)
    assert tex_escape("a_b") != "a_b"  # the check would see an unescaped one


def test_registry_formulas_are_typeset():
    """Every printed formula of the registry is safe to typeset as printed."""
    printed = [p for c in load_registry().claims for p in c.printed_latex]
    assert printed and all(is_safe_math(p) for p in printed), [
        p for p in printed if not is_safe_math(p)
    ]


@pytest.mark.parametrize(
    "latex",
    [r"\frac{1}{2", "x}", r"\foo x", "$x$", "50% x", r"\left( x", r"\begin{tabular}{l}x\end{tabular}",
     "#1", r"\begin{aligned} x", r"\end{matrix}", "", r"\label{a} x"],
)  # fmt: skip
def test_unsafe_formulas_are_refused(latex):
    """Unbalanced groups, unknown commands or environments, $ # % are refused."""
    assert not is_safe_math(latex)


# --------------------------------------------------------------------------- layout


def _long_sum(k: int) -> sp.Expr:
    return sum(
        (
            sp.Rational(j + 1, 7) * E ** (j % 3) * sp.cos((j + 1) * TH) * Y ** (j % 2)
            for j in range(k)
        ),
        sp.S.Zero,
    )


def test_long_sum_is_broken_into_lines_that_fit():
    """A long sum is cut into several lines no wider than the budget, which parse back."""
    expr = _long_sum(16)
    lines = display_lines(expr, paper_notation())
    assert len(lines) > 2
    assert all(estimated_width(line) <= LINE_WIDTH for line in lines)
    assert parse_with_sympy(joined(lines), paper_notation()) == sp.expand(expr)
    assert len(display_lines(E + Y, paper_notation())) == 1  # a short one stays on one line


def test_cut_inside_parentheses_closes_and_reopens_them():
    """A cut inside \\left( .. \\right) closes with \\right. and reopens with \\left. (balanced)."""
    expr = (E + 1) ** 2 * _long_sum(14) * U
    lines = display_lines(expr, paper_notation())
    assert len(lines) > 2
    assert any(r"\right." in line for line in lines) and any(r"\left." in line for line in lines)
    for line in lines:
        assert line.count(r"\left") == line.count(r"\right")
    parsed = parse_with_sympy(joined(lines), paper_notation())
    assert sp.expand(parsed - expr) == 0
    flipped = joined(lines).replace(" + ", " - ", 1)
    assert sp.expand(parse_with_sympy(flipped, paper_notation()) - expr) != 0


def test_long_quotient_becomes_a_product():
    """A quotient with long numerator and denominator is written (N) (D)^{-1} and parses back."""
    expr = _long_sum(14) / (_long_sum(10).subs(Y, U) + 3)
    lines = display_lines(expr, paper_notation())
    text = joined(lines)
    assert r"\right)^{-1}" in text
    assert all(estimated_width(line) <= LINE_WIDTH for line in lines)
    same = lambda a, b: a == b or sp.cancel(sp.together(a - b)) == 0  # noqa: E731
    assert same(parse_printed(text, paper_notation()), expr)
    assert not same(parse_printed(text.replace("^{-1}", "^{-2}"), paper_notation()), expr)


def test_break_lines_keeps_short_text_and_matrices_whole():
    """A short formula is one line; nothing inside a matrix environment is cut."""
    assert break_lines("x + y") == ("x + y",)
    matrix = r"\left[\begin{matrix}" + " + ".join(["x"] * 60) + r"\end{matrix}\right]"
    assert break_lines(matrix, 20) == (matrix,)


def test_wide_matrix_is_shown_by_its_nonzero_entries():
    """A matrix too wide for a line is shown entry by entry, zeros left out and named."""
    wide = sp.ImmutableMatrix([[_long_sum(6), 0], [0, _long_sum(7).subs(Y, U)]])
    shown = displayed_equations(wide, paper_notation(), "eq:w")
    assert [eq.caption for eq in shown] == ["entry (1, 1)", "entry (2, 2)"]
    assert [eq.label for eq in shown] == ["eq:w:1-1", "eq:w:2-2"]
    narrow = sp.ImmutableMatrix([[E, 0], [0, Y]])
    (whole,) = displayed_equations(narrow, paper_notation(), "eq:n")
    assert whole.caption == "" and parse_printed(whole.lines[0], paper_notation()) == narrow


# --------------------------------------------------------------------------- document


def test_document_is_deterministic_and_undated(shear_groups, subset_claims):
    """Building twice gives the same text; it has no date and every equation appears in it."""
    a = build_document(shear_groups, subset_claims)
    b = build_document(shear_groups, subset_claims)
    assert a == b
    assert r"\today" not in a and r"\date{}" in a
    for _, eq in iter_equations(shear_groups):
        assert render_equation(eq) in a
    assert build_document(shear_groups, subset_claims[:1]) != a


def test_document_lists_skipped_quantities():
    """A quantity that does not apply appears in the document with its reason."""
    skipped = Skipped(
        "demo-kalman-det", "det(B | B1)", "needs exactly one control, the system has 2"
    )
    text = build_document([("demo", [skipped])], [])
    assert r"demo-\kb{}kalman-\kb{}det" in text and "needs exactly one control" in text


def test_printed_beside_derived_with_verdict(subset_claims):
    """Each claim shows its verdict, its printed formulas as printed, and its derived expression."""
    text = build_document([], subset_claims, notation=paper_notation())
    for claim in subset_claims:
        assert rf"\item[Verdict] \textbf{{{tex_escape(claim['verdict'])}}}" in text
        for printed in claim["printed_latex"]:
            assert display_printed(printed) in text  # as printed, at full size
    delta = next(c for c in subset_claims if c["id"] == "kalman-det-full")
    assert r"\label{eq:claim:kalman-det-full}" in text and delta["verdict"] == "refuted"


@needs_pdflatex
def test_document_compiles_with_pdflatex(tmp_path, shear_groups, subset_claims):
    """The document (records, claims with nasty text, figures) compiles with no LaTeX error."""
    figures = find_figures(_figures(tmp_path / "figures"), tmp_path)
    assert [f.name for f in figures] == ["demo_plot", "second-plot"]
    assert figures[0].path == "figures/demo_plot.pdf"  # PDF preferred, relative to the .tex
    tex = tmp_path / "doc.tex"
    tex.write_text(build_document(shear_groups, [*subset_claims, NASTY], figures), encoding="utf-8")
    pdf = compile_pdf(tex)
    assert pdf == tmp_path / "doc.pdf" and pdf.read_bytes().startswith(b"%PDF")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["doc.pdf", "doc.tex", "figures"]
    first = pdf.read_bytes()
    assert compile_pdf(tex).read_bytes() == first  # no date or random id in the PDF


@needs_pdflatex
def test_latex_error_gives_the_first_bang_line(tmp_path):
    """A LaTeX error raises LatexCompileError with the log's first '!' line; no PDF is left."""
    tex = tmp_path / "bad.tex"
    tex.write_text("\\documentclass{article}\n\\begin{document}\n\\nosuchmacro\n\\end{document}\n")
    with pytest.raises(LatexCompileError, match=r"! Undefined control sequence\. \(line 3\)"):
        compile_pdf(tex)
    assert not (tmp_path / "bad.pdf").exists()
    good = tmp_path / "good.tex"
    good.write_text("\\documentclass{article}\n\\begin{document}\nx\n\\end{document}\n")
    assert compile_pdf(good).is_file()


def test_report_is_validated(tmp_path, report_file):
    """read_report accepts a real report and refuses a missing, invalid or foreign file."""
    assert [c["id"] for c in read_report(report_file)] == list(SUBSET)
    bad = tmp_path / "bad.json"
    cases = {
        "no such file": None,
        "not valid JSON": "{",
        "schema 1": json.dumps({"schema": 2, "claims": []}),
        "needs 'location'": json.dumps({"schema": 1, "claims": [{"id": "a"}]}),
    }
    for message, content in cases.items():
        if content is not None:
            bad.write_text(content, encoding="utf-8")
        path = bad if content is not None else tmp_path / "absent.json"
        with pytest.raises(KalmanError, match=message):
            read_report(path)


# --------------------------------------------------------------------------- CLI


@needs_pdflatex
def test_cli_writes_tex_and_pdf(tmp_path, model_file, report_file, capsys):
    """`kalman latex --model --report --figures --pdf` writes both files, deterministically."""
    figures = _figures(tmp_path / "figs")
    out = tmp_path / "out" / "doc.tex"
    out.parent.mkdir()
    args = ["latex", "--model", str(model_file), "--report", str(report_file), "--figures",
            str(figures), "--out", str(out)]  # fmt: skip
    assert main([*args, "--pdf"]) == 0
    assert (tmp_path / "out" / "doc.pdf").is_file()
    first = out.read_text(encoding="utf-8")
    assert "../figs/demo_plot.pdf" in first and "oscillator-kalman-det" in first.replace(
        r"\kb{}", ""
    )
    assert main(args) == 0
    assert out.read_text(encoding="utf-8") == first
    assert "wrote doc.pdf" in capsys.readouterr().out


@needs_pdflatex
def test_cli_latex_error_exits_2(tmp_path, model_file, subset_claims, capsys):
    """A formula that passes the screen but breaks LaTeX: one-line pdflatex error, exit 2."""
    broken = dict(subset_claims[0], printed_latex=[r"\frac{1}"])
    report = tmp_path / "r.json"
    report.write_text(json.dumps({"schema": 1, "claims": [broken]}), encoding="utf-8")
    out = tmp_path / "doc.tex"
    code = main(["latex", "--model", str(model_file), "--report", str(report), "--out", str(out),
                 "--pdf", "--figures", str(tmp_path)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and err.startswith("kalman: error: pdflatex:")
    assert "!" in err and not (tmp_path / "doc.pdf").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--report", "{tmp}/absent.json"], "no such file"),
        (["--report", "{tmp}/bad.json"], "not valid JSON"),
        (["--figures", "{tmp}/nowhere"], "no such folder"),
        (["--out", "{tmp}/doc.txt"], "must end in .tex"),
        (["--out", "{tmp}/missing/doc.tex"], "does not exist"),
        (["--model", "{tmp}/absent.py"], "no such file"),
        (["--budget", "0"], "positive number"),
        (["-j", "0"], "at least 1"),
    ],
)
def test_cli_bad_input_exits_2_and_writes_nothing(tmp_path, args, message, report_file, capsys):
    """Each bad argument gives one line on stderr, exit status 2, and no file written."""
    (tmp_path / "bad.json").write_text("{", encoding="utf-8")
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    base = ["latex", "--report", str(report_file), "--out", str(tmp_path / "doc.tex")]
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([*base, *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.slow
@needs_pdflatex
def test_full_document_compiles(tmp_path, registry_results, shared_derivations):
    """The whole document (built-in flows, paper's records, every claim) compiles (CI).

    The verdicts come from the session's run of the whole registry, as a report: the records
    read from it are those `kalman latex` computes without one (``claim_records``).
    """
    report = tmp_path / "report.json"
    report.write_text(render_json(registry_results), encoding="utf-8")
    assert read_report(report) == [result_record(r, timings=False) for r in registry_results]
    out = tmp_path / "kalman.tex"
    figures = ["--figures", str(tmp_path)]
    assert main(["latex", "--out", str(out), "--pdf", *figures, "--report", str(report)]) == 0
    assert (tmp_path / "kalman.pdf").read_bytes().startswith(b"%PDF")
    text = out.read_text(encoding="utf-8")
    assert text.count("\\begin{equation}") + text.count("\\begin{multline}") > 80


def test_records_of_the_document_are_the_derived_ones(shear_groups):
    """The document's equations come from the Derived records of derive_system (no drift)."""
    equations = iter_equations(shear_groups)
    names = {record.name for record, _ in equations}
    expected = {e.name for _, es in shear_groups for e in es if isinstance(e, Derived)}
    assert names == expected


# --------------------------------------------------------------------------- a referee's document


def test_wide_quotient_is_broken_inside_its_numerator():
    """A quotient too wide for a line is written \\frac{1}{D} N, cut at N's operators, and every
    line fits (the fraction bar itself cannot be cut)."""
    expr = _long_sum(14) / (12 * (E + 1))
    lines = equation_lines(expr, paper_notation())
    assert len(lines) > 1 and lines[0].startswith(r"\frac{1}{")
    assert all(estimated_width(line) <= LINE_WIDTH for line in lines)
    assert sp.cancel(parse_printed(joined(lines), paper_notation()) - expr) == 0


def test_a_cut_prefers_the_outer_level():
    """Two bracketed terms that each fit are cut at the + between them, never inside a bracket."""
    a, b = _long_sum(3), _long_sum(3).subs(Y, U)
    expr = sp.Mul(E + 1, a, evaluate=False) + sp.Mul(E - 1, b, evaluate=False)
    lines = break_lines(display_lines(expr, paper_notation(), 10_000)[0], 50)
    assert len(lines) == 2 and not any(r"\right." in line for line in lines)


def test_each_record_is_introduced_by_a_sentence_with_its_provenance_in_the_appendix(
    shear_groups,
):
    """A sentence of mathematics before each equation (no 'Record X, from Y'), the record and
    derivation in the appendix table, assumptions typeset (no Ne(...), no u_bar)."""
    text = build_document(shear_groups, [], notation=paper_notation())
    assert "Record spheroid" not in text
    singular = next(e for e in shear_groups[0][1] if e.name.endswith("singular-control"))
    assert r"the singular control, from $\{\{H_1, H_0\}, H_1\}\, u" in singular.sentence_latex
    assert singular.sentence_latex in text
    appendix = text[text.index(r"\section{Provenance") :]
    assert r"\eqref{eq:spheroid-shear-singular-control}" in appendix
    assert r"kalman.\kb{}analysis.\kb{}singular.\kb{}singular\_\kb{}feedback" in appendix
    body = text[: text.index(r"\section{Provenance")]
    assert "Ne(" not in body and r"\neq 0" in body and "u\\_bar" not in body
    assert r"B_{n-1}" in body  # subscripts survive in titles


def test_errata_print_the_correction_in_the_printed_tokens():
    """The corrected formula uses the paper's \\bar{\\theta} where the paper prints it."""
    from kalman.checks.notation import NOTATION as READING
    from kalman.export.errata import corrected_formula

    claim = {
        "printed_latex": [r"\Delta = \frac{1}{2} \bar{u} \cos 2 \bar{\theta}"],
        "derived_latex": r"\frac{\bar{u} \cdot {\cos{\left(2 \cdot \theta \right)}}}{4}",
    }
    corrected = corrected_formula(claim, paper_notation(), READING)
    assert corrected.startswith(r"\Delta = ") and r"\bar{\theta}" in corrected
    assert r"\frac{1}{2}" in corrected and corrected.count("=") == 1  # scaled: (1/2) printed


def test_errata_change_the_sign_of_the_printed_formula():
    """A derived expression equal to minus the printed one is shown as the printed one negated."""
    from kalman.checks.notation import NOTATION as READING
    from kalman.export.errata import corrected_formula

    printed = r"\frac{1}{2} (\bar{y}_0 + t \sin \bar{\theta}_0) \cos \bar{\theta}_0"
    claim = {
        "printed_latex": [printed],
        "derived_latex": r"- \frac{t \cdot {\sin{\left(2 \cdot \bar{\theta}_0 \right)}}}{4}"
        r" - \frac{\bar{y}_0 \cdot {\cos{\left(\bar{\theta}_0 \right)}}}{2}",
    }
    assert corrected_formula(claim, paper_notation(), READING) == f"-{printed}"
    claim["derived_latex"] = r"\bar{y}_0"  # not a multiple: printed in full
    assert corrected_formula(claim, paper_notation(), READING) == r"\bar{y}_0"


def test_witness_has_six_significant_digits(subset_claims):
    """The document's witnesses are typeset with 6 significant digits (exact ones in the JSON)."""
    text = errata_section(subset_claims, paper_notation())
    assert "$-2.24023$" in text and "0.457238" in text
    assert "2.2402262771414765931117681429027" not in text


@needs_pdflatex
def test_contents_page_numbers_are_final(tmp_path, shear_groups, subset_claims):
    """pdflatex runs until the .aux settles (the contents page itself moves the page numbers
    once, so two runs were not enough): one more run changes nothing."""
    from kalman.export.pdflatex import pdflatex_executable, run_until_stable

    tex = tmp_path / "doc.tex"
    tex.write_text(build_document(shear_groups, subset_claims), encoding="utf-8")
    out = tmp_path / "build"
    out.mkdir()
    runs = run_until_stable(tex, out)
    assert 2 <= runs <= 5  # a run that changes nothing in the .aux ends the loop
    aux = (out / "doc.aux").read_bytes()
    subprocess = pytest.importorskip("subprocess")
    subprocess.run(
        [pdflatex_executable(), "-interaction=nonstopmode", f"-output-directory={out}", tex.name],
        cwd=tmp_path, stdout=subprocess.DEVNULL, check=True,
    )  # fmt: skip
    assert (out / "doc.aux").read_bytes() == aux


def test_no_latex_source_is_printed_as_text(subset_claims):
    """A refuted reason's closing 'derived: <LaTeX>' names the displayed formula (claims and
    errata), and LaTeX written in a report's prose is typeset: no escaped backslash anywhere."""
    text = build_document([], subset_claims, notation=paper_notation())
    assert "derived: as displayed above" in text
    assert "derived: the corrected formula above" in text
    assert "textbackslash" not in text
