"""What a board designator is in the design, and the finding type of board validation.

A designator on a BOM or in a board netlist is one of:

* a part of the design (``R4``, ``D1``, ``X1``): itself;
* on a hierarchical board (``[board] channel_designators = "{ref}{channel:02}"``) a
  part inside a channel's subcircuit instance: ``R103`` is R1 of the third channel,
  the flattened ``X3.R1`` (:func:`channel_parts`);
* a package of ``[board]`` (``U1 = ["X1", "X2"]``): the op-amps its units hold;
  ``U1A``/``U1B`` name one unit;
* an off-design part classified in ``[board]`` (decoupling, connector, test point, other);
* something else: an element of the netlist that is not a board part (a source,
  the off-board sensor), or a part the design does not know.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.design.board import unit_letter
from circuitlab.design.model import Design
from circuitlab.netlist import registry

__all__ = ["Deviation", "Resolved", "resolve_designator", "channel_parts", "board_elements", "board_part_names"]


@dataclass(frozen=True)
class Deviation:
    """One finding of a board validation: a difference between the PCB and the design.

    Attributes
    ----------
    kind
        What differs (``"wrong-value"``, ``"missing"``, ``"swapped"``...; docs/pcb.md lists them).
    severity
        ``"info"``, ``"warning"`` or ``"fail"``.
    designators
        Design elements (or board designators) involved.
    message
        One sentence.
    nominal, actual
        The design's and the board's value (number or text), where there is one.
    unit
        Unit of ``nominal``/``actual``.
    check
        The design-rule check or spec target behind a check-level finding.
    line
        Line of the BOM or netlist the finding comes from, where there is one.
    """

    kind: str
    severity: str
    designators: tuple[str, ...]
    message: str
    nominal: float | str | None = None
    actual: float | str | None = None
    unit: str = ""
    check: str | None = None
    line: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the fields (non-finite numbers become ``None``)."""
        def clean(value: Any) -> Any:
            return None if isinstance(value, float) and not math.isfinite(value) else value

        return {"kind": self.kind, "severity": self.severity, "designators": list(self.designators),
                "message": self.message, "nominal": clean(self.nominal), "actual": clean(self.actual),
                "unit": self.unit, "check": self.check, "line": self.line}


@dataclass(frozen=True)
class Resolved:
    """What a board designator is: ``kind`` is ``"part"``, ``"package"``, ``"unit"``, ``"off-design"``,
    ``"off-board"``, ``"netlist-element"`` or ``"unknown"``.

    ``instances`` are the design elements it stands for (one for a part or a
    unit, the units' op-amps for a package); ``units`` their unit indexes in the
    package; ``detail`` the off-design class or the netlist element's kind.
    """

    kind: str
    instances: tuple[str, ...] = ()
    units: tuple[int, ...] = ()
    detail: str = ""


_LAST: list[tuple[Design, tuple[tuple[str, str], ...]]] = []  # the last design's map (one validation run)


def _channel_parts(design: Design) -> tuple[tuple[str, str], ...]:
    from circuitlab.design.channels import channels

    if design.board.channel_designators is None:
        return ()
    if _LAST and _LAST[0][0] is design:
        return _LAST[0][1]
    found = []
    flat = design.circuit.flatten(check=False)
    for position, channel in enumerate(channels(design), start=1):
        for element in flat.elements:
            if channel.owns(element.path) and "." in element.path and registry.is_board_part(element.element):
                ref = element.path.rpartition(".")[2]
                found.append((design.board.channel_designator(ref, position), element.path))
    _LAST[:] = [(design, tuple(found))]
    return tuple(found)


def channel_parts(design: Design) -> dict[str, str]:
    """Board designator -> flattened path of every part inside a channel (``{"R103": "X3.R1"}``).

    Empty unless ``[board] channel_designators`` is set; channel ``k`` is the k-th of
    :func:`circuitlab.design.channels.channels`.

    Parameters
    ----------
    design : Design
        The design.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> channel_parts(load_design("designs/slip_board_16"))["R101"]
    'X1.R1'
    """
    return dict(_channel_parts(design))


def board_elements(design: Design) -> dict[str, Any]:
    """Elements a board may carry by name: the top level, plus channel parts renamed to their path.

    Parameters
    ----------
    design : Design
        The design (values, tolerances and findings of a channel part are keyed by ``X3.R1``).

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> board_elements(load_design("designs/slip_board_16"))["X3.R1"].name
    'X3.R1'
    """
    elements = {e.name: e for e in design.circuit.elements}
    if design.board.channel_designators is not None:
        flat = design.circuit.flatten(check=False)
        for path in channel_parts(design).values():
            elements[path] = replace(flat.element(path).element, name=path)
    return elements


def board_part_names(design: Design) -> tuple[str, ...]:
    """Parts the BOM must list: :meth:`Design.board_parts`, channel instances replaced by their parts.

    Parameters
    ----------
    design : Design
        The design.

    Examples
    --------
    >>> from circuitlab.design import load_design
    >>> board_part_names(load_design("designs/slip_board_16"))[:2]
    ('X1.C1', 'X1.R1')
    """
    paths = tuple(channel_parts(design).values())
    if not paths:
        return design.board_parts()
    instances = {path.split(".")[0].upper() for path in paths}
    return tuple(n for n in design.board_parts() if n.upper() not in instances) + paths


def resolve_designator(design: Design, designator: str) -> Resolved:
    """What a board designator stands for in ``design`` (see the module docstring).

    Parameters
    ----------
    design
        The design; its ``[board]`` maps packages to op-amp units and classifies off-design parts.
    designator
        A BOM or board-netlist designator (``"R4"``, ``"U1"``, ``"U1B"``), any case.

    Returns
    -------
    Resolved
        ``kind="unknown"`` when neither the board nor the netlist has it.
    """
    name = designator.upper()
    inside = channel_parts(design).get(name)
    if inside is not None:
        return Resolved("part", (inside,), (0,))
    board_parts = {part.upper(): part for part in board_part_names(design)}
    if name in board_parts:
        return Resolved("part", (board_parts[name],), (0,))
    units = design.board.units
    if name in units:
        return Resolved("package", tuple(units[name]), tuple(range(len(units[name]))))
    for package, instances in units.items():
        if name.startswith(package) and len(name) == len(package) + 1:
            index = ord(name[-1]) - ord("A")
            if 0 <= index < len(instances):
                return Resolved("unit", (instances[index],), (index,))
            if 0 <= index < 26:
                return Resolved("off-design", detail=f"unused unit {unit_letter(index)} of {package}")
    kind = design.board.classify(name)
    if kind is not None:
        return Resolved("off-design", detail=kind)
    elements = {e.name.upper(): e for e in design.circuit.elements}
    if name in design.off_board:
        return Resolved("off-board", (elements[name].name,) if name in elements else ())
    if name in elements:
        return Resolved("netlist-element", (elements[name].name,), detail=elements[name].kind)
    return Resolved("unknown")
