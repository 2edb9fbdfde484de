"""All discretization methods side by side: :func:`compare_methods` and :class:`MethodComparison`."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from numpy.typing import ArrayLike

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.dsp.discretize._common import _format_hz
from circuitlab.dsp.discretize.methods import METHODS, discretize
from circuitlab.dsp.discretize.results import DiscreteFilter, DiscretizationErrorReport

__all__ = [
    "MethodComparison",
    "compare_methods",
]


# ---------------------------------------------------------------------------
# all methods side by side
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class MethodComparison:
    """Error reports of several discretization methods of one analog system.

    Attributes
    ----------
    filters
        ``label -> DiscreteFilter`` (labels ``"tustin"``, ``"tustin@<f> Hz"``, ...).
    reports
        ``label -> DiscretizationErrorReport`` over the same band.
    fs, band
        Sampling rate and band.
    """

    filters: dict[str, DiscreteFilter]
    reports: dict[str, DiscretizationErrorReport]
    fs: float
    band: tuple[float, float]

    def table(self) -> str:
        """Plain-text table: label, max magnitude, phase and group-delay errors."""
        lines = [f"fs = {_format_hz(self.fs)} Hz, band {_format_hz(self.band[0])}-"
                 f"{_format_hz(self.band[1])} Hz",
                 f"{'method':<18} {'max|dB|':>10} {'max|deg|':>10} {'max|dgd| us':>12}"]
        for label, rep in self.reports.items():
            lines.append(f"{label:<18} {rep.max_magnitude_error_db:>10.4g} "
                         f"{rep.max_phase_error_deg:>10.4g} {rep.max_group_delay_error_s * 1e6:>12.4g}")
        return "\n".join(lines)

    def _columns(self) -> dict[str, Any]:
        reports = list(self.reports.values())
        return {"method": list(self.reports), "fs": [self.fs] * len(reports),
                "f_lo": [self.band[0]] * len(reports), "f_hi": [self.band[1]] * len(reports),
                "max_magnitude_error_db": [r.max_magnitude_error_db for r in reports],
                "max_phase_error_deg": [r.max_phase_error_deg for r in reports],
                "max_group_delay_error_s": [r.max_group_delay_error_s for r in reports]}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``fs``, ``band`` and one entry per method (its maxima and its filter)."""
        columns = self._columns()
        methods = [{name: columns[name][k] for name in columns if name not in ("fs", "f_lo", "f_hi")}
                   | {"filter": self.filters[label].to_json_dict()} for k, label in enumerate(self.reports)]
        return json_safe({"fs": self.fs, "band": list(self.band), "methods": methods})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV, one row per method: ``method,fs,f_lo,f_hi``, the three maxima; atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None) -> Any:
        """Magnitude error (dB) of every method over the band (:func:`~circuitlab.figures.curve_family_figure`)."""
        from circuitlab.figures import curve_family_figure

        reports = list(self.reports.values())
        return curve_family_figure(
            reports[0].freqs, [r.magnitude_error_db for r in reports], list(self.reports),
            xlabel="frequency (Hz)", ylabel="magnitude error (dB)", xscale="log", ax=ax,
            title=f"discrete - analog at fs = {_format_hz(self.fs)} Hz")


def compare_methods(
    zeros: ArrayLike,
    poles: ArrayLike,
    gain: float,
    fs: float,
    *,
    band: tuple[float, float],
    methods: Sequence[str] = METHODS,
    prewarp: float | None = None,
    n: int = 400,
    check: bool = True,
) -> MethodComparison:
    """Discretize with every method in ``methods`` and report errors over ``band``.

    Parameters
    ----------
    zeros, poles, gain, fs
        As for :func:`discretize`.
    band
        ``(f_lo, f_hi)`` in Hz for the error reports.
    methods
        Methods to run (default: all of :data:`METHODS`).
    prewarp
        If given, Tustin is run a second time with this pre-warp frequency
        (label ``"tustin@<f> Hz"``).
    n, check
        Frequencies per report; faithfulness warnings of :func:`discretize` on or off.
    """
    filters: dict[str, DiscreteFilter] = {}
    band_of_interest = (float(band[0]), float(band[1]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for method in methods:
            filters[method] = discretize(zeros, poles, gain, fs, method=method, check=check,  # type: ignore[arg-type]
                                         band=band_of_interest)
            if method == "tustin" and prewarp is not None:
                filters[f"tustin@{_format_hz(prewarp)}Hz"] = discretize(
                    zeros, poles, gain, fs, method="tustin", prewarp=prewarp, check=check,
                    band=band_of_interest,
                )
    for warning in caught:  # re-emitted so that they point at the caller of compare_methods
        warnings.warn(warning.message, warning.category, stacklevel=2)
    reports = {label: f.error_report(band=band, n=n) for label, f in filters.items()}
    return MethodComparison(filters=filters, reports=reports, fs=float(fs), band=(float(band[0]), float(band[1])))
