"""Compiled sparse LU with a fixed pattern and pivot sequence (refactorization, in the spirit of KLU).

A family of MNA matrices with one pattern -- ``G + j omega C`` over an AC sweep, the Newton
Jacobians of a DC solve -- is factored once with partial pivoting (:func:`factor`, the
left-looking Gilbert-Peierls LU with a depth-first reach per column, on the columns in a
fill-reducing order given by the caller).  That first factorization fixes the row pivots
and the patterns of ``L`` and ``U``; every later member is refactored numerically on those
patterns (:func:`refactor`), which skips the symbolic work, the pivot search and any memory
allocation.  A refactorization checks every pivot against ``threshold`` times the largest
entry below it in its column (as KLU and ngspice's Sparse do before they reuse a pivot
order) and reports the first column that fails, so the caller can factor that matrix
afresh.  :func:`sweep` refactors and solves all frequencies of an AC sweep in one call;
:func:`condition` is Hager's 1-norm condition estimate of the equilibrated matrix through
the factors.  Arrays are C-contiguous; ``L`` is unit lower triangular without its diagonal,
``U`` strictly upper triangular with its diagonal in ``Ud``, both CSC with row indices in
pivot order (``Pr A Q = L U``: row ``i`` of ``A`` is row ``pinv[i]``, column ``k`` of the
product is column ``q[k]`` of ``A``).
"""

from __future__ import annotations

import circuitlab.analysis.jit_cache  # noqa: F401  (first: numba's cache goes to the user cache folder)
import numba
import numpy as np

__all__ = ["factor", "refactor", "solve", "condition", "sweep", "FACTORED", "SINGULAR", "FULL"]

_jit = numba.njit(cache=True, nogil=True)

#: status of :func:`factor`: done; a column without a nonzero pivot; ``L`` or ``U`` capacity exceeded
FACTORED, SINGULAR, FULL = 0, -1, -2

#: a sweep's solution is refined once unless its componentwise backward error is at most this
#: (twice the double-precision epsilon: LAPACK's xGERFS stops at one epsilon, its rounding of
#: the residual counted here)
REFINED_BACKWARD_ERROR = 2.0 * 2.220446049250313e-16


@_jit
def _reach(column, Ap, Ai, Lp, Li, pinv, mark, generation, xi, pstack):
    """Rows reached from ``A[:, column]`` through the columns of ``L`` factored so far.

    Writes them to ``xi[top:]`` in topological order and returns ``top`` (CSparse's
    ``cs_reach``; ``Li`` still holds original row numbers, ``pinv[i] < 0`` for a row not
    yet pivotal).  The depth-first stack lives in ``xi[:top]``.
    """
    n = pinv.shape[0]
    top = n
    for p in range(Ap[column], Ap[column + 1]):
        start = Ai[p]
        if mark[start] == generation:
            continue
        head = 0
        xi[0] = start
        while head >= 0:
            j = xi[head]
            jnew = pinv[j]
            if mark[j] != generation:
                mark[j] = generation
                pstack[head] = Lp[jnew] if jnew >= 0 else 0
            done = True
            end = Lp[jnew + 1] if jnew >= 0 else 0
            for t in range(pstack[head], end):
                i = Li[t]
                if mark[i] == generation:
                    continue
                pstack[head] = t + 1
                head += 1
                xi[head] = i
                done = False
                break
            if done:
                head -= 1
                top -= 1
                xi[top] = j
    return top


