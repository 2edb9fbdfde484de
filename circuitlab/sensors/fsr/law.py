"""The two laws of the FSR: power law (eq. 2.1), output law (eq. 2.2), sensitivity and mirror.

``R_FSR(F) = 10**(a·log10(F) + b)`` and ``Vout(F) = c/(Rw + R_FSR(F)) − d``,
vectorized over force, with the local and mean sensitivity, the exact
mirror ``(a, b, c, d) -> (−a, 2·log10(Rw) − b, −c, d − c/Rw)`` that gives an
identical ``Vout(F)`` (see :mod:`circuitlab.sensors.fsr`), and the
:class:`FsrParameters` value object.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = [
    "DEFAULT_RW",
    "TABLE_2_2_1_FORCE_RANGE",
    "FsrParameters",
    "fsr_resistance",
    "fsr_output",
    "fsr_sensitivity",
    "mean_sensitivity",
    "mirror_parameters",
]

#: Nominal bridge resistance of the thesis, Ω (§2.3.2).
DEFAULT_RW = 2200.0
#: Force range of the calibration in Table 2.2.1, N.
TABLE_2_2_1_FORCE_RANGE = (0.2, 8.0)

_EXPONENT_LIMIT = 300.0  # keeps 10**x finite in float64


def _as_force(force: Any) -> np.ndarray:
    array = np.asarray(force, dtype=float)
    if np.any(~np.isfinite(array)) or np.any(array <= 0.0):
        raise AnalysisError("forces must be finite and > 0 N (the power law has log10(F))")
    return array


def _check_rw(rw: float) -> float:
    rw = float(rw)
    if not math.isfinite(rw) or rw <= 0.0:
        raise AnalysisError(f"Rw must be a finite resistance > 0 ohm, got {rw!r}")
    return rw


def _resistance(log_force: np.ndarray, a: float, b: float) -> np.ndarray:
    exponent = np.clip(a * log_force + b, -_EXPONENT_LIMIT, _EXPONENT_LIMIT)
    return np.power(10.0, exponent)


def fsr_resistance(force: Any, a: float, b: float) -> np.ndarray:
    """FSR resistance from the power law ``R = 10**(a·log10(F) + b)`` (eq. 2.1).

    Parameters
    ----------
    force
        Force(s) in N, > 0; any shape.
    a, b
        Power-law constants (``a < 0`` for a physical FSR).

    Returns
    -------
    numpy.ndarray
        Resistance in Ω, same shape as ``force``.

    Examples
    --------
    >>> round(float(fsr_resistance(1.0, -1.585, 4.267)), 1)  # 10**4.267
    18492.7
    """
    return _resistance(np.log10(_as_force(force)), float(a), float(b))


def fsr_output(force: Any, a: float, b: float, c: float, d: float, *, rw: float = DEFAULT_RW) -> np.ndarray:
    """Output voltage ``Vout = c/(Rw + R_FSR(F)) − d`` (eq. 2.2).

    Parameters
    ----------
    force
        Force(s) in N, > 0; any shape.
    a, b, c, d
        Constants of eq. 2.1-2.2 (``c`` in V·Ω, ``d`` in V).
    rw
        Bridge resistance in Ω (default 2.2 kΩ).

    Returns
    -------
    numpy.ndarray
        Voltage in V, same shape as ``force``.

    Examples
    --------
    >>> round(float(fsr_output(0.2, -1.585, 4.267, -8542, -3.722)), 3)
    3.686
    """
    rw = _check_rw(rw)
    return float(c) / (rw + fsr_resistance(force, a, b)) - float(d)


def fsr_sensitivity(force: Any, a: float, b: float, c: float, d: float, *, rw: float = DEFAULT_RW) -> np.ndarray:
    """Local sensitivity ``dVout/dF = −c·a·R/(F·(Rw + R)²)`` in V/N, ``R = R_FSR(F)``, the shape of ``force``.

    Parameters
    ----------
    force
        Force(s) in N, > 0.
    a, b, c, d
        Constants of eq. 2.1-2.2 (``c`` in V·Ω); ``d`` does not enter (symmetry with :func:`fsr_output`).
    rw
        Bridge resistance in Ω.

    Examples
    --------
    Table 2.2.1's tripod thumb at 1 N, against a central difference of :func:`fsr_output`:

    >>> row = (-1.585, 4.267, -8542.0, -3.722)
    >>> slope = (fsr_output(1.0 + 1e-6, *row) - fsr_output(1.0 - 1e-6, *row)) / 2e-6
    >>> round(float(fsr_sensitivity(1.0, *row)), 6), bool(abs(fsr_sensitivity(1.0, *row) - slope) < 1e-8)
    (-0.58473, True)
    """
    rw = _check_rw(rw)
    force = _as_force(force)
    resistance = fsr_resistance(force, a, b)
    return -float(c) * float(a) * resistance / (force * (rw + resistance) ** 2)


def mean_sensitivity(
    a: float,
    b: float,
    c: float,
    d: float,
    *,
    rw: float = DEFAULT_RW,
    force_range: tuple[float, float] = TABLE_2_2_1_FORCE_RANGE,
) -> float:
    """Mean sensitivity ``S_mean`` over a force range, V/N.

    Defined as the mean of ``dVout/dF`` over ``[F_low, F_high]`` with uniform
    weight in force, which equals the secant slope
    ``(Vout(F_high) − Vout(F_low)) / (F_high − F_low)``.

    Parameters
    ----------
    a, b, c, d
        Constants of eq. 2.1-2.2 (``c`` in V·Ω, ``d`` in V).
    rw
        Bridge resistance in Ω (default 2.2 kΩ).
    force_range
        ``(F_low, F_high)`` in N (default 0.2-8 N, the range of Table 2.2.1).

    Returns
    -------
    float
        ``S_mean`` in V/N.

    Examples
    --------
    Row "tripod (human), thumb" of Table 2.2.1 (published −0.37 V/N):

    >>> round(mean_sensitivity(-1.585, 4.267, -8542, -3.722), 4)
    -0.375
    """
    low, high = (float(value) for value in force_range)
    if not (0.0 < low < high) or not math.isfinite(high):
        raise AnalysisError(f"force_range must satisfy 0 < low < high, got {force_range!r}")
    volts = fsr_output(np.array([low, high]), a, b, c, d, rw=rw)
    return float((volts[1] - volts[0]) / (high - low))


def mirror_parameters(
    a: float, b: float, c: float, d: float, *, rw: float = DEFAULT_RW
) -> tuple[float, float, float, float]:
    """Parameters that give exactly the same ``Vout(F)`` with the sign of ``a`` flipped.

    Returns ``(−a, 2·log10(Rw) − b, −c, d − c/Rw)``; see the package
    docstring for the identity behind it.  Applying it twice returns the
    input (up to rounding).

    Parameters
    ----------
    a, b, c, d
        Constants of eq. 2.1-2.2 (``c`` in V·Ω, ``d`` in V).
    rw
        Bridge resistance in Ω (default 2.2 kΩ).

    Examples
    --------
    >>> [round(x, 4) for x in mirror_parameters(-1.585, 4.267, -8542, -3.722)]
    [1.585, 2.4178, 8542.0, 0.1607]
    """
    rw = _check_rw(rw)
    return (-float(a), 2.0 * math.log10(rw) - float(b), -float(c), float(d) - float(c) / rw)


@dataclass(frozen=True)
class FsrParameters:
    """Constants of eq. 2.1-2.2 together with the bridge resistance they refer to.

    Attributes
    ----------
    a, b
        Power law ``R = 10**(a·log10(F) + b)`` (F in N, R in Ω).
    c, d
        Output law ``Vout = c/(Rw + R) − d`` (c in V·Ω, d in V).
    rw
        Bridge resistance in Ω.
    """

    a: float
    b: float
    c: float
    d: float
    rw: float = DEFAULT_RW

    def resistance(self, force: Any) -> np.ndarray:
        """FSR resistance in Ω at ``force`` (N)."""
        return fsr_resistance(force, self.a, self.b)

    def vout(self, force: Any) -> np.ndarray:
        """Output voltage in V at ``force`` (N)."""
        return fsr_output(force, self.a, self.b, self.c, self.d, rw=self.rw)

    def sensitivity(self, force: Any) -> np.ndarray:
        """Local sensitivity ``dVout/dF`` in V/N at ``force`` (N)."""
        return fsr_sensitivity(force, self.a, self.b, self.c, self.d, rw=self.rw)

    def s_mean(self, force_range: tuple[float, float] = TABLE_2_2_1_FORCE_RANGE) -> float:
        """Mean sensitivity over ``force_range`` (see :func:`mean_sensitivity`)."""
        return mean_sensitivity(self.a, self.b, self.c, self.d, rw=self.rw, force_range=force_range)

    def mirrored(self) -> "FsrParameters":
        """The exactly equivalent parameter set with the opposite sign of ``a``."""
        return FsrParameters(*mirror_parameters(self.a, self.b, self.c, self.d, rw=self.rw), rw=self.rw)

    def physical(self) -> "FsrParameters":
        """This set if ``a <= 0``, else its mirror (resistance falling with force)."""
        return self if self.a <= 0.0 else self.mirrored()

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(a, b, c, d)``."""
        return (self.a, self.b, self.c, self.d)
