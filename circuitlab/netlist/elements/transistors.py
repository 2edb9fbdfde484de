"""Transistor elements and their SPICE cards: ``Q`` (BJT), ``J`` (JFET), ``M`` (MOSFET).

Each names its device module (:mod:`circuitlab.devices.bjt`, ``jfet``, ``mosfet``) through
``device_kind``; its small-signal stamp is what the device's ``small_signal`` hook computes
at the operating point (docs/devices.md).  Cards, as ngspice 39 reads them::

    Qname c b e [s] model [area] [m=..] [area=..]
    Jname d g s model [area] [m=..] [area=..]
    Mname d g s b model [L=..] [W=..] [AD=..] [AS=..] [PD=..] [PS=..] [NRD=..] [NRS=..] [M=..]
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError, NetlistError
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import SEMICONDUCTOR, Element, Origin, format_expression

__all__ = ["BipolarTransistor", "JunctionFieldEffectTransistor", "MosfetTransistor",
           "SEMICONDUCTOR_LETTERS", "parse_semiconductor", "format_semiconductor"]


def _stamp_terminal_admittance(element: Element, stamper, nodes, values) -> None:
    if "G0_0" not in values:
        raise AnalysisError(f"a {element.kind} needs a nonlinear operating point; use op/ac/tran "
                            "(not a linear analysis)", element=element.name)
    count = element.terminal_count
    padded = tuple(nodes) + (-1,) * (count - len(nodes))
    for i in range(count):
        for j in range(count):
            stamper.add("G", padded[i], padded[j], values[f"G{i}_{j}"])
            capacitance = values.get(f"C{i}_{j}", 0.0)
            if np.any(capacitance):  # a scalar or one value per sample (a batch)
                stamper.add("C", padded[i], padded[j], capacitance)



class _TransistorCard:
    """The card reader and writer the three transistor kinds share (:func:`parse_semiconductor`)."""

    @classmethod
    def read_card(cls, card):
        words, pairs = card.split(card.words)
        return parse_semiconductor(card.name, words, pairs, card.origin, card.expression)

    def write_card(self, override=None):
        return format_semiconductor(self, format_expression)


@dataclass(frozen=True)
class BipolarTransistor(_TransistorCard, Element):
    """``Qname c b e [s] model [area]``: ngspice's Gummel-Poon BJT (the substrate defaults to ground)."""

    model: str = ""
    area: Expression | None = None
    m: Expression | None = None
    letter: ClassVar[str] = "Q"
    kind: ClassVar[str] = "bipolar transistor"
    category: ClassVar[str] = SEMICONDUCTOR
    symbolic: ClassVar[str] = "operating point"
    bom_role: ClassVar[str | None] = "part"
    pin_names: ClassVar[tuple[str, ...]] = ("collector", "base", "emitter", "substrate")
    device_kind: ClassVar[str | None] = "bjt"
    node_count: ClassVar[int] = 3
    terminal_count: ClassVar[int] = 4
    value_fields: ClassVar[tuple[str, ...]] = ("area", "m")
    dc_paths = ((0, 1), (1, 2))
    linear: ClassVar[bool] = False

    def stamp(self, stamper, nodes, branches, values, branch_of):
        _stamp_terminal_admittance(self, stamper, nodes, values)


@dataclass(frozen=True)
class JunctionFieldEffectTransistor(_TransistorCard, Element):
    """``Jname d g s model [area]``: ngspice's JFET level 1."""

    model: str = ""
    area: Expression | None = None
    m: Expression | None = None
    letter: ClassVar[str] = "J"
    category: ClassVar[str] = SEMICONDUCTOR
    symbolic: ClassVar[str] = "operating point"
    bom_role: ClassVar[str | None] = "part"
    pin_names: ClassVar[tuple[str, ...]] = ("drain", "gate", "source")
    kind: ClassVar[str] = "JFET"
    device_kind: ClassVar[str | None] = "jfet"
    node_count: ClassVar[int] = 3
    terminal_count: ClassVar[int] = 3
    value_fields: ClassVar[tuple[str, ...]] = ("area", "m")
    dc_paths = ((0, 2), (1, 2), (1, 0))
    linear: ClassVar[bool] = False

    def stamp(self, stamper, nodes, branches, values, branch_of):
        _stamp_terminal_admittance(self, stamper, nodes, values)


