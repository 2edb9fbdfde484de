"""The yield of a board run channel by channel: :class:`BoardYield`.

It comes from :func:`circuitlab.tolerance.channels.board_yield` and exports like every result
(``to_dict`` JSON-safe, ``to_csv`` one row per channel, ``to_dataframe``, ``plot``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.tolerance.yield_ import wilson_interval

__all__ = ["BoardYield"]


@dataclass(frozen=True)
class BoardYield:
    """Per-channel and whole-board yield of a channel-by-channel Monte Carlo.

    Attributes
    ----------
    channels
        Channel instances (``X1`` ... ``X16``).
    results
        One :class:`~circuitlab.tolerance.montecarlo.MonteCarloResult` per channel, same ``n``.
    limits
        The ``(lower, upper)`` limits each channel was judged against.
    passing
        Boolean array ``(channel, sample)``: the sample meets the limits on that channel.
    """

    channels: tuple[str, ...]
    results: tuple[Any, ...]
    limits: tuple[tuple[float | None, float | None], ...]
    passing: np.ndarray

    @property
    def n(self) -> int:
        """Samples per channel (and boards)."""
        return int(self.passing.shape[1])

    @property
    def channel_yields(self) -> np.ndarray:
        """Fraction of samples passing, per channel."""
        return self.passing.mean(axis=1)

    @property
    def board_passing(self) -> np.ndarray:
        """Boolean per sample: every channel passes."""
        return np.all(self.passing, axis=0)

    @property
    def board_yield(self) -> float:
        """Fraction of boards whose every channel passes."""
        return float(self.board_passing.mean())

    def board_interval(self, confidence: float = 0.95) -> tuple[float, float]:
        """Wilson interval of :attr:`board_yield`."""
        return wilson_interval(int(self.board_passing.sum()), self.n, confidence)

    def table(self) -> str:
        """One line per channel (nominal, mean, std, yield), then the board's yield."""
        lines = [f"{'channel':<8} {'nominal':>12} {'mean':>12} {'std':>10} {'yield':>8}"]
        for name, result, fraction in zip(self.channels, self.results, self.channel_yields):
            lines.append(f"{name:<8} {float(result.nominal_value):>12.6g} {result.mean:>12.6g} "
                         f"{result.std:>10.4g} {100 * fraction:>7.1f}%")
        low, high = self.board_interval()
        passed = int(self.board_passing.sum())
        lines.append(f"board: {100 * self.board_yield:.1f} % ({passed}/{self.n}) of boards pass on all "
                     f"{len(self.channels)} channels, 95 % Wilson interval [{100 * low:.2f} %, {100 * high:.2f} %]")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary: the board's yield and interval, then one entry per channel."""
        low, high = self.board_interval()
        return json_safe({"n": self.n, "board_yield": self.board_yield, "board_interval": [low, high],
                          "channels": [{"channel": c, "nominal": float(r.nominal_value), "mean": float(r.mean),
                                        "std": float(r.std), "yield": float(y), "limits": list(lim)}
                                       for c, r, y, lim in zip(self.channels, self.results, self.channel_yields,
                                                               self.limits)]})

    def _columns(self) -> dict[str, Any]:
        return {"channel": list(self.channels), "nominal": [float(r.nominal_value) for r in self.results],
                "mean": [float(r.mean) for r in self.results], "std": [float(r.std) for r in self.results],
                "yield": self.channel_yields, "lower": [lim[0] for lim in self.limits],
                "upper": [lim[1] for lim in self.limits]}

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV ``channel,nominal,mean,std,yield,lower,upper``; atomic when ``path`` is given, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, *, ax: Any = None) -> Any:
        """Yield of every channel (%), the board's as a line: :func:`circuitlab.figures.range_bars_figure`."""
        from circuitlab.figures import range_bars_figure

        return range_bars_figure(list(self.channels), np.zeros(len(self.channels)), 100 * self.channel_yields,
                                 xlabel="yield (%)", reference=100 * self.board_yield,
                                 title=f"board yield {100 * self.board_yield:.1f} % (n = {self.n})", ax=ax)
