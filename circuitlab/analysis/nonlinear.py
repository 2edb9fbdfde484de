"""Nonlinear circuits: the split into a linear MNA part plus nonlinear devices,
and the DC operating point by Newton-Raphson.

The system ``G x + C dx/dt = b(t) + N (c(u) + dq(u)/dt)``, ``u = K x`` (linear elements in
``G`` and ``C``, each device of :mod:`circuitlab.devices` a block of controls and outputs):
docs/architecture.md, "Nonlinear devices".

The DC solver is Newton-Raphson on the full MNA system with SPICE junction
limiting (pnjlim) and step damping; when it fails it falls back to gmin
stepping, then to source stepping, then to pseudo-transient continuation (as
SPICE simulators do), records which aid converged it, and finally raises a
:class:`~circuitlab.errors.ConvergenceError` naming the unknowns with the largest
residuals and last updates and the device that did not settle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.analysis.components import Blocks, CooMatrix
from circuitlab.analysis.csc import as_csc
from circuitlab.analysis.dense import DenseStamper
from circuitlab.analysis.device_instances import DeviceContext, device_instance
from circuitlab.analysis.lu import SPARSE_FROM, solve_dense_or_sparse  # noqa: F401 (SPARSE_FROM re-exported)
from circuitlab.data_classes import dataclass
from circuitlab.devices import DEVICES, DeviceInstance, kind_index
from circuitlab.errors import AnalysisError, ConvergenceError
from circuitlab.netlist.circuit import FlatCircuit, FlatElement
from circuitlab.netlist.flatten import component_labels
from circuitlab.netlist import registry

__all__ = [
    "NonlinearSystem",
    "Port",
    "build_system",
    "element_components",
    "solve_dc",
    "solve_operating_point",
    "circuit_env",
    "DEFAULT_GMIN",
    "CLAMP_FACTOR",
    "CONVERGENCE_AIDS",
    "dc_waveforms",
]

DEFAULT_GMIN = 1e-12
CLAMP_FACTOR = DEVICES["opamp"].CLAMP_FACTOR


@dataclass(frozen=True)
class Port:
    """One device output: who owns it and the first control of its device (for messages)."""

    element: str
    device: int
    plus: int
    minus: int
    label: str


@dataclass(frozen=True)
class NonlinearSystem:
    """Linear MNA matrices plus nonlinear ports of a flat circuit (numeric, unbatched).

    Attributes
    ----------
    flat
        The flattened circuit.
    names
        Labels of the unknowns: ``flat.unknown_names`` then internal nodes.
    G, C
        Linear conductance and capacitance matrices, ``(n, n)``: dense,
        :class:`~circuitlab.analysis.csc.CscMatrix`, or
        a :class:`~circuitlab.analysis.components.CooMatrix` (``build_system(split=True)``).
    sources
        Independent sources (flat elements) in order.
    source_rows
        ``(source index, row, coefficient)`` triples: ``b[row] += coefficient * value(source)``.
    dc_values, has_dc
        DC value of each source and whether it was given explicitly.
    injection
        ``N``, shape ``(n, O)``: one column per device output.
    plus, minus
        Controlling unknowns of every control (``-1`` is ground), shape ``(P,)``.
    devices
        The placed devices (:class:`~circuitlab.devices.DeviceInstance`), in order.
    kinds, parameters
        Kind number of each device (:func:`~circuitlab.devices.kind_index`) and their
        parameter rows ``(D, W)`` (zero-padded to the widest row).
    control_offsets, output_offsets
        Device ``d`` owns controls ``control_offsets[d]:control_offsets[d + 1]`` and
        outputs ``output_offsets[d]:output_offsets[d + 1]``.
    ports
        :class:`Port` descriptions of the outputs.
    is_node
        Whether each unknown is a node voltage (else a branch current).
    """

    flat: FlatCircuit
    names: tuple[str, ...]
    G: np.ndarray
    C: np.ndarray
    sources: tuple[FlatElement, ...]
    source_rows: tuple[tuple[int, int, float], ...]
    dc_values: np.ndarray
    has_dc: np.ndarray
    injection: np.ndarray
    plus: np.ndarray
    minus: np.ndarray
    devices: tuple[DeviceInstance, ...]
    kinds: np.ndarray
    parameters: np.ndarray
    control_offsets: np.ndarray
    output_offsets: np.ndarray
    ports: tuple[Port, ...]
    is_node: np.ndarray
    gmin: float = DEFAULT_GMIN
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number ``n`` of unknowns (node voltages, branch currents, internal nodes)."""
        return self.G.shape[0]

    @property
    def port_count(self) -> int:
        """Number ``O`` of device outputs (columns of :attr:`injection`)."""
        return len(self.ports)

    @property
    def control_count(self) -> int:
        """Number ``P`` of device controls (rows of :meth:`incidence`)."""
        return len(self.plus)

    def device_of_output(self, output: int) -> int:
        """The index of the device that owns output ``output``."""
        return int(np.searchsorted(self.output_offsets, output, side="right") - 1)

    def rhs(self, values: np.ndarray) -> np.ndarray:
        """Right-hand side ``b`` for source values ``values`` (one per source)."""
        b = np.zeros(self.size)
        for source, row, coefficient in self.source_rows:
            b[row] += coefficient * values[source]
        return b

    def jacobian_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """``(outputs, controls)``: the entries of the devices' Jacobian ``dc/du`` that may be
        nonzero (every output with every control of its own device)."""
        outputs: list[int] = []
        controls: list[int] = []
        for d in range(len(self.devices)):
            for k in range(self.output_offsets[d], self.output_offsets[d + 1]):
                for j in range(self.control_offsets[d], self.control_offsets[d + 1]):
                    outputs.append(k)
                    controls.append(j)
        return np.array(outputs, dtype=np.int64), np.array(controls, dtype=np.int64)

    def port_voltages(self, x: np.ndarray) -> np.ndarray:
        """``u = x[plus] - x[minus]`` with ground as zero."""
        extended = np.append(x, 0.0)
        return extended[self.plus] - extended[self.minus]

    def _plan(self) -> list[tuple[Any, int, int, int, int, np.ndarray]]:
        """``(module, c0, c1, o0, o1, parameters)`` of every device, as plain ints.

        The offsets are kept in ``extra`` (plain data, so a system still pickles); the modules
        are looked up once per call.
        """
        offsets = self.extra.get("offsets")
        if offsets is None:
            controls, outputs = self.control_offsets.tolist(), self.output_offsets.tolist()
            offsets = [(device.kind, controls[d], controls[d + 1], outputs[d], outputs[d + 1])
                       for d, device in enumerate(self.devices)]
            if isinstance(self.extra, dict):
                self.extra["offsets"] = offsets
        modules = {kind: DEVICES[kind] for kind in {entry[0] for entry in offsets}}
        parameters = self.parameters
        return [(modules[kind], c0, c1, o0, o1, parameters[d])
                for d, (kind, c0, c1, o0, o1) in enumerate(offsets)]

    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(c, dc/du, q, dq/du)`` of every output at controls ``u``.

        ``c`` and ``q`` have shape ``(O,)``; ``dc/du`` and ``dq/du`` are ``(O, P)``,
        block-diagonal by device.
        """
        outputs, controls = self.port_count, self.control_count
        c = np.zeros(outputs)
        g = np.zeros((outputs, controls))
        q = np.zeros(outputs)
        cq = np.zeros((outputs, controls))
        u = np.asarray(u, dtype=float)
        zeros = np.zeros
        for module, c0, c1, o0, o1, parameters in self._plan():
            block_g = zeros((o1 - o0, c1 - c0))
            block_cq = zeros((o1 - o0, c1 - c0))
            module.evaluate(u[c0:c1], parameters, c[o0:o1], block_g, q[o0:o1], block_cq)
            g[o0:o1, c0:c1] = block_g
            cq[o0:o1, c0:c1] = block_cq
        return c, g, q, cq

    def limit(self, u_new: np.ndarray, u_old: np.ndarray) -> tuple[np.ndarray, bool]:
        """Every device's limiting of a Newton update of the controls: ``(u, any limited)``."""
        u = np.array(u_new, dtype=float)
        limited_any = False
        empty = np.empty
        for module, c0, c1, _, _, parameters in self._plan():
            out = empty(c1 - c0)
            limited_any |= bool(module.limit(u_new[c0:c1], u_old[c0:c1], parameters, out))
            u[c0:c1] = out
        return u, limited_any

    def initial_controls(self, u: np.ndarray) -> tuple[np.ndarray, bool]:
        """The controls of a first Newton iterate from zero (junctions at vcrit, SPICE MODEINITJCT).

        Devices with an ``initial_controls(p, out)`` hook set theirs; the others keep ``u``.
        """
        u = np.array(u, dtype=float)
        limited_any = False
        for d, device in enumerate(self.devices):
            hook = getattr(device.module, "initial_controls", None)
            if hook is None:
                continue
            c0, c1 = self.control_offsets[d], self.control_offsets[d + 1]
            out = np.array(u[c0:c1])
            limited_any |= bool(hook(self.parameters[d], out))
            u[c0:c1] = out
        return u, limited_any

    def incidence(self) -> np.ndarray:
        """``K`` with ``u = K x``, shape ``(P, n)``."""
        K = np.zeros((self.control_count, self.size))
        for j in range(self.control_count):
            if self.plus[j] >= 0:
                K[j, self.plus[j]] += 1
            if self.minus[j] >= 0:
                K[j, self.minus[j]] -= 1
        return K

    def describe_unknown(self, index: int) -> str:
        """Human label of unknown ``index``: ``node 'out'`` or ``branch current of V1``."""
        name = self.names[index]
        if name.startswith("v("):
            return f"node {name[2:-1]!r}"
        return f"branch current of {name[2:-1]}"

    def location(self, element: str | None) -> dict[str, Any]:
        """``source`` and ``line`` of ``element``'s card for an error (the netlist file if unknown).

        A subcircuit internal (``X1.D1``) is located at its card in the ``.subckt``
        body, which may be in an included file.
        """
        where: dict[str, Any] = {"source": self.flat.circuit.source}
        if element is None:
            return where
        path = element.split("#")[0]
        origin = next((f.origin for f in self.flat.elements if f.path.lower() == path.lower()), None)
        if origin is not None:
            where = {"source": origin.source, "line": origin.line}
        return where

    def element_at(self, index: int) -> str | None:
        """An element connected to unknown ``index`` (a nonlinear one if possible)."""
        for port in self.ports:
            if index in (port.plus, port.minus):
                return port.element
        name = self.names[index]
        if name.startswith("i("):
            return name[2:-1]
        node = name[2:-1].lower()
        for flat in self.flat.elements:
            if any(n.lower() == node for n in flat.nodes):
                return flat.path
        if "#" in node:
            return name[2:-1].split("#")[0]
        return None


