r"""LaTeX as a paper prints it: ``u y + \cos\theta``, ``\frac{u}{2}\left(E\cos 2\theta - 1\right)``.

Why a second style: :func:`kalman.latex.printer.to_latex` prints the strict
form SymPy's Lark parser also reads (``u \cdot y + {\cos{\left(\theta
\right)}}``), which machines exchange (the JSON report and records) but no
author would paste.  The paper style juxtaposes factors, writes a function of
one symbol or of an integer multiple of one without parentheses
(``\cos 2\theta``, ``\sin^{2}\theta``), puts a numeric fraction in front of a
bracketed sum (``\frac{u}{2}\left(...\right)``), prints the notation's
tokens, and picks the shortest of a few equal forms (as derived, factored,
trigonometrically simplified and factored).

Every output is read back with the project's own parser
(:func:`kalman.latex.parser.parse_printed`, which follows these very
conventions) and compared with the expression; a form that does not read back
to an equal expression is never printed, and when none does the strict form
is returned (:attr:`PaperLatex.style` says which).

Choosing the form costs trigonometric simplification and a parse per candidate,
and a document prints the same expression several times (its record, its
equations, its assumptions), so :func:`paper_latex` remembers its answers: per
process (a bounded memo), and in the current run's derivation cache where one is
open (:func:`kalman.runtime.derivation_cache.run_cached`), so the worker
processes of a run choose each form once.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp
from sympy.printing.latex import LatexPrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.simplify.fu import TR8

from kalman.errors import KalmanError
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.plain_text import sympy_value
from kalman.latex.printer import to_latex
from kalman.runtime.derivation_cache import run_cached
from kalman.systems.canonical import zero_in_normal_form
from kalman.systems.intervals import certainly_nonzero

__all__ = ["PaperLatex", "math_title", "paper_latex", "reads_back", "to_paper_latex"]

#: functions written without parentheses around a simple argument (``\cos 2\theta``)
_BARE = frozenset({"sin", "cos", "tan", "cot", "sec", "csc"})

#: candidate forms tried, in order (the first of the shortest wins, so the output is stable)
_TRIG_LIMIT = 120  # count_ops above which trigsimp is not tried (it can be slow)


class _PaperPrinter(LatexPrinter):
    """SymPy's LaTeX printer with juxtaposed factors and bare trigonometric arguments."""

    def _simple_argument(self, arg: sp.Expr) -> str | None:
        """``\\theta`` or ``2\\theta`` for a symbol or an integer multiple of one, else ``None``."""
        if isinstance(arg, sp.Symbol):
            return self._print(arg)
        c, rest = arg.as_coeff_Mul()
        if c.is_Integer and c > 1 and isinstance(rest, sp.Symbol):
            return f"{int(c)}{self._print(rest)}"
        return None

    def _print_Function(self, expr: sp.Function, exp: str | None = None) -> str:
        name = type(expr).__name__
        if name in _BARE and len(expr.args) == 1:
            arg = self._simple_argument(expr.args[0])
            if arg is not None:
                head = rf"\{name}" if exp is None else rf"\{name}^{{{exp}}}"
                return f"{head}{'' if arg.startswith(chr(92)) else ' '}{arg}"
        return super()._print_Function(expr, exp)

    def _print_exp(self, expr: sp.Expr, exp: str | None = None) -> str:
        # the letter e is the eccentricity in the paper; the exponential is \exp
        inner = rf"\exp\left({self._print(expr.args[0])}\right)"
        return inner if exp is None else rf"{inner}^{{{exp}}}"

    def _print_Exp1(self, expr: sp.Expr) -> str:
        return r"\exp\left(1\right)"

    def _is_function(self, factor: sp.Expr) -> bool:
        base = factor.base if factor.is_Pow else factor
        return isinstance(base, sp.Function)

    def _print_Mul(self, expr: sp.Mul) -> str:
        c, rest = expr.as_coeff_Mul()
        factors = list(sp.Mul.make_args(rest))
        if any(f.is_Pow and f.exp.is_negative for f in factors) or not (c.is_Rational and factors):
            return super()._print_Mul(expr)
        sign = "- " if c < 0 else ""
        c = abs(c)
        grouped = [f for f in factors if f.is_Add or (f.is_Pow and f.base.is_Add)]
        functions = [f for f in factors if f not in grouped and self._is_function(f)]
        plain = sorted((f for f in factors if f not in grouped and f not in functions), key=str)
        plain_text = " ".join(self.parenthesize(f, PRECEDENCE["Mul"]) for f in plain)
        tail = [rf"\left({self._print(f)}\right)" if f.is_Add else self._print(f) for f in grouped]
        tail += [self.parenthesize(f, PRECEDENCE["Mul"]) for f in functions]
        if c.q != 1:
            numerator = " ".join(t for t in (str(c.p) if c.p != 1 or not plain_text else "",
                                             plain_text) if t)  # fmt: skip
            head = rf"\frac{{{numerator}}}{{{c.q}}}"
        else:
            head = " ".join(t for t in (str(c.p) if c.p != 1 else "", plain_text) if t)
        return sign + " ".join(t for t in (head, *tail) if t)


