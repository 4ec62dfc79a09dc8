r"""LaTeX text for the document: escaping, breakable names, and printed formulas that compile.

Why apart from the document: the claims, errata and derivations sections all
write text taken from reports and records into LaTeX, and must never produce
a file that does not compile.  :func:`tex_escape` turns any text into plain
ASCII LaTeX; :func:`is_safe_math` accepts a formula only if the document's
preamble can typeset it (known commands and environments, balanced groups),
and :func:`fitted` shows any other formula as source text instead.
"""

from __future__ import annotations

import re
import unicodedata

__all__ = ["breakable", "code", "fitted", "is_safe_math", "tex_escape", "tex_label"]

# --------------------------------------------------------------------------- text

_ESCAPES = {
    "\\": r"\textbackslash{}", "{": r"\{", "}": r"\}", "$": r"\$", "&": r"\&", "%": r"\%",
    "#": r"\#", "_": r"\_", "^": r"\textasciicircum{}", "~": r"\textasciitilde{}",
    "<": r"\textless{}", ">": r"\textgreater{}", "|": r"\textbar{}",
}  # fmt: skip
_UNICODE = {
    "\u2212": r"\ensuremath{-}", "\u2013": "--", "\u2014": "---", "\u2018": "`", "\u2019": "'",
    "\u201c": "``", "\u201d": "''", "\u2026": r"\ldots{}", "\u2248": r"\ensuremath{\approx}",
    "\u2264": r"\ensuremath{\leq}", "\u2265": r"\ensuremath{\geq}", "\u2260": r"\ensuremath{\neq}",
    "\u2192": r"\ensuremath{\to}", "\u2190": r"\ensuremath{\leftarrow}",
    "\u221e": r"\ensuremath{\infty}", "\u00b7": r"\ensuremath{\cdot}", "\u221a": r"\ensuremath{\surd}",
    "\u2208": r"\ensuremath{\in}", "\u00b1": r"\ensuremath{\pm}", "\u00d7": r"\ensuremath{\times}",
    "\u2032": r"\ensuremath{'}", "\u2202": r"\ensuremath{\partial}", "\u2207": r"\ensuremath{\nabla}",
    "\u00b0": r"\ensuremath{^\circ}", "\u00b5": r"\ensuremath{\mu}", "\u00a0": "~", "\u00a7": r"\S{}", "\u00b6": r"\P{}",
}  # fmt: skip
_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lamda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega",
}  # fmt: skip
_UPPER_GREEK = {"gamma", "delta", "theta", "lamda", "xi", "pi", "sigma", "upsilon", "phi", "psi",
                "omega"}  # fmt: skip


def _greek(char: str) -> str | None:
    name = unicodedata.name(char, "")
    match = re.fullmatch(r"GREEK (SMALL|CAPITAL) LETTER ([A-Z]+)", name)
    if not match:
        return None
    letter = match.group(2).lower()
    if letter not in _GREEK or (match.group(1) == "CAPITAL" and letter not in _UPPER_GREEK):
        return None
    letter = "lambda" if letter == "lamda" else letter
    return rf"\ensuremath{{\{letter.capitalize() if match.group(1) == 'CAPITAL' else letter}}}"


ACCENTS = {
    "\u0300": "`", "\u0301": "'", "\u0302": "^", "\u0303": "~", "\u0308": '"', "\u030a": "r",
    "\u0327": "c", "\u030c": "v", "\u0304": "=", "\u0306": "u", "\u0307": ".", "\u030b": "H",
}  # fmt: skip
_LETTERS = {"\u00df": r"\ss{}", "\u00e6": r"\ae{}", "\u00c6": r"\AE{}", "\u00f8": r"\o{}",
            "\u00d8": r"\O{}", "\u0153": r"\oe{}", "\u0152": r"\OE{}", "\u0142": r"\l{}",
            "\u0141": r"\L{}", "\u0131": r"\i{}"}  # fmt: skip


def _accented(char: str) -> str | None:
    """``é`` as ``\\'{e}``: an ASCII letter with accents LaTeX's default fonts have."""
    base, *marks = unicodedata.normalize("NFD", char)
    if not ("a" <= base.lower() <= "z") or not marks or any(m not in ACCENTS for m in marks):
        return None
    out = "i" if base == "i" and marks else base
    out = r"\i{}" if out == "i" else out
    for mark in marks:
        out = f"\\{ACCENTS[mark]}{{{out}}}"
    return out


def tex_escape(text: object) -> str:
    """``text`` as LaTeX text in plain ASCII, for the document's default (OT1) fonts.

    ASCII specials (``\\ { } $ & % # _ ^ ~ < > |``) are escaped; accented Latin
    letters become accent commands (``é`` is ``\\'{e}``); Greek letters and
    common symbols (``≈ ≤ → −``...) become math; anything else is written
    ``[U+XXXX]``.
    """
    out = []
    for char in str(text):
        if char in _ESCAPES:
            out.append(_ESCAPES[char])
        elif char in "\n\t\r":
            out.append(" ")
        elif " " <= char <= "~":
            out.append(char)
        elif char in _UNICODE:
            out.append(_UNICODE[char])
        elif char in _LETTERS:
            out.append(_LETTERS[char])
        elif (greek := _greek(char)) is not None:
            out.append(greek)
        elif (accented := _accented(char)) is not None:
            out.append(accented)
        elif unicodedata.category(char).startswith("C"):
            continue
        else:
            out.append(rf"\texttt{{[U+{ord(char):04X}]}}")
    return "".join(out)


