"""Compiled CSV formatting of large float tables (used once numba is loaded anyway).

Writes each number like C's ``%.10g`` (10 significant digits, fixed notation
for exponents -4..9, else ``d.ddde-XX``), rows separated by newlines.  A
6.5 s transient at 10 us (650,001 rows) formats in a few hundredths of a
second instead of about half a second with Python's ``%`` operator.
"""

from __future__ import annotations

import math

import circuitlab.analysis.jit_cache  # noqa: F401  (first: numba's cache goes to the user cache folder)
import numba
import numpy as np

__all__ = ["format_table"]

#: 10**k for k = -330..308 (index k + 330), exactly rounded
_POWERS = np.array([float(f"1e{k}") for k in range(-330, 309)])

@numba.njit(cache=True, nogil=True)
def _write_digits(buffer, position, digits, count, integer):
    """Write the ``count`` digits of ``digits`` with a '.' after the first ``integer``
    of them (none if ``integer >= count``); integer digits beyond ``count`` are zeros."""
    total = count if integer <= count else integer
    dot = integer < count
    length = total + (1 if dot else 0)
    end = position + length
    k = end - 1
    for zero in range(total - count):  # trailing zeros of a large integer part
        buffer[k] = 48
        k -= 1
    value = digits
    for index in range(count - 1, -1, -1):
        if dot and index == integer - 1:
            buffer[k] = 46
            k -= 1
        buffer[k] = 48 + value % 10
        value //= 10
        k -= 1
    return end


@numba.njit(cache=True, nogil=True)
def _write_number(buffer, position, x):
    if x != x:
        buffer[position] = 78  # NaN
        buffer[position + 1] = 97
        buffer[position + 2] = 78
        return position + 3
    if x < 0 or (x == 0.0 and math.copysign(1.0, x) < 0):  # negative, or -0 as %g writes it
        buffer[position] = 45  # '-'
        position += 1
        x = -x
    if x == math.inf:
        buffer[position] = 105  # inf
        buffer[position + 1] = 110
        buffer[position + 2] = 102
        return position + 3
    if x == 0.0:
        buffer[position] = 48
        return position + 1
    mantissa, binary = math.frexp(x)
    # log10(2): the decimal exponent estimated from the binary one, corrected by the loops below
    exponent = int(math.floor((binary - 1) * 0.30102999566398120))
    if exponent < -307:
        exponent = -307
    while exponent < 308 and _POWERS[exponent + 1 + 330] <= x:
        exponent += 1
    while exponent > -330 and _POWERS[exponent + 330] > x:
        exponent -= 1
    # ten significant digits (%.10g); below 1e-300 x is scaled up first, so the power of ten
    # divided by stays a normal (not subnormal) float
    if exponent > -300:
        digits = int(round(x / _POWERS[exponent + 330] * 1e9))
    else:
        digits = int(round(x * 1e300 / _POWERS[exponent + 300 + 330] * 1e9))
    if digits >= 10000000000:
        digits = (digits + 5) // 10
        exponent += 1
    if digits < 1000000000:
        digits *= 10
        exponent -= 1
    count = 10
    while count > 1 and digits % 10 == 0:
        digits //= 10
        count -= 1
    if 0 <= exponent < 10:
        return _write_digits(buffer, position, digits, count, exponent + 1)
    if -4 <= exponent < 0:
        buffer[position] = 48
        buffer[position + 1] = 46
        position += 2
        for k in range(-exponent - 1):
            buffer[position] = 48
            position += 1
        return _write_digits(buffer, position, digits, count, count)
    position = _write_digits(buffer, position, digits, count, 1)
    buffer[position] = 101  # 'e'
    position += 1
    if exponent < 0:
        buffer[position] = 45
        exponent = -exponent
    else:
        buffer[position] = 43
    position += 1
    if exponent >= 100:
        buffer[position] = 48 + exponent // 100
        position += 1
    buffer[position] = 48 + (exponent // 10) % 10
    buffer[position + 1] = 48 + exponent % 10
    return position + 2


@numba.njit(cache=True, nogil=True)
def _format(table, buffer):
    rows, columns = table.shape
    position = 0
    for i in range(rows):
        for j in range(columns):
            if j:
                buffer[position] = 44  # ','
                position += 1
            position = _write_number(buffer, position, table[i, j])
        buffer[position] = 10
        position += 1
    return position


def format_table(table: np.ndarray) -> str:
    """CSV body of a 2-D float array (numbers as ``%.10g``).

    Parameters
    ----------
    table
        Array of shape ``(rows, columns)``, converted to contiguous float64.

    Returns
    -------
    str
        One line per row, numbers separated by commas, every line ending in a
        newline; ``NaN`` and ``inf`` / ``-inf`` for non-finite values, as
        :func:`circuitlab.analysis.csv_format.format_columns` writes them.

    Raises
    ------
    ValueError
        When ``table`` is not 2-D.

    Examples
    --------
    >>> format_table(np.array([[0.0, 0.5], [1e-5, -2.0], [np.nan, 123456789012.0]]))
    '0,0.5\\n1e-05,-2\\nNaN,1.23456789e+11\\n'
    """
    table = np.ascontiguousarray(table, dtype=float)
    if table.ndim != 2:
        raise ValueError("format_table needs a 2-D array")
    buffer = np.empty(table.size * 18 + table.shape[0] + 16, dtype=np.uint8)
    length = _format(table, buffer)
    return buffer[:length].tobytes().decode("ascii")
