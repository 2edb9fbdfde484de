"""The digital slip-detection pipeline of the thesis (brief §4, thesis §4.2).

Per channel, in order:

1. **Filter network** -- Butterworth band-pass with gain ``G_b`` cascaded with
   elliptic band-stops, as one SOS network (:mod:`circuitlab.dsp.filters`).
2. **Rectification** -- full wave ``|y|`` or half wave ``max(y, 0)``, then
   raised to the power ``p`` (thesis: full wave, ``p = 3``).
3. **Envelope** -- RMS over a sliding window of ``h`` samples advancing one
   sample at a time (eq. 4.7-4.8): ``e[n] = sqrt(sum(r[n-h+1..n]**2) / h)``.
4. **Decision** -- ``"mean"``: ON when the mean of the envelope over the last
   ``h_d`` samples exceeds the threshold; ``"all"``: ON when the envelope
   exceeds the threshold at every one of the last ``h_d`` samples (the
   stricter reading of "its average within the time window exceeds a
   threshold for the whole window").  ``h_d`` defaults to ``h``.
5. **Channel logic** -- AND within each group of channels, OR across groups
   (MEMS sensor: Table 4.1); without groups, OR of all channels.

Conventions
-----------
* Signals are arrays of shape ``(n_channels, n_samples)``: channels on axis 0,
  time on axis 1, never squeezed.  Channel numbers in groups are 1-based, as
  in the thesis; channel ``k`` is row ``k - 1``.
* Everything is causal with a **zero-padded history**: before the first
  sample, the rectified signal and the envelope are taken as 0.  Over the
  first ``h - 1`` samples the envelope is therefore
  ``sqrt(sum(r[0..n]**2) / h)`` -- divided by ``h``, not by ``n + 1`` -- so it
  ramps up exactly as it would if the recording had been preceded by
  silence, and a streaming detector started at the same sample gives the same
  values.  Likewise the "mean" decision divides by ``h_d`` and the "all"
  decision cannot be ON before ``h_d`` samples have been above threshold.
* The filter starts either from rest (``filter_initial="zero"``: the input
  is 0 before the first sample, so a DC offset produces a start-up step
  transient) or, by default, from the steady state for a constant input
  equal to the first sample (``"steady"``, :func:`scipy.signal.sosfilt_zi`),
  which is what a detector that had been running before the recording would
  have.
* State is explicit: :meth:`SlipPipeline.process` takes a :class:`SlipState`
  and returns ``(result, new_state)`` in the style of
  ``scipy.signal.sosfilt(..., zi=...)``; states are immutable, so the same
  state can be reused.  Processing a recording in chunks of any size (down
  to one sample) gives exactly the batch result, bit for bit.
* The stages are also available one by one (:class:`SosFilterStage`,
  :class:`RectifierStage`, :class:`RmsEnvelopeStage`, :class:`DecisionStage`,
  :class:`ChannelLogicStage`), each with ``initial_state`` and
  ``process(x, state) -> (y, new_state)``.  :class:`SlipPipeline` runs a fused
  compiled kernel that does all per-channel stages in one pass (same
  arithmetic as the stages); :class:`SlipStreamer` is the allocation-free
  one-sample-at-a-time path.

Examples
--------
>>> import numpy as np
>>> from circuitlab.dsp.presets import preset
>>> from circuitlab.dsp.pipeline import SlipPipeline
>>> pipeline = SlipPipeline(preset("mems"))
>>> x = np.zeros((16, 380))
>>> result = pipeline.run_batch(x)
>>> result.decision.shape, bool(result.decision.any())
((380,), False)
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np

from circuitlab.dsp import _kernels as kernels
from circuitlab.dsp.filters import BandPass, BandStop, check_band, design_network
from circuitlab.errors import CircuitlabError, SpecificationError

__all__ = [
    "SlipConfig",
    "SlipPipeline",
    "SlipState",
    "SlipDetection",
    "SlipStreamer",
    "FilterState",
    "WindowState",
    "DecisionState",
    "SosFilterStage",
    "RectifierStage",
    "RmsEnvelopeStage",
    "DecisionStage",
    "ChannelLogicStage",
    "run_batch",
]

RectifyMode = Literal["full", "half"]
DecisionMode = Literal["mean", "all"]
FilterInitial = Literal["steady", "zero"]
_KEEP_CHOICES = ("filtered", "envelope")


# --------------------------------------------------------------------------- helpers
def _frozen(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _readonly_view(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.setflags(write=False)
    return view


def _power_code(power: float) -> int:
    for code in (1, 2, 3):
        if power == code:
            return code
    return 0


def _as_signal(x: Any, *, n_channels: int | None = None) -> np.ndarray:
    array = np.asarray(x, dtype=np.float64)
    if array.ndim != 2:
        raise CircuitlabError(
            f"signals must have shape (n_channels, n_samples), got an array of shape {array.shape}"
        )
    if n_channels is not None and array.shape[0] != n_channels:
        raise CircuitlabError(
            f"the state is for {n_channels} channels but the signal has {array.shape[0]}"
        )
    return np.ascontiguousarray(array)


def _raise_not_finite(x: np.ndarray, flat_index: int, start: int) -> None:
    channel, sample = divmod(int(flat_index), x.shape[1])
    raise CircuitlabError(
        f"input value {float(x[channel, sample])!r} at channel {channel + 1}, sample {start + sample} "
        "is not finite; clean or interpolate the recording first"
    )


def _raise_blown_up(x: np.ndarray, channel: int, start: int) -> None:
    _check_finite(x, start)
    raise CircuitlabError(
        f"the filter output of channel {channel + 1} overflowed (input values up to "
        f"{float(np.max(np.abs(x[channel]))):.3g}); scale the input down"
    )


def _check_finite(x: np.ndarray, start: int) -> None:
    finite = np.isfinite(x)
    if not finite.all():
        flat = int(np.flatnonzero(~finite.ravel())[0])
        _raise_not_finite(x, flat, start)


def _positive_window(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or int(value) < 1:
        raise SpecificationError(f"{name} must be a positive number of samples, got {value!r}")
    return int(value)


# --------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class SlipConfig:
    """Frozen configuration of the slip pipeline.

    Parameters
    ----------
    fs
        Sampling rate in Hz.
    window
        Envelope (RMS) window ``h`` in samples.
    threshold
        Decision threshold, in the units of the envelope (V**power for a
        voltage input).  Must be >= 0.
    band_pass
        Butterworth band-pass, or None.
    band_stops
        Elliptic band-stops cascaded after the band-pass.
    rectify
        ``"full"`` (``|y|``) or ``"half"`` (``max(y, 0)``).
    power
        Exponent ``p`` applied after rectification (> 0; the thesis uses 3).
    decision
        ``"mean"`` or ``"all"`` (see the module documentation).
    decision_window
        Decision window ``h_d`` in samples; None means ``window``.
    groups
        Channel groups (1-based channel numbers): AND within a group, OR
        across groups.  None: OR of all channels.
    group_names
        Names of the groups (defaults ``G1, G2, ...``).
    n_channels
        Number of channels the configuration requires, or None for any.
    filter_initial
        ``"steady"`` or ``"zero"`` initial filter state.
    clip_to_nyquist
        Clip band edges at or above Nyquist to 0.98*Nyquist (with a warning)
        instead of refusing them.
    name
        Label (the preset name).

    Raises
    ------
    circuitlab.errors.SpecificationError
        For any impossible or unknown value; band edges are checked against
        ``fs`` here, so an impossible configuration cannot be built.
    """

    fs: float
    window: int
    threshold: float
    band_pass: BandPass | None = None
    band_stops: tuple[BandStop, ...] = ()
    rectify: RectifyMode = "full"
    power: float = 1.0
    decision: DecisionMode = "mean"
    decision_window: int | None = None
    groups: tuple[tuple[int, ...], ...] | None = None
    group_names: tuple[str, ...] | None = None
    n_channels: int | None = None
    filter_initial: FilterInitial = "steady"
    clip_to_nyquist: bool = False
    name: str = "custom"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        try:
            fs = float(self.fs)
        except (TypeError, ValueError):
            raise SpecificationError(f"fs must be a number in Hz, got {self.fs!r}") from None
        if not (math.isfinite(fs) and fs > 0.0):
            raise SpecificationError(f"fs = {self.fs!r} Hz must be positive and finite")
        set_(self, "fs", fs)
        set_(self, "window", _positive_window(self.window, "window"))
        if self.decision_window is not None:
            set_(self, "decision_window", _positive_window(self.decision_window, "decision_window"))
        try:
            threshold = float(self.threshold)
            power = float(self.power)
        except (TypeError, ValueError):
            raise SpecificationError(
                f"threshold and power must be numbers, got {self.threshold!r}, {self.power!r}"
            ) from None
        if not (math.isfinite(threshold) and threshold >= 0.0):
            raise SpecificationError(f"threshold = {self.threshold!r} must be finite and >= 0")
        if not (math.isfinite(power) and power > 0.0):
            raise SpecificationError(f"power = {self.power!r} must be finite and > 0")
        set_(self, "threshold", threshold)
        set_(self, "power", power)
        if self.rectify not in ("full", "half"):
            raise SpecificationError(f"rectify must be 'full' or 'half', got {self.rectify!r}")
        if self.decision not in ("mean", "all"):
            raise SpecificationError(f"decision must be 'mean' or 'all', got {self.decision!r}")
        if self.filter_initial not in ("steady", "zero"):
            raise SpecificationError(
                f"filter_initial must be 'steady' or 'zero', got {self.filter_initial!r}"
            )
        if self.band_pass is not None and not isinstance(self.band_pass, BandPass):
            raise SpecificationError(f"band_pass must be a BandPass or None, got {self.band_pass!r}")
        stops = tuple(self.band_stops)
        for stop in stops:
            if not isinstance(stop, BandStop):
                raise SpecificationError(f"band_stops must hold BandStop objects, got {stop!r}")
        set_(self, "band_stops", stops)
        set_(self, "clip_to_nyquist", bool(self.clip_to_nyquist))
        # check every band against fs now (clipping warnings are emitted when designing)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if self.band_pass is not None:
                check_band(
                    self.band_pass.low_hz, self.band_pass.high_hz, fs=fs, name="band_pass",
                    clip_to_nyquist=self.clip_to_nyquist,
                )
            for index, stop in enumerate(stops):
                check_band(
                    stop.low_hz, stop.high_hz, fs=fs, name=f"band_stops[{index}]",
                    clip_to_nyquist=self.clip_to_nyquist,
                )
        if self.n_channels is not None:
            set_(self, "n_channels", _positive_window(self.n_channels, "n_channels"))
        if self.groups is not None:
            groups = tuple(tuple(int(c) for c in group) for group in self.groups)
            if not groups or any(not group for group in groups):
                raise SpecificationError("groups must be non-empty lists of channel numbers")
            for group in groups:
                for channel in group:
                    if channel < 1 or (self.n_channels is not None and channel > self.n_channels):
                        limit = self.n_channels if self.n_channels is not None else "n"
                        raise SpecificationError(
                            f"groups: channel {channel} is outside 1..{limit} (channels are 1-based)"
                        )
                if len(set(group)) != len(group):
                    raise SpecificationError(f"groups: channel repeated in group {group}")
            set_(self, "groups", groups)
            if self.group_names is None:
                set_(self, "group_names", tuple(f"G{i + 1}" for i in range(len(groups))))
        if self.group_names is not None:
            names = tuple(str(n) for n in self.group_names)
            expected = len(self.groups) if self.groups is not None else None
            if expected is not None and len(names) != expected:
                raise SpecificationError(
                    f"group_names has {len(names)} names for {expected} groups"
                )
            set_(self, "group_names", names)

    @property
    def effective_decision_window(self) -> int:
        """Decision window ``h_d`` in samples (``decision_window`` or ``window``)."""
        return self.decision_window if self.decision_window is not None else self.window

    @property
    def nyquist(self) -> float:
        """Nyquist frequency ``fs / 2`` in Hz."""
        return self.fs / 2.0

    def with_changes(self, **changes: Any) -> "SlipConfig":
        """Return a new configuration with some fields replaced.

        Parameters
        ----------
        **changes
            Field names and new values.

        Raises
        ------
        circuitlab.errors.SpecificationError
            For an unknown field or an invalid value.
        """
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise SpecificationError(
                f"unknown slip configuration field(s) {', '.join(unknown)}; "
                f"known: {', '.join(sorted(known))}"
            )
        return replace(self, **changes)

    def sos(self) -> np.ndarray:
        """Design the filter network as SOS (shape ``(n_sections, 6)``)."""
        return design_network(
            self.band_pass, self.band_stops, fs=self.fs, clip_to_nyquist=self.clip_to_nyquist
        )

    def describe(self) -> str:
        """One line per setting, for reports and ``--help`` style output."""
        lines = [f"preset {self.name}: fs = {self.fs:g} Hz"]
        if self.band_pass is not None:
            bp = self.band_pass
            lines.append(
                f"band-pass Butterworth N={bp.order} {bp.low_hz:g}-{bp.high_hz:g} Hz gain {bp.gain:g}"
            )
        for stop in self.band_stops:
            lines.append(
                f"band-stop elliptic N={stop.order} {stop.low_hz:g}-{stop.high_hz:g} Hz "
                f"({stop.passband_ripple_db:g} dB ripple, {stop.stopband_attenuation_db:g} dB)"
            )
        lines.append(f"rectify {self.rectify}, power {self.power:g}")
        lines.append(
            f"envelope window {self.window} samples ({1e3 * self.window / self.fs:.4g} ms), "
            f"decision {self.decision} over {self.effective_decision_window} samples, "
            f"threshold {self.threshold:g}"
        )
        return "\n".join(lines)


def _group_matrix(config: SlipConfig, n_channels: int) -> tuple[np.ndarray, tuple[str, ...]]:
    if config.n_channels is not None and n_channels != config.n_channels:
        raise CircuitlabError(
            f"preset {config.name} needs {config.n_channels} channels but the signal has {n_channels}"
        )
    if config.groups is None:
        matrix = np.arange(n_channels, dtype=np.int64).reshape(n_channels, 1)
        names = tuple(f"ch{i + 1}" for i in range(n_channels))
        return matrix, names
    width = max(len(group) for group in config.groups)
    matrix = np.full((len(config.groups), width), -1, dtype=np.int64)
    for g, group in enumerate(config.groups):
        for k, channel in enumerate(group):
            if channel > n_channels:
                raise CircuitlabError(
                    f"preset {config.name}: group {config.group_names[g]} uses channel {channel} "
                    f"but the signal has only {n_channels} channels"
                )
            matrix[g, k] = channel - 1
    assert config.group_names is not None
    return matrix, config.group_names


# --------------------------------------------------------------------------- states
@dataclass(frozen=True)
class FilterState:
    """State of the SOS filter of every channel.

    Attributes
    ----------
    zi
        Transposed-direct-form-II state, shape ``(n_channels, n_sections, 2)``.
    started
        Per channel, 1 once a sample has been filtered (0: the steady-state
        initialisation is still pending).
    """

    zi: np.ndarray
    started: np.ndarray

    @classmethod
    def initial(cls, n_channels: int, n_sections: int) -> "FilterState":
        """Rest state for ``n_channels`` channels."""
        return cls(
            _frozen(np.zeros((n_channels, n_sections, 2))),
            _frozen(np.zeros(n_channels, dtype=np.int64)),
        )

    def mutable(self) -> tuple[np.ndarray, np.ndarray]:
        """Writable copies of the arrays."""
        return self.zi.copy(), self.started.copy()


@dataclass(frozen=True)
class WindowState:
    """State of a causal sliding-window sum over ``h`` samples.

    Attributes
    ----------
    count
        Samples consumed so far (the block position is ``count % h``).
    prefix
        Running sum since the start of the current block, shape ``(n_channels,)``.
    suffix
        Suffix sums of the previous block, shape ``(n_channels, h)``.
    buffer
        Values of the current block, shape ``(n_channels, h)``.
    """

    count: int
    prefix: np.ndarray
    suffix: np.ndarray
    buffer: np.ndarray

    @classmethod
    def initial(cls, n_channels: int, h: int) -> "WindowState":
        """Zero history."""
        return cls(
            0,
            _frozen(np.zeros(n_channels)),
            _frozen(np.zeros((n_channels, h))),
            _frozen(np.zeros((n_channels, h))),
        )

    @property
    def window(self) -> int:
        """The window length ``h``."""
        return int(self.suffix.shape[1])

    def mutable(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Writable copies of the arrays."""
        return self.prefix.copy(), self.suffix.copy(), self.buffer.copy()


