"""Symbolic quantities to be printed as NumPy code, their options and their content hash.

A :class:`NumericQuantity` names one expression and the ordered groups of its
arguments; :class:`PrintOptions` holds every option of the printer.  Both enter
:func:`quantities_hash`, the key under which :mod:`kalman.codegen.modules` caches
loaded modules and records the source of checked-in ones.
"""

from __future__ import annotations

import hashlib
import itertools
import keyword
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import sympy as sp

from kalman.errors import ModelError
from kalman.systems.system import ControlSystem

__all__ = [
    "FORMAT_VERSION",
    "RESERVED",
    "ArgumentGroups",
    "NumericQuantity",
    "PrintOptions",
    "quantities_hash",
    "sorted_quantities",
    "system_arguments",
]

#: Bumped whenever the printed layout changes, so cached and checked-in code is regenerated.
FORMAT_VERSION = 1

#: Names used inside generated functions; an argument with one of them gets a ``_`` suffix.
RESERVED = frozenset({"np", "_dtype", "_shape", "_out"})

# --------------------------------------------------------------------------- quantities


def _as_array_expression(name: str, expr: object) -> sp.Basic:
    """Normalise ``expr`` to an immutable scalar, Matrix or N-dim Array of expressions."""
    if isinstance(expr, sp.MatrixBase):
        out: sp.Basic = sp.ImmutableMatrix(expr)
    elif isinstance(expr, sp.NDimArray):
        out = sp.ImmutableDenseNDimArray(expr)
    elif isinstance(expr, (list, tuple)):
        out = sp.ImmutableDenseNDimArray(expr)
    else:
        try:
            out = sp.sympify(expr, strict=True)
        except sp.SympifyError:
            raise ModelError(f"{name}: expr must be a sympy expression, got {expr!r}") from None
    entries = _flat_entries(out)
    bad = [e for e in entries if not isinstance(e, sp.Expr)]
    if bad:
        raise ModelError(f"{name}: every entry must be a sympy Expr, got {bad[0]!r}")
    return out


def _flat_entries(expr: sp.Basic) -> tuple[sp.Expr, ...]:
    """Entries of a scalar, Matrix or Array, in row-major (C) order."""
    if isinstance(expr, sp.MatrixBase):
        return tuple(expr)
    if isinstance(expr, sp.NDimArray):
        return tuple(expr[index] for index in itertools.product(*map(range, expr.shape)))
    return (expr,)


def _shape_of(expr: sp.Basic) -> tuple[int, ...]:
    if isinstance(expr, (sp.MatrixBase, sp.NDimArray)):
        return tuple(int(n) for n in expr.shape)
    return ()


ArgumentGroups = Mapping[str, Sequence[sp.Symbol]] | Sequence[tuple[str, Sequence[sp.Symbol]]]


def _as_groups(name: str, arguments: object) -> tuple[tuple[str, tuple[sp.Symbol, ...]], ...]:
    """Normalise argument groups to ``((label, (symbols...)), ...)`` in the given order."""
    if isinstance(arguments, Mapping):
        pairs = list(arguments.items())
    elif isinstance(arguments, Sequence) and all(isinstance(a, sp.Symbol) for a in arguments):
        pairs = [("arguments", arguments)]
    elif isinstance(arguments, Sequence):
        pairs = list(arguments)
    else:
        raise ModelError(f"{name}: arguments must be a mapping or sequence of (label, symbols)")
    groups = []
    for pair in pairs:
        if not (isinstance(pair, Sequence) and len(pair) == 2 and isinstance(pair[0], str)):
            raise ModelError(f"{name}: each argument group must be a (label, symbols) pair")
        label, symbols = pair
        symbols = tuple(symbols)
        if not label or not all(isinstance(s, sp.Symbol) for s in symbols):
            raise ModelError(f"{name}: group {label!r} must be labelled and hold sympy Symbols")
        groups.append((label, symbols))
    return tuple(groups)