@lru_cache(maxsize=64)
def _printer(symbol_names: tuple[tuple[sp.Symbol, str], ...]) -> _PaperPrinter:
    return _PaperPrinter(
        {
            "symbol_names": dict(symbol_names),
            "order": "lex",
            "mat_str": "matrix",
            "mat_delim": "[",
            "inv_trig_style": "full",
            "ln_notation": False,
        }
    )


def _symbol_names(expr: sp.Basic, notation: Notation | None) -> tuple[tuple[sp.Symbol, str], ...]:
    if notation is None:
        return ()
    names = []
    for s in sorted(expr.free_symbols, key=lambda s: (s.name, str(s.assumptions0))):
        try:
            names.append((s, notation.token(s)))
        except KalmanError:
            continue  # printed by SymPy's rules
    return tuple(names)


def _candidates(expr: sp.Expr) -> list[sp.Expr]:
    """Equal forms of ``expr``: as given, factored, in multiple angles or trig-simplified, factored."""
    forms = [expr]
    if isinstance(expr, sp.Expr) and expr.free_symbols:
        forms.append(sp.factor(expr))
        if expr.has(sp.sin, sp.cos) and sp.count_ops(expr) <= _TRIG_LIMIT:
            multiple_angles = TR8(expr)  # powers and products to sines of multiple angles
            forms += [sp.factor(multiple_angles), sp.factor(sp.trigsimp(expr))]
    unique: list[sp.Expr] = []
    for f in forms:
        if f not in unique:
            unique.append(f)
    return unique


def _equal(parsed: object, original: sp.Basic) -> bool:
    if isinstance(original, sp.MatrixBase):
        return (
            isinstance(parsed, sp.MatrixBase)
            and parsed.shape == original.shape
            and all(_equal(a, b) for a, b in zip(parsed, original, strict=True))
        )
    if isinstance(parsed, sp.MatrixBase) or not isinstance(parsed, sp.Expr):
        return False
    difference = parsed - original
    if difference == 0 or zero_in_normal_form(difference):
        return True
    if certainly_nonzero(difference):
        return False  # proved non-zero at a point: no simplification could give 0
    difference = sp.expand(sp.expand_trig(difference))
    return difference == 0 or sp.simplify(difference) == 0


def reads_back(text: str, original: sp.Basic, notation: Notation | None) -> bool:
    """Whether :func:`parse_printed` reads ``text`` as an expression equal to ``original``."""
    try:
        return _equal(parse_printed(text, notation, max_terms=None), original)
    except KalmanError:
        return False


@dataclass(frozen=True)
class PaperLatex:
    """A formula in the paper style, and how it was checked.

    Attributes
    ----------
    latex : str
        The formula.
    style : str
        ``"paper"``, or ``"strict"`` when no paper-style form read back equal
        (then :attr:`latex` is :func:`kalman.latex.printer.to_latex`'s).
    """

    latex: str
    style: str


def _best(expr: sp.Expr, printer: _PaperPrinter, notation: Notation | None) -> str | None:
    texts = sorted(
        ((printer.doprint(form), k) for k, form in enumerate(_candidates(expr))),
        key=lambda pair: (len(pair[0]), pair[1]),
    )
    for text, _ in texts:
        if reads_back(text, expr, notation):
            return text
    return None


