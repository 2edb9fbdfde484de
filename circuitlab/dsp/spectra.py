"""Spectral tools: Welch PSD (thesis §2.3.5, eq. 2.3-2.5), spectrogram, band energy, band suggestion.

:func:`welch_psd` averages the windowed, squared DFTs of eq. 2.3-2.5; ``scaling`` chooses the
constant (``"density"`` as ``scipy.signal.welch``, ``"spectrum"``, or ``"thesis"``: eq. 2.5
literally).  Inputs ``(n_samples,)`` or ``(n_channels, n_samples)``; outputs have the channel axis
first.  The scalings and defaults: docs/dsp_design.md, "circuitlab.dsp.spectra".
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import SpecificationError

__all__ = [
    "WelchPSD",
    "Spectrogram",
    "SuggestedBand",
    "welch_psd",
    "spectrogram",
    "band_energy",
    "suggest_band",
]

Scaling = Literal["density", "spectrum", "thesis"]


def _readonly(array: ArrayLike) -> NDArray[Any]:
    result = np.array(array)
    result.setflags(write=False)
    return result


def _as_channels(x: ArrayLike) -> NDArray[np.float64]:
    data = np.asarray(x, dtype=float)
    if data.ndim == 1:
        data = data[None, :]
    if data.ndim != 2:
        raise SpecificationError(
            f"signal must be (n_samples,) or (n_channels, n_samples), got shape {data.shape}"
        )
    if not np.all(np.isfinite(data)):
        raise SpecificationError("signal contains NaN or infinite samples")
    return data


def _segment_length(
    n_samples: int, fs: float, window_seconds: float | None, nperseg: int | None
) -> int:
    if window_seconds is not None and nperseg is not None:
        raise SpecificationError("give window_seconds or nperseg, not both")
    if window_seconds is not None:
        length = int(round(float(window_seconds) * fs))
    elif nperseg is not None:
        length = int(nperseg)
    else:
        length = min(256, n_samples)
    if length < 2:
        raise SpecificationError(f"segment length must be at least 2 samples, got {length}")
    if length > n_samples:
        raise SpecificationError(
            f"segment of {length} samples is longer than the signal ({n_samples} samples); "
            f"use at most window_seconds = {n_samples / fs:.4g} s"
        )
    return length


def _window(window: str | tuple | ArrayLike, length: int) -> tuple[NDArray[np.float64], str]:
    from scipy.signal import get_window

    if isinstance(window, (str, tuple)):
        try:
            values = get_window(window, length)
        except ValueError as error:
            raise SpecificationError(f"unknown window {window!r}: {error}") from None
        return np.asarray(values, float), str(window)
    values = np.asarray(window, dtype=float).reshape(-1)
    if values.size != length:
        raise SpecificationError(f"window has {values.size} values but the segment {length} samples")
    return values, "custom"


def _segments(
    data: NDArray[np.float64], length: int, step: int, detrend: str | bool | None
) -> NDArray[np.float64]:
    from numpy.lib.stride_tricks import sliding_window_view

    segs = sliding_window_view(data, length, axis=-1)[:, ::step, :]
    if detrend in ("constant",):
        segs = segs - segs.mean(axis=-1, keepdims=True)
    elif detrend == "linear":
        from scipy.signal import detrend as scipy_detrend

        segs = scipy_detrend(segs, axis=-1, type="linear")
    elif detrend in (False, None, "none"):
        segs = np.array(segs)
    else:
        raise SpecificationError(f"unknown detrend {detrend!r}: use 'constant', 'linear' or False")
    return segs


def _prepare(
    x: ArrayLike,
    fs: float,
    window_seconds: float | None,
    nperseg: int | None,
    overlap: float,
    window: str | tuple | ArrayLike,
    detrend: str | bool | None,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], str, int, int, int]:
    """Validate the options and cut ``x`` into detrended segments (shared by Welch and spectrogram)."""
    fs = float(fs)
    if not (np.isfinite(fs) and fs > 0):
        raise SpecificationError(f"fs must be positive, got {fs}")
    data = _as_channels(x)
    length = _segment_length(data.shape[1], fs, window_seconds, nperseg)
    if not (0 <= overlap < 1):
        raise SpecificationError(f"overlap must be in [0, 1), got {overlap}")
    noverlap = int(np.floor(overlap * length))
    step = length - noverlap
    win, win_name = _window(window, length)
    segs = _segments(data, length, step, detrend)
    return fs, segs, win, win_name, length, noverlap, step


def _scale(
    power: NDArray[np.float64], window: NDArray[np.float64], fs: float, length: int, scaling: str
) -> NDArray[np.float64]:
    """Scale |X|^2 (last axis = rfft bins) to the requested one-sided quantity."""
    if scaling == "density":
        power = power / (fs * np.sum(window**2))
    elif scaling == "spectrum":
        power = power / np.sum(window) ** 2
    elif scaling == "thesis":
        return power / (length * np.sum(window**2))
    else:
        raise SpecificationError(f"unknown scaling {scaling!r}: use 'density', 'spectrum' or 'thesis'")
    last = -1 if length % 2 == 0 else None  # Nyquist bin exists only for even lengths
    power[..., 1:last] *= 2.0
    return power


# ---------------------------------------------------------------------------
# Welch PSD
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class WelchPSD:
    """Welch power spectrum of one or more channels.

    Attributes
    ----------
    freqs
        Bin frequencies in Hz, shape ``(n_freqs,)``.
    psd
        Power per channel, shape ``(n_channels, n_freqs)`` (units set by ``scaling``).
    fs
        Sampling rate in Hz.
    nperseg, noverlap
        Segment length and overlap in samples.
    n_segments
        Number of averaged segments ``N``.
    window, detrend, scaling
        How it was computed.
    """

    freqs: NDArray[np.float64]
    psd: NDArray[np.float64]
    fs: float
    nperseg: int
    noverlap: int
    n_segments: int
    window: str
    detrend: str
    scaling: str

    @property
    def resolution(self) -> float:
        """Bin spacing ``fs / nperseg`` in Hz."""
        return self.fs / self.nperseg

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.psd.shape[0])

    def peak_frequency(self, *, f_min: float = 0.0, f_max: float | None = None) -> NDArray[np.float64]:
        """Frequency of the largest bin per channel within ``[f_min, f_max]`` (Hz)."""
        hi = self.fs / 2 if f_max is None else f_max
        mask = (self.freqs >= f_min) & (self.freqs <= hi)
        if not np.any(mask):
            raise SpecificationError(f"no bin between {f_min} and {hi} Hz")
        idx = np.argmax(self.psd[:, mask], axis=1)
        return self.freqs[mask][idx]

    def band_energy(self, band: tuple[float, float]) -> NDArray[np.float64]:
        """Power in ``band`` per channel (see :func:`band_energy`)."""
        return band_energy(self, band)

    def total_power(self) -> NDArray[np.float64]:
        """``sum(psd) * df`` per channel: the mean square of the detrended signal."""
        if self.scaling != "density":
            raise SpecificationError("total power needs scaling='density'")
        return np.sum(self.psd, axis=1) * self.resolution

    def _columns(self) -> dict[str, Any]:
        return {"frequency_hz": self.freqs, **{f"ch{i + 1}": row for i, row in enumerate(self.psd)}}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``frequency_hz``, ``psd`` per channel and how it was computed."""
        return json_safe({"frequency_hz": self.freqs, "psd": self.psd, "fs": self.fs, "nperseg": self.nperseg,
                          "noverlap": self.noverlap, "n_segments": self.n_segments, "window": self.window,
                          "detrend": self.detrend, "scaling": self.scaling})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``frequency_hz,ch1,...`` (exact); atomic when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None, *, channels: Any = None, db: bool = True) -> Any:
        """PSD of ``channels`` (default all) (:func:`~circuitlab.figures.curve_family_figure`); the Figure."""
        from circuitlab.figures import curve_family_figure

        chosen = [int(c) for c in (range(self.n_channels) if channels is None else np.atleast_1d(channels))]
        values = self.psd[chosen]
        if db:
            with np.errstate(divide="ignore"):
                values = 10 * np.log10(values)
        unit = {"density": "V²/Hz", "spectrum": "V²", "thesis": "eq. 2.5"}[self.scaling]
        return curve_family_figure(self.freqs, values, [f"ch{c + 1}" for c in chosen], xlabel="frequency (Hz)",
                                   ylabel=f"PSD ({'dB ' if db else ''}{unit})", ax=ax,
                                   title=f"Welch, {self.window}, {self.nperseg} samples, {self.n_segments} segments")


