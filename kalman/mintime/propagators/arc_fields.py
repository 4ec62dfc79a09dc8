"""The Hamiltonian field of an integrated arc, generated once per system.

:class:`~kalman.mintime.propagators.integrated_arcs.IntegratedArcs` integrates
``w = (z, p)`` with ``F(w) = (f(z, u), -(df/dz)^T p)`` and its Jacobian ``DF`` (part 0)
or the state equation alone (part 1).  This module generates them from the system:
:func:`arc_expressions` (the SymPy quantities), :func:`numpy_fields` (vectorised NumPy
code, the fallback), :func:`kernel_source` and :func:`field_kernel` (a scalar loop over a
batch, compiled by numba, with the NumPy code's bits), and :func:`bound_integrator` (the
compiled DOP853 loop of :mod:`~kalman.mintime.propagators.dop853` on that kernel).
On a singular arc the field is the bang field at ``u = u_s`` and, the field being
affine in ``u``, its Jacobian is ``DF(w, u_s) + (dF/du) (du_s/dw)^T``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from kalman.codegen.hamiltonian import (
    cached_hamiltonian,
    symbolic_hamiltonian,
    system_key,
    vectorised,
)
from kalman.codegen.kernels import numba_available, step_kernel
from kalman.codegen.modules import scalar_statements
from kalman.mintime.propagators.dop853 import bound_kernel, compiled_integrator, integrator_call
from kalman.runtime.compile_lock import dispatcher_lock
from kalman.systems.system import ControlSystem

__all__ = [
    "ArcExpressions",
    "arc_expressions",
    "bound_integrator",
    "field_kernel",
    "kernel_source",
    "numpy_fields",
]


_AUGMENTED: dict[tuple, tuple] = {}


@dataclass(frozen=True)
class ArcExpressions:
    """The symbolic pieces of :func:`numpy_fields`, each with its arguments.

    ``parts[k]`` is ``(field, jacobian, arguments)`` of the Hamiltonian system
    (``k = 0``, in ``w = (z, p)``) and of the state equation (``k = 1``, in ``z``);
    ``law`` and ``gradient`` the singular control and its gradient in ``w``
    (``None`` without one), of ``law_arguments``.
    """

    parts: tuple[tuple[list, list, list], tuple[list, list, list]]
    control: sp.Symbol
    law: sp.Expr | None
    gradient: list | None
    law_arguments: list
    costate_form: bool
    n: int


def arc_expressions(system: ControlSystem) -> ArcExpressions:
    """The fields, Jacobians, singular control and gradient of ``system``'s integrated arcs."""
    sym = symbolic_hamiltonian(system)
    ham = cached_hamiltonian(system)
    z, p = list(system.states), list(ham.costates)
    (u,) = system.controls
    w = z + p
    params = list(system.parameters)
    rhs = sp.Matrix([*system.field, *sym.costate_rhs])
    field = sp.Matrix(system.field)
    parts = (
        (list(rhs), list(rhs.jacobian(w)), w + [u] + params),
        (list(field), list(field.jacobian(z)), z + [u] + params),
    )
    costate_form = sym.singular_costate is not None
    law = sym.singular_costate if costate_form else sym.singular
    gradient = None if law is None else list(sp.Matrix([law]).jacobian(w))
    variables = w if costate_form else z
    return ArcExpressions(parts, u, law, gradient, variables + params, costate_form, len(z))


def numpy_fields(system: ControlSystem) -> tuple:
    """NumPy code of ``F(w)`` and ``DF(w)`` of the Hamiltonian system, generated once per system.

    Returns ``(bang, singular)``.  ``bang`` holds ``(F, DF)`` of the Hamiltonian
    system (part 0, arguments ``(w, u, parameters)``) and of the state equation
    (part 1, ``(z, u, parameters)``).  ``singular`` is ``None`` or ``(law, gradient,
    costate_form)``: the singular control ``u_s`` (of ``z``, or of ``w = (z, p)`` in
    costate form) and its gradient in ``w``.  On a singular arc the field is the
    bang field at ``u = u_s`` (the control substituted after the costate equations
    are formed) and, the field being affine in ``u``, its Jacobian is
    ``DF(w, u_s) + (dF/du) (du_s/dw)^T`` by the chain rule: only ``u_s`` and its
    gradient are generated, not the Jacobian of the substituted field, which for
    a large ``u_s`` is far larger.
    """
    key = system_key(system, ())
    if key in _AUGMENTED:
        return _AUGMENTED[key]
    e = arc_expressions(system)
    bang = tuple(
        (vectorised(field, arguments), vectorised(jacobian, arguments))
        for field, jacobian, arguments in e.parts
    )
    singular = None
    if e.law is not None:
        singular = (
            vectorised([e.law], e.law_arguments),
            vectorised(e.gradient, e.law_arguments),
            e.costate_form,
        )
    _AUGMENTED[key] = (bang, singular)
    return bang, singular


_KERNELS: dict[tuple, Callable | None] = {}