def _not_finite_stamp(element: FlatElement | None) -> AnalysisError:
    """A stamp that is not finite (``R1 a 0 1e-320`` is a conductance of 1e320), at its element."""
    if element is None:
        return AnalysisError("the MNA matrix has an entry that is not a finite number")
    return AnalysisError(
        f"{element.element.kind} {element.path} stamps a value that is not a finite number (its value "
        "is too close to zero or too large for floating point, about 1e-308 to 1.8e308)",
        element=element.path, **_origin(element))


def circuit_env(circuit: Any) -> dict[str, Any]:
    """Global ``.param`` values of ``circuit`` (numeric).

    The environment in which waveform arguments, ``.ic`` values and
    ``.model`` parameters written as expressions are evaluated.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` (its top-level
        ``.param`` cards are used; subcircuit parameters are not).

    Returns
    -------
    dict
        Lower-case parameter name -> float, evaluated in dependency order;
        empty without ``.param`` cards.

    Raises
    ------
    ValueParseError
        For an expression that cannot be evaluated (unknown name, circular
        definitions), naming the ``.param``.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> c = Circuit.from_spice("t\\n.param rload=2k gain={rload/1k}\\nV1 a 0 1\\nR1 a 0 {rload}\\n")
    >>> circuit_env(c)
    {'rload': 2000.0, 'gain': 2.0}
    """
    if not circuit.params:
        return {}
    from circuitlab.netlist.evaluation import ValueEvaluator

    return ValueEvaluator("numeric").resolve(circuit.params, {}, {}, "")


def _scalar(value: Any, what: str, path: str) -> float:
    array = np.asarray(value, dtype=float)
    if array.ndim:
        raise AnalysisError(f"{what} is a batch of values: nonlinear analyses take one circuit "
                            "at a time (loop over the samples)", element=path)
    return float(array)


def _origin(element: FlatElement) -> dict[str, Any]:
    origin = element.origin
    return {"source": origin.source, "line": origin.line} if origin is not None else {}


