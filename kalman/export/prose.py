r"""Prose with ASCII mathematics, typeset: ``u_bar != 0 and 0 <= E < 1`` as $\bar{u} \neq 0$ ...

Reports, claims and captions are written in plain text for terminals and JSON
(``u_bar != 0``, ``theta_0 = pi/2``, ``|u| <= 1``).  In the LaTeX document the
same sentences should read as a paper's: :func:`prose_latex` finds the
mathematics in a sentence and typesets it, leaving the words as text.

What is mathematics
-------------------
A *math word* is a single letter (but not the articles ``a``, ``A`` and the
pronoun ``I`` unless an operator touches them), a Greek letter's name
(``theta``, ``Delta``), ``pi``, ``sqrt``, ``sin``, ``cos`` and the like, a
letter with digits (``B1`` is :math:`B_1`), a math word with subscripts
(``theta_0``, ``sigma_e``, ``B_{n-1}``, ``u_bar`` is :math:`\bar{u}`), or the
name of a symbol of the given :class:`~kalman.latex.notation.Notation`, which
then prints with its token.  Operators (``= != <= >= < > + - * / ^ |``) and
numbers join the math words next to them into one formula; words, commas
between words and TeX labels (a prefix such as ``eq``, a colon, a name) stay text.  Every formula is
checked with :func:`kalman.latex.tex_text.is_safe_math` before it is used;
one that is not safe is written as escaped text, so the document always
compiles.
"""

from __future__ import annotations

import re
import unicodedata

from kalman.latex.notation import Notation
from kalman.latex.tex_text import breakable, code, is_safe_math, tex_escape

__all__ = ["prose_latex", "reason_latex", "rounded", "significant", "tex_spans"]

_GREEK = {
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Upsilon", "Phi", "Psi",
    "Omega", "varepsilon", "vartheta", "varphi",
}  # fmt: skip
#: functions and constants always read as mathematics
_FUNCTIONS = {"sqrt", "Abs", "sin", "cos", "tan", "sinh", "cosh", "tanh", "asinh", "arcsin", "arctan",
              "arccos", "asin", "acos", "atan", "atan2", "exp", "log", "ln", "inf", "oo"}  # fmt: skip
#: read as mathematics only when followed by ``(`` or ``_``
_OPERATORS_NAMED = {"det", "lim", "max", "min", "sup", "mod", "Re", "Im"}
_COMMAND = {"asinh": r"\operatorname{asinh}", "asin": r"\arcsin", "acos": r"\arccos",
            "atan": r"\arctan", "atan2": r"\operatorname{atan2}", "inf": r"\infty",
            "oo": r"\infty", "Abs": r"\operatorname{Abs}", "det": r"\det", "lim": r"\lim",
            "max": r"\max", "min": r"\min", "sup": r"\sup", "mod": r"\bmod",
            "Re": r"\operatorname{Re}", "Im": r"\operatorname{Im}"}  # fmt: skip
_WEAK = {"a", "A", "I"}
#: multi-character operators
_PHRASES = {"!=": r"\neq", "<=": r"\leq", ">=": r"\geq", "->": r"\to", "+-": r"\pm",
            "+/-": r"\pm", "**": "^", "==": "="}  # fmt: skip
_UNICODE_MATH = {"\u2260": r"\neq", "\u2264": r"\leq", "\u2265": r"\geq", "\u2192": r"\to",
                 "\u2248": r"\approx", "\u00b1": r"\pm", "\u00d7": r"\times", "\u00b7": r"\cdot",
                 "\u2212": "-", "\u221e": r"\infty", "\u2208": r"\in"}  # fmt: skip