def kernel_source(e: ArcExpressions, part: int) -> str:
    """A loop over a batch computing what the NumPy code of :func:`numpy_fields` computes.

    Every quantity is printed by :func:`kalman.codegen.modules.scalar_statements`, the
    same operations in the same order as its vectorised function, and combined as the
    NumPy code combines them (``dF/du = F(w, 1) - F(w, 0)``, ``F = F(w, 0) + u_s dF/du``,
    ``DF = DF(w, u_s) + (dF/du) (du_s/dw)^T``), so that the two give the same bits.
    Arguments ``(W, U, S, P, F, DF, US, jac)``: the batch ``(B, m)``, its controls,
    its singular flags, the parameter values; the outputs ``F``, ``DF`` (written
    when ``jac``) and the singular control ``US`` (``nan`` on bang arcs).

    The kernel is called at every stage of every step, one element at a time, so its
    intermediates (``F(w, 0)``, ``dF/du``, ``du_s/dw``) are scalar locals and its loops
    over them are written out: no array is allocated per call (that was a third of the
    time of a singular arc's integration), and every entry is the same operation as before.
    The chain-rule term ``(dF/du)_i (du_s/dw)_j`` is added only where ``F_i`` depends on
    ``u`` and ``du_s/dw_j`` is not identically 0 (for a vehicle steered by its heading
    rate, one entry of the 36).
    """
    field, jacobian, arguments = e.parts[part]
    m = len(field)
    singular = e.law is not None and not (part == 1 and e.costate_form)

    def body(expr, args, target, indent):
        names, lines = scalar_statements(sp.Matrix(expr), args, target)
        read = [
            f"{names[s]} = _W[_b, {i}]" if i < m else f"{names[s]} = _P[{i - m - 1}]"
            for i, s in enumerate(args)
            if s != e.control
        ]
        return [indent + line for line in read + lines], names.get(e.control)

    def rows(target_of, control_value, indent):
        lines, name = body(field, arguments, target_of, indent)
        return [indent + f"{name} = {control_value}", *lines] if name else lines

    def jacobian_rows(control_value, indent):
        lines, name = body(jacobian, arguments, lambda k: f"_DF[_b, {k // m}, {k % m}]", indent)
        return [indent + f"{name} = {control_value}", *lines] if name else lines

    out = [
        "def kernel(_W, _U, _S, _P, _F, _DF, _US, _jac):",
        "    for _b in range(_W.shape[0]):",
        "        _US[_b] = np.nan",
    ]
    bang = [
        *rows(lambda k: f"_F[_b, {k}]", "_U[_b]", "            "),
        "            if _jac:",
        *jacobian_rows("_U[_b]", "                "),
    ]
    if not singular:
        out += [line[4:] for line in bang]
        return "\n".join(out) + "\n"
    law_args = e.law_arguments
    read_law = []
    names, law_lines = scalar_statements(sp.Matrix([e.law]), law_args, lambda k: "_us")
    n_vars = len(law_args) - (len(arguments) - m - 1)
    for i, s in enumerate(law_args):
        read_law.append(
            f"{names[s]} = _W[_b, {i}]" if i < n_vars else f"{names[s]} = _P[{i - n_vars}]"
        )
    _, grad_lines = scalar_statements(sp.Matrix(e.gradient), law_args, lambda k: f"_g{k}")
    # where F_i has no u, dF_i/du = F_i(w, 1) - F_i(w, 0) is the difference of the same
    # statements, 0; where du_s/dw_j is identically 0 so is g_j: the entry of DF is left as it is
    moved = [e.control in f.free_symbols for f in field]
    ind = "            "
    out += [
        "        if _S[_b]:",
        *(ind + line for line in read_law + law_lines),
        ind + "_US[_b] = _us",
        *rows(lambda k: f"_d{k}", "0.0", ind),
        *rows(lambda k: f"_r{k}", "1.0", ind),
        *(ind + f"_r{i} = _r{i} - _d{i}" for i in range(m)),
        *(ind + f"_F[_b, {i}] = _d{i} + _us * _r{i}" for i in range(m)),
        ind + "if _jac:",
        *jacobian_rows("_us", ind + "    "),
        *(ind + "    " + line for line in read_law + grad_lines),
        *(
            ind + f"    _DF[_b, {i}, {j}] = _DF[_b, {i}, {j}] + _r{i} * _g{j}"
            for i in range(m)
            for j in range(m)
            if moved[i] and e.gradient[j] != 0
        ),
        "        else:",
        *bang,
    ]
    return "\n".join(out) + "\n"


def field_kernel(system: ControlSystem, part: int) -> Callable | None:
    """The compiled :func:`kernel_source` of ``system`` (cached), or ``None``.

    ``None`` without numba, or where the quantities do not print or compile as
    scalar code: the integrated arcs then evaluate the vectorised NumPy code.
    """
    key = (system_key(system, ()), part)
    if key not in _KERNELS:
        _KERNELS[key] = None
        if numba_available():
            e = arc_expressions(system)
            m = len(e.parts[part][0])
            try:
                kernel = step_kernel(kernel_source(e, part), "numba")
                P = np.zeros(len(system.parameters))
                with dispatcher_lock(kernel):  # one process compiles, the others load
                    for flag in (False, True):  # compile now: a failure falls back to NumPy
                        W, S = np.full((1, m), 0.5), np.array([flag and e.law is not None])
                        kernel(W, np.zeros(1), S, P, np.empty((1, m)), np.empty((1, m, m)),
                               np.empty(1), True)  # fmt: skip
            except Exception:  # noqa: BLE001 - any failure of printing or numba: NumPy instead
                kernel = None
            _KERNELS[key] = kernel
    return _KERNELS[key]


def bound_integrator(kernel: Callable | None) -> Callable | None:
    """The compiled DOP853 loop of :mod:`~kalman.mintime.propagators.dop853` bound to the
    field ``kernel`` (:func:`field_kernel`), or ``None`` (no kernel, no numba, or the kernel does
    not compile for the loop's signature: SciPy's DOP853 is used instead)."""
    compiled = compiled_integrator() if kernel is not None else None
    if compiled is None:
        return None
    integrate, signature = compiled
    try:
        bound = bound_kernel(kernel, signature)
    except Exception:  # noqa: BLE001 - numba could not type it so: SciPy's DOP853
        return None
    return functools.partial(integrator_call, integrate, bound)
