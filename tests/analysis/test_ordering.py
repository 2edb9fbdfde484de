"""The sparse path without scipy: CSC matrices, the minimum-degree ordering, factors, Jacobians.

Oracles: scipy.sparse's own COO-to-CSC conversion, dense numpy products and solves, and
SuperLU's fill for its minimum-degree (MMD on A + A^T) and COLAMD orderings of the same
patterns.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

from circuitlab.analysis import sparse
from circuitlab.analysis.csc import CscMatrix, as_csc, column_arrays, from_dense, from_triplets



def _random_triplets(seed: int, n: int = 40, count: int = 300):
    rng = np.random.default_rng(seed)
    return rng.integers(0, n, count), rng.integers(0, n, count), rng.normal(size=count), n


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_from_triplets_equals_scipy(seed: int) -> None:
    rows, columns, values, n = _random_triplets(seed)
    ours = from_triplets(rows, columns, values, n)
    theirs = scipy.sparse.coo_matrix((values, (rows, columns)), shape=(n, n)).tocsc()
    theirs.sum_duplicates()
    assert np.array_equal(ours.indptr, theirs.indptr)
    assert np.array_equal(ours.indices, theirs.indices)
    np.testing.assert_allclose(ours.data, theirs.data, rtol=1e-15, atol=1e-15)


def test_products_transpose_and_dense() -> None:
    rows, columns, values, n = _random_triplets(3)
    matrix = from_triplets(rows, columns, values, n)
    dense = scipy.sparse.coo_matrix((values, (rows, columns)), shape=(n, n)).toarray()
    x = np.random.default_rng(4).normal(size=n) + 1j * np.random.default_rng(5).normal(size=n)
    np.testing.assert_allclose(matrix.toarray(), dense, rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(matrix @ x, dense @ x, rtol=1e-12, atol=1e-12)
    block = np.stack([x, 2 * x.conj(), x.real], axis=1)
    np.testing.assert_allclose(matrix @ block, dense @ block, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(matrix.T.toarray(), dense.T, rtol=1e-15, atol=1e-15)
    round_trip = as_csc(matrix.to_scipy())
    assert np.array_equal(round_trip.indices, matrix.indices) and np.array_equal(round_trip.data, matrix.data)


def test_as_csc_of_a_scipy_matrix_with_repeats() -> None:
    coo = scipy.sparse.coo_matrix((np.array([1.0, 2.0, 3.0]), (np.array([1, 1, 0]), np.array([0, 0, 1]))),
                                  shape=(2, 2))
    matrix = as_csc(coo)
    assert isinstance(matrix, CscMatrix)
    np.testing.assert_array_equal(matrix.toarray(), [[0.0, 3.0], [3.0, 0.0]])


def test_submatrix_sum_and_columns_against_dense() -> None:
    rows, columns, values, n = _random_triplets(6)
    matrix = from_triplets(rows, columns, values, n)
    dense = matrix.toarray()
    keep = np.array([1, 4, 5, 17, 30])
    np.testing.assert_array_equal(matrix.submatrix(keep).toarray(), dense[np.ix_(keep, keep)])
    other = from_dense(np.diag(np.arange(n, dtype=float)))
    np.testing.assert_allclose((matrix + 2.0 * other).toarray(), dense + 2.0 * np.diag(np.arange(n)), rtol=1e-15)
    np.testing.assert_array_equal(abs(matrix).toarray(), np.abs(dense))
    picked = np.array([3, 0, 7])
    for source in (matrix, matrix.to_scipy(), dense):
        indptr, indices, data = column_arrays(source, picked)
        rebuilt = scipy.sparse.csc_matrix((data, indices, indptr), shape=(n, picked.size)).toarray()
        np.testing.assert_array_equal(rebuilt, dense[:, picked])
    np.testing.assert_array_equal(matrix.nonzero_columns(), np.flatnonzero((dense != 0).any(axis=0)))


def test_jacobian_data_equals_the_dense_formula() -> None:
    """``G + diag(d) - N g K`` with device Jacobian blocks, against numpy on dense matrices."""
    rng = np.random.default_rng(7)
    n, outputs, controls = 30, 4, 5
    G = (np.diag(rng.uniform(1.0, 2.0, n)) + np.diag(rng.uniform(-0.5, 0.0, n - 1), 1)
         + np.diag(rng.uniform(-0.5, 0.0, n - 1), -1))
    N = np.zeros((n, outputs))
    N[rng.integers(0, n, outputs), np.arange(outputs)] = 1.0
    N[rng.integers(0, n, outputs), np.arange(outputs)] -= 1.0
    K = np.zeros((controls, n))
    K[np.arange(controls), rng.integers(0, n, controls)] = 1.0
    pairs = (np.array([0, 1, 1, 2, 3]), np.array([0, 1, 2, 3, 4]))
    d = np.zeros(n)
    d[::3] = 1e-3
    jacobian = sparse.Jacobian(from_dense(G), d, N, K, pairs=pairs)
    g = np.zeros((outputs, controls))
    g[pairs] = rng.normal(size=pairs[0].size)
    expected = G + np.diag(d) - N @ g @ K
    np.testing.assert_allclose(jacobian.matrix(g).toarray(), expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(jacobian.G.toarray(), G + np.diag(d), rtol=1e-15, atol=0)


def _fill(matrix: scipy.sparse.csc_matrix, q: np.ndarray) -> int:
    """Entries of L + U of SuperLU on the columns and rows in the order q, no pivoting."""
    permuted = scipy.sparse.csc_matrix(matrix[q][:, q])
    lu = scipy.sparse.linalg.splu(permuted, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                  options={"SymmetricMode": True})
    return lu.L.nnz + lu.U.nnz


@pytest.fixture(autouse=True)
def kernels_always(monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled kernels without the ahead-of-time build too (numba's JIT then), however
    small the matrix and whichever tests ran before."""
    monkeypatch.setattr(sparse, "JIT_FROM", 0.0)


