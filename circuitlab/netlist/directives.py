"""Typed dot-cards: each analysis, option and output card of a netlist read once.

The netlist reader (:mod:`circuitlab.netlist.spice`) turns every kept dot-card
into one of the frozen objects below, with its numbers parsed by
:mod:`circuitlab.values` and its ``{expressions}`` by
:mod:`circuitlab.expressions` (never ``eval``).  Each keeps the card's text
(written back verbatim for ngspice) and its :class:`~circuitlab.netlist.elements.Origin`
(file and line for messages), so the analyses read fields, not text.  The
structure cards (:class:`Param`, :class:`Include`, :class:`LibraryCall`,
:class:`LibrarySection`) record what the reader consumed (docs/netlists.md).

Examples
--------
>>> card = parse_directive(".tran 10u 5m 0 1u uic")
>>> float(card.step.evaluate()), float(card.stop.evaluate()), card.uic
(1e-05, 0.005, True)
>>> parse_directive(".options reltol=1e-4 method=gear").get("method")
'gear'
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from circuitlab.budgets import require
from circuitlab.data_classes import dataclass
from circuitlab.errors import NetlistError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.netlist.elements import Origin
from circuitlab.values import try_parse_value

__all__ = [
    "OPTIONS_SPELLINGS", "Directive", "Tran", "Ac", "Op", "Dc", "DcSweep", "Options", "Temp",
    "InitialVoltages", "Global", "Noise", "Measure", "Step", "OutputCard", "ControlBlock",
    "IgnoredAnalysis", "Func", "Param", "Include", "LibraryCall", "LibrarySection", "parse_directive",
    "directive_cards", "netlist_cards", "find_cards", "simulation_temperature", "NOMINAL_CELSIUS",
]

#: the spellings of the ``.options`` card (ngspice reads all three)
OPTIONS_SPELLINGS = (".options", ".option", ".opt")
#: output cards kept for ngspice and not read by circuitlab's own analyses
OUTPUT_CARDS = (".print", ".save", ".probe", ".plot", ".width", ".csparam")
#: ngspice analyses circuitlab does not run: kept for ngspice, named in one warning
IGNORED_ANALYSES = {
    ".four": "the Fourier analysis of a transient",
    ".sens": "the DC/AC sensitivity analysis",
    ".tf": "the small-signal transfer-function analysis",
    ".pz": "the pole-zero analysis",
    ".disto": "the distortion analysis",
}
#: ``.func NAME(ARGS) [=] BODY``
FUNC_RE = re.compile(r"^\.func\s+([A-Za-z_][A-Za-z0-9_]*)\s*\(([^()]*)\)\s*=?\s*(.+)$",
                     re.IGNORECASE | re.DOTALL)
_GROUP_RE = re.compile(r"\{[^{}]*\}|'[^']*'|[^\s{}=,']+\([^()]*\)|=|[^\s{}=,]+")


@dataclass(frozen=True)
class Directive:
    """A dot-card: its text as written (continuations joined) and where it came from."""

    text: str
    origin: Origin = field(default_factory=Origin, compare=False, repr=False)
    #: whether :func:`~circuitlab.netlist.spice.write_spice` writes the card's text back as read
    #: (``.param`` cards are written from ``Circuit.params``, included files spliced in)
    written: ClassVar[bool] = True

    @property
    def keyword(self) -> str:
        """The card's first word in lower case (``.tran``, ``.options``)."""
        return self.text.split(None, 1)[0].lower()

    def where(self) -> dict[str, Any]:
        """Keyword arguments of an error located at this card (``file:line: .tran:``)."""
        return {"source": self.origin.source, "line": self.origin.line, "element": self.keyword}


def _value(word: str, card: str) -> Expression:
    """A card field: a SPICE number or ``{expression}`` (``.param`` names evaluated later)."""
    number = try_parse_value(word)
    if number is not None:
        if not math.isfinite(number):
            raise ValueParseError(f"the value {word!r} is beyond the floating-point range (about 1.8e308)")
        return Expression(word, ("num", number))
    if word.startswith(("{", "'")):
        return Expression.parse(word)
    raise ValueParseError(f"cannot read {word!r} as a number in {card}")


def _words(text: str) -> list[str]:
    """Tokens of a card after its keyword: ``{...}``, ``'...'`` and ``v(node)`` kept whole, ``=`` apart."""
    return _GROUP_RE.findall(text.split(None, 1)[1] if len(text.split(None, 1)) > 1 else "")