@_jit
def factor(Ap, Ai, Ax, q, tolerance, pinv, Lp, Li, Lx, Up, Ui, Ux, Ud, x, xi, pstack, mark):
    """LU of ``A[:, q]`` with threshold partial pivoting; the pattern and pivots for :func:`refactor`.

    The pivot of column ``k`` is the entry of largest magnitude among the rows not yet
    pivotal, except that the diagonal ``A[q[k], q[k]]`` is kept when it is at least
    ``tolerance`` times that (fewer fill-ins on the symmetric MNA patterns).  Returns
    :data:`FACTORED`, :data:`SINGULAR` (no nonzero pivot in some column) or :data:`FULL`
    (``Li``/``Ui`` too short: call again with more room).  Work arrays: ``x`` (values),
    ``xi`` (``2 n``), ``pstack``, ``mark`` (``n`` integers).
    """
    n = q.shape[0]
    for i in range(n):
        pinv[i] = -1
        mark[i] = -1
        x[i] = 0.0
    lnz = 0
    unz = 0
    Lp[0] = 0
    Up[0] = 0
    for k in range(n):
        column = q[k]
        top = _reach(column, Ap, Ai, Lp, Li, pinv, mark, k, xi, pstack)
        for p in range(Ap[column], Ap[column + 1]):
            x[Ai[p]] = Ax[p]
        for p in range(top, n):
            j = xi[p]
            jnew = pinv[j]
            if jnew < 0:
                continue
            value = x[j]
            for t in range(Lp[jnew], Lp[jnew + 1]):
                x[Li[t]] -= Lx[t] * value
        pivot_row = -1
        largest = -1.0
        for p in range(top, n):
            i = xi[p]
            if pinv[i] < 0:
                magnitude = abs(x[i])
                if magnitude > largest:
                    largest = magnitude
                    pivot_row = i
            else:
                if unz >= Ui.shape[0]:
                    return FULL
                Ui[unz] = pinv[i]
                Ux[unz] = x[i]
                unz += 1
        if pivot_row < 0 or not largest > 0.0 or largest != largest:
            return SINGULAR
        if pinv[column] < 0 and mark[column] == k and abs(x[column]) >= tolerance * largest:
            pivot_row = column
        pivot = x[pivot_row]
        Ud[k] = pivot
        pinv[pivot_row] = k
        Up[k + 1] = unz
        for p in range(top, n):
            i = xi[p]
            if pinv[i] < 0:
                if lnz >= Li.shape[0]:
                    return FULL
                Li[lnz] = i
                Lx[lnz] = x[i] / pivot
                lnz += 1
            x[i] = 0.0
        Lp[k + 1] = lnz
    for t in range(lnz):
        Li[t] = pinv[Li[t]]
    # refactor() walks each column of U in increasing row order (a topological order)
    for k in range(n):
        start, end = Up[k], Up[k + 1]
        for a in range(start + 1, end):
            row = Ui[a]
            value = Ux[a]
            b = a - 1
            while b >= start and Ui[b] > row:
                Ui[b + 1] = Ui[b]
                Ux[b + 1] = Ux[b]
                b -= 1
            Ui[b + 1] = row
            Ux[b + 1] = value
    return FACTORED


@_jit
def _permuted(Ap, Ai, q, pinv, Bp, Bi, gather):
    """The pattern of ``Pr A Q`` (rows in pivot order) and, per entry, its position in ``A``."""
    n = q.shape[0]
    Bp[0] = 0
    count = 0
    for k in range(n):
        column = q[k]
        for p in range(Ap[column], Ap[column + 1]):
            Bi[count] = pinv[Ai[p]]
            gather[count] = p
            count += 1
        Bp[k + 1] = count


@_jit
def _refactor_permuted(Bp, Bi, Bx, Lp, Li, Lx, Up, Ui, Ux, Ud, x, threshold):
    """:func:`refactor` of the pre-permuted matrix ``Pr A Q`` (``Bp``, ``Bi``, ``Bx``)."""
    n = Bp.shape[0] - 1
    for i in range(n):
        x[i] = 0.0
    for k in range(n):
        for p in range(Bp[k], Bp[k + 1]):
            x[Bi[p]] = Bx[p]
        for p in range(Up[k], Up[k + 1]):
            j = Ui[p]
            value = x[j]
            x[j] = 0.0
            Ux[p] = value
            if value != 0.0:
                for t in range(Lp[j], Lp[j + 1]):
                    x[Li[t]] -= Lx[t] * value
        pivot = x[k]
        x[k] = 0.0
        # |re| + |im|: within a factor sqrt(2) of the modulus, and cheaper, for a threshold test
        magnitude = abs(pivot.real) + abs(pivot.imag)
        largest = 0.0
        for t in range(Lp[k], Lp[k + 1]):
            below = x[Li[t]]
            size = abs(below.real) + abs(below.imag)
            if size > largest:
                largest = size
        if not (magnitude > 0.0 and magnitude < np.inf and magnitude >= threshold * largest):
            for t in range(Lp[k], Lp[k + 1]):
                x[Li[t]] = 0.0
            return k + 1
        Ud[k] = pivot
        reciprocal = 1.0 / pivot
        for t in range(Lp[k], Lp[k + 1]):
            row = Li[t]
            Lx[t] = x[row] * reciprocal
            x[row] = 0.0
    return 0