class _TripletStamper:
    """The stamps of one circuit as COO triplets, made dense or sparse once the layout is chosen.

    The same ``add`` as :class:`~circuitlab.analysis.dense.DenseStamper` and
    :class:`~circuitlab.analysis.sparse.SparseStamper`, each entry kept with the position of the
    element that stamped it (:attr:`owner`); the resistors and capacitors of a large circuit
    come as arrays (:meth:`add_arrays`).  :meth:`arrays` puts every entry back in the order of
    the elements, so sums come out as the dense stamper's ``+=`` makes them.
    """

    def __init__(self, size: int, *, not_finite: Any) -> None:
        self.size = size
        self.not_finite = not_finite
        self.current: Any = None
        self.owner = -1  # position of the element stamping (in flat.elements)
        self.entries: dict[str, tuple[list[int], list[int], list[float], list[int]]] = {
            "G": ([], [], [], []), "C": ([], [], [], [])}
        self.chunks: dict[str, list[tuple[np.ndarray, ...]]] = {"G": [], "C": []}
        self._merged: dict[str, tuple[np.ndarray, ...]] = {}

    def add(self, matrix: str, row: int, column: int, value: Any) -> None:
        if row >= 0 and column >= 0:
            if type(value) is float:  # the common case, without a numpy call
                number = value
            else:
                array = np.asarray(value, dtype=float)
                if array.ndim:
                    raise AnalysisError("element values are a batch (Monte Carlo axis): nonlinear and "
                                        "transient analyses take one circuit at a time")
                number = float(array)
            if not math.isfinite(number):
                raise self.not_finite(self.current)
            rows, columns, values, owners = self.entries[matrix]
            rows.append(row)
            columns.append(column)
            values.append(number)
            owners.append(self.owner)

    def add_source(self, row: int, *, dc: Any = 0, ac: Any = 0, name: str = "") -> None:
        """Sources are collected by :func:`build_system`."""

    def add_arrays(self, matrix: str, rows: np.ndarray, columns: np.ndarray, values: np.ndarray,
                   owners: np.ndarray, rank: int) -> None:
        keep = (rows >= 0) & (columns >= 0)
        self.chunks[matrix].append((rows[keep], columns[keep], values[keep], owners[keep],
                                    np.full(int(keep.sum()), rank, dtype=np.int64)))

    def arrays(self, matrix: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(rows, columns, values, owners)`` of every entry, in element order."""
        if matrix not in self._merged:
            rows, columns, values, owners = self.entries[matrix]
            owners = np.array(owners, dtype=np.int64)
            parts = [(np.array(rows, dtype=np.int64), np.array(columns, dtype=np.int64),
                      np.array(values, dtype=float), owners)]
            if self.chunks[matrix]:
                # each element's own adds keep their order: rank within its run of entries
                starts = np.flatnonzero(np.diff(owners, prepend=-1))
                counts = np.diff(np.append(starts, owners.size))
                ranks = [np.arange(owners.size, dtype=np.int64) - np.repeat(starts, counts)]
                parts += [chunk[:4] for chunk in self.chunks[matrix]]
                ranks += [chunk[4] for chunk in self.chunks[matrix]]
                merged = [np.concatenate(column) for column in zip(*parts)]
                order = np.lexsort((np.concatenate(ranks), merged[3]))
                parts = [[column[order] for column in merged]]
            self._merged[matrix] = tuple(parts[0])
        return self._merged[matrix]

    def touches(self) -> tuple[np.ndarray, np.ndarray]:
        """``(element positions, unknowns)``: every row and column each element stamps."""
        owners, unknowns = [], []
        for matrix in ("G", "C"):
            rows, columns, _, owner = self.arrays(matrix)
            owners += [owner, owner]
            unknowns += [rows, columns]
        return np.concatenate(owners), np.concatenate(unknowns)

    def pattern(self, matrix: str) -> tuple[np.ndarray, np.ndarray]:
        rows, columns, values, _ = self.arrays(matrix)
        nonzero = values != 0
        return rows[nonzero], columns[nonzero]

    def triplets(self, matrix: str) -> CooMatrix:
        rows, columns, values, _ = self.arrays(matrix)
        return CooMatrix(self.size, rows, columns, values)

    def sparse(self, matrix: str) -> Any:
        from circuitlab.analysis.csc import from_triplets

        rows, columns, values, _ = self.arrays(matrix)
        return from_triplets(rows, columns, values, self.size)


class _KindStamper:
    """Takes one kind's ``stamp`` called once with arrays (node indices and values of all its
    elements) into a :class:`_TripletStamper`, each ``add`` ranked after the previous one."""

    def __init__(self, target: _TripletStamper, positions: np.ndarray) -> None:
        self.target = target
        self.positions = positions
        self.rank = 0

    def add(self, matrix: str, row: Any, column: Any, value: Any) -> None:
        values = np.broadcast_to(np.asarray(value, dtype=float), self.positions.shape)
        self.target.add_arrays(matrix, np.asarray(row), np.asarray(column), values, self.positions,
                               self.rank)
        self.rank += 1

    def add_source(self, row: int, **_: Any) -> None:
        raise TypeError("a source is stamped element by element")


#: linear kinds whose stamp is straight-line code over two nodes and a float ``value``, stamped
#: once per kind with arrays from this many elements (a board's resistors and capacitors)
_BY_KIND_FROM = 64


def _stamp_by_kind(flat: FlatCircuit, stamper: _TripletStamper, node: Any,
                   placed: Mapping[str, Any]) -> set[int]:
    """Stamp the resistors and capacitors of ``flat`` kind by kind; the positions stamped."""
    from circuitlab.netlist.elements import Capacitor, Resistor

    groups: dict[type, list[int]] = {}
    for position, item in enumerate(flat.elements):
        kind = type(item.element)
        if (kind is Resistor or kind is Capacitor) and len(item.values) == 1 \
                and type(item.values.get("value")) is float and item.path.lower() not in placed:
            groups.setdefault(kind, []).append(position)
    done: set[int] = set()
    for kind, positions in groups.items():
        if len(positions) < _BY_KIND_FROM:
            continue
        elements = [flat.elements[p] for p in positions]
        value = np.array([e.values["value"] for e in elements], dtype=float)
        first = np.array([node(e.nodes[0]) for e in elements], dtype=np.int64)
        second = np.array([node(e.nodes[1]) for e in elements], dtype=np.int64)
        with np.errstate(all="ignore"):
            finite = np.isfinite(value) & (value != 0) & np.isfinite(1.0 / value)
        if not finite.all():  # left to the element-by-element stamps, which name the element
            continue
        elements[0].element.stamp(_KindStamper(stamper, np.array(positions, dtype=np.int64)),
                                  (first, second), (), {"value": value}, None)
        done.update(positions)
    return done


def _dc_labels(size: int, rows: np.ndarray, columns: np.ndarray, system: Any) -> np.ndarray:
    """Component labels of the DC equations: unknowns ``0..n-1``, then one vertex per device.

    ``rows``/``columns`` (matrix entries) join their ends; device ``d`` (vertex ``n + d``) joins
    its controls' unknowns and the rows its outputs enter, so a device and everything its
    Jacobian block couples lie in one component.  ``system`` gives ``plus``, ``minus``, the
    offsets and the injection (:func:`_injected`).
    """
    devices = len(system.control_offsets) - 1
    of_control = size + np.repeat(np.arange(devices, dtype=np.int64), np.diff(system.control_offsets))
    injected_rows, injected_outputs = _injected(system)
    of_output = size + np.repeat(np.arange(devices, dtype=np.int64), np.diff(system.output_offsets))
    edge_rows = np.concatenate([rows, of_control, of_control, of_output[injected_outputs]])
    edge_columns = np.concatenate([columns, system.plus, system.minus, injected_rows])
    return component_labels(size + devices, edge_rows, edge_columns)


def _injected(system: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, outputs)`` of the injection's entries: the devices' own lists, else its nonzeros."""
    pairs = system.extra.get("injected")
    if pairs is None:
        pairs = np.nonzero(system.injection)
    return pairs


def _system_labels(system: NonlinearSystem) -> np.ndarray:
    """:func:`_dc_labels` of ``system`` (kept in ``system.extra``)."""
    labels = system.extra.get("dc_labels")
    if labels is None:
        from circuitlab.analysis.sparse import is_sparse

        if isinstance(system.G, CooMatrix):
            nonzero = system.G.values != 0
            rows, columns = system.G.rows[nonzero], system.G.columns[nonzero]
        elif is_sparse(system.G):
            entries = as_csc(system.G)
            nonzero = entries.data != 0
            rows, columns = entries.indices[nonzero], entries.column_of_entries()[nonzero]
        else:
            rows, columns = np.nonzero(system.G)
        labels = _dc_labels(system.size, rows, columns, system)
        system.extra["dc_labels"] = labels
    return labels


def element_components(system: NonlinearSystem) -> tuple[np.ndarray, np.ndarray] | None:
    """The independent components of the small-signal equations (``G``, ``C``, devices), per unknown and element.

    Parameters
    ----------
    system
        A system of :func:`build_system` with ``split=True`` kept as triplets.

    Returns
    -------
    (labels, element_labels) or None
        The label of every unknown and of every element of ``system.flat`` (``-1``: it stamps
        nothing); None for another system or an element spanning two components.
    """
    found = system.extra.get("element_unknowns")
    if found is None or not isinstance(system.G, CooMatrix) or not isinstance(system.C, CooMatrix):
        return None
    n = system.size
    labels = _dc_labels(n, np.concatenate([system.G.rows, system.C.rows]),
                        np.concatenate([system.G.columns, system.C.columns]), system)[:n]
    owners, unknowns = found
    count = len(system.flat.elements)
    low = np.full(count, n, dtype=np.int64)
    high = np.full(count, -1, dtype=np.int64)
    np.minimum.at(low, owners, labels[unknowns])
    np.maximum.at(high, owners, labels[unknowns])
    if np.any((high >= 0) & (low != high)):
        return None
    return labels, np.where(high >= 0, low, -1)


