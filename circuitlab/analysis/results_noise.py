"""The result of a noise analysis: densities, per-source contributions, band integrals.

:class:`NoiseResult` holds the output noise power density of every noise source
over the frequency grid (axis convention: source first, then frequency), the
transfer from the input source, and integrates any of them over a band.  The
band integral interpolates the density in log-log coordinates (exact for
power-law segments, as ngspice's ``.noise`` totals, and third order for smooth
spectra; see :func:`integrate_power`).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = ["NoiseResult", "integrate_power"]


def integrate_power(frequency: np.ndarray, density_squared: np.ndarray,
                    band: tuple[float, float] | None = None) -> np.ndarray:
    """Integral of a power density over ``band``, interpolated in log-log coordinates.

    On each grid interval ``log S`` is the quadratic in ``log f`` through the interval's
    two points and a neighbour (the average of the fits with the left and the right
    neighbour where both exist), integrated by 8-point Gauss-Legendre in ``log f``.
    This is exact for power-law segments (white, ``1/f``, ``1/f^2``: what ngspice's
    totals assume per interval) and third order in the grid step for smooth spectra
    (an RC's Lorentzian at 50 points per decade: 2e-8).  Intervals with a zero
    density at one of those points fall back to the trapezoid.

    Parameters
    ----------
    frequency
        Increasing frequencies in Hz, shape ``(F,)``.
    density_squared
        Power densities (e.g. V^2/Hz), shape ``(..., F)``.
    band
        ``(low, high)`` in Hz inside the grid; default the whole grid.

    Returns
    -------
    numpy.ndarray
        The integral (e.g. V^2), shape ``(...)``.

    Examples
    --------
    >>> f = np.geomspace(1.0, 1e3, 7)
    >>> round(float(integrate_power(f, 1.0 / f)), 12)  # exact for 1/f: ln(1000) = 6.907755278982137
    6.907755278982
    """
    frequency = np.asarray(frequency, dtype=float)
    power = np.asarray(density_squared, dtype=float)
    low, high = (frequency[0], frequency[-1]) if band is None else (float(band[0]), float(band[1]))
    span = f"{frequency[0]:g} Hz .. {frequency[-1]:g} Hz"
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
        raise AnalysisError(f"the noise band must be 0 < low < high (got {low:g} .. {high:g} Hz)")
    # a band edge within 1e-12 (relative) of the grid's ends counts as on them (rounding)
    if low < frequency[0] * (1 - 1e-12) or high > frequency[-1] * (1 + 1e-12):
        raise AnalysisError(f"the noise band {low:g} Hz .. {high:g} Hz is outside the analysed grid {span}: "
                            "widen --fstart/--fstop")
    count = frequency.size
    f_a, f_b = frequency[:-1], frequency[1:]
    lo = np.clip(f_a, low, high)
    hi = np.clip(f_b, low, high)
    u = np.log(frequency)
    positive = power > 0
    log_power = np.log(np.where(positive, power, 1.0))
    nodes, weights = np.polynomial.legendre.leggauss(8)
    u_lo, u_hi = np.log(lo), np.log(hi)
    half = 0.5 * (u_hi - u_lo)
    x = (0.5 * (u_hi + u_lo))[:, None] + half[:, None] * nodes  # (K, 8)
    k = np.arange(count - 1)

    def fit(indices: tuple[np.ndarray, ...]) -> tuple[np.ndarray, np.ndarray]:
        """log S at the nodes from the Lagrange polynomial through ``indices``, and its validity."""
        value = np.zeros(power.shape[:-1] + x.shape)
        valid = np.ones(power.shape[:-1] + (count - 1,), dtype=bool)
        for j, index in enumerate(indices):
            basis = np.ones_like(x)
            for m, other in enumerate(indices):
                if m != j:
                    basis *= (x - u[other][:, None]) / (u[index] - u[other])[:, None]
            value = value + log_power[..., index][..., None] * basis
            valid &= positive[..., index]
        return value, valid

    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if count >= 3:
            left = np.maximum(k - 1, 0)
            right = np.minimum(k + 2, count - 1)
            has_left, has_right = k >= 1, k + 2 <= count - 1
            fit_left, ok_left = fit((left, k, k + 1))
            fit_right, ok_right = fit((k, k + 1, right))
            ok_left &= has_left
            ok_right &= has_right
            both = ok_left & ok_right
            log_fit = np.where(both[..., None], 0.5 * (fit_left + fit_right),
                               np.where(ok_left[..., None], fit_left, fit_right))
            smooth = ok_left | ok_right
        else:
            log_fit, smooth = fit((k, k + 1))
        gauss = half * np.sum(weights * np.exp(log_fit + x), axis=-1)
        slope = (power[..., 1:] - power[..., :-1]) / (f_b - f_a)
        at_lo = power[..., :-1] + slope * (lo - f_a)
        at_hi = power[..., :-1] + slope * (hi - f_a)
        linear = 0.5 * (at_lo + at_hi) * (hi - lo)
    pieces = np.where(smooth, gauss, linear)
    pieces = np.where(hi > lo, pieces, 0.0)
    return np.sum(pieces, axis=-1)


@dataclass(frozen=True)
class NoiseResult:
    """Noise at ``V(node) - V(reference)`` of a circuit at its DC operating point.

    Attributes
    ----------
    frequency
        Frequencies in Hz, shape ``(F,)``.
    sources
        One label per noise source (``"R1"``, ``"D1 shot"``, ``"X1 en"``,
        ``"X1 in+"``...), shape ``(S,)``.
    elements
        The element (path) of each source, shape ``(S,)``.
    contributions
        Output noise power density of each source, V^2/Hz, shape ``(S, F)``.
    gain
        Complex transfer ``V(out) / source`` from the input source, shape
        ``(F,)`` (``None`` without an input source).
    node, reference, source
        Output node, reference node and the input source.
    input_unit
        ``"V"`` for a voltage input source, ``"A"`` for a current source.
    temperature_c
        Simulation temperature (degC).
    notes
        What was approximated (linearized elements, defaults taken).
    """

    frequency: np.ndarray
    sources: tuple[str, ...]
    elements: tuple[str, ...]
    contributions: np.ndarray
    gain: np.ndarray | None
    node: str
    reference: str | None = None
    source: str | None = None
    input_unit: str = "V"
    temperature_c: float = 27.0
    notes: tuple[str, ...] = ()
    metadata: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    # ---------------------------------------------------------------- densities
    @property
    def output_density(self) -> np.ndarray:
        """Total output noise density, V/rtHz, shape ``(F,)``."""
        return np.sqrt(np.sum(self.contributions, axis=0))

    @property
    def input_density(self) -> np.ndarray:
        """Input-referred noise density (output density / |gain|), V/rtHz or A/rtHz."""
        if self.gain is None:
            raise AnalysisError("no input source: give source= to refer the noise to the input")
        with np.errstate(divide="ignore"):
            return self.output_density / np.abs(self.gain)

    def density_of(self, element: str) -> np.ndarray:
        """Output noise density (V/rtHz) of every source of ``element`` together."""
        mask = np.array([e.lower() == element.lower() for e in self.elements])
        if not mask.any():
            raise AnalysisError(f"no noise source of element {element!r} (elements: {', '.join(dict.fromkeys(self.elements))})")
        return np.sqrt(np.sum(self.contributions[mask], axis=0))

    # ---------------------------------------------------------------- integrals
    def integrated_output(self, band: tuple[float, float] | None = None) -> float:
        """RMS output noise over ``band`` (Hz, default the whole grid), volts."""
        return float(np.sqrt(integrate_power(self.frequency, np.sum(self.contributions, axis=0), band)))

    def integrated_input(self, band: tuple[float, float] | None = None) -> float:
        """RMS input-referred noise over ``band`` (the input density squared integrated)."""
        return float(np.sqrt(integrate_power(self.frequency, self.input_density ** 2, band)))

    def contributions_integrated(self, band: tuple[float, float] | None = None) -> dict[str, float]:
        """Output noise power (V^2) of each source over ``band``, by source label."""
        powers = integrate_power(self.frequency, self.contributions, band)
        return {label: float(p) for label, p in zip(self.sources, powers)}

    def top_contributors(self, band: tuple[float, float] | None = None, count: int = 5) -> list[tuple[str, float, float]]:
        """The largest sources over ``band``: ``(label, rms volts, share of the output power)``."""
        powers = self.contributions_integrated(band)
        total = sum(powers.values()) or 1.0
        ranked = sorted(powers.items(), key=lambda item: -item[1])[:count]
        return [(label, math.sqrt(power), power / total) for label, power in ranked]

    # ---------------------------------------------------------------- export
    def to_dict(self, band: tuple[float, float] | None = None) -> dict[str, Any]:
        """JSON-ready summary: totals over ``band`` and the per-source integrals."""
        low, high = band if band is not None else (float(self.frequency[0]), float(self.frequency[-1]))
        summary: dict[str, Any] = {
            "node": self.node, "reference": self.reference, "source": self.source,
            "temperature_c": self.temperature_c, "band_hz": [low, high],
            "output_rms_v": self.integrated_output((low, high)),
            "contributions_v2": self.contributions_integrated((low, high)),
            "notes": list(self.notes),
        }
        if self.gain is not None:
            summary["input_rms"] = self.integrated_input((low, high))
            summary["input_unit"] = self.input_unit
        return summary

    def to_json(self, band: tuple[float, float] | None = None) -> str:
        """One-line JSON of :meth:`to_dict`."""
        return json.dumps(self.to_dict(band))

    def _columns(self) -> dict[str, np.ndarray]:
        columns = {"freq_hz": self.frequency, "onoise_v_per_rthz": self.output_density}
        if self.gain is not None:
            columns[f"inoise_{self.input_unit.lower()}_per_rthz"] = self.input_density
        for label, power in zip(self.sources, self.contributions):
            columns[f"{label.replace(' ', '_')}_v_per_rthz"] = np.sqrt(power)
        return columns

    def to_csv(self, path: Any = None, *, inputs: Sequence[Any] = ()) -> str:
        """CSV ``freq_hz, onoise_v_per_rthz, inoise_per_rthz, <source>_v_per_rthz...``.

        Written atomically to ``path`` when given, never over the run's ``inputs``.
        """
        columns = self._columns()
        buffer = io.StringIO()
        buffer.write(",".join(columns) + "\n")
        for row in np.column_stack(list(columns.values())):
            buffer.write(",".join(f"{value:.10g}" for value in row) + "\n")
        return write_csv(buffer.getvalue(), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None, *, top: int = 5, input_referred: bool = False) -> Any:
        """Output (or input-referred) density and the ``top`` largest sources on log axes."""
        from circuitlab.figures import noise_density_figure

        shown = [label for label, _, _ in self.top_contributors(count=top)]
        curves = {label: np.sqrt(self.contributions[self.sources.index(label)]) for label in shown}
        total = self.input_density if input_referred else self.output_density
        if input_referred:
            curves = {label: value / np.abs(self.gain) for label, value in curves.items()}
        unit = (self.input_unit if input_referred else "V") + "/√Hz"
        title = f"{'input-referred' if input_referred else 'output'} noise at V({self.node})"
        return noise_density_figure(self.frequency, total, curves, unit=unit, title=title, ax=ax)
