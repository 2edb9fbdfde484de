"""The resistor kind: ``Rname n+ n- [value] [model] [m= tc1= tc2= temp= dtemp= scale= ...]``; thermal noise ``4kT/R``.

The card, its ``.model`` and the effective value are :mod:`circuitlab.netlist.elements.passive`.
"""

from __future__ import annotations

from typing import ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import (
    RESISTOR,
    Element,
    admittance,
    check_valued,
)
from circuitlab.netlist.elements.passive import (
    RESISTOR_RULES,
    effective_values,
    passive_expressions,
    plain_number,
    plain_resistance,
    read_passive_card,
    with_plain_value,
    write_passive_card,
)

__all__ = ["Resistor"]


@dataclass(frozen=True)
class Resistor(Element):
    """``Rname n+ n- value``."""

    value: Expression = None  # type: ignore[assignment]
    #: the ``.model`` card giving its value or temperature coefficients (None: none)
    model: str | None = None
    #: instance parameters ``m``, ``tc1``, ``tc2``, ``temp``, ``dtemp``, ``scale``, ``l``, ``w``
    parameters: tuple[tuple[str, Expression], ...] = ()
    letter: ClassVar[str] = "R"
    kind: ClassVar[str] = "resistor"
    category: ClassVar[str] = RESISTOR
    value_fields: ClassVar[tuple[str, ...]] = ("value",)
    primary_field: ClassVar[str | None] = "value"
    plain_field: ClassVar[str | None] = "value"
    dc_paths = ((0, 1),)
    symbolic: ClassVar[str] = "conductance"
    bom_role: ClassVar[str | None] = "value"
    bom_value_key: ClassVar[str | None] = "R"
    noise_sources: ClassVar[tuple[str, ...]] = ("thermal",)

    @classmethod
    def read_card(cls, card):
        return read_passive_card(cls, card, RESISTOR_RULES)

    def write_card(self, override=None):
        return write_passive_card(self, override)

    def with_value(self, expression):
        return with_plain_value(self, expression)

    def expressions(self):
        return passive_expressions(self)

    def effective_values(self, values, context, path):
        return effective_values(self, RESISTOR_RULES, values, context, path)

    plain_value = plain_resistance

    @classmethod
    def plain_card_value(cls, value: Expression) -> float | None:
        """The plain value of the card ``Xname n+ n- value``: ``value`` when finite and nonzero."""
        return plain_number(value)

    def check_values(self, path, values):
        check_valued(self, path, values, zero="a resistor of 0 ohm cannot be stamped (use a 0 V source)")

    def stamp(self, stamper, nodes, branches, values, branch_of):
        admittance(stamper, "G", nodes[0], nodes[1], 1 / values["value"])

    def noise(self, item, nodes, environment):
        # thermal current noise 4kT/R between the terminals (SPICE .noise)
        from circuitlab.constants import BOLTZMANN

        resistance = float(item.values["value"])
        # at the instance temperature when temp= or dtemp= sets one, as ngspice's RESnoise
        kelvin = float(item.values.get("kelvin", environment.kelvin))
        environment.add(item.path, item.path, {nodes[0]: 1.0, nodes[1]: -1.0},
                        4 * BOLTZMANN * kelvin / abs(resistance))
