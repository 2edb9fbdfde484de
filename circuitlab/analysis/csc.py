"""A compressed-sparse-column matrix of numpy arrays: the sparse MNA matrices without scipy.

The sparse path of the analyses (linear ones, the Newton solves, the transient's sparse
strategy) assembles ``G`` and ``C``, orders, factors and solves them with numpy and the
compiled kernels (:mod:`circuitlab.analysis.sparse_kernel`); importing ``scipy.sparse`` costs
a process more (about 0.2 s) than a whole AC sweep of a 2,000-section ladder.
:class:`CscMatrix` holds such a matrix in canonical form (indices sorted within each column,
no repeats) and offers what those analyses use: its arrays, products with vectors, sums,
sub-matrices, the transpose, the dense matrix for messages, and :meth:`CscMatrix.to_scipy`
for the code paths that need scipy (SuperLU, the location of a singular block).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass

__all__ = ["CscMatrix", "from_triplets", "from_dense", "as_csc", "column_arrays", "renumbered",
           "sorted_unique"]


@dataclass(frozen=True, eq=False)
class CscMatrix:
    """A square matrix in canonical CSC form.

    Attributes
    ----------
    size
        Number of rows and columns ``n``.
    indptr, indices, data
        Column pointers (``n + 1``), row indices and values of the stored entries (explicit
        zeros kept: they are part of the pattern).
    """

    size: int
    indptr: np.ndarray
    indices: np.ndarray
    data: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, n)``."""
        return (self.size, self.size)

    @property
    def nnz(self) -> int:
        """Number of stored entries."""
        return int(self.indices.size)

    @property
    def dtype(self) -> np.dtype:
        """Type of the values."""
        return self.data.dtype

    def tocsc(self) -> CscMatrix:
        """This matrix (already CSC)."""
        return self

    def sum_duplicates(self) -> None:
        """Nothing to do: the form is canonical."""

    def column_of_entries(self) -> np.ndarray:
        """The column of every stored entry (int64, in storage order)."""
        return np.repeat(np.arange(self.size, dtype=np.int64), np.diff(self.indptr))

    def copy(self) -> CscMatrix:
        """A copy with its own value array (the pattern arrays are shared: they are never written)."""
        return CscMatrix(self.size, self.indptr, self.indices, self.data.copy())

    def with_data(self, data: np.ndarray) -> CscMatrix:
        """The same pattern with other values (``data`` of length :attr:`nnz`)."""
        return CscMatrix(self.size, self.indptr, self.indices, data)

    def submatrix(self, keep: np.ndarray) -> CscMatrix:
        """The rows and columns ``keep`` (increasing unknown indices), renumbered from 0.

        Parameters
        ----------
        keep
            Unknowns kept; entries coupling them to the others are dropped.

        Examples
        --------
        >>> full = from_dense(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 2.0], [0.0, 0.0, 3.0]]))
        >>> full.submatrix(np.array([1, 2])).toarray().tolist()
        [[0.0, 2.0], [0.0, 3.0]]
        """
        rows, columns, inside = renumbered(self.size, keep, self.indices, self.column_of_entries())
        return from_triplets(rows, columns, self.data[inside], int(np.size(keep)))

    def nonzero_columns(self) -> np.ndarray:
        """Indices of the columns that hold an entry other than zero (increasing)."""
        return sorted_unique(self.column_of_entries()[self.data != 0])

    def __abs__(self) -> CscMatrix:
        return self.with_data(np.abs(self.data))

    def __add__(self, other: CscMatrix) -> CscMatrix:
        """The sum with a matrix of the same order (on the union of the patterns)."""
        other = as_csc(other)
        return from_triplets(np.concatenate([self.indices, other.indices]),
                             np.concatenate([self.column_of_entries(), other.column_of_entries()]),
                             np.concatenate([self.data, other.data]), self.size)

    def __mul__(self, scalar: complex) -> CscMatrix:
        """The matrix times a number."""
        return self.with_data(self.data * scalar)

    __rmul__ = __mul__

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        """The product with a vector ``(n,)`` or a matrix ``(n, k)``."""
        x = np.asarray(x)
        if x.ndim > 1:
            products = self.data.reshape((-1,) + (1,) * (x.ndim - 1)) * x[self.column_of_entries()]
            out = np.zeros((self.size,) + x.shape[1:], dtype=products.dtype)
            np.add.at(out, self.indices, products)
            return out
        products = self.data * x[self.column_of_entries()]
        if np.iscomplexobj(products):
            return (np.bincount(self.indices, weights=products.real, minlength=self.size)
                    + 1j * np.bincount(self.indices, weights=products.imag, minlength=self.size))
        return np.bincount(self.indices, weights=products, minlength=self.size)

    @property
    def T(self) -> CscMatrix:  # noqa: N802 - the name numpy and scipy give the transpose
        """The transpose."""
        return from_triplets(self.column_of_entries(), self.indices.astype(np.int64), self.data, self.size)

    def toarray(self) -> np.ndarray:
        """The dense ``(n, n)`` matrix."""
        dense = np.zeros(self.shape, dtype=self.dtype)
        dense[self.indices, self.column_of_entries()] = self.data
        return dense

    def to_scipy(self) -> Any:
        """The same matrix as a ``scipy.sparse.csc_matrix`` (imports scipy.sparse)."""
        import scipy.sparse

        matrix = scipy.sparse.csc_matrix((self.data, self.indices, self.indptr), shape=self.shape)
        matrix.has_sorted_indices = True
        matrix.has_canonical_format = True
        return matrix


