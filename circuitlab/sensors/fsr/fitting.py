"""Force-sensing resistor (FSR) models: power law, output law, calibration fit.

The thesis (R. A. Romeo, 2017, §2.3.2-2.3.3) models an Interlink FSR 400/402 as

.. math:: R_{FSR}(F) = 10^{a \\log_{10} F + b}            \\qquad (2.1)

(``F`` in N, ``R`` in Ω) read out by a Wheatstone bridge whose other three
arms are ``Rw`` (2.2 kΩ) followed by a differential amplifier (gain 2):

.. math:: V_{out}(F) = \\frac{c}{R_w + R_{FSR}(F)} - d      \\qquad (2.2)

This module provides

* the two laws, vectorized: :func:`fsr_resistance`, :func:`fsr_output`,
  :func:`fsr_sensitivity`, :func:`mean_sensitivity`, and the
  :class:`FsrParameters` value object;
* :func:`fit_calibration`: least-squares fit of ``(a, b, c, d)`` with R²,
  RMSE, mean sensitivity ``S_mean``, covariance, correlation and an
  identifiability diagnosis (:class:`FsrFit`);
* :func:`table_2_2_1`: the published calibration table, and
  :func:`table_2_2_1_agreement`, which recomputes its ``S_mean`` column;
* :func:`hysteresis` / :func:`hysteresis_percent` from load/unload branches;
* :func:`derive_bridge_constants` (sympy), :func:`bridge_constants` and
  :func:`implied_bridge`: ``c`` and ``d`` from the circuit and back;
* :func:`fsr_current_density` against the 1 mA/cm² limit of the datasheet.

The exact non-identifiability of the output law
-------------------------------------------------
For any ``Rw > 0`` the identity

.. math:: \\frac{c}{R_w + R} = \\frac{c}{R_w} - \\frac{c}{R_w + R_w^2/R}

shows that ``(a, b, c, d)`` and its *mirror*
``(-a, 2 log10(Rw) - b, -c, d - c/Rw)`` give **identical** ``Vout(F)`` for
every force: the mirror replaces the FSR by the fictitious resistance
``Rw²/R_FSR``, which rises with force.  The sign of ``a`` (whether the
resistance falls or rises with force) therefore cannot be identified from
``Vout(F)`` alone, whatever the data.  This is why five of the eight rows
of Table 2.2.1 have ``a < 0`` and three have ``a > 0`` with equally good
fits: the ``a > 0`` rows are the mirrors of physically meaningful
``a < 0`` parameter sets (see :meth:`FsrParameters.mirrored` and
:meth:`FsrParameters.physical`).  Only the prior knowledge that an FSR's
resistance falls with force (``constrain_a_negative=True``) resolves it.
Within one sign the model can still be locally ill-conditioned, e.g. when
``R_FSR >> Rw`` over the whole range (then ``c/(Rw + R) ≈ c·10^-b·F^-a`` and
``b`` and ``c`` merge into one parameter); :func:`fit_calibration` reports
the condition number and the parameter correlations for that.

Definition of ``S_mean``
------------------------
``S_mean`` is the mean of the local sensitivity ``dVout/dF`` over the force
range ``[F_low, F_high]`` (uniform weight in force), which by the fundamental
theorem of calculus equals the secant slope
``(Vout(F_high) - Vout(F_low)) / (F_high - F_low)``.  The thesis does not
state its definition; Table 2.2.1 is fitted over 0.2-8 N, so the table is
compared over that range (see :func:`table_2_2_1_agreement` for how well the
published column is reproduced: three of eight rows within the rounding of
the published figures, one 2.7 % off, three 7-8 % off and one 34 % off).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from circuitlab.errors import AnalysisError, warn_numerical

__all__ = [
    "DEFAULT_RW",
    "TABLE_2_2_1_FORCE_RANGE",
    "FSR400_ACTIVE_DIAMETER_M",
    "FSR402_ACTIVE_DIAMETER_M",
    "FSR400_ACTIVE_AREA_M2",
    "FSR402_ACTIVE_AREA_M2",
    "FSR_MAX_CURRENT_DENSITY_MA_PER_CM2",
    "FsrParameters",
    "FsrFit",
    "FsrCalibrationRow",
    "TableAgreement",
    "HysteresisResult",
    "BridgeDerivation",
    "BridgeInference",
    "fsr_resistance",
    "fsr_output",
    "fsr_sensitivity",
    "mean_sensitivity",
    "mirror_parameters",
    "fit_calibration",
    "table_2_2_1",
    "table_2_2_1_agreement",
    "hysteresis",
    "hysteresis_percent",
    "derive_bridge_constants",
    "bridge_constants",
    "bridge_output",
    "implied_bridge",
    "fsr_current_density",
]

#: Nominal bridge resistance of the thesis, Ω (§2.3.2).
DEFAULT_RW = 2200.0
#: Force range of the calibration in Table 2.2.1, N.
TABLE_2_2_1_FORCE_RANGE = (0.2, 8.0)
#: Diameter of the circular active area of an Interlink FSR 400, m.
FSR400_ACTIVE_DIAMETER_M = 5.08e-3
#: Diameter of the circular active area of an Interlink FSR 402, m.
FSR402_ACTIVE_DIAMETER_M = 14.68e-3
#: Active area of an FSR 400, m² (π·d²/4 ≈ 2.03e-5 m² = 0.203 cm²).
FSR400_ACTIVE_AREA_M2 = math.pi * FSR400_ACTIVE_DIAMETER_M**2 / 4.0
#: Active area of an FSR 402, m² (≈ 1.69e-4 m² = 1.69 cm²).
FSR402_ACTIVE_AREA_M2 = math.pi * FSR402_ACTIVE_DIAMETER_M**2 / 4.0
#: Datasheet maximum current, "1 mA/cm² of applied force" (thesis Table 3.1).
FSR_MAX_CURRENT_DENSITY_MA_PER_CM2 = 1.0

_LN10 = math.log(10.0)
_EXPONENT_LIMIT = 300.0  # keeps 10**x finite in float64
Topology = Literal["fsr_top", "fsr_bottom"]
_TOPOLOGIES = ("fsr_top", "fsr_bottom")


# ---------------------------------------------------------------------------
# The two laws
# ---------------------------------------------------------------------------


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
    """Local sensitivity ``dVout/dF`` in V/N.

    ``dVout/dF = −c·a·R/(F·(Rw + R)²)`` with ``R = R_FSR(F)``; ``d`` does
    not enter (kept in the signature for symmetry with :func:`fsr_output`).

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
        ``dVout/dF`` in V/N, the shape of ``force``.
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

    Returns ``(−a, 2·log10(Rw) − b, −c, d − c/Rw)``; see the module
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