def welch_psd(
    x: ArrayLike,
    fs: float,
    *,
    window_seconds: float | None = None,
    nperseg: int | None = None,
    overlap: float = 0.5,
    window: str | tuple | ArrayLike = "hamming",
    detrend: str | bool = "constant",
    scaling: Scaling = "density",
) -> WelchPSD:
    """Welch power spectrum (thesis eq. 2.3-2.5), channels axis first.

    Parameters
    ----------
    x
        Signal, ``(n_samples,)`` or ``(n_channels, n_samples)``, in volts.
    fs
        Sampling rate in Hz.
    window_seconds, nperseg
        Segment length in seconds or in samples (one of them; default
        ``min(256, n_samples)`` samples).  The thesis uses 60-100 ms windows.
    overlap
        Fraction of a segment shared with the next one, ``0 <= overlap < 1``
        (``noverlap = floor(overlap * nperseg)``; thesis: 0.5).
    window
        Window name or tuple for ``scipy.signal.get_window`` (default Hamming),
        or the window values.
    detrend
        ``"constant"`` (default), ``"linear"`` or ``False``.
    scaling
        ``"density"`` (V²/Hz), ``"spectrum"`` (V²) or ``"thesis"`` (eq. 2.5).

    Raises
    ------
    circuitlab.errors.SpecificationError
        For a segment longer than the signal, a bad overlap, window, detrend
        or scaling, or non-finite samples.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(3800) / 380.0
    >>> result = welch_psd(np.sin(2 * np.pi * 20.0 * t), 380.0, window_seconds=0.5)
    >>> result.psd.shape, float(result.peak_frequency()[0])
    ((1, 96), 20.0)
    """
    fs, segs, win, win_name, length, noverlap, step = _prepare(
        x, fs, window_seconds, nperseg, overlap, window, detrend
    )
    spectra = np.fft.rfft(segs * win, axis=-1)
    power = np.mean(spectra.real**2 + spectra.imag**2, axis=1)
    psd = _scale(power, win, fs, length, scaling)
    freqs = np.fft.rfftfreq(length, 1 / fs)
    return WelchPSD(
        freqs=_readonly(freqs), psd=_readonly(psd), fs=fs, nperseg=length, noverlap=noverlap,
        n_segments=int(segs.shape[1]), window=win_name, detrend=str(detrend), scaling=scaling,
    )


