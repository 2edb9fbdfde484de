"""The −3 dB (half-power) corner: its level, its reference gain and its root finding.

Every entry point that reports a −3 dB frequency (``AcResult.minus_3db_points``, the
``f3db`` Monte Carlo metric, a design's ``corner`` measurement, the report, the
slip-stage block of :mod:`circuitlab.dsp`) uses this module, so they give one number.
The definition and why it is this one: ``docs/ac.md`` ("The −3 dB corner").

* level: :data:`HALF_POWER_DB` = ``20 log10 sqrt(2)`` = 3.0103 dB below the reference
  (``|H|^2`` halves; a first-order corner ``1/(2 pi R C)`` lies exactly there);
* reference: the DC gain when the circuit passes DC (:func:`passes_dc`), else the
  pass-band gain the caller gives (the peak over the band of interest, or the
  peak of the same circuit with ideal op-amps);
* frequency: bracketed by the grid, then refined on the exact response by a
  bracketing secant (Illinois) in ``log f``, vectorized over brackets and samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from circuitlab.data_classes import dataclass

__all__ = [
    "HALF_POWER_DB",
    "DC_MARGIN_DB",
    "HalfPowerPoints",
    "passes_dc",
    "reference_gain",
    "grid_brackets",
    "refine_crossings",
    "refine_peak",
    "half_power_points",
]

#: distance of the −3 dB level below the reference gain: 10 log10 2 = 3.0103 dB (half power)
HALF_POWER_DB = 20.0 * math.log10(math.sqrt(2.0))
#: a DC gain at most this far below the pass-band peak counts as passing DC (see passes_dc)
DC_MARGIN_DB = 20.0
#: stop refining when the bracket in log10 f is narrower than this (1e-12 relative in f)
LOG_TOLERANCE = 4e-13
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0

MagnitudeAt = Callable[[np.ndarray], np.ndarray]


def db(response: np.ndarray) -> np.ndarray:
    """``20 log10 |response|`` (``-inf`` at zero, without a warning)."""
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.abs(response))


def passes_dc(dc_db: np.ndarray | float, passband_db: np.ndarray | float) -> np.ndarray:
    """Whether a circuit passes DC: a finite DC gain within :data:`DC_MARGIN_DB` of the pass band.

    A zero at DC gives ``-inf`` dB and an integrator ``+inf``: neither has a DC gain to refer to.
    The 20 dB margin keeps a peaking low-pass (Q up to about 10) referred to its DC gain, and a
    high-pass with a leakage shelf far below its pass band referred to the pass band.

    Parameters
    ----------
    dc_db, passband_db
        DC gain and pass-band (peak) gain in dB, per sample (broadcast together).

    Examples
    --------
    >>> passes_dc([0.0, -np.inf, -30.0], 0.0)
    array([ True, False, False])
    """
    dc = np.asarray(dc_db, dtype=float)
    band = np.asarray(passband_db, dtype=float)
    return np.isfinite(dc) & (dc >= band - DC_MARGIN_DB)


def reference_gain(dc_db: np.ndarray | float, passband_db: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """``(reference_db, use_dc)`` of the −3 dB level per sample: the DC gain where :func:`passes_dc`,
    else the pass-band gain.

    Parameters
    ----------
    dc_db, passband_db
        DC gain and pass-band (peak) gain in dB (broadcast together).

    Examples
    --------
    >>> reference_gain([0.0, -np.inf], [6.0, 6.0])
    (array([0., 6.]), array([ True, False]))
    """
    dc = np.asarray(dc_db, dtype=float)
    band = np.asarray(passband_db, dtype=float)
    use_dc = passes_dc(dc, band)
    return np.where(use_dc, dc, band), use_dc


def grid_brackets(magnitude_db: np.ndarray, level_db: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, index)`` of every grid interval where ``magnitude_db`` crosses ``level_db``.

    A crossing lies between grid points ``index`` and ``index + 1`` of sample ``rows``, ordered by
    sample then frequency; non-finite values end no interval.

    Parameters
    ----------
    magnitude_db
        Magnitudes in dB, shape ``(n, m)`` (``n`` samples on one ``m``-point grid).
    level_db
        Level per sample, shape ``(n,)`` or a scalar.

    Examples
    --------
    >>> grid_brackets(np.array([[0.0, -2.0, -4.0, -6.0]]), -3.0)
    (array([0]), array([1]))
    """
    magnitude = np.atleast_2d(magnitude_db)
    level = np.broadcast_to(np.asarray(level_db, dtype=float).reshape(-1, 1), (magnitude.shape[0], 1))
    finite = np.isfinite(magnitude)
    above = magnitude > level
    change = (above[:, 1:] != above[:, :-1]) & finite[:, 1:] & finite[:, :-1]
    rows, index = np.nonzero(change)
    return rows, index


