"""A schematic of a circuit drawn from its netlist: automatic layout, self-contained SVG.

A layered "net column" layout with an analog schematic's conventions (ground symbols instead of a
ground wire, nets ordered along the signal flow, parts in lanes); the rules, and why neither
schemdraw nor netlistsvg, are in docs/reports.md, "Schematic".
"""

from __future__ import annotations

import math
from collections import defaultdict, deque
from collections.abc import Mapping, Sequence
from dataclasses import field
from html import escape

from circuitlab.data_classes import dataclass
from circuitlab.netlist import registry

__all__ = ["Part", "Schematic", "schematic_of_circuit", "layout", "render_svg"]

GROUND = "0"
UNIT = 40.0  # pixels per layout unit
COLUMN_GAP = 2.8  # layout units between net columns
LANE_GAP = 1.7
HANGING_GAP = 1.8  # between grounded parts of one net (room for the labels)


@dataclass(frozen=True)
class Part:
    """One element to draw.

    Attributes
    ----------
    name
        Label (``R1``).
    kind
        SPICE letter (``R``, ``C``, ``L``, ``D``, ``V``, ``I``) or ``"opamp"``;
        anything else is drawn as a box with its pins.
    nodes
        Net names: ``(a, b)`` for two terminals (``(anode, cathode)``, ``(+, −)``
        for a source), ``(non-inverting, inverting, output)`` for an op-amp.
    value
        Text under the name (``10 nF``).
    """

    name: str
    kind: str
    nodes: tuple[str, ...]
    value: str = ""


@dataclass(frozen=True)
class Schematic:
    """A laid-out schematic: the parts, where each is drawn, and the SVG.

    Attributes
    ----------
    title
        Caption drawn at the top.
    parts
        The parts drawn.
    columns
        Net -> x of its column (layout units).
    placements
        Part name -> ``(x, y)`` of its body centre (layout units).
    svg
        The SVG document (UTF-8 text).
    """

    title: str
    parts: tuple[Part, ...]
    columns: Mapping[str, float]
    placements: Mapping[str, tuple[float, float]]
    svg: str = field(repr=False)


def _is_ground(node: str) -> bool:
    return node.lower() in ("0", "gnd")


def _two_terminal(part: Part) -> bool:
    return part.kind in "RCLDVI" and len(part.nodes) == 2


def _net_order(parts: Sequence[Part], start: Sequence[str]) -> list[str]:
    """Nets in breadth-first order from ``start`` along the signal flow (op-amps: inputs -> output)."""
    neighbours: dict[str, list[str]] = defaultdict(list)
    nets: list[str] = []
    for part in parts:
        for node in part.nodes:
            if not _is_ground(node) and node not in nets:
                nets.append(node)
        if part.kind == "opamp":
            # the inverting input's net right after the non-inverting one: the feedback network
            # then sits left of and under the op-amp, as drawn by hand, not past its output
            plus, minus, out = part.nodes
            neighbours[plus].extend([minus, out])
            neighbours[minus].append(out)
        else:
            live = [n for n in part.nodes if not _is_ground(n)]
            for a in live:
                neighbours[a].extend(b for b in live if b != a)
    order: list[str] = []
    seen: set[str] = set()
    for root in [*start, *nets]:
        if root in seen or _is_ground(root) or root not in nets:
            continue
        queue = deque([root])
        seen.add(root)
        while queue:
            net = queue.popleft()
            order.append(net)
            for other in neighbours[net]:
                if other not in seen:
                    seen.add(other)
                    queue.append(other)
    return order


@dataclass
class _Layout:
    columns: dict[str, float]
    lanes: dict[str, int]
    hanging: dict[str, tuple[float, str]]  # part -> (x, net)
    lane_count: int


