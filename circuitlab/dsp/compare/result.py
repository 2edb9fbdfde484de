"""Results of the slip comparison: per-trial scores, per-set summaries and their export.

:class:`TrialOutcome` (one detector on one trial), :class:`SetSummary` (one
detector over one trial set) and :class:`SlipComparison`, the result of
:func:`~circuitlab.dsp.compare.compare_slip_detection` with its markdown
tables, CSV files, plots and :meth:`SlipComparison.write`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.dsp.blocks import SlipStage
from circuitlab.dsp.compare.protocol import MAX_DELAY_S, THESIS_FIGURES, DetectorSpec
from circuitlab.dsp.discretize import DiscretizationErrorReport
from circuitlab.errors import SpecificationError

__all__ = [
    "TrialOutcome",
    "SetSummary",
    "SlipComparison",
]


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
    n_on_at_slip_start
        Trials whose decision was already ON when the slip started (a false
        positive still running; such a trial counts as missed unless the
        decision goes OFF and ON again inside the slip).
    tpr_ci_low, tpr_ci_high
        Wilson score 95 % interval of the true-positive rate.
    mean_delay_ci_low_ms, mean_delay_ci_high_ms
        Percentile-bootstrap 95 % interval of the mean delay (2000 resamples of the
        detected trials' delays, seeded from the run's seed; NaN with fewer than 2).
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
    n_on_at_slip_start: int = 0
    tpr_ci_low: float = math.nan
    tpr_ci_high: float = math.nan
    mean_delay_ci_low_ms: float = math.nan
    mean_delay_ci_high_ms: float = math.nan


#: Two-sided 95 % normal quantile.
_Z95 = 1.959963984540054
BOOTSTRAP_RESAMPLES = 2000


def wilson_interval(successes: int, n: int, z: float = _Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (default 95 %).

    >>> [round(v, 4) for v in wilson_interval(6, 6)]
    [0.6097, 1.0]
    """
    if n <= 0:
        return (math.nan, math.nan)
    p = successes / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


