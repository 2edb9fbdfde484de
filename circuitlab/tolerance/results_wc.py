"""The results of the worst-case analyses: sensitivities, extreme values, corners, their summary.

:class:`SensitivityResult`, :class:`ExtremeValueResult`, :class:`CornerResult` and
:class:`WorstCaseResult` come from :mod:`circuitlab.tolerance.worstcase`; each exports like
every result (``to_dict`` JSON-safe, ``to_csv`` atomic and never onto an input, ``to_dataframe``)
and plots through :func:`circuitlab.figures.range_bars_figure` or
:func:`~circuitlab.figures.histogram_figure`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = ["SensitivityResult", "ExtremeValueResult", "CornerResult", "WorstCaseResult", "NORMALIZATIONS"]

#: meaning of the normalized sensitivity per metric ``normalization`` (:class:`SensitivityResult`)
NORMALIZATIONS = {
    "relative": "d ln M / d ln x (relative change of the metric per relative change of the part)",
    "db": "d ln|H| / d ln x = (dM/d ln x) * ln(10)/20 (magnitude sensitivity; M = 20 log10 |H| in dB)",
    "phase_deg": "d phase / d ln x in rad per unit relative change (= Im d ln H / d ln x)",
}


def _axis_label(name: str, unit: str) -> str:
    return f"{name} ({unit})" if unit else name


class _Table:
    """``to_csv`` and ``to_dataframe`` of a result that describes itself as ``_columns()``."""

    def _columns(self) -> dict[str, Any]:
        raise NotImplementedError

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """The result's table as CSV (numbers exact); written atomically when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())


@dataclass(frozen=True)
class SensitivityResult(_Table):
    """Sensitivities of one metric to every toleranced element.

    Attributes
    ----------
    paths
        Toleranced elements.
    nominal_value
        Metric of the nominal circuit.
    derivative
        ``dM / d ln x`` (metric units per unit relative change), shape ``(k,)``.
    normalized
        The normalized sensitivity, whose meaning depends on the metric
        (``normalization``, described by :attr:`definition`):
        ``d ln M / d ln x`` (frequencies, damping, DC values; NaN when ``M``
        is 0), ``d ln|H| / d ln x`` for a gain in dB, ``d phase / d ln x`` in
        radians for a phase.
    method
        ``"numeric"`` (central differences, step ``step`` in ``ln x``) or ``"symbolic"``.
    normalization
        ``"relative"``, ``"db"`` or ``"phase_deg"`` (keys of :data:`NORMALIZATIONS`).
    """

    metric: str
    unit: str
    paths: tuple[str, ...]
    nominal_value: float
    derivative: np.ndarray
    normalized: np.ndarray
    method: str
    step: float | None = None
    normalization: str = "relative"

    @property
    def definition(self) -> str:
        """What the ``normalized`` column is (one line)."""
        return NORMALIZATIONS[self.normalization]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: metric, unit, nominal, method, step, the normalization and per-element values."""
        return json_safe({"metric": self.metric, "unit": self.unit, "nominal": self.nominal_value,
                          "method": self.method, "step": self.step,
                          "normalization": self.normalization, "normalized_definition": self.definition,
                          "elements": {p: {"derivative": float(d), "normalized": float(s)}
                                       for p, d, s in zip(self.paths, self.derivative, self.normalized)}})

    def _columns(self) -> dict[str, Any]:
        return {"element": list(self.paths), "derivative": np.asarray(self.derivative, dtype=float),
                "normalized": np.asarray(self.normalized, dtype=float)}

    def table(self) -> str:
        """Plain-text table of the sensitivities, largest ``|dM/d ln x|`` first."""
        unit = f" ({self.unit})" if self.unit else ""
        lines = [f"normalized = {self.definition}",
                 f"{'element':<12} {'dM/dlnx' + unit:>14} {'normalized':>12}"]
        order = np.argsort(-np.abs(self.derivative))
        for j in order:
            lines.append(f"{self.paths[j]:<12} {self.derivative[j]:>14.6g} {self.normalized[j]:>12.6g}")
        return "\n".join(lines)

    def plot(self, *, ax: Any = None, normalized: bool = False) -> Any:
        """Bars of ``dM/d ln x`` (or the normalized sensitivity), largest on top: :func:`~circuitlab.figures.range_bars_figure`."""
        from circuitlab.figures import range_bars_figure

        values = np.asarray(self.normalized if normalized else self.derivative, dtype=float)
        order = np.argsort(-np.abs(np.nan_to_num(values)), kind="stable")
        label = "normalized sensitivity" if normalized else _axis_label(f"d {self.metric} / d ln x", self.unit)
        return range_bars_figure([self.paths[j] for j in order], np.minimum(values[order], 0),
                                 np.maximum(values[order], 0), xlabel=label, reference=0.0,
                                 title=f"sensitivities of {self.metric} ({self.method})", ax=ax)


@dataclass(frozen=True)
class ExtremeValueResult(_Table):
    """Linear extreme-value bounds ``low <= M <= high``.

    ``contributions`` holds each element's ``(down, up)`` change of the
    metric at the limits of its tolerance band (first order).
    """

    nominal_value: float
    low: float
    high: float
    contributions: Mapping[str, tuple[float, float]]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: nominal, low, high and the per-element contributions."""
        return json_safe({"nominal": self.nominal_value, "low": self.low, "high": self.high,
                          "contributions": {k: list(v) for k, v in self.contributions.items()}})

    def _columns(self) -> dict[str, Any]:
        return {"element": list(self.contributions), "down": [v[0] for v in self.contributions.values()],
                "up": [v[1] for v in self.contributions.values()]}

    def plot(self, *, ax: Any = None) -> Any:
        """Tornado of the contributions around the nominal, largest on top: :func:`~circuitlab.figures.range_bars_figure`."""
        from circuitlab.figures import range_bars_figure

        items = sorted(self.contributions.items(), key=lambda item: -max(abs(item[1][0]), abs(item[1][1])))
        low = [self.nominal_value + min(down, up) for _, (down, up) in items]
        high = [self.nominal_value + max(down, up) for _, (down, up) in items]
        return range_bars_figure([name for name, _ in items], low, high, reference=self.nominal_value,
                                 title=f"extreme values [{self.low:.6g}, {self.high:.6g}]", ax=ax)


