"""Reading and writing SPICE netlists (the ngspice dialect).

Every element and card keeps the file and line it came from so that errors
name them: ``slip.cir:12: R4: cannot read 'l.5k' as a number``.  The reader returns the
plain data of :mod:`circuitlab.netlist.data` that ``Circuit.from_spice`` assembles, and the
writer reads a circuit by its attributes: this module sits below the Circuit
(docs/architecture.md, "The netlist modules").
"""

from __future__ import annotations

import bisect
import codecs
import contextvars
import functools
import itertools
import math
import operator
import re
import warnings
from collections.abc import Callable, Sequence
from itertools import compress
from dataclasses import field, replace
from pathlib import Path
from typing import Any, NamedTuple

from circuitlab.budgets import InputFileError, check_input_file, limit, read_input_file, require
from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError, NetlistError, NetlistWarning, ValueParseError
from circuitlab.expressions import Expression, UserFunction, user_functions
from circuitlab.models.opamps import LIBRARY
from circuitlab.netlist import registry
from circuitlab.netlist.data import (Model, ParsedNetlist, SubcircuitDefinition, collection_paused, resolve_data_file,
                                     without_foreign_text)
from circuitlab.netlist.directives import (
    INCLUDE_SPELLINGS,
    KNOWN_KEYWORDS,
    ControlBlock,
    Directive,
    IgnoredAnalysis,
    Include,
    LibraryCall,
    LibrarySection,
    Param,
    parse_directive,
)
from circuitlab.netlist.elements import Element, OpAmp, Origin
from circuitlab.netlist.elements.base import format_expression, format_pairs, origin_at
from circuitlab.netlist.table import ElementTable, names_of
from circuitlab.values import format_spice, is_rkm, spice_number, try_parse_value

__all__ = ["read_netlist", "write_spice", "format_expression"]

MAX_SUBCKT_NESTING = 16
# ngspice 39 has no predefined ``pi`` in .param expressions; write_spice defines it.
PI_VALUE = float(format_spice(math.pi))
_PI_RE = re.compile(r"\{[^{}]*(?<![A-Za-z0-9_.])pi(?![A-Za-z0-9_.(])[^{}]*\}", re.IGNORECASE)
#: dot-cards kept (as typed :mod:`circuitlab.netlist.directives` objects and as text for the writer)
KEPT_DIRECTIVES = KNOWN_KEYWORDS




class _Line(NamedTuple):  # immutable; a tuple is built faster than a frozen dataclass
    text: str
    source: str | None
    number: int | None  # the 1-based line of the card's first physical line
    card: Directive | None = None  # an .include/.lib card, in place of the lines it stands for

    @property
    def origin(self) -> Origin:
        """File and line of the card (built when asked: a plain card's element needs none)."""
        return origin_at(self.source, self.number)


# ------------------------------------------------------------------ lexing
def _load(text_or_path: str | Path, name: str | None) -> tuple[str, str]:
    if isinstance(text_or_path, Path) or ("\n" not in text_or_path and "\r" not in text_or_path):
        path = Path(text_or_path)
        try:
            # the netlist named on the command line may be a stream (/dev/stdin); included files may not
            data = read_input_file(path, "netlist file", stream=True, source=str(path))
        except InputFileError as error:
            message = error.message.replace("netlist file is a folder, not a regular file",
                                            "is a folder, not a netlist file")
            raise NetlistError(message, source=str(path)) from None
        return _decode(data, str(path)), str(path)
    text = text_or_path
    require("input_bytes", len(text), "reading the netlist text", source=name or "<string>")
    return _check_text(text, name or "<string>"), name or "<string>"


# C0 control characters other than tab, LF, FF and CR, and DEL: never in a text netlist
_CONTROL_RE = re.compile(r"[\x00-\x08\x0b\x0e-\x1f\x7f]")
_CONTROL_CHARACTERS = tuple(map(chr, [*range(0x00, 0x09), 0x0b, *range(0x0e, 0x20), 0x7f]))
_LINE_BREAK_RE = re.compile(rb"\r\n|\r|\n")


def _not_text(source: str, line: int) -> NetlistError:
    return NetlistError(f"not a text netlist (binary content at line {line})", source=source)


def _decode(data: bytes, source: str) -> str:
    """The text of a netlist file, or a :class:`NetlistError` for binary content.

    UTF-8 (with or without a byte-order mark) and UTF-16 with a byte-order mark
    are read as such; other bytes are read as Latin-1, unless a line that is
    not a ``*`` comment is mostly bytes that are not valid UTF-8 (at least four,
    and more than 30 % of it), which is binary content.  See :func:`_check_text`
    for the control characters that are refused.
    """
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        try:
            text = data.decode("utf-16")
        except UnicodeDecodeError:
            raise _not_text(source, 1) from None
        return _check_text(text, source)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        # control characters are ASCII bytes in UTF-8 and Latin-1 alike: the earlier line is named
        control = _CONTROL_RE.search((data[:-1] if data.endswith(b"\x1a") else data).decode("latin-1"))
        last = len(_LINE_BREAK_RE.split(data[:control.start()])) if control else None
        for number, line in enumerate(_LINE_BREAK_RE.split(data), start=1):
            if last is not None and number >= last:
                break
            if line.lstrip().startswith(b"*"):
                continue
            high = sum(byte >= 0x80 for byte in line)
            try:
                line.decode("utf-8")
            except UnicodeDecodeError:
                if high >= 4 and high > 0.3 * len(line.strip()):
                    raise _not_text(source, number) from None
        text = data.decode("latin-1")
    return _check_text(text, source)


def _check_text(text: str, source: str) -> str:
    """``text`` unless it holds a control character other than tab, CR, LF and FF.

    A single Ctrl-Z (the DOS end-of-file mark) at the very end is dropped.
    """
    if text.endswith("\x1a"):
        text = text[:-1]
    # a character test of the whole text each (memchr speed); the pattern only to locate one
    found = _CONTROL_RE.search(text) if any(map(text.__contains__, _CONTROL_CHARACTERS)) else None
    if found is not None:
        line = len(re.split(r"\r\n|\r|\n", text[:found.start()]))
        raise _not_text(source, line)
    return text


_PLAIN_TOKEN_RE = re.compile(r"=|[^\s,=]+")
_COMMENT_CHARS_RE = re.compile(r"[;$\"']")
_GROUP_CHARS_RE = re.compile(r"[{}()\"']")


def _strip_comment(text: str) -> str:
    if not _COMMENT_CHARS_RE.search(text):  # nothing to strip: skip the character walk
        return text.rstrip()
    out = []
    depth = 0
    quote = ""
    for index, char in enumerate(text):
        if quote:
            if char == quote:
                quote = ""
        elif char in "\"'" and depth == 0 and (index == 0 or text[index - 1] in " =\t("):
            quote = char
        elif char == "{":
            depth += 1
        elif char == "}":
            depth = max(0, depth - 1)
        elif depth == 0 and (char == ";" or (char == "$" and (index == 0 or text[index - 1] in " \t"))):
            break
        out.append(char)
    return "".join(out).rstrip()


