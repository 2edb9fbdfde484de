"""SPICE numbers, RKM codes, engineering formatting and E-series tables.

Examples
--------
>>> parse_value("10nF")
1e-08
>>> parse_value("2.2kOhm")
2200.0
>>> parse_value("4k7")
4700.0
>>> format_spice(15000.0)
'15k'
>>> format_engineering(4.7e-9, "F")
'4.7 nF'
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Sequence

from circuitlab.errors import ValueParseError

__all__ = [
    "parse_assignments",
    "SPICE_SCALE",
    "parse_value",
    "try_parse_value",
    "is_rkm",
    "spice_number",
    "format_spice",
    "format_engineering",
    "format_quantity",
    "QUANTITY_DIGITS",
    "E_SERIES",
    "series_values",
    "nearest_in_series",
    "in_series",
]

#: SPICE scale suffixes (case-insensitive); ``meg`` and ``mil`` before ``m``.
SPICE_SCALE: dict[str, float] = {
    "t": 1e12,
    "g": 1e9,
    "meg": 1e6,
    "k": 1e3,
    "mil": 25.4e-6,
    "m": 1e-3,
    "u": 1e-6,
    "n": 1e-9,
    "p": 1e-12,
    "f": 1e-15,
}

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_SPICE_RE = re.compile(rf"^({_NUMBER})(meg|mil|[tgkmunpf])?([a-z]*)$", re.IGNORECASE)
# RKM (IEC 60062): the multiplier letter stands for the decimal point: 4k7, 2R2, R47, 4n7.
_RKM_RE = re.compile(r"^(\d*)([RKMGTkmunpf])(\d+)([a-zA-Z]*)$")
# what ngspice reads: a leading number and scale suffix; anything after them is ignored
_SPICE_PREFIX_RE = re.compile(rf"^({_NUMBER})(meg|mil|[tgkmunpf])?", re.IGNORECASE)
_RKM_SUFFIX = {"R": "", "K": "k", "k": "k", "M": "meg", "G": "g", "T": "t",
               "m": "m", "u": "u", "n": "n", "p": "p", "f": "f"}
_EXPONENT = {"t": 12, "g": 9, "meg": 6, "k": 3, "": 0, "m": -3, "u": -6, "n": -9,
             "p": -12, "f": -15}


def _scaled(number: str, suffix: str) -> float:
    """``number`` times the scale of ``suffix``, rounded once (``10u`` is exactly 1e-5)."""
    if suffix == "mil":
        return float(number) * SPICE_SCALE["mil"]
    exponent = _EXPONENT[suffix]
    if "e" in number.lower():
        mantissa, _, power = number.lower().partition("e")
        return float(f"{mantissa}e{int(power) + exponent}")
    return float(f"{number}e{exponent}")


def _normalize(text: str) -> str:
    return text.strip().replace("µ", "u").replace("μ", "u").replace("Ω", "")


# a netlist repeats a few value words thousands of times (1k, 1n): parse each once
@functools.lru_cache(maxsize=4096)
def try_parse_value(text: str) -> float | None:
    """Parse a SPICE number or RKM code as :func:`parse_value` does; ``None`` when it is not one.

    Parameters
    ----------
    text
        Number text (``10n``, ``2.2kOhm``, ``4k7``).

    Examples
    --------
    >>> try_parse_value("4k7"), try_parse_value("abc")
    (4700.0, None)
    """
    cleaned = _normalize(text)
    match = _SPICE_RE.match(cleaned)
    if match:
        number, suffix, _units = match.groups()
        return _scaled(number, suffix.lower() if suffix else "")
    match = _RKM_RE.match(cleaned)
    if match and (match.group(1) or match.group(2) in "Rr"):
        whole, letter, fraction, _units = match.groups()
        return _scaled(f"{whole or '0'}.{fraction}", _RKM_SUFFIX[letter])
    return None


@functools.lru_cache(maxsize=4096)
def is_rkm(text: str) -> bool:
    """Whether ``text`` is an RKM code (``4k7``, ``2R2``, ``R47``) rather than a SPICE number.

    Parameters
    ----------
    text
        Number text as for :func:`parse_value`.

    Returns
    -------
    bool
        ``True`` when :func:`try_parse_value` reads ``text`` as an RKM code: the
        multiplier letter (``R K M G T k m u n p f``) stands for the decimal point.

    Examples
    --------
    >>> is_rkm("4k7"), is_rkm("4.7k"), is_rkm("R47"), is_rkm("10nF")
    (True, False, True, False)
    """
    cleaned = _normalize(text)
    if _SPICE_RE.match(cleaned):
        return False
    match = _RKM_RE.match(cleaned)
    return bool(match and (match.group(1) or match.group(2) in "Rr"))


def spice_number(text: str) -> float | None:
    """The number ngspice 39 reads from ``text``: its leading number and scale suffix.

    ngspice ignores whatever follows the scale letter, so it reads an RKM code
    differently from :func:`parse_value`: ``4k7`` is 4 k (not 4.7 k), ``2R2``
    is 2, and ``4M7`` is 4 *milli* (in SPICE ``M`` is milli; in an RKM code it
    is mega, so :func:`parse_value` gives 4.7 MEG).  ``R47`` is no number for
    ngspice (it takes it for a model name).

    Parameters
    ----------
    text
        Number text as written in a netlist.

    Returns
    -------
    float or None
        The value ngspice uses, or ``None`` when ``text`` does not start with
        a number.

    Examples
    --------
    >>> spice_number("4k7"), spice_number("2R2"), spice_number("4M7"), spice_number("R47")
    (4000.0, 2.0, 0.004, None)
    """
    match = _SPICE_PREFIX_RE.match(text.strip())
    if match is None:
        return None
    number, suffix = match.groups()
    return _scaled(number, suffix.lower() if suffix else "")


def parse_value(text: str) -> float:
    """Parse a SPICE number (``10n``, ``2.2kOhm``, ``1meg``) or RKM code (``4k7``) into base units.

    As in SPICE the scale suffix is case-insensitive (``M`` is milli, ``MEG`` mega), trailing letters
    are units (``10nF``) and ``µ`` reads as ``u``.  RKM codes (IEC 60062) put the multiplier in place
    of the decimal point, and there ``M`` is mega; ngspice does not read them (``4k7`` is 4 k to it,
    see :func:`spice_number`), so the netlist reader warns on one and :func:`format_spice` never
    writes one.

    Parameters
    ----------
    text
        The number as written in a netlist or on the command line.

    Raises
    ------
    ValueParseError
        When ``text`` is not a finite number; the message quotes the text.

    Examples
    --------
    >>> parse_value("10nF"), parse_value("1meg"), parse_value("4M"), parse_value("4M7")
    (1e-08, 1000000.0, 0.004, 4700000.0)
    """
    value = try_parse_value(text)
    if value is None:
        raise ValueParseError(f"cannot read {text!r} as a number (expected e.g. 10k, 4.7n, 2R2)")
    if not math.isfinite(value):
        raise ValueParseError(f"{text!r} is not a finite number")
    return value


_FORMAT_PREFIXES = [
    (1e12, "T", "t"), (1e9, "G", "g"), (1e6, "M", "meg"), (1e3, "k", "k"), (1.0, "", ""),
    (1e-3, "m", "m"), (1e-6, "µ", "u"), (1e-9, "n", "n"), (1e-12, "p", "p"), (1e-15, "f", "f"),
]


def _choose_prefix(value: float) -> tuple[float, str, str]:
    magnitude = abs(value)
    if magnitude == 0 or not math.isfinite(magnitude):
        return 1.0, "", ""
    for scale, si, spice in _FORMAT_PREFIXES:
        # 1e-12 below the scale: a computed 999.9999999999999 still prints as 1k, not 1000
        if magnitude >= scale * (1 - 1e-12):
            return scale, si, spice
    return _FORMAT_PREFIXES[-1]


def format_spice(value: float) -> str:
    """Shortest SPICE text with ``parse_value(text) == value`` exactly; ``repr(value)`` if none round-trips.

    Parameters
    ----------
    value
        Number to write.

    Examples
    --------
    >>> format_spice(15000.0), format_spice(1e-8), format_spice(2.2e6)
    ('15k', '10n', '2.2meg')
    """
    value = float(value)
    if value == 0:
        return "0"
    scale, _si, suffix = _choose_prefix(value)
    for digits in range(1, 18):
        mantissa = f"{value / scale:.{digits}g}"
        if "e" in mantissa:
            continue
        candidate = mantissa + suffix
        if parse_value(candidate) == value:
            return candidate
    return repr(value)


def format_engineering(value: float, unit: str = "", *, digits: int = 4) -> str:
    """Engineering notation with an SI prefix: ``format_engineering(4.7e-9, "F") == "4.7 nF"``.

    Parameters
    ----------
    value
        Number to format.
    unit
        Unit symbol appended after the prefix (``"F"``, ``"Hz"``); may be empty.
    digits
        Significant digits; the value is rounded to them before the prefix is
        chosen, so ``999999.9`` with 4 digits gives ``1 M`` rather than ``1000 k``.

    Returns
    -------
    str
        ``"<mantissa> <prefix><unit>"`` with ``1 <= |mantissa| < 1000``;
        non-finite values are written as is.  Beyond the prefixes (``|value|``
        of 1e15 and above, past T, or below 1e-15, under f) the value is
        written in plain exponent notation instead (``"2.1e+24 A"``), never
        as a mantissa outside that range with the last prefix (``2.1e+12 TA``).

    Examples
    --------
    >>> format_engineering(4.7e-9, "F"), format_engineering(-2.09837e24, "A", digits=6)
    ('4.7 nF', '-2.09837e+24 A')
    >>> format_engineering(999.9e12, "Hz"), format_engineering(3e-18, "A")
    ('999.9 THz', '3e-18 A')
    """
    value = float(value)
    if value != value or value == _INFINITY or value == -_INFINITY:
        return f"{value} {unit}".strip()
    spec = _SPECS.get(digits) or _SPECS.setdefault(digits, f".{digits}g")
    rounded = float(format(value, spec))  # round first: 999999.9 -> 1 M, not 1e+03 k
    if rounded == 0:  # -0.0 equals 0.0: not looked up
        return _prefixed(rounded, unit, digits)
    return _remembered(rounded, unit, digits)


_INFINITY = float("inf")
_SPECS: dict[int, str] = {}


@functools.lru_cache(maxsize=64)
def _engineering_table(unit: str, digits: int) -> tuple:
    """The format, the range with prefixes and, per prefix, its threshold, scale and the text after
    the mantissa, for one unit and number of digits (:func:`format_engineering`)."""
    largest, smallest = _FORMAT_PREFIXES[0][0], _FORMAT_PREFIXES[-1][0]
    prefixes = tuple((scale * (1 - 1e-12), scale, f" {si}{unit}".rstrip())
                     for scale, si, _spice in _FORMAT_PREFIXES)
    return f".{digits}g", 1000 * largest * (1 - 1e-12), smallest * (1 - 1e-12), prefixes, f" {unit}".rstrip()


def _prefixed(rounded: float, unit: str, digits: int) -> str:
    """:func:`format_engineering` of a finite value already rounded to ``digits`` (the mantissa
    never ends in white space, so the text after it is stripped once, in the table)."""
    spec, high, low, prefixes, plain = _engineering_table(unit, digits)
    magnitude = abs(rounded)
    if magnitude == 0 or magnitude >= high or magnitude < low:  # no prefix, or none fits
        return format(rounded, spec) + plain
    for threshold, scale, tail in prefixes:
        # 1e-12 below the scale: a computed 999.9999999999999 still prints as 1k, not 1000
        if magnitude >= threshold:
            return format(rounded / scale, spec) + tail
    _threshold, scale, tail = prefixes[-1]
    return format(rounded / scale, spec) + tail


# the rounded values repeat (a supply, the nodes of a chain at DC): each text is made once
_remembered = functools.lru_cache(maxsize=4096)(_prefixed)


def _series_base(count: int) -> tuple[float, ...]:
    # E3..E24 use the historical rounded values, E48 and above the formula.
    e24 = (1.0, 1.1, 1.2, 1.3, 1.5, 1.6, 1.8, 2.0, 2.2, 2.4, 2.7, 3.0, 3.3, 3.6, 3.9, 4.3,
           4.7, 5.1, 5.6, 6.2, 6.8, 7.5, 8.2, 9.1)
    if count <= 24:
        return e24[:: 24 // count]
    values = [round(10 ** (i / count), 2) for i in range(count)]
    if count == 192:
        values[185] = 9.20  # the one IEC 60063 exception to the rounding rule
    return tuple(values)


#: Mantissas (1 <= m < 10) of the IEC 60063 E-series.
E_SERIES: dict[str, tuple[float, ...]] = {
    f"E{n}": _series_base(n) for n in (3, 6, 12, 24, 48, 96, 192)
}


def _series(name: str) -> tuple[float, ...]:
    key = name.upper()
    if key not in E_SERIES:
        raise ValueParseError(f"unknown E-series {name!r} (known: {', '.join(E_SERIES)})")
    return E_SERIES[key]


def series_values(name: str, low: float, high: float) -> list[float]:
    """All values of series ``name`` in ``[low, high]`` (inclusive to 1e-12), sorted, 6 significant digits.

    Parameters
    ----------
    name
        Series name, ``"E3"`` to ``"E192"`` (case-insensitive).
    low, high
        Positive interval ends.

    Examples
    --------
    >>> series_values("E6", 1e3, 1e4)
    [1000.0, 1500.0, 2200.0, 3300.0, 4700.0, 6800.0, 10000.0]
    """
    base = _series(name)
    result = []
    for decade in range(math.floor(math.log10(low)) - 1, math.ceil(math.log10(high)) + 1):
        for mantissa in base:
            value = float(f"{mantissa * 10.0**decade:.6g}")
            if low * (1 - 1e-12) <= value <= high * (1 + 1e-12):
                result.append(value)
    return sorted(set(result))


def nearest_in_series(value: float, name: str) -> float:
    """The member of series ``name`` nearest to ``value`` on a logarithmic scale.

    Parameters
    ----------
    value
        Positive value to round to the series.
    name
        Series name, ``"E3"`` to ``"E192"``.

    Examples
    --------
    >>> nearest_in_series(5000, "E12")
    4700.0
    """
    if value <= 0:
        raise ValueParseError(f"{value!r} has no E-series neighbour (must be positive)")
    candidates = series_values(name, value / 10, value * 10)
    return min(candidates, key=lambda c: abs(math.log(c / value)))


def in_series(value: float, name: str, *, rtol: float = 1e-3) -> bool:
    """Whether ``value`` is a member of series ``name`` (to relative tolerance ``rtol``).

    Parameters
    ----------
    value
        Positive component value.
    name
        Series name, ``"E3"`` to ``"E192"``.
    rtol
        Largest relative distance to the nearest member that still counts.

    Examples
    --------
    >>> in_series(4700, "E6"), in_series(5000, "E6")
    (True, False)
    """
    nearest = nearest_in_series(value, name)
    return abs(nearest - value) <= rtol * abs(value)


def in_any_series(value: float, names: Sequence[str]) -> bool:
    """Whether ``value`` belongs to any of the series ``names``."""
    return any(in_series(value, name) for name in names)


#: significant digits of every measured quantity a report or figure shows (tables, text, labels)
QUANTITY_DIGITS = 5

#: units written with an SI prefix (``1.2 kHz``); any other unit (``V/us``, ``dB``, ``V/V``, ``%``)
#: is a ratio or a unit already scaled, written as a plain number so ``0.02061 V/us`` never turns
#: into ``20.61 mV/us`` next to a ``13 V/us`` limit
PREFIXED_UNITS = frozenset({"Hz", "Ω", "F", "H", "V", "A", "W", "s", "N"})


def format_quantity(value: float | None, unit: str = "", *, digits: int = QUANTITY_DIGITS) -> str:
    """One formatting of a measured quantity, shared by report tables, text and figure labels.

    Parameters
    ----------
    value
        Number to format; ``None`` gives ``"–"``.
    unit
        Unit symbol.  Units of :data:`PREFIXED_UNITS` get an SI prefix
        (:func:`format_engineering`); others are written as ``"<number> <unit>"``.
    digits
        Significant digits (default :data:`QUANTITY_DIGITS`).

    Examples
    --------
    >>> format_quantity(20.33333, "Hz"), format_quantity(0.0206123, "V/us"), format_quantity(36.6072, "dB")
    ('20.333 Hz', '0.020612 V/us', '36.607 dB')
    >>> format_quantity(848268.0, "Hz", digits=4), format_quantity(None)
    ('848.3 kHz', '–')
    """
    if value is None:
        return "–"
    number = float(value)
    if not math.isfinite(number):
        return f"{number} {unit}".strip()
    if unit in PREFIXED_UNITS and abs(number) >= 1e-15:
        return format_engineering(number, unit, digits=digits)
    return f"{float(f'{number:.{digits}g}'):.{digits}g} {unit}".strip()


def parse_assignments(items: Sequence[str], *, option: str = "--set") -> dict[str, str]:
    """``NAME=VALUE`` texts as a dict name -> value text (values stay text for ``with_values``).

    The one reader of value substitutions on the command line (``check --set``,
    ``mc --at``, ``wc --at``); the values are read later by the circuit, which
    knows each element's rules (a negative resistor is refused there).

    Parameters
    ----------
    items
        Texts such as ``"R4=1.2k"`` or ``"F=0.2"``.
    option
        The option they came from, named in the error.

    Raises
    ------
    circuitlab.errors.ValueParseError
        For a text without ``=``, or with an empty name or value.

    Examples
    --------
    >>> parse_assignments(["R4=1.2k", " F = 0.2 "])
    {'R4': '1.2k', 'F': '0.2'}
    """
    values: dict[str, str] = {}
    for item in items:
        name, separator, value = item.partition("=")
        if not separator or not name.strip() or not value.strip():
            raise ValueParseError(f"{option} expects NAME=VALUE (e.g. R4=1.2k or F=0.2), got {item!r}")
        values[name.strip()] = value.strip()
    return values
