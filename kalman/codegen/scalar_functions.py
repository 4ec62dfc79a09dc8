"""Scalar functions of symbolic expressions, printed as :func:`sympy.lambdify` prints them.

The solvers of the library (ODE right-hand sides for SciPy, brackets evaluated
at points, high-precision fields for mpmath) need plain functions with
lambdify's calling convention: nested argument groups unpacked, a list returned
for a list.  :func:`lambdified` prints them with lambdify's own printers and
settings (:func:`kalman.codegen.printers.lambdify_printer`), so the values are
lambdify's bit for bit, loads them with
:func:`kalman.codegen.kernels.load_function` and caches them by content hash;
:mod:`kalman.codegen.modules` re-exports it as part of the one generator.
"""

from __future__ import annotations

import functools
import hashlib
import keyword
from collections.abc import Callable, Iterable, Sequence

import numpy as np
import sympy as sp

from kalman.codegen.kernels import load_function
from kalman.codegen.printers import lambdify_printer
from kalman.errors import ModelError
from kalman.latex.plain_text import sympy_value

__all__ = ["MPFR_FUNCTIONS", "clear_functions", "lambdified", "mpfr_number"]

#: the most functions kept by the cache
_CACHE_SIZE = 256


#: Printer and namespace of each backend of :func:`lambdified`, as :func:`sympy.lambdify` has
#: them; ``mpfr`` is the mpmath text run on gmpy2's MPFR numbers (:data:`MPFR_FUNCTIONS`)
_BACKENDS = ("numpy", "mpmath", "mpfr")

#: the functions of mpmath's printed text that the ``mpfr`` backend runs on gmpy2 (a name
#: outside them, such as ``pi`` or ``e``, is a ``NameError`` when the function is called)
MPFR_FUNCTIONS = (
    "acos", "acosh", "asin", "asinh", "atan", "atan2", "atanh", "cos", "cosh", "exp",
    "log", "sin", "sinh", "sqrt", "tan", "tanh",
)  # fmt: skip


@functools.cache
def _backend_namespace(backend: str) -> dict[str, object]:
    if backend == "numpy":
        return {**vars(np), "I": 1j}
    if backend == "mpfr":
        import gmpy2

        functions = {name: getattr(gmpy2, name) for name in MPFR_FUNCTIONS}
        # MPFR keeps the sign of a zero, mpmath has one zero: atan2(-0, x < 0) is -pi in MPFR
        # and pi in mpmath; adding +0 (round to nearest) makes every zero +0
        functions["atan2"] = lambda y, x: gmpy2.atan2(y + 0, x + 0)
        return {**functions, "mpf": mpfr_number, "fabs": abs}
    import mpmath

    cos, sin = _paired_cos_sin(mpmath)
    return {**vars(mpmath), "I": mpmath.mpc(0, 1), "cos": cos, "sin": sin}


def mpfr_number(value: object):
    """``mpf(...)`` of mpmath's printed text as an MPFR number, at the context's precision.

    A Float is printed as its raw ``(sign, mantissa, exponent, bits)`` (an ``mpf``'s
    ``_mpf_``): the mantissa is rounded to nearest, then scaled exactly, as ``+x`` rounds an
    ``mpf`` in mpmath; other values go through ``gmpy2.mpfr``.
    """
    import gmpy2

    if isinstance(value, tuple):
        sign, man, exp, _ = value
        magnitude = gmpy2.mul_2exp(gmpy2.mpfr(man), exp)
        return -magnitude if sign else magnitude
    return gmpy2.mpfr(value)