@_jit
def refactor(Ap, Ai, Ax, q, pinv, Lp, Li, Lx, Up, Ui, Ux, Ud, x, threshold):
    """Numeric LU of a matrix of the pattern :func:`factor` analysed, with its pivots.

    Returns 0, or ``k + 1`` for the first column ``k`` whose pivot is zero, not finite,
    or below ``threshold`` times the largest magnitude below it (then ``Lx``, ``Ux``,
    ``Ud`` are partly overwritten: factor afresh).
    """
    n = q.shape[0]
    nnz = Ai.shape[0]
    Bp = np.empty(n + 1, dtype=np.int64)
    Bi = np.empty(nnz, dtype=np.int64)
    gather = np.empty(nnz, dtype=np.int64)
    _permuted(Ap, Ai, q, pinv, Bp, Bi, gather)
    Bx = np.empty(nnz, dtype=Ax.dtype)
    for p in range(nnz):
        Bx[p] = Ax[gather[p]]
    return _refactor_permuted(Bp, Bi, Bx, Lp, Li, Lx, Up, Ui, Ux, Ud, x, threshold)


@_jit
def solve(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, b, out, w, mode):
    """``out = A^-1 b`` (``mode`` 0), ``A^-T b`` (1) or ``A^-H b`` (2) with the factors; ``w`` work."""
    n = q.shape[0]
    if mode == 0:
        for i in range(n):
            w[pinv[i]] = b[i]
        for j in range(n):
            value = w[j]
            if value != 0.0:
                for t in range(Lp[j], Lp[j + 1]):
                    w[Li[t]] -= Lx[t] * value
        for j in range(n - 1, -1, -1):
            value = w[j] / Ud[j]
            w[j] = value
            if value != 0.0:
                for t in range(Up[j], Up[j + 1]):
                    w[Ui[t]] -= Ux[t] * value
        for k in range(n):
            out[q[k]] = w[k]
        return 0
    # A^T = Q U^T L^T Pr: forward with U^T, backward with L^T
    conjugate = mode == 2
    for k in range(n):
        w[k] = b[q[k]]
    for k in range(n):
        value = w[k]
        for t in range(Up[k], Up[k + 1]):
            value -= (np.conj(Ux[t]) if conjugate else Ux[t]) * w[Ui[t]]
        w[k] = value / (np.conj(Ud[k]) if conjugate else Ud[k])
    for k in range(n - 1, -1, -1):
        value = w[k]
        for t in range(Lp[k], Lp[k + 1]):
            value -= (np.conj(Lx[t]) if conjugate else Lx[t]) * w[Li[t]]
        w[k] = value
    for i in range(n):
        out[i] = w[pinv[i]]
    return 0


@_jit
def _scaled_apply(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, rows, columns, v, out, w, t, adjoint):
    """``D_c^-1 A^-1 D_r^-1 v`` (or its adjoint), ``D_r = 1 / rows`` and ``D_c = 1 / columns``."""
    n = v.shape[0]
    if adjoint:
        for i in range(n):
            t[i] = columns[i] * v[i]
        solve(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, t, out, w, 2)
        for i in range(n):
            out[i] *= rows[i]
    else:
        for i in range(n):
            t[i] = rows[i] * v[i]
        solve(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, t, out, w, 0)
        for i in range(n):
            out[i] *= columns[i]