def build_system(flat: FlatCircuit, *, gmin: float = DEFAULT_GMIN,
                 sparse: bool | None = False, split: bool = False) -> NonlinearSystem:
    """Split ``flat`` into linear MNA matrices and nonlinear devices.

    Every element whose class names a ``device_kind`` is placed by
    :func:`circuitlab.analysis.device_instances.device_instance` (internal nodes,
    series resistances, controls and output injections); devices take their
    parameters at the simulation temperature of the netlist (``.temp`` or
    ``.options temp=``, TNOM from the model or ``.options tnom=``; see
    :func:`circuitlab.analysis.directives.simulation_temperature`), as ngspice does.

    Parameters
    ----------
    flat
        A numeric flattened circuit (no batch axis).
    gmin
        Conductance in parallel with every junction (SPICE GMIN).
    sparse
        ``G`` and ``C`` as :class:`~circuitlab.analysis.csc.CscMatrix` (``True``), dense arrays (``False``,
        the default, which the transient kernel needs) or sparse from
        :data:`circuitlab.analysis.sparse.SPARSE_FROM` unknowns (``None``).  Dense
        matrices are checked against the memory budget (``n^2`` each).
    split
        With ``sparse=None`` from ``SPARSE_FROM`` unknowns: ``G`` and ``C`` kept as their stamps
        (:class:`~circuitlab.analysis.components.CooMatrix`) when the circuit falls apart into
        independent components (channels sharing only ground) of fewer than ``SPARSE_FROM``
        unknowns each, which the DC solver factors block by block, and the components recorded
        (:func:`element_components`; :mod:`circuitlab.analysis.components`).
    """
    if flat.domain != "numeric":
        raise AnalysisError("nonlinear analyses need a numeric circuit")
    names = list(flat.unknown_names)
    context: DeviceContext | None = None
    placed: dict[str, DeviceInstance] = {}
    for element in flat.elements:
        if getattr(element.element, "device_kind", None) is None:
            continue
        if context is None:
            from circuitlab.analysis.directives import simulation_temperature

            temperature, nominal = simulation_temperature(flat.circuit)  # .temp, .options
            context = DeviceContext(flat=flat, names=names, gmin=gmin, temperature=temperature,
                                    nominal=nominal, env=circuit_env(flat.circuit))
        context.branches = flat.branch_index[element.path.lower()]
        instance = device_instance(element, context)
        if instance is not None:
            placed[element.path.lower()] = instance
    size = len(names)
    from circuitlab.analysis.sparse import SPARSE_FROM as ASSEMBLY_SPARSE_FROM, SparseStamper, use_sparse

    if split and sparse is None and use_sparse(size):
        stamper: Any = _TripletStamper(size, not_finite=_not_finite_stamp)
    elif use_sparse(size) if sparse is None else sparse:
        stamper = SparseStamper(size, not_finite=_not_finite_stamp)
    else:
        from circuitlab.budgets import require_memory

        require_memory(16.0 * size * size, f"the dense MNA matrices of the nonlinear system ({size:,} "
                       "unknowns)", source=flat.circuit.source)
        stamper = DenseStamper(size, not_finite=_not_finite_stamp)
    sources: list[FlatElement] = []
    source_rows: list[tuple[int, int, float]] = []
    dc_values: list[float] = []
    has_dc: list[bool] = []
    devices: list[DeviceInstance] = []
    index_of: dict[str, int] = {}  # node name as written -> unknown index, looked up once
    branch_index = flat.branch_index

    def node(name: str) -> int:
        index = index_of.get(name)
        if index is None:
            index = index_of[name] = flat.node(name)
        return index

    split_up = isinstance(stamper, _TripletStamper)
    own: list[tuple[int, int]] = []  # (element position, unknown) of each element's own unknowns
    by_kind = _stamp_by_kind(flat, stamper, node, placed) if split_up else set()
    for position, element in enumerate(flat.elements):
        if by_kind and position in by_kind:
            continue
        stamper.current = element
        stamper.owner = position
        path = element.path.lower()
        instance = placed.get(path)
        if instance is not None:
            for matrix, row, column, value in instance.stamps:
                stamper.add(matrix, row, column, value)
            devices.append(instance)
            if split_up:
                own += [(position, u) for pair in instance.controls for u in pair]
                own += [(position, u) for column in instance.injections for u in column]
            continue
        nodes = tuple(node(n) for n in element.nodes)
        branches = branch_index[path]
        if split_up:
            own += [(position, u) for u in nodes + branches]
        device = element.element
        device.stamp(stamper, nodes, branches, element.values, flat.branch_resolver(element.path))
        if registry.is_source(device):
            index = len(sources)
            sources.append(element)
            given = "dc" in element.values and element.values["dc"] is not None
            dc_values.append(_scalar(element.values.get("dc", 0.0) or 0.0, "the source value",
                                     element.path))
            has_dc.append(bool(given))
            if registry.is_a(device, registry.VOLTAGE_SOURCE):
                source_rows.append((index, branches[0], 1.0))
            else:
                if nodes[0] >= 0:
                    source_rows.append((index, nodes[0], -1.0))
                if nodes[1] >= 0:
                    source_rows.append((index, nodes[1], 1.0))
    plus = [p for d in devices for p, _ in d.controls]
    minus = [m for d in devices for _, m in d.controls]
    control_offsets = np.cumsum([0] + [len(d.controls) for d in devices]).astype(np.int64)
    output_offsets = np.cumsum([0] + [len(d.injections) for d in devices]).astype(np.int64)
    ports: list[Port] = []
    for index, d in enumerate(devices):
        for k in range(len(d.injections)):
            local = k if k < len(d.controls) else 0
            label = d.labels[k] if k < len(d.labels) else f"{d.kind} {d.element} output {k}"
            ports.append(Port(d.element, index, d.controls[local][0], d.controls[local][1], label))
    injection = np.zeros((size, len(ports)))
    injected: list[tuple[int, int]] = []
    column_index = 0
    for d in devices:
        for column in d.injections:
            for row_index, value in column.items():
                if row_index >= 0:
                    injection[row_index, column_index] += value
                    injected.append((row_index, column_index))
            column_index += 1
    width = max([len(d.parameters) for d in devices], default=0)
    parameters = np.zeros((len(devices), width))
    for index, d in enumerate(devices):
        parameters[index, :len(d.parameters)] = d.parameters
    is_node = np.array([name.startswith("v(") for name in names], dtype=bool)
    plus_array = np.array(plus, dtype=np.int64)
    minus_array = np.array(minus, dtype=np.int64)
    entries = np.array(injected, dtype=np.int64).reshape(-1, 2)
    extra: dict[str, Any] = {"injected": (entries[:, 0], entries[:, 1])}
    if isinstance(stamper, _TripletStamper):
        from types import SimpleNamespace

        rows, columns = stamper.pattern("G")
        labels = _dc_labels(size, rows, columns, SimpleNamespace(
            plus=plus_array, minus=minus_array, control_offsets=control_offsets,
            output_offsets=output_offsets, injection=injection, extra=extra))
        blocks = Blocks.from_labels(labels[:size])
        owners, unknowns = stamper.touches()
        pairs = np.array(own, dtype=np.int64).reshape(-1, 2)
        keep = pairs[:, 1] >= 0
        extra.update({"dc_labels": labels,
                      "element_unknowns": (np.concatenate([pairs[keep, 0], owners]),
                                           np.concatenate([pairs[keep, 1], unknowns]))})
        if blocks.largest < ASSEMBLY_SPARSE_FROM:  # kept as triplets, factored block by block
            G, C = stamper.triplets("G"), stamper.triplets("C")
            extra["dc_blocks"] = blocks
        else:
            G, C = stamper.sparse("G"), stamper.sparse("C")
    else:
        G, C = stamper.G, stamper.C
    return NonlinearSystem(
        flat=flat,
        names=tuple(names),
        G=G,
        C=C,
        sources=tuple(sources),
        source_rows=tuple(source_rows),
        dc_values=np.array(dc_values, dtype=float),
        has_dc=np.array(has_dc, dtype=bool),
        injection=injection,
        plus=plus_array,
        minus=minus_array,
        devices=tuple(devices),
        kinds=np.array([kind_index(d.kind) for d in devices], dtype=np.int64),
        parameters=parameters,
        control_offsets=control_offsets,
        output_offsets=output_offsets,
        ports=tuple(ports),
        is_node=is_node,
        gmin=gmin,
        extra=extra,
    )


# ---------------------------------------------------------------- DC Newton
@dataclass
class _NewtonOutcome:
    x: np.ndarray
    converged: bool
    iterations: int
    worst_unknown: int
    worst_port: int
    singular: Exception | None = None
    last_update: np.ndarray | None = None


