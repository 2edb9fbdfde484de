"""Dot-cards the analyses read from a netlist's directives: where they are.

:attr:`Circuit.directives <circuitlab.netlist.circuit.Circuit.directives>` keeps the
analysis and option cards as text (written back verbatim for ngspice), without
their file and line; :func:`directive_origin` finds them in the netlist file (and
the files it includes) so that an error in a card names ``file:line``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

__all__ = ["directive_origin"]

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
