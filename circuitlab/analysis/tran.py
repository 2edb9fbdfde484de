"""Transient analysis (work in progress: the result object is final)."""

from __future__ import annotations

from circuitlab.analysis.results_time import TransientResult

__all__ = ["TransientResult"]
