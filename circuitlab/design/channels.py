"""Hierarchical designs: subcircuit internals by flattened path, and channels found by role.

:func:`rectifier_diodes` lists the rectifier diodes of the flattened circuit (``X3.D1``);
:func:`channels` finds the repeated stages (one subcircuit instance per connected part of the
top-level netlist) with the ``[io]`` roles mapped onto each; :func:`channel_design` is one channel
alone.  The rules: docs/designs.md, "Hierarchical designs: channels".
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import replace
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.design.model import _clamp_diodes, _precision_rectifiers
from circuitlab.errors import DesignError
from circuitlab.expressions import Expression
from circuitlab.netlist.circuit import Circuit, is_ground
from circuitlab.netlist import registry

__all__ = ["Channel", "rectifier_diodes", "channels", "channel_design", "channel_of", "channel_of_node"]


@dataclass(frozen=True)
class Channel:
    """One repeated stage of a hierarchical design.

    Attributes
    ----------
    instance
        The subcircuit instance (``X3``).
    subcircuit
        Its subcircuit definition (``SLIPCH``).
    elements
        Top-level elements of the channel (its instance and its sources), netlist order.
    input, output, envelope, sampled
        The ``[io]`` roles in this channel (``V3``, ``out3``, ``env3``), ``None`` when
        the design's role is not at a port of the reference channel.
    """

    instance: str
    subcircuit: str
    elements: tuple[str, ...]
    input: str | None = None
    output: str | None = None
    envelope: str | None = None
    sampled: str | None = None

    def owns(self, path: str) -> bool:
        """Whether flattened element or node ``path`` (``X3.R2``, ``V3``) belongs to this channel."""
        key = path.upper()
        return key.startswith(self.instance.upper() + ".") or key in {e.upper() for e in self.elements}


def rectifier_diodes(circuit: Circuit) -> dict[str, str | None]:
    """Rectifier diodes of the flattened circuit: path -> op-amp path of its precision loop (or ``None``).

    Clamp diodes of precision rectifiers carry no signal and are left out, as in
    :meth:`circuitlab.design.Design.diode_names`; the rules are applied in each
    scope (the top level and every subcircuit instance) on the flattened nodes.

    Parameters
    ----------
    circuit
        The design's circuit.

    Returns
    -------
    dict
        Flattened diode path (``"X3.D1"``) -> flattened op-amp path or ``None``, netlist order.
    """
    flat = circuit.flatten(check=False)
    scopes: dict[str, list[Any]] = defaultdict(list)
    for element in flat.elements:
        prefix, _, _local = element.path.rpartition(".")
        scopes[prefix].append(replace(element.element, nodes=element.nodes))
    found: dict[str, str | None] = {}
    for element in flat.elements:
        if not registry.is_diode(element.element):
            continue
        prefix, _, local = element.path.rpartition(".")
        scope = Circuit(elements=tuple(scopes[prefix]))
        if local in _clamp_diodes(scope):
            continue
        loop = _precision_rectifiers(scope).get(local)
        found[element.path] = None if loop is None else (f"{prefix}.{loop}" if prefix else loop)
    return found


def _components(circuit: Circuit) -> list[list[Any]]:
    """Top-level elements grouped by connection (ground does not connect)."""
    parent: dict[str, str] = {}

    def find(key: str) -> str:
        while parent.setdefault(key, key) != key:
            parent[key] = parent[parent[key]]
            key = parent[key]
        return key

    for element in circuit.elements:
        own = f"element:{element.name.upper()}"
        for node in element.nodes:
            if not is_ground(node):
                parent[find(own)] = find(f"node:{node.lower()}")
        find(own)
    groups: dict[str, list[Any]] = defaultdict(list)
    for element in circuit.elements:
        groups[find(f"element:{element.name.upper()}")].append(element)
    return list(groups.values())


def channels(design: Any) -> tuple[Channel, ...]:
    """The channels of a hierarchical design, the ``[io]`` roles mapped onto each (empty when flat).

    A channel is a connected part of the top-level netlist holding exactly one
    subcircuit instance; only subcircuits instantiated more than once make
    channels.  The reference channel is the one whose instance the ``[io]``
    output, envelope or sampled node touches (or whose part holds the input source).

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`.

    Returns
    -------
    tuple of Channel
        In netlist order.
    """
    circuit = design.circuit
    groups = []
    for group in _components(circuit):
        instances = [e for e in group
                     if registry.is_subcircuit(e) and circuit.subcircuit(getattr(e, "subcircuit", "")) is not None]
        if len(instances) == 1:
            groups.append((instances[0], group))
    count: dict[str, int] = defaultdict(int)
    for instance, _ in groups:
        count[instance.subcircuit.upper()] += 1
    groups = [(i, g) for i, g in groups if count[i.subcircuit.upper()] > 1]
    if not groups:
        return ()
    io = design.io
    roles = {"output": io.output, "envelope": io.envelope, "sampled": io.sampled_node}

    def touches(instance: Any, group: list[Any]) -> bool:
        nodes = {n.lower() for n in instance.nodes}
        return any(r is not None and r.lower() in nodes for r in roles.values()) or any(
            e.name.upper() == (io.input or "").upper() for e in group)

    reference = next(((i, g) for i, g in groups if touches(i, g)), None)
    mapped: dict[str, int | None] = {}
    source_port = None
    if reference is not None:
        ports = [n.lower() for n in reference[0].nodes]
        for role, node in roles.items():
            mapped[role] = ports.index(node.lower()) if node is not None and node.lower() in ports else None
        source = next((e for e in reference[1] if e.name.upper() == (io.input or "").upper()), None)
        if source is not None:
            source_port = next((ports.index(n.lower()) for n in source.nodes if n.lower() in ports), None)
    result = []
    for instance, group in groups:
        same = reference is not None and instance.subcircuit.upper() == reference[0].subcircuit.upper()
        if not same:  # another kind of instance: a channel without [io] roles
            result.append(Channel(instance.name, instance.subcircuit, tuple(e.name for e in group)))
            continue
        nodes = {role: instance.nodes[index] if index is not None else None for role, index in mapped.items()}
        source_name = None
        if source_port is not None:
            node = instance.nodes[source_port].lower()
            source_name = next((e.name for e in group if registry.is_source(e) and node in (n.lower() for n in e.nodes)),
                               None)
        result.append(Channel(instance.name, instance.subcircuit, tuple(e.name for e in group), input=source_name,
                              output=nodes.get("output"), envelope=nodes.get("envelope"), sampled=nodes.get("sampled")))
    return tuple(result)


def channel_of(design_channels: tuple[Channel, ...], path: str) -> Channel | None:
    """The channel holding flattened element or top-level name ``path``, or ``None``.

    Parameters
    ----------
    design_channels
        The channels, as :func:`channels` gives them.
    path
        A flattened element path (``X3.R1``) or a top-level name.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> board = channels(load_design("designs/slip_board_16"))
    >>> channel_of(board, "X3.R1").instance, channel_of(board, "V3").instance, channel_of(board, "X99.R1")
    ('X3', 'X3', None)
    """
    return next((c for c in design_channels if c.owns(path)), None)


def channel_of_node(design: Any, node: str) -> Channel | None:
    """The channel whose elements touch flattened node ``node`` (``out3``, ``X3.o1``), or ``None``.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`; ``None`` for a flat one.
    node
        A node name of the flattened circuit; ``None`` for ground or a node no channel reaches.
    """
    found = channels(design)
    if not found or is_ground(node):
        return None
    key = node.lower()
    for flat in design.circuit.flatten(check=False).elements:
        if key in (n.lower() for n in flat.nodes):
            channel = channel_of(found, flat.path)
            if channel is not None:
                return channel
    return None


def channel_design(design: Any, channel: Channel) -> Any:
    """One channel of ``design`` alone: its elements, the ``[io]`` roles and spec nodes rebound.

    The channel's input source gets the reference source's AC magnitude (the
    other channels' sources are usually transient-only), so the spec targets
    and AC checks measure this channel exactly as they measure the reference.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`.
    channel
        One of :func:`channels` of it.

    Returns
    -------
    Design
        A design whose circuit holds only the channel's top-level elements.
    """
    circuit = design.circuit
    reference_source = circuit.element(design.io.input) if design.io.input else None
    names = {n.upper() for n in channel.elements}
    elements = []
    for element in circuit.elements:
        if element.name.upper() not in names:
            continue
        if channel.input is not None and element.name.upper() == channel.input.upper() and reference_source is not None:
            magnitude = reference_source.ac_magnitude or Expression.constant(1.0)
            element = replace(element, ac_magnitude=magnitude, ac_phase=reference_source.ac_phase)
        elements.append(element)
    if not elements:
        raise DesignError(f"channel {channel.instance} has no elements")
    io = design.io
    rename = {old.lower(): new for old, new in ((io.output, channel.output), (io.envelope, channel.envelope),
                                                (io.sampled_node, channel.sampled)) if old and new}
    new_io = replace(io, input=channel.input or io.input,
                     output=rename.get((io.output or "").lower(), io.output),
                     envelope=rename.get((io.envelope or "").lower(), io.envelope),
                     sampled=rename.get((io.sampled or "").lower(), io.sampled) if io.sampled else io.sampled)
    targets = tuple(
        replace(t, measure=replace(t.measure, node=rename.get(t.measure.node.lower(), t.measure.node)))
        if t.measure is not None else t for t in design.spec.targets)
    return replace(design, name=f"{design.name}[{channel.instance}]", circuit=replace(circuit, elements=tuple(elements)),
                   io=new_io, spec=replace(design.spec, targets=targets))
