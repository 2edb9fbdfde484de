"""Table 4.3 of the thesis (Barone 2016's failure percentages) and the comparison of a run with it.

Table 4.3 (thesis §4.4.4): six trials per cell; failure percentage without
slip control at 4 cm/s, with slip control at 2 cm/s and at 4 cm/s —
cup 83 % / 0 % / 16.67 %, highlighter 16 % / 0 % / 0 %, egg tri-digital
33 % / 0 % / 0 %, egg bi-digital 50 % / 0 % / 0 %, i.e. 5, 1, 2, 3 of 6
failures without control and 1 of 24 at each speed with it (1/48 overall,
2.08 %, §5.1).  With six trials a cell's Wilson 95 % interval is wide
(0/6: [0, 0.39]; 5/6: [0.44, 0.97]), so only coarse agreement is testable.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.grasp.simulate import GraspSimResult, wilson_interval

__all__ = ["CONDITIONS", "TABLE_4_3", "TABLE_TRIALS", "TableComparison", "compare_with_table"]

#: Columns of Table 4.3: (label, control on, speed m/s).
CONDITIONS: tuple[tuple[str, bool, float], ...] = (
    ("no slip control, 4 cm/s", False, 0.04),
    ("slip control, 2 cm/s", True, 0.02),
    ("slip control, 4 cm/s", True, 0.04),
)
#: Failures out of :data:`TABLE_TRIALS` per object and column of :data:`CONDITIONS`.
TABLE_4_3: dict[str, tuple[int, int, int]] = {
    "cup": (5, 0, 1),
    "highlighter": (1, 0, 0),
    "egg-tripod": (2, 0, 0),
    "egg-bipod": (3, 0, 0),
}
TABLE_TRIALS = 6


@dataclass(frozen=True)
class TableComparison:
    """One cell of Table 4.3 next to the model.

    Attributes
    ----------
    object, condition
        Row and column.
    thesis_failures, thesis_trials
        The thesis' count.
    thesis_interval
        Its Wilson 95 % interval.
    model_failures, model_trials
        The simulation's count.
    model_interval
        Its Wilson 95 % interval.
    """

    object: str
    condition: str
    thesis_failures: int
    thesis_trials: int
    thesis_interval: tuple[float, float]
    model_failures: int
    model_trials: int
    model_interval: tuple[float, float]

    @property
    def model_rate(self) -> float:
        """Model failure fraction."""
        return self.model_failures / self.model_trials

    @property
    def thesis_rate(self) -> float:
        """Thesis failure fraction."""
        return self.thesis_failures / self.thesis_trials

    @property
    def agrees(self) -> bool:
        """The model's rate lies inside the thesis cell's Wilson interval (coarse agreement)."""
        low, high = self.thesis_interval
        return low <= self.model_rate <= high

    @property
    def intervals_overlap(self) -> bool:
        """The two Wilson intervals overlap (a weaker, symmetric check)."""
        return self.thesis_interval[0] <= self.model_interval[1] and self.model_interval[0] <= self.thesis_interval[1]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dictionary of the cell: both counts, rates and Wilson intervals, and the two verdicts."""
        return json_safe({"object": self.object, "condition": self.condition,
                          "thesis_failures": self.thesis_failures, "thesis_trials": self.thesis_trials,
                          "thesis_rate": self.thesis_rate, "thesis_interval": list(self.thesis_interval),
                          "model_failures": self.model_failures, "model_trials": self.model_trials,
                          "model_rate": self.model_rate, "model_interval": list(self.model_interval),
                          "agrees": self.agrees, "intervals_overlap": self.intervals_overlap})

    def _columns(self) -> dict[str, list[Any]]:
        data = self.to_dict()
        for side in ("thesis", "model"):
            data[f"{side}_low"], data[f"{side}_high"] = data.pop(f"{side}_interval")
        return {name: [value] for name, value in data.items()}

    def to_csv(self, path: str | Path | None = None, *, inputs: Sequence[str | Path] = ()) -> str:
        """CSV, one row of :meth:`to_dict`, intervals as ``*_low``/``*_high``; atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def plot(self, *, ax: Any = None) -> Any:
        """The thesis' and the model's Wilson 95 % intervals as bars (:func:`~circuitlab.figures.range_bars_figure`)."""
        from circuitlab.figures import range_bars_figure

        return range_bars_figure(["thesis (Table 4.3)", "model"], [self.thesis_interval[0], self.model_interval[0]],
                                 [self.thesis_interval[1], self.model_interval[1]], xlabel="failure rate",
                                 title=f"{self.object}, {self.condition}", ax=ax)


def _condition_of(result: GraspSimResult) -> str | None:
    for label, control, speed in CONDITIONS:
        if result.control == control and abs(result.speed_m_s - speed) < 1e-9:
            return label
    return None


def compare_with_table(results: Iterable[GraspSimResult]) -> list[TableComparison]:
    """Pair each run of a Table 4.3 condition with the thesis cell.

    Runs of objects or conditions that are not in the table are skipped.

    Parameters
    ----------
    results
        Runs of :func:`circuitlab.grasp.simulate.simulate_grasp`.
    """
    rows = []
    for result in results:
        condition = _condition_of(result)
        if condition is None or result.object.name not in TABLE_4_3:
            continue
        column = [label for label, _, _ in CONDITIONS].index(condition)
        thesis = TABLE_4_3[result.object.name][column]
        rows.append(TableComparison(
            object=result.object.name, condition=condition, thesis_failures=thesis, thesis_trials=TABLE_TRIALS,
            thesis_interval=wilson_interval(thesis, TABLE_TRIALS), model_failures=result.failures,
            model_trials=result.n_trials, model_interval=result.failure_interval,
        ))
    return rows
