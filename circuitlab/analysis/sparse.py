"""Sparse MNA: assembly into a fixed CSC pattern, LU refactorization on that pattern, 1-norm estimates.

From :data:`SPARSE_FROM` unknowns the analyses of one circuit assemble ``G`` and ``C`` as sparse
matrices (:class:`~circuitlab.analysis.csc.CscMatrix`, no scipy); a family with one pattern
(:class:`Pencil`, :class:`Jacobian`) is ordered once (minimum degree, :func:`ordering`),
factored once with partial pivoting by the compiled kernel
(:mod:`circuitlab.analysis.sparse_kernel`) and then only refactored numerically on those pivots
(:func:`factor`, :func:`sweep`); a pivot failing the growth check is chosen afresh.  Patterns
that fill heavily, and every matrix when the kernels are not at hand, go to SuperLU.
Design: docs/analysis.md, "Sparse MNA".
"""

from __future__ import annotations

import math
import sys
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np

from circuitlab.analysis.csc import CscMatrix, as_csc, from_triplets, sorted_unique
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = ["SPARSE_FROM", "use_sparse", "is_sparse", "SparseStamper", "Pencil", "Jacobian",
           "Factors", "KernelFactors", "Analysis", "factor", "kernel_factors", "ordering", "analyse",
           "sweep", "condition_estimate", "factor_memory", "pattern_fill", "sorted_unique"]

#: From this many unknowns the op, dc sweep, AC and noise analyses of one circuit assemble and
#: factor sparse matrices (measured in benchmarks/README.md "Board scale": below it the batched
#: dense solve is faster; the Monte Carlo batch always stays dense).
SPARSE_FROM = 120

#: bytes per stored entry of a factor: a complex value (16) and its row index (4), with the
#: supernodal bookkeeping of SuperLU rounded in
_BYTES_PER_FACTOR_ENTRY = 24.0


def use_sparse(size: int, batch_shape: tuple[int, ...] = ()) -> bool:
    """Whether a system of ``size`` unknowns (and this batch shape) takes the sparse path.

    Parameters
    ----------
    size
        Number of MNA unknowns.
    batch_shape
        Leading batch (Monte Carlo) shape of the values; any batch stays dense.

    Examples
    --------
    >>> use_sparse(200), use_sparse(200, (1000,)), use_sparse(SPARSE_FROM - 1)
    (True, False, False)
    """
    return not batch_shape and size >= SPARSE_FROM


def is_sparse(matrix: Any) -> bool:
    """True for a :class:`~circuitlab.analysis.csc.CscMatrix` or a scipy.sparse matrix or array.

    Parameters
    ----------
    matrix
        Anything.

    Examples
    --------
    >>> import scipy.sparse
    >>> is_sparse(scipy.sparse.eye(3, format="csc")), is_sparse(np.eye(3))
    (True, False)
    """
    return hasattr(matrix, "tocsc") and not isinstance(matrix, np.ndarray)


def _csc(data: np.ndarray, indices: np.ndarray, indptr: np.ndarray, size: int):
    import scipy.sparse

    matrix = scipy.sparse.csc_matrix((data, indices, indptr), shape=(size, size))
    matrix.has_sorted_indices = True
    matrix.has_canonical_format = True
    return matrix


def _with_data(templates: dict[Any, Any], data: np.ndarray, indices: np.ndarray, indptr: np.ndarray,
               size: int):
    """A CSC matrix of a fixed pattern with ``data``, reusing one matrix object per dtype."""
    template = templates.get(data.dtype)
    if template is None:
        template = templates[data.dtype] = _csc(data, indices, indptr, size)
    else:
        template.data = data
    return template


class SparseStamper:
    """Collects the ``G`` and ``C`` stamps of one circuit as COO triplets.

    The counterpart of :class:`circuitlab.analysis.dense.DenseStamper` (same
    ``add`` / ``add_source`` / ``current`` interface); :attr:`G` and :attr:`C` are
    CSC matrices with duplicates summed, built once on first use.

    Parameters
    ----------
    size
        Number of MNA unknowns.
    refusal, not_finite
        As for :class:`~circuitlab.analysis.dense.DenseStamper`.
    """

    def __init__(self, size: int, *,
                 refusal: str = "nonlinear and transient analyses take one circuit at a time",
                 not_finite: Callable[[Any], Exception] | None = None) -> None:
        self.size = size
        self.refusal = refusal
        self.not_finite = not_finite
        self.current: Any = None
        self._entries: dict[str, tuple[list[int], list[int], list[float]]] = {
            "G": ([], [], []), "C": ([], [], [])}
        self._built: dict[str, Any] = {}

    def add(self, matrix: str, row: int, column: int, value: Any) -> None:
        """Add ``value`` at ``(row, column)`` of ``"G"`` or ``"C"`` (ground rows/columns, -1, dropped)."""
        if row >= 0 and column >= 0:
            array = np.asarray(value, dtype=float)
            if array.ndim:
                raise AnalysisError(f"element values are a batch (Monte Carlo axis): {self.refusal}")
            number = float(array)
            if self.not_finite is not None and not math.isfinite(number):
                raise self.not_finite(self.current)
            rows, columns, values = self._entries[matrix]
            rows.append(row)
            columns.append(column)
            values.append(number)

    def add_source(self, row: int, *, dc: Any = 0, ac: Any = 0, name: str = "") -> None:
        """Sources are collected separately by the callers."""

    def _matrix(self, name: str):
        if name not in self._built:
            rows, columns, values = self._entries[name]
            self._built[name] = from_triplets(np.array(rows, dtype=np.int64), np.array(columns, dtype=np.int64),
                                              np.array(values, dtype=float), self.size)
        return self._built[name]

    @property
    def G(self):
        """Conductance matrix (CSC)."""
        return self._matrix("G")

    @property
    def C(self):
        """Capacitance matrix (CSC)."""
        return self._matrix("C")


