"""Spectral tools: Welch PSD (thesis §2.3.5, eq. 2.3-2.5), spectrogram, band energy, band suggestion.

:func:`welch_psd` averages the windowed, squared DFTs of eq. 2.3-2.5; ``scaling`` chooses the
constant (``"density"`` as ``scipy.signal.welch``, ``"spectrum"``, or ``"thesis"``: eq. 2.5
literally).  Inputs ``(n_samples,)`` or ``(n_channels, n_samples)``; outputs have the channel axis
first.  The scalings and defaults: docs/dsp_design.md, "circuitlab.dsp.spectra".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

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

    def to_csv(self, path: str | Path) -> Path:
        """Write ``frequency_hz,ch1,...`` rows (atomically) and return the path."""
        from circuitlab.io.files import atomic_write_text

        header = "frequency_hz," + ",".join(f"ch{i + 1}" for i in range(self.n_channels))
        rows = [header]
        for j, f in enumerate(self.freqs):
            rows.append(",".join([repr(float(f))] + [repr(float(v)) for v in self.psd[:, j]]))
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None, *, channels: Any = None, db: bool = True) -> Any:
        """Plot the PSD of ``channels`` (default all) on ``ax``; return the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        chosen = range(self.n_channels) if channels is None else np.atleast_1d(channels)
        for c in chosen:
            values = self.psd[int(c)]
            if db:
                with np.errstate(divide="ignore"):
                    values = 10 * np.log10(values)
            ax.plot(self.freqs, values, label=f"ch{int(c) + 1}")
        unit = {"density": "V²/Hz", "spectrum": "V²", "thesis": "eq. 2.5"}[self.scaling]
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel(f"PSD ({'dB ' if db else ''}{unit})")
        ax.set_title(f"Welch, {self.window}, {self.nperseg} samples, {self.n_segments} segments")
        ax.grid(True, alpha=0.3)
        if self.n_channels <= 8:
            ax.legend()
        return ax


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

    def to_csv(self, path: str | Path) -> Path:
        """Write long-format rows ``time_s,frequency_hz,ch1,...`` (atomically)."""
        from circuitlab.io.files import atomic_write_text

        rows = ["time_s,frequency_hz," + ",".join(f"ch{i + 1}" for i in range(self.n_channels))]
        for k, t in enumerate(self.times):
            for j, f in enumerate(self.freqs):
                rows.append(",".join([repr(float(t)), repr(float(f))]
                                     + [repr(float(v)) for v in self.power[:, j, k]]))
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None, *, channel: int = 0, db: bool = True) -> Any:
        """Colour map of one channel (dB by default); return the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        values = self.power[channel]
        if db:
            with np.errstate(divide="ignore"):
                values = 10 * np.log10(np.maximum(values, np.finfo(float).tiny))
        mesh = ax.pcolormesh(self.times, self.freqs, values, shading="nearest")
        ax.figure.colorbar(mesh, ax=ax, label="dB" if db else self.scaling)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("frequency (Hz)")
        ax.set_title(f"ch{channel + 1}: {self.window}, {self.nperseg} samples")
        return ax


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

    def to_csv(self, path: str | Path) -> Path:
        """Write ``frequency_hz,active,rest,excess,in_band`` rows (atomically)."""
        from circuitlab.io.files import atomic_write_text

        rows = ["frequency_hz,active,rest,excess,in_band"]
        for f, a, r, e in zip(self.freqs, self.active, self.rest, self.excess):
            inside = int(self.f_low <= f <= self.f_high)
            rows.append(f"{float(f)!r},{float(a)!r},{float(r)!r},{float(e)!r},{inside}")
        return atomic_write_text(path, "\n".join(rows) + "\n")

    def plot(self, ax: Any = None) -> Any:
        """Active and rest PSDs with the suggested band shaded; return the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        ax.semilogy(self.freqs, np.maximum(self.active, 1e-30), label="active (slip)")
        if np.any(self.rest > 0):
            ax.semilogy(self.freqs, np.maximum(self.rest, 1e-30), label="rest")
        ax.axvspan(self.f_low, self.f_high, alpha=0.2, label=f"{self.captured:.0%} band")
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("PSD (V²/Hz)")
        ax.set_title(f"suggested band {self.f_low:.4g}-{self.f_high:.4g} Hz")
        ax.grid(True, alpha=0.3)
        ax.legend()
        return ax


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
