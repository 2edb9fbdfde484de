"""Analog slip stage versus its discrete equivalents versus the digital pipeline (issue 6, item 5).

:func:`compare_slip_detection` runs, on the *same* synthetic trials
(:mod:`circuitlab.dsp.trials`, seeded), three families of detectors and scores
them with the thesis metrics (:func:`circuitlab.dsp.metrics.evaluate_detection`):

(a) ``digital`` -- the digital pipeline of the protocol's preset
    (:func:`circuitlab.dsp.presets.preset`) on the DAQ-rate signals, with the
    preset threshold; ``digital-cal`` is the same pipeline with the threshold
    chosen by the calibration rule below.
(b) ``analog`` -- the analog slip stage (:func:`circuitlab.dsp.blocks.slip_stage`,
    brief §3 values, TL074 single-pole linearization, 1N4148 into
    100 kOhm || 100 nF) simulated at a high internal rate (default
    100 kHz for FSR): its linear part as the Tustin equivalent at that rate
    (error report over the signal band in the result), then the
    sample-by-sample diode + RC envelope model
    (:mod:`circuitlab.dsp.envelope`).  The envelope is sampled at the DAQ rate
    (every ``internal_rate / fs``-th sample, as an ADC would) and thresholded
    in software with the thesis' 40 ms window (mean over 80 samples at
    2 kHz).  ``analog-precision`` is the same with a precision (op-amp)
    rectifier instead of the plain diode (brief §3: the variant to offer when
    the ~0.3-0.6 V drop swallows small signals).
(c) ``c2d-<method>`` -- the discrete equivalents of the analog linear block
    *at the DAQ rate* (Tustin, Tustin pre-warped at the stage's -3 dB corner,
    ZOH, FOH, matched, impulse), fed with the DAQ-rate signals, followed by the
    same diode + RC model at the DAQ rate and the same software threshold.

By default the analog simulation does not use the transient engine
(:mod:`circuitlab.analysis.tran`): the linear part of the stage is exactly
linear (the diode loads an op-amp output, :func:`~circuitlab.dsp.blocks.analog_block`
checks it), so its discrete equivalent at 100 kHz plus the scalar diode/RC
model is the same circuit at about 1/100 of the cost (0.1 s against ~10 s per
FSR trial); the op-amp swing is applied as a clip, the slew rate is reported
when approached, the diode's charge storage is left out.  ``analog_engine="tran"``
runs the whole netlist in the transient engine instead (the summary says which
was used).

Trials
------
The trials are rendered at the internal rate and the DAQ-rate signals are the
same realization subsampled (:meth:`circuitlab.dsp.trials.Trial.subsample`, no
anti-alias filter).  FSR protocol: three trial sets by surface roughness
(0.2, 0.8, 3.2 um); trial ``i`` of a set slides at 2, 4, 8 cm/s for
``i mod 3 = 0, 1, 2``.  MEMS protocol: three sets by grating pitch (400, 440,
480 um), 16 channels, Table 4.1 channel logic for every detector.

Threshold rule (documented, not tuned)
--------------------------------------
Every detector except ``digital`` gets its threshold from *calibration
trials* -- same protocol and sets, seeds from an independent stream
(``SeedSequence(seed).spawn(2)[1]``), never scored.  For a detector, the
decision statistic is ``S(t)`` = the 40 ms window mean of the envelope, combined
across channels like the decision (max over channels for OR; max over groups
of the min within each group for AND/OR).  The threshold is
``margin * max S(t)`` over the calibration trials' time outside
``[slip_start, slip_end + post_slip_exclusion)`` (contact, hold with taps and
bumps, release), with ``margin = 1.5`` (3.5 dB) and ``post_slip_exclusion =
0.15 s`` (the 40 ms window plus the envelope and vibration decay), both fixed
a priori.  In words: "50 % above the largest non-slip excursion seen during
calibration".  It is a rule for no false positives on the calibration data;
what it gives on the scoring trials is reported as it comes out.

Metrics
-------
Per trial: delay to the first OFF->ON transition inside the slip interval,
detected or not, false positives as % of the time outside slip (thesis
definition, nothing excluded) and, for information, with ``post_slip_exclusion``
excluded after the slip end.  Per detector and trial set: mean and standard
deviation of the delays of the detected trials, true-positive rate (and the
share detected within 70 ms, the physiological bound), mean false positives.
The thesis' figures are listed next to ours, labelled as such
(:data:`THESIS_FIGURES`).
"""

from __future__ import annotations

import io
import math
import time as _time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from circuitlab.dsp.blocks import SlipStage, _format_hz, slip_stage
from circuitlab.dsp.discretize import METHODS, DiscretizationErrorReport
from circuitlab.errors import SpecificationError

__all__ = [
    "THESIS_FIGURES",
    "DetectorSpec",
    "TrialOutcome",
    "SetSummary",
    "SlipComparison",
    "compare_slip_detection",
    "default_detectors",
    "trial_sets",
]

#: Published figures (brief §3 and §4), for side-by-side display only.
THESIS_FIGURES: dict[str, dict[str, Any]] = {
    "fsr": {
        "what": "thesis §4.4.2 (brief §3): hardware slip stage (analog filter + diode + RC, "
                "envelope sampled at 2 kHz, 40 ms software threshold) on FSR trials",
        "detector": "analog",
        "sets": {"0.2 um": {"mean_delay_ms": 35.44, "false_positive_percent": 0.0},
                 "0.8 um": {"mean_delay_ms": 31.89, "false_positive_percent": 0.0},
                 "3.2 um": {"mean_delay_ms": 25.71, "false_positive_percent": 0.0}},
        "note": "no false positives reported",
    },
    "mems": {
        "what": "thesis §4.4.1 (brief §4, Table 4.2): digital pipeline on the 16-channel MEMS sensor",
        "detector": "digital",
        "sets": {"400 um": {"mean_delay_ms": 36.02, "false_positive_percent": 1.01},
                 "440 um": {"mean_delay_ms": 41.78, "false_positive_percent": 0.11},
                 "480 um": {"mean_delay_ms": 48.90, "false_positive_percent": 0.88}},
        "note": "30/30 slips detected",
    },
}