_LETTER = r"[^\W\d_]"
_TOKEN_RE = re.compile(
    r"(?P<label>\b(?:eq|fig|sec|app|tab|table):[A-Za-z0-9_:.-]*[A-Za-z0-9]|\b(?:e\.g|i\.e|etc)\."
    r"|(?<=[A-Za-z])\(s\)|(?<![\w)*^/])\([A-Za-z]\)(?!\s*[=<>])|\([a-h]-[a-h]\))"
    r"|(?P<code>`[^`]+`|\b[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*){2,}(?:\(\))?"
    r"|\b[A-Za-z_][A-Za-z0-9_-]*(?:/[A-Za-z0-9_.-]+)+\.(?:md|py|toml|json|tex)\b)"
    rf"|(?P<derivative>\bd2?{_LETTER}[^\W_]*(?:_[^\W_]+)*/d[a-z]2?\b)"
    r"|(?P<integral>\bint_(?:\{[^{}]*\}|\w)\^(?:\{[^{}]*\}|\w))"
    r"|(?P<dots>\.\.\.)"
    rf"|(?P<word>{_LETTER}[^\W_]*(?:_(?:\{{[^{{}}$]*\}}|[^\W_]+))*(?:\^\{{[^{{}}$]*\}})?)"
    r"|(?P<number>\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)"
    r"|(?P<op>\+/-|!=|<=|>=|->|\+-|\*\*|==|[=<>+\-*/^|!])"
    r"|(?P<space>\s+)"
    r"|(?P<other>.)",
    re.S,
)
#: words after which a capital letter or a number names a part of a paper, not a symbol
_NAMING = {"Appendix", "Appendices", "Section", "Sections", "Figure", "Figures", "Fig", "Table",
           "Tables", "Eq", "eq", "Part", "Chapter"}  # fmt: skip


def _greek_char(char: str) -> str | None:
    """``\\theta`` for ``θ`` (a Greek letter LaTeX names), else ``None``."""
    match = re.fullmatch(r"GREEK (SMALL|CAPITAL) LETTER ([A-Z]+)", unicodedata.name(char, ""))
    if not match:
        return None
    name = match.group(2).lower().replace("lamda", "lambda")
    name = name if match.group(1) == "SMALL" else name.capitalize()
    return f"\\{name}" if name in _GREEK else None


class _Vocabulary:
    """Which words are mathematics, and how each prints, for one notation."""

    def __init__(self, notation: Notation | None) -> None:
        self.tokens: dict[str, str] = {}
        if notation is not None:
            for token, symbol in notation.symbols.items():
                self.tokens.setdefault(symbol.name, token)

    def head(self, word: str) -> str | None:
        """The LaTeX of a word without subscripts, or ``None`` if it is prose."""
        if word in self.tokens and not re.fullmatch(r"[A-Za-z]{2,}", self.tokens[word]):
            return self.tokens[word]
        if word in _GREEK:
            return f"\\{word}"
        if word in _FUNCTIONS or word in _OPERATORS_NAMED:
            return _COMMAND.get(word, f"\\{word}")
        if re.fullmatch(r"[A-Za-z]", word):
            return word
        if len(word) == 1 and _greek_char(word):
            return _greek_char(word)
        match = re.fullmatch(r"([A-Za-z])bar", word)
        if match:
            return rf"\bar{{{match.group(1)}}}"
        match = re.fullmatch(r"([A-Za-z]|[a-z]+)(\d+)", word)
        if match and (len(match.group(1)) == 1 or match.group(1) in _GREEK):
            head = match.group(1) if len(match.group(1)) == 1 else f"\\{match.group(1)}"
            return f"{head}_{{{match.group(2)}}}"
        return None

    def word(self, word: str) -> str | None:
        """The LaTeX of a whole word (``u_bar``, ``theta_0``, ``B_{n-1}``), or ``None``."""
        if word in self.tokens:
            return self.tokens[word]
        power = ""
        if "^{" in word:
            word, _, rest = word.partition("^{")
            power = f"^{{{rest[:-1]}}}"
        head, *subs = re.findall(r"\{[^{}]*\}|[^_]+", word)
        out = self.head(head)
        if out is None:
            return None
        subscripted = "_" in out  # a second subscript (theta_of_phase): a name, not mathematics
        for sub in subs:
            if sub == "bar":
                out = rf"\bar{{{out}}}"
                subscripted = False  # \bar{x_{1}}_0 is one subscript on the barred symbol
            elif sub in ("dot", "ddot", "hat", "tilde"):
                out = rf"\{sub}{{{out}}}"
                subscripted = False
            elif subscripted:
                return None
            elif sub.startswith("{"):
                subscripted = True
                out = f"{out}_{{{_inner(sub[1:-1], self)}}}"
            else:
                subscripted = True
                inner = self.head(sub) if len(sub) > 1 and sub in _GREEK else sub
                out = f"{out}_{{{inner}}}"
        return out + power


