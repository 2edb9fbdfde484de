"""The linear controlled source kinds: ``E``, ``G`` (voltage-controlled), ``F``, ``H`` (current-controlled)."""

from __future__ import annotations

from typing import ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import CONTROLLED_SOURCE, Element, branch_voltage, format_expression

__all__ = [
    "VoltageControlledVoltageSource",
    "VoltageControlledCurrentSource",
    "CurrentControlledCurrentSource",
    "CurrentControlledVoltageSource",
]


def _node_pairs(words: list[str]) -> list[str]:
    """``(out 0) (in 0)`` node pairs of a controlled source opened into plain words (ngspice reads both)."""
    opened: list[str] = []
    for word in words:
        inner = word[1:-1].replace(",", " ").split() if word.startswith("(") and word.endswith(")") else None
        opened += inner if inner is not None and len(inner) == 2 else [word]
    return opened


@dataclass(frozen=True)
class _VoltageControlled(Element):
    gain: Expression = None  # type: ignore[assignment]
    category: ClassVar[str] = CONTROLLED_SOURCE
    node_count: ClassVar[int] = 4
    value_fields: ClassVar[tuple[str, ...]] = ("gain",)
    primary_field: ClassVar[str | None] = "gain"

    @classmethod
    def read_card(cls, card):
        from circuitlab.netlist.elements.behavioral import read_controlled_form

        opened = _node_pairs(card.words)
        form = read_controlled_form(card, opened, True, cls.branch_count == 1)
        if isinstance(form, tuple):  # POLY(1) p0=0 p1: the linear source
            return cls(card.name, form[1], gain=form[2], origin=card.origin)
        if form is not None:
            return form
        words, pairs = card.split(opened)
        if pairs or any(w.lower() in ("value", "vol", "cur", "poly", "table", "laplace") for w in words):
            raise card.error("controlled sources take 'n+ n- nc+ nc- gain', VALUE={expr}, TABLE or POLY(n) "
                             "(LAPLACE is not supported)")
        card.need(words, 5, "four nodes and a gain")
        return cls(card.name, tuple(words[:4]), gain=card.expression(words[4]), origin=card.origin)

    def write_card(self, override=None):
        gain = override if override is not None else self.gain
        return f"{self.name} {' '.join(self.nodes)} {format_expression(gain)}"


@dataclass(frozen=True)
class _CurrentControlled(Element):
    control: str = ""
    gain: Expression = None  # type: ignore[assignment]
    category: ClassVar[str] = CONTROLLED_SOURCE
    value_fields: ClassVar[tuple[str, ...]] = ("gain",)
    primary_field: ClassVar[str | None] = "gain"
    #: the field naming the voltage source whose current controls it (rescoped on flattening)
    control_field: ClassVar[str | None] = "control"

    @classmethod
    def read_card(cls, card):
        from circuitlab.netlist.elements.behavioral import read_controlled_form

        opened = _node_pairs(card.words)
        form = read_controlled_form(card, opened, False, cls.branch_count == 1)
        if isinstance(form, tuple):  # POLY(1) V 0 p1: the linear source
            return cls(card.name, form[1][:2], control=form[1][2], gain=form[2], origin=card.origin)
        if form is not None:
            return form
        words, pairs = card.split(opened)
        if pairs or len(words) > 4:
            raise card.error("current-controlled sources take 'n+ n- Vcontrol gain' or POLY(n)")
        card.need(words, 4, "two nodes, a controlling voltage source and a gain")
        return cls(card.name, tuple(words[:2]), control=words[2], gain=card.expression(words[3]),
                   origin=card.origin)

    def write_card(self, override=None):
        gain = override if override is not None else self.gain
        return f"{self.name} {' '.join(self.nodes)} {self.control} {format_expression(gain)}"


@dataclass(frozen=True)
class VoltageControlledVoltageSource(_VoltageControlled):
    """``Ename n+ n- nc+ nc- gain``."""

    letter: ClassVar[str] = "E"
    kind: ClassVar[str] = "voltage-controlled voltage source"
    branch_count: ClassVar[int] = 1
    dc_paths = ((0, 1),)
    voltage_defining = ((0, 1),)

    def stamp(self, stamper, nodes, branches, values, branch_of):
        k = branches[0]
        branch_voltage(stamper, nodes[0], nodes[1], k)
        stamper.add("G", k, nodes[2], -values["gain"])
        stamper.add("G", k, nodes[3], values["gain"])


@dataclass(frozen=True)
class VoltageControlledCurrentSource(_VoltageControlled):
    """``Gname n+ n- nc+ nc- transconductance``."""

    letter: ClassVar[str] = "G"
    kind: ClassVar[str] = "voltage-controlled current source"

    def stamp(self, stamper, nodes, branches, values, branch_of):
        gm = values["gain"]
        a, b, c, d = nodes
        stamper.add("G", a, c, gm)
        stamper.add("G", a, d, -gm)
        stamper.add("G", b, c, -gm)
        stamper.add("G", b, d, gm)


@dataclass(frozen=True)
class CurrentControlledCurrentSource(_CurrentControlled):
    """``Fname n+ n- Vcontrol gain``."""

    letter: ClassVar[str] = "F"
    kind: ClassVar[str] = "current-controlled current source"

    def stamp(self, stamper, nodes, branches, values, branch_of):
        kc = branch_of(self.control)
        stamper.add("G", nodes[0], kc, values["gain"])
        stamper.add("G", nodes[1], kc, -values["gain"])


@dataclass(frozen=True)
class CurrentControlledVoltageSource(_CurrentControlled):
    """``Hname n+ n- Vcontrol transresistance``."""

    letter: ClassVar[str] = "H"
    kind: ClassVar[str] = "current-controlled voltage source"
    branch_count: ClassVar[int] = 1
    dc_paths = ((0, 1),)
    voltage_defining = ((0, 1),)

    def stamp(self, stamper, nodes, branches, values, branch_of):
        k = branches[0]
        branch_voltage(stamper, nodes[0], nodes[1], k)
        stamper.add("G", k, branch_of(self.control), -values["gain"])
