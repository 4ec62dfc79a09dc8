"""``--paper`` matching: a printed formula must stand in the source as a whole term."""

from __future__ import annotations

import pytest

from kalman.claims.registry import load_registry
from kalman.claims.source_match import latex_tokens, paper_transcription_problems, stands_in

FORMULA = r"\frac{1}{2} u(t) \left ( -1 + E \cos 2 \theta \right )"


@pytest.mark.parametrize(
    ("source", "found"),
    [
        (r"$\dot\theta = \frac{1}{2}u(t)\left(-1+E\cos2\theta\right)\,,$", True),
        (r"$\dot\theta = -\frac{1}{2}u(t)\left(-1+E\cos2\theta\right)$", False),
        (r"$\dot\theta = \frac{1}{2}u(t)\left(-1+E\cos2\theta\right)^2$", False),
        (r"$\dot\theta = \sqrt{\frac{1}{2}u(t)\left(-1+E\cos2\theta\right)}$", False),
        (r"$\dot\theta = \frac{1}{2}u(t)\left(-1+E\cos2\theta\right)_t$", False),
        (r"$\dot\theta = \frac{1}{2}u(t)\left(-1+E\cos2\theta\right)/2$", False),
        (r"$\dot\theta = \frac{1}{2}u(t)\left(-1+E\cosh2\theta\right)$", False),
    ],
)
def test_a_change_just_outside_or_inside_the_formula_is_caught(source, found):
    """A sign before, a power, subscript or division after, or an enclosing root is a change."""
    assert stands_in(FORMULA, source) is found


def test_numbers_and_commands_are_whole_tokens():
    """5.4 is not found in 5.49, nor \\sin in \\sinh; whitespace does not matter."""
    assert latex_tokens(r"\sinh 5.49") == [r"\sinh", "5.49"]
    assert not stands_in("r=5.4", "$r=5.49$") and stands_in(r"r \approx 5.49", r"$r\approx5.49$")
    assert not stands_in(r"\sin x", r"$\sinh x$")
    assert not stands_in("", "$x$")


def test_a_formula_only_in_a_comment_is_not_found():
    """Text after an unescaped % is not part of the paper; an escaped \\% is."""
    registry = load_registry().select(["sphere-orientation-independent"])
    assert paper_transcription_problems(registry, "% $r=1$") == [
        ("sphere-orientation-independent", "r=1")
    ]
    assert paper_transcription_problems(registry, r"50\% of cases, $r=1$") == []
