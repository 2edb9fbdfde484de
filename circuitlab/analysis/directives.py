"""Dot-cards the analyses read from a netlist's directives: where they are, and the temperature.

:attr:`Circuit.directives <circuitlab.netlist.circuit.Circuit.directives>` keeps the
analysis and option cards as text (written back verbatim for ngspice) and the reader
their typed objects (:mod:`circuitlab.netlist.directives`) with where each came from;
:func:`directive_origin` looks a card up there so that an error in it names ``file:line``.
:func:`simulation_temperature` (defined in
:mod:`circuitlab.netlist.directives`, where flattening reads it for the elements' temperature
coefficients) reads the ``.temp`` card and ``.options temp= tnom=``.
"""

from __future__ import annotations

from typing import Any

from circuitlab.netlist.directives import (  # the temperature is read where flattening needs it
    NOMINAL_CELSIUS,
    OPTIONS_SPELLINGS,
    directive_cards,
    simulation_temperature,
)

__all__ = ["directive_origin", "simulation_temperature", "NOMINAL_CELSIUS"]


def directive_origin(circuit: Any, keyword: str) -> dict[str, Any]:
    """``{"source": file, "line": n}`` of the first ``keyword`` card of ``circuit``.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit`.
    keyword
        The card's first word, e.g. ``".tran"`` or ``".temp"`` (case-insensitive;
        ``".options"`` also finds ``.option`` and ``.opt``).

    Returns
    -------
    dict
        Keyword arguments for an error (the line as the reader recorded it, included files
        too); only ``source`` when the circuit has no such card.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("rc\\nR1 a 0 1k\\n.temp 50\\n.opt reltol=1e-4\\n")
    >>> directive_origin(circuit, ".options"), directive_origin(circuit, ".tran")
    ({'source': '<string>', 'line': 4}, {'source': '<string>'})
    """
    names = {keyword.lower()}
    if keyword.lower() in OPTIONS_SPELLINGS:
        names = set(OPTIONS_SPELLINGS)
    for card in directive_cards(circuit):
        if card.keyword in names and card.origin.line is not None:
            return {"source": card.origin.source, "line": card.origin.line}
    return {"source": getattr(circuit, "source", None)}
