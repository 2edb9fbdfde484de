"""Results of a discretization: :class:`DiscreteFilter` and :class:`DiscretizationErrorReport`.

A :class:`DiscreteFilter` is a z-domain ZPK with its sampling rate and the
analog ZPK it was made from (SOS form, responses, filtering, error report);
the conventions of each method are described in :mod:`circuitlab.dsp.discretize`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.dsp.discretize._common import _format_hz, _readonly
from circuitlab.dsp.discretize.responses import (
    _discrete_group_delay_samples,
    _discrete_response,
    analog_frequency_response,
    analog_group_delay,
)
from circuitlab.errors import SpecificationError

__all__ = [
    "DiscretizationErrorReport",
    "DiscreteFilter",
]


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DiscretizationErrorReport:
    """Discrete versus analog response over a band.

    Attributes
    ----------
    freqs
        Frequencies in Hz, shape ``(n,)``.
    analog, discrete
        Complex responses, shape ``(n,)``.
    magnitude_error_db
        ``20 log10 |H_d / H_a|`` per frequency.
    phase_error_deg
        ``angle(H_d / H_a)`` in degrees, wrapped to (-180, 180].
    group_delay_analog, group_delay_discrete
        Group delays in seconds.
    method, fs, band
        What was compared.
    """

    freqs: NDArray[np.float64]
    analog: NDArray[np.complex128]
    discrete: NDArray[np.complex128]
    magnitude_error_db: NDArray[np.float64]
    phase_error_deg: NDArray[np.float64]
    group_delay_analog: NDArray[np.float64]
    group_delay_discrete: NDArray[np.float64]
    method: str
    fs: float
    band: tuple[float, float]

    @property
    def max_magnitude_error_db(self) -> float:
        """Largest absolute magnitude error over the band, in dB."""
        return float(np.max(np.abs(self.magnitude_error_db)))

    @property
    def max_phase_error_deg(self) -> float:
        """Largest absolute phase error over the band, in degrees."""
        return float(np.max(np.abs(self.phase_error_deg)))

    @property
    def max_group_delay_error_s(self) -> float:
        """Largest absolute group-delay difference over the band, in seconds."""
        return float(np.max(np.abs(self.group_delay_discrete - self.group_delay_analog)))

    def summary(self) -> str:
        """One line: method, fs, band and the three maxima."""
        return (
            f"{self.method} at fs = {_format_hz(self.fs)} Hz over "
            f"{_format_hz(self.band[0])}-{_format_hz(self.band[1])} Hz: "
            f"max |magnitude error| {self.max_magnitude_error_db:.3g} dB, "
            f"max |phase error| {self.max_phase_error_deg:.3g} deg, "
            f"max |group delay error| {self.max_group_delay_error_s * 1e6:.3g} us"
        )

    def _columns(self) -> dict[str, Any]:
        with np.errstate(divide="ignore"):
            analog_db, discrete_db = 20 * np.log10(np.abs(self.analog)), 20 * np.log10(np.abs(self.discrete))
        return {"frequency_hz": self.freqs, "analog_db": analog_db, "discrete_db": discrete_db,
                "magnitude_error_db": self.magnitude_error_db,
                "analog_phase_deg": np.degrees(np.angle(self.analog)),
                "discrete_phase_deg": np.degrees(np.angle(self.discrete)),
                "phase_error_deg": self.phase_error_deg, "group_delay_analog_s": self.group_delay_analog,
                "group_delay_discrete_s": self.group_delay_discrete}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``method``, ``fs``, ``band``, the three maxima and the :meth:`to_csv` columns."""
        return json_safe({"method": self.method, "fs": self.fs, "band": list(self.band),
                          "max_magnitude_error_db": self.max_magnitude_error_db,
                          "max_phase_error_deg": self.max_phase_error_deg,
                          "max_group_delay_error_s": self.max_group_delay_error_s, **self._columns()})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``frequency_hz``, ``analog_db``, ..., ``group_delay_discrete_s`` (exact); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None) -> Any:
        """Magnitude of both responses (:func:`~circuitlab.figures.curve_family_figure`); returns the Figure."""
        from circuitlab.figures import curve_family_figure

        columns = self._columns()
        return curve_family_figure(
            self.freqs, [columns["analog_db"], columns["discrete_db"]],
            ["analog", f"{self.method} (fs = {_format_hz(self.fs)} Hz)"], xlabel="frequency (Hz)",
            ylabel="magnitude (dB)", xscale="log", ax=ax,
            title=f"max error {self.max_magnitude_error_db:.2g} dB, {self.max_phase_error_deg:.2g} deg")