@dataclass(frozen=True)
class DecisionState:
    """State of the ON/OFF decision.

    Attributes
    ----------
    window
        Window-sum state of the envelope (``"mean"`` decision).
    run_length
        Per channel, consecutive samples above threshold, capped at ``h_d``
        (``"all"`` decision).
    """

    window: WindowState
    run_length: np.ndarray

    @classmethod
    def initial(cls, n_channels: int, h: int, mode: DecisionMode) -> "DecisionState":
        """Zero history."""
        size = h if mode == "mean" else 1
        return cls(
            WindowState.initial(n_channels, size), _frozen(np.zeros(n_channels, dtype=np.int64))
        )


@dataclass(frozen=True)
class SlipState:
    """Complete state of a :class:`SlipPipeline` between two chunks.

    Attributes
    ----------
    count
        Samples processed so far (index of the next sample).
    filter
        :class:`FilterState`.
    envelope
        :class:`WindowState` of the RMS envelope.
    decision
        :class:`DecisionState`.
    """

    count: int
    filter: FilterState
    envelope: WindowState
    decision: DecisionState

    @property
    def n_channels(self) -> int:
        """Number of channels."""
        return int(self.filter.zi.shape[0])


# --------------------------------------------------------------------------- stages
@dataclass(frozen=True)
class SosFilterStage:
    """SOS filter of every channel (``scipy.signal.sosfilt`` with explicit state).

    Parameters
    ----------
    sos
        Array of shape ``(n_sections, 6)``.
    initial
        ``"steady"`` (step steady state from the first sample) or ``"zero"``.
    """

    sos: np.ndarray
    initial: FilterInitial = "steady"

    def initial_state(self, n_channels: int) -> FilterState:
        """Rest state; see :class:`FilterState`."""
        return FilterState.initial(n_channels, self.sos.shape[0])

    def process(self, x: np.ndarray, state: FilterState) -> tuple[np.ndarray, FilterState]:
        """Filter ``x`` (shape ``(n_channels, n)``) from ``state``.

        Returns
        -------
        y : numpy.ndarray
            Filtered signal, same shape as ``x``.
        state : FilterState
            State after the last sample.
        """
        from scipy.signal import sosfilt, sosfilt_zi

        x = _as_signal(x, n_channels=state.zi.shape[0])
        zi, started = state.mutable()
        if x.shape[1] == 0:
            return x.copy(), state
        pending = started == 0
        if pending.any():
            if self.initial == "steady":
                unit = sosfilt_zi(np.array(self.sos, dtype=np.float64))
                zi[pending] = unit[None, :, :] * x[pending, 0][:, None, None]
            started[pending] = 1
        sos = np.array(self.sos, dtype=np.float64)  # scipy needs a writable array
        y, zf = sosfilt(sos, x, axis=1, zi=np.ascontiguousarray(zi.transpose(1, 0, 2)))
        new_zi = np.ascontiguousarray(zf.transpose(1, 0, 2))
        return y, FilterState(_frozen(new_zi), _frozen(started))