def _newton(
    system: NonlinearSystem,
    b: np.ndarray,
    x0: np.ndarray,
    *,
    shunt: float,
    clamp_rows: np.ndarray | None,
    clamp_values: np.ndarray | None,
    reltol: float,
    vntol: float,
    abstol: float,
    max_iterations: int,
    anchor: tuple[float, np.ndarray] | None = None,
) -> _NewtonOutcome:
    """Newton-Raphson on ``G x - b - N c(K x) = 0`` with junction limiting and damping.

    ``shunt`` adds a conductance from every node to ground (gmin stepping); ``anchor``
    ``(g, x_previous)`` adds ``g (x - x_previous)`` on every node row, the backward-Euler
    companion of a pseudo-capacitance ``g h`` (pseudo-transient continuation).
    """
    from circuitlab.analysis.sparse import Jacobian, is_sparse, use_sparse

    diagonal = np.zeros(system.size)
    rhs_base = b.copy()
    node_rows = np.flatnonzero(system.is_node)
    if shunt:
        diagonal[node_rows] += shunt
    if anchor is not None:
        diagonal[node_rows] += anchor[0]
        rhs_base[node_rows] += anchor[0] * anchor[1][node_rows]
    if clamp_rows is not None and clamp_rows.size:
        diagonal[clamp_rows] += _IC_CONDUCTANCE
        rhs_base[clamp_rows] += _IC_CONDUCTANCE * clamp_values
    N = system.injection
    K = system.incidence()
    jacobian = None
    blocks = None if is_sparse(system.G) or not use_sparse(system.size) else _dc_blocks(system)
    system_G = system.G.toarray() if blocks is None and isinstance(system.G, CooMatrix) else system.G
    if blocks is not None:
        # independent components, each small: dense blocks, factored by one batched call per size
        jacobian = _BlockJacobian(system, blocks, diagonal)
        if isinstance(system_G, CooMatrix):
            G = system_G.plus_diagonal(diagonal)
        else:
            G = system_G.copy()
            diagonal_at = np.flatnonzero(diagonal)
            G[diagonal_at, diagonal_at] += diagonal[diagonal_at]
    elif is_sparse(system_G) or use_sparse(system.size):
        # one fixed pattern for every iteration: G + diag(d) - N diag(g) K, data updated in place
        jacobian = Jacobian(as_csc(system_G), diagonal, N, K, pairs=system.jacobian_pairs())
        G = jacobian.G
    else:
        G = system_G.copy()
        diagonal_at = np.flatnonzero(diagonal)
        G[diagonal_at, diagonal_at] += diagonal[diagonal_at]
    x = x0.copy()
    u_used = system.port_voltages(x)
    tolerance_abs = np.where(system.is_node, vntol, abstol)
    worst_unknown = 0
    worst_port = -1
    previous_residual = math.inf
    last_update = np.zeros_like(x)
    evaluate = _LastEvaluation(system)
    for iteration in range(1, max_iterations + 1):
        u_new = system.port_voltages(x)
        if iteration > 1 or x0.any():
            u, limited_any = system.limit(u_new, u_used)
        else:  # first iteration from zero: junctions start at vcrit (SPICE MODEINITJCT)
            u, limited_any = system.initial_controls(u_new)
        c, g, _, _ = evaluate(u)
        J = G - (N @ g) @ K if jacobian is None else jacobian.matrix(g)
        rhs = rhs_base + N @ (c - g @ u)
        try:
            if blocks is not None:
                x_new = jacobian.solve(J, rhs)
            else:
                x_new = solve_dense_or_sparse(J, rhs, key=None if jacobian is None else jacobian.key)
        except np.linalg.LinAlgError:
            from circuitlab.analysis.linear import singular_matrix_error

            if blocks is not None:
                J = (G.toarray() if isinstance(G, CooMatrix) else G) - (N @ g) @ K

            # a Jacobian singular at this iterate (a junction switched off, an op-amp with
            # its feedback cut) may not be singular along a continuation path: report it
            # to the caller, which tries the convergence aids before giving up
            error = singular_matrix_error(J, "DC", system.flat, names=system.names)
            return _NewtonOutcome(x, False, iteration, worst_unknown, worst_port, singular=error)
        if not np.all(np.isfinite(x_new)):
            return _NewtonOutcome(x, False, iteration, int(np.argmax(~np.isfinite(x_new))), -1)
        delta = x_new - x
        # damping: shrink steps that make the (unlimited) residual grow a lot
        residual = _residual_norm(system, G, rhs_base, x_new, evaluate)
        factor = 1.0
        while residual > 10 * previous_residual and factor > 1 / 64 and not limited_any:
            factor /= 2
            residual = _residual_norm(system, G, rhs_base, x + factor * delta, evaluate)
        x_new = x + factor * delta
        previous_residual = residual
        scale = np.maximum(np.abs(x_new), np.abs(x))
        allowed = reltol * scale + tolerance_abs
        excess = np.abs(x_new - x) / allowed
        # report a node voltage if one has not settled (more telling than a branch current)
        node_excess = np.where(system.is_node, excess, -1.0)
        worst_unknown = int(np.argmax(node_excess if node_excess.max() > 1.0 else excess))
        converged = bool(np.all(excess <= 1.0)) and not limited_any and factor == 1.0
        # device currents must agree with their linearization
        u_next = system.port_voltages(x_new)
        c_next, _, _, _ = evaluate(u_next)
        predicted = c + g @ (u_next - u)
        device_excess = np.abs(c_next - predicted) / (reltol * np.maximum(np.abs(c_next),
                                                                           np.abs(predicted)) + abstol)
        if device_excess.size:
            worst_port = int(np.argmax(device_excess))
            converged = converged and bool(np.all(device_excess <= 1.0))
        u_used = u
        last_update = x_new - x
        x = x_new
        if converged:
            return _NewtonOutcome(x, True, iteration, worst_unknown, worst_port)
    return _NewtonOutcome(x, False, max_iterations, worst_unknown, worst_port,
                          last_update=last_update)


def _dc_blocks(system: NonlinearSystem) -> Blocks | None:
    """The independent components of the DC equations when each is smaller than
    :data:`circuitlab.analysis.sparse.SPARSE_FROM` unknowns (else None; kept in ``system.extra``)."""
    from circuitlab.analysis.sparse import SPARSE_FROM as ASSEMBLY_SPARSE_FROM

    if "dc_blocks" not in system.extra:
        blocks = Blocks.from_labels(_system_labels(system)[:system.size])
        system.extra["dc_blocks"] = blocks if blocks.largest < ASSEMBLY_SPARSE_FROM else None
    return system.extra["dc_blocks"]


class _BlockJacobian:
    """Newton Jacobians ``G + diag(d) - N g K`` as the dense diagonal blocks of the components.

    The entries ``N[r, k] g[k, j] K[j, c]`` of each structurally nonzero ``g[k, j]`` (an output
    and a control of one device, hence of one component) are mapped once to their places in
    the blocks; a Jacobian is then a copy of the blocks of ``G + diag(d)`` less one
    ``bincount`` per block size.
    """

    def __init__(self, system: NonlinearSystem, blocks: Blocks, diagonal: np.ndarray) -> None:
        self.blocks = blocks
        terms = system.extra.get("dc_block_terms")
        if terms is None:
            terms = system.extra["dc_block_terms"] = _block_terms(system, blocks)
        self.pair_outputs, self.pair_controls, self.terms = terms
        if isinstance(system.G, CooMatrix):
            self.base = [system.G.blocks(index) for index in blocks.groups]
        else:
            self.base = blocks.gather(system.G)
        for base, index in zip(self.base, blocks.groups):
            m = index.shape[1]
            base.reshape(base.shape[0], m * m)[:, ::m + 1] += diagonal[index]

    def matrix(self, g: np.ndarray) -> list[np.ndarray]:
        """The blocks of the Jacobian for device Jacobians ``g`` (``(O, P)``)."""
        values = g[self.pair_outputs, self.pair_controls]
        out = []
        for base, (positions, pairs, coefficients) in zip(self.base, self.terms):
            block = base.copy()
            if positions.size:
                block.reshape(-1)[:] -= np.bincount(positions, weights=coefficients * values[pairs],
                                                    minlength=block.size)
            out.append(block)
        return out

    def solve(self, matrix: list[np.ndarray], rhs: np.ndarray) -> np.ndarray:
        """``J^-1 rhs`` block by block (``numpy.linalg.LinAlgError`` for a singular block)."""
        return self.blocks.solve(matrix, rhs)


def _block_terms(system: NonlinearSystem, blocks: Blocks) -> tuple:
    """``(pair outputs, pair controls, per block size (positions, pair, coefficient))``: where each
    term ``N[r, k] g[k, j] K[j, c]`` of the Jacobian lands in the blocks of :class:`_BlockJacobian`."""
    n = system.size
    group_of = np.empty(n, dtype=np.int64)
    slot_of = np.empty(n, dtype=np.int64)
    local_of = np.empty(n, dtype=np.int64)
    for number, index in enumerate(blocks.groups):
        group_of[index] = number
        slot_of[index] = np.arange(index.shape[0])[:, None]
        local_of[index] = np.arange(index.shape[1])[None, :]
    pair_outputs, pair_controls = system.jacobian_pairs()
    N = system.injection
    rows_of = [np.flatnonzero(N[:, k]) for k in range(N.shape[1])]
    columns_of = []
    signs_of = []
    for j in range(system.control_count):  # K: +1 at plus, -1 at minus (ground dropped)
        columns = [int(system.plus[j])] if system.plus[j] >= 0 else []
        signs = [1.0] if system.plus[j] >= 0 else []
        if system.minus[j] >= 0:
            if system.minus[j] in columns:
                signs[columns.index(int(system.minus[j]))] -= 1.0
            else:
                columns.append(int(system.minus[j]))
                signs.append(-1.0)
        columns_of.append(np.array(columns, dtype=np.int64))
        signs_of.append(np.array(signs, dtype=float))
    rows, columns, pairs, coefficients = [], [], [], []
    for t, (k, j) in enumerate(zip(pair_outputs, pair_controls)):
        r, c = rows_of[k], columns_of[j]
        if r.size and c.size:
            rows.append(np.repeat(r, c.size))
            columns.append(np.tile(c, r.size))
            pairs.append(np.full(r.size * c.size, t, dtype=np.int64))
            coefficients.append(np.outer(N[r, k], signs_of[j]).ravel())
    join = (lambda parts, dtype: np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype))
    rows, columns = join(rows, np.int64), join(columns, np.int64)
    pairs, coefficients = join(pairs, np.int64), join(coefficients, float)
    per_group = []
    for number, index in enumerate(blocks.groups):
        m = index.shape[1]
        mine = group_of[rows] == number
        positions = (slot_of[rows[mine]] * m + local_of[rows[mine]]) * m + local_of[columns[mine]]
        per_group.append((positions, pairs[mine], coefficients[mine]))
    return pair_outputs, pair_controls, per_group