@dataclass(frozen=True, eq=False)
class DiscreteFilter:
    """A discrete-time filter in ZPK form with its sampling rate and provenance.

    ``H(z) = k * prod(z - z_i) / prod(z - p_i)``; a pole or zero count
    difference is a delay (more poles than zeros) as written.

    Attributes
    ----------
    z, p
        Discrete zeros and poles (read-only complex arrays).
    k
        Real gain.
    fs
        Sampling rate in Hz.
    method
        Discretization method (one of :data:`METHODS`).
    prewarp
        Pre-warp frequency in Hz (Tustin only) or ``None``.
    analog_zeros, analog_poles, analog_gain
        The analog ZPK (rad/s) it was made from, for error reports.
    gain_frequency
        Frequency (Hz) where the gain was matched (``"matched"``), else ``None``.
    notes
        Conventions applied (e.g. how many zeros at infinity went to ``z = -1``).
    """

    z: NDArray[np.complex128]
    p: NDArray[np.complex128]
    k: float
    fs: float
    method: str
    prewarp: float | None = None
    analog_zeros: NDArray[np.complex128] = field(default_factory=lambda: _readonly([]))
    analog_poles: NDArray[np.complex128] = field(default_factory=lambda: _readonly([]))
    analog_gain: float = 1.0
    gain_frequency: float | None = None
    notes: tuple[str, ...] = ()

    @property
    def sos(self) -> NDArray[np.float64]:
        """Second-order sections (``scipy.signal.zpk2sos``), shape ``(n_sections, 6)``."""
        from scipy.signal import zpk2sos

        z, p = self.z, self.p
        if z.size > p.size:
            raise SpecificationError(
                f"{self.method} result has more zeros than poles (non-causal); no SOS form"
            )
        delay = p.size - z.size
        # zpk2sos pads missing zeros at z = 0 (dropping the delay that the literal
        # ZPK has); put the delay back by removing those zeros at the origin, i.e.
        # shifting the numerator of sections with b2 = 0 by one sample.
        sos = zpk2sos(np.concatenate([z, np.zeros(delay)]), p, self.k)
        for row in sos[::-1]:
            while delay and row[2] == 0.0 and (row[0] != 0.0 or row[1] != 0.0):
                row[1:3] = row[0:2].copy()
                row[0] = 0.0
                delay -= 1
            if not delay:
                break
        if delay:  # pragma: no cover - zpk2sos always keeps the padded origin zeros
            raise SpecificationError("could not express the delay of the filter in SOS form")
        return sos

    @property
    def order(self) -> int:
        """Number of poles."""
        return int(self.p.size)

    def frequency_response(self, freqs: ArrayLike) -> NDArray[np.complex128]:
        """Complex response ``H(exp(j 2 pi f / fs))`` at ``freqs`` (Hz, any shape)."""
        f = np.asarray(freqs, dtype=float)
        return _discrete_response(self.z, self.p, self.k, np.exp(2j * np.pi * f / self.fs))

    def analog_response(self, freqs: ArrayLike) -> NDArray[np.complex128]:
        """Complex response of the analog system it was made from at ``freqs`` (Hz)."""
        return analog_frequency_response(self.analog_zeros, self.analog_poles, self.analog_gain, freqs)

    def group_delay(self, freqs: ArrayLike) -> NDArray[np.float64]:
        """Group delay in seconds at ``freqs`` (Hz), exact from the roots."""
        theta = 2 * np.pi * np.asarray(freqs, dtype=float) / self.fs
        return _discrete_group_delay_samples(self.z, self.p, theta) / self.fs

    def filter(self, x: ArrayLike, *, axis: int = -1) -> NDArray[np.float64]:
        """Filter ``x`` along ``axis`` (zero initial state) with the SOS form."""
        from scipy.signal import sosfilt

        return sosfilt(self.sos, np.asarray(x, dtype=float), axis=axis)

    def impulse_response(self, n_samples: int) -> NDArray[np.float64]:
        """First ``n_samples`` samples of the response to a unit sample at n = 0."""
        x = np.zeros(int(n_samples))
        x[0] = 1.0
        return self.filter(x)

    def step_response(self, n_samples: int) -> NDArray[np.float64]:
        """First ``n_samples`` samples of the response to a unit step."""
        return self.filter(np.ones(int(n_samples)))

    def error_report(
        self,
        *,
        band: tuple[float, float],
        n: int = 400,
        spacing: Literal["log", "linear"] = "log",
    ) -> DiscretizationErrorReport:
        """Compare the discrete response with the analog one over ``band``.

        Parameters
        ----------
        band
            ``(f_lo, f_hi)`` in Hz with ``0 < f_lo < f_hi < fs / 2``
            (``f_lo = 0`` is allowed with linear spacing).
        n
            Number of frequencies.
        spacing
            ``"log"`` (default) or ``"linear"`` spacing of the frequencies.

        Returns
        -------
        DiscretizationErrorReport
            Per-frequency errors; maxima as properties.

        Raises
        ------
        circuitlab.errors.SpecificationError
            If the band is empty, not positive for log spacing, or reaches
            the Nyquist frequency.
        """
        f_lo, f_hi = (float(v) for v in band)
        nyquist = self.fs / 2
        if not (0 <= f_lo < f_hi):
            raise SpecificationError(f"band must satisfy 0 <= f_lo < f_hi, got ({f_lo}, {f_hi})")
        if f_hi >= nyquist:
            raise SpecificationError(
                f"band upper edge {_format_hz(f_hi)} Hz is not below the Nyquist frequency "
                f"{_format_hz(nyquist)} Hz of fs = {_format_hz(self.fs)} Hz; use e.g. "
                f"{_format_hz(0.98 * nyquist)} Hz"
            )
        if spacing == "log":
            if f_lo <= 0:
                raise SpecificationError("log spacing needs f_lo > 0")
            freqs = np.geomspace(f_lo, f_hi, int(n))
        elif spacing == "linear":
            freqs = np.linspace(f_lo, f_hi, int(n))
        else:
            raise SpecificationError(f"unknown spacing {spacing!r}: use 'log' or 'linear'")
        analog = self.analog_response(freqs)
        discrete = self.frequency_response(freqs)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = discrete / analog
            mag = 20 * np.log10(np.abs(ratio))
        phase = np.degrees(np.angle(ratio))
        gd_a = analog_group_delay(self.analog_zeros, self.analog_poles, freqs)
        gd_d = self.group_delay(freqs)
        return DiscretizationErrorReport(
            freqs=_readonly(freqs, float), analog=_readonly(analog), discrete=_readonly(discrete),
            magnitude_error_db=_readonly(mag, float), phase_error_deg=_readonly(phase, float),
            group_delay_analog=_readonly(gd_a, float), group_delay_discrete=_readonly(gd_d, float),
            method=self.method, fs=self.fs, band=(f_lo, f_hi),
        )

    def to_json_dict(self) -> dict[str, Any]:
        """Plain-JSON form: ``z`` and ``p`` as lists of ``[re, im]``, ``k``, ``fs``, ``method``, ``prewarp``."""
        return {
            "z": [[float(r.real), float(r.imag)] for r in self.z],
            "p": [[float(r.real), float(r.imag)] for r in self.p],
            "k": float(self.k),
            "fs": float(self.fs),
            "method": self.method,
            "prewarp": None if self.prewarp is None else float(self.prewarp),
        }

    def summary(self) -> str:
        """Multi-line human-readable description."""
        lines = [f"discrete equivalent ({self.method}"
                 + (f", prewarp {_format_hz(self.prewarp)} Hz" if self.prewarp else "")
                 + f") at fs = {_format_hz(self.fs)} Hz, order {self.order}"]
        lines.append("  zeros: " + ", ".join(f"{r:.6g}" for r in self.z))
        lines.append("  poles: " + ", ".join(f"{r:.6g}" for r in self.p))
        lines.append(f"  gain:  {self.k:.9g}")
        lines.extend(f"  note:  {note}" for note in self.notes)
        return "\n".join(lines)