FSR_SPEEDS_CM_S = (2.0, 4.0, 8.0)
FSR_ROUGHNESS_UM = (0.2, 0.8, 3.2)
MEMS_PITCHES_UM = (400.0, 440.0, 480.0)
DEFAULT_MARGIN = 1.5
DEFAULT_POST_SLIP_EXCLUSION = 0.15
MAX_DELAY_S = 0.070
#: Default internal (analog simulation) rate per protocol, rounded to a multiple of the DAQ rate.
#: MEMS trials have 16 channels of 6.5 s: 38 kHz keeps the run short and the Tustin
#: equivalent within 0.1 dB of the stage over 1 Hz-7.6 kHz (its content is < 200 Hz plus noise).
DEFAULT_INTERNAL_RATE = {"fsr": 100e3, "mems": 38e3}


def trial_sets(protocol: str) -> tuple[tuple[str, dict[str, Any]], ...]:
    """The trial sets of a protocol: ``(label, generator keyword arguments)``.

    Parameters
    ----------
    protocol
        ``"fsr"`` (one set per surface roughness) or ``"mems"`` (one per grating pitch).

    Returns
    -------
    tuple
        ``(label, keyword arguments of circuitlab.dsp.trials.generate_trials)`` pairs.
    """
    if protocol == "fsr":
        return tuple((f"{r:g} um", {"roughness_um": r}) for r in FSR_ROUGHNESS_UM)
    if protocol == "mems":
        return tuple((f"{p:g} um", {"pitch_um": p}) for p in MEMS_PITCHES_UM)
    raise SpecificationError(f"unknown protocol {protocol!r}: use 'fsr' or 'mems'")


def _trial_condition(protocol: str, index: int) -> tuple[str, dict[str, Any]]:
    if protocol == "fsr":
        speed = FSR_SPEEDS_CM_S[index % len(FSR_SPEEDS_CM_S)]
        return f"{speed:g} cm/s", {"speed_cm_s": speed}
    return "double ramp 6.7/10 mm/s", {}


# ---------------------------------------------------------------------------
# detectors and results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class DetectorSpec:
    """One detector of the comparison.

    Attributes
    ----------
    label
        Short name (``"digital"``, ``"analog"``, ``"c2d-tustin"``...).
    family
        ``"a"`` (digital), ``"b"`` (analog at the internal rate) or ``"c"``
        (discrete equivalent at the DAQ rate).
    description
        One line for the summary.
    method, prewarp
        Discretization (family c).
    rectifier
        ``"diode"`` or ``"precision"`` (families b, c).
    calibrated
        Threshold from the calibration rule (else the preset's).
    """

    label: str
    family: str
    description: str
    method: str | None = None
    prewarp: float | None = None
    rectifier: str = "diode"
    calibrated: bool = True


def default_detectors(stage: SlipStage, fs_daq: float) -> tuple[DetectorSpec, ...]:
    """The detectors of the comparison for ``stage`` at the DAQ rate ``fs_daq``.

    Parameters
    ----------
    stage
        The analog slip stage (:func:`circuitlab.dsp.blocks.slip_stage`).
    fs_daq
        Sampling rate of the acquisition, Hz; the discrete equivalents run at it
        and the pre-warped Tustin one is exact at the stage's first -3 dB corner
        (at 0.45·fs_daq when that corner is above Nyquist).

    Returns
    -------
    tuple of DetectorSpec
        The digital pipeline (preset and calibrated threshold), the analog
        stage (diode and precision rectifier) and one discrete equivalent per
        method of :data:`circuitlab.dsp.discretize.METHODS` (plus the pre-warped Tustin).
    """
    corners = stage.block.minus_3db_frequencies()
    prewarp = corners[0] if corners and corners[0] < 0.5 * fs_daq else 0.45 * fs_daq
    specs = [
        DetectorSpec("digital", "a", "digital pipeline, preset threshold", calibrated=False),
        DetectorSpec("digital-cal", "a", "digital pipeline, threshold by the calibration rule"),
        DetectorSpec("analog", "b", "analog slip stage (1N4148) at the internal rate, envelope sampled"),
        DetectorSpec("analog-precision", "b", "analog slip stage with a precision rectifier",
                     rectifier="precision"),
    ]
    for method in METHODS:
        specs.append(DetectorSpec(f"c2d-{method}", "c", f"{method} equivalent at the DAQ rate + diode/RC",
                                  method=method))
        if method == "tustin":
            specs.append(DetectorSpec(
                "c2d-tustin-pw", "c", f"tustin pre-warped at {prewarp:.4g} Hz at the DAQ rate + diode/RC",
                method="tustin", prewarp=round(prewarp, 3)))
    return tuple(specs)


@dataclass(frozen=True)
class TrialOutcome:
    """Score of one detector on one trial.

    Attributes
    ----------
    detector, trial_set, index, seed, condition
        Which detector, set, trial (0-based within the set), its seed and condition.
    delay_s
        Delay to the first OFF->ON transition in the slip (NaN when missed).
    detected, on_at_slip_start
        As in :class:`~circuitlab.dsp.metrics.DetectionMetrics`.
    false_positive_percent
        Thesis definition (nothing excluded).
    false_positive_excluding_tail_percent
        With ``post_slip_exclusion`` seconds after the slip end excluded.
    """

    detector: str
    trial_set: str
    index: int
    seed: int
    condition: str
    delay_s: float
    detected: bool
    on_at_slip_start: bool
    false_positive_percent: float
    false_positive_excluding_tail_percent: float