# ---------------------------------------------------------------------------
# Calibration fit
# ---------------------------------------------------------------------------

_PARAMETER_NAMES = ("a", "b", "c", "d")


@dataclass(frozen=True)
class FsrFit:
    """Result of :func:`fit_calibration`.

    Attributes
    ----------
    parameters
        Fitted :class:`FsrParameters` (the selected sign of ``a``, see
        :func:`fit_calibration`).
    r_squared
        Coefficient of determination ``1 − SSE/SST``.
    rmse
        Root-mean-square error in V with Matlab's Curve Fitting Toolbox
        convention (the thesis used that tool): ``sqrt(SSE/(n − 4))``.
    rms_residual
        ``sqrt(SSE/n)`` in V.
    s_mean
        Mean sensitivity in V/N of the fitted curve over the fitted force
        range ``force_range`` (secant slope, see :func:`mean_sensitivity`).
    force_range
        ``(min(force), max(force))`` of the data, N.
    covariance
        4×4 parameter covariance ``s²·(JᵀJ)⁺`` in the order (a, b, c, d),
        ``s² = SSE/(n − 4)``.
    correlation
        4×4 correlation matrix derived from ``covariance``.
    condition_number
        Condition number of the Jacobian with columns scaled to unit norm.
    rmse_negative_a, rmse_positive_a
        Best RMSE found by independent multi-start fits restricted to
        ``a < 0`` and to ``a > 0`` (``nan`` if a side failed).
    sign_ambiguous
        Whether both signs of ``a`` fit equally well (relative RMSE
        difference below ``sign_tolerance``).
    locally_identifiable
        Whether the selected fit is well conditioned (condition number and
        all |correlations| below the thresholds).
    identifiable
        ``locally_identifiable and (constrained or not sign_ambiguous)``.
    constrained
        Whether ``constrain_a_negative`` was requested.
    diagnosis
        One paragraph explaining the two flags with the numbers.
    force, vout
        The data that were fitted (sorted as given).
    """

    parameters: FsrParameters
    r_squared: float
    rmse: float
    rms_residual: float
    s_mean: float
    force_range: tuple[float, float]
    covariance: np.ndarray = field(repr=False)
    correlation: np.ndarray = field(repr=False)
    condition_number: float
    rmse_negative_a: float
    rmse_positive_a: float
    sign_ambiguous: bool
    locally_identifiable: bool
    identifiable: bool
    constrained: bool
    diagnosis: str = field(repr=False)
    force: np.ndarray = field(repr=False)
    vout: np.ndarray = field(repr=False)

    @property
    def a(self) -> float:
        """Fitted exponent ``a`` of the FSR law (``parameters.a``)."""
        return self.parameters.a

    @property
    def b(self) -> float:
        """Fitted constant ``b`` of the FSR law, log10(Ω) (``parameters.b``)."""
        return self.parameters.b

    @property
    def c(self) -> float:
        """Fitted bridge constant ``c``, V·Ω (``parameters.c``)."""
        return self.parameters.c

    @property
    def d(self) -> float:
        """Fitted offset ``d``, V (``parameters.d``)."""
        return self.parameters.d

    @property
    def standard_errors(self) -> np.ndarray:
        """Standard errors of (a, b, c, d) from ``covariance``."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    @property
    def residuals(self) -> np.ndarray:
        """``vout − fitted`` in V."""
        return self.vout - self.parameters.vout(self.force)

    def predict(self, force: Any) -> np.ndarray:
        """Fitted ``Vout`` at ``force`` (N)."""
        return self.parameters.vout(force)

    def to_csv(self, path: str) -> None:
        """Write data, fitted curve and residuals as CSV, parameters in ``#`` header lines."""
        from circuitlab.io.files import atomic_write_text

        p = self.parameters
        lines = [
            f"# a={p.a!r} b={p.b!r} c={p.c!r} d={p.d!r} rw={p.rw!r}",
            f"# r_squared={self.r_squared!r} rmse_V={self.rmse!r} s_mean_V_per_N={self.s_mean!r}",
            f"# identifiable={self.identifiable} sign_ambiguous={self.sign_ambiguous} "
            f"locally_identifiable={self.locally_identifiable}",
            "force_N,vout_V,fitted_V,residual_V",
        ]
        fitted = p.vout(self.force)
        for f_value, v_value, fit_value in zip(self.force.tolist(), self.vout.tolist(), fitted.tolist()):
            lines.append(f"{f_value!r},{v_value!r},{fit_value!r},{v_value - fit_value!r}")
        atomic_write_text(path, "\n".join(lines) + "\n")

    def plot(self, ax: Any = None) -> Any:
        """Plot data and fitted curve (and the mirror, which coincides) on ``ax``."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        grid = np.geomspace(self.force_range[0], self.force_range[1], 200)
        ax.plot(self.force, self.vout, ".", label="data")
        ax.plot(grid, self.predict(grid), "-", label=f"fit a={self.a:.3g}, R²={self.r_squared:.4f}")
        ax.set_xlabel("force (N)")
        ax.set_ylabel("Vout (V)")
        ax.legend()
        return ax


def _model(params: np.ndarray, log_force: np.ndarray, rw: float) -> np.ndarray:
    a, b, c, d = params
    return c / (rw + _resistance(log_force, a, b)) - d


def _jacobian(params: np.ndarray, log_force: np.ndarray, rw: float) -> np.ndarray:
    a, b, c, _ = params
    resistance = _resistance(log_force, a, b)
    g = 1.0 / (rw + resistance)
    common = -c * g * g * resistance * _LN10
    return np.column_stack([common * log_force, common, g, -np.ones_like(g)])


def _grid_starts(
    log_force: np.ndarray, vout: np.ndarray, rw: float, sign: float, a_values: Sequence[float]
) -> list[np.ndarray]:
    """Best (b, c, d) for each a of ``a_values`` by a grid over b and linear least squares."""
    if log_force.size > 200:
        index = np.linspace(0, log_force.size - 1, 200).round().astype(int)
        log_force, vout = log_force[index], vout[index]
    a_grid = sign * np.asarray(a_values, dtype=float)
    b_grid = np.linspace(-3.0, 9.0, 97)
    exponent = a_grid[:, None, None] * log_force[None, None, :] + b_grid[None, :, None]
    g = 1.0 / (rw + np.power(10.0, np.clip(exponent, -_EXPONENT_LIMIT, _EXPONENT_LIMIT)))
    g_mean = g.mean(axis=-1, keepdims=True)
    v_mean = vout.mean()
    g_centered = g - g_mean
    variance = (g_centered**2).sum(axis=-1)
    covariance = (g_centered * (vout - v_mean)).sum(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.where(variance > 0, covariance / variance, 0.0)
    d = c * g_mean[..., 0] - v_mean
    sse = ((c[..., None] * g - d[..., None] - vout) ** 2).sum(axis=-1)
    sse = np.where(variance > 1e-300, sse, np.inf)
    interior, edge = [], []
    for i in range(a_grid.size):
        j = int(np.argmin(sse[i]))
        if np.isfinite(sse[i, j]) and c[i, j] != 0.0:
            start = np.array([a_grid[i], b_grid[j], c[i, j], d[i, j]])
            # A best b on the edge of the grid is a degenerate regime (R >> Rw or
            # R << Rw everywhere, where b and c merge); such starts are slow and
            # only used when nothing better exists.
            (edge if j in (0, b_grid.size - 1) else interior).append(start)
    return interior if interior else edge


def _fit_side(
    log_force: np.ndarray,
    vout: np.ndarray,
    rw: float,
    sign: float,
    extra_start: np.ndarray | None,
) -> tuple[np.ndarray | None, float]:
    """Multi-start least squares restricted to sign(a) == sign; returns (params, sse)."""
    from scipy.optimize import least_squares

    starts = _grid_starts(log_force, vout, rw, sign, (0.25, 0.5, 0.8, 1.2, 1.7, 2.5, 3.5))
    if extra_start is not None:
        starts.append(extra_start)
    tiny = 1e-6
    if sign < 0:
        bounds = ([-np.inf, -np.inf, -np.inf, -np.inf], [-tiny, np.inf, np.inf, np.inf])
    else:
        bounds = ([tiny, -np.inf, -np.inf, -np.inf], [np.inf, np.inf, np.inf, np.inf])
    best: np.ndarray | None = None
    best_sse = np.inf
    for start in starts:
        x0 = np.array(start, dtype=float)
        x0[0] = sign * max(abs(x0[0]), 2 * tiny)
        scale = np.array([1.0, 1.0, max(abs(x0[2]), 1e-12), max(abs(x0[3]), 1e-3)])
        try:
            result = least_squares(
                lambda p: _model(p, log_force, rw) - vout,
                x0,
                jac=lambda p: _jacobian(p, log_force, rw),
                bounds=bounds,
                x_scale=scale,
                method="trf",
                xtol=1e-14,
                ftol=1e-14,
                gtol=1e-14,
                max_nfev=1000,
            )
        except (ValueError, FloatingPointError):
            continue
        sse = float(np.sum(result.fun**2))
        if np.isfinite(sse) and sse < best_sse:
            best, best_sse = result.x, sse
    return best, best_sse


def fit_calibration(
    force: Any,
    vout: Any,
    *,
    rw: float = DEFAULT_RW,
    constrain_a_negative: bool = False,
    initial: Sequence[float] | None = None,
    correlation_threshold: float = 0.99,
    condition_threshold: float = 1e8,
    sign_tolerance: float = 1e-3,
) -> FsrFit:
    """Fit ``Vout = c/(Rw + 10**(a·log10(F) + b)) − d`` to calibration data.

    The fit is run twice, from several starts each: once with ``a < 0`` and
    once with ``a > 0`` (``scipy.optimize.least_squares``, trust-region
    reflective, analytic Jacobian, ``c`` scaled by its magnitude).  Starts
    come from a grid over ``b`` for fixed values of ``a`` with ``c`` and ``d``
    solved by linear least squares (the model is linear in them).

    Selection: with ``constrain_a_negative=True`` the ``a < 0`` fit is
    returned.  Otherwise the fit with the lower RMSE is returned; when the
    two are equal within ``sign_tolerance`` (always the case up to optimizer
    accuracy, because of the exact mirror identity in the module docstring)
    the physical ``a < 0`` fit is returned and the ambiguity is reported.

    Parameters
    ----------
    force, vout
        1-D arrays of equal length: force in N (> 0) and output in V.
        At least 5 points and 4 distinct forces.
    rw
        Bridge resistance in Ω (not fitted).
    constrain_a_negative
        Impose ``a < 0`` (resistance falling with force).
    initial
        Optional extra start ``(a, b, c, d)``; used on the side of its sign.
    correlation_threshold
        |correlation| above which two parameters are called confounded.
    condition_threshold
        Condition number of the column-scaled Jacobian above which the fit
        is called locally non-identifiable.
    sign_tolerance
        Relative RMSE difference below which both signs of ``a`` are
        considered to fit equally well.

    Returns
    -------
    FsrFit

    Warns
    -----
    NumericalWarning
        When the fit is not identifiable (``identifiable`` is False).

    Examples
    --------
    >>> import numpy as np, warnings
    >>> true = FsrParameters(-1.585, 4.267, -8542.0, -3.722)
    >>> force = np.linspace(0.2, 8.0, 60)
    >>> fit = fit_calibration(force, true.vout(force), constrain_a_negative=True)
    >>> round(fit.a, 6), round(fit.r_squared, 9), fit.identifiable
    (-1.585, 1.0, True)
    """
    rw = _check_rw(rw)
    force_array = np.asarray(force, dtype=float).ravel()
    vout_array = np.asarray(vout, dtype=float).ravel()
    if force_array.shape != vout_array.shape:
        raise AnalysisError(
            f"force and vout must have the same length, got {force_array.size} and {vout_array.size}"
        )
    if force_array.size < 5:
        raise AnalysisError(f"need at least 5 calibration points to fit 4 parameters, got {force_array.size}")
    if not np.all(np.isfinite(vout_array)):
        raise AnalysisError("vout contains non-finite values")
    _as_force(force_array)
    if np.unique(force_array).size < 4:
        raise AnalysisError("need at least 4 distinct forces to fit 4 parameters")
    if np.ptp(vout_array) == 0.0:
        raise AnalysisError("vout is constant: nothing to fit")
    for name, value in (
        ("correlation_threshold", correlation_threshold),
        ("condition_threshold", condition_threshold),
        ("sign_tolerance", sign_tolerance),
    ):
        if not (math.isfinite(value) and value > 0):
            raise AnalysisError(f"{name} must be a finite number > 0, got {value!r}")
    extra_start = None
    if initial is not None:
        extra_start = np.asarray(initial, dtype=float)
        if extra_start.shape != (4,) or not np.all(np.isfinite(extra_start)) or extra_start[0] == 0.0:
            raise AnalysisError("initial must be four finite numbers (a, b, c, d) with a != 0")

    log_force = np.log10(force_array)
    negative, sse_negative = _fit_side(
        log_force, vout_array, rw, -1.0, extra_start if extra_start is not None and extra_start[0] < 0 else None
    )
    positive, sse_positive = _fit_side(
        log_force, vout_array, rw, +1.0, extra_start if extra_start is not None and extra_start[0] > 0 else None
    )
    n = force_array.size
    dof = n - 4
    rmse_negative = math.sqrt(sse_negative / dof) if np.isfinite(sse_negative) else math.nan
    rmse_positive = math.sqrt(sse_positive / dof) if np.isfinite(sse_positive) else math.nan
    if negative is None and positive is None:
        raise AnalysisError("the FSR calibration fit did not converge from any start")
    if np.isfinite(rmse_negative) and np.isfinite(rmse_positive):
        reference = max(min(rmse_negative, rmse_positive), 1e-300)
        relative_gap = abs(rmse_negative - rmse_positive) / reference
        sign_ambiguous = bool(relative_gap <= sign_tolerance or max(rmse_negative, rmse_positive) < 1e-12)
    else:
        relative_gap = math.nan
        sign_ambiguous = False

    if constrain_a_negative:
        if negative is None:
            raise AnalysisError("the FSR calibration fit with a < 0 did not converge from any start")
        chosen = negative
    elif sign_ambiguous or positive is None:
        chosen = negative if negative is not None else positive
    elif negative is None:
        chosen = positive
    else:
        chosen = negative if sse_negative <= sse_positive else positive
    assert chosen is not None

    parameters = FsrParameters(*(float(x) for x in chosen), rw=rw)
    residuals = vout_array - _model(chosen, log_force, rw)
    sse = float(np.sum(residuals**2))
    sst = float(np.sum((vout_array - vout_array.mean()) ** 2))
    r_squared = 1.0 - sse / sst
    rmse = math.sqrt(sse / dof)
    jacobian = _jacobian(chosen, log_force, rw)
    norms = np.linalg.norm(jacobian, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    singular_values = np.linalg.svd(jacobian / norms, compute_uv=False)
    condition = float(singular_values[0] / singular_values[-1]) if singular_values[-1] > 0 else math.inf
    covariance = (sse / dof) * np.linalg.pinv(jacobian.T @ jacobian, rcond=1e-15)
    sigma = np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    with np.errstate(divide="ignore", invalid="ignore"):
        correlation = covariance / np.outer(sigma, sigma)
    correlation = np.where(np.isfinite(correlation), correlation, 0.0)
    np.fill_diagonal(correlation, 1.0)
    off_diagonal = np.abs(correlation - np.eye(4))
    i, j = np.unravel_index(int(np.argmax(off_diagonal)), off_diagonal.shape)
    max_correlation = float(off_diagonal[i, j])
    locally_identifiable = bool(condition < condition_threshold and max_correlation <= correlation_threshold)
    identifiable = bool(locally_identifiable and (constrain_a_negative or not sign_ambiguous))

    mirror = parameters.mirrored()
    parts = []
    if sign_ambiguous:
        parts.append(
            f"sign of a not identifiable from Vout(F): best a<0 fit RMSE {rmse_negative:.6g} V, "
            f"best a>0 fit RMSE {rmse_positive:.6g} V (relative difference {relative_gap:.2g}); "
            f"the mirror (a, b, c, d) = ({mirror.a:.6g}, {mirror.b:.6g}, {mirror.c:.6g}, {mirror.d:.6g}) "
            "gives the identical curve (R -> Rw^2/R)"
            + (
                "; a<0 imposed as requested"
                if constrain_a_negative
                else "; returned the physical a<0 fit, pass constrain_a_negative=True to make this explicit"
            )
        )
    else:
        parts.append(
            f"sign of a resolved by the data: RMSE a<0 {rmse_negative:.6g} V vs a>0 {rmse_positive:.6g} V"
            + (" (a<0 imposed)" if constrain_a_negative else "")
        )
    if locally_identifiable:
        parts.append(
            f"locally identifiable: condition number {condition:.3g}, max |correlation| "
            f"{max_correlation:.4f} ({_PARAMETER_NAMES[i]}, {_PARAMETER_NAMES[j]})"
        )
    else:
        parts.append(
            f"locally NOT identifiable: condition number {condition:.3g} (limit {condition_threshold:.3g}), "
            f"max |correlation| {max_correlation:.6f} between {_PARAMETER_NAMES[i]} and "
            f"{_PARAMETER_NAMES[j]} (limit {correlation_threshold})"
        )
    diagnosis = "; ".join(parts) + "."
    if not identifiable:
        reasons = []
        if sign_ambiguous and not constrain_a_negative:
            reasons.append(parts[0])
        if not locally_identifiable:
            reasons.append(parts[-1])
        warn_numerical("FSR calibration fit is not identifiable because " + "; ".join(reasons) + ".")

    return FsrFit(
        parameters=parameters,
        r_squared=float(r_squared),
        rmse=float(rmse),
        rms_residual=float(math.sqrt(sse / n)),
        s_mean=parameters.s_mean((float(force_array.min()), float(force_array.max()))),
        force_range=(float(force_array.min()), float(force_array.max())),
        covariance=covariance,
        correlation=correlation,
        condition_number=condition,
        rmse_negative_a=float(rmse_negative),
        rmse_positive_a=float(rmse_positive),
        sign_ambiguous=sign_ambiguous,
        locally_identifiable=locally_identifiable,
        identifiable=identifiable,
        constrained=bool(constrain_a_negative),
        diagnosis=diagnosis,
        force=force_array.copy(),
        vout=vout_array.copy(),
    )


# ---------------------------------------------------------------------------
# Published calibration table
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class FsrCalibrationRow:
    """One row of thesis Table 2.2.1 (range 0.2-8 N), as published."""

    object: str
    sensor: str
    a: float
    b: float
    c: float
    d: float
    r_squared: float
    rmse: float
    s_mean: float

    def parameters(self, *, rw: float = DEFAULT_RW) -> FsrParameters:
        """The row's (a, b, c, d) as :class:`FsrParameters`."""
        return FsrParameters(self.a, self.b, self.c, self.d, rw=rw)


