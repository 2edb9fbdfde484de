"""Bounded determinants of sparse polynomial matrices (memoized Laplace expansion).

Expansion along the sparsest row or column with every minor memoized, over a sympy sparse
polynomial ring; bounded by a structural count of the minors and a term budget, both raising
:class:`~circuitlab.errors.AnalysisError`.  Why this method and what it costs: docs/symbolic.md,
"circuitlab.symbolic.determinant".
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError

__all__ = [
    "DeterminantLimits",
    "DEFAULT_LIMITS",
    "MinorExpansion",
    "determinant",
    "transfer_ratio",
    "transfer_factors",
    "bareiss_determinant",
]

#: advice appended to every refusal
_ADVICE = ("use numeric values (drop --symbolic / symbolic=False) or make fewer elements "
           "symbolic (substitute numbers for some of them)")


@dataclass(frozen=True)
class DeterminantLimits:
    """Size limits of a symbolic determinant.

    Attributes
    ----------
    max_size
        Largest matrix dimension accepted.
    max_minors
        Largest number of distinct minors the memoized expansion may visit
        (counted structurally before any arithmetic).
    max_terms
        Largest number of terms of any single minor (checked during the
        arithmetic); 500,000 terms of a 25-generator ring take about 150 MB.
    max_total_terms
        Largest number of terms held in the memo altogether.
    max_numeric_minors
        Numeric (univariate) matrices whose expansion visits more minors than
        this use fraction-free elimination instead (no refusal).
    """

    max_size: int = 400
    max_minors: int = 300_000
    max_terms: int = 500_000
    max_total_terms: int = 3_000_000
    max_numeric_minors: int = 5_000


DEFAULT_LIMITS = DeterminantLimits()


def _bits(mask: int):
    """Indices of the set bits of ``mask`` in increasing order."""
    while mask:
        low = mask & -mask  # two's complement: isolates the lowest set bit
        yield low.bit_length() - 1
        mask ^= low


class _PackedMonomials:
    """Exponent vectors packed into one integer: monomial products become additions.

    Each generator gets a whole number of bytes, wide enough for an upper
    bound of its degree in any minor (the sum over rows of its largest degree
    in the row), so packed exponents never overflow into their neighbours.
    With one byte per generator (degrees below 256, the usual case) packing
    and unpacking go through :meth:`int.to_bytes`.
    """

    def __init__(self, ring: Any, entries: Mapping[tuple[int, int], Any]) -> None:
        count = len(ring.gens)
        row_max: dict[int, list[int]] = {}
        for (row, _column), value in entries.items():
            maxima = row_max.setdefault(row, [0] * count)
            for monomial in value.itermonoms():
                for index, exponent in enumerate(monomial):
                    if exponent > maxima[index]:
                        maxima[index] = exponent
        bounds = [sum(maxima[index] for maxima in row_max.values()) for index in range(count)]
        self.ring = ring
        self.count = count
        self.widths = [8 * max(1, (bound.bit_length() + 7) // 8) for bound in bounds]
        self.offsets = [sum(self.widths[:index]) for index in range(count)]
        self.masks = [(1 << width) - 1 for width in self.widths]
        self.byte_fields = all(width == 8 for width in self.widths)

    def pack(self, value: Any) -> dict[int, Any]:
        if self.byte_fields:
            return {int.from_bytes(bytes(monomial), "little"): coefficient
                    for monomial, coefficient in value.iterterms()}
        offsets = self.offsets
        return {sum(e << o for e, o in zip(monomial, offsets)): coefficient
                for monomial, coefficient in value.iterterms()}

    def unpack(self, packed: Mapping[int, Any]) -> Any:
        if self.byte_fields:
            count = self.count
            terms = {tuple(key.to_bytes(count, "little")): coefficient
                     for key, coefficient in packed.items()}
        else:
            offsets, masks = self.offsets, self.masks
            terms = {tuple((key >> o) & m for o, m in zip(offsets, masks)): coefficient
                     for key, coefficient in packed.items()}
        if not terms:
            return self.ring.zero
        if self.ring.domain.is_ZZ:
            return self.ring.dtype(terms)
        return self.ring.from_dict(terms)


def _accumulate(accumulator: dict[int, Any], entry: Mapping[int, Any], minor: Mapping[int, Any],
                sign: int) -> None:
    """accumulator += sign * entry * minor (packed polynomials, zeros left in place)."""
    get = accumulator.get
    for key_e, coefficient_e in entry.items():
        factor = coefficient_e if sign > 0 else -coefficient_e
        if factor == 1:
            for key, coefficient in minor.items():
                key += key_e  # adding packed exponents multiplies the monomials
                accumulator[key] = get(key, 0) + coefficient
        elif factor == -1:
            for key, coefficient in minor.items():
                key += key_e
                accumulator[key] = get(key, 0) - coefficient
        else:
            for key, coefficient in minor.items():
                key += key_e
                accumulator[key] = get(key, 0) + coefficient * factor


class MinorExpansion:
    """Memoized Laplace expansion of the minors of one sparse matrix.

    Parameters
    ----------
    entries
        Non-zero entries ``{(row, column): PolyElement}``; zero entries are
        dropped.  Row and column indices are ``0 .. size-1``.
    size
        Matrix dimension.
    ring
        The polynomial ring of the entries.
    limits
        Size limits; see :class:`DeterminantLimits`.

    Notes
    -----
    Minors are keyed by the bit masks of their rows and columns, so several
    determinants of sub-matrices of the same matrix (``det(A)`` and the
    Cramer numerators, whose column j is replaced by b) share their memo.  Internally a
    polynomial is a ``{packed exponents: coefficient}`` dict (see
    :class:`_PackedMonomials`); :meth:`minor` converts back to ``ring``.
    """

    def __init__(
        self,
        entries: Mapping[tuple[int, int], Any],
        size: int,
        ring: Any,
        *,
        limits: DeterminantLimits = DEFAULT_LIMITS,
    ) -> None:
        if size > limits.max_size:
            raise AnalysisError(
                f"the symbolic matrix has dimension {size}, above the limit of {limits.max_size}; "
                + _ADVICE
            )
        self.size = size
        self.ring = ring
        self.limits = limits
        kept = {}
        self.row_pattern = [0] * size
        self.column_pattern = [0] * size
        for (row, column), value in entries.items():
            if not value:
                continue
            if not (0 <= row < size and 0 <= column < size):
                raise ValueError(f"entry ({row}, {column}) outside a {size}x{size} matrix")
            kept[(row, column)] = value
            self.row_pattern[row] |= 1 << column
            self.column_pattern[column] |= 1 << row
        self.packing = _PackedMonomials(ring, kept)
        self.entries: dict[tuple[int, int], dict[int, Any]] = {
            key: self.packing.pack(value) for key, value in kept.items()}
        self.one = {0: ring.domain.one}
        self.memo: dict[tuple[int, int], dict[int, Any]] = {}
        self.total_terms = 0

    # ----------------------------------------------------------- pivoting
    def _pivot(self, rows: int, columns: int) -> tuple[bool, int, int]:
        """The sparsest line of the minor: (is_row, index, pattern within the minor)."""
        best_count = self.size + 1
        best = (True, -1, 0)
        for i in _bits(rows):
            pattern = self.row_pattern[i] & columns
            count = pattern.bit_count()
            if count < best_count:
                best_count, best = count, (True, i, pattern)
                if count <= 1:
                    return best
        for j in _bits(columns):
            pattern = self.column_pattern[j] & rows
            count = pattern.bit_count()
            if count < best_count:
                best_count, best = count, (False, j, pattern)
                if count <= 1:
                    return best
        return best

    # ---------------------------------------------------------- structure
    def count_minors(self, *roots: tuple[int, int], cap: int | None = None) -> int:
        """Number of distinct minors the expansion of the ``(rows, columns)`` roots visits.

        Stops counting (and returns a number above ``cap``) once ``cap`` is exceeded.
        """
        cap = self.limits.max_minors if cap is None else cap
        seen: set[tuple[int, int]] = set(self.memo)
        stack = list(roots)
        while stack:
            key = stack.pop()
            if key in seen or key[0] == 0:
                continue
            seen.add(key)
            if len(seen) > cap:
                return len(seen)
            rows_left, columns_left = key
            is_row, index, pattern = self._pivot(rows_left, columns_left)
            bit = 1 << index
            for other in _bits(pattern):
                other_bit = 1 << other
                if is_row:
                    stack.append((rows_left ^ bit, columns_left ^ other_bit))
                else:
                    stack.append((rows_left ^ other_bit, columns_left ^ bit))
        return len(seen)

    def check_size(self, *roots: tuple[int, int]) -> int:
        """Count the minors of the ``(rows, columns)`` roots and refuse past the limit."""
        count = self.count_minors(*roots)
        if count > self.limits.max_minors:
            raise AnalysisError(
                f"the symbolic determinant needs more than {self.limits.max_minors:,} distinct "
                f"minors (matrix dimension {self.size}, {len(self.entries)} non-zero entries); "
                + _ADVICE
            )
        return count

    # --------------------------------------------------------- arithmetic
    def minor(self, rows: int, columns: int) -> Any:
        """Determinant (a ``ring`` element) of the sub-matrix on the row and column bit masks."""
        if rows.bit_count() != columns.bit_count():
            raise ValueError("a minor needs as many rows as columns")
        return self.packing.unpack(self._minor(rows, columns))

    def _minor(self, rows: int, columns: int) -> dict[int, Any]:
        if rows == 0:
            return self.one
        key = (rows, columns)
        cached = self.memo.get(key)
        if cached is not None:
            return cached
        is_row, index, pattern = self._pivot(rows, columns)
        accumulator: dict[int, Any] = {}
        if pattern:
            bit = 1 << index
            rank = ((rows if is_row else columns) & (bit - 1)).bit_count()
            for other in _bits(pattern):
                other_bit = 1 << other
                if is_row:
                    sub = self._minor(rows ^ bit, columns ^ other_bit)
                    entry = self.entries[(index, other)]
                    position = (columns & (other_bit - 1)).bit_count()
                else:
                    sub = self._minor(rows ^ other_bit, columns ^ bit)
                    entry = self.entries[(other, index)]
                    position = (rows & (other_bit - 1)).bit_count()
                if sub:
                    _accumulate(accumulator, entry, sub, -1 if (rank + position) & 1 else 1)
        result = {k: v for k, v in accumulator.items() if v}
        terms = len(result)
        if terms > self.limits.max_terms:
            raise AnalysisError(
                f"a minor of the symbolic determinant exceeds the limit of "
                f"{self.limits.max_terms:,} terms (matrix dimension {self.size}); " + _ADVICE
            )
        self.total_terms += terms
        if self.total_terms > self.limits.max_total_terms:
            raise AnalysisError(
                f"the symbolic determinant holds more than {self.limits.max_total_terms:,} terms "
                f"in its minors (matrix dimension {self.size}); " + _ADVICE
            )
        self.memo[key] = result
        return result

    # ------------------------------------------------- block triangular form
    def _matching(self, rows: int, columns: int) -> dict[int, int] | None:
        """A perfect row -> column matching of the minor's non-zero pattern, or ``None``."""
        owner: dict[int, int] = {}  # column -> row

        def augment(row: int, visited: set[int]) -> bool:
            for column in _bits(self.row_pattern[row] & columns):
                if column in visited:
                    continue
                visited.add(column)
                if column not in owner or augment(owner[column], visited):
                    owner[column] = row
                    return True
            return False

        for row in _bits(rows):
            if not augment(row, set()):
                return None
        return {row: column for column, row in owner.items()}

    def blocks(self, rows: int, columns: int) -> list[tuple[int, int]] | None:
        """Diagonal blocks of a block-triangular permutation of the minor.

        Returns ``(row mask, column mask)`` per block (the strongly connected
        components of the matched pattern, Dulmage-Mendelsohn fine
        decomposition), or ``None`` when the minor is structurally singular.
        The minor is ``+-`` the product of the block minors (:meth:`factored_minor`).
        """
        matching = self._matching(rows, columns)
        if matching is None:
            return None
        matched_row = {column: row for row, column in matching.items()}
        order = list(_bits(rows))
        successors = {
            row: [matched_row[column] for column in _bits(self.row_pattern[row] & columns)
                  if matched_row[column] != row]
            for row in order
        }
        index: dict[int, int] = {}
        low: dict[int, int] = {}
        on_stack: set[int] = set()
        stack: list[int] = []
        components: list[list[int]] = []
        counter = 0
        for root in order:
            if root in index:
                continue
            work = [(root, 0)]
            while work:
                vertex, position = work.pop()
                if position == 0:
                    index[vertex] = low[vertex] = counter
                    counter += 1
                    stack.append(vertex)
                    on_stack.add(vertex)
                for k in range(position, len(successors[vertex])):
                    successor = successors[vertex][k]
                    if successor not in index:
                        work.append((vertex, k + 1))
                        work.append((successor, 0))
                        break
                    if successor in on_stack:
                        low[vertex] = min(low[vertex], index[successor])
                else:
                    if low[vertex] == index[vertex]:
                        component = []
                        while True:
                            member = stack.pop()
                            on_stack.discard(member)
                            component.append(member)
                            if member == vertex:
                                break
                        components.append(component)
                    if work:
                        parent = work[-1][0]
                        low[parent] = min(low[parent], low[vertex])
        result = []
        for component in components:
            row_mask = sum(1 << row for row in component)
            column_mask = sum(1 << matching[row] for row in component)
            result.append((row_mask, column_mask))
        return result

    def _block_sign(self, blocks: list[tuple[int, int]]) -> int:
        """Sign relating the minor to the product of its block minors."""
        def parity(masks: list[int]) -> int:
            sequence = [i for mask in masks for i in _bits(mask)]
            inversions = 0
            for k, value in enumerate(sequence):
                inversions += sum(1 for later in sequence[k + 1:] if later < value)
            return inversions & 1

        return -1 if parity([r for r, _ in blocks]) ^ parity([c for _, c in blocks]) else 1

    def factored_minor(self, rows: int, columns: int, *, eliminate: bool = False) -> tuple[int, list[Any]]:
        """``(sign, factors)`` with the minor equal to ``sign * prod(factors)`` (ring elements).

        The factors are the minors of the diagonal blocks (:meth:`blocks`); a
        structurally singular minor gives ``(1, [ring.zero])``.  With
        ``eliminate`` the blocks are computed by fraction-free elimination
        (:func:`bareiss_determinant`) instead of the memoized expansion.
        """
        blocks = self.blocks(rows, columns)
        if blocks is None:
            return 1, [self.ring.zero]
        if eliminate:
            factors = [bareiss_determinant(self.dense(r, c), self.ring) for r, c in blocks]
        else:
            factors = [self.packing.unpack(self._minor(r, c)) for r, c in blocks]
        return self._block_sign(blocks), factors

    def dense(self, rows: int, columns: int) -> list[list[Any]]:
        """The sub-matrix on the row and column masks as dense lists of ring elements."""
        zero = self.ring.zero
        column_list = list(_bits(columns))
        return [[self.packing.unpack(self.entries[(i, j)]) if (i, j) in self.entries else zero
                 for j in column_list] for i in _bits(rows)]

    def full_mask(self, count: int | None = None) -> int:
        """Bit mask of the first ``count`` indices (default: all)."""
        return (1 << (self.size if count is None else count)) - 1