def _paired_cos_sin(mpmath) -> tuple[Callable, Callable]:
    """``mpmath.cos`` and ``mpmath.sin`` sharing one evaluation for one real argument.

    Both are ``mpf_cos_sin`` of the argument at the context's precision and rounding,
    which computes the pair and rounds each; the pair computed once for the last
    ``mpf`` argument (by value, precision and rounding) gives the same values as the
    two separate calls.  Other arguments or keyword options go to mpmath's own.
    """
    context = mpmath.mp
    real = context.mpf
    last: list[tuple] = [((), None)]

    def pair(x):
        key = (x._mpf_, *context._prec_rounding)
        known = last[0]
        if known[0] != key:
            known = (key, context.cos_sin(x))
            last[0] = known
        return known[1]

    def cos(x, **options):
        return pair(x)[0] if type(x) is real and not options else mpmath.cos(x, **options)

    def sin(x, **options):
        return pair(x)[1] if type(x) is real and not options else mpmath.sin(x, **options)

    return cos, sin


def _iterate(value: object) -> Iterable[object]:
    try:
        return iter(value)
    except TypeError:
        return iter(())


def _safe_name(symbol: sp.Symbol, taken: set[str]) -> str:
    name = symbol.name
    if not name.isidentifier() or keyword.iskeyword(name) or name in taken:
        name = f"_arg{len(taken)}"
    taken.add(name)
    return name


def lambdified(
    arguments: Sequence[object],
    expr: object,
    *,
    backend: str = "numpy",
    cse: bool = False,
    name: str = "function",
) -> Callable[..., object]:
    """A scalar (or elementwise) function of ``expr``, printed and loaded by this module.

    The drop-in for :func:`sympy.lambdify` in the library: the same printer
    (``NumPyPrinter`` or ``MpmathPrinter``, with lambdify's settings), the same
    common subexpressions (``cse=True`` runs :func:`sympy.cse` as lambdify does)
    and the same return structure (a list for a list, an array for a Matrix), so
    the values are identical to lambdify's, bit for bit.  The text is loaded
    under an inspectable file name; equal inputs (by the SHA-256 of their
    ``srepr`` and the options) return the same function without printing again.

    Parameters
    ----------
    arguments : sequence of sympy.Symbol or of sequences of sympy.Symbol
        The positional arguments; a nested sequence is unpacked (``[x, y] = arg``).
    expr : sympy expression, Matrix or list of them
        The value.
    backend : {"numpy", "mpmath", "mpfr"}
        The numeric library (``"mpfr"``: mpmath's printed text run on gmpy2's MPFR numbers
        at the context's precision; their operations and elementary functions are
        correctly rounded, mpmath's arithmetic is and its functions are accurate to about
        an ulp, so the two agree up to the last bits of a function value).
    cse : bool
        Share common subexpressions.
    name : str
        The function's ``__name__``.

    Returns
    -------
    callable
        ``f(*arguments)``.

    Examples
    --------
    >>> import sympy as sp
    >>> t, x, y = sp.symbols("t x y")
    >>> f = lambdified([t, (x, y)], [x * y, sp.cos(t)])
    >>> [float(v) for v in f(0.0, (2.0, 3.0))]
    [6.0, 1.0]
    """
    if backend not in _BACKENDS:
        raise ModelError(f"backend: must be one of {_BACKENDS}, got {backend!r}")
    if not name.isidentifier() or keyword.iskeyword(name):
        raise ModelError(f"name: must be a Python identifier, got {name!r}")
    if isinstance(arguments, sp.Basic) or not isinstance(arguments, Sequence):
        raise ModelError("arguments: must be a sequence of symbols or of sequences of symbols")
    items: list[sp.Symbol | tuple[sp.Symbol, ...]] = []
    for i, argument in enumerate(arguments):
        group = () if isinstance(argument, (sp.Symbol, str)) else tuple(_iterate(argument))
        sequence = isinstance(argument, Sequence) and not isinstance(argument, str)
        if not isinstance(argument, sp.Symbol) and not (
            (group or sequence) and all(isinstance(s, sp.Symbol) for s in group)
        ):  # an empty sequence is an empty group (a system without parameters)
            raise ModelError(f"arguments: item {i} must be a symbol or a sequence of symbols")
        items.append(argument if isinstance(argument, sp.Symbol) else group)
    arguments = items
    identity = _identity((backend, cse, name, tuple(arguments), expr))
    known = _IDENTITY_CACHE.get(identity) if identity is not None else None
    if known is not None:
        return known[1]
    layout = sp.Tuple(*(a if isinstance(a, sp.Symbol) else sp.Tuple(*a) for a in arguments))
    text = f"{backend}\n{cse}\n{name}\n{sp.srepr(layout)}\n{sp.srepr(expr)}"
    key = hashlib.sha256(text.encode("utf-8")).hexdigest()
    function = _FUNCTION_CACHE.get(key)
    if function is None:
        function = _print_and_load(arguments, expr, backend, cse, name)
        _bounded_put(_FUNCTION_CACHE, key, function)
    if identity is not None:  # keeps the objects alive, so their ids stay theirs
        _bounded_put(_IDENTITY_CACHE, identity, ((arguments, expr), function))
    return function


