"""Reading a KiCad netlist (``kicad-cli sch export netlist``): components and nets.

Both formats KiCad writes (S-expression ``.net``, format version ``"E"``, and XML) keep what a
board check needs: reference, value, footprint, user fields, DNP and exclude-from-BOM flags, each
net's ``(ref, pin)`` nodes, with line numbers.  The readers never recurse, never resolve XML
entities or DTDs, and size-cap the file first (docs/pcb.md, "2. Export from KiCad";
docs/security.md).
"""

from __future__ import annotations

import re
from dataclasses import field
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError, ValueParseError
from circuitlab.io.bom.footprints import normalize_package
from circuitlab.io.bom.model import Bom, BomError, BomIssue, BomRow
from circuitlab.io.bom.source import is_path, read_board_text
from circuitlab.io.bom.values import ValueField, parse_value_field
from circuitlab.tolerance_text import parse_tolerance

__all__ = ["KicadNetlistError", "KicadComponent", "KicadNet", "KicadNetlist", "read_kicad_netlist",
           "parse_kicad_netlist", "parse_sexpr", "bom_from_netlist", "MAX_DEPTH"]

#: deepest nesting of a netlist (KiCad writes 6 levels; anything deeper is not a netlist)
MAX_DEPTH = 64


class KicadNetlistError(BomError):
    """A KiCad netlist that cannot be read (one line: ``board.net:12: message``)."""


@dataclass(frozen=True)
class KicadComponent:
    """One ``(comp ...)``: reference, value, footprint, user fields and flags, and its line."""

    ref: str
    value: str
    footprint: str
    fields: dict[str, str]
    dnp: bool
    exclude_from_bom: bool
    line: int


@dataclass(frozen=True)
class KicadNet:
    """One ``(net ...)``: its name and its ``(ref, pin, pinfunction)`` nodes (references upper case)."""

    code: str
    name: str
    nodes: tuple[tuple[str, str, str], ...]
    line: int


@dataclass(frozen=True)
class KicadNetlist:
    """A KiCad netlist: components and nets in file order."""

    source: str
    components: tuple[KicadComponent, ...]
    nets: tuple[KicadNet, ...]
    format: str = "kicadsexpr"
    version: str = ""
    tool: str = ""

    def component(self, ref: str) -> KicadComponent | None:
        """The component ``ref`` (case-insensitive), or ``None``."""
        return next((c for c in self.components if c.ref.upper() == ref.upper()), None)


# --------------------------------------------------------------- S-expressions
@dataclass
class _Node:
    """A parenthesized list while reading: its items (atoms are ``str``) and the line it opens on."""

    line: int
    items: list[Any] = field(default_factory=list)


_TOKEN = re.compile(r'\s+|;[^\n]*|\(|\)|"((?:[^"\\]|\\.)*)"|[^\s()"]+', re.DOTALL)
_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", '"': '"', "\\": "\\"}


def parse_sexpr(text: str, *, source: str = "<string>") -> _Node:
    """Read the first S-expression of ``text`` into nested lists (iteratively: no recursion limit to hit).

    Parameters
    ----------
    text
        S-expression text (a KiCad ``.net`` netlist or ``.kicad_sch`` schematic).
    source
        File name used in messages.

    Returns
    -------
    node
        The root expression: ``items`` (the head atom first; atoms are ``str``, sub-expressions
        nodes) and ``line``, the line it opens on.

    Raises
    ------
    KicadNetlistError
        Unbalanced parentheses, an unterminated string, nesting deeper than
        :data:`MAX_DEPTH`, or text after the expression.
    """
    stack: list[_Node] = []
    root: _Node | None = None
    line = 1
    position = 0
    while position < len(text):
        match = _TOKEN.match(text, position)
        if match is None:  # an unterminated string
            raise KicadNetlistError("unterminated string", source=source, line=line)
        token = match.group(0)
        position = match.end()
        if token == "(":
            if root is not None and not stack:
                raise KicadNetlistError("text after the netlist's closing parenthesis", source=source, line=line)
            node = _Node(line)
            if stack:
                stack[-1].items.append(node)
            stack.append(node)
            if len(stack) > MAX_DEPTH:
                raise KicadNetlistError(f"nested deeper than {MAX_DEPTH} levels: not a KiCad netlist",
                                        source=source, line=line)
        elif token == ")":
            if not stack:
                raise KicadNetlistError("unbalanced ')'", source=source, line=line)
            node = stack.pop()
            if not stack:
                root = node
        elif token[0].isspace() or token[0] == ";":
            pass
        else:
            if not stack:
                raise KicadNetlistError("expected '(' at the start of the netlist", source=source, line=line)
            if token[0] == '"':
                atom = re.sub(r"\\(.)", lambda m: _ESCAPES.get(m.group(1), m.group(1)), match.group(1), flags=re.DOTALL)
            else:
                atom = token
            stack[-1].items.append(atom)
        line += token.count("\n")
    if stack:
        raise KicadNetlistError(f"unbalanced '(' (opened at line {stack[0].line})", source=source, line=line)
    if root is None:
        raise KicadNetlistError("empty netlist", source=source, line=1)
    return root