def layout(parts: Sequence[Part], *, start: Sequence[str] = ()) -> _Layout:
    """Column of every net, lane of every horizontal part, position of every grounded part.

    Parameters
    ----------
    parts
        The parts.
    start
        Nets to start the signal-flow order from (the input source's net first).
    """
    order = _net_order(parts, start)
    hanging_by_net: dict[str, list[Part]] = defaultdict(list)
    horizontal: list[Part] = []
    for part in parts:
        live = [n for n in part.nodes if not _is_ground(n)]
        if not live:
            continue
        if _two_terminal(part) and len(live) == 1:
            hanging_by_net[live[0]].append(part)
        elif _two_terminal(part) and live[0] == live[1]:
            continue  # both ends on one net: nothing to draw
        else:
            horizontal.append(part)
    columns: dict[str, float] = {}
    x = 1.2
    for net in order:
        columns[net] = x
        width = max(COLUMN_GAP, HANGING_GAP * len(hanging_by_net[net]) + 1.4)
        x += width
    hanging = {}
    for net, members in hanging_by_net.items():
        for k, part in enumerate(members):
            hanging[part.name] = (columns[net] + HANGING_GAP * k, net)

    def span(part: Part) -> tuple[float, float]:
        xs = [columns[n] for n in part.nodes if not _is_ground(n)]
        if part.kind == "opamp":
            xs.append(columns[part.nodes[2]] - 2.0)
        return min(xs), max(xs)

    lanes: dict[str, int] = {}
    occupied: list[list[tuple[float, float]]] = []
    for part in sorted(horizontal, key=lambda p: (span(p)[0], -span(p)[1])):
        low, high = span(part)
        height = 2 if part.kind == "opamp" else 1
        lane = 0
        while True:
            rows = range(lane, lane + height)
            if all(all(high <= a + 1e-9 or low >= b - 1e-9 for a, b in (occupied[r] if r < len(occupied) else []))
                   for r in rows):
                break
            lane += 1
        for r in range(lane, lane + height):
            while len(occupied) <= r:
                occupied.append([])
            occupied[r].append((low, high))
        lanes[part.name] = lane
    return _Layout(columns, lanes, hanging, len(occupied))


# ---------------------------------------------------------------- drawing


class _Canvas:
    def __init__(self) -> None:
        self.items: list[str] = []

    def line(self, points: Sequence[tuple[float, float]], *, width: float = 1.6, color: str = "#222") -> None:
        path = " ".join(f"{x * UNIT:.1f},{y * UNIT:.1f}" for x, y in points)
        self.items.append(f'<polyline points="{path}" fill="none" stroke="{color}" stroke-width="{width}" '
                          'stroke-linejoin="round" stroke-linecap="round"/>')

    def dot(self, x: float, y: float) -> None:
        self.items.append(f'<circle cx="{x * UNIT:.1f}" cy="{y * UNIT:.1f}" r="3.2" fill="#222"/>')

    def circle(self, x: float, y: float, radius: float) -> None:
        self.items.append(f'<circle cx="{x * UNIT:.1f}" cy="{y * UNIT:.1f}" r="{radius * UNIT:.1f}" fill="white" '
                          'stroke="#222" stroke-width="1.6"/>')

    def polygon(self, points: Sequence[tuple[float, float]], fill: str = "white") -> None:
        path = " ".join(f"{x * UNIT:.1f},{y * UNIT:.1f}" for x, y in points)
        self.items.append(f'<polygon points="{path}" fill="{fill}" stroke="#222" stroke-width="1.6"/>')

    def text(self, x: float, y: float, text: str, *, size: int = 12, anchor: str = "middle", color: str = "#222",
             weight: str = "normal", css: str = "") -> None:
        self.items.append(f'<text x="{x * UNIT:.1f}" y="{y * UNIT:.1f}" font-size="{size}" text-anchor="{anchor}" '
                          f'fill="{color}" font-weight="{weight}"{f" class={chr(34)}{css}{chr(34)}" if css else ""}>'
                          f"{escape(text)}</text>")


