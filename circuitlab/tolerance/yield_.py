"""Yield against specification limits: Wilson interval, Cpk and failure drivers.

Examples
--------
>>> import numpy as np
>>> samples = np.random.default_rng(0).normal(10.0, 1.0, 100000)
>>> result = yield_analysis(samples, lower=8.0, upper=12.0)
>>> round(result.yield_fraction, 2), round(result.cpk, 2)
(0.95, 0.67)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from circuitlab.errors import AnalysisError
from circuitlab.tolerance.results_yield import YieldResult

__all__ = ["YieldResult", "yield_analysis", "wilson_interval"]


def wilson_interval(passed: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``passed / n``.

    Parameters
    ----------
    passed
        Number of successes, ``0 <= passed <= n``.
    n
        Number of trials (NaN bounds when ``n <= 0``).
    confidence
        Two-sided confidence level in (0, 1).

    Examples
    --------
    >>> [round(bound, 4) for bound in wilson_interval(95, 100)]  # (low, high), clipped to [0, 1]
    [0.8882, 0.9785]
    """
    if n <= 0:
        return (float("nan"), float("nan"))
    if not 0 < confidence < 1:
        raise AnalysisError(f"confidence must be between 0 and 1 (got {confidence})")
    from scipy.special import ndtri

    z = float(ndtri(0.5 + confidence / 2))
    p = passed / n
    denominator = 1 + z * z / n
    center = (p + z * z / (2 * n)) / denominator
    half = z / denominator * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, center - half), min(1.0, center + half))


def _point_biserial(count: float, f_sum: np.ndarray, ff_sum: np.ndarray,
                    f_fail: np.ndarray, total: float) -> np.ndarray:
    """Correlation of a 0/1 indicator with each column, from sums."""
    p = count / total
    if p <= 0 or p >= 1:
        return np.zeros_like(f_sum)
    mean = f_sum / total
    variance = np.maximum(ff_sum / total - mean ** 2, 0)
    covariance = f_fail / total - p * mean
    with np.errstate(invalid="ignore", divide="ignore"):
        r = covariance / np.sqrt(variance * p * (1 - p))
    return np.nan_to_num(r)


def yield_analysis(
    samples: np.ndarray,
    *,
    lower: float | None = None,
    upper: float | None = None,
    confidence: float = 0.95,
    factors: np.ndarray | None = None,
    paths: Sequence[str] = (),
    streamed: Mapping[str, np.ndarray] | None = None,
    metric: str = "",
    unit: str = "",
) -> YieldResult:
    """Yield of ``samples`` against ``lower`` and/or ``upper``.

    ``factors`` (shape ``(n, k)``, element value / nominal) or the streamed
    sums of :func:`~circuitlab.tolerance.montecarlo.monte_carlo` give the
    failure drivers.

    Parameters
    ----------
    samples
        One metric value per sample; non-finite values count as failures.
    lower, upper
        Specification limits (at least one), inclusive.
    confidence
        Confidence of the Wilson interval.
    factors
        Element value / nominal per sample, shape ``(n, k)``, for the drivers.
    paths
        The ``k`` element paths of the factor columns.
    streamed
        Instead of ``factors``: the per-element sums a streamed Monte Carlo
        run keeps (``all_count``, ``all_f``, ``all_ff``, ``low``, ``high``,
        ``f_low``, ``f_high``).
    metric, unit
        Metric name and unit, recorded in the result.

    Returns
    -------
    YieldResult
    """
    samples = np.asarray(samples, dtype=float)
    if samples.ndim != 1:
        raise AnalysisError("yield needs one metric value per sample")
    if lower is None and upper is None:
        raise AnalysisError("give a lower and/or an upper limit")
    if lower is not None and upper is not None and lower > upper:
        raise AnalysisError(f"lower limit {lower} is above the upper limit {upper}")
    n = samples.size
    finite = np.isfinite(samples)
    below_mask = samples < lower if lower is not None else np.zeros(n, bool)
    above_mask = samples > upper if upper is not None else np.zeros(n, bool)
    failed = below_mask | above_mask | ~finite
    passed = int(n - failed.sum())
    values = samples[finite]
    mean = float(values.mean()) if values.size else float("nan")
    std = float(values.std(ddof=1)) if values.size > 1 else float("nan")
    cp = cpk = None
    if values.size > 1 and std > 0:
        sides = []
        if upper is not None:
            sides.append((upper - mean) / (3 * std))
        if lower is not None:
            sides.append((mean - lower) / (3 * std))
        cpk = float(min(sides))
        if upper is not None and lower is not None:
            cp = float((upper - lower) / (6 * std))
    drivers: tuple[tuple[str, float, float], ...] = ()
    if factors is not None and len(paths):
        f = np.asarray(factors, dtype=float) - 1.0  # deviations: the sums keep their digits
        total = float(n)
        f_sum, ff_sum = f.sum(0), (f * f).sum(0)
        r_low = _point_biserial(float(below_mask.sum()), f_sum, ff_sum, f[below_mask].sum(0), total)
        r_high = _point_biserial(float(above_mask.sum()), f_sum, ff_sum, f[above_mask].sum(0), total)
        drivers = _rank(paths, r_low, r_high)
    elif streamed is not None and len(paths):
        total = float(streamed["all_count"])
        r_low = _point_biserial(float(streamed["low"]), streamed["all_f"], streamed["all_ff"],
                                streamed["f_low"], total)
        r_high = _point_biserial(float(streamed["high"]), streamed["all_f"], streamed["all_ff"],
                                 streamed["f_high"], total)
        drivers = _rank(paths, r_low, r_high)
    return YieldResult(
        n=n, passed=passed, yield_fraction=passed / n if n else float("nan"),
        interval=wilson_interval(passed, n, confidence), confidence=confidence,
        lower=lower, upper=upper, mean=mean, std=std, cp=cp, cpk=cpk,
        below=int(below_mask.sum()), above=int(above_mask.sum()), drivers=drivers,
        metric=metric, unit=unit, samples=samples,
    )


def _rank(paths: Sequence[str], r_low: np.ndarray, r_high: np.ndarray) -> tuple[tuple[str, float, float], ...]:
    rows = [(str(p), float(lo), float(hi)) for p, lo, hi in zip(paths, r_low, r_high)]
    return tuple(sorted(rows, key=lambda row: -max(abs(row[1]), abs(row[2]))))
