"""The switch kinds: ``Sname n+ n- nc+ nc- model [on|off]`` (``.model SW``) and ``Wname n+ n- Vctrl model``.

Nonlinear devices with memory (:mod:`circuitlab.devices.switch`): a resistance RON or ROFF
chosen by the control with hysteresis, as ngspice's ``sw`` and ``csw`` devices.  The AC stamp
is the conductance of the state at the operating point.
"""

from __future__ import annotations

from typing import ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.netlist.elements.base import SWITCH, Element, admittance

__all__ = ["VoltageSwitch", "CurrentSwitch"]


@dataclass(frozen=True)
class _Switch(Element):
    model: str = ""
    initial: str = ""
    category: ClassVar[str] = SWITCH
    linear: ClassVar[bool] = False
    device_kind: ClassVar[str | None] = "switch"
    symbolic: ClassVar[str] = "operating point"
    dc_paths = ((0, 1),)
    noise_sources: ClassVar[tuple[str, ...]] = ("thermal",)

    @classmethod
    def _read(cls, card, node_count: int, usage: str):
        words, pairs = card.split(card.words)
        if pairs:
            raise card.error(f"unsupported switch parameter {pairs[0][0]!r} ({usage})")
        initial = ""
        if words and words[-1].lower() in ("on", "off"):
            initial = words.pop().lower()
        if len(words) != node_count + 1:
            raise card.error(f"a switch takes {usage}")
        return words[:node_count], words[node_count], initial

    def stamp(self, stamper, nodes, branches, values, branch_of):
        if "conductance" not in values:
            from circuitlab.errors import AnalysisError

            raise AnalysisError("a switch needs a nonlinear operating point; use op, ac or tran",
                                element=self.name)
        admittance(stamper, "G", nodes[0], nodes[1], values["conductance"])


@dataclass(frozen=True)
class VoltageSwitch(_Switch):
    """``Sname n+ n- nc+ nc- model [on|off]``: on above VT + VH, off below VT - VH."""

    letter: ClassVar[str] = "S"
    kind: ClassVar[str] = "voltage-controlled switch"
    #: the .model type it takes (the device reads the control from nodes 3 and 4)
    model_type: ClassVar[str] = "SW"
    node_count: ClassVar[int] = 4
    pin_names: ClassVar[tuple[str, ...]] = ("1", "2", "c+", "c-")

    @classmethod
    def read_card(cls, card):
        nodes, model, initial = cls._read(card, 4, "'n+ n- nc+ nc- model [on|off]'")
        return cls(card.name, tuple(nodes), model=model, initial=initial, origin=card.origin)

    def write_card(self, override=None):
        flag = f" {self.initial}" if self.initial else ""
        return f"{self.name} {' '.join(self.nodes)} {self.model}{flag}"


@dataclass(frozen=True)
class CurrentSwitch(_Switch):
    """``Wname n+ n- Vctrl model [on|off]``: on above IT + IH through ``Vctrl``, off below IT - IH."""

    control: str = ""
    letter: ClassVar[str] = "W"
    kind: ClassVar[str] = "current-controlled switch"
    #: the .model type it takes (the device reads the control from the named source's current)
    model_type: ClassVar[str] = "CSW"
    control_field: ClassVar[str | None] = "control"

    @classmethod
    def read_card(cls, card):
        words, model, initial = cls._read(card, 3, "'n+ n- Vcontrol model [on|off]'")
        return cls(card.name, tuple(words[:2]), control=words[2], model=model, initial=initial,
                   origin=card.origin)

    def write_card(self, override=None):
        flag = f" {self.initial}" if self.initial else ""
        return f"{self.name} {' '.join(self.nodes)} {self.control} {self.model}{flag}"