def _logical_lines(text: str, source: str, *, title: bool = True) -> tuple[str, list[_Line]]:
    """The title and the logical lines (continuations joined) of ``text``.

    With ``title`` the first physical line is the title (a SPICE main file);
    without it (an ``.include`` file) every line is a card.  Each logical line
    keeps the 1-based number of its first physical line in ``source``.
    """
    normalized = text.replace("\r\n", "\n").replace("\r", "\n")
    raw = normalized.split("\n")
    if not any(line.strip() for line in raw):
        raise NetlistError("the netlist is empty", source=source)
    heading = raw[0].strip() if title else ""
    first = 1 if title else 0
    lines: list[_Line] = []
    append = lines.append
    new_line = tuple.__new__  # a _Line without the NamedTuple's Python-level __new__
    # no comment character below the title: every card is its stripped line (no character walk)
    start = len(raw[0]) if title else 0
    strip = _strip_comment if any(normalized.find(character, start) >= 0 for character in ";$\"'") else None
    if strip is None and not any(normalized.find(mark, start) >= 0 for mark in ("+", ".c", ".C")):
        # no comment, continuation or .control below the title: each card is its stripped line
        cards = zip(itertools.count(first + 1), map(str.strip, raw[first:]))
        return heading, [new_line(_Line, (card, source, number, None)) for number, card in cards
                         if card and card[0] != "*"]
    in_control = False
    for number, line in enumerate(raw[first:], start=first + 1):
        stripped = line.strip()
        if in_control:
            lines[-1] = lines[-1]._replace(text=lines[-1].text + "\n" + line.rstrip())
            if stripped.lower().startswith(".endc"):
                in_control = False
            continue
        if not stripped:
            continue
        head = stripped[0]
        if head == "*":
            continue
        if head == "." and stripped.lower().startswith(".control"):
            in_control = True
            append(_Line(stripped, source, number))
            continue
        if head == "+":
            if not lines:
                raise NetlistError("continuation line '+' with nothing to continue",
                                   source=source, line=number)
            content = _strip_comment(stripped[1:])
            lines[-1] = lines[-1]._replace(text=lines[-1].text + " " + content)
            continue
        content = stripped if strip is None else strip(stripped)
        if content:
            append(new_line(_Line, (content, source, number, None)))
    if in_control:
        raise NetlistError(".control block without .endc", source=source, line=lines[-1].origin.line)
    return heading, lines


def _tokens(text: str, origin: Origin) -> list[str]:
    """Split a card into tokens; ``{...}``, quotes and ``(...)`` groups stay whole, ``=`` is a token."""
    if not _GROUP_CHARS_RE.search(text):  # no groups: a plain split gives the same tokens
        return _PLAIN_TOKEN_RE.findall(text)
    tokens: list[str] = []
    current = ""
    depth_brace = depth_paren = 0
    quote = ""
    for char in text:
        if quote:
            current += char
            if char == quote:
                quote = ""
            continue
        if char in "\"'" and depth_brace == 0:
            quote = char
            current += char
            continue
        if char == "{":
            depth_brace += 1
        elif char == "}":
            depth_brace -= 1
        elif char == "(" and depth_brace == 0:
            if depth_paren == 0 and current:
                tokens.append(current)
                current = ""
            depth_paren += 1
        elif char == ")" and depth_brace == 0:
            depth_paren -= 1
            if depth_paren == 0:
                tokens.append(current + ")")
                current = ""
                continue
        if depth_brace == 0 and depth_paren == 0 and (char.isspace() or char in ",="):
            if current:
                tokens.append(current)
                current = ""
            if char == "=":
                tokens.append("=")
            continue
        current += char
    if depth_brace or depth_paren or quote:
        raise NetlistError("unbalanced braces, parentheses or quotes", source=origin.source,
                           line=origin.line)
    if current:
        tokens.append(current)
    return tokens


def _split_assignments(tokens: list[str], origin: Origin, element: str | None) -> tuple[list[str], list[tuple[str, str]]]:
    """Split tokens into positional words and trailing ``name = value`` pairs."""
    if "=" not in tokens:  # most cards: positional words only
        return list(tokens), []
    positional: list[str] = []
    pairs: list[tuple[str, str]] = []
    index = 0
    while index < len(tokens):
        if index + 2 < len(tokens) + 1 and index + 1 < len(tokens) and tokens[index + 1] == "=":
            if index + 2 >= len(tokens):
                raise NetlistError(f"'{tokens[index]} =' has no value", source=origin.source,
                                   line=origin.line, element=element)
            pairs.append((tokens[index], tokens[index + 2]))
            index += 3
            continue
        if tokens[index] == "=":
            raise NetlistError("'=' without a name", source=origin.source, line=origin.line,
                               element=element)
        if pairs:
            raise NetlistError(f"unexpected {tokens[index]!r} after name=value pairs",
                               source=origin.source, line=origin.line, element=element)
        positional.append(tokens[index])
        index += 1
    return positional, pairs


def _param_tokens(tokens: list[str]) -> list[str]:
    """``.param`` tokens with each value's words joined into one expression.

    ngspice reads ``.param r = sqrt(2)`` and ``.param x = 1 + 2`` without braces:
    a value runs up to the next ``name =``.
    """
    starts = [i for i in range(len(tokens) - 1) if tokens[i + 1] == "=" and tokens[i] != "="]
    if not starts:
        return tokens
    joined = tokens[:starts[0]]
    for number, start in enumerate(starts):
        end = starts[number + 1] if number + 1 < len(starts) else len(tokens)
        value = ""
        for word in tokens[start + 2:end]:
            value += word if not value or word.startswith("(") else " " + word
        joined += [tokens[start], "="] + ([value] if value else [])
    return joined


def _read_param(text: str, origin: Origin, scope: str | None) -> Param:
    """The typed ``.param`` card: its ``name=value`` pairs, values parsed in the read's context."""
    tokens = _param_tokens(_tokens(text, origin)[1:])
    words, pairs = _split_assignments(tokens, origin, ".param")
    if words or not pairs:
        raise NetlistError(".param expects name=value pairs", source=origin.source, line=origin.line)
    assignments = tuple((key, _expression(value, origin, f".param {key}")) for key, value in pairs)
    return Param(text, origin, assignments=assignments, scope=scope)


# (origin, element, text) of the RKM codes met by the read_netlist call in progress
_RKM_CODES: contextvars.ContextVar[list[tuple[Origin, str | None, str]] | None] = contextvars.ContextVar(
    "circuitlab_rkm_codes", default=None)


# .func definitions of the read_netlist call in progress, by lower-case name (filled before any card is read)
_USER_FUNCTIONS: contextvars.ContextVar[dict[str, UserFunction] | None] = contextvars.ContextVar(
    "circuitlab_user_functions", default=None)


# (origin, element, text) of the values with ignored trailing letters met by the read in progress
_IGNORED_LETTERS: contextvars.ContextVar[list[tuple[Origin, str | None, str]] | None] = contextvars.ContextVar(
    "circuitlab_ignored_letters", default=None)
