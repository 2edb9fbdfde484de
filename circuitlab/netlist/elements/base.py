"""The element base class, the stamper and card protocols every element kind declares against.

An element kind is one frozen dataclass (one module of :mod:`circuitlab.netlist.elements`)
that declares, in one place, everything circuitlab knows about it: its SPICE letter, how its
card is read (:meth:`Element.read_card`) and written (:meth:`Element.write_card`), its MNA
stamp (:meth:`Element.stamp`, the same for float, batched and sympy values), how the symbolic
path treats it (:attr:`Element.symbolic`), its category for checks, bills of materials and
reports, its noise sources (:meth:`Element.noise`) and the nonlinear device it is
(:attr:`Element.device_kind`).  :mod:`circuitlab.netlist.registry` lists the kinds and
answers the questions other modules ask about an element.

MNA convention (shared by every analysis)::

    (G + s*C) x = b        x = [node voltages..., branch currents...]

``G`` and ``C`` are filled through :class:`Stamper`; node index ``-1`` is
ground and is dropped.  Current in a branch flows from the element's first
node through the element to its second node, as in SPICE.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import field, replace
from typing import Any, ClassVar, Protocol

from circuitlab.data_classes import dataclass
from circuitlab.errors import NetlistError
from circuitlab.expressions import Expression
from circuitlab.values import format_spice

__all__ = [
    "GROUND",
    "Origin",
    "origin_at",
    "Stamper",
    "Card",
    "NoiseEnvironment",
    "Element",
    "format_expression",
    "format_pairs",
    "RESISTOR",
    "CAPACITOR",
    "INDUCTOR",
    "VOLTAGE_SOURCE",
    "CURRENT_SOURCE",
    "CONTROLLED_SOURCE",
    "SEMICONDUCTOR",
    "OPAMP",
    "SUBCIRCUIT",
    "COUPLING",
    "SWITCH",
]

GROUND = -1

#: categories an element kind declares (checks, bills of materials and reports group by them)
RESISTOR = "resistor"
CAPACITOR = "capacitor"
INDUCTOR = "inductor"
VOLTAGE_SOURCE = "voltage source"
CURRENT_SOURCE = "current source"
CONTROLLED_SOURCE = "controlled source"
SEMICONDUCTOR = "semiconductor"
OPAMP = "op-amp"
SUBCIRCUIT = "subcircuit"
COUPLING = "coupling"
SWITCH = "switch"


@dataclass(frozen=True)
class Origin:
    """Where an element or card came from (for error messages)."""

    source: str | None = None
    line: int | None = None


_new_object = object.__new__


def origin_at(source: str | None, line: int | None) -> Origin:
    """``Origin(source, line)``, built without the frozen dataclass' ``__init__`` (a large
    netlist makes one per card: the same object, in about half the time).

    Parameters
    ----------
    source, line
        The file (or ``<string>``) and the 1-based line.

    Examples
    --------
    >>> origin_at("rc.cir", 3) == Origin("rc.cir", 3)
    True
    """
    origin = _new_object(Origin)
    state = origin.__dict__
    state["source"] = source
    state["line"] = line
    return origin


class Stamper(Protocol):
    """What an element needs from an analysis to stamp itself."""

    def add(self, matrix: str, row: int, column: int, value: Any) -> None:
        """Add ``value`` to ``matrix`` ('G' or 'C') at (row, column); ground (-1) is ignored."""

    def add_source(self, row: int, *, dc: Any = 0, ac: Any = 0, name: str = "") -> None:
        """Add an excitation to the right-hand side at ``row`` (DC and AC phasor parts)."""


class Card(Protocol):
    """One element card being read, as :mod:`circuitlab.netlist.spice` hands it to a kind.

    ``words`` are the card's tokens after the designator (``{...}``, quotes and
    ``(...)`` groups kept whole, ``=`` a token of its own).
    """

    name: str
    origin: Origin
    words: list[str]

    def expression(self, text: str) -> Expression:
        """``text`` read as a value (number, RKM code or ``{expression}``), located at the card."""

    def tokens(self, text: str) -> list[str]:
        """``text`` split into tokens as the card was."""

    def split(self, tokens: list[str]) -> tuple[list[str], list[tuple[str, str]]]:
        """Positional words and trailing ``name = value`` pairs of ``tokens``."""

    def note_value(self, text: str) -> None:
        """Remember ``text`` for the netlist's RKM / ignored-letters warning (option values kept as text)."""

    def need(self, words: list[str], count: int, what: str) -> None:
        """Refuse the card when ``words`` has fewer than ``count`` entries (``what`` says what it needs)."""

    def error(self, message: str) -> NetlistError:
        """A one-line :class:`~circuitlab.errors.NetlistError` at this card's file, line and designator."""


