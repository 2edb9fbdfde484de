"""One MNA matrix solved by dense LU, or by sparse LU (SuperLU) when it is large and sparse.

The Newton steps of :mod:`circuitlab.analysis.nonlinear` and the large stacks of
:mod:`circuitlab.analysis.linear` share this choice.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SPARSE_FROM", "solve_dense_or_sparse"]

#: Above this many unknowns a Newton step factors the Jacobian as a sparse matrix: MNA
#: matrices have a few entries per row, so a dense LU (n^3) is wasted work there.
SPARSE_FROM = 250


def solve_dense_or_sparse(matrix: Any, rhs: np.ndarray, *, key: int | None = None) -> np.ndarray:
    """``matrix^-1 rhs`` by SuperLU for sparse matrices (and dense ones of :data:`SPARSE_FROM` unknowns
    or more with <= 5 % non-zeros), else by dense LU.

    Parameters
    ----------
    matrix, rhs
        Square system matrix (numpy, real or complex, or scipy.sparse); right-hand side(s).
    key
        Sparsity pattern of a scipy.sparse ``matrix``, whose column ordering is reused (None: none).

    Raises
    ------
    numpy.linalg.LinAlgError
        For an exactly singular matrix, whichever factorization found it.
    """
    from circuitlab.analysis.sparse import factor, is_sparse

    if is_sparse(matrix):
        return factor(matrix, key).solve(np.asarray(rhs, dtype=float))
    n = matrix.shape[-1]
    if n < SPARSE_FROM or np.count_nonzero(matrix) > 0.05 * n * n:
        return np.linalg.solve(matrix, rhs)
    import scipy.sparse
    import scipy.sparse.linalg

    try:
        factors = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(matrix))
    except RuntimeError as error:  # "Factor is exactly singular"
        raise np.linalg.LinAlgError(str(error)) from None
    return factors.solve(np.asarray(rhs, dtype=np.result_type(matrix.dtype, rhs.dtype)))