# unit words SPICE users write after a value (ngspice ignores them, as it ignores any letters)
UNIT_WORDS = frozenset({"f", "h", "v", "a", "s", "hz", "ohm", "ohms", "w", "sec", "deg", "db", "c"})
_TRAILING_RE = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?:meg|mil|[tgkmunpf])?([a-z]*)$",
                          re.IGNORECASE)


def _note_rkm(text: str, origin: Origin, element: str | None) -> None:
    """Remember an RKM code that ngspice reads differently, or letters after a value that are
    no unit (``2.2x``, ``1kk``, ``10uFF``: ngspice ignores them; each warned about once per netlist)."""
    codes = _RKM_CODES.get()
    if codes is None:
        return
    note = _value_note(text)
    if note == "rkm":
        codes.append((origin, element, text.strip()))
    elif note == "letters":
        ignored = _IGNORED_LETTERS.get()
        if ignored is not None:
            ignored.append((origin, element, text.strip()))


# a netlist repeats a few value words thousands of times (1k, 1n): classify each once
@functools.lru_cache(maxsize=4096)
def _value_note(text: str) -> str:
    """``"rkm"`` for an RKM code ngspice reads differently, ``"letters"`` for ignored letters after
    a value, ``""`` otherwise (what :func:`_note_rkm` remembers)."""
    if is_rkm(text):
        return "rkm" if spice_number(text) != try_parse_value(text) else ""
    match = _TRAILING_RE.match(text.strip())
    if match and match.group(1) and match.group(1).lower() not in UNIT_WORDS:
        return "letters"
    return ""


def _ignored_letters_warning(codes: list[tuple[Origin, str | None, str]]) -> str:
    """One line about the first value of a netlist whose trailing letters ngspice ignores."""
    origin, element, text = codes[0]
    letters = _TRAILING_RE.match(text).group(1)
    more = len(codes) - 1
    tail = f" ({more} more such value{'s' if more > 1 else ''} in this netlist)" if more else ""
    where = str(CircuitlabError("", source=origin.source, line=origin.line, element=element)).rstrip(": ")
    return (f"{where}: {letters!r} in the value {text!r} is ignored (read as "
            f"{format_spice(try_parse_value(text))}, as ngspice reads it); check for a typo{tail}")


def _rkm_warning(codes: list[tuple[Origin, str | None, str]]) -> str:
    """One line about the first RKM code of a netlist: our value, ngspice's, and why they differ."""
    origin, element, text = codes[0]
    ours = format_spice(try_parse_value(text))
    theirs = spice_number(text)
    letter = next(char for char in text.lstrip("0123456789") if char.isalpha())
    if theirs is None:
        why = f"ngspice reads no number in it (it takes {text!r} for a model name)"
    elif letter == "M":
        why = (f"ngspice reads it as {format_spice(theirs)}: it ignores what follows the scale letter, "
               f"and its 'M' is milli ('4M' is 4 milli in SPICE) while in an RKM code 'M' is mega "
               f"('4M7' is 4.7 MEG)")
    elif letter in "Rr":
        why = (f"ngspice reads it as {format_spice(theirs)}: it ignores what follows the digits "
               "('R' is no SPICE scale letter)")
    else:
        why = f"ngspice reads it as {format_spice(theirs)}: it ignores what follows the scale letter"
    more = len(codes) - 1
    tail = f" ({more} more RKM code{'s' if more > 1 else ''} in this netlist" if more else ""
    mega = next(((o, c) for o, _e, c in codes[1:] if "M" in c), None) if letter != "M" else None
    if mega is not None:
        at = f"line {mega[0].line}" if mega[0].source == origin.source else _where(mega[0])
        tail += (f", among them {mega[1]!r} at {at}: in an RKM code 'M' is mega, so it "
                 f"is {format_spice(try_parse_value(mega[1]))} here but "
                 f"{format_spice(spice_number(mega[1]))} in ngspice, where '4M' is 4 milli")
    tail += ")" if more else ""
    where = str(CircuitlabError("", source=origin.source, line=origin.line, element=element)).rstrip(": ")
    return (f"{where}: RKM code {text!r} is read as {ours}, but {why}; write {ours} so that both "
            f"agree (to_spice() does){tail}")


def _expression(text: str, origin: Origin, element: str | None) -> Expression:
    """The parsed value ``text`` of a card; a constant is evaluated here, so that a
    value that is not a finite real number (``1e400``, ``{10^400}``, ``{0^-1}``,
    ``{sqrt(-1)}``) is refused when the netlist is read, at its file, line and element."""
    try:
        plain = _plain_number(text)
        if plain is not None:  # a finite plain number: one immutable Expression per distinct word
            _note_rkm(text, origin, element)
            return plain
        number = try_parse_value(text)
        if number is not None:  # a plain number or RKM code (4k7, R47): no expression parse
            _note_rkm(text, origin, element)
            if not math.isfinite(number):
                raise ValueParseError(f"the value {_shown(text)} is beyond the floating-point range "
                                      "(about 1.8e308)")
            return Expression(text, ("num", number))
        expression = Expression.parse(text, _USER_FUNCTIONS.get())
        if not expression.names():
            expression.evaluate()
        return expression
    except ValueParseError as error:
        raise error.located(source=origin.source, line=origin.line, element=element) from None


@functools.lru_cache(maxsize=4096)
def _quiet_number(text: str) -> Expression | None:
    """:func:`_plain_number` of a value the read notes nothing about (no RKM code or ignored
    letters to warn of): what :func:`_expression` returns for it, with no other effect."""
    plain = _plain_number(text)
    return plain if plain is not None and _value_note(text) == "" else None



#: characters after which a card is not split on white space alone (:func:`_tokens`)
_NOT_PLAIN_CHARACTERS = "{}()\"'=,"
_IS_NONE = functools.partial(operator.is_, None)


@functools.lru_cache(maxsize=4096)
def _plain_number(text: str) -> Expression | None:
    """The constant Expression of a finite plain number or RKM code, None for anything else.

    Expressions are immutable, so the elements of a large netlist share one per value word.
    """
    number = try_parse_value(text)
    if number is None or not math.isfinite(number):
        return None
    return Expression(text, ("num", number))


def _shown(text: str) -> str:
    """``text`` quoted for a message, cut to 40 characters."""
    return repr(text if len(text) <= 40 else text[:40] + "...")


# ----------------------------------------------------------------- parsing
def _where(origin: Origin) -> str:
    return f"{origin.source}:{origin.line}"


@dataclass
class _Open:
    """A ``.subckt`` whose ``.ends`` has not been read yet."""

    name: str
    ports: tuple[str, ...]
    parameters: tuple[tuple[str, Expression], ...]
    origin: Origin
    full_name: str = ""  # "outer/inner" for a .subckt inner defined inside .subckt outer
    body: list[Element] = field(default_factory=list)
    params: list[tuple[str, Expression]] = field(default_factory=list)
    param_origins: dict[str, Origin] = field(default_factory=dict)
    children: dict[str, str] = field(default_factory=dict)  # name (lower case) -> full name
    nested: list[SubcircuitDefinition] = field(default_factory=list)  # all levels below


