"""The derived model as CasADi expressions, for users who solve optimal control with CasADi.

Why a translator and not ``casadi`` code printed as text: the SymPy column is
walked node by node and rebuilt as CasADi ``SX`` (sums, products, powers and
the functions of :data:`CASADI_FUNCTIONS`), after SymPy's common-subexpression
elimination, so the CasADi graph is the same expression, evaluated once per
shared subtree, and nothing is parsed back from a string.

Requires the optional extra ``casadi`` (``pip install "kalman[casadi]"``);
importing this module without it raises :class:`ImportError`.
"""

from __future__ import annotations

import functools
import operator
from collections.abc import Callable, Mapping

import casadi as ca
import sympy as sp

from kalman.errors import ModelError
from kalman.systems.system import ControlSystem

__all__ = ["CASADI_FUNCTIONS", "casadi_expression", "casadi_field", "to_casadi"]

#: SymPy function classes (by name) and their CasADi counterparts.
CASADI_FUNCTIONS: Mapping[str, Callable[..., object]] = {
    "sin": ca.sin,
    "cos": ca.cos,
    "tan": ca.tan,
    "asin": ca.asin,
    "acos": ca.acos,
    "atan": ca.atan,
    "atan2": ca.atan2,
    "sinh": ca.sinh,
    "cosh": ca.cosh,
    "tanh": ca.tanh,
    "exp": ca.exp,
    "log": ca.log,
    "Abs": ca.fabs,
    "sign": ca.sign,
    "Max": lambda *args: functools.reduce(ca.fmax, args),
    "Min": lambda *args: functools.reduce(ca.fmin, args),
}


def casadi_expression(expr: sp.Expr, symbols: Mapping[sp.Symbol, object]) -> object:
    """Rebuild the SymPy expression ``expr`` as a CasADi ``SX`` expression.

    Parameters
    ----------
    expr : sympy.Expr
        The expression to translate.
    symbols : Mapping[sympy.Symbol, object]
        The CasADi value (``SX`` or number) of each free symbol of ``expr``.

    Returns
    -------
    casadi.SX or number
        The same expression tree; shared subtrees are converted once.

    Raises
    ------
    ModelError
        If ``expr`` holds a symbol missing from ``symbols`` or a function
        without a CasADi counterpart here.
    """
    expr = sp.sympify(expr)
    unknown = sorted({type(a).__name__ for a in expr.atoms(sp.Function)} - set(CASADI_FUNCTIONS))
    if unknown:
        raise ModelError(f"field: functions {unknown} have no CasADi counterpart here")
    free = sorted(str(s) for s in expr.free_symbols - set(symbols))
    if free:
        raise ModelError(f"field: symbols {free} have no CasADi value")
    memo: dict[sp.Basic, object] = {}

    def walk(node: sp.Basic) -> object:
        if node in memo:
            return memo[node]
        if node in symbols:
            out = symbols[node]
        elif node.is_Integer:
            out = int(node)
        elif node.is_Number or node.is_NumberSymbol:
            out = float(node)
        elif node.is_Add:
            out = functools.reduce(operator.add, map(walk, node.args))
        elif node.is_Mul:
            out = functools.reduce(operator.mul, map(walk, node.args))
        elif node.is_Pow:
            out = walk(node.base) ** walk(node.exp)
        elif type(node).__name__ in CASADI_FUNCTIONS:
            out = CASADI_FUNCTIONS[type(node).__name__](*map(walk, node.args))
        else:
            raise ModelError(f"field: cannot convert {type(node).__name__} nodes to CasADi")
        memo[node] = out
        return out

    return walk(expr)


def _with_cse(entries: list[sp.Expr], symbols: dict[sp.Symbol, object]) -> list[object]:
    """Translate ``entries`` after :func:`sympy.cse`, each subexpression once."""
    taken = {s.name for e in entries for s in e.free_symbols}
    names = sp.numbered_symbols("cse_", exclude=[sp.Symbol(n) for n in taken])
    replacements, reduced = sp.cse(entries, symbols=names, order="canonical")
    scope = dict(symbols)
    for symbol, subexpression in replacements:
        scope[symbol] = casadi_expression(subexpression, scope)
    return [ca.SX(casadi_expression(e, scope)) for e in reduced]


def to_casadi(system: ControlSystem, *, time: bool = False) -> ca.Function:
    """The field of ``system`` as a CasADi function ``f(z, u, p) -> dz/dt``.

    Parameters
    ----------
    system : ControlSystem
        The system ``dz/dt = f(z, u)`` (e.g. the swimmer in shear of Moreau et al. (2021)).
    time : bool
        Add the time as a fourth argument, ``f(z, u, p, t)``; required when
        the field depends on ``t`` explicitly.

    Returns
    -------
    casadi.Function
        Named after the system, with inputs ``z`` (``n``), ``u`` (``m``),
        ``p`` (``q``) and, with ``time=True``, ``t`` (scalar), and one output
        ``zdot`` (``n``).

    Raises
    ------
    ModelError
        If the field depends on time and ``time`` is false, or holds a
        function without a CasADi counterpart.

    Notes
    -----
    Glossary: ``n`` states, ``m`` controls, ``q`` parameters.  The entries of
    ``z``, ``u`` and ``p`` are ``system.states``, ``system.controls`` and
    ``system.parameters``, in that order.

    Examples
    --------
    >>> from kalman.systems.models import swimmer_in_shear
    >>> f = to_casadi(swimmer_in_shear())
    >>> f([0.0, 1.0, 0.0], [0.5], [0.0]).full().ravel().tolist()
    [1.5, 0.0, -0.25]
    """
    if system.time in system.field.free_symbols and not time:
        raise ModelError(f"field: {system.name} depends on {system.time.name}; pass time=True")
    n, m, q = len(system.states), len(system.controls), len(system.parameters)
    z, u, p, t = ca.SX.sym("z", n), ca.SX.sym("u", m), ca.SX.sym("p", q), ca.SX.sym("t")
    symbols: dict[sp.Symbol, object] = {system.time: t}
    symbols.update((s, z[i]) for i, s in enumerate(system.states))
    symbols.update((c, u[j]) for j, c in enumerate(system.controls))
    symbols.update((c, p[k]) for k, c in enumerate(system.parameters))
    rates = ca.vertcat(*_with_cse(list(system.field), symbols))
    inputs, names = [z, u, p], ["z", "u", "p"]
    if time:
        inputs.append(t)
        names.append("t")
    return ca.Function(system.name, inputs, [rates], names, ["zdot"])


def casadi_field(system: ControlSystem, parameter_values: tuple[float, ...]) -> ca.Function:
    """The field with its parameters fixed: ``f(z, u, t) -> dz/dt`` as an ``SX`` function.

    Parameters
    ----------
    system : ControlSystem
        The system ``dz/dt = f(z, u)``.
    parameter_values : tuple of float
        Values of ``system.parameters``, in order.

    Returns
    -------
    casadi.Function
        ``f(z[n], u[m], t) -> dz/dt[n]``: :func:`to_casadi` called on ``SX``
        symbols, with the parameters set, so the graph is still symbolic.
    """
    if len(parameter_values) != len(system.parameters):
        raise ModelError(
            f"parameter_values: {system.name} has {len(system.parameters)} parameters, "
            f"got {len(parameter_values)} values"
        )
    full = to_casadi(system, time=True)
    n, m = len(system.states), len(system.controls)
    z, u, t = ca.SX.sym("z", n), ca.SX.sym("u", m), ca.SX.sym("t")
    return ca.Function("f", [z, u, t], [full(z, u, ca.DM(list(parameter_values)), t)])
