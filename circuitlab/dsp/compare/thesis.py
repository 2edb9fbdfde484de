"""Reproduction of the thesis' slip-detection tables (Table 4.2, §4.4.1; §4.4.2).

:func:`reproduce_thesis_tables` scores a configuration (default the ``mems-thesis`` /
``fsr-thesis`` presets) on trials of the calibrated generators with the thesis' definitions of
delay (eq. 4.12), detection and false positives.  The definitions as read and how each protocol
runs: docs/dsp_design.md, "circuitlab.dsp.compare.thesis".
"""

from __future__ import annotations

import math
import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.dsp.compare.result import bootstrap_mean_interval, wilson_interval
from circuitlab.errors import SpecificationError

__all__ = [
    "THESIS_TABLES",
    "ThesisTrial",
    "ThesisSet",
    "ThesisReproduction",
    "decision_statistic",
    "reproduce_thesis_tables",
]

#: The thesis' figures (§4.4.1, §4.4.2).
THESIS_TABLES: dict[str, dict[str, Any]] = {
    "mems": {
        "sets": {"400 um": 36.02, "440 um": 41.78, "480 um": 48.90},
        "false_positive_percent": {"400 um": 1.01, "440 um": 0.11, "480 um": 0.88},
        "detected": "30/30",
        "table_4_2": {
            "400 um": (43.37, 33.19, 33.19, 39.60, 34.32, 33.19, 35.83, 37.33, 30.55, 39.60),
            "440 um": (66.66, 55.44, 42.57, 37.29, 36.30, 39.27, 34.98, 33.99, 36.30, 34.98),
            "480 um": (73.48, 44.01, 55.98, 40.92, 47.96, 50.16, 43.56, 39.16, 44.88, 48.84),
        },
    },
    "fsr": {
        "sets": {"0.2 um": 35.44, "0.8 um": 31.89, "3.2 um": 25.71},
        "false_positive_percent": {"0.2 um": 0.0, "0.8 um": 0.0, "3.2 um": 0.0},
        "detected": "9/9 (three trials per surface, 2/4/8 cm/s)",
    },
}

_PITCHES_UM = (400.0, 440.0, 480.0)
_ROUGHNESS_UM = (0.2, 0.8, 3.2)
_SPEEDS_CM_S = (2.0, 4.0, 8.0)


@dataclass(frozen=True)
class ThesisTrial:
    """Scores of one trial.

    Attributes
    ----------
    trial_set, index, seed, condition
        Which trial.
    channel_delay_ms
        Eq. 4.12: mean per-channel delay (ms) over the channels that switched ON in the slip.
    channels_on
        Number of channels in that mean.
    combined_delay_ms
        Delay of the final decision (ms), NaN if missed.
    detected
        Final decision switched ON inside the slip.
    on_at_slip_start
        Final decision already ON at the slip start.
    false_positive_percent
        ON time outside the slip, % of ``t_fp``.
    t_fp_s
        Time outside the slip (s).
    false_positive_after_slip_percent
        The part of ``false_positive_percent`` in the 0.15 s after the slip end
        (the windows and the envelope decaying), as % of ``t_fp``.
    """

    trial_set: str
    index: int
    seed: int
    condition: str
    channel_delay_ms: float
    channels_on: int
    combined_delay_ms: float
    detected: bool
    on_at_slip_start: bool
    false_positive_percent: float
    t_fp_s: float
    false_positive_after_slip_percent: float = math.nan