def _lines_with(characters: str, texts: Sequence[str]) -> set[int]:
    """Indices of the ``texts`` holding any of ``characters``, by a search of their joined text."""
    joined = "\n".join(texts)
    found: set[int] = set()
    starts: list[int] | None = None
    for character in characters:
        position = joined.find(character)
        while position >= 0:
            if starts is None:  # where each text starts in ``joined``
                starts = list(itertools.accumulate(map((1).__add__, map(len, texts)), initial=0))
            index = bisect.bisect_right(starts, position) - 1
            found.add(index)
            position = joined.find(character, starts[index + 1])  # the next text
    return found


def _positions(items: Sequence[Any], test: Callable[[Any], bool]) -> list[int]:
    """Indices of the ``items`` that pass ``test`` (a C-level walk: no Python code per item)."""
    return list(itertools.compress(range(len(items)), map(test, items)))


def _dot_cards(lines: list[_Line]) -> list[int]:
    """Positions of the dot-cards among ``lines`` (every other line is an element card)."""
    first = operator.itemgetter(0)
    return [match.start() for match in re.finditer(r"\.", "".join(map(first, map(first, lines))))]


class _CardRows:
    """The columns of an :class:`~circuitlab.netlist.table.ElementTable` being read.

    :meth:`read` takes a run of element cards (the lines between two dot-cards) and reads it
    column by column: every card split at once, the value words looked up once per distinct
    word; only the cards that are not plain (``V1 a 0 pulse(...)``, ``R1 a b 4k7``, ``X1 ...``)
    are read one by one, as elements.  The top level's plain cards are each an element of the
    expanded circuit: past ``budget`` (the ``elements`` budget) the read stops at the first card
    beyond it; a subcircuit body's are counted on expansion (``budget`` None).
    """

    _BLANK = ("\0", "", "", "")  # the words of a card that is not split into four

    def __init__(self, budget: float | None) -> None:
        self.kinds: list[type[Element]] = []
        self.names: list[str] = []
        self.nodes: list[tuple[str, ...]] = []
        self.values: list[Expression | None] = []
        self.sources: list[str | None] = []
        self.lines: list[int | None] = []
        self.special: dict[int, Element] = {}
        self.plain_values: dict[str, Expression | None] = {}  # value word -> _quiet_number (pure)
        self.budget, self.plain = budget, 0

    def read(self, cards: list[_Line], stack: list[Any]) -> None:
        texts, sources, numbers, _ = zip(*cards)
        # 'R1 a b 1k': without a group, '=' or ',' a split on spaces gives the card's tokens
        split = list(map(str.split, texts))
        one_by_one = set(_positions(list(map(len, split)), (4).__ne__))
        one_by_one.update(_lines_with(_NOT_PLAIN_CHARACTERS, texts))  # a group, '=' or ','
        for index in one_by_one:
            split[index] = self._BLANK
        names, first, second, words = zip(*split)
        names = list(names)
        kinds = list(map(registry.PLAIN_READERS.get, map(operator.itemgetter(0), names)))
        known = self.plain_values
        for word in set(words).difference(known):
            known[word] = _quiet_number(word)
        values = list(map(known.__getitem__, words))
        if None in kinds:
            one_by_one.update(_positions(kinds, _IS_NONE))
        if None in values:
            one_by_one.update(_positions(values, _IS_NONE))
        plain = len(cards) - len(one_by_one)
        beyond = None  # the first plain card past the budget
        if self.budget is not None and self.plain + plain > self.budget:
            wanted = self.budget - self.plain + 1
            beyond = next(index for index in range(len(cards)) if index not in one_by_one
                          and (wanted := wanted - 1) == 0)
        self.plain += plain
        nodes = list(zip(first, second))
        offset = len(self.names)
        for index in sorted(one_by_one):
            if beyond is not None and index > beyond:
                break
            element = _element_in(texts[index], origin_at(sources[index], numbers[index]), stack)
            self.special[offset + index] = element
            kinds[index], values[index] = type(element), None
            nodes[index] = element.nodes
            names[index] = element.name
        if beyond is not None:
            require("elements", float(self.budget + 1), "the circuit read so far",
                    source=sources[beyond], line=numbers[beyond])
        self.kinds += kinds
        self.names += names
        self.nodes += nodes
        self.values += values
        self.sources += sources
        self.lines += numbers

    def elements(self) -> ElementTable:
        return ElementTable(self.kinds, self.names, self.nodes, self.values, self.sources, self.lines,
                            self.special)