def _identity(value: object) -> tuple | None:
    """A key of the very objects in ``value`` (immutable SymPy objects, strings, flags).

    ``None`` when ``value`` holds anything mutable (a mutable Matrix), which
    then goes by content only.
    """
    if isinstance(value, (list, tuple)):
        parts = [_identity(v) for v in value]
        return None if any(p is None for p in parts) else (type(value).__name__, *parts)
    if isinstance(value, sp.Basic):
        return ("id", id(value))
    if isinstance(value, (str, bool, int)):
        return ("value", value)
    return None


def _bounded_put(cache: dict, key: object, value: object) -> None:
    if len(cache) >= _CACHE_SIZE:
        del cache[next(iter(cache))]
    cache[key] = value


#: functions of :func:`lambdified`, by the SHA-256 of backend, options, arguments and expression
_FUNCTION_CACHE: dict[str, Callable[..., object]] = {}

#: the same functions by the identity of the (immutable) argument and expression objects,
#: which saves the ``srepr`` of an expression passed again, as the simulator does per call
_IDENTITY_CACHE: dict[tuple, tuple[tuple[object, object], Callable[..., object]]] = {}


def _print_and_load(
    arguments: Sequence[object], expr: object, backend: str, cse: bool, name: str
) -> Callable[..., object]:
    """Print the function of :func:`lambdified` (validated arguments) and load it."""
    taken: set[str] = set()
    names: dict[sp.Symbol, str] = {}
    signature, unpack = [], []
    for i, argument in enumerate(arguments):
        if isinstance(argument, sp.Symbol):
            names[argument] = _safe_name(argument, taken)
            signature.append(names[argument])
            continue
        group = f"_group{i}"
        signature.append(group)
        members = [names.setdefault(s, _safe_name(s, taken)) for s in argument]
        unpack.append(f"    [{', '.join(members)}] = {group}")
    value = expr if isinstance(expr, (list, tuple)) else sympy_value(expr)
    shared, value = sp.cse(value, list=False) if cse else ((), value)
    printer = lambdify_printer(backend, names)
    body = [*unpack]
    for i, (symbol, definition) in enumerate(shared):
        names[symbol] = f"_cse{i}"
        body.append(f"    _cse{i} = {printer.doprint(definition)}")
    body.append(f"    return {printer.doprint(value)}")
    order = ", ".join(
        s.name if isinstance(s, sp.Symbol) else f"({', '.join(m.name for m in s)})"
        for s in arguments
    )
    doc = f'    """Generated by kalman.codegen.modules ({backend}); arguments ``{order}``."""'
    source = "\n".join([f"def {name}({', '.join(signature)}):", doc, *body]) + "\n"
    return load_function(source, dict(_backend_namespace(backend)), name)


def clear_functions() -> None:
    """Forget every function made by :func:`lambdified`."""
    _FUNCTION_CACHE.clear()
    _IDENTITY_CACHE.clear()
