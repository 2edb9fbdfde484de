"""The compiled sparse LU refactorization (circuitlab/analysis/sparse_kernel.py) and its use.

Oracles: scipy's ``spsolve`` (SuperLU) and numpy's dense ``solve`` (LAPACK) on random
circuit-like matrices (a few entries per column, voltage-source rows with a zero diagonal),
real and complex, to 1e-12 relative (norm-wise); LAPACK's ``gecon`` for the condition
estimate; the exact recursion of the RC ladder and a live ngspice 39 run for a large AC sweep.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

import large_circuits as large
from circuitlab.analysis import sparse
from circuitlab.analysis.linear import solve_sweep

RELATIVE = 1e-12


@pytest.fixture(autouse=True)
def kernels_always(monkeypatch):
    """The kernels even for small sweeps without the ahead-of-time build (numba's JIT then)."""
    monkeypatch.setattr(sparse, "JIT_FROM", 0.0)


def circuit_like(n: int, sources: int, rng: np.random.Generator, complex_values: bool = False):
    """Nodal part: conductances between random node pairs and to ground; then ``sources``
    branch rows/columns with a zero diagonal (MNA voltage sources), CSC with sorted indices."""
    nodes = n - sources
    rows, columns, values = [], [], []
    for _ in range(2 * nodes):
        a, b = rng.choice(nodes, 2, replace=False)
        g = rng.uniform(1.0, 10.0) * (1 + (1j * rng.uniform(-1, 1) if complex_values else 0))
        rows += [a, b, a, b]
        columns += [a, b, b, a]
        values += [g, g, -g, -g]
    for a in range(nodes):
        rows.append(a)
        columns.append(a)
        values.append(rng.uniform(1.0, 5.0))
    for k, node in enumerate(rng.choice(nodes, sources, replace=False)):
        branch = nodes + k
        rows += [node, branch]
        columns += [branch, node]
        values += [1.0, 1.0]
    matrix = scipy.sparse.csc_matrix((np.array(values), (rows, columns)), shape=(n, n))
    matrix.sum_duplicates()
    matrix.sort_indices()
    return matrix


def relative_error(x: np.ndarray, reference: np.ndarray) -> float:
    return float(np.linalg.norm(x - reference) / np.linalg.norm(reference))


@pytest.mark.parametrize("complex_values", [False, True])
@pytest.mark.parametrize("n, sources", [(12, 2), (150, 10), (600, 40)])
def test_factor_and_refactor_equal_spsolve_and_dense_solve(n, sources, complex_values) -> None:
    rng = np.random.default_rng(n + sources + int(complex_values))
    matrix = circuit_like(n, sources, rng, complex_values)
    key = hash((n, sources, complex_values, "test"))
    first = sparse.factor(matrix, key)
    assert isinstance(first, sparse.KernelFactors)  # analysed by the kernel, pivots chosen there
    refactored = 0
    for trial in range(4):
        if trial:  # same pattern, other values: a refactorization on the first pivots
            matrix = matrix.copy()
            matrix.data = matrix.data * rng.uniform(0.8, 1.25, matrix.data.size)
        factors = sparse.factor(matrix, key)  # SuperLU's when a pivot did not hold
        refactored += isinstance(factors, sparse.KernelFactors)
        dense = matrix.toarray()
        b = rng.normal(size=n) + (1j * rng.normal(size=n) if complex_values else 0)
        x = factors.solve(b)
        assert relative_error(x, scipy.sparse.linalg.spsolve(matrix, b)) < RELATIVE
        assert relative_error(x, np.linalg.solve(dense, b)) < RELATIVE
        for trans, operator in (("T", dense.T), ("H", dense.conj().T)):
            assert relative_error(factors.solve(b, trans=trans), np.linalg.solve(operator, b)) < RELATIVE
        block = rng.normal(size=(n, 3))
        assert relative_error(factors.solve(block), np.linalg.solve(dense, block)) < RELATIVE
    assert refactored >= 3


def test_sweep_equals_dense_solves_at_every_frequency() -> None:
    """A pencil G + sC over 41 complex frequencies, one compiled call, and its transpose."""
    rng = np.random.default_rng(7)
    G = circuit_like(200, 12, rng)
    C = scipy.sparse.diags(np.r_[rng.uniform(1e-9, 1e-8, 188), np.zeros(12)]).tocsc()
    pencil = sparse.Pencil(G, C)
    s_values = 2j * np.pi * np.logspace(0, 9, 41)
    b = rng.normal(size=200)
    for trans in ("N", "T"):
        solution = solve_sweep(pencil, s_values, b, what="AC", trans=trans)
        for k, s in enumerate(s_values):
            matrix = (G + s * C).toarray()
            expected = np.linalg.solve(matrix.T if trans == "T" else matrix, b)
            assert relative_error(solution[k], expected) < RELATIVE


def test_factor_chooses_new_pivots_when_the_old_ones_fail(monkeypatch) -> None:
    """factor() on a matrix whose reused pivot is zero: new kernel pivots, never SuperLU."""
    G = scipy.sparse.csc_matrix(np.array([[1.0, 2.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]]))
    C = scipy.sparse.csc_matrix(np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    pencil = sparse.Pencil(G, C)
    sparse._KERNEL_ORDERINGS[pencil.key] = (pencil.indptr.copy(), pencil.indices.copy(), np.arange(3), 0)
    sparse._ANALYSES.pop(pencil.key, None)

    def refused(matrix, key):
        raise AssertionError("SuperLU called")

    monkeypatch.setattr(sparse, "_superlu_factor", refused)
    first = sparse.factor(pencil.matrix(0.0), pencil.key)  # pivot of column 0: row 0
    assert first.analysis.pinv[0] == 0
    singular_pivot = sparse.factor(pencil.matrix(1.0), pencil.key)  # A[0, 0] = 0 now
    assert isinstance(singular_pivot, sparse.KernelFactors) and singular_pivot.analysis.pinv[1] == 0
    b = np.array([1.0, -2.0, 0.5])
    expected = np.linalg.solve((G + C).toarray(), b)
    assert relative_error(singular_pivot.solve(b), expected) < RELATIVE


def test_a_pivot_that_does_not_hold_is_factored_afresh(monkeypatch) -> None:
    """Column 0's pivot 1 - s is kept at s = 0 and fails near s = 1 (below REFACTOR_THRESHOLD,
    1e-2, of the entry under it): those matrices, and only those, get fresh pivots from the
    kernel (on the same column order); SuperLU is never called."""
    G = scipy.sparse.csc_matrix(np.array([[1.0, 2.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]]))
    C = scipy.sparse.csc_matrix(np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    pencil = sparse.Pencil(G, C)
    # columns in order
    sparse._KERNEL_ORDERINGS[pencil.key] = (pencil.indptr.copy(), pencil.indices.copy(), np.arange(3), 0)
    sparse._ANALYSES.pop(pencil.key, None)
    s_values = np.array([0.0, 0.5, 1.0 - 1e-5, 1.0, 2.0])
    calls = []
    original = sparse.analyse

    def counting(matrix, key):
        calls.append(matrix.toarray().copy())
        return original(matrix, key)

    def refused(matrix, key):
        raise AssertionError("SuperLU called")

    monkeypatch.setattr(sparse, "analyse", counting)
    monkeypatch.setattr(sparse, "_superlu_factor", refused)
    b = np.array([1.0, -2.0, 0.5])
    solution = solve_sweep(pencil, s_values, b, what="DC")
    for k, s in enumerate(s_values):
        matrix = (G + s * C).toarray()
        assert relative_error(solution[k], np.linalg.solve(matrix, b)) < RELATIVE
    # the first analysis (s = 0), then the two matrices whose pivot 1 - s is below 1e-2 of the 1 under it
    fresh = [matrix[0, 0] for matrix in calls]
    assert sorted(fresh) == pytest.approx([0.0, 1e-5, 1.0])
    # factor() refactors on the pivots chosen last (row 1 first: they hold at s = 1 and 2)
    key = pencil.key
    assert isinstance(sparse.factor(pencil.matrix(1.0).copy(), key), sparse.KernelFactors)
    assert isinstance(sparse.factor(pencil.matrix(2.0).copy(), key), sparse.KernelFactors)
    assert len(calls) == 3


def test_kernel_condition_estimate_against_lapack() -> None:
    from circuitlab.analysis.linear import _condition_estimate, _equilibrated

    rng = np.random.default_rng(3)
    for complex_values in (False, True):
        matrix = circuit_like(150, 8, rng, complex_values)
        factors = sparse.factor(matrix, hash(("condition", complex_values)))
        assert isinstance(factors, sparse.KernelFactors)
        lapack = _condition_estimate(_equilibrated(matrix.toarray()[None])[0])
        assert sparse.condition_estimate(factors) == pytest.approx(lapack, rel=0.5)


def test_a_singular_first_matrix_is_left_to_superlu() -> None:
    """A zero column: the kernel declines and SuperLU's error is the one reported."""
    matrix = scipy.sparse.csc_matrix((np.array([1.0, 2.0, 0.0]), np.array([0, 1, 1]),
                                      np.array([0, 2, 3])), shape=(2, 2))
    with pytest.raises(np.linalg.LinAlgError):
        sparse.factor(matrix, hash("singular"))


@pytest.mark.slow
def test_the_ahead_of_time_kernels_give_the_jit_results() -> None:
    """The build's sweep against numba's JIT of the same source (skipped without the build)."""
    from circuitlab.analysis import precompiled, sparse_kernel

    module = precompiled.load()
    if module is None:
        pytest.skip("no current ahead-of-time build")
    rng = np.random.default_rng(11)
    G = circuit_like(120, 6, rng)
    C = scipy.sparse.diags(rng.uniform(1e-9, 1e-8, 120)).tocsc()
    pencil = sparse.Pencil(G, C)
    s_values = 2j * np.pi * np.logspace(0, 8, 9)
    sparse.sweep(pencil, s_values, np.ones((1, 120)), np.ones(9, bool))
    analysis = sparse._ANALYSES[pencil.key]
    results = []
    for kernels in (precompiled.lu_kernels(module, "complex"), vars(sparse_kernel)):
        out = np.zeros((9, 120), complex)
        status = np.zeros(9, np.int64)
        conditions = np.zeros(9)
        work = [np.empty(analysis.lower_rows.size, complex), np.empty(analysis.upper_rows.size, complex),
                np.empty(120, complex)]
        pinv, Lp, Li, Up, Ui = analysis.pattern()
        kernels["sweep"](analysis.indptr, analysis.indices, pencil.g_data, pencil.c_data, s_values,
                         np.ones((1, 120), complex), np.ones(9, np.int64), sparse.REFACTOR_THRESHOLD,
                         analysis.q, pinv, Lp, Li, work[0], Up, Ui, work[1], work[2], out, status,
                         conditions, 0)
        results.append((out, conditions))
    np.testing.assert_array_equal(results[0][0], results[1][0])
    np.testing.assert_array_equal(results[0][1], results[1][1])


@pytest.mark.slow
@pytest.mark.needs_ngspice
@pytest.mark.ngspice
def test_twenty_thousand_section_ladder_ac_against_live_ngspice() -> None:
    """The whole sweep through the refactorization kernel: ngspice 39 and the exact recursion."""
    from circuitlab.analysis.ac import ac_analysis
    from circuitlab.analysis.ngspice import ngspice_ac
    from circuitlab.netlist.circuit import Circuit

    sections = 20_000
    circuit = Circuit.from_spice(large.ladder(sections))
    fstart, fstop, density = 1e-3, 1.0, 5  # the 20 MOhm x 20 uF line: corner near 1 mHz
    for node in ("n100", "n10000"):
        ours = ac_analysis(circuit, node=node, fstart=fstart, fstop=fstop, points_per_decade=density)
        exact = large.ladder_response(sections, ours.frequency, int(node[1:]))
        np.testing.assert_allclose(ours.response, exact, rtol=1e-8)
        theirs = ngspice_ac(circuit, node=node, fstart=fstart, fstop=fstop, points_per_decade=density)
        ratio = ours.response / theirs.response
        assert np.max(np.abs(20 * np.log10(np.abs(ratio)))) < 1e-3
        assert np.max(np.abs(np.degrees(np.angle(ratio)))) < 0.01