@dataclass(frozen=True)
class RectifierStage:
    """Half- or full-wave rectification followed by a power ``p`` (stateless).

    Parameters
    ----------
    mode
        ``"full"`` or ``"half"``.
    power
        Exponent ``p > 0``; 1, 2 and 3 are computed by multiplication.
    """

    mode: RectifyMode = "full"
    power: float = 1.0

    def initial_state(self, n_channels: int) -> None:
        """The stage has no state."""
        return None

    def process(self, x: np.ndarray, state: None = None) -> tuple[np.ndarray, None]:
        """Rectify and raise to ``power``; returns ``(r, None)``."""
        x = _as_signal(x)
        r = np.maximum(x, 0.0) if self.mode == "half" else np.abs(x)
        code = _power_code(self.power)
        if code == 1:
            return r, None
        if code == 2:
            return r * r, None
        if code == 3:
            return r * r * r, None
        return r**self.power, None


@dataclass(frozen=True)
class RmsEnvelopeStage:
    """Causal sliding RMS over ``window`` samples with zero history.

    ``e[n] = sqrt((r[n-h+1]**2 + ... + r[n]**2) / h)`` with ``r[k] = 0`` for
    ``k < 0``.  O(1) per sample, no subtraction (see :mod:`circuitlab.dsp._kernels`),
    hence no drift over arbitrarily long recordings.

    Parameters
    ----------
    window
        ``h`` in samples.
    """

    window: int

    def initial_state(self, n_channels: int) -> WindowState:
        """Zero history."""
        return WindowState.initial(n_channels, self.window)

    def process(self, x: np.ndarray, state: WindowState) -> tuple[np.ndarray, WindowState]:
        """Envelope of ``x`` (shape ``(n_channels, n)``); returns ``(e, new_state)``."""
        x = _as_signal(x, n_channels=state.prefix.shape[0])
        prefix, suffix, buffer = state.mutable()
        sums = np.empty_like(x)
        kernels.window_sum_kernel(x * x, self.window, state.count % self.window, prefix, suffix, buffer, sums)
        envelope = np.sqrt(sums * (1.0 / self.window))
        new_state = WindowState(
            state.count + x.shape[1], _frozen(prefix), _frozen(suffix), _frozen(buffer)
        )
        return envelope, new_state


