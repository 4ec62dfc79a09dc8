"""Euler--Maruyama ensembles of a control system with additive noise on some states.

Section 4.3 of the paper replaces the orientation equation of eq. (2)
(``eq:motion``) by the stochastic differential equation ``eq:sde``,
``d theta = f_theta dt + sqrt(D) dW``.  :func:`euler_maruyama` integrates any
:class:`~kalman.systems.system.ControlSystem` with independent Wiener noise of
intensity ``D_i`` added to the named states, for many paths at once:

* the time grid splits every segment between control discontinuities into
  equal steps no longer than ``max_step``;
* the normal variates are drawn with ``numpy.random.default_rng(seed)`` in
  blocks of steps, in the order ``(step, noisy state, path)``, so a run is
  reproducible and does not depend on the block size;
* the update ``z + h f(t, z, u) + sqrt(D h) xi`` is generated as source code
  from the symbolic field and run either by NumPy (always available) or, when
  the optional ``numba`` is installed (extra ``fast``), by a compiled loop over
  paths.  Both evaluate the same expression text in the same order, and
  ``cos``/``sin`` come from one shared polynomial kernel (:func:`cos_sin`), so
  the two backends give bit-identical results for the same seed.

:func:`spread` is ``sigma_e`` of ``eq:sigma_e`` with a confidence interval and
:func:`spread_ratio` the ratio of two spreads; the last section sets up the
experiment of ``fig:amplification`` (the square-wave flow of ``eq:noisy_flow``).
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from itertools import pairwise
from typing import Literal

import numpy as np
import sympy as sp
from scipy.stats import norm
from sympy.printing.pycode import PythonCodePrinter

from kalman.errors import ModelError, ParameterError
from kalman.numerics.simulate import Control, PiecewiseConstant, as_control
from kalman.systems.system import ControlSystem, numeric_parameter

__all__ = [
    "AmplificationRow",
    "AmplificationTable",
    "Ensemble",
    "NoiseSetting",
    "Spread",
    "SpreadRatio",
    "StepHalving",
    "amplification_table",
    "cos_sin",
    "euler_maruyama",
    "numba_available",
    "spread",
    "spread_ratio",
    "square_wave",
    "step_halving",
]

#: normal variates drawn per block (the block holds whole steps)
BLOCK_VARIATES = 1 << 16

#: relative slack when counting steps, so a segment of exactly ``k max_step`` gets ``k`` steps
STEP_SLACK = 1e-12

Backend = Literal["auto", "numba", "numpy"]


# ---------------------------------------------------------------------------
# cos and sin shared by both backends
# ---------------------------------------------------------------------------

# Cody--Waite reduction by pi/2 in four parts (the first three have 33 significant
# bits, so k * part is exact for |k| < 2**20) and the minimax polynomials of
# fdlibm's __kernel_sin / __kernel_cos on [-pi/4, pi/4].
_CONSTANTS = {
    "TWO_OVER_PI": 6.36619772367581382433e-01,
    "PIO2_1": 1.57079632673412561417e00,
    "PIO2_2": 6.07710050630396597660e-11,
    "PIO2_3": 2.02226624871116645580e-21,
    "PIO2_3T": 8.47842766036889956997e-32,
    "S1": -1.66666666666666324348e-01,
    "S2": 8.33333333332248946124e-03,
    "S3": -1.98412698298579493134e-04,
    "S4": 2.75573137070700676789e-06,
    "S5": -2.50507602534068634195e-08,
    "S6": 1.58969099521155010221e-10,
    "C1": 4.16666666666666019037e-02,
    "C2": -1.38888888888741095749e-03,
    "C3": 2.48015872894767294178e-05,
    "C4": -2.75573143513906633035e-07,
    "C5": 2.08757232129817482790e-09,
    "C6": -1.13596475577881948265e-11,
}

#: arguments beyond this size lose the exactness of the reduction (``|k| < 2**19``)
COS_SIN_RANGE = 2.0**19 * math.pi / 2

_COS_SIN_SOURCE = """
def _cos_sin(x):
    k = floor(x * TWO_OVER_PI + 0.5)
    r = (((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3) - k * PIO2_3T
    z = r * r
    s = r + (r * z) * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    c = 1.0 - (0.5 * z - (z * z) * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    q = k - 4.0 * floor(k * 0.25)
    odd = (q == 1.0) | (q == 3.0)
    sine = select(q >= 2.0, -1.0, 1.0) * select(odd, c, s)
    cosine = select((q == 1.0) | (q == 2.0), -1.0, 1.0) * select(odd, s, c)
    return cosine, sine
"""


def _build_cos_sin(select: Callable) -> Callable:
    namespace: dict[str, object] = {"floor": np.floor, "select": select, **_CONSTANTS}
    exec(_COS_SIN_SOURCE, namespace)  # noqa: S102 - fixed source text above
    return namespace["_cos_sin"]


_cos_sin_numpy = _build_cos_sin(np.where)


def cos_sin(x: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(cos x, sin x)`` from the polynomial kernel used by every Euler--Maruyama backend.

    Within about 1.5 units in the last place of the exact values for
    ``|x| <= 1e4`` (tested against mpmath); the reduction by ``pi/2`` is exact
    for ``|x| < COS_SIN_RANGE``.  It is written once as source text and
    evaluated by NumPy here and by numba in the compiled kernel, with the same
    operations in the same order, so both give identical bits.
    """
    return _cos_sin_numpy(np.asarray(x, dtype=float))


def numba_available() -> bool:
    """Whether the optional accelerator ``numba`` (extra ``fast``) can be imported."""
    return importlib.util.find_spec("numba") is not None


# ---------------------------------------------------------------------------
# the update step as source code
# ---------------------------------------------------------------------------

#: functions allowed in a field besides cos and sin: name -> (scalar, NumPy)
_FUNCTIONS: dict[str, tuple[Callable, Callable]] = {
    "exp": (math.exp, np.exp),
    "log": (math.log, np.log),
    "sqrt": (math.sqrt, np.sqrt),
    "tan": (math.tan, np.tan),
    "tanh": (math.tanh, np.tanh),
    "sinh": (math.sinh, np.sinh),
    "cosh": (math.cosh, np.cosh),
    "atan": (math.atan, np.arctan),
    "atan2": (math.atan2, np.arctan2),
}
_ALLOWED = {sp.exp, sp.log, sp.tan, sp.tanh, sp.sinh, sp.cosh, sp.atan, sp.atan2, sp.Abs}


class _KernelPrinter(PythonCodePrinter):
    """Python source with bare function names and small integer powers as products."""

    def __init__(self) -> None:
        super().__init__({"fully_qualified_modules": False})

    def _print_Pow(self, expr: sp.Pow, rational: bool = False) -> str:
        base, exponent = expr.as_base_exp()
        if exponent.is_Integer and 1 <= abs(int(exponent)) <= 8:
            factor = self.parenthesize(base, 100)  # always parenthesised: a*b*... left to right
            product = "*".join([factor] * abs(int(exponent)))
            return f"({product})" if exponent > 0 else f"(1.0/({product}))"
        return super()._print_Pow(expr, rational)


@dataclass(frozen=True)
class _Program:
    """The drift as straight-line code in the names ``t, z<i>, u<i>, p<i>``."""

    lines: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[float, ...]


def _trig_free(expr: sp.Basic) -> bool:
    return not expr.has(sp.sin, sp.cos)


def _program(system: ControlSystem, values: tuple[float, ...]) -> _Program:
    """Straight-line code of ``f``; integer-valued parameters are substituted exactly."""
    names: dict[sp.Symbol, sp.Symbol] = {system.time: sp.Symbol("t")}
    names.update({s: sp.Symbol(f"z{i}") for i, s in enumerate(system.states)})
    names.update({c: sp.Symbol(f"u{i}") for i, c in enumerate(system.controls)})
    kept = []
    for p, v in zip(system.parameters, values):
        if float(v).is_integer():
            names[p] = sp.Integer(int(v))
        else:
            names[p] = sp.Symbol(f"p{len(kept)}")
            kept.append(float(v))
    exprs = [sp.sympify(e).xreplace(names) for e in system.field]
    unknown = {
        type(f).__name__
        for e in exprs
        for f in e.atoms(sp.Function)
        if type(f) not in _ALLOWED and not isinstance(f, (sp.sin, sp.cos))
    }
    if unknown:
        raise ModelError(f"system: the field uses functions {sorted(unknown)} with no kernel")
    printer = _KernelPrinter()
    lines: list[str] = []
    count = 0
    while not all(_trig_free(e) for e in exprs):
        innermost = {
            f.args[0] for e in exprs for f in e.atoms(sp.sin, sp.cos) if _trig_free(f.args[0])
        }
        replace = {}
        for argument in sorted(innermost, key=sp.default_sort_key):
            c, s = sp.Symbol(f"c{count}"), sp.Symbol(f"s{count}")
            lines.append(f"w{count} = {printer.doprint(argument)}")
            lines.append(f"c{count}, s{count} = _cos_sin(w{count})")
            replace[sp.cos(argument)] = c
            replace[sp.sin(argument)] = s
            count += 1
        exprs = [e.xreplace(replace) for e in exprs]
    shared, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("e"), order="canonical")
    lines += [f"{name} = {printer.doprint(value)}" for name, value in shared]
    return _Program(tuple(lines), tuple(printer.doprint(e) for e in reduced), tuple(kept))


def _kernel_source(
    program: _Program, n: int, n_controls: int, noisy: tuple[int, ...], vectorised: bool
) -> str:
    """``kernel(Z, xi, steps, times, controls, amp, params)``: advance ``Z`` over a block."""
    step_pad, path_pad = " " * 8, " " * (8 if vectorised else 12)
    head = [
        "def kernel(Z, xi, times, steps, controls, amp, params):",
        "    for k in range(xi.shape[0]):",
        f"{step_pad}t = times[k]",
        f"{step_pad}h = steps[k]",
    ]
    head += [f"{step_pad}u{i} = controls[k, {i}]" for i in range(n_controls)]
    head += [f"{step_pad}a{j} = amp[k, {j}]" for j in range(len(noisy))]
    head += [f"{step_pad}p{i} = params[{i}]" for i in range(len(program.parameters))]
    at = "" if vectorised else ", j"
    noise = {i: f" + a{j} * xi[k, {j}{at}]" for j, i in enumerate(noisy)}
    body = [] if vectorised else [f"{step_pad}for j in range(Z.shape[1]):"]
    body += [f"{path_pad}z{i} = Z[{i}{at}]" for i in range(n)]
    body += [f"{path_pad}{line}" for line in program.lines]
    body += [f"{path_pad}f{i} = {out}" for i, out in enumerate(program.outputs)]
    body += [f"{path_pad}n{i} = z{i} + h * f{i}{noise.get(i, '')}" for i in range(n)]
    body += [f"{path_pad}Z[{i}{at}] = n{i}" for i in range(n)]
    return "\n".join(head + body) + "\n"


def _namespace(scalar: bool) -> dict[str, object]:
    names = {name: pair[0 if scalar else 1] for name, pair in _FUNCTIONS.items()}
    names.update(pi=math.pi, e=math.e)
    return names


def _numpy_kernel(source: str) -> Callable:
    namespace = {**_namespace(False), "_cos_sin": _cos_sin_numpy}
    exec(source, namespace)  # noqa: S102 - generated from the symbolic field
    return namespace["kernel"]


@cache
def _numba_cos_sin() -> Callable:
    import numba

    select = numba.njit(inline="always")(lambda cond, a, b: a if cond else b)
    return numba.njit(inline="always", error_model="numpy")(_build_cos_sin(select))


@cache
def _numba_kernel(source: str) -> Callable:
    import numba

    namespace = {**_namespace(True), "_cos_sin": _numba_cos_sin()}
    exec(source, namespace)  # noqa: S102 - generated from the symbolic field
    return numba.njit(error_model="numpy", fastmath=False)(namespace["kernel"])


# ---------------------------------------------------------------------------
# time grid and inputs
# ---------------------------------------------------------------------------


def _controls(system: ControlSystem, control: object) -> tuple[Control, ...]:
    items = tuple(control) if isinstance(control, (list, tuple)) else (control,)
    if len(items) != len(system.controls):
        raise ModelError(
            f"control: {system.name} has {len(system.controls)} control(s), got {len(items)}"
        )
    return tuple(as_control(c) for c in items)


@dataclass(frozen=True)
class _Grid:
    """Step boundaries, step lengths and the control on each step."""

    times: np.ndarray  # (N + 1,)
    controls: np.ndarray  # (N, m)

    @property
    def steps(self) -> np.ndarray:
        return np.diff(self.times)


def _grid(
    controls: tuple[Control, ...], t0: float, tf: float, max_step: float, split: int
) -> _Grid:
    """Equal steps on each segment between control discontinuities, each cut in ``split``."""
    inside = sorted({d for c in controls for d in c.discontinuities() if t0 < d < tf})
    ends = (t0, *inside, tf)
    times, where = [], []
    for a, b in pairwise(ends):
        count = max(1, math.ceil((b - a) / max_step * (1 - STEP_SLACK))) * split
        local = a + (b - a) * np.arange(count) / count
        times.append(local)
        where.append(np.maximum(local, np.nextafter(a, b)))  # the control from inside
    points = np.concatenate(where)
    values = np.zeros((points.size, len(controls)))
    for i, c in enumerate(controls):
        values[:, i] = np.asarray(c(points), dtype=float)
    return _Grid(np.append(np.concatenate(times), tf), values)


def _positive_int(name: str, value: object, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ParameterError(f"{name}: must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _diffusions(noisy: tuple[str, ...], diffusion: object) -> tuple[float, ...]:
    if isinstance(diffusion, Mapping):
        extra = sorted(set(diffusion) - set(noisy))
        if extra or set(noisy) - set(diffusion):
            raise ParameterError(f"diffusion: needs exactly the keys {list(noisy)}, got {extra}")
        values = tuple(numeric_parameter(f"diffusion[{n}]", diffusion[n]) for n in noisy)
    else:
        values = (numeric_parameter("diffusion", diffusion),) * len(noisy)
    if any(v < 0 for v in values):
        raise ParameterError(f"diffusion: must be >= 0, got {values}")
    return values


# ---------------------------------------------------------------------------
# ensembles
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Ensemble:
    """Endpoints (and optionally sampled paths) of an Euler--Maruyama ensemble.

    Attributes
    ----------
    states : tuple of str
        State names, the column order of ``endpoints`` and ``paths``.
    endpoints : numpy.ndarray
        ``(n_paths, n)``, the states at ``t_final``.
    times : numpy.ndarray
        ``(k,)``, times at which ``paths`` are stored (empty if none).
    paths : numpy.ndarray
        ``(k, n_paths, n)``, the states at ``times``.
    t_final : float
    n_steps : int
        Number of Euler--Maruyama steps.
    noisy : tuple of str
        States that receive noise.
    diffusion : tuple of float
        ``D`` of each noisy state.
    seed : int
    backend : str
        ``"numba"`` or ``"numpy"`` (same results either way).
    """

    states: tuple[str, ...]
    endpoints: np.ndarray
    times: np.ndarray
    paths: np.ndarray
    t_final: float
    n_steps: int
    noisy: tuple[str, ...]
    diffusion: tuple[float, ...]
    seed: int
    backend: str

    def _index(self, name: str) -> int:
        if name not in self.states:
            raise ModelError(f"name: unknown state {name!r} (states are {', '.join(self.states)})")
        return self.states.index(name)

    def component(self, name: str) -> np.ndarray:
        """The endpoints of the state called ``name``, shape ``(n_paths,)``."""
        return self.endpoints[:, self._index(name)]

    def positions(self, names: Sequence[str] = ("x", "y")) -> np.ndarray:
        """Endpoints of the named states, shape ``(n_paths, len(names))``."""
        return self.endpoints[:, [self._index(n) for n in names]]

    def path_component(self, name: str) -> np.ndarray:
        """Stored samples of one state, shape ``(len(times), n_paths)``."""
        return self.paths[:, :, self._index(name)]


def _resolve_backend(backend: str) -> str:
    if backend not in ("auto", "numba", "numpy"):
        raise ParameterError(f"backend: must be 'auto', 'numba' or 'numpy', got {backend!r}")
    if backend == "numba" and not numba_available():
        raise ParameterError("backend: 'numba' requested but numba is not installed (extra fast)")
    if backend == "auto":
        return "numba" if numba_available() else "numpy"
    return backend


@dataclass(frozen=True)
class _Setup:
    system: ControlSystem
    controls: tuple[Control, ...]
    z0: np.ndarray
    t0: float
    tf: float
    noisy_index: tuple[int, ...]
    diffusion: tuple[float, ...]
    program: _Program


def _setup(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    noisy: str | Sequence[str],
    diffusion: object,
) -> _Setup:
    if not isinstance(system, ControlSystem):
        raise ModelError(f"system: must be a ControlSystem, got {type(system).__name__}")
    controls = _controls(system, control)
    start = np.array([numeric_parameter("z0", v) for v in np.ravel(z0)], dtype=float)
    if start.size != system.dimension:
        raise ModelError(f"z0: needs {system.dimension} values, got {start.size}")
    if isinstance(t_span, (str, bytes)) or not isinstance(t_span, Sequence) or len(t_span) != 2:
        raise ParameterError(f"t_span: must be a pair (t0, tf), got {t_span!r}")
    t0, tf = (numeric_parameter("t_span", v) for v in t_span)
    if not t0 < tf:
        raise ParameterError(f"t_span: must be increasing (t0 < tf), got ({t0}, {tf})")
    names = (noisy,) if isinstance(noisy, str) else tuple(noisy)
    if not names or len(set(names)) != len(names):
        raise ModelError(f"noisy: must name distinct states, got {names!r}")
    index = system.state_indices(names)
    values = system.parameter_values(parameters)
    return _Setup(
        system,
        controls,
        start,
        t0,
        tf,
        index,
        _diffusions(names, diffusion),
        _program(system, values),
    )


def _run(
    setup: _Setup,
    grid: _Grid,
    *,
    n_paths: int,
    seed: int,
    draws_per_step: int,
    store_every: int,
    backend: str,
    block_steps: int | None,
) -> Ensemble:
    """The Euler--Maruyama loop over blocks; each step sums ``draws_per_step`` normal draws."""
    system, n, m = setup.system, setup.system.dimension, len(setup.noisy_index)
    source = _kernel_source(
        setup.program, n, len(setup.controls), setup.noisy_index, vectorised=backend == "numpy"
    )
    kernel = _numba_kernel(source) if backend == "numba" else _numpy_kernel(source)
    steps, n_steps = grid.steps, grid.steps.size
    amp = np.sqrt(np.outer(steps / draws_per_step, np.asarray(setup.diffusion)))
    amp = amp.reshape(n_steps, m)
    params = np.array(setup.program.parameters, dtype=float)
    per_step = max(1, m * n_paths * draws_per_step)
    block = block_steps if block_steps is not None else max(1, BLOCK_VARIATES // per_step)
    stops = set(range(block, n_steps, block)) | {n_steps}
    if store_every:
        stops |= set(range(store_every, n_steps, store_every))
    rng = np.random.default_rng(seed)
    Z = np.ascontiguousarray(np.repeat(setup.z0[:, None], n_paths, axis=1))
    stored_t, stored = ([grid.times[0]], [Z.T.copy()]) if store_every else ([], [])
    start = 0
    for stop in sorted(stops):
        count = stop - start
        draws = rng.standard_normal((count, draws_per_step, m, n_paths))
        xi = draws[:, 0] if draws_per_step == 1 else draws.sum(axis=1)
        kernel(
            Z,
            np.ascontiguousarray(xi),
            np.ascontiguousarray(grid.times[start:stop]),
            np.ascontiguousarray(steps[start:stop]),
            np.ascontiguousarray(grid.controls[start:stop]),
            np.ascontiguousarray(amp[start:stop]),
            params,
        )
        if store_every and (stop % store_every == 0 or stop == n_steps):
            stored_t.append(grid.times[stop])
            stored.append(Z.T.copy())
        start = stop
    paths = np.array(stored, dtype=float).reshape(len(stored), n_paths, n)
    return Ensemble(
        states=tuple(s.name for s in system.states),
        endpoints=Z.T.copy(),
        times=np.array(stored_t, dtype=float),
        paths=paths,
        t_final=setup.tf,
        n_steps=n_steps,
        noisy=tuple(system.states[i].name for i in setup.noisy_index),
        diffusion=setup.diffusion,
        seed=seed,
        backend=backend,
    )


def _sampling(n_paths: object, seed: object, max_step: object) -> tuple[int, int, float]:
    """Validated ``n_paths >= 1``, ``seed >= 0`` and ``max_step > 0``."""
    max_step = numeric_parameter("max_step", max_step)
    if max_step <= 0:
        raise ParameterError(f"max_step: must be positive, got {max_step!r}")
    return _positive_int("n_paths", n_paths), _positive_int("seed", seed, 0), max_step


def euler_maruyama(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    noisy: str | Sequence[str],
    diffusion: float | Mapping[str, float],
    n_paths: int,
    seed: int,
    max_step: float,
    store_every: int = 0,
    backend: Backend = "auto",
    block_steps: int | None = None,
) -> Ensemble:
    """Euler--Maruyama paths of ``dz = f(t, z, u(t)) dt + sum_i sqrt(D_i) e_i dW_i``.

    For the swimmer this is eq. ``eq:sde`` (noise on ``theta`` only, with
    ``f`` from eq. (2), ``eq:motion``).  The noise is additive, so the Ito and
    Stratonovich readings coincide and Euler--Maruyama converges to both.

    Parameters
    ----------
    system : ControlSystem
        The drift ``f``.
    control : control, number, callable, or sequence of them
        One control per input, coerced with :func:`kalman.numerics.simulate.as_control`.
    z0 : sequence of float
        Initial state (the same for every path).
    t_span : (float, float)
        ``(t0, tf)``.
    parameters : Mapping[str, float]
        Parameter values by name.
    noisy : str or sequence of str
        Names of the states that receive independent noise.
    diffusion : float or Mapping[str, float]
        ``D >= 0``, one value for all noisy states or one per name.
    n_paths : int
        Number of independent paths.
    seed : int
        Seed of ``numpy.random.default_rng``.
    max_step : float
        Largest step; each segment between control discontinuities is split
        into the fewest equal steps not longer than this.
    store_every : int
        Keep the states every ``store_every`` steps (and at both ends) in
        ``paths``; ``0`` keeps the endpoints only.
    backend : {"auto", "numba", "numpy"}
        ``"auto"`` uses numba when it is installed; results are identical.
    block_steps : int, optional
        Steps per block of random draws (default: about ``BLOCK_VARIATES``
        variates); results do not depend on it.

    Returns
    -------
    Ensemble
    """
    setup = _setup(system, control, z0, t_span, parameters, noisy, diffusion)
    n_paths, seed, max_step = _sampling(n_paths, seed, max_step)
    store_every = _positive_int("store_every", store_every, 0)
    if block_steps is not None:
        block_steps = _positive_int("block_steps", block_steps)
    grid = _grid(setup.controls, setup.t0, setup.tf, max_step, 1)
    return _run(
        setup,
        grid,
        n_paths=n_paths,
        seed=seed,
        draws_per_step=1,
        store_every=store_every,
        backend=_resolve_backend(backend),
        block_steps=block_steps,
    )


@dataclass(frozen=True)
class StepHalving:
    """Two ensembles on one Brownian path per realisation, with steps ``h`` and ``h/2``.

    ``coarse`` sums the two half-step increments that ``fine`` uses, so the
    difference of any statistic between them is the time-step effect alone
    (plus a Monte Carlo error far smaller than that of the statistic itself).
    """

    coarse: Ensemble
    fine: Ensemble


def step_halving(
    system: ControlSystem,
    control: object,
    z0: Sequence[float],
    t_span: tuple[float, float],
    parameters: Mapping[str, float],
    *,
    noisy: str | Sequence[str],
    diffusion: float | Mapping[str, float],
    n_paths: int,
    seed: int,
    max_step: float,
    backend: Backend = "auto",
) -> StepHalving:
    """Euler--Maruyama with steps ``h`` (at most ``max_step``) and ``h/2`` on shared noise.

    Arguments as for :func:`euler_maruyama`.  The random stream differs from
    that of :func:`euler_maruyama` with the same seed (two draws per coarse step).
    """
    setup = _setup(system, control, z0, t_span, parameters, noisy, diffusion)
    n_paths, seed, max_step = _sampling(n_paths, seed, max_step)
    backend = _resolve_backend(backend)
    options = dict(n_paths=n_paths, seed=seed, store_every=0, backend=backend, block_steps=None)
    coarse = _grid(setup.controls, setup.t0, setup.tf, max_step, 1)
    fine = _grid(setup.controls, setup.t0, setup.tf, max_step, 2)
    return StepHalving(
        coarse=_run(setup, coarse, draws_per_step=2, **options),
        fine=_run(setup, fine, draws_per_step=1, **options),
    )


# ---------------------------------------------------------------------------
# sigma_e and its confidence interval (eq:sigma_e)
# ---------------------------------------------------------------------------

SPREAD_METHOD = (
    "sigma_e^2 = sum of the sample variances (ddof 1); normal interval for log sigma_e "
    "at the requested level, by the delta method with the sample variance of the squared "
    "deviations (distribution free, asymptotic in n)"
)


@dataclass(frozen=True)
class Spread:
    """``sigma_e = sqrt(sum_j Var z_j)`` of ``eq:sigma_e`` with a confidence interval.

    Attributes
    ----------
    sigma, low, high : float
        The estimate and the interval (``low <= sigma <= high``).
    variance : float
        ``sigma**2``.
    variance_se : float
        Asymptotic standard error of ``variance``.
    n : int
        Number of realisations.
    confidence : float
        Level of the interval.
    method : str
    """

    sigma: float
    low: float
    high: float
    variance: float
    variance_se: float
    n: int
    confidence: float
    method: str = SPREAD_METHOD


def _squared_deviations(positions: object) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.ndim == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[0] < 2:
        raise ParameterError(f"positions: must have shape (n >= 2, k), got {np.shape(positions)}")
    if not np.all(np.isfinite(p)):
        raise ParameterError("positions: must be finite")
    n = p.shape[0]
    return ((p - p.mean(axis=0)) ** 2).sum(axis=1) * (n / (n - 1))


def _quantile(confidence: float) -> float:
    level = numeric_parameter("confidence", confidence)
    if not 0 < level < 1:
        raise ParameterError(f"confidence: must lie in (0, 1), got {level!r}")
    return float(norm.ppf(0.5 + level / 2))


def spread(positions: object, confidence: float = 0.95) -> Spread:
    """``sigma_e`` of ``eq:sigma_e`` for endpoints ``positions`` (shape ``(n, k)``).

    ``sigma_e^2 = sum_j Var z_j`` uses the unbiased sample variances.  The
    interval is ``exp(log sigma_e +- z s / (2 sigma_e^2))`` with ``s`` the
    standard error of the mean of the squared deviations ``q_i = |z_i - zbar|^2``
    (delta method, valid for any distribution with finite fourth moments).
    """
    q = _squared_deviations(positions)
    z = _quantile(confidence)
    variance = float(q.mean())
    se = float(q.std(ddof=1) / math.sqrt(q.size))
    sigma = math.sqrt(variance)
    if variance == 0:
        return Spread(0.0, 0.0, 0.0, 0.0, 0.0, q.size, confidence)
    half = z * se / (2 * variance)
    return Spread(
        sigma, sigma * math.exp(-half), sigma * math.exp(half), variance, se, q.size, confidence
    )


@dataclass(frozen=True)
class SpreadRatio:
    """``sigma_e(a) / sigma_e(b)`` with a confidence interval.

    ``paired`` tells whether realisation ``i`` of both ensembles shares its
    noise (common random numbers); the interval accounts for the correlation.
    """

    value: float
    low: float
    high: float
    confidence: float
    paired: bool


def spread_ratio(
    numerator: object, denominator: object, confidence: float = 0.95, *, paired: bool = True
) -> SpreadRatio:
    """Ratio of the spreads of two sets of endpoints, with a delta-method interval.

    ``log(sigma_a / sigma_b) = (log S_a - log S_b) / 2`` with ``S`` the mean of
    ``q``; its variance is estimated by the sample variance of
    ``(q_a,i / S_a - q_b,i / S_b) / 2`` over ``n`` when ``paired`` (the pairs
    must be independent of one another, each pair may share noise), or by the
    sum of the two separate variances otherwise.
    """
    qa, qb = _squared_deviations(numerator), _squared_deviations(denominator)
    z = _quantile(confidence)
    sa, sb = float(qa.mean()), float(qb.mean())
    if sa == 0 or sb == 0:
        raise ParameterError("numerator, denominator: spreads must be positive for a ratio")
    if paired:
        if qa.size != qb.size:
            raise ParameterError(f"paired: needs equal sizes, got {qa.size} and {qb.size}")
        var = float(np.var(qa / sa - qb / sb, ddof=1)) / (4 * qa.size)
    else:
        var = (
            float(np.var(qa / sa, ddof=1)) / qa.size + float(np.var(qb / sb, ddof=1)) / qb.size
        ) / 4
    value = math.sqrt(sa / sb)
    half = z * math.sqrt(var)
    return SpreadRatio(value, value * math.exp(-half), value * math.exp(half), confidence, paired)


# ---------------------------------------------------------------------------
# the experiment of Section 4.3 (fig:amplification)
# ---------------------------------------------------------------------------


def square_wave(
    t_end: float, half_period: float = math.pi, amplitude: float = 1.0
) -> PiecewiseConstant:
    """The flow of ``eq:noisy_flow``: ``+amplitude`` then ``-amplitude``, each for ``half_period``.

    Breaks at ``0, half_period, 2 half_period, ...`` up to the first one at or after ``t_end``.
    """
    t_end, half = numeric_parameter("t_end", t_end), numeric_parameter("half_period", half_period)
    if t_end <= 0 or half <= 0:
        raise ParameterError(f"t_end, half_period: must be positive, got {t_end}, {half}")
    pieces = max(1, math.ceil(t_end / half * (1 - STEP_SLACK)))
    a = numeric_parameter("amplitude", amplitude)
    return PiecewiseConstant(
        tuple(k * half for k in range(pieces + 1)),
        tuple(a if k % 2 == 0 else -a for k in range(pieces)),
    )


@dataclass(frozen=True)
class NoiseSetting:
    """The set-up of ``fig:amplification``: sphere, flow, start, horizon, step.

    Attributes
    ----------
    system : ControlSystem
    parameters : Mapping[str, float]
    z0 : tuple of float
    t_end : float
    flow : PiecewiseConstant
        ``eq:noisy_flow`` on ``[0, t_end]``.
    still : PiecewiseConstant
        Zero on the same breaks (no flow), so both share one time grid.
    max_step : float
    """

    system: ControlSystem
    parameters: Mapping[str, float]
    z0: tuple[float, ...]
    t_end: float
    flow: PiecewiseConstant
    still: PiecewiseConstant
    max_step: float

    def ensemble(
        self, with_flow: bool, diffusion: float, n_paths: int, seed: int, **options: object
    ) -> Ensemble:
        """:func:`euler_maruyama` of this setting with noise on ``theta``."""
        return euler_maruyama(
            self.system,
            self.flow if with_flow else self.still,
            self.z0,
            (0.0, self.t_end),
            self.parameters,
            noisy="theta",
            diffusion=diffusion,
            n_paths=n_paths,
            seed=seed,
            max_step=self.max_step,
            **options,
        )

    def halving(self, with_flow: bool, diffusion: float, n_paths: int, seed: int) -> StepHalving:
        """:func:`step_halving` of this setting."""
        return step_halving(
            self.system,
            self.flow if with_flow else self.still,
            self.z0,
            (0.0, self.t_end),
            self.parameters,
            noisy="theta",
            diffusion=diffusion,
            n_paths=n_paths,
            seed=seed,
            max_step=self.max_step,
        )


@dataclass(frozen=True)
class AmplificationRow:
    """Spreads with and without flow at one ``D`` on shared noise, and the step effect.

    Attributes
    ----------
    diffusion : float
    with_flow, without_flow : Spread
        ``sigma_e`` of ``eq:sigma_e`` from the same seed (common random numbers).
    ratio : SpreadRatio
        ``with_flow / without_flow``, paired interval.
    step_effect : float
        ``max |sigma_e(h) - sigma_e(h/2)| / sigma_e(h/2)`` over both cases
        (:func:`step_halving`, seed ``seed + HALVING_SEED_OFFSET``).
    ratio_step_effect : float
        The same for the ratio.
    seed : int
    """

    diffusion: float
    with_flow: Spread
    without_flow: Spread
    ratio: SpreadRatio
    step_effect: float
    ratio_step_effect: float
    seed: int


#: offset of the seeds of the step-halving ensembles
HALVING_SEED_OFFSET = 10**6


@dataclass(frozen=True)
class AmplificationTable:
    """:class:`AmplificationRow` for several ``D`` (``fig:amplification`` e)."""

    rows: tuple[AmplificationRow, ...]
    n_paths: int
    max_step: float
    confidence: float

    @property
    def diffusion(self) -> np.ndarray:
        """The ``D`` values."""
        return np.array([r.diffusion for r in self.rows])


def _row(
    setting: NoiseSetting, d: float, seed: int, n_paths: int, confidence: float
) -> AmplificationRow:
    flow = setting.ensemble(True, d, n_paths, seed).positions()
    still = setting.ensemble(False, d, n_paths, seed).positions()
    pairs = [setting.halving(w, d, n_paths, seed + HALVING_SEED_OFFSET) for w in (True, False)]
    coarse = [spread(p.coarse.positions()) for p in pairs]
    fine = [spread(p.fine.positions()) for p in pairs]
    effect = max(abs(c.sigma - f.sigma) / f.sigma for c, f in zip(coarse, fine))
    ratio_coarse = coarse[0].sigma / coarse[1].sigma
    ratio_fine = fine[0].sigma / fine[1].sigma
    return AmplificationRow(
        d,
        spread(flow, confidence),
        spread(still, confidence),
        spread_ratio(flow, still, confidence),
        effect,
        abs(ratio_coarse - ratio_fine) / ratio_fine,
        seed,
    )


def amplification_table(
    diffusions: Sequence[float],
    seeds: Sequence[int] | None = None,
    *,
    setting: NoiseSetting,
    n_paths: int = 1000,
    base_seed: int = 0,
    confidence: float = 0.95,
    progress: Callable[[int, int], None] | None = None,
) -> AmplificationTable:
    """Monte Carlo ``sigma_e`` with and without the flow of ``eq:noisy_flow`` for each ``D``.

    Parameters
    ----------
    diffusions : sequence of float
        Positive ``D`` values.
    seeds : sequence of int, optional
        One seed per ``D``, used by both cases (default ``base_seed + i``).
    n_paths : int
        Realisations per case and ``D`` (the paper uses 1000).
    setting : NoiseSetting
        The system, controls with and without flow, start and horizon.
    base_seed : int
        The seed of the first ``D`` when ``seeds`` is not given.
    confidence : float
        Level of the intervals.
    progress : callable, optional
        ``progress(done, total)`` after each ``D``.
    """
    values = [numeric_parameter("diffusions", d) for d in diffusions]
    if not values or any(d <= 0 for d in values):
        raise ParameterError(f"diffusions: must be positive numbers, got {values}")
    seeds = [base_seed + i for i in range(len(values))] if seeds is None else list(seeds)
    if len(seeds) != len(values):
        raise ParameterError(f"seeds: needs one seed per D ({len(values)}), got {len(seeds)}")
    n_paths = _positive_int("n_paths", n_paths, 2)
    rows = []
    for i, (d, s) in enumerate(zip(values, seeds)):
        rows.append(_row(setting, d, _positive_int("seeds", s, 0), n_paths, confidence))
        if progress is not None:
            progress(i + 1, len(values))
    return AmplificationTable(tuple(rows), n_paths, setting.max_step, confidence)
