"""The independent source kinds: ``V`` and ``I`` cards with DC, AC and SIN/PULSE/PWL parts."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import (
    CURRENT_SOURCE,
    VOLTAGE_SOURCE,
    Card,
    Element,
    branch_voltage,
    format_expression,
)
from circuitlab.values import try_parse_value

__all__ = ["Waveform", "VoltageSource", "CurrentSource", "WAVEFORMS", "UNSUPPORTED_WAVEFORMS"]

WAVEFORMS = ("SIN", "PULSE", "PWL")
UNSUPPORTED_WAVEFORMS = ("EXP", "SFFM", "AM", "TRNOISE", "TRRANDOM")


@dataclass(frozen=True)
class Waveform:
    """A transient waveform of an independent source: ``SIN(...)``, ``PULSE(...)``, ``PWL(...)``.

    ``arguments`` are the positional values; ``options`` keeps keyword
    options such as ``file=`` for a PWL read from a two-column file, or ``r=``.
    """

    function: str
    arguments: tuple[Expression, ...] = ()
    options: tuple[tuple[str, str], ...] = ()


def _source_keyword(word: str) -> bool:
    """Whether ``word`` starts a new part of a source specification (not a value)."""
    function = word.upper().split("(", 1)[0]
    return function in ("DC", "AC") + WAVEFORMS + UNSUPPORTED_WAVEFORMS


def _read_source_fields(card: Card) -> tuple[tuple[str, ...], dict[str, object]]:
    """Nodes and field values of ``Vname n+ n- [dc] v [ac mag [phase]] [waveform]``."""
    rest = card.words
    card.need(rest, 2, "two nodes")
    nodes = tuple(rest[:2])
    spec = list(rest[2:])
    fields: dict[str, object] = {}
    index = 0
    expr = card.expression
    while index < len(spec):
        word = spec[index]
        upper = word.upper()
        function = upper.split("(", 1)[0]
        if upper in ("DC", "AC") and index + 1 < len(spec) and spec[index + 1] == "=":
            del spec[index + 1]  # ngspice reads 'dc=0 ac=1 90' as 'dc 0 ac 1 90'
        if upper == "DC":
            if index + 1 >= len(spec):
                raise card.error("'dc' needs a value")
            fields["dc"] = expr(spec[index + 1])
            index += 2
        elif upper == "AC":
            following = spec[index + 1] if index + 1 < len(spec) else None
            if following is None or _source_keyword(following):
                # 'ac' alone or before a waveform / 'dc': ngspice takes magnitude 1
                fields["ac_magnitude"] = expr("1")
                index += 1
                continue
            fields["ac_magnitude"] = expr(following)
            index += 2
            if index < len(spec) and try_parse_value(spec[index]) is not None or (
                index < len(spec) and spec[index].startswith("{")
            ):
                fields["ac_phase"] = expr(spec[index])
                index += 1
        elif function in WAVEFORMS:
            if "(" in word:
                group = word[len(function):]
            elif index + 1 < len(spec) and spec[index + 1].startswith("("):
                index += 1
                group = spec[index]
            else:  # ngspice also reads 'SIN 0 1 1k': the values up to the next keyword or option
                end = index + 1
                while (end < len(spec) and not _source_keyword(spec[end])
                       and not (end + 1 < len(spec) and spec[end + 1] == "=")):
                    end += 1
                if end == index + 1 or word.upper() != function:
                    raise card.error(f"{function} needs its arguments (in parentheses or after it)")
                group = "(" + " ".join(spec[index + 1:end]) + ")"
                index = end - 1
            inner = card.tokens(group.strip()[1:-1])
            positional, pairs = card.split(inner)
            for _key, value in pairs:  # options stay text (written verbatim): warn here
                card.note_value(value.strip("\"'"))
            fields["waveform"] = Waveform(
                function, tuple(expr(t) for t in positional),
                tuple((k.lower(), v.strip("\"'")) for k, v in pairs))
            index += 1
        elif index + 2 < len(spec) + 1 and index + 1 < len(spec) and spec[index + 1] == "=":
            # options written after the parentheses, as ngspice allows: PWL(...) r=0 td=1m
            waveform = fields.get("waveform")
            if waveform is None or index + 2 >= len(spec):
                raise card.error(f"option {word!r} needs a waveform before it and a value")
            card.note_value(spec[index + 2].strip("\"'"))
            fields["waveform"] = Waveform(waveform.function, waveform.arguments,
                                          waveform.options + ((word.lower(), spec[index + 2].strip("\"'")),))
            index += 3
        elif function in UNSUPPORTED_WAVEFORMS:
            raise card.error(f"waveform {function} is not supported (use SIN, PULSE or PWL)")
        elif "dc" not in fields and index == 0:
            fields["dc"] = expr(word)
            index += 1
        else:
            raise card.error(f"unexpected {word!r} in source specification")
    return nodes, fields


@dataclass(frozen=True)
class _IndependentSource(Element):
    dc: Expression | None = None
    ac_magnitude: Expression | None = None
    ac_phase: Expression | None = None
    waveform: Waveform | None = None
    value_fields: ClassVar[tuple[str, ...]] = ("dc", "ac_magnitude", "ac_phase")
    primary_field: ClassVar[str | None] = "dc"
    plain_field: ClassVar[str | None] = "dc"  # 'V1 a 0 5': the DC value
    symbolic: ClassVar[str] = "silent source"

    @classmethod
    def read_card(cls, card):
        nodes, fields = _read_source_fields(card)
        return cls(card.name, nodes, origin=card.origin, **fields)

    def write_card(self, override=None):
        parts = [self.name, " ".join(self.nodes)]
        dc = override if override is not None else self.dc
        if dc is not None:
            parts.append(f"dc {format_expression(dc)}")
        if self.ac_magnitude is not None:
            parts.append(f"ac {format_expression(self.ac_magnitude)}")
            if self.ac_phase is not None:
                parts.append(format_expression(self.ac_phase))
        if self.waveform is not None:
            waveform = self.waveform
            arguments = " ".join(format_expression(a) for a in waveform.arguments)
            options = " ".join(f"{k}={v}" for k, v in waveform.options)
            # ngspice reads keyword options (PWL r= td=) after the parentheses
            parts.append(f"{waveform.function}({arguments})" + (f" {options}" if options else ""))
        return " ".join(parts)

    def excitation(self, values: Mapping[str, Any]) -> tuple[Any, Any]:
        """(DC value, AC phasor) of this source from evaluated ``values``."""
        import cmath

        dc = values.get("dc", 0)
        magnitude = values.get("ac_magnitude", 0)
        phase = values.get("ac_phase", 0)
        if isinstance(phase, (int, float)) and isinstance(magnitude, (int, float)):
            ac = magnitude * cmath.exp(1j * phase * cmath.pi / 180) if phase else magnitude
        else:  # arrays or sympy
            try:
                import numpy

                ac = magnitude * numpy.exp(1j * numpy.deg2rad(phase))
            except TypeError:
                import sympy

                ac = magnitude * sympy.exp(sympy.I * sympy.pi * phase / 180)
        return dc, ac


@dataclass(frozen=True)
class VoltageSource(_IndependentSource):
    """``Vname n+ n- [dc] v [ac mag [phase]] [SIN(...)|PULSE(...)|PWL(...)]``."""

    letter: ClassVar[str] = "V"
    kind: ClassVar[str] = "voltage source"
    category: ClassVar[str] = VOLTAGE_SOURCE
    branch_count: ClassVar[int] = 1
    dc_paths = ((0, 1),)
    voltage_defining = ((0, 1),)

    def stamp(self, stamper, nodes, branches, values, branch_of):
        branch_voltage(stamper, nodes[0], nodes[1], branches[0])
        dc, ac = self.excitation(values)
        stamper.add_source(branches[0], dc=dc, ac=ac, name=self.name)


@dataclass(frozen=True)
class CurrentSource(_IndependentSource):
    """``Iname n+ n- ...``: current flows from n+ through the source to n-."""

    letter: ClassVar[str] = "I"
    kind: ClassVar[str] = "current source"
    category: ClassVar[str] = CURRENT_SOURCE

    def stamp(self, stamper, nodes, branches, values, branch_of):
        dc, ac = self.excitation(values)
        stamper.add_source(nodes[0], dc=-dc, ac=-ac, name=self.name)
        stamper.add_source(nodes[1], dc=dc, ac=ac, name=self.name)
