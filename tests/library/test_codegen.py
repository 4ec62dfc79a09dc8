"""Tests of :mod:`kalman.codegen.modules`: agreement with sympy, layout, determinism, files, cache."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st

import kalman.codegen.modules as codegen
from kalman.codegen.modules import (
    HEADER,
    clear_cache,
    compare_module,
    generate_module,
    load_module,
    numpy_function,
    numpy_module,
    print_module,
    write_module,
)
from kalman.codegen.printers import share_trigonometric
from kalman.codegen.quantities import (
    NumericQuantity,
    PrintOptions,
    quantities_hash,
    system_arguments,
)
from kalman.errors import KalmanError, ModelError
from kalman.systems.models import swimmer_in_shear

SYSTEM = swimmer_in_shear()
X, Y, THETA = SYSTEM.states
(U,) = SYSTEM.controls
(E,) = SYSTEM.parameters
SYMBOLS = (X, Y, THETA, U, E)
GROUPS = system_arguments(SYSTEM)
SEED = 20210101

# --------------------------------------------------------------------------- demo quantities


def demo_quantities() -> list[NumericQuantity]:
    """The swimmer's f, A, B, B1, B2, Kalman determinant, Hamiltonian and a Poisson bracket."""
    z = sp.Matrix(SYSTEM.states)
    f = SYSTEM.field
    A = f.jacobian(z)
    B = f.diff(U)
    B1 = B.jacobian(z) * f - A * B
    B2 = B1.jacobian(z) * f - A * B1
    det = sp.Matrix.hstack(B, B1, B2).det()
    p = sp.Matrix(sp.symbols("p_x p_y p_theta", real=True))
    H = (p.T * f)[0]
    H0, H1 = H.subs(U, 0), H.diff(U)
    poisson = sum(
        (H1.diff(q) * H0.diff(r) - H1.diff(r) * H0.diff(q) for q, r in zip(z, p, strict=True)),
        sp.S.Zero,
    )
    hamiltonian_groups = system_arguments(SYSTEM, costates=tuple(p))
    return [
        NumericQuantity("f", f, GROUPS, "The field f of eq:motion."),
        NumericQuantity("A", A, GROUPS, "A = df/dz (eq:motion-lin)."),
        NumericQuantity("B", B, GROUPS, "B = df/du (eq:motion-lin)."),
        NumericQuantity("B1", B1, GROUPS, "B1 = dB/dt - A B."),
        NumericQuantity("B2", B2, GROUPS, "B2 = dB1/dt - A B1."),
        NumericQuantity("kalman_det", det, GROUPS, "det(B | B1 | B2)."),
        NumericQuantity("H", H, hamiltonian_groups, "H = p . f (eq:hamiltonian)."),
        NumericQuantity("H1_H0", poisson, hamiltonian_groups, "The Poisson bracket {H1, H0}."),
    ]


# --------------------------------------------------------------------------- comparison helpers


def random_values(symbols, shape, seed=SEED) -> dict:
    """Seeded values: angles in [-pi, pi], ``E`` in [0, 1), others in [-1.5, 1.5]."""
    rng = np.random.default_rng(seed)
    out = {}
    for s in symbols:
        if s == E:
            out[s] = rng.uniform(0.0, 1.0, shape)
        elif "theta" in s.name:
            out[s] = rng.uniform(-np.pi, np.pi, shape)
        else:
            out[s] = rng.uniform(-1.5, 1.5, shape)
    return out


def close(actual, expected) -> bool:
    """Agreement to 1e-9, relative to the largest magnitude of ``expected`` (at least 1)."""
    expected = np.asarray(expected, dtype=complex)
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    return bool(
        np.shape(actual) == expected.shape
        and np.allclose(actual, expected, rtol=1e-9, atol=1e-9 * scale)
    )


def lambdify_reference(expr, symbols, values) -> np.ndarray:
    """``expr`` by :func:`sympy.lambdify` entrywise, stacked to ``shape + batch``."""
    quantity = NumericQuantity("reference", expr, [("arguments", tuple(symbols))])
    batch = np.broadcast_shapes(*(np.shape(values[s]) for s in symbols))
    entries = [
        np.broadcast_to(sp.lambdify(symbols, e, "numpy")(*(values[s] for s in symbols)), batch)
        for e in quantity.entries
    ]
    return np.reshape(np.stack(entries), quantity.shape + batch)