@dataclass(frozen=True)
class SetSummary:
    """Aggregate of one detector over one trial set.

    Attributes
    ----------
    detector, trial_set
        Labels.
    n_trials, n_detected, n_within_70ms
        Counts.
    mean_delay_ms, std_delay_ms
        Over the detected trials (NaN if none; std NaN with fewer than 2).
    true_positive_rate
        ``n_detected / n_trials``.
    false_positive_percent, false_positive_excluding_tail_percent
        Means over the trials.
    threshold
        Threshold used (envelope units).
    """

    detector: str
    trial_set: str
    n_trials: int
    n_detected: int
    n_within_70ms: int
    mean_delay_ms: float
    std_delay_ms: float
    true_positive_rate: float
    false_positive_percent: float
    false_positive_excluding_tail_percent: float
    threshold: float


def _fmt(value: float, digits: int = 2) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


@dataclass(frozen=True, eq=False)
class SlipComparison:
    """Result of :func:`compare_slip_detection`.

    Attributes
    ----------
    protocol, n_trials, seed, fs_daq, internal_rate
        What was run.
    margin, post_slip_exclusion
        Parameters of the threshold rule.
    detectors
        The :class:`DetectorSpec` objects, in table order.
    thresholds
        ``label -> threshold`` (envelope units: V, or V**p for the digital pipeline).
    daq_warnings
        The faithfulness warnings of :func:`~circuitlab.dsp.discretize.discretize` for the
        DAQ-rate equivalents, one line each.
    threshold_sources
        ``label -> where the calibration maximum came from`` (contact, tap, bump, release,
        slip tail or sensor noise, with its time).
    outcomes
        Per-trial scores.
    summaries
        Per detector and trial set.
    daq_reports
        ``label -> DiscretizationErrorReport`` of the family-(c) filters at the DAQ rate
        (1 Hz .. 0.45 fs_daq).
    internal_reports
        ``"signal band"`` and ``"full band"`` error reports of the internal-rate filter.
    stage
        The analog slip stage.
    seen
        Per trial set, what the analog chain sees (RMS and peaks at the rectifier input,
        envelope levels, share of the vibration spectrum in the stage's pass band).
    example
        Signals of the first scoring trial of the last set, for :meth:`plot_example`.
    notes
        Explanations (why the DAQ-rate equivalents cannot be faithful, what was simulated).
    elapsed_s
        Wall time of the run.
    """

    protocol: str
    n_trials: int
    seed: int
    fs_daq: float
    internal_rate: float
    margin: float
    post_slip_exclusion: float
    detectors: tuple[DetectorSpec, ...]
    thresholds: Mapping[str, float]
    threshold_sources: Mapping[str, str]
    daq_warnings: tuple[str, ...]
    outcomes: tuple[TrialOutcome, ...]
    summaries: tuple[SetSummary, ...]
    daq_reports: Mapping[str, DiscretizationErrorReport]
    internal_reports: Mapping[str, DiscretizationErrorReport]
    stage: SlipStage
    seen: tuple[dict[str, Any], ...]
    example: Mapping[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    elapsed_s: float = math.nan

    # -- lookups
    @property
    def set_labels(self) -> tuple[str, ...]:
        """Trial-set labels in order."""
        return tuple(dict.fromkeys(s.trial_set for s in self.summaries))

    def summary_for(self, detector: str, trial_set: str) -> SetSummary:
        """The :class:`SetSummary` of one detector and set."""
        for s in self.summaries:
            if s.detector == detector and s.trial_set == trial_set:
                return s
        raise KeyError((detector, trial_set))

    # -- tables
    def table_rows(self) -> list[dict[str, Any]]:
        """One dict per detector and set (the CSV/markdown table)."""
        rows = []
        for s in self.summaries:
            rows.append({
                "detector": s.detector, "trial_set": s.trial_set, "n_trials": s.n_trials,
                "n_detected": s.n_detected, "n_within_70ms": s.n_within_70ms,
                "mean_delay_ms": s.mean_delay_ms, "std_delay_ms": s.std_delay_ms,
                "true_positive_rate": s.true_positive_rate,
                "false_positive_percent": s.false_positive_percent,
                "false_positive_excluding_tail_percent": s.false_positive_excluding_tail_percent,
                "threshold": s.threshold,
            })
        return rows

    def table_markdown(self) -> str:
        """Markdown table: per detector and set, mean delay, std, TPR, FP %."""
        lines = ["| detector | set | mean delay (ms) | std (ms) | TPR | within 70 ms | FP % | "
                 f"FP % excl. {self.post_slip_exclusion * 1e3:.0f} ms tail | threshold |",
                 "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
        for s in self.summaries:
            lines.append(
                f"| {s.detector} | {s.trial_set} | {_fmt(s.mean_delay_ms)} | {_fmt(s.std_delay_ms)} | "
                f"{s.n_detected}/{s.n_trials} | {s.n_within_70ms}/{s.n_trials} | "
                f"{_fmt(s.false_positive_percent)} | {_fmt(s.false_positive_excluding_tail_percent)} | "
                f"{s.threshold:.4g} |")
        return "\n".join(lines)

    def thesis_markdown(self) -> str:
        """The thesis' figures for this protocol (labelled as such) next to ours."""
        figures = THESIS_FIGURES[self.protocol]
        ours = figures["detector"]
        lines = [f"Thesis figures: {figures['what']} ({figures['note']}).", "",
                 f"| set | thesis mean delay (ms) | thesis FP % | ours ({ours}) mean delay (ms) | "
                 f"ours ({ours}) FP % | ours ({ours}) TPR |",
                 "|---|---:|---:|---:|---:|---:|"]
        for label, values in figures["sets"].items():
            try:
                s = self.summary_for(ours, label)
                mine = (_fmt(s.mean_delay_ms), _fmt(s.false_positive_percent), f"{s.n_detected}/{s.n_trials}")
            except KeyError:
                mine = ("n/a", "n/a", "n/a")
            lines.append(f"| {label} | {values['mean_delay_ms']:.2f} | {values['false_positive_percent']:.2f} | "
                         f"{mine[0]} | {mine[1]} | {mine[2]} |")
        return "\n".join(lines)

    def error_report_markdown(self) -> str:
        """Markdown table of the discretization error reports."""
        lines = ["| filter | rate (Hz) | band (Hz) | max mag. error (dB) | max phase error (deg) | "
                 "analog at band end (dB) | discrete at band end (dB) |",
                 "|---|---:|---|---:|---:|---:|---:|"]
        items = [(f"internal tustin ({k})", r) for k, r in self.internal_reports.items()]
        items += list(self.daq_reports.items())
        for label, r in items:
            with np.errstate(divide="ignore"):
                a_end = 20 * np.log10(abs(r.analog[-1]))
                d_end = 20 * np.log10(abs(r.discrete[-1]))
            lines.append(f"| {label} | {r.fs:g} | {r.band[0]:g}-{r.band[1]:g} | {r.max_magnitude_error_db:.3g} | "
                         f"{r.max_phase_error_deg:.3g} | {a_end:.1f} | {d_end:.1f} |")
        return "\n".join(lines)

    def to_csv(self, path: str | Path) -> Path:
        """Write the per-detector, per-set table (atomically)."""
        from circuitlab.io.files import atomic_write_text

        rows = self.table_rows()
        header = list(rows[0])
        text = [",".join(header)]
        for row in rows:
            text.append(",".join(_csv_value(row[k]) for k in header))
        return atomic_write_text(path, "\n".join(text) + "\n")

    def outcomes_to_csv(self, path: str | Path) -> Path:
        """Write one row per detector and trial (atomically)."""
        from circuitlab.io.files import atomic_write_text

        header = ["detector", "trial_set", "index", "seed", "condition", "delay_ms", "detected",
                  "on_at_slip_start", "false_positive_percent", "false_positive_excluding_tail_percent"]
        text = [",".join(header)]
        for o in self.outcomes:
            text.append(",".join([o.detector, o.trial_set, str(o.index), str(o.seed), o.condition,
                                  _csv_value(o.delay_s * 1e3), str(int(o.detected)),
                                  str(int(o.on_at_slip_start)), _csv_value(o.false_positive_percent),
                                  _csv_value(o.false_positive_excluding_tail_percent)]))
        return atomic_write_text(path, "\n".join(text) + "\n")

    def error_reports_to_csv(self, path: str | Path) -> Path:
        """Write ``filter,fs,f_lo,f_hi,max_magnitude_error_db,max_phase_error_deg,max_group_delay_error_s``."""
        from circuitlab.io.files import atomic_write_text

        text = ["filter,fs,f_lo,f_hi,max_magnitude_error_db,max_phase_error_deg,max_group_delay_error_s"]
        items = [(f"internal-tustin-{k.replace(' ', '-')}", r) for k, r in self.internal_reports.items()]
        items += list(self.daq_reports.items())
        for label, r in items:
            text.append(",".join([label, _csv_value(r.fs), _csv_value(r.band[0]), _csv_value(r.band[1]),
                                  _csv_value(r.max_magnitude_error_db), _csv_value(r.max_phase_error_deg),
                                  _csv_value(r.max_group_delay_error_s)]))
        return atomic_write_text(path, "\n".join(text) + "\n")

    # -- plots
    def plot_delays(self, ax: Any = None) -> Any:
        """Per-trial delays (ms) by detector and set, thesis means marked; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(10, 4.5))
        labels = [d.label for d in self.detectors]
        sets = self.set_labels
        width = 0.8 / max(len(sets), 1)
        colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for j, trial_set in enumerate(sets):
            for i, label in enumerate(labels):
                delays = [o.delay_s * 1e3 for o in self.outcomes
                          if o.detector == label and o.trial_set == trial_set and o.detected]
                x = i + (j - (len(sets) - 1) / 2) * width
                ax.scatter(np.full(len(delays), x), delays, s=14, color=colors[j % len(colors)],
                           label=trial_set if i == 0 else None, zorder=3)
                s = self.summary_for(label, trial_set)
                if math.isfinite(s.mean_delay_ms):
                    ax.hlines(s.mean_delay_ms, x - width / 2.5, x + width / 2.5, color="k", lw=1.2, zorder=4)
                ax.annotate(f"{s.n_detected}/{s.n_trials}", (x, 0), xytext=(0, -2), textcoords="offset points",
                            ha="center", va="top", fontsize=6)
        figures = THESIS_FIGURES[self.protocol]
        if figures["detector"] in labels:
            i = labels.index(figures["detector"])
            for j, (trial_set, values) in enumerate(figures["sets"].items()):
                x = i + (j - (len(sets) - 1) / 2) * width
                ax.scatter([x], [values["mean_delay_ms"]], marker="*", s=90, color="k", zorder=5,
                           label="thesis mean" if j == 0 else None)
        ax.axhline(MAX_DELAY_S * 1e3, color="tab:red", ls="--", lw=0.8, label="70 ms bound")
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("delay (ms)")
        ax.set_ylim(bottom=-8)
        ax.set_title(f"{self.protocol.upper()} trials: detection delays (bar: mean; n/N detected)")
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
        return ax

    def plot_false_positives(self, ax: Any = None) -> Any:
        """Mean false positives (% of time outside slip) by detector and set; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(10, 4.5))
        labels = [d.label for d in self.detectors]
        sets = self.set_labels
        width = 0.8 / max(len(sets), 1)
        for j, trial_set in enumerate(sets):
            values = [self.summary_for(label, trial_set).false_positive_percent for label in labels]
            x = np.arange(len(labels)) + (j - (len(sets) - 1) / 2) * width
            ax.bar(x, values, width=width, label=trial_set)
        figures = THESIS_FIGURES[self.protocol]
        if figures["detector"] in labels:
            i = labels.index(figures["detector"])
            for j, (_, values) in enumerate(figures["sets"].items()):
                x = i + (j - (len(sets) - 1) / 2) * width
                ax.scatter([x], [values["false_positive_percent"]], marker="*", s=90, color="k", zorder=5,
                           label="thesis" if j == 0 else None)
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_ylabel("false positives (% of time outside slip)")
        ax.set_title(f"{self.protocol.upper()} trials: false positives (thesis definition)")
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=7)
        return ax

    def plot_responses(self, ax: Any = None) -> Any:
        """Analog stage magnitude against its DAQ-rate equivalents up to Nyquist; returns the axes."""
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(8, 4.5))
        f = np.geomspace(10.0, max(50e3, 0.45 * self.internal_rate), 600)
        with np.errstate(divide="ignore"):
            ax.semilogx(f, 20 * np.log10(np.abs(self.stage.block.frequency_response(f))), "k", lw=2,
                        label="analog stage")
            for label, report in self.daq_reports.items():
                ax.semilogx(report.freqs, 20 * np.log10(np.abs(report.discrete)), lw=1, label=label)
        nyquist = self.fs_daq / 2
        ax.axvline(nyquist, color="tab:red", ls="--", lw=1, label=f"DAQ Nyquist {nyquist:g} Hz")
        ax.set_ylim(-80, 50)
        ax.set_xlabel("frequency (Hz)")
        ax.set_ylabel("magnitude (dB)")
        ax.set_title(f"slip stage vs its equivalents at fs = {self.fs_daq:g} Hz")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
        return ax

    def plot_example(self, axes: Any = None) -> Any:
        """One trial: input, rectifier input and envelopes, decisions; returns the axes."""
        import matplotlib.pyplot as plt

        ex = self.example
        if not ex:
            raise SpecificationError("no example trial was kept")
        if axes is None:
            _, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
        axes[0].plot(ex["time_internal"], ex["input"], lw=0.4)
        axes[0].set_ylabel("sensor (V)")
        axes[0].set_title(f"example trial: set {ex['trial_set']}, {ex['condition']}, seed {ex['seed']}")
        axes[1].plot(ex["time_internal"], ex["rectifier_input"], lw=0.3, alpha=0.6, label="rectifier input")
        axes[1].plot(ex["time_daq"], ex["envelope_analog"], lw=1.2, label="diode envelope (sampled)")
        axes[1].axhline(self.thresholds["analog"], color="tab:red", ls="--", lw=0.8, label="analog threshold")
        axes[1].set_ylabel("V")
        axes[1].legend(fontsize=7, loc="upper right")
        for k, (label, decision) in enumerate(ex["decisions"].items()):
            axes[2].step(ex["time_daq"], np.asarray(decision, float) * 0.8 + k, where="post", lw=1)
            axes[2].text(ex["time_daq"][0], k + 0.2, label, fontsize=7)
        axes[2].set_yticks([])
        axes[2].set_xlabel("time (s)")
        for ax in axes:
            ax.axvspan(ex["slip_start"], ex["slip_end"], color="tab:red", alpha=0.1)
        return axes

    # -- text
    def summary_markdown(self) -> str:
        """The whole summary as markdown (rule, table, thesis figures, explanations)."""
        parts = [f"# Slip detection: analog stage vs discrete equivalents vs digital pipeline ({self.protocol.upper()})",
                 "",
                 f"{self.n_trials} scoring trials per set, seed {self.seed}, DAQ rate {self.fs_daq:g} Hz, "
                 f"internal (analog) rate {self.internal_rate:g} Hz; run time {self.elapsed_s:.1f} s.",
                 "", "## Detectors", ""]
        for d in self.detectors:
            source = self.threshold_sources.get(d.label, "")
            parts.append(f"- `{d.label}` ({d.family}): {d.description}; threshold "
                         f"{'from the calibration rule' if d.calibrated else 'of the preset'} = "
                         f"{self.thresholds[d.label]:.4g}"
                         + (f" (calibration maximum: {source})" if d.calibrated and source else ""))
        parts += ["", "## Threshold rule", "",
                  f"threshold = {self.margin:g} x the largest 40 ms window mean of the envelope (combined "
                  "across channels like the decision) over the time outside "
                  f"[slip start, slip end + {self.post_slip_exclusion:g} s) of separate calibration trials "
                  "(independent seeds, not scored). Fixed a priori, not tuned to any result.",
                  "", "## Results (ours)", "", self.table_markdown(), "",
                  "## Thesis figures (published, for reference)", "", self.thesis_markdown(), "",
                  "## Discretization error reports", "", self.error_report_markdown(), "",
                  "## Notes", ""]
        parts += [f"- {note}" for note in self.notes]
        parts += ["", "## What the analog chain sees", ""]
        if self.seen:
            keys = list(self.seen[0])
            parts.append("| " + " | ".join(keys) + " |")
            parts.append("|" + "---|" * len(keys))
            for row in self.seen:
                parts.append("| " + " | ".join(_md_value(row[k]) for k in keys) + " |")
        return "\n".join(parts) + "\n"

    def write(self, folder: str | Path, *, inputs: Sequence[str | Path] = ()) -> list[Path]:
        """Write CSV, PNG and ``summary.md`` into ``folder`` (created if needed; atomic writes)."""
        import matplotlib

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        from circuitlab.io.files import atomic_write_bytes, atomic_write_text

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        written = [
            self.to_csv(folder / "summary.csv"),
            self.outcomes_to_csv(folder / "trials.csv"),
            self.error_reports_to_csv(folder / "error_reports.csv"),
        ]
        for name, draw, size in (("delays.png", self.plot_delays, (10, 4.5)),
                                 ("false_positives.png", self.plot_false_positives, (10, 4.5)),
                                 ("responses.png", self.plot_responses, (8, 4.5))):
            fig, ax = plt.subplots(figsize=size)
            draw(ax)
            fig.tight_layout()
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=110)
            plt.close(fig)
            written.append(atomic_write_bytes(folder / name, buffer.getvalue(), inputs=inputs))
        if self.example:
            fig, axes = plt.subplots(3, 1, figsize=(10, 7), sharex=True)
            self.plot_example(axes)
            fig.tight_layout()
            buffer = io.BytesIO()
            fig.savefig(buffer, format="png", dpi=110)
            plt.close(fig)
            written.append(atomic_write_bytes(folder / "example_trial.png", buffer.getvalue(), inputs=inputs))
        if self.daq_warnings:
            written.append(atomic_write_text(folder / "warnings.txt", "\n".join(self.daq_warnings) + "\n",
                                             inputs=inputs))
        text = self.summary_markdown() + "\n## Files\n\n" + "\n".join(
            f"- `{p.name}`" for p in written) + "\n"
        written.append(atomic_write_text(folder / "summary.md", text, inputs=inputs))
        return written