def bareiss_determinant(matrix: list[list[Any]], ring: Any) -> Any:
    """Determinant by fraction-free (Bareiss) elimination with row pivoting.

    ``O(n^3)`` ring operations with exact divisions; used for numeric
    (univariate) matrices too large for the memoized expansion.  On
    multivariate rings the intermediate minors grow quickly, which is why the
    symbolic path uses :class:`MinorExpansion`.

    Parameters
    ----------
    matrix
        Dense square matrix as a list of rows; every entry is an element of
        ``ring`` (zeros included).  The rows are copied, ``matrix`` is not
        modified.
    ring
        The :func:`sympy.polys.rings.ring` of the entries (an integral domain:
        each Bareiss step divides exactly by the previous pivot).

    Returns
    -------
    PolyElement
        The determinant, an element of ``ring`` (``ring.one`` for a ``0 x 0``
        matrix, ``ring.zero`` when a pivot column is all zero).

    Examples
    --------
    >>> from sympy import ZZ
    >>> from sympy.polys.rings import ring
    >>> R, s = ring("s", ZZ)
    >>> bareiss_determinant([[s + 1, R(2)], [R(3), s]], R)   # (s + 1) s - 2 * 3
    s**2 + s - 6
    """
    size = len(matrix)
    if size == 0:
        return ring.one
    work = [list(row) for row in matrix]
    sign = 1
    previous = ring.one
    for k in range(size - 1):
        if not work[k][k]:
            swap = next((i for i in range(k + 1, size) if work[i][k]), None)
            if swap is None:
                return ring.zero
            work[k], work[swap] = work[swap], work[k]
            sign = -sign
        pivot = work[k][k]
        for i in range(k + 1, size):
            factor = work[i][k]
            row_i, row_k = work[i], work[k]
            for j in range(k + 1, size):
                value = row_i[j] * pivot - factor * row_k[j]
                row_i[j] = value.exquo(previous) if previous != ring.one and value else value
            row_i[k] = ring.zero
        previous = pivot
    result = work[size - 1][size - 1]
    return result if sign > 0 else -result


