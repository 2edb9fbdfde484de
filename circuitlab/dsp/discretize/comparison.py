"""All discretization methods side by side: :func:`compare_methods` and :class:`MethodComparison`."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from numpy.typing import ArrayLike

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

    def to_csv(self, path: str | Path) -> Path:
        """Write one row per method: ``method,fs,f_lo,f_hi,max_magnitude_error_db,max_phase_error_deg,max_group_delay_error_s``."""
        from circuitlab.io.files import atomic_write_text

        rows = ["method,fs,f_lo,f_hi,max_magnitude_error_db,max_phase_error_deg,max_group_delay_error_s"]
        for label, rep in self.reports.items():
            rows.append(f"{label},{self.fs!r},{self.band[0]!r},{self.band[1]!r},"
                        f"{rep.max_magnitude_error_db!r},{rep.max_phase_error_deg!r},"
                        f"{rep.max_group_delay_error_s!r}")
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None) -> Any:
        """Magnitude error (dB) of every method over the band; return the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        for label, rep in self.reports.items():
            ax.semilogx(rep.freqs, rep.magnitude_error_db, label=label)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("magnitude error (dB)")
        ax.set_title(f"discrete - analog at fs = {_format_hz(self.fs)} Hz")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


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