def refine_crossings(magnitude_at: MagnitudeAt, low_hz: np.ndarray, high_hz: np.ndarray,
                     level_db: np.ndarray, *, low_db: np.ndarray | None = None,
                     high_db: np.ndarray | None = None, iterations: int = 100) -> np.ndarray:
    """Frequencies (Hz) where the exact magnitude crosses ``level_db`` inside each bracket.

    Parameters
    ----------
    magnitude_at
        ``20 log10 |H|`` at one frequency per bracket: an array of shape ``(k,)`` in Hz
        gives shape ``(k,)``.
    low_hz, high_hz
        Bracket ends (shape ``(k,)``), with the magnitude on opposite sides of the level.
    level_db
        Level per bracket (shape ``(k,)``).
    low_db, high_db
        The magnitude at the bracket ends, when known (the grid values): saves two evaluations.
    iterations
        Most secant steps; Illinois converges superlinearly, about 8 steps reach 1e-12.

    Returns
    -------
    numpy.ndarray
        Crossing frequencies, shape ``(k,)``, to about 1e-12 relative.
    """
    lo = np.log10(np.asarray(low_hz, dtype=float))
    hi = np.log10(np.asarray(high_hz, dtype=float))
    target = np.asarray(level_db, dtype=float)
    if lo.size == 0:
        return np.empty(0)
    g_lo = (magnitude_at(10.0 ** lo) if low_db is None else np.asarray(low_db, dtype=float)) - target
    g_hi = (magnitude_at(10.0 ** hi) if high_db is None else np.asarray(high_db, dtype=float)) - target
    side = np.zeros(lo.size, dtype=int)
    x = np.where(np.abs(g_lo) <= np.abs(g_hi), lo, hi)
    for _ in range(iterations):
        if np.max(np.abs(hi - lo)) < LOG_TOLERANCE:
            break
        denominator = g_hi - g_lo
        safe = np.where(denominator != 0, denominator, 1.0)
        x = np.where(denominator != 0, (lo * g_hi - hi * g_lo) / safe, 0.5 * (lo + hi))
        x = np.clip(x, np.minimum(lo, hi), np.maximum(lo, hi))
        g = magnitude_at(10.0 ** x) - target
        replace_hi = g * g_hi > 0
        replace_lo = ~replace_hi & (g * g_lo > 0)
        exact = ~replace_hi & ~replace_lo
        # Illinois: halve the value kept at an end retained twice in a row (no one-sided stall)
        g_lo = np.where(replace_hi & (side == -1), 0.5 * g_lo, g_lo)
        g_hi = np.where(replace_lo & (side == 1), 0.5 * g_hi, g_hi)
        hi, g_hi = np.where(replace_hi, x, hi), np.where(replace_hi, g, g_hi)
        lo, g_lo = np.where(replace_lo, x, lo), np.where(replace_lo, g, g_lo)
        lo, hi = np.where(exact, x, lo), np.where(exact, x, hi)
        side = np.where(replace_hi, -1, np.where(replace_lo, 1, side))
    return 10.0 ** x


