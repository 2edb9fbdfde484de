"""Synthetic slip trials with ground truth (the thesis protocols, §4.3.2).

A trial (contact, hold, slip, release) is rendered per channel as contact level, slip
vibration (gratings: eq. 2.6; rough surfaces: band-limited noise, §2.4.2), transients and
sensor noise given as a density, all from one seed, so a trial is the same continuous-time
signal at every rendering rate.  The model and its assumed amplitudes: docs/dsp_design.md,
"circuitlab.dsp.trials".
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.budgets import require, require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import SpecificationError

__all__ = [
    "Grating",
    "RoughSurface",
    "SlideSegment",
    "TrialProtocol",
    "TransientEvent",
    "GroundTruth",
    "Trial",
    "mems_protocol",
    "fsr_protocol",
    "mems_thesis_protocol",
    "fsr_thesis_protocol",
    "generate_trial",
    "generate_trials",
    "roughness_bandwidth",
    "trial_bytes",
    "PROTOCOLS",
]

#: working arrays of one rendered trial: time-length vectors (time, force, motion, envelopes)
#: and channel x time arrays (vibration, transients, noise and its complex spectrum, signals)
_TIME_VECTORS = 8
_CHANNEL_ARRAYS = 10


def roughness_bandwidth(roughness: float) -> float:
    """Upper edge (Hz) of slip vibration for a surface of roughness ``Ra`` (m).

    Log-log interpolation through the anchors of thesis §2.4.2 (100 Hz at 0.2 um, 700 Hz at
    3.2 um), extrapolated along the same power law.

    Parameters
    ----------
    roughness
        Arithmetic mean roughness ``Ra`` in metres (> 0).

    Examples
    --------
    >>> round(roughness_bandwidth(0.2e-6), 6), round(roughness_bandwidth(0.8e-6), 1)
    (100.0, 264.6)
    """
    if not roughness > 0:
        raise SpecificationError(f"roughness must be positive, got {roughness}")
    exponent = math.log(7.0) / math.log(16.0)
    return 100.0 * (roughness / 0.2e-6) ** exponent


@dataclass(frozen=True)
class Grating:
    """Periodic grating stimulus.

    Attributes
    ----------
    pitch
        Spatial period ``dp`` in m (thesis: 400, 440, 480 um).
    harmonic_ratio
        Amplitude ratio between successive harmonics.
    n_harmonics
        Largest harmonic number rendered (those >= 0.45 fs are skipped).
    texture_noise
        RMS of the band-limited texture noise relative to the fundamental peak.
    """

    pitch: float
    harmonic_ratio: float = 0.4
    n_harmonics: int = 6
    texture_noise: float = 0.15

    def fundamental(self, velocity: float) -> float:
        """Fundamental frequency ``v / dp`` in Hz for a velocity in m/s."""
        return velocity / self.pitch


@dataclass(frozen=True)
class RoughSurface:
    """Randomly rough surface.

    Attributes
    ----------
    roughness
        Average roughness ``Ra`` in m (thesis: 0.2, 0.8, 3.2 um).
    bandwidth
        Low-pass corner of the vibration in Hz (default: :func:`roughness_bandwidth`).
    high_pass
        High-pass corner in Hz (removes the quasi-static part).
    channel_correlation
        Fraction of vibration power common to all channels.
    """

    roughness: float
    bandwidth: float | None = None
    high_pass: float = 20.0
    channel_correlation: float = 0.5

    def corner(self) -> float:
        """Low-pass corner in Hz."""
        return roughness_bandwidth(self.roughness) if self.bandwidth is None else float(self.bandwidth)


@dataclass(frozen=True)
class SlideSegment:
    """One constant-velocity ramp of the slide: ``distance`` (m) in ``duration`` (s)."""

    distance: float
    duration: float

    @property
    def velocity(self) -> float:
        """Velocity in m/s."""
        return self.distance / self.duration


@dataclass(frozen=True)
class TrialProtocol:
    """Everything that defines a synthetic trial (times in s, levels in V).

    Attributes
    ----------
    name
        Protocol name (``"mems"``, ``"fsr"`` or custom).
    fs
        Sampling rate in Hz.
    n_channels
        Number of channels.
    duration
        Trial length.
    contact_time, contact_rise
        Start and duration of the normal-force rise.
    slip_start
        First platform (or fingertip) movement.
    slide
        Constant-velocity segments, back to back from ``slip_start``.
    release_delay, release_fall
        Release starts ``release_delay`` after the slide ends and lasts ``release_fall``.
    stimulus
        :class:`Grating` or :class:`RoughSurface`.
    contact_level
        Static output for full contact (V).
    vibration_amplitude
        Grating: fundamental peak (V); rough surface: RMS at 4 cm/s, 0.8 um (V).
    noise_rms
        Sensor noise (V RMS over ``noise_bandwidth``), Gaussian, independent per channel.
    noise_bandwidth
        Sensor noise bandwidth (Hz): the noise is white up to it, with the density
        ``noise_rms / sqrt(noise_bandwidth)`` V/sqrt(Hz) (:attr:`noise_density`), and
        its realization does not depend on ``fs`` (the DAQ-rate samples are the same
        whether a trial is rendered at the DAQ rate or at 100 kHz and subsampled).
    good_contact, poor_contact
        Ranges of the contact quality ``g`` for good and poor channels.
    poor_contact_probability
        Probability that a channel has poor contact.
    channel_spread
        Range of unit positions along the sliding axis (m).
    onset_distance, stop_time
        Vibration build-up distance (m) and decay time at the end of motion (s).
    contact_ringing, ringing_band, ringing_decay
        Ringing at contact and release: peak (V), frequency range (Hz), decay (s).
    n_taps, tap_amplitude, tap_band, tap_decay
        Taps: count, peak (V), frequency range (Hz), decay time constant (s).
    n_bumps, bump_amplitude, bump_duration
        Bumps: count, peak (V), duration range (s).
    event_margin
        Minimum distance of taps and bumps from contact, slip and release (s).
    slip_start_displacement
        Displacement (m) at which the ground-truth slip start is declared:
        0 is the first instant of motion; the thesis declares it at the first
        encoder step, 3-5 um of movement (eq. 4.11, §4.4.1, Fig. 4.11 caption).
    """

    name: str
    fs: float
    n_channels: int
    duration: float
    contact_time: float
    contact_rise: float
    slip_start: float
    slide: tuple[SlideSegment, ...]
    release_delay: float
    release_fall: float
    stimulus: Grating | RoughSurface
    contact_level: float
    vibration_amplitude: float
    noise_rms: float
    noise_bandwidth: float = 20e3
    good_contact: tuple[float, float] = (0.5, 1.0)
    poor_contact: tuple[float, float] = (0.02, 0.2)
    poor_contact_probability: float = 0.25
    channel_spread: float = 4.7e-3
    onset_distance: float = 0.1e-3
    stop_time: float = 0.02
    contact_ringing: float = 0.02
    ringing_band: tuple[float, float] = (8.0, 30.0)
    ringing_decay: float = 0.04
    n_taps: int = 2
    tap_amplitude: float = 0.04
    tap_band: tuple[float, float] = (40.0, 90.0)
    tap_decay: float = 0.01
    n_bumps: int = 1
    bump_amplitude: float = 0.1
    bump_duration: tuple[float, float] = (0.03, 0.08)
    event_margin: float = 0.15
    slip_start_displacement: float = 0.0

    @property
    def declared_slip_start(self) -> float:
        """Ground-truth slip start (s): when the displacement reaches ``slip_start_displacement``."""
        remaining = float(self.slip_start_displacement)
        start = self.slip_start
        for segment in self.slide:
            if remaining <= segment.distance:
                return start + remaining / segment.velocity
            remaining -= segment.distance
            start += segment.duration
        return self.slip_end

    @property
    def slip_end(self) -> float:
        """End of the slide (s)."""
        return self.slip_start + sum(s.duration for s in self.slide)

    @property
    def noise_density(self) -> float:
        """Sensor noise density in V/sqrt(Hz) (one-sided, flat up to ``noise_bandwidth``)."""
        return self.noise_rms / math.sqrt(self.noise_bandwidth)

    @property
    def release_start(self) -> float:
        """Start of the release (s)."""
        return self.slip_end + self.release_delay

    def validate(self) -> None:
        """Raise :class:`~circuitlab.errors.SpecificationError` if the phases are inconsistent."""
        if not (self.fs > 0 and self.n_channels >= 1 and self.duration > 0):
            raise SpecificationError("fs, n_channels and duration must be positive")
        if not (self.noise_bandwidth > 0 and math.isfinite(self.noise_bandwidth)):
            raise SpecificationError(f"noise_bandwidth must be a positive number of Hz, got {self.noise_bandwidth!r}")
        if not self.slide:
            raise SpecificationError("the slide needs at least one segment")
        if not 0.0 <= self.slip_start_displacement < sum(s.distance for s in self.slide):
            raise SpecificationError(
                f"slip_start_displacement = {self.slip_start_displacement!r} m must lie in "
                "[0, slide length)"
            )
        if any(s.distance <= 0 or s.duration <= 0 for s in self.slide):
            raise SpecificationError("slide segments need positive distance and duration")
        order = [0.0, self.contact_time, self.contact_time + self.contact_rise, self.slip_start,
                 self.slip_end, self.release_start, self.release_start + self.release_fall,
                 self.duration]
        if any(b < a for a, b in zip(order, order[1:])):
            raise SpecificationError(
                "phases out of order: need 0 <= contact <= contact end <= slip start <= slip end "
                "<= release <= release end <= duration"
            )
        nyquist = self.fs / 2
        if isinstance(self.stimulus, RoughSurface):
            if self.stimulus.corner() >= 0.45 * self.fs:
                raise SpecificationError(
                    f"rough-surface bandwidth {self.stimulus.corner():.4g} Hz needs fs > "
                    f"{self.stimulus.corner() / 0.45:.4g} Hz (fs = {self.fs:.4g} Hz)"
                )
        else:
            top = max(s.velocity for s in self.slide) / self.stimulus.pitch
            if top >= 0.45 * self.fs:
                raise SpecificationError(
                    f"grating fundamental {top:.4g} Hz is too close to the Nyquist frequency "
                    f"{nyquist:.4g} Hz"
                )


def mems_protocol(*, pitch_um: float = 400.0, **overrides: Any) -> TrialProtocol:
    """MEMS protocol (thesis §4.3.2, Fig. 4.14): 16 channels, fs 380 Hz, 6.5 s, double-ramp slide.

    Contact at 0.5 s, slip 2.0-4.5 s, release at 5.3 s: 2 s of non-slip time on each side.

    Parameters
    ----------
    pitch_um
        Grating period in um (thesis: 400, 440, 480).
    **overrides
        Any :class:`TrialProtocol` field.

    Examples
    --------
    >>> protocol = mems_protocol()
    >>> protocol.fs, protocol.n_channels, protocol.duration, protocol.slip_start, protocol.slip_end
    (380.0, 16, 6.5, 2.0, 4.5)
    """
    base = TrialProtocol(
        name="mems", fs=380.0, n_channels=16, duration=6.5, contact_time=0.5, contact_rise=0.25,
        slip_start=2.0, slide=(SlideSegment(10e-3, 1.5), SlideSegment(10e-3, 1.0)),
        release_delay=0.8, release_fall=0.25, stimulus=Grating(pitch=pitch_um * 1e-6),
        contact_level=0.5, vibration_amplitude=0.015, noise_rms=0.0015, noise_bandwidth=7.6e3,
    )
    return _override(base, overrides)


def fsr_protocol(*, speed_cm_s: float = 4.0, roughness_um: float = 0.8, **overrides: Any) -> TrialProtocol:
    """FSR protocol (thesis §4.3.2): one channel at 2 kHz; contact 0.3 s, a 2 cm slide from 1.0 s.

    Parameters
    ----------
    speed_cm_s
        Slide velocity in cm/s (thesis: 2, 4, 8).
    roughness_um
        Surface roughness in um (thesis: 0.2, 0.8, 3.2).
    **overrides
        Any :class:`TrialProtocol` field; release is 0.5 s after the slide, then 0.5 s of rest.
    """
    velocity = speed_cm_s * 1e-2
    slide_time = 0.02 / velocity
    base = TrialProtocol(
        name="fsr", fs=2_000.0, n_channels=1, duration=1.0 + slide_time + 0.5 + 0.1 + 0.5,
        contact_time=0.3, contact_rise=0.1, slip_start=1.0, slide=(SlideSegment(0.02, slide_time),),
        release_delay=0.5, release_fall=0.1, stimulus=RoughSurface(roughness=roughness_um * 1e-6),
        contact_level=1.5, vibration_amplitude=0.010, noise_rms=0.002,
        good_contact=(0.8, 1.0), poor_contact_probability=0.0, channel_spread=0.0,
        contact_ringing=0.03, ringing_band=(30.0, 120.0), ringing_decay=0.02,
        tap_amplitude=0.03, tap_band=(150.0, 400.0), tap_decay=0.005,
        bump_amplitude=0.2, bump_duration=(0.02, 0.05), event_margin=0.1,
    )
    return _override(base, overrides)


def mems_thesis_protocol(*, pitch_um: float = 400.0, extra_events: bool = False,
                         **overrides: Any) -> TrialProtocol:
    """The MEMS protocol calibrated to the thesis' stated conditions (§4.3.2, §4.4.1).

    Unlike :func:`mems_protocol`: no taps or bumps, the slip starts at the first 4 um encoder step
    (eq. 4.11), and the vibration starts with the motion.  Each change, its thesis source, and the
    assumptions kept (amplitude, contact quality, noise): docs/slip.md, "Calibrated trials".

    Parameters
    ----------
    pitch_um
        Grating period in um (thesis: 400, 440, 480).
    extra_events
        Add taps and a bump in the hold phases (not in the thesis protocol).
    **overrides
        Any :class:`TrialProtocol` field.

    Examples
    --------
    >>> protocol = mems_thesis_protocol()
    >>> protocol.name, protocol.onset_distance, protocol.slip_start_displacement
    ('mems-thesis', 0.0, 4e-06)
    """
    values: dict[str, Any] = dict(onset_distance=0.0, slip_start_displacement=4e-6)
    if not extra_events:
        values.update(n_taps=0, n_bumps=0)
    values.update(overrides)
    protocol = mems_protocol(pitch_um=pitch_um, **values)
    return replace(protocol, name="mems-thesis")


def fsr_thesis_protocol(*, speed_cm_s: float = 4.0, roughness_um: float = 0.8, extra_events: bool = False,
                        band_hz: tuple[float, float] = (500.0, 5e3), **overrides: Any) -> TrialProtocol:
    """The FSR protocol with the vibration where the stage of §4.4.2 looks (docs/slip.md, "Calibrated trials").

    Parameters
    ----------
    speed_cm_s, roughness_um
        Slide velocity, cm/s, and surface roughness, µm (thesis: 2, 4, 8 cm/s; 0.2, 0.8, 3.2 µm).
    extra_events, band_hz
        Add the taps and bump of :func:`fsr_protocol`; high-pass and low-pass corners of the vibration, Hz.
    **overrides
        Any :class:`TrialProtocol` field.
    """
    high_pass, low_pass = (float(v) for v in band_hz)
    if not 0.0 < high_pass < low_pass:
        raise SpecificationError(f"band_hz = {band_hz!r}: need 0 < high-pass < low-pass (Hz)")
    stimulus = RoughSurface(roughness=roughness_um * 1e-6, bandwidth=low_pass, high_pass=high_pass)
    # rendered at 100 kHz for the analog stage (docs/slip.md, "Calibrated trials")
    values: dict[str, Any] = dict(fs=100e3, stimulus=stimulus, onset_distance=0.0,
                                  slip_start_displacement=0.0)
    if not extra_events:  # the thesis protocol has contact, slide and release only
        values.update(n_taps=0, n_bumps=0)
    values.update(overrides)
    protocol = fsr_protocol(speed_cm_s=speed_cm_s, roughness_um=roughness_um, **values)
    return replace(protocol, name="fsr-thesis")


PROTOCOLS = {"mems": mems_protocol, "fsr": fsr_protocol, "mems-thesis": mems_thesis_protocol,
             "fsr-thesis": fsr_thesis_protocol}


def _override(base: TrialProtocol, overrides: dict[str, Any]) -> TrialProtocol:
    names = {f.name for f in fields(TrialProtocol)}
    unknown = sorted(set(overrides) - names)
    if unknown:
        raise SpecificationError(f"unknown protocol option(s): {', '.join(unknown)}")
    protocol = replace(base, **overrides) if overrides else base
    protocol.validate()
    return protocol


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TransientEvent:
    """A transient that is not slip: ``kind`` in {"contact", "release", "tap", "bump"}."""

    kind: str
    time: float
    duration: float


@dataclass(frozen=True)
class GroundTruth:
    """Phase boundaries (s) and non-slip transients of a trial.

    Attributes
    ----------
    contact_start, contact_end
        Normal-force rise.
    slip_start, slip_end
        First and last instant of motion (slip start = first platform movement).
    release_start, release_end
        Normal-force fall.
    velocity_changes
        Start time and velocity (m/s) of each slide segment.
    events
        Contact/release ringing, taps and bumps.
    """

    contact_start: float
    contact_end: float
    slip_start: float
    slip_end: float
    release_start: float
    release_end: float
    velocity_changes: tuple[tuple[float, float], ...]
    events: tuple[TransientEvent, ...]

    @property
    def slip_duration(self) -> float:
        """Slip duration in s."""
        return self.slip_end - self.slip_start

    def slip_mask(self, time: NDArray[np.float64]) -> NDArray[np.bool_]:
        """True for samples with ``slip_start <= t < slip_end``."""
        t = np.asarray(time, dtype=float)
        return (t >= self.slip_start) & (t < self.slip_end)

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form."""
        return asdict(self)


