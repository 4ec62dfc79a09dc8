"""The examples in the docstrings of the installed package run and give what they show."""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import kalman

MODULES = sorted(
    info.name
    for info in pkgutil.walk_packages(kalman.__path__, prefix="kalman.")
    if not info.name.startswith("kalman._generated")
)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    """Every ``>>>`` example of the module passes (modules without examples pass trivially)."""
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_a_wrong_example_fails():
    """The doctest runner used above does report a failing example."""
    source = '''
def f():
    """
    >>> 1 + 1
    3
    """
'''
    namespace: dict = {}
    exec(source, namespace)
    finder = doctest.DocTestFinder()
    runner = doctest.DocTestRunner(verbose=False)
    for test in finder.find(namespace["f"], "f", globs={}):
        runner.run(test, out=lambda s: None)
    assert runner.failures == 1