def _symbol(canvas: _Canvas, kind: str, start: tuple[float, float], end: tuple[float, float]) -> None:
    """Draw a two-terminal symbol between ``start`` and ``end`` (horizontal or vertical), leads included."""
    (x0, y0), (x1, y1) = start, end
    length = math.hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length  # along
    nx, ny = -uy, ux  # across
    body = 1.0
    a = 0.5 * (length - body)

    def at(along: float, across: float = 0.0) -> tuple[float, float]:
        return x0 + ux * along + nx * across, y0 + uy * along + ny * across

    if kind == "R":
        points = [at(0), at(a)]
        for k in range(6):
            points.append(at(a + (k + 0.5) * body / 6, 0.22 if k % 2 == 0 else -0.22))
        points += [at(a + body), at(length)]
        canvas.line(points)
    elif kind == "C":
        gap = 0.12
        canvas.line([at(0), at(length / 2 - gap)])
        canvas.line([at(length / 2 + gap), at(length)])
        canvas.line([at(length / 2 - gap, -0.35), at(length / 2 - gap, 0.35)], width=2.4)
        canvas.line([at(length / 2 + gap, -0.35), at(length / 2 + gap, 0.35)], width=2.4)
    elif kind == "L":
        canvas.line([at(0), at(a)])
        points = []
        for k in range(4):
            for step in range(9):
                angle = math.pi * step / 8
                points.append(at(a + body / 4 * (k + 0.5 - 0.5 * math.cos(angle)), 0.25 * math.sin(angle)))
        canvas.line(points)
        canvas.line([at(a + body), at(length)])
    elif kind == "D":
        canvas.line([at(0), at(length / 2 - 0.25)])
        canvas.line([at(length / 2 + 0.25), at(length)])
        canvas.polygon([at(length / 2 - 0.25, -0.3), at(length / 2 - 0.25, 0.3), at(length / 2 + 0.25)])
        canvas.line([at(length / 2 + 0.25, -0.3), at(length / 2 + 0.25, 0.3)], width=2.2)
    elif kind in "VI":
        radius = 0.42
        canvas.line([at(0), at(length / 2 - radius)])
        canvas.line([at(length / 2 + radius), at(length)])
        cx, cy = at(length / 2)
        canvas.circle(cx, cy, radius)
        if kind == "V":
            px, py = at(length / 2 - 0.2)
            mx, my = at(length / 2 + 0.2)
            canvas.text(px, py + 0.12, "+", size=13)
            canvas.text(mx, my + 0.12, "−", size=13)
        else:
            canvas.line([at(length / 2 + 0.25), at(length / 2 - 0.25)])
            canvas.polygon([at(length / 2 - 0.25), at(length / 2 - 0.1, 0.1), at(length / 2 - 0.1, -0.1)], fill="#222")
    else:
        canvas.line([at(0), at(a)])
        canvas.line([at(a + body), at(length)])
        corners = [at(a, -0.3), at(a + body, -0.3), at(a + body, 0.3), at(a, 0.3)]
        canvas.polygon(corners)


def _ground(canvas: _Canvas, x: float, y: float) -> None:
    canvas.line([(x, y), (x, y + 0.2)])
    for k, half in enumerate((0.3, 0.19, 0.08)):
        canvas.line([(x - half, y + 0.2 + 0.12 * k), (x + half, y + 0.2 + 0.12 * k)])