@_jit
def condition(Ap, Ai, Ax, pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, v, y, z, w, t, rows, columns):
    """1-norm condition estimate of the max-abs row- then column-equilibrated matrix.

    ``||D_r A D_c||_1`` exactly, times Hager's estimate of ``||(D_r A D_c)^-1||_1``
    (LAPACK ``xLACON`` with Higham's alternating vector, five iterations at most) through
    the factors of ``A``; ``inf`` when a solve overflows.  ``v``..``t`` are work vectors of
    the values' type, ``rows``, ``columns`` real work vectors.
    """
    n = q.shape[0]
    if n == 0:
        return 0.0
    for i in range(n):
        rows[i] = 0.0
        columns[i] = 0.0
    for j in range(n):
        for p in range(Ap[j], Ap[j + 1]):
            magnitude = abs(Ax[p])
            if magnitude > rows[Ai[p]]:
                rows[Ai[p]] = magnitude
    for i in range(n):
        if rows[i] == 0.0:
            rows[i] = 1.0
    norm = 0.0
    for j in range(n):
        largest = 0.0
        for p in range(Ap[j], Ap[j + 1]):
            scaled = abs(Ax[p]) / rows[Ai[p]]
            if scaled > largest:
                largest = scaled
        if largest == 0.0:
            largest = 1.0
        columns[j] = largest
        total = 0.0
        for p in range(Ap[j], Ap[j + 1]):
            total += abs(Ax[p]) / rows[Ai[p]] / largest
        if total > norm:
            norm = total
    if norm == 0.0:
        return np.inf
    # the equilibrated inverse is D_c^-1 A^-1 D_r^-1 = columns * A^-1 (rows * v)
    for i in range(n):
        v[i] = 1.0 / n
    _scaled_apply(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, rows, columns, v, y, w, t, False)
    estimate = 0.0
    for i in range(n):
        estimate += abs(y[i])
    previous = -1
    for _ in range(5):
        for i in range(n):
            magnitude = abs(y[i])
            v[i] = y[i] / magnitude if magnitude > 0.0 else 1.0
        _scaled_apply(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, rows, columns, v, z, w, t, True)
        index = 0
        largest = -1.0
        for i in range(n):
            if abs(z[i]) > largest:
                largest = abs(z[i])
                index = i
        if index == previous:
            break
        for i in range(n):
            v[i] = 0.0
        v[index] = 1.0
        _scaled_apply(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, rows, columns, v, y, w, t, False)
        new = 0.0
        for i in range(n):
            new += abs(y[i])
        if not new > estimate:
            break
        estimate = new
        previous = index
    sign = 1.0
    for i in range(n):
        v[i] = sign * (1.0 + i / max(n - 1, 1))
        sign = -sign
    _scaled_apply(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, rows, columns, v, y, w, t, False)
    extra = 0.0
    for i in range(n):
        extra += abs(y[i])
    extra = 2.0 * extra / (3.0 * n)
    if extra > estimate:
        estimate = extra
    if not estimate < np.inf:
        return np.inf
    return norm * estimate