def determinant(
    entries: Mapping[tuple[int, int], Any],
    size: int,
    ring: Any,
    *,
    limits: DeterminantLimits = DEFAULT_LIMITS,
) -> Any:
    """Determinant of a sparse polynomial matrix.

    Parameters
    ----------
    entries
        Non-zero entries ``{(row, column): PolyElement}`` of the ``size x size`` matrix.
    size
        Dimension.
    ring
        The :func:`sympy.polys.rings.ring` the entries belong to.
    limits
        Refusal limits (:class:`DeterminantLimits`).

    Returns
    -------
    PolyElement
        The determinant, an element of ``ring``.

    Raises
    ------
    AnalysisError
        When the expansion would exceed ``limits``.

    Examples
    --------
    >>> from sympy.polys.rings import ring
    >>> from sympy import ZZ
    >>> R, a, b, c, d = ring("a,b,c,d", ZZ)
    >>> determinant({(0, 0): a, (0, 1): b, (1, 0): c, (1, 1): d}, 2, R)
    a*d - b*c
    """
    expansion = MinorExpansion(entries, size, ring, limits=limits)
    mask = expansion.full_mask()
    expansion.check_size((mask, mask))
    return expansion.minor(mask, mask)


def transfer_ratio(
    entries: Mapping[tuple[int, int], Any],
    size: int,
    excitation: Mapping[int, Any],
    selector: Mapping[int, Any],
    ring: Any,
    *,
    limits: DeterminantLimits = DEFAULT_LIMITS,
) -> tuple[Any, Any]:
    """Numerator and denominator of ``c^T A^-1 b`` by Cramer's rule, multiplied out.

    With ``A`` the ``size x size`` matrix of ``entries``, ``b`` the
    ``excitation`` vector and ``c`` the output ``selector``, the denominator
    is ``det(A)`` and the numerator ``sum_j c_j det(A with column j replaced by b)``;
    see :func:`transfer_factors` for the factored form.

    Parameters
    ----------
    entries
        Non-zero entries ``{(row, column): PolyElement}`` of the ``size x size``
        matrix ``A`` (an MNA matrix ``G + s C``).
    size
        Dimension of ``A``.
    excitation
        Non-zero entries ``{row: PolyElement}`` of the right-hand side ``b``
        (the stamp of the exciting source).
    selector
        Non-zero entries ``{index: PolyElement}`` of the output vector ``c``
        (``+1`` at the output node, ``-1`` at a reference node).
    ring
        The :func:`sympy.polys.rings.ring` all entries belong to.
    limits
        Refusal limits of the expansion (:class:`DeterminantLimits`).

    Returns
    -------
    (numerator, denominator)
        Elements of ``ring`` with ``c^T A^-1 b = numerator / denominator``;
        not reduced by their common factors.

    Raises
    ------
    AnalysisError
        When ``det(A)`` is identically zero (a singular circuit) or a limit is exceeded.

    Examples
    --------
    ``A^-1 = [[d, -b], [-c, a]] / (a d - b c)``, so ``e1^T A^-1 e0 = -c / (a d - b c)``:

    >>> from sympy import ZZ
    >>> from sympy.polys.rings import ring
    >>> R, a, b, c, d = ring("a,b,c,d", ZZ)
    >>> A = {(0, 0): a, (0, 1): b, (1, 0): c, (1, 1): d}
    >>> transfer_ratio(A, 2, {0: R.one}, {1: R.one}, R)
    (-c, a*d - b*c)
    """
    numerator_factors, denominator_factors = transfer_factors(
        entries, size, excitation, selector, ring, limits=limits)
    return _product(numerator_factors, ring), _product(denominator_factors, ring)


