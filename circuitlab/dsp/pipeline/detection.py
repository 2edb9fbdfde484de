"""The result of the slip pipeline: :class:`SlipDetection` (decisions, CSV export, plot)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.dsp.pipeline._common import _frozen
from circuitlab.dsp.pipeline.config import SlipConfig
from circuitlab.errors import CircuitlabError

__all__ = [
    "SlipDetection",
]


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

    def _columns(self, time: np.ndarray | None, per_channel: bool,
                 channel_names: Sequence[str] | None) -> dict[str, np.ndarray]:
        times = self.time() if time is None else np.asarray(time, dtype=float)
        if times.shape != (self.n_samples,):
            raise CircuitlabError(
                f"time has {times.shape} values for {self.n_samples} decision samples"
            )
        columns = {"time_s": times, "slip": self.decision.astype(np.int8)}
        if per_channel:
            n_channels = self.channel_decisions.shape[0]
            names = list(channel_names) if channel_names is not None else [
                f"ch{i + 1}" for i in range(n_channels)
            ]
            if len(names) != n_channels:
                raise CircuitlabError(f"{len(names)} channel names for {n_channels} channels")
            columns.update({f"slip_{name}": row.astype(np.int8) for name, row in zip(names, self.channel_decisions)})
        return columns

    def to_csv_text(
        self,
        *,
        time: np.ndarray | None = None,
        per_channel: bool = False,
        channel_names: Sequence[str] | None = None,
    ) -> str:
        """CSV ``time_s,slip[,slip_<channel>...]``: ``time`` (default :meth:`time`) in full precision (``repr``),
        0/1 decisions; ``per_channel`` adds a column per channel named by ``channel_names`` (``ch1, ...``)."""
        columns = self._columns(time, per_channel, channel_names)
        times = columns.pop("time_s")
        digits = np.stack(list(columns.values()), axis=1).astype("U1")
        rows = [",".join(["time_s", *columns])]
        rows += [f"{float(t)!r},{','.join(flags)}" for t, flags in zip(times.tolist(), digits)]
        return "\n".join(rows) + "\n"

    def to_csv(
        self,
        path: str | os.PathLike[str] | None = None,
        *,
        time: np.ndarray | None = None,
        per_channel: bool = False,
        channel_names: Sequence[str] | None = None,
        inputs: Iterable[str | os.PathLike[str]] = (),
    ) -> str:
        """:meth:`to_csv_text`, written atomically to ``path`` when given (never onto ``inputs``)."""
        from circuitlab.analysis.results_export import write_csv

        text = self.to_csv_text(time=time, per_channel=per_channel, channel_names=channel_names)
        return write_csv(text, path, inputs)

    def to_dataframe(self, *, time: np.ndarray | None = None, per_channel: bool = False,
                     channel_names: Sequence[str] | None = None) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        from circuitlab.analysis.results_export import dataframe

        return dataframe(self._columns(time, per_channel, channel_names))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe: configuration name, ``fs_hz``, ``start_index``, group names and the 0/1 decisions."""
        from circuitlab.analysis.results_export import json_safe

        return json_safe({"config": self.config.name, "fs_hz": self.fs, "start_index": self.start_index,
                          "n_samples": self.n_samples, "group_names": list(self.group_names),
                          "decision": self.decision.astype(int), "group_decisions": self.group_decisions.astype(int),
                          "channel_decisions": self.channel_decisions.astype(int)})

    def plot(self, ax: Any = None, *, t0: float = 0.0) -> Any:
        """Group decisions and the final one against time (``t0``: time of sample 0, s); a Figure.

        :func:`circuitlab.figures.decisions_figure` into ``ax`` (default a new figure).
        """
        from circuitlab.figures import decisions_figure

        return decisions_figure(self.time(t0), self.group_decisions, self.group_names, final=self.decision,
                                title=f"slip decisions ({self.config.name})", ax=ax)