_IC_CONDUCTANCE = 1e4  # holds .ic / nodeset nodes during the operating point (SPICE uses 1e4 too)


class _LastEvaluation:
    """``system.evaluate`` that returns its last result again for the same controls.

    A Newton iteration evaluates the devices at the new iterate for the residual, again for
    the linearization check, and once more as the next iteration's Jacobian when no limiting
    moved the controls: equal controls give the same evaluation, computed once.
    """

    def __init__(self, system: NonlinearSystem) -> None:
        self.system = system
        self.controls: np.ndarray | None = None
        self.result: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __call__(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if self.controls is not None and np.array_equal(self.controls, u):
            return self.result
        self.result = self.system.evaluate(u)
        self.controls = np.array(u, dtype=float)
        return self.result


def _residual_norm(system: NonlinearSystem, G: np.ndarray, b: np.ndarray, x: np.ndarray,
                   evaluate: Any = None) -> float:
    c, _, _, _ = (evaluate or system.evaluate)(system.port_voltages(x))
    with np.errstate(over="ignore", invalid="ignore"):  # an overflowing residual only damps the step
        r = G @ x - b - system.injection @ c
    return float(np.max(np.abs(r))) if r.size else 0.0


def solve_dc(
    system: NonlinearSystem,
    b: np.ndarray,
    *,
    initial: np.ndarray | None = None,
    hold: Mapping[int, float] | None = None,
    reltol: float = 1e-6,
    vntol: float = 1e-9,
    abstol: float = 1e-15,
    max_iterations: int = 100,
    gmin_steps: int = 10,
    source_steps: int = 40,
    aids: Sequence[str] | None = None,
    where: str = "DC operating point",
) -> tuple[np.ndarray, dict[str, Any]]:
    """Solve the DC equations of ``system`` for the right-hand side ``b``.

    Parameters
    ----------
    system
        The split circuit.
    b
        Source right-hand side (see :meth:`NonlinearSystem.rhs`).
    initial
        Starting guess (length ``system.size``); zeros by default.
    hold
        Unknown index -> voltage held through a large conductance (``.ic``).
    reltol, vntol, abstol
        Convergence tolerances (relative, node voltage in V, branch current in A).
    max_iterations
        Newton iterations per attempt.
    gmin_steps
        Decades of gmin stepping (from ``1e-12 * 10**gmin_steps`` S down).
    source_steps
        Maximum number of source-stepping increments.
    aids
        Convergence aids tried, in this order, when plain Newton fails: names from
        :data:`CONVERGENCE_AIDS` (``"gmin stepping"``, ``"source stepping"``,
        ``"pseudo-transient continuation"``); ``None`` for all of them, empty for
        plain Newton only.
    where
        What is being solved, for error messages.

    Returns
    -------
    (x, info)
        The solution and ``{"method": ..., "iterations": ...}``, plus a one-line
        ``"note"`` saying which aid converged it when plain Newton did not.

    Raises
    ------
    ConvergenceError
        When every aid fails, naming the unknowns with the largest residuals and
        largest last Newton updates, located at the device that disagreed last.
    """
    aids = CONVERGENCE_AIDS if aids is None else tuple(aids)
    unknown_aids = [name for name in aids if name not in _AIDS]
    if unknown_aids:
        raise TypeError(f"unknown convergence aids: {', '.join(unknown_aids)} "
                        f"(known: {', '.join(CONVERGENCE_AIDS)})")
    n = system.size
    x0 = np.zeros(n) if initial is None else np.asarray(initial, dtype=float).copy()
    rows = np.array(sorted(hold), dtype=np.int64) if hold else None
    held = np.array([hold[k] for k in sorted(hold)], dtype=float) if hold else None
    options = dict(clamp_rows=rows, clamp_values=held, reltol=reltol, vntol=vntol, abstol=abstol,
                   max_iterations=max_iterations)
    total = 0
    if system.port_count and system.size >= REPLICAS_FROM:
        solved = _solve_copies(system, b, x0, hold, dict(
            reltol=reltol, vntol=vntol, abstol=abstol, max_iterations=max_iterations,
            gmin_steps=gmin_steps, source_steps=source_steps, aids=aids, where=where))
        if solved is not None:
            return solved
    if system.port_count == 0:
        outcome = _newton(system, b, x0, shunt=0.0, **options)
        if outcome.singular is not None:
            raise outcome.singular
        if not outcome.converged:  # linear: a single solve must do
            element = system.element_at(outcome.worst_unknown)
            raise ConvergenceError(f"{where}: the linear DC solve gives a value that is not finite at "
                                   f"{system.describe_unknown(outcome.worst_unknown)} (it overflows "
                                   "floating point: element values near the floating-point limits?)",
                                   element=element, **system.location(element))
        return outcome.x, {"method": "linear", "iterations": outcome.iterations}
    outcome = _newton(system, b, x0, shunt=0.0, **options)
    total += outcome.iterations
    if outcome.converged:
        return outcome.x, {"method": "newton", "iterations": total}
    failures = [outcome]
    for aid in (_AIDS[name] for name in aids):
        x, iterations, attempts = aid(system, b, x0, options, gmin_steps=gmin_steps,
                                      source_steps=source_steps)
        total += iterations
        failures.extend(attempts)
        if x is not None:
            return x, {"method": aid.method, "iterations": total,
                       "note": f"{where}: plain Newton did not converge; {aid.method} did"}
    if failures[0].singular is not None and failures[-1].singular is not None:
        # singular from the start and still at the end of every aid: a structural fault
        # (floating node, loop of voltage sources), which the singular-matrix error locates
        raise failures[0].singular
    raise _not_converged(system, b, failures[-1], where, ("Newton",) + aids)


#: from this many unknowns the DC solver looks for identical independent components (channels)
REPLICAS_FROM = 120


def _replicas(system: NonlinearSystem, b: np.ndarray, x0: np.ndarray,
              held: np.ndarray) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]] | None:
    """Independent components of the DC equations that are exact copies of one another.

    Two components are copies when, with their unknowns in increasing order, everything the
    DC solver reads of them is bit for bit the same: the ``G`` block, which unknowns are node
    voltages, ``b``, the starting point ``x0``, the held values (``held``, NaN where none),
    and their devices in order (kind, parameter row, controls and output injections on the
    local unknowns).  Newton then computes the same iterates on every copy, so one copy per
    class is solved.  Returns ``(keep, copies)``: the unknowns to solve (increasing) and
    ``(targets, sources)`` index arrays, ``x[targets] = x[sources]`` after the solve; None
    when no two components are copies.
    """
    from circuitlab.analysis.sparse import is_sparse

    n = system.size
    labels = _system_labels(system)
    roots, component, sizes = np.unique(labels[:n], return_inverse=True, return_counts=True)
    devices = len(system.devices)
    device_root = labels[n:]
    if roots.size < 2 or devices == 0 or np.any(device_root >= n):
        return None
    device_component = np.searchsorted(roots, device_root)
    count = roots.size
    control_counts = np.diff(system.control_offsets)
    output_counts = np.diff(system.output_offsets)
    signature = np.stack([sizes, np.bincount(device_component, minlength=count),
                          np.bincount(device_component, weights=control_counts, minlength=count),
                          np.bincount(device_component, weights=output_counts, minlength=count)],
                         axis=1).astype(np.int64)
    kinds: dict[tuple[int, ...], list[int]] = {}
    for number, row in enumerate(signature.tolist()):
        kinds.setdefault(tuple(row), []).append(number)
    candidates = [np.array(which) for which in kinds.values() if len(which) > 1]
    if not candidates:
        return None

    def grouped(owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        order = np.argsort(owner, kind="stable")
        return order, np.concatenate(([0], np.cumsum(np.bincount(owner, minlength=count))[:-1]))

    unknown_order, unknown_start = grouped(component)
    device_order, device_start = grouped(device_component)
    control_order, control_start = grouped(np.repeat(device_component, control_counts))
    output_order, output_start = grouped(np.repeat(device_component, output_counts))
    local = np.empty(n + 1, dtype=np.int64)
    local[unknown_order] = np.arange(n) - np.repeat(unknown_start, sizes)
    local[n] = -1  # ground
    dense_G = None if is_sparse(system.G) else system.G
    drop = np.zeros(n, dtype=bool)
    copies: list[tuple[np.ndarray, np.ndarray]] = []
    for which in candidates:  # components in increasing order of their smallest unknown
        m, nd, nc, no = (int(v) for v in signature[which[0]])
        index = unknown_order[unknown_start[which][:, None] + np.arange(m)]
        placed = device_order[device_start[which][:, None] + np.arange(nd)]
        controls = control_order[control_start[which][:, None] + np.arange(nc)]
        outputs = output_order[output_start[which][:, None] + np.arange(no)]
        if isinstance(system.G, CooMatrix):
            block = system.G.blocks(index)
        elif dense_G is not None:
            block = dense_G[index[:, :, None], index[:, None, :]]
        else:
            block = np.stack([as_csc(system.G).submatrix(row).toarray() for row in index])
        k = which.size
        features = np.concatenate([
            block.reshape(k, -1), system.is_node[index].astype(float), b[index], x0[index], held[index],
            system.kinds[placed].astype(float), control_counts[placed].astype(float),
            output_counts[placed].astype(float), system.parameters[placed].reshape(k, -1),
            local[system.plus[controls]].astype(float), local[system.minus[controls]].astype(float),
            system.injection[index[:, :, None], outputs[:, None, :]].reshape(k, -1)], axis=1)
        first: dict[bytes, int] = {}  # the bits of each component's features -> its first copy
        source = np.array([first.setdefault(row.tobytes(), number)
                           for number, row in enumerate(np.ascontiguousarray(features))])
        duplicate = source != np.arange(k)
        if duplicate.any():
            drop[index[duplicate].ravel()] = True
            copies.append((index[duplicate], index[source[duplicate]]))
    if not copies:
        return None
    return np.flatnonzero(~drop), copies


def _subsystem(system: NonlinearSystem, keep: np.ndarray) -> NonlinearSystem:
    """The DC equations of the unknowns ``keep`` alone (a union of independent components)."""
    from circuitlab.analysis.sparse import SPARSE_FROM as ASSEMBLY_SPARSE_FROM, is_sparse

    n = system.size
    new = np.full(n + 1, -1, dtype=np.int64)
    new[keep] = np.arange(keep.size)
    labels = _system_labels(system)
    kept_roots = np.zeros(n, dtype=bool)
    kept_roots[labels[keep]] = True
    devices = np.flatnonzero(kept_roots[labels[n:]])
    control_counts = np.diff(system.control_offsets)[devices]
    output_counts = np.diff(system.output_offsets)[devices]
    controls = np.concatenate([np.arange(system.control_offsets[d], system.control_offsets[d + 1])
                               for d in devices] + [np.zeros(0)]).astype(np.int64)
    outputs = np.concatenate([np.arange(system.output_offsets[d], system.output_offsets[d + 1])
                              for d in devices] + [np.zeros(0)]).astype(np.int64)
    position = {int(d): k for k, d in enumerate(devices)}

    def block(matrix: Any) -> Any:
        if isinstance(matrix, CooMatrix):
            part = matrix.submatrix(keep)
            return part.toarray() if keep.size < ASSEMBLY_SPARSE_FROM else part
        if is_sparse(matrix):
            part = as_csc(matrix).submatrix(keep)
            return part.toarray() if keep.size < ASSEMBLY_SPARSE_FROM else part
        return matrix[np.ix_(keep, keep)]

    ports = tuple(Port(p.element, position[p.device], int(new[p.plus]), int(new[p.minus]), p.label)
                  for p in (system.ports[k] for k in outputs))
    return NonlinearSystem(
        flat=system.flat, names=tuple(system.names[k] for k in keep), G=block(system.G), C=block(system.C),
        sources=system.sources,
        source_rows=tuple((s, int(new[row]), value) for s, row, value in system.source_rows if new[row] >= 0),
        dc_values=system.dc_values, has_dc=system.has_dc, injection=system.injection[np.ix_(keep, outputs)],
        plus=new[system.plus[controls]], minus=new[system.minus[controls]],
        devices=tuple(system.devices[d] for d in devices), kinds=system.kinds[devices],
        parameters=system.parameters[devices],
        control_offsets=np.concatenate(([0], np.cumsum(control_counts))).astype(np.int64),
        output_offsets=np.concatenate(([0], np.cumsum(output_counts))).astype(np.int64),
        ports=ports, is_node=system.is_node[keep], gmin=system.gmin)


def _solve_copies(system: NonlinearSystem, b: np.ndarray, x0: np.ndarray, hold: Mapping[int, float] | None,
                  options: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]] | None:
    """:func:`solve_dc` on one copy of each class of identical components (:func:`_replicas`), the
    solution copied to the others; None when there are no copies or that solve fails (the whole
    system is then solved, and any error reported at its own unknowns and elements)."""
    from circuitlab.errors import CircuitlabError

    held = np.full(system.size, np.nan)
    for row, value in (hold or {}).items():
        held[row] = value
    found = _replicas(system, b, x0, held)
    if found is None:
        return None
    keep, copies = found
    new = np.full(system.size, -1, dtype=np.int64)
    new[keep] = np.arange(keep.size)
    part = _subsystem(system, keep)
    part_hold = {int(new[row]): value for row, value in (hold or {}).items() if new[row] >= 0}
    try:
        x_part, info = solve_dc(part, b[keep], initial=x0[keep], hold=part_hold or None, **options)
    except CircuitlabError:
        return None
    x = np.zeros(system.size)
    x[keep] = x_part
    for targets, sources in copies:
        x[targets] = x[sources]
    return x, info


