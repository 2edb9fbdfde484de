"""Least-squares calibration fit of the FSR output law with an identifiability diagnosis.

:func:`fit_calibration` fits ``(a, b, c, d)`` of ``Vout = c/(Rw + 10**(a·log10(F) + b)) − d``
from both signs of ``a`` and reports R², RMSE, ``S_mean``, covariance,
correlation, condition number and whether the parameters are identifiable
(:class:`FsrFit`); why the sign of ``a`` never is from ``Vout(F)`` alone is
explained in :mod:`circuitlab.sensors.fsr`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, warn_numerical
from circuitlab.sensors.fsr.law import DEFAULT_RW, FsrParameters, _EXPONENT_LIMIT, _as_force, _check_rw, _resistance

__all__ = [
    "FsrFit",
    "fit_calibration",
]

_LN10 = math.log(10.0)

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

    def _columns(self) -> dict[str, Any]:
        fitted = self.parameters.vout(self.force)
        return {"force_N": self.force, "vout_V": self.vout, "fitted_V": fitted, "residual_V": self.vout - fitted}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``a, b, c, d, rw``, fit quality, identifiability, the :meth:`to_csv` columns."""
        p = self.parameters
        return json_safe({"a": p.a, "b": p.b, "c": p.c, "d": p.d, "rw": p.rw, "r_squared": self.r_squared,
                          "rmse_V": self.rmse, "rms_residual_V": self.rms_residual, "s_mean_V_per_N": self.s_mean,
                          "force_range": list(self.force_range), "standard_errors": self.standard_errors,
                          "condition_number": self.condition_number, "sign_ambiguous": self.sign_ambiguous,
                          "locally_identifiable": self.locally_identifiable, "identifiable": self.identifiable,
                          "constrained": self.constrained, "diagnosis": self.diagnosis, **self._columns()})

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """CSV ``force_N,vout_V,fitted_V,residual_V`` (exact); atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None) -> Any:
        """Data and fitted curve on a :func:`~circuitlab.figures.new_figure` (or ``ax``); returns the Figure."""
        from circuitlab.figures import new_figure

        figure, ax = new_figure() if ax is None else (ax.figure, ax)
        grid = np.geomspace(self.force_range[0], self.force_range[1], 200)
        ax.plot(self.force, self.vout, ".", label="data")
        ax.plot(grid, self.predict(grid), "-", label=f"fit a={self.a:.3g}, R²={self.r_squared:.4f}")
        ax.set_xlabel("force (N)")
        ax.set_ylabel("Vout (V)")
        ax.grid(True, alpha=0.3)
        ax.legend()
        return figure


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
    accuracy, because of the exact mirror identity in the package docstring)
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
