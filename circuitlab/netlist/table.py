"""Columnar element sequences: the plain cards of a large netlist kept as columns.

Most cards of a large netlist are plain two-terminal cards, ``R7 n6 n7 1k``: a kind, a name,
two nodes and a number.  The reader keeps them as columns in an :class:`ElementTable`, and
flattening keeps their flat form in a :class:`~circuitlab.netlist.flat.FlatTable`; an element object is built only when
something asks for it (indexing, iteration, equality).  Both are immutable sequences, equal to
the tuples of elements they stand for, so every consumer of ``Circuit.elements`` and
``FlatCircuit.elements`` works unchanged; the reader, the flattener, the topology check and the
MNA assembly read the columns (:func:`kinds_of`, :func:`nodes_of`, :func:`names_of`,
:func:`circuitlab.netlist.flat.paths_of`) and so make no object per card (docs/architecture.md, "The netlist modules").
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from operator import attrgetter
from typing import Any

from circuitlab.netlist.elements import Element, Origin
from circuitlab.netlist.elements.base import origin_at

__all__ = ["Rows", "ElementTable", "kinds_of", "nodes_of", "names_of"]

_NAME = attrgetter("name")
_NODES = attrgetter("nodes")
_ELEMENT = attrgetter("element")


class Rows(Sequence):
    """An immutable sequence of rows built on first access; equal to the tuple of its items.

    A table keeps a ``kinds`` and a ``nodes`` column (one entry per row) and builds row ``i``
    with ``_build(i)``.
    """

    __slots__ = ("_built", "_items")

    def _build(self, index: int) -> Any:  # pragma: no cover - each table defines it
        raise NotImplementedError

    def __len__(self) -> int:
        raise NotImplementedError  # pragma: no cover - each table defines it

    def items(self) -> tuple[Any, ...]:
        """Every row as an object, in order (built once, then kept)."""
        items = self._items
        if items is None:
            built = self._built
            items = self._items = tuple(built[i] if i in built else self._build(i)
                                        for i in range(len(self)))
        return items

    def take(self, positions: Iterable[int]) -> tuple[Any, ...]:
        """The rows at ``positions`` (non-negative, in range), building only those."""
        if self._items is not None:
            return tuple(map(self._items.__getitem__, positions))
        built = self._built
        if len(built) == len(self):  # every row built (a flattened board: expanded elements)
            return tuple(map(built.__getitem__, positions))
        return tuple(map(self.__getitem__, positions))

    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, slice):
            return self.items()[index]
        if self._items is not None:
            return self._items[index]
        count = len(self)
        position = index + count if index < 0 else index
        if not 0 <= position < count:
            raise IndexError(f"{type(self).__name__} index out of range")
        found = self._built.get(position)
        if found is None:
            found = self._built[position] = self._build(position)
        return found

    def __iter__(self) -> Iterator[Any]:
        return iter(self.items())

    def __reversed__(self) -> Iterator[Any]:
        return reversed(self.items())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Rows):
            return len(self) == len(other) and self.items() == other.items()
        if isinstance(other, tuple):
            return len(self) == len(other) and self.items() == other
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.items())

    def __add__(self, other: Any) -> tuple[Any, ...]:
        if isinstance(other, (tuple, Rows)):
            return self.items() + tuple(other)
        return NotImplemented

    def __radd__(self, other: Any) -> tuple[Any, ...]:
        if isinstance(other, tuple):
            return other + self.items()
        return NotImplemented

    def __repr__(self) -> str:
        return repr(self.items())


class ElementTable(Rows):
    """Top-level elements of a netlist: plain cards as columns, the others as elements.

    Row ``i`` is ``special[i]`` when the card was read as an element (anything but a plain
    card), else the element of the plain card ``names[i] nodes[i] values[i]`` of kind
    ``kinds[i]`` read at ``sources[i]``, line ``lines[i]``
    (:meth:`~circuitlab.netlist.elements.base.Element.from_plain_card`).

    Parameters
    ----------
    kinds, names, nodes
        Per row: the element kind (class), the designator and the node names as written.
    values
        Per row: the card's value Expression (a constant; None for a special row).
    sources, lines
        Per row: the file and the 1-based line of the card.
    special
        The rows read as elements, by position.

    Examples
    --------
    >>> from circuitlab.netlist.elements import Resistor
    >>> from circuitlab.expressions import Expression
    >>> table = ElementTable([Resistor], ["R1"], [("a", "0")], [Expression.parse("1k")], ["rc.cir"], [2], {})
    >>> table[0] == Resistor("R1", ("a", "0"), value=Expression.parse("1k"))
    True
    >>> table == (table[0],), table[0].origin.line
    (True, 2)
    """

    __slots__ = ("kinds", "names", "nodes", "values", "sources", "lines", "special", "_lowered")

    def __init__(self, kinds: Sequence[type[Element]], names: Sequence[str],
                 nodes: Sequence[tuple[str, ...]], values: Sequence[Any], sources: Sequence[str | None],
                 lines: Sequence[int | None], special: Mapping[int, Element]) -> None:
        self.kinds, self.names, self.nodes = kinds, names, nodes
        self.values, self.sources, self.lines = values, sources, lines
        self.special = special
        self._built: dict[int, Element] = dict(special)
        self._items = None
        self._lowered: list[str] | None = None

    def lowered_names(self) -> list[str]:
        """The name of each row in lower case (element names are case-insensitive), made once.

        The reader's duplicate check makes them and the flat circuit's branch numbering
        reuses them (already hashed), instead of lowering every name again.
        """
        if self._lowered is None:
            self._lowered = list(map(str.lower, self.names))
        return self._lowered

    def _build(self, index: int) -> Element:
        return self.kinds[index].from_plain_card(self.names[index], self.nodes[index], self.values[index],
                                                 origin_at(self.sources[index], self.lines[index]))

    def with_rows(self, rows: Mapping[int, Element]) -> ElementTable:
        """The table with the rows at the positions of ``rows`` replaced by those elements.

        Parameters
        ----------
        rows
            Elements by position, each of the kind, name and nodes of the row it replaces (the
            row with another value: ``Circuit.with_values``).

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> from circuitlab.expressions import Expression
        >>> table = Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").elements
        >>> table.with_rows({1: table[1].with_value(Expression.parse("2k"))})[1].value.text
        '2k'
        """
        table = ElementTable(self.kinds, self.names, self.nodes, self.values, self.sources, self.lines,
                             {**self.special, **rows})
        table._lowered = self._lowered  # the same names
        return table

    def origin(self, index: int) -> Origin:
        """File and line of row ``index``, without building its element."""
        special = self.special.get(index)
        if special is not None:
            return special.origin or Origin()
        return origin_at(self.sources[index], self.lines[index])

    def __len__(self) -> int:
        return len(self.names)

    def __reduce__(self) -> tuple[Any, ...]:
        return ElementTable, (self.kinds, self.names, self.nodes, self.values, self.sources, self.lines,
                              self.special)


def kinds_of(elements: Sequence[Any]) -> Sequence[type[Element]]:
    """The kind (class) of each element of ``elements`` (circuit or flat elements), in order.

    Parameters
    ----------
    elements
        A tuple of elements or flat elements, or a table.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> [kind.__name__ for kind in kinds_of(Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").elements)]
    ['VoltageSource', 'Resistor']
    """
    if isinstance(elements, Rows):
        return elements.kinds
    if elements and not isinstance(elements[0], Element):  # flat elements
        return list(map(type, map(_ELEMENT, elements)))
    return list(map(type, elements))


def nodes_of(elements: Sequence[Any]) -> Sequence[tuple[str, ...]]:
    """The nodes of each element of ``elements`` (circuit or flat elements), in order.

    Parameters
    ----------
    elements
        A tuple of elements or flat elements, or a table.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> nodes_of(Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").elements)
    [('a', '0'), ('a', '0')]
    """
    if isinstance(elements, Rows):
        return elements.nodes
    return list(map(_NODES, elements))


def names_of(elements: Sequence[Element]) -> Sequence[str]:
    """The designator of each circuit element, in order.

    Parameters
    ----------
    elements
        A tuple of elements or an :class:`ElementTable`.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> names_of(Circuit.from_spice("t\\nV1 a 0 1\\nR1 a 0 1k\\n").elements)
    ['V1', 'R1']
    """
    if isinstance(elements, ElementTable):
        return elements.names
    return list(map(_NAME, elements))
