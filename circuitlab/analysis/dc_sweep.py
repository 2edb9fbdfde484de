"""DC sweep of a source or ``.param`` (work in progress: the result object is final)."""

from __future__ import annotations

from circuitlab.analysis.results_time import DcSweepResult

__all__ = ["DcSweepResult"]
