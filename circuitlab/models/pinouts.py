"""Pin maps of op-amp packages: which package pin is each unit's non-inverting input, inverting input, output.

The board's netlist names pins by package number (``U1`` pin 3); the design's
op-amp instances name terminals by role (``X1 inp inn out``).  A quad TL074 in
SOIC-14/DIP-14 (TI datasheet SLOS080, pin configuration):

====  =====  =====  =====
unit  OUT    IN-    IN+
====  =====  =====  =====
A     1      2      3
B     7      6      5
C     8      9      10
D     14     13     12
====  =====  =====  =====

with VCC+ on pin 4 and VCC- on pin 11.  The dual (TL072, 8 pins) has A = 1/2/3,
B = 7/6/5, VCC- 4, VCC+ 8; the single (TL071) OUT 6, IN- 2, IN+ 3, VCC- 4,
VCC+ 7 (1 and 5 offset null, 8 not connected).  The industry-standard quad
and dual pinouts are shared by the LM324/LM358, TL084/TL082, MCP6004/MCP6002
and most others listed in :data:`PINOUTS`.
"""

from __future__ import annotations

from circuitlab.data_classes import dataclass

__all__ = ["OpAmpPinout", "PINOUTS", "pinout_of", "TERMINALS"]

#: the design's op-amp terminals, in :class:`~circuitlab.netlist.elements.OpAmp` node order
TERMINALS = ("inp", "inn", "out")


@dataclass(frozen=True)
class OpAmpPinout:
    """Package pins of one op-amp part.

    Attributes
    ----------
    part
        Part family (``"TL074"``).
    units
        Per unit (A, B, ...): package pin of ``inp``, ``inn``, ``out``.
    power
        Supply pins: ``{"V+": "4", "V-": "11"}``.
    other
        Pins that carry no signal (offset null, not connected).
    """

    part: str
    units: tuple[tuple[str, str, str], ...]
    power: dict[str, str]
    other: tuple[str, ...] = ()

    def unit_of_pin(self, pin: str) -> tuple[int, str] | None:
        """``(unit index, terminal)`` of a signal pin (``"6"`` of a TL074 -> ``(1, "inn")``), else ``None``."""
        for index, pins in enumerate(self.units):
            if pin in pins:
                return index, TERMINALS[pins.index(pin)]
        return None


_QUAD = (("3", "2", "1"), ("5", "6", "7"), ("10", "9", "8"), ("12", "13", "14"))
_DUAL = (("3", "2", "1"), ("5", "6", "7"))
_SINGLE = (("3", "2", "6"),)

#: pinout by part family; a part number matches the longest family it starts with (TL074CDR -> TL074)
PINOUTS: dict[str, OpAmpPinout] = {
    **{name: OpAmpPinout(name, _QUAD, {"V+": "4", "V-": "11"})
       for name in ("TL074", "TL084", "TL064", "LM324", "LM2902", "MCP6004", "OPA4134", "LMV324")},
    **{name: OpAmpPinout(name, _DUAL, {"V+": "8", "V-": "4"})
       for name in ("TL072", "TL082", "TL062", "LM358", "LM2904", "MCP6002", "NE5532", "OPA2134", "LMV358")},
    **{name: OpAmpPinout(name, _SINGLE, {"V+": "7", "V-": "4"}, ("1", "5", "8"))
       for name in ("TL071", "TL081", "TL061", "OPA134", "LM741")},
}


def pinout_of(part: str) -> OpAmpPinout | None:
    """The pinout of an op-amp part number: the longest known base name it starts with.

    Parameters
    ----------
    part
        Part number, any case, spaces and hyphens ignored (``"TL074"``, ``"TL074CDR"``, ``"tl074"``).

    Returns
    -------
    OpAmpPinout or None
        ``None`` when no known part number is a prefix.

    Examples
    --------
    >>> pinout_of("tl074-cdr").power
    {'V+': '4', 'V-': '11'}
    >>> pinout_of("XYZ123") is None
    True
    """
    key = part.strip().upper().replace(" ", "").replace("-", "")
    matches = [name for name in PINOUTS if key.startswith(name)]
    return PINOUTS[max(matches, key=len)] if matches else None
