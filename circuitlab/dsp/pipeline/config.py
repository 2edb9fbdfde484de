"""Configuration of the slip pipeline: :class:`SlipConfig` and the option types.

The stages, their order and the conventions (zero-padded history, filter
initialisation) are described in :mod:`circuitlab.dsp.pipeline`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import fields, replace
from typing import Any, Literal

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.dsp.filters import BandPass, BandStop, check_band, design_network
from circuitlab.dsp.pipeline._common import _positive_window
from circuitlab.errors import CircuitlabError, SpecificationError

__all__ = [
    "READINGS",
    "SlipConfig",
]

RectifyMode = Literal["full", "half"]
DecisionMode = Literal["mean", "all", "whole-window", "envelope"]
FilterInitial = Literal["steady", "zero"]
OrderConvention = Literal["prototype", "polynomial"]
EnvelopeSpan = Literal["h", "h+1"]
EnvelopeDivisor = Literal["samples", "width"]
Alignment = Literal["trailing", "forward"]
ThresholdUnits = Literal["envelope", "volts"]
DelayDefinition = Literal["combined", "per-channel"]

#: The readings of the thesis text each option interprets (thesis §4.2-§4.4.1; line numbers
#: of the thesis text file).  ``describe()`` and docs/slip.md quote them.
READINGS: dict[str, dict[str, str]] = {
    "order_convention": {
        "cites": "eq. 4.1, 'N = M, n is the filter order' (L1227-1231); '4th-order' Butterworth and elliptic",
        "prototype": "order = N of the analog low-pass prototype (scipy/Matlab butter): a band filter of "
                     "order 4 has 8 poles",
        "polynomial": "order = degree n of the numerator and denominator polynomials of eq. 4.1: a band "
                      "filter of order 4 has 4 poles (prototype N = 2)",
    },
    "envelope_span": {
        "cites": "eq. 4.8, W_i = [Y(i) ... Y(i+h)] (L1275-1276)",
        "h": "the window holds h samples",
        "h+1": "the window holds h + 1 samples, Y(i) ... Y(i+h), as eq. 4.8 prints it",
    },
    "envelope_divisor": {
        "cites": "eq. 4.7, ENV = sqrt(1/W sum_{r=w1}^{w2} x_r^2), W = W2 - W1 (L1269-1271)",
        "samples": "divide by the number of samples in the window (a true RMS)",
        "width": "divide by W = w2 - w1, one less than the number of samples, as eq. 4.7 prints it",
    },
    "alignment": {
        "cites": "eq. 4.8, window W_i indexed by its first sample i (L1273-1276)",
        "trailing": "a window's value belongs to its last sample (causal, real-time)",
        "forward": "a window's value belongs to its first sample, W_i = [i .. i+h] (offline only)",
    },
    "decision": {
        "cites": "'ON if its average value within the time window overcomes an empirically established "
                 "threshold for the whole duration of the window itself' (L1372)",
        "mean": "mean of the envelope over a second window of h_d samples > threshold",
        "all": "the envelope (already the window's average) > threshold at every one of h_d samples",
        "whole-window": "the h_d-sample mean of the envelope > threshold at every one of h_d positions",
        "envelope": "the envelope > threshold at the sample (no second window)",
    },
    "threshold_units": {
        "cites": "'it has been set to 0.5 V' (L1372); rectified signal raised to the third power (L1244)",
        "envelope": "threshold compared with sqrt(mean(|y|^(2p))), in V^p",
        "volts": "threshold compared with the envelope taken back to volts, sqrt(mean(|y|^(2p)))^(1/p)",
    },
    "power": {
        "cites": "prose 'raised to the third power' (L1244); eq. 4.3-4.6 equate |H|^3 with |H|^(2/3) "
                 "and are not used",
    },
    "delay": {
        "cites": "eq. 4.12, mD_i = sum_k ch_k / 16 (L1417); Table 4.2 (L1401-1413); Fig. 4.12 (L1434)",
        "combined": "delay of the final OR-of-ANDs decision",
        "per-channel": "mean of the per-channel delays (eq. 4.12) over the channels that switch ON in the slip",
    },
    "filter_initial": {
        "cites": "not stated in the thesis (the start state of the recursive filters, §4.2.1)",
        "steady": "filters start in the steady state of the first sample",
        "zero": "filters start at rest (a DC offset gives a start-up transient)",
    },
}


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
        ``"mean"``, ``"all"``, ``"whole-window"`` or ``"envelope"`` (readings of
        L1372, see :data:`READINGS` and the module documentation).
    decision_window
        Decision window ``h_d`` in samples; None means the envelope window
        (its ``h`` or ``h + 1`` samples, as ``envelope_span`` says).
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
    order_convention
        ``"prototype"`` (``order`` is the prototype order N, 2N poles per band
        filter) or ``"polynomial"`` (``order`` is the degree of eq. 4.1's
        polynomials, i.e. the number of poles).
    envelope_span
        ``"h"`` or ``"h+1"`` samples in the envelope window (eq. 4.8).
    envelope_divisor
        ``"samples"`` (number of samples) or ``"width"`` (W = W2 - W1, eq. 4.7).
    alignment
        ``"trailing"`` (causal) or ``"forward"`` (windows labelled at their first
        sample, eq. 4.8; offline, :meth:`SlipPipeline.run_batch` only).
    threshold_units
        ``"envelope"`` (V**p) or ``"volts"`` (envelope ** (1/p)).
    delay
        ``"combined"`` or ``"per-channel"`` (eq. 4.12): which delay a
        comparison reports first (the pipeline itself does not use it).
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
    order_convention: OrderConvention = "prototype"
    envelope_span: EnvelopeSpan = "h"
    envelope_divisor: EnvelopeDivisor = "samples"
    alignment: Alignment = "trailing"
    threshold_units: ThresholdUnits = "envelope"
    delay: DelayDefinition = "combined"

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
        for option, allowed in (
            ("decision", ("mean", "all", "whole-window", "envelope")),
            ("order_convention", ("prototype", "polynomial")),
            ("envelope_span", ("h", "h+1")),
            ("envelope_divisor", ("samples", "width")),
            ("alignment", ("trailing", "forward")),
            ("threshold_units", ("envelope", "volts")),
            ("delay", ("combined", "per-channel")),
        ):
            if getattr(self, option) not in allowed:
                raise SpecificationError(
                    f"{option} must be one of {', '.join(repr(a) for a in allowed)}, "
                    f"got {getattr(self, option)!r}"
                )
        if self.envelope_divisor == "width" and self.envelope_samples < 2:
            raise SpecificationError(
                "envelope_divisor='width' divides by W = W2 - W1 = 0 for a one-sample window; "
                "use a longer window or envelope_divisor='samples'"
            )
        if self.order_convention == "polynomial":
            filters = ([("band_pass", self.band_pass)] if self.band_pass is not None else []) + [
                (f"band_stops[{i}]", stop) for i, stop in enumerate(self.band_stops)
            ]
            for label, filt in filters:
                if filt.order % 2:
                    raise SpecificationError(
                        f"{label}.order = {filt.order}: with order_convention='polynomial' a band "
                        "filter's order is its number of poles, which is even (2 per prototype pole)"
                    )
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
    def envelope_samples(self) -> int:
        """Samples summed by the envelope window: ``h`` or ``h + 1`` (``envelope_span``)."""
        return self.window + (1 if self.envelope_span == "h+1" else 0)

    @property
    def envelope_divisor_value(self) -> float:
        """Divisor of the envelope's window sum (eq. 4.7): samples, or ``W = samples - 1``."""
        n = self.envelope_samples
        return float(n - 1 if self.envelope_divisor == "width" else n)

    @property
    def envelope_root(self) -> float:
        """Exponent applied to the RMS envelope: ``1 / power`` for a threshold in volts, else 1."""
        return 1.0 / self.power if self.threshold_units == "volts" else 1.0

    @property
    def effective_decision_window(self) -> int:
        """Decision window ``h_d`` in samples (``decision_window``, else the envelope window;
        1 for the ``"envelope"`` rule, which has no second window)."""
        if self.decision == "envelope":
            return 1
        return self.decision_window if self.decision_window is not None else self.envelope_samples

    @property
    def alignment_lag(self) -> tuple[int, int]:
        """Samples by which a forward alignment moves (envelope, decision) earlier; (0, 0) if trailing.

        Each window is labelled at its first sample instead of its last: the
        envelope moves by ``samples - 1``, the decision by that plus ``h_d - 1``
        per windowed decision stage (two for ``"whole-window"``).
        """
        if self.alignment == "trailing":
            return 0, 0
        env = self.envelope_samples - 1
        hd = self.effective_decision_window
        stages = {"mean": 1, "all": 1, "whole-window": 2, "envelope": 0}[self.decision]
        return env, env + stages * (hd - 1)

    def prototype_order(self, order: int) -> int:
        """Prototype order ``N`` of a band filter of the given ``order`` under ``order_convention``."""
        return order // 2 if self.order_convention == "polynomial" else order

    @property
    def nyquist(self) -> float:
        """Nyquist frequency ``fs / 2`` in Hz."""
        return self.fs / 2.0

    def with_changes(self, **changes: Any) -> "SlipConfig":
        """A new configuration with some fields replaced.

        Parameters
        ----------
        **changes
            Field names and new values; an unknown field or invalid value raises
            :class:`~circuitlab.errors.SpecificationError`.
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
            self.band_pass, self.band_stops, fs=self.fs, clip_to_nyquist=self.clip_to_nyquist,
            order_convention=self.order_convention,
        )

    def describe(self) -> str:
        """One line per setting, for reports and ``--help`` style output."""
        lines = [f"preset {self.name}: fs = {self.fs:g} Hz"]
        if self.band_pass is not None:
            bp = self.band_pass
            lines.append(
                f"band-pass Butterworth order {bp.order} ({self.order_convention}: "
                f"{2 * self.prototype_order(bp.order)} poles) {bp.low_hz:g}-{bp.high_hz:g} Hz gain {bp.gain:g}"
            )
        for stop in self.band_stops:
            lines.append(
                f"band-stop elliptic order {stop.order} ({2 * self.prototype_order(stop.order)} poles) "
                f"{stop.low_hz:g}-{stop.high_hz:g} Hz "
                f"({stop.passband_ripple_db:g} dB ripple, {stop.stopband_attenuation_db:g} dB)"
            )
        lines.append(f"rectify {self.rectify}, power {self.power:g}")
        n = self.envelope_samples
        lines.append(
            f"envelope window {n} samples ({1e3 * n / self.fs:.4g} ms, span {self.envelope_span}, "
            f"divided by {self.envelope_divisor_value:g}), {self.alignment} alignment, "
            f"decision {self.decision} over {self.effective_decision_window} samples, "
            f"threshold {self.threshold:g} ({'V' if self.threshold_units == 'volts' else f'V^{self.power:g}'})"
        )
        lines.append(f"start state {self.filter_initial}; delay reported: {self.delay}")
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