def refine_peak(magnitude_at: MagnitudeAt, grid: np.ndarray, magnitude_db: np.ndarray,
                *, iterations: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Peak (dB) and its frequency per sample: the grid maximum, then golden-section search in log f.

    Parameters
    ----------
    magnitude_at
        Magnitude in dB at one frequency (Hz) per sample whose grid peak is interior
        (shape ``(k,)``, in the order of the samples).
    grid
        Frequencies (Hz), shape ``(m,)``, increasing.
    magnitude_db
        Magnitudes in dB on ``grid``, shape ``(n, m)``.
    iterations
        Most golden-section steps around an interior grid peak.

    Returns
    -------
    tuple of numpy.ndarray
        ``(peak_db, frequency_hz)``, each shape ``(n,)``; a peak at a grid end is not refined.
    """
    n, m = magnitude_db.shape
    index = np.argmax(np.where(np.isnan(magnitude_db), -np.inf, magnitude_db), axis=1)
    rows = np.arange(n)
    peak = magnitude_db[rows, index].copy()
    frequency = grid[index].copy()
    interior = (index > 0) & (index < m - 1)
    if not interior.any():
        return peak, frequency
    log_grid = np.log10(grid)
    lo = log_grid[np.maximum(index - 1, 0)][interior]
    hi = log_grid[np.minimum(index + 1, m - 1)][interior]

    def value(x: np.ndarray) -> np.ndarray:
        return magnitude_at(10.0 ** x)

    a = hi - GOLDEN * (hi - lo)
    b = lo + GOLDEN * (hi - lo)
    fa, fb = value(a), value(b)
    for _ in range(iterations):
        left = fa > fb  # the maximum lies in [lo, b]
        hi = np.where(left, b, hi)
        lo = np.where(left, lo, a)
        a_next = np.where(left, hi - GOLDEN * (hi - lo), b)
        b_next = np.where(left, a, lo + GOLDEN * (hi - lo))
        fe = value(np.where(left, a_next, b_next))
        fa, fb = np.where(left, fe, fb), np.where(left, fa, fe)
        a, b = a_next, b_next
        if np.max(hi - lo) < 1e-12:
            break
    best = np.where(fa > fb, a, b)
    refined = np.maximum(fa, fb)
    better = refined > peak[interior]
    peak[interior] = np.where(better, refined, peak[interior])
    frequency[interior] = np.where(better, 10.0 ** best, frequency[interior])
    return peak, frequency


@dataclass(frozen=True)
class HalfPowerPoints:
    """The −3 dB frequencies of one response and the level they are measured at.

    Attributes
    ----------
    frequencies
        Crossing frequencies (Hz), increasing.
    reference_db
        The reference gain (dB) the level is :data:`HALF_POWER_DB` below.
    reference
        What that gain is: ``"dc"`` (the circuit passes DC), ``"passband"`` (peak
        over the band of interest), ``"ideal_passband"`` (peak with ideal op-amps)
        or ``"given"``.
    exact
        Whether the frequencies were refined on the exact response (``False``:
        log-interpolated between grid points, e.g. an ngspice result).
    """

    frequencies: np.ndarray
    reference_db: float
    reference: str
    exact: bool = True

    @property
    def level_db(self) -> float:
        """The level the crossings are at: ``reference_db - 3.0103`` dB."""
        return self.reference_db - HALF_POWER_DB

    def describe(self) -> str:
        """One line: ``3.01 dB below the DC gain (0.000 dB)``."""
        names = {"dc": "the DC gain", "passband": "the pass-band peak",
                 "ideal_passband": "the pass-band peak with ideal op-amps", "given": "the given level"}
        return f"{HALF_POWER_DB:.2f} dB below {names[self.reference]} ({self.reference_db:.3f} dB)"


def half_power_points(frequency: np.ndarray, magnitude_db: np.ndarray, *,
                      magnitude_at: MagnitudeAt | None = None, dc_db: float = math.nan,
                      passband_db: float | None = None, passband: str = "passband",
                      reference_db: float | None = None) -> HalfPowerPoints:
    """The −3 dB points of one response sampled on ``frequency``.

    Parameters
    ----------
    frequency, magnitude_db
        The grid (Hz, increasing) and ``20 log10 |H|`` on it.
    magnitude_at
        Exact ``20 log10 |H|`` at any frequencies (shape ``(k,)``); ``None``
        interpolates linearly in ``log f`` between grid points.
    dc_db
        DC gain in dB (``nan``: unknown, ``-inf``: a zero at DC).
    passband_db
        Pass-band gain in dB; default the (refined) peak over the grid.
    passband
        Name of that pass-band gain for :attr:`HalfPowerPoints.reference`.
    reference_db
        A given reference that overrides both.
    """
    frequency = np.asarray(frequency, dtype=float)
    magnitude = np.asarray(magnitude_db, dtype=float).reshape(1, -1)
    if reference_db is not None:
        reference, name = float(reference_db), "given"
    else:
        if passband_db is None:
            peak_at = magnitude_at if magnitude_at is not None else (
                lambda f: np.interp(np.log10(f), np.log10(frequency), magnitude[0]))
            passband_db = float(refine_peak(peak_at, frequency, magnitude)[0][0])
        level, use_dc = reference_gain(dc_db, passband_db)
        reference, name = float(level), ("dc" if bool(use_dc) else passband)
    level_db = reference - HALF_POWER_DB
    _rows, index = grid_brackets(magnitude, level_db)
    if magnitude_at is None:
        log_f = np.log10(frequency)
        m0, m1 = magnitude[0, index] - level_db, magnitude[0, index + 1] - level_db
        t = np.where(m0 != m1, m0 / np.where(m0 != m1, m0 - m1, 1.0), 0.0)
        found = 10.0 ** (log_f[index] + t * (log_f[index + 1] - log_f[index]))
    else:
        found = refine_crossings(magnitude_at, frequency[index], frequency[index + 1],
                                 np.full(index.size, level_db), low_db=magnitude[0, index],
                                 high_db=magnitude[0, index + 1])
    return HalfPowerPoints(np.sort(found), reference, name, exact=magnitude_at is not None)