def _inner(text: str, vocabulary: _Vocabulary) -> str:
    """A subscript's text, its words printed as mathematics."""
    return "".join(
        vocabulary.word(m.group()) or m.group() if m.lastgroup == "word" else m.group()
        for m in _TOKEN_RE.finditer(text)
    )


def _tokens(text: str) -> list[tuple[str, str]]:
    return [(m.lastgroup or "other", m.group()) for m in _TOKEN_RE.finditer(text)]


_PUNCTUATION = set(",;:.?!'\"")
_BRACKETS = {"(": ")", "[": "]", "{": "}"}


def _classify(tokens: list[tuple[str, str]], vocabulary: _Vocabulary) -> list[str]:
    """``m`` math word, ``o`` operator, ``d`` number, ``n`` neutral, ``t`` text, per token."""
    kinds = []
    for k, (kind, tok) in enumerate(tokens):
        before = tokens[k - 1][1] if k > 0 else " "
        following = tokens[k + 1][1] if k + 1 < len(tokens) else ""
        named = k > 1 and tokens[k - 1][0] == "space" and tokens[k - 2][1] in _NAMING
        if kind == "word":
            hyphen = before in ("-", "/") and k > 1 and tokens[k - 2][1][-1:].isalpha()
            unit = (
                tok == "s"
                and k > 1
                and tokens[k - 1][0] == "space"
                and tokens[k - 2][0] == "number"
            )
            glued = before[-1:].isalpha() or before in ("'", "\u2019") or hyphen or following == "'"
            if named or glued or unit:
                kinds.append("t")
            elif tok in _OPERATORS_NAMED:
                kinds.append("m" if following in ("(", "_") else "t")
            elif tok in _WEAK:
                kinds.append("w")
            else:
                kinds.append("m" if vocabulary.word(tok) is not None else "t")
        elif kind in ("integral", "dots"):
            kinds.append("m")
        elif kind == "derivative":
            kinds.append(
                "m" if vocabulary.word(tok[1:].split("/")[0].lstrip("2")) is not None else "t"
            )
        elif kind == "number":
            exponent = "e" in tok.lower()
            kinds.append("t" if named else "m" if exponent else "d")
        elif kind == "op":
            kinds.append("o")
        elif kind == "space" or tok in "()[]{}":
            kinds.append("n")
        elif kind == "other" and (tok in _UNICODE_MATH or _greek_char(tok)):
            kinds.append("m")
        elif kind == "other" and tok == ",":
            kinds.append("," if following == " " else "n")
        else:
            kinds.append("t")
    # a weak word (a, A, I) is mathematics only when an operator touches it, or when it
    # opens a list of mathematics, "(a, b, c)"
    for k, kind in enumerate(kinds):
        if kind != "w":
            continue
        near = [j for j in (k - 1, k + 1, k - 2, k + 2) if 0 <= j < len(kinds)]
        touching = any(
            kinds[j] == "o"
            and all(tokens[i][0] == "space" for i in range(min(j, k) + 1, max(j, k)))
            for j in near
        )
        listed = (
            k > 0 and tokens[k - 1][1] == "(" and k + 1 < len(tokens) and tokens[k + 1][1] == ","
        )
        kinds[k] = "m" if touching or listed else "t"
    return kinds


def _partners(tokens: list[tuple[str, str]]) -> dict[int, int]:
    """Matching brackets ``( )`` and ``[ ]`` outside words, by token index (both ways)."""
    out, stack = {}, []
    for k, (kind, tok) in enumerate(tokens):
        if kind != "other":
            continue
        if tok in _BRACKETS:
            stack.append(k)
        elif tok in ")]}":
            if stack:  # [0, 1) is an interval
                j = stack.pop()
                out[j], out[k] = k, j
            else:
                stack.clear()
    return out