def from_triplets(rows: np.ndarray, columns: np.ndarray, values: np.ndarray, size: int) -> CscMatrix:
    """The CSC matrix of COO triplets, repeated entries summed (explicit zeros kept).

    Parameters
    ----------
    rows, columns, values
        The entries; ``rows`` and ``columns`` in ``[0, size)``.
    size
        Order ``n``.

    Examples
    --------
    >>> m = from_triplets(np.array([1, 0, 1]), np.array([0, 0, 0]), np.array([2.0, 1.0, 3.0]), 2)
    >>> m.indptr.tolist(), m.indices.tolist(), m.data.tolist()
    ([0, 2, 2], [0, 1], [1.0, 5.0])
    """
    rows = np.asarray(rows, dtype=np.int64)
    columns = np.asarray(columns, dtype=np.int64)
    values = np.asarray(values)
    keys = columns * size + rows
    order = np.argsort(keys, kind="stable")  # repeats summed in the order they were stamped
    keys = keys[order]
    first = np.ones(keys.size, dtype=bool)
    np.not_equal(keys[1:], keys[:-1], out=first[1:])
    starts = np.flatnonzero(first)
    data = np.add.reduceat(values[order], starts) if keys.size else values[:0].copy()
    unique = keys[starts]
    indptr = np.zeros(size + 1, dtype=np.int64)
    if size:
        np.cumsum(np.bincount(unique // size, minlength=size), out=indptr[1:])
    return CscMatrix(int(size), indptr, (unique % size).astype(np.int32), data)


def as_csc(matrix: Any) -> CscMatrix:
    """A :class:`CscMatrix` of ``matrix``: itself, or a scipy.sparse matrix in canonical form.

    Parameters
    ----------
    matrix
        A :class:`CscMatrix`, a square dense array or any scipy.sparse matrix (copied when
        not canonical CSC).
    """
    if isinstance(matrix, CscMatrix):
        return matrix
    if isinstance(matrix, np.ndarray):
        return from_dense(matrix)
    matrix = matrix.tocsc()
    if not matrix.has_canonical_format:
        matrix = matrix.copy()
        matrix.sum_duplicates()
    return CscMatrix(matrix.shape[0], np.asarray(matrix.indptr, dtype=np.int64), matrix.indices, matrix.data)


def renumbered(size: int, keep: np.ndarray, rows: np.ndarray,
               columns: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The entries ``(rows, columns)`` of an ``size x size`` matrix inside rows and columns ``keep``,
    renumbered from 0: ``(new rows, new columns, mask of the entries kept)``.

    Parameters
    ----------
    size
        Order of the matrix.
    keep
        Unknowns kept, increasing.
    rows, columns
        Positions of the entries.

    Examples
    --------
    >>> renumbered(3, np.array([1, 2]), np.array([0, 1, 2]), np.array([0, 2, 2]))[0].tolist()
    [0, 1]
    """
    new = np.full(size, -1, dtype=np.int64)
    new[np.asarray(keep, dtype=np.int64)] = np.arange(np.size(keep))
    rows, columns = new[rows], new[columns]
    inside = (rows >= 0) & (columns >= 0)
    return rows[inside], columns[inside], inside


def sorted_unique(values: np.ndarray) -> np.ndarray:
    """``numpy.unique`` of an integer array, by one sort.

    numpy 2.4's ``unique`` hashes first, which takes about 30 times as long on the pattern keys
    of a large circuit (130 ms against 4 ms for 160,000 keys), and its plain form imports
    ``numpy.ma`` (about 20 ms of a short command).

    Parameters
    ----------
    values
        Integers, any shape (flattened).

    Examples
    --------
    >>> sorted_unique(np.array([3, 1, 3, 2]))
    array([1, 2, 3])
    """
    ordered = np.sort(np.asarray(values).ravel())
    if ordered.size < 2:
        return ordered
    keep = np.empty(ordered.size, dtype=bool)
    keep[0] = True
    np.not_equal(ordered[1:], ordered[:-1], out=keep[1:])
    return ordered[keep]


def from_dense(array: np.ndarray) -> CscMatrix:
    """The CSC matrix of the nonzero entries of a square dense ``array``.

    Parameters
    ----------
    array
        Shape ``(n, n)``.

    Examples
    --------
    >>> from_dense(np.array([[0.0, 2.0], [1.0, 0.0]])).indices.tolist()
    [1, 0]
    """
    array = np.asarray(array)
    columns, rows = np.nonzero(array.T)  # column by column, rows increasing
    return from_triplets(rows, columns, array[rows, columns], array.shape[0])


def column_arrays(matrix: Any, columns: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(indptr, indices, data)`` (int64, int64, float64) of the CSC form of some columns.

    Parameters
    ----------
    matrix
        A :class:`CscMatrix`, a scipy.sparse matrix or a dense 2-D array (any shape).
    columns
        The columns kept, in this order (None: all).

    Examples
    --------
    >>> indptr, indices, data = column_arrays(np.array([[1.0, 0.0], [2.0, 3.0]]), np.array([1]))
    >>> indptr.tolist(), indices.tolist(), data.tolist()
    ([0, 1], [1], [3.0])
    """
    if isinstance(matrix, np.ndarray) or not hasattr(matrix, "indptr"):
        array = np.asarray(matrix, dtype=float)
        if columns is not None:
            array = array[:, columns]
        column_of, rows = np.nonzero(array.T)
        indptr = np.zeros(array.shape[1] + 1, dtype=np.int64)
        np.cumsum(np.bincount(column_of, minlength=array.shape[1]), out=indptr[1:])
        return indptr, rows.astype(np.int64), np.ascontiguousarray(array[rows, column_of], dtype=float)
    matrix = as_csc(matrix)
    pointers = np.asarray(matrix.indptr, dtype=np.int64)
    if columns is None:
        columns = np.arange(matrix.size)
    columns = np.asarray(columns, dtype=np.int64)
    counts = pointers[columns + 1] - pointers[columns]
    indptr = np.zeros(columns.size + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    gather = np.repeat(pointers[columns] - indptr[:-1], counts) + np.arange(int(indptr[-1]), dtype=np.int64)
    return (indptr, np.ascontiguousarray(matrix.indices[gather], dtype=np.int64),
            np.ascontiguousarray(matrix.data[gather], dtype=float))
