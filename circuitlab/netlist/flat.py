"""The flattened circuit: primitive elements with evaluated values and the MNA unknown numbering.

:func:`circuitlab.netlist.flatten.flatten_circuit` builds a :class:`FlatCircuit` from a
:class:`~circuitlab.netlist.circuit.Circuit`; analyses read it and call each element's ``stamp``.
"""

from __future__ import annotations

from collections.abc import Callable, Container, Iterable, Mapping, Sequence
from dataclasses import replace
from functools import cached_property
from itertools import accumulate, chain, compress
from operator import attrgetter
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import NetlistError, TopologyError
from circuitlab.netlist import registry
from circuitlab.netlist.data import is_ground
from circuitlab.netlist.elements import GROUND, Element, Origin
from circuitlab.netlist.table import ElementTable, Rows, kinds_of, nodes_of

__all__ = ["FlatElement", "FlatCircuit", "FlatTable", "flat_element", "paths_of"]


@dataclass(frozen=True)
class FlatElement:
    """An element after flattening: full path, flat node names and evaluated values."""

    path: str
    element: Element
    nodes: tuple[str, ...]
    values: Mapping[str, Any]

    @property
    def origin(self) -> Origin | None:
        """File and line of the element's card (in the subcircuit body for internals), if known."""
        return self.element.origin


_new_object = object.__new__
_PATH = attrgetter("path")
_BRANCH_COUNT = attrgetter("branch_count")


def flat_element(path: str, element: Element, nodes: tuple[str, ...], values: Mapping[str, Any]) -> FlatElement:
    """``FlatElement(path, element, nodes, values)``, built without the frozen dataclass'
    ``__init__`` (flattening makes one per element: the same object, in about half the time).

    Parameters
    ----------
    path, element, nodes, values
        The fields of :class:`FlatElement`.

    Examples
    --------
    >>> from circuitlab.netlist.elements import Resistor
    >>> resistor = Resistor("R1", ("a", "0"))
    >>> flat_element("R1", resistor, ("a", "0"), {"value": 1e3}) == FlatElement("R1", resistor, ("a", "0"), {"value": 1e3})
    True
    """
    flat = _new_object(FlatElement)
    state = flat.__dict__
    state["path"] = path
    state["element"] = element
    state["nodes"] = nodes
    state["values"] = values
    return flat


class FlatTable(Rows):
    """Flat elements: those of a circuit's plain rows as columns, the others as flat elements.

    Row ``i`` is ``special[i]`` when flattening built it (an expanded, edited or non-plain
    element), else the flat element of row ``rows[i]`` of the circuit's :class:`ElementTable`
    ``table``, at path ``paths[i]`` with flat nodes ``nodes[i]`` and the value ``{"value":
    numbers[i]}``.

    Parameters
    ----------
    table
        The circuit's element table (None when every row is special).
    kinds, paths, nodes
        Per row: the element kind, the flat path and the flat node names.
    numbers, rows
        Per row: the evaluated value and the table row (unused for a special row).
    special
        The rows built as flat elements, by position.
    """

    __slots__ = ("table", "kinds", "paths", "nodes", "numbers", "rows", "special", "_lowered")

    def __init__(self, table: ElementTable | None, kinds: Sequence[type[Element]], paths: Sequence[str],
                 nodes: Sequence[tuple[str, ...]], numbers: Sequence[Any], rows: Sequence[int],
                 special: Mapping[int, Any], *, lowered: Sequence[str] | None = None) -> None:
        self.table, self.kinds, self.paths, self.nodes = table, kinds, paths, nodes
        self.numbers, self.rows, self.special = numbers, rows, special
        self._lowered = lowered
        self._built: dict[int, Any] = dict(special)
        self._items = None

    def lowered_paths(self) -> Sequence[str]:
        """Each row's path in lower case (given by the flattener, else made once)."""
        if self._lowered is None:
            self._lowered = list(map(str.lower, self.paths))
        return self._lowered

    def _build(self, index: int) -> Any:
        return flat_element(self.paths[index], self.table[self.rows[index]], self.nodes[index],
                            {"value": self.numbers[index]})

    def values_at(self, positions: Sequence[int]) -> list[Any]:
        """:meth:`value` of each row at ``positions``."""
        found = list(map(self.numbers.__getitem__, positions))
        if self.special and None in found:  # a plain row has a number; special rows have None
            special = self.special
            for slot, index in enumerate(positions):
                if index in special:
                    found[slot] = special[index].values.get("value")
        return found

    def origin(self, index: int) -> Origin | None:
        """``elements[index].origin`` without building the row."""
        special = self.special.get(index)
        return self.table.origin(self.rows[index]) if special is None else special.origin

    def __len__(self) -> int:
        return len(self.paths)

    def __reduce__(self) -> tuple[Any, ...]:
        return FlatTable, (self.table, self.kinds, self.paths, self.nodes, self.numbers, self.rows,
                           self.special)