def _segments(tokens, kinds: list[str]) -> list[tuple[int, int]]:
    """Runs of non-text tokens, cut at ``, `` outside brackets and at brackets matched outside."""
    partners = _partners(tokens)
    depth = [0] * (len(tokens) + 1)
    for k, (kind, tok) in enumerate(tokens):
        step = (tok in _BRACKETS) - (tok in ")]}") if kind == "other" else 0
        depth[k + 1] = depth[k] + step
    runs, start = [], None
    for k, kind in enumerate([*kinds, "t"]):
        if kind != "t" and start is None:
            start = k
        elif kind == "t" and start is not None:
            runs.append((start, k))
            start = None
    out = []
    for a, b in runs:
        cuts = [
            k
            for k in range(a, b)
            if (kinds[k] == "," and depth[k] == depth[a])
            or (
                tokens[k][1] in "()[]{}"
                and tokens[k][0] == "other"
                and not a <= partners.get(k, -1) < b
            )
        ]
        edges = [a - 1, *cuts, b]
        out += [(x + 1, y) for x, y in zip(edges, edges[1:]) if y > x + 1]
    return out


def _trim(tokens, kinds, a: int, b: int) -> tuple[int, int]:
    """Shrink ``[a, b)`` to a formula: no outer spaces, punctuation or dangling operators."""
    changed = True
    while changed and a < b:
        changed = False
        while a < b and (tokens[a][0] == "space" or tokens[a][1] in _PUNCTUATION):
            a, changed = a + 1, True
        while a < b and (tokens[b - 1][0] == "space" or tokens[b - 1][1] in _PUNCTUATION):
            b, changed = b - 1, True
        if a < b and kinds[b - 1] == "o" and tokens[b - 1][1] not in ("|", "!"):
            b, changed = b - 1, True
        if a < b and kinds[a] == "o" and tokens[a][1] not in ("-", "+", "|"):
            a, changed = a + 1, True
        if a < b and kinds[a] == "o" and tokens[a][1] in ("-", "+"):
            nxt = a + 1
            if nxt >= b or kinds[nxt] not in ("m", "d", "n") or tokens[nxt][0] == "space":
                a, changed = a + 1, True
    return a, b


def _is_formula(kinds: list[str], a: int, b: int) -> bool:
    inside = kinds[a:b]
    return "m" in inside or ("o" in inside and "d" in inside)


def _math(tokens, vocabulary: _Vocabulary) -> str:
    """The LaTeX of a run of tokens that is one formula."""
    out: list[str] = []
    k = 0
    while k < len(tokens):
        kind, tok = tokens[k]
        nxt = tokens[k + 1] if k + 1 < len(tokens) else ("", "")
        if kind == "derivative":
            top, bottom = tok[1:].split("/")
            order = "^{2}" if top.startswith("2") else ""
            top, bottom = top.lstrip("2"), bottom[1:].rstrip("2")
            d = r"\partial " if top == "f" else r"\mathrm{d}"  # the Jacobians df/dz, df/du
            out.append(rf"{d}{order}{vocabulary.word(top)}/{d}{bottom}{order}")
            k += 1
            continue
        if kind == "integral":
            low, high = re.fullmatch(r"int_(\{[^{}]*\}|\w)\^(\{[^{}]*\}|\w)", tok).groups()
            out.append(rf"\int_{{{low.strip('{}')}}}^{{{high.strip('{}')}}} ")
            k += 1
            continue
        if kind == "dots":
            out.append(r"\dots ")
            k += 1
            continue
        if kind == "number":
            out.append(_number(tok))
            k += 1
            continue
        if kind == "word":
            text = vocabulary.word(tok) or vocabulary.head(tok) or rf"\mathrm{{{tok}}}"
            if tok in ("sqrt", "Abs") and nxt[1] == "(":
                j = _closing(tokens, k + 1)
                inner = _math(tokens[k + 2 : j], vocabulary)
                out.append(rf"\sqrt{{{inner}}}" if tok == "sqrt" else rf"\left|{inner}\right|")
                k = j + 1
                continue
            out.append(text + (" " if nxt[0] == "word" else ""))
        elif kind == "op":
            if tok in ("^", "**"):
                if nxt[1] == "(":
                    j = _closing(tokens, k + 1)
                    out.append(f"^{{{_math(tokens[k + 2 : j], vocabulary)}}}")
                    k = j + 1
                    continue
                if nxt[0] in ("number", "word"):
                    inner = vocabulary.word(nxt[1]) or nxt[1] if nxt[0] == "word" else nxt[1]
                    out.append(f"^{{{inner}}}")
                    k += 2
                    continue
                out.append("^")
            elif tok == "*":
                following = nxt[1]
                out.append(r"^{\star}" if not following or following in ")], " else " ")
            elif tok == "|":
                spaced = k > 0 and tokens[k - 1][0] == "space" and nxt[0] == "space"
                out.append(r"\mid" if spaced else "|")
            elif tok == "!":
                out.append("!")
            else:
                out.append(_PHRASES.get(tok, tok))
        elif kind == "other" and tok in _UNICODE_MATH:
            out.append(_UNICODE_MATH[tok])
        elif kind == "other" and _greek_char(tok):
            out.append(_greek_char(tok) + " ")
        elif kind == "space":
            out.append(" ")
        elif tok == ",":
            out.append(", ")
        elif tok in "{}":
            out.append("\\" + tok)
        else:
            out.append(tok)
        k += 1
    return re.sub(r" {2,}", " ", "".join(out)).strip()