class NoiseEnvironment(Protocol):
    """What an element needs from the noise analysis to declare its noise sources.

    The analysis owns the operating point and the solve; an element adds its sources as
    current injections (``{row: weight}``) with one-sided densities (A²/Hz, a number or
    a function of the frequency in Hz).
    """

    kelvin: float

    def node(self, name: str) -> int:
        """MNA row of node ``name`` (ground is -1)."""

    def branch(self, path: str) -> int:
        """MNA row of the first branch current of element ``path``."""

    def add(self, label: str, element: str, injection: Mapping[int, float], density: Any) -> None:
        """Add one noise source."""

    def operating_point(self, path: str) -> Mapping[str, float] | None:
        """The small-signal values of a nonlinear element at the DC operating point."""

    def device_sources(self, item: Any, nodes: tuple[int, ...]) -> None:
        """Add the noise sources the element's nonlinear device declares (its ``noise`` hook)."""

    def note_default(self, path: str) -> None:
        """Record that ``path`` (an op-amp not in the part library) uses the default noise."""


def admittance(stamper: Stamper, matrix: str, a: int, b: int, value: Any) -> None:
    """Stamp ``value`` between nodes ``a`` and ``b`` of ``matrix``."""
    stamper.add(matrix, a, a, value)
    stamper.add(matrix, b, b, value)
    stamper.add(matrix, a, b, -value)
    stamper.add(matrix, b, a, -value)


def branch_voltage(stamper: Stamper, a: int, b: int, k: int) -> None:
    """Branch current k leaves node a, enters node b; row k starts with V(a) - V(b)."""
    stamper.add("G", a, k, 1)
    stamper.add("G", b, k, -1)
    stamper.add("G", k, a, 1)
    stamper.add("G", k, b, -1)


def format_expression(expression: Expression) -> str:
    """SPICE text of an expression: a number when constant, else ``{...}``.

    Numbers are written by :func:`circuitlab.values.format_spice`.

    Parameters
    ----------
    expression
        Parsed value expression of a card.

    Examples
    --------
    >>> format_expression(Expression.parse("4.7k")), format_expression(Expression.parse("{2*r}"))
    ('4.7k', '{2*r}')
    """
    if expression.tree[0] == "num":
        return format_spice(expression.tree[1])
    return "{" + expression.text + "}"


def format_pairs(pairs: tuple[tuple[str, Expression], ...]) -> str:
    """``name=value`` text of instance or model parameters.

    Parameters
    ----------
    pairs
        ``(name, value)`` pairs, in card order.

    Returns
    -------
    str
        The pairs separated by spaces, values as the netlist writer formats them.

    Examples
    --------
    >>> format_pairs((("is", Expression.parse("1e-14")), ("n", Expression.parse("{2*k}"))))
    'is=10f n={2*k}'
    """
    return " ".join(f"{k}={format_expression(v)}" for k, v in pairs)


BranchLookup = Callable[[str], int]