@dataclass(frozen=True)
class DecisionStage:
    """ON/OFF decision on the envelope.

    Parameters
    ----------
    window
        ``h_d`` in samples.
    threshold
        Threshold (>= 0).
    mode
        ``"mean"``: ON when ``mean(e[n-h_d+1..n]) > threshold`` (zero history);
        ``"all"``: ON when ``e[k] > threshold`` for every ``k`` in the window.
    """

    window: int
    threshold: float
    mode: DecisionMode = "mean"

    def initial_state(self, n_channels: int) -> DecisionState:
        """Zero history."""
        return DecisionState.initial(n_channels, self.window, self.mode)

    def process(self, envelope: np.ndarray, state: DecisionState) -> tuple[np.ndarray, DecisionState]:
        """Boolean decisions, same shape as ``envelope``; returns ``(d, new_state)``."""
        envelope = _as_signal(envelope, n_channels=state.run_length.shape[0])
        out = np.empty(envelope.shape, dtype=np.bool_)
        if self.mode == "mean":
            window = state.window
            prefix, suffix, buffer = window.mutable()
            sums = np.empty_like(envelope)
            kernels.window_sum_kernel(
                envelope, self.window, window.count % self.window, prefix, suffix, buffer, sums
            )
            np.greater(sums * (1.0 / self.window), self.threshold, out=out)
            new_window = WindowState(
                window.count + envelope.shape[1], _frozen(prefix), _frozen(suffix), _frozen(buffer)
            )
            return out, DecisionState(new_window, state.run_length)
        run = state.run_length.copy()
        kernels.run_length_kernel(envelope, self.threshold, self.window, run, out)
        return out, DecisionState(state.window, _frozen(run))


