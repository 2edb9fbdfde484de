"""Slip-detection metrics as the thesis defines them (thesis §4.2, §4.4.1).

OFF->ON transitions, the delay ``D`` from slip start, true positives within an acceptance window,
false positives as a percentage of the time outside slip, and the mean channel delay (eq. 4.12).
Each definition, with its edge cases: docs/dsp_design.md, "circuitlab.dsp.metrics".

Examples
--------
>>> import numpy as np
>>> t = np.arange(100) / 100.0
>>> d = (t >= 0.53) & (t < 0.9)
>>> m = evaluate_detection(t, d, [(0.5, 0.8)])
>>> round(m.delays_s[0], 6), m.true_positive_rate, round(m.false_positive_percent, 3)
(0.03, 1.0, 14.286)
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError

__all__ = [
    "DetectionMetrics",
    "ChannelDelays",
    "onset_times",
    "detection_delay",
    "false_positive_percent",
    "evaluate_detection",
    "channel_delays",
]

Interval = tuple[float, float]


def _time_and_decision(time: Any, decision: Any) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time, dtype=float)
    d = np.asarray(decision)
    if t.ndim != 1 or t.size < 2:
        raise CircuitlabError(f"time must be a 1-D array of at least 2 samples, got shape {t.shape}")
    if d.shape != t.shape:
        raise CircuitlabError(f"decision has shape {d.shape} but time has shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise CircuitlabError("time must be finite and strictly increasing")
    return t, d.astype(bool)


def _intervals(intervals: Iterable[Sequence[float]]) -> tuple[Interval, ...]:
    result = []
    for item in intervals:
        try:
            start, end = (float(v) for v in item)
        except (TypeError, ValueError):
            raise CircuitlabError(
                f"slip intervals must be (start_s, end_s) pairs, got {item!r}"
            ) from None
        if not (math.isfinite(start) and math.isfinite(end) and start < end):
            raise CircuitlabError(f"slip interval ({start:g}, {end:g}) must have start < end")
        result.append((start, end))
    result.sort()
    for (s0, e0), (s1, _) in zip(result, result[1:]):
        if s1 < e0:
            raise CircuitlabError(f"slip intervals overlap: ({s0:g}, {e0:g}) and one starting at {s1:g}")
    return tuple(result)


def _sample_period(t: np.ndarray) -> float:
    return float(np.median(np.diff(t)))


def onset_times(time: Any, decision: Any) -> np.ndarray:
    """Times (s) of the OFF->ON transitions of a decision (OFF before sample 0).

    Parameters
    ----------
    time
        Sample times in s, strictly increasing, shape ``(n,)``.
    decision
        ON/OFF values, shape ``(n,)``.

    Examples
    --------
    >>> t = np.arange(10) * 0.01
    >>> onset_times(t, [0, 0, 1, 1, 0, 0, 0, 1, 1, 1])
    array([0.02, 0.07])
    """
    t, d = _time_and_decision(time, decision)
    previous = np.concatenate([[False], d[:-1]])
    return t[d & ~previous]


def detection_delay(
    time: Any,
    decision: Any,
    slip_start: float,
    *,
    slip_end: float | None = None,
    max_delay: float | None = None,
) -> float:
    """Delay from ``slip_start`` to the first OFF->ON transition in the acceptance window, else NaN.

    Parameters
    ----------
    time, decision
        See :func:`onset_times`.
    slip_start
        Ground-truth slip start in s.
    slip_end
        Slip end in s (the window's end when ``max_delay`` is None; default: end of the record).
    max_delay
        Acceptance window length in s (e.g. 0.070).

    Examples
    --------
    >>> t = np.arange(10) * 0.01
    >>> round(detection_delay(t, [0, 0, 1, 1, 0, 0, 0, 1, 1, 1], 0.05), 6)
    0.02
    """
    onsets = onset_times(time, decision)
    t = np.asarray(time, dtype=float)
    if max_delay is not None:
        if not max_delay > 0:
            raise CircuitlabError(f"max_delay = {max_delay!r} s must be positive")
        limit = slip_start + float(max_delay)
        inside = onsets[(onsets >= slip_start) & (onsets <= limit)]
    else:
        limit = float(t[-1]) if slip_end is None else float(slip_end)
        inside = onsets[(onsets >= slip_start) & (onsets < limit)]
    if inside.size == 0:
        return math.nan
    return float(inside[0] - slip_start)


def _outside_mask(t: np.ndarray, intervals: Sequence[Interval], grace: float) -> tuple[np.ndarray, np.ndarray]:
    inside = np.zeros(t.shape, dtype=bool)
    excluded = np.zeros(t.shape, dtype=bool)
    for start, end in intervals:
        inside |= (t >= start) & (t < end)
        if grace > 0:
            excluded |= (t >= end) & (t < end + grace)
    outside = ~inside & ~excluded
    return outside, inside


def false_positive_percent(
    time: Any,
    decision: Any,
    intervals: Iterable[Sequence[float]],
    *,
    post_slip_grace: float = 0.0,
) -> tuple[float, float, float]:
    """False positives as a percentage of the time outside slip (thesis §4.4.1).

    Parameters
    ----------
    time, decision
        See :func:`onset_times`.
    intervals
        Ground-truth slip intervals ``(start_s, end_s)``.
    post_slip_grace
        Seconds after each slip end excluded from the count (default 0, as in the thesis).

    Returns
    -------
    percent : float
        ``100 * on_time / t_fp`` (NaN if ``t_fp`` is 0).
    on_time_s, t_fp_s : float
        ON time outside slip, and the time outside slip, in s.

    Examples
    --------
    >>> t = np.arange(10) * 0.01
    >>> percent, on, t_fp = false_positive_percent(t, [0, 0, 1, 1, 0, 0, 0, 1, 1, 1], [(0.06, 0.1)])
    >>> round(percent, 3), round(on, 6), round(t_fp, 6)
    (33.333, 0.02, 0.06)
    """
    t, d = _time_and_decision(time, decision)
    spans = _intervals(intervals)
    if post_slip_grace < 0:
        raise CircuitlabError(f"post_slip_grace = {post_slip_grace!r} s must be >= 0")
    dt = _sample_period(t)
    outside, _ = _outside_mask(t, spans, float(post_slip_grace))
    t_fp = float(outside.sum()) * dt
    on_time = float((d & outside).sum()) * dt
    percent = 100.0 * on_time / t_fp if t_fp > 0 else math.nan
    return percent, on_time, t_fp


@dataclass(frozen=True)
class DetectionMetrics:
    """Metrics of one decision signal against ground-truth slip intervals.

    Attributes
    ----------
    intervals
        Slip intervals ``(start_s, end_s)``, sorted.
    delays_s
        Per interval, delay to the first OFF->ON transition in the acceptance
        window (NaN when missed).
    detected
        Per interval, whether it was detected (true positive).
    on_at_slip_start
        Per interval, whether the decision was already ON at the slip start.
    true_positive_rate
        Detected intervals / intervals (NaN without intervals).
    false_positive_percent
        ON time outside slip as % of ``t_fp_s``.
    false_positive_time_s
        ON time outside slip.
    t_fp_s
        Time outside slip (trial time minus slip durations, minus grace).
    trial_time_s
        ``n_samples * dt``.
    max_delay_s
        Acceptance window used (None: the slip interval).
    post_slip_grace_s
        Excluded time after each slip end.
    """

    intervals: tuple[Interval, ...]
    delays_s: tuple[float, ...]
    detected: tuple[bool, ...]
    on_at_slip_start: tuple[bool, ...]
    true_positive_rate: float
    false_positive_percent: float
    false_positive_time_s: float
    t_fp_s: float
    trial_time_s: float
    max_delay_s: float | None
    post_slip_grace_s: float

    @property
    def mean_delay_s(self) -> float:
        """Mean delay over the detected intervals (NaN if none)."""
        values = [d for d in self.delays_s if not math.isnan(d)]
        return float(np.mean(values)) if values else math.nan

    def _columns(self) -> dict[str, Any]:
        return {"start_s": [start for start, _ in self.intervals], "end_s": [end for _, end in self.intervals],
                "delay_s": list(self.delays_s), "detected": list(self.detected),
                "on_at_slip_start": list(self.on_at_slip_start)}

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary: the rates and times, and one entry per slip interval (:meth:`to_csv` columns)."""
        return json_safe({"true_positive_rate": self.true_positive_rate,
                          "false_positive_percent": self.false_positive_percent,
                          "false_positive_time_s": self.false_positive_time_s, "t_fp_s": self.t_fp_s,
                          "trial_time_s": self.trial_time_s, "max_delay_s": self.max_delay_s,
                          "post_slip_grace_s": self.post_slip_grace_s, "mean_delay_s": self.mean_delay_s,
                          **self._columns()})

    def to_csv_text(self) -> str:
        """:meth:`to_csv` without a path (kept for older callers)."""
        return self.to_csv()

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """CSV ``start_s,end_s,delay_s,detected,on_at_slip_start`` per slip; atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, ax: Any = None) -> Any:
        """Per-interval delays (ms) as bars (:func:`~circuitlab.figures.range_bars_figure`); none for a miss."""
        from circuitlab.figures import range_bars_figure

        delays_ms = [1e3 * d for d in self.delays_s]
        return range_bars_figure([f"slip {k + 1}" for k in range(len(delays_ms))], [0.0] * len(delays_ms), delays_ms,
                                 xlabel="delay (ms)", reference=0.0, ax=ax,
                                 title=f"TPR {self.true_positive_rate:.2f}, "
                                       f"false positives {self.false_positive_percent:.2f} %")


def evaluate_detection(
    time: Any,
    decision: Any,
    intervals: Iterable[Sequence[float]],
    *,
    max_delay: float | None = None,
    post_slip_grace: float = 0.0,
) -> DetectionMetrics:
    """Delay, true positives and false positives of a decision signal.

    Parameters
    ----------
    time
        Sample times in s, shape ``(n,)``.
    decision
        Final ON/OFF decision, shape ``(n,)``.
    intervals
        Ground-truth slip intervals ``(start_s, end_s)``.
    max_delay
        Acceptance window for a true positive, in s (None: the slip interval).
    post_slip_grace
        Seconds after each slip end excluded from the false-positive count.
    """
    t, d = _time_and_decision(time, decision)
    spans = _intervals(intervals)
    delays, detected, on_start = [], [], []
    for start, end in spans:
        delay = detection_delay(t, d, start, slip_end=end, max_delay=max_delay)
        delays.append(delay)
        detected.append(not math.isnan(delay))
        index = int(np.searchsorted(t, start, side="left"))
        on_start.append(bool(index > 0 and index < t.size and d[index - 1] and d[index]))
    percent, on_time, t_fp = false_positive_percent(t, d, spans, post_slip_grace=post_slip_grace)
    rate = float(np.mean(detected)) if detected else math.nan
    return DetectionMetrics(
        intervals=spans,
        delays_s=tuple(delays),
        detected=tuple(detected),
        on_at_slip_start=tuple(on_start),
        true_positive_rate=rate,
        false_positive_percent=percent,
        false_positive_time_s=on_time,
        t_fp_s=t_fp,
        trial_time_s=t.size * _sample_period(t),
        max_delay_s=max_delay,
        post_slip_grace_s=float(post_slip_grace),
    )


@dataclass(frozen=True)
class ChannelDelays:
    """Per-channel delays for one slip and their mean (thesis eq. 4.12).

    Attributes
    ----------
    delays_s
        Delay of each channel (NaN when the channel missed the slip).
    mean_delay_s
        Mean over the channels that detected it (NaN if none).
    n_detected
        Number of channels that detected it.
    """

    delays_s: np.ndarray
    mean_delay_s: float
    n_detected: int


def channel_delays(
    time: Any,
    channel_decisions: Any,
    slip_start: float,
    *,
    slip_end: float | None = None,
    max_delay: float | None = None,
) -> ChannelDelays:
    """Per-channel delays and their mean (thesis §4.4.1, eq. 4.12: ``mD = sum_k ch_k / 16``).

    A channel that never switches ON has no delay: it is left out of the mean and counted in
    ``n_detected``.

    Parameters
    ----------
    time
        Sample times, shape ``(n,)``.
    channel_decisions
        Per-channel decisions, shape ``(n_channels, n)``.
    slip_start, slip_end, max_delay
        See :func:`detection_delay`.
    """
    decisions = np.asarray(channel_decisions)
    if decisions.ndim != 2:
        raise CircuitlabError(
            f"channel_decisions must have shape (n_channels, n_samples), got {decisions.shape}"
        )
    delays = np.array(
        [
            detection_delay(time, row, slip_start, slip_end=slip_end, max_delay=max_delay)
            for row in decisions
        ]
    )
    hit = ~np.isnan(delays)
    mean = float(delays[hit].mean()) if hit.any() else math.nan
    delays.setflags(write=False)
    return ChannelDelays(delays, mean, int(hit.sum()))