# ---------------------------------------------------------------------------
# spectrogram
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Spectrogram:
    """Short-time power spectrum.

    Attributes
    ----------
    times
        Segment centres in seconds from the first sample, ``(n_times,)``.
    freqs
        Bin frequencies in Hz, ``(n_freqs,)``.
    power
        ``(n_channels, n_freqs, n_times)``, scaled as in :func:`welch_psd`.
    fs, nperseg, noverlap, window, scaling
        How it was computed.
    """

    times: NDArray[np.float64]
    freqs: NDArray[np.float64]
    power: NDArray[np.float64]
    fs: float
    nperseg: int
    noverlap: int
    window: str
    scaling: str

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.power.shape[0])

    def _columns(self) -> dict[str, Any]:
        times, freqs = np.meshgrid(self.times, self.freqs, indexing="ij")  # time-major rows
        columns: dict[str, Any] = {"time_s": times.ravel(), "frequency_hz": freqs.ravel()}
        columns.update({f"ch{i + 1}": self.power[i].T.ravel() for i in range(self.n_channels)})
        return columns

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: ``time_s``, ``frequency_hz``, ``power`` ``(channel, frequency, time)``, settings."""
        return json_safe({"time_s": self.times, "frequency_hz": self.freqs, "power": self.power, "fs": self.fs,
                          "nperseg": self.nperseg, "noverlap": self.noverlap, "window": self.window,
                          "scaling": self.scaling})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """Long-format CSV ``time_s,frequency_hz,ch1,...`` (exact); atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None, *, channel: int = 0, db: bool = True) -> Any:
        """Colour map of one channel (dB by default) on a :func:`~circuitlab.figures.new_figure`; the Figure."""
        from circuitlab.figures import new_figure

        figure, ax = new_figure() if ax is None else (ax.figure, ax)
        values = self.power[channel]
        if db:
            with np.errstate(divide="ignore"):
                values = 10 * np.log10(np.maximum(values, np.finfo(float).tiny))
        mesh = ax.pcolormesh(self.times, self.freqs, values, shading="nearest")
        figure.colorbar(mesh, ax=ax, label="dB" if db else self.scaling)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("frequency (Hz)")
        ax.set_title(f"ch{channel + 1}: {self.window}, {self.nperseg} samples")
        return figure