class _Reader:
    def __init__(self, include_roots: tuple[Path, ...] | None = None, outside_hint: str = "") -> None:
        self.include_roots = include_roots  # folders .include may read from (None: anywhere)
        self.outside_hint = outside_hint
        self.params: list[tuple[str, Expression]] = []
        self.models: list[Model] = []
        self.subcircuits: list[SubcircuitDefinition] = []
        self.directives: list[str] = []
        self.directive_origins: list[tuple[str, Origin]] = []
        # every typed dot-card in netlist order: those of self.directives, .param, .include, .lib
        self.cards: list[Directive] = []
        self.subcircuit_origins: dict[str, Origin] = {}
        self.param_origins: dict[str, Origin] = {}
        self.files: list[Path] = []  # resolved .include files, in reading order
        self.include_reads = 0  # .include file reads so far (a file read twice counts twice)
        self.include_bytes = 0  # bytes read through .include so far

    def read(self, text: str, source: str) -> tuple[str, ElementTable]:
        title, lines = _logical_lines(text, source)
        lines = self._splice(lines, 0)
        self._read_functions(lines)
        # the top level as columns (an ElementTable): a plain card is a row, not an element object
        table = _CardRows(limit("elements"))
        stack: list[_Open] = []
        skip_to = -1
        # the lines between two dot-cards are element cards, each run of them read column by
        # column: into the top level's table, or into the subcircuit body being read
        start, end_of_lines = 0, len(lines)
        for position in _dot_cards(lines) + [end_of_lines]:
            if position <= skip_to:  # inside a library model's verbatim copy
                continue
            cards = lines[max(start, skip_to + 1):position]
            if cards and not stack:
                table.read(cards, stack)
            elif cards:
                body = _CardRows(None)
                body.read(cards, stack)
                stack[-1].body.extend(body.elements())
            start = position + 1
            if position == end_of_lines:
                break
            line = lines[position]
            text, card = line.text, line.card
            if card is not None:  # an .include or .lib card: its lines follow it
                self.cards.append(card)
                continue
            origin = line.origin
            head = text.split(None, 1)[0]
            lower = head.lower()
            if lower == ".subckt" and not stack:
                end = _library_copy_end(lines, position)
                if end is not None:  # verbatim copy of a library model: keep the library model
                    self._claim_subcircuit(line.text.split()[1], origin)
                    skip_to = end
                    continue
            if lower.startswith(".control"):
                self._keep(line.text, origin, ControlBlock(line.text, origin))
                continue
            if lower == ".subckt":
                tokens = _tokens(line.text, origin)[1:]
                words, pairs = _split_assignments([t for t in tokens if t.lower() != "params:"], origin, None)
                if not words:
                    raise NetlistError(".subckt needs a name", source=origin.source, line=origin.line)
                if len(stack) >= MAX_SUBCKT_NESTING:
                    raise NetlistError(f".subckt definitions nested more than {MAX_SUBCKT_NESTING} deep",
                                       source=origin.source, line=origin.line)
                # a .subckt inside another is known only there (as in ngspice): it is kept as a
                # top-level definition named "outer/inner", and the outer body's X cards that
                # name it are pointed at that name when the outer .ends is read
                full_name = f"{stack[-1].full_name}/{words[0]}" if stack else words[0]
                self._claim_subcircuit(full_name, origin, words[0])
                parameters = tuple((k, _expression(v, origin, f".subckt {words[0]}")) for k, v in pairs)
                stack.append(_Open(words[0], tuple(words[1:]), parameters, origin, full_name))
                continue
            if lower == ".ends":
                if not stack:
                    raise NetlistError(".ends without .subckt", source=origin.source, line=origin.line)
                block = stack.pop()
                _check_unique(block.body)
                _check_param_cycles(block.params, block.param_origins)
                definition = SubcircuitDefinition(
                    name=block.full_name, ports=block.ports, parameters=block.parameters,
                    elements=_rescoped(block.body, block.children), params=tuple(block.params),
                    origin=block.origin, param_origins=tuple(block.param_origins.items()))
                nested = [replace(d, elements=_rescoped(d.elements, block.children)) for d in block.nested]
                if stack:
                    stack[-1].children[block.name.lower()] = block.full_name
                    stack[-1].nested += [definition] + nested
                else:
                    self.subcircuits += [definition] + nested
                continue
            if lower == ".title":  # ngspice: the card sets the title; line 1 stays a comment
                title = line.text.split(None, 1)[1].strip() if len(line.text.split(None, 1)) > 1 else ""
                continue
            if lower == ".param":
                card = _read_param(line.text, origin, stack[-1].full_name if stack else None)
                self.cards.append(card)
                store = stack[-1].params if stack else self.params
                origins = stack[-1].param_origins if stack else self.param_origins
                for key, expression in card.assignments:
                    if not stack and key.lower() == "pi" and try_parse_value(expression.text) == PI_VALUE:
                        continue  # the definition write_spice adds for ngspice: the constant itself
                    if key.lower() in origins:  # a redefinition replaces the earlier card
                        store[:] = [(k, v) for k, v in store if k.lower() != key.lower()]
                    store.append((key, expression))
                    origins[key.lower()] = origin
                continue
            if lower == ".model":
                model = _parse_model(line.text, origin)
                first = next((m for m in self.models if m.name.lower() == model.name.lower()), None)
                if first is not None:
                    raise NetlistError(
                        f"duplicate .model definition {model.name!r} (first at {_where(first.origin)})",
                        source=origin.source, line=origin.line)
                self.models.append(model)
                continue
            if lower in (".if", ".else", ".elseif", ".endif"):
                raise NetlistError(f"{head} is not supported (use .param values instead of "
                                   "conditional netlist text)", source=origin.source, line=origin.line)
            if lower == ".func":
                if stack:
                    raise NetlistError(".func inside a .subckt is not supported: define it at the top "
                                       "level (it is known everywhere)", source=origin.source,
                                       line=origin.line)
                self._keep(line.text, origin, parse_directive(line.text, origin))
                continue
            if lower not in KEPT_DIRECTIVES:
                raise NetlistError(f"unknown card {head!r}", source=origin.source, line=origin.line)
            card = parse_directive(line.text, origin)
            if isinstance(card, IgnoredAnalysis):
                where = _where(origin)
                warnings.warn(f"{where}: {lower}: {card.description} is not run by circuitlab "
                              "(the card is kept for ngspice)", NetlistWarning, stacklevel=3)
            self._keep(line.text, origin, card)
        if stack:
            raise NetlistError(f".subckt {stack[-1].name} has no .ends", source=stack[-1].origin.source,
                               line=stack[-1].origin.line)
        elements = table.elements()
        _check_unique(elements)
        _check_param_cycles(self.params, self.param_origins)
        return title, elements

    def _keep(self, text: str, origin: Origin, card: Directive) -> None:
        """Keep a dot-card: its text (written back for ngspice), origin and typed object."""
        self.directives.append(text)
        self.directive_origins.append((text, origin))
        self.cards.append(card)

    def _read_functions(self, lines: list[_Line]) -> None:
        """Read every top-level ``.func`` card first: values anywhere may call the functions."""
        definitions, origins = [], {}
        for line in lines:
            if line.text[0] != "." or line.text.split(None, 1)[0].lower() != ".func":
                continue
            card = parse_directive(line.text, line.origin)
            definitions.append((card.name, card.parameters, card.body))
            origins[card.name.lower()] = line.origin
        if not definitions:
            return
        try:
            found = user_functions(definitions)
        except ValueParseError as error:
            name = error.message.split(":", 1)[0].split()[-1].lower()
            origin = origins.get(name, Origin())
            raise NetlistError(error.message.split(": ", 1)[-1], source=origin.source, line=origin.line,
                               element=f".func {name}") from None
        functions = _USER_FUNCTIONS.get()
        if functions is not None:
            functions.update(found)

    def _claim_subcircuit(self, full_name: str, origin: Origin, written: str | None = None) -> None:
        """Register a ``.subckt`` name; a second definition of it is an error (ngspice ignores it).

        ``full_name`` is ``outer/inner`` for a definition nested in ``outer``
        (``written`` is then ``inner``): the same name in two scopes is fine.
        """
        first = self.subcircuit_origins.get(full_name.lower())
        if first is not None:
            raise NetlistError(f"duplicate .subckt definition {written or full_name!r} "
                               f"(first at {_where(first)})", source=origin.source, line=origin.line)
        self.subcircuit_origins[full_name.lower()] = origin

    def _splice(self, lines: list[_Line], depth: int) -> list[_Line]:
        """``lines`` up to ``.end`` with every ``.include`` replaced by the included file's lines.

        As in ngspice the included text takes the place of the card, so a
        ``.subckt`` may hold an ``.include``; each line keeps its own file and
        line.  The typed ``.include``/``.lib`` card goes before the lines it brings.
        """
        spliced: list[_Line] = []
        section_end = -1
        copied = 0  # lines[:copied] are spliced or skipped; an element card is copied as it is
        for position in _dot_cards(lines):
            if position <= section_end:
                continue
            spliced += lines[copied:position]
            copied = position + 1
            line = lines[position]
            head = line.text.split(None, 1)[0].lower()
            if head == ".end":
                return spliced
            if head == ".lib":
                card = parse_directive(line.text, line.origin)
                if isinstance(card, LibrarySection):  # read only when a .lib FILE SECTION asks for it
                    section_end = _section_end(lines, position)
                    copied = section_end + 1
                    card = replace(card, end_line=lines[section_end].origin.line)
                    spliced.append(line._replace(card=card))
                else:
                    spliced += self._include(card, depth)
                continue
            if head == ".endl":
                raise NetlistError(".endl without .lib SECTION", source=line.origin.source,
                                   line=line.origin.line)
            if head not in INCLUDE_SPELLINGS:
                spliced.append(line)
                continue
            spliced += self._include(parse_directive(line.text, line.origin), depth)
        return spliced + lines[copied:]

    def _include(self, card: Include | LibraryCall, depth: int) -> list[_Line]:
        """The card, then the lines of its file, within the include budgets (see :mod:`circuitlab.budgets`).

        A :class:`LibraryCall` (``.lib FILE SECTION``) brings only the lines of
        that file's ``.lib SECTION`` ... ``.endl`` block, read under the same
        folder rules and budgets as ``.include``.
        """
        filename, origin = card.path, card.origin
        section = card.section if isinstance(card, LibraryCall) else None
        location = {"source": origin.source, "line": origin.line}
        if depth >= limit("include_depth"):
            require("include_depth", depth + 1,
                    f".include nested too deeply (does a file include itself?): {filename!r}",
                    **location)
        self.include_reads += 1
        require("include_files", self.include_reads, f".include {filename!r}", **location)
        base = Path(origin.source).parent if origin.source and not origin.source.startswith("<") else Path.cwd()
        path = (base / filename).resolve()
        if self.include_roots is not None and not any(path.is_relative_to(root) for root in self.include_roots):
            folders = " or ".join(str(root) for root in self.include_roots)
            raise NetlistError(f".include {filename!r} resolves outside the folders this netlist may read "
                               f"({folders}){self.outside_hint}", **location)
        what = f".include file {filename!r}"
        try:
            size = check_input_file(path, what, **location)
            require("include_bytes", self.include_bytes + size,
                    f".include {filename!r} (with the files included before it)", **location)
            data = read_input_file(path, what, **location)
        except InputFileError as error:
            message = (error.message.replace(f"{what} not found", f".include file {filename!r} not found")
                       .replace(f"{what} is a folder, not a regular file",
                                f".include {filename!r} is a folder, not a netlist file"))
            raise NetlistError(message, **location) from None
        self.include_bytes += len(data)
        text = _decode(data, str(path))
        if path not in self.files:
            self.files.append(path)
        marker = _Line(card.text, origin.source, origin.line, replace(card, resolved=path))
        if section is not None:
            lines = _logical_lines(text, str(path), title=False)[1] if text.strip() else []
            start = next((k for k, line in enumerate(lines) if (found := _section_card(line)) is not None
                          and found.name.lower() == section.lower()), None)
            if start is None:
                raise NetlistError(f".lib {filename!r} has no section {section!r}", **location,
                                   element=".lib")
            return [marker] + self._splice(lines[start + 1:_section_end(lines, start)], depth + 1)
        if not text.strip():
            return [marker]  # an empty file adds nothing (as in ngspice)
        return [marker] + self._splice(_logical_lines(text, str(path), title=False)[1], depth + 1)


