"""Dot-cards the analyses read from a netlist's directives: where they are, and the temperature.

:attr:`Circuit.directives <circuitlab.netlist.circuit.Circuit.directives>` keeps the
analysis and option cards as text (written back verbatim for ngspice), without
their file and line; :func:`directive_origin` finds them in the netlist file (and
the files it includes) so that an error in a card names ``file:line``.  :func:`simulation_temperature`
reads the ``.temp`` card and ``.options temp= tnom=``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from circuitlab.errors import NetlistError

__all__ = ["directive_origin", "simulation_temperature", "NOMINAL_CELSIUS"]

#: SPICE's nominal temperature (TNOM and the default simulation temperature), degC
NOMINAL_CELSIUS = 27.0

_MAX_DEPTH = 16
_INCLUDE = re.compile(r"^\.inc(?:lude)?\s+(\S+)", re.IGNORECASE)


def directive_origin(circuit: Any, keyword: str) -> dict[str, Any]:
    """``{"source": file, "line": n}`` of the first ``keyword`` card of ``circuit``'s netlist.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` read from a file.
    keyword
        The card's first word, e.g. ``".tran"`` or ``".temp"`` (case-insensitive;
        ``".options"`` also finds ``.option`` and ``.opt``).

    Returns
    -------
    dict
        Keyword arguments for an error: the file and 1-based line of the card
        (searched in the netlist file, then in the files it ``.include``\\ s,
        skipping ``.control`` blocks); only ``source`` when the card is not
        found or the circuit was read from text.
    """
    source = getattr(circuit, "source", None)
    where: dict[str, Any] = {"source": source}
    if not source or source.startswith("<"):
        return where
    names = {keyword.lower()}
    if keyword.lower() in (".options", ".option", ".opt"):
        names = {".options", ".option", ".opt"}
    found = _search(Path(source), names, 0, set())
    if found is not None:
        where = {"source": found[0], "line": found[1]}
    return where


def _search(path: Path, names: set[str], depth: int, seen: set[Path]) -> tuple[str, int] | None:
    try:
        resolved = path.resolve()
        if resolved in seen or depth > _MAX_DEPTH:
            return None
        seen.add(resolved)
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return None
    includes: list[Path] = []
    in_control = False
    for number, text in enumerate(lines, start=1):
        if number == 1 and depth == 0:
            continue  # the title line
        words = text.split()
        if not words:
            continue
        head = words[0].lower()
        if head.startswith(".control"):
            in_control = True
        elif head.startswith(".endc"):
            in_control = False
        elif not in_control:
            if head in names:
                return str(path), number
            match = _INCLUDE.match(text.strip())
            if match:
                includes.append(path.parent / match.group(1).strip("\"'"))
    for include in includes:
        found = _search(include, names, depth + 1, seen)
        if found is not None:
            return found
    return None


def simulation_temperature(circuit: Any) -> tuple[float, float]:
    """The simulation temperature and TNOM in degC: ``.temp T``, ``.options temp=T tnom=T0``.

    As ngspice, ``.temp`` and ``.options temp=`` set the temperature of every
    analysis (the later card wins when both are given) and ``.options tnom=``
    the nominal temperature of models without their own ``TNOM``; both default
    to 27 degC.  A list of temperatures (``.temp 0 27 85``, a sweep in other
    SPICEs) is refused: one temperature per netlist.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit`.

    Returns
    -------
    (float, float)
        The simulation temperature and TNOM, degrees Celsius.

    Raises
    ------
    NetlistError
        One line naming the card's file and line, for a value that is not a
        number, a list of temperatures, or a temperature at or below 0 K.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> simulation_temperature(Circuit.from_spice("t\\nR1 a 0 1k\\n.temp 85\\n"))
    (85.0, 27.0)
    >>> simulation_temperature(Circuit.from_spice("t\\nR1 a 0 1k\\n.options reltol=1e-4 temp=-20 tnom=25\\n"))
    (-20.0, 25.0)
    >>> simulation_temperature(Circuit.from_spice("t\\nR1 a 0 1k\\n"))
    (27.0, 27.0)
    """
    from circuitlab.values import try_parse_value

    found = {"temp": NOMINAL_CELSIUS, "tnom": NOMINAL_CELSIUS}
    for card in getattr(circuit, "directives", ()):
        words = card.replace("=", " = ").split()
        if not words:
            continue
        head = words[0].lower()
        settings: list[tuple[str, list[str]]] = []
        if head == ".temp":
            settings.append(("temp", words[1:]))
        elif head in (".options", ".option", ".opt"):
            for k in range(1, len(words) - 2):
                key = words[k].lower()
                if key in ("temp", "tnom") and words[k + 1] == "=":
                    settings.append((key, [words[k + 2]]))
        for key, values in settings:
            where = {"element": head, **directive_origin(circuit, head)}
            what = "simulation temperature" if key == "temp" else "nominal temperature TNOM"
            if len(values) != 1:
                if not values:
                    raise NetlistError(".temp needs a temperature in degC", **where)
                raise NetlistError(
                    f"one simulation temperature per netlist (got {' '.join(values)}): circuitlab "
                    "does not sweep .temp; run the netlist once per temperature", **where)
            value = try_parse_value(values[0])
            if value is None or not math.isfinite(value):
                raise NetlistError(f"cannot read the {what} {values[0]!r} (degC)", **where)
            if value <= -273.15:
                raise NetlistError(f"the {what} must be above absolute zero (got {value:g} degC)",
                                   **where)
            found[key] = float(value)
    return found["temp"], found["tnom"]