@dataclass(frozen=True)
class MosfetTransistor(_TransistorCard, Element):
    """``Mname d g s b model [L= W= AD= AS= PD= PS= NRD= NRS= M=]``: ngspice's MOSFET level 1."""

    model: str = ""
    l: Expression | None = None  # noqa: E741 (SPICE's name)
    w: Expression | None = None
    ad: Expression | None = None
    as_: Expression | None = None
    pd: Expression | None = None
    ps: Expression | None = None
    nrd: Expression | None = None
    nrs: Expression | None = None
    m: Expression | None = None
    letter: ClassVar[str] = "M"
    category: ClassVar[str] = SEMICONDUCTOR
    symbolic: ClassVar[str] = "operating point"
    bom_role: ClassVar[str | None] = "part"
    pin_names: ClassVar[tuple[str, ...]] = ("drain", "gate", "source", "bulk")
    kind: ClassVar[str] = "MOSFET"
    device_kind: ClassVar[str | None] = "mosfet"
    node_count: ClassVar[int] = 4
    terminal_count: ClassVar[int] = 4
    value_fields: ClassVar[tuple[str, ...]] = ("l", "w", "ad", "as_", "pd", "ps", "nrd", "nrs", "m")
    dc_paths = ((0, 2), (3, 0), (3, 2))
    linear: ClassVar[bool] = False

    def stamp(self, stamper, nodes, branches, values, branch_of):
        _stamp_terminal_admittance(self, stamper, nodes, values)


SEMICONDUCTOR_LETTERS = {"Q": BipolarTransistor, "J": JunctionFieldEffectTransistor,
                         "M": MosfetTransistor}


def parse_semiconductor(name: str, words: list[str], pairs: list[tuple[str, str]], origin: Origin,
                        expression: Callable[[str], Expression]) -> Element:
    """The element of a ``Q``/``J``/``M`` card from its positional words and ``k=v`` pairs.

    Parameters
    ----------
    name
        Element name (its letter chooses the device).
    words, pairs
        Positional words after the name and the ``name=value`` pairs.
    origin
        Where the card was read.
    expression
        Turns a value text into an :class:`~circuitlab.expressions.Expression`.

    Returns
    -------
    Element

    Raises
    ------
    NetlistError
        For a card with the wrong number of nodes or an unsupported instance parameter.
    """
    letter = name[0].upper()
    where: dict[str, Any] = {"source": origin.source, "line": origin.line, "element": name}
    options = {key.lower(): value for key, value in pairs}
    flags = [word for word in words if word.lower() in ("off", "on")]
    if flags:
        raise NetlistError(f"the flag {flags[0]!r} (an initial guess for ngspice's operating-point "
                           "iteration) is not supported; remove it", **where)
    if letter == "M":
        if len(words) != 5:
            raise NetlistError(f"a MOSFET takes 'drain gate source bulk model', got {len(words)} "
                               "words before the parameters", **where)
        allowed = {"l", "w", "ad", "as", "pd", "ps", "nrd", "nrs", "m"}
        for key in options:
            if key not in allowed:
                raise NetlistError(f"unsupported MOSFET instance parameter {key!r}", **where)
        fields = {("as_" if key == "as" else key): expression(value) for key, value in options.items()}
        return MosfetTransistor(name, tuple(words[:4]), model=words[4], origin=origin, **fields)
    for key in options:
        if key not in ("area", "m"):
            raise NetlistError(f"unsupported instance parameter {key!r}", **where)
    if letter == "Q":
        # c b e model [area] or c b e s model [area]: the model is the first non-numeric word
        # after three nodes that is not a fourth node followed by a model
        if len(words) < 4:
            raise NetlistError("a bipolar transistor takes 'collector base emitter [substrate] "
                               "model [area]'", **where)
        count = 4 if len(words) >= 5 and not _is_number(words[4]) else 3
        nodes, rest = words[:count], words[count:]
        cls: type[Element] = BipolarTransistor
    else:
        if len(words) < 4:
            raise NetlistError("a JFET takes 'drain gate source model [area]'", **where)
        nodes, rest = words[:3], words[3:]
        cls = JunctionFieldEffectTransistor
    if len(rest) > 2:
        raise NetlistError(f"unexpected {rest[2]!r} after the model and area", **where)
    area = expression(rest[1]) if len(rest) > 1 else (
        expression(options["area"]) if "area" in options else None)
    m = expression(options["m"]) if "m" in options else None
    return cls(name, tuple(nodes), model=rest[0], area=area, m=m, origin=origin)


def _is_number(word: str) -> bool:
    from circuitlab.values import parse_value

    try:
        parse_value(word)
    except Exception:  # noqa: BLE001 - any failure means "a name"
        return False
    return True


def format_semiconductor(element: Element, format_expression: Callable[[Expression], str]) -> str:
    """The card of a transistor element, as ngspice 39 reads it (keyword area, ``m=``).

    Parameters
    ----------
    element, format_expression
        A :class:`BipolarTransistor`, :class:`JunctionFieldEffectTransistor` or
        :class:`MosfetTransistor`, and the writer of an expression as netlist text.
    """
    line = f"{element.name} {' '.join(element.nodes)} {element.model}"  # type: ignore[attr-defined]
    names = (("l", "l"), ("w", "w"), ("ad", "ad"), ("as_", "as"), ("pd", "pd"), ("ps", "ps"),
             ("nrd", "nrd"), ("nrs", "nrs"), ("m", "m")) if isinstance(element, MosfetTransistor) \
        else (("area", "area"), ("m", "m"))
    for field_name, card_name in names:
        value = getattr(element, field_name)
        if value is not None:
            line += f" {card_name}={format_expression(value)}"
    return line
