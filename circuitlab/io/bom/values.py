"""What a BOM's value field says: the number of an R/C/L part and the attributes written next to it.

:func:`parse_value_field` splits ``100nF 50V C0G``, ``47nF±5%``, ``10k 1/4W``, ``4k7 0603`` into
the value and its tolerance, voltage, power, dielectric, package, notes and a not-fitted flag.
Values are read as parts lists write them, not as SPICE (case-sensitive SI prefixes, RKM codes
such as ``4k7`` and ``R47``, ``0R`` a jumper): docs/pcb.md, "2. Export from KiCad".
"""

from __future__ import annotations

import math
import re

from circuitlab.data_classes import dataclass
from circuitlab.errors import ValueParseError
from circuitlab.io.bom.footprints import package_of_footprint
from circuitlab.tolerance_text import parse_tolerance
from circuitlab.values import format_engineering

__all__ = ["BOM_PREFIXES", "ValueField", "parse_value_field", "parse_bom_value", "is_not_fitted", "VALUE_RANGES"]

#: SI prefixes of a parts list, case-sensitive (``m`` milli, ``M`` mega); ``meg`` in any case is mega too.
BOM_PREFIXES: dict[str, int] = {"p": -12, "n": -9, "u": -6, "µ": -6, "μ": -6, "m": -3, "": 0,
                                "k": 3, "K": 3, "M": 6, "MEG": 6, "G": 9, "T": 12}

#: values a part of each kind may have (base units); outside them a value is a typo, not a part
VALUE_RANGES: dict[str, tuple[float, float]] = {"R": (0.0, 1e12), "C": (1e-15, 100.0), "L": (1e-12, 1e3)}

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
# a word that is part of the value: a number, an RKM code, or a prefix and/or unit written apart ("10 uF")
_VALUE_WORD = re.compile("^(?:[\\d.]|R\\d)|^(?:[Mm][Ee][Gg]|[pnu\u00b5\u03bcmkKMGT])?(?:[\u03a9\u2126RFH]|[Oo][Hh][Mm][Ss]?)?$")
_VOLTAGE = re.compile(rf"^({_NUMBER_TEXT})([km]?)V(?:DC|AC)?$", re.IGNORECASE)
_POWER = re.compile(rf"^({_NUMBER_TEXT})([km]?)W$", re.IGNORECASE)
_FRACTION_WATTS = re.compile(r"(\d+)\s*/\s*(\d+)\s*W\b", re.IGNORECASE)
_TEMPERATURE_COEFFICIENT = re.compile(rf"^[+-]?{_NUMBER_TEXT}ppm(?:/(?:K|°C|C))?$", re.IGNORECASE)
_DIELECTRICS = frozenset({"C0G", "COG", "NP0", "NPO", "X5R", "X6S", "X7R", "X7S", "X7T", "X8R", "X5S", "Y5V",
                          "Z5U", "U2J"})
# not "NF": that is nF to a reader who ignores case
_NOT_FITTED_WORDS = frozenset({"DNP", "DNF", "DNI", "DNM", "NOFIT", "NOPOP", "UNFITTED", "NOSTUFF"})
_NOT_FITTED_PHRASES = re.compile(r"\b(?:do\s*not\s*(?:populate|place|fit|mount|stuff)|not\s*(?:fitted|populated|"
                                 r"placed|mounted))\b", re.IGNORECASE)
_MULTIPLIER = {"": 1.0, "k": 1e3, "m": 1e-3}


@dataclass(frozen=True)
class ValueField:
    """A BOM value field taken apart (see the module docstring).

    Attributes
    ----------
    text
        The field as written.
    value_text
        The words that make the value, joined (``"10uF"``), or ``""``.
    value
        The number in base units (Ω, F, H) for R, C and L parts; ``None``
        for other parts and for a not-fitted field without a value.
    tolerance
        A tolerance written in the field (fraction), or ``None``.
    voltage_v, power_w
        Rated voltage and power written in the field, or ``None``.
    dielectric
        ``"C0G"``, ``"X7R"``..., or ``None``.
    package
        A package code written in the field (``"0603"``), or ``None``.
    populate
        ``False`` when the field says the part is not fitted (``DNP``).
    notes
        Other words (``ceramic``, ``100ppm``), kept for the report.
    """

    text: str
    value_text: str
    value: float | None = None
    tolerance: float | None = None
    voltage_v: float | None = None
    power_w: float | None = None
    dielectric: str | None = None
    package: str | None = None
    populate: bool = True
    notes: tuple[str, ...] = ()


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
    power_value = int(power or 0) + exponent
    if abs(power_value) > 400:  # beyond every float (and a huge exponent text is slow to build)
        return math.nan if float(mantissa) != 0 else 0.0
    return float(f"{mantissa}e{power_value}")