def paths_of(elements: Sequence[Any]) -> Sequence[str]:
    """The path of each flat element, in order.

    Parameters
    ----------
    elements
        A tuple of flat elements or a :class:`FlatTable`.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> paths_of(Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").flatten().elements)
    ['V1', 'R1']
    """
    if isinstance(elements, FlatTable):
        return elements.paths
    return list(map(_PATH, elements))


@dataclass(frozen=True)
class FlatCircuit:
    """A flattened circuit ready for MNA: primitive elements and an unknown numbering.

    Unknowns are the non-ground node voltages (in :attr:`nodes` order)
    followed by one current per branch (voltage sources, inductors,
    controlled voltage sources and op-amp outputs).  :attr:`circuit` is the
    :class:`~circuitlab.netlist.circuit.Circuit` it was flattened from (typed ``Any`` here:
    this module sits below the Circuit, docs/architecture.md, "The netlist modules").
    :attr:`elements` is a tuple of flat elements, or (from flattening) a :class:`FlatTable`
    equal to that tuple, whose plain rows are built only when asked for.
    """

    circuit: Any
    elements: Sequence[FlatElement]
    nodes: tuple[str, ...]
    domain: str = "numeric"

    @cached_property
    def node_index(self) -> dict[str, int]:
        """Node name (lower case) -> unknown index."""
        return {node.lower(): i for i, node in enumerate(self.nodes)}

    @cached_property
    def branch_index(self) -> dict[str, tuple[int, ...]]:
        """Element path (lower case) -> indices of its branch-current unknowns."""
        # the elements' branches in order, numbered after the nodes: most elements have none
        counts = list(map(_BRANCH_COUNT, self.element_kinds))
        elements = self.elements
        keys = elements.lowered_paths() if isinstance(elements, FlatTable) else \
            list(map(str.lower, paths_of(elements)))
        result: dict[str, tuple[int, ...]] = dict.fromkeys(keys, ())
        if len(result) != len(keys):  # a path twice (a flat circuit made by hand): the last one's
            result = {}
            starts = accumulate(counts, initial=len(self.nodes))
            for key, start, count in zip(keys, starts, counts):
                result[key] = tuple(range(start, start + count))
            return result
        index = len(self.nodes)
        for position in compress(range(len(counts)), counts):
            result[keys[position]] = tuple(range(index, index + counts[position]))
            index += counts[position]
        return result

    @cached_property
    def size(self) -> int:
        """Number of MNA unknowns."""
        return len(self.nodes) + sum(map(_BRANCH_COUNT, self.element_kinds))

    @cached_property
    def element_kinds(self) -> tuple[type[Element], ...]:
        """The kind (class) of each element, in :attr:`elements` order."""
        return tuple(kinds_of(self.elements))

    def of_kinds(self, test: Callable[[type[Element]], bool]) -> tuple[FlatElement, ...]:
        """The elements whose kind passes ``test`` (asked once per kind: a kind declares its
        category and its other answers as class attributes), in order.

        Only these are built when :attr:`elements` is a
        :class:`~circuitlab.netlist.table.FlatTable`.

        Parameters
        ----------
        test
            Called with each element kind (class) of the circuit once.

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> flat = Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\nD1 a 0 DX\\n.model DX D\\n").flatten()
        >>> [f.path for f in flat.of_kinds(lambda kind: not kind.linear)]
        ['D1']
        """
        wanted = {kind for kind in set(self.element_kinds) if test(kind)}
        if not wanted:
            return ()
        chosen = compress(range(len(self.element_kinds)), map(wanted.__contains__, self.element_kinds))
        if isinstance(self.elements, Rows):
            return self.elements.take(chosen)  # a table builds only these
        return tuple(map(self.elements.__getitem__, chosen))

    @cached_property
    def terminal_index(self) -> dict[str, int]:
        """Node name as the elements write it -> unknown index (ground gives -1)."""
        written = list(dict.fromkeys(chain.from_iterable(nodes_of(self.elements))))
        result = dict(zip(written, map(self.node_index.get, map(str.lower, written))))
        for name in [name for name, found in result.items() if found is None]:
            result[name] = self.node(name)  # ground gives -1; a node not in ``nodes`` is refused
        return result

    def kind_terminals(self, kind: type[Element]) -> tuple[Any, Any] | None:
        """The elements of one kind as arrays: their positions in :attr:`elements` and the unknown
        index of each of their terminals (shape ``(count, terminals)``, ground -1).

        Parameters
        ----------
        kind
            An element kind (class); elements of its subclasses are not included.

        Returns
        -------
        tuple or None
            ``(positions, terminals)`` as int64 numpy arrays (empty without such elements);
            None when its elements have different numbers of terminals.
        """
        import numpy as np

        found = self._kind_groups.get(kind)
        if found is None:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 0), dtype=np.int64)
        positions, nodes = found
        if len(set(map(len, nodes))) > 1:
            return None
        cache = self.__dict__.setdefault("_kind_terminals", {})
        if kind not in cache:
            width = len(nodes[0])
            index = self.terminal_index
            cache[kind] = (positions, np.fromiter(map(index.__getitem__, chain.from_iterable(nodes)),
                                                  dtype=np.int64, count=len(nodes) * width
                                                  ).reshape(len(nodes), width))
        return cache[kind]

    @cached_property
    def _kind_groups(self) -> dict[type[Element], tuple[Any, list[tuple[str, ...]]]]:
        """Per kind: the positions of its elements (int64 array, increasing) and their nodes."""
        import numpy as np

        kinds = self.element_kinds
        codes = {kind: code for code, kind in enumerate(dict.fromkeys(kinds))}
        numbers = np.fromiter(map(codes.__getitem__, kinds), dtype=np.int64, count=len(kinds))
        order = np.argsort(numbers, kind="stable")
        bounds = np.searchsorted(numbers[order], np.arange(len(codes) + 1))
        nodes = nodes_of(self.elements)
        groups = {}
        for kind, code in codes.items():
            positions = order[bounds[code]:bounds[code + 1]]
            groups[kind] = (positions, list(map(nodes.__getitem__, positions.tolist())))
        return groups

    @cached_property
    def unknown_names(self) -> tuple[str, ...]:
        """``v(node)`` and ``i(element)`` labels of the unknowns."""
        names = [f"v({node})" for node in self.nodes]
        for path, kind in zip(paths_of(self.elements), self.element_kinds):
            names += [f"i({path})"] * kind.branch_count
        return tuple(names)

    def values_at(self, positions: Sequence[int]) -> list[Any]:
        """``elements[k].values.get("value")`` for each ``k`` of ``positions``, without building
        a table's rows.

        Parameters
        ----------
        positions
            Positions in :attr:`elements`.

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").flatten().values_at([1])
        [1000.0]
        """
        if isinstance(self.elements, FlatTable):
            return self.elements.values_at(positions)
        return [self.elements[position].values.get("value") for position in positions]

    def origin_of(self, position: int) -> Origin | None:
        """``elements[position].origin``, without building a table's row.

        Parameters
        ----------
        position
            The element's position in :attr:`elements`.

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").flatten().origin_of(1).line
        3
        """
        if isinstance(self.elements, FlatTable):
            return self.elements.origin(position)
        return self.elements[position].origin

    def node(self, name: str) -> int:
        """Unknown index of node ``name`` (ground gives -1)."""
        if is_ground(name):
            return GROUND
        try:
            return self.node_index[name.lower()]
        except KeyError:
            known = ", ".join(self.nodes[:12]) + (" ..." if len(self.nodes) > 12 else "")
            raise TopologyError(
                f"unknown node {name!r} (nodes: {known})", source=self.circuit.source
            ) from None

    def element(self, path: str) -> FlatElement:
        """The flat element at ``path`` (``R1``, ``X1.R2``), case-insensitive."""
        found = self._by_path.get(path.lower())
        if found is None:
            raise NetlistError(f"no element named {path!r}", source=self.circuit.source)
        return self.elements[found]

    @cached_property
    def _by_path(self) -> dict[str, int]:
        """The position of the first element of each path (lower case)."""
        found: dict[str, int] = {}
        for position, key in enumerate(map(str.lower, paths_of(self.elements))):
            found.setdefault(key, position)
        return found

    def branch_of(self, path: str) -> int:
        """The branch-current unknown of a voltage source (for F and H elements)."""
        branches = self.branch_index.get(path.lower())
        if not branches:
            raise NetlistError(f"{path!r} is not a voltage source with a branch current")
        return branches[0]

    def branch_resolver(self, path: str) -> Callable[[str], int]:
        """``branch_of`` for the element at ``path``: a name inside its subcircuit first, then global."""
        scope = path.rpartition(".")[0]

        def branch_of(name: str) -> int:
            if scope and f"{scope}.{name}".lower() in self.branch_index:
                return self.branch_of(f"{scope}.{name}")
            return self.branch_of(name)

        return branch_of

    def stamp(self, stamper: Any, values: Mapping[str, Mapping[str, Any]] | None = None, *,
              skip: Container[int] = (), only: Iterable[int] | None = None) -> None:
        """Stamp every element; ``values`` optionally replaces per-element values by path.

        A stamper with a ``begin_element(flat_element)`` method is told which element
        stamps next (the numeric stamper uses it to name an element whose stamp is not finite).
        ``skip`` holds positions in :attr:`elements` not stamped here (stamped by kind elsewhere);
        ``only``, when given, the increasing positions stamped here instead.
        """
        begin = getattr(stamper, "begin_element", None)
        index_of: dict[str, int] = {}  # node name as written -> unknown index, looked up once
        branch_index = self.branch_index
        resolvers: dict[str, Callable[[str], int]] = {}  # one branch lookup per subcircuit scope
        chosen = enumerate(self.elements) if only is None else \
            ((position, self.elements[position]) for position in only)
        for position, flat in chosen:
            if skip and position in skip:
                continue
            if begin is not None:
                begin(flat)
            nodes = []
            for name in flat.nodes:
                index = index_of.get(name)
                if index is None:
                    index = index_of[name] = self.node(name)
                nodes.append(index)
            path = flat.path
            key = path.lower()
            element_values = flat.values
            if values and key in values:
                element_values = {**flat.values, **values[key]}
            if values and flat.element.linked_elements():  # a K reads its inductors' replaced values
                element_values = {**element_values, **self._linked_values(flat, values)}
            scope = path.rpartition(".")[0]
            branch_of = resolvers.get(scope)
            if branch_of is None:
                branch_of = resolvers[scope] = self.branch_resolver(path)
            flat.element.stamp(stamper, tuple(nodes), branch_index[key], element_values, branch_of)

    def _linked_values(self, flat: FlatElement, values: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
        """The values ``flat`` reads from the elements it links, with their replacements in ``values``."""
        scope = flat.path.rpartition(".")[0]
        linked = []
        for name in flat.element.linked_elements():
            key = f"{scope}.{name}".lower() if scope and f"{scope}.{name}".lower() in self.branch_index \
                else name.lower()
            other = self.element(key)
            if key in values:
                other = replace(other, values={**other.values, **values[key]})
            linked.append(other)
        return flat.element.link_values(flat.path, tuple(linked))

    @cached_property
    def sources(self) -> tuple[FlatElement, ...]:
        """Independent sources in order."""
        return self.of_kinds(registry.is_source)

    @cached_property
    def is_linear(self) -> bool:
        """Whether every element is linear at DC: no diodes, no ``limited`` op-amp (TL074) unless ``ideal``.

        A limited op-amp may saturate and has the small-signal gain of its operating point, as in
        ngspice's ``.ac``; analyses taking linear circuits only treat it by its linear region.
        """
        kinds = set(self.element_kinds)
        if all(getattr(kind, "linear", None) is True for kind in kinds):  # declared by the kinds
            return all(not (flat.element.level == "limited" and not flat.values.get("ideal"))
                       for flat in self.opamps())
        return all(
            flat.element.linear
            and not (registry.is_opamp(flat.element) and flat.element.level == "limited"
                     and not flat.values.get("ideal"))
            for flat in self.elements)

    def opamps(self) -> tuple[FlatElement, ...]:
        """The op-amp elements."""
        return self.of_kinds(registry.is_opamp)

    def voltage_sources(self) -> tuple[FlatElement, ...]:
        """The independent voltage sources."""
        return self.of_kinds(lambda kind: registry.is_a(kind, registry.VOLTAGE_SOURCE))