def _head(node: Any) -> str | None:
    return node.items[0] if isinstance(node, _Node) and node.items and isinstance(node.items[0], str) else None


def _children(node: _Node, name: str) -> list[_Node]:
    return [item for item in node.items[1:] if _head(item) == name]


def _text(node: _Node | None, name: str, default: str = "") -> str:
    """``(name "text")`` inside ``node``: its text, else ``default``."""
    if node is None:
        return default
    for item in node.items[1:]:
        if _head(item) == name:
            values = [v for v in item.items[1:] if isinstance(v, str)]
            return values[0] if values else ""
    return default


def _from_sexpr(root: _Node, source: str) -> KicadNetlist:
    if _head(root) != "export":
        raise KicadNetlistError(f"expected (export ...), the KiCad netlist, got ({_head(root) or ''}...)"[:120],
                                source=source, line=root.line)
    version = _text(root, "version")
    design = next(iter(_children(root, "design")), None)
    components = []
    for block in _children(root, "components"):
        for comp in _children(block, "comp"):
            fields = {}
            for group in _children(comp, "fields"):
                for item in _children(group, "field"):
                    strings = [v for v in item.items[1:] if isinstance(v, str)]
                    fields[_text(item, "name")] = strings[0] if strings else ""
            properties = {_text(p, "name").lower(): _text(p, "value") for p in _children(comp, "property")}
            components.append(_component(_text(comp, "ref"), _text(comp, "value"), _text(comp, "footprint"),
                                         fields, properties, comp.line, source))
    nets = []
    for block in _children(root, "nets"):
        for net in _children(block, "net"):
            nodes = tuple((_text(n, "ref").upper(), _text(n, "pin"), _text(n, "pinfunction"))
                          for n in _children(net, "node"))
            nets.append(KicadNet(_text(net, "code"), _text(net, "name"), nodes, net.line))
    return KicadNetlist(source, tuple(components), tuple(nets), "kicadsexpr", version, _text(design, "tool"))


def _component(ref: str, value: str, footprint: str, fields: dict[str, str], properties: dict[str, str],
               line: int, source: str) -> KicadComponent:
    if not ref:
        raise KicadNetlistError("a component without a reference", source=source, line=line)
    return KicadComponent(ref=ref.upper(), value=value, footprint=footprint, fields=fields,
                          dnp="dnp" in properties, exclude_from_bom="exclude_from_bom" in properties, line=line)


# ------------------------------------------------------------------------ XML
def _parse_xml(text: str, source: str) -> KicadNetlist:
    from xml.parsers import expat

    parser = expat.ParserCreate()
    stack: list[dict[str, Any]] = []
    root: dict[str, Any] = {}

    def start(tag: str, attributes: dict[str, str]) -> None:
        node = {"tag": tag, "attrs": attributes, "children": [], "text": "", "line": parser.CurrentLineNumber}
        if stack:
            stack[-1]["children"].append(node)
        else:
            root.update(node)
            node = root
        stack.append(node)
        if len(stack) > MAX_DEPTH:
            raise KicadNetlistError(f"nested deeper than {MAX_DEPTH} levels: not a KiCad netlist",
                                    source=source, line=parser.CurrentLineNumber)

    def end(tag: str) -> None:
        stack.pop()

    def characters(data: str) -> None:
        if stack:
            stack[-1]["text"] += data

    def refuse_dtd(*_: Any) -> None:
        raise KicadNetlistError("an XML document type declaration (DTD) is not allowed in a KiCad netlist",
                                source=source, line=parser.CurrentLineNumber)

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = characters
    parser.StartDoctypeDeclHandler = refuse_dtd
    parser.EntityDeclHandler = refuse_dtd
    try:
        parser.Parse(text, True)
    except expat.ExpatError as error:
        raise KicadNetlistError(f"invalid XML: {expat.ErrorString(error.code)}", source=source,
                                line=error.lineno) from None
    if root.get("tag") != "export":
        raise KicadNetlistError(f"expected <export>, the KiCad netlist, got <{str(root.get('tag'))[:40]}>",
                                source=source, line=root.get("line", 1))

    def children(node: dict[str, Any], tag: str) -> list[dict[str, Any]]:
        return [child for child in node["children"] if child["tag"] == tag]

    def text_of(node: dict[str, Any], tag: str) -> str:
        found = children(node, tag)
        return found[0]["text"].strip() if found else ""

    components = []
    for block in children(root, "components"):
        for comp in children(block, "comp"):
            fields = {f["attrs"].get("name", ""): f["text"].strip() for group in children(comp, "fields")
                      for f in children(group, "field")}
            properties = {p["attrs"].get("name", "").lower(): p["attrs"].get("value", "")
                          for p in children(comp, "property")}
            components.append(_component(comp["attrs"].get("ref", ""), text_of(comp, "value"),
                                         text_of(comp, "footprint"), fields, properties, comp["line"], source))
    nets = []
    for block in children(root, "nets"):
        for net in children(block, "net"):
            nodes = tuple((n["attrs"].get("ref", "").upper(), n["attrs"].get("pin", ""), n["attrs"].get("pinfunction", ""))
                          for n in children(net, "node"))
            nets.append(KicadNet(net["attrs"].get("code", ""), net["attrs"].get("name", ""), nodes, net["line"]))
    design = next(iter(children(root, "design")), None)
    tool = text_of(design, "tool") if design else ""
    return KicadNetlist(source, tuple(components), tuple(nets), "kicadxml", root["attrs"].get("version", ""), tool)


