"""The diode kind: ``Dname anode cathode model [area=value]``; shot, flicker and RS thermal noise.

The device equations are the ``diode`` device (``device_kind``); this module declares the
card, the small-signal stamp at an operating point and the noise sources.
"""

from __future__ import annotations

from typing import ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import SEMICONDUCTOR, Element, admittance, format_expression

__all__ = ["Diode"]


@dataclass(frozen=True)
class Diode(Element):
    """``Dname anode cathode model [area | area=value]``; nonlinear, solved by the transient engine.

    Both forms are read; :func:`~circuitlab.netlist.spice.write_spice` writes
    ``area=value``, the one ngspice 39 accepts (it takes a positional area for
    a model name).
    """

    model: str = ""
    area: Expression | None = None
    letter: ClassVar[str] = "D"
    kind: ClassVar[str] = "diode"
    category: ClassVar[str] = SEMICONDUCTOR
    value_fields: ClassVar[tuple[str, ...]] = ("area",)
    dc_paths = ((0, 1),)
    linear: ClassVar[bool] = False
    device_kind: ClassVar[str | None] = "diode"
    symbolic: ClassVar[str] = "operating point"
    bom_role: ClassVar[str | None] = "part"
    pin_names: ClassVar[tuple[str, ...]] = ("anode", "cathode")
    noise_sources: ClassVar[tuple[str, ...]] = ("shot", "flicker", "rs")

    @classmethod
    def read_card(cls, card):
        words, pairs = card.split(card.words)
        card.need(words, 3, "anode, cathode and a model name")
        options = {k.lower(): v for k, v in pairs}
        for key in options:
            if key != "area":
                raise card.error(f"unsupported diode instance parameter {key!r}")
        extra = [word for word in words[3:] if word.lower() in ("off", "on")]
        if extra:
            raise card.error(f"the diode flag {extra[0]!r} (an initial guess for ngspice's operating-point "
                             "iteration) is not supported; remove it (the operating point does not "
                             "depend on it when it is unique)")
        if len(words) > 4:
            raise card.error(f"a diode takes 'anode cathode model [area]', got {len(words) - 3} values "
                             f"after the model: {' '.join(words[3:])}")
        area = (card.expression(words[3]) if len(words) > 3
                else (card.expression(options["area"]) if "area" in options else None))
        return cls(card.name, tuple(words[:2]), model=words[2], area=area, origin=card.origin)

    def write_card(self, override=None):
        # ngspice 39 takes a positional area for a model name ("could not find a valid
        # modelname"), so the area is written as the keyword both read: D1 a k DMOD area=2
        area = f" area={format_expression(self.area)}" if self.area is not None else ""
        return f"{self.name} {' '.join(self.nodes)} {self.model}{area}"

    def library_model(self):
        from circuitlab.models.diodes import preset_card

        card = preset_card(self.model)
        return None if card is None else (self.model, card)

    def part_label(self):
        return f"diode {self.model}"

    def stamp(self, stamper, nodes, branches, values, branch_of):
        # The small-signal conductance depends on the operating point, which the
        # nonlinear analyses supply through ``values["conductance"]`` and
        # ``values["capacitance"]``; a purely linear analysis must not reach here.
        if "conductance" not in values:
            from circuitlab.errors import AnalysisError

            raise AnalysisError(
                "a diode needs a nonlinear operating point; use op/tran (not a linear analysis)",
                element=self.name,
            )
        admittance(stamper, "G", nodes[0], nodes[1], values["conductance"])
        if values.get("capacitance") is not None:  # a scalar or one value per sample (a batch)
            admittance(stamper, "C", nodes[0], nodes[1], values["capacitance"])

    def noise(self, item, nodes, environment):
        """Shot, flicker and RS thermal noise, as :func:`circuitlab.devices.diode.noise` declares them."""
        environment.device_sources(item, nodes)