def bootstrap_mean_interval(values: Sequence[float], rng: np.random.Generator,
                            resamples: int = BOOTSTRAP_RESAMPLES, level: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap interval of the mean of ``values`` (NaN with fewer than 2 values)."""
    data = np.asarray(values, dtype=float)
    if data.size < 2:
        return (math.nan, math.nan)
    means = data[rng.integers(0, data.size, size=(int(resamples), data.size))].mean(axis=1)
    tail = 100 * (1 - level) / 2
    low, high = np.percentile(means, [tail, 100 - tail])
    return (float(low), float(high))


def _interval(low: float, high: float, digits: int = 1) -> str:
    if not (math.isfinite(low) and math.isfinite(high)):
        return ""
    return f" [{low:.{digits}f}, {high:.{digits}f}]"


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
                "n_on_at_slip_start": s.n_on_at_slip_start,
                "tpr_ci_low": s.tpr_ci_low, "tpr_ci_high": s.tpr_ci_high,
                "mean_delay_ci_low_ms": s.mean_delay_ci_low_ms, "mean_delay_ci_high_ms": s.mean_delay_ci_high_ms,
            })
        return rows

    def table_markdown(self) -> str:
        """Markdown table: per detector and set, mean delay with its 95 % bootstrap interval, std,
        TPR with its Wilson 95 % interval, trials ON at slip start, FP %."""
        lines = ["| detector | set | mean delay (ms) [95 % CI] | std (ms) | TPR [95 % CI] | within 70 ms | "
                 "ON at slip start | FP % | "
                 f"FP % excl. {self.post_slip_exclusion * 1e3:.0f} ms tail | threshold |",
                 "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for s in self.summaries:
            lines.append(
                f"| {s.detector} | {s.trial_set} | {_fmt(s.mean_delay_ms, 1)}"
                f"{_interval(s.mean_delay_ci_low_ms, s.mean_delay_ci_high_ms)} | {_fmt(s.std_delay_ms, 1)} | "
                f"{s.n_detected}/{s.n_trials}{_interval(s.tpr_ci_low, s.tpr_ci_high, 2)} | "
                f"{s.n_within_70ms}/{s.n_trials} | {s.n_on_at_slip_start}/{s.n_trials} | "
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

    def _columns(self) -> dict[str, list[Any]]:
        rows = self.table_rows()
        return {name: [row[name] for row in rows] for name in rows[0]} if rows else {}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: the run, thresholds, :meth:`table_rows`, error reports' maxima, notes."""
        reports = [(f"internal tustin ({k})", r) for k, r in self.internal_reports.items()]
        reports += list(self.daq_reports.items())
        return json_safe({
            "protocol": self.protocol, "n_trials": self.n_trials, "seed": self.seed, "fs_daq": self.fs_daq,
            "internal_rate": self.internal_rate, "margin": self.margin,
            "post_slip_exclusion": self.post_slip_exclusion, "detectors": [d.label for d in self.detectors],
            "thresholds": dict(self.thresholds), "threshold_sources": dict(self.threshold_sources),
            "summaries": self.table_rows(),
            "error_reports": [{"filter": label, "fs": r.fs, "band": list(r.band),
                               "max_magnitude_error_db": r.max_magnitude_error_db,
                               "max_phase_error_deg": r.max_phase_error_deg} for label, r in reports],
            "daq_warnings": list(self.daq_warnings), "notes": list(self.notes), "elapsed_s": self.elapsed_s,
        })

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV of the per-detector, per-set :meth:`table_rows`; atomic to ``path``, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, kind: str = "delays") -> Any:
        """One figure of the run on a :func:`~circuitlab.figures.new_figure` canvas; returns the Figure.

        Parameters
        ----------
        kind
            ``"delays"`` (:meth:`plot_delays`), ``"false_positives"``, ``"responses"`` or ``"example"``.
        """
        from circuitlab.figures import new_figure

        draw = {"delays": (self.plot_delays, (10, 4.5)), "false_positives": (self.plot_false_positives, (10, 4.5)),
                "responses": (self.plot_responses, (8, 4.5))}
        if kind == "example":
            figure, axes = new_figure(rows=3, sharex=True, size=(10, 7))
            self.plot_example(axes)
            return figure
        if kind not in draw:
            raise SpecificationError(f"unknown plot kind {kind!r}: use {', '.join(draw)} or example")
        function, size = draw[kind]
        figure, ax = new_figure(size=size)
        function(ax)
        return figure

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
        import matplotlib

        from circuitlab.figures import new_figure

        if ax is None:
            _, ax = new_figure(size=(10, 4.5))
        labels = [d.label for d in self.detectors]
        sets = self.set_labels
        width = 0.8 / max(len(sets), 1)
        colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
        from matplotlib.transforms import blended_transform_factory

        blend = blended_transform_factory(ax.transData, ax.transAxes)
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
                if math.isfinite(s.mean_delay_ci_low_ms):
                    ax.vlines(x + width / 4, s.mean_delay_ci_low_ms, s.mean_delay_ci_high_ms, color="k", lw=0.8,
                              zorder=4)
                # n/N above the axes, staggered by set so that neighbours do not overlap
                ax.annotate(f"{s.n_detected}/{s.n_trials}", (x, 1.0), xycoords=blend, xytext=(0, 2 + 7 * j),
                            textcoords="offset points", ha="center", va="bottom", fontsize=6,
                            color=colors[j % len(colors)])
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
        ax.set_title(f"{self.protocol.upper()} trials: detection delays (bar: mean, line: 95 % CI; "
                     "n/N detected above)", pad=8 + 7 * len(sets))
        ax.grid(True, axis="y", alpha=0.3)
        # outside the axes, so that it hides no data point
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        return ax

    def plot_false_positives(self, ax: Any = None) -> Any:
        """Mean false positives (% of time outside slip) by detector and set; returns the axes."""
        from circuitlab.figures import new_figure

        if ax is None:
            _, ax = new_figure(size=(10, 4.5))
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
        from circuitlab.figures import new_figure

        if ax is None:
            _, ax = new_figure(size=(8, 4.5))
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
        from circuitlab.figures import new_figure

        ex = self.example
        if not ex:
            raise SpecificationError("no example trial was kept")
        if axes is None:
            _, axes = new_figure(rows=3, sharex=True, size=(10, 7))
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
        from circuitlab.figures import figure_bytes
        from circuitlab.io.files import atomic_write_bytes, atomic_write_text

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.to_csv(folder / "summary.csv", inputs=inputs)
        written = [
            folder / "summary.csv",
            self.outcomes_to_csv(folder / "trials.csv"),
            self.error_reports_to_csv(folder / "error_reports.csv"),
        ]
        kinds = [("delays.png", "delays"), ("false_positives.png", "false_positives"),
                 ("responses.png", "responses")] + ([("example_trial.png", "example")] if self.example else [])
        for name, kind in kinds:
            png = figure_bytes(self.plot(kind), "png", dpi=110)
            written.append(atomic_write_bytes(folder / name, png, inputs=inputs))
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

