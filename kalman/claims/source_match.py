"""Whether each printed formula of a registry stands in a paper's LaTeX source.

A substring test is too weak: ``\\frac{1}{2} u`` is a substring of
``-\\frac{1}{2} u`` and of ``\\frac{1}{2} u^2``, so a mistranscribed sign or power
would pass.  Both texts are therefore cut into LaTeX tokens (commands, numbers,
single characters; whitespace dropped) and a printed formula counts as found
only where its tokens occur as a run that nothing around it changes: the token
before it is not a sign or an opening that makes it part of a bigger atom
(``-``, ``\\pm``, ``^``, ``_``, ``{``, ``\\frac``, ``\\sqrt``), and the token
after it is not one that binds to its last atom (``^``, ``_``, ``'``, ``!``,
``/``, ``}``); a number or command is one token, so ``5.4`` is not found in
``5.49`` nor ``\\sin`` in ``\\sinh``.
"""

from __future__ import annotations

import re

from kalman.claims.registry import Registry

__all__ = ["latex_tokens", "paper_transcription_problems", "stands_in"]

_TOKEN = re.compile(r"\\[A-Za-z]+|\\.|\d+(?:\.\d+)?|\S")

#: tokens that, just before a match, make it part of something larger or change its sign
_BINDS_BEFORE = frozenset({"-", r"\pm", r"\mp", "^", "_", "{", "/", r"\frac", r"\sqrt"})
#: tokens that, just after a match, bind to its last atom
_BINDS_AFTER = frozenset({"^", "_", "'", "!", "/", "}"})


def latex_tokens(text: str) -> list[str]:
    r"""The LaTeX tokens of ``text``: ``\cmd``, ``\,``, numbers such as ``5.49``, single characters.

    Examples
    --------
    >>> latex_tokens(r"-\frac{1}{2} u^2 + 5.49")
    ['-', '\\frac', '{', '1', '}', '{', '2', '}', 'u', '^', '2', '+', '5.49']
    """
    return _TOKEN.findall(text)


def stands_in(formula: str, source: str) -> bool:
    r"""Whether ``formula`` occurs in ``source`` as a whole term (module docstring).

    Examples
    --------
    >>> stands_in(r"\frac{1}{2} u", r"$w = \frac{1}{2}u$")
    True
    >>> stands_in(r"\frac{1}{2} u", r"$w = -\frac{1}{2}u$")
    False
    >>> stands_in(r"y", r"$w = y^2$")
    False
    """
    needle, hay = latex_tokens(formula), latex_tokens(source)
    n = len(needle)
    if n == 0:
        return False
    first = needle[0]
    for i in range(len(hay) - n + 1):
        if hay[i] != first or hay[i : i + n] != needle:
            continue
        before = hay[i - 1] if i > 0 else None
        after = hay[i + n] if i + n < len(hay) else None
        if before in _BINDS_BEFORE:
            continue
        if after in _BINDS_AFTER:
            continue
        return True
    return False


_COMMENT = re.compile(r"(?<!\\)%.*")


def paper_transcription_problems(registry: Registry, tex: str) -> list[tuple[str, str]]:
    """``(id, formula)`` for every printed formula that does not stand in the paper as a whole.

    LaTeX comments (``%`` to the end of the line) are not part of the paper.
    """
    source = _COMMENT.sub("", tex)
    return [(c.id, p) for c in registry.claims for p in c.printed_latex if not stands_in(p, source)]