def _section_card(line: _Line) -> LibrarySection | None:
    """The ``.lib SECTION`` definition ``line`` holds, or None (any other card, a ``.lib FILE SECTION`` too)."""
    if line.text.split(None, 1)[0].lower() != ".lib":
        return None
    try:
        card = parse_directive(line.text, line.origin)
    except NetlistError:
        return None  # a malformed .lib card is refused where it is read, not where it is skipped
    return card if isinstance(card, LibrarySection) else None


def _section_end(lines: list[_Line], start: int) -> int:
    """Index of the ``.endl`` closing the ``.lib SECTION`` card at ``start``."""
    for position in range(start + 1, len(lines)):
        if lines[position].text.split(None, 1)[0].lower() == ".endl":
            return position
        if _section_card(lines[position]) is not None:
            break
    origin = lines[start].origin
    raise NetlistError(f".lib {_section_card(lines[start]).name} has no .endl", source=origin.source,
                       line=origin.line, element=".lib")


def _rescoped(elements, children: dict[str, str]) -> tuple[Element, ...]:
    """``elements`` with X cards naming a nested definition pointed at its full name."""
    return tuple(
        replace(e, subcircuit=children[e.subcircuit.lower()])
        if registry.is_subcircuit(e) and e.subcircuit.lower() in children else e
        for e in elements)


def _check_param_cycles(params: list[tuple[str, Expression]], origins: dict[str, Origin]) -> None:
    """Refuse ``.param`` cards of one scope that depend on each other in a circle.

    The error is placed at the card of the cycle's member defined first and
    lists the cycle from it: ``t.cir:2: .param a: circular .param definitions: a -> b -> a``.
    The walk keeps its own stack (long chains of cards do not recurse).
    """
    order = {name.lower(): index for index, (name, _) in enumerate(params)}
    names = {name.lower(): name for name, _ in params}
    needs = {name.lower(): sorted({d.lower() for d in expression.names() if d.lower() in order},
                                  key=order.__getitem__) for name, expression in params}
    finished: set[str] = set()
    for root in order:
        if root in finished:
            continue
        path, branches = [root], [iter(needs[root])]
        while path:
            following = next(branches[-1], None)
            if following is None:
                finished.add(path.pop())
                branches.pop()
            elif following in path:
                cycle = path[path.index(following):]
                first = min(cycle, key=order.__getitem__)
                start = cycle.index(first)
                cycle = cycle[start:] + cycle[:start]
                text = " -> ".join(names[key] for key in cycle + [first])
                origin = origins.get(first) or Origin()
                raise NetlistError(f"circular .param definitions: {text}", source=origin.source,
                                   line=origin.line, element=f".param {names[first]}")
            elif following not in finished:
                path.append(following)
                branches.append(iter(needs[following]))


def _check_unique(elements: Sequence[Element]) -> None:
    """Refuse two elements of one scope (top level or one subcircuit body) with the same name."""
    names = names_of(elements)
    keys = elements.lowered_names() if isinstance(elements, ElementTable) else list(map(str.lower, names))
    if len(set(keys)) == len(names):
        return
    seen: dict[str, Origin | None] = {}
    for index, (name, key) in enumerate(zip(names, keys)):
        origin = elements.origin(index) if isinstance(elements, ElementTable) else elements[index].origin
        if key in seen:
            first, origin = seen[key], origin or Origin()
            where = ""
            if first is not None:
                where = (f" (first defined at line {first.line})" if first.source == origin.source
                         else f" (first defined at {_where(first)})")
            raise NetlistError(f"duplicate element name{where}", source=origin.source,
                               line=origin.line, element=name)
        seen[key] = origin


def _normalized_card(text: str) -> str:
    words = " ".join(text.lower().split())
    return ".ends" if words.startswith(".ends") else words


@functools.lru_cache(maxsize=None)
def _library_cards(name: str) -> tuple[str, ...]:
    model = LIBRARY[name]
    lines = _logical_lines(model.spice, "<library>", title=False)[1]
    return tuple(_normalized_card(line.text) for line in lines)