@dataclass(frozen=True)
class CornerResult(_Table):
    """Metric at the corners of the tolerance box.

    Attributes
    ----------
    exhaustive
        True when all ``2^k`` corners were evaluated.
    low, high
        Smallest and largest metric over the corners evaluated.
    low_corner, high_corner
        ``{element: "-" | "+"}`` of those corners.
    count
        Number of corners evaluated.
    values
        The metric at every corner evaluated.
    paths, signs
        The toleranced elements and, per corner, which are at their high end (``(count, k)`` booleans).
    """

    nominal_value: float
    low: float
    high: float
    low_corner: Mapping[str, str]
    high_corner: Mapping[str, str]
    exhaustive: bool
    count: int
    values: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    paths: tuple[str, ...] = field(repr=False, default=())
    signs: np.ndarray = field(repr=False, compare=False, default_factory=lambda: np.zeros((0, 0), dtype=bool))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the fields (without the per-corner values)."""
        return json_safe({"nominal": self.nominal_value, "low": self.low, "high": self.high,
                          "low_corner": dict(self.low_corner), "high_corner": dict(self.high_corner),
                          "exhaustive": self.exhaustive, "count": self.count})

    def _columns(self) -> dict[str, Any]:
        if len(self.values) == 0:
            raise AnalysisError("this corner result holds no per-corner values")
        columns: dict[str, Any] = {"corner": np.arange(len(self.values)), "value": np.asarray(self.values, float)}
        if len(self.signs):
            columns.update({path: ["+" if up else "-" for up in self.signs[:, j]] for j, path in enumerate(self.paths)})
        return columns

    def plot(self, *, ax: Any = None, bins: int = 40) -> Any:
        """Histogram of the metric over the corners, with the nominal: :func:`~circuitlab.figures.histogram_figure`."""
        from circuitlab.figures import histogram_figure

        if len(self.values) == 0:
            raise AnalysisError("this corner result holds no per-corner values to plot")
        return histogram_figure(self.values, label="metric", nominal=self.nominal_value, bins=bins,
                                title=f"{'all ' if self.exhaustive else ''}{self.count} corners", ax=ax)


@dataclass(frozen=True)
class WorstCaseResult(_Table):
    """Sensitivities, EVA, corners, linear statistics and Monte Carlo extremes of one metric.

    The CSV table has one row per element: ``element,derivative,normalized,eva_down,eva_up,
    low_corner,high_corner``.
    """

    metric: str
    label: str
    unit: str
    nominal_value: float
    sensitivity: SensitivityResult
    eva: ExtremeValueResult
    corners: CornerResult
    linear_mean: float
    linear_std: float
    monte_carlo: Mapping[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: nominal, sensitivities, eva, corners, linear and monte_carlo."""
        data = {"metric": self.metric, "label": self.label, "unit": self.unit,
                "nominal": self.nominal_value, "sensitivities": self.sensitivity.to_dict()["elements"],
                "sensitivity_method": self.sensitivity.method,
                "normalization": self.sensitivity.normalization,
                "normalized_definition": self.sensitivity.definition,
                "eva": self.eva.to_dict(), "corners": self.corners.to_dict(),
                "linear": {"mean": self.linear_mean, "std": self.linear_std}}
        if self.monte_carlo is not None:
            data["monte_carlo"] = dict(self.monte_carlo)
        return json_safe(data)

    def to_json(self) -> str:
        """:meth:`to_dict` as one line of JSON (non-finite numbers as ``null``)."""
        return json.dumps(self.to_dict())

    def _columns(self) -> dict[str, Any]:
        paths = list(self.sensitivity.paths)
        return {**self.sensitivity._columns(),
                "eva_down": [self.eva.contributions[p][0] for p in paths],
                "eva_up": [self.eva.contributions[p][1] for p in paths],
                "low_corner": [self.corners.low_corner[p] for p in paths],
                "high_corner": [self.corners.high_corner[p] for p in paths]}

    def ranges(self) -> dict[str, tuple[float, float]]:
        """``(low, high)`` of each analysis: extreme value, corners, linear ±3 sigma, Monte Carlo min/max (if run)."""
        ranges = {"extreme_value": (self.eva.low, self.eva.high), "corners": (self.corners.low, self.corners.high),
                  "linear_3sigma": (self.linear_mean - 3 * self.linear_std, self.linear_mean + 3 * self.linear_std)}
        if self.monte_carlo is not None:
            ranges["monte_carlo_range"] = (self.monte_carlo["min"], self.monte_carlo["max"])
        return ranges

    def verdicts(self, lower: float | None, upper: float | None, *, samples: Any = None) -> dict[str, Any]:
        """JSON-safe ``lower``, ``upper``, then per :meth:`ranges` entry ``"within the limits ([low, high])"``
        or ``"OUTSIDE the limits (...)"``; with the Monte Carlo result ``samples``, its ``yield`` too.
        """
        def verdict(low: float, high: float) -> str:
            inside = (lower is None or low >= lower) and (upper is None or high <= upper)
            return ("within the limits" if inside else "OUTSIDE the limits") + f" ([{low:.6g}, {high:.6g}])"

        ranges = self.ranges()
        if samples is not None:
            ranges["monte_carlo_range"] = (samples.min, samples.max)
        data: dict[str, Any] = {"lower": lower, "upper": upper,
                                **{name: verdict(*bounds) for name, bounds in ranges.items()}}
        if samples is not None:
            data["yield"] = samples.yield_analysis(lower=lower, upper=upper).to_dict()
        return json_safe(data)

    def table(self) -> str:
        """Plain-text report: sensitivities, then low/high of each analysis."""
        unit = f" {self.unit}" if self.unit else ""
        lines = [f"{self.label}: nominal {self.nominal_value:.6g}{unit}", "",
                 "sensitivities (" + self.sensitivity.method + "):", self.sensitivity.table(), "",
                 f"{'analysis':<26} {'low':>14} {'high':>14}",
                 f"{'extreme value (linear)':<26} {self.eva.low:>14.6g} {self.eva.high:>14.6g}",
                 f"{'corners (' + ('all ' if self.corners.exhaustive else '') + str(self.corners.count) + ')':<26} "
                 f"{self.corners.low:>14.6g} {self.corners.high:>14.6g}",
                 f"{'linear ±3 sigma':<26} {self.linear_mean - 3 * self.linear_std:>14.6g} "
                 f"{self.linear_mean + 3 * self.linear_std:>14.6g}"]
        if self.monte_carlo is not None:
            mc = self.monte_carlo
            lines.append(f"{'Monte Carlo min/max (n=' + str(mc['n']) + ')':<26} {mc['min']:>14.6g} {mc['max']:>14.6g}")
            lines.append(f"{'Monte Carlo ±3 sigma':<26} {mc['mean'] - 3 * mc['std']:>14.6g} "
                         f"{mc['mean'] + 3 * mc['std']:>14.6g}")
        lines.append("")
        lines.append("low corner:  " + " ".join(f"{p}{s}" for p, s in self.corners.low_corner.items()))
        lines.append("high corner: " + " ".join(f"{p}{s}" for p, s in self.corners.high_corner.items()))
        return "\n".join(lines)

    def plot(self, *, ax: Any = None, lower: float | None = None, upper: float | None = None) -> Any:
        """The range of each analysis around the nominal, limits dashed: :func:`~circuitlab.figures.range_bars_figure`."""
        from circuitlab.figures import range_bars_figure

        ranges = self.ranges()
        names = {"extreme_value": "extreme value (linear)", "corners": "corners", "linear_3sigma": "linear ±3 sigma",
                 "monte_carlo_range": "Monte Carlo min/max"}
        limited = lower is not None or upper is not None
        return range_bars_figure([names[name] for name in ranges], [r[0] for r in ranges.values()],
                                 [r[1] for r in ranges.values()], xlabel=_axis_label(self.label, self.unit),
                                 reference=self.nominal_value, limits=(lower, upper) if limited else None,
                                 title=f"worst case of {self.metric}", ax=ax)