@dataclass(frozen=True)
class ThesisSet:
    """Aggregate of one trial set, with 95 % intervals.

    Attributes
    ----------
    label, n_trials, detected
        Set label, trials, trials whose slip was detected.
    detected_interval
        Wilson 95 % interval of the detection rate.
    channel_delay_ms, channel_delay_interval
        Mean of the eq. 4.12 delays over the trials that have one, bootstrap 95 %.
    combined_delay_ms, combined_delay_interval
        Mean combined delay over detected trials, bootstrap 95 %.
    false_positive_percent, false_positive_interval
        Mean false-positive percentage, bootstrap 95 %.
    within_50ms
        Trials whose eq. 4.12 delay is at most 50 ms (Table 4.2: 25 of 30).
    false_positive_after_slip_percent
        Mean share of the false positives in the 0.15 s after the slip end (% of t_fp).
    thesis_delay_ms, thesis_false_positive_percent
        The thesis' figures for this set.
    """

    label: str
    n_trials: int
    detected: int
    detected_interval: tuple[float, float]
    channel_delay_ms: float
    channel_delay_interval: tuple[float, float]
    combined_delay_ms: float
    combined_delay_interval: tuple[float, float]
    false_positive_percent: float
    false_positive_interval: tuple[float, float]
    within_50ms: int
    thesis_delay_ms: float
    thesis_false_positive_percent: float
    false_positive_after_slip_percent: float = math.nan

    def delay_within(self, tolerance_ms: float, *, definition: str = "per-channel") -> bool:
        """Whether the mean delay is within ``tolerance_ms`` of the thesis figure."""
        value = self.channel_delay_ms if definition == "per-channel" else self.combined_delay_ms
        return bool(math.isfinite(value) and abs(value - self.thesis_delay_ms) <= tolerance_ms)


