"""The detector chains of the slip comparison on one trial (private helpers).

Renders a trial at the internal rate and at the DAQ rate, runs every detector
family on it (digital pipeline, analog stage, discrete equivalents), and holds
the window-mean statistic, the decision and the attribution of calibration
maxima used by :func:`~circuitlab.dsp.compare.compare_slip_detection`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circuitlab.data_classes import dataclass
from circuitlab.dsp.blocks import SlipStage
from circuitlab.dsp.compare.protocol import DetectorSpec, _trial_condition


def _window_mean(envelope: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    """Causal mean over ``window`` samples with zero history (as the 'mean' decision)."""
    csum = np.cumsum(envelope, axis=-1)
    shifted = np.zeros_like(csum)
    shifted[:, window:] = csum[:, :-window]
    return (csum - shifted) / window


def _combined_statistic(means: NDArray[np.float64], groups: Sequence[Sequence[int]] | None) -> NDArray[np.float64]:
    if groups is None:
        return means.max(axis=0)
    return np.max(np.stack([means[[c - 1 for c in g]].min(axis=0) for g in groups]), axis=0)


def _decide(envelope: NDArray[np.float64], window: int, threshold: float,
            groups: Sequence[Sequence[int]] | None) -> NDArray[np.bool_]:
    from circuitlab.dsp.pipeline import ChannelLogicStage, DecisionStage

    stage = DecisionStage(window, float(threshold), "mean")
    decisions, _ = stage.process(np.ascontiguousarray(envelope, dtype=float),
                                 stage.initial_state(envelope.shape[0]))
    final, _ = ChannelLogicStage(None if groups is None else tuple(tuple(g) for g in groups)).process(decisions)
    return final


@dataclass
class _Rendered:
    trial_set: str
    index: int
    seed: int
    condition: str
    time: NDArray[np.float64]
    slip: tuple[float, float]
    events: tuple[Any, ...]
    envelopes: dict[str, NDArray[np.float64]]
    decisions_preset: NDArray[np.bool_] | None
    seen: dict[str, float]
    example: dict[str, Any] | None = None


def _vibration_share(stage: SlipStage, protocol: str, kwargs: Mapping[str, Any]) -> float:
    """Stage power gain on the generator's vibration spectrum relative to the pass band (analytic)."""
    from circuitlab.dsp.trials import Grating, PROTOCOLS

    proto = PROTOCOLS[protocol](**kwargs)
    f = np.geomspace(1.0, 100e3, 20000)
    stim = proto.stimulus
    if isinstance(stim, Grating):
        top = max(s.velocity for s in proto.slide) / stim.pitch
        weights = np.zeros_like(f)
        for k in range(1, stim.n_harmonics + 1):  # lines at k f0 with amplitude ratio**(k-1)
            weights += np.exp(-0.5 * ((f - k * top) / (0.02 * k * top)) ** 2) * stim.harmonic_ratio ** (2 * (k - 1))
    else:
        fc, fh = stim.corner(), stim.high_pass
        s = 1j * f
        hp = s / (s + fh)
        lp = fc**2 / (-(f**2) + 1j * math.sqrt(2) * fc * f + fc**2)
        weights = np.abs(hp * lp) ** 2
    gain2 = np.abs(stage.block.frequency_response(f)) ** 2
    df = np.gradient(f)
    return float(math.sqrt(np.sum(gain2 * weights * df) / np.sum(weights * df)))


def _vibration_rms(trial: Any) -> float:
    """Nominal RMS (V) of the slip vibration at the sensor output during steady slip, channel mean."""
    from circuitlab.dsp.trials import Grating

    p = trial.protocol
    g = float(np.mean(trial.channel_gains))
    if isinstance(p.stimulus, Grating):
        ratio = p.stimulus.harmonic_ratio
        power = sum(ratio ** (2 * (k - 1)) for k in range(1, p.stimulus.n_harmonics + 1)) / 2
        return g * p.vibration_amplitude * math.sqrt(power + p.stimulus.texture_noise**2)
    velocity = max(seg.velocity for seg in p.slide)
    return g * p.vibration_amplitude * math.sqrt(velocity / 0.04) * math.sqrt(p.stimulus.roughness / 0.8e-6)


