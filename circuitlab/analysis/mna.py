"""Numeric modified nodal analysis: assemble ``G``, ``C`` and the excitations.

The arrays have a leading batch shape when element values are numpy arrays
(a Monte Carlo axis): ``G`` has shape ``batch + (n, n)``.  The convention is
``(G + s C) x = b`` with ``x`` the node voltages followed by branch currents.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.budgets import require_memory
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import FlatCircuit
from circuitlab.netlist.elements import Capacitor, Resistor

__all__ = ["MnaSystem", "assemble", "unit_excitation", "stamp_internal_device", "internal_node_count"]


class _CollectingStamper:
    def __init__(self) -> None:
        self.entries: dict[str, list[tuple[int, int, Any]]] = {"G": [], "C": []}
        self.sources: list[tuple[int, Any, Any, str]] = []
        # (element, first G entry, first C entry, first source) of each element, in order
        self.marks: list[tuple[Any, int, int, int]] = []
        self.replaced: set[str] = set()
        self.muted = False

    def begin_element(self, flat_element: Any) -> None:
        # a device with internal nodes is stamped by assemble itself (_stamp_internal)
        self.muted = bool(self.replaced) and flat_element.path.lower() in self.replaced
        self.marks.append((flat_element, len(self.entries["G"]), len(self.entries["C"]),
                           len(self.sources)))

    def first_not_finite(self) -> tuple[Any, str] | None:
        """The first element whose stamp holds a value that is not finite, and which value."""
        ends = self.marks[1:] + [(None, len(self.entries["G"]), len(self.entries["C"]), len(self.sources))]
        for (element, g0, c0, s0), (_next, g1, c1, s1) in zip(self.marks, ends):
            values = ([("a conductance", e[2]) for e in self.entries["G"][g0:g1]]
                      + [("a capacitance", e[2]) for e in self.entries["C"][c0:c1]]
                      + [("a source value", v) for e in self.sources[s0:s1] for v in e[1:3]])
            for what, value in values:
                if not np.all(np.isfinite(value)):
                    return element, what
        return None

    def add(self, matrix: str, row: int, column: int, value: Any) -> None:
        if row >= 0 and column >= 0 and not self.muted:
            self.entries[matrix].append((row, column, value))

    def add_source(self, row: int, *, dc: Any = 0, ac: Any = 0, name: str = "") -> None:
        if row >= 0:
            self.sources.append((row, dc, ac, name))


@dataclass(frozen=True)
class MnaSystem:
    """Numeric MNA matrices of a flat circuit.

    Attributes
    ----------
    flat
        The flattened circuit.
    G, C
        Real arrays of shape ``batch + (n, n)``, or sparse
        :class:`~circuitlab.analysis.csc.CscMatrix` ``(n, n)`` (``assemble(..., sparse=True)``,
        no batch axis).
    b_dc
        DC excitation, shape ``batch + (n,)``.
    b_ac
        AC excitation phasors (complex), shape ``batch + (n,)``.
    source_rows
        Per independent source name (lower case): list of (row, dc, ac) entries.
    internal_nodes
        Unknowns after the flat circuit's: the internal nodes of linearized devices behind
        their series resistances, ``{"q1#b": index}`` (empty for most circuits).
    """

    flat: FlatCircuit
    G: np.ndarray
    C: np.ndarray
    b_dc: np.ndarray
    b_ac: np.ndarray
    source_rows: Mapping[str, tuple[tuple[int, Any, Any], ...]]
    internal_nodes: Mapping[str, int] = field(default_factory=dict)

    def pad(self, vector: np.ndarray) -> np.ndarray:
        """``vector`` over the flat circuit's unknowns, extended by zeros at the internal nodes."""
        extra = self.size - np.shape(vector)[-1]
        if not extra:
            return vector
        return np.concatenate([vector, np.zeros(np.shape(vector)[:-1] + (extra,), dtype=vector.dtype)],
                              axis=-1)

    @property
    def size(self) -> int:
        """Number of unknowns ``n`` (node voltages, then branch currents)."""
        return self.G.shape[-1]

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Leading batch shape of the matrices (``()`` without array-valued elements)."""
        return tuple(self.G.shape[:-2])

    def excitation(self, source: str | None = None, *, kind: str = "ac") -> np.ndarray:
        """Right-hand side of one source alone (unit-less: its own value), or all sources."""
        if source is None:
            return self.b_ac if kind == "ac" else self.b_dc
        key = source.lower()
        if key not in self.source_rows:
            names = ", ".join(sorted(self.source_rows)) or "none"
            raise AnalysisError(f"no independent source named {source!r} (sources: {names})",
                                source=self.flat.circuit.source)
        b = np.zeros(self.batch_shape + (self.size,), dtype=complex)
        for row, dc, ac in self.source_rows[key]:
            b[..., row] += ac if kind == "ac" else dc
        return b


def assemble(flat: FlatCircuit, values: Mapping[str, Mapping[str, Any]] | None = None, *,
             sparse: bool | None = False) -> MnaSystem:
    """Assemble the MNA system of ``flat`` (numeric domain).

    Parameters
    ----------
    flat
        The flattened circuit; array-valued element values give every matrix
        the broadcast batch shape of the arrays.
    values
        Optional per-element evaluated values by path, overriding the flat
        circuit's, e.g. ``{"D1": {"conductance": g}}`` at an operating point;
        arrays (one value per sample, e.g. from
        :func:`circuitlab.analysis.small_signal.linearize_batch`) add to the
        batch shape like array-valued element values.
    sparse
        ``True``: ``G`` and ``C`` are :class:`~circuitlab.analysis.csc.CscMatrix` (a system
        without a batch axis only); ``None``: sparse from
        :data:`circuitlab.analysis.sparse.SPARSE_FROM` unknowns; ``False`` (default): dense.
        The sparse matrices are checked against the memory budget by their nonzeros and
        the estimated fill of their LU factors, the dense ones by ``n^2``.

    Returns
    -------
    MnaSystem
    """
    if values is None and sparse is not False:
        system = _assemble_by_kind(flat, sparse)
        if system is not None:
            return system
    stamper = _CollectingStamper()
    internal_nodes = _stamp_internal(flat, values, stamper)
    flat.stamp(stamper, values)
    stamper.muted = False
    batch: tuple[int, ...] = ()
    scalar = (float, int, complex)  # the common case, told apart without a numpy call
    for matrix in stamper.entries.values():
        for _, _, value in matrix:
            if type(value) not in scalar and np.ndim(value):
                batch = np.broadcast_shapes(batch, np.shape(value))
    for _, dc, ac, _ in stamper.sources:
        for value in (dc, ac):
            if type(value) not in scalar and np.ndim(value):
                batch = np.broadcast_shapes(batch, np.shape(value))
    n = flat.size + len(internal_nodes)
    if sparse is None:
        from circuitlab.analysis.sparse import use_sparse

        sparse = use_sparse(n, batch)
    if sparse and not batch:
        return _assemble_sparse(flat, stamper, n, internal_nodes)
    count = float(np.prod(batch, dtype=float))
    require_memory(count * n * n * 8.0 * 2 + count * n * 24.0, f"the MNA matrices ({n} unknowns"
                   + (f", batch of {count:,.0f})" if batch else ")"), source=flat.circuit.source)
    arrays = {}
    for name, entries in stamper.entries.items():
        array = np.zeros(batch + (n, n))
        if entries:
            rows = np.array([e[0] for e in entries])
            cols = np.array([e[1] for e in entries])
            if batch:
                data = np.stack([np.broadcast_to(np.asarray(e[2], dtype=float), batch) for e in entries], axis=-1)
                _scatter(array, rows, cols, data)
            else:
                np.add.at(array, (rows, cols), np.array([float(e[2]) for e in entries]))
        arrays[name] = array
    b_dc, b_ac, source_rows = _excitations(flat, stamper, n, batch)
    if not (np.isfinite(arrays["G"]).all() and np.isfinite(arrays["C"]).all()
            and np.isfinite(b_dc).all() and np.isfinite(b_ac).all()):
        raise _not_finite(flat, stamper)
    return MnaSystem(flat, arrays["G"], arrays["C"], b_dc, b_ac, source_rows, internal_nodes)


def _stamp_internal(flat: FlatCircuit, values: Mapping[str, Mapping[str, Any]] | None,
                    stamper: _CollectingStamper) -> dict[str, int]:
    """Stamp the devices whose linearization keeps internal nodes; return those unknowns.

    A device's ``small_signal`` values with ``internal:<terminal>`` keys (the terminals with a
    series resistance behind them, valued by the internal node's position) carry its exact stamp ``Y{i}_{j}``, ``Q{i}_{j}`` over its
    terminals then those internal nodes: the internal nodes become unknowns after the flat
    circuit's (``Q1#b``), so the series resistances meet the junction capacitances at every
    frequency as in ngspice, and the element's own folded stamp is left out.
    """
    internal_nodes: dict[str, int] = {}
    if not values:
        return internal_nodes
    lowered = {key.lower(): value for key, value in values.items()}
    for flat_element in flat.elements:
        path = flat_element.path.lower()
        entry = lowered.get(path) or {}
        # "internal:<terminal>": that internal node's position (one value per sample in a batch)
        behind = sorted((int(np.max(value)), key.split(":", 1)[1]) for key, value in entry.items()
                        if key.startswith("internal:"))
        if not behind:
            continue
        for _, terminal in behind:
            internal_nodes[f"{path}#{terminal}"] = flat.size + len(internal_nodes)
        stamper.begin_element(flat_element)
        stamper.muted = False
        stamp_internal_device(flat, flat_element, entry, internal_nodes, stamper)
        stamper.replaced.add(path)
    return internal_nodes


def internal_node_count(entry: Mapping[str, Any]) -> int:
    """How many internal nodes the small-signal values ``entry`` of one element keep (0 for most).

    Parameters
    ----------
    entry
        One element's small-signal values (its linearization entry); an internal node is a
        key ``internal:<terminal>``.

    Examples
    --------
    >>> internal_node_count({"internal:b": 0, "internal:c": 1, "G0_0": 1e-3})
    2
    """
    return sum(1 for key in entry if key.startswith("internal:"))


def stamp_internal_device(flat: FlatCircuit, flat_element: Any, entry: Mapping[str, Any],
                          internal_nodes: Mapping[str, int], stamper: Any) -> None:
    """Stamp one device's exact small-signal stamp over its terminals and internal nodes.

    Parameters
    ----------
    flat, flat_element
        The flat circuit and the device's flat element.
    entry
        Its small-signal values, with ``internal:<terminal>``, ``Y{i}_{j}``, ``Q{i}_{j}``.
    internal_nodes
        ``{"q1#b": index}`` as :attr:`MnaSystem.internal_nodes`.
    stamper
        Anything with ``add(matrix, row, column, value)``.
    """
    path = flat_element.path.lower()
    behind = sorted((int(np.max(value)), key.split(":", 1)[1]) for key, value in entry.items()
                    if key.startswith("internal:"))
    nodes = [flat.node(name) for name in flat_element.nodes]
    count = getattr(flat_element.element, "terminal_count", len(nodes))
    nodes += [-1] * (count - len(nodes))
    nodes += [internal_nodes[f"{path}#{terminal}"] for _, terminal in behind]
    for i, row in enumerate(nodes):
        for j, column in enumerate(nodes):
            stamper.add("G", row, column, entry[f"Y{i}_{j}"])
            capacitance = entry[f"Q{i}_{j}"]
            if np.any(capacitance):
                stamper.add("C", row, column, capacitance)


def _excitations(flat: FlatCircuit, stamper: _CollectingStamper, n: int,
                 batch: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray, dict[str, tuple]]:
    b_dc = np.zeros(batch + (n,))
    b_ac = np.zeros(batch + (n,), dtype=complex)
    source_rows: dict[str, list[tuple[int, Any, Any]]] = {}
    for row, dc, ac, name in stamper.sources:
        b_dc[..., row] += dc
        b_ac[..., row] += ac
        source_rows.setdefault(name.lower(), []).append((row, dc, ac))
    for flat_element in flat.sources:
        source_rows.setdefault(flat_element.path.lower(), [])
    return b_dc, b_ac, {k: tuple(v) for k, v in source_rows.items()}


def _assemble_sparse(flat: FlatCircuit, stamper: _CollectingStamper, n: int,
                     internal_nodes: Mapping[str, int],
                     triplets: Mapping[str, tuple[np.ndarray, ...]] | None = None) -> MnaSystem | None:
    """The MNA system with CSC ``G`` and ``C``, checked against the memory budget first.

    ``triplets``: the entries as arrays (kind-wise assembly); a value that is not finite then
    gives None, for the per-element path to name the element.
    """
    from circuitlab.analysis.csc import from_triplets
    from circuitlab.analysis.sparse import _BYTES_PER_FACTOR_ENTRY, pattern_fill, sorted_unique

    found = {}
    for name, entries in stamper.entries.items():
        if triplets is not None:
            rows, columns, data = triplets[name]
        else:
            rows = np.array([e[0] for e in entries], dtype=np.int64)
            columns = np.array([e[1] for e in entries], dtype=np.int64)
            data = np.array([float(e[2]) for e in entries], dtype=float)
        if not np.isfinite(data).all():
            if triplets is not None:
                return None
            raise _not_finite(flat, stamper)
        found[name] = rows, columns, data
    # the pattern of G + s C (entries of G or C, explicit zeros too), checked before any matrix
    keys = sorted_unique(np.concatenate([columns * n + rows for rows, columns, _ in found.values()]))
    nonzeros = int(keys.size)
    fill = max(pattern_fill(keys % n, keys // n, n), float(nonzeros))
    need = 3 * 16.0 * nonzeros + _BYTES_PER_FACTOR_ENTRY * fill + 64.0 * n
    require_memory(need, f"the sparse MNA matrices ({n} unknowns, {nonzeros:,} nonzeros) and "
                   "their estimated LU fill", source=flat.circuit.source)
    matrices = {name: from_triplets(rows, columns, data, n) for name, (rows, columns, data) in found.items()}
    b_dc, b_ac, source_rows = _excitations(flat, stamper, n)
    if not (np.isfinite(matrices["G"].data).all() and np.isfinite(matrices["C"].data).all()
            and np.isfinite(b_dc).all() and np.isfinite(b_ac).all()):
        if triplets is not None:
            return None
        raise _not_finite(flat, stamper)
    return MnaSystem(flat, matrices["G"], matrices["C"], b_dc, b_ac, source_rows, internal_nodes)


#: kinds whose stamp is straight-line code over two node indices and a float ``value``: a large
#: network's resistors and capacitors are stamped once per kind with index and value arrays
_BY_KIND = (Resistor, Capacitor)
#: elements of one kind from which that pays (below, the per-element loop is as fast)
_BY_KIND_FROM = 64


class _ArrayStamper:
    """Takes one kind's ``stamp`` called once with arrays: node indices and values of all its
    elements.  Each ``add`` is one entry per element, kept with the elements' positions and the
    add's rank, so the merged entries come in the order the per-element loop makes them."""

    def __init__(self, positions: np.ndarray) -> None:
        self.positions = positions
        self.chunks: dict[str, list[tuple[np.ndarray, ...]]] = {"G": [], "C": []}
        self.rank = 0

    def add(self, matrix: str, row: Any, column: Any, value: Any) -> None:
        row, column = np.asarray(row), np.asarray(column)
        keep = (row >= 0) & (column >= 0)
        data = np.broadcast_to(np.asarray(value, dtype=float), self.positions.shape)
        self.chunks[matrix].append((row[keep], column[keep], data[keep], self.positions[keep],
                                    np.full(int(keep.sum()), self.rank)))
        self.rank += 1

    def add_source(self, row: int, **_: Any) -> None:
        raise _NotByKind