@dataclass(frozen=True, eq=False)
class Trial:
    """One synthetic trial.

    Attributes
    ----------
    time
        Sample times in s, ``(n_samples,)``.
    signals
        Sensor outputs in V, ``(n_channels, n_samples)``.
    fs
        Sampling rate in Hz.
    ground_truth
        Phase boundaries and transients.
    protocol
        The protocol rendered (all parameters).
    seed
        Seed of ``numpy.random.default_rng``.
    channel_gains
        Contact quality ``g`` per channel.
    position
        Stimulus displacement in m, ``(n_samples,)``.
    """

    time: NDArray[np.float64]
    signals: NDArray[np.float64]
    fs: float
    ground_truth: GroundTruth
    protocol: TrialProtocol
    seed: int
    channel_gains: NDArray[np.float64]
    position: NDArray[np.float64]

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.signals.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.signals.shape[1])

    @property
    def slip_mask(self) -> NDArray[np.bool_]:
        """Boolean ground-truth slip flag per sample."""
        return self.ground_truth.slip_mask(self.time)

    def segment(self, start: float, stop: float) -> NDArray[np.float64]:
        """Signals with ``start <= t < stop``, ``(n_channels, n)``."""
        mask = (self.time >= start) & (self.time < stop)
        return self.signals[:, mask]

    def subsample(self, factor: int) -> Trial:
        """Every ``factor``-th sample (an ADC without anti-alias filter).

        Use it to render a trial at a high internal rate (for an analog
        simulation) and obtain the DAQ-rate signals of the same realization.
        """
        factor = int(factor)
        if factor < 1:
            raise SpecificationError("subsample factor must be a positive integer")
        return replace(
            self, time=_readonly(self.time[::factor]), signals=_readonly(self.signals[:, ::factor]),
            fs=self.fs / factor, position=_readonly(self.position[::factor]),
        )

    def _columns(self) -> dict[str, Any]:
        return {"time_s": self.time, **{f"ch{i + 1}": row for i, row in enumerate(self.signals)}}

    def to_csv(self, path: str | Path | None = None, *, inputs: Any = ()) -> str:
        """CSV ``time_s,ch1,...,chN`` (exact; read by ``circuitlab.io.recordings``); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: seed, protocol name, ``fs``, ground truth, channel gains, times and signals."""
        return json_safe({"seed": self.seed, "protocol": self.protocol.name, "fs": self.fs,
                          "ground_truth": self.ground_truth.to_dict(), "channel_gains": self.channel_gains,
                          "time_s": self.time, "signals": self.signals, "position_m": self.position})

    def ground_truth_json(self) -> str:
        """Ground truth, seed and protocol name as a JSON string."""
        payload = {"seed": self.seed, "protocol": self.protocol.name, "fs": self.fs,
                   "ground_truth": self.ground_truth.to_dict(),
                   "channel_gains": [float(g) for g in self.channel_gains]}
        return json.dumps(payload, indent=2)

    def plot(self, ax: Any = None, *, channels: Any = None) -> Any:
        """Signals (:func:`~circuitlab.figures.transient_figure`, ms axis), slip shaded, taps and bumps marked."""
        from circuitlab.figures import transient_figure

        chosen = range(min(self.n_channels, 4)) if channels is None else np.atleast_1d(channels)
        figure = transient_figure(self.time, {f"ch{int(c) + 1}": self.signals[int(c)] for c in chosen}, ax=ax,
                                  title=f"{self.protocol.name} trial, seed {self.seed}")
        axes = figure.axes[0] if ax is None else ax
        gt = self.ground_truth
        axes.axvspan(gt.slip_start * 1e3, gt.slip_end * 1e3, alpha=0.15, color="tab:red", label="slip")
        for event in gt.events:
            if event.kind in ("tap", "bump"):
                axes.axvline(event.time * 1e3, color="k", ls=":", lw=0.8)
        axes.set_ylabel("sensor output (V)")
        return figure