def is_not_fitted(text: str) -> bool:
    """Whether a cell says "not fitted": ``DNP``, ``DNF``, ``do not populate``, ``not fitted``...

    Parameters
    ----------
    text
        A value or DNP cell, any case.

    Examples
    --------
    >>> is_not_fitted("10k DNP"), is_not_fitted("Do not populate"), is_not_fitted("10k")
    (True, True, False)
    """
    words = re.split(r"[\s,;/()]+", text.strip().upper())
    return any(word in _NOT_FITTED_WORDS for word in words) or bool(_NOT_FITTED_PHRASES.search(text))


def _number_text(text: str, letter: str, designator: str) -> float:
    """The number of one R/C/L value word (``"4k7"``, ``"10uF"``, ``"1MΩ"``)."""
    kind, a_kind, units = _KINDS[letter]
    value: float | None = None
    unit = ""
    rkm = _BOM_RKM.match(text)
    number = _BOM_NUMBER.match(text)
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
    shown = text[:40]
    if value is None or (unit and _unit_letter(unit) is None):
        raise ValueParseError(f"cannot read {shown!r} as a {kind} value (expected e.g. {_EXAMPLES[letter]})")
    if unit and _unit_letter(unit) != letter:
        raise ValueParseError(f"{shown!r} is {_QUANTITY[_unit_letter(unit)]} but {designator} is {a_kind} "
                              f"(its unit is {units})")
    low, high = VALUE_RANGES[letter]
    if letter == "R" and value == 0:
        return 0.0  # a zero-ohm jumper (0R)
    unit_name = units.split(",")[0]
    bounds = (f"{format_engineering(low, unit_name) if low else '0 ' + unit_name} to "
              f"{format_engineering(high, unit_name)}")
    if not math.isfinite(value):
        raise ValueParseError(f"{shown!r} is outside the values {a_kind} can have ({bounds})")
    if value <= 0:
        raise ValueParseError(f"a {kind} value must be positive, got {shown!r}")
    if letter != "R" and not unit and value >= 1:
        # 100k on a capacitor row is 100 kF: a resistor's value in the wrong row, not a part
        raise ValueParseError(f"{shown!r} would be {format_engineering(value, units)} for {a_kind}; write the unit "
                              f"({shown}{units}) if that is meant, else a value like {_EXAMPLES[letter]}")
    if not low <= value <= high:
        raise ValueParseError(f"{shown!r} is outside the values {a_kind} can have ({bounds})")
    return value


def _words(text: str) -> list[str]:
    cleaned = text.replace("\u00a0", " ").replace("+/-", "±").replace("+-", "±")
    cleaned = _FRACTION_WATTS.sub(lambda m: f" {int(m.group(1)) / max(int(m.group(2)), 1):g}W ", cleaned)
    cleaned = re.sub(r"±\s*", " ±", cleaned)
    cleaned = re.sub(r"(\d)\s+(%|ppm\b)", r"\1\2", cleaned)
    cleaned = re.sub(r"(\d)\s+([kKmM]?[VvWw])\b", r"\1\2", cleaned)
    return [word for word in re.split(r"[\s,;/()\[\]]+", cleaned.strip()) if word]


