"""``[board]`` of design.toml: how the PCB's parts map onto the design's netlist.

The netlist has one instance per op-amp (``X1``, ``X2``); the board has packages (one quad TL074
``U1`` holds both) and parts the netlist does not need (decoupling, connectors, test points), which
``circuitlab validate`` then classifies instead of calling them extra.  The keys are in
designs/README.md, "[board]"; the pin map of each unit comes from :mod:`circuitlab.models.pinouts`.
"""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Mapping
from dataclasses import field, replace
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError
from circuitlab.io.bom import expand_designators, parse_bom_value
from circuitlab.models.pinouts import pinout_of
from circuitlab.tolerance_text import parse_tolerance
from circuitlab.netlist import registry

__all__ = ["Board", "OFF_DESIGN_CLASSES", "DEFAULT_TOLERANCES", "board_section", "unit_letter"]

#: keys of [board] that list off-design parts, and what the report calls them
OFF_DESIGN_CLASSES = {"decoupling": "decoupling capacitor", "connectors": "connector",
                      "test_points": "test point", "other": "other board part"}
#: tolerance assumed for a part when neither the BOM nor the design gives one: the widest common grade
#: of generic thick-film resistors (5 %), ceramic capacitors (10 %) and chip inductors (20 %)
DEFAULT_TOLERANCES = {"R": 0.05, "C": 0.10, "L": 0.20}
_KEYS = ("bom", "netlist", "substitutes", "default_tolerance", "channel_designators", *OFF_DESIGN_CLASSES)
_TEMPLATE_FIELD = re.compile(r"\{(ref|channel)(?::0?(\d))?\}")
_DESIGNATOR_KEY = re.compile(r"^[A-Za-z][A-Za-z_]*\d+$")


def unit_letter(index: int) -> str:
    """KiCad's unit suffix of a multi-unit part.

    Parameters
    ----------
    index
        Unit index, from 0.

    Returns
    -------
    str
        The unit letter.

    Examples
    --------
    >>> unit_letter(0), unit_letter(3)
    ('A', 'D')
    """
    return chr(ord("A") + index)


@dataclass(frozen=True)
class Board:
    """The ``[board]`` table (empty when design.toml has none).

    Attributes
    ----------
    units
        Board part -> design op-amp instances held by its units, in unit order
        (``{"U1": ("X1", "X2")}``).
    off_design
        Class (``decoupling``, ``connectors``, ``test_points``, ``other``) ->
        designator patterns (globs, ranges expanded).
    substitutes
        Element -> values (base units) the BOM may carry instead of the design's.
    default_tolerance
        Letter -> tolerance assumed when neither BOM nor design gives one.
    bom, netlist
        The board's BOM and KiCad netlist files, or ``None``.
    """

    units: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    off_design: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    substitutes: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    default_tolerance: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_TOLERANCES))
    bom: Path | None = None
    netlist: Path | None = None
    channel_designators: str | None = None

    def channel_designator(self, ref: str, channel: int) -> str | None:
        """The board designator of part ``ref`` (``R1``) of channel ``channel`` (1, 2, ...), or ``None``.

        ``channel_designators = "{ref}{channel:02}"`` is KiCad's hierarchical
        annotation by sheet: R1 of the third channel is ``R103``.

        Examples
        --------
        >>> Board(channel_designators="{ref}{channel:02}").channel_designator("R1", 3)
        'R103'
        """
        if self.channel_designators is None:
            return None

        def field_text(match: re.Match) -> str:
            if match.group(1) == "ref":
                return ref.upper()
            return str(channel).zfill(int(match.group(2) or 0))

        return _TEMPLATE_FIELD.sub(field_text, self.channel_designators).upper()

    def holder_of(self, instance: str) -> tuple[str, int] | None:
        """``("U1", 1)`` for ``X2`` when ``U1 = ["X1", "X2"]``, else ``None``."""
        for part, instances in self.units.items():
            for index, name in enumerate(instances):
                if name.upper() == instance.upper():
                    return part, index
        return None

    def classify(self, designator: str) -> str | None:
        """The off-design class of a BOM designator (``"decoupling"``...), or ``None``."""
        for kind, patterns in self.off_design.items():
            if any(fnmatch.fnmatchcase(designator.upper(), pattern) for pattern in patterns):
                return kind
        return None


def _strings(ctx: Any, key: str, value: Any) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(item, str) and item.strip() for item in value):
        raise ctx.error(f"[board].{key}", "expected a list of designators", table="board", key=key)
    return [item.strip() for item in value]


def _patterns(ctx: Any, key: str, value: Any) -> tuple[str, ...]:
    patterns: list[str] = []
    for item in _strings(ctx, key, value):
        if any(character in item for character in "*?["):
            patterns.append(item.upper())
            continue
        try:
            patterns += expand_designators(item, already=len(patterns))
        except CircuitlabError as error:
            raise ctx.error(f"[board].{key}", error.message, table="board", key=key) from None
    return tuple(patterns)


def _path(ctx: Any, key: str, value: Any) -> Path:
    if not isinstance(value, str) or not value.strip():
        raise ctx.error(f"[board].{key}", "expected a file name inside the design folder", table="board", key=key)
    folder = Path(ctx.path).parent.resolve()
    path = (folder / value).resolve()
    if folder not in path.parents:
        raise ctx.error(f"[board].{key}", f"{value!r} is outside the design folder", table="board", key=key)
    # existence is checked when validate reads it: a copy of design.toml alone still loads
    try:  # shorter in messages: relative to the working folder when inside it
        return path.relative_to(Path.cwd().resolve())
    except ValueError:
        return path


