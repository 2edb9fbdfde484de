"""The capacitor kind: ``Cname n+ n- [value] [model] [m= tc1= tc2= temp= dtemp= scale= ...] [ic=v]``.

The card, its ``.model`` and the effective value are :mod:`circuitlab.netlist.elements.passive`.
"""

from __future__ import annotations

from typing import ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import (
    CAPACITOR,
    Element,
    check_valued,
    admittance,
)
from circuitlab.netlist.elements.passive import (
    CAPACITOR_RULES,
    effective_values,
    passive_expressions,
    plain_storage_value,
    plain_number,
    read_passive_card,
    with_plain_value,
    write_passive_card,
)

__all__ = ["Capacitor"]


@dataclass(frozen=True)
class Capacitor(Element):
    """``Cname n+ n- value [ic=v]``."""

    value: Expression = None  # type: ignore[assignment]
    initial_condition: Expression | None = None
    #: the ``.model`` card giving its value or temperature coefficients (None: none)
    model: str | None = None
    #: instance parameters ``m``, ``tc1``, ``tc2``, ``temp``, ``dtemp``, ``scale``, ``l``, ``w``
    parameters: tuple[tuple[str, Expression], ...] = ()
    letter: ClassVar[str] = "C"
    kind: ClassVar[str] = "capacitor"
    category: ClassVar[str] = CAPACITOR
    value_fields: ClassVar[tuple[str, ...]] = ("value", "initial_condition")
    primary_field: ClassVar[str | None] = "value"
    plain_field: ClassVar[str | None] = "value"
    initial_condition_kind: ClassVar[str | None] = "voltage"
    bom_role: ClassVar[str | None] = "value"
    bom_value_key: ClassVar[str | None] = "C"

    @classmethod
    def read_card(cls, card):
        return read_passive_card(cls, card, CAPACITOR_RULES)

    def write_card(self, override=None):
        return write_passive_card(self, override)

    def with_value(self, expression):
        return with_plain_value(self, expression)

    def expressions(self):
        return passive_expressions(self)

    def effective_values(self, values, context, path):
        return effective_values(self, CAPACITOR_RULES, values, context, path)

    plain_value = plain_storage_value

    @classmethod
    def plain_card_value(cls, value: Expression) -> float | None:
        """The plain value of the card ``Xname n+ n- value``: ``value`` when finite and positive."""
        return plain_number(value, positive=True)

    def check_values(self, path, values):
        check_valued(self, path, values, negative=False)

    def stamp(self, stamper, nodes, branches, values, branch_of):
        admittance(stamper, "C", nodes[0], nodes[1], values["value"])
