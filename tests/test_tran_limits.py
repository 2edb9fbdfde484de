"""Transient requests that cannot be honoured are refused up front, in one line."""

from __future__ import annotations

import pytest

from circuitlab.analysis.tran import MAX_STEPS, transient
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit

RC = "rc\nV1 in 0 PULSE(0 1 0 1n)\nR1 in out 1k\nC1 out 0 1u\n"


def test_step_count_beyond_the_memory_bound_is_refused():
    # Cause: `tran --stop 1 --step 1n` ran until the kernel's OOM killer ended it (~14 GB).
    with pytest.raises(AnalysisError, match="time steps"):
        transient(Circuit.from_spice(RC), stop=1.0, step=1e-9)
    assert 1.0 / 1e-9 > MAX_STEPS


def test_output_step_longer_than_the_span_is_refused():
    # Cause: a step longer than the stop time silently gave a single row at t = 0.
    with pytest.raises(AnalysisError, match="longer than the simulated span"):
        transient(Circuit.from_spice(RC), stop=1e-3, step=1.0)