def evalf_reference(expr, symbols, point) -> np.ndarray:
    """``expr`` by :meth:`sympy.Basic.evalf` (30 digits) at one point of scalars."""
    quantity = NumericQuantity("reference", expr, [("arguments", tuple(symbols))])
    subs = {s: sp.Float(float(point[s]), 30) for s in symbols}
    entries = [complex(e.evalf(30, subs=subs)) for e in quantity.entries]
    return np.reshape(np.array(entries, dtype=complex), quantity.shape)


def agrees_with_lambdify(function, expr, symbols, values) -> bool:
    """Whether ``function(*values)`` equals the lambdify reference of ``expr``."""
    return close(function(*(values[s] for s in symbols)), lambdify_reference(expr, symbols, values))


def agrees_with_evalf(function, expr, symbols, values, points: int = 3) -> bool:
    """Whether ``function`` equals ``evalf`` at the first ``points`` points of ``values``."""
    for k in range(points):
        point = {s: np.ravel(values[s])[k] for s in symbols}
        actual = function(*(point[s] for s in symbols))
        if not close(actual, evalf_reference(expr, symbols, point)):
            return False
    return True


# --------------------------------------------------------------------------- strategies

_TRIG_ATOMS = st.builds(
    lambda k, func: func(k * THETA), st.integers(1, 4), st.sampled_from([sp.sin, sp.cos])
)
_LEAVES = st.one_of(
    st.sampled_from([X, Y, THETA, E, sp.Integer(1), sp.Integer(2), sp.Integer(-3), sp.S.Half]),
    _TRIG_ATOMS,
)


def _extend(children):
    pairs = st.tuples(children, children)
    return st.one_of(
        pairs.map(lambda p: p[0] + p[1]),
        pairs.map(lambda p: p[0] - p[1]),
        pairs.map(lambda p: p[0] * p[1]),
        children.map(sp.sin),
        children.map(sp.cos),
        st.tuples(children, st.sampled_from([2, 3])).map(lambda p: p[0] ** p[1]),
        children.map(lambda c: 1 / (2 + c**2)),
    )


EXPRESSIONS = st.recursive(_LEAVES, _extend, max_leaves=6)
SPECIAL_ENTRIES = st.sampled_from([sp.S.Zero, sp.S.Zero, sp.Integer(1), -sp.S.Half, E / 2])
ENTRIES = st.one_of(EXPRESSIONS, SPECIAL_ENTRIES)


@st.composite
def matrices(draw):
    """Matrices of 1-3 rows and columns mixing expressions, zeros and parameter-only entries."""
    rows, cols = draw(st.integers(1, 3)), draw(st.integers(1, 3))
    return sp.ImmutableMatrix(rows, cols, [draw(ENTRIES) for _ in range(rows * cols)])


ARGS = (X, Y, THETA, E)


def shifted(expr):
    """``expr`` with 1 added to its first entry: a slightly wrong expression."""
    if isinstance(expr, sp.MatrixBase):
        wrong = sp.Matrix(expr)
        wrong[0] += 1
        return wrong
    return expr + 1


# --------------------------------------------------------------------------- agreement


@settings(max_examples=30, deadline=None, derandomize=True)
@given(EXPRESSIONS)
def test_scalar_matches_lambdify_and_evalf(expr):
    """A generated scalar agrees with lambdify on arrays and with evalf at points."""
    function = numpy_function(expr, ARGS)
    values = random_values(ARGS, (7,))
    values[E] = float(values[E][0])
    assert agrees_with_lambdify(function, expr, ARGS, values)
    assert agrees_with_evalf(function, expr, ARGS, random_values(ARGS, (3,)))
    assert not agrees_with_lambdify(function, shifted(expr), ARGS, values)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(matrices())
def test_matrix_matches_lambdify_and_evalf(matrix):
    """A generated matrix with zero and constant entries agrees with lambdify and evalf."""
    function = numpy_function(matrix, ARGS)
    values = random_values(ARGS, (5,))
    values[E] = float(values[E][0])
    assert agrees_with_lambdify(function, matrix, ARGS, values)
    assert agrees_with_evalf(function, matrix, ARGS, random_values(ARGS, (3,)))
    assert not agrees_with_evalf(function, shifted(matrix), ARGS, random_values(ARGS, (3,)))


