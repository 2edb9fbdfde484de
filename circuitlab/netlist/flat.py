"""The flattened circuit: primitive elements with evaluated values and the MNA unknown numbering.

:func:`circuitlab.netlist.flatten.flatten_circuit` builds a :class:`FlatCircuit` from a
:class:`~circuitlab.netlist.circuit.Circuit`; analyses read it and call each element's ``stamp``.
"""

from __future__ import annotations

from collections.abc import Callable, Container, Mapping
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

from circuitlab.errors import NetlistError, TopologyError
from circuitlab.netlist import registry
from circuitlab.netlist.data import is_ground
from circuitlab.netlist.elements import GROUND, Element, Origin

__all__ = ["FlatElement", "FlatCircuit"]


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


@dataclass(frozen=True)
class FlatCircuit:
    """A flattened circuit ready for MNA: primitive elements and an unknown numbering.

    Unknowns are the non-ground node voltages (in :attr:`nodes` order)
    followed by one current per branch (voltage sources, inductors,
    controlled voltage sources and op-amp outputs).  :attr:`circuit` is the
    :class:`~circuitlab.netlist.circuit.Circuit` it was flattened from (typed ``Any`` here:
    this module sits below the Circuit, docs/architecture.md, "The netlist modules").
    """

    circuit: Any
    elements: tuple[FlatElement, ...]
    nodes: tuple[str, ...]
    domain: str = "numeric"

    @cached_property
    def node_index(self) -> dict[str, int]:
        """Node name (lower case) -> unknown index."""
        return {node.lower(): i for i, node in enumerate(self.nodes)}

    @cached_property
    def branch_index(self) -> dict[str, tuple[int, ...]]:
        """Element path (lower case) -> indices of its branch-current unknowns."""
        index = len(self.nodes)
        result: dict[str, tuple[int, ...]] = {}
        for flat in self.elements:
            count = flat.element.branch_count
            result[flat.path.lower()] = tuple(range(index, index + count))
            index += count
        return result

    @property
    def size(self) -> int:
        """Number of MNA unknowns."""
        return len(self.nodes) + sum(flat.element.branch_count for flat in self.elements)

    @cached_property
    def unknown_names(self) -> tuple[str, ...]:
        """``v(node)`` and ``i(element)`` labels of the unknowns."""
        names = [f"v({node})" for node in self.nodes]
        for flat in self.elements:
            names += [f"i({flat.path})"] * flat.element.branch_count
        return tuple(names)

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
        for flat in self.elements:
            if flat.path.lower() == path.lower():
                return flat
        raise NetlistError(f"no element named {path!r}", source=self.circuit.source)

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
              skip: Container[int] = ()) -> None:
        """Stamp every element; ``values`` optionally replaces per-element values by path.

        A stamper with a ``begin_element(flat_element)`` method is told which element
        stamps next (the numeric stamper uses it to name an element whose stamp is not finite).
        ``skip`` holds positions in :attr:`elements` not stamped here (stamped by kind elsewhere).
        """
        begin = getattr(stamper, "begin_element", None)
        index_of: dict[str, int] = {}  # node name as written -> unknown index, looked up once
        branch_index = self.branch_index
        resolvers: dict[str, Callable[[str], int]] = {}  # one branch lookup per subcircuit scope
        for position, flat in enumerate(self.elements):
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
        return tuple(f for f in self.elements if registry.is_source(f.element))

    @cached_property
    def is_linear(self) -> bool:
        """Whether every element is linear at DC: no diodes, no ``limited`` op-amp (TL074) unless ``ideal``.

        A limited op-amp may saturate and has the small-signal gain of its operating point, as in
        ngspice's ``.ac``; analyses taking linear circuits only treat it by its linear region.
        """
        return all(
            flat.element.linear
            and not (registry.is_opamp(flat.element) and flat.element.level == "limited"
                     and not flat.values.get("ideal"))
            for flat in self.elements)

    def opamps(self) -> tuple[FlatElement, ...]:
        """The op-amp elements."""
        return tuple(f for f in self.elements if registry.is_opamp(f.element))

    def voltage_sources(self) -> tuple[FlatElement, ...]:
        """The independent voltage sources."""
        return tuple(f for f in self.elements if registry.is_a(f.element, registry.VOLTAGE_SOURCE))