_TABLE_2_2_1 = (
    ("tripod (human)", "thumb", -1.585, 4.267, -8542.0, -3.722, 0.9979, 0.0648, -0.37),
    ("tripod (human)", "index", -0.962, 4.211, -10760.0, -3.834, 0.9965, 0.064, -0.32),
    ("tripod (human)", "middle", -1.093, 3.725, -8591.0, -4.077, 0.999, 0.038, -0.40),
    ("tripod (robotic)", "thumb", 1.591, 2.5, 8155.0, -0.242, 0.9992, 0.0415, -0.37),
    ("tripod (robotic)", "index", 1.539, 1.538, 14110.0, 2.502, 0.9992, 0.0174, -0.17),
    ("tripod (robotic)", "middle", 1.528, 2.846, 4258.0, -1.941, 0.9937, 0.0693, -0.23),
    ("bipod", "thumb", 1.343, 1.692, 14250.0, 2.566, 0.9964, 0.0474, -0.22),
    ("bipod", "index", -2.691, 4.917, -5426.0, -3.901, 0.9991, 0.0335, -0.27),
)


def table_2_2_1() -> tuple[FsrCalibrationRow, ...]:
    """Rows of thesis Table 2.2.1 "Results of static calibration of all the instrumented objects".

    Published reference data (a, b, c, d, R², RMSE in V, S_mean in V/N),
    fitted by the thesis over 0.2-8 N with ``Rw = 2.2 kΩ``.

    Examples
    --------
    >>> rows = table_2_2_1()
    >>> len(rows), rows[0].sensor, rows[0].s_mean
    (8, 'thumb', -0.37)
    """
    return tuple(FsrCalibrationRow(*row) for row in _TABLE_2_2_1)