@pytest.mark.parametrize("index", range(8))
def test_demo_quantities_match_evalf(index):
    """Each swimmer quantity (f, A, B, B_k, det, H, bracket) agrees with lambdify and evalf."""
    q = demo_quantities()[index]
    function = numpy_function(q.expr, q.arguments, name=q.name)
    values = random_values(q.symbols, (6,), seed=SEED + index)
    assert agrees_with_lambdify(function, q.expr, q.symbols, values)
    assert agrees_with_evalf(function, q.expr, q.symbols, values)


def test_sign_flip_fails_the_comparison():
    """Flipping the sign of one non-zero entry of A or of the determinant is detected."""
    by_name = {q.name: q for q in demo_quantities()}
    values = random_values(SYMBOLS, (6,))
    for name in ("A", "kalman_det"):
        q = by_name[name]
        function = numpy_function(q.expr, q.arguments, name=name)
        if isinstance(q.expr, sp.MatrixBase):
            wrong = sp.Matrix(q.expr)
            k = next(i for i, e in enumerate(wrong) if e != 0)
            wrong[k] = -wrong[k]
        else:
            wrong = -q.expr
        assert agrees_with_lambdify(function, q.expr, SYMBOLS, values)
        assert not agrees_with_lambdify(function, wrong, SYMBOLS, values)
        assert not agrees_with_evalf(function, wrong, SYMBOLS, values)
        flipped = numpy_function(wrong, q.arguments, name=name)
        assert not agrees_with_lambdify(flipped, q.expr, SYMBOLS, values)


# --------------------------------------------------------------------------- layout


def test_broadcasting_layout():
    """Output shape is value shape + broadcast batch; zeros and constants broadcast."""
    matrix = sp.Matrix([[0, 1, E / 2], [X * sp.cos(THETA), Y, -sp.S.Half]])
    function = numpy_function(matrix, ARGS)
    x = np.linspace(-1.0, 1.0, 2).reshape(2, 1)
    theta = np.linspace(0.0, 1.0, 3)
    out = function(x, 0.5, theta, 0.25)
    assert out.shape == (2, 3, 2, 3)
    assert np.array_equal(out[0, 0], np.zeros((2, 3)))
    assert np.array_equal(out[0, 1], np.ones((2, 3)))
    assert np.array_equal(out[0, 2], np.full((2, 3), 0.125))
    assert np.allclose(out[1, 0], x * np.cos(theta))
    assert not np.allclose(out[1, 0], x * np.sin(theta))
    assert function(1.0, 0.5, 0.0, 0.25).shape == (2, 3)
    scalar = numpy_function(E**2, ARGS)
    assert scalar(np.zeros(4), 0.0, 0.0, 0.5).shape == (4,)
    assert np.array_equal(scalar(np.zeros(4), 0.0, 0.0, 0.5), np.full(4, 0.25))
    zero = numpy_function(sp.S.Zero, ARGS)
    assert np.array_equal(zero(np.ones(3), 0.0, 0.0, 0.0), np.zeros(3))
    vector = numpy_function([X, 0, 2], ARGS)
    assert vector(np.ones(5), 0.0, 0.0, 0.0).shape == (3, 5)


def test_other_functions_match_lambdify():
    """Negation, quotients, exp, Abs, atan2, Max and Piecewise entries agree with lambdify."""
    matrix = sp.Matrix(
        [
            [-X, -X * Y, -sp.sin(X) / (Y + 3), X**2, sp.exp(X)],
            [sp.Abs(X), sp.atan2(X, Y), sp.Max(X, Y), sp.Piecewise((X, X > 0), (Y, True)), 2],
        ]
    )
    function = numpy_function(matrix, (X, Y))
    values = random_values((X, Y), (11,))
    assert agrees_with_lambdify(function, matrix, (X, Y), values)
    assert agrees_with_evalf(function, matrix, (X, Y), values)
    assert not agrees_with_lambdify(function, shifted(matrix), (X, Y), values)
    assert "import functools\n\nimport numpy as np\n" in print_module(
        [NumericQuantity("m", matrix, (X, Y))]
    )


def test_output_is_a_new_array():
    """The result never aliases an argument, even for the identity quantity."""
    identity = numpy_function(X, ARGS)
    x = np.arange(3.0)
    out = identity(x, 0.0, 0.0, 0.0)
    out[0] = 99.0
    assert x[0] == 0.0