@dataclass(frozen=True)
class ChannelLogicStage:
    """AND within groups, OR across groups (stateless).

    Parameters
    ----------
    groups
        Groups of 1-based channel numbers; None means OR of all channels.
    """

    groups: tuple[tuple[int, ...], ...] | None = None

    def initial_state(self, n_channels: int) -> None:
        """The stage has no state."""
        return None

    def group_decisions(self, decisions: np.ndarray) -> np.ndarray:
        """AND of every group, shape ``(n_groups, n)``."""
        decisions = np.asarray(decisions, dtype=np.bool_)
        if self.groups is None:
            return decisions.copy()
        return np.stack(
            [np.logical_and.reduce(decisions[[c - 1 for c in group]], axis=0) for group in self.groups]
        )

    def process(self, decisions: np.ndarray, state: None = None) -> tuple[np.ndarray, None]:
        """Final decision, shape ``(n,)``; returns ``(d, None)``."""
        return np.logical_or.reduce(self.group_decisions(decisions), axis=0), None


# --------------------------------------------------------------------------- result
@dataclass(frozen=True)
class SlipDetection:
    """Decisions of the slip pipeline over a block of samples.

    Attributes
    ----------
    config
        Configuration that produced the result.
    start_index
        Index of the first sample (0 for a batch run; the stream position for
        a chunk).
    decision
        Final decision after channel logic, shape ``(n_samples,)``.
    group_decisions
        AND of each group, shape ``(n_groups, n_samples)``.
    group_names
        Names of the groups.
    channel_decisions
        Per-channel decisions, shape ``(n_channels, n_samples)``.
    filtered
        Filter-network output, shape ``(n_channels, n_samples)``, if kept.
    envelope
        RMS envelope, shape ``(n_channels, n_samples)``, if kept.
    """

    config: SlipConfig
    start_index: int
    decision: np.ndarray
    group_decisions: np.ndarray
    group_names: tuple[str, ...]
    channel_decisions: np.ndarray
    filtered: np.ndarray | None = None
    envelope: np.ndarray | None = None

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.decision.shape[0])

    @property
    def fs(self) -> float:
        """Sampling rate in Hz."""
        return self.config.fs

    def time(self, t0: float = 0.0) -> np.ndarray:
        """Sample times ``t0 + (start_index + k) / fs`` in seconds."""
        return t0 + (self.start_index + np.arange(self.n_samples)) / self.config.fs

    @classmethod
    def concatenate(cls, parts: Sequence["SlipDetection"]) -> "SlipDetection":
        """Join consecutive chunk results into one (e.g. after streaming)."""
        if not parts:
            raise CircuitlabError("nothing to concatenate")
        first = parts[0]

        def join(name: str) -> np.ndarray | None:
            values = [getattr(p, name) for p in parts]
            if any(v is None for v in values):
                return None
            return _frozen(np.concatenate(values, axis=-1))

        return cls(
            config=first.config,
            start_index=first.start_index,
            decision=join("decision"),  # type: ignore[arg-type]
            group_decisions=join("group_decisions"),  # type: ignore[arg-type]
            group_names=first.group_names,
            channel_decisions=join("channel_decisions"),  # type: ignore[arg-type]
            filtered=join("filtered"),
            envelope=join("envelope"),
        )

    def to_csv_text(
        self,
        *,
        time: np.ndarray | None = None,
        per_channel: bool = False,
        channel_names: Sequence[str] | None = None,
    ) -> str:
        """CSV text with header ``time_s,slip`` (plus ``slip_<channel>`` columns).

        Parameters
        ----------
        time
            Sample times (defaults to :meth:`time`).  Written with full
            precision (``repr``).
        per_channel
            Add one 0/1 column per channel, named ``slip_<name>``.
        channel_names
            Channel names (default ``ch1, ch2, ...``).
        """
        times = self.time() if time is None else np.asarray(time, dtype=float)
        if times.shape != (self.n_samples,):
            raise CircuitlabError(
                f"time has {times.shape} values for {self.n_samples} decision samples"
            )
        header = ["time_s", "slip"]
        columns = [self.decision.astype(np.int8)]
        if per_channel:
            n_channels = self.channel_decisions.shape[0]
            names = list(channel_names) if channel_names is not None else [
                f"ch{i + 1}" for i in range(n_channels)
            ]
            if len(names) != n_channels:
                raise CircuitlabError(f"{len(names)} channel names for {n_channels} channels")
            header += [f"slip_{name}" for name in names]
            columns += list(self.channel_decisions.astype(np.int8))
        digits = np.stack(columns, axis=1).astype("U1") if columns else None
        rows = [",".join(header)]
        flags = [",".join(row) for row in digits]  # type: ignore[union-attr]
        rows += [f"{float(t)!r},{f}" for t, f in zip(times.tolist(), flags)]
        return "\n".join(rows) + "\n"

    def to_csv(
        self,
        path: str | os.PathLike[str],
        *,
        time: np.ndarray | None = None,
        per_channel: bool = False,
        channel_names: Sequence[str] | None = None,
        inputs: Iterable[str | os.PathLike[str]] = (),
    ) -> None:
        """Write :meth:`to_csv_text` atomically to ``path`` (never onto ``inputs``)."""
        from circuitlab.io.files import atomic_write_text

        atomic_write_text(
            path,
            self.to_csv_text(time=time, per_channel=per_channel, channel_names=channel_names),
            inputs=inputs,
        )

    def plot(self, ax: Any = None, *, t0: float = 0.0) -> Any:
        """Plot the group decisions and the final decision against time.

        Parameters
        ----------
        ax
            Matplotlib axes (a new figure if None).
        t0
            Time of sample 0 in seconds.

        Returns
        -------
        matplotlib.axes.Axes
        """
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots()
        t = self.time(t0)
        n_groups = self.group_decisions.shape[0]
        for g in range(n_groups):
            ax.step(t, self.group_decisions[g] * 0.8 + 1.2 * (g + 1), where="post",
                    label=self.group_names[g])
        ax.step(t, self.decision * 0.8, where="post", color="black", label="slip")
        ax.set_xlabel("time (s)")
        ax.set_yticks([])
        ax.set_title(f"slip decisions ({self.config.name})")
        return ax