@dataclass(frozen=True, eq=False)
class ThesisReproduction:
    """Result of :func:`reproduce_thesis_tables`.

    Attributes
    ----------
    protocol, preset, n_trials, seed
        What was run.
    threshold, threshold_source
        Threshold used and where it came from (the preset, or the calibration rule).
    generator
        Generator overrides applied to every trial.
    trials, sets
        Per-trial scores and per-set aggregates.
    elapsed_s
        Wall time of the run.
    """

    protocol: str
    preset: str
    n_trials: int
    seed: int
    threshold: float
    threshold_source: str
    generator: Mapping[str, Any]
    trials: tuple[ThesisTrial, ...]
    sets: tuple[ThesisSet, ...]
    elapsed_s: float
    config_description: str = field(default="")

    def table_markdown(self) -> str:
        """The reproduction next to the thesis figures, one row per set."""
        rows = [
            "| set | eq. 4.12 delay, ms [95 %] | combined delay, ms [95 %] | thesis, ms | detected [Wilson 95 %] "
            "| FP % of t_fp [95 %] | of which < 0.15 s after slip | thesis FP % | eq. 4.12 <= 50 ms |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for s in self.sets:
            rows.append(
                f"| {s.label} | {_ci(s.channel_delay_ms, s.channel_delay_interval)} "
                f"| {_ci(s.combined_delay_ms, s.combined_delay_interval)} | {s.thesis_delay_ms:.2f} "
                f"| {s.detected}/{s.n_trials} [{s.detected_interval[0]:.2f}, {s.detected_interval[1]:.2f}] "
                f"| {_ci(s.false_positive_percent, s.false_positive_interval, 2)} "
                f"| {s.false_positive_after_slip_percent:.2f} "
                f"| {s.thesis_false_positive_percent:.2f} | {s.within_50ms}/{s.n_trials} |"
            )
        return "\n".join(rows)

    def trials_csv_text(self) -> str:
        """One row per trial."""
        head = ("trial_set,index,seed,condition,channel_delay_ms,channels_on,combined_delay_ms,detected,"
                "on_at_slip_start,false_positive_percent,t_fp_s,false_positive_after_slip_percent")
        rows = [head]
        for t in self.trials:
            rows.append(
                f"{t.trial_set},{t.index},{t.seed},{t.condition},{t.channel_delay_ms!r},{t.channels_on},"
                f"{t.combined_delay_ms!r},{int(t.detected)},{int(t.on_at_slip_start)},"
                f"{t.false_positive_percent!r},{t.t_fp_s!r},{t.false_positive_after_slip_percent!r}"
            )
        return "\n".join(rows) + "\n"

    def summary_markdown(self) -> str:
        """The whole summary: what ran, the table, the definitions."""
        generator = ", ".join(f"{k}={v!r}" for k, v in self.generator.items()) or "none"
        lines = [
            f"# Thesis reproduction: {self.protocol} protocol, preset {self.preset}",
            "",
            f"{self.n_trials} trials per set, seed {self.seed}; threshold {self.threshold:.6g} "
            f"({self.threshold_source}); generator overrides: {generator}; {self.elapsed_s:.1f} s.",
            "",
            "Pipeline:",
            "",
            *[f"    {line}" for line in self.config_description.splitlines()],
            "",
            self.table_markdown(),
            "",
            "Definitions: eq. 4.12 delay = mean over the channels that switched ON inside the slip of each "
            "channel's delay from the declared slip start (first encoder step, eq. 4.11); combined delay = "
            "the final OR-of-ANDs decision's; detected = the final decision switched ON inside the slip; "
            "FP = ON time outside the slip as % of t_fp = T - slip duration (§4.4.1, the post-slip time "
            "counts). Intervals: Wilson 95 % for detection, percentile bootstrap 95 % for means.",
        ]
        return "\n".join(lines) + "\n"

    def write(self, folder: str, *, inputs: Sequence[str] = ()) -> tuple[str, ...]:
        """Write ``summary.md`` and ``trials.csv`` into ``folder`` (created), atomically."""
        import os

        from circuitlab.io.files import atomic_write_text

        os.makedirs(folder, exist_ok=True)
        written = []
        for name, text in (("summary.md", self.summary_markdown()), ("trials.csv", self.trials_csv_text())):
            path = os.path.join(folder, name)
            atomic_write_text(path, text, inputs=inputs)
            written.append(path)
        return tuple(written)


def _ci(value: float, interval: tuple[float, float], digits: int = 1) -> str:
    if not math.isfinite(value):
        return "n/a"
    low, high = interval
    if math.isfinite(low) and math.isfinite(high):
        return f"{value:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"
    return f"{value:.{digits}f}"


def _running_min(values: np.ndarray, window: int) -> np.ndarray:
    """Causal minimum over ``window`` samples with zero history (as the 'all' rule sees it)."""
    from scipy.ndimage import minimum_filter1d

    padded = np.concatenate([np.zeros(values.shape[:-1] + (window - 1,)), values], axis=-1)
    out = minimum_filter1d(padded, size=window, axis=-1, origin=(window - 1) // 2)
    return out[..., window - 1:]


def _running_mean(values: np.ndarray, window: int) -> np.ndarray:
    csum = np.cumsum(values, axis=-1)
    shifted = np.zeros_like(csum)
    shifted[..., window:] = csum[..., :-window]
    return (csum - shifted) / window


def decision_statistic(envelope: np.ndarray, config: Any) -> np.ndarray:
    """The combined statistic (per-channel rule over ``h_d``, AND groups, OR across) the threshold decides on.

    The final decision is ON exactly when it exceeds the threshold (trailing alignment), so
    ``margin`` x its largest non-slip value is a threshold with that margin of no false positive.

    Parameters
    ----------
    envelope, config
        Envelopes ``(n_channels, n_samples)`` in the threshold's units; the :class:`~circuitlab.dsp.pipeline.SlipConfig`.

    Returns
    -------
    numpy.ndarray of shape (n_samples,)"""
    hd = config.effective_decision_window
    e = np.asarray(envelope, dtype=float)
    if config.decision == "all":
        per_channel = _running_min(e, hd)
    elif config.decision == "mean":
        per_channel = _running_mean(e, hd)
    elif config.decision == "whole-window":
        per_channel = _running_min(_running_mean(e, hd), hd)
    else:
        per_channel = e
    if config.groups is None:
        return per_channel.max(axis=0)
    return np.max(np.stack([per_channel[[c - 1 for c in g]].min(axis=0) for g in config.groups]), axis=0)


def _score(trial_set: str, index: int, seed: int, condition: str, time: np.ndarray,
           detection: Any, slip: tuple[float, float]) -> ThesisTrial:
    from circuitlab.dsp.metrics import channel_delays, detection_delay, evaluate_detection

    start, end = slip
    decision = np.asarray(detection.decision)
    dt = float(np.median(np.diff(time)))
    tail = (time >= end) & (time < end + 0.15)
    per_channel = channel_delays(time, detection.channel_decisions, start, slip_end=end)
    metrics = evaluate_detection(time, detection.decision, [slip])
    combined = detection_delay(time, detection.decision, start, slip_end=end)
    return ThesisTrial(
        trial_set=trial_set, index=index, seed=seed, condition=condition,
        channel_delay_ms=1e3 * per_channel.mean_delay_s, channels_on=per_channel.n_detected,
        combined_delay_ms=1e3 * combined, detected=bool(metrics.detected[0]),
        on_at_slip_start=bool(metrics.on_at_slip_start[0]),
        false_positive_percent=metrics.false_positive_percent, t_fp_s=metrics.t_fp_s,
        false_positive_after_slip_percent=100.0 * float((decision & tail).sum()) * dt / metrics.t_fp_s,
    )


def reproduce_thesis_tables(
    protocol: str = "mems",
    *,
    n_trials: int = 10,
    seed: int = 0,
    preset_name: str | None = None,
    config_overrides: Mapping[str, Any] | None = None,
    generator: Mapping[str, Any] | None = None,
    calibration_trials: int = 1,
    margin: float = 1.5,
    post_slip_exclusion: float = 0.15,
    progress: Callable[[int, int, str], None] | None = None,
) -> ThesisReproduction:
    """Score a configuration on calibrated trials with the thesis' definitions.

    Parameters
    ----------
    protocol
        ``"mems"`` (Table 4.2: Δp 400/440/480 um) or ``"fsr"`` (§4.4.2: 0.2/0.8/3.2 um;
        trial ``i`` slides at 2, 4, 8 cm/s for ``i mod 3 = 0, 1, 2``).
    n_trials
        Trials per set (thesis: 10 per grating, 3 per FSR surface).
    seed
        Master seed: ``SeedSequence(seed).spawn(2)`` gives the scoring and calibration streams.
    preset_name
        Pipeline preset (default ``"mems-thesis"`` / ``"fsr-thesis"``).
    config_overrides
        Fields of the configuration to replace (a reading to compare).
    generator
        Protocol fields or builder arguments for every trial (e.g. ``vibration_amplitude``).
    calibration_trials
        FSR only: calibration trials per set for the threshold rule (the thesis
        prints no FSR threshold).  Ignored for MEMS, whose threshold is printed.
    margin
        FSR threshold = ``margin`` x the largest non-slip :func:`decision_statistic`
        of the calibration trials (the rule of :mod:`circuitlab.dsp.compare`).
    post_slip_exclusion
        FSR threshold rule: seconds after the slip end left out of the calibration
        maximum (the window and the envelope's decay; the scoring still counts them).
    progress
        Called as ``progress(done, total, what)`` after each trial.
    """
    from circuitlab.budgets import require_memory
    from circuitlab.dsp.pipeline import SlipPipeline
    from circuitlab.dsp.presets import preset
    from circuitlab.dsp.trials import generate_trial

    if protocol not in ("mems", "fsr"):
        raise SpecificationError(f"unknown protocol {protocol!r}: use 'mems' or 'fsr'")
    if isinstance(n_trials, bool) or int(n_trials) < 1:
        raise SpecificationError(f"n_trials must be a positive integer, got {n_trials!r}")
    n_trials = int(n_trials)
    started = _time.perf_counter()
    name = preset_name or f"{protocol}-thesis"
    config = preset(name, **dict(config_overrides or {}))
    generator = dict(generator or {})
    sets = ([(f"{p:g} um", {"pitch_um": p}) for p in _PITCHES_UM] if protocol == "mems"
            else [(f"{r:g} um", {"roughness_um": r}) for r in _ROUGHNESS_UM])
    n_calibration = int(calibration_trials) if protocol == "fsr" else 0
    # one trial at a time is in memory: signals, envelopes and the analog simulation (~8 arrays)
    rate = 100e3 if protocol == "fsr" else config.fs
    require_memory(8 * 8 * 16 * 12.0 * rate, "one thesis-reproduction trial")
    scoring_stream, calibration_stream = np.random.SeedSequence(int(seed)).spawn(2)
    scoring = [s.generate_state(n_trials) for s in scoring_stream.spawn(len(sets))]
    calibration = [s.generate_state(max(n_calibration, 1)) for s in calibration_stream.spawn(len(sets))]
    total = len(sets) * (n_trials + n_calibration)
    done = 0
    stage = None
    if protocol == "fsr":
        from circuitlab.dsp.blocks import slip_stage

        stage = slip_stage()

    def render(kwargs: Mapping[str, Any], index: int, trial_seed: int) -> tuple[Any, np.ndarray, str]:
        if protocol == "mems":
            trial = generate_trial("mems-thesis", seed=int(trial_seed), fs=config.fs, **kwargs, **generator)
            return trial, trial.signals, "double ramp 6.7/10 mm/s"
        speed = _SPEEDS_CM_S[index % len(_SPEEDS_CM_S)]
        options = {"speed_cm_s": speed, **generator}
        trial = generate_trial("fsr-thesis", seed=int(trial_seed), **kwargs, **options)
        factor = int(round(trial.fs / config.fs))
        if factor < 1 or abs(factor * config.fs - trial.fs) > 1e-6 * trial.fs:
            raise SpecificationError(
                f"the FSR trials are rendered at {trial.fs:g} Hz, not a multiple of the DAQ rate {config.fs:g} Hz")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            simulated = stage.simulate(trial.signals, trial.fs)
        return trial.subsample(factor), np.asarray(simulated.envelope.output[:, ::factor]), f"{speed:g} cm/s"

    threshold = config.threshold
    source = f"preset {name}"
    if protocol == "fsr":
        largest = 0.0
        envelope_config = config.with_changes(threshold=0.0)
        pipeline0 = SlipPipeline(envelope_config)
        for k, (label, kwargs) in enumerate(sets):
            for i, trial_seed in enumerate(calibration[k][:n_calibration]):
                daq, envelope_input, _ = render(kwargs, i, int(trial_seed))
                envelope = pipeline0.run_batch(envelope_input, keep=("envelope",)).envelope
                statistic = decision_statistic(envelope, envelope_config)
                gt = daq.ground_truth
                outside = (daq.time < gt.slip_start) | (daq.time >= gt.slip_end + post_slip_exclusion)
                largest = max(largest, float(np.max(statistic[outside])))
                done += 1
                if progress is not None:
                    progress(done, total, f"calibration {label}")
        threshold = margin * largest
        source = (f"calibration rule: {margin:g} x the largest decision statistic outside "
                  f"[slip start, slip end + {post_slip_exclusion:g} s) of {n_calibration} calibration "
                  "trial(s) per set (the thesis prints no FSR threshold)")
        config = config.with_changes(threshold=threshold)
    pipeline = SlipPipeline(config)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)).spawn(3)[2])
    trials: list[ThesisTrial] = []
    summaries: list[ThesisSet] = []
    thesis = THESIS_TABLES[protocol]
    for k, (label, kwargs) in enumerate(sets):
        scored = []
        for i, trial_seed in enumerate(scoring[k]):
            daq, signals, condition = render(kwargs, i, int(trial_seed))
            detection = pipeline.run_batch(signals)
            gt = daq.ground_truth
            scored.append(_score(label, i, int(trial_seed), condition, daq.time, detection,
                                 (gt.slip_start, gt.slip_end)))
            done += 1
            if progress is not None:
                progress(done, total, label)
        trials.extend(scored)
        summaries.append(_aggregate(label, scored, rng, thesis["sets"][label],
                                    thesis["false_positive_percent"][label]))
    return ThesisReproduction(
        protocol=protocol, preset=name, n_trials=n_trials, seed=int(seed), threshold=float(threshold),
        threshold_source=source, generator=generator, trials=tuple(trials), sets=tuple(summaries),
        elapsed_s=_time.perf_counter() - started, config_description=config.describe(),
    )