def test_complex_and_integer_inputs():
    """Integer arrays are computed in float64, complex arrays in complex128."""
    function = numpy_function(1 / X**2 + sp.I * Y, (X, Y))
    assert function(np.array([2]), 1).dtype == np.complex128
    assert np.allclose(function(np.array([2]), 1), [0.25 + 1j])
    assert not np.allclose(function(np.array([2]), 1), [0.25 - 1j])
    real = numpy_function(1 / X**2, (X,))
    assert real(np.array([2, 4])).dtype == np.float64
    assert np.allclose(real(np.array([2, 4])), [0.25, 0.0625])


def test_generated_source_is_efficient_and_readable():
    """One np.cos/np.sin per angle, no np.array of lists, header, np prefix, docstrings."""
    by_name = {q.name: q for q in demo_quantities()}
    text = print_module([by_name["f"], by_name["A"], by_name["kalman_det"]])
    assert text.startswith(HEADER.format(version=codegen.FORMAT_VERSION))
    assert "do not edit" in text.splitlines()[0]
    assert "import numpy as np\n" in text
    assert "numpy." not in text.replace("numpy.ndarray", "")
    assert "np.array(" not in text
    assert "def A(x, y, theta, u, E):" in text
    assert "Argument order: ``A(x, y, theta, u, E)``." in text
    assert "Shape ``(3, 3, *batch)``" in text
    for name in ("f", "A", "kalman_det"):
        body = print_module([by_name[name]]).split(f"def {name}(")[1]
        assert body.count("np.cos(") <= 1
        assert body.count("np.sin(") <= 1
    det = NumericQuantity("d", sp.cos(2 * THETA) + sp.cos(4 * THETA), [("s", (THETA,))])
    assert print_module([det]).count("np.cos(") == 1
    plain = print_module([det], PrintOptions(share_trig=False, cse=False))
    assert plain.count("np.cos(") == 2
    assert all(line == line.rstrip() for line in text.splitlines())


def test_share_trigonometric_is_an_identity():
    """Rewritten multiple angles equal the originals; an off-by-one multiple does not."""
    values = random_values((THETA, X), (9,))
    groups = [
        [sp.cos(4 * THETA) * sp.sin(3 * THETA) + sp.sin(THETA), X],
        [sp.cos(THETA / 2) + sp.cos(THETA) * sp.cos(3 * THETA / 2)],
    ]
    for exprs in groups:
        rewritten = share_trigonometric(exprs)
        assert rewritten[0] != exprs[0]
        assert len(rewritten[0].atoms(sp.sin, sp.cos)) < len(exprs[0].atoms(sp.sin, sp.cos))
        for before, after in zip(exprs, rewritten, strict=True):
            options = PrintOptions(share_trig=False)
            f_after = numpy_function(after, (THETA, X), options=options)
            assert agrees_with_lambdify(f_after, before, (THETA, X), values)
    wrong = sp.cos(4 * THETA) * sp.sin(2 * THETA) + sp.sin(THETA)
    f_first = numpy_function(share_trigonometric(groups[0])[0], (THETA, X))
    assert not agrees_with_lambdify(f_first, wrong, (THETA, X), values)
    lonely = [sp.cos(2 * THETA) + 1]
    assert share_trigonometric(lonely) == lonely


def test_powers_print_as_products():
    """Small integer powers of a symbol become squares and products, correctly grouped."""
    expr = Y / X**3 + X**4 + X**-2 + (X + Y) ** 5
    q = NumericQuantity("p", expr, [("s", (X, Y))])
    text = print_module([q], PrintOptions(cse=False))
    assert "x**2*x" in text and "(x**2)**2" in text and "(1/x**2)" in text
    values = random_values((X, Y), (8,))
    values[X] = values[X] + 3.0
    function = numpy_function(expr, (X, Y))
    assert agrees_with_lambdify(function, expr, (X, Y), values)
    assert not agrees_with_lambdify(function, Y * X**3 + X**4 + X**-2, (X, Y), values)


# --------------------------------------------------------------------------- determinism


def test_printing_is_deterministic_in_process():
    """Printing twice, or with the quantities shuffled, gives the same text."""
    quantities = demo_quantities()
    first = print_module(quantities)
    assert print_module(quantities) == first
    assert print_module(list(reversed(quantities))) == first
    assert print_module(demo_quantities()) == first
    wrong = [
        NumericQuantity("f", -q.expr, q.arguments, q.doc) if q.name == "f" else q
        for q in quantities
    ]
    assert print_module(wrong) != first


