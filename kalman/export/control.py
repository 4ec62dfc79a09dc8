"""The derived model as python-control systems, for simulation and linear analysis there.

The right-hand side handed to python-control is the project's generated NumPy
code (:func:`kalman.codegen.modules.numpy_function`), not a second
transcription of the equations, and the linearisation is the exact Jacobian
of the symbolic field, evaluated by generated code too, rather than
python-control's finite differences.

Requires the optional extra ``control`` (``pip install "kalman[control]"``);
importing this module without it raises :class:`ImportError`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import control as ct
import numpy as np
import sympy as sp

from kalman.codegen.modules import numpy_function
from kalman.codegen.quantities import system_arguments
from kalman.errors import ParameterError
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = ["to_control", "to_state_space"]


def _field_function(system: ControlSystem):
    """``f(*z, *u, *p, t)`` as generated NumPy code (cached by content hash in codegen)."""
    return numpy_function(
        list(system.field), system_arguments(system, include_time=True), name="field"
    )


def _jacobian_functions(system: ControlSystem):
    """``(df/dz, df/du)`` as generated NumPy code (cached by content hash in codegen)."""
    groups = system_arguments(system, include_time=True)
    z, u = sp.Matrix(system.states), sp.Matrix(system.controls)
    A = numpy_function(system.field.jacobian(z), groups, name="A")
    B = numpy_function(system.field.jacobian(u), groups, name="B")
    return A, B


def _vector(name: str, values: object, length: int) -> np.ndarray:
    array = np.asarray(values, dtype=float).reshape(-1)
    if array.shape != (length,):
        raise ParameterError(f"{name}: needs {length} values, got {array.size}")
    if not np.all(np.isfinite(array)):
        raise ParameterError(f"{name}: must be finite, got {array.tolist()}")
    return array


def to_control(
    system: ControlSystem,
    parameters: Mapping[str, object] | None = None,
    *,
    name: str | None = None,
) -> ct.NonlinearIOSystem:
    """``system`` as a :class:`control.NonlinearIOSystem` with the full state as output.

    Parameters
    ----------
    system : ControlSystem
        The system ``dz/dt = f(z, u)`` (e.g. the swimmer in shear of Moreau et al. (2021)).
    parameters : Mapping[str, float]
        A value for every parameter of ``system`` (``{"E": 5/13}``); these are
        the system's default ``params`` and can be overridden by name in
        python-control's simulation functions.
    name : str, optional
        The python-control name; by default ``system.name``.

    Returns
    -------
    control.NonlinearIOSystem
        States, inputs and outputs named after ``system.states`` and
        ``system.controls``; the outputs are the states.

    Raises
    ------
    ParameterError
        For a missing, unknown or non-numeric parameter value.

    Examples
    --------
    >>> from kalman.systems.models import swimmer_in_shear
    >>> io = to_control(swimmer_in_shear(), {"E": 0.0})
    >>> [float(v) for v in io.dynamics(0.0, [0.0, 1.0, 0.0], [0.5])]
    [1.5, 0.0, -0.25]
    """
    values = dict(
        zip((p.name for p in system.parameters), system.parameter_values(parameters or {}))
    )
    field = _field_function(system)
    n, m = len(system.states), len(system.controls)
    order = [p.name for p in system.parameters]

    def update(t, x, u, params):
        p = [numeric_parameter(k, params.get(k, values[k])) for k in order]
        zu = [*np.reshape(x, n), *np.reshape(u, m)]
        return np.asarray(field(*zu, *p, t), dtype=float).reshape(n)

    states = [s.name for s in system.states]
    return ct.NonlinearIOSystem(
        update,
        None,
        inputs=[c.name for c in system.controls],
        outputs=states,
        states=states,
        params=values,
        name=name or system.name,
    )


def to_state_space(
    system: ControlSystem,
    z: Sequence[float],
    u: Sequence[float],
    parameters: Mapping[str, object] | None = None,
    *,
    t: float = 0.0,
) -> ct.StateSpace:
    """The linearisation ``dz'/dt = A z' + B u'`` at the constant point ``(z, u)``.

    Parameters
    ----------
    system : ControlSystem
        The system ``dz/dt = f(z, u)``.
    z, u : sequence of float
        The point, in the order of ``system.states`` and ``system.controls``.
    parameters : Mapping[str, float]
        A value for every parameter.
    t : float
        The time, for a field that depends on it.

    Returns
    -------
    control.StateSpace
        ``A = df/dz`` and ``B = df/du`` at the point (exact Jacobians of the
        symbolic field), ``C = I``, ``D = 0``.

    Notes
    -----
    Glossary: ``n`` states, ``m`` controls.  At a point that is not an
    equilibrium, ``f(z, u)`` is a constant forcing that a ``StateSpace``
    cannot hold; it is dropped, as in python-control's own ``linearize``.
    """
    n, m = len(system.states), len(system.controls)
    zv, uv = _vector("z", z, n), _vector("u", u, m)
    p = system.parameter_values(parameters or {})
    A_of, B_of = _jacobian_functions(system)
    arguments = [*zv, *uv, *p, numeric_parameter("t", t)]
    A = np.asarray(A_of(*arguments), dtype=float).reshape(n, n)
    B = np.asarray(B_of(*arguments), dtype=float).reshape(n, m)
    return ct.ss(
        A,
        B,
        np.eye(n),
        np.zeros((n, m)),
        inputs=[c.name for c in system.controls],
        outputs=[s.name for s in system.states],
        states=[s.name for s in system.states],
        name=f"{system.name}_linearised",
    )
