"""Tests of :func:`kalman.codegen.modules.lambdified`, the library's one drop-in for lambdify."""

from __future__ import annotations

import inspect

import mpmath
import numpy as np
import pytest
import sympy as sp

from kalman.analysis.controllability import kalman_matrix
from kalman.analysis.linearise import linearise, u_bar
from kalman.analysis.pontryagin import costate_equations, hamiltonian, singular_control
from kalman.codegen.scalar_functions import lambdified
from kalman.errors import ModelError
from kalman.systems.models import swimmer_in_shear

SYSTEM = swimmer_in_shear()
RNG_SEED = 20211


def _points(count: int, width: int, seed: int = RNG_SEED) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-2.0, 2.0, (count, width))


def _same_bits(a: object, b: object) -> bool:
    """Whether two results (lists, arrays, scalars) have the same structure and float bits."""
    left, right = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return left.shape == right.shape and left.tobytes() == right.tobytes()


def _cases():
    """The expressions the library's modules evaluate, with their argument layout."""
    s = SYSTEM
    ham = hamiltonian(s)
    sing = singular_control(ham)
    lin = linearise(s, u_bar)
    p = tuple(ham.costates)
    return {
        "field": ([s.time, s.states, s.controls, s.parameters], list(s.field), True),
        "costates": (
            [*s.states, *p, *s.controls, *s.parameters],
            list(costate_equations(ham)),
            True,
        ),
        "bracket": ([*s.states, *p, *s.parameters], sing.H100, False),
        "jacobian": ([s.states, u_bar], lin.A.subs(s.parameters[0], sp.Rational(1, 3)), False),
        "kalman": ([s.time, s.states, s.parameters], kalman_matrix(linearise(s, 1)), False),
    }


def _call(f, arguments, row):
    values, k = [], 0
    for a in arguments:
        if isinstance(a, sp.Symbol):
            values.append(row[k])
            k += 1
        else:
            values.append(list(row[k : k + len(a)]))
            k += len(a)
    return f(*values)


def _width(arguments) -> int:
    return sum(1 if isinstance(a, sp.Symbol) else len(a) for a in arguments)


@pytest.mark.parametrize("case", sorted(_cases()))
def test_values_are_those_of_lambdify_bit_for_bit(case):
    """Field, costates, bracket, Jacobian and Kalman matrix equal sympy.lambdify's bits."""
    arguments, expr, cse = _cases()[case]
    ours = lambdified(arguments, expr, cse=cse)
    reference = sp.lambdify(arguments, expr, modules="numpy", cse=cse)
    for row in _points(25, _width(arguments)):
        assert _same_bits(_call(ours, arguments, row), _call(reference, arguments, row))


def test_a_changed_expression_gives_other_values():
    """The bit comparison above can fail: one sign flipped in the field is detected."""
    arguments, expr, _ = _cases()["field"]
    wrong = [expr[0], -expr[1], expr[2]]
    ours = lambdified(arguments, wrong, cse=True)
    reference = sp.lambdify(arguments, expr, modules="numpy", cse=True)
    row = _points(1, _width(arguments))[0]
    assert not _same_bits(_call(ours, arguments, row), _call(reference, arguments, row))


def test_mpmath_backend_matches_lambdify():
    """The mpmath backend (the simulator's high-precision path) equals lambdify's mpf values."""
    arguments, expr, _ = _cases()["field"]
    ours = lambdified(arguments, expr, backend="mpmath", cse=True)
    reference = sp.lambdify(arguments, expr, modules="mpmath", cse=True)
    with mpmath.workdps(30):
        row = [mpmath.mpf(v) for v in _points(1, _width(arguments))[0]]
        got, want = _call(ours, arguments, row), _call(reference, arguments, row)
        assert all(isinstance(v, mpmath.mpf) for v in got)
        assert got == want


def test_source_is_inspectable_and_names_its_arguments():
    """The generated function has readable source whose docstring gives the argument order."""
    arguments, expr, _ = _cases()["field"]
    source = inspect.getsource(lambdified(arguments, expr, cse=True, name="field"))
    assert source.startswith("def field(t, ")
    assert "arguments ``t, (x, y, theta), (u), (E)``" in source
    assert "_cse0 = " in source


def test_equal_inputs_share_one_function_and_other_options_do_not():
    """The cache returns the same function for equal inputs, another one for other options."""
    arguments, expr, _ = _cases()["field"]
    first = lambdified(arguments, expr, cse=True)
    assert lambdified([a for a in arguments], list(expr), cse=True) is first
    assert lambdified(arguments, expr, cse=False) is not first
    assert lambdified(arguments, expr, cse=True, backend="mpmath") is not first
    x, y = sp.symbols("x y")
    mutable = lambdified([x, y], sp.Matrix([[x * y, x]]))
    assert lambdified([x, y], sp.Matrix([[x * y, x]])) is mutable  # by content
    assert lambdified([x, y], sp.Matrix([[x * y, y]])) is not mutable


def test_awkward_symbol_names_are_renamed():
    """Symbols that are not Python identifiers still give a working function."""
    a, b = sp.Symbol(r"\bar{u}"), sp.Symbol("lambda")
    f = lambdified([a, b], a * b + 1)
    assert f(2.0, 3.0) == 7.0


def test_bad_input_raises_model_errors():
    """Unknown backends, non-identifier names and non-symbol arguments are refused."""
    x = sp.Symbol("x")
    with pytest.raises(ModelError, match="backend"):
        lambdified([x], x, backend="torch")
    with pytest.raises(ModelError, match="name"):
        lambdified([x], x, name="not a name")
    with pytest.raises(ModelError, match="arguments"):
        lambdified([[x, 2]], x)
    with pytest.raises(ModelError, match="arguments"):
        lambdified(x, x)


def test_mpmath_cos_and_sin_of_one_argument_are_mpmaths_to_the_last_bit():
    """cos and sin of one argument share one evaluation and keep mpmath's values."""
    t = sp.Symbol("t")
    f = lambdified(
        [t], [sp.cos(t), sp.sin(t), sp.sin(t) ** 2 + sp.cos(2 * t)], backend="mpmath", cse=True
    )
    rng = np.random.default_rng(RNG_SEED)
    for dps in (15, 40, 63):
        with mpmath.workdps(dps):
            for value, power in zip(rng.uniform(-50, 50, 300), rng.integers(-20, 4, 300)):
                x = mpmath.mpf(float(value)) * mpmath.mpf(10) ** int(power)
                expected = [mpmath.cos(x), mpmath.sin(x), mpmath.sin(x) ** 2 + mpmath.cos(2 * x)]
                assert [v._mpf_ for v in f(x)] == [v._mpf_ for v in expected]
    z = mpmath.mpc(1, 2)
    assert f(z)[:2] == [mpmath.cos(z), mpmath.sin(z)]