def test_printing_is_deterministic_across_hash_seeds():
    """Subprocesses with other PYTHONHASHSEED values print byte-identical text."""
    script = (
        "import runpy, sys\n"
        "from kalman.codegen.modules import print_module\n"
        f"ns = runpy.run_path({str(Path(__file__))!r})\n"
        "sys.stdout.write(print_module(ns['demo_quantities']()))\n"
    )
    expected = print_module(demo_quantities())
    for seed in ("0", "4242"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        result = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, check=True
        )
        assert result.stdout.decode("utf-8") == expected


def test_content_hash_is_order_free_and_option_sensitive():
    """The hash ignores the order of quantities and changes with options or expressions."""
    quantities = demo_quantities()[:3]
    digest = quantities_hash(quantities)
    assert digest == quantities_hash(list(reversed(quantities)))
    assert digest != quantities_hash(quantities, PrintOptions(share_trig=False))
    flipped = [NumericQuantity(q.name, -q.expr, q.arguments, q.doc) for q in quantities]
    assert digest != quantities_hash(flipped)
    assert f'SOURCE_SHA256 = "{digest}"' in print_module(quantities)


# --------------------------------------------------------------------------- files


def test_write_and_compare_a_demo_module(tmp_path):
    """A demo module written to a temporary directory is up to date until something changes."""
    quantities = demo_quantities()[:3]
    path = generate_module(quantities, tmp_path / "demo.py")
    assert compare_module(quantities, path).up_to_date
    assert compare_module(quantities, path).diff == ""
    module = load_module(path)
    values = random_values(SYMBOLS, (4,))
    q = quantities[1]
    assert agrees_with_lambdify(module.A, q.expr, SYMBOLS, values)
    flipped = [NumericQuantity(q.name, -q.expr, q.arguments, q.doc) for q in quantities]
    stale = compare_module(flipped, path)
    assert not stale.up_to_date and stale.diff.startswith("---")
    path.write_text(path.read_text(encoding="utf-8") + "# edited\n", encoding="utf-8")
    assert not compare_module(quantities, path).up_to_date
    assert not compare_module(quantities, tmp_path / "missing.py").up_to_date


