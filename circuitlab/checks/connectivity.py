"""Connectivity check: the board's KiCad netlist against the design's netlist.

Each board pin is mapped to a design terminal through the designators
(:func:`circuitlab.checks.board_parts.resolve_designator`, :mod:`circuitlab.models.pinouts`), the
nets are matched as a graph, and terminals left on another net are reported as ``swapped``,
``reversed``, ``connection-extra``, ``connection-missing`` or ``not-on-board``.  The mapping, the
matching and what is not compared: docs/pcb.md, "5. Connectivity".
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import field
from typing import Any

from circuitlab.checks.board_parts import Deviation, resolve_designator
from circuitlab.data_classes import dataclass
from circuitlab.design.model import Design
from circuitlab.io.kicad_netlist import KicadNetlist
from circuitlab.models.pinouts import pinout_of
from circuitlab.netlist import registry

__all__ = ["ConnectivityReport", "check_connectivity", "GROUND_NAMES"]

#: board net names that are the design's ground node ``0``
GROUND_NAMES = ("gnd", "0", "agnd", "gnda", "gndd", "dgnd", "vss", "com", "ground")
_TERMINAL_NAMES = {"inp": "in+", "inn": "in−", "out": "out", "anode": "anode", "cathode": "cathode"}


@dataclass(frozen=True)
class ConnectivityReport:
    """Findings of :func:`check_connectivity` and the net pairing it found.

    Attributes
    ----------
    deviations
        Connectivity findings (all at fail level except supply-pin warnings).
    net_map
        Design node -> board net name.
    compared
        Design elements whose connections were compared.
    """

    deviations: tuple[Deviation, ...]
    net_map: dict[str, str] = field(default_factory=dict)
    compared: tuple[str, ...] = ()


def _terminals(element: Any) -> tuple[str, ...]:
    return element.pin_names  # declared by the element kind


def _node_key(name: str) -> str:
    """A board net or design node name compared loosely: ``/sheet/out`` -> ``out``, ``GND`` -> ``0``."""
    text = name.strip().rsplit("/", 1)[-1].lower()
    return "0" if text in GROUND_NAMES else text


def check_connectivity(design: Design, netlist: KicadNetlist) -> ConnectivityReport:
    """Compare the board netlist's connections with the design's (see the module docstring).

    Parameters
    ----------
    design
        The design (its ``[board]`` maps packages to op-amp units).
    netlist
        The board's KiCad netlist (:func:`circuitlab.io.kicad_netlist.read_kicad_netlist`).
    """
    elements = {e.name: e for e in design.circuit.elements}
    compared = [name for name in design.board_parts()
                if registry.is_passive(elements[name]) or registry.is_diode(elements[name])
                or registry.is_opamp(elements[name])]
    deviations: list[Deviation] = []
    for name in [n for n in compared if registry.is_opamp(elements[n])]:
        part = design.parts.opamps.get(name, elements[name].model)
        if pinout_of(part) is None:
            compared.remove(name)
            deviations.append(Deviation("not-compared", "warning", (name,), f"{name} is a {part}, whose package pin "
                                        "map circuitlab does not know (circuitlab/models/pinouts.py): its "
                                        "connections are not compared."))
    design_node = {(name, terminal): elements[name].nodes[index]
                   for name in compared for index, terminal in enumerate(_terminals(elements[name]))}
    board_net: dict[tuple[str, str], int] = {}
    board_pin: dict[tuple[str, str], str] = {}
    supply: dict[str, dict[str, int]] = defaultdict(dict)
    resolved_cache: dict[str, Any] = {}
    source = netlist.source
    for index, net in enumerate(netlist.nets):
        for ref, pin, function in net.nodes:
            if ref not in resolved_cache:
                resolved_cache[ref] = resolve_designator(design, ref)
            resolved = resolved_cache[ref]
            if resolved.kind not in ("part", "package", "unit"):
                continue
            terminal = _board_terminal(design, elements, resolved, ref, pin, function)
            if terminal is None:
                continue
            if terminal[1] in ("V+", "V-"):
                supply[ref][terminal[1]] = index
                continue
            if terminal[0] not in compared or terminal in board_net:
                continue
            board_net[terminal] = index
            board_pin[terminal] = f"{ref} pin {pin}"
    on_board = {name for name, _ in board_net}
    components = {component.ref for component in netlist.components}
    for name in compared:
        if name in on_board:
            continue
        holder = design.board.holder_of(name)
        ref = holder[0] if holder else name.upper()
        if ref in components:
            deviations.append(Deviation("connection-missing", "fail", (name,), f"{name} ({ref} in {source}) is on "
                                        "the board, but none of its pins is connected."))
        else:
            deviations.append(Deviation("not-on-board", "fail", (name,), f"{name} is not in the board netlist "
                                        f"{source}" + (f" (nor {ref}, its package)" if holder else "") + "."))
    match, orientation = _pair_nets(netlist, compared, elements, design_node, board_net)
    names = [net.name for net in netlist.nets]

    def actual(name: str, terminal: str) -> int | None:
        if orientation.get(name):
            terminal = {"1": "2", "2": "1"}[terminal]
        return board_net.get((name, terminal))

    wrong: dict[str, list[str]] = defaultdict(list)
    for (name, terminal), node in design_node.items():
        if name not in on_board:
            continue
        if actual(name, terminal) != match.get(node):
            wrong[name].append(terminal)
    # swaps: two parts of one kind, each on the other's nets
    kinds = defaultdict(list)
    for name in wrong:
        kinds[type(elements[name])].append(name)
    for group in kinds.values():
        for i, first in enumerate(group):
            for second in group[i + 1:]:
                if first in wrong and second in wrong and _exchanged(first, second, elements, design_node, match,
                                                                      board_net):
                    deviations.append(Deviation(
                        "swapped", "fail", (first, second),
                        f"{first} and {second} are exchanged on the board: {first} sits on "
                        f"{_nets(first, elements, board_net, names)}, where the design has {second} "
                        f"({_nodes(second, elements)}), and {second} on {_nets(second, elements, board_net, names)} "
                        f"({first} belongs on {_nodes(first, elements)})."))
                    del wrong[first], wrong[second]
    for name in list(wrong):
        terminals = wrong[name]
        if len(terminals) == 2:
            a, b = terminals
            if actual(name, a) == match.get(design_node[(name, b)]) and actual(name, b) == match.get(design_node[(name, a)]):
                what = "its inputs are crossed" if registry.is_opamp(elements[name]) else "it is mounted the wrong way round"
                deviations.append(Deviation(
                    "reversed", "fail", (name,),
                    f"{name}: {what}: {_TERMINAL_NAMES.get(a, a)} ({board_pin[(name, a)]}) is on "
                    f"{_net_name(names, actual(name, a))}, {_TERMINAL_NAMES.get(b, b)} ({board_pin[(name, b)]}) on "
                    f"{_net_name(names, actual(name, b))}."))
                del wrong[name]
    # shorts: a board net that holds every board terminal of a second design node
    reverse = {net: node for node, net in match.items()}
    terminals_of = defaultdict(list)
    for (name, terminal), node in design_node.items():
        if name in on_board:
            terminals_of[node].append((name, terminal))
    reported: set[tuple[str, str]] = set()
    for node, members in terminals_of.items():
        nets = {actual(name, terminal) for name, terminal in members}
        if len(nets) != 1:
            continue
        (net,) = nets
        if net is None or match.get(node) == net:
            continue
        other = reverse.get(net)
        if other is None:
            continue
        parts = sorted({name for name, _ in members})
        deviations.append(Deviation(
            "connection-extra", "fail", tuple(parts),
            f"board {_net_name(names, net)} joins design nodes {other} and {node}: a connection the design "
            f"does not have ({node}: {', '.join(_pin_label(m, board_pin) for m in members)})."))
        reported.update(members)
    for name, terminals in wrong.items():
        for terminal in terminals:
            if (name, terminal) in reported:
                continue
            node = design_node[(name, terminal)]
            net = actual(name, terminal)
            label = _pin_label((name, terminal), board_pin)
            peers = [_pin_label(m, board_pin) for m in terminals_of[node] if m != (name, terminal)]
            with_whom = f" (with {', '.join(peers)})" if peers else ""
            if net is None:
                where = "is not connected"
            elif reverse.get(net):
                where = f"is on {_net_name(names, net)}, node {reverse[net]}'s net"
            else:
                where = f"is on {_net_name(names, net)}"
            deviations.append(Deviation(
                "connection-missing", "fail", (name,),
                f"{label} should connect to node {node}{with_whom}{_board_of(match, node, names)}, but {where}."))
    deviations += _supply_findings(design, elements, supply, resolved_cache, names)
    net_map = {node: names[net] for node, net in match.items()}
    return ConnectivityReport(deviations=tuple(deviations), net_map=net_map, compared=tuple(compared))


def _board_terminal(design: Design, elements: dict, resolved: Any, ref: str, pin: str,
                    function: str) -> tuple[str, str] | None:
    """The design terminal (element, terminal) of a board pin, ``(ref, "V+")`` for a supply pin, else ``None``."""
    first = elements[resolved.instances[0]] if resolved.instances else None
    if resolved.kind == "part" and first is not None and not registry.is_opamp(first):
        if registry.is_diode(first):
            named = function.strip().upper()
            if named in ("A", "ANODE") or (not named and pin == "2"):
                return first.name, "anode"
            if named in ("K", "C", "CATHODE") or (not named and pin == "1"):
                return first.name, "cathode"
            return None
        return (first.name, pin) if pin in ("1", "2") else None
    if first is None or not registry.is_opamp(first):
        return None
    part = design.parts.opamps.get(first.name, first.model)
    pinout = pinout_of(part)
    if pinout is None:
        return None
    for rail, number in pinout.power.items():
        if pin == number:
            return ref, rail
    found = pinout.unit_of_pin(pin)
    if found is None:
        return None
    unit, terminal = found
    if resolved.kind == "package":
        return (resolved.instances[unit], terminal) if unit < len(resolved.instances) else None
    # a part or one unit named on its own (X1, U1B): only the pins of its unit
    wanted = resolved.units[0] if resolved.kind == "unit" else 0
    return (first.name, terminal) if unit == wanted else None


def _pair_nets(netlist: KicadNetlist, compared: list[str], elements: dict, design_node: dict,
               board_net: dict) -> tuple[dict[str, int], dict[str, bool]]:
    """Pair design nodes with board nets (votes from anchors, then from oriented two-terminal parts)."""
    anchors: dict[tuple[str, int], float] = defaultdict(float)
    nodes = set(design_node.values())
    keyed = {_node_key(node): node for node in nodes}
    for index, net in enumerate(netlist.nets):
        node = keyed.get(_node_key(net.name))
        if node is not None:
            anchors[(node, index)] += 2.0
    symmetric = [name for name in compared if registry.is_passive(elements[name])]
    for (name, terminal), node in design_node.items():
        if name not in symmetric and (name, terminal) in board_net:
            anchors[(node, board_net[(name, terminal)])] += 1.0
    orientation: dict[str, bool] = {}
    match: dict[str, int] = {}
    for _ in range(4):
        votes = defaultdict(float, anchors)
        for name in symmetric:
            a, b = design_node[(name, "1")], design_node[(name, "2")]
            p, q = board_net.get((name, "1")), board_net.get((name, "2"))
            straight = (match.get(a) == p and p is not None) + (match.get(b) == q and q is not None)
            crossed = (match.get(a) == q and q is not None) + (match.get(b) == p and p is not None)
            if match and crossed != straight:
                orientation[name] = crossed > straight
                first, second = (q, p) if orientation[name] else (p, q)
                for node, net in ((a, first), (b, second)):
                    if net is not None:
                        votes[(node, net)] += 1.0
            else:
                orientation[name] = False
                for node in (a, b):
                    for net in (p, q):
                        if net is not None:
                            votes[(node, net)] += 0.5
        match = _greedy(votes)
    return match, orientation


def _greedy(votes: dict[tuple[str, int], float]) -> dict[str, int]:
    """One board net per design node, strongest votes first (ties: file order of the nets)."""
    match: dict[str, int] = {}
    taken: set[int] = set()
    for (node, net), _ in sorted(votes.items(), key=lambda item: (-item[1], item[0][1], item[0][0])):
        if node not in match and net not in taken:
            match[node] = net
            taken.add(net)
    return match


def _exchanged(first: str, second: str, elements: dict, design_node: dict, match: dict, board_net: dict) -> bool:
    """Whether each part's board nets are the other's design nets (either way round for R, C, L)."""
    def board(name: str) -> list[Any]:
        return [board_net.get((name, t)) for t in _terminals(elements[name])]

    def wanted(name: str) -> list[Any]:
        return [match.get(design_node[(name, t)]) for t in _terminals(elements[name])]

    symmetric = registry.is_passive(elements[first])

    def same(x: list[Any], y: list[Any]) -> bool:
        if None in x or None in y:
            return False
        return sorted(map(str, x)) == sorted(map(str, y)) if symmetric else x == y

    return same(board(first), wanted(second)) and same(board(second), wanted(first))


def _net_name(names: list[str], net: int | None) -> str:
    return "no net" if net is None else f"net {names[net]!r}"


def _nets(name: str, elements: dict, board_net: dict, names: list[str]) -> str:
    nets = [board_net.get((name, t)) for t in _terminals(elements[name])]
    return "–".join(names[n] if n is not None else "(open)" for n in nets)


def _nodes(name: str, elements: dict) -> str:
    return "–".join(elements[name].nodes)


def _pin_label(terminal: tuple[str, str], board_pin: dict) -> str:
    name, which = terminal
    label = f"{name} {_TERMINAL_NAMES.get(which, 'pin ' + which)}"
    pin = board_pin.get(terminal)
    return f"{label} ({pin})" if pin and not pin.upper().startswith(f"{name.upper()} ") else label


def _board_of(match: dict, node: str, names: list[str]) -> str:
    return f" = board net {names[match[node]]!r}" if node in match else ""


def _supply_findings(design: Design, elements: dict, supply: dict, resolved: dict,
                     names: list[str]) -> list[Deviation]:
    findings = []
    for ref, item in resolved.items():
        if item.kind not in ("package", "part") or not item.instances:
            continue
        first = elements[item.instances[0]]
        if not registry.is_opamp(first) or pinout_of(design.parts.opamps.get(first.name, first.model)) is None:
            continue
        pins = supply.get(ref, {})
        missing = [rail for rail in ("V+", "V-") if rail not in pins]
        if missing:
            findings.append(Deviation("supply", "warning", item.instances, f"{ref}: supply pin "
                                      f"{' and '.join(missing)} not connected on the board."))
        elif pins["V+"] == pins["V-"]:
            findings.append(Deviation("supply", "warning", item.instances, f"{ref}: V+ and V- are both on net "
                                      f"{names[pins['V+']]!r}."))
    return findings
