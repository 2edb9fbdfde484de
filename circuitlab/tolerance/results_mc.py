"""The result of a Monte Carlo tolerance run: the metric's samples and what they tell.

:class:`MonteCarloResult` comes from :func:`circuitlab.tolerance.montecarlo.monte_carlo`; its
statistics, correlations, yield, exports (``to_csv``, ``to_dataframe``, ``to_dict``) and plots
(:mod:`circuitlab.figures`) live here, apart from the sampling and evaluation loop.
"""

from __future__ import annotations

import functools
import io
import json
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = ["MonteCarloResult"]


def _moment_sums(deviations: np.ndarray, centered: np.ndarray) -> dict[str, np.ndarray]:
    """Sums for correlations of ``centered`` metric values with element ``deviations`` (k, n).

    Both are shifted (factor - 1, metric - nominal) so the raw-moment formulas
    keep their digits.  No BLAS: multithreaded GEMV on a busy machine costs
    more than it saves.
    """
    return {"count": np.array(float(centered.size)), "f": deviations.sum(axis=1),
            "ff": np.einsum("ij,ij->i", deviations, deviations),
            "fv": np.einsum("ij,j->i", deviations, centered),
            "v": np.array(centered.sum()), "vv": np.array(np.einsum("i,i->", centered, centered))}