def _grid(m: int) -> scipy.sparse.csc_matrix:
    line = scipy.sparse.diags([-1.0, 4.0, -1.0], [-1, 0, 1], shape=(m, m))
    couple = scipy.sparse.diags([-1.0, -1.0], [-1, 1], shape=(m, m))
    return scipy.sparse.csc_matrix(scipy.sparse.kron(scipy.sparse.eye(m), line)
                                   + scipy.sparse.kron(couple, scipy.sparse.eye(m)))


def test_ordering_is_a_permutation_and_keeps_a_chain_without_fill() -> None:
    n = 500
    chain = scipy.sparse.csc_matrix(scipy.sparse.diags([-1.0, 2.5, -1.0], [-1, 0, 1], shape=(n, n)))
    q, estimate = sparse.ordering(as_csc(chain))
    assert sorted(q.tolist()) == list(range(n))
    assert estimate == n - 1  # one entry below the diagonal per column but the last
    assert _fill(chain, q) == 4 * n - 2  # L (unit diagonal stored) and U, two diagonals each: no fill


def test_ordering_puts_a_rail_last() -> None:
    n = 400  # a supply rail touching every other node: dense by AMD's rule
    rows = np.r_[np.zeros(n - 1, int), np.arange(1, n), np.arange(n)]
    columns = np.r_[np.arange(1, n), np.zeros(n - 1, int), np.arange(n)]
    star = from_triplets(rows, columns, np.ones(rows.size), n)
    q, _ = sparse.ordering(star)
    assert q[-1] == 0


@pytest.mark.parametrize("m", [20, 40])
def test_ordering_fills_about_as_little_as_superlu_minimum_degree(m: int) -> None:
    grid = _grid(m)
    q, _ = sparse.ordering(as_csc(grid))
    ours = _fill(grid, q)
    mmd = scipy.sparse.linalg.splu(grid, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                   options={"SymmetricMode": True})
    colamd = scipy.sparse.linalg.splu(grid, permc_spec="COLAMD")
    assert ours <= 1.3 * (mmd.L.nnz + mmd.U.nnz)
    assert ours <= colamd.L.nnz + colamd.U.nnz


def test_ordering_is_reproducible() -> None:
    grid = as_csc(_grid(15))
    assert np.array_equal(sparse.ordering(grid)[0], sparse.ordering(grid)[0])


def test_a_pattern_past_the_work_limit_is_factored_by_superlu(monkeypatch: pytest.MonkeyPatch) -> None:
    grid = as_csc(_grid(12))
    key = hash(("work-limit", 12))
    monkeypatch.setattr(sparse, "ORDERING_WORK_LIMIT", (0.0, 0.0))
    assert sparse.ordering(grid) == (None, 0)
    assert sparse.analyse(grid, key=key) is None  # the kernel gives way
    factors = sparse.factor(grid, key)
    assert isinstance(factors, sparse.Factors)  # SuperLU, COLAMD order
    b = np.arange(grid.shape[0], dtype=float)
    np.testing.assert_allclose(factors.solve(b), np.linalg.solve(grid.toarray(), b), rtol=1e-12)
    # the search that gave up is remembered for the pattern: not run again
    monkeypatch.setattr(sparse, "ORDERING_WORK_LIMIT", (1e12, 1e12))
    assert sparse.ordering(grid, key) == (None, 0)