def render_svg(parts: Sequence[Part], *, title: str = "", start: Sequence[str] = (),
               highlight: Mapping[str, str] | None = None) -> Schematic:
    """Lay out ``parts`` and draw them as one SVG document.

    Parameters
    ----------
    parts
        The parts (:class:`Part`).
    title
        Caption at the top.
    start
        Nets the signal flow starts from (the input source's net).
    highlight
        Net -> role (``{"out": "output"}``): its name is drawn in colour and the roles are
        listed under the title (a longer label above the column would collide with part names).
    """
    placed = layout(parts, start=start)
    columns, lanes = placed.columns, placed.lanes
    top = 1.6 if title or highlight else 0.8
    lane_y = {lane: top + 0.9 + LANE_GAP * lane for lane in range(max(placed.lane_count, 1) + 1)}
    hang_top = top + 0.9 + LANE_GAP * max(placed.lane_count, 1) - 0.2
    canvas = _Canvas()
    attachments: dict[str, list[float]] = defaultdict(list)
    placements: dict[str, tuple[float, float]] = {}
    label_size = 11
    for part in parts:
        live = [n for n in part.nodes if not _is_ground(n)]
        if part.name in placed.hanging:
            x, net = placed.hanging[part.name]
            y0, y1 = hang_top, hang_top + 2.0
            if abs(x - columns[net]) > 1e-9:
                canvas.line([(columns[net], y0), (x, y0)])
                attachments[net].append(y0)
            else:
                attachments[net].append(y0)
            # a source's + terminal (or a diode's anode) is the first node: upward when it is the live one
            upward_first = _is_ground(part.nodes[1])
            start_point, end_point = ((x, y0), (x, y1)) if upward_first else ((x, y1), (x, y0))
            _symbol(canvas, part.kind, start_point, end_point)
            _ground(canvas, x, y1)
            canvas.text(x + 0.45, (y0 + y1) / 2 - 0.05, part.name, size=label_size, anchor="start", weight="bold")
            canvas.text(x + 0.45, (y0 + y1) / 2 + 0.3, part.value, size=label_size - 1, anchor="start")
            placements[part.name] = (x, (y0 + y1) / 2)
        elif part.name in lanes and part.kind == "opamp":
            y = lane_y[lanes[part.name]]
            plus, minus, out = part.nodes
            x_out = columns[out]
            right = x_out - 0.5
            left = right - 1.4
            canvas.polygon([(left, y - 0.4), (left, y + 1.2), (right, y + 0.4)])
            canvas.text(left + 0.22, y + 0.13, "+", size=13)
            canvas.text(left + 0.22, y + 0.93, "−", size=13)
            canvas.line([(right, y + 0.4), (x_out, y + 0.4)])
            attachments[out].append(y + 0.4)
            for node, pin_y in ((plus, y), (minus, y + 0.8)):
                if _is_ground(node):
                    canvas.line([(left, pin_y), (left - 0.4, pin_y)])
                    _ground(canvas, left - 0.4, pin_y)
                    continue
                x_net = columns[node]
                if x_net <= left - 0.3:
                    canvas.line([(left, pin_y), (x_net, pin_y)])
                    attachments[node].append(pin_y)
                else:  # the net lies to the right (feedback): route below the triangle
                    below = y + 1.55
                    canvas.line([(left, pin_y), (left - 0.3, pin_y), (left - 0.3, below), (x_net, below)])
                    attachments[node].append(below)
            canvas.text((left + right) / 2, y - 0.55, part.name, size=label_size, weight="bold")
            canvas.text((left + right) / 2 + 0.05, y + 1.5 if not any(
                columns.get(n, -1) > left - 0.3 for n in (plus, minus) if not _is_ground(n)) else y - 0.9,
                part.value, size=label_size - 1)
            placements[part.name] = ((left + right) / 2, y + 0.4)
        elif part.name in lanes:
            y = lane_y[lanes[part.name]]
            xs = [columns[n] for n in live]
            if _two_terminal(part):
                a, b = part.nodes
                xa, xb = columns[a], columns[b]
                low, high = min(xa, xb), max(xa, xb)
                # the body sits in the gap right of the leftmost column, never on a crossing column
                body_start = low + 0.35
                body_end = min(high, low + COLUMN_GAP) - 0.35
                forward = xa <= xb
                if part.kind in "DVI" and not forward:
                    _symbol(canvas, part.kind, (body_end, y), (body_start, y))
                else:
                    _symbol(canvas, part.kind, (body_start, y), (body_end, y))
                canvas.line([(low, y), (body_start, y)])
                canvas.line([(body_end, y), (high, y)])
                attachments[a].append(y)
                attachments[b].append(y)
                middle = (body_start + body_end) / 2
                canvas.text(middle, y - 0.42, part.name, size=label_size, weight="bold")
                canvas.text(middle, y + 0.62, part.value, size=label_size - 1)
                placements[part.name] = (middle, y)
            else:  # a box with its pins on the lane
                low, high = min(xs), max(xs)
                canvas.polygon([(low + 0.3, y - 0.4), (high - 0.3, y - 0.4), (high - 0.3, y + 0.4), (low + 0.3, y + 0.4)])
                canvas.text((low + high) / 2, y + 0.1, f"{part.name} {part.value}".strip(), size=label_size)
                for node in live:
                    attachments[node].append(y)
                placements[part.name] = ((low + high) / 2, y)
    roles = dict(highlight or {})
    for net, x in columns.items():
        ys = attachments.get(net, [])
        if not ys:
            continue
        y_top, y_bottom = min(ys), max(ys)
        label_y = y_top - 0.35
        if y_bottom > y_top:
            canvas.line([(x, y_top), (x, y_bottom)])
        counts: dict[float, int] = defaultdict(int)
        for y in ys:
            counts[round(y, 6)] += 1
        for y, count in counts.items():
            # a junction is where three or more wire ends meet: the column above, below, and each part lead
            ends = count + (y > y_top + 1e-9) + (y < y_bottom - 1e-9)
            if ends >= 3:
                canvas.dot(x, y)
        role = roles.get(net)
        canvas.text(x, label_y, net, size=10,
                    color="#c0392b" if role else "#6c7a89", weight="bold" if role else "normal", css="net")
    width = max([*columns.values(), *(x for x, _ in placed.hanging.values()), 1.0]) + 2.2
    height = hang_top + 3.0
    if title:
        canvas.text(0.3, 0.7, title, size=14, anchor="start", weight="bold")
    if roles:
        legend = "; ".join(f"{role}: {net}" for net, role in roles.items() if net in columns)
        canvas.text(0.3, 1.15, f"red nets — {legend}", size=10, anchor="start", color="#c0392b")
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" class="schematic" viewBox="0 0 {width * UNIT:.0f} '
           f'{height * UNIT:.0f}" width="{width * UNIT:.0f}" height="{height * UNIT:.0f}" role="img" '
           f'aria-label="{escape(title or "schematic")}" font-family="DejaVu Sans, Arial, sans-serif">'
           f'<rect width="100%" height="100%" fill="white"/>' + "".join(canvas.items) + "</svg>")
    return Schematic(title, tuple(parts), dict(columns), placements, svg)


