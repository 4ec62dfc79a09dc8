"""SymPy printer subclasses behind every generated numeric function.

:class:`BroadcastingNumPyPrinter` prints the vectorised modules of
:mod:`kalman.codegen.modules`; :class:`KernelPrinter` prints the scalar
straight-line code that NumPy and numba both run in the Euler--Maruyama step
kernel (:mod:`kalman.codegen.kernels`); :func:`share_trigonometric` rewrites
sines and cosines of multiples of one angle before either prints.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from math import gcd, lcm

import numpy as np
import sympy as sp
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.pycode import MpmathPrinter, PythonCodePrinter

from kalman.latex.plain_text import sympy_value

__all__ = [
    "BroadcastingNumPyPrinter",
    "KernelPrinter",
    "lambdify_printer",
    "share_trigonometric",
]

#: Largest multiple ``m`` for which ``cos(m a)`` and ``sin(m a)`` are rebuilt from ``a``.
_MAX_MULTIPLE = 4

#: Largest integer power of a symbol written as a product of squares.
_MAX_PRODUCT_POWER = 16

# --------------------------------------------------------------------------- trigonometry


def _trig_group_replacements(base: sp.Expr, members: list[tuple[sp.Rational, sp.Expr]]) -> dict:
    """Replacements rebuilding ``sin/cos(k base)`` from ``sin/cos(g base)``, or {} if no saving."""
    numerators = [int(k.p) for k, _ in members]
    denominators = [int(k.q) for k, _ in members]
    step = sp.Rational(gcd(*numerators), lcm(*denominators))
    multiples = [int(k / step) for k, _ in members]
    if max(multiples) > _MAX_MULTIPLE:
        return {}
    cosines_only = all(isinstance(atom, sp.cos) for _, atom in members)
    calls_after = 1 if cosines_only else 2
    if calls_after >= len(members):
        return {}
    c = sp.cos(step * base)
    s = sp.sin(step * base)
    out = {}
    for (_, atom), m in zip(members, multiples, strict=True):
        if m == 1:
            continue
        if isinstance(atom, sp.cos):
            out[atom] = sp.chebyshevt_poly(m, c)
        else:
            out[atom] = s * sp.chebyshevu_poly(m - 1, c)
    return out


def share_trigonometric(exprs: Sequence[sp.Expr]) -> list[sp.Expr]:
    """Rewrite ``cos(m a)``, ``sin(m a)`` through ``cos a``, ``sin a`` when that saves calls.

    Sines and cosines whose arguments are rational multiples ``k a`` of one
    expression ``a`` are grouped; with ``g`` the largest step dividing every
    ``k`` and ``m = k / g <= 4``, ``cos(m g a) = T_m(cos g a)`` and
    ``sin(m g a) = sin(g a) U_{m-1}(cos g a)`` (Chebyshev polynomials).  A group
    is rewritten only if it then needs fewer calls (one if it holds cosines
    only, two otherwise) than it has members.

    Parameters
    ----------
    exprs : sequence of sympy.Expr
        The expressions, rewritten together so that they share the calls.

    Returns
    -------
    list of sympy.Expr
        Expressions equal to ``exprs`` as functions.
    """
    atoms: set[sp.Expr] = set()
    for e in exprs:
        atoms |= e.atoms(sp.sin, sp.cos)
    groups: dict[sp.Expr, list[tuple[sp.Rational, sp.Expr]]] = {}
    for atom in sorted(atoms, key=sp.default_sort_key):
        k, base = atom.args[0].as_coeff_Mul()
        if k.is_Rational and k > 0:
            groups.setdefault(base, []).append((k, atom))
    replacements: dict[sp.Expr, sp.Expr] = {}
    for base in sorted(groups, key=sp.default_sort_key):
        if len(groups[base]) > 1:
            replacements.update(_trig_group_replacements(base, groups[base]))
    if not replacements:
        return list(exprs)
    return [e.xreplace(replacements) for e in exprs]


# --------------------------------------------------------------------------- printer


class BroadcastingNumPyPrinter(NumPyPrinter):
    """NumPy printer for generated modules: ``np.`` prefix, fixed names, fast powers.

    Parameters
    ----------
    names : Mapping[sympy.Symbol, str]
        The Python name of every symbol (arguments and subexpressions).

    Notes
    -----
    Functions print as ``np.cos`` etc. (the module imports ``numpy as np``);
    integer powers ``b**n`` of a symbol with ``3 <= n <= 16`` print as products
    of squares (NumPy squares fast, ``np.power`` is slow); negative integer
    powers print as ``(1/b**n)``.  Unsupported functions raise
    :class:`~sympy.printing.codeprinter.PrintMethodNotImplementedError` (``strict``).
    """

    def __init__(self, names: Mapping[sp.Symbol, str]) -> None:
        super().__init__({"fully_qualified_modules": True, "strict": True, "inline": True})
        self._names = dict(names)

    def _module_format(self, fqn: str, register: bool = True) -> str:
        parts = fqn.split(".")
        if parts[0] == "numpy":
            parts[0] = "np"
            if register:
                self.module_imports["numpy"].add(parts[-1])
            return ".".join(parts)
        if register and len(parts) > 1:
            self.module_imports[parts[0]].add(parts[-1])
        return fqn

    def _print_Symbol(self, expr: sp.Symbol) -> str:
        if expr in self._names:
            return self._names[expr]
        return super()._print_Symbol(expr)

    def _product_power(self, base: str, n: int) -> str:
        if n == 1:
            return base
        if n == 2:
            return f"{base}**2"
        if n % 2 == 0:
            return f"({self._product_power(base, n // 2)})**2"
        return f"{self._product_power(base, n - 1)}*{base}"

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        exp = expr.exp
        if not (exp.is_Integer and expr.is_commutative) or rational:
            return super()._print_Pow(expr, rational=rational)
        n = int(exp)
        if n < 0:
            return f"(1/{self._print(sp.Pow(expr.base, -n, evaluate=False))})"
        base = self.parenthesize(expr.base, PRECEDENCE["Pow"], strict=False)
        if expr.base.is_Symbol and 3 <= n <= _MAX_PRODUCT_POWER:
            text = self._product_power(base, n)
            return f"({text})" if n % 2 else text
        return f"{base}**{n}"

    def _ufunc_call(self, name: str, operands: Sequence[sp.Expr], target: str) -> str:
        printed = ", ".join(self._print(e) for e in operands)
        return f"{self._module_format('numpy.' + name)}({printed}, out={target})"

    def doprint_into(self, expr: sp.Expr, target: str) -> str:
        """A statement storing ``expr`` into the array view ``target``, e.g. ``_out[0, 1, ...]``.

        When the outermost operation is a NumPy ufunc (a sum, difference, product,
        negation, quotient, square or elementary function) it is called with
        ``out=target``, which
        saves a temporary and a copy; otherwise the value is assigned, which
        broadcasts constants to the shape of ``target``.
        """
        expr = sympy_value(expr)
        if isinstance(expr, sp.Add):
            terms = self._as_ordered_terms(expr, order=None)
            rest, last = sp.Add(*terms[:-1]), terms[-1]
            if last.could_extract_minus_sign():
                return self._ufunc_call("subtract", (rest, -last), target)
            return self._ufunc_call("add", (rest, last), target)
        if isinstance(expr, sp.Mul) and expr.is_commutative:
            numerator, denominator = sp.fraction(expr, exact=True)
            if denominator != 1:
                return self._ufunc_call("divide", (numerator, denominator), target)
            factors = expr.as_ordered_factors()
            if factors[0] == -1:
                return self._ufunc_call("negative", (sp.Mul(*factors[1:]),), target)
            return self._ufunc_call("multiply", (sp.Mul(*factors[:-1]), factors[-1]), target)
        if isinstance(expr, sp.Pow) and expr.exp == 2 and expr.is_commutative:
            return self._ufunc_call("square", (expr.base,), target)
        printed = self._print(expr)
        if isinstance(expr, sp.Function) and len(expr.args) == 1:
            name = printed.split("(", 1)[0].removeprefix("np.")
            call = f"np.{name}({self._print(expr.args[0])})"
            if printed == call and isinstance(getattr(np, name, None), np.ufunc):
                return self._ufunc_call(name, expr.args, target)
        return f"{target} = {printed}"


class KernelPrinter(PythonCodePrinter):
    """Scalar Python source with bare function names and small integer powers as products.

    The text is valid both for NumPy arrays and for numba scalars: ``b**n`` with
    ``1 <= |n| <= 8`` prints as the left-to-right product ``(b*b*...)`` (or its
    reciprocal), which both evaluate with the same roundings.
    """

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False})

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and 1 <= abs(int(exponent)) <= 8:
            factor = self.parenthesize(base, 100)  # always parenthesised: a*b*... left to right
            product = "*".join([factor] * abs(int(exponent)))
            return f"({product})" if exponent > 0 else f"(1.0/({product}))"
        return super()._print_Pow(expr, rational)


def lambdify_printer(backend: str, names: Mapping[sp.Symbol, str]):
    """The printer :func:`sympy.lambdify` uses for ``backend``, printing symbols by ``names``.

    ``NumPyPrinter`` or ``MpmathPrinter`` with lambdify's settings, so that the
    printed arithmetic, and hence every rounding, is lambdify's.
    """
    base = NumPyPrinter if backend == "numpy" else MpmathPrinter  # mpmath's text for mpfr too

    class Printer(base):
        def _print_Symbol(self, expr: sp.Symbol) -> str:
            return names.get(expr) or super()._print_Symbol(expr)

        _print_Dummy = _print_Symbol

    settings = {"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True}
    return Printer({**settings, "user_functions": {}})