@dataclass(frozen=True)
class TableAgreement:
    """Recomputed figures of one Table 2.2.1 row (see :func:`table_2_2_1_agreement`).

    Attributes
    ----------
    row
        The published row.
    s_mean
        ``S_mean`` recomputed from the row's (a, b, c, d), V/N.
    absolute_error, relative_error
        ``s_mean − row.s_mean`` and that divided by ``|row.s_mean|``.
    vout_low, vout_high
        ``Vout`` at the ends of the force range, V.
    falls_with_force
        ``dVout/dF < 0`` on a dense grid over the range.
    vout_low_in_band
        ``3.7 <= Vout(F_low) <= 3.9`` V (the brief's statement, read strictly).
    physical
        The row's parameters with ``a < 0`` (the mirror of rows with a > 0).
    """

    row: FsrCalibrationRow
    s_mean: float
    absolute_error: float
    relative_error: float
    vout_low: float
    vout_high: float
    falls_with_force: bool
    vout_low_in_band: bool
    physical: FsrParameters


def table_2_2_1_agreement(
    *, rw: float = DEFAULT_RW, force_range: tuple[float, float] = TABLE_2_2_1_FORCE_RANGE
) -> tuple[TableAgreement, ...]:
    """Recompute ``S_mean`` and ``Vout`` at the range ends for every row of Table 2.2.1.

    Measured agreement (Rw = 2.2 kΩ, 0.2-8 N, computed vs published V/N):
    tripod-human thumb −0.3750 vs −0.37, tripod-robotic thumb −0.3736 vs
    −0.37 and bipod thumb −0.2200 vs −0.22 agree within the rounding of the
    published figures (±0.005 for the 2-digit S_mean, ±0.0004 from rounding
    a, b, d to 3 decimals and c to units); bipod index −0.2774 vs −0.27 is
    0.0074 (2.7 %) off; tripod-human index −0.2961 vs −0.32, tripod-human
    middle −0.3676 vs −0.40 and tripod-robotic middle −0.2129 vs −0.23 are
    7-8 % off; tripod-robotic index −0.2275 vs −0.17 is 34 % off.  Those
    discrepancies are not explained by rounding; the thesis' definition of
    S_mean is not stated and no single alternative tried (log-spaced mean of
    dV/dF, secant from F = 0, other ranges, least-squares slope) reproduces
    all rows either.

    Parameters
    ----------
    rw
        Bridge resistance in Ω (default 2.2 kΩ, the thesis value).
    force_range
        ``(F_low, F_high)`` in N (default 0.2-8 N).

    Returns
    -------
    tuple of TableAgreement
        One per row, in table order.
    """
    rows = []
    low, high = force_range
    grid = np.geomspace(low, high, 2001)
    for row in table_2_2_1():
        params = row.parameters(rw=rw)
        s_mean = params.s_mean(force_range)
        ends = params.vout(np.array([low, high]))
        rows.append(
            TableAgreement(
                row=row,
                s_mean=s_mean,
                absolute_error=s_mean - row.s_mean,
                relative_error=(s_mean - row.s_mean) / abs(row.s_mean),
                vout_low=float(ends[0]),
                vout_high=float(ends[1]),
                falls_with_force=bool(np.all(params.sensitivity(grid) < 0.0)),
                vout_low_in_band=bool(3.7 <= ends[0] <= 3.9),
                physical=params.physical(),
            )
        )
    return tuple(rows)