# ------------------------------------------------------------------ entry points
def parse_kicad_netlist(text: str, *, source: str = "<string>") -> KicadNetlist:
    """Read KiCad netlist text (S-expression or XML, told apart by the first character).

    Parameters
    ----------
    text, source
        The netlist text, and the file name used in messages.

    Raises
    ------
    KicadNetlistError
        Malformed text, not a KiCad netlist, or a reference given twice.
    """
    stripped = text.lstrip()
    if stripped.startswith("<"):
        netlist = _parse_xml(text, source)
    else:
        netlist = _from_sexpr(parse_sexpr(text, source=source), source)
    seen: dict[str, int] = {}
    for component in netlist.components:
        if component.ref in seen:
            raise KicadNetlistError(f"duplicate reference (first at line {seen[component.ref]})", source=source,
                                    line=component.line, element=component.ref)
        seen[component.ref] = component.line
    return netlist


def read_kicad_netlist(path_or_text: str | Path, *, name: str | None = None) -> KicadNetlist:
    """Read a KiCad netlist file (``.net`` S-expression or ``.xml``), or its text.

    Parameters
    ----------
    path_or_text, name
        File path, or netlist text (any string containing a newline) named ``name`` in messages.

    Raises
    ------
    KicadNetlistError
        A file that is not a small regular file, or not a KiCad netlist.

    Examples
    --------
    >>> netlist = read_kicad_netlist('(export (version "E") (components (comp (ref "R1") (value "10k")))\\n'
    ...                              '(nets (net (code "1") (name "in") (node (ref "R1") (pin "1")))))\\n')
    >>> netlist.format, netlist.components[0].value, netlist.nets[0].nodes[0][:2]
    ('kicadsexpr', '10k', ('R1', '1'))
    """
    if is_path(path_or_text):
        source = str(path_or_text)
        return parse_kicad_netlist(read_board_text(source, what="KiCad netlist", error=KicadNetlistError),
                                   source=source)
    return parse_kicad_netlist(str(path_or_text), source=name or "<string>")


def bom_from_netlist(netlist: KicadNetlist) -> Bom:
    """The BOM a KiCad netlist carries: value, footprint, ``Tolerance`` field and DNP of each component.

    Components excluded from the BOM in the schematic are left out (noted in
    :attr:`Bom.issues`); power symbols (``#PWR``) never appear in a netlist.

    Parameters
    ----------
    netlist
        A read netlist (:func:`read_kicad_netlist`).

    Returns
    -------
    Bom
        Format ``"kicad-netlist"``.

    Raises
    ------
    BomError
        An R/C/L value or a ``Tolerance`` field that cannot be read, or no components.
    """
    rows = []
    issues = []
    for component in netlist.components:
        if component.exclude_from_bom:
            issues.append(BomIssue(component.line, (component.ref,), "excluded from the BOM in the schematic"))
            continue
        fields = {key.lower(): value for key, value in component.fields.items()}
        tolerance = None
        if fields.get("tolerance", "").strip():
            try:
                tolerance = parse_tolerance(fields["tolerance"])
            except ValueParseError as error:
                raise BomError(error.message, source=netlist.source, line=component.line,
                               element=component.ref) from None
        value_error = None
        try:
            value_field = parse_value_field(component.ref, component.value)
        except CircuitlabError as error:
            if component.ref[:1] in "RCL" and component.ref[1:2].isdigit():
                raise BomError(error.message, source=netlist.source, line=component.line,
                               element=component.ref) from None
            value_error = error.message
            value_field = ValueField(text=component.value, value_text=component.value)
        package = normalize_package(component.footprint) if component.footprint else value_field.package
        part_number = next((fields[k] for k in ("lcsc", "lcsc part #", "mpn", "manufacturer part number")
                            if fields.get(k)), None)
        rows.append(BomRow(designator=component.ref, value_text=component.value, value=value_field.value,
                           tolerance=tolerance if tolerance is not None else value_field.tolerance,
                           package=package, line=component.line,
                           populate=not component.dnp and value_field.populate,
                           footprint=component.footprint or None, voltage_v=value_field.voltage_v,
                           power_w=value_field.power_w, dielectric=value_field.dielectric,
                           part_number=part_number, value_error=value_error))
    if not rows:
        raise BomError("the netlist lists no components", source=netlist.source, line=1)
    return Bom(rows=tuple(rows), source=netlist.source, format="kicad-netlist",
               columns={"reference": "ref", "value": "value", "package": "footprint"}, issues=tuple(issues))
