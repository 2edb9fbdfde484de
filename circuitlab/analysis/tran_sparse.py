"""Host side of the transient kernel's sparse strategy: sparse LU factors of ``A = G + a0 C``.

Above :data:`SPARSE_FROM` unknowns the time loop (:data:`circuitlab.analysis.tran_kernel.run_sparse`)
solves ``A x = b`` per step with sparse triangular solves instead of keeping dense
projections of ``A^-1`` (``r^2`` memory and work per step, ``r`` the dynamic unknowns).
The loop asks the host (``STATUS.FACTOR``) for factors of each new integration coefficient
``a0``: docs/analysis.md, "Transient: the sparse strategy".
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["SPARSE_FROM", "SparseFactors", "sparse_bytes", "dense_bytes", "is_sparse"]

#: Unknowns from which the transient takes the sparse strategy.  Measured on RC ladders
#: (5 ms at 1 us, about 5,000 steps and 20 factorizations; kernel seconds, dense / sparse):
#: 22 unknowns 0.007 / 0.060, 42: 0.027 / 0.071, 62: 0.024 / 0.031, 82: 0.070 / 0.039,
#: 162: 0.189 / 0.091 -- the dense kernel's per-step ``O(r^2)`` overtakes the sparse
#: solves plus the host's SuperLU calls between 60 and 80 unknowns.  The slip stage
#: (12 unknowns) and slip chain (16) keep the dense kernel.
SPARSE_FROM = 80

#: fill of SuperLU's factors assumed before the first factorization, per nonzero of ``A``
_FILL_GUESS = 4.0


def is_sparse(matrix: Any) -> bool:
    """True for a sparse matrix, CSC of our own or scipy's (without importing scipy).

    Parameters
    ----------
    matrix
        A dense array, a :class:`~circuitlab.analysis.csc.CscMatrix` or a scipy.sparse matrix.

    Examples
    --------
    >>> import scipy.sparse
    >>> is_sparse(scipy.sparse.eye(2, format="csc")), is_sparse(np.eye(2))
    (True, False)
    """
    return hasattr(matrix, "tocsc")


def sparse_bytes(n: int, nonzeros: int, dynamic: int, controls: int, outputs: int, saved: int,
                 slots: int) -> float:
    """Bytes the sparse strategy keeps: factors per slot (fill guessed) and ``A^-1 N`` projections.

    Parameters
    ----------
    n
        Unknowns.
    nonzeros
        Nonzeros of ``G + C``.
    dynamic, controls, outputs, saved
        Dynamic unknowns ``r``, device controls ``P``, device outputs ``Q``, saved signals.
    slots
        Factorization cache slots.

    Returns
    -------
    float

    Examples
    --------
    >>> sparse_bytes(20_003, 80_000, 20_000, 0, 0, 1, 12) / 2**20  # doctest: +ELLIPSIS
    52.4...
    """
    # the projections of Z = A^-1 N are dense (r + P + saved) x Q per slot, plus the loop's
    # patterns of their nonzeros (int64, (r + P) x Q): boards with many devices grow here
    per_slot = (_FILL_GUESS * nonzeros * 12.0 + n * 8.0 * 4
                + (2 * dynamic + 2 * controls + saved) * outputs * 8.0)
    return slots * per_slot + n * outputs * 8.0 + 8.0 * n * 8


def dense_bytes(n: int, sources: int, dynamic: int, controls: int, outputs: int, saved: int,
                slots: int) -> float:
    """Bytes the dense strategy keeps: ``A``'s LU while factoring and the projections per slot.

    Parameters
    ----------
    n, sources, dynamic, controls, outputs, saved
        Unknowns, sources, dynamic unknowns, device controls, device outputs, saved signals.
    slots
        Factorization cache slots.

    Returns
    -------
    float

    Examples
    --------
    >>> dense_bytes(2_003, 1, 2_000, 0, 0, 1, 12) / 2**20  # doctest: +ELLIPSIS
    397.1...
    """
    width = sources + dynamic + outputs
    return 8.0 * (slots * ((dynamic + controls + saved) * width + (dynamic + controls) * outputs) + n * n)


class SparseFactors:
    """LU factors of ``A = G + a0 C`` per cache slot, as the arrays the kernel reads.

    The compiled LU of :mod:`circuitlab.analysis.sparse` factors the first ``a0`` (minimum-degree
    column order, partial pivoting) and refactors the later ones on those pivots; SuperLU
    factors them where the compiled kernels are not at hand.

    Parameters
    ----------
    G, C
        The linear MNA matrices (dense arrays, :class:`~circuitlab.analysis.csc.CscMatrix` or
        scipy.sparse), ``n x n``.
    N
        Device output injections, ``n x Q`` (dense).
    dyn, plus, minus, outs
        Dynamic unknowns, control pairs (``-1`` ground) and saved unknowns.
    slots
        Number of cache slots (the kernel's ``c_key`` length).
    """

    def __init__(self, G: Any, C: Any, N: np.ndarray, dyn: np.ndarray, plus: np.ndarray,
                 minus: np.ndarray, outs: np.ndarray, slots: int) -> None:
        from circuitlab.analysis.csc import as_csc
        from circuitlab.analysis.sparse import Pencil

        self.G = as_csc(G)
        self.C = as_csc(C)
        self.pencil = Pencil(self.G, self.C)
        self.N = N
        self.dyn, self.plus, self.minus, self.outs = dyn, plus, minus, outs
        n = self.G.shape[0]
        self.n = n
        self.Lp = np.zeros((slots, n + 1), dtype=np.int64)
        self.Up = np.zeros((slots, n + 1), dtype=np.int64)
        self.Ud = np.ones((slots, n))
        self.perm_r = np.zeros((slots, n), dtype=np.int64)
        self.perm_c = np.zeros((slots, n), dtype=np.int64)
        self._lower: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * slots
        self._upper: list[tuple[np.ndarray, np.ndarray, np.ndarray] | None] = [None] * slots
        self.Li = np.zeros(0, dtype=np.int64)
        self.Lv = np.zeros(0)
        self.Ui = np.zeros(0, dtype=np.int64)
        self.Uv = np.zeros(0)
        self.factor_nonzeros = 0

    @property
    def nonzeros(self) -> int:
        """Nonzeros of ``G + C`` (for :func:`sparse_bytes`)."""
        return self.pencil.nnz

    def arrays(self) -> tuple[np.ndarray, ...]:
        """``Lp, Li, Lv, Up, Ui, Uv, Ud, perm_r, perm_c`` (numpy arrays): the kernel's first nine arguments."""
        return (self.Lp, self.Li, self.Lv, self.Up, self.Ui, self.Uv, self.Ud, self.perm_r,
                self.perm_c)

    def factor(self, slot: int, a0: float, c_key: np.ndarray, c_s: np.ndarray, c_yz: np.ndarray,
               c_zo: np.ndarray) -> bool:
        """Factor ``G + a0 C`` into ``slot`` and store its ``A^-1 N`` projections.

        Parameters
        ----------
        slot
            Cache slot the kernel asked for (``istate[I.FACTOR_SLOT]``).
        a0
            Integration coefficient of the step (``fstate[F.FACTOR_A0]``).
        c_key, c_s, c_yz, c_zo
            The kernel's slot keys and projections of ``Z = A^-1 N`` on the controls,
            the dynamic unknowns and the saved outputs; written for ``slot``.

        Returns
        -------
        bool
            False when ``A`` is singular (``c_key[slot]`` is then -1).
        """
        from circuitlab.analysis import sparse as sparse_mna

        # the compiled LU: ordered once, then refactored on its pivots for every new a0; SuperLU
        # where it gives way (no kernels, a pattern that fills heavily, a singular matrix)
        factors = sparse_mna.kernel_factors(self.pencil.matrix(float(a0)), self.pencil.key)
        if factors is not None:
            analysis = factors.analysis
            lower = (analysis.lower_pointers, analysis.lower_rows, factors.lower)
            upper = (analysis.upper_pointers, analysis.upper_rows, factors.upper)
            diagonal = factors.diagonal
            perm_r = analysis.pinv
            perm_c = np.empty_like(analysis.q)
            perm_c[analysis.q] = np.arange(analysis.q.size)
            solve = factors.solve
        else:
            found = self._superlu(a0)
            if found is None:
                c_key[slot] = -1.0
                return False
            lower, upper, diagonal, perm_r, perm_c, solve = found
        if not (np.all(np.isfinite(diagonal)) and np.all(diagonal != 0.0)):
            c_key[slot] = -1.0
            return False
        from circuitlab.budgets import require_memory

        self._lower[slot] = lower
        self._upper[slot] = upper
        self.Ud[slot] = diagonal
        self.perm_r[slot] = perm_r
        self.perm_c[slot] = perm_c
        total = sum(part[2].size for part in self._lower + self._upper if part is not None)
        require_memory(12.0 * total, f"the sparse LU factors of the transient matrix ({total} nonzeros "
                       f"in {sum(p is not None for p in self._lower)} factorizations)")
        self.factor_nonzeros = total
        self.Lp, self.Li, self.Lv = self._concatenate(self._lower, self.Lp)
        self.Up, self.Ui, self.Uv = self._concatenate(self._upper, self.Up)
        if self.N.shape[1]:
            Z = solve(np.asfortranarray(self.N))
            c_yz[slot] = Z[self.dyn]
            c_zo[slot] = Z[self.outs]
            projected = np.zeros((self.plus.size, Z.shape[1]))
            for j, (p, m) in enumerate(zip(self.plus, self.minus)):
                if p >= 0:
                    projected[j] += Z[p]
                if m >= 0:
                    projected[j] -= Z[m]
            c_s[slot] = projected
        c_key[slot] = a0
        return True

    def _superlu(self, a0: float) -> tuple | None:
        """SuperLU's factors of ``G + a0 C`` as ``(lower, upper, diagonal, perm_r, perm_c, solve)``
        (None when singular): the path without the compiled kernels."""
        import scipy.sparse
        import scipy.sparse.linalg

        A = (self.G.to_scipy() + a0 * self.C.to_scipy()).tocsc()
        try:
            lu = scipy.sparse.linalg.splu(A, permc_spec="COLAMD")
        except RuntimeError:  # "Factor is exactly singular"
            return None
        lower = scipy.sparse.tril(lu.L, -1, format="csc")
        upper_full = lu.U.tocsc()
        upper = scipy.sparse.triu(upper_full, 1, format="csc")
        return ((lower.indptr, lower.indices, lower.data), (upper.indptr, upper.indices, upper.data),
                upper_full.diagonal(), lu.perm_r, lu.perm_c, lu.solve)

    def _concatenate(self, parts, pointers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every slot's CSC arrays end to end; ``pointers[slot]`` offset to its part."""
        pointers = pointers.copy()
        offset = 0
        indices, values = [], []
        for slot, part in enumerate(parts):
            if part is None:
                pointers[slot] = offset
                continue
            indptr, index, value = part
            pointers[slot] = indptr + offset
            indices.append(index)
            values.append(value)
            offset += value.size
        if not indices:
            return pointers, np.zeros(0, dtype=np.int64), np.zeros(0)
        return (pointers, np.ascontiguousarray(np.concatenate(indices), dtype=np.int64),
                np.ascontiguousarray(np.concatenate(values), dtype=float))
