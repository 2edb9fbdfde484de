"""Reading a BOM file: CSV layouts (KiCad, JLCPCB/PCBWay, Altium, generic) and KiCad netlists.

:func:`read_bom` finds the header row (KiCad's legacy exports put a few lines
of preamble first), gives each column a role (:mod:`.columns`), splits
designator lists and ranges, and reads each value field (:mod:`.values`).
A KiCad netlist (``kicad-cli sch export netlist``, S-expression or XML) is a
BOM too: its components carry value, footprint and DNP.

Every problem is a :class:`~circuitlab.io.bom.model.BomError` naming the file
and line: ``bom.csv:7: R12: duplicate designator (first listed at line 3)``.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping
from pathlib import Path

from circuitlab.errors import CircuitlabError, ValueParseError
from circuitlab.io.bom.columns import REQUIRED_ROLES, detect_format, map_columns, normalize_header
from circuitlab.io.bom.footprints import normalize_package
from circuitlab.io.bom.model import Bom, BomError, BomIssue, BomRow, expand_designators
from circuitlab.io.bom.source import is_path, read_board_text
from circuitlab.io.bom.values import ValueField, is_not_fitted, parse_value_field
from circuitlab.tolerance_text import parse_tolerance

__all__ = ["read_bom", "HEADER_SEARCH_ROWS"]

#: rows searched for the header (a KiCad legacy export has a few lines of preamble)
HEADER_SEARCH_ROWS = 50
_TRUE = {"dnp", "dnf", "x", "yes", "y", "true", "1", "nf", "excluded", "exclude"}
_FALSE_POPULATE = {"no", "n", "false", "0", "dnp", "dnf", "nf", "not fitted"}


def _delimiter(text: str) -> str:
    """``,`` unless the first non-empty line has more ``;`` or tabs (European spreadsheets, TSV)."""
    first = next((line for line in text.splitlines()[:HEADER_SEARCH_ROWS] if line.strip()), "")
    counts = {d: first.count(d) for d in (",", ";", "\t")}
    return max(counts, key=lambda d: (counts[d], d == ","))


def read_bom(path_or_text: str | Path, *, name: str | None = None,
             columns: Mapping[str, str] | None = None) -> Bom:
    """Read a BOM: a CSV file of any of the known layouts, or a KiCad netlist.

    Parameters
    ----------
    path_or_text, name
        File path, or the file's text (any string containing a newline) named ``name`` in messages.
    columns
        Role -> header name, overriding the automatic roles (:func:`circuitlab.io.bom.columns.parse_column_mapping`).

    Raises
    ------
    BomError
        Not a small regular text file; no header, missing columns, unreadable designators, values or
        tolerances, duplicate designators, or no parts.

    Examples
    --------
    >>> bom = read_bom("Reference,Value,Footprint\\nR1,10k,Resistor_SMD:R_0603_1608Metric\\n")
    >>> bom.format, bom.rows[0].designator, bom.rows[0].value, bom.rows[0].package
    ('kicad', 'R1', 10000.0, '0603')
    """
    if is_path(path_or_text):
        source = str(path_or_text)
        text = read_board_text(source, what="BOM", error=BomError)
    else:
        text, source = str(path_or_text), name or "<string>"
    return _bom_from_text(text, source=source, columns=columns)


def _bom_from_text(text: str, *, source: str, columns: Mapping[str, str] | None = None) -> Bom:
    """:func:`read_bom` on text already read (``source`` names it in messages)."""
    head = text.lstrip()[:64].lower()
    if head.startswith("(export") or head.startswith("<?xml") or head.startswith("<export"):
        from circuitlab.io.kicad_netlist import bom_from_netlist, parse_kicad_netlist

        return bom_from_netlist(parse_kicad_netlist(text, source=source))
    reader = csv.reader(io.StringIO(text), delimiter=_delimiter(text))
    try:
        return _read_csv(reader, source, columns or {})
    except csv.Error as error:
        message = str(error)
        if "field larger than field limit" in message:
            message = f"a field is longer than {csv.field_size_limit():,} characters: not a bill of materials"
        raise BomError(f"cannot read the CSV: {message}", source=source, line=reader.line_num or None) from None


def _cells(record: list[str], roles: Mapping[str, int]) -> dict[str, str]:
    return {role: (record[index].strip() if index < len(record) else "") for role, index in roles.items()}


def _find_header(records, source: str, columns: Mapping[str, str]):
    """The header row and its roles (``None, seen`` when no row within :data:`HEADER_SEARCH_ROWS` has a
    reference column; ``seen`` counts the non-empty rows)."""
    seen = 0
    for record in records:
        if not record or all(not cell.strip() for cell in record) or record[0].lstrip().startswith("#"):
            continue
        seen += 1
        try:
            roles = map_columns(record, columns)
        except ValueParseError as error:
            named = {normalize_header(cell) for cell in record}
            if "reference" in columns and normalize_header(columns["reference"]) in named:
                # the header row --columns points at, missing another named column
                raise BomError(error.message, source=source, line=records.line_num) from None
            roles = {}
        if "reference" in roles:
            return record, roles
        if seen >= HEADER_SEARCH_ROWS:
            break
    return None, seen


def _read_csv(reader, source: str, columns: Mapping[str, str]) -> Bom:
    header, roles = _find_header(reader, source, columns)
    line = reader.line_num
    if header is None:
        if roles == 0:
            raise BomError("the BOM is empty (expected a header row naming Reference or Designator and Value)",
                           source=source, line=1)
        named = f" (--columns names {columns['reference']!r})" if "reference" in columns else ""
        raise BomError("no header row names a reference column (Reference, Designator, Ref...) in the first "
                       f"{HEADER_SEARCH_ROWS} rows{named}; name it with --columns reference=HEADER,value=HEADER",
                       source=source, line=1)
    header_line = line
    try:
        map_columns(header, columns)
    except ValueParseError as error:
        raise BomError(error.message, source=source, line=header_line) from None
    missing = [role for role in REQUIRED_ROLES if role not in roles]
    if missing:
        raise BomError(f"missing column {missing[0]!r}: a BOM needs a reference column and a value column "
                       "(Value or Comment; name another with --columns value=HEADER)", source=source, line=header_line)
    used = {role: header[index].strip() for role, index in roles.items()}
    rows: list[BomRow] = []
    issues: list[BomIssue] = []
    first_seen: dict[str, int] = {}
    for record in reader:
        line = reader.line_num
        if not record or all(not cell.strip() for cell in record) or record[0].lstrip().startswith("#"):
            continue
        cells = _cells(record, roles)
        if not cells["reference"]:
            issues.append(BomIssue(line, (), "a row without a designator is ignored"))
            continue
        try:
            designators = expand_designators(cells["reference"], already=len(rows))
        except CircuitlabError as error:
            raise BomError(error.message, source=source, line=line) from None
        populate = _populated(cells)
        tolerance = _tolerance(cells.get("tolerance", ""), source, line, designators[0])
        footprint = cells.get("package") or None
        quantity = cells.get("quantity", "")
        if quantity and quantity.isdigit() and int(quantity) != len(designators):
            issues.append(BomIssue(line, tuple(designators), f"quantity {quantity} but {len(designators)} "
                                   f"designator{'s' if len(designators) != 1 else ''}"))
        fields: dict[str, ValueField | str] = {}
        for designator in designators:
            if designator in first_seen:
                raise BomError(f"duplicate designator (first listed at line {first_seen[designator]})",
                               source=source, line=line, element=designator)
            first_seen[designator] = line
            rows.append(_row(designator, cells["value"], tolerance, footprint, populate, cells.get("part_number"),
                             line, source, fields))
    if not rows:
        raise BomError("the BOM has a header but no parts", source=source, line=header_line)
    return Bom(rows=tuple(rows), source=source, format=detect_format(header), columns=used, issues=tuple(issues))


def _populated(cells: Mapping[str, str]) -> bool:
    dnp = cells.get("dnp", "").strip().lower()
    if dnp and (dnp in _TRUE or is_not_fitted(dnp)):
        return False
    populate = cells.get("populate", "").strip().lower()
    return not (populate and populate in _FALSE_POPULATE)


def _tolerance(text: str, source: str, line: int, designator: str) -> float | None:
    if not text.strip() or text.strip() in ("~", "-"):
        return None
    try:
        return parse_tolerance(text)
    except ValueParseError as error:
        raise BomError(error.message, source=source, line=line, element=designator) from None


def _row(designator: str, value_text: str, tolerance: float | None, footprint: str | None, populate: bool,
         part_number: str | None, line: int, source: str, cache: dict) -> BomRow:
    """One designator's row; a value field is read once per element letter of a multi-designator line."""
    prefix = _prefix(designator)
    letter = designator[:1]
    key = (letter, len(prefix) == 1)
    value_error = None
    if key not in cache:
        try:
            cache[key] = parse_value_field(designator, value_text)
        except ValueParseError as error:
            if len(prefix) == 1:  # R12, C3, L1: the value must be this kind's
                if not value_text.strip():
                    raise BomError("empty value", source=source, line=line, element=designator) from None
                raise BomError(error.message, source=source, line=line, element=designator) from None
            # RV1, LED1, CN2: the design decides the kind; keep the reason for then
            cache[key] = error.message
    field = cache[key]
    if isinstance(field, str):
        value_error, field = field, ValueField(text=value_text, value_text=value_text.strip(),
                                               populate=not is_not_fitted(value_text))
    if len(prefix) == 1 and letter in "RCL" and field.value is None and populate and field.populate:
        raise BomError("empty value", source=source, line=line, element=designator)
    package = normalize_package(footprint) if footprint else field.package
    return BomRow(designator=designator, value_text=value_text, value=field.value,
                  tolerance=tolerance if tolerance is not None else field.tolerance, package=package, line=line,
                  populate=populate and field.populate, footprint=footprint, voltage_v=field.voltage_v,
                  power_w=field.power_w, dielectric=field.dielectric, part_number=part_number or None,
                  value_error=value_error)


def _prefix(designator: str) -> str:
    """The letters before the number: ``RV`` of ``RV1``, ``U`` of ``U1A``."""
    letters = ""
    for character in designator:
        if character.isdigit():
            break
        letters += character
    return letters