def paper_latex(expr: object, notation: Notation | None = None) -> PaperLatex:
    r"""``expr`` in the paper style, read back with :func:`parse_printed` (see the module).

    Parameters
    ----------
    expr : sympy expression or matrix
    notation : Notation, optional
        Symbol -> token table (a symbol missing from it prints by SymPy's rules).

    Returns
    -------
    PaperLatex
        The shortest paper-style form that reads back equal, or the strict form.

    Examples
    --------
    >>> import sympy as sp
    >>> u, y, th, E = sp.symbols("u y theta E", real=True)
    >>> n = Notation({"u": u, "y": y, r"\theta": th, "E": E})
    >>> paper_latex(u * y + sp.cos(th), n).latex
    'u y + \\cos\\theta'
    >>> paper_latex(u * (E * sp.cos(2 * th) - 1) / 2, n).latex
    '\\frac{u}{2} \\left(E \\cos 2\\theta - 1\\right)'
    """
    if isinstance(expr, sp.MatrixBase):
        original: sp.Basic = sp.ImmutableMatrix(expr)
    else:
        original = sympy_value(expr)
    return _remembered(original, _NotationKey.of(notation))


@dataclass(frozen=True)
class _NotationKey:
    """A notation as a hashable key: its tokens and symbols in order, and its time token."""

    symbols: tuple[tuple[str, sp.Symbol], ...]
    time: str
    notation: Notation | None = field(compare=False, hash=False)

    @classmethod
    def of(cls, notation: Notation | None) -> _NotationKey:
        if notation is None:
            return cls((), "", None)
        return cls(tuple(notation.symbols.items()), notation.time, notation)

    def text(self) -> str:
        """The key as text, for the run's derivation cache."""
        if self.notation is None:
            return "notation none"
        pairs = "\n".join(f"{token} {sp.srepr(symbol)}" for token, symbol in self.symbols)
        return f"notation time {self.time}\n{pairs}"


@lru_cache(maxsize=4096)
def _remembered(original: sp.Basic, key: _NotationKey) -> PaperLatex:
    """:func:`_chosen`, remembered per process and in the run's cache."""
    content = f"{sp.srepr(original)}\n{key.text()}"
    return run_cached("paper-latex", content, lambda: _chosen(original, key))


def _chosen(original: sp.Basic, key: _NotationKey) -> PaperLatex:
    """The shortest paper-style form of ``original`` that reads back equal, else the strict one.

    A matrix's entries are chosen one by one, each remembered as a formula of its own: the
    document typesets a wide matrix entry by entry, and finds them there.
    """
    notation = key.notation
    if isinstance(original, sp.MatrixBase):
        entries = []
        for entry in original:
            chosen = _remembered(entry, key)
            if chosen.style != "paper":
                return PaperLatex(to_latex(original, notation), "strict")
            entries.append(chosen.latex)
        rows = [
            " & ".join(entries[i * original.cols : (i + 1) * original.cols])
            for i in range(original.rows)
        ]
        text = r"\left[\begin{matrix}" + r"\\".join(rows) + r"\end{matrix}\right]"
        if reads_back(text, original, notation):
            return PaperLatex(text, "paper")
        return PaperLatex(to_latex(original, notation), "strict")
    best = _best(original, _printer(_symbol_names(original, notation)), notation)
    if best is None:
        return PaperLatex(to_latex(original, notation), "strict")
    return PaperLatex(best, "paper")


def to_paper_latex(expr: object, notation: Notation | None = None) -> str:
    """The text of :func:`paper_latex`."""
    return paper_latex(expr, notation).latex


# --------------------------------------------------------------------------- titles

#: multi-token phrases of plain-text titles and their mathematics
_PHRASES = (
    ("df/dz", r"\partial f/\partial z"),
    ("df/du", r"\partial f/\partial u"),
    ("dphi/dt", r"\mathrm{d}\phi/\mathrm{d}t"),
    ("int_0^t", r"\int_0^t"),
    ("->", r"\to"),
)