def parse_value_field(designator: str, text: str, *, letter: str | None = None) -> ValueField:
    """Take a BOM value field apart (see the module docstring for the words it knows).

    Parameters
    ----------
    designator
        The part's designator (for messages; its first letter gives the
        element type when ``letter`` is not given).
    text
        The value field.
    letter
        ``"R"``, ``"C"`` or ``"L"`` to read a number, anything else (or
        ``None`` with a designator of another letter) to keep the text as a
        part number.

    Raises
    ------
    circuitlab.errors.ValueParseError
        An unreadable word, a value that is not a positive number of the
        part's unit, or two values in one field.

    Examples
    --------
    >>> field = parse_value_field("C1", "100nF 50V C0G")
    >>> field.value, field.voltage_v, field.dielectric
    (1e-07, 50.0, 'C0G')
    >>> parse_value_field("R3", "100k 1%").tolerance
    0.01
    """
    letter = (designator[:1] if letter is None else letter).upper()
    stripped = text.strip()
    if stripped in ("", "~"):
        return ValueField(text=text, value_text="")
    populate = not is_not_fitted(stripped)
    if letter not in _KINDS:
        return ValueField(text=text, value_text=stripped, populate=populate)
    if not populate:
        stripped = _NOT_FITTED_PHRASES.sub(" ", stripped)
    value_words: list[str] = []
    tolerance = voltage = power = None
    dielectric = package = None
    notes: list[str] = []
    for word in _words(stripped):
        upper = word.upper()
        if upper in _NOT_FITTED_WORDS:
            continue
        if "%" in word or word.startswith("±"):
            tolerance = parse_tolerance(word)
        elif (match := _VOLTAGE.match(word)):
            voltage = float(match.group(1)) * _MULTIPLIER[match.group(2).lower()]
        elif match := _POWER.match(word):
            power = float(match.group(1)) * _MULTIPLIER[match.group(2).lower()]
        elif upper in _DIELECTRICS:
            dielectric = {"COG": "C0G", "NPO": "NP0"}.get(upper, upper)
        elif _TEMPERATURE_COEFFICIENT.match(word):
            notes.append(word)
        elif value_words and (found := package_of_footprint(word)) is not None:
            package = found
        elif _VALUE_WORD.match(word):
            value_words.append(word)
        elif word.isalpha() and len(word) >= 3 and value_words:
            notes.append(word)
        elif not value_words:
            value_words.append(word)  # not a known word: the value parser says why it cannot be read
        else:
            raise ValueParseError(f"cannot read {word[:40]!r} in the value {stripped[:60]!r} (expected e.g. "
                                  f"{_EXAMPLES[letter]}, then voltage, tolerance, dielectric: 100nF 50V X7R 10%)")
    numbers = [word for word in value_words if re.match(r"^(?:[\d.]|R\d)", word)]
    if len(numbers) > 1:
        raise ValueParseError(f"two values in {stripped[:60]!r} ({numbers[0][:20]} and {numbers[1][:20]}): one part, "
                              "one value")
    value_text = "".join(value_words)
    if not value_text:
        if not populate:
            return ValueField(text=text, value_text="", populate=False, notes=tuple(notes))
        raise ValueParseError(f"no value in {stripped[:60]!r} (expected e.g. {_EXAMPLES[letter]})")
    number = _number_text(value_text, letter, designator)
    return ValueField(text=text, value_text=value_text, value=number, tolerance=tolerance, voltage_v=voltage,
                      power_w=power, dielectric=dielectric, package=package, populate=populate, notes=tuple(notes))


def parse_bom_value(designator: str, text: str) -> float | None:
    """The number of an R/C/L value on a parts list; ``None`` for other parts.

    Parameters
    ----------
    designator
        The part's designator; its first letter (R, C, L) decides the element
        type and so the unit a value may carry.
    text
        The value cell; attributes after the value (``100nF 50V C0G``) are
        read and dropped (:func:`parse_value_field` keeps them).

    Returns
    -------
    float or None
        The value in base units (Ω, F, H), or ``None`` for a part that is not
        R, C or L.

    Raises
    ------
    circuitlab.errors.ValueParseError
        When an R/C/L value is not a positive number (zero ohms is allowed:
        a jumper), or carries the unit of another kind of part.

    Examples
    --------
    >>> parse_bom_value("R1", "1M"), parse_bom_value("R1", "2.2MΩ"), parse_bom_value("R1", "1mΩ")
    (1000000.0, 2200000.0, 0.001)
    >>> parse_bom_value("R1", "4k7"), parse_bom_value("R1", "2R2"), parse_bom_value("C1", "4n7")
    (4700.0, 2.2, 4.7e-09)
    >>> parse_bom_value("D1", "1N4148") is None
    True
    """
    return parse_value_field(designator, text).value
