"""Connected components of an MNA system and block-diagonal solves over them.

A board of independent channels (each channel tied to the others only through ground) has MNA
equations that are block diagonal once the unknowns are grouped by channel.  Three analyses use
that, each exactly equivalent to solving the whole system:

* DC (:func:`circuitlab.analysis.nonlinear.solve_dc`, from
  :data:`~circuitlab.analysis.nonlinear.REPLICAS_FROM` unknowns): components that are bit for
  bit the same (``G`` block, sources, start, held values, devices and their parameters) get
  the same Newton iterates, so one copy of each is solved and its solution copied; if that
  solve fails, the whole system is solved, so any error names its own unknowns and elements.
* Newton on a system of distinct small components factors the Jacobian block by block, one
  batched LAPACK call per block size, instead of one sparse LU of the whole board
  (``build_system(..., split=True)`` keeps ``G`` as its stamps, :class:`CooMatrix`).
* AC (:func:`circuitlab.analysis.ac.ac_analysis`): ``V(node)`` reads only the components that
  hold the output, so only those are assembled (a linearized circuit, its components found
  from its DC system) or solved (a linear one up to ``SPLIT_UP_TO`` unknowns, whose other
  components are solved once at the first frequency so that a singular one is still reported).

None of this changes an answer beyond rounding; it spares a board the import of scipy.sparse
and the factorization of a matrix many times the size of a channel.
"""

from __future__ import annotations

import numpy as np

from circuitlab.analysis.csc import renumbered, sorted_unique
from circuitlab.data_classes import dataclass

__all__ = ["Blocks", "CooMatrix"]


@dataclass(frozen=True, eq=False)
class Blocks:
    """The unknowns of a block-diagonal system grouped by component, components of one size together.

    Attributes
    ----------
    size
        Number of unknowns ``n``.
    groups
        One index array of shape ``(count, m)`` per component size ``m``: row ``i`` lists the
        unknowns of one component in increasing order.
    """

    size: int
    groups: tuple[np.ndarray, ...]

    @classmethod
    def from_labels(cls, labels: np.ndarray, unknowns: np.ndarray | None = None) -> Blocks:
        """The grouping of the unknowns by their component labels.

        Parameters
        ----------
        labels
            Component label of every unknown (:func:`~circuitlab.netlist.flatten.component_labels`).
        unknowns
            Only these unknowns (increasing; whole components), still numbered as in ``labels``.

        Examples
        --------
        >>> [g.tolist() for g in Blocks.from_labels(np.array([0, 1, 0, 1, 4])).groups]
        [[[4]], [[0, 2], [1, 3]]]
        """
        labels = np.asarray(labels)
        size = int(labels.size)
        if unknowns is not None:
            labels = labels[unknowns]
        _, inverse, counts = np.unique(labels, return_inverse=True, return_counts=True)
        order = np.argsort(inverse.ravel(), kind="stable")  # by component, unknowns ascending within one
        if unknowns is not None:
            order = np.asarray(unknowns)[order]
        starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
        groups = []
        for m in sorted_unique(counts):  # numpy's plain unique would import numpy.ma (~20 ms)
            which = np.flatnonzero(counts == m)
            groups.append(order[starts[which][:, None] + np.arange(m)])
        return cls(size=size, groups=tuple(groups))

    @property
    def largest(self) -> int:
        """Unknowns of the largest component (0 for an empty system)."""
        return max((int(g.shape[1]) for g in self.groups), default=0)

    @property
    def count(self) -> int:
        """Number of components."""
        return sum(int(g.shape[0]) for g in self.groups)

    def gather(self, matrix: np.ndarray) -> list[np.ndarray]:
        """The diagonal blocks of a dense ``(..., n, n)`` matrix: one ``(..., count, m, m)`` array per group.

        Parameters
        ----------
        matrix
            Dense matrix (or stack of matrices) over all unknowns.

        Examples
        --------
        >>> blocks = Blocks.from_labels(np.array([0, 1, 0]))
        >>> [b.tolist() for b in blocks.gather(np.arange(9.0).reshape(3, 3))]
        [[[[4.0]]], [[[0.0, 2.0], [6.0, 8.0]]]]
        """
        return [matrix[..., index[:, :, None], index[:, None, :]] for index in self.groups]

    def solve(self, blocks: list[np.ndarray], rhs: np.ndarray) -> np.ndarray:
        """``x`` with ``blocks x = rhs``, block by block (``numpy.linalg.LinAlgError`` if one is singular).

        Parameters
        ----------
        blocks
            As :meth:`gather` returns them, with the same leading shape as ``rhs``.
        rhs
            Right-hand sides, shape ``(..., n)``.

        Examples
        --------
        >>> blocks = Blocks.from_labels(np.array([0, 1, 0]))
        >>> blocks.solve(blocks.gather(np.diag([1.0, 2.0, 4.0])), np.ones(3)).tolist()
        [1.0, 0.5, 0.25]
        """
        dtype = np.result_type(rhs.dtype, *(block.dtype for block in blocks))
        x = np.zeros(rhs.shape, dtype=dtype)
        for index, block in zip(self.groups, blocks):
            x[..., index] = np.linalg.solve(block, rhs[..., index][..., None])[..., 0]
        return x