def _pairs(words: Sequence[str]) -> tuple[list[str], list[tuple[str, str]]]:
    """Positional words and ``name=value`` pairs (in order) of a card's tokens."""
    positional: list[str] = []
    pairs: list[tuple[str, str]] = []
    index = 0
    while index < len(words):
        if index + 2 < len(words) and words[index + 1] == "=":
            pairs.append((words[index].lower(), words[index + 2]))
            index += 3
        elif words[index] == "=":
            raise NetlistError("'=' without a name or a value")
        else:
            positional.append(words[index])
            index += 1
    return positional, pairs


# ------------------------------------------------------------------ analyses
@dataclass(frozen=True)
class Tran(Directive):
    """``.tran tstep tstop [tstart [tmax]] [uic]``."""

    step: Expression = field(default_factory=lambda: Expression.constant(0.0))
    stop: Expression = field(default_factory=lambda: Expression.constant(0.0))
    start: Expression | None = None
    max_step: Expression | None = None
    uic: bool = False

    def values(self, env: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Keyword arguments of :func:`~circuitlab.analysis.tran.transient` (``.param`` from ``env``)."""
        result: dict[str, Any] = {"step": float(self.step.evaluate(env)),
                                  "stop": float(self.stop.evaluate(env)), "uic": self.uic}
        if self.start is not None:
            result["start"] = float(self.start.evaluate(env))
        if self.max_step is not None:
            result["max_step"] = float(self.max_step.evaluate(env))
        return result


@dataclass(frozen=True)
class Ac(Directive):
    """``.ac dec|oct|lin points fstart fstop``."""

    variation: str = "dec"
    points: int = 10
    fstart: Expression = field(default_factory=lambda: Expression.constant(1.0))
    fstop: Expression = field(default_factory=lambda: Expression.constant(1e6))

    def frequencies(self, env: Mapping[str, Any] | None = None) -> np.ndarray:
        """The frequencies ngspice 39 analyses for this card (Hz)."""
        return sweep_values(self.variation, self.points, float(self.fstart.evaluate(env)),
                            float(self.fstop.evaluate(env)), what=".ac")


def sweep_values(variation: str, points: float, start: float, stop: float, *, what: str) -> np.ndarray:
    """The points of a ngspice ``dec``/``oct``/``lin`` sweep from ``start`` to ``stop``.

    ``dec``/``oct``: ``points`` per decade/octave from ``start`` while not past
    ``stop`` (ngspice's rule, with its tolerance of half a step's rounding);
    ``lin``: ``points`` points from ``start`` to ``stop`` inclusive.

    Examples
    --------
    >>> sweep_values("dec", 2, 1.0, 100.0, what="x").round(3).tolist()
    [1.0, 3.162, 10.0, 31.623, 100.0]
    """
    count = int(points)
    if count < 1:
        raise NetlistError(f"{what} needs at least one point (got {points})")
    if variation == "lin":
        require("sweep_points", count, what)
        return np.linspace(start, stop, count) if count > 1 else np.array([start])
    if start <= 0 or stop < start:
        raise NetlistError(f"{what} {variation} needs 0 < start <= stop (got {start:g}, {stop:g})")
    base = 10.0 if variation == "dec" else 2.0
    total = math.floor(math.log(stop / start, base) * count + 0.25) + 1
    require("sweep_points", total, what)
    return start * base ** (np.arange(total) / count)


@dataclass(frozen=True)
class Op(Directive):
    """``.op``."""


@dataclass(frozen=True)
class DcSweep:
    """One swept source of a ``.dc`` card: ``name start stop step``."""

    source: str
    start: Expression
    stop: Expression
    increment: Expression

    def values(self, env: Mapping[str, Any] | None = None) -> np.ndarray:
        """The swept values, ``start`` to ``stop`` by ``increment`` inclusive (as ngspice)."""
        start, stop, increment = (float(e.evaluate(env)) for e in (self.start, self.stop, self.increment))
        if increment == 0 or (stop - start) / increment < 0:
            raise NetlistError(f".dc {self.source}: the step {increment:g} does not lead from "
                               f"{start:g} to {stop:g}")
        count = math.floor((stop - start) / increment + 1e-9) + 1
        require("sweep_points", count, f".dc {self.source}")
        return start + increment * np.arange(count)


@dataclass(frozen=True)
class Dc(Directive):
    """``.dc src start stop incr [src2 start2 stop2 incr2]``."""

    sweeps: tuple[DcSweep, ...] = ()


@dataclass(frozen=True)
class Noise(Directive):
    """``.noise v(out[,ref]) src dec|oct|lin points fstart fstop``."""

    output: str = ""
    reference: str | None = None
    source: str = ""
    variation: str = "dec"
    points: int = 10
    fstart: Expression = field(default_factory=lambda: Expression.constant(1.0))
    fstop: Expression = field(default_factory=lambda: Expression.constant(1e6))


@dataclass(frozen=True)
class IgnoredAnalysis(Directive):
    """An ngspice analysis circuitlab does not run (``.four``, ``.sens``, ``.tf``, ``.pz``, ``.disto``)."""

    @property
    def description(self) -> str:
        """What the card asks ngspice for."""
        return IGNORED_ANALYSES[self.keyword]


# ------------------------------------------------------------------ settings
@dataclass(frozen=True)
class Options(Directive):
    """``.options key[=value] ...``; keys in lower case, values as written (None for a flag)."""

    settings: tuple[tuple[str, str | None], ...] = ()

    def get(self, key: str, default: Any = None) -> Any:
        """The last value given to ``key`` (lower case), ``""`` for a flag, else ``default``."""
        found = default
        for name, value in self.settings:
            if name == key:
                found = "" if value is None else value
        return found


@dataclass(frozen=True)
class Temp(Directive):
    """``.temp T [T2 ...]`` (degC)."""

    values: tuple[Expression, ...] = ()


@dataclass(frozen=True)
class InitialVoltages(Directive):
    """``.ic`` or ``.nodeset``: ``v(node)=value`` pairs, nodes as written."""

    voltages: tuple[tuple[str, Expression], ...] = ()

    def evaluate(self, env: Mapping[str, Any] | None = None) -> dict[str, float]:
        """Node -> voltage (V); ``.param`` names from ``env``."""
        result: dict[str, float] = {}
        for node, expression in self.voltages:
            number = float(expression.evaluate(env))
            if not math.isfinite(number):
                what = "initial voltage" if self.keyword == ".ic" else "voltage"
                raise NetlistError(f"the {what} of node {node!r} ({expression.text}) is beyond the "
                                   "floating-point range (about 1.8e308)")
            result[node] = number
        return result


@dataclass(frozen=True)
class Global(Directive):
    """``.global node ...``."""

    nodes: tuple[str, ...] = ()


# ------------------------------------------------------------------- outputs
#: measurement kinds of ``.meas`` that circuitlab evaluates
MEASURE_KINDS = ("find", "when", "trig", "max", "min", "pp", "avg", "rms")


@dataclass(frozen=True)
class Measure(Directive):
    """``.meas ac|dc|tran name ...``: one measurement on an analysis' result.

    Attributes
    ----------
    analysis
        ``"ac"``, ``"dc"`` or ``"tran"``.
    name
        The measurement's name (printed ``name = value``).
    kind
        ``find`` (value of ``signal`` at ``at`` or at the ``when`` condition),
        ``when`` (where ``signal`` crosses ``level``), ``trig`` (``targ`` minus
        ``trig`` point), or ``max``/``min``/``pp``/``avg``/``rms`` over ``from``..``to``.
    signal
        The measured vector, e.g. ``vdb(out)`` or ``v(out)`` (``when``: the
        crossing signal; ``trig``: the trigger signal).
    level, crossing
        ``when``/``trig`` level and ``(edge, n)`` with edge ``rise``/``fall``/``cross``.
    at, start, stop
        ``at=``, ``from=``, ``to=`` (scale units: s, Hz or the swept value).
    target, target_level, target_crossing
        The ``targ`` part of a ``trig ... targ ...`` measurement.
    """

    analysis: str = "tran"
    name: str = ""
    kind: str = "find"
    signal: str = ""
    level: float | None = None
    crossing: tuple[str, int] = ("cross", 1)
    at: float | None = None
    start: float | None = None
    stop: float | None = None
    when_signal: str | None = None
    target: str | None = None
    target_level: float | None = None
    target_crossing: tuple[str, int] = ("cross", 1)


@dataclass(frozen=True)
class Step(Directive):
    """``.step param X start stop incr`` / ``list v1 v2 ...`` / ``dec|oct points start stop``."""

    parameter: str = ""
    values: tuple[float, ...] = ()
    log: bool = False


@dataclass(frozen=True)
class Func(Directive):
    """``.func name(args) = {body}``: a user function, expanded where values call it."""

    name: str = ""
    parameters: tuple[str, ...] = ()
    body: str = ""


@dataclass(frozen=True)
class OutputCard(Directive):
    """``.print``, ``.save``, ``.probe``, ``.plot``, ``.width``, ``.csparam``: kept for ngspice."""


@dataclass(frozen=True)
class ControlBlock(Directive):
    """A ``.control`` ... ``.endc`` block: kept as text, never executed by circuitlab."""


# ----------------------------------------------------- netlist structure
@dataclass(frozen=True)
class Param(Directive):
    """``.param name=value ...``: assignments in card order, values parsed (never ``eval``).

    ``scope`` is the full name of the ``.subckt`` holding the card (None at the
    top level).  The values in effect are ``Circuit.params`` (which
    :meth:`~circuitlab.netlist.circuit.Circuit.with_values` edits); the card is as read.
    """

    written: ClassVar[bool] = False
    assignments: tuple[tuple[str, Expression], ...] = ()
    scope: str | None = None


@dataclass(frozen=True)
class Include(Directive):
    """``.include FILE`` (or ``.inc``): ``path`` as written, ``resolved`` the file read."""

    written: ClassVar[bool] = False
    path: str = ""
    resolved: Path | None = None


@dataclass(frozen=True)
class LibraryCall(Directive):
    """``.lib FILE SECTION``: the ``.lib SECTION`` ... ``.endl`` block of ``path`` read in place."""

    written: ClassVar[bool] = False
    path: str = ""
    section: str = ""
    resolved: Path | None = None


@dataclass(frozen=True)
class LibrarySection(Directive):
    """``.lib SECTION`` ... ``.endl``: a section definition, read only where a ``.lib FILE SECTION`` asks."""

    written: ClassVar[bool] = False
    name: str = ""
    end_line: int | None = None


# ------------------------------------------------------------------- reading
def _number(word: str, card: str) -> float:
    value = _value(word, card)
    if not value.is_constant:
        raise NetlistError(f"{card}: {word!r} must be a number here")
    return float(value.evaluate())


def _read_tran(text: str, origin: Origin) -> Tran:
    words = [w for w in _words(text) if w != "="]
    uic = any(w.lower() == "uic" for w in words)
    numbers = [w for w in words if w.lower() != "uic"]
    if len(numbers) < 2 or len(numbers) > 4:
        raise NetlistError("needs a step and a stop time (.tran TSTEP TSTOP [TSTART [TMAX]] [uic])")
    fields = [_value(w, ".tran") for w in numbers]
    return Tran(text, origin, step=fields[0], stop=fields[1], start=fields[2] if len(fields) > 2 else None,
                max_step=fields[3] if len(fields) > 3 else None, uic=uic)


def _read_frequency_sweep(words: list[str], card: str) -> tuple[str, int, Expression, Expression]:
    if len(words) != 4 or words[0].lower() not in ("dec", "oct", "lin"):
        raise NetlistError(f"expects {card} dec|oct|lin POINTS FSTART FSTOP")
    points = try_parse_value(words[1])
    if points is None or points < 1 or points != int(points):
        raise NetlistError(f"{card}: the number of points must be a positive integer (got {words[1]!r})")
    return words[0].lower(), int(points), _value(words[2], card), _value(words[3], card)


def _read_dc(text: str, origin: Origin) -> Dc:
    words = _words(text)
    if len(words) not in (4, 8):
        raise NetlistError("expects .dc SOURCE START STOP STEP [SOURCE2 START2 STOP2 STEP2]")
    sweeps = tuple(DcSweep(words[k], *(_value(w, ".dc") for w in words[k + 1:k + 4]))
                   for k in range(0, len(words), 4))
    return Dc(text, origin, sweeps=sweeps)


def _read_options(text: str, origin: Origin) -> Options:
    words = _words(text)
    settings: list[tuple[str, str | None]] = []
    index = 0
    while index < len(words):
        if words[index] == "=":
            raise NetlistError("'=' without an option name")
        if index + 1 < len(words) and words[index + 1] == "=":
            if index + 2 >= len(words):
                raise NetlistError(f"option {words[index]!r} has no value")
            settings.append((words[index].lower(), words[index + 2]))
            index += 3
        else:
            settings.append((words[index].lower(), None))
            index += 1
    return Options(text, origin, settings=tuple(settings))


_VOLTAGE_RE = re.compile(r"^v\(\s*([^),\s]+)\s*\)$", re.IGNORECASE)


def _read_initial(text: str, origin: Origin, keyword: str) -> InitialVoltages:
    words = _words(text)
    voltages: list[tuple[str, Expression]] = []
    index = 0
    while index < len(words):
        if index + 2 < len(words) and words[index + 1] == "=" and words[index] != "=":
            match = _VOLTAGE_RE.match(words[index])
            if match is None:
                if "(" not in words[index]:  # ngspice 39: ".ic syntax error"
                    raise NetlistError(f"cannot read {text.strip()!r}: write {keyword} "
                                       f"v({words[index]})={words[index + 2]} (ngspice refuses a bare node name)")
                break
            node, written = match.group(1), words[index + 2]
            number = try_parse_value(written)
            if number is not None and not math.isfinite(number):
                what = "initial voltage" if keyword == ".ic" else "voltage"
                raise NetlistError(f"the {what} of node {node!r} ({written}) is beyond the "
                                   "floating-point range (about 1.8e308)")
            voltages.append((node, _value(written, keyword)))
            index += 3
            continue
        break
    if index != len(words) or not voltages:
        raise NetlistError(f"cannot read {text.strip()!r}: use {keyword} v(node)=value ...")
    return InitialVoltages(text, origin, voltages=tuple(voltages))


def _crossing(pairs: list[tuple[str, str]], card: str) -> tuple[str, int]:
    for key, value in pairs:
        if key in ("rise", "fall", "cross"):
            if value.lower() == "last":
                return key, -1
            number = try_parse_value(value)
            if number is None or number < 1 or number != int(number):
                raise NetlistError(f"{card}: {key}= needs a positive whole number (got {value!r})")
            return key, int(number)
    return "cross", 1


def _read_measure(text: str, origin: Origin) -> Measure:
    words = _words(text)
    card = ".meas"
    if len(words) < 3 or words[0].lower() not in ("ac", "dc", "tran"):
        raise NetlistError("expects .meas ac|dc|tran NAME FIND|WHEN|TRIG|MAX|MIN|PP|AVG|RMS ...")
    analysis, name, kind = words[0].lower(), words[1], words[2].lower()
    rest = words[3:]
    if kind not in MEASURE_KINDS:
        raise NetlistError(f".meas {name}: {words[2]!r} is not supported (circuitlab reads "
                           f"{', '.join(MEASURE_KINDS)})")

    def scale(key: str, pairs: list[tuple[str, str]]) -> float | None:
        found = [value for k, value in pairs if k == key]
        return _number(found[-1], card) if found else None

    if kind in ("max", "min", "pp", "avg", "rms"):
        positional, pairs = _pairs(rest)
        if len(positional) != 1:
            raise NetlistError(f".meas {name}: {kind} needs one signal, e.g. {kind} v(out) from=0 to=1m")
        return Measure(text, origin, analysis=analysis, name=name, kind=kind, signal=positional[0].lower(),
                       start=scale("from", pairs), stop=scale("to", pairs))
    if kind == "find":
        if len(rest) < 1:
            raise NetlistError(f".meas {name}: find needs a signal")
        signal = rest[0].lower()
        tail = rest[1:]
        if tail and tail[0].lower() == "when":
            when_positional, pairs = _pairs(tail[1:])
            if when_positional or not pairs:
                raise NetlistError(f".meas {name}: expects find SIGNAL when SIGNAL2=LEVEL")
            return Measure(text, origin, analysis=analysis, name=name, kind="find", signal=signal,
                           when_signal=pairs[0][0], level=_number(pairs[0][1], card),
                           crossing=_crossing(pairs[1:], card))
        positional, pairs = _pairs(tail)
        at = scale("at", pairs)
        if positional or at is None:
            raise NetlistError(f".meas {name}: expects find SIGNAL at=VALUE or find SIGNAL when ...")
        return Measure(text, origin, analysis=analysis, name=name, kind="find", signal=signal, at=at)
    if kind == "when":
        positional, pairs = _pairs(rest)
        if positional or not pairs:
            raise NetlistError(f".meas {name}: expects when SIGNAL=LEVEL [rise|fall|cross=N]")
        return Measure(text, origin, analysis=analysis, name=name, kind="when", signal=pairs[0][0],
                       level=_number(pairs[0][1], card), crossing=_crossing(pairs[1:], card),
                       start=scale("from", pairs[1:]), stop=scale("to", pairs[1:]))
    # trig SIGNAL val=V [rise=n] targ SIGNAL val=V [rise=n]
    lowered = [w.lower() for w in rest]
    if "targ" not in lowered or not rest:
        raise NetlistError(f".meas {name}: expects trig SIGNAL val=V [rise=N] targ SIGNAL val=V [rise=N]")
    split = lowered.index("targ")
    trig_words, targ_words = rest[:split], rest[split + 1:]

    def part(part_words: list[str]) -> tuple[str, float, tuple[str, int]]:
        positional, pairs = _pairs(part_words)
        level = scale("val", pairs)
        if len(positional) != 1 or level is None:
            raise NetlistError(f".meas {name}: each of trig and targ needs SIGNAL val=LEVEL")
        return positional[0].lower(), level, _crossing(pairs, card)

    trig_signal, trig_level, trig_crossing = part(trig_words)
    targ_signal, targ_level, targ_crossing = part(targ_words)
    return Measure(text, origin, analysis=analysis, name=name, kind="trig", signal=trig_signal,
                   level=trig_level, crossing=trig_crossing, target=targ_signal,
                   target_level=targ_level, target_crossing=targ_crossing)


def _read_step(text: str, origin: Origin) -> Step:
    words = [w for w in _words(text) if w != "="]
    if words and words[0].lower() == "param":
        words = words[1:]
    if len(words) < 2:
        raise NetlistError("expects .step param NAME START STOP STEP | list V1 V2 ... | dec|oct N START STOP")
    parameter, spec = words[0], words[1:]
    head = spec[0].lower()
    if head == "list":
        values = [_number(w, ".step") for w in spec[1:]]
        if not values:
            raise NetlistError(".step list needs values")
        require("sweep_points", len(values), ".step")
        return Step(text, origin, parameter=parameter, values=tuple(values))
    if head in ("dec", "oct", "lin"):
        if len(spec) != 4:
            raise NetlistError(f"expects .step param NAME {head} POINTS START STOP")
        points = _number(spec[1], ".step")
        values = sweep_values(head, points, _number(spec[2], ".step"), _number(spec[3], ".step"),
                              what=".step")
        return Step(text, origin, parameter=parameter, values=tuple(values.tolist()), log=head != "lin")
    if len(spec) != 3:
        raise NetlistError("expects .step param NAME START STOP STEP")
    start, stop, increment = (_number(w, ".step") for w in spec)
    values = DcSweep(parameter, *(Expression.constant(v) for v in (start, stop, increment))).values()
    return Step(text, origin, parameter=parameter, values=tuple(values.tolist()))


def _read_noise(text: str, origin: Origin) -> Noise:
    words = [w for w in _words(text) if w != "="]
    if len(words) < 6:
        raise NetlistError("expects .noise v(out[,ref]) SOURCE dec|oct|lin POINTS FSTART FSTOP")
    inner = re.match(r"^v\(([^)]*)\)$", words[0], re.IGNORECASE)
    if not inner:
        raise NetlistError(f".noise: the output must be v(node) or v(node,ref) (got {words[0]!r})")
    nodes = [n.strip() for n in inner.group(1).split(",")]
    variation, points, fstart, fstop = _read_frequency_sweep(words[2:6], ".noise")
    return Noise(text, origin, output=nodes[0], reference=nodes[1] if len(nodes) > 1 else None,
                 source=words[1], variation=variation, points=points, fstart=fstart, fstop=fstop)


#: the spellings of the ``.include`` card
INCLUDE_SPELLINGS = (".include", ".inc")


def _read_include(text: str, origin: Origin) -> Include:
    parts = text.split(None, 1)
    if len(parts) < 2:
        raise NetlistError(".include needs a file name", source=origin.source, line=origin.line)
    return Include(text, origin, path=parts[1].strip().strip("\"'"))


def _read_library(text: str, origin: Origin) -> LibraryCall | LibrarySection:
    words = text.split()
    if len(words) == 2:  # ".lib name": a section definition, read only when asked for
        return LibrarySection(text, origin, name=words[1])
    if len(words) == 3:
        return LibraryCall(text, origin, path=words[1].strip("\"'"), section=words[2])
    raise NetlistError("expects .lib FILE SECTION (or .lib SECTION ... .endl in a library file)")


def parse_directive(text: str, origin: Origin | None = None) -> Directive:
    """The typed object of one dot-card (``.control`` blocks included).

    Parameters
    ----------
    text
        The card, continuation lines joined.
    origin
        Where it was read (file, line); errors name it.

    Returns
    -------
    Directive
        :class:`Tran`, :class:`Ac`, :class:`Op`, :class:`Dc`, :class:`Options`,
        :class:`Temp`, :class:`InitialVoltages` (``.ic``, ``.nodeset``),
        :class:`Global`, :class:`Noise`, :class:`Measure`, :class:`Step`,
        :class:`IgnoredAnalysis`, :class:`OutputCard`, :class:`ControlBlock`,
        :class:`Include` (``.include``, ``.inc``), :class:`LibraryCall` (``.lib FILE
        SECTION``) or :class:`LibrarySection` (``.lib SECTION``).  A ``.param`` card
        is read by :func:`~circuitlab.netlist.circuit.read_spice` (:class:`Param`).

    Raises
    ------
    NetlistError
        One line ``file:line: .card: message`` for a card that cannot be read.
    """
    origin = origin or Origin()
    keyword = text.split(None, 1)[0].lower()
    if keyword in INCLUDE_SPELLINGS:
        return _read_include(text, origin)
    try:
        if keyword == ".lib":
            return _read_library(text, origin)
        if keyword == ".param":
            raise NetlistError(".param cards are read with their netlist (read_spice): their values "
                               "may call the netlist's .func definitions")
        if keyword.startswith(".control"):
            return ControlBlock(text, origin)
        if keyword == ".tran":
            return _read_tran(text, origin)
        if keyword == ".ac":
            variation, points, fstart, fstop = _read_frequency_sweep(_words(text), ".ac")
            return Ac(text, origin, variation=variation, points=points, fstart=fstart, fstop=fstop)
        if keyword == ".op":
            return Op(text, origin)
        if keyword == ".dc":
            return _read_dc(text, origin)
        if keyword in OPTIONS_SPELLINGS:
            return _read_options(text, origin)
        if keyword == ".temp":
            return Temp(text, origin, values=tuple(_value(w, ".temp") for w in _words(text) if w != "="))
        if keyword in (".ic", ".nodeset"):
            return _read_initial(text, origin, keyword)
        if keyword == ".global":
            return Global(text, origin, nodes=tuple(text.split()[1:]))
        if keyword in (".meas", ".measure"):
            return _read_measure(text, origin)
        if keyword == ".step":
            return _read_step(text, origin)
        if keyword == ".noise":
            return _read_noise(text, origin)
        if keyword in IGNORED_ANALYSES:
            return IgnoredAnalysis(text, origin)
        if keyword in OUTPUT_CARDS:
            return OutputCard(text, origin)
        if keyword == ".func":
            match = FUNC_RE.match(text)
            if match is None:
                raise NetlistError("expects .func NAME(ARG, ...) = {EXPRESSION}")
            name, arguments, body = match.groups()
            return Func(text, origin, name=name, body=body.strip(),
                        parameters=tuple(a.strip() for a in arguments.split(",") if a.strip()))
    except (NetlistError, ValueParseError) as error:
        raise error.located(source=origin.source, line=origin.line, element=keyword) from None
    raise NetlistError(f"unknown card {text.split(None, 1)[0]!r}", source=origin.source, line=origin.line)


#: the dot-cards :func:`parse_directive` reads (the reader keeps these)
KNOWN_KEYWORDS = frozenset({".tran", ".ac", ".op", ".dc", ".temp", ".ic", ".nodeset", ".global", ".meas",
                            ".measure", ".step", ".noise", ".func", *OPTIONS_SPELLINGS, *IGNORED_ANALYSES,
                            *OUTPUT_CARDS})


def directive_cards(circuit: Any) -> tuple[Directive, ...]:
    """The typed dot-cards of ``circuit`` written back as read (``Circuit.directives``), in netlist order.

    The reader's (:attr:`Circuit.cards`), or, for other directive text (a circuit built or
    edited with ``dataclasses.replace``), that text read here with the origins on record.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit` (or an object with its ``directives``).

    Returns
    -------
    tuple of Directive
        One typed card per non-blank directive.

    Examples
    --------
    >>> import dataclasses
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("t\\nR1 a 0 1k\\n.tran 1u 1m\\n.temp 85\\n")
    >>> [type(card).__name__ for card in directive_cards(circuit)]
    ['Tran', 'Temp']
    >>> [card.keyword for card in directive_cards(dataclasses.replace(circuit, directives=(".op",)))]
    ['.op']
    """
    texts = tuple(getattr(circuit, "directives", ()))
    stored = tuple(card for card in getattr(circuit, "cards", ()) if card.written)
    if tuple(card.text for card in stored) == texts:
        return stored
    origins = dict(getattr(circuit, "directive_origins", ()))
    return tuple(parse_directive(text, origins.get(text)) for text in texts if text.strip())


def netlist_cards(circuit: Any) -> tuple[Directive, ...]:
    """Every typed dot-card of ``circuit``: :func:`directive_cards` and the netlist's structure.

    The structure cards are :class:`Param`, :class:`Include`,
    :class:`LibraryCall` and :class:`LibrarySection`, as the reader met them
    (in netlist order with the others, included files in place).

    Parameters
    ----------
    circuit
        As in :func:`directive_cards`.

    Returns
    -------
    tuple of Directive
        The cards in netlist order; when the directive text was edited after
        reading, the structure cards first, then the edited directives.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("t\\n.param r=1k\\nR1 a 0 {r}\\n.op\\n")
    >>> [type(card).__name__ for card in netlist_cards(circuit)]
    ['Param', 'Op']
    """
    stored = tuple(getattr(circuit, "cards", ()))
    written = directive_cards(circuit)
    if written == tuple(card for card in stored if card.written):
        return stored
    return tuple(card for card in stored if not card.written) + written


def find_cards(circuit: Any, kind: type) -> list[Any]:
    """The typed dot-cards of ``circuit`` of class ``kind`` (e.g. :class:`Tran`), in order.

    Parameters
    ----------
    circuit
        As in :func:`directive_cards`.
    kind
        The directive class wanted (:class:`Param`, :class:`Include`... too).

    Returns
    -------
    list
        The cards of that class, in netlist order (:func:`netlist_cards`).

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("t\\nR1 a 0 1k\\n.tran 1u 1m\\n.temp 85\\n.tran 2u 2m\\n")
    >>> [card.text for card in find_cards(circuit, Tran)]
    ['.tran 1u 1m', '.tran 2u 2m']
    >>> [card.assignments[0][0] for card in find_cards(Circuit.from_spice("t\\nR1 a 0 {r}\\n.param r=1k\\n"), Param)]
    ['r']
    """
    return [card for card in netlist_cards(circuit) if isinstance(card, kind)]


#: SPICE's nominal temperature (TNOM and the default simulation temperature), degC
NOMINAL_CELSIUS = 27.0


def simulation_temperature(circuit: Any) -> tuple[float, float]:
    """The simulation temperature and TNOM in degC: ``.temp T``, ``.options temp=T tnom=T0``.

    As ngspice, ``.temp`` and ``.options temp=`` set the temperature of every
    analysis (the later card wins when both are given) and ``.options tnom=``
    the nominal temperature of models without their own ``TNOM``; both default
    to 27 degC.  A list of temperatures (``.temp 0 27 85``, a sweep in other
    SPICEs) is refused: one temperature per netlist.

    Parameters
    ----------
    circuit
        A :class:`~circuitlab.netlist.circuit.Circuit`.

    Returns
    -------
    (float, float)
        The simulation temperature and TNOM, degrees Celsius.

    Raises
    ------
    NetlistError
        One line naming the card's file and line, for a value that is not a
        number, a list of temperatures, or a temperature at or below 0 K.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> simulation_temperature(Circuit.from_spice("t\\nR1 a 0 1k\\n.temp 85\\n"))
    (85.0, 27.0)
    >>> simulation_temperature(Circuit.from_spice("t\\nR1 a 0 1k\\n.options reltol=1e-4 temp=-20 tnom=25\\n"))
    (-20.0, 25.0)
    >>> simulation_temperature(Circuit.from_spice("t\\nR1 a 0 1k\\n"))
    (27.0, 27.0)
    """
    from circuitlab.values import try_parse_value

    found = {"temp": NOMINAL_CELSIUS, "tnom": NOMINAL_CELSIUS}
    for card in directive_cards(circuit):
        settings: list[tuple[str, list[str]]] = []
        if isinstance(card, Temp):
            settings.append(("temp", [value.text for value in card.values]))
        elif isinstance(card, Options):
            settings += [(key, [value or ""]) for key, value in card.settings if key in ("temp", "tnom")]
        for key, values in settings:
            where = card.where()
            what = "simulation temperature" if key == "temp" else "nominal temperature TNOM"
            if len(values) != 1:
                if not values:
                    raise NetlistError(".temp needs a temperature in degC", **where)
                raise NetlistError(
                    f"one simulation temperature per netlist (got {' '.join(values)}): circuitlab "
                    "does not sweep .temp; run the netlist once per temperature", **where)
            value = try_parse_value(values[0])
            if value is None or not math.isfinite(value):
                raise NetlistError(f"cannot read the {what} {values[0]!r} (degC)", **where)
            if value <= -273.15:
                raise NetlistError(f"the {what} must be above absolute zero (got {value:g} degC)",
                                   **where)
            found[key] = float(value)
    return found["temp"], found["tnom"]