class _NotByKind(Exception):
    """The kind-wise assembly does not apply (the per-element path runs instead)."""


def _assemble_by_kind(flat: FlatCircuit, sparse: bool | None) -> MnaSystem | None:
    """The sparse MNA system with the resistors and capacitors stamped per kind (index arrays);
    None where it does not apply (small, a batch axis, a value that is not finite): there the
    per-element path runs and gives the same system, or its located error."""
    from circuitlab.analysis.sparse import use_sparse

    n = flat.size
    if not (sparse or use_sparse(n)):
        return None
    present = set(flat.element_kinds)
    groups: dict[type, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for kind in _BY_KIND:
        if kind not in present:
            continue
        found = flat.kind_terminals(kind)
        if found is None:
            return None  # elements of one kind with different terminal counts: per element
        positions, terminals = found
        values = flat.values_at(positions.tolist())  # a table's rows stay columns
        if set(map(type, values)) != {float}:
            return None  # a batch of values (Monte Carlo) or an exact one: per element
        if len(positions) >= _BY_KIND_FROM:
            groups[kind] = positions, terminals, np.array(values, dtype=float)
    if not groups:
        return None
    stamped_here = np.ones(len(flat.elements), dtype=bool)
    for positions, _, _ in groups.values():
        stamped_here[positions] = False
    regular = np.flatnonzero(stamped_here).astype(np.int64)
    stamper = _CollectingStamper()
    flat.stamp(stamper, only=regular.tolist())
    scalar = (float, int)
    for matrix in stamper.entries.values():
        if any(type(value) not in scalar and np.ndim(value) for _, _, value in matrix):
            return None
    if any(type(value) not in scalar and np.ndim(value)
           for _, dc, ac, _ in stamper.sources for value in (dc, ac)):
        return None
    chunks: dict[str, list[tuple[np.ndarray, ...]]] = {"G": [], "C": []}
    for index, name in enumerate(("G", "C")):
        entries = stamper.entries[name]
        starts = np.array([mark[1 + index] for mark in stamper.marks] + [len(entries)], dtype=np.int64)
        counts = np.diff(starts)
        chunks[name].append((
            np.array([e[0] for e in entries], dtype=np.int64),
            np.array([e[1] for e in entries], dtype=np.int64),
            np.array([float(e[2]) for e in entries], dtype=float),
            np.repeat(regular, counts),
            np.arange(len(entries), dtype=np.int64) - np.repeat(starts[:-1], counts)))
    elements = flat.elements
    for kind, (positions, terminals, value) in groups.items():
        array_stamper = _ArrayStamper(positions)
        try:
            with np.errstate(all="ignore"):  # a value that is not finite: the per-element path
                elements[int(positions[0])].element.stamp(array_stamper, (terminals[:, 0], terminals[:, 1]),
                                                          (), {"value": value}, None)
        except _NotByKind:
            return None
        for name in ("G", "C"):
            chunks[name] += array_stamper.chunks[name]
    triplets = {}
    for name, parts in chunks.items():
        rows, columns, data, owners, ranks = (np.concatenate(column) for column in zip(*parts))
        order = np.lexsort((ranks, owners))  # element order, then each element's own add order
        triplets[name] = rows[order], columns[order], data[order]
    return _assemble_sparse(flat, stamper, n, {}, triplets)


def _not_finite(flat: FlatCircuit, stamper: _CollectingStamper) -> AnalysisError:
    """The error for an MNA matrix with an entry that is not finite, at the element that stamped it.

    A finite value can still stamp an infinite entry: ``R1 a 0 1e-320`` is a
    conductance of 1e320, beyond the floating-point range.
    """
    found = stamper.first_not_finite()
    if found is None:  # finite stamps that overflow once summed into one entry
        return AnalysisError("the MNA matrix has entries beyond the floating-point range (about "
                             "1.8e308): element values too large or too small to solve",
                             source=flat.circuit.source)
    element, what = found
    origin = element.origin
    return AnalysisError(
        f"{element.element.kind} {element.path} stamps {what} that is not a finite number (its value "
        "is too close to zero or too large for floating point, about 1e-308 to 1.8e308)",
        element=element.path, source=origin.source if origin else flat.circuit.source,
        line=origin.line if origin else None)


def _scatter(array: np.ndarray, rows: np.ndarray, cols: np.ndarray, data: np.ndarray) -> None:
    """array[..., rows[k], cols[k]] += data[..., k], with repeated (row, col) pairs summed."""
    n = array.shape[-1]
    flat_index = rows * n + cols
    view = array.reshape(array.shape[:-2] + (n * n,))
    order = np.argsort(flat_index, kind="stable")
    unique, starts = np.unique(flat_index[order], return_index=True)
    sums = np.add.reduceat(data[..., order], starts, axis=-1)
    view[..., unique] += sums


def unit_excitation(flat: FlatCircuit, source: str) -> np.ndarray:
    """Right-hand side (complex, ``flat.size``) of the source ``source`` alone at 1∠0° AC.

    The source stamps itself with ``ac_magnitude=1``, so the sign convention is its own.

    Parameters
    ----------
    flat
        The flattened circuit.
    source
        Path of the independent source (case-insensitive); AnalysisError listing them if none.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> pump = Circuit.from_spice("pump\\nI1 a b 1m\\nR1 a 0 1k\\nR2 b 0 1k\\n")
    >>> unit_excitation(pump.flatten(), "i1")  # from its first node into its second
    array([-1.+0.j,  1.+0.j])
    """
    matches = [f for f in flat.sources if f.path.lower() == source.lower()]
    if not matches:
        names = ", ".join(f.path for f in flat.sources) or "none"
        raise AnalysisError(f"no independent source named {source!r} (sources: {names})",
                            source=flat.circuit.source)
    flat_element = matches[0]
    stamper = _CollectingStamper()
    nodes = tuple(flat.node(n) for n in flat_element.nodes)
    branches = flat.branch_index[flat_element.path.lower()]
    flat_element.element.stamp(stamper, nodes, branches, {"ac_magnitude": 1.0}, flat.branch_of)
    b = np.zeros(flat.size, dtype=complex)
    for row, _dc, ac, _name in stamper.sources:
        b[row] += ac
    return b
