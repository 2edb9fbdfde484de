"""Frequency grids of the AC and noise analyses: ngspice's ``.ac dec`` grid and explicit lists.

Both engines (built-in and ngspice) and every caller that needs a grid check frequencies here,
so a bad grid gives the same one-line error whichever engine runs.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from circuitlab.errors import AnalysisError

__all__ = ["frequency_grid", "frequency_array", "MAX_FREQUENCIES", "MAX_FREQUENCY"]


#: largest frequency grid one AC call accepts (the stacked solve is checked against the memory budget)
MAX_FREQUENCIES = 1_000_000
#: highest frequency (Hz) whose angular frequency 2 pi f is a finite float
MAX_FREQUENCY = float(np.finfo(float).max / (2 * np.pi))


def frequency_grid(fstart: float = 1.0, fstop: float = 1e6, points_per_decade: int = 50) -> np.ndarray:
    """Logarithmic grid as ngspice's ``.ac dec``: both ends included.

    As ngspice 39 does it, the number of steps is ``floor(decades * points_per_decade)``
    and the steps are equal on a log scale, so a range that is not a whole number of
    decades gets slightly wider steps (1 Hz to 500 Hz at 10 per decade: 27 points).
    A range shorter than one step gives its two ends (where ngspice itself hangs).

    Parameters
    ----------
    fstart, fstop
        First and last frequency in Hz: finite, ``0 < fstart < fstop`` and
        ``2 pi fstop`` representable as a float (below about 2.8e307 Hz).
    points_per_decade
        Points per decade, finite and >= 1.

    Returns
    -------
    numpy.ndarray
        Increasing frequencies in Hz, ``fstart`` and ``fstop`` exactly.

    Raises
    ------
    circuitlab.errors.AnalysisError
        A one-line error for a frequency that is not finite and positive, an
        empty range, a bad point density, or more than :data:`MAX_FREQUENCIES`
        points.

    Examples
    --------
    >>> frequency_grid(1, 1e6, 50).size
    301
    >>> frequency_grid(1, float("inf"))
    Traceback (most recent call last):
    ...
    circuitlab.errors.AnalysisError: fstop must be a finite, positive frequency in Hz (got inf)
    """
    for name, value in (("fstart", fstart), ("fstop", fstop)):
        _check_frequency(value, name)
    if not fstop > fstart:
        raise AnalysisError(f"need 0 < fstart < fstop (got fstart={fstart:g}, fstop={fstop:g})")
    try:
        density = float(points_per_decade)
    except (TypeError, ValueError):
        raise AnalysisError(f"points per decade must be a number >= 1 (got {points_per_decade!r})") from None
    if not (math.isfinite(density) and density >= 1):
        raise AnalysisError(f"points per decade must be finite and >= 1 (got {points_per_decade})")
    ratio = fstop / fstart
    finite_ratio = math.isfinite(ratio)
    decades = math.log10(ratio) if finite_ratio else math.log10(fstop) - math.log10(fstart)
    total = decades * density
    # 1e-9 before flooring: decades * density is a floating-point product, so a whole number of
    # steps could come out a rounding error below it and lose its last point
    if not (math.isfinite(total) and math.floor(total + 1e-9) <= MAX_FREQUENCIES):
        raise AnalysisError(
            f"{total + 1:.3g} frequencies requested (limit {MAX_FREQUENCIES:.0e}): "
            "lower the points per decade or the span"
        )
    steps = max(int(math.floor(total + 1e-9)), 1)
    exponents = decades * np.arange(steps + 1) / steps
    if finite_ratio:
        grid = fstart * 10.0 ** exponents
    else:  # the span overflows a float ratio: step in log10 directly
        grid = 10.0 ** (math.log10(fstart) + exponents)
    grid[0] = fstart
    grid[-1] = fstop
    return grid


def _check_frequency(value: float, name: str) -> None:
    """A one-line error unless ``value`` is a finite positive frequency whose 2 pi f is finite."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise AnalysisError(f"{name} must be a frequency in Hz (got {value!r})") from None
    if not (math.isfinite(number) and number > 0):
        raise AnalysisError(f"{name} must be a finite, positive frequency in Hz (got {number:g})")
    if not math.isfinite(2 * math.pi * number):
        raise AnalysisError(f"{name} = {number:g} Hz is too high: 2 pi f overflows a float "
                            f"(limit {MAX_FREQUENCY:.3g} Hz)")


def _frequency_array(frequencies: Any) -> np.ndarray:
    """Validated explicit AC frequencies: a non-empty 1-D array of finite positive values.

    Public as :func:`frequency_array`.

    Parameters
    ----------
    frequencies
        A frequency or a sequence of them (Hz).

    Returns
    -------
    numpy.ndarray
        The frequencies as a 1-D float array, in the given order.

    Raises
    ------
    AnalysisError
        For non-numbers, an empty or multi-dimensional input, more than
        :data:`MAX_FREQUENCIES` values, or a value that is not finite, positive and at most
        :data:`MAX_FREQUENCY`.

    Examples
    --------
    >>> frequency_array(1e3).tolist()
    [1000.0]
    >>> frequency_array([10, -1])
    Traceback (most recent call last):
    ...
    circuitlab.errors.AnalysisError: AC frequencies must be finite and positive, below ... Hz (got -1)
    """
    try:
        frequency = np.atleast_1d(np.asarray(frequencies, dtype=float))
    except (TypeError, ValueError):
        raise AnalysisError("AC frequencies must be numbers in Hz") from None
    if frequency.ndim != 1:
        raise AnalysisError(f"AC frequencies must be one-dimensional (got shape {frequency.shape})")
    if frequency.size == 0:
        raise AnalysisError("no AC frequencies given")
    if frequency.size > MAX_FREQUENCIES:
        raise AnalysisError(f"{frequency.size:.3g} frequencies requested (limit {MAX_FREQUENCIES:.0e})")
    bad = ~(np.isfinite(frequency) & (frequency > 0) & (frequency <= MAX_FREQUENCY))
    if bad.any():
        value = float(frequency[np.flatnonzero(bad)[0]])
        raise AnalysisError(f"AC frequencies must be finite and positive, below {MAX_FREQUENCY:.3g} Hz "
                            f"(got {value:g})")
    return frequency


#: the public name of the explicit-frequency check
frequency_array = _frequency_array