def _closing(tokens: list[tuple[str, str]], k: int) -> int:
    """The index of the bracket closing the one at ``k`` (or the last index)."""
    depth = 0
    for j in range(k, len(tokens)):
        depth += tokens[j][1] == "("
        depth -= tokens[j][1] == ")"
        if depth == 0:
            return j
    return len(tokens) - 1


def _number(text: str) -> str:
    """``1e-04`` as ``10^{-4}``, ``2.5e-3`` as ``2.5 \\times 10^{-3}``; others as they are."""
    mantissa, _, exponent = text.lower().partition("e")
    if not exponent:
        return text
    power = f"10^{{{int(exponent)}}}"
    return power if float(mantissa) == 1 else rf"{mantissa} \times {power}"


def prose_latex(text: object, notation: Notation | None = None) -> str:
    r"""``text`` as LaTeX: words escaped, its ASCII mathematics typeset (see the module).

    Parameters
    ----------
    text : str
        A sentence of a report, a caption or a title.
    notation : Notation, optional
        Symbols whose names print with the notation's token (``u_bar`` as ``\bar{u}``).

    Examples
    --------
    >>> prose_latex("no zero for u_bar != 0 and 0 <= E < 1 (exact proof)")
    'no zero for $\\bar{u} \\neq 0$ and $0 \\leq E < 1$ (exact proof)'
    >>> prose_latex("the determinant of (B | B1 | B_{n-1}) at theta_0 = pi/2")
    'the determinant of $(B \\mid B_{1} \\mid B_{n-1})$ at $\\theta_{0} = \\pi/2$'
    >>> prose_latex("a semi-major axis a = 1")
    'a semi-major axis $a = 1$'
    """
    text = str(text)
    out, done = [], 0
    for a, b in tex_spans(text):  # mathematics written as LaTeX source: typeset as it is
        out += [_ascii_latex(text[done:a], notation), f"${text[a:b]}$"]
        done = b
    return "".join(out) + _ascii_latex(text[done:], notation)


#: the start of LaTeX source in prose: a command, with the word it is joined to (``t\in``)
_TEX_START = re.compile(r"[A-Za-z0-9_^*]*\\[A-Za-z]+")


