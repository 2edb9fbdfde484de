"""Fast CSV formatting and interpolation of sampled signals.

A 6.5 s transient at 10 us has 650,001 rows; :func:`numpy.savetxt` spends
about 0.8 s formatting them, a single ``%`` format of the whole table about a
third of that.  Numbers are written with 10 significant digits.
"""

from __future__ import annotations

import sys

import numpy as np

__all__ = ["format_columns", "interpolate_columns"]

DIGITS = 10


def format_columns(table: np.ndarray) -> str:
    """CSV body (no header) of a 2-D float array, one row per line, 10 significant digits."""
    table = np.asarray(table, dtype=float)
    if table.ndim != 2:
        raise ValueError("format_columns needs a 2-D array")
    rows, columns = table.shape
    if rows == 0:
        return ""
    if table.size > 50_000 and "numba" in sys.modules:  # numba already paid for: compiled path
        from circuitlab.analysis.csv_kernel import format_table

        return format_table(table)
    row = ",".join([f"%.{DIGITS}g"] * columns) + "\n"
    text = (row * rows) % tuple(table.ravel().tolist())
    return text.replace("nan", "NaN")


def interpolate_columns(time: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of each row of ``values`` (shape ``(k, n)``) from ``time`` onto ``grid``."""
    values = np.asarray(values, dtype=float)
    grid = np.asarray(grid, dtype=float)
    out = np.empty(values.shape[:-1] + grid.shape)
    for index in np.ndindex(values.shape[:-1]):
        out[index] = np.interp(grid, time, values[index])
    return out