_BREAK_AFTER = re.compile(r"(?<=[-_.,*/(=+])(?=\S)")


def breakable(text: object) -> str:
    """Escaped text that may also break after ``_ - . , * / ( = +`` (formulas, long names)."""
    return r"\kb{}".join(tex_escape(piece) for piece in _BREAK_AFTER.split(str(text)))


def code(text: object) -> str:
    """``\\texttt`` of escaped text, breakable like :func:`_breakable`."""
    return rf"\texttt{{{breakable(text)}}}"


def tex_label(text: str) -> str:
    """``text`` with every character LaTeX labels dislike replaced by ``-``."""
    return re.sub(r"[^A-Za-z0-9:.-]", "-", text)


# --------------------------------------------------------------------------- printed formulas

_GREEK_COMMANDS = {
    *_GREEK - {"lamda"}, "lambda", "varepsilon", "vartheta", "varphi", "varrho", "varsigma",
    "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi", "Omega",
}  # fmt: skip
_SAFE_COMMANDS = _GREEK_COMMANDS | {
    "sin", "cos", "tan", "cot", "sec", "csc", "arcsin", "arccos", "arctan", "sinh", "cosh",
    "tanh", "exp", "ln", "log", "lim", "max", "min", "sup", "inf", "det", "Re", "Im",
    "frac", "dfrac", "tfrac", "sqrt", "cdot", "times", "div", "pm", "mp", "cdots", "ldots",
    "dots", "vdots", "ddots", "sum", "prod", "int", "iint", "oint", "partial", "nabla",
    "infty", "to", "rightarrow", "leftarrow", "Rightarrow", "Leftarrow", "leftrightarrow",
    "mapsto", "approx", "sim", "simeq", "equiv", "propto", "neq", "ne", "leq", "le", "geq",
    "ge", "leqslant", "geqslant", "ll", "gg", "in", "notin", "subset", "subseteq", "cup",
    "cap", "setminus", "forall", "exists", "wedge", "vee", "land", "lor", "neg", "star",
    "ast", "circ", "bullet", "prime", "top", "intercal", "perp", "parallel", "mid", "colon",
    "ell", "hbar", "not", "left", "right", "big", "Big", "bigg", "Bigg", "bigl", "bigr",
    "Bigl", "Bigr", "biggl", "biggr", "langle", "rangle", "lbrace", "rbrace", "lvert",
    "rvert", "vert", "Vert", "lfloor", "rfloor", "lceil", "rceil", "bar", "vec", "dot",
    "ddot", "hat", "tilde", "check", "breve", "acute", "grave", "widehat", "widetilde",
    "overline", "underline", "mathrm", "mathbf", "mathit", "mathsf", "mathcal", "mathbb",
    "mathfrak", "bm", "boldsymbol", "text", "textrm", "textit", "textbf", "operatorname",
    "mathop", "quad", "qquad", "displaystyle", "textstyle", "limits", "nolimits", "begin",
    "end", "intd", "SI", "si", "per", "second", "metre", "meter", "micro", "milli", "nano",
    "kilo", "degree", "hertz", "percent",
}  # fmt: skip
_SAFE_ENVIRONMENTS = {"array", "matrix", "pmatrix", "bmatrix", "Bmatrix", "vmatrix", "Vmatrix",
                      "cases", "aligned", "gathered"}  # fmt: skip
_COMMAND_RE = re.compile(r"\\([A-Za-z]+)|\\(.)", re.DOTALL)


def is_safe_math(latex: str) -> bool:
    r"""Whether ``latex`` can be typeset in math mode by the document's preamble.

    Every command and environment must be known (standard math, ``amsmath``,
    ``siunitx`` units, the paper's ``\intd``), braces, ``\left``/``\right``
    and ``\begin``/``\end`` balanced, and ``$``, ``#`` or an unescaped ``%``
    absent.
    """
    if not isinstance(latex, str) or not latex.strip():
        return False
    depth, environments = 0, []
    left = right = 0
    i = 0
    while i < len(latex):
        char = latex[i]
        if char == "\\":
            match = _COMMAND_RE.match(latex, i)
            if match is None:
                return False
            name, symbol = match.groups()
            i = match.end()
            if symbol is not None:
                if symbol not in "{}|,;:! \\%&_^#$":
                    return False
                continue
            if name not in _SAFE_COMMANDS:
                return False
            left += name == "left"
            right += name == "right"
            if name in ("begin", "end"):
                env = re.match(r"\s*\{([A-Za-z]+)\}", latex[i:])
                if env is None or env.group(1) not in _SAFE_ENVIRONMENTS:
                    return False
                i += env.end()
                if name == "begin":
                    environments.append(env.group(1))
                elif not environments or environments.pop() != env.group(1):
                    return False
            continue
        if char in "$#%" or not " " <= char <= "~" and char not in "\n\t":
            return False
        if char == "{":
            depth += 1
        elif char == "}":
            depth -= 1
            if depth < 0:
                return False
        i += 1
    return depth == 0 and not environments and left == right


def fitted(latex: str) -> str:
    """A printed formula, typeset as printed, shrunk to the line width if wider."""
    if not is_safe_math(latex):
        return rf"\begin{{quote}}\small {code(latex)} \emph{{(source shown: not typeset)}}\end{{quote}}"
    return (
        "\\begin{fitmath}\n\\begin{aligned}\n" + latex.strip() + "\n\\end{aligned}\n\\end{fitmath}"
    )