def test_the_search_stays_within_the_memory_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    grid = as_csc(_grid(10))
    monkeypatch.setenv("CIRCUITLAB_MAX_MEMORY", str(32 * grid.nnz))  # nothing left for updates
    assert sparse.ordering(grid) == (None, 0)
    monkeypatch.setenv("CIRCUITLAB_MAX_MEMORY", str(10**9))
    assert sparse.ordering(grid)[0] is not None


@pytest.mark.parametrize("seed", [0, 1])
def test_kernel_factors_of_an_unsymmetric_mna_like_matrix(seed: int) -> None:
    """Zero diagonals (voltage-source branch rows) force off-diagonal pivots."""
    rng = np.random.default_rng(seed)
    n = 300
    dense = np.zeros((n, n))
    for k in range(n - 1):  # a random tree of conductances
        j = int(rng.integers(0, k + 1))
        g = rng.uniform(1e-4, 1e-2)
        dense[[k + 1, j, k + 1, j], [k + 1, j, j, k + 1]] += [g, g, -g, -g]
    dense[np.arange(n - 20), np.arange(n - 20)] += 1e-6
    branch = np.arange(n - 20, n)  # 20 "branch" rows with a zero diagonal
    dense[branch, branch] = 0.0
    dense[branch, branch - 40] = 1.0
    dense[branch - 40, branch] = 1.0
    matrix = from_triplets(*np.nonzero(dense), dense[np.nonzero(dense)], n)
    b = rng.normal(size=n)
    factors = sparse.analyse(matrix, key=hash(("mna-like", seed)))
    expected = np.linalg.solve(dense, b)
    np.testing.assert_allclose(factors.solve(b), expected, rtol=1e-8, atol=1e-10 * np.abs(expected).max())
    np.testing.assert_allclose(factors.solve(b, trans="T"), np.linalg.solve(dense.T, b), rtol=1e-8,
                               atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("command", [["op"], ["ac", "--node", "n2000", "--fstart", "1", "--fstop", "1e6"],
                                     ["tran", "--node", "n2000", "--stop", "2e-5", "--step", "1e-6"]])
def test_a_large_linear_circuit_never_imports_scipy_sparse(tmp_path: Path, command: list[str]) -> None:
    """Run as an installation runs: the package imported from where it is installed (the
    ahead-of-time build sits there; a source tree without an in-place build has none)."""
    lines = ["* 2000-section ladder", "V1 n0 0 dc 1 ac 1"]
    for k in range(1, 2001):
        lines += [f"R{k} n{k - 1} n{k} 1k", f"C{k} n{k} 0 1n"]
    netlist = tmp_path / "ladder.cir"
    netlist.write_text("\n".join(lines) + "\n.end\n", encoding="utf-8")
    extra = ["-o", str(tmp_path / "out.csv")] if command[0] != "op" else []
    script = ("import sys, runpy\n"
              "from circuitlab.analysis import precompiled\n"
              "if precompiled.load() is None:\n    print('no build'); sys.exit(0)\n"
              "sys.argv = ['circuitlab', *sys.argv[1:]]\n"
              "try:\n    runpy.run_module('circuitlab', run_name='__main__')\n"
              "except SystemExit as stop:\n    assert not stop.code, stop.code\n"
              "print('imported' if 'scipy.sparse' in sys.modules else 'not imported')\n")
    environment = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    done = subprocess.run([sys.executable, "-c", script, *command, str(netlist), *extra], capture_output=True,
                          text=True, cwd=tmp_path, env=environment, timeout=120, check=True)
    last = done.stdout.strip().splitlines()[-1]
    if last == "no build":
        pytest.skip("the installed package has no current ahead-of-time build")
    assert last == "not imported", done.stderr


def test_a_linear_op_goes_sparse_from_sparse_from_when_the_kernels_are_at_hand(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from circuitlab.analysis import op as op_module
    from circuitlab.analysis.op import operating_point
    from circuitlab.netlist.circuit import Circuit

    assert not op_module._dense_without_kernels(300)  # the kernels (this module's fixture): sparse
    lines = ["* 300-section ladder", "V1 n0 0 dc 1"]
    for k in range(1, 301):
        lines += [f"R{k} n{k - 1} n{k} {1000 + k}", f"R{k}g n{k} 0 1meg"]
    circuit = Circuit.from_spice("\n".join(lines) + "\n")
    ours = operating_point(circuit)
    monkeypatch.setattr(sparse, "_kernels_available", lambda work=0.0: False)
    assert op_module._dense_without_kernels(300)  # no kernels: dense up to DENSE_UP_TO
    assert not op_module._dense_without_kernels(sparse.SPARSE_FROM - 1)  # dense anyway
    assert not op_module._dense_without_kernels(op_module.DENSE_UP_TO + 1)  # SuperLU
    dense = operating_point(circuit)
    np.testing.assert_allclose(ours.solution, dense.solution, rtol=1e-11, atol=1e-15)