def _csv_value(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return "" if not math.isfinite(float(value)) else repr(float(value))
    return str(value)


def _md_value(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return _fmt(float(value), 3)
    return str(value)


# ---------------------------------------------------------------------------
# the run
# ---------------------------------------------------------------------------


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
    keep_example: bool, analog_engine: str = "discrete",
) -> _Rendered:
    from circuitlab.dsp.trials import generate_trial

    condition, condition_kwargs = _trial_condition(protocol, index)
    trial = generate_trial(protocol, seed=int(seed), fs=internal_rate, **set_kwargs, **condition_kwargs)
    daq = trial.subsample(factor)
    gt = trial.ground_truth
    envelopes: dict[str, NDArray[np.float64]] = {}

    # (a) digital pipeline on the DAQ-rate signals
    digital = digital_pipeline.run_batch(daq.signals, keep=("envelope",))
    envelopes["digital"] = np.asarray(digital.envelope)
    envelopes["digital-cal"] = envelopes["digital"]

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


def compare_slip_detection(
    *,
    protocol: str = "fsr",
    n_trials: int = 6,
    seed: int = 0,
    calibration_trials: int | None = None,
    internal_rate: float | None = None,
    stage: SlipStage | None = None,
    margin: float = DEFAULT_MARGIN,
    post_slip_exclusion: float = DEFAULT_POST_SLIP_EXCLUSION,
    detectors: Sequence[DetectorSpec] | None = None,
    analog_engine: str = "discrete",
    progress: Callable[[int, int, str], None] | None = None,
) -> SlipComparison:
    """Run the comparison (see the module documentation).

    Parameters
    ----------
    protocol
        ``"fsr"`` (default) or ``"mems"``.
    n_trials
        Scoring trials per set (FSR: speeds 2, 4, 8 cm/s in turn).
    seed
        Master seed; scoring and calibration trials come from independent
        child streams of ``numpy.random.SeedSequence(seed)``.
    calibration_trials
        Calibration trials per set (default 3 for FSR -- one per speed -- and 1 for MEMS).
    internal_rate
        Rate of the analog simulation, an integer multiple of the DAQ rate
        (default: the multiple closest to 100 kHz for FSR, 38 kHz for MEMS).
    stage
        The analog slip stage (default :func:`circuitlab.dsp.blocks.slip_stage`,
        brief §3 values).
    margin, post_slip_exclusion
        The threshold rule.
    detectors
        Default :func:`default_detectors`.
    analog_engine
        ``"discrete"`` (default: the stage's Tustin equivalent at the internal
        rate + the diode/RC model) or ``"tran"`` (the whole netlist in the
        transient engine, with op-amp slew/swing and diode capacitance; about
        10 s per FSR trial).
    progress
        Called as ``progress(done, total, what)`` after each trial.

    Returns
    -------
    SlipComparison
    """
    from circuitlab.dsp.pipeline import SlipPipeline
    from circuitlab.dsp.presets import preset, window_samples
    from circuitlab.dsp.metrics import evaluate_detection

    started = _time.perf_counter()
    sets = trial_sets(protocol)
    if isinstance(n_trials, bool) or int(n_trials) < 1:
        raise SpecificationError(f"n_trials must be a positive integer, got {n_trials!r}")
    n_trials = int(n_trials)
    if calibration_trials is None:
        calibration_trials = 3 if protocol == "fsr" else 1
    if int(calibration_trials) < 1:
        raise SpecificationError("calibration_trials must be at least 1")
    if not (margin > 0 and math.isfinite(margin)):
        raise SpecificationError(f"margin must be a positive number, got {margin!r}")
    config = preset(protocol)
    fs_daq = config.fs
    if internal_rate is None:
        target = DEFAULT_INTERNAL_RATE[protocol]
        internal_rate = fs_daq * max(1, round(target / fs_daq))
    factor = int(round(internal_rate / fs_daq))
    if factor < 1 or abs(factor * fs_daq - internal_rate) > 1e-6 * internal_rate:
        raise SpecificationError(
            f"internal_rate {internal_rate:g} Hz must be an integer multiple of the DAQ rate {fs_daq:g} Hz")
    internal_rate = float(factor * fs_daq)
    stage = slip_stage() if stage is None else stage
    precision = stage.with_rectifier("precision")
    detectors = tuple(default_detectors(stage, fs_daq) if detectors is None else detectors)
    labels = [d.label for d in detectors]
    if len(set(labels)) != len(labels):
        raise SpecificationError("detector labels must be unique")
    window = window_samples(fs_daq)
    groups = config.groups
    pipeline = SlipPipeline(config)

    # discrete equivalents at the DAQ rate and their error reports
    notes: list[str] = []
    c2d_filters: dict[str, Any] = {}
    daq_reports: dict[str, DiscretizationErrorReport] = {}
    daq_warnings: list[str] = []
    daq_band = (1.0, 0.45 * fs_daq)
    for spec in detectors:
        if spec.family != "c":
            continue
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            filt = stage.filter_for(fs_daq, method=spec.method or "tustin", prewarp=spec.prewarp, check=True)
        for w in caught:
            text = f"{spec.label}: {' '.join(str(w.message).split())}"
            if text not in daq_warnings:
                daq_warnings.append(text)
        c2d_filters[spec.label] = filt
        daq_reports[spec.label] = filt.error_report(band=daq_band)
    internal_filter = stage.filter_for(internal_rate, method="tustin")
    signal_band = (1.0, min(10e3, 0.2 * internal_rate))
    internal_reports = {
        "signal band": internal_filter.error_report(band=signal_band),
        "full band": internal_filter.error_report(band=(1.0, 0.45 * internal_rate)),
    }

    # seeds: scoring and calibration streams, one child per set
    scoring_stream, calibration_stream = np.random.SeedSequence(int(seed)).spawn(2)
    scoring_seeds = [s.generate_state(n_trials) for s in scoring_stream.spawn(len(sets))]
    calibration_seeds = [s.generate_state(int(calibration_trials)) for s in calibration_stream.spawn(len(sets))]
    total = len(sets) * (n_trials + int(calibration_trials))
    done = 0
    if analog_engine not in ("discrete", "tran"):
        raise SpecificationError(f"unknown analog_engine {analog_engine!r}: use 'discrete' or 'tran'")
    common = dict(stage=stage, precision=precision, detectors=detectors, internal_rate=internal_rate,
                  factor=factor, fs_daq=fs_daq, digital_pipeline=pipeline, c2d_filters=c2d_filters,
                  analog_engine=analog_engine)

    # calibration
    calibration_max = {d.label: 0.0 for d in detectors}
    calibration_source = {d.label: "" for d in detectors}
    for k, (set_label, kwargs) in enumerate(sets):
        for i, s in enumerate(calibration_seeds[k]):
            r = _render_trial(protocol, set_label, kwargs, i, int(s), keep_example=False, **common)
            outside = (r.time < r.slip[0]) | (r.time >= r.slip[1] + post_slip_exclusion)
            for d in detectors:
                statistic = _combined_statistic(_window_mean(r.envelopes[d.label], window), groups)
                statistic = np.where(outside, statistic, -np.inf)
                j = int(np.argmax(statistic))
                if statistic[j] > calibration_max[d.label] or not calibration_source[d.label]:
                    calibration_max[d.label] = max(float(statistic[j]), 0.0)
                    calibration_source[d.label] = _attribute(float(r.time[j]), r, window / fs_daq)
            done += 1
            if progress is not None:
                progress(done, total, f"calibration {set_label} #{i + 1}")
    thresholds = {}
    for d in detectors:
        thresholds[d.label] = (max(margin * calibration_max[d.label], 1e-9) if d.calibrated
                               else float(config.threshold))

    # scoring
    outcomes: list[TrialOutcome] = []
    seen_rows: list[dict[str, Any]] = []
    example: dict[str, Any] = {}
    for k, (set_label, kwargs) in enumerate(sets):
        seen_acc: list[dict[str, float]] = []
        for i, s in enumerate(scoring_seeds[k]):
            keep = k == len(sets) - 1 and i == 0
            r = _render_trial(protocol, set_label, kwargs, i, int(s), keep_example=keep, **common)
            seen_acc.append(r.seen)
            decisions: dict[str, NDArray[np.bool_]] = {}
            for d in detectors:
                if d.label == "digital":
                    decision = r.decisions_preset
                else:
                    decision = _decide(r.envelopes[d.label], window, thresholds[d.label], groups)
                decisions[d.label] = decision
                metrics = evaluate_detection(r.time, decision, [r.slip])
                tail = evaluate_detection(r.time, decision, [r.slip], post_slip_grace=post_slip_exclusion)
                outcomes.append(TrialOutcome(
                    detector=d.label, trial_set=set_label, index=i, seed=r.seed, condition=r.condition,
                    delay_s=float(metrics.delays_s[0]), detected=bool(metrics.detected[0]),
                    on_at_slip_start=bool(metrics.on_at_slip_start[0]),
                    false_positive_percent=float(metrics.false_positive_percent),
                    false_positive_excluding_tail_percent=float(tail.false_positive_percent)))
            if keep and r.example is not None:
                example = dict(r.example)
                example["decisions"] = {label: decisions[label] for label in
                                        ("digital", "digital-cal", "analog", "analog-precision", "c2d-tustin")
                                        if label in decisions}
            done += 1
            if progress is not None:
                progress(done, total, f"{set_label} #{i + 1}")
        row: dict[str, Any] = {"set": set_label}
        for key in seen_acc[0]:
            row[key] = float(np.mean([a[key] for a in seen_acc]))
        gain = _vibration_share(stage, protocol, kwargs)
        row["stage_gain_on_vibration_dB"] = 20 * math.log10(max(gain, 1e-300))
        row["vibration_at_rectifier_rms_mV"] = row["vibration_input_rms_mV"] * gain
        seen_rows.append(row)

    summaries = []
    for d in detectors:
        for set_label, _ in sets:
            mine = [o for o in outcomes if o.detector == d.label and o.trial_set == set_label]
            delays = np.array([o.delay_s for o in mine if o.detected]) * 1e3
            summaries.append(SetSummary(
                detector=d.label, trial_set=set_label, n_trials=len(mine), n_detected=int(delays.size),
                n_within_70ms=int(np.sum(delays <= MAX_DELAY_S * 1e3 + 1e-9)),
                mean_delay_ms=float(delays.mean()) if delays.size else math.nan,
                std_delay_ms=float(delays.std(ddof=1)) if delays.size > 1 else math.nan,
                true_positive_rate=delays.size / len(mine),
                false_positive_percent=float(np.mean([o.false_positive_percent for o in mine])),
                false_positive_excluding_tail_percent=float(
                    np.mean([o.false_positive_excluding_tail_percent for o in mine])),
                threshold=thresholds[d.label]))

    notes.extend(_explanations(stage, fs_daq, internal_rate, daq_reports, internal_reports, protocol,
                               analog_engine))
    notes.extend(_faithfulness_notes(stage, fs_daq, c2d_filters))
    return SlipComparison(
        protocol=protocol, n_trials=n_trials, seed=int(seed), fs_daq=float(fs_daq),
        internal_rate=float(internal_rate), margin=float(margin),
        post_slip_exclusion=float(post_slip_exclusion), detectors=detectors, thresholds=thresholds,
        threshold_sources=calibration_source, daq_warnings=tuple(daq_warnings),
        outcomes=tuple(outcomes), summaries=tuple(summaries), daq_reports=daq_reports,
        internal_reports=internal_reports, stage=stage, seen=tuple(seen_rows), example=example,
        notes=tuple(notes), elapsed_s=_time.perf_counter() - started)


def _faithfulness_notes(stage: SlipStage, fs_daq: float, filters: Mapping[str, Any]) -> list[str]:
    """One line per DAQ-rate equivalent: corners at/above Nyquist and above fs/4, error there."""
    nyquist = fs_daq / 2
    corners = stage.block.corners_hz()
    above = [f for f in corners if f >= nyquist]
    near = [f for f in corners if fs_daq / 4 < f < nyquist]
    lines = []
    if above:
        lines.append(f"At fs = {fs_daq:g} Hz the corners {', '.join(_format_hz(f) for f in above)} are at or "
                     f"above the {nyquist:g} Hz Nyquist frequency (no faithful equivalent), and "
                     + (", ".join(_format_hz(f) for f in near) or "none") + f" above fs/4 = {fs_daq / 4:g} Hz "
                     "(every method warns; full text in warnings.txt).")
    for label, filt in filters.items():
        parts = []
        for f in near + [f for f in above if f < 0.45 * fs_daq]:
            ratio = filt.frequency_response(np.array([f]))[0] / filt.analog_response(np.array([f]))[0]
            parts.append(f"{20 * np.log10(abs(ratio)):+.2f} dB / {np.degrees(np.angle(ratio)):+.1f} deg "
                         f"at {f:.4g} Hz")
        if parts:
            lines.append(f"{label}: discrete vs analog " + ", ".join(parts) + ".")
    return lines


def _explanations(stage: SlipStage, fs_daq: float, internal_rate: float,
                  daq_reports: Mapping[str, DiscretizationErrorReport],
                  internal_reports: Mapping[str, DiscretizationErrorReport], protocol: str,
                  analog_engine: str = "discrete") -> list[str]:
    block = stage.block
    nyquist = fs_daq / 2
    edges = block.minus_3db_frequencies()
    low = edges[0] if edges else math.nan
    high = edges[1] if len(edges) > 1 else math.inf
    sections = block.pole_sections()
    corner_text = ", ".join(_format_hz(s["f_hz"]) for s in sections)
    worst = {label: r.max_magnitude_error_db for label, r in daq_reports.items()}
    best_label = min(worst, key=worst.get) if worst else None
    at_edge = []
    for label, r in daq_reports.items():
        with np.errstate(divide="ignore"):
            at_edge.append(f"{label} {20 * np.log10(abs(r.discrete[-1])):.1f} dB")
    with np.errstate(divide="ignore"):
        analog_edge = 20 * np.log10(abs(block.frequency_response(np.array([0.45 * fs_daq]))[0]))
    if analog_engine == "tran":
        first = (f"Analog simulation (b): the whole netlist in the transient engine "
                 f"(circuitlab.analysis.tran, TL074 slew rate and swing, 1N4148 with its capacitances), the "
                 f"trial as a PWL source sampled at {internal_rate:g} Hz, read back at that rate.")
    else:
        first = (f"Analog simulation (b): the linear block runs as its Tustin equivalent at {internal_rate:g} Hz "
                 f"(max error {internal_reports['signal band'].max_magnitude_error_db:.3g} dB over "
                 f"{internal_reports['signal band'].band[0]:g}-{internal_reports['signal band'].band[1]:g} Hz, "
                 f"{internal_reports['full band'].max_magnitude_error_db:.3g} dB up to 0.45 fs where the op-amp's "
                 "closed-loop pole sits), clipped to the op-amp swing, followed by the sample-by-sample diode + RC "
                 "envelope model (circuitlab.dsp.envelope); the transient engine (circuitlab.analysis.tran) was "
                 "not used: the chain is exactly linear up to the diode, which an op-amp output drives, and the "
                 "transient takes about 10 s per FSR trial against 0.1 s (analog_engine='tran' runs it).")
    lines = [
        first,
        f"Why (c) cannot be faithful at {fs_daq:g} Hz: the stage's pole corners are {corner_text}; "
        f"its pass band (-3 dB from {_format_hz(low)} to {_format_hz(high)}) lies almost entirely above the "
        f"{nyquist:g} Hz Nyquist frequency, so a discrete filter at {fs_daq:g} Hz can at best reproduce the "
        "stop band and the first part of the transition band; the DAQ-rate input holds the vibration "
        "the analog stage passes only as aliases (the samples are taken without an anti-alias filter). "
        f"Over 1 Hz-{0.45 * fs_daq:g} Hz the equivalents deviate from the analog response by up to "
        + ", ".join(f"{label} {value:.3g} dB" for label, value in worst.items())
        + (f" (best: {best_label})" if best_label else "")
        + f"; at {0.45 * fs_daq:g} Hz the analog stage is at {analog_edge:.1f} dB, the equivalents at "
        + ", ".join(at_edge) + ".",
        "The 1N4148 model conducts appreciably only above a few hundred mV: with the stage's gain of "
        f"{block.passband_gain():.3g} V/V "
        "the input vibration must exceed a few mV in the stage's band to move the envelope at all "
        "(brief §3); compare the 'analog' and 'analog-precision' rows and the table below.",
    ]
    if protocol == "mems":
        lines.append("MEMS protocol: the grating vibration (14-25 Hz and harmonics) lies two decades below the "
                     "slip stage's high-pass corners, so the analog stage (designed for the FSR/kHz band) "
                     "sees essentially sensor noise; its rows show that, not a tuning problem.")
    return lines
