"""Control systems ``dz/dt = f(z, u)`` held symbolically.

A :class:`ControlSystem` is the one representation every other module works
with: the swimmer in shear of Moreau et al. (2021) is one instance, built by
:func:`kalman.systems.faxen.swimmer_system`; a user's own system is another.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from numbers import Real

import sympy as sp

from kalman.errors import ModelError, NotControlAffineError, ParameterError
from kalman.latex.plain_text import read_number, sympy_value

__all__ = ["ControlAffineSplit", "ControlSystem", "numeric_parameter"]

TIME = sp.Symbol("t", real=True)


def numeric_parameter(name: str, value: object) -> float:
    """Return ``value`` as a finite float, or raise :class:`ParameterError` naming ``name``.

    ``value`` is a real number, a SymPy number, or text read by
    :func:`kalman.latex.plain_text.read_number` (``"pi/2"``, ``"5/13"``), never
    by :func:`sympy.sympify`: text from a data file is not run as Python.
    """
    if isinstance(value, str):
        value = read_number(value, name, error=ParameterError)
    if isinstance(value, bool):
        raise ParameterError(f"{name}: must be a real number, got {_shown(value)}")
    if getattr(value, "shape", None) == () and hasattr(value, "item"):
        value = value.item()  # a NumPy 0-d array
    if hasattr(value, "_mpf_") and not isinstance(value, sp.Basic):
        value = sp.Float(value)  # an mpmath number
    if not isinstance(value, (Real, sp.Basic)):
        # never sympify a container: SymPy would convert its items, text included, with eval
        raise ParameterError(f"{name}: must be a real number, got {_shown(value)}")
    if isinstance(value, sp.Basic) and not (value.is_number and value.is_real):
        raise ParameterError(f"{name}: must be a real number, got {_shown(value)}")
    try:
        out = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(f"{name}: must be a finite real number, got {_shown(value)}") from None
    if not math.isfinite(out):
        raise ParameterError(f"{name}: must be finite, got {value!r}")
    return out


def _shown(value: object) -> str:
    """``repr(value)``, cut to one short line for a message."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 80 else text[:77] + "..."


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


def _inside(domain: sp.Set, value: float) -> bool:
    """Whether ``value`` lies in ``domain``, by SymPy's ``contains``; remembered for a float or int."""
    if type(value) not in (float, int):
        return bool(domain.contains(sp.Float(value)))
    return _inside_number(domain, value)


