"""The yield of Monte Carlo samples against limits: :class:`YieldResult`.

It comes from :func:`circuitlab.tolerance.yield_.yield_analysis` (or
:meth:`~circuitlab.tolerance.results_mc.MonteCarloResult.yield_analysis`) and exports like every
result (``to_dict``, ``to_csv``, ``to_dataframe``, ``plot``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = ["YieldResult"]


@dataclass(frozen=True)
class YieldResult:
    """Yield of a Monte Carlo run against limits.

    Attributes
    ----------
    n, passed
        Samples and samples within the limits (non-finite metrics fail).
    yield_fraction
        ``passed / n``.
    interval
        Wilson interval at ``confidence``.
    cp, cpk
        Process capability ``(USL - LSL) / 6 sigma`` (both limits) and
        ``min(USL - mean, mean - LSL) / 3 sigma``.
    below, above
        Samples below the lower and above the upper limit.
    drivers
        ``(element, r_low, r_high)`` ranked by ``max(|r_low|, |r_high|)``:
        point-biserial correlation of "fails low" / "fails high" with the
        element's value.  Empty when the factors were not available.
    samples
        The metric of every sample (``None`` when not kept): the CSV table and the plot.
    """

    n: int
    passed: int
    yield_fraction: float
    interval: tuple[float, float]
    confidence: float
    lower: float | None
    upper: float | None
    mean: float
    std: float
    cp: float | None
    cpk: float | None
    below: int
    above: int
    drivers: tuple[tuple[str, float, float], ...] = ()
    metric: str = ""
    unit: str = ""
    samples: np.ndarray | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the result without the samples (non-finite numbers as None)."""
        return json_safe({
            "n": self.n, "passed": self.passed, "yield": self.yield_fraction,
            "interval": list(self.interval), "confidence": self.confidence,
            "lower": self.lower, "upper": self.upper, "below": self.below, "above": self.above,
            "cp": self.cp, "cpk": self.cpk,
            "drivers": [{"element": e, "r_low": lo, "r_high": hi} for e, lo, hi in self.drivers],
        })

    def _columns(self) -> dict[str, Any]:
        if self.samples is None:
            raise AnalysisError("this yield result holds no samples to tabulate")
        samples = np.asarray(self.samples, dtype=float)
        passed = np.isfinite(samples)
        with np.errstate(invalid="ignore"):
            if self.lower is not None:
                passed &= samples >= self.lower
            if self.upper is not None:
                passed &= samples <= self.upper
        return {"sample": np.arange(samples.size), self.metric or "value": samples, "passed": passed.astype(int)}

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``sample,<metric>,passed`` (1 within the limits); atomic when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def table(self) -> str:
        """Text summary for terminals and reports."""
        lines = [f"yield {self.yield_fraction * 100:.4g} % ({self.passed}/{self.n}), "
                 f"{self.confidence * 100:g} % Wilson interval "
                 f"[{self.interval[0] * 100:.4g} %, {self.interval[1] * 100:.4g} %]"]
        if self.cpk is not None:
            lines.append(f"Cpk {self.cpk:.3g}" + (f", Cp {self.cp:.3g}" if self.cp is not None else ""))
        if self.drivers and self.passed == self.n:
            lines.append("no failing samples: no failure drivers")
        elif self.drivers:
            lines.append("failure drivers (correlation with failing low / high):")
            for element, low, high in self.drivers:
                lines.append(f"  {element:<12} {low:+.3f} {high:+.3f}")
        return "\n".join(lines)

    def plot(self, *, ax: Any = None, bins: int = 80) -> Any:
        """Histogram of the metric with the limits (:func:`circuitlab.figures.histogram_figure`): a Figure."""
        from circuitlab.figures import histogram_figure

        if self.samples is None:
            raise AnalysisError("this yield result holds no samples to plot")
        return histogram_figure(self.samples, label=self.metric, unit=self.unit, limits=(self.lower, self.upper),
                                bins=bins, title=f"yield {self.yield_fraction * 100:.3g} %", ax=ax)
