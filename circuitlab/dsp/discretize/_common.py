"""Helpers shared by the discretization modules (frequency formatting, read-only arrays).

Private module: the public API is :mod:`circuitlab.dsp.discretize`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _format_hz(value: float) -> str:
    """Format a frequency in Hz compactly: 1061, 670.2, 2000, 50000."""
    text = f"{value:.1f}".rstrip("0").rstrip(".")
    return text if text not in ("", "-0") else "0"


def _readonly(array: ArrayLike, dtype: Any = complex) -> NDArray[Any]:
    result = np.array(array, dtype=dtype).reshape(-1)
    result.setflags(write=False)
    return result
