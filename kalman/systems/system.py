"""Control systems ``dz/dt = f(z, u)`` held symbolically.

A :class:`ControlSystem` is the one representation every other module works
with: the swimmer in shear of Moreau et al. (2021) is one instance, built by
:func:`kalman.systems.faxen.swimmer_system`; a user's own system is another.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from numbers import Real

import sympy as sp

from kalman.errors import ModelError, NotControlAffineError, ParameterError
from kalman.latex.printer import latex_display

__all__ = ["ControlAffineSplit", "ControlSystem", "numeric_parameter"]

TIME = sp.Symbol("t", real=True)


def numeric_parameter(name: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise :class:`ParameterError` naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (Real, sp.Number)):
        try:
            value = sp.sympify(value)
        except (sp.SympifyError, TypeError):
            raise ParameterError(f"{name}: must be a real number, got {value!r}") from None
        if not (isinstance(value, sp.Basic) and value.is_number and value.is_real):
            raise ParameterError(f"{name}: must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ParameterError(f"{name}: must be finite, got {value!r}")
    return out


def _interval_text(domain: sp.Set) -> str:
    """``[0, 1)`` for an interval, else SymPy's own text."""
    if isinstance(domain, sp.Interval):
        left = "(" if domain.left_open else "["
        right = ")" if domain.right_open else "]"
        return f"{left}{domain.start}, {domain.end}{right}"
    return sp.sstr(domain)


@dataclass(frozen=True)
class ControlAffineSplit:
    """The split ``f(z, u) = f0(z) + sum_i u_i f_i(z)`` of a control-affine field.

    Attributes
    ----------
    drift : sympy.ImmutableMatrix
        ``f0``, the field with every control set to zero.
    inputs : tuple of sympy.ImmutableMatrix
        ``f_i = df/du_i``, one column per control, free of every control.
    """

    drift: sp.ImmutableMatrix
    inputs: tuple[sp.ImmutableMatrix, ...]


