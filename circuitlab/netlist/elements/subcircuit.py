"""The subcircuit instance kind: ``Xname nodes... subckt [params: name=value ...]`` (flattened before stamping)."""

from __future__ import annotations

from typing import ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import SUBCIRCUIT, Element, format_pairs

__all__ = ["SubcircuitInstance"]


@dataclass(frozen=True)
class SubcircuitInstance(Element):
    """``Xname nodes... subckt [params: name=value ...]``."""

    subcircuit: str = ""
    parameters: tuple[tuple[str, Expression], ...] = ()
    letter: ClassVar[str] = "X"
    kind: ClassVar[str] = "subcircuit instance"
    category: ClassVar[str] = SUBCIRCUIT
    node_count: ClassVar[int] = -1  # any
    symbolic: ClassVar[str] = "flattened"
    bom_role: ClassVar[str | None] = "module"  # a board-level module a BOM lists by designator

    def expressions(self) -> dict[str, Expression]:
        return {name: value for name, value in self.parameters}

    @classmethod
    def read_card(cls, card):
        words, pairs = card.split([t for t in card.words if t.lower() != "params:"])
        card.need(words, 2, "nodes and a subcircuit name")
        parameters = tuple((k, card.expression(v)) for k, v in pairs)
        return cls(card.name, tuple(words[:-1]), subcircuit=words[-1], parameters=parameters,
                   origin=card.origin)

    def write_card(self, override=None):
        pairs = format_pairs(self.parameters)
        return f"{self.name} {' '.join(self.nodes)} {self.subcircuit}" + (f" {pairs}" if pairs else "")

    def part_label(self):
        return f"subcircuit {self.subcircuit}"

    def stamp(self, stamper, nodes, branches, values, branch_of):  # pragma: no cover
        raise NotImplementedError("subcircuit instances are flattened before stamping")
