"""Reading a PCB bill of materials (CSV).

Format (header row required, column names case-insensitive, extra columns
ignored)::

    designator,value,tolerance,package
    R1,15k,1%,0603
    "C1,C2,C3",10n,5%,0603
    R7-R9,10k,1%,0603
    D1,1N4148,,SOD-323

* ``designator``: one designator, or several separated by commas, spaces or
  semicolons (quote the field when it contains commas), or a range
  ``R7-R9`` (same prefix, increasing numbers).
* ``value``: for R, C and L a number with an SI prefix, read as a parts list
  is, not as SPICE: prefixes are case-sensitive (``m`` milli, ``M`` mega,
  ``k``/``K`` kilo, ``u``/``µ`` micro, ``n``, ``p``, ``G``; ``MEG``/``meg``
  mega), so ``1M`` is 1 MΩ and ``1mΩ`` one milliohm; RKM codes (``4k7``,
  ``4M7``, ``2R2``, ``R47``, ``4n7``); an optional unit that must be the
  part's (``Ω``/``ohm``/``R`` for R, ``F`` for C, ``H`` for L: ``15nF`` on a
  resistor is an error, and so is a unit-less value of 1 F or more on a
  capacitor such as ``100k``).  A part number for D, U and X (``1N4148``,
  ``TL074``).
* ``tolerance``: ``1%``, ``±1 %``, ``+/-0.5%``; may be empty.
* ``package``: optional (``0603``...).

Every problem is a :class:`BomError` naming the file and line:
``bom.csv:7: R12: duplicate designator (first listed at line 3)``.
"""

from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from circuitlab.errors import DesignError, ValueParseError
from circuitlab.values import format_engineering

__all__ = ["BOM_PREFIXES", "BomError", "BomRow", "Bom", "read_bom", "expand_designators", "parse_bom_value",
           "parse_tolerance"]

REQUIRED_COLUMNS = ("designator", "value", "tolerance")
OPTIONAL_COLUMNS = ("package",)
_DESIGNATOR = re.compile(r"^([A-Za-z][A-Za-z_]*?)(\d+)$")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_.]*$")


class BomError(DesignError):
    """A bill of materials that cannot be read or does not match the design."""


@dataclass(frozen=True)
class BomRow:
    """One designator of the BOM (a multi-designator line gives one row per designator).

    Attributes
    ----------
    designator
        Upper-case designator (``R4``).
    value_text
        The value as written.
    value
        The number for R, C and L parts; ``None`` for part numbers.
    tolerance
        Relative tolerance (0.01 for 1 %), or ``None`` when the cell is empty.
    package
        Package code, or ``None``.
    line
        Line of the CSV file.
    """

    designator: str
    value_text: str
    value: float | None
    tolerance: float | None
    package: str | None
    line: int


@dataclass(frozen=True)
class Bom:
    """A bill of materials: rows in file order plus the file it came from."""

    rows: tuple[BomRow, ...]
    source: str

    def __iter__(self):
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


def expand_designators(text: str) -> list[str]:
    """``"R1,R2"``, ``"R1 R2"``, ``"R7-R9"`` -> ``["R1", "R2"]`` / ``["R7", "R8", "R9"]`` (upper case).

    Parameters
    ----------
    text
        The designator cell of a BOM row: names separated by commas,
        semicolons or spaces, and ``FIRST-LAST`` ranges of one prefix.

    Returns
    -------
    list of str

    Raises
    ------
    ValueParseError
        On an empty list, a malformed name or a backwards range.
    """
    names: list[str] = []
    for token in re.split(r"[,;\s]+", text.strip()):
        if not token:
            continue
        if "-" in token:
            first, _, last = token.partition("-")
            start, end = _DESIGNATOR.match(first), _DESIGNATOR.match(last)
            if not start or not end or start.group(1).upper() != end.group(1).upper():
                raise ValueParseError(f"cannot read range {token!r} (expected e.g. R7-R9)")
            low, high = int(start.group(2)), int(end.group(2))
            if high < low:
                raise ValueParseError(f"range {token!r} runs backwards")
            names += [f"{start.group(1).upper()}{n}" for n in range(low, high + 1)]
            continue
        if not _NAME.match(token):
            raise ValueParseError(f"cannot read designator {token!r}")
        names.append(token.upper())
    if not names:
        raise ValueParseError("empty designator")
    return names


#: SI prefixes of a parts list, case-sensitive (``m`` milli, ``M`` mega); ``meg`` in any case is mega too.
BOM_PREFIXES: dict[str, int] = {"p": -12, "n": -9, "u": -6, "µ": -6, "μ": -6, "m": -3, "": 0,
                                "k": 3, "K": 3, "M": 6, "MEG": 6, "G": 9, "T": 12}