def _pattern_keys(matrix) -> np.ndarray:
    """``column * n + row`` of every stored entry of a canonical CSC matrix (increasing)."""
    n = matrix.shape[0]
    columns = np.repeat(np.arange(n, dtype=np.int64), np.diff(matrix.indptr))
    return columns * n + matrix.indices.astype(np.int64)


def _union(size: int, *keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
    """Union pattern of several key sets: ``(indptr, indices, keys, positions of each set)``."""
    union = sorted_unique(np.concatenate(keys)) if keys else np.zeros(0, dtype=np.int64)
    columns = union // size
    indices = (union % size).astype(np.int32)
    indptr = np.zeros(size + 1, dtype=np.int64)
    np.add.at(indptr, columns + 1, 1)
    indptr = np.cumsum(indptr)
    positions = [np.searchsorted(union, k) for k in keys]
    return indptr, indices, union, positions


class Pencil:
    """``G + s C`` on the union pattern of ``G`` and ``C``: one data array per ``s``.

    Parameters
    ----------
    G, C
        Square sparse matrices (:class:`~circuitlab.analysis.csc.CscMatrix` or any scipy
        format); ``C`` may be ``None`` (a DC matrix alone).
    """

    def __init__(self, G: Any, C: Any = None) -> None:
        G = as_csc(G)
        self.size = G.shape[0]
        c_keys = np.zeros(0, dtype=np.int64) if C is None else _pattern_keys(as_csc(C))
        self.indptr, self.indices, keys, (g_at, c_at) = _union(self.size, _pattern_keys(G), c_keys)
        self.g_data = np.zeros(keys.size)
        self.c_data = np.zeros(keys.size)
        np.add.at(self.g_data, g_at, G.data)
        if C is not None:
            np.add.at(self.c_data, c_at, as_csc(C).data)
        self.key = hash((self.indptr.tobytes(), self.indices.tobytes()))

    @property
    def nnz(self) -> int:
        """Stored entries of the pattern."""
        return int(self.indices.size)

    def matrix(self, s: complex) -> CscMatrix:
        """``G + s C`` as a CSC matrix (complex unless ``s`` is real)."""
        data = self.g_data + s * self.c_data if s else self.g_data.astype(np.result_type(s, float))
        if np.iscomplexobj(data) and not np.iscomplexobj(s):
            data = data.real
        return CscMatrix(self.size, self.indptr, self.indices, data)


class Jacobian:
    """Newton Jacobians ``G + diag(d) - N g K`` on one fixed pattern.

    ``G`` is the linear conductance matrix, ``d`` a diagonal added on some rows (gmin
    stepping, pseudo-transient continuation, ``.ic`` holds), ``N`` the device outputs'
    injections ``(n, O)``, ``K`` the controls' incidence ``(P, n)`` and ``g`` the devices'
    Jacobian ``dc/du`` ``(O, P)``, nonzero only in the blocks ``pairs`` (an output and a
    control of the same device).  The data array of a Jacobian is ``base - M g[pairs]``
    with the sparse map ``M`` built once.

    Parameters
    ----------
    G
        ``(n, n)``: a :class:`~circuitlab.analysis.csc.CscMatrix`, scipy.sparse or dense.
    diagonal
        Dense vector added to the diagonal (zeros for none).
    injection, incidence
        Dense ``N`` and ``K``.
    pairs
        ``(outputs, controls)`` index arrays of the structurally nonzero entries of ``g``;
        ``None``: the diagonal (one control per output).
    """

    def __init__(self, G: Any, diagonal: np.ndarray, injection: np.ndarray, incidence: np.ndarray,
                 pairs: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        G = as_csc(G)
        n = G.shape[0]
        self.size = n
        if pairs is None:
            count = min(injection.shape[1], incidence.shape[0])
            pairs = (np.arange(count), np.arange(count))
        self.pair_outputs = np.asarray(pairs[0], dtype=np.int64)
        self.pair_controls = np.asarray(pairs[1], dtype=np.int64)
        rows_n, outputs_n = np.nonzero(injection)
        controls_k, columns_k = np.nonzero(incidence)
        # every product N[r, k] g[k, j] K[j, c]: the entries one Jacobian element g[k, j] touches
        terms_row, terms_col, terms_pair, terms_value = [], [], [], []
        for t, (k, j) in enumerate(zip(self.pair_outputs, self.pair_controls)):
            r = rows_n[outputs_n == k]
            c = columns_k[controls_k == j]
            if r.size and c.size:
                terms_row.append(np.repeat(r, c.size))
                terms_col.append(np.tile(c, r.size))
                terms_pair.append(np.full(r.size * c.size, t))
                terms_value.append(np.outer(injection[r, k], incidence[j, c]).ravel())
        cat = (lambda parts, dtype: np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype))
        term_keys = cat(terms_col, np.int64) * n + cat(terms_row, np.int64)
        diagonal_rows = np.flatnonzero(diagonal)
        diagonal_keys = diagonal_rows.astype(np.int64) * (n + 1)
        self.indptr, self.indices, keys, (g_at, t_at, d_at) = _union(n, _pattern_keys(G), term_keys,
                                                                     diagonal_keys)
        self.base = np.zeros(keys.size)
        np.add.at(self.base, g_at, G.data)
        np.add.at(self.base, d_at, diagonal[diagonal_rows])
        self.G = CscMatrix(n, self.indptr, self.indices, self.base.copy())  # G + diag(d): the residual's matrix
        # the map from g[pairs] to the Jacobian's data: entry map_at[t] gets map_value[t] g[map_pair[t]]
        self.map_at = t_at.astype(np.int64)
        self.map_pair = cat(terms_pair, np.int64)
        self.map_value = cat(terms_value, float)
        self.key = hash((self.indptr.tobytes(), self.indices.tobytes()))

    def matrix(self, g: np.ndarray) -> CscMatrix:
        """The Jacobian for device Jacobians ``g`` (``(O, P)``, or the diagonal ``(P,)``; CSC)."""
        g = np.asarray(g)
        values = g[self.pair_outputs, self.pair_controls] if g.ndim == 2 else g
        if not self.map_at.size:
            return CscMatrix(self.size, self.indptr, self.indices, self.base.copy())
        terms = np.bincount(self.map_at, weights=self.map_value * values[self.map_pair], minlength=self.base.size)
        return CscMatrix(self.size, self.indptr, self.indices, self.base - terms)


#: SuperLU's supernode relaxation and panel size: MNA matrices have 3-5 entries per column, and
#: SuperLU's defaults (relax 10?, panel 10?, tuned for denser matrices) made one factorization of a
#: 20,000-section ladder 3.5x slower (35 ms against 10 ms, benchmarks/README.md "Board scale")
_SUPERNODES = {"relax": 2, "panel_size": 2}

#: column orderings by pattern key (a pure function of the pattern, so never stale); a few kept
_ORDERINGS: OrderedDict[int, tuple] = OrderedDict()
_ORDERINGS_KEPT = 8


@dataclass(frozen=True)
class Factors:
    """LU factors of ``A[:, perm]`` (SuperLU) and the column permutation ``perm``.

    Attributes
    ----------
    lu
        The ``scipy.sparse.linalg.SuperLU`` object of the permuted matrix.
    perm
        Column permutation applied before factoring (``None``: none).
    matrix
        The matrix factored (unpermuted), for norms and messages.
    """

    lu: Any
    perm: np.ndarray | None
    matrix: Any

    @property
    def fill(self) -> int:
        """Stored entries of ``L`` and ``U``."""
        return int(self.lu.L.nnz + self.lu.U.nnz)

    def solve(self, rhs: np.ndarray, trans: str = "N") -> np.ndarray:
        """``A^-1 rhs`` (``trans="T"``: ``A^-T rhs``; ``"H"``: ``A^-H rhs``); ``rhs`` of shape (n,) or (n, k)."""
        dtype = np.result_type(self.matrix.dtype, rhs.dtype)
        rhs = np.asarray(rhs, dtype=dtype)
        if self.perm is None:
            return self.lu.solve(rhs, trans=trans)
        if trans == "N":
            y = self.lu.solve(rhs)
            x = np.empty_like(y)
            x[self.perm] = y
            return x
        # A^T = Q (A Q)^T with Q the permutation: (A Q)^T x = Q^T b = b[perm]
        return self.lu.solve(rhs[self.perm], trans=trans)


def factor(matrix: Any, key: int | None = None, *, reuse_pivots: bool = True) -> Factors | KernelFactors:
    """Sparse LU of ``matrix`` (CSC), reusing what is known of its pattern ``key``.

    With a ``key``, the first matrix of a pattern is ordered (:func:`ordering`) and factored
    by the kernel with partial pivoting (:func:`analyse`); later ones are refactored on those
    pivots.  One whose pivots fail the growth check (:data:`REFACTOR_THRESHOLD`), or any with
    ``reuse_pivots=False``, is factored afresh by the kernel on the same column order.  SuperLU
    factors a matrix without a ``key``, a singular one (it names the failure) and any matrix
    when the compiled kernels are not at hand (:func:`_kernels_available`).

    Parameters
    ----------
    matrix
        Square CSC matrix with sorted indices.
    key
        Identity of its pattern (:attr:`Pencil.key`, :attr:`Jacobian.key`), or ``None``.
    reuse_pivots
        ``False``: choose the row pivots afresh.

    Returns
    -------
    Factors or KernelFactors
        Raises ``numpy.linalg.LinAlgError`` for an exactly singular matrix.

    Examples
    --------
    >>> import scipy.sparse
    >>> factor(scipy.sparse.csc_matrix([[4.0, 1.0], [1.0, 3.0]])).solve(np.array([1.0, 2.0])).round(6)
    array([0.090909, 0.636364])
    """
    if key is not None and _kernels_available():
        factors = kernel_factors(matrix, key) if reuse_pivots else analyse(matrix, key)
        if factors is not None:
            return factors
    return _superlu_factor(matrix, key)


def _superlu_factor(matrix: Any, key: int | None) -> Factors:
    """SuperLU factors of ``matrix``, its pattern's COLAMD ordering computed once (see :func:`factor`)."""
    import scipy.sparse.linalg

    if isinstance(matrix, CscMatrix):
        matrix = matrix.to_scipy()
    try:
        known = _ordering(key, matrix)
        if known is None:
            lu = scipy.sparse.linalg.splu(matrix, permc_spec="COLAMD", **_SUPERNODES)
            if key is not None:
                _remember_ordering(key, matrix, lu.perm_c)
            # splu applied perm_c itself: its solve is the solve of the unpermuted matrix
            return Factors(lu, None, matrix)
        perm, gather, indices, indptr, templates = known[:5]
        permuted = _with_data(templates, matrix.data[gather], indices, indptr, matrix.shape[0])
        lu = scipy.sparse.linalg.splu(permuted, permc_spec="NATURAL", **_SUPERNODES)
    except RuntimeError as error:  # "Factor is exactly singular"
        raise np.linalg.LinAlgError(str(error)) from None
    return Factors(lu, perm, matrix)


def _ordering(key: int | None, matrix: Any) -> tuple | None:
    """The remembered column ordering of this exact pattern, or None."""
    known = _ORDERINGS.get(key) if key is not None else None
    if known is not None and not (np.array_equal(known[5], matrix.indptr)
                                  and np.array_equal(known[6], matrix.indices)):
        return None  # another pattern with the same hash: order this one afresh
    if known is not None:
        _ORDERINGS.move_to_end(key)
    return known


def _remember_ordering(key: int, matrix: Any, perm_c: np.ndarray) -> None:
    """The gather of ``A[:, perm]`` for the pattern of ``matrix``: new indptr, indices, data order."""
    # SuperLU's perm_c maps column j of A to column perm_c[j] of the permuted matrix
    perm = np.empty_like(perm_c)
    perm[perm_c] = np.arange(perm_c.size)
    counts = np.diff(matrix.indptr)[perm]
    indptr = np.concatenate([[0], np.cumsum(counts)]).astype(matrix.indptr.dtype)
    # the entries of columns perm[0], perm[1], ... in turn: each column's start, then its offsets
    starts = np.asarray(matrix.indptr, dtype=np.int64)[perm]
    gather = np.repeat(starts - indptr[:-1].astype(np.int64), counts) + np.arange(int(counts.sum()), dtype=np.int64)
    _ORDERINGS[key] = (perm, gather, matrix.indices[gather], indptr, {}, matrix.indptr.copy(),
                       matrix.indices.copy())
    while len(_ORDERINGS) > _ORDERINGS_KEPT:
        _ORDERINGS.popitem(last=False)


#: the first factorization keeps the diagonal as pivot down to this fraction of the largest
#: candidate in its column (partial pivoting otherwise): fewer fill-ins on MNA patterns
PIVOT_TOLERANCE = 0.1

#: a refactorization reuses a pivot down to this fraction of the largest entry below it in
#: its column (KLU's and ngspice's Sparse use 1e-3; 1e-2 bounds the growth tighter, and a
#: sweep refines each solution once); below it the matrix is factored afresh
REFACTOR_THRESHOLD = 1e-2

#: analyses (pivots and fill patterns) by pattern key; a few kept
_ANALYSES: OrderedDict[int, Analysis] = OrderedDict()


@dataclass(frozen=True, eq=False)
class Analysis:
    """Column order, row pivots and ``L``/``U`` patterns of a first factorization (``Pr A Q = L U``).

    Attributes
    ----------
    indptr, indices
        The pattern of ``A`` analysed (int64 CSC arrays).
    q, pinv
        Column ``k`` of ``Pr A Q`` is column ``q[k]`` of ``A``; row ``i`` of ``A`` is row ``pinv[i]``.
    lower_pointers, lower_rows, upper_pointers, upper_rows
        CSC patterns of ``L`` (strictly lower, unit diagonal) and ``U`` (strictly upper).
    """

    indptr: np.ndarray
    indices: np.ndarray
    q: np.ndarray
    pinv: np.ndarray
    lower_pointers: np.ndarray
    lower_rows: np.ndarray
    upper_pointers: np.ndarray
    upper_rows: np.ndarray

    @property
    def fill(self) -> int:
        """Stored entries of ``L`` and ``U`` (diagonal included)."""
        return int(self.lower_rows.size + self.upper_rows.size + self.q.size)

    def matches(self, matrix: Any) -> bool:
        """Whether ``matrix`` has exactly the pattern analysed."""
        return (np.array_equal(self.indptr, matrix.indptr) and np.array_equal(self.indices, matrix.indices))

    def pattern(self) -> tuple[np.ndarray, ...]:
        """``pinv, Lp, Li`` and ``Up, Ui``: the pattern arguments of the kernels, in order."""
        return self.pinv, self.lower_pointers, self.lower_rows, self.upper_pointers, self.upper_rows


@dataclass(frozen=True, eq=False)
class KernelFactors:
    """LU factors of one matrix on an :class:`Analysis` (the values of ``L``, ``U`` and the diagonal).

    Attributes
    ----------
    analysis
        Pivots and patterns.
    lower, upper, diagonal
        Values of ``L``, ``U`` (on the analysis' patterns) and of ``U``'s diagonal.
    matrix
        The matrix factored, for norms and messages.
    """

    analysis: Analysis
    lower: np.ndarray
    upper: np.ndarray
    diagonal: np.ndarray
    matrix: Any

    @property
    def fill(self) -> int:
        """Stored entries of ``L`` and ``U``."""
        return self.analysis.fill

    def _arguments(self) -> tuple:
        a = self.analysis
        return (a.pinv, a.q, a.lower_pointers, a.lower_rows, self.lower, a.upper_pointers,
                a.upper_rows, self.upper, self.diagonal)

    def solve(self, rhs: np.ndarray, trans: str = "N") -> np.ndarray:
        """``A^-1 rhs`` (``trans="T"``: ``A^-T rhs``; ``"H"``: ``A^-H rhs``); ``rhs`` of shape (n,) or (n, k)."""
        rhs = np.asarray(rhs)
        dtype = self.diagonal.dtype
        if np.iscomplexobj(rhs) and dtype.kind != "c":  # real factors: real and imaginary parts apart
            return self.solve(rhs.real.copy(), trans) + 1j * self.solve(rhs.imag.copy(), trans)
        kernels = _kernels(dtype)
        mode = {"N": 0, "T": 1, "H": 2}[trans]
        columns = np.ascontiguousarray(rhs.reshape(rhs.shape[0], -1).T, dtype=dtype)  # a row per rhs
        out = np.empty_like(columns)
        work = np.empty(rhs.shape[0], dtype=dtype)
        for b, x in zip(columns, out):
            kernels["solve"](*self._arguments(), b, x, work, mode)
        return out.T.reshape(rhs.shape)


#: without the ahead-of-time build, a sweep is worth loading numba's compiled kernels (about
#: 0.5-1 s of CPU per process, more on a first run) from this many matrix entries factored
#: (frequencies times nonzeros); smaller ones stay on SuperLU
JIT_FROM = 5e6


def _kernels_available(work: float = 0.0) -> bool:
    """Whether the compiled LU kernels are cheap to reach: built ahead of time, numba already
    loaded, or ``work`` (entries factored) large enough to pay for loading them."""
    from circuitlab.analysis import precompiled

    return precompiled.load() is not None or "numba" in sys.modules or work >= JIT_FROM


def _kernels(dtype: Any) -> dict:
    """The LU kernels for real or complex values: the ahead-of-time build, else numba's JIT."""
    kind = "complex" if np.dtype(dtype).kind == "c" else "real"
    if kind not in _KERNELS:
        from circuitlab.analysis import precompiled

        module = precompiled.load()
        if module is not None:
            _KERNELS[kind] = precompiled.lu_kernels(module, kind)
        else:
            from circuitlab.analysis import sparse_kernel

            _KERNELS[kind] = {name: getattr(sparse_kernel, name)
                              for name in ("factor", "refactor", "solve", "condition", "sweep", "order")}
    return _KERNELS[kind]


_KERNELS: dict[str, dict] = {}


def _int64(array: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=np.int64)


#: the minimum-degree search gives up past this many neighbour updates, or this many per stored
#: entry when that is more (about 0.2 s): a pattern that fills as a dense one would, which
#: SuperLU's supernodal LU (COLAMD order) then factors far faster than the kernel's column by
#: column one (a 5,000-node random resistor network: 75 s in the kernel)
ORDERING_WORK_LIMIT = (1e7, 20.0)

#: kernel orderings by pattern key: ``(indptr, indices, q, estimate)``; a few kept
_KERNEL_ORDERINGS: OrderedDict[int, tuple] = OrderedDict()


def ordering(matrix: Any, key: int | None = None) -> tuple[np.ndarray | None, int]:
    """Fill-reducing column order of a sparse matrix: minimum degree on ``A + A^T``.

    The compiled kernel's search (:func:`circuitlab.analysis.sparse_kernel.order`), the
    symmetric-pattern ordering KLU uses for circuit matrices; rows with more than
    ``max(16, 10 sqrt(n))`` neighbours (supply rails) come last.  Remembered by pattern ``key``.

    Parameters
    ----------
    matrix
        Square sparse matrix (canonical CSC arrays).
    key
        Identity of its pattern, or None (not remembered).

    Returns
    -------
    tuple
        ``(q, estimate)``: column ``k`` of the ordered matrix is column ``q[k]``, and the
        entries below the diagonal of ``L`` without pivoting; ``(None, 0)`` when the kernels
        are not at hand or the search gave up (:data:`ORDERING_WORK_LIMIT`, or the memory
        budget: the search's lists take up to 32 bytes per stored entry and update).

    Examples
    --------
    >>> from circuitlab.analysis.csc import from_triplets
    >>> star = from_triplets(np.r_[0, 0, 0, 1, 2, 3, 0, 1, 2, 3], np.r_[1, 2, 3, 0, 0, 0, 0, 1, 2, 3],
    ...                      np.ones(10), 4)
    >>> ordering(star)[0].tolist()  # the hub last: no fill
    [1, 2, 0, 3]
    """
    known = _KERNEL_ORDERINGS.get(key) if key is not None else None
    if known is not None and np.array_equal(known[0], matrix.indptr) and np.array_equal(known[1], matrix.indices):
        _KERNEL_ORDERINGS.move_to_end(key)
        return known[2], known[3]
    if not _kernels_available():
        return None, 0
    n = matrix.shape[0]
    q = np.empty(n, dtype=np.int64)
    from circuitlab.budgets import limit as budget

    # the search's lists take at most about 4 (nonzeros + updates) int64 entries: within the
    # memory budget, or the search gives up sooner (and SuperLU, checked on its own, takes over)
    within_budget = budget("memory") / 32.0 - matrix.nnz
    limit = min(max(ORDERING_WORK_LIMIT[0], ORDERING_WORK_LIMIT[1] * matrix.nnz), max(within_budget, 0.0))
    estimate = _kernels("float64")["order"](_int64(matrix.indptr), _int64(matrix.indices),
                                            int(max(16.0, 10.0 * math.sqrt(n))), int(limit), q)
    if estimate < 0:
        q, estimate = None, 0
    if key is not None:  # a search that gave up is remembered too: not run again for this pattern
        _KERNEL_ORDERINGS[key] = (np.array(matrix.indptr), np.array(matrix.indices), q, int(estimate))
        while len(_KERNEL_ORDERINGS) > _ORDERINGS_KEPT:
            _KERNEL_ORDERINGS.popitem(last=False)
    return q, int(estimate)


def analyse(matrix: Any, key: int) -> KernelFactors | None:
    """First factorization of a pattern by the kernel (its :class:`Analysis` remembered under ``key``).

    The column order is the kernel's minimum-degree ordering of the pattern (:func:`ordering`,
    computed once); the row pivots are chosen here (:data:`PIVOT_TOLERANCE`).

    Parameters
    ----------
    matrix
        Square CSC matrix with sorted indices.
    key
        Identity of its pattern.

    Returns
    -------
    KernelFactors or None
        ``None`` when the matrix is singular (SuperLU then names the problem) or the ordering
        gave up (a pattern that fills heavily: SuperLU factors it).

    Examples
    --------
    >>> from circuitlab.analysis.csc import from_triplets
    >>> tridiagonal = from_triplets(np.r_[0, 1, 0, 1, 2, 1, 2], np.r_[0, 0, 1, 1, 1, 2, 2],
    ...                             np.array([2.0, -1.0, -1.0, 2.0, -1.0, -1.0, 2.0]), 3)
    >>> analyse(tridiagonal, key=1).solve(np.ones(3)).round(6)
    array([1.5, 2. , 1.5])
    """
    n = matrix.shape[0]
    q, estimate = ordering(matrix, key)
    if q is None:  # no kernels, or a pattern that fills too much for the kernel: SuperLU
        return None
    dtype = np.result_type(matrix.dtype, float)
    indptr, indices = _int64(matrix.indptr), _int64(matrix.indices)
    values = np.ascontiguousarray(matrix.data, dtype=dtype)
    kernels = _kernels(dtype)
    capacity = max(2 * estimate, 4 * matrix.nnz) + n
    while True:
        from circuitlab.budgets import require_memory

        require_memory(2 * 24.0 * capacity, f"the sparse LU factors ({n} unknowns, {capacity:,} entries)")
        pinv, Lp, Up = (np.empty(n, np.int64), np.empty(n + 1, np.int64), np.empty(n + 1, np.int64))
        Li, Ui = np.empty(capacity, np.int64), np.empty(capacity, np.int64)
        Lx, Ux, Ud = np.empty(capacity, dtype), np.empty(capacity, dtype), np.empty(n, dtype)
        status = kernels["factor"](indptr, indices, values, q, PIVOT_TOLERANCE, pinv, Lp, Li, Lx, Up, Ui,
                                   Ux, Ud, np.empty(n, dtype), np.empty(2 * n, np.int64),
                                   np.empty(n, np.int64), np.empty(n, np.int64))
        if status != -2:  # sparse_kernel.FULL: more room
            break
        capacity *= 2
    if status != 0:
        return None
    lnz, unz = int(Lp[n]), int(Up[n])
    analysis = Analysis(indptr, indices, q, pinv, Lp, Li[:lnz].copy(), Up, Ui[:unz].copy())
    _ANALYSES[key] = analysis
    while len(_ANALYSES) > _ORDERINGS_KEPT:
        _ANALYSES.popitem(last=False)
    return KernelFactors(analysis, Lx[:lnz].copy(), Ux[:unz].copy(), Ud, matrix)


def _analysis(key: int, matrix: Any) -> Analysis | None:
    analysis = _ANALYSES.get(key)
    if analysis is None or not analysis.matches(matrix):
        return None
    _ANALYSES.move_to_end(key)
    return analysis


def kernel_factors(matrix: Any, key: int) -> KernelFactors | None:
    """The compiled kernel's factors of ``matrix``, never SuperLU's.

    Refactored on the pivots of its pattern's analysis when they hold; else a first, or a
    fresh, factorization (:func:`analyse`, the column order kept).

    Parameters
    ----------
    matrix
        Square CSC matrix with sorted indices.
    key
        Identity of its pattern.

    Returns
    -------
    KernelFactors or None
        ``None`` when the matrix is singular, the pattern fills too much for the kernel
        (:func:`ordering` gave up) or the kernels are not at hand: factor with SuperLU then.
    """
    if not _kernels_available():
        return None
    analysis = _analysis(key, matrix)
    if analysis is None:
        return analyse(matrix, key)
    dtype = np.result_type(matrix.dtype, float)
    lower = np.empty(analysis.lower_rows.size, dtype)
    upper = np.empty(analysis.upper_rows.size, dtype)
    diagonal = np.empty(analysis.q.size, dtype)
    pinv, Lp, Li, Up, Ui = analysis.pattern()
    failed = _kernels(dtype)["refactor"](analysis.indptr, analysis.indices,
                                         np.ascontiguousarray(matrix.data, dtype=dtype), analysis.q, pinv,
                                         Lp, Li, lower, Up, Ui, upper, diagonal,
                                         np.empty(analysis.q.size, dtype), REFACTOR_THRESHOLD)
    if failed:  # a pivot below the growth threshold: new pivots, same column order
        _ANALYSES.pop(key, None)
        return analyse(matrix, key)
    return KernelFactors(analysis, lower, upper, diagonal, matrix)


def sweep(pencil: Pencil, s_values: np.ndarray, rhs: np.ndarray, checked: np.ndarray,
          trans: str = "N") -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(G + s_k C)^-1 rhs_k`` for every ``s_k`` by refactorizations in one compiled call.

    Parameters
    ----------
    pencil
        The matrices' pattern and data.
    s_values
        Shape ``(k,)``; the first one's matrix is analysed when the pattern has no analysis.
    rhs
        Shape ``(1, n)`` or ``(k, n)``.
    checked
        Booleans ``(k,)``: where to estimate the condition number.
    trans
        ``"T"``: solve the transposed systems.

    Returns
    -------
    tuple or None
        ``(solutions, status, conditions)``: ``status[k]`` nonzero where the pivots did not
        hold (that solution is not computed), ``conditions[k]`` the estimate where
        checked (else ``nan``); ``None`` when the first matrix is singular, for a single
        matrix of a pattern not analysed yet, and when the kernels are not worth loading
        (:data:`JIT_FROM`): factor with :func:`factor` instead.
    """
    count, n = s_values.size, pencil.size
    if not _kernels_available(float(count) * pencil.nnz):
        return None
    complex_values = np.iscomplexobj(s_values) or np.iscomplexobj(rhs)
    dtype = np.dtype(complex if complex_values else float)
    first = pencil.matrix(s_values[0].astype(dtype) if complex_values else float(s_values[0]))
    analysis = _analysis(pencil.key, first)
    if analysis is None:
        if analyse(first, pencil.key) is None:
            return None
        analysis = _ANALYSES[pencil.key]
    lower = np.empty(analysis.lower_rows.size, dtype)
    upper = np.empty(analysis.upper_rows.size, dtype)
    diagonal = np.empty(n, dtype)
    out = np.zeros((count, n), dtype)
    status = np.zeros(count, np.int64)
    conditions = np.full(count, np.nan)
    pinv, Lp, Li, Up, Ui = analysis.pattern()
    _kernels(dtype)["sweep"](analysis.indptr, analysis.indices, np.ascontiguousarray(pencil.g_data, float),
                             np.ascontiguousarray(pencil.c_data, float),
                             np.ascontiguousarray(s_values, dtype=dtype),
                             np.ascontiguousarray(rhs, dtype=dtype), _int64(checked), REFACTOR_THRESHOLD,
                             analysis.q, pinv, Lp, Li, lower, Up, Ui, upper, diagonal, out, status,
                             conditions, 1 if trans == "T" else 0)
    return out, status, conditions


def condition_estimate(factors: Factors | KernelFactors) -> float:
    """1-norm condition estimate of the row- and column-equilibrated matrix, from its LU factors.

    ``kappa_1 = ||D_r A D_c||_1 ||(D_r A D_c)^-1||_1`` with ``D_r``, ``D_c`` the max-abs
    equilibration of :func:`circuitlab.analysis.linear._equilibrated`; the norm of the
    inverse is Hager's estimate (:func:`_one_norm_estimate`, about five solves) through
    the existing factors, ``D_c^-1 A^-1 D_r^-1``.

    Parameters
    ----------
    factors
        The LU factors of the matrix (from :func:`factor`).

    Returns
    -------
    float
        The estimate; ``inf`` when the solves overflow.
    """
    matrix = factors.matrix
    n = matrix.shape[0]
    if n == 0:
        return 0.0
    if isinstance(factors, KernelFactors):
        dtype = factors.diagonal.dtype
        a = factors.analysis
        work = [np.empty(n, dtype) for _ in range(5)]
        return float(_kernels(dtype)["condition"](
            a.indptr, a.indices, np.ascontiguousarray(matrix.data, dtype=dtype), a.pinv, a.q,
            a.lower_pointers, a.lower_rows, factors.lower, a.upper_pointers, a.upper_rows, factors.upper,
            factors.diagonal, *work, np.empty(n), np.empty(n)))
    magnitude = np.abs(matrix.data)
    row_of = matrix.indices
    counts = np.diff(matrix.indptr)
    column_of = np.repeat(np.arange(n), counts)
    rows = np.zeros(n)
    np.maximum.at(rows, row_of, magnitude)
    rows[rows == 0] = 1.0
    scaled = magnitude / rows[row_of]
    columns = np.zeros(n)
    np.maximum.at(columns, column_of, scaled)
    columns[columns == 0] = 1.0
    sums = np.zeros(n)
    np.add.at(sums, column_of, scaled / columns[column_of])
    norm = float(sums.max())
    if norm == 0:
        return math.inf
    dtype = np.result_type(matrix.dtype, float)

    def inverse(x: np.ndarray) -> np.ndarray:
        return columns * factors.solve(rows * x)

    def adjoint(x: np.ndarray) -> np.ndarray:
        return rows * factors.solve(columns * x, trans="H")

    with np.errstate(all="ignore"):
        estimate = _one_norm_estimate(inverse, adjoint, n, dtype)
    if not math.isfinite(estimate):
        return math.inf
    return norm * estimate


def _one_norm_estimate(apply: Callable[[np.ndarray], np.ndarray],
                       adjoint: Callable[[np.ndarray], np.ndarray], n: int, dtype: Any,
                       iterations: int = 5) -> float:
    """Hager's 1-norm estimate of an operator (LAPACK ``xLACON``, with Higham's extra vector).

    A lower bound, almost always within a factor 3 of the norm, from about four products
    with the operator and its adjoint (here: LU solves).  scipy's ``onenormest`` computes
    the same kind of bound but compares its block vectors in O(n^2) per iteration, which
    dominated large sweeps.
    """
    x = np.full(n, 1.0 / n, dtype=dtype)
    y = apply(x)
    estimate = float(np.abs(y).sum())
    previous_index = -1
    for _ in range(iterations):
        magnitude = np.abs(y)
        sign = np.where(magnitude > 0, y / np.where(magnitude > 0, magnitude, 1.0), 1.0).astype(dtype)
        z = adjoint(sign)
        index = int(np.argmax(np.abs(z)))
        if index == previous_index:
            break
        x = np.zeros(n, dtype=dtype)
        x[index] = 1.0
        y = apply(x)
        new = float(np.abs(y).sum())
        if not new > estimate:
            break
        estimate, previous_index = new, index
    # Higham's alternating vector catches the cases the iteration misses
    alternating = ((-1.0) ** np.arange(n)) * (1.0 + np.arange(n) / max(n - 1, 1))
    extra = 2.0 * float(np.abs(apply(alternating.astype(dtype))).sum()) / (3.0 * n)
    return max(estimate, extra)


def factor_memory(matrix: Any) -> float:
    """Bytes the sparse LU of ``matrix`` is estimated to take, from its pattern alone (O(nonzeros)).

    Parameters
    ----------
    matrix
        A square sparse matrix.

    Examples
    --------
    >>> import scipy.sparse
    >>> tridiagonal = scipy.sparse.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(100, 100), format="csc")
    >>> factor_memory(tridiagonal)  # no fill: 298 entries of 24 bytes
    7152.0
    """
    return _BYTES_PER_FACTOR_ENTRY * max(envelope_fill(matrix), float(matrix.nnz))


def envelope_fill(matrix: Any) -> float:
    """:func:`pattern_fill` of the stored entries of a sparse matrix."""
    if isinstance(matrix, CscMatrix):
        return pattern_fill(matrix.indices, matrix.column_of_entries(), matrix.shape[0])
    coo = matrix.tocoo()
    return pattern_fill(coo.row, coo.col, matrix.shape[0])


def pattern_fill(rows: np.ndarray, columns: np.ndarray, size: int) -> float:
    """Entries of ``L + U`` for the pattern of ``(rows, columns)``: an upper bound for one explicit
    ordering, from numpy alone in O(nonzeros log n).

    The pattern is symmetrized (``|A| + |A|^T``).  Rows with more than ``max(16, 10 sqrt(n))``
    neighbours (a supply rail, as AMD calls them dense) are ordered last and counted whole, a
    full row of ``L`` and column of ``U`` each (``2 n``).  The others are ordered by their
    smallest neighbour (ties by index), which puts each branch-current row of MNA next to its
    nodes and keeps chains and blocks banded.  LU without pivoting in that order stays inside the
    envelope (profile) of the ordered pattern, since eliminating a row fills only between later
    neighbours, which lie inside the envelope already; so ``2 sum(widths) + n`` bounds its
    factors.  The factorization used (COLAMD, threshold pivoting) usually fills less: the bound
    is an estimate of the memory, not of that factorization.

    Parameters
    ----------
    rows, columns
        Indices of the stored entries (repeats allowed).
    size
        Order ``n`` of the matrix.

    Examples
    --------
    >>> path = np.arange(99)
    >>> pattern_fill(np.r_[path, path + 1], np.r_[path + 1, path], 100)  # tridiagonal: no fill
    298.0
    """
    n = int(size)
    if n == 0:
        return 0.0
    position, count, (low, high) = _envelope_order(rows, columns, n)
    a, b = position[low], position[high]
    first = np.arange(n)
    np.minimum.at(first, np.maximum(a, b), np.minimum(a, b))
    sparse_rows = n - count
    widths = float((np.arange(sparse_rows) - first[:sparse_rows]).sum()) if sparse_rows else 0.0
    # lower envelope (L) plus its mirror (U) plus the diagonal, and the dense rows and columns whole
    return 2.0 * widths + sparse_rows + 2.0 * count * n


def _envelope_order(rows: np.ndarray, columns: np.ndarray, n: int) -> tuple[np.ndarray, int, tuple]:
    """The ordering of :func:`pattern_fill`: the position of each row, how many dense rows come
    last, and the off-diagonal pairs ``(low, high)`` between the other rows (each pair once)."""
    rows = np.asarray(rows, dtype=np.int64)
    columns = np.asarray(columns, dtype=np.int64)
    apart = rows != columns
    rows, columns = rows[apart], columns[apart]
    pairs = sorted_unique(np.minimum(rows, columns) * n + np.maximum(rows, columns))
    low, high = pairs // n, pairs % n
    degree = np.bincount(low, minlength=n) + np.bincount(high, minlength=n)
    dense = degree > max(16.0, 10.0 * math.sqrt(n))
    kept = ~(dense[low] | dense[high])
    low, high = low[kept], high[kept]
    key = np.arange(n)
    np.minimum.at(key, high, low)  # the smallest neighbour (or the row itself)
    key[dense] = n  # dense rows last
    order = np.lexsort((np.arange(n), key))
    position = np.empty(n, dtype=np.int64)
    position[order] = np.arange(n)
    return position, int(dense.sum()), (low, high)
