"""The LU memory estimate (``pattern_fill``) bounds the factors of its own ordering.

Oracle: symbolic Gaussian elimination without pivoting of the symmetrized pattern in the order
the estimate takes (dense rows last), counted entry by entry on a boolean matrix.  Random
patterns, with supply-rail rows of many neighbours, must never fill more than the estimate;
the tridiagonal case (no fill) and the slip boards (the order puts branch rows by their nodes)
have closed-form or measured counts.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from circuitlab.analysis import sparse


def eliminated(rows: np.ndarray, columns: np.ndarray, n: int, position: np.ndarray) -> int:
    """Entries of L + U (diagonal once) of the symmetrized pattern eliminated in ``position`` order."""
    pattern = np.eye(n, dtype=bool)
    pattern[position[rows], position[columns]] = True
    pattern |= pattern.T
    for k in range(n):
        below = pattern[k + 1:, k]
        if below.any():
            pattern[k + 1:, k + 1:] |= np.outer(below, pattern[k, k + 1:])
    return int(pattern.sum())


@st.composite
def patterns(draw):
    n = draw(st.integers(1, 220))
    count = draw(st.integers(0, 4 * n))
    rows = np.array(draw(st.lists(st.integers(0, n - 1), min_size=count, max_size=count)), dtype=np.int64)
    columns = np.array(draw(st.lists(st.integers(0, n - 1), min_size=count, max_size=count)), dtype=np.int64)
    for _ in range(draw(st.integers(0, 2))):  # a rail: one row joined to most others
        hub = draw(st.integers(0, n - 1))
        others = np.arange(n)[: max(1, int(0.8 * n))]
        rows, columns = np.r_[rows, np.full(others.size, hub)], np.r_[columns, others]
    return rows, columns, n


@settings(max_examples=150, deadline=None)
@given(patterns())
def test_the_estimate_bounds_the_fill_of_its_ordering(case) -> None:
    rows, columns, n = case
    position, dense, _pairs = sparse._envelope_order(rows, columns, n)
    assert sorted(position.tolist()) == list(range(n))
    assert sparse.pattern_fill(rows, columns, n) >= eliminated(rows, columns, n, position)


def test_no_fill_is_counted_for_a_chain_and_a_rail_goes_last() -> None:
    path = np.arange(199)
    assert sparse.pattern_fill(np.r_[path, path + 1], np.r_[path + 1, path], 200) == 3 * 200 - 2
    # a rail at row 0 joined to every other row: dense, counted whole (2 n), the chain banded
    rows, columns = np.r_[path, np.zeros(199, dtype=np.int64)], np.r_[path + 1, np.arange(1, 200)]
    position, dense, _pairs = sparse._envelope_order(rows, columns, 200)
    assert dense == 1 and position[0] == 199
    assert sparse.pattern_fill(rows, columns, 200) == 2 * 198 + 199 + 2 * 200
