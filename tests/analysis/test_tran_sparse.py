"""The transient kernel's sparse strategy (SuperLU factors, sparse solves per step).

Oracles:
- the dense strategy of the same kernel (same step control, LTE and breakpoints, so the
  same time points): equal to 1e-9 relative on a 200-section RC ladder and on the slip
  stage with its TL074s and diode forced onto the sparse path;
- ngspice 39: outputs checked in under tests/data/tran_large (``make_large_reference.py`` there)
  for a 2,000-section RC ladder and the 16-channel slip board, and live runs when ngspice is
  installed, within the transient tolerance of tests/analysis/test_tran_ngspice.py (normalized RMS
  difference below 1 %);
- the memory budget: a transient whose dense projections exceed it runs on the sparse path.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from support import DATA
from circuitlab.analysis import tran_sparse
from circuitlab.analysis.tran import transient
from circuitlab.budgets import BudgetError
from circuitlab.netlist.circuit import Circuit

LARGE = DATA / "tran_large"
sys.path.insert(0, str(LARGE))
from make_large_reference import TRANSIENTS, ladder, ngspice_transient  # noqa: E402

NRMSE_LIMIT = 0.01
ROOT = DATA.parents[1]


def nrmse(reference: np.ndarray, value: np.ndarray) -> float:
    return float(np.sqrt(np.mean((value - reference) ** 2)) / (reference.max() - reference.min()))


def _both_strategies(monkeypatch, circuit: Circuit, **options):
    monkeypatch.setattr(tran_sparse, "SPARSE_FROM", 10**9)
    dense = transient(circuit, **options)
    monkeypatch.setattr(tran_sparse, "SPARSE_FROM", 0)
    sparse = transient(circuit, **options)
    assert dense.metadata["kernel_strategy"] == "dense"
    assert sparse.metadata["kernel_strategy"] == "sparse"
    return dense, sparse


def _assert_equal(dense, sparse, tolerance: float = 1e-9) -> None:
    assert dense.metadata["accepted_steps"] == sparse.metadata["accepted_steps"]
    np.testing.assert_allclose(sparse.time, dense.time, rtol=1e-12, atol=0)
    for name, values in dense.signals.items():
        scale = np.max(np.abs(values))
        assert np.max(np.abs(sparse.signals[name] - values)) <= tolerance * scale, name


def test_sparse_equals_dense_on_a_200_section_ladder(monkeypatch) -> None:
    dense, sparse = _both_strategies(monkeypatch, ladder(200), stop=5e-3, step=1e-6,
                                     nodes=["n50", "n200"])
    _assert_equal(dense, sparse)
    assert sparse.metadata["factorizations"] == dense.metadata["factorizations"]


def test_sparse_equals_dense_on_the_slip_stage(monkeypatch) -> None:
    # two TL074s (op-amp input stage and output clamp) and the 1N4148: the control Newton
    # runs on Z = A^-1 N solved from the sparse factors
    circuit = Circuit.from_spice(ROOT / "designs" / "slip_stage" / "slip_stage.cir")
    dense, sparse = _both_strategies(monkeypatch, circuit, stop=20e-3, step=10e-6,
                                     nodes=["out", "env"])
    assert sparse.metadata["nonlinear_controls"] > 1
    _assert_equal(dense, sparse)
    assert sparse.metadata["newton_iterations"] == dense.metadata["newton_iterations"]


def test_sparse_is_chosen_above_the_threshold() -> None:
    small = transient(ladder(10), stop=1e-4, step=1e-6, nodes=["n10"])
    large = transient(ladder(tran_sparse.SPARSE_FROM), stop=1e-4, step=1e-6, nodes=["n10"])
    assert small.metadata["kernel_strategy"] == "dense"
    assert large.metadata["kernel_strategy"] == "sparse"


def test_memory_budget_counts_the_sparse_factors_not_n_squared(monkeypatch) -> None:
    # 1,000 sections: the dense projections take 12 x 1000^2 x 8 bytes = 96 MB, the sparse
    # factors well under 10 MB; a 40 MB budget refuses the first and runs the second
    circuit = ladder(1000)
    assert tran_sparse.dense_bytes(1001, 1, 1000, 0, 0, 1, 12) > 40e6
    monkeypatch.setenv("CIRCUITLAB_MAX_MEMORY", str(40_000_000))
    result = transient(circuit, stop=1e-4, step=1e-6, nodes=["n1000"])
    assert result.metadata["kernel_strategy"] == "sparse"
    monkeypatch.setattr(tran_sparse, "SPARSE_FROM", 10**9)
    with pytest.raises(BudgetError, match="dense transient projections"):
        transient(circuit, stop=1e-4, step=1e-6, nodes=["n1000"])


def _simulate(name: str):
    make, stop, step, _, nodes = TRANSIENTS[name]
    result = transient(make(), stop=stop, step=step, nodes=nodes)
    assert result.metadata["kernel_strategy"] == "sparse"
    return result, nodes


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TRANSIENTS))
def test_against_checked_in_ngspice_outputs(name: str) -> None:
    reference = np.loadtxt(LARGE / f"{name}.ngspice.txt", skiprows=1)
    result, nodes = _simulate(name)
    for k, node in enumerate(nodes):
        value = np.interp(reference[:, 0], result.time, result[node])
        error = nrmse(reference[:, k + 1], value)
        assert error < NRMSE_LIMIT, (name, node, error)


@pytest.mark.needs_ngspice
@pytest.mark.ngspice
@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(TRANSIENTS))
def test_against_live_ngspice(name: str, tmp_path) -> None:
    data = ngspice_transient(name, tmp_path)
    result, nodes = _simulate(name)
    for k, node in enumerate(nodes):
        value = np.interp(data[:, 0], result.time, result[node])
        error = nrmse(data[:, k + 1], value)
        assert error < NRMSE_LIMIT, (name, node, error)


def test_sparse_matrices_from_the_mna_build_stay_sparse(monkeypatch) -> None:
    # G and C handed over as scipy.sparse matrices (a caller's own build): the sparse strategy
    # takes them as they are, the dense one densifies them; both give the dense result
    # (uic: the operating point is not part of this test)
    import dataclasses

    from circuitlab.analysis import nonlinear
    from circuitlab.analysis.csc import as_csc

    original = nonlinear.build_system

    def sparse_build(flat, **options):
        system = original(flat, **options)
        return dataclasses.replace(system, G=as_csc(system.G).to_scipy(), C=as_csc(system.C).to_scipy())

    circuit = ladder(150)
    options = dict(stop=2e-3, step=1e-6, nodes=["n150"], uic=True)
    reference = transient(circuit, **options)
    monkeypatch.setattr(nonlinear, "build_system", sparse_build)
    sparse = transient(circuit, **options)
    monkeypatch.setattr(tran_sparse, "SPARSE_FROM", 10**9)
    dense = transient(circuit, **options)
    assert sparse.metadata["kernel_strategy"] == "sparse"
    _assert_equal(reference, sparse)
    _assert_equal(reference, dense)