# --------------------------------------------------------------------------- pipeline
class SlipPipeline:
    """The slip-detection pipeline for one configuration.

    Parameters
    ----------
    config
        A :class:`SlipConfig` (see :func:`circuitlab.dsp.presets.preset`).

    Attributes
    ----------
    config : SlipConfig
    sos : numpy.ndarray
        The designed filter network, shape ``(n_sections, 6)``.

    Examples
    --------
    Streaming in chunks gives the batch result:

    >>> import numpy as np
    >>> from circuitlab.dsp.presets import preset
    >>> pipeline = SlipPipeline(preset("fsr"))
    >>> x = np.random.default_rng(0).normal(size=(2, 1000))
    >>> batch = pipeline.run_batch(x)
    >>> state = pipeline.initial_state(2)
    >>> first, state = pipeline.process(x[:, :300], state)
    >>> second, state = pipeline.process(x[:, 300:], state)
    >>> bool(np.array_equal(np.concatenate([first.decision, second.decision]), batch.decision))
    True
    """

    def __init__(self, config: SlipConfig) -> None:
        from scipy.signal import sosfilt_zi

        if not isinstance(config, SlipConfig):
            raise CircuitlabError(f"SlipPipeline needs a SlipConfig, got {type(config).__name__}")
        self.config = config
        self.sos = _frozen(np.ascontiguousarray(config.sos(), dtype=np.float64))
        self._zi_unit = _frozen(np.ascontiguousarray(sosfilt_zi(self.sos), dtype=np.float64))

    def __repr__(self) -> str:
        return f"SlipPipeline({self.config.name!r}, {self.sos.shape[0]} sections)"

    # -- stages
    def stages(self) -> tuple[Any, ...]:
        """The composable stages, in order (filter, rectifier, envelope, decision, logic)."""
        c = self.config
        return (
            SosFilterStage(self.sos, c.filter_initial),
            RectifierStage(c.rectify, c.power),
            RmsEnvelopeStage(c.window),
            DecisionStage(c.effective_decision_window, c.threshold, c.decision),
            ChannelLogicStage(c.groups),
        )

    def initial_state(self, n_channels: int) -> SlipState:
        """State before the first sample, for ``n_channels`` channels."""
        _group_matrix(self.config, n_channels)  # validates the channel count
        c = self.config
        return SlipState(
            0,
            FilterState.initial(n_channels, self.sos.shape[0]),
            WindowState.initial(n_channels, c.window),
            DecisionState.initial(n_channels, c.effective_decision_window, c.decision),
        )

    def _check_keep(self, keep: Iterable[str]) -> frozenset[str]:
        keep_set = frozenset(keep)
        unknown = sorted(keep_set - set(_KEEP_CHOICES))
        if unknown:
            raise CircuitlabError(
                f"keep: unknown item(s) {', '.join(unknown)}; choose from {', '.join(_KEEP_CHOICES)}"
            )
        return keep_set

    def process(
        self,
        x: np.ndarray,
        state: SlipState | None = None,
        *,
        keep: Iterable[str] = (),
        method: Literal["fused", "stages"] = "fused",
    ) -> tuple[SlipDetection, SlipState]:
        """Process a chunk of samples from ``state``.

        Parameters
        ----------
        x
            Samples, shape ``(n_channels, n_samples)`` (``n_samples`` may be 0).
        state
            State before the chunk; None starts from :meth:`initial_state`.
        keep
            Intermediate signals to return: ``"filtered"``, ``"envelope"``.
        method
            ``"fused"`` (one compiled pass, default) or ``"stages"`` (the
            stage objects one after the other; same arithmetic, slower).

        Returns
        -------
        result : SlipDetection
            Decisions for the chunk (``start_index = state.count``).
        state : SlipState
            State after the chunk; the input state is left unchanged.

        Raises
        ------
        circuitlab.errors.CircuitlabError
            For a wrong shape, a channel count the configuration does not
            accept, or a non-finite sample (named by channel and index).
        """
        keep_set = self._check_keep(keep)
        x = _as_signal(x, n_channels=None if state is None else state.n_channels)
        if state is None:
            state = self.initial_state(x.shape[0])
        group_matrix, group_names = _group_matrix(self.config, x.shape[0])
        if method == "stages":
            return self._process_stages(x, state, keep_set, group_names)
        if method != "fused":
            raise CircuitlabError(f"method must be 'fused' or 'stages', got {method!r}")
        c = self.config
        n_channels, n_samples = x.shape
        zi, started = state.filter.mutable()
        env_prefix, env_suffix, env_buffer = state.envelope.mutable()
        dec_prefix, dec_suffix, dec_buffer = state.decision.window.mutable()
        run = state.decision.run_length.copy()
        hd = c.effective_decision_window
        filtered = np.empty_like(x) if "filtered" in keep_set else np.empty((1, 1))
        envelope = np.empty_like(x) if "envelope" in keep_set else np.empty((1, 1))
        decisions = np.empty((n_channels, n_samples), dtype=np.bool_)
        x_view = _readonly_view(x)  # one compiled specialisation, writable input or not
        code = kernels.fused_kernel(
            x_view, self.sos, zi, started, self._zi_unit, c.filter_initial == "steady",
            c.rectify == "half", _power_code(c.power), c.power,
            c.window, state.envelope.count % c.window, env_prefix, env_suffix, env_buffer,
            kernels.DECISION_MEAN if c.decision == "mean" else kernels.DECISION_ALL,
            c.threshold, hd, state.decision.window.count % state.decision.window.window,
            dec_prefix, dec_suffix, dec_buffer, run,
            "filtered" in keep_set, filtered, "envelope" in keep_set, envelope, decisions,
        )
        if code >= 0:
            _raise_blown_up(x, code, state.count)
        groups = np.empty((group_matrix.shape[0], n_samples), dtype=np.bool_)
        final = np.empty(n_samples, dtype=np.bool_)
        kernels.channel_logic_kernel(decisions, group_matrix, groups, final)
        mean_mode = c.decision == "mean"
        new_state = SlipState(
            state.count + n_samples,
            FilterState(_frozen(zi), _frozen(started)),
            WindowState(state.envelope.count + n_samples, _frozen(env_prefix), _frozen(env_suffix),
                        _frozen(env_buffer)),
            DecisionState(
                WindowState(
                    state.decision.window.count + (n_samples if mean_mode else 0),
                    _frozen(dec_prefix), _frozen(dec_suffix), _frozen(dec_buffer),
                ),
                _frozen(run),
            ),
        )
        result = SlipDetection(
            config=c,
            start_index=state.count,
            decision=_frozen(final),
            group_decisions=_frozen(groups),
            group_names=group_names,
            channel_decisions=_frozen(decisions),
            filtered=_frozen(filtered) if "filtered" in keep_set else None,
            envelope=_frozen(envelope) if "envelope" in keep_set else None,
        )
        return result, new_state

    def _process_stages(
        self, x: np.ndarray, state: SlipState, keep: frozenset[str], group_names: tuple[str, ...]
    ) -> tuple[SlipDetection, SlipState]:
        _check_finite(x, state.count)
        filter_stage, rectifier, envelope_stage, decision_stage, logic = self.stages()
        filtered, filter_state = filter_stage.process(x, state.filter)
        rectified, _ = rectifier.process(filtered)
        envelope, envelope_state = envelope_stage.process(rectified, state.envelope)
        decisions, decision_state = decision_stage.process(envelope, state.decision)
        groups = logic.group_decisions(decisions)
        final = np.logical_or.reduce(groups, axis=0)
        result = SlipDetection(
            config=self.config,
            start_index=state.count,
            decision=_frozen(final),
            group_decisions=_frozen(groups),
            group_names=group_names,
            channel_decisions=_frozen(decisions),
            filtered=_frozen(filtered) if "filtered" in keep else None,
            envelope=_frozen(envelope) if "envelope" in keep else None,
        )
        new_state = SlipState(state.count + x.shape[1], filter_state, envelope_state, decision_state)
        return result, new_state

    def run_batch(
        self, x: np.ndarray, *, keep: Iterable[str] = (), method: Literal["fused", "stages"] = "fused"
    ) -> SlipDetection:
        """Process a whole recording from the initial state.

        Parameters
        ----------
        x
            Samples, shape ``(n_channels, n_samples)``.
        keep
            ``"filtered"`` and/or ``"envelope"`` to keep intermediate signals.
        method
            ``"fused"`` or ``"stages"`` (see :meth:`process`).

        Returns
        -------
        SlipDetection
        """
        result, _ = self.process(x, None, keep=keep, method=method)
        return result

    def streamer(self, n_channels: int, state: SlipState | None = None) -> "SlipStreamer":
        """A :class:`SlipStreamer` for one-sample-at-a-time processing."""
        return SlipStreamer(self, n_channels, state)


