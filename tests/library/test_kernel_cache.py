"""Tests of the on-disk cache of the numba step kernels (:mod:`kalman.codegen.kernels`).

A kernel is written once as a module named by the hash of its text, numba's
file cache then serves it to later processes, and every failure to write or
read the folder falls back to compiling in memory, with the same bits.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from kalman.codegen import kernels
from kalman.codegen.kernels import (
    KERNEL_HEADER,
    kernel_folder,
    kernel_module_text,
    kernel_program,
    kernel_source,
    numba_available,
)
from kalman.systems.models import swimmer_in_shear

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed")


@pytest.fixture(autouse=True)
def _fresh(monkeypatch):
    """No kernel module or kernel loaded before the test (each test has its own folder)."""
    for name in [n for n in sys.modules if n.startswith("kalman_generated_em_kernel_")]:
        monkeypatch.delitem(sys.modules, name)
    kernels.step_kernel.cache_clear()
    yield
    for name in [n for n in sys.modules if n.startswith("kalman_generated_em_kernel_")]:
        del sys.modules[name]
    kernels.step_kernel.cache_clear()


def _source(parameter: float = 0.5) -> str:
    system = swimmer_in_shear()
    program = kernel_program(system, (parameter,))
    return kernel_source(program, system.dimension, 1, (2,), vectorised=False)


def _step(kernel, vectorised_kernel=None) -> tuple[np.ndarray, np.ndarray]:
    """One block of 50 steps for 7 paths, with the compiled kernel and with NumPy."""
    rng = np.random.default_rng(3)
    xi = rng.standard_normal((50, 1, 7))
    times = np.linspace(0.0, 1.0, 51)[:-1]
    steps = np.full(50, 0.02)
    controls = np.ones((50, 1))
    amp = np.full((50, 1), 0.1)
    params = np.array([0.5])
    out = []
    for k in (kernel, vectorised_kernel):
        if k is None:
            continue
        Z = np.zeros((3, 7))
        Z[2] = 0.3
        k(Z, xi, times, steps, controls, amp, params)
        out.append(Z)
    return tuple(out)


def test_the_folder_follows_the_cache_settings(monkeypatch, tmp_path):
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))
    assert kernel_folder() == tmp_path / "kernels"
    monkeypatch.setenv("KALMAN_CACHE_DIR", "")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    assert kernel_folder() == tmp_path / "numba" / "kalman-kernels"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert kernel_folder() is None


def test_a_kernel_module_is_written_once_and_gives_the_numpy_bits(monkeypatch, tmp_path):
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))
    source = _source(0.5)
    compiled = kernels._cached_numba_kernel(source)
    assert compiled is not None
    (written,) = (tmp_path / "kernels").glob("em_kernel_*.py")
    text = written.read_text(encoding="utf-8")
    assert text == kernel_module_text(source) and text.startswith(KERNEL_HEADER)
    stamp = written.stat().st_mtime_ns
    assert kernels._cached_numba_kernel(source) is compiled
    assert written.stat().st_mtime_ns == stamp
    vectorised = kernels.step_kernel(
        kernel_source(kernel_program(swimmer_in_shear(), (0.5,)), 3, 1, (2,), True), "numpy"
    )
    numba_bits, numpy_bits = _step(compiled, vectorised)
    assert np.array_equal(numba_bits, numpy_bits)


def test_another_process_loads_the_compiled_kernel(tmp_path):
    """The second process finds numba's cache of the module: no compilation."""
    script = textwrap.dedent(
        """
        from kalman.codegen import kernels
        from kalman.codegen.kernels import kernel_program, kernel_source
        from kalman.systems.models import swimmer_in_shear
        import numpy as np
        source = kernel_source(kernel_program(swimmer_in_shear(), (0.5,)), 3, 1, (2,), False)
        kernel = kernels.step_kernel(source, "numba")
        Z = np.zeros((3, 2))
        kernel(Z, np.ones((1, 1, 2)), np.zeros(1), np.full(1, 0.1), np.ones((1, 1)),
               np.full((1, 1), 0.1), np.array([0.5]))
        print(sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values()))
        """
    )
    env = {**os.environ, "KALMAN_CACHE_DIR": str(tmp_path)}
    env.pop("NUMBA_CACHE_DIR", None)
    runs = [
        subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True
        ).stdout.split()
        for _ in range(2)
    ]
    assert runs == [["0", "1"], ["1", "0"]]


def test_a_folder_that_cannot_be_written_falls_back_to_memory(monkeypatch, tmp_path):
    blocked = tmp_path / "a-file"
    blocked.write_text("not a folder", encoding="utf-8")
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(blocked))
    source = _source(0.25)
    assert kernels._cached_numba_kernel(source) is None
    fallback = kernels.step_kernel(source, "numba")
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path / "fine"))
    (first,) = _step(fallback)
    (second,) = _step(kernels._cached_numba_kernel(source))
    assert np.array_equal(first, second)


def test_a_file_of_other_content_is_never_loaded(monkeypatch, tmp_path):
    monkeypatch.setenv("KALMAN_CACHE_DIR", str(tmp_path))
    source = _source(0.75)
    kernels._cached_numba_kernel(source)
    (written,) = (tmp_path / "kernels").glob("em_kernel_*.py")
    written.write_text(kernel_module_text(source) + "raise SystemExit\n", encoding="utf-8")
    del sys.modules[f"kalman_generated_{written.stem}"]
    assert kernels._cached_numba_kernel(source) is None
