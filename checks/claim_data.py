"""Numbers of a claim's ``[claim.data]`` (read by SymPy, never evaluated) and report text."""

from __future__ import annotations

from collections.abc import Mapping

import sympy as sp

from kalman.errors import ClaimsError

__all__ = ["data_value", "data_values", "fmt"]


def fmt(value: float) -> str:
    """A float with 6 significant digits (deterministic report text)."""
    return f"{float(value):.6g}"


def data_value(data: Mapping[str, object], key: str, claim_id: str = "") -> float:
    """A number of ``[claim.data]`` (a string SymPy can read, e.g. ``"1/30"`` or ``"pi/6"``)."""
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    try:
        value = float(sp.sympify(str(data[key]), rational=True))
    except (sp.SympifyError, TypeError, ValueError):
        raise ClaimsError(
            f"{claim_id}: [claim.data] {key} = {data[key]!r} is not a number"
        ) from None
    return value


def data_values(data: Mapping[str, object], key: str, claim_id: str = "") -> tuple[float, ...]:
    """A comma-separated list of numbers of ``[claim.data]``."""
    if key not in data:
        raise ClaimsError(f"{claim_id}: [claim.data] lacks {key!r}")
    parts = [p for p in str(data[key]).split(",") if p.strip()]
    return tuple(data_value({key: p}, key, claim_id) for p in parts)
