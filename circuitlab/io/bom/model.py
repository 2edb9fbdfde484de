"""The bill-of-materials data: :class:`Bom` (rows in file order), :class:`BomRow`, designator lists."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import field

from circuitlab.budgets import limit, require
from circuitlab.data_classes import dataclass
from circuitlab.errors import DesignError, ValueParseError

__all__ = ["BomError", "BomRow", "BomIssue", "Bom", "expand_designators"]

_DESIGNATOR = re.compile(r"^([A-Za-z][A-Za-z_]*?)(\d+)$")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_.+]*$")


class BomError(DesignError):
    """A bill of materials that cannot be read (one line: ``bom.csv:7: R12: message``)."""


@dataclass(frozen=True)
class BomRow:
    """One designator of the BOM (a multi-designator line gives one row per designator).

    Attributes
    ----------
    designator
        Upper-case designator (``R4``, ``U1A``).
    value_text
        The value field as written.
    value
        The number (Ω, F, H) for R, C and L parts; ``None`` for part numbers
        and for parts whose value field gives none (``DNP``).
    tolerance
        Relative tolerance (0.01 for 1 %) from the tolerance column or the
        value field, or ``None`` when the BOM gives none.
    package
        Package code (``0603``; a footprint name is reduced to it), or ``None``.
    line
        Line of the file.
    populate
        ``False`` for a part marked not fitted (DNP column, ``DNP`` in the value).
    footprint
        The footprint or package text as written, or ``None``.
    voltage_v, power_w, dielectric
        Ratings written in the value field, or ``None``.
    part_number
        A supplier or manufacturer part number column (``LCSC Part #``, ``MPN``).
    value_error
        Why the value could not be read as an R/C/L value when the designator
        prefix left the kind open (``RV1``, ``LED1``); raised if the part turns
        out to be a resistor, capacitor or inductor of the design.
    """

    designator: str
    value_text: str
    value: float | None
    tolerance: float | None
    package: str | None
    line: int
    populate: bool = True
    footprint: str | None = None
    voltage_v: float | None = None
    power_w: float | None = None
    dielectric: str | None = None
    part_number: str | None = None
    value_error: str | None = None


@dataclass(frozen=True)
class BomIssue:
    """Something odd about the file that is not an error (a quantity that disagrees with its designators)."""

    line: int | None
    designators: tuple[str, ...]
    message: str


@dataclass(frozen=True)
class Bom:
    """A bill of materials: rows in file order plus the file it came from.

    Attributes
    ----------
    rows
        One :class:`BomRow` per designator.
    source
        File name (or ``<string>``).
    format
        ``"kicad"``, ``"jlcpcb"``, ``"altium"``, ``"generic"`` (CSV layouts) or
        ``"kicad-netlist"``.
    columns
        Role -> header name of the columns that were used.
    issues
        :class:`BomIssue` notes about the file.
    """

    rows: tuple[BomRow, ...]
    source: str
    format: str = "generic"
    columns: dict[str, str] = field(default_factory=dict)
    issues: tuple[BomIssue, ...] = ()

    def __iter__(self) -> Iterator[BomRow]:
        return iter(self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    def row(self, designator: str) -> BomRow | None:
        """The row of ``designator`` (case-insensitive), or ``None`` when the BOM does not list it."""
        for row in self.rows:
            if row.designator == designator.upper():
                return row
        return None

    @property
    def designators(self) -> tuple[str, ...]:
        """Upper-case designators of the rows, in file order (ranges already expanded)."""
        return tuple(row.designator for row in self.rows)


def _range(token: str, first: str, last: str, already: int) -> list[str]:
    start = _DESIGNATOR.match(first)
    end = _DESIGNATOR.match(last) or (re.fullmatch(r"\d+", last) and start and _DESIGNATOR.match(start.group(1) + last))
    if not start or not end or start.group(1).upper() != end.group(1).upper():
        raise ValueParseError(f"cannot read range {token[:40]!r} (expected e.g. R7-R9)")
    low, high = int(start.group(2)), int(end.group(2))
    if high < low:
        raise ValueParseError(f"range {token[:40]!r} runs backwards")
    # counted before the list is built: R7-R999999999 is refused, not allocated
    require("elements", already + high - low + 1, f"the designator range {token[:40]}")
    return [f"{start.group(1).upper()}{n}" for n in range(low, high + 1)]


def expand_designators(text: str, *, already: int = 0) -> list[str]:
    """The designators of a BOM cell, upper case: lists separated by commas, semicolons or spaces, and ranges.

    Parameters
    ----------
    text
        The designator cell of a BOM row; a range ``FIRST-LAST`` keeps one prefix.
    already
        Designators read so far (the ``elements`` budget counts them all).

    Raises
    ------
    ValueParseError
        On an empty list, a malformed name or a backwards range.
    circuitlab.budgets.BudgetError
        When the ranges would list more designators than the ``elements`` budget.

    Examples
    --------
    >>> expand_designators("R1, r2 R7-9"), expand_designators("C10-C12")
    (['R1', 'R2', 'R7', 'R8', 'R9'], ['C10', 'C11', 'C12'])
    """
    names: list[str] = []
    for token in re.split(r"[,;\s]+", text.strip()):
        if not token:
            continue
        if "-" in token or "\u2013" in token:
            first, _, last = token.replace("\u2013", "-").partition("-")
            names += _range(token, first, last, already + len(names))
            continue
        if not _NAME.match(token) or len(token) > 64:
            raise ValueParseError(f"cannot read designator {token[:40]!r}")
        names.append(token.upper())
    if not names:
        raise ValueParseError("empty designator")
    if already + len(names) > limit("elements"):
        require("elements", already + len(names), "the BOM's designators")
    return names