def _product(factors: list[Any], ring: Any) -> Any:
    total = ring.one
    for factor in factors:
        total = total * factor
    return total


def transfer_factors(
    entries: Mapping[tuple[int, int], Any],
    size: int,
    excitation: Mapping[int, Any],
    selector: Mapping[int, Any],
    ring: Any,
    *,
    limits: DeterminantLimits = DEFAULT_LIMITS,
) -> tuple[list[Any], list[Any]]:
    """Factored numerator and denominator of ``c^T A^-1 b``.

    The denominator ``det(A)`` is the product of the determinants of the
    diagonal blocks of the block-triangular form of ``A`` (a cascade of
    buffered stages gives one factor per stage).  The numerator is
    ``sum_j c_j det(A with column j replaced by b)``, factored the same way
    when ``c`` has a single entry.  All minors share one memo.

    A univariate ring (numeric values, only ``s``) whose expansion would visit
    more than ``limits.max_numeric_minors`` minors uses :func:`bareiss_determinant`
    per block instead.

    Parameters
    ----------
    entries
        Non-zero entries ``{(row, column): PolyElement}`` of the ``size x size``
        matrix ``A`` (an MNA matrix ``G + s C``).
    size
        Dimension of ``A``.
    excitation
        Non-zero entries ``{row: PolyElement}`` of the right-hand side ``b``.
    selector
        Non-zero entries ``{index: PolyElement}`` of the output vector ``c``.
    ring
        The :func:`sympy.polys.rings.ring` all entries belong to.
    limits
        Refusal limits of the symbolic expansion, and the numeric switch to
        elimination ``max_numeric_minors`` (:class:`DeterminantLimits`).

    Returns
    -------
    (numerator factors, denominator factors)
        Lists of ``ring`` elements whose products are the numerator and the
        denominator (``[ring.zero]`` for a numerator that vanishes because
        ``b`` does not reach the output).

    Raises
    ------
    AnalysisError
        When ``det(A)`` is identically zero (a singular circuit) or a limit is exceeded.

    Examples
    --------
    A lower-triangular ``A`` has one denominator factor per diagonal block:

    >>> from sympy import ZZ
    >>> from sympy.polys.rings import ring
    >>> R, a, c, d = ring("a,c,d", ZZ)
    >>> transfer_factors({(0, 0): a, (1, 0): c, (1, 1): d}, 2, {0: R.one}, {1: R.one}, R)
    ([-c, 1], [a, d])
    """
    augmented = dict(entries)
    for row, value in excitation.items():
        if value:
            augmented[(row, size)] = value
    expansion = MinorExpansion(augmented, size + 1, ring, limits=limits)
    rows = expansion.full_mask(size)
    columns = rows
    denominator_blocks = expansion.blocks(rows, columns)
    singular = AnalysisError(
        "the circuit matrix is singular (its determinant is identically zero): check for "
        "floating nodes, loops of sources or an op-amp without negative feedback")
    if denominator_blocks is None:
        raise singular
    replaced = {j: columns ^ (1 << j) | (1 << size) for j, value in selector.items() if value}
    numerator_blocks = {j: expansion.blocks(rows, mask) for j, mask in replaced.items()}
    roots = list(denominator_blocks)
    for found in numerator_blocks.values():
        roots += found or []
    eliminate = False
    if ring.ngens == 1:  # numeric: fraction-free elimination of the blocks past the limit
        eliminate = expansion.count_minors(*roots, cap=limits.max_numeric_minors) > limits.max_numeric_minors
    else:
        expansion.check_size(*roots)
    sign, denominator = expansion.factored_minor(rows, columns, eliminate=eliminate)
    if any(not factor for factor in denominator):
        raise singular
    denominator[0] = denominator[0] * sign
    terms = []
    for j, mask in replaced.items():
        if numerator_blocks[j] is None:
            continue
        sign_j, factors = expansion.factored_minor(rows, mask, eliminate=eliminate)
        if (size - 1 - j) & 1:
            sign_j = -sign_j
        factors[0] = factors[0] * (selector[j] * sign_j)
        terms.append(factors)
    if not terms:
        return [ring.zero], denominator
    if len(terms) == 1:
        return terms[0], denominator
    return [sum((_product(factors, ring) for factors in terms), ring.zero)], denominator