#: what each element letter is (noun, with its article) and the units it accepts
_KINDS: dict[str, tuple[str, str, str]] = {
    "R": ("resistor", "a resistor", "Ω, ohm or R"),
    "C": ("capacitor", "a capacitor", "F"),
    "L": ("inductor", "an inductor", "H"),
}
_EXAMPLES = {"R": "15k, 4k7, 2R2, 1MΩ", "C": "10nF, 4n7, 10µF", "L": "10uH, 4u7, 1mH"}
_QUANTITY = {"R": "a resistance (Ω)", "C": "a capacitance (F)", "L": "an inductance (H)"}
_NUMBER_TEXT = r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_PREFIX_TEXT = r"(?:[Mm][Ee][Gg]|[pnuµμmkKMGT])"
_BOM_NUMBER = re.compile(rf"^({_NUMBER_TEXT})({_PREFIX_TEXT})?(.*)$")
# RKM (IEC 60062): the multiplier letter is the decimal point (4k7, 4M7, 2R2, R47, 4n7, 2u2)
_BOM_RKM = re.compile(r"^(\d*)([RpnuµμmkKMG])(\d+)(.*)$")


def _unit_letter(unit: str) -> str | None:
    """The element letter whose quantity ``unit`` names (``"F"`` -> ``"C"``), or ``None``."""
    if unit in ("\u03a9", "\u2126", "R") or unit.lower() in ("ohm", "ohms"):
        return "R"
    if unit in ("F", "f"):
        return "C"
    if unit in ("H", "h"):
        return "L"
    return None


def _si(number: str, prefix: str) -> float:
    exponent = BOM_PREFIXES["MEG" if prefix.upper() == "MEG" else prefix]
    mantissa, _, power = number.lower().partition("e")
    return float(f"{mantissa}e{int(power or 0) + exponent}")


def parse_bom_value(designator: str, text: str) -> float | None:
    """The number of an R/C/L value on a parts list; ``None`` for other parts.

    A BOM is not a SPICE netlist: prefixes are SI and case-sensitive (``m``
    milli, ``M`` mega, ``k``/``K`` kilo, ``u``/``µ`` micro, ``n``, ``p``,
    ``G``; ``MEG``/``meg`` is mega too), RKM codes put the multiplier where
    the decimal point goes (``4k7``, ``4M7``, ``2R2``, ``R47``, ``4n7``), and
    a unit, when written, must be the part's: ``Ω``/``ohm``/``R`` for a
    resistor, ``F`` for a capacitor, ``H`` for an inductor.

    Parameters
    ----------
    designator
        The part's designator; its first letter (R, C, L) decides the element
        type and so the unit a value may carry.
    text
        The value cell (spaces are ignored).

    Returns
    -------
    float or None
        The positive value in base units (Ω, F, H), or ``None`` for a part
        that is not R, C or L.

    Raises
    ------
    circuitlab.errors.ValueParseError
        When an R/C/L value is not a positive number, or carries the unit of
        another kind of part (``15nF`` for a resistor).

    Examples
    --------
    >>> parse_bom_value("R1", "1M"), parse_bom_value("R1", "2.2MΩ"), parse_bom_value("R1", "1mΩ")
    (1000000.0, 2200000.0, 0.001)
    >>> parse_bom_value("R1", "4k7"), parse_bom_value("R1", "2R2"), parse_bom_value("C1", "4n7")
    (4700.0, 2.2, 4.7e-09)
    >>> parse_bom_value("D1", "1N4148") is None
    True
    """
    letter = designator[:1].upper()
    if letter not in _KINDS:
        return None
    kind, a_kind, units = _KINDS[letter]
    cleaned = text.strip().replace(" ", "").replace("\u00a0", "")
    value: float | None = None
    unit = ""
    rkm = _BOM_RKM.match(cleaned)
    number = _BOM_NUMBER.match(cleaned)
    if rkm and (rkm.group(1) or rkm.group(2) == "R"):
        whole, marker, fraction, unit = rkm.groups()
        if marker == "R":
            if letter != "R":
                raise ValueParseError(f"{text!r} is an RKM resistor code (R marks ohms) but {designator} is "
                                      f"{a_kind}; write its value in {units} (e.g. 2.2u{units})")
            marker = ""
        value = _si(f"{whole or '0'}.{fraction}", marker)
    elif number:
        digits, prefix, unit = number.groups()
        value = _si(digits, prefix or "")
    if value is None or (unit and _unit_letter(unit) is None):
        raise ValueParseError(f"cannot read {text!r} as a {kind} value (expected e.g. {_EXAMPLES[letter]})")
    if unit and _unit_letter(unit) != letter:
        raise ValueParseError(f"{text!r} is {_QUANTITY[_unit_letter(unit)]} but {designator} is {a_kind} "
                              f"(its unit is {units})")
    if not (math.isfinite(value) and value > 0):
        raise ValueParseError(f"a {kind} value must be positive, got {text!r}")
    if letter != "R" and not unit and value >= 1:
        # 100k on a capacitor row is 100 kF: a resistor's value in the wrong row, not a part
        raise ValueParseError(f"{text!r} would be {format_engineering(value, units)} for {a_kind}; write the unit ({text.strip()}{units}) "
                              f"if that is meant, else a value like {_EXAMPLES[letter]}")
    return value