@_jit
def sweep(Ap, Ai, g, c, s, rhs, checked, threshold, q, pinv, Lp, Li, Lx, Up, Ui, Ux, Ud,
          out, status, conditions, mode):
    """``out[k] = (G + s[k] C)^-1 rhs[k or 0]`` for every ``k``: one refactorization each.

    ``mode`` 1 solves with the transposed matrices instead (as :func:`solve`).  Each solution
    gets one step of iterative refinement (residual with the matrix itself, one more solve)
    unless its componentwise backward error is already :data:`REFINED_BACKWARD_ERROR` or less.
    ``g``, ``c`` are the data of ``G`` and ``C`` on the pattern ``Ap``, ``Ai``; ``rhs`` has
    one row or one per ``s``.  ``status[k]`` is :func:`refactor`'s result (nonzero: ``out[k]``
    not computed, factor that matrix afresh); ``conditions[k]`` is :func:`condition` where
    ``checked[k]`` (else left as it is).
    """
    n = q.shape[0]
    nnz = g.shape[0]
    Bp = np.empty(n + 1, dtype=np.int64)
    Bi = np.empty(nnz, dtype=np.int64)
    gather = np.empty(nnz, dtype=np.int64)
    _permuted(Ap, Ai, q, pinv, Bp, Bi, gather)
    g_permuted = np.empty(nnz)
    c_permuted = np.empty(nnz)
    for p in range(nnz):
        g_permuted[p] = g[gather[p]]
        c_permuted[p] = c[gather[p]]
    values = np.empty(nnz, dtype=Lx.dtype)
    permuted = np.empty(nnz, dtype=Lx.dtype)
    x = np.zeros(n, dtype=Lx.dtype)
    v = np.empty(n, dtype=Lx.dtype)
    y = np.empty(n, dtype=Lx.dtype)
    z = np.empty(n, dtype=Lx.dtype)
    t = np.empty(n, dtype=Lx.dtype)
    rows = np.empty(n)
    columns = np.empty(n)
    single = rhs.shape[0] == 1
    for k in range(s.shape[0]):
        for p in range(nnz):
            permuted[p] = g_permuted[p] + s[k] * c_permuted[p]
        status[k] = _refactor_permuted(Bp, Bi, permuted, Lp, Li, Lx, Up, Ui, Ux, Ud, x, threshold)
        if status[k] != 0:
            continue
        b = rhs[0] if single else rhs[k]
        solution = out[k]
        solve(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, b, solution, x, mode)
        for p in range(nnz):
            values[p] = g[p] + s[k] * c[p]
        # one step of iterative refinement: the reused pivots may have grown the error
        # (up to 1 / threshold per column) beyond that of a fresh partial pivoting.  As in
        # LAPACK's xGERFS it is skipped when the componentwise backward error
        # max |b - A x|_i / (|A| |x| + |b|)_i is at the rounding level already
        # (|re| + |im| for the moduli: within a factor sqrt(2), without a square root per entry)
        for i in range(n):
            v[i] = b[i]
            rows[i] = abs(b[i].real) + abs(b[i].imag)
        for j in range(n):
            if mode == 0:
                xj = solution[j]
                size = abs(xj.real) + abs(xj.imag)
                for p in range(Ap[j], Ap[j + 1]):
                    entry = values[p]
                    v[Ai[p]] -= entry * xj
                    rows[Ai[p]] += (abs(entry.real) + abs(entry.imag)) * size
            else:
                total = v[j]
                scale = rows[j]
                for p in range(Ap[j], Ap[j + 1]):
                    entry = values[p]
                    other = solution[Ai[p]]
                    total -= entry * other
                    scale += (abs(entry.real) + abs(entry.imag)) * (abs(other.real) + abs(other.imag))
                v[j] = total
                rows[j] = scale
        backward = 0.0
        for i in range(n):
            error = abs(v[i].real) + abs(v[i].imag)
            if error > 0.0:
                backward = max(backward, error / rows[i] if rows[i] > 0.0 else np.inf)
        if not backward <= REFINED_BACKWARD_ERROR:  # nan too: refine
            solve(pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, v, y, x, mode)
            for i in range(n):
                solution[i] += y[i]
        if checked[k]:
            conditions[k] = condition(Ap, Ai, values, pinv, q, Lp, Li, Lx, Up, Ui, Ux, Ud, v, y, z,
                                      x, t, rows, columns)
    return 0


@_jit
def _heap_push(heap, size, key):
    """Push ``key`` on the binary min-heap ``heap[:size]`` (grown when full); the new heap and size."""
    if size == heap.shape[0]:
        grown = np.empty(2 * heap.shape[0] + 16, dtype=np.int64)
        grown[:size] = heap[:size]
        heap = grown
    at = size
    heap[at] = key
    while at > 0:
        parent = (at - 1) // 2
        if heap[parent] <= heap[at]:
            break
        heap[parent], heap[at] = heap[at], heap[parent]
        at = parent
    return heap, size + 1


@_jit
def _heap_pop(heap, size):
    """Remove the least key of ``heap[:size]``; returns it and the new size."""
    top = heap[0]
    size -= 1
    heap[0] = heap[size]
    at = 0
    while True:
        child = 2 * at + 1
        if child >= size:
            break
        if child + 1 < size and heap[child + 1] < heap[child]:
            child += 1
        if heap[at] <= heap[child]:
            break
        heap[at], heap[child] = heap[child], heap[at]
        at = child
    return top, size