@dataclass(frozen=True)
class NumericQuantity:
    """A symbolic quantity to be printed as one vectorised NumPy function.

    Parameters
    ----------
    name : str
        The Python name of the generated function (an identifier, not private).
    expr : sympy.Expr, sympy.Matrix, sympy.Array or list of sympy.Expr
        The quantity; its shape is the leading part of the output shape.
    arguments : mapping or sequence of (label, symbols)
        Ordered argument groups, e.g. ``{"states": (x, y, theta), "controls": (u,),
        "parameters": (E,)}``; a bare sequence of Symbols is one group
        ``"arguments"``.  Every free symbol of ``expr`` must appear exactly once.
    doc : str
        Docstring text for the generated function (first line a summary).

    Raises
    ------
    ModelError
        If the name is not a public identifier, an entry is not an expression,
        a symbol is repeated or a free symbol of ``expr`` is not an argument.
    """

    name: str
    expr: sp.Basic
    arguments: tuple[tuple[str, tuple[sp.Symbol, ...]], ...]
    doc: str = ""

    def __post_init__(self) -> None:
        if not (
            isinstance(self.name, str)
            and self.name.isidentifier()
            and not keyword.iskeyword(self.name)
            and not self.name.startswith("_")
            and self.name not in RESERVED
        ):
            raise ModelError(f"name: must be a public Python identifier, got {self.name!r}")
        if not isinstance(self.doc, str):
            raise ModelError(f"{self.name}: doc must be a str")
        expr = _as_array_expression(self.name, self.expr)
        groups = _as_groups(self.name, self.arguments)
        symbols = [s for _, group in groups for s in group]
        repeated = sorted({s.name for s in symbols if symbols.count(s) > 1})
        if repeated:
            raise ModelError(f"{self.name}: arguments must be distinct, repeated {repeated}")
        missing = sorted(str(s) for s in expr.free_symbols - set(symbols))
        if missing:
            raise ModelError(f"{self.name}: expr depends on symbols not in arguments {missing}")
        object.__setattr__(self, "expr", expr)
        object.__setattr__(self, "arguments", groups)

    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        """All argument symbols, groups flattened in order (the function's signature)."""
        return tuple(s for _, group in self.arguments for s in group)

    @property
    def shape(self) -> tuple[int, ...]:
        """The shape of one value: ``()`` for a scalar, ``(rows, cols)`` for a Matrix."""
        return _shape_of(self.expr)

    @property
    def entries(self) -> tuple[sp.Expr, ...]:
        """The entries in row-major order."""
        return _flat_entries(self.expr)


def system_arguments(
    system: ControlSystem,
    *,
    costates: Sequence[sp.Symbol] = (),
    include_time: bool = False,
) -> tuple[tuple[str, tuple[sp.Symbol, ...]], ...]:
    """Argument groups ``states, costates, controls, parameters, time`` of a control system.

    Parameters
    ----------
    system : kalman.systems.system.ControlSystem
        The system whose symbols are used.
    costates : sequence of sympy.Symbol
        Adjoint variables (e.g. ``p_x, p_y, p_theta`` of a Hamiltonian ``p0 + p . f``).
    include_time : bool
        Whether to end with the group ``("time", (t,))``.

    Returns
    -------
    tuple of (str, tuple of sympy.Symbol)
        The non-empty groups, in the order above.
    """
    groups = [
        ("states", tuple(system.states)),
        ("costates", tuple(costates)),
        ("controls", tuple(system.controls)),
        ("parameters", tuple(system.parameters)),
    ]
    if include_time:
        groups.append(("time", (system.time,)))
    return tuple((label, group) for label, group in groups if group)


@dataclass(frozen=True)
class PrintOptions:
    """Options of :func:`print_module`; all of them enter :func:`quantities_hash`.

    Attributes
    ----------
    title : str
        The first line of the module docstring.
    cse : bool
        Share common subexpressions with :func:`sympy.cse`.
    share_trig : bool
        Rebuild sines and cosines of multiples of an angle from one pair
        (:func:`share_trigonometric`).
    """

    title: str = "Generated NumPy code for symbolic quantities."
    cse: bool = True
    share_trig: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.title, str) or "\n" in self.title:
            raise ModelError("title: must be a one-line str")
        for label in ("cse", "share_trig"):
            if not isinstance(getattr(self, label), bool):
                raise ModelError(f"{label}: must be a bool")


# --------------------------------------------------------------------------- hashing


def sorted_quantities(quantities: Iterable[NumericQuantity]) -> list[NumericQuantity]:
    items = list(quantities)
    for q in items:
        if not isinstance(q, NumericQuantity):
            raise ModelError(f"quantities: expected NumericQuantity items, got {type(q).__name__}")
    names = [q.name for q in items]
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise ModelError(f"quantities: names must be distinct, repeated {repeated}")
    return sorted(items, key=lambda q: q.name)


def quantities_hash(
    quantities: Iterable[NumericQuantity], options: PrintOptions | None = None
) -> str:
    """SHA-256 of the quantities (``srepr``) and options: the cache key of :func:`numpy_module`.

    The digest is independent of the order of ``quantities`` and of the hash seed.
    """
    options = PrintOptions() if options is None else options
    lines = [f"kalman.codegen.modules format {FORMAT_VERSION}"]
    lines += [f"option {key}={getattr(options, key)!r}" for key in sorted(vars(options))]
    for q in sorted_quantities(quantities):
        lines.append(f"quantity {q.name!r}")
        lines.append(f"expr {sp.srepr(q.expr)}")
        for label, group in q.arguments:
            lines.append(f"group {label!r} {sp.srepr(sp.Tuple(*group))}")
        lines.append(f"doc {q.doc!r}")
    return hashlib.sha256("\n".join(lines).encode("utf-8")).hexdigest()