def parse_tolerance(text: Any) -> float:
    """``"1%"``, ``"±1 %"``, ``"+/-0.5%"`` -> relative tolerance (0.01); raises ValueParseError.

    Parameters
    ----------
    text
        The tolerance cell: a non-negative percentage with a ``%`` sign.

    Returns
    -------
    float
        The tolerance as a fraction.
    """
    if isinstance(text, bool) or not isinstance(text, str):
        raise ValueParseError(f'expected a percentage like "1%", got {type(text).__name__}')
    cleaned = text.strip().replace("±", "").replace("+/-", "").replace(" ", "")
    if not cleaned.endswith("%"):
        raise ValueParseError(f'expected a percentage like "1%", got "{text}"')
    try:
        value = float(cleaned[:-1])
    except ValueError:
        raise ValueParseError(f'cannot read "{text}" as a percentage') from None
    if not (math.isfinite(value) and value >= 0):
        raise ValueParseError(f'a tolerance must be >= 0 %, got "{text}"')
    return value / 100.0


def _tolerance(text: str) -> float | None:
    if not text.strip():
        return None
    return parse_tolerance(text)


def read_bom(path_or_text: str | Path, *, name: str | None = None) -> Bom:
    """Read a BOM CSV file (or CSV text containing a newline).

    Parameters
    ----------
    path_or_text
        File path, or CSV text.
    name
        Name used in error messages for text input.

    Returns
    -------
    Bom

    Raises
    ------
    BomError
        Missing header columns, unreadable designators, values or
        tolerances, duplicate designators, empty file.
    """
    if isinstance(path_or_text, Path) or "\n" not in str(path_or_text):
        path = Path(path_or_text)
        source = str(path)
        if not path.is_file():
            raise BomError("is a folder, not a BOM file" if path.is_dir() else "BOM file not found", source=source)
        raw = path.read_bytes()
        if b"\x00" in raw[:4096]:
            raise BomError("this is a binary file, not a CSV bill of materials", source=source)
        text = raw.decode("utf-8-sig", errors="replace")
    else:
        text, source = str(path_or_text), name or "<string>"
    lines = [line for line in text.splitlines()]
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    header_line = 0
    rows: list[BomRow] = []
    first_seen: dict[str, int] = {}
    for record in reader:
        line = reader.line_num
        if not record or all(not cell.strip() for cell in record) or record[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = [cell.strip().lower() for cell in record]
            header_line = line
            missing = [c for c in REQUIRED_COLUMNS if c not in header]
            if missing:
                raise BomError(f"missing column {missing[0]!r}: the header row must name "
                               f"{', '.join(REQUIRED_COLUMNS)} (and optionally package)", source=source, line=line)
            duplicated = [c for c in header if c and header.count(c) > 1]
            if duplicated:
                raise BomError(f"column {duplicated[0]!r} appears twice in the header", source=source, line=line)
            continue
        cells = {key: (record[i].strip() if i < len(record) else "") for i, key in enumerate(header)}
        designator_text = cells["designator"]
        try:
            designators = expand_designators(designator_text)
        except ValueParseError as error:
            raise BomError(error.message, source=source, line=line) from None
        value_text = cells["value"]
        tolerance_text = cells["tolerance"]
        package = cells.get("package") or None
        if not value_text:
            raise BomError("empty value", source=source, line=line, element=designators[0])
        try:
            tolerance = _tolerance(tolerance_text)
        except ValueParseError as error:
            raise BomError(error.message, source=source, line=line, element=designators[0]) from None
        for designator in designators:
            if designator in first_seen:
                raise BomError(f"duplicate designator (first listed at line {first_seen[designator]})",
                               source=source, line=line, element=designator)
            first_seen[designator] = line
            try:
                value = parse_bom_value(designator, value_text)
            except ValueParseError as error:
                raise BomError(error.message, source=source, line=line, element=designator) from None
            rows.append(BomRow(designator, value_text, value, tolerance, package, line))
    if header is None:
        raise BomError("the BOM is empty (expected a header row: designator,value,tolerance[,package])",
                       source=source, line=1 if lines else None)
    if not rows:
        raise BomError("the BOM has a header but no parts", source=source, line=header_line)
    return Bom(rows=tuple(rows), source=source)