def tex_spans(text: str) -> list[tuple[int, int]]:
    r"""Where ``text`` holds mathematics written as LaTeX source, such as ``t\in[0,5\pi]``.

    A span starts at a command (with the word joined to it) and runs on over
    letters, digits, ``_ ^ *``, further commands and whole bracketed groups; it
    is kept only if its brackets balance and :func:`kalman.latex.tex_text.is_safe_math`
    accepts it.

    Examples
    --------
    >>> text = r"setting = t\in[0,3\pi + 2t^*], at r = 1.1"
    >>> [text[a:b] for a, b in tex_spans(text)]
    ['t\\in[0,3\\pi + 2t^*]']
    """
    spans: list[tuple[int, int]] = []
    for match in _TEX_START.finditer(text):
        if spans and match.start() < spans[-1][1]:
            continue
        end, depth = match.end(), 0
        while end < len(text):
            char = text[end]
            if char in "([{":
                depth += 1
            elif char in ")]}":
                if depth == 0:
                    break
                depth -= 1
            elif depth == 0 and not (char.isalnum() or char in "\\_^*"):
                break
            end += 1
        if depth == 0 and is_safe_math(text[match.start() : end]):
            spans.append((match.start(), end))
    return spans


def reason_latex(
    reason: object, notation: Notation | None = None, shown: str = "as displayed above"
) -> str:
    r"""A verdict's reason, typeset; its closing clause ``derived: <LaTeX>`` names the display.

    A refuted claim's reason ends with the derived formula as LaTeX source
    (``...; derived: \Delta = \frac{\bar{u}}{32} ...``); the document displays
    that formula already, so the clause reads ``derived: as displayed above``
    (``shown`` says where it is).

    Examples
    --------
    >>> reason_latex(r"Delta: printed differs from derived; derived: \Delta = \frac{1}{2}")
    '$\\Delta$: printed differs from derived; derived: as displayed above'
    """
    text = str(reason)
    match = re.search(r"(?:^|;\s*)derived: (?=[^;]*\\)[^;]*$", text)
    if match is None:
        return prose_latex(text, notation)
    head = prose_latex(text[: match.start()], notation)
    return f"{head}{'; ' if head else ''}derived: {shown}"


def _ascii_latex(text: str, notation: Notation | None) -> str:
    """``text`` without LaTeX source, its ASCII mathematics typeset."""
    if not text:
        return ""
    vocabulary = _Vocabulary(notation)
    tokens = _tokens(text)
    kinds = _classify(tokens, vocabulary)
    out: list[str] = []
    done = 0
    for a, b in _segments(tokens, kinds):
        a, b = _trim(tokens, kinds, a, b)
        if a >= b or not _is_formula(kinds, a, b):
            continue
        body = _math(tokens[a:b], vocabulary)
        if not is_safe_math(body):
            continue
        out.append(_text(tokens[done:a]))
        out.append(f"${body}$")
        done = b
    out.append(_text(tokens[done:]))
    return "".join(out)


def _text(tokens: list[tuple[str, str]]) -> str:
    """Escaped text; a long name (a code path) may break after ``_ . /``."""
    out = []
    for kind, tok in tokens:
        if kind == "code" or (kind == "label" and ":" in tok):  # a name, a paper's TeX label
            out.append(code(tok.strip("`")))
        else:
            out.append(breakable(tok) if len(tok) > 24 else tex_escape(tok))
    return "".join(out)


def rounded(value: object, digits: int = 6) -> str | None:
    """``value`` read as a number, in plain text to ``digits`` significant digits; ``None`` if not one.

    Examples
    --------
    >>> rounded("4.5723762168197916743898074014543e-1")
    '0.457238'
    >>> rounded("the property, at every value of the set") is None
    True
    """
    try:
        return f"{float(str(value)):.{digits}g}"
    except ValueError:
        return None


def significant(value: object, digits: int = 6) -> str:
    r"""A number of a report (``"-2.2402262771414765931117681429027"``) typeset to ``digits``.

    Examples
    --------
    >>> significant("4.5723762168197916743898074014543e-1")
    '$0.457238$'
    >>> significant("-1.5e-9")
    '$-1.5 \\times 10^{-9}$'
    >>> significant("not a number")
    'not a number'
    """
    text = rounded(value, digits)
    if text is None:
        return tex_escape(value)
    mantissa, _, exponent = text.partition("e")
    if exponent:
        power = f"10^{{{int(exponent)}}}"
        text = rf"{mantissa} \times {power}"
    return f"${text}$"
