"""The search space of a design: which parts are free, tied or fixed, their series and ranges.

:func:`search_space` checks the names against the design (resistors and capacitors of the
top-level netlist, off-board parts never free) and builds one :class:`Variable` per free part
with the parts tied to it; :func:`design_explore_options` reads the same choices from a
design's ``[explore]`` table.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist import registry

__all__ = ["DEFAULT_RANGES", "DEFAULT_SERIES", "COMMON_SERIES", "EXPLORE_KEYS", "Variable", "SearchSpace",
           "search_space", "design_explore_options"]

#: default search ranges by part letter: resistors 1 kΩ–1 MΩ (below, op-amp outputs are loaded;
#: above, bias currents, leakage and noise grow), capacitors 1 nF–1 µF (below, op-amp input and board
#: capacitance of a few pF matter; above, C0G/film parts are large and X7R loses capacitance with bias)
DEFAULT_RANGES: dict[str, tuple[float, float]] = {"R": (1e3, 1e6), "C": (1e-9, 1e-6)}
#: default series by part letter when the design's ``[series]`` does not name one
DEFAULT_SERIES: dict[str, str] = {"R": "E24", "C": "E12"}
#: series whose values count as common (no ``uncommon`` penalty)
COMMON_SERIES: dict[str, str] = {"R": "E12", "C": "E6"}

# ------------------------------------------------------------------ the space
@dataclass(frozen=True)
class Variable:
    """One searched value and the parts that take it.

    Attributes
    ----------
    parts
        Element names sharing the value (the first is free, the others tied to it).
    letter
        ``"R"`` or ``"C"``.
    series
        E-series searched.
    value_range
        ``(low, high)`` searched, Ω or F.
    values
        The series values in the range, ascending.
    """

    parts: tuple[str, ...]
    letter: str
    series: str
    value_range: tuple[float, float]
    values: tuple[float, ...]

    @property
    def name(self) -> str:
        """The free part's name."""
        return self.parts[0]


@dataclass(frozen=True)
class SearchSpace:
    """Free, tied and fixed parts of a design (see :func:`search_space`).

    Attributes
    ----------
    variables
        One per free part (with the parts tied to it).
    fixed
        Parts named fixed explicitly (every other part is fixed too).
    """

    variables: tuple[Variable, ...]
    fixed: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        """Number of value combinations."""
        return int(np.prod([len(v.values) for v in self.variables], dtype=float))

    @property
    def shape(self) -> tuple[int, ...]:
        """Grid shape, one axis per variable."""
        return tuple(len(v.values) for v in self.variables)

    def describe(self) -> list[str]:
        """One line per variable."""
        from circuitlab.values import format_engineering

        unit = {"R": "Ω", "C": "F"}
        return [f"{'='.join(v.parts)}: {v.series} {format_engineering(v.value_range[0], unit[v.letter], digits=3)}"
                f" .. {format_engineering(v.value_range[1], unit[v.letter], digits=3)} ({len(v.values)} values)"
                for v in self.variables]


def _names(items: Iterable[str] | str | None) -> list[str]:
    if items is None:
        return []
    if isinstance(items, str):
        items = items.split(",")
    return [str(item).strip() for item in items if str(item).strip()]


def search_space(
    design: Any,
    *,
    free: Iterable[str] | str,
    fixed: Iterable[str] | str | None = None,
    tie: Mapping[str, Sequence[str] | str] | Iterable[str] | str | None = None,
    series: Mapping[str, str] | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
) -> SearchSpace:
    """The search space of a design: which parts are free, tied and fixed.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`.
    free
        Names of the free parts (resistors and capacitors of the top-level
        netlist): ``["R2", "R3", "C2"]`` or ``"R2,R3,C2"``.
    fixed
        Parts that must keep their value (every part not free or tied does;
        naming one both free and fixed is an error).
    tie
        Groups sharing one value: ``["C2=C3"]``, ``"C2=C3,R5=R6"`` or
        ``{"C2": ["C3"]}``; one member of each group must be free.
    series
        E-series by part name or letter (``{"R": "E24", "C": "E6", "R2": "E96"}``);
        default the design's ``[series]``, else R E24 and C E12.
    ranges
        ``(low, high)`` by part name or letter; default :data:`DEFAULT_RANGES`.
    """
    from circuitlab.explore._common import _check_range, _check_series
    from circuitlab.values import series_values

    elements = {e.name.upper(): e for e in design.circuit.elements}
    free_names = [n.upper() for n in _names(free)]
    fixed_names = [n.upper() for n in _names(fixed)]
    if not free_names:
        raise AnalysisError("name at least one free part (e.g. free=['R2', 'R3'])")
    groups: list[list[str]] = []
    if isinstance(tie, Mapping):
        groups = [[str(k).upper(), *(n.upper() for n in _names(v))] for k, v in tie.items()]
    else:
        for item in _names(tie):
            members = [m.strip().upper() for m in item.split("=") if m.strip()]
            if len(members) < 2:
                raise AnalysisError(f"a tie is PART=PART[=PART...], got {item!r}")
            groups.append(members)
    for name in {*free_names, *fixed_names, *(m for g in groups for m in g)}:
        element = elements.get(name)
        if element is None:
            known = ", ".join(e.name for e in design.circuit.elements if registry.is_a(e, registry.RESISTOR, registry.CAPACITOR))
            raise AnalysisError(f"no part {name} in {design.name} (resistors and capacitors: {known})")
        if not registry.is_a(element, registry.RESISTOR, registry.CAPACITOR):
            raise AnalysisError(f"{name} is not a resistor or capacitor: only R and C values are searched")
    for name in free_names:
        if name in fixed_names:
            raise AnalysisError(f"{name} is named both free and fixed")
        if name in design.off_board:
            raise AnalysisError(f"{name} is off-board ([parts] off_board or the sensor): its value is not a "
                                "choice; name it fixed")
    variables: list[Variable] = []
    tied_seen: set[str] = set()
    for name in dict.fromkeys(free_names):
        if name in tied_seen:
            continue
        group = next((g for g in groups if name in g), [name])
        members = [name] + [m for m in group if m != name]
        for member in members[1:]:
            if member in fixed_names:
                raise AnalysisError(f"{member} is tied to the free {name} but named fixed")
            if registry.category(elements[member]) != registry.category(elements[name]):
                raise AnalysisError(f"cannot tie {name} and {member}: different kinds of part")
        tied_seen.update(members)
        letter = elements[name].letter
        chosen = None
        for key in (name, letter):
            if series is not None and key in {k.upper(): v for k, v in series.items()}:
                chosen = {k.upper(): v for k, v in series.items()}[key]
                break
        chosen = _check_series(chosen or design.series_of(name) or DEFAULT_SERIES[letter])
        upper_ranges = {k.upper(): v for k, v in (ranges or {}).items()}
        value_range = _check_range(upper_ranges.get(name, upper_ranges.get(letter, DEFAULT_RANGES[letter])),
                                   f"range of {name}", "Ω" if letter == "R" else "F")
        values = tuple(series_values(chosen, *value_range))
        if not values:
            raise AnalysisError(f"no {chosen} value for {name} in {value_range[0]:g}-{value_range[1]:g}")
        variables.append(Variable(tuple(members), letter, chosen, value_range, values))
    for group in groups:
        if not any(m in tied_seen for m in group):
            raise AnalysisError(f"tie {'='.join(group)}: none of its parts is free")
    return SearchSpace(tuple(variables), tuple(fixed_names))


