"""Configuration of the slip pipeline: :class:`SlipConfig` and the option types.

The stages, their order and the conventions (zero-padded history, filter
initialisation) are described in :mod:`circuitlab.dsp.pipeline`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, fields, replace
from typing import Any, Literal

import numpy as np

from circuitlab.dsp.filters import BandPass, BandStop, check_band, design_network
from circuitlab.dsp.pipeline._common import _positive_window
from circuitlab.errors import CircuitlabError, SpecificationError

__all__ = [
    "SlipConfig",
]

RectifyMode = Literal["full", "half"]
DecisionMode = Literal["mean", "all"]
FilterInitial = Literal["steady", "zero"]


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