#: single tokens of plain-text titles and their mathematics
_WORDS = {
    "zbar": r"\bar{z}", "u_bar": r"\bar{u}", "theta": r"\theta", "theta_0": r"\theta_0",
    "phi": r"\phi", "phi_0": r"\phi_0", "Omega": r"\Omega", "sigma_e": r"\sigma_e",
    "x_e": "x_e", "y_e": "y_e", "y_0": "y_0", "cos": r"\cos", "tan": r"\tan",
    "det": r"\det", "lim": r"\lim", "sigma_e^2": r"\sigma_e^2",
}  # fmt: skip

_TOKEN = re.compile(r"\\[A-Za-z]+(?:\{[^}]*\})?|[A-Za-z][A-Za-z0-9_^]*|\d+|\s+|.", re.S)
_TEXT_ESCAPES = {"&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_", "{": r"\{",
                 "}": r"\}", "~": r"\~{}", "^": r"\^{}", "\\": r"\textbackslash{}"}  # fmt: skip


def _math_token(token: str) -> str | None:
    """The mathematics of one token of a title, or ``None`` if it is prose."""
    if token.startswith("\x00"):
        return _PHRASES[int(token[1:-1])][1]
    if token in _WORDS:
        return _WORDS[token]
    if re.fullmatch(r"[A-Za-z]", token):
        return token
    match = re.fullmatch(r"([A-Z])_?(\d)", token)
    if match:
        return f"{match.group(1)}_{match.group(2)}"
    if re.fullmatch(r"[A-Za-z]+_[A-Za-z0-9]+", token):
        head, _, sub = token.partition("_")
        return f"{_WORDS.get(head, head)}_{{{sub}}}"
    if token in ("=", "/", "|", "+", "^", "<", ">"):
        return r"\mid" if token == "|" else token
    if token in ("{", "}"):
        return "\\" + token
    return None


def math_title(title: str) -> str:
    r"""A plain-text record title with its mathematics typeset (``$...$``), prose left as text.

    Examples
    --------
    >>> math_title("A = df/dz at (zbar, u_bar)")
    '$A = \\partial f/\\partial z$ at $(\\bar{z}, \\bar{u})$'
    >>> math_title("switching function H1")
    'switching function $H_1$'
    """
    text = title
    for k, (phrase, _) in enumerate(_PHRASES):
        text = text.replace(phrase, f"\x00{k}\x00")
    tokens = re.findall(r"\x00\d+\x00|" + _TOKEN.pattern, text, flags=re.S)
    kinds: list[str] = []  # "m" mathematics, "t" prose, "n" neutral (spaces, brackets, ...)
    for t in tokens:
        if t.isspace() or t in ",:()[]-":
            kinds.append("n")
        elif t.isdigit():  # a number belongs to what precedes it ("rank 2", "u = 0")
            kinds.append(next((k for k in reversed(kinds) if k != "n"), "t"))
        else:
            kinds.append("m" if t != "a" and _math_token(t) is not None else "t")
    resolved = list(kinds)
    for i, kind in enumerate(kinds):
        if kind != "n":
            continue
        before = next((k for k in reversed(kinds[:i]) if k != "n"), "t")
        after = next((k for k in kinds[i + 1 :] if k != "n"), "t")
        resolved[i] = "m" if before == after == "m" or (after == "m" and tokens[i] in "([") else (
            "m" if before == "m" and tokens[i] in ")]" else "t"
        )  # fmt: skip
    out, run, mode = [], [], None
    for t, kind in zip(tokens, resolved):
        if kind != mode and run:
            out.append(_emit(run, mode))
            run = []
        mode = kind
        run.append(t)
    if run:
        out.append(_emit(run, mode))
    return "".join(out)


def _emit(run: list[str], mode: str | None) -> str:
    if mode == "m":
        body = "".join(_math_token(t) or t for t in run)
        stripped = body.strip()
        lead = body[: len(body) - len(body.lstrip())]
        trail = body[len(body.rstrip()) :]
        return f"{lead}${stripped}${trail}" if stripped else body
    return "".join(_TEXT_ESCAPES.get(ch, ch) for t in run for ch in t)