@lru_cache(maxsize=4096)
def _inside_number(domain: sp.Set, value: float) -> bool:
    """:func:`_inside` for a plain number (SymPy's test is not free)."""
    return bool(domain.contains(sp.Float(value)))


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

    def __getstate__(self) -> dict:
        """The fields only: the control-affine split kept by :meth:`control_affine` is not sent."""
        return {k: v for k, v in self.__dict__.items() if k != "_control_affine"}

    def __repr__(self) -> str:
        """The name and the symbols, not the field (which may run to pages; see :attr:`field`)."""

        def names(group: tuple[sp.Symbol, ...]) -> str:
            return "(" + ", ".join(s.name for s in group) + ("," if len(group) == 1 else "") + ")"

        return (
            f"ControlSystem({self.name!r}, states={names(self.states)}, "
            f"controls={names(self.controls)}, parameters={names(self.parameters)})"
        )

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
            field=sp.ImmutableMatrix([sympy_value(equations[s]) for s in states]),
            meanings=dict(meanings or {}),
        )

    @property
    def dimension(self) -> int:
        """The number of states ``n``."""
        return len(self.states)

    def state(self, name: str | sp.Symbol) -> sp.Symbol:
        """The state symbol called ``name``, given as a string or a Symbol (a :class:`ModelError` if unknown)."""
        key = name.name if isinstance(name, sp.Symbol) else name
        for s in self.states:
            if s.name == key:
                return s
        known = ", ".join(s.name for s in self.states)
        raise ModelError(f"state: unknown state name {key!r} (states are {known})")

    def state_indices(self, names: Iterable[str | sp.Symbol]) -> tuple[int, ...]:
        """Positions of the named states (strings or Symbols) in :attr:`states`."""
        return tuple(self.states.index(self.state(n)) for n in names)

    def state_values(self, value: object, what: str = "state") -> tuple[object, ...]:
        """A state given either way, as its values in the order of :attr:`states`.

        Parameters
        ----------
        value : mapping or sequence
            A mapping from state names (strings or Symbols) to values, every
            state given; or a sequence of :attr:`dimension` values in the
            order of :attr:`states` (as ``scipy.integrate.solve_ivp`` and
            python-control take one).
        what : str
            The argument's name, for the messages.

        Returns
        -------
        tuple
            The values, unconverted, in the order of :attr:`states`.

        Raises
        ------
        ParameterError
            For an unknown or missing state, or a sequence of the wrong length.
        """
        names = [s.name for s in self.states]
        if isinstance(value, Mapping):
            given: dict[str, object] = {}
            for key, v in value.items():
                if not isinstance(key, str | sp.Symbol):
                    raise ParameterError(
                        f"{what}: keys must be state names or Symbols, got {key!r}"
                    )
                name = key.name if isinstance(key, sp.Symbol) else key
                if name not in names:
                    raise ParameterError(f"{what}: {name!r} is not a state (states are {names})")
                if name in given:
                    raise ParameterError(f"{what}: the state {name} is given twice")
                given[name] = v
            missing = [n for n in names if n not in given]
            if missing:
                raise ParameterError(
                    f"{what}: a value is required for every state, missing {missing}"
                )
            return tuple(given[n] for n in names)
        if isinstance(value, str | bytes) or not isinstance(value, Iterable):
            raise ParameterError(
                f"{what}: must be a mapping by state name or a sequence of {self.dimension} "
                f"values in the order {names}, got {value!r}"
            )
        entries = list(value)
        if len(entries) != self.dimension:
            raise ParameterError(
                f"{what}: a sequence needs {self.dimension} values, in the order {names}; "
                f"got {len(entries)}"
            )
        return tuple(entries)

    def control_affine(self) -> ControlAffineSplit:
        """Split ``f = f0 + sum_i u_i f_i`` and verify it exactly.

        Raises
        ------
        NotControlAffineError
            If some ``df/du_i`` still depends on a control.

        Notes
        -----
        The split is computed once per system (a system is immutable) and kept on it.
        """
        known = self.__dict__.get("_control_affine")
        if known is None:
            known = self._split_control_affine()
            object.__setattr__(self, "_control_affine", known)
        return known

    def _split_control_affine(self) -> ControlAffineSplit:
        """:meth:`control_affine`, computed."""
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
        difference = rebuilt - self.field
        if difference.expand() != sp.zeros(self.dimension, 1) and sp.simplify(
            difference
        ) != sp.zeros(self.dimension, 1):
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
            if isinstance(value, str):  # text is data: read, never evaluated
                value = read_number(value, name, error=ModelError)
            elif isinstance(value, bool) or not isinstance(value, Real | sp.Basic):
                raise ModelError(
                    f"parameters: {name} must be a number or expression, got {value!r}"
                )
            subs[by_name[name]] = sympy_value(value)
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

    def parameter_values(self, values: Mapping[str | sp.Symbol, object]) -> tuple[float, ...]:
        """Validated numeric values for :attr:`parameters`, in order (keys: names or Symbols)."""
        values = {k.name if isinstance(k, sp.Symbol) else k: v for k, v in dict(values).items()}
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
            if name in values and not _inside(domain, values[name]):
                raise ParameterError(
                    f"{name}: {values[name]:g} is outside its range {_interval_text(domain)} "
                    f"declared by {self.name}"
                )

    def _repr_latex_(self) -> str:
        r"""``\dot{z} = f_0(z) + u f_1(z)`` in SymPy's own LaTeX (Jupyter).

        The state vector's derivative equals the drift plus each control
        times its input field (:meth:`control_affine`); a field that is not
        control-affine is shown whole, ``\dot{z} = f(z, u)``.
        """
        try:
            split = self.control_affine()
        except NotControlAffineError:
            terms = [sp.latex(self.field)]
        else:
            terms = [] if split.drift.is_zero_matrix else [sp.latex(split.drift)]
            terms += [f"{sp.latex(u)} {sp.latex(g)}" for u, g in zip(self.controls, split.inputs)]
        rhs = " + ".join(terms) or sp.latex(split.drift)
        return rf"$$\frac{{d}}{{d t}} {sp.latex(sp.Matrix(self.states))} = {rhs}$$"