EXPLORE_KEYS = ("free", "fixed", "tie", "series", "ranges", "weights", "mc_samples", "seed", "shortlist")


def design_explore_options(design: Any) -> dict[str, Any]:
    """The ``[explore]`` table of a design's ``design.toml`` as :func:`explore_design` keywords.

    ``free``/``fixed`` are lists (or comma-separated strings) of parts, ``tie`` a
    list of ``"C2=C3"`` strings, ``series`` and ``weights`` tables, ``ranges`` a
    table of ``"LOW:HIGH"`` strings (SPICE numbers) or ``[low, high]`` arrays,
    ``mc_samples``, ``seed`` and ``shortlist`` integers (the defaults of
    ``circuitlab explore design``; :func:`explore_design` takes its own
    keywords for these).  Empty when the table is absent.

    Parameters
    ----------
    design
        A :class:`circuitlab.design.Design`; its ``design.toml`` is read again
        for the table (the design schema only admits the section's name).

    Returns
    -------
    dict
        Keywords of :func:`explore_design` (and ``mc_samples``, ``seed``, ``shortlist``).

    Raises
    ------
    circuitlab.errors.DesignError
        An unknown key or a value of the wrong type, located at ``[explore].KEY``.

    Examples
    --------
    An ``[explore]`` table::

        [explore]
        free = ["R2", "R3", "C2"]
        tie = ["C2=C3"]
        series = { R = "E24", C = "E6" }
        ranges = { C = "1n:100n" }
    """
    import tomllib

    from circuitlab.errors import DesignError
    from circuitlab.values import try_parse_value

    source = str(design.source)
    table = tomllib.loads(Path(design.source).read_text(encoding="utf-8")).get("explore")
    if table is None:
        return {}

    def fail(key: str, message: str) -> DesignError:
        return DesignError(message, source=source, element=f"[explore].{key}")

    if not isinstance(table, dict):
        raise fail("", "[explore] must be a table")
    unknown = [key for key in table if key not in EXPLORE_KEYS]
    if unknown:
        raise fail(unknown[0], f"unknown key (allowed: {', '.join(EXPLORE_KEYS)})")
    options: dict[str, Any] = {}
    for key in ("free", "fixed", "tie"):
        if key in table:
            value = table[key]
            if isinstance(value, str):
                value = [value]
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                raise fail(key, "must be a list of part names (strings)")
            options[key] = value
    for key in ("series", "weights"):
        if key in table:
            if not isinstance(table[key], dict):
                raise fail(key, "must be a table")
            options[key] = dict(table[key])
    if "ranges" in table:
        if not isinstance(table["ranges"], dict):
            raise fail("ranges", "must be a table of \"LOW:HIGH\" strings or [low, high] arrays")
        ranges = {}
        for name, value in table["ranges"].items():
            parts = value.split(":") if isinstance(value, str) else value
            numbers = [try_parse_value(str(v)) for v in parts] if isinstance(parts, list) else []
            if len(numbers) != 2 or any(v is None for v in numbers):
                raise fail(f"ranges.{name}", f"expected \"LOW:HIGH\" or [low, high], got {value!r}")
            ranges[name] = (float(numbers[0]), float(numbers[1]))
        options["ranges"] = ranges
    for key in ("mc_samples", "seed", "shortlist"):
        if key in table:
            if not isinstance(table[key], int) or isinstance(table[key], bool):
                raise fail(key, "must be an integer")
            options[key] = table[key]
    return options