@dataclass(frozen=True, eq=False)
class CooMatrix:
    """A square matrix kept as its stamps (COO triplets, duplicates not summed), without scipy.

    What the DC solver needs of a board's ``G`` when it is factored block by block: products
    with vectors, its diagonal blocks, the part on a subset of unknowns and, for error
    messages, the dense matrix.  Duplicates are summed in the order they were stamped, as a
    dense stamper's ``+=`` does.

    Attributes
    ----------
    size
        Number of rows and columns ``n``.
    rows, columns, values
        The entries (int64, int64, float64 arrays of one length).
    """

    size: int
    rows: np.ndarray
    columns: np.ndarray
    values: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """``(n, n)``."""
        return (self.size, self.size)

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        """The product with a vector of shape ``(n,)``."""
        return np.bincount(self.rows, weights=self.values * x[self.columns], minlength=self.size)

    def toarray(self) -> np.ndarray:
        """The dense ``(n, n)`` matrix."""
        n = self.size
        return np.bincount(self.rows * n + self.columns, weights=self.values,
                           minlength=n * n).reshape(n, n)

    def plus_diagonal(self, diagonal: np.ndarray) -> CooMatrix:
        """This matrix plus ``diag(diagonal)`` (entries appended where ``diagonal`` is nonzero).

        Parameters
        ----------
        diagonal
            Shape ``(n,)``.

        Examples
        --------
        >>> one = CooMatrix(2, np.array([0]), np.array([1]), np.array([3.0]))
        >>> one.plus_diagonal(np.array([0.0, 2.0])).toarray().tolist()
        [[0.0, 3.0], [0.0, 2.0]]
        """
        at = np.flatnonzero(diagonal)
        return CooMatrix(self.size, np.concatenate([self.rows, at]), np.concatenate([self.columns, at]),
                         np.concatenate([self.values, diagonal[at]]))

    def submatrix(self, keep: np.ndarray) -> CooMatrix:
        """The rows and columns ``keep`` (increasing unknown indices), renumbered from 0.

        Parameters
        ----------
        keep
            Unknowns kept; entries coupling them to the others are dropped.

        Examples
        --------
        >>> full = CooMatrix(3, np.array([0, 1, 2]), np.array([0, 2, 2]), np.array([1.0, 2.0, 3.0]))
        >>> full.submatrix(np.array([1, 2])).toarray().tolist()
        [[0.0, 2.0], [0.0, 3.0]]
        """
        rows, columns, inside = renumbered(self.size, keep, self.rows, self.columns)
        return CooMatrix(int(keep.size), rows, columns, self.values[inside])

    def blocks(self, index: np.ndarray) -> np.ndarray:
        """The diagonal blocks on the components ``index`` (shape ``(count, m)``): ``(count, m, m)``.

        Parameters
        ----------
        index
            One row of unknowns per component (a group of :class:`Blocks`).
        """
        count, m = index.shape
        slot = np.full(self.size, -1, dtype=np.int64)
        local = np.zeros(self.size, dtype=np.int64)
        slot[index] = np.arange(count)[:, None]
        local[index] = np.arange(m)[None, :]
        inside = (slot[self.rows] >= 0) & (slot[self.rows] == slot[self.columns])
        rows, columns = self.rows[inside], self.columns[inside]
        at = (slot[rows] * m + local[rows]) * m + local[columns]
        return np.bincount(at, weights=self.values[inside], minlength=count * m * m).reshape(count, m, m)