def _readonly(array: Any) -> NDArray[Any]:
    result = np.array(array)
    result.setflags(write=False)
    return result


# ---------------------------------------------------------------------------
# rendering
# ---------------------------------------------------------------------------


def _raised_cosine_step(t: NDArray, start: float, width: float) -> NDArray:
    if width <= 0:
        return (t >= start).astype(float)
    u = np.clip((t - start) / width, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def _displacement(t: NDArray, protocol: TrialProtocol) -> tuple[NDArray, list[tuple[float, float]]]:
    x = np.zeros_like(t)
    start = protocol.slip_start
    changes = []
    for seg in protocol.slide:
        changes.append((start, seg.velocity))
        inside = np.clip(t - start, 0.0, seg.duration)
        x = x + np.where(t > start, seg.velocity * inside, 0.0)
        start += seg.duration
    return x, changes


def _fourier_noise(rng: np.random.Generator, shape: tuple[int, ...], period: float, n: int, fs: float,
                   magnitude: Any, f_max: float, *, normalize: bool) -> NDArray:
    """Gaussian noise as a random Fourier series, sampled at ``t_j = j / fs``.

    ``x(t) = 2 Re sum_{k=1..K} c_k exp(2 pi i k t / period)`` with ``K =
    floor(f_max * period)`` and ``c_k`` complex Gaussian with ``E|c_k|**2 =
    |magnitude(k / period)|**2 / 2`` (scaled so that the variance is 1 for a
    flat ``magnitude``: one-sided PSD ``1 / f_max`` up to ``f_max``).  The
    coefficients are drawn on this frequency grid, which does not depend on
    ``fs``: the same seed gives the same continuous-time realization at every
    rendering rate, sampled at ``j / fs`` (components above ``fs / 2`` alias, as
    in an ADC without anti-alias filter).  Exact (to rounding) when
    ``period * fs`` is an integer, as in every preset; otherwise the period is
    ``n / fs`` and the realization depends slightly on ``fs``.  With
    ``normalize`` every row is scaled to unit mean square over the period
    (Parseval, independent of ``fs``).
    """
    if not abs(period * fs - n) <= 1e-9 * max(n, 1):
        period = n / fs
    count = int(math.floor(f_max * period + 1e-9))
    if count < 1:
        return np.zeros(shape + (n,))
    freqs = np.arange(1, count + 1) / period
    weight = np.abs(np.asarray(magnitude(freqs), dtype=float))
    if not normalize:
        weight = weight / math.sqrt(count)
    coeff = (rng.standard_normal(shape + (count,)) + 1j * rng.standard_normal(shape + (count,)))
    coeff *= 0.5 * weight  # E|c_k|^2 = weight^2 / 2: each k adds weight^2 to the variance
    if normalize:
        power = 2 * np.sum(np.abs(coeff) ** 2, axis=-1, keepdims=True)
        coeff /= np.sqrt(np.where(power > 0, power, 1.0))
    rows = coeff.reshape(-1, count)
    if count < n / 2:
        spectrum = np.zeros((rows.shape[0], n // 2 + 1), dtype=complex)
        spectrum[:, 1:count + 1] = rows
        out = np.fft.irfft(spectrum, n, axis=-1) * n
    else:  # fold the components above fs/2 onto the n bins (exact aliasing)
        k = np.arange(1, count + 1)
        pos, neg = k % n, (-k) % n
        out = np.empty((rows.shape[0], n))
        for r, row in enumerate(rows):
            full = (np.bincount(pos, row.real, n) + np.bincount(neg, row.real, n)
                    + 1j * (np.bincount(pos, row.imag, n) - np.bincount(neg, row.imag, n)))
            out[r] = np.fft.ifft(full).real * n
    return out.reshape(shape + (n,))


def _band_noise(rng: np.random.Generator, n: int, fs: float, low: float, high: float,
                shape: tuple[int, ...], period: float) -> NDArray:
    """Unit-RMS Gaussian noise shaped by a 1st-order high-pass at ``low`` and a 2nd-order
    Butterworth low-pass at ``high`` (analog magnitudes, up to ``20 * high``), rendered
    independently of ``fs`` (:func:`_fourier_noise`)."""

    def magnitude(f: NDArray) -> NDArray:
        hp = f / np.sqrt(f**2 + low**2) if low > 0 else np.ones_like(f)
        return hp / np.sqrt(1.0 + (f / high) ** 4)

    return _fourier_noise(rng, shape, period, n, fs, magnitude, 20.0 * high, normalize=True)


def _place_events(rng: np.random.Generator, count: int, windows: list[tuple[float, float]],
                  spacing: float) -> list[float]:
    """Draw ``count`` times uniformly in the union of windows, at least ``spacing`` apart."""
    windows = [(a, b) for a, b in windows if b > a]
    total = sum(b - a for a, b in windows)
    times: list[float] = []
    if total <= 0:
        return times
    attempts = 0
    while len(times) < count and attempts < 200 * max(count, 1):
        attempts += 1
        u = rng.uniform(0, total)
        for a, b in windows:
            if u < b - a:
                candidate = a + u
                break
            u -= b - a
        else:  # pragma: no cover - rounding at the very end
            candidate = windows[-1][1]
        if all(abs(candidate - other) >= spacing for other in times):
            times.append(candidate)
    return sorted(times)


def trial_bytes(protocol: TrialProtocol) -> float:
    """Estimated peak bytes of rendering one trial of ``protocol`` (duration x rate x channels).

    Parameters
    ----------
    protocol
        The trial protocol (its ``duration``, ``fs`` and ``n_channels`` count).

    Returns
    -------
    float
        Bytes of the working arrays of :func:`generate_trial`.

    Examples
    --------
    >>> round(trial_bytes(fsr_protocol()) / 2**20)  # MiB at the preset's DAQ rate
    1
    """
    samples = float(protocol.duration) * float(protocol.fs)
    return samples * 8.0 * (_TIME_VECTORS + _CHANNEL_ARRAYS * float(protocol.n_channels))


def generate_trial(protocol: TrialProtocol | str, *, seed: int, **overrides: Any) -> Trial:
    """Render one synthetic trial.

    Parameters
    ----------
    protocol
        A :class:`TrialProtocol`, or ``"mems"`` / ``"fsr"`` (then ``overrides``
        may include the preset's own arguments, e.g. ``pitch_um=440`` or
        ``speed_cm_s=8, roughness_um=3.2``).
    seed
        Seed for ``numpy.random.default_rng`` (recorded in the trial).
    **overrides
        :class:`TrialProtocol` fields to replace (e.g. ``fs=50_000`` to render
        at a high internal rate, ``n_taps=0``).

    Raises
    ------
    circuitlab.errors.SpecificationError
        For an unknown protocol or option, or inconsistent phases.

    Examples
    --------
    >>> trial = generate_trial("mems", seed=1, pitch_um=440)
    >>> trial.signals.shape, trial.ground_truth.slip_start, trial.ground_truth.slip_end
    ((16, 2470), 2.0, 4.5)
    """
    if isinstance(protocol, str):
        if protocol not in PROTOCOLS:
            raise SpecificationError(f"unknown protocol {protocol!r}: use one of {', '.join(PROTOCOLS)}")
        protocol = PROTOCOLS[protocol](**overrides)
    elif overrides:
        protocol = _override(protocol, overrides)
    else:
        protocol.validate()
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise SpecificationError("seed must be an integer")
    seed = int(seed)
    # three independent streams whose number of draws never depends on fs: the
    # layout (gains, positions, phases, transients), the vibration and the noise
    layout_seq, vibration_seq, noise_seq = np.random.SeedSequence(seed).spawn(3)
    rng = np.random.default_rng(layout_seq)
    vibration_rng = np.random.default_rng(vibration_seq)
    noise_rng = np.random.default_rng(noise_seq)
    p = protocol
    require_memory(trial_bytes(p), f"one {p.duration:g} s trial at {p.fs:g} Hz x {p.n_channels} channels")
    fs = float(p.fs)
    n = int(round(p.duration * fs))
    t = np.arange(n) / fs
    n_ch = int(p.n_channels)

    # channel contact quality and positions
    poor = rng.random(n_ch) < p.poor_contact_probability
    gains = np.where(poor, rng.uniform(*p.poor_contact, n_ch), rng.uniform(*p.good_contact, n_ch))
    positions = rng.uniform(0.0, p.channel_spread, n_ch)

    # normal force
    contact_end = p.contact_time + p.contact_rise
    release_end = p.release_start + p.release_fall
    force = _raised_cosine_step(t, p.contact_time, p.contact_rise) * (
        1.0 - _raised_cosine_step(t, p.release_start, p.release_fall)
    )

    # motion and vibration envelope
    x, changes = _displacement(t, p)
    onset = np.clip(x / p.onset_distance, 0.0, 1.0) if p.onset_distance > 0 else (x > 0).astype(float)
    after = t - p.slip_end
    stop = np.where(after <= 0, 1.0, np.exp(-np.maximum(after, 0.0) / max(p.stop_time, 1e-12) * 3.0))
    envelope = onset * stop * (t >= p.slip_start)

    vibration = np.zeros((n_ch, n))
    stim = p.stimulus
    if isinstance(stim, Grating):
        top_velocity = max(s.velocity for s in p.slide)
        phases = rng.uniform(0, 2 * np.pi, stim.n_harmonics)
        spatial = 2 * np.pi * (x[None, :] + positions[:, None]) / stim.pitch
        for k in range(1, stim.n_harmonics + 1):
            if k * top_velocity / stim.pitch >= 0.45 * fs:
                break
            vibration += stim.harmonic_ratio ** (k - 1) * np.sin(k * spatial + phases[k - 1])
        vibration *= p.vibration_amplitude
        if stim.texture_noise > 0:
            high = 4 * top_velocity / stim.pitch
            vibration += stim.texture_noise * p.vibration_amplitude * _band_noise(
                vibration_rng, n, fs, 5.0, high, (n_ch,), p.duration)
    else:
        velocity_scale = np.sqrt(max(s.velocity for s in p.slide) / 0.04)
        rough_scale = math.sqrt(stim.roughness / 0.8e-6)
        rho = stim.channel_correlation
        common = _band_noise(vibration_rng, n, fs, stim.high_pass, stim.corner(), (1,), p.duration)
        own = _band_noise(vibration_rng, n, fs, stim.high_pass, stim.corner(), (n_ch,), p.duration)
        vibration = (math.sqrt(rho) * common + math.sqrt(1 - rho) * own)
        vibration *= p.vibration_amplitude * velocity_scale * rough_scale
    vibration *= envelope[None, :]

    # transients: contact/release ringing, taps, bumps
    transients = np.zeros((n_ch, n))
    events: list[TransientEvent] = []

    def ringing(start: float, amplitude: float, band: tuple[float, float], decay: float) -> float:
        freq = rng.uniform(*band)
        scale = rng.uniform(0.5, 1.5, n_ch)
        tau = t - start
        active = tau >= 0
        wave = np.zeros(n)
        wave[active] = np.exp(-tau[active] / decay) * np.sin(2 * np.pi * freq * tau[active])
        transients[...] += amplitude * scale[:, None] * wave[None, :]
        return 5 * decay

    events.append(TransientEvent("contact", p.contact_time,
                                 ringing(p.contact_time, p.contact_ringing, p.ringing_band, p.ringing_decay)))
    events.append(TransientEvent("release", p.release_start,
                                 ringing(p.release_start, p.contact_ringing, p.ringing_band, p.ringing_decay)))
    margin = p.event_margin
    longest = max(p.bump_duration[1], 5 * p.tap_decay)
    windows = [(contact_end + margin, p.slip_start - margin - longest),
               (p.slip_end + margin, p.release_start - margin - longest)]
    wanted = int(p.n_taps) + int(p.n_bumps)
    times = _place_events(rng, wanted, windows, spacing=margin)
    if len(times) < wanted:
        raise SpecificationError(
            f"no room for {p.n_taps} tap(s) and {p.n_bumps} bump(s) {margin} s apart in the hold "
            "phases; lengthen the hold phases or lower n_taps/n_bumps/event_margin"
        )
    kinds = rng.permutation(["tap"] * int(p.n_taps) + ["bump"] * int(p.n_bumps))
    for when, kind in zip(times, kinds):
        if kind == "tap":
            events.append(TransientEvent("tap", when, ringing(when, p.tap_amplitude, p.tap_band, p.tap_decay)))
        else:
            width = rng.uniform(*p.bump_duration)
            scale = rng.uniform(0.5, 1.5, n_ch)
            u = (t - when) / width
            pulse = np.where((u >= 0) & (u <= 1), np.sin(np.pi * np.clip(u, 0, 1)), 0.0)
            transients += p.bump_amplitude * scale[:, None] * pulse[None, :]
            events.append(TransientEvent("bump", when, width))
    events.sort(key=lambda e: e.time)

    noise = p.noise_rms * _fourier_noise(noise_rng, (n_ch,), p.duration, n, fs,
                                         lambda f: np.ones_like(f), p.noise_bandwidth, normalize=False)
    signals = gains[:, None] * (p.contact_level * force[None, :] + vibration + transients) + noise

    truth = GroundTruth(
        contact_start=p.contact_time, contact_end=contact_end, slip_start=p.declared_slip_start,
        slip_end=p.slip_end, release_start=p.release_start, release_end=release_end,
        velocity_changes=tuple(changes), events=tuple(events),
    )
    return Trial(
        time=_readonly(t), signals=_readonly(signals), fs=fs, ground_truth=truth, protocol=p,
        seed=seed, channel_gains=_readonly(gains), position=_readonly(x),
    )


def generate_trials(
    protocol: TrialProtocol | str, *, n_trials: int, seed: int, **overrides: Any
) -> tuple[Trial, ...]:
    """Render ``n_trials`` independent trials (thesis §4.3.2: 10 per grating).

    Parameters
    ----------
    protocol
        A :class:`TrialProtocol`, or ``"mems"`` / ``"fsr"`` (as for :func:`generate_trial`).
    n_trials, seed
        Number of trials, and the master seed of the child seeds recorded in each trial.
    **overrides
        Passed to every :func:`generate_trial`.

    Examples
    --------
    >>> trials = generate_trials("mems", n_trials=2, seed=0)
    >>> [t.seed for t in trials] == list(np.random.SeedSequence(0).generate_state(2))
    True
    """
    if n_trials < 1:
        raise SpecificationError("n_trials must be at least 1")
    require("trials", n_trials, "generate_trials(n_trials=...)")
    seeds = np.random.SeedSequence(int(seed)).generate_state(int(n_trials))
    return tuple(generate_trial(protocol, seed=int(s), **overrides) for s in seeds)