@dataclass(frozen=True)
class ControlSystem:
    """A control system ``dz/dt = f(z, u)`` with symbolic parameters.

    Parameters
    ----------
    name : str
        A short name used in generated code and reports.
    states, controls, parameters : tuple of sympy.Symbol
        The state vector ``z``, the control vector ``u`` and the constant
        parameters, in this order everywhere (generated code, simulation).
    field : sympy.ImmutableMatrix
        The column ``f(z, u)``, of the same length as ``states``.
    meanings : Mapping[str, str]
        A short meaning for each symbol name, used in reports.
    ranges : Mapping[str, sympy.Set]
        The admissible values of some parameters, by name (for the swimmer
        ``E`` in ``[0, 1)``); checked by :meth:`check_ranges`.

    Notes
    -----
    The time symbol is ``t``; ``field`` may depend on it explicitly.
    """

    name: str
    states: tuple[sp.Symbol, ...]
    controls: tuple[sp.Symbol, ...]
    parameters: tuple[sp.Symbol, ...]
    field: sp.ImmutableMatrix
    meanings: Mapping[str, str] = field(default_factory=dict)
    time: sp.Symbol = TIME
    ranges: Mapping[str, sp.Set] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for label, group in (
            ("states", self.states),
            ("controls", self.controls),
            ("parameters", self.parameters),
        ):
            if not isinstance(group, tuple) or not all(isinstance(s, sp.Symbol) for s in group):
                raise ModelError(f"{label}: must be a tuple of sympy Symbols")
        if not self.states:
            raise ModelError("states: a control system needs at least one state")
        names = [s.name for s in (*self.states, *self.controls, *self.parameters)]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ModelError(f"symbols: names must be distinct, repeated {duplicates}")
        if self.time.name in names:
            raise ModelError(f"symbols: {self.time.name!r} is reserved for time")
        f = sp.ImmutableMatrix(self.field)
        if f.shape != (len(self.states), 1):
            raise ModelError(
                f"field: must be a column of length {len(self.states)}, got shape {f.shape}"
            )
        known = {*self.states, *self.controls, *self.parameters, self.time}
        unknown = sorted(str(s) for s in f.free_symbols - known)
        if unknown:
            raise ModelError(f"field: depends on undeclared symbols {unknown}")
        object.__setattr__(self, "field", f)
        object.__setattr__(self, "meanings", dict(self.meanings))
        parameter_names = {p.name for p in self.parameters}
        ranges = dict(self.ranges)
        for key, domain in ranges.items():
            if key not in parameter_names:
                raise ModelError(f"ranges: {key!r} is not a parameter")
            if not isinstance(domain, sp.Set):
                raise ModelError(f"ranges: the range of {key} must be a sympy Set, got {domain!r}")
        object.__setattr__(self, "ranges", ranges)

    @classmethod
    def from_equations(
        cls,
        name: str,
        equations: Mapping[sp.Symbol, sp.Expr],
        controls: Iterable[sp.Symbol],
        parameters: Iterable[sp.Symbol] = (),
        meanings: Mapping[str, str] | None = None,
    ) -> ControlSystem:
        """Build a system from ``{state: rate}``, in the mapping's order."""
        states = tuple(equations)
        return cls(
            name=name,
            states=states,
            controls=tuple(controls),
            parameters=tuple(parameters),
            field=sp.ImmutableMatrix([sp.sympify(equations[s]) for s in states]),
            meanings=dict(meanings or {}),
        )

    @property
    def dimension(self) -> int:
        """The number of states ``n``."""
        return len(self.states)

    def state(self, name: str) -> sp.Symbol:
        """Return the state symbol called ``name`` (a :class:`ModelError` if unknown)."""
        for s in self.states:
            if s.name == name:
                return s
        known = ", ".join(s.name for s in self.states)
        raise ModelError(f"state: unknown state name {name!r} (states are {known})")

    def state_indices(self, names: Iterable[str]) -> tuple[int, ...]:
        """Positions of the named states in :attr:`states`."""
        return tuple(self.states.index(self.state(n)) for n in names)

    def control_affine(self) -> ControlAffineSplit:
        """Split ``f = f0 + sum_i u_i f_i`` and verify it exactly.

        Raises
        ------
        NotControlAffineError
            If some ``df/du_i`` still depends on a control.
        """
        zero = dict.fromkeys(self.controls, 0)
        drift = sp.ImmutableMatrix(self.field.subs(zero))
        inputs = []
        for u in self.controls:
            column = self.field.diff(u)
            if column.free_symbols & set(self.controls):
                raise NotControlAffineError(
                    f"field: not affine in the control {u.name} (df/d{u.name} depends on a control)"
                )
            inputs.append(sp.ImmutableMatrix(column))
        rebuilt = drift + sum(
            (u * g for u, g in zip(self.controls, inputs)), sp.zeros(self.dimension, 1)
        )
        if sp.simplify(rebuilt - self.field) != sp.zeros(self.dimension, 1):
            raise NotControlAffineError("field: f0 + u f1 does not reproduce f")
        return ControlAffineSplit(drift, tuple(inputs))

    def substitute(self, values: Mapping[sp.Symbol | str, object]) -> ControlSystem:
        """Return the system with some parameters replaced by numbers or expressions."""
        by_name = {p.name: p for p in self.parameters}
        subs = {}
        for key, value in values.items():
            name = key if isinstance(key, str) else key.name
            if name not in by_name:
                raise ModelError(f"parameters: {name!r} is not a parameter of {self.name}")
            subs[by_name[name]] = sp.sympify(value)
        return ControlSystem(
            name=self.name,
            states=self.states,
            controls=self.controls,
            parameters=tuple(p for p in self.parameters if p not in subs),
            field=sp.ImmutableMatrix(self.field.subs(subs)),
            meanings=self.meanings,
            time=self.time,
            ranges={k: v for k, v in self.ranges.items() if k not in {s.name for s in subs}},
        )

    def parameter_values(self, values: Mapping[str, object]) -> tuple[float, ...]:
        """Validated numeric values for :attr:`parameters`, in order."""
        out = []
        for p in self.parameters:
            if p.name not in values:
                raise ParameterError(f"{p.name}: a value is required for this parameter")
            out.append(numeric_parameter(p.name, values[p.name]))
        extra = sorted(set(values) - {p.name for p in self.parameters})
        if extra:
            raise ParameterError(f"parameters: unknown names {extra} for {self.name}")
        return tuple(out)

    def check_ranges(self, values: Mapping[str, float]) -> None:
        """Raise :class:`ParameterError` for a value outside its declared :attr:`ranges`."""
        for name, domain in self.ranges.items():
            if name in values and not bool(domain.contains(sp.Float(values[name]))):
                raise ParameterError(
                    f"{name}: {values[name]:g} is outside its range {_interval_text(domain)} "
                    f"declared by {self.name}"
                )

    def _repr_latex_(self) -> str:
        """The field ``f(z, u)`` as LaTeX (Jupyter)."""
        return latex_display(self.field)