def _gmin_stepping(system: NonlinearSystem, b: np.ndarray, x0: np.ndarray, options: dict[str, Any],
                   *, gmin_steps: int, **_: Any) -> tuple[np.ndarray | None, int, list[_NewtonOutcome]]:
    """A shunt conductance on every node, reduced decade by decade (finer when a step fails)."""
    x = x0.copy()
    shunt = system.gmin * 10.0 ** gmin_steps
    factor = 10.0
    total = 0
    failures: list[_NewtonOutcome] = []
    while shunt > system.gmin * 1.0001:
        attempt = _newton(system, b, x, shunt=shunt, **options)
        total += attempt.iterations
        if attempt.converged:
            x = attempt.x
            shunt /= factor
            continue
        failures.append(attempt)
        if factor < 1.5:
            return None, total, failures
        shunt *= factor
        factor = math.sqrt(factor)
        shunt /= factor
    attempt = _newton(system, b, x, shunt=0.0, **options)
    total += attempt.iterations
    if attempt.converged:
        return attempt.x, total, failures
    return None, total, failures + [attempt]


_gmin_stepping.method = "gmin stepping"  # type: ignore[attr-defined]


def _source_stepping(system: NonlinearSystem, b: np.ndarray, x0: np.ndarray, options: dict[str, Any],
                     *, source_steps: int, **_: Any) -> tuple[np.ndarray | None, int, list[_NewtonOutcome]]:
    """Every independent source ramped from zero, the step shrunk when Newton fails."""
    x = np.zeros(system.size)
    scale = 0.0
    increment = 0.1
    steps = 0
    total = 0
    failures: list[_NewtonOutcome] = []
    while scale < 1.0 and steps < source_steps * 4:
        steps += 1
        target = min(1.0, scale + increment)
        attempt = _newton(system, target * b, x, shunt=0.0, **options)
        total += attempt.iterations
        if attempt.converged:
            x = attempt.x
            scale = target
            increment = min(increment * 1.5, 0.5)
        else:
            failures.append(attempt)
            increment /= 4
            if increment < 1e-6:
                break
    return (x if scale >= 1.0 else None), total, failures


_source_stepping.method = "source stepping"  # type: ignore[attr-defined]

#: pseudo-transient continuation: the pseudo-capacitance conductance C/h of the first step (S),
#: how many steps may be taken, and how many may fail, before giving up (a circuit that
#: no aid solves should fail in seconds, not minutes)
_PTRAN_START = 1.0
_PTRAN_STEPS = 400
_PTRAN_FAILURES = 20