class SlipStreamer:
    """Allocation-free per-sample slip detector (the real-time path).

    Unlike :meth:`SlipPipeline.process`, a streamer owns mutable state and
    updates it in place: :meth:`step` takes one sample per channel and
    returns the final decision.  Its decisions equal those of the batch run,
    bit for bit.

    Parameters
    ----------
    pipeline
        The pipeline to run.
    n_channels
        Number of channels.
    state
        Starting state (default: the initial state).

    Examples
    --------
    >>> import numpy as np
    >>> from circuitlab.dsp.presets import preset
    >>> streamer = SlipPipeline(preset("fsr")).streamer(1)
    >>> streamer.step(np.array([0.0]))
    False
    """

    def __init__(self, pipeline: SlipPipeline, n_channels: int, state: SlipState | None = None) -> None:
        self.pipeline = pipeline
        c = pipeline.config
        if state is None:
            state = pipeline.initial_state(n_channels)
        elif state.n_channels != n_channels:
            raise CircuitlabError(f"state is for {state.n_channels} channels, not {n_channels}")
        self._groups, self.group_names = _group_matrix(c, n_channels)
        self._count = state.count
        self._zi, self._started = state.filter.mutable()
        self._env = state.envelope.mutable()
        self._env_count = state.envelope.count
        self._dec = state.decision.window.mutable()
        self._dec_count = state.decision.window.count
        self._run = state.decision.run_length.copy()
        self._mean = c.decision == "mean"
        self._x = np.zeros((n_channels, 1))
        self._x_view = _readonly_view(self._x)
        self._decisions = np.zeros((n_channels, 1), dtype=np.bool_)
        self._group_out = np.zeros((self._groups.shape[0], 1), dtype=np.bool_)
        self._final = np.zeros(1, dtype=np.bool_)
        self._dummy = np.empty((1, 1))
        self._h = c.window
        self._hd = c.effective_decision_window
        self._hd_state = state.decision.window.window
        self._args_static = (
            pipeline.sos, pipeline._zi_unit, c.filter_initial == "steady", c.rectify == "half",
            _power_code(c.power), c.power,
        )
        self._decision_code = kernels.DECISION_MEAN if self._mean else kernels.DECISION_ALL
        self._threshold = c.threshold

    @property
    def count(self) -> int:
        """Samples processed so far."""
        return self._count

    @property
    def channel_decisions(self) -> np.ndarray:
        """Per-channel decisions of the last sample (a copy), shape ``(n_channels,)``."""
        return self._decisions[:, 0].copy()

    @property
    def group_decisions(self) -> np.ndarray:
        """Group decisions of the last sample (a copy), shape ``(n_groups,)``."""
        return self._group_out[:, 0].copy()

    def step(self, sample: np.ndarray) -> bool:
        """Process one sample per channel and return the final decision.

        Parameters
        ----------
        sample
            Shape ``(n_channels,)``.

        Returns
        -------
        bool
            Slip ON/OFF after channel logic.
        """
        self._x[:, 0] = sample
        sos, zi_unit, steady, half, power_code, power = self._args_static
        env_prefix, env_suffix, env_buffer = self._env
        dec_prefix, dec_suffix, dec_buffer = self._dec
        code = kernels.fused_kernel(
            self._x_view, sos, self._zi, self._started, zi_unit, steady, half, power_code, power,
            self._h, self._env_count % self._h, env_prefix, env_suffix, env_buffer,
            self._decision_code, self._threshold, self._hd, self._dec_count % self._hd_state,
            dec_prefix, dec_suffix, dec_buffer, self._run, False, self._dummy, False, self._dummy,
            self._decisions,
        )
        if code >= 0:
            _raise_blown_up(self._x, code, self._count)
        kernels.channel_logic_kernel(self._decisions, self._groups, self._group_out, self._final)
        self._count += 1
        self._env_count += 1
        if self._mean:
            self._dec_count += 1
        return bool(self._final[0])

    def state(self) -> SlipState:
        """Snapshot of the current state (immutable copies)."""
        return SlipState(
            self._count,
            FilterState(_frozen(self._zi.copy()), _frozen(self._started.copy())),
            WindowState(self._env_count, *(_frozen(a.copy()) for a in self._env)),
            DecisionState(
                WindowState(self._dec_count, *(_frozen(a.copy()) for a in self._dec)),
                _frozen(self._run.copy()),
            ),
        )


def run_batch(
    x: np.ndarray, config: SlipConfig, *, keep: Iterable[str] = ()
) -> SlipDetection:
    """Run the pipeline of ``config`` over a whole recording.

    Parameters
    ----------
    x
        Samples, shape ``(n_channels, n_samples)``.
    config
        Pipeline configuration.
    keep
        ``"filtered"`` and/or ``"envelope"`` to keep intermediate signals.

    Returns
    -------
    SlipDetection
    """
    return SlipPipeline(config).run_batch(x, keep=keep)