def test_atomic_write_keeps_old_file_when_printing_raises(tmp_path):
    """If printing raises, the old file is intact and no temporary file is left."""
    quantities = demo_quantities()[:2]
    path = generate_module(quantities, tmp_path / "demo.py")
    before = path.read_bytes()
    g = sp.Function("g")
    bad = NumericQuantity("bad", sp.Derivative(g(X), X), [("s", (X,))])
    with pytest.raises(ModelError, match="cannot print"):
        generate_module([*quantities, bad], path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.py"]
    generate_module(quantities[:1], path)
    assert path.read_bytes() != before


def test_atomic_write_keeps_old_file_when_writing_fails(tmp_path, monkeypatch):
    """A failing os.replace or invalid source leaves the old file and no temporary file."""
    quantities = demo_quantities()[:2]
    path = generate_module(quantities, tmp_path / "demo.py")
    before = path.read_bytes()
    fresh = print_module(quantities[:1])

    def broken_replace(source, target):
        raise OSError("disk full")

    monkeypatch.setattr(codegen.os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        write_module(fresh, path)
    monkeypatch.undo()
    with pytest.raises(SyntaxError):
        write_module(fresh + "def (:\n", path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.py"]
    write_module(fresh, path)
    assert path.read_text(encoding="utf-8") == fresh


def test_write_refuses_foreign_files_and_texts(tmp_path):
    """write_module neither overwrites a hand-written file nor writes unheaded text."""
    foreign = tmp_path / "hand.py"
    foreign.write_text("x = 1\n", encoding="utf-8")
    with pytest.raises(KalmanError, match="refusing"):
        write_module(print_module(demo_quantities()[:1]), foreign)
    assert foreign.read_text(encoding="utf-8") == "x = 1\n"
    with pytest.raises(KalmanError, match="text"):
        write_module("x = 2\n", tmp_path / "new.py")
    assert not (tmp_path / "new.py").exists()


def test_load_module_from_source_and_path(tmp_path):
    """Loading from text and from a path give equal results; a str path is rejected."""
    quantities = demo_quantities()[:2]
    text = print_module(quantities)
    path = write_module(text, tmp_path / "demo.py")
    values = random_values(SYMBOLS, (3,))
    args = [values[s] for s in SYMBOLS]
    assert np.array_equal(load_module(text).A(*args), load_module(path).A(*args))
    assert not np.array_equal(load_module(text).A(*args), -load_module(path).A(*args))
    with pytest.raises(KalmanError, match="pathlib"):
        load_module(str(path))


# --------------------------------------------------------------------------- cache, validation


def test_numpy_function_cache():
    """Equal inputs return the same function; other expressions or a cleared cache do not."""
    first = numpy_function(sp.Matrix([[X, 0]]), ARGS)
    assert numpy_function(sp.Matrix([[X, 0]]), ARGS) is first
    assert numpy_function(sp.Matrix([[-X, 0]]), ARGS) is not first
    assert numpy_function(sp.Matrix([[X, 0]]), ARGS, name="other") is not first
    clear_cache()
    assert numpy_function(sp.Matrix([[X, 0]]), ARGS) is not first
    assert numpy_module(demo_quantities()[:2]) is numpy_module(demo_quantities()[:2])


def test_quantity_validation():
    """Missing or repeated symbols and bad names raise ModelError naming the quantity."""
    with pytest.raises(ModelError, match="not in arguments"):
        NumericQuantity("q", X + Y, [("s", (X,))])
    with pytest.raises(ModelError, match="repeated"):
        NumericQuantity("q", X, [("s", (X,)), ("t", (X,))])
    with pytest.raises(ModelError, match="identifier"):
        NumericQuantity("lambda", X, [("s", (X,))])
    with pytest.raises(ModelError, match="distinct"):
        print_module([NumericQuantity("q", X, (X,)), NumericQuantity("q", X, (X,))])
    with pytest.raises(ModelError, match="same Python name"):
        print_module([NumericQuantity("q", X, (X, sp.Symbol("x")))])
    assert NumericQuantity("q", X, (X,)).arguments == (("arguments", (X,)),)


def test_awkward_symbol_names_are_renamed():
    """Keywords, ``np`` and subscripts become valid names that still compute correctly."""
    lam, npsym, px = sp.symbols("lambda np p_{x}")
    cse0 = sp.Symbol("cse0")
    expr = sp.cos(lam) * npsym + sp.cos(lam) ** 2 + px + cse0
    function = numpy_function(expr, [lam, npsym, px, cse0])
    text = print_module([NumericQuantity("q", expr, [("s", (lam, npsym, px, cse0))])])
    assert "def q(lambda_, np_, p_x, cse0):" in text and "cse_0 = " in text
    values = random_values((lam, npsym, px, cse0), (4,))
    assert agrees_with_lambdify(function, expr, (lam, npsym, px, cse0), values)
    assert not agrees_with_lambdify(function, expr + px, (lam, npsym, px, cse0), values)


def test_unsupported_expressions_raise():
    """Undefined functions and unevaluated derivatives raise ModelError, not bad code."""
    g = sp.Function("g")
    with pytest.raises(ModelError, match="cannot print"):
        numpy_function(g(X), (X,))
    with pytest.raises(ModelError, match="cannot print"):
        numpy_function(sp.Derivative(sp.sin(X) * g(X), X), (X,))
    assert np.allclose(numpy_function(sp.Derivative(sp.sin(X), X).doit(), (X,))(0.0), 1.0)


def test_matches_mpmath_at_high_precision_point():
    """The generated determinant agrees with an mpmath evaluation at 40 digits."""
    q = {q.name: q for q in demo_quantities()}["kalman_det"]
    function = numpy_function(q.expr, q.arguments, name=q.name)
    point = {X: 0.1, Y: -0.7, THETA: 1.3, U: 0.9, E: 0.6}
    with mpmath.workdps(40):
        exact = sp.lambdify(SYMBOLS, q.expr, "mpmath")(*(mpmath.mpf(point[s]) for s in SYMBOLS))
    value = float(function(*(point[s] for s in SYMBOLS)))
    assert abs(value - float(exact)) <= 1e-12 * max(1.0, abs(float(exact)))
    assert abs(-value - float(exact)) > 1e-12 * max(1.0, abs(float(exact)))