def board_section(ctx: Any, data: Any, opamp_parts: Mapping[str, str] | None = None) -> Board:
    """Validate ``[board]`` (``ctx`` is the schema's reading context: ``path``, ``circuit``, ``error``).

    Parameters
    ----------
    ctx
        :class:`circuitlab.design.schema` context (file, circuit, located errors).
    data
        The table, or ``None``.
    opamp_parts
        ``[parts.opamps]``: instance -> part number, to check the units of one
        package against its pinout.

    Raises
    ------
    circuitlab.errors.DesignError
        One line naming design.toml, the line and the key.
    """
    if data is None:
        return Board()
    if not isinstance(data, dict):
        raise ctx.error("[board]", "expected a table")
    circuit = ctx.circuit
    opamps = {e.name.upper(): e for e in circuit.elements if registry.is_opamp(e)}
    if circuit.subcircuits and "channel_designators" in data:
        # a hierarchical board's packages hold op-amps inside the channels, by flattened path (X3.X1)
        opamps.update({f.path.upper(): replace(f.element, name=f.path)
                       for f in circuit.flatten(check=False).opamps() if "." in f.path})
    elements = {e.name.upper(): e for e in circuit.elements}
    template = None
    units: dict[str, tuple[str, ...]] = {}
    off_design: dict[str, tuple[str, ...]] = {}
    substitutes: dict[str, tuple[float, ...]] = {}
    defaults = dict(DEFAULT_TOLERANCES)
    held: dict[str, str] = {}
    paths: dict[str, Path] = {}
    for key, value in data.items():
        where = f"[board].{key}"
        if key in OFF_DESIGN_CLASSES:
            off_design[key] = _patterns(ctx, key, value)
        elif key in ("bom", "netlist"):
            paths[key] = _path(ctx, key, value)
        elif key == "channel_designators":
            fields = {m.group(1) for m in _TEMPLATE_FIELD.finditer(value)} if isinstance(value, str) else set()
            leftover = _TEMPLATE_FIELD.sub("", value) if isinstance(value, str) else ""
            if fields != {"ref", "channel"} or "{" in leftover or "}" in leftover:
                raise ctx.error(where, 'expected a template with {ref} and {channel} (e.g. "{ref}{channel:02}": '
                                f"R1 of channel 3 is R103), got {value!r}", table="board", key=key)
            template = value
        elif key == "substitutes":
            if not isinstance(value, dict):
                raise ctx.error(where, "expected a table: element = [values]", table="board", key=key)
            for name, allowed in value.items():
                element = elements.get(name.upper())
                if element is None or not registry.is_passive(element):
                    raise ctx.error(f"[board.substitutes].{name}", f"{name!r} is not a resistor, capacitor or "
                                    "inductor of the netlist", table="board", key=key)
                numbers = []
                for text in _strings(ctx, key, allowed):
                    try:
                        numbers.append(parse_bom_value(element.name, text))
                    except CircuitlabError as error:
                        raise ctx.error(f"[board.substitutes].{name}", error.message, table="board",
                                        key=key) from None
                substitutes[element.name] = tuple(numbers)  # type: ignore[arg-type]
        elif key == "default_tolerance":
            if not isinstance(value, dict):
                raise ctx.error(where, 'expected a table: R = "5%", C = "10%", L = "20%"', table="board", key=key)
            for letter, text in value.items():
                if letter.upper() not in DEFAULT_TOLERANCES:
                    raise ctx.error(f"[board.default_tolerance].{letter}", "expected R, C or L", table="board",
                                    key=key)
                try:
                    defaults[letter.upper()] = parse_tolerance(text)
                except CircuitlabError as error:
                    raise ctx.error(f"[board.default_tolerance].{letter}", error.message, table="board",
                                    key=key) from None
        elif _DESIGNATOR_KEY.match(key):
            names = _strings(ctx, key, value)
            for name in names:
                if name.upper() not in opamps:
                    known = ", ".join(opamps) or "none"
                    raise ctx.error(where, f"{name!r} is not an op-amp instance of the netlist (op-amps: {known})",
                                    table="board", key=key)
                if name.upper() in held:
                    raise ctx.error(where, f"{name} is already a unit of {held[name.upper()]}", table="board", key=key)
                held[name.upper()] = key.upper()
            models = {opamps[n.upper()].model.upper() for n in names}
            if len(models) > 1:
                raise ctx.error(where, f"one package holds one part, but {', '.join(names)} are "
                                f"{' and '.join(sorted(models))}", table="board", key=key)
            part = (opamp_parts or {}).get(opamps[names[0].upper()].name) or opamps[names[0].upper()].model
            pinout = pinout_of(part)
            if pinout is not None and len(names) > len(pinout.units):
                raise ctx.error(where, f"a {part} has {len(pinout.units)} unit{'s' if len(pinout.units) > 1 else ''}, "
                                f"not {len(names)}", table="board", key=key)
            if key.upper() in elements:
                raise ctx.error(where, f"{key} is also an element of the netlist; name the package otherwise",
                                table="board", key=key)
            units[key.upper()] = tuple(opamps[n.upper()].name for n in names)
        else:
            raise ctx.error(where, f"unknown key (allowed: {', '.join(_KEYS)}, or a package designator such as "
                            'U1 = ["X1", "X2"])', table="board", key=key)
    return Board(units=units, off_design=off_design, substitutes=substitutes, default_tolerance=defaults,
                 bom=paths.get("bom"), netlist=paths.get("netlist"), channel_designators=template)