# ---------------------------------------------------------------------------
# Hysteresis
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class HysteresisResult:
    """Result of :func:`hysteresis`.

    Attributes
    ----------
    percent
        ``100 · max_difference / full_scale``.
    max_difference
        Maximum ``|Vout_load(F) − Vout_unload(F)|`` over the overlapping
        force range, V.
    force_at_max
        Force where the maximum occurs, N.
    full_scale
        ``max − min`` of ``Vout`` over the whole cycle (both branches), V.
    overlap
        Force range common to both branches, N.
    """

    percent: float
    max_difference: float
    force_at_max: float
    full_scale: float
    overlap: tuple[float, float]


def _branch(force: Any, vout: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    force_array = np.asarray(force, dtype=float).ravel()
    vout_array = np.asarray(vout, dtype=float).ravel()
    if force_array.shape != vout_array.shape:
        raise AnalysisError(f"{name}: force and vout must have the same length")
    if force_array.size < 2:
        raise AnalysisError(f"{name}: need at least 2 points")
    if not (np.all(np.isfinite(force_array)) and np.all(np.isfinite(vout_array))):
        raise AnalysisError(f"{name}: non-finite values")
    unique, inverse = np.unique(force_array, return_inverse=True)
    if unique.size < 2:
        raise AnalysisError(f"{name}: need at least 2 distinct forces")
    averaged = np.bincount(inverse, weights=vout_array) / np.bincount(inverse)
    return unique, averaged


def hysteresis(force_load: Any, vout_load: Any, force_unload: Any, vout_unload: Any) -> HysteresisResult:
    """Hysteresis of a load/unload cycle as % of full-scale output (thesis §2.3.3).

    Each branch is sorted by force (samples at equal force are averaged) and
    linearly interpolated.  The difference of two piecewise-linear functions
    is piecewise linear with breakpoints at the union of both branches'
    forces, so its maximum over the overlapping force range is found
    exactly by evaluating there.  Full scale is ``max − min`` of all
    ``Vout`` samples of the cycle.  For several cycles, call once per cycle.

    Parameters
    ----------
    force_load, vout_load
        Loading branch: force (N) and output (V), any order.
    force_unload, vout_unload
        Unloading branch.

    Returns
    -------
    HysteresisResult

    Examples
    --------
    >>> import numpy as np
    >>> f = np.linspace(0.0, 10.0, 11)
    >>> result = hysteresis(f, 4 - 0.3 * f + 0.1 * np.sin(np.pi * f / 10),
    ...                     f, 4 - 0.3 * f - 0.1 * np.sin(np.pi * f / 10))
    >>> round(result.percent, 6)  # 0.2 V of a 3.0 V span
    6.666667
    """
    load_force, load_vout = _branch(force_load, vout_load, "loading branch")
    unload_force, unload_vout = _branch(force_unload, vout_unload, "unloading branch")
    low = max(load_force[0], unload_force[0])
    high = min(load_force[-1], unload_force[-1])
    if not low < high:
        raise AnalysisError("loading and unloading branches do not overlap in force")
    grid = np.union1d(load_force, unload_force)
    grid = np.union1d(grid[(grid >= low) & (grid <= high)], [low, high])
    difference = np.abs(np.interp(grid, load_force, load_vout) - np.interp(grid, unload_force, unload_vout))
    index = int(np.argmax(difference))
    all_vout = np.concatenate([np.asarray(vout_load, dtype=float).ravel(), np.asarray(vout_unload, dtype=float).ravel()])
    full_scale = float(all_vout.max() - all_vout.min())
    if full_scale <= 0.0:
        raise AnalysisError("the cycle has zero full-scale output: hysteresis is undefined")
    return HysteresisResult(
        percent=float(100.0 * difference[index] / full_scale),
        max_difference=float(difference[index]),
        force_at_max=float(grid[index]),
        full_scale=full_scale,
        overlap=(float(low), float(high)),
    )


def hysteresis_percent(force_load: Any, vout_load: Any, force_unload: Any, vout_unload: Any) -> float:
    """``hysteresis(...).percent``: max |ΔVout| at equal F as % of full-scale output.

    Parameters
    ----------
    force_load, vout_load
        Loading branch: force (N) and output (V), any order.
    force_unload, vout_unload
        Unloading branch.

    Returns
    -------
    float
        Hysteresis in percent (see :func:`hysteresis`).
    """
    return hysteresis(force_load, vout_load, force_unload, vout_unload).percent


# ---------------------------------------------------------------------------
# c and d from the circuit
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class BridgeDerivation:
    """Symbolic result of :func:`derive_bridge_constants` (sympy expressions).

    Attributes
    ----------
    topology
        ``"fsr_top"`` or ``"fsr_bottom"``.
    vout
        ``Vout`` as a function of the symbols (before identification).
    c, d
        Expressions with ``vout == c/(Rw + R_FSR) − d`` identically.
    symbols
        Name -> sympy symbol: ``Vs`` supply, ``G`` amplifier gain, ``Rw``,
        ``R_FSR``, ``R_ref_top``, ``R_ref_bottom`` (reference half-bridge),
        ``V_offset`` (voltage at the amplifier's reference pin, added to
        the output).
    """

    topology: str
    vout: Any
    c: Any
    d: Any
    symbols: dict[str, Any]


@functools.lru_cache(maxsize=None)
def derive_bridge_constants(topology: Topology = "fsr_top") -> BridgeDerivation:
    """Derive ``c`` and ``d`` of eq. 2.2 from the bridge equations with sympy.

    Circuit (assumed; the thesis' Fig. 2.9 is not in the text): supply
    ``Vs`` across two half-bridges.  FSR half-bridge: FSR and ``Rw`` in
    series; ``"fsr_top"`` puts the FSR between ``Vs`` and the sense node
    (Rw to ground), ``"fsr_bottom"`` puts it between the sense node and
    ground.  Reference half-bridge: ``R_ref_top`` from ``Vs``,
    ``R_ref_bottom`` to ground (both ``Rw`` in the thesis).  An ideal
    difference amplifier of gain ``G`` (no bridge loading) gives
    ``Vout = G·(V_ref − V_fsr) + V_offset``.

    Kirchhoff's current law at the two nodes is solved symbolically, then
    ``d = −lim_{R_FSR→∞} Vout`` and ``c = (Vout + d)·(Rw + R_FSR)``, which
    is verified to be independent of ``R_FSR`` (that is the proof that the
    circuit has the form ``c/(Rw + R_FSR) − d``).  Results, with
    ``k = R_ref_bottom/(R_ref_top + R_ref_bottom)`` (1/2 for equal arms):

    * ``fsr_top``:    ``c = −G·Vs·Rw``, ``d = −G·k·Vs − V_offset``
      (Vout falls as the FSR resistance falls, i.e. with force);
    * ``fsr_bottom``: ``c = +G·Vs·Rw``, ``d = G·(1 − k)·Vs − V_offset``
      (Vout rises with force).

    Returns
    -------
    BridgeDerivation
    """
    if topology not in _TOPOLOGIES:
        raise AnalysisError(f"unknown bridge topology {topology!r}; expected one of {_TOPOLOGIES}")
    import sympy as sp

    vs, gain, rw, r_fsr = sp.symbols("Vs G Rw R_FSR", positive=True)
    r_ref_top, r_ref_bottom = sp.symbols("R_ref_top R_ref_bottom", positive=True)
    v_offset = sp.Symbol("V_offset", real=True)
    v_sense, v_ref = sp.symbols("v_sense v_ref")
    top, bottom = (r_fsr, rw) if topology == "fsr_top" else (rw, r_fsr)
    equations = [
        sp.Eq((vs - v_sense) / top - v_sense / bottom, 0),
        sp.Eq((vs - v_ref) / r_ref_top - v_ref / r_ref_bottom, 0),
    ]
    solution = sp.solve(equations, [v_sense, v_ref], dict=True)[0]
    vout = sp.simplify(gain * (solution[v_ref] - solution[v_sense]) + v_offset)
    d = sp.simplify(-sp.limit(vout, r_fsr, sp.oo))
    c = sp.simplify(sp.cancel((vout + d) * (rw + r_fsr)))
    if sp.simplify(sp.diff(c, r_fsr)) != 0 or sp.simplify(vout - (c / (rw + r_fsr) - d)) != 0:
        raise AnalysisError(f"bridge output of topology {topology!r} is not of the form c/(Rw + R) - d")
    symbols = {
        "Vs": vs,
        "G": gain,
        "Rw": rw,
        "R_FSR": r_fsr,
        "R_ref_top": r_ref_top,
        "R_ref_bottom": r_ref_bottom,
        "V_offset": v_offset,
    }
    return BridgeDerivation(topology=topology, vout=vout, c=c, d=d, symbols=symbols)


@functools.lru_cache(maxsize=None)
def _bridge_functions(topology: str) -> tuple[Any, Any, Any]:
    import sympy as sp

    derivation = derive_bridge_constants(topology)  # type: ignore[arg-type]
    s = derivation.symbols
    arguments = (s["Vs"], s["G"], s["Rw"], s["R_ref_top"], s["R_ref_bottom"], s["V_offset"])
    c_function = sp.lambdify(arguments, derivation.c, "math")
    d_function = sp.lambdify(arguments, derivation.d, "math")
    vout_function = sp.lambdify(arguments + (s["R_FSR"],), derivation.vout, "numpy")
    return c_function, d_function, vout_function


def _bridge_arguments(
    supply: float, gain: float, rw: float, reference_ratio: float, output_offset: float
) -> tuple[float, ...]:
    rw = _check_rw(rw)
    if not (0.0 < reference_ratio < 1.0):
        raise AnalysisError(f"reference_ratio must be in (0, 1), got {reference_ratio!r}")
    for name, value in (("supply", supply), ("gain", gain), ("output_offset", output_offset)):
        if not math.isfinite(value):
            raise AnalysisError(f"{name} must be finite, got {value!r}")
    return (float(supply), float(gain), rw, 1.0 - reference_ratio, float(reference_ratio), float(output_offset))


def bridge_constants(
    supply: float,
    gain: float,
    rw: float = DEFAULT_RW,
    *,
    topology: Topology = "fsr_top",
    reference_ratio: float = 0.5,
    output_offset: float = 0.0,
) -> tuple[float, float]:
    """``(c, d)`` of eq. 2.2 for a bridge supply, amplifier gain and ``Rw``.

    Evaluates the expressions of :func:`derive_bridge_constants` (see there
    for the topology and the sign convention ``Vout = G·(V_ref − V_fsr)``).

    Parameters
    ----------
    supply
        Bridge supply voltage ``Vs``, V.
    gain
        Differential gain ``G``.
    rw
        Bridge resistance, Ω.
    topology
        ``"fsr_top"`` (FSR between supply and sense node) or ``"fsr_bottom"``.
    reference_ratio
        ``R_ref_bottom/(R_ref_top + R_ref_bottom)`` of the reference
        half-bridge, 0.5 for the thesis' equal arms.
    output_offset
        Voltage at the difference amplifier's reference pin, V.

    Examples
    --------
    >>> c, d = bridge_constants(1.94, 2.0)
    >>> round(c, 6), round(d, 6)
    (-8536.0, -1.94)
    """
    c_function, d_function, _ = _bridge_functions(topology)
    arguments = _bridge_arguments(supply, gain, rw, reference_ratio, output_offset)
    return float(c_function(*arguments)), float(d_function(*arguments))


def bridge_output(
    r_fsr: Any,
    supply: float,
    gain: float,
    rw: float = DEFAULT_RW,
    *,
    topology: Topology = "fsr_top",
    reference_ratio: float = 0.5,
    output_offset: float = 0.0,
) -> np.ndarray:
    """``Vout`` of the bridge and ideal difference amplifier for FSR resistance(s) ``r_fsr`` (Ω).

    Parameters
    ----------
    r_fsr
        FSR resistance(s), Ω; any shape.
    supply
        Bridge supply voltage ``Vs``, V.
    gain
        Differential gain ``G``.
    rw
        Bridge resistance, Ω.
    topology
        ``"fsr_top"`` (FSR between supply and sense node) or ``"fsr_bottom"``.
    reference_ratio
        ``R_ref_bottom/(R_ref_top + R_ref_bottom)`` of the reference half-bridge.
    output_offset
        Voltage at the difference amplifier's reference pin, V.

    Returns
    -------
    numpy.ndarray
        ``Vout`` in V, the shape of ``r_fsr``.
    """
    _, _, vout_function = _bridge_functions(topology)
    arguments = _bridge_arguments(supply, gain, rw, reference_ratio, output_offset)
    r = np.asarray(r_fsr, dtype=float)
    return np.asarray(vout_function(*arguments, r), dtype=float) * np.ones_like(r)


@dataclass(frozen=True)
class BridgeInference:
    """What a fitted (c, d) implies about the circuit (see :func:`implied_bridge`).

    Attributes
    ----------
    physical
        The parameters used (the ``a < 0`` form of the input).
    topology
        ``"fsr_top"`` if the physical ``c < 0`` (Vout falls with force), else
        ``"fsr_bottom"``.
    supply_gain_product
        ``G·Vs = |c|/Rw`` implied by ``c``, V.
    supply
        ``|c|/(Rw·G)`` for the assumed gain, V.
    reference_ratio
        ``k`` that makes ``d`` consistent with no output offset; a passive
        reference half-bridge needs ``0 < k < 1`` and the thesis' equal arms
        give 0.5.
    output_offset
        Offset at the amplifier's reference pin that makes ``d`` consistent
        with equal arms (``k = 0.5``), V.
    equal_arm_d
        The ``d`` an equal-arm bridge without offset would have, V.
    """

    physical: FsrParameters
    topology: str
    gain: float
    supply_gain_product: float
    supply: float
    reference_ratio: float
    output_offset: float
    equal_arm_d: float


def implied_bridge(parameters: FsrParameters, *, gain: float = 2.0) -> BridgeInference:
    """Infer supply, reference ratio and output offset from fitted ``(c, d)``.

    Rows with ``a > 0`` are first replaced by their exact mirror (the
    physical ``a < 0`` form, see the module docstring), so that ``c`` and
    ``d`` refer to the real FSR.  Then ``c = ∓G·Vs·Rw`` gives ``G·Vs`` and
    the topology, and ``d`` is explained either by a reference ratio ``k``
    or, with equal arms, by an output offset.

    Parameters
    ----------
    parameters
        Fitted :class:`FsrParameters` (either sign of ``a``).
    gain
        Difference-amplifier gain ``G`` assumed, to split ``G·Vs``.

    Returns
    -------
    BridgeInference

    Examples
    --------
    Row "tripod (human), thumb" of Table 2.2.1 (c = −8542, d = −3.722):

    >>> row = table_2_2_1()[0]
    >>> inference = implied_bridge(row.parameters(), gain=2.0)
    >>> inference.topology, round(inference.supply, 3), round(inference.reference_ratio, 3)
    ('fsr_top', 1.941, 0.959)
    """
    if not (math.isfinite(gain) and gain > 0):
        raise AnalysisError(f"gain must be a finite number > 0, got {gain!r}")
    physical = parameters.physical()
    rw = physical.rw
    product = abs(physical.c) / rw
    if product == 0.0:
        raise AnalysisError("c = 0: the parameters describe no bridge output")
    if physical.c < 0:
        topology = "fsr_top"
        reference_ratio = -physical.d / product  # d = -k·G·Vs - V_off with V_off = 0
        equal_arm_d = -0.5 * product
    else:
        topology = "fsr_bottom"
        reference_ratio = 1.0 - physical.d / product  # d = (1-k)·G·Vs - V_off
        equal_arm_d = 0.5 * product
    return BridgeInference(
        physical=physical,
        topology=topology,
        gain=float(gain),
        supply_gain_product=product,
        supply=product / gain,
        reference_ratio=float(reference_ratio),
        output_offset=float(equal_arm_d - physical.d),
        equal_arm_d=float(equal_arm_d),
    )


# ---------------------------------------------------------------------------
# Current density
# ---------------------------------------------------------------------------


def fsr_current_density(supply: float, rw: float, r_fsr: Any, active_area_m2: float) -> np.ndarray:
    """Current density through the FSR in mA/cm² of active area.

    In both half-bridge topologies the FSR is in series with one ``Rw``
    across the supply, so ``I = supply/(rw + r_fsr)``.  The datasheet limit
    is :data:`FSR_MAX_CURRENT_DENSITY_MA_PER_CM2` (1 mA/cm²); the worst case
    is ``r_fsr = 0`` (very high force).

    Parameters
    ----------
    supply
        Bridge supply, V.
    rw
        Series bridge resistance, Ω.
    r_fsr
        FSR resistance(s), Ω (≥ 0, any shape).
    active_area_m2
        Active area, m² (:data:`FSR400_ACTIVE_AREA_M2`,
        :data:`FSR402_ACTIVE_AREA_M2`).

    Examples
    --------
    >>> round(float(fsr_current_density(1.94, 2200.0, 0.0, FSR400_ACTIVE_AREA_M2)), 3)
    4.351
    """
    rw = _check_rw(rw)
    if not (math.isfinite(active_area_m2) and active_area_m2 > 0):
        raise AnalysisError(f"active_area_m2 must be > 0, got {active_area_m2!r}")
    r = np.asarray(r_fsr, dtype=float)
    if np.any(r < 0) or np.any(np.isnan(r)):
        raise AnalysisError("r_fsr must be >= 0 ohm")
    current_ma = 1e3 * float(supply) / (rw + r)
    return np.abs(current_ma) / (active_area_m2 * 1e4)
