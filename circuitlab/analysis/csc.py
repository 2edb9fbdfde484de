"""A compressed-sparse-column matrix of numpy arrays: the sparse MNA matrices without scipy.

The sparse path of the linear analyses assembles ``G`` and ``C``, orders, factors and solves
them with numpy and the compiled kernels (:mod:`circuitlab.analysis.sparse_kernel`); importing
``scipy.sparse`` costs a process more (about 0.2 s) than a whole AC sweep of a 2,000-section
ladder.  :class:`CscMatrix` holds such a matrix in canonical form (indices sorted within each
column, no repeats) and offers what those analyses use: its arrays, products with vectors,
the transpose, the dense matrix for messages, and :meth:`CscMatrix.to_scipy` for the code
paths that need scipy (the SuperLU fallback, the location of a singular block).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["CscMatrix", "from_triplets", "as_csc"]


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
        A :class:`CscMatrix` or any scipy.sparse matrix (copied when not canonical CSC).
    """
    if isinstance(matrix, CscMatrix):
        return matrix
    matrix = matrix.tocsc()
    if not matrix.has_canonical_format:
        matrix = matrix.copy()
        matrix.sum_duplicates()
    return CscMatrix(matrix.shape[0], np.asarray(matrix.indptr, dtype=np.int64), matrix.indices, matrix.data)