def _pseudo_transient(system: NonlinearSystem, b: np.ndarray, x0: np.ndarray, options: dict[str, Any],
                      **_: Any) -> tuple[np.ndarray | None, int, list[_NewtonOutcome]]:
    """Pseudo-transient continuation: a capacitance from every node to ground, stepped in time.

    Each step solves ``F(x) + (C/h) (x - x_previous) = 0`` on the node rows (backward
    Euler); an accepted step lengthens ``h`` (``C/h`` falls), a failed one shortens it.
    When ``C/h`` is below gmin the pseudo-capacitances are removed and the DC equations
    solved from the point reached, which is the steady state of the pseudo-transient.
    """
    x = x0.copy()
    conductance = _PTRAN_START
    total = 0
    failures: list[_NewtonOutcome] = []
    for _step in range(_PTRAN_STEPS):
        attempt = _newton(system, b, x, shunt=0.0, anchor=(conductance, x), **options)
        total += attempt.iterations
        if attempt.converged:
            x = attempt.x
            if conductance < system.gmin:
                final = _newton(system, b, x, shunt=0.0, **options)
                total += final.iterations
                if final.converged:
                    return final.x, total, failures
                failures.append(final)
            conductance /= 4.0 if attempt.iterations < 10 else 1.5
        else:
            failures.append(attempt)
            conductance *= 8.0
            if conductance > 1e12 or len(failures) >= _PTRAN_FAILURES:
                break
    return None, total, failures


_pseudo_transient.method = "pseudo-transient continuation"  # type: ignore[attr-defined]


#: the DC convergence aids, in the order a SPICE simulator tries them
_AIDS = {aid.method: aid for aid in (_gmin_stepping, _source_stepping, _pseudo_transient)}  # type: ignore[attr-defined]
CONVERGENCE_AIDS: tuple[str, ...] = tuple(_AIDS)


def _not_converged(system: NonlinearSystem, b: np.ndarray, last: _NewtonOutcome,
                   where: str, tried: Sequence[str]) -> ConvergenceError:
    """The error naming the unknowns with the largest residuals and last Newton updates."""
    c, _, _, _ = system.evaluate(system.port_voltages(last.x))
    with np.errstate(over="ignore", invalid="ignore"):
        residual = np.abs(system.G @ last.x - b - system.injection @ c)
    residual = np.where(np.isfinite(residual), residual, np.inf)
    top_residual = [int(k) for k in np.argsort(-residual)[:3] if residual[k] > 0]
    parts = []
    if top_residual:
        parts.append("largest residuals at " + ", ".join(
            f"{system.describe_unknown(k)} ({residual[k]:.3g})" for k in top_residual))
    if last.last_update is not None and np.any(last.last_update):
        update = np.abs(last.last_update)
        top_update = [int(k) for k in np.argsort(-update)[:3] if update[k] > 0]
        parts.append("largest last Newton updates at " + ", ".join(
            f"{system.describe_unknown(k)} ({update[k]:.3g})" for k in top_update))
    element = system.ports[last.worst_port].element if last.worst_port >= 0 else \
        system.element_at(last.worst_unknown)
    if element is not None:
        parts.append(f"the device that last disagreed with its linearization is {element}")
    detail = "; ".join(parts) if parts else f"the {system.describe_unknown(last.worst_unknown)} does not settle"
    return ConvergenceError(
        f"{where} did not converge ({', '.join(tried)} tried): {detail}",
        element=element, **system.location(element))


def source_values(system: NonlinearSystem, *, time: float | None = None,
                  waveforms: Sequence[Any] | None = None) -> np.ndarray:
    """Source values at DC (``time=None``: DC value, else the waveform at ``time``).

    As ngspice: a DC analysis uses a source's DC value when given and its
    transient function at t = 0 otherwise; the transient's initial point uses
    the transient function at t = 0.
    """
    values = system.dc_values.copy()
    if waveforms is None:
        return values
    for k, spec in enumerate(waveforms):
        if spec is None:
            continue
        if time is not None or not system.has_dc[k]:
            values[k] = spec.value(0.0 if time is None else time)
    return values


def solve_operating_point(flat: FlatCircuit, **options: Any):
    """DC operating point of a nonlinear circuit.

    Parameters
    ----------
    flat
        Flattened circuit (numeric, one sample).
    **options
        ``reltol`` (1e-6), ``vntol`` (1e-9 V), ``abstol`` (1e-15 A),
        ``max_iterations`` (100), ``gmin`` (1e-12 S), ``gmin_steps`` (10),
        ``source_steps`` (40), ``aids`` (:data:`CONVERGENCE_AIDS`: the aids tried
        in order when plain Newton fails), ``initial`` (dict node -> guess voltage;
        without it the netlist's ``.nodeset`` nodes are held for a first solve,
        whose solution starts the free one, as in ngspice).  Unknown options
        raise ``TypeError``.

    Returns
    -------
    circuitlab.analysis.op.OperatingPoint
        With ``info`` = method, iterations, and ``internal`` voltages of
        diode anode nodes behind RS.
    """
    from circuitlab.analysis.results_op import OperatingPoint

    known = {"reltol", "vntol", "abstol", "max_iterations", "gmin", "gmin_steps", "source_steps",
             "initial", "aids"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"unknown operating-point options: {', '.join(unknown)} "
                        f"(known: {', '.join(sorted(known))})")
    gmin = float(options.pop("gmin", DEFAULT_GMIN))
    guesses = options.pop("initial", None)
    system = build_system(flat, gmin=gmin, sparse=None, split=True)
    waveforms = _dc_waveforms(system)
    b = system.rhs(source_values(system, waveforms=waveforms))
    initial = None
    if guesses:
        initial = np.zeros(system.size)
        for node, value in guesses.items():
            index = flat.node(node)
            if index >= 0:
                initial[index] = float(value)
    if guesses is None:
        held = _nodeset_hold(flat)
        if held:  # as ngspice: converge with the .nodeset nodes held, then release them
            initial, _ = solve_dc(system, b, hold=held, **options)
    x, info = solve_dc(system, b, initial=initial, **options)
    internal = {system.names[k]: float(x[k]) for k in range(flat.size, system.size)}
    info = {**info, "internal": internal}
    return OperatingPoint(flat=flat, solution=x[:flat.size], info=info)


def _nodeset_hold(flat: FlatCircuit) -> dict[int, float]:
    """Unknown index -> voltage of the netlist's ``.nodeset`` cards (nodes not in the circuit skipped)."""
    from circuitlab.errors import CircuitlabError
    from circuitlab.netlist.directives import InitialVoltages, directive_cards

    cards = [card for card in directive_cards(flat.circuit)
             if isinstance(card, InitialVoltages) and card.keyword == ".nodeset"]
    if not cards:
        return {}
    env = circuit_env(flat.circuit)
    held: dict[int, float] = {}
    for card in cards:
        try:
            voltages = card.evaluate(env)
        except CircuitlabError as error:
            raise error.located(**card.where()) from None
        for node, value in voltages.items():
            index = flat.node(node)
            if index >= 0:
                held[index] = value
    return held


def dc_waveforms(system: NonlinearSystem) -> list[Any]:
    """Waveform specs of sources without a DC value (their t = 0 value is the DC value).

    Parameters
    ----------
    system
        The split circuit.

    Returns
    -------
    list
        One entry per source of ``system.sources``: its compiled waveform, or None when
        the source has a DC value or no waveform (for :func:`source_values`).
    """
    specs: list[Any] = []
    env = None
    for k, source in enumerate(system.sources):
        waveform = source.element.waveform
        if waveform is None or system.has_dc[k]:
            specs.append(None)
            continue
        if env is None:
            from circuitlab.analysis.waveforms import compile_waveform  # only when a source needs it

            env = circuit_env(system.flat.circuit)
        specs.append(compile_waveform(waveform, element=source.path, step=1.0, stop=1.0, env=env,
                                      base_directory=_base_directory(system.flat),
                                      data_roots=system.flat.circuit.data_roots,
                                      data_roots_hint=system.flat.circuit.data_roots_hint))
    return specs


#: the former private name, for callers inside circuitlab.analysis
_dc_waveforms = dc_waveforms


def _base_directory(flat: FlatCircuit) -> str | None:
    import os

    source = flat.circuit.source
    if source and os.path.exists(source):
        return os.path.dirname(os.path.abspath(source))
    return None
