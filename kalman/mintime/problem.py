"""The minimum-time problem: a single-input control-affine system, bounds, ends."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache, cached_property
from typing import Literal

import numpy as np
import sympy as sp

from kalman.codegen.hamiltonian import symbolic_hamiltonian
from kalman.errors import ModelError, ParameterError
from kalman.systems.canonical import is_zero
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = ["ANGLE_READINGS", "AngleReading", "MinTimeProblem"]


TWO_PI = 2 * math.pi

#: how a terminal condition on an angle is read: literally, modulo ``2 pi`` or modulo ``pi``
AngleReading = Literal["literal", "2pi", "pi"]
#: the period of each reading (``None``: literal), from the finest target set to the coarsest
ANGLE_READINGS: dict[str, float | None] = {"literal": None, "2pi": TWO_PI, "pi": math.pi}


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


def _wrap(delta: np.ndarray, period: np.ndarray) -> np.ndarray:
    """Differences of angles to ``[-period/2, period/2)``."""
    return np.mod(delta + period / 2, period) - period / 2


@cache
def shift_invariant(field: sp.ImmutableMatrix, state: sp.Symbol, shift: sp.Expr) -> bool:
    """Whether ``field`` depends on ``state`` and is unchanged by ``state -> state + shift`` (proved).

    ``shift = 2 pi``: the state is an angle of the model.  ``shift = pi``: the
    states ``state`` and ``state + pi`` have the same dynamics, so a target on
    ``state`` is met modulo ``pi``.
    """
    if not any(state in f.free_symbols for f in field):
        return False
    shifted = field.subs(state, state + shift)
    return all(is_zero(d) for d in shifted - field)


def _readings(system: ControlSystem, names, target, periodic, angles) -> dict[str, str]:
    """The reading of every angle target (``angles``, ``periodic`` or literal), validated."""
    field = sp.ImmutableMatrix(system.field)
    symbol = {s.name: s for s in system.states}
    given: dict[str, str] = {}
    if not isinstance(angles, Mapping):
        raise ParameterError("angles: must be a mapping of state names to readings")
    for key, reading in angles.items():
        name = _name_of(key, "angles")
        if name not in names:
            raise ParameterError(f"angles: {name!r} is not a state of {system.name}")
        if reading not in ANGLE_READINGS:
            raise ParameterError(
                f"angles[{name!r}]: a reading is one of {list(ANGLE_READINGS)}, got {reading!r}"
            )
        if name not in target:
            raise ParameterError(f"angles[{name!r}]: {name} has no terminal condition to read")
        if name in periodic and reading != "2pi":
            raise ParameterError(
                f"angles[{name!r}]: inconsistent with periodic, which reads {name} modulo 2 pi"
            )
        given[name] = reading
    for name in periodic:
        if not shift_invariant(field, symbol[name], 2 * sp.pi):
            raise ParameterError(
                f"periodic: {name!r} is not an angle of {system.name} "
                "(the field does not depend on it 2 pi-periodically)"
            )
    out: dict[str, str] = {}
    for name in names:
        if name not in target:
            continue
        reading = given.get(name, "2pi" if name in periodic else "literal")
        angle = shift_invariant(field, symbol[name], 2 * sp.pi)
        if reading != "literal" and not angle:
            raise ParameterError(
                f"angles[{name!r}]: {name} is not an angle of {system.name} "
                "(the field does not depend on it 2 pi-periodically)"
            )
        if reading == "pi" and not shift_invariant(field, symbol[name], sp.pi):
            raise ParameterError(
                f"angles[{name!r}]: modulo pi needs the same dynamics at {name} and {name} + pi, "
                f"but the field of {system.name} changes under {name} -> {name} + pi"
            )
        if angle:
            out[name] = reading
    return out


#: the systems solve_min_time takes, said wherever one is refused
SOLVER_CLASS = (
    "the minimum-time solver takes autonomous single-input control-affine systems "
    "z' = f0(z) + u f1(z) with u_min <= u <= u_max"
)


def _refuse_outside_the_class(system: ControlSystem) -> None:
    """Raise a one-line :class:`ModelError` naming the class when ``system`` is outside it."""
    if len(system.controls) != 1:
        raise ModelError(
            f"system: {system.name} has {len(system.controls)} controls; {SOLVER_CLASS}"
        )
    if system.time in system.field.free_symbols:
        raise ModelError(
            f"system: the field of {system.name} depends on the time {system.time}; {SOLVER_CLASS}"
        )
    try:
        system.control_affine()
    except ModelError as exc:
        raise ModelError(f"system: {exc}; {SOLVER_CLASS}") from None


@dataclass(frozen=True)
class MinTimeProblem:
    """The minimum-time problem for a single-input control-affine system.

    Minimise ``T`` subject to ``dz/dt = f0(z) + u f1(z)``, ``u_min <= u <=
    u_max``, the initial state and the terminal conditions.

    Parameters
    ----------
    system : ControlSystem
        ``dz/dt = f0(z) + u f1(z)`` (e.g. the swimmer in shear of Moreau et al. (2021)).
    u_min, u_max : float
        Bounds of the control, ``u_min < 0 < u_max`` (the control can be switched off).
    initial : Mapping[str, float]
        ``z(0)``: a value for every state.
    target : Mapping[str, float]
        Terminal conditions ``z_k(T) = value`` on any non-empty subset of the
        states (e.g. ``x(T) = x_f, y(T) = y_f``); the other final
        states are free.
    parameters : Mapping[str, float]
        A value for every parameter of ``system`` (``{"E": 5/13}``).
    t_max : float, optional
        Largest admissible final time.
    periodic : tuple of str
        States that are angles read modulo ``2 pi`` (shorthand for ``angles``
        with ``"2pi"``).
    angles : Mapping[str, {"literal", "2pi", "pi"}]
        How the terminal condition on an angle is read: literally, modulo
        ``2 pi`` (the same heading) or modulo ``pi`` (allowed only where the
        field is unchanged by ``theta -> theta + pi``, so ``theta_f`` and
        ``theta_f + pi`` are the same target).  After validation it holds the
        reading of *every* targeted state in which the field is ``2 pi``-periodic
        (literal unless stated); :func:`kalman.mintime.search.solve_min_time`
        also reports the other readings (:attr:`MinTimeSolution.readings`).

    Raises
    ------
    ParameterError
        For bounds not straddling 0, unknown, missing, duplicate or
        inconsistent names and values, an angle reading the model does not
        allow or that contradicts ``periodic``, a parameter outside the range its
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
    angles: Mapping[str, AngleReading] = field(default_factory=dict)

    def __post_init__(self) -> None:
        system = self.system
        if not isinstance(system, ControlSystem):
            raise ParameterError(f"system: must be a ControlSystem, got {type(system).__name__}")
        _refuse_outside_the_class(system)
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
            if name in target:
                same = math.isclose(target[name], value, rel_tol=0, abs_tol=1e-15)
                rule = "duplicate" if same else "inconsistent"
                raise ParameterError(f"target: {rule} terminal conditions on {name}")
            target[name] = value
        if not target:
            raise ParameterError("target: needs at least one terminal condition")
        angles = _readings(system, names, target, periodic, self.angles)
        given = {n: target[n] for n in names if n in target}
        for name, reading in angles.items():
            period = ANGLE_READINGS[reading]
            if period is not None:
                target[name] = float(np.mod(target[name], period))
        periodic = (*periodic, *(n for n, r in angles.items() if r == "2pi" and n not in periodic))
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
        object.__setattr__(self, "angles", angles)
        object.__setattr__(self, "_given_target", given)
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

    @property
    def given_target(self) -> dict[str, float]:
        """The terminal values as given, before angles were reduced by their period."""
        return dict(self._given_target)

    @property
    def angle_periods(self) -> dict[str, float]:
        """The period of every angle target read modulo something (``2 pi`` or ``pi``)."""
        return {n: ANGLE_READINGS[r] for n, r in self.angles.items() if ANGLE_READINGS[r]}

    @property
    def bounds(self) -> tuple[float, float]:
        """``(u_min, u_max)``."""
        return (self.u_min, self.u_max)

    def bound(self, kind: str) -> float:
        """``u_min`` for ``"min"``, ``u_max`` for ``"max"``."""
        if kind == "min":
            return self.u_min
        if kind == "max":
            return self.u_max
        raise ParameterError(f"kind: a bound is 'min' or 'max', got {kind!r}")

    @cached_property
    def _terminal_spec(self) -> tuple[tuple[int, ...], np.ndarray, np.ndarray, np.ndarray]:
        """Constrained indices, target values, wrap flags and periods (computed once)."""
        idx = self.constrained_indices
        names = self.state_names
        values = np.array([self.target[names[i]] for i in idx])
        periods = self.angle_periods
        wrap = np.array([names[i] in periods for i in idx])
        period = np.array([periods.get(names[i], 1.0) for i in idx])
        return idx, values, wrap, period

    def terminal_residual(self, final: np.ndarray) -> np.ndarray:
        """``z_k(T) - target_k`` for the constrained states, shape ``(B, m)``.

        Angles read modulo a period (:attr:`angle_periods`) are wrapped to
        ``[-period/2, period/2)``.
        """
        idx, values, wrap, period = self._terminal_spec
        delta = np.asarray(final)[..., idx] - values
        if not wrap.any():
            return delta
        return np.where(wrap, _wrap(delta, period), delta)
