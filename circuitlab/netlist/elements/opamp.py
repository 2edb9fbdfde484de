"""The op-amp kind: an ``X`` instance of a circuitlab library model (inp, inn, out).

Its stamp is a nullor (ideal) or a single pole (A0, GBW); its noise is an input voltage
``en² (1 + f_c / f)`` in series with the + input and a current ``in²`` from each input to
ground, from the op-amp part library (:mod:`circuitlab.models.opamp_parts`) or, for the
generic models, :data:`~circuitlab.models.opamp_parts.DEFAULT_NOISE`.
"""

from __future__ import annotations

from typing import Any, ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import OPAMP, Element, format_pairs

__all__ = ["OpAmp"]


def _pi(value: Any, math_module: Any) -> Any:
    if type(value).__module__.startswith("sympy"):
        import sympy

        return sympy.pi
    return math_module.pi


@dataclass(frozen=True)
class OpAmp(Element):
    """An op-amp (``X`` instance of a circuitlab library model): inp, inn, out.

    ``model`` names the library subcircuit (``OPAMP_IDEAL``, ``OPAMP_1POLE``,
    ``TL074``...).  ``level`` is ``"ideal"`` (nullor), ``"single_pole"`` (A0,
    GBW) or ``"limited"`` (single pole plus output swing and slew-rate limits,
    which only the transient analysis uses; AC sees its linearization).
    """

    model: str = "OPAMP_IDEAL"
    level: str = "ideal"
    parameters: tuple[tuple[str, Expression], ...] = ()
    letter: ClassVar[str] = "X"
    kind: ClassVar[str] = "op-amp"
    category: ClassVar[str] = OPAMP
    node_count: ClassVar[int] = 3
    branch_count: ClassVar[int] = 1
    voltage_defining = ((2, -1),)  # output held against ground
    dc_paths = ((2, -1),)
    device_kind: ClassVar[str | None] = "opamp"
    # X cards are read as subcircuit instances; one naming a library model becomes an OpAmp
    reads_card: ClassVar[bool] = False
    symbolic: ClassVar[str] = "op-amp gains"
    bom_role: ClassVar[str | None] = "part"
    pin_names: ClassVar[tuple[str, ...]] = ("inp", "inn", "out")
    noise_sources: ClassVar[tuple[str, ...]] = ("en", "in+", "in-")

    def expressions(self) -> dict[str, Expression]:
        return {name.lower(): value for name, value in self.parameters}

    @classmethod
    def from_instance(cls, instance: Any) -> OpAmp | None:
        """The op-amp an ``X`` card names when its subcircuit is a library model, else None.

        Raises
        ------
        circuitlab.errors.NetlistError
            One line at the card for a pin count other than three or an unknown model parameter.
        """
        from circuitlab.errors import NetlistError
        from circuitlab.models.opamps import lookup

        model = lookup(instance.subcircuit)
        if model is None:
            return None
        where = {"element": instance.name, "source": instance.origin.source if instance.origin else None,
                 "line": instance.origin.line if instance.origin else None}
        if len(instance.nodes) != 3:
            raise NetlistError(f"library op-amp {model.name} has three pins (inp inn out), "
                               f"got {len(instance.nodes)}", **where)
        known = {k.lower() for k in model.defaults}
        for key, _ in instance.parameters:
            if key.lower() not in known:
                raise NetlistError(f"op-amp model {model.name} has no parameter {key!r} "
                                   f"(known: {', '.join(model.defaults) or 'none'})", **where)
        return cls(instance.name, instance.nodes, model=model.name, level=model.level,
                   parameters=instance.parameters, origin=instance.origin)

    def default_values(self) -> dict[str, float]:
        """The library model's parameter values (A0, GBW, ...), lower-case, under the instance's own."""
        from circuitlab.models.opamps import lookup

        model = lookup(self.model)
        return {k.lower(): v for k, v in (model.defaults if model else {}).items()}

    def write_card(self, override=None):
        pairs = format_pairs(self.parameters)
        return f"{self.name} {' '.join(self.nodes)} {self.model}" + (f" {pairs}" if pairs else "")

    def library_subcircuit(self):
        from circuitlab.models.opamps import LIBRARY

        name = self.model.upper()
        return name, LIBRARY[name].spice

    def part_label(self):
        return f"op-amp {self.model} ({self.level})"

    def stamp(self, stamper, nodes, branches, values, branch_of):
        inp, inn, out = nodes
        k = branches[0]
        stamper.add("G", out, k, 1)
        if self.level == "ideal" or values.get("ideal"):
            stamper.add("G", k, inp, 1)
            stamper.add("G", k, inn, -1)
            return
        import math

        a0 = values["a0"]
        gbw = values["gbw"]
        # V(out) (1 + s/wp) = A0 (V+ - V-),  wp = 2 pi GBW / A0
        stamper.add("G", k, out, 1)
        stamper.add("C", k, out, a0 / (2 * _pi(gbw, math) * gbw))
        stamper.add("G", k, inp, -a0)
        stamper.add("G", k, inn, a0)

    def noise(self, item, nodes, environment):
        from circuitlab.models.opamp_parts import DEFAULT_NOISE, lookup_part

        path = item.path
        part = lookup_part(self.model)
        if part is not None:
            en, corner, current = part.en, part.en_corner_hz, part.in_
        else:
            en, corner, current = DEFAULT_NOISE["en"], DEFAULT_NOISE["en_corner_hz"], DEFAULT_NOISE["in"]
            environment.note_default(path)
        inp, inn, _out = nodes
        row = environment.branch(path)
        if self.level == "ideal" or item.values.get("ideal"):
            coefficient = 1.0  # row: V+ - V- = 0
        else:
            values = environment.operating_point(path)
            values = item.values if values is None else values
            coefficient = -float(values["a0"])  # row: V(out)(1 + s/wp) - A0 (V+ - V-) = 0
        # a source e in series with V+ adds coefficient * e to the row's left side: b[row] = -coefficient e
        if corner > 0:
            environment.add(f"{path} en", path, {row: -coefficient},
                            lambda f, p=en * en, c=corner: p * (1.0 + c / f))
        else:
            environment.add(f"{path} en", path, {row: -coefficient}, en * en)
        environment.add(f"{path} in+", path, {inp: 1.0}, current * current)
        environment.add(f"{path} in-", path, {inn: 1.0}, current * current)