def _channels(flat_elements: Sequence[object]) -> list[list[object]]:
    """Connected groups of top-level elements (ground does not connect), in netlist order."""
    parent: dict[str, str] = {}

    def find(node: str) -> str:
        while parent.setdefault(node, node) != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    for element in flat_elements:
        live = [n for n in element.nodes if not _is_ground(n)]
        for other in live[1:]:
            parent[find(live[0])] = find(other)
    groups: dict[str, list[object]] = {}
    for element in flat_elements:
        live = [n for n in element.nodes if not _is_ground(n)]
        key = find(live[0]) if live else f"ground:{element.path}"
        groups.setdefault(key, []).append(element)
    return list(groups.values())


def _signature(group: Sequence[object]) -> tuple:
    return tuple(sorted((type(e.element).__name__, e.path.split(".", 1)[-1] if "." in e.path else e.path[:1])
                        for e in group))


def schematic_of_circuit(
    circuit: object,
    *,
    values: Mapping[str, str] | None = None,
    title: str = "",
    input_source: str | None = None,
    roles: Mapping[str, str] | None = None,
) -> Schematic:
    """The schematic of a :class:`~circuitlab.netlist.circuit.Circuit` (subcircuits expanded).

    Parameters
    ----------
    circuit
        The circuit.
    values
        Element path -> value text (default: the flattened numeric value with its unit).
    title
        Caption.
    input_source
        The source the signal flow starts from (default the first source).
    roles
        Net -> role label (``{"out": "output"}``).

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n.end\\n")
    >>> drawing = schematic_of_circuit(rc)
    >>> sorted(drawing.columns), drawing.svg.startswith("<svg")
    (['in', 'out'], True)
    """
    from circuitlab.report.format import UNITS, fmt

    flat = circuit.flatten(check=False).elements
    groups = _channels(flat)
    count = 1
    if len(groups) > 1 and len({_signature(g) for g in groups}) == 1:
        count = len(groups)
        flat = groups[0]
    prefix = ""
    if count > 1:
        paths = [e.path for e in flat if "." in e.path]
        prefix = paths[0].split(".", 1)[0] + "." if paths else ""

    def short(node: str) -> str:
        return node[len(prefix):] if prefix and node.startswith(prefix) else node

    parts = []
    for element in flat:
        path = element.path
        letter = element.element.letter
        text = (values or {}).get(path)
        if text is None:
            number = element.values.get("value", element.values.get("dc"))
            text = fmt(number, UNITS.get(letter, "")) if isinstance(number, (int, float)) or hasattr(number, "dtype") \
                else ""
            if registry.is_source(element.element) and element.values.get("ac_magnitude"):
                text = f"AC {element.values['ac_magnitude']:g}" + (f", DC {text}" if number else "")
            if registry.is_opamp(element.element):
                text = str(getattr(element.element, "model", "") or "")
            elif registry.is_diode(element.element):
                text = str(element.element.model)
        kind = "opamp" if registry.is_opamp(element.element) else letter
        parts.append(Part(short(path), kind, tuple(short(n) for n in element.nodes), text))
    start = []
    sources = [p for p in parts if p.kind in "VI"]
    chosen = next((p for p in sources if input_source and p.name.upper() == input_source.upper()), None)
    for source in ([chosen] if chosen else []) + sources:
        start.extend(n for n in source.nodes if not _is_ground(n))
    instances = [next((e.path.split(".", 1)[0] for e in g if "." in e.path), g[0].path) for g in groups]
    caption = title + (f" — channel 1 of {count} identical channels ({instances[0]} … {instances[-1]})"
                       if count > 1 else "")
    return render_svg(parts, title=caption, start=start, highlight={short(k): v for k, v in (roles or {}).items()})