@dataclass(frozen=True)
class Element:
    """Base class: a designator, its nodes and where it was read from."""

    name: str
    nodes: tuple[str, ...]
    origin: Origin | None = field(default=None, compare=False, repr=False, kw_only=True)

    letter: ClassVar[str] = ""
    kind: ClassVar[str] = "element"
    #: one of the category constants of this module
    category: ClassVar[str] = ""
    node_count: ClassVar[int] = 2
    branch_count: ClassVar[int] = 0
    #: names of the value fields that hold Expressions (evaluated on flattening)
    value_fields: ClassVar[tuple[str, ...]] = ()
    #: the field a tolerance or ``with_values`` changes
    primary_field: ClassVar[str | None] = None
    #: pairs of node positions that conduct at DC / that hold a fixed voltage
    dc_paths: ClassVar[tuple[tuple[int, int], ...]] = ()
    voltage_defining: ClassVar[tuple[tuple[int, int], ...]] = ()
    linear: ClassVar[bool] = True
    #: the nonlinear device of :mod:`circuitlab.devices` this element is (None: linear)
    device_kind: ClassVar[str | None] = None
    #: what its ``ic=`` value sets when a transient starts from initial conditions (``uic``):
    #: ``"voltage"`` across its two nodes (C), ``"current"`` in its branch (L); None: nothing
    initial_condition_kind: ClassVar[str | None] = None
    #: whether cards of :attr:`letter` are read by this kind (``X`` cards are read as
    #: subcircuit instances; those naming a library op-amp become :class:`OpAmp` later)
    reads_card: ClassVar[bool] = True
    #: how :mod:`circuitlab.symbolic.mna` treats the element: ``"value"`` (its primary
    #: field becomes a symbol), ``"conductance"`` (the symbol enters as 1/G, a resistor),
    #: ``"silent source"`` (an independent source, zero but for the excitation),
    #: ``"op-amp gains"`` (ideal, or A0 and GBW symbols), ``"operating point"`` (nonlinear:
    #: linearized first), ``"flattened"`` (a subcircuit instance), ``"mutual inductance"`` (a K:
    #: the symbol is its M)
    symbolic: ClassVar[str] = "value"
    #: how a bill of materials lists it: ``"value"`` (a value of unit :attr:`bom_value_key`),
    #: ``"part"`` (a part number), ``"module"`` (a subcircuit listed by designator), None (not
    #: a board part: sources, controlled sources)
    bom_role: ClassVar[str | None] = None
    #: the value/unit key of :mod:`circuitlab.io.bom.values` (``"R"``, ``"C"``, ``"L"``)
    bom_value_key: ClassVar[str | None] = None
    #: the field naming the voltage source whose current controls the element (F, H), rescoped
    #: on flattening
    control_field: ClassVar[str | None] = None
    #: names of the terminals as a board netlist compares them (pin roles, in node order)
    pin_names: ClassVar[tuple[str, ...]] = ("1", "2")
    #: names of the noise sources :meth:`noise` adds (documentation and tests)
    noise_sources: ClassVar[tuple[str, ...]] = ()
    #: the field the card ``Xname n+ n- value`` sets when ``value`` is a plain number and the
    #: card has nothing else (:meth:`from_plain_card`); None: the kind has no such card
    plain_field: ClassVar[str | None] = None

    @classmethod
    def from_plain_card(cls, name: str, nodes: tuple[str, str], value: Expression,
                        origin: Origin) -> Element:
        """The element of the card ``name nodes[0] nodes[1] value`` (``value`` a plain number):
        equal to what :meth:`read_card` reads from it, built without the card reader and the
        frozen dataclass' ``__init__`` (a large netlist is mostly such cards)."""
        element = _new_object(cls)
        state = element.__dict__
        state.update(_field_defaults(cls))
        state["name"] = name
        state["nodes"] = nodes
        state["origin"] = origin
        state[cls.plain_field] = value
        return element

    def plain_value(self) -> float | None:
        """The value flattening takes as is (a finite number alone, passing the kind's checks), or None."""
        return None

    @classmethod
    def plain_card_value(cls, value: Expression) -> float | None:
        """:meth:`plain_value` of the element of a plain card (:meth:`from_plain_card`) with
        ``value``, without building it (flattening a netlist's columns); None by default."""
        return None

    def expressions(self) -> dict[str, Expression]:
        """The value expressions of this element, by field name."""
        values = {}
        for name in self.value_fields:
            value = getattr(self, name)
            if value is not None:
                values[name] = value
        return values

    @classmethod
    def read_card(cls, card: Card) -> Element:
        """The element of a SPICE card of this kind."""
        raise NotImplementedError

    def write_card(self, override: Expression | None = None) -> str:
        """The SPICE card of this element (``override`` replaces its primary value)."""
        raise NotImplementedError

    def stamp(
        self,
        stamper: Stamper,
        nodes: tuple[int, ...],
        branches: tuple[int, ...],
        values: Mapping[str, Any],
        branch_of: BranchLookup,
    ) -> None:
        """Stamp the linear (small-signal) contribution of this element."""
        raise NotImplementedError

    def check_values(self, path: str, values: Mapping[str, Any]) -> None:
        """Refuse evaluated values the element cannot be stamped with (numeric flattening); none by default."""

    def effective_values(self, values: Mapping[str, Any], context: Any, path: str) -> dict[str, Any]:
        """The evaluated ``values`` as in the circuit (``.model``, ``m``, temperature); unchanged by default."""
        # context is the flattening's: model(name) -> (Model, parameters) or None, temperature()
        # -> (circuit temperature, TNOM) in degC, number(x), numeric (elements/passive.py uses them)
        return values

    def with_value(self, expression: Expression) -> Element:
        """The element with its primary value set to ``expression`` (``Circuit.with_values``)."""
        return replace(self, **{self.primary_field: expression})

    def default_values(self) -> dict[str, float]:
        """Values the element takes from its model when its card does not set them (flattening)."""
        return {}

    def library_model(self) -> tuple[str, str] | None:
        """``(name, .model card)`` of a preset the netlist uses undefined (a diode), or None."""
        return None

    def library_subcircuit(self) -> tuple[str, str] | None:
        """``(name, .subckt text)`` of the library subcircuit the writer appends once (an op-amp)."""
        return None

    def linked_elements(self) -> tuple[str, ...]:
        """Names of elements whose values this one reads when flattened (a K's inductors); none by default."""
        return ()

    def link_values(self, path: str, linked: tuple[Any, ...]) -> dict[str, Any]:
        """Values taken from the flat elements :meth:`linked_elements` names (flattening)."""
        return {}

    def part_label(self) -> str | None:
        """How a report's component table names the part (None: by its value)."""
        return None

    def noise(self, item: Any, nodes: tuple[int, ...], environment: NoiseEnvironment) -> None:
        """Add the noise sources of flat element ``item``: its device's (:mod:`circuitlab.devices`)
        for a ``device_kind``, none by default."""
        if self.device_kind is not None:
            environment.device_sources(item, nodes)