def spectrogram(
    x: ArrayLike,
    fs: float,
    *,
    window_seconds: float | None = None,
    nperseg: int | None = None,
    overlap: float = 0.5,
    window: str | tuple | ArrayLike = "hamming",
    detrend: str | bool = "constant",
    scaling: Scaling = "density",
) -> Spectrogram:
    """Spectrogram: the per-segment terms ``P_m`` of eq. 2.4 before averaging.

    Parameters
    ----------
    x, fs, window_seconds, nperseg, overlap, window, detrend, scaling
        As for :func:`welch_psd` (signal in volts, sampling rate in Hz).

    Returns
    -------
    Spectrogram
        ``power`` of shape ``(n_channels, n_freqs, n_times)``."""
    fs, segs, win, win_name, length, noverlap, step = _prepare(
        x, fs, window_seconds, nperseg, overlap, window, detrend
    )
    spectra = np.fft.rfft(segs * win, axis=-1)
    power = _scale(spectra.real**2 + spectra.imag**2, win, fs, length, scaling)
    times = (length / 2 + step * np.arange(segs.shape[1])) / fs
    return Spectrogram(
        times=_readonly(times), freqs=_readonly(np.fft.rfftfreq(length, 1 / fs)),
        power=_readonly(np.moveaxis(power, 1, 2)), fs=fs, nperseg=length, noverlap=noverlap,
        window=win_name, scaling=scaling,
    )


# ---------------------------------------------------------------------------
# band energy and band suggestion
# ---------------------------------------------------------------------------


def band_energy(psd: WelchPSD, band: tuple[float, float]) -> NDArray[np.float64]:
    """Power (V²) per channel in the bins with ``f_lo <= f <= f_hi``: ``sum(psd[bins]) * df``.

    With ``band = (0, fs/2)`` this is the mean square of the detrended signal (Parseval).

    Parameters
    ----------
    psd
        A ``scaling="density"`` :class:`WelchPSD`.
    band
        ``(f_lo, f_hi)`` in Hz.

    Examples
    --------
    A 1 V sine at 100 Hz has a mean square of 0.5 V², all of it near 100 Hz:

    >>> t = np.arange(4000) / 2000.0
    >>> psd = welch_psd(np.sin(2 * np.pi * 100 * t), 2000.0)
    >>> band_energy(psd, (0, 1000)).round(2), band_energy(psd, (90, 110)).round(2)
    (array([0.5]), array([0.5]))
    """
    if psd.scaling != "density":
        raise SpecificationError("band energy needs a PSD with scaling='density'")
    lo, hi = float(band[0]), float(band[1])
    if not lo <= hi:
        raise SpecificationError(f"band must satisfy f_lo <= f_hi, got ({lo}, {hi})")
    mask = (psd.freqs >= lo) & (psd.freqs <= hi)
    return np.sum(psd.psd[:, mask], axis=1) * psd.resolution


