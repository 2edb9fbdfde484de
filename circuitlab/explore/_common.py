"""Helpers shared by the resistor-choice explorers (argument checks)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from circuitlab.errors import AnalysisError
from circuitlab.values import E_SERIES


def _check_series(name: str) -> str:
    key = str(name).upper()
    if key not in E_SERIES:
        raise AnalysisError(f"unknown E-series {name!r} (known: {', '.join(E_SERIES)})")
    return key


def _check_range(value: Sequence[float], what: str, unit: str) -> tuple[float, float]:
    try:
        low, high = (float(x) for x in value)
    except (TypeError, ValueError):
        raise AnalysisError(f"{what} must be a pair (low, high), got {value!r}") from None
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low < high):
        raise AnalysisError(f"{what} must satisfy 0 < low < high (in {unit}), got {value!r}")
    return low, high