def _aggregate(label: str, scored: Sequence[ThesisTrial], rng: np.random.Generator,
               thesis_delay: float, thesis_fp: float) -> ThesisSet:
    channel = [t.channel_delay_ms for t in scored if math.isfinite(t.channel_delay_ms)]
    combined = [t.combined_delay_ms for t in scored if math.isfinite(t.combined_delay_ms)]
    fp = [t.false_positive_percent for t in scored]
    detected = sum(t.detected for t in scored)
    return ThesisSet(
        label=label, n_trials=len(scored), detected=detected,
        detected_interval=wilson_interval(detected, len(scored)),
        channel_delay_ms=float(np.mean(channel)) if channel else math.nan,
        channel_delay_interval=bootstrap_mean_interval(channel, rng),
        combined_delay_ms=float(np.mean(combined)) if combined else math.nan,
        combined_delay_interval=bootstrap_mean_interval(combined, rng),
        false_positive_percent=float(np.mean(fp)),
        false_positive_interval=bootstrap_mean_interval(fp, rng),
        within_50ms=sum(1 for v in channel if v <= 50.0),
        thesis_delay_ms=float(thesis_delay), thesis_false_positive_percent=float(thesis_fp),
        false_positive_after_slip_percent=float(np.mean([t.false_positive_after_slip_percent for t in scored])),
    )