@_jit
def order(Ap, Ai, dense_from, work_limit, q):
    """Minimum-degree column order of ``A`` from the pattern of ``A + A^T`` (as KLU orders by AMD).

    The elimination graph is kept explicitly: eliminating a node joins its neighbours into a
    clique, and the next node eliminated is one of least current degree (ties by index, so
    the order is reproducible).  The degrees are exact, not AMD's approximations.  Nodes with
    more than ``dense_from`` neighbours in ``A + A^T`` (a supply rail, which AMD too calls
    dense) are ordered last, in increasing index, and left out of the graph.  Writes the
    order to ``q`` (column ``k`` of the permuted matrix is column ``q[k]``) and returns the
    entries of ``L`` below the diagonal that the order implies when every pivot is on the
    diagonal (a symmetric-pattern estimate of the factor's size).

    Updating the explicit graph costs about what one factorization does, which is little on
    circuit matrices but not on patterns that fill heavily; past ``work_limit`` neighbour
    updates the search stops and returns ``-1`` (``q`` then undefined: use another ordering).
    """
    n = Ap.shape[0] - 1
    degree = np.zeros(n, dtype=np.int64)
    for j in range(n):
        for p in range(Ap[j], Ap[j + 1]):
            i = Ai[p]
            if i != j:
                degree[i] += 1
                degree[j] += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        start[i + 1] = start[i] + degree[i]
    both = np.empty(start[n], dtype=np.int64)
    fill = start[:n].copy()
    for j in range(n):
        for p in range(Ap[j], Ap[j + 1]):
            i = Ai[p]
            if i != j:
                both[fill[i]] = j
                fill[i] += 1
                both[fill[j]] = i
                fill[j] += 1
    # each list without repeats: the neighbours of a node in A + A^T
    mark = np.full(n, -1, dtype=np.int64)
    length = np.zeros(n, dtype=np.int64)
    for i in range(n):
        kept = start[i]
        for p in range(start[i], start[i + 1]):
            j = both[p]
            if mark[j] != i:
                mark[j] = i
                both[kept] = j
                kept += 1
        length[i] = kept - start[i]
    dense = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        dense[i] = length[i] > dense_from
    # the graph of the other nodes, in a pool that new lists are appended to
    capacity = 2 * start[n] + 4 * n + 16
    pool = np.empty(capacity, dtype=np.int64)
    head = np.zeros(n, dtype=np.int64)
    top = 0
    for i in range(n):
        head[i] = top
        if dense[i]:
            length[i] = 0
            continue
        for p in range(start[i], start[i] + length[i]):
            j = both[p]
            if not dense[j]:
                pool[top] = j
                top += 1
        length[i] = top - head[i]
    heap = np.empty(2 * n + 16, dtype=np.int64)
    size = 0
    for i in range(n):
        if not dense[i]:
            heap, size = _heap_push(heap, size, length[i] * n + i)
    eliminated = np.zeros(n, dtype=np.bool_)
    clique = np.empty(n, dtype=np.int64)
    for i in range(n):
        mark[i] = -1
    generation = 0
    count = 0
    lower = 0
    work = 0
    while size > 0:
        key, size = _heap_pop(heap, size)
        v = key % n
        if eliminated[v] or key // n != length[v]:
            continue  # a stale entry: the node was eliminated or its degree changed since
        eliminated[v] = True
        q[count] = v
        count += 1
        members = length[v]
        lower += members
        for t in range(members):
            clique[t] = pool[head[v] + t]
        for t in range(members):
            u = clique[t]
            # the new neighbours of u: its old ones but v, and the rest of the clique
            need = length[u] + members
            work += need
            if work > work_limit:
                return -1
            if top + need > capacity:
                live = need
                for w in range(n):
                    if not eliminated[w] and w != u:
                        live += length[w]
                capacity = 2 * live + 16
                compact = np.empty(capacity, dtype=np.int64)
                top = 0
                for w in range(n):
                    if not eliminated[w] or w == u:
                        for p in range(head[w], head[w] + length[w]):
                            compact[top + p - head[w]] = pool[p]
                        head[w] = top
                        top += length[w]
                pool = compact
            generation += 1
            mark[u] = generation
            mark[v] = generation
            new = top
            for p in range(head[u], head[u] + length[u]):
                w = pool[p]
                if mark[w] != generation:
                    mark[w] = generation
                    pool[top] = w
                    top += 1
            for s in range(members):
                w = clique[s]
                if mark[w] != generation:
                    mark[w] = generation
                    pool[top] = w
                    top += 1
            head[u] = new
            length[u] = top - new
            heap, size = _heap_push(heap, size, length[u] * n + u)
        length[v] = 0
    dense_count = 0
    for i in range(n):
        if dense[i]:
            q[count] = i
            count += 1
            dense_count += 1
    # the dense rows, last, are full in L: each couples to every later one at most
    lower += dense_count * (dense_count - 1) // 2
    for i in range(n):
        if dense[i]:
            lower += n - dense_count
    return lower
