"""The loops numba compiles copy arrays entry by entry, never by slice assignment.

numba types and lowers an array assignment (``y[:] = z``, ``OUT[:, b, :] = nan``, a row
``x[b] = trial[t]``) through its generic broadcasting code, which costs seconds of compile
time per function: the accept loop of the damped steps took about 4 s to compile with three
row assignments and 0.3 s with them written as loops, and the boundary chain of the Jeffery
arcs about 6 s more with its slice and row assignments.  The roundings are the same either
way (a copy is a copy); the bit-for-bit comparisons of the compiled and plain loops are in
``test_jeffery_kernels.py`` and ``test_dop853.py``.

The check reads the source, so it finds the slices; a row assignment looks like a scalar one
until numba types it, and is left to review.
"""

from __future__ import annotations

import ast
import inspect

import pytest

from kalman.mintime.indirect import damped_steps
from kalman.mintime.propagators import dop853, jeffery_kernels

#: every function numba compiles in these modules (the jitted loops and what they call)
COMPILED = {
    "dop853": (dop853, ("integrate", "_rate", "_finite", "_stages", "_rms", "_initial_step",
                        "_error", "_dense")),
    "damped_steps": (damped_steps, ("running_loop", "propose_loop", "accept_loop",
                                    "_solve_in_place", "_step")),
    "jeffery_kernels": (jeffery_kernels, ("terminal_chain", "boundary_chain", "_store", "_arc",
                                          "_start", "asinh_cos_series_value")),
}  # fmt: skip


def _sliced_targets(function) -> list[str]:
    """The assignments of ``function`` whose target subscript holds a slice."""
    tree = ast.parse(inspect.getsource(function).strip().join(["", "\n"]))
    found = []
    for node in ast.walk(tree):
        targets = node.targets if isinstance(node, ast.Assign) else []
        if isinstance(node, ast.AugAssign):
            targets = [node.target]
        for target in targets:
            for part in ast.walk(target):
                if isinstance(part, ast.Subscript) and any(
                    isinstance(piece, ast.Slice) for piece in ast.walk(part.slice)
                ):
                    found.append(ast.unparse(node).splitlines()[0])
    return found


@pytest.mark.parametrize("module", sorted(COMPILED))
def test_compiled_loops_assign_no_slices(module):
    """No compiled function of the module assigns into a slice of an array."""
    owner, names = COMPILED[module]
    offending = {name: _sliced_targets(getattr(owner, name)) for name in names}
    assert not {name: lines for name, lines in offending.items() if lines}


def test_the_check_finds_a_slice_assignment():
    """The check itself: a loop with ``y[:] = z`` is found."""

    def copy(y, z):
        y[:] = z

    assert _sliced_targets(copy) == ["y[:] = z"]