_FIELD_DEFAULTS: dict[type, dict[str, Any]] = {}


def _field_defaults(cls: type) -> dict[str, Any]:
    """Every dataclass field of ``cls`` with its default, in field order (the state ``__init__``
    would give an element of the kind before its name, nodes, origin and plain value)."""
    defaults = _FIELD_DEFAULTS.get(cls)
    if defaults is None:
        from dataclasses import MISSING, fields

        defaults = {}
        for item in fields(cls):
            if item.default_factory is not MISSING or hasattr(cls, "__post_init__"):
                raise TypeError(f"{cls.__name__} cannot be built from a plain card directly")
            defaults[item.name] = None if item.default is MISSING else item.default
        _FIELD_DEFAULTS[cls] = defaults
    return defaults


def check_valued(element: Any, path: str, values: Mapping[str, Any], *, zero: str | None = None,
                 negative: bool = True) -> None:
    """Refuse a non-finite ``value`` of a resistor, capacitor or inductor, a zero one when ``zero``
    says why, and a negative one when ``negative`` is False (one value or one per sample)."""
    if "value" not in values:
        return
    scalar = values["value"]
    if type(scalar) is float and scalar == scalar and abs(scalar) != float("inf") \
            and scalar != 0 and (negative or scalar > 0):  # the common case, without numpy
        return
    import numpy

    from circuitlab.errors import ValueParseError

    where = {"source": element.origin.source, "line": element.origin.line} if element.origin else {}
    value = numpy.asarray(values["value"])
    if not numpy.all(numpy.isfinite(value)):
        raise ValueParseError("value is not a finite number", element=path, **where)
    if zero is not None and numpy.any(value == 0):
        raise ValueParseError(zero, element=path, **where)
    if not negative and numpy.any(value < 0):
        raise ValueParseError(f"negative {element.kind} value", element=path, **where)

