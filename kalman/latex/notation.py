"""The :class:`Notation` of a paper: which LaTeX token is which library Symbol.

A notation maps whole tokens (``\\bar{\\theta}_0``, ``p_{\\theta}``) to SymPy
Symbols; :func:`prepare` replaces them in a token stream, longest match first.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from types import MappingProxyType

import sympy as sp

from kalman.errors import LatexParseError, NotationError
from kalman.latex.tokens import RESERVED, SCRIPTS, Token, brace_arguments, tokenise

__all__ = ["Notation", "prepare", "resolve"]


def _key_tokens(key: str) -> tuple[str, ...]:
    """The canonical token texts of a notation key, or a :class:`NotationError`."""
    if not isinstance(key, str) or not key.strip():
        raise NotationError(f"symbols: key '{key}' must be a non-empty LaTeX string")
    try:
        tokens = brace_arguments(tokenise(key))
    except LatexParseError as exc:
        raise NotationError(f"symbols: key '{key}' is not valid LaTeX ({exc})") from None
    if not tokens:
        raise NotationError(f"symbols: key '{key}' must be a non-empty LaTeX string")
    depth = 0
    for i, tok in enumerate(tokens):
        if tok.text in SCRIPTS and (i + 1 == len(tokens) or tokens[i + 1].text != "{"):
            raise NotationError(f"symbols: key '{key}' has a script without an argument")
        allowed = tok.kind in ("letter", "num") or (tok.kind == "cmd" and tok.text not in RESERVED)
        allowed = allowed or (tok.kind == "op" and tok.text in {"_", "^", "{", "}"})
        if not allowed:
            raise NotationError(f"symbols: key '{key}' must be one symbol, found '{tok.text}'")
        depth += {"{": 1, "}": -1}.get(tok.text, 0) if tok.kind == "op" else 0
        if depth < 0:
            break
    if depth != 0 or tokens[0].kind not in ("letter", "cmd"):
        raise NotationError(f"symbols: key '{key}' must be one symbol with balanced braces")
    return tuple(tok.text for tok in tokens)


# --------------------------------------------------------------------------- notation


@dataclass(frozen=True)
class Notation:
    r"""How the paper's LaTeX tokens map to the library's symbols.

    Parameters
    ----------
    symbols : Mapping[str, sympy.Symbol]
        ``{LaTeX token: Symbol}``, e.g. ``{r"\bar{\theta}_0": theta_bar_0}``.
        Keys are compared token by token after bracing single-token
        arguments, so ``p_\theta`` and ``p_{\theta}`` are the same key.  The
        first key listed for a symbol is the one :func:`to_latex` prints.
    time : str
        The time token; ``u(t)`` reads as ``u`` for every notation symbol.

    Examples
    --------
    >>> import sympy as sp
    >>> th = sp.Symbol("theta", real=True)
    >>> n = Notation({r"\theta": th})
    >>> n.token(th)
    '\\theta'
    """

    symbols: Mapping[str, sp.Symbol]
    time: str = "t"
    _index: Mapping[str, tuple[tuple[tuple[str, ...], sp.Symbol], ...]] = field(
        init=False, repr=False, compare=False
    )
    _printed: Mapping[sp.Symbol, str] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.symbols, Mapping):
            raise NotationError("symbols: must be a mapping from LaTeX tokens to sympy Symbols")
        if not isinstance(self.time, str):
            raise NotationError(f"time: must be a LaTeX token string, got {self.time!r}")
        table = dict(self.symbols)
        seen: dict[tuple[str, ...], str] = {}
        index: dict[str, list[tuple[tuple[str, ...], sp.Symbol]]] = {}
        printed: dict[sp.Symbol, str] = {}
        for key, symbol in table.items():
            if not isinstance(symbol, sp.Symbol):
                raise NotationError(f"symbols: value of '{key}' must be a sympy Symbol")
            canon = _key_tokens(key)
            if canon in seen:
                raise NotationError(f"symbols: keys '{seen[canon]}' and '{key}' are one token")
            seen[canon] = key
            index.setdefault(canon[0], []).append((canon, symbol))
            printed.setdefault(symbol, key)
        frozen_index = {k: tuple(sorted(v, key=lambda e: -len(e[0]))) for k, v in index.items()}
        object.__setattr__(self, "symbols", MappingProxyType(table))
        object.__setattr__(self, "_index", MappingProxyType(frozen_index))
        object.__setattr__(self, "_printed", MappingProxyType(printed))

    def __hash__(self) -> int:
        return hash((tuple(self.symbols.items()), self.time))

    def symbol(self, token: str) -> sp.Symbol:
        """The Symbol of ``token`` (any spelling of the key), or a :class:`NotationError`."""
        canon = _key_tokens(token)
        for key_tokens, symbol in self._index.get(canon[0], ()):
            if key_tokens == canon:
                return symbol
        raise NotationError(f"token: '{token}' is not in the notation")

    def token(self, symbol: sp.Symbol) -> str:
        """The LaTeX token printed for ``symbol``, or a :class:`NotationError`."""
        if symbol not in self._printed:
            raise NotationError(f"symbol: {symbol!r} (with its assumptions) is not in the notation")
        return self._printed[symbol]

    @property
    def time_symbol(self) -> sp.Symbol | None:
        """The Symbol of the time token, if the notation has one."""
        try:
            return self.symbol(self.time)
        except NotationError:
            return None

    def extended(self, symbols: Mapping[str, sp.Symbol]) -> Notation:
        """A new notation with ``symbols`` added (a key already present is replaced)."""
        return Notation({**self.symbols, **dict(symbols)}, time=self.time)


#: the notation with no tokens (the default): symbols print by SymPy's own rules
_EMPTY = Notation({})


def _token(name: str) -> str:
    """A LaTeX token for a symbol name: ``x_bar_0`` is ``\\bar{x}_0``, ``p_x`` is ``p_{x}``."""
    for suffix, wrap in (("_bar_0", r"\bar{{{}}}_0"), ("_bar", r"\bar{{{}}}")):
        if name.endswith(suffix) and len(name) > len(suffix):
            return wrap.format(_token(name[: -len(suffix)]))
    if name.startswith("p_") and len(name) > 2:
        return f"p_{{{_token(name[2:])}}}"
    token = sp.latex(sp.Symbol(name))
    if re.fullmatch(r"[A-Za-z]{2,}", token):
        return rf"\mathrm{{{token}}}"
    return token


@cache
def _notation(symbols: tuple[sp.Symbol, ...], base: Notation) -> Notation:
    extra: dict[str, sp.Symbol] = {}
    taken = {token for token, symbol in base.symbols.items() if symbol in symbols}
    for symbol in symbols:
        try:
            base.token(symbol)
            continue
        except NotationError:
            pass
        for token in (
            _token(symbol.name),
            rf"\mathrm{{{re.sub(r'[^A-Za-z0-9]', '', symbol.name)}}}",
        ):
            if token in extra or token in taken:
                continue
            try:
                Notation({token: symbol})
            except NotationError:
                continue
            extra[token] = symbol
            break
    return base.extended(extra) if extra else base


def notation_for(symbols: Iterable[sp.Symbol], base: Notation | None = None) -> Notation:
    """``base`` (a paper's notation), extended with a token for every other symbol given.

    A symbol already in ``base`` keeps its token;
    another gets one from its name (``omega`` is ``\\omega``, ``x1`` is
    ``x_{1}``, ``x1_bar_0`` is ``\\bar{x_{1}}_0``, ``p_x1`` is
    ``p_{x_{1}}``, ``vel`` is ``\\mathrm{vel}``), replacing a paper token it
    collides with.  The result depends on the set of symbols alone.
    """
    ordered = tuple(sorted(set(symbols), key=lambda s: (s.name, str(s.assumptions0))))
    return _notation(ordered, _EMPTY if base is None else base)


def resolve(notation: Notation | None) -> Notation:
    if notation is None:
        return _EMPTY
    if not isinstance(notation, Notation):
        raise NotationError(f"notation: must be a Notation, got {type(notation).__name__}")
    return notation


def prepare(latex: str, notation: Notation) -> list[Token]:
    """The token stream of ``latex`` with notation tokens replaced by ``sym`` tokens."""
    if not isinstance(latex, str):
        raise LatexParseError(f"latex: must be a string, got {type(latex).__name__}")
    tokens = brace_arguments(tokenise(latex))
    out: list[Token] = []
    i = 0
    while i < len(tokens):
        tok = tokens[i]
        for key, symbol in notation._index.get(tok.text, ()):
            if tuple(t.text for t in tokens[i : i + len(key)]) == key:
                out.append(Token("sym", "".join(key), tok.pos, symbol))
                i += len(key)
                break
        else:
            out.append(tok)
            i += 1
    kept: list[Token] = []
    depth = 0
    for tok in out:
        depth += {"begin": 1, "end": -1}.get(tok.kind, 0)
        if not (tok.text == "&" and depth == 0):
            kept.append(tok)
    return kept
