"""The registry of element kinds: which kind reads a SPICE letter, and what an element is.

Each kind (one module of :mod:`circuitlab.netlist.elements`) declares its letter, card
reader and writer, stamp, symbolic treatment, category, bill-of-materials role, noise
sources and nonlinear device in one place; the rest of circuitlab asks this module instead
of testing an element's class or letter (``tests/architecture/test_architecture.py`` checks that).
In the spirit of ngspice's device table: analyses loop over elements and call their hooks.
"""

from __future__ import annotations

from typing import Any

from circuitlab.errors import NetlistError
from circuitlab.netlist import elements
from circuitlab.netlist.elements import UNSUPPORTED_LETTERS, Element
from circuitlab.netlist.elements.base import (
    CAPACITOR,
    COUPLING,
    CONTROLLED_SOURCE,
    CURRENT_SOURCE,
    INDUCTOR,
    OPAMP,
    RESISTOR,
    SEMICONDUCTOR,
    SUBCIRCUIT,
    SWITCH,
    VOLTAGE_SOURCE,
    Card,
    Origin,
)

__all__ = [
    "KINDS",
    "READERS",
    "PLAIN_READERS",
    "CATEGORIES",
    "PASSIVES",
    "INDEPENDENT_SOURCES",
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
    "kind_for_letter",
    "read_card",
    "category",
    "is_a",
    "is_passive",
    "is_source",
    "is_opamp",
    "is_diode",
    "is_subcircuit",
    "is_board_part",
    "device_kind",
    "initial_condition_kind",
    "bom_value_key",
    "letter_of",
]

#: every element kind, in listing order (a kind defined outside ``netlist/elements/`` is added here)
KINDS: tuple[type[Element], ...] = elements.KINDS
#: the kind that reads the cards of each SPICE letter
READERS: dict[str, type[Element]] = {kind.letter: kind for kind in KINDS if kind.reads_card}
#: the kinds whose card ``Xname n+ n- value`` (a plain number) is built by ``from_plain_card``,
#: by the designator's first character in either case
PLAIN_READERS: dict[str, type[Element]] = {
    spelling: kind for letter, kind in READERS.items()
    if kind.plain_field is not None and letter not in UNSUPPORTED_LETTERS
    for spelling in (letter, letter.lower())}

CATEGORIES = (RESISTOR, CAPACITOR, INDUCTOR, VOLTAGE_SOURCE, CURRENT_SOURCE, CONTROLLED_SOURCE,
              SEMICONDUCTOR, OPAMP, SUBCIRCUIT, COUPLING, SWITCH)
#: the two-terminal parts a bill of materials lists by value (R, C, L)
PASSIVES = frozenset({RESISTOR, CAPACITOR, INDUCTOR})
INDEPENDENT_SOURCES = frozenset({VOLTAGE_SOURCE, CURRENT_SOURCE})


def kind_for_letter(letter: str, origin: Origin | None = None, name: str | None = None) -> type[Element]:
    """The kind that reads cards of SPICE ``letter`` (case-insensitive).

    Parameters
    ----------
    letter
        The designator's first letter.
    origin, name
        Where the card is and its designator, for the error message.

    Returns
    -------
    type
        An element kind of :data:`KINDS`.

    Raises
    ------
    circuitlab.errors.NetlistError
        One line at ``origin`` and ``name`` for an unsupported or unknown letter.

    Examples
    --------
    >>> kind_for_letter("r").__name__
    'Resistor'
    >>> kind_for_letter("Y", name="Y1")
    Traceback (most recent call last):
    ...
    circuitlab.errors.NetlistError: Y1: unknown element letter 'Y'
    """
    letter = letter.upper()
    where = {"source": origin.source, "line": origin.line} if origin is not None else {}
    if letter in UNSUPPORTED_LETTERS:
        raise NetlistError(f"element type {letter!r} ({UNSUPPORTED_LETTERS[letter]}) is not supported",
                           element=name, **where)
    kind = READERS.get(letter)
    if kind is None:
        raise NetlistError(f"unknown element letter {letter!r}", element=name, **where)
    return kind


def read_card(card: Card) -> Element:
    """The element of ``card``, read by the kind its designator's letter names.

    Parameters
    ----------
    card
        The element card being read.

    Raises
    ------
    circuitlab.errors.NetlistError
        For an unknown letter or a card its kind refuses.

    Examples
    --------
    >>> import types
    >>> read_card(types.SimpleNamespace(name="Y1", origin=None, words=["a", "0"]))
    Traceback (most recent call last):
    ...
    circuitlab.errors.NetlistError: Y1: unknown element letter 'Y'
    """
    return kind_for_letter(card.name[:1], card.origin, card.name).read_card(card)