def _library_copy_end(lines: list[_Line], start: int) -> int | None:
    """Index of the ``.ends`` of a ``.subckt`` at ``start`` that copies a library model verbatim.

    A design netlist must run unchanged in ngspice, so it carries the text of
    the library op-amps it uses.  A definition whose cards equal
    ``LIBRARY[name].spice`` (comments, spacing, case and the name after
    ``.ends`` ignored) is recognized as that library model: its ``X``
    instances become :class:`OpAmp` elements and :func:`write_spice` appends
    the library text once.  Any other definition stays a user subcircuit.
    """
    words = lines[start].text.split()
    name = words[1].upper() if len(words) > 1 else ""
    if name not in LIBRARY:
        return None
    cards = _library_cards(name)
    block = lines[start:start + len(cards)]
    if len(block) == len(cards) and tuple(_normalized_card(l.text) for l in block) == cards:
        return start + len(cards) - 1
    return None


def _parse_model(text: str, origin: Origin) -> Model:
    tokens = _tokens(text, origin)[1:]
    if len(tokens) < 2:
        raise NetlistError(".model needs a name and a type", source=origin.source, line=origin.line)
    name, model_type = tokens[0], tokens[1]
    rest = tokens[2:]
    if len(rest) == 1 and rest[0].startswith("("):
        rest = _tokens(rest[0][1:-1], origin)
    words, pairs = _split_assignments(rest, origin, f".model {name}")
    if words:
        raise NetlistError(f"unexpected {words[0]!r} in .model {name}", source=origin.source,
                           line=origin.line)
    parameters = tuple((k, _expression(v, origin, f".model {name}")) for k, v in pairs)
    return Model(name=name, type=model_type.upper(), parameters=parameters, origin=origin)


class _Card:
    """An element card handed to its kind's reader (:class:`circuitlab.netlist.elements.base.Card`)."""

    def __init__(self, text: str, origin: Origin) -> None:
        tokens = _tokens(text, origin)
        self.name = tokens[0]
        self.origin = origin
        self.words = tokens[1:]

    def expression(self, text: str) -> Expression:
        return _expression(text, self.origin, self.name)

    def tokens(self, text: str) -> list[str]:
        return _tokens(text, self.origin)

    def split(self, tokens: list[str]) -> tuple[list[str], list[tuple[str, str]]]:
        return _split_assignments(tokens, self.origin, self.name)

    def note_value(self, text: str) -> None:
        _note_rkm(text, self.origin, self.name)

    def need(self, words: list[str], count: int, what: str) -> None:
        if len(words) < count:
            raise self.error(f"missing nodes or value: expected {what}")

    def error(self, message: str) -> NetlistError:
        return NetlistError(message, source=self.origin.source, line=self.origin.line, element=self.name)


def _parse_element(text: str, origin: Origin) -> Element:
    """The element of one card, read by the kind of its letter (:mod:`circuitlab.netlist.registry`)."""
    card = _Card(text, origin)
    letter = card.name[:1].upper()
    kind = registry.READERS.get(letter)
    if kind is None or letter in registry.UNSUPPORTED_LETTERS:
        return registry.read_card(card)  # its one-line refusal
    return kind.read_card(card)


def _element_in(text: str, origin: Origin, stack: list[_Open]) -> Element:
    """The element of one card inside the ``.subckt`` blocks ``stack``; a refusal inside a
    library model's name says the block is no verbatim copy of it."""
    try:
        return _parse_element(text, origin)
    except NetlistError as error:
        if len(stack) == 1 and stack[-1].name.upper() in LIBRARY:
            raise NetlistError(
                f"{error.message} (this .subckt {stack[-1].name} is not a verbatim copy of "
                "circuitlab's library model of that name: copy LIBRARY text unchanged, or "
                "rename the subcircuit)", source=error.source, line=error.line,
                element=error.element) from None
        raise


def _resolve_opamps(elements: Sequence[Element], defined: set[str]) -> Sequence[Element]:
    """``elements`` with each X card naming a library op-amp (not a defined .subckt) an OpAmp."""
    if isinstance(elements, ElementTable):  # the X cards are rows read as elements
        kinds, names, nodes = list(elements.kinds), list(elements.names), list(elements.nodes)
        special, changed = dict(elements.special), False
        for index, element in elements.special.items():
            resolved = _resolve_opamps((element,), defined)[0]
            if resolved is not element:
                special[index], kinds[index] = resolved, type(resolved)
                names[index], nodes[index] = resolved.name, resolved.nodes
                changed = True
        if not changed:
            return elements
        return ElementTable(kinds, names, nodes, elements.values, elements.sources, elements.lines, special)
    if not any(registry.is_subcircuit(kind) for kind in set(map(type, elements))):
        return tuple(elements)  # no X card (a large netlist of R, C, L and sources)
    resolved: list[Element] = []
    for element in elements:
        if registry.is_subcircuit(element) and element.subcircuit.lower() not in defined:
            element = OpAmp.from_instance(element) or element  # an X card naming a library op-amp
        resolved.append(element)
    return tuple(resolved)


def _is_written_preset(model: Model) -> bool:
    """Whether ``model`` is exactly the card :func:`write_spice` emits for a preset diode.

    Such a card stands for the preset, so reading a written netlist back gives a
    circuit equal to the one that was written.
    """
    from circuitlab.models.diodes import preset_card

    card = preset_card(model.name)
    if card is None or model.type != "D":
        return False
    try:
        written = _parse_model(card, Origin("<preset>", 1))
        return written.parameter_values() == model.parameter_values()
    except CircuitlabError:
        return False