@dataclass(frozen=True, eq=False)
class SuggestedBand:
    """Narrowest band holding a given fraction of the excess (active minus rest) power.

    Attributes
    ----------
    f_low, f_high
        Band edges in Hz (bin centres).
    fraction
        Requested fraction of the excess power.
    captured
        Fraction actually inside ``[f_low, f_high]`` (>= ``fraction``).
    freqs
        Bin frequencies (Hz).
    excess
        Channel-averaged ``max(active - rest, 0)`` per bin (V²/Hz).
    active, rest
        Channel-averaged PSDs (``rest`` is zeros when no rest segment was given).
    """

    f_low: float
    f_high: float
    fraction: float
    captured: float
    freqs: NDArray[np.float64]
    excess: NDArray[np.float64]
    active: NDArray[np.float64]
    rest: NDArray[np.float64]

    def _columns(self) -> dict[str, Any]:
        inside = (self.freqs >= self.f_low) & (self.freqs <= self.f_high)
        return {"frequency_hz": self.freqs, "active": self.active, "rest": self.rest, "excess": self.excess,
                "in_band": inside.astype(int)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: the band, the fractions and the :meth:`to_csv` columns."""
        return json_safe({"f_low": self.f_low, "f_high": self.f_high, "fraction": self.fraction,
                          "captured": self.captured, **self._columns()})

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``frequency_hz,active,rest,excess,in_band`` (exact); atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None) -> Any:
        """Active and rest PSDs with the band shaded (:func:`~circuitlab.figures.curve_family_figure`); the Figure."""
        from circuitlab.figures import curve_family_figure

        curves, labels = [np.maximum(self.active, 1e-30)], ["active (slip)"]
        if np.any(self.rest > 0):
            curves.append(np.maximum(self.rest, 1e-30))
            labels.append("rest")
        figure = curve_family_figure(self.freqs, curves, labels, xlabel="frequency (Hz)", ylabel="PSD (V²/Hz)",
                                     bands=[(self.f_low, self.f_high, f"{self.captured:.0%} band")], ax=ax,
                                     title=f"suggested band {self.f_low:.4g}-{self.f_high:.4g} Hz")
        figure.axes[0].set_yscale("log")
        return figure


def suggest_band(
    active: WelchPSD,
    rest: WelchPSD | None = None,
    *,
    fraction: float = 0.9,
    f_min: float = 0.0,
    f_max: float | None = None,
) -> SuggestedBand:
    """Narrowest contiguous band holding ``fraction`` of the slip-phase excess power.

    The excess is ``max(active - rest, 0)`` per bin, averaged over channels;
    it is what a band-pass should keep to separate slip from rest.

    Parameters
    ----------
    active
        PSD of the slip (active) segment, ``scaling="density"``.
    rest
        PSD of a rest segment with the same ``fs`` and ``nperseg`` (optional).
    fraction
        Fraction of the excess power the band must hold, ``0 < fraction <= 1``.
    f_min, f_max
        Only bins in ``[f_min, f_max]`` are considered (e.g. ``f_min = 1`` to
        ignore DC drift).

    Raises
    ------
    circuitlab.errors.SpecificationError
        If the PSDs do not share bins, or there is no excess power.
    """
    if not (0 < fraction <= 1):
        raise SpecificationError(f"fraction must be in (0, 1], got {fraction}")
    if active.scaling != "density" or (rest is not None and rest.scaling != "density"):
        raise SpecificationError("suggest_band needs PSDs with scaling='density'")
    act = np.mean(active.psd, axis=0)
    if rest is not None:
        if rest.freqs.shape != active.freqs.shape or not np.allclose(rest.freqs, active.freqs):
            raise SpecificationError(
                "active and rest PSDs must use the same fs and segment length"
            )
        rst = np.mean(rest.psd, axis=0)
    else:
        rst = np.zeros_like(act)
    hi = active.fs / 2 if f_max is None else float(f_max)
    considered = (active.freqs >= f_min) & (active.freqs <= hi)
    excess = np.where(considered, np.maximum(act - rst, 0.0), 0.0)
    total = float(np.sum(excess))
    if total <= 0:
        raise SpecificationError("the active segment has no power above the rest segment")
    # two pointers: narrowest window [i, j] with sum >= fraction * total
    target = fraction * total * (1 - 1e-12)
    cumulative = np.concatenate([[0.0], np.cumsum(excess)])
    best = (0, excess.size - 1)
    j = 0
    for i in range(excess.size):
        while j < excess.size and cumulative[j + 1] - cumulative[i] < target:
            j += 1
        if j >= excess.size:
            break
        if (j - i) < (best[1] - best[0]):
            best = (i, j)
    i, j = best
    captured = float((cumulative[j + 1] - cumulative[i]) / total)
    return SuggestedBand(
        f_low=float(active.freqs[i]), f_high=float(active.freqs[j]), fraction=float(fraction),
        captured=captured, freqs=active.freqs, excess=_readonly(excess), active=_readonly(act),
        rest=_readonly(rst),
    )
