"""The minimum-time problem (``eq:ocp``): a single-input control-affine system, bounds, ends."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy as sp

from kalman.errors import ParameterError
from kalman.numerics.arcs import symbolic_hamiltonian
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = ["MinTimeProblem"]


TWO_PI = 2 * math.pi


def _name_of(key: object, argument: str) -> str:
    if isinstance(key, sp.Symbol):
        return key.name
    if isinstance(key, str):
        return key
    raise ParameterError(f"{argument}: keys must be state names or symbols, got {key!r}")


def _pairs(argument: str, values: object) -> list[tuple[str, float]]:
    if isinstance(values, Mapping):
        items = list(values.items())
    elif isinstance(values, Iterable) and not isinstance(values, (str, bytes)):
        items = list(values)
        if not all(isinstance(i, tuple) and len(i) == 2 for i in items):
            raise ParameterError(f"{argument}: must be a mapping or (name, value) pairs")
    else:
        raise ParameterError(f"{argument}: must be a mapping of state names to numbers")
    return [(_name_of(k, argument), numeric_parameter(f"{argument}[{k}]", v)) for k, v in items]


def _wrap(delta: np.ndarray) -> np.ndarray:
    """Angles to ``[-pi, pi)``."""
    return np.mod(delta + math.pi, TWO_PI) - math.pi


@dataclass(frozen=True)
class MinTimeProblem:
    """The minimum-time problem ``eq:ocp`` for a single-input control-affine system.

    Parameters
    ----------
    system : ControlSystem
        ``dz/dt = f0(z) + u f1(z)`` (eq. (2), ``eq:motion``, for the swimmer).
    u_min, u_max : float
        Bounds of the control, ``u_min < 0 < u_max`` (the control can be switched off).
    initial : Mapping[str, float]
        ``z(0)``: a value for every state.
    target : Mapping[str, float]
        Terminal conditions ``z_k(T) = value`` on any non-empty subset of the
        states (``x(T) = x_f, y(T) = y_f`` in ``eq:ocp``); the other final
        states are free.
    parameters : Mapping[str, float]
        A value for every parameter of ``system`` (``{"E": 5/13}``).
    t_max : float, optional
        Largest admissible final time.
    periodic : tuple of str
        States that are angles: their terminal conditions hold modulo ``2 pi``.

    Raises
    ------
    ParameterError
        For bounds not straddling 0, unknown, missing, duplicate or
        inconsistent names and values, a parameter outside the range its
        system declares (:attr:`ControlSystem.ranges`, e.g. ``E = 1``), a
        non-positive ``t_max``, or a target already met at ``t = 0``.
    """

    system: ControlSystem
    u_min: float
    u_max: float
    initial: Mapping[str, float]
    target: Mapping[str, float]
    parameters: Mapping[str, float] = field(default_factory=dict)
    t_max: float | None = None
    periodic: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        system = self.system
        if not isinstance(system, ControlSystem):
            raise ParameterError(f"system: must be a ControlSystem, got {type(system).__name__}")
        if len(system.controls) != 1:
            raise ParameterError(
                f"system: needs exactly one control, {system.name} has {len(system.controls)}"
            )
        symbolic_hamiltonian(system)  # control-affine, single input (cached per system)
        u_min = numeric_parameter("u_min", self.u_min)
        u_max = numeric_parameter("u_max", self.u_max)
        if not u_min < 0 < u_max:
            raise ParameterError(f"u_min, u_max: need u_min < 0 < u_max, got {u_min}, {u_max}")
        names = tuple(s.name for s in system.states)
        periodic = tuple(_name_of(p, "periodic") for p in self.periodic)
        for p in periodic:
            if p not in names:
                raise ParameterError(f"periodic: {p!r} is not a state of {system.name}")
        initial = dict(_pairs("initial", self.initial))
        if len(initial) != len(_pairs("initial", self.initial)):
            raise ParameterError("initial: a state is given twice")
        unknown = sorted(set(initial) - set(names))
        if unknown:
            raise ParameterError(f"initial: unknown states {unknown} (states are {list(names)})")
        missing = [n for n in names if n not in initial]
        if missing:
            raise ParameterError(f"initial: a value is required for every state, missing {missing}")
        target: dict[str, float] = {}
        for name, value in _pairs("target", self.target):
            if name not in names:
                raise ParameterError(f"target: {name!r} is not a state (states are {list(names)})")
            if name in periodic:
                value = float(np.mod(value, TWO_PI))
            if name in target:
                same = math.isclose(target[name], value, rel_tol=0, abs_tol=1e-15)
                rule = "duplicate" if same else "inconsistent"
                raise ParameterError(f"target: {rule} terminal conditions on {name}")
            target[name] = value
        if not target:
            raise ParameterError("target: needs at least one terminal condition")
        values = system.parameter_values(self.parameters)
        system.check_ranges(dict(zip((q.name for q in system.parameters), values)))
        t_max = self.t_max
        if t_max is not None:
            t_max = numeric_parameter("t_max", t_max)
            if t_max <= 0:
                raise ParameterError(f"t_max: must be positive, got {t_max}")
        object.__setattr__(self, "u_min", u_min)
        object.__setattr__(self, "u_max", u_max)
        object.__setattr__(self, "initial", {n: initial[n] for n in names})
        object.__setattr__(self, "target", {n: target[n] for n in names if n in target})
        object.__setattr__(
            self, "parameters", dict(zip((p.name for p in system.parameters), values))
        )
        object.__setattr__(self, "t_max", t_max)
        object.__setattr__(self, "periodic", periodic)
        if np.max(np.abs(self.terminal_residual(self.initial_state[None, :]))) < 1e-14:
            raise ParameterError("target: already met by the initial state (T = 0)")

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states, in order."""
        return tuple(s.name for s in self.system.states)

    @property
    def initial_state(self) -> np.ndarray:
        """``z(0)`` as an array."""
        return np.array([self.initial[n] for n in self.state_names])

    @property
    def parameter_tuple(self) -> tuple[float, ...]:
        """Parameter values in ``system.parameters`` order."""
        return tuple(self.parameters[p.name] for p in self.system.parameters)

    @property
    def constrained_indices(self) -> tuple[int, ...]:
        """Indices of the states with a terminal condition."""
        return tuple(i for i, n in enumerate(self.state_names) if n in self.target)

    @property
    def free_indices(self) -> tuple[int, ...]:
        """Indices of the free final states."""
        return tuple(i for i, n in enumerate(self.state_names) if n not in self.target)

    def bound(self, kind: str) -> float:
        """``u_min`` for ``"min"``, ``u_max`` for ``"max"``."""
        if kind == "min":
            return self.u_min
        if kind == "max":
            return self.u_max
        raise ParameterError(f"kind: a bound is 'min' or 'max', got {kind!r}")

    @cached_property
    def _terminal_spec(self) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
        """Constrained indices, target values and wrap flags (computed once)."""
        idx = self.constrained_indices
        names = self.state_names
        values = np.array([self.target[names[i]] for i in idx])
        wrap = np.array([names[i] in self.periodic for i in idx])
        return idx, values, wrap

    def terminal_residual(self, final: np.ndarray) -> np.ndarray:
        """``z_k(T) - target_k`` for the constrained states (angles wrapped), shape ``(B, m)``."""
        idx, values, wrap = self._terminal_spec
        delta = np.asarray(final)[..., idx] - values
        if not wrap.any():
            return delta
        return np.where(wrap, _wrap(delta), delta)