def _render_trial(
    protocol: str, trial_set: str, set_kwargs: Mapping[str, Any], index: int, seed: int, *,
    stage: SlipStage, precision: SlipStage, detectors: Sequence[DetectorSpec], internal_rate: float,
    factor: int, fs_daq: float, digital_pipeline: Any, c2d_filters: Mapping[str, Any],
    keep_example: bool, analog_engine: str = "discrete", variant_pipelines: Mapping[str, Any] | None = None,
) -> _Rendered:
    from circuitlab.dsp.trials import generate_trial

    variant_pipelines = variant_pipelines or {}
    condition, condition_kwargs = _trial_condition(protocol, index)
    trial = generate_trial(protocol, seed=int(seed), fs=internal_rate, **set_kwargs, **condition_kwargs)
    daq = trial.subsample(factor)
    gt = trial.ground_truth
    envelopes: dict[str, NDArray[np.float64]] = {}

    # (a) digital pipeline on the DAQ-rate signals
    digital = digital_pipeline.run_batch(daq.signals, keep=("envelope",))
    envelopes["digital"] = np.asarray(digital.envelope)
    envelopes["digital-cal"] = envelopes["digital"]
    for spec in detectors:
        if spec.family == "a" and spec.drop_band_stops:
            envelopes[spec.label] = np.asarray(
                variant_pipelines[spec.label].run_batch(daq.signals, keep=("envelope",)).envelope)

    # (b) analog stage at the internal rate, envelope sampled at the DAQ rate
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        analog = stage.simulate(trial.signals, internal_rate, engine=analog_engine)
        analog_precision = precision.detector.simulate(analog.filtered, internal_rate)
    envelopes["analog"] = np.asarray(analog.envelope.output[:, ::factor])
    envelopes["analog-precision"] = np.asarray(analog_precision.output[:, ::factor])

    # (c) discrete equivalents at the DAQ rate + the same envelope model at the DAQ rate
    for spec in detectors:
        if spec.family != "c":
            continue
        filtered, _ = stage.clip_to_swing(c2d_filters[spec.label].filter(daq.signals, axis=-1))
        detector = stage.detector if spec.rectifier == "diode" else precision.detector
        envelopes[spec.label] = np.asarray(detector.simulate(filtered, fs_daq).output)

    t = trial.time
    slip_mask = trial.slip_mask
    hold = (t >= gt.contact_end + 0.1) & (t < gt.slip_start)
    y = analog.filtered
    env = analog.envelope.output
    seen = {
        "vibration_input_rms_mV": _vibration_rms(trial) * 1e3,
        "rms_slip_mV": float(np.sqrt(np.mean(y[:, slip_mask] ** 2)) * 1e3),
        "rms_hold_mV": float(np.sqrt(np.mean(y[:, hold] ** 2)) * 1e3),
        "peak_slip_V": float(np.max(np.abs(y[:, slip_mask]))),
        "above_0.3V_slip_pct": float(100 * np.mean(y[:, slip_mask] > 0.3)),
        "above_0.6V_slip_pct": float(100 * np.mean(y[:, slip_mask] > 0.6)),
        "env_slip_mV": float(np.mean(env[:, slip_mask]) * 1e3),
        "env_hold_mV": float(np.mean(env[:, hold]) * 1e3),
        "precision_env_slip_mV": float(np.mean(analog_precision.output[:, slip_mask]) * 1e3),
        "precision_env_hold_mV": float(np.mean(analog_precision.output[:, hold]) * 1e3),
    }
    example = None
    if keep_example:
        step = max(1, factor // 10)
        example = {
            "trial_set": trial_set, "condition": condition, "seed": int(seed),
            "time_internal": t[::step], "input": trial.signals[0, ::step],
            "rectifier_input": y[0, ::step], "time_daq": daq.time,
            "envelope_analog": envelopes["analog"][0], "slip_start": gt.slip_start, "slip_end": gt.slip_end,
        }
    return _Rendered(trial_set=trial_set, index=index, seed=int(seed), condition=condition, time=daq.time,
                     slip=(gt.slip_start, gt.slip_end), events=gt.events, envelopes=envelopes,
                     decisions_preset=np.asarray(digital.decision), seen=seen, example=example)


def _attribute(t: float, rendered: _Rendered, window_s: float) -> str:
    """Which non-slip event a calibration maximum at time ``t`` belongs to."""
    if t >= rendered.slip[1]:
        after_slip = t - rendered.slip[1]
    else:
        after_slip = math.inf
    best = None
    for event in rendered.events:
        if event.time <= t <= event.time + event.duration + window_s + 0.1:
            best = event
    if best is not None and (after_slip > t - best.time):
        return f"{best.kind} at {best.time:.3f} s (t = {t:.3f} s)"
    if after_slip < math.inf:
        return f"no transient event: {after_slip * 1e3:.0f} ms after the slip end (t = {t:.3f} s)"
    return f"no transient event: sensor noise (t = {t:.3f} s)"