@dataclass(frozen=True)
class MonteCarloResult:
    """Samples of a metric over the tolerance distribution.

    Attributes
    ----------
    metric
        Metric name (``gain_db`` ...); ``label`` describes it, ``unit`` its unit.
    samples
        Metric of every sample, shape ``(n,)`` (or ``(n, m)`` for curves).
    nominal_value
        Metric of the nominal circuit.
    paths, nominal
        Toleranced elements and their nominal values.
    factors
        Sampled ``value / nominal``, shape ``(n, k)``, or ``None`` when not kept.
    seed
        The seed: ``monte_carlo(..., seed=result.seed)`` reproduces the samples.
    chunk_size, block_size
        Evaluation chunk and random-block sizes.
    method
        ``"rational"`` or ``"mna"`` (the evaluator used).
    redrawn
        Redraws of the ``n`` samples because a R, C or L value came out
        ``<= 0`` (a wide Gaussian): ``redrawn / (n + redrawn)`` is the fraction
        of draws rejected, and the values then follow the stated laws
        conditioned on positive values.  Bounded laws that reach ``<= 0`` are
        refused instead; the lognormal law never needs a redraw.
    elapsed
        Wall time of the run (s).
    streamed
        Streaming sums (metric/element moments) used when factors are not kept.
    limits
        ``(lower, upper)`` passed to :func:`monte_carlo`, if any.
    tolerances
        One row per element (distribution, bounds) for reports.
    nonlinear
        Nonlinear elements of the circuit (diodes), empty for a linear one.
        AC metrics use their small-signal model at each sample's own DC operating
        point (``bias`` ``"per_sample"``, or ``"auto"`` for the samples whose bias
        moves) or at the nominal one (``"nominal"``, and ``"auto"`` where that is
        proved exact); DC metrics solve them per sample.
    bias
        ``"auto"``, ``"nominal"`` or ``"per_sample"``, as passed to :func:`monte_carlo`.
    bias_samples
        With ``bias="auto"`` on a nonlinear circuit: how many samples took the nominal
        linearization (proved exact for them) and how many were linearized at their own
        operating point, ``{"nominal": ..., "per_sample": ...}``; None otherwise.
    """

    metric: str
    label: str
    unit: str
    samples: np.ndarray
    nominal_value: Any
    paths: tuple[str, ...]
    nominal: np.ndarray
    factors: np.ndarray | None
    seed: int
    chunk_size: int
    block_size: int
    method: str
    redrawn: int = 0
    elapsed: float = 0.0
    streamed: Mapping[str, np.ndarray] = field(default_factory=dict)
    limits: tuple[float | None, float | None] | None = None
    tolerances: tuple[Mapping[str, Any], ...] = ()
    nonlinear: tuple[str, ...] = ()
    bias: str = "nominal"
    bias_samples: Mapping[str, int] | None = None

    # ------------------------------------------------------------ statistics
    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.samples.shape[0])

    @functools.cached_property
    def finite(self) -> np.ndarray:
        """The samples whose metric is finite (e.g. an f3db that was found)."""
        return self.samples[np.isfinite(self.samples)] if self.samples.ndim == 1 else self.samples

    @property
    def mean(self) -> float:
        """Mean of the finite samples."""
        if self.samples.ndim != 1:
            return np.mean(self.samples, axis=0)
        return float(np.mean(self.finite)) if self.finite.size else float("nan")

    @property
    def std(self) -> float:
        """Sample standard deviation (ddof = 1) of the finite samples."""
        if self.samples.ndim != 1:
            return np.std(self.samples, axis=0, ddof=1)
        finite = self.finite
        return float(np.std(finite, ddof=1)) if finite.size > 1 else float("nan")

    @property
    def min(self) -> float:
        """Smallest finite sample (NaN when there is none)."""
        return float(np.min(self.finite)) if self.finite.size else float("nan")

    @property
    def max(self) -> float:
        """Largest finite sample (NaN when there is none)."""
        return float(np.max(self.finite)) if self.finite.size else float("nan")

    def percentile(self, q: float | Sequence[float]) -> Any:
        """Percentile(s) ``q`` (0-100) of the finite samples."""
        return np.percentile(self.finite, q, axis=0)

    @property
    def values(self) -> dict[str, np.ndarray]:
        """Sampled part values by element (needs ``factors``)."""
        if self.factors is None:
            raise AnalysisError("the sampled values were not kept (monte_carlo(..., keep_values=True))")
        return {path: self.nominal[j] * self.factors[:, j] for j, path in enumerate(self.paths)}

    def correlations(self) -> dict[str, float]:
        """Pearson correlation of the metric with each element's value (ranked by magnitude)."""
        if self.samples.ndim != 1:
            raise AnalysisError("correlations need a scalar metric")
        if self.factors is not None:
            mask = np.isfinite(self.samples)
            sums = _moment_sums(self.factors[mask].T - 1.0,
                                self.samples[mask] - float(self.nominal_value))
        else:
            sums = self.streamed
        count = float(sums["count"])
        mean_f = sums["f"] / count
        mean_v = float(sums["v"]) / count
        cov = sums["fv"] / count - mean_f * mean_v
        var_f = sums["ff"] / count - mean_f ** 2
        var_v = float(sums["vv"]) / count - mean_v ** 2
        with np.errstate(invalid="ignore", divide="ignore"):
            r = cov / np.sqrt(np.maximum(var_f, 0) * max(var_v, 0))
        pairs = sorted(zip(self.paths, np.nan_to_num(r)), key=lambda item: -abs(item[1]))
        return {path: float(value) for path, value in pairs}

    def summary(self, percentiles: Sequence[float] = (0.135, 2.5, 50.0, 97.5, 99.865)) -> dict[str, Any]:
        """Plain dictionary: n, mean, std, min, max, percentiles, seed, method..."""
        if self.samples.ndim != 1:
            raise AnalysisError("summary() needs a scalar metric")
        finite = self.finite
        data: dict[str, Any] = {
            "metric": self.metric, "unit": self.unit, "label": self.label,
            "n": self.n, "n_finite": int(finite.size),
            "mean": self.mean, "std": self.std, "min": self.min, "max": self.max,
            "nominal": float(self.nominal_value),
            "percentiles": {f"{q:g}": float(v) for q, v in
                            zip(percentiles, np.percentile(finite, percentiles))} if finite.size else {},
            "seed": self.seed, "method": self.method, "chunk_size": self.chunk_size,
            "block_size": self.block_size, "redrawn": self.redrawn, "elapsed_s": self.elapsed,
            "elements": list(self.paths),
            "nonlinear_elements": list(self.nonlinear),
        }
        if self.bias_samples is not None:
            data["bias"] = self.bias
            data["bias_samples"] = dict(self.bias_samples)
        if self.nonlinear:
            data["nonlinear_treatment"] = self.nonlinear_treatment
        return data

    @property
    def nonlinear_treatment(self) -> str:
        """How the nonlinear elements enter this metric (empty for a linear circuit)."""
        if not self.nonlinear:
            return ""
        if self.metric in ("dc_v", "dc_transfer"):
            return "DC solved with the nonlinear device equations in every sample that needs it"
        if self.bias == "per_sample":
            return "small-signal model at every sample's own DC operating point"
        if self.bias == "auto":
            counts = self.bias_samples
            if counts is None:  # nothing the output depends on moves with the bias
                return "small-signal model at the nominal DC operating point (exact: the output does not see it move)"
            return (f"small-signal model at the nominal DC operating point for the {counts['nominal']:,} samples "
                    f"proved to keep it, at their own DC operating point for the other {counts['per_sample']:,}")
        return "small-signal model at the nominal DC operating point (not re-solved per sample)"

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe :meth:`summary` (non-finite numbers as None), with a yield block when limits were given."""
        data = self.summary()
        if self.limits is not None:
            data["yield"] = self.yield_analysis(lower=self.limits[0], upper=self.limits[1]).to_dict()
        return json_safe(data)

    def to_json(self) -> str:
        """One-line JSON of :meth:`to_dict`."""
        return json.dumps(self.to_dict())

    def _columns(self) -> dict[str, np.ndarray]:
        columns: dict[str, np.ndarray] = {"sample": np.arange(self.n)}
        if self.samples.ndim == 1:
            columns[self.metric] = self.samples
        else:
            columns.update({f"{self.metric}_{j}": column for j, column in enumerate(self.samples.T)})
        if self.factors is not None:
            columns.update({name: self.nominal[j] * self.factors[:, j] for j, name in enumerate(self.paths)})
        return columns

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``sample,<metric>[,<element>...]`` (element values when kept); atomic when ``path`` given, never onto ``inputs``."""
        columns = self._columns()
        table = np.column_stack(list(columns.values()))
        formats = ["%d"] + ["%.17g"] * (table.shape[1] - 1)  # 17 digits: the samples read back exactly
        buffer = io.StringIO()
        np.savetxt(buffer, table, delimiter=",", fmt=formats)
        return write_csv(",".join(columns) + "\n" + buffer.getvalue(), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    # --------------------------------------------------------------- yield
    def yield_analysis(self, *, lower: float | None = None, upper: float | None = None,
                       confidence: float = 0.95):
        """Yield against ``lower``/``upper`` limits (see :func:`circuitlab.tolerance.yield_.yield_analysis`)."""
        from circuitlab.tolerance.yield_ import yield_analysis

        drivers_sums = None
        if self.factors is None and self.limits == (lower, upper) and "low" in self.streamed:
            drivers_sums = self.streamed
        return yield_analysis(self.samples, lower=lower, upper=upper, confidence=confidence,
                              factors=self.factors, paths=self.paths, streamed=drivers_sums,
                              metric=self.metric, unit=self.unit)

    # ---------------------------------------------------------------- plots
    def failing(self, *, lower: float | None = None, upper: float | None = None) -> np.ndarray:
        """Boolean mask of the samples outside ``lower``/``upper`` (default :attr:`limits`); NaN fails.

        Parameters
        ----------
        lower, upper
            Limits (inclusive); both ``None``: the run's :attr:`limits`.
        """
        if lower is None and upper is None and self.limits is not None:
            lower, upper = self.limits
        if self.samples.ndim != 1:
            raise AnalysisError("failing samples need a scalar metric")
        mask = ~np.isfinite(self.samples)
        if lower is None and upper is None:
            return mask
        with np.errstate(invalid="ignore"):
            if lower is not None:
                mask |= self.samples < lower
            if upper is not None:
                mask |= self.samples > upper
        return mask

    def plot(self, *, ax: Any = None, kind: str = "histogram", element: str | None = None, bins: int = 80,
             max_points: int = 20000, lower: float | None = None, upper: float | None = None) -> Any:
        """Histogram of the metric, or a scatter plot against ``element``'s value; a matplotlib Figure.

        The histogram is :func:`circuitlab.figures.histogram_figure`, the scatter plot
        :func:`circuitlab.figures.samples_scatter_figure` (failing samples in red); both draw
        ``lower``/``upper`` (default :attr:`limits`) dashed.

        Parameters
        ----------
        ax, kind
            Axes (default a new figure); ``"histogram"`` or ``"scatter"``.
        element
            Scatter: the element on the x axis (default the one the metric correlates with most).
        bins, max_points
            Histogram bins; scatter: most points drawn per class (passing / failing).
        lower, upper
            Limits to draw and judge by (default :attr:`limits`).
        """
        from circuitlab.figures import histogram_figure, samples_scatter_figure

        if lower is None and upper is None and self.limits is not None:
            lower, upper = self.limits
        limited = lower is not None or upper is not None
        if kind == "histogram":
            return histogram_figure(self.finite, label=self.label, unit=self.unit,
                                    limits=(lower, upper) if limited else None,
                                    nominal=float(self.nominal_value), bins=bins,
                                    title=f"Monte Carlo, n = {self.n}, seed = {self.seed}", ax=ax)
        if kind == "scatter":
            if element is None:
                element = next(iter(self.correlations()))
            failing = self.failing(lower=lower, upper=upper) if limited else np.zeros(self.n, dtype=bool)
            return samples_scatter_figure(self.values[self._path(element)], self.samples, failing=failing,
                                          limits=(lower, upper) if limited else None, xlabel=element,
                                          ylabel=f"{self.metric} ({self.unit})" if self.unit else self.metric,
                                          max_points=max_points, ax=ax)
        raise AnalysisError(f"unknown plot kind {kind!r} (use 'histogram' or 'scatter')")

    def _path(self, element: str) -> str:
        for path in self.paths:
            if path.lower() == element.lower():
                return path
        raise AnalysisError(f"{element!r} is not a toleranced element ({', '.join(self.paths)})")