def read_netlist(text_or_path: str | Path, *, name: str | None = None,
                 include_roots: Sequence[str | Path] | None = None, outside_hint: str = "") -> ParsedNetlist:
    """Read a SPICE netlist (text or file path) into the data a
    :class:`~circuitlab.netlist.circuit.Circuit` holds (``Circuit.from_spice`` assembles it).

    Parameters
    ----------
    text_or_path
        Netlist text (anything with a newline) or the path of a netlist file;
        ``.include`` files are found relative to the including file and spliced
        in as text.  A ``.subckt`` defined inside another is known only there
        (as in ngspice) and kept as the definition ``outer/inner``.
    name
        Source name used in error messages for netlist text (default ``"<string>"``).
    include_roots
        Folders that ``.include`` files must resolve into (symbolic links followed);
        ``None`` (the default) allows any file.  A design folder passes its own
        folder and the shared ``lib/`` beside it.
    outside_hint
        Appended to the refusal of an ``.include`` outside ``include_roots`` (how
        to allow it).

    Returns
    -------
    ParsedNetlist

    Raises
    ------
    circuitlab.errors.NetlistError
        For a missing, binary or empty file and any malformed card; the message
        names the file, line and element.  Duplicate ``.subckt`` or ``.model``
        definitions also name the first one; circular ``.param`` definitions are
        refused here, at the card of the cycle's member defined first.

    Warns
    -----
    circuitlab.errors.NetlistWarning
        Once per netlist, naming the file, line and element of the first RKM
        code (``4k7``, ``2R2``, ``4M7``) that ngspice reads differently (it
        ignores what follows the scale letter, and its ``M`` is milli where an
        RKM ``M`` is mega); the message counts the others.  The values are read
        as RKM codes; :func:`write_spice` writes them as decimals.
    """
    text, source = _load(text_or_path, name)
    roots = None if include_roots is None else tuple(Path(root).resolve() for root in include_roots)
    reader = _Reader(roots, outside_hint)
    codes: list[tuple[Origin, str | None, str]] = []
    ignored: list[tuple[Origin, str | None, str]] = []
    token = _RKM_CODES.set(codes)
    ignored_token = _IGNORED_LETTERS.set(ignored)
    functions_token = _USER_FUNCTIONS.set({})
    try:
        with collection_paused():
            title, elements = reader.read(text, source)
    except CircuitlabError as error:
        raise without_foreign_text(error.located(source=source), source) from None
    finally:
        _RKM_CODES.reset(token)
        _IGNORED_LETTERS.reset(ignored_token)
        _USER_FUNCTIONS.reset(functions_token)
    if codes:
        warnings.warn(_rkm_warning(codes), NetlistWarning, stacklevel=2)
    if ignored:
        warnings.warn(_ignored_letters_warning(ignored), NetlistWarning, stacklevel=2)
    defined = {s.name.lower() for s in reader.subcircuits}
    subcircuits = tuple(
        replace(s, elements=_resolve_opamps(list(s.elements), defined)) for s in reader.subcircuits
    )
    main = [Path(source).resolve()] if not source.startswith("<") and Path(source).is_file() else []
    files = main + [path for path in reader.files if path not in main]
    files += [path for path in _pwl_files(elements, subcircuits, source, roots, outside_hint)
              if path not in files]
    return ParsedNetlist(
        title=title,
        elements=_resolve_opamps(elements, defined),
        subcircuits=subcircuits,
        params=tuple(reader.params),
        param_origins=tuple(reader.param_origins.items()),
        models=tuple(m for m in reader.models if not _is_written_preset(m)),
        directives=tuple(reader.directives),
        directive_origins=tuple(reader.directive_origins),
        cards=tuple(reader.cards),
        source=source,
        input_files=tuple(files),
        data_roots=roots,
        data_roots_hint=outside_hint,
    )


def _pwl_files(elements, subcircuits, source: str, roots: tuple[Path, ...] | None = None,
               outside_hint: str = "") -> list[Path]:
    """Resolved paths of the ``PWL(file=...)`` data files, found as the engines find them.

    Next to the netlist first, then relative to the working folder
    (:func:`circuitlab.netlist.circuit.resolve_data_file`); a file outside
    ``roots`` is refused here already, at its element's line, before any analysis.
    """
    base = Path(source).resolve().parent if not source.startswith("<") and Path(source).is_file() else None
    found: list[Path] = []
    # a table's plain rows are R, C and L cards: only its other rows may hold a waveform
    top = elements.special.values() if isinstance(elements, ElementTable) else elements
    every = [*top, *(e for s in subcircuits for e in s.elements)]
    # the kinds that may hold a waveform (a dataclass kind without that field holds none)
    kinds = {kind for kind in set(map(type, every))
             if hasattr(kind, "waveform") or "waveform" in getattr(kind, "__dataclass_fields__", "waveform")}
    for element in compress(every, map(kinds.__contains__, map(type, every))):
        waveform = getattr(element, "waveform", None)
        if waveform is None or waveform.function.upper() != "PWL":
            continue
        for key, value in waveform.options:
            if key.lower() != "file":
                continue
            origin = element.origin or Origin()
            try:
                path = resolve_data_file(value, base, roots, outside_hint)
            except CircuitlabError as error:
                raise error.located(source=origin.source, line=origin.line, element=element.name) from None
            found.append(path.resolve())
    return found


# ----------------------------------------------------------------- writing
def _format_element(element: Element, override: Expression | None = None) -> str:
    return element.write_card(override)


def _format_subcircuit(definition: SubcircuitDefinition, name: str | None = None,
                       overrides: dict[str, Expression] | None = None) -> list[str]:
    header = f".subckt {name or definition.name} {' '.join(definition.ports)}"
    if definition.parameters:
        header += " params: " + format_pairs(definition.parameters)
    lines = [header]
    lines += [f".param {k}={format_expression(v)}" for k, v in definition.params]
    for element in definition.elements:
        lines.append(_format_element(element, (overrides or {}).get(element.name.lower())))
    lines.append(f".ends {name or definition.name}")
    return lines


def write_spice(circuit: Any) -> str:
    """SPICE text for ``circuit``; library op-amp models are appended as subcircuits.

    Values set on subcircuit internals (``X1.R2``) are written as a private
    copy of the subcircuit for that instance (``name__X1``).  Every definition
    is written at the top level, a nested one under its full name
    (``.subckt outer/inner``), which ngspice also runs when the nested
    definitions take ``params:`` (it refuses those when they are nested).

    Parameters
    ----------
    circuit
        The :class:`~circuitlab.netlist.circuit.Circuit` to write (read by its attributes:
        this module sits below it).

    Returns
    -------
    str
        Netlist text for ngspice (and :func:`read_netlist`), title first.
    """
    lines = [circuit.title or "circuit"]
    lines += [f".param {k}={format_expression(v)}" for k, v in circuit.params]
    for model in circuit.models:
        lines.append(f".model {model.name} {model.type}({format_pairs(model.parameters)})")
    for definition in circuit.subcircuits:
        lines += _format_subcircuit(definition)
    per_instance: dict[str, dict[str, Expression]] = {}
    for path, expression in circuit.overrides:
        instance, _, inner = path.partition(".")
        if "." in inner:
            raise NetlistError(f"cannot write a value set on {path}: nested subcircuit overrides "
                               "are not expressible in SPICE text")
        per_instance.setdefault(instance.lower(), {})[inner.lower()] = expression
    elements = []
    for element in circuit.elements:
        key = element.name.lower()
        if registry.is_subcircuit(element) and key in per_instance:
            private = f"{element.subcircuit}__{element.name}"
            lines += _format_subcircuit(circuit.subcircuit(element.subcircuit), private,
                                        per_instance[key])
            element = replace(element, subcircuit=private)
        elements.append(_format_element(element))
    lines += elements
    defined_models = {model.name.lower() for model in circuit.models}
    presets: dict[str, str] = {}  # the preset models (diodes) the netlist uses without defining them
    library: dict[str, str] = {}  # the library subcircuits (op-amps) its elements run
    for element in _all_elements(circuit):
        preset = element.library_model()
        if preset is not None and preset[0].lower() not in defined_models:
            presets[preset[0]] = preset[1]
        subcircuit = element.library_subcircuit()
        if subcircuit is not None:
            library[subcircuit[0]] = subcircuit[1]
    for model_name in sorted(presets, key=str.lower):
        lines.insert(1 + len(circuit.params), presets[model_name])
        defined_models.add(model_name.lower())
    for name in sorted(library):
        lines += library[name].rstrip("\n").split("\n")
    lines += list(circuit.directives)
    lines.append(".end")
    if circuit.param("pi") is None and any(_PI_RE.search(line) for line in lines[1:]):
        lines.insert(1, f".param pi={format_spice(math.pi)}")
    return "\n".join(lines) + "\n"


def _all_elements(circuit: Any):
    yield from circuit.elements
    for definition in circuit.subcircuits:
        yield from definition.elements