def category(element: Element | Any) -> str:
    """The category of ``element`` (one of :data:`CATEGORIES`).

    Parameters
    ----------
    element
        A netlist element.

    Returns
    -------
    str
        Its category.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("t\\nR1 a 0 1k\\nD1 a 0 dmod\\nV1 a 0 1\\n.model dmod d\\n")
    >>> [(letter_of(e), category(e), is_passive(e), is_source(e), device_kind(e)) for e in circuit.elements]
    [('R', 'resistor', True, False, None), ('D', 'semiconductor', False, False, 'diode'),
     ('V', 'voltage source', False, True, None)]
    """
    return element.category


def is_a(element: Element | Any, *categories: str) -> bool:
    """Whether ``element`` belongs to any of ``categories``.

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category belongs to none).
    *categories
        Categories of :data:`CATEGORIES`.

    Examples
    --------
    >>> is_a(kind_for_letter("E"), CONTROLLED_SOURCE, OPAMP), is_a(kind_for_letter("R"), OPAMP)
    (True, False)
    """
    return getattr(element, "category", None) in categories


def is_passive(element: Element | Any) -> bool:
    """A resistor, capacitor or inductor (a part a bill of materials lists by value).

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category is none of these).

    Examples
    --------
    >>> is_passive(kind_for_letter("C")), is_passive(kind_for_letter("V"))
    (True, False)
    """
    return getattr(element, "category", None) in PASSIVES


def is_source(element: Element | Any) -> bool:
    """An independent voltage or current source.

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category is none of these).

    Examples
    --------
    >>> is_source(kind_for_letter("I")), is_source(kind_for_letter("G"))
    (True, False)
    """
    return getattr(element, "category", None) in INDEPENDENT_SOURCES


def is_opamp(element: Element | Any) -> bool:
    """An op-amp of the circuitlab library.

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category is none of these).

    Examples
    --------
    >>> from circuitlab.netlist.elements import OpAmp
    >>> is_opamp(OpAmp), is_opamp(kind_for_letter("X"))  # an X card is read as an instance first
    (True, False)
    """
    return getattr(element, "category", None) == OPAMP


def is_diode(element: Element | Any) -> bool:
    """A junction diode (the semiconductor whose device is ``diode``).

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category is none of these).

    Examples
    --------
    >>> is_diode(kind_for_letter("D")), is_diode(kind_for_letter("Q"))
    (True, False)
    """
    return getattr(element, "device_kind", None) == "diode"


def is_subcircuit(element: Element | Any) -> bool:
    """A subcircuit instance (flattened before any analysis).

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category is none of these).

    Examples
    --------
    >>> is_subcircuit(kind_for_letter("X")), is_subcircuit(kind_for_letter("R"))
    (True, False)
    """
    return getattr(element, "category", None) == SUBCIRCUIT


def is_board_part(element: Element | Any) -> bool:
    """Whether a bill of materials lists ``element`` (R, C, L, diodes, op-amps, subcircuit modules).

    Parameters
    ----------
    element
        A netlist element (or any object: one without a category is none of these).

    Examples
    --------
    >>> is_board_part(kind_for_letter("R")), is_board_part(kind_for_letter("V"))
    (True, False)
    """
    return getattr(element, "bom_role", None) is not None


def device_kind(element: Element | Any) -> str | None:
    """The nonlinear device of ``element`` (its device module's name; None for a linear one).

    Parameters
    ----------
    element
        A netlist element.

    Examples
    --------
    >>> device_kind(kind_for_letter("D")), device_kind(kind_for_letter("R"))
    ('diode', None)
    """
    return getattr(element, "device_kind", None)


def initial_condition_kind(element: Element | Any) -> str | None:
    """What ``element``'s ``ic=`` value sets in a transient started with ``uic``.

    Parameters
    ----------
    element
        A netlist element (or any object: one without the declaration sets nothing).

    Examples
    --------
    >>> [initial_condition_kind(kind_for_letter(letter)) for letter in "CLR"]
    ['voltage', 'current', None]
    """
    return getattr(element, "initial_condition_kind", None)


def bom_value_key(element: Element | Any) -> str | None:
    """The key (``"R"``, ``"C"``, ``"L"``) a bill of materials reads the value with; None: not by value.

    Parameters
    ----------
    element
        A netlist element.

    Examples
    --------
    >>> bom_value_key(kind_for_letter("L")), bom_value_key(kind_for_letter("V"))
    ('L', None)
    """
    return getattr(element, "bom_value_key", None)


def letter_of(element: Element | Any) -> str:
    """The SPICE letter (upper case) of ``element``'s card.

    Parameters
    ----------
    element
        A netlist element.

    Examples
    --------
    >>> letter_of(kind_for_letter("m"))
    'M'
    """
    return element.letter
