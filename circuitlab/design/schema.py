"""Reading ``design.toml`` and validating it against the schema (designs/README.md, "design.toml schema").

Every problem is a :class:`~circuitlab.errors.DesignError` with a one-line message naming the
file, the line and the key: ``designs/slip_stage/design.toml:14: [spec.fc1_hz].tolerance:
expected a number or a percentage like "2%", got true``.
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from circuitlab.design.adc import adc_section
from circuitlab.design.board import board_section
from circuitlab.design.macromodels import Macromodel, measured_circuit, read_macromodel
from circuitlab.design.model import (
    CHECK_IDS,
    CHECK_OPTIONS,
    PACKAGE_RATINGS_W,
    ChecksConfig,
    Design,
    FsrPart,
    IoSpec,
    Measure,
    Parts,
    Spec,
    Target,
    Tolerance,
    ToleranceRule,
)
from circuitlab.errors import CircuitlabError, DesignError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.io.inputs import input_size, read_input_text
from circuitlab.models.opamp_parts import limits_at, lookup_part, parts as opamp_parts
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.elements import OpAmp
from circuitlab.tolerance_text import parse_tolerance
from circuitlab.values import E_SERIES, try_parse_value

__all__ = ["load_design", "parse_tolerance", "parse_tc", "DESIGN_FILE", "MAX_TOML_NESTING",
           "ALLOW_OUTSIDE_ENV"]

DESIGN_FILE = "design.toml"

#: Op-amp models a ``[parts.opamps]`` library part may stand in for (the part supplies the figures).
GENERIC_OPAMPS = ("TL074", "OPAMP_1POLE")

SECTIONS = ("design", "io", "spec", "tolerances", "parts", "series", "checks", "board", "explore", "adc")  # [explore]: read by circuitlab.explore
SPEC_CONDITIONS = ("band_hz", "sampling_rate_hz", "rails_v", "input_amplitude_v", "force_range_n")
TARGET_KEYS = ("target", "tolerance", "min", "max", "unit", "formula", "measure", "note")
MEASURE_KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # kind: (required keys, optional keys) besides kind, node, ideal_opamps
    "gain": (("at_hz",), ()),
    "gain_db": (("at_hz",), ()),
    "slope": (("from_hz", "to_hz"), ()),
    "pole": ((), ("pole", "near_hz", "after")),
    "zeta": ((), ("near_hz", "after")),
    "corner": ((), ("edge", "reference")),
    "attenuation_db": (("at_hz",), ()),
    "dc": ((), ("values",)),
    "dc_slope": (("param", "from", "to"), ("values",)),
}
DISTRIBUTIONS = ("gaussian", "uniform", "truncated_gaussian", "lognormal")
#: laws bounded at ±tolerance: a half-range of 100 % or more reaches values <= 0
BOUNDED_DISTRIBUTIONS = ("uniform", "truncated_gaussian")


#: fewest standard deviations a Gaussian or lognormal tolerance may span
MIN_SIGMAS = 0.5
#: deepest dotted table name whose line is searched for a message
_MAX_TABLE_PARTS = 16
#: deepest nesting of arrays and inline tables accepted in design.toml (the schema needs 3)
MAX_TOML_NESTING = 32
#: opt-out of the containment of design paths (CLI and API alike): set to 1
ALLOW_OUTSIDE_ENV = "CIRCUITLAB_ALLOW_OUTSIDE_PATHS"


def _nesting(text: str) -> tuple[int, int]:
    """``(depth, line)``: the deepest array/inline-table nesting of TOML ``text`` and its first line.

    A linear scan that skips strings and comments, so that the parser (recursive
    for nested values) is never handed more than :data:`MAX_TOML_NESTING` levels.
    Table headers (``[a]``, ``[[a]]``) count too, which is harmless.
    """
    depth = deepest = 0
    line = where = 1
    index, size = 0, len(text)
    while index < size:
        char = text[index]
        if char == "\n":
            line += 1
        elif char == "#":
            end = text.find("\n", index)
            index = size if end < 0 else end
            continue
        elif char in "\"'":
            triple = text.startswith(char * 3, index)
            quote = char * 3 if triple else char
            cursor = index + len(quote)
            closed = True
            while True:
                end = text.find(quote, cursor)
                newline = -1 if triple else text.find("\n", cursor)
                if end < 0 or (newline >= 0 and newline < end):  # unterminated: the parser says so
                    end, closed = (newline if newline >= 0 else size), False
                    break
                if char == '"' and _escaped(text, end):
                    cursor = end + 1
                    continue
                break
            line += text.count("\n", index, end)
            index = end + len(quote) if closed else end
            if triple:  # a closing run of up to two extra quotes belongs to the string
                while index < size and text[index] == char:
                    index += 1
            continue
        elif char in "[{":
            depth += 1
            if depth > deepest:
                deepest, where = depth, line
        elif char in "]}":
            depth = max(depth - 1, 0)
        index += 1
    return deepest, where


def _escaped(text: str, index: int) -> bool:
    """Whether the character at ``index`` follows an odd run of backslashes."""
    count = 0
    while index - count - 1 >= 0 and text[index - count - 1] == "\\":
        count += 1
    return count % 2 == 1


class _Context:
    """File name, raw text (for line numbers) and the netlist, while validating."""

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.lines = text.splitlines()
        self.circuit: Circuit | None = None

    def line_of(self, table: str, key: str | None = None) -> int | None:
        """Best-effort line of ``key`` inside ``[table]`` (or of the table header)."""
        parts = table.split(".") if table else []
        if len(parts) > _MAX_TABLE_PARTS:  # a key of many dots: not worth a quadratic search
            return None
        start = 0
        if table:
            found = self._header_line(parts)
            while found is None and len(parts) > 1:  # inline table: parent.key = {...}
                parent, key = parts[:-1], parts[-1]
                if self._header_line(parent) is not None or len(parent) == 1:
                    return self.line_of(".".join(parent), key)
                parts = parent
            if found is None:
                return None
            start = found
            if key is None:
                return found + 1
        if key is None:
            return None
        pattern = re.compile(r"^\s*(\"?)" + re.escape(key) + r"\1\s*=")
        inline = re.compile(r"[{,]\s*(\"?)" + re.escape(key) + r"\1\s*=")
        for index in range(start + (1 if table else 0), len(self.lines)):
            line = self.lines[index]
            if index > start and re.match(r"^\s*\[", line) and table:
                break
            if pattern.match(line) or (table and inline.search(line)):
                return index + 1
        return None

    def _header_line(self, parts: list[str]) -> int | None:
        header = re.compile(r"^\s*\[\s*" + r"\s*\.\s*".join(re.escape(p) for p in parts) + r"\s*\]")
        return next((i for i, line in enumerate(self.lines) if header.match(line)), None)

    def error(self, where: str, message: str, *, table: str = "", key: str | None = None) -> DesignError:
        # a message quotes keys and values of the file: never a whole file of them
        return DesignError(_shortened(message, 600), source=str(self.path), line=self.line_of(table, key),
                           element=_shortened(where, 120))


def _where(table: str, key: str | None = None) -> str:
    return f"[{table}]" + (f".{key}" if key else "") if table else (key or "")


def _type_name(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f'"{_shortened(value)}"'
    return _shortened(repr(value))


def _shortened(text: str, limit: int = 60) -> str:
    """``text`` cut to ``limit`` characters: a message quotes a value, never a whole file of it."""
    return text if len(text) <= limit else text[:limit] + f"... ({len(text):,} characters)"


def _check_keys(ctx: _Context, table: str, data: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    for key in data:
        if key not in allowed:
            raise ctx.error(_where(table, key), f"unknown key (allowed: {', '.join(allowed)})",
                            table=table, key=key)


def _string(ctx: _Context, table: str, data: Mapping[str, Any], key: str, *, required: bool = False,
            default: str | None = None) -> str | None:
    if key not in data:
        if required:
            raise ctx.error(_where(table, key), "missing required key", table=table)
        return default
    value = data[key]
    if not isinstance(value, str) or not value.strip():
        raise ctx.error(_where(table, key), f"expected a non-empty string, got {_type_name(value)}",
                        table=table, key=key)
    return value.strip()


#: largest magnitude accepted for a quantity of each kind in design.toml: far above any sensor
#: front end, far below where float arithmetic overflows in the analyses
LIMITS = {
    "frequency": (1e12, "Hz"),       # sampling rates, band edges, measurement frequencies
    "voltage": (1e4, "V"),           # rails, input amplitudes
    "force": (1e6, "N"),
    "relative": (10.0, ""),          # part tolerances: 1000 %
    "sigmas": (20.0, ""),
    "tc": (0.1, "1/K"),
    "temperature": (1000.0, "°C"),
}


def _bounded(ctx: _Context, table: str, key: str, value: float, kind: str, *, low: float | None = None) -> float:
    """``value`` when ``low <= |value| <= LIMITS[kind]`` (one located line otherwise)."""
    limit, unit = LIMITS[kind]
    shown = f"{limit:g} {unit}".strip()
    if abs(value) > limit:
        raise ctx.error(_where(table, key), f"{value:g} is beyond the accepted range (|value| <= {shown})",
                        table=table, key=key)
    if low is not None and value < low:
        raise ctx.error(_where(table, key), f"{value:g} is below the accepted minimum {low:g}",
                        table=table, key=key)
    return value


def _number(ctx: _Context, table: str, key: str, value: Any, *, positive: bool = False,
            kind: str | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        parsed = try_parse_value(value) if isinstance(value, str) else None
        if parsed is None:
            raise ctx.error(_where(table, key), f"expected a number, got {_type_name(value)}",
                            table=table, key=key)
        value = parsed
    value = float(value)
    if not math.isfinite(value):
        raise ctx.error(_where(table, key), "expected a finite number", table=table, key=key)
    if positive and value <= 0:
        raise ctx.error(_where(table, key), f"expected a number > 0, got {value:g}", table=table, key=key)
    if kind is not None:
        _bounded(ctx, table, key, value, kind)
    return value


def _pair(ctx: _Context, table: str, key: str, value: Any, *, increasing: bool = True,
          positive: bool = False, kind: str | None = None) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.error(_where(table, key), f"expected a list of two numbers [low, high], got "
                        f"{_type_name(value)}", table=table, key=key)
    low, high = (_number(ctx, table, key, v, positive=positive, kind=kind) for v in value)
    if increasing and not low < high:
        raise ctx.error(_where(table, key), f"expected low < high, got [{low:g}, {high:g}]",
                        table=table, key=key)
    return low, high


def _string_list(ctx: _Context, table: str, key: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ctx.error(_where(table, key), f"expected a list of strings, got {_type_name(value)}",
                        table=table, key=key)
    return tuple(value)


# ------------------------------------------------------------------ sections
def _design_section(ctx: _Context, data: Any) -> tuple[str, str, str]:
    if not isinstance(data, dict):
        raise ctx.error("[design]", "missing required table [design] (name, description, netlist)")
    _check_keys(ctx, "design", data, ("name", "description", "netlist"))
    name = _string(ctx, "design", data, "name", required=True)
    description = _string(ctx, "design", data, "description", default="") or ""
    netlist = _string(ctx, "design", data, "netlist", required=True)
    return name, description, netlist  # type: ignore[return-value]


def _node_exists(ctx: _Context, table: str, key: str, node: str) -> None:
    circuit = ctx.circuit
    assert circuit is not None
    if node == "0" or node.lower() == "gnd":
        raise ctx.error(_where(table, key), "ground is not a valid output node", table=table, key=key)
    if node.lower() not in {n.lower() for n in circuit.nodes}:
        known = ", ".join(circuit.nodes[:14])
        raise ctx.error(_where(table, key), f"unknown node {node!r} (nodes: {known})", table=table, key=key)


def _params(circuit: Circuit) -> dict[str, str]:
    return {name.lower(): name for name, _ in circuit.params}


def _io_section(ctx: _Context, data: Any) -> IoSpec:
    if not isinstance(data, dict):
        raise ctx.error("[io]", "missing required table [io] (at least output = \"NODE\")")
    table = "io"
    _check_keys(ctx, table, data, ("input", "output", "outputs", "envelope", "sampled", "analysis",
                                   "dc_param", "dc_range"))
    circuit = ctx.circuit
    assert circuit is not None
    output = _string(ctx, table, data, "output", required=True)
    _node_exists(ctx, table, "output", output)  # type: ignore[arg-type]
    source = _string(ctx, table, data, "input")
    if source is not None:
        element = next((e for e in circuit.elements if e.name.lower() == source.lower()), None)
        if element is None or not registry.is_source(element):
            raise ctx.error(_where(table, "input"), f"{source!r} is not an independent source of the netlist",
                            table=table, key="input")
    outputs = _string_list(ctx, table, "outputs", data["outputs"]) if "outputs" in data else ()
    for node in outputs:
        _node_exists(ctx, table, "outputs", node)
    envelope = _string(ctx, table, data, "envelope")
    if envelope is not None:
        _node_exists(ctx, table, "envelope", envelope)
    sampled = _string(ctx, table, data, "sampled")
    if sampled is not None:
        _node_exists(ctx, table, "sampled", sampled)
    analysis = _string(ctx, table, data, "analysis", default="ac")
    if analysis not in ("ac", "dc"):
        raise ctx.error(_where(table, "analysis"), f'expected "ac" or "dc", got "{analysis}"',
                        table=table, key="analysis")
    dc_param = _string(ctx, table, data, "dc_param")
    if dc_param is not None and dc_param.lower() not in _params(circuit):
        raise ctx.error(_where(table, "dc_param"), f"no .param {dc_param!r} in the netlist",
                        table=table, key="dc_param")
    dc_range = _pair(ctx, table, "dc_range", data["dc_range"]) if "dc_range" in data else None
    if analysis == "dc" and dc_param is None:
        raise ctx.error(_where(table, "dc_param"), 'analysis = "dc" needs dc_param (the swept .param)',
                        table=table)
    if analysis == "ac" and source is None:
        raise ctx.error(_where(table, "input"), 'analysis = "ac" needs input (the AC source)', table=table)
    return IoSpec(output=output, input=source, outputs=outputs, envelope=envelope,  # type: ignore[arg-type]
                  sampled=sampled, analysis=analysis, dc_param=dc_param, dc_range=dc_range)  # type: ignore[arg-type]


def _bounds(ctx: _Context, table: str, data: Mapping[str, Any]) -> tuple[float | None, float | None, float | None, str | None]:
    target = _number(ctx, table, "target", data["target"]) if "target" in data else None
    tolerance_text = None
    low = high = None
    if "tolerance" in data:
        if target is None:
            raise ctx.error(_where(table, "tolerance"), "tolerance needs a target", table=table, key="tolerance")
        raw = data["tolerance"]
        if isinstance(raw, str):
            try:
                relative = parse_tolerance(raw)
            except ValueParseError:
                raise ctx.error(_where(table, "tolerance"),
                                f'expected a number or a percentage like "2%", got {_type_name(raw)}',
                                table=table, key="tolerance") from None
            half = abs(target) * relative
            tolerance_text = raw.strip()
        elif isinstance(raw, (int, float)) and not isinstance(raw, bool):
            half = _number(ctx, table, "tolerance", raw)
            if half < 0:
                raise ctx.error(_where(table, "tolerance"), "tolerance must be >= 0", table=table, key="tolerance")
            tolerance_text = f"{half:g}"
        else:
            raise ctx.error(_where(table, "tolerance"),
                            f'expected a number or a percentage like "2%", got {_type_name(raw)}',
                            table=table, key="tolerance")
        low, high = target - half, target + half
    if "min" in data:
        low = _number(ctx, table, "min", data["min"])
    if "max" in data:
        high = _number(ctx, table, "max", data["max"])
    if target is not None and low is None and high is None:
        raise ctx.error(_where(table), "a target needs a tolerance, min or max", table=table)
    if low is None and high is None:
        raise ctx.error(_where(table), "a target needs target + tolerance, or min and/or max", table=table)
    if low is not None and high is not None and low > high:
        raise ctx.error(_where(table), f"min {low:g} > max {high:g}", table=table)
    return target, low, high, tolerance_text


def _formula(ctx: _Context, table: str, text: Any, known: set[str]) -> Expression:
    if not isinstance(text, str):
        raise ctx.error(_where(table, "formula"), f"expected a string, got {_type_name(text)}",
                        table=table, key="formula")
    try:
        expression = Expression.parse(text)
    except ValueParseError as error:
        raise ctx.error(_where(table, "formula"), error.message, table=table, key="formula") from None
    for name in sorted(expression.names()):
        if name.lower() not in known:
            raise ctx.error(_where(table, "formula"),
                            f"formula refers to {name!r}, which is neither an element nor a .param of the netlist",
                            table=table, key="formula")
    return expression


def _measure(ctx: _Context, table: str, data: Any, default_node: str) -> Measure:
    mtable = f"{table}.measure"
    if not isinstance(data, dict):
        raise ctx.error(_where(table, "measure"), f"expected a table {{kind = ..., ...}}, got {_type_name(data)}",
                        table=table, key="measure")
    kind = data.get("kind")
    if kind not in MEASURE_KINDS:
        raise ctx.error(_where(mtable, "kind"), f"expected one of {', '.join(MEASURE_KINDS)}, got "
                        f"{_type_name(kind)}", table=table, key="measure")
    required, optional = MEASURE_KINDS[kind]
    _check_keys(ctx, mtable, data, ("kind", "node", "ideal_opamps") + required + optional)
    for key in required:
        if key not in data:
            raise ctx.error(_where(mtable, key), f"measure kind {kind!r} needs {key!r}", table=table, key="measure")
    node = _string(ctx, mtable, data, "node", default=default_node)
    _node_exists(ctx, mtable, "node", node)  # type: ignore[arg-type]
    ideal = data.get("ideal_opamps", False)
    if not isinstance(ideal, bool):
        raise ctx.error(_where(mtable, "ideal_opamps"), f"expected true or false, got {_type_name(ideal)}",
                        table=table, key="measure")
    options: dict[str, Any] = {}
    circuit = ctx.circuit
    assert circuit is not None
    params = _params(circuit)
    elements = {e.name.lower() for e in circuit.elements}
    for key in required + optional:
        if key not in data:
            continue
        value = data[key]
        if key in ("at_hz", "from_hz", "to_hz", "near_hz"):
            options[key] = _number(ctx, mtable, key, value, positive=True, kind="frequency")
        elif key in ("from", "to"):
            options[key] = _number(ctx, mtable, key, value)
        elif key == "after":
            if not isinstance(value, str):
                raise ctx.error(_where(mtable, key), f"expected a node name, got {_type_name(value)}",
                                table=table, key="measure")
            _node_exists(ctx, mtable, key, value)
            options[key] = value
        elif key == "param":
            if not isinstance(value, str) or value.lower() not in params:
                raise ctx.error(_where(mtable, key), f"no .param {value!r} in the netlist", table=table, key="measure")
            options[key] = value
        elif key == "pole":
            if value not in ("real", "complex", "any"):
                raise ctx.error(_where(mtable, key), f'expected "real", "complex" or "any", got {_type_name(value)}',
                                table=table, key="measure")
            options[key] = value
        elif key == "reference":
            if value not in ("peak", "ideal_peak"):
                raise ctx.error(_where(mtable, key), f'expected "peak" or "ideal_peak", got {_type_name(value)}',
                                table=table, key="measure")
            options[key] = value
        elif key == "edge":
            if value not in ("low", "high"):
                raise ctx.error(_where(mtable, key), f'expected "low" or "high", got {_type_name(value)}',
                                table=table, key="measure")
            options[key] = value
        elif key == "values":
            if not isinstance(value, dict):
                raise ctx.error(_where(mtable, key), f"expected a table of substitutions, got {_type_name(value)}",
                                table=table, key="measure")
            substitutions = {}
            for name, raw in value.items():
                if name.lower() not in params and name.lower() not in elements:
                    raise ctx.error(_where(mtable, f"values.{name}"),
                                    f"no element or .param named {name!r}", table=table, key="measure")
                substitutions[name] = _number(ctx, mtable, f"values.{name}", raw)
            options[key] = substitutions
    if kind in ("slope",) and not options["from_hz"] < options["to_hz"]:
        raise ctx.error(_where(mtable, "to_hz"), "expected from_hz < to_hz", table=table, key="measure")
    if kind == "dc_slope" and options["from"] == options["to"]:
        raise ctx.error(_where(mtable, "to"), "expected from != to", table=table, key="measure")
    return Measure(kind=kind, node=node, options=options, ideal_opamps=ideal)  # type: ignore[arg-type]


def _spec_section(ctx: _Context, data: Any, io: IoSpec) -> Spec:
    if data is None:
        return Spec()
    if not isinstance(data, dict):
        raise ctx.error("[spec]", f"expected a table, got {_type_name(data)}")
    table = "spec"
    conditions: dict[str, Any] = {}
    targets: list[Target] = []
    circuit = ctx.circuit
    assert circuit is not None
    known = {e.name.lower() for e in circuit.elements} | set(_params(circuit))
    known |= {f"{e.name}.{inner.name}".lower() for e in circuit.elements if registry.is_subcircuit(e)
              for definition in [circuit.subcircuit(getattr(e, "subcircuit", ""))] if definition
              for inner in definition.elements}
    for key, value in data.items():
        if key in SPEC_CONDITIONS:
            if key == "band_hz":
                low, high = _pair(ctx, table, key, value, kind="frequency")
                if low < 0:
                    raise ctx.error(_where(table, key), "band edges must be >= 0 Hz", table=table, key=key)
                conditions[key] = (low, high)
            elif key == "rails_v":
                conditions[key] = _pair(ctx, table, key, value, kind="voltage")
            elif key == "force_range_n":
                conditions[key] = _pair(ctx, table, key, value, positive=True, kind="force")
            else:
                kind = "frequency" if key == "sampling_rate_hz" else "voltage"
                conditions[key] = _number(ctx, table, key, value, positive=True, kind=kind)
            continue
        if not isinstance(value, dict):
            raise ctx.error(_where(table, key),
                            f"unknown key (operating conditions are {', '.join(SPEC_CONDITIONS)}; "
                            "anything else must be a target table {target = ..., tolerance = ..., formula = ...})",
                            table=table, key=key)
        ttable = f"{table}.{key}"
        _check_keys(ctx, ttable, value, TARGET_KEYS)
        target, low, high, tolerance_text = _bounds(ctx, ttable, value)
        formula = _formula(ctx, ttable, value["formula"], known) if "formula" in value else None
        measure = _measure(ctx, ttable, value["measure"], io.output) if "measure" in value else None
        if formula is None and measure is None:
            raise ctx.error(_where(ttable), "a target needs a formula or a measure (or both)", table=ttable)
        unit = _string(ctx, ttable, value, "unit", default="") or ""
        note = _string(ctx, ttable, value, "note", default="") or ""
        targets.append(Target(name=key, target=target, low=low, high=high, tolerance_text=tolerance_text,
                              unit=unit, formula=formula, measure=measure, note=note))
    return Spec(targets=tuple(targets), **conditions)


def _tolerance_names(circuit: Circuit) -> list[str]:
    """Names a ``[tolerances]`` key may match: top-level elements, flattened subcircuit paths, ``.param``s."""
    names = [e.name for e in circuit.elements if e.primary_field is not None]
    if circuit.subcircuits:
        try:
            flat = circuit.flatten(check=False)
        except CircuitlabError:
            flat = None  # the netlist's own error is reported where the circuit is used
        if flat is not None:
            names += [f.path for f in flat.elements if "." in f.path and f.element.primary_field is not None]
    return names + [n for n, _ in circuit.params]


def _element_names(circuit: Circuit) -> dict[str, Any]:
    return {e.name.lower(): e for e in circuit.elements}


TOLERANCE_KEYS = ("tolerance", "distribution", "sigmas", "common", "tc", "ratio")
_TC_RE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(ppm|%)?\s*(?:/\s*(?:K|°C|C))?\s*$")


def parse_tc(value: Any) -> float | None:
    """A temperature coefficient in 1/K: ``"-750ppm"``, ``"100 ppm/K"``, ``"0.01%/K"`` or a number (1/K).

    Returns ``None`` when ``value`` cannot be read.

    Parameters
    ----------
    value
        Text with ``ppm`` or ``%`` (per kelvin; ``/K`` or ``/°C`` may follow) or a number in 1/K.

    Examples
    --------
    >>> parse_tc("-750ppm"), parse_tc("250 ppm/K"), parse_tc(3e-5), parse_tc("fast")
    (-0.00075, 0.00025, 3e-05, None)
    """
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        number = float(value)
    elif isinstance(value, str):
        match = _TC_RE.match(value)
        if not match:
            return None
        number = float(match.group(1)) * {None: 1.0, "ppm": 1e-6, "%": 1e-2}[match.group(2)]
    else:
        return None
    return number if math.isfinite(number) else None


def _temperature_range(ctx: _Context, value: Any) -> tuple[float, float]:
    table, key = "tolerances", "temperature"
    if not isinstance(value, list) or len(value) != 2:
        raise ctx.error(_where(table, key), f"expected the board temperature range [t_min, t_max] in °C, got "
                        f"{_type_name(value)}", table=table, key=key)
    low, high = (_number(ctx, table, key, v, kind="temperature") for v in value)
    if low > high:
        raise ctx.error(_where(table, key), f"expected t_min <= t_max, got [{low:g}, {high:g}]",
                        table=table, key=key)
    if low < -273.15:
        raise ctx.error(_where(table, key), f"{low:g} °C is below absolute zero", table=table, key=key)
    return low, high


def _tolerances_section(ctx: _Context, data: Any) -> tuple[tuple[ToleranceRule, ...], tuple[float, float] | None]:
    if data is None:
        return (), None
    table = "tolerances"
    if not isinstance(data, dict):
        raise ctx.error("[tolerances]", f"expected a table, got {_type_name(data)}")
    circuit = ctx.circuit
    assert circuit is not None
    # flattened paths too: a key may name subcircuit internals (X3.C1, X*.R2)
    names = _tolerance_names(circuit)
    temperature = _temperature_range(ctx, data["temperature"]) if "temperature" in data else None
    rules = []
    for pattern, raw in data.items():
        if pattern == "temperature":
            continue
        rule_table = f"{table}.{pattern}"

        def fail(key: str | None, message: str) -> DesignError:
            if key is None:
                return ctx.error(_where(table, pattern), message, table=table, key=pattern)
            return ctx.error(_where(rule_table, key), message, table=rule_table, key=key)

        distribution, sigmas = "gaussian", 3.0

        def relative(key: str | None, text: Any) -> float:
            try:
                value = parse_tolerance(text)
            except ValueParseError as error:
                raise fail(key, error.message) from None
            if value > LIMITS["relative"][0]:
                raise fail(key, f"{value * 100:g} % is beyond the accepted range (at most "
                                f"{LIMITS['relative'][0] * 100:g} %)")
            return value

        common = ratio = None
        tc = None
        if isinstance(raw, dict):
            _check_keys(ctx, rule_table, raw, TOLERANCE_KEYS)
            if not any(key in raw for key in ("tolerance", "common", "tc", "ratio")):
                raise fail(None, "give tolerance, and/or common (one reel), ratio (matched network) or tc")
            distribution = raw.get("distribution", "gaussian")
            if distribution not in DISTRIBUTIONS:
                raise fail("distribution", f"expected one of {', '.join(DISTRIBUTIONS)}, got {_type_name(distribution)}")
            if "sigmas" in raw:
                sigmas = _number(ctx, rule_table, "sigmas", raw["sigmas"], positive=True, kind="sigmas")
                _bounded(ctx, rule_table, "sigmas", sigmas, "sigmas", low=MIN_SIGMAS)
            own = (Tolerance(relative("tolerance", raw["tolerance"]), distribution, sigmas)
                   if "tolerance" in raw else None)
            if "common" in raw:
                common = Tolerance(relative("common", raw["common"]), distribution, sigmas)
            if "ratio" in raw:
                if own is not None:
                    raise fail("ratio", "a matched network's ratio replaces its members' own tolerance: give ratio "
                                        "(and common for the network's absolute tolerance), not tolerance")
                ratio = Tolerance(relative("ratio", raw["ratio"]), distribution, sigmas)
            if "tc" in raw:
                tc = parse_tc(raw["tc"])
                if tc is None:
                    raise fail("tc", 'expected a temperature coefficient like "-750ppm" (per K) or a number in '
                                     f"1/K, got {_type_name(raw['tc'])}")
                if abs(tc) > LIMITS["tc"][0]:
                    raise fail("tc", f"{tc * 1e6:g} ppm/K is beyond the accepted range (|tc| <= "
                                     f"{LIMITS['tc'][0] * 1e6:g} ppm/K)")
                if temperature is None:
                    raise fail("tc", "a temperature coefficient needs the board temperature range: add "
                                     "temperature = [t_min, t_max] (°C) to [tolerances]")
        else:
            own = Tolerance(relative(None, raw), distribution, sigmas)
        rule = ToleranceRule(pattern, own, common=common, tc=tc, ratio=ratio)
        members = [name for name in names if rule.matches(name)]
        if not members:
            raise fail(None, f"pattern {pattern!r} matches no element or .param of the netlist")
        if ratio is not None and len(members) < 2:
            raise fail("ratio", f"a matched network needs at least two members ({pattern!r} matches only "
                                f"{members[0]})")
        for key, law in (("tolerance", own), ("common", common), ("ratio", ratio)):
            if law is not None:
                _check_physical(ctx, rule_table if isinstance(raw, dict) else table,
                                key if isinstance(raw, dict) else pattern, law, rule, circuit)
        if tc is not None and temperature is not None:
            drift = min(1 + tc * (temperature[0] - 25.0), 1 + tc * (temperature[1] - 25.0))
            if drift <= 0:
                raise fail("tc", f"{tc * 1e6:g} ppm/K over {temperature[0]:g}..{temperature[1]:g} °C takes the "
                                 f"values to {drift * 100:.3g} % (<= 0)")
        rules.append(rule)
    return tuple(rules), temperature


def _check_physical(ctx: _Context, table: str, key: str, tolerance: Tolerance, rule: ToleranceRule,
                    circuit: Circuit) -> None:
    """A bounded law of 100 % or more on a resistor, capacitor or inductor reaches values <= 0."""
    if tolerance.distribution not in BOUNDED_DISTRIBUTIONS or tolerance.relative < 1:
        return
    element = next((e for e in circuit.elements if registry.is_passive(e) and rule.matches(e.name)), None)
    if element is None:
        return
    reach = "zero" if tolerance.relative == 1 else "negative values"
    raise ctx.error(_where(table, key),
                    f"{tolerance.distribution.replace('_', ' ')} ±{tolerance.relative * 100:g} % reaches {reach} "
                    f"of {element.name}; use a tolerance below 100 % or distribution = \"lognormal\"",
                    table=table, key=key)


def _parts_section(ctx: _Context, data: Any) -> Parts:
    if data is None:
        return Parts()
    table = "parts"
    if not isinstance(data, dict):
        raise ctx.error("[parts]", f"expected a table, got {_type_name(data)}")
    _check_keys(ctx, table, data, ("opamps", "diodes", "fsr", "off_board", "package", "packages"))
    circuit = ctx.circuit
    assert circuit is not None
    elements = _element_names(circuit)
    opamps: dict[str, str] = {}
    macromodels: dict[str, Macromodel] = {}
    for name, model in (data.get("opamps") or {}).items():
        element = elements.get(name.lower())
        if not registry.is_opamp(element):
            raise ctx.error(_where("parts.opamps", name), f"{name!r} is not an op-amp instance of the netlist",
                            table="parts.opamps", key=name)
        if isinstance(model, dict) and element.model.upper() in GENERIC_OPAMPS:  # circuitlab/design/macromodels.py
            macromodels[element.name] = read_macromodel(
                lambda message, name=name: ctx.error(_where("parts.opamps", name), message,
                                                     table="parts.opamps", key=name),
                ctx.path.parent, name, model)
            continue
        if not isinstance(model, str) or not _part_fits(element, model):
            raise ctx.error(_where("parts.opamps", name),
                            f"the netlist makes {name} a {element.model}, not {_type_name(model)} (a part of "
                            f"the op-amp library may replace a generic {' or '.join(GENERIC_OPAMPS)} instance; "
                            f"parts: {', '.join(opamp_parts())})", table="parts.opamps", key=name)
        opamps[element.name] = model.upper() if lookup_part(model) else model
    diodes: dict[str, str] = {}
    for name, part in (data.get("diodes") or {}).items():
        element = elements.get(name.lower())
        if not registry.is_diode(element):
            raise ctx.error(_where("parts.diodes", name), f"{name!r} is not a diode of the netlist",
                            table="parts.diodes", key=name)
        if not isinstance(part, str) or not part:
            raise ctx.error(_where("parts.diodes", name), f"expected a part number string, got {_type_name(part)}",
                            table="parts.diodes", key=name)
        if circuit.model(element.model) is None:
            raise ctx.error(_where("parts.diodes", name), f"the netlist has no .model {element.model} for {name}",
                            table="parts.diodes", key=name)
        model_part = _diode_part_of_model(element.model)
        if model_part is not None and not _same_diode(part, model_part):
            raise ctx.error(_where("parts.diodes", name),
                            f"{part!r} contradicts the netlist: {name} uses .model {element.model} (a {model_part}); "
                            f"name the part the model describes, or give {name} a {part} model",
                            table="parts.diodes", key=name)
        diodes[element.name] = part
    off_board = _string_list(ctx, table, "off_board", data["off_board"]) if "off_board" in data else ()
    for name in off_board:
        if name.lower() not in elements:
            raise ctx.error(_where(table, "off_board"), f"unknown element {name!r}", table=table, key="off_board")
    package = _string(ctx, table, data, "package", default="0603")
    if package not in PACKAGE_RATINGS_W:
        raise ctx.error(_where(table, "package"), f"unknown package {package!r} (known: {', '.join(PACKAGE_RATINGS_W)})",
                        table=table, key="package")
    packages: dict[str, str] = {}
    for name, code in (data.get("packages") or {}).items():
        if name.lower() not in elements:
            raise ctx.error(_where("parts.packages", name), f"unknown element {name!r}", table="parts.packages", key=name)
        if code not in PACKAGE_RATINGS_W:
            raise ctx.error(_where("parts.packages", name), f"unknown package {_type_name(code)} "
                            f"(known: {', '.join(PACKAGE_RATINGS_W)})", table="parts.packages", key=name)
        packages[name.upper()] = code
    fsr = _fsr_part(ctx, data["fsr"]) if "fsr" in data else None
    return Parts(opamps=opamps, diodes=diodes, fsr=fsr, off_board=tuple(off_board), package=package,  # type: ignore[arg-type]
                 packages=packages, macromodels=macromodels)


def _part_fits(element: OpAmp, part: str) -> bool:
    """Whether ``[parts.opamps]`` may name ``part`` for ``element``: its own model, or a library
    part for a generic placeholder instance (its parameters then come from the part)."""
    return part.upper() == element.model.upper() or (
        element.model.upper() in GENERIC_OPAMPS and lookup_part(part) is not None)


def _with_opamp_parts(ctx: _Context, circuit: Circuit, parts: Parts, rails: tuple[float, float] | None) -> Circuit:
    """The circuit with each ``[parts.opamps]`` part as its op-amp model, at the design's rails.

    An op-amp that is a library part (named in the netlist or in ``[parts.opamps]``)
    gets the part's output swing and common-mode limits at ``[spec] rails_v`` (the
    part's headroom from each rail) as instance parameters, unless the netlist gives
    them, so every analysis of the design (transient clipping included) sees the
    part at the design's supply; rails outside the part's supply range are refused.
    """
    elements = list(circuit.elements)
    changed = False
    for index, element in enumerate(elements):
        if not registry.is_opamp(element):
            continue
        name = parts.opamps.get(element.name, element.model)
        part = lookup_part(name)
        if part is None:
            continue
        parameters = element.parameters
        given = {key.lower() for key, _ in parameters}
        if rails is not None and not {"vomin", "vomax", "vcmmin", "vcmmax"} <= given:
            try:
                limits = limits_at(part, rails, where=element.name)
            except DesignError as error:
                raise ctx.error("[spec].rails_v", f"{element.name}: {error.message}", table="spec",
                                key="rails_v") from None
            if tuple(rails) != part.reference_rails_v:
                parameters += tuple((key, Expression.constant(value)) for key, value in limits.items()
                                    if key.lower() not in given)
        if part.name != element.model.upper() or parameters != element.parameters:
            elements[index] = replace(element, model=part.name, level="limited", parameters=parameters)
            changed = True
    return replace(circuit, elements=tuple(elements)) if changed else circuit


def _fsr_part(ctx: _Context, data: Any) -> FsrPart:
    table = "parts.fsr"
    if not isinstance(data, dict):
        raise ctx.error("[parts.fsr]", f"expected a table, got {_type_name(data)}")
    _check_keys(ctx, table, data, ("element", "sensor", "active_area_cm2", "active_diameter_mm",
                                   "force_param", "max_force_n"))
    circuit = ctx.circuit
    assert circuit is not None
    element = _string(ctx, table, data, "element", required=True)
    found = _element_names(circuit).get(element.lower())  # type: ignore[union-attr]
    if found is None or not registry.is_a(found, registry.RESISTOR):
        raise ctx.error(_where(table, "element"), f"{element!r} is not a resistor of the netlist",
                        table=table, key="element")
    sensor = _string(ctx, table, data, "sensor", default="FSR") or "FSR"
    if ("active_area_cm2" in data) == ("active_diameter_mm" in data):
        raise ctx.error(_where(table, "active_area_cm2"), "give exactly one of active_area_cm2 or active_diameter_mm",
                        table=table)
    if "active_area_cm2" in data:
        area = _number(ctx, table, "active_area_cm2", data["active_area_cm2"], positive=True)
    else:
        diameter = _number(ctx, table, "active_diameter_mm", data["active_diameter_mm"], positive=True)
        area = math.pi * (diameter / 10.0) ** 2 / 4.0
    force_param = _string(ctx, table, data, "force_param", required=True)
    if force_param.lower() not in _params(circuit):  # type: ignore[union-attr]
        raise ctx.error(_where(table, "force_param"), f"no .param {force_param!r} in the netlist",
                        table=table, key="force_param")
    if not _depends_on(circuit, found.value, force_param):  # type: ignore[arg-type]
        raise ctx.error(_where(table, "element"),
                        f"{found.name}'s value {_value_text(found.value)} does not depend on force_param "
                        f"{force_param!r}: name the force-dependent FSR resistor (its value e.g. "
                        f"{{pow(10, A*log10({force_param}) + B)}})", table=table, key="element")
    max_force = _number(ctx, table, "max_force_n", data["max_force_n"], positive=True) if "max_force_n" in data else None
    return FsrPart(element=found.name, sensor=sensor, active_area_cm2=area, force_param=force_param,  # type: ignore[arg-type]
                   max_force_n=max_force)


def _value_text(expression: Any) -> str:
    text = getattr(expression, "text", None) or str(expression)
    return text if text.startswith("{") or getattr(expression, "is_constant", False) else f"{{{text}}}"


def _depends_on(circuit: Circuit, expression: Any, name: str) -> bool:
    """Whether ``expression`` refers to the ``.param`` ``name``, directly or through other ``.param`` lines."""
    if expression is None or not hasattr(expression, "names"):
        return False
    seen: set[str] = set()
    pending = [n.lower() for n in expression.names()]
    while pending:
        current = pending.pop()
        if current == name.lower():
            return True
        if current in seen:
            continue
        seen.add(current)
        definition = circuit.param(current)
        if definition is not None and hasattr(definition, "names"):
            pending += [n.lower() for n in definition.names()]
    return False


_DIODE_PART = re.compile(r"\d?[A-Z]{1,4}\d{2,}[A-Z0-9]*")


def _diode_part_of_model(model_name: str) -> str | None:
    """The part number a diode ``.model`` name spells (``D1N4148`` -> ``1N4148``), or ``None`` (``DMOD``)."""
    name = re.sub(r"[\s_\-]", "", model_name.upper())
    if re.match(r"^D\d", name):  # the SPICE habit of prefixing D: D1N4148, D1N4007
        name = name[1:]
    match = _DIODE_PART.fullmatch(name)
    return match.group(0) if match else None


def _same_diode(part: str, model_part: str) -> bool:
    norm = re.sub(r"[\s_\-]", "", part.upper())
    # a suffix names a package or grade of the same die (1N4148W, 1N4148WS, BAT54S)
    return norm.startswith(model_part) or model_part.startswith(norm)


def _series_section(ctx: _Context, data: Any) -> dict[str, str]:
    if data is None:
        return {}
    table = "series"
    if not isinstance(data, dict):
        raise ctx.error("[series]", f"expected a table, got {_type_name(data)}")
    circuit = ctx.circuit
    assert circuit is not None
    elements = _element_names(circuit)
    result = {}
    for key, name in data.items():
        if not (len(key) == 1 and key.upper() in "RCL") and key.lower() not in elements:
            raise ctx.error(_where(table, key), "expected an element class (R, C, L) or an element of the netlist",
                            table=table, key=key)
        if not isinstance(name, str) or name.upper() not in E_SERIES:
            raise ctx.error(_where(table, key), f"unknown E-series {_type_name(name)} (known: {', '.join(E_SERIES)})",
                            table=table, key=key)
        result[key.upper()] = name.upper()
    return result


def _checks_section(ctx: _Context, data: Any) -> ChecksConfig:
    if data is None:
        return ChecksConfig()
    table = "checks"
    if not isinstance(data, dict):
        raise ctx.error("[checks]", f"expected a table, got {_type_name(data)}")
    run = None
    skip: tuple[str, ...] = ()
    options: dict[str, dict[str, float]] = {}
    for key, value in data.items():
        if key in ("run", "skip"):
            ids = _string_list(ctx, table, key, value)
            for check_id in ids:
                if check_id not in CHECK_IDS + ("spec",):
                    raise ctx.error(_where(table, key), f"unknown check {check_id!r} (known: {', '.join(CHECK_IDS)}, spec)",
                                    table=table, key=key)
            if key == "run":
                run = ids
            else:
                skip = ids
            continue
        if key not in CHECK_IDS:
            raise ctx.error(_where(table, key), f"unknown key (run, skip, or a check id: {', '.join(CHECK_IDS)})",
                            table=table, key=key)
        if not isinstance(value, dict):
            raise ctx.error(_where(table, key), f"expected a table of options, got {_type_name(value)}",
                            table=table, key=key)
        allowed = tuple(CHECK_OPTIONS[key])
        _check_keys(ctx, f"{table}.{key}", value, allowed)
        options[key] = {name: _number(ctx, f"{table}.{key}", name, raw) for name, raw in value.items()}
        _check_option_ranges(ctx, key, options[key])
    if run is not None and not run:
        raise ctx.error(_where(table, "run"), "run = [] runs no check (leave run out to run every applicable check)",
                        table=table, key="run")
    both = [c for c in skip if run is not None and c in run]
    if both:
        raise ctx.error(_where(table, "skip"), f"{', '.join(repr(c) for c in both)} is both in run and in skip "
                        "(name a check in one of them)", table=table, key="skip")
    return ChecksConfig(run=run, skip=skip, options=options)


#: allowed range of every check option: (low, low inclusive, high, high inclusive); None is unbounded
CHECK_OPTION_RANGES: dict[str, dict[str, tuple[float | None, bool, float | None, bool]]] = {
    "gbw": {"max_gain_error_db": (0.0, False, None, False)},
    "slew": {"warn_fraction": (0.0, False, 1.0, True)},
    "output-swing": {"min_headroom_v": (0.0, True, None, False)},
    "common-mode": {"min_margin_v": (0.0, True, None, False)},
    "diode-drop": {"warn_loss": (0.0, False, 1.0, True), "fail_loss": (0.0, False, 1.0, True),
                   "temperature_c": (-273.15, False, None, False)},
    "anti-alias": {"min_attenuation_db": (0.0, False, None, False)},
    "nyquist": {"near_fraction": (0.0, False, 1.0, True)},
    "e-series": {"rtol": (0.0, False, 1.0, False)},
    "fsr-current": {"limit_ma_per_cm2": (0.0, False, None, False)},
    "power": {"derating": (0.0, False, 1.0, True)},
    "adc-noise": {"max_lsb": (0.0, False, None, False)},
    "stability": {"min_damping_ratio": (0.0, True, 1.0, True)},
}


def _describe_range(low: float | None, low_in: bool, high: float | None, high_in: bool) -> str:
    if low is not None and high is not None:
        return f"{'>=' if low_in else '>'} {low:g} and {'<=' if high_in else '<'} {high:g}"
    if low is not None:
        return f"{'>=' if low_in else '>'} {low:g}"
    return f"{'<=' if high_in else '<'} {high:g}"


def _check_option_ranges(ctx: _Context, check_id: str, given: dict[str, float]) -> None:
    table = f"checks.{check_id}"
    for name, value in given.items():
        bounds = CHECK_OPTION_RANGES.get(check_id, {}).get(name)
        if bounds is None:
            continue
        low, low_in, high, high_in = bounds
        too_low = low is not None and (value < low or (value == low and not low_in))
        too_high = high is not None and (value > high or (value == high and not high_in))
        if too_low or too_high:
            raise ctx.error(_where(table, name), f"expected a number {_describe_range(low, low_in, high, high_in)}, "
                            f"got {value:g}", table=table, key=name)
    if check_id == "diode-drop" and ("warn_loss" in given or "fail_loss" in given):
        effective = {**CHECK_OPTIONS[check_id], **given}
        if effective["warn_loss"] > effective["fail_loss"]:
            key = "warn_loss" if "warn_loss" in given else "fail_loss"
            raise ctx.error(_where(table, key), f"warn_loss ({effective['warn_loss']:g}) must not exceed fail_loss "
                            f"({effective['fail_loss']:g}): a loss would fail before it warns", table=table, key=key)


# ------------------------------------------------------------------- loading
#: file suffixes of SPICE netlists (a design is a folder or its design.toml, not its netlist)
NETLIST_SUFFIXES = (".cir", ".sp", ".spi", ".spice", ".net", ".ckt", ".lib", ".inc", ".mod")


def _locate(path: str | Path) -> Path:
    path = Path(path)
    if path.is_dir():
        path = path / DESIGN_FILE
    if not path.exists():
        raise DesignError("design file not found (give a design folder or its design.toml)", source=str(path))
    if path.is_file() and path.suffix.lower() in NETLIST_SUFFIXES:
        folder = path.parent
        hint = (f" (its design is {folder / DESIGN_FILE})" if (folder / DESIGN_FILE).is_file() else "")
        raise DesignError(f"expects a design folder or design.toml; {path.name} is a netlist{hint}",
                          source=str(path))
    return path


def _allow_outside(allow_outside_paths: bool | None) -> bool:
    if allow_outside_paths is not None:
        return bool(allow_outside_paths)
    return os.environ.get(ALLOW_OUTSIDE_ENV, "").strip().lower() in ("1", "true", "yes")


def _data_path(ctx: _Context, table: str, key: str, text: str, allow_outside_paths: bool | None) -> Path:
    """The file ``text`` of ``[table].key``, resolved; refused if it leaves the design folder.

    Symbolic links are followed before the check, so a link inside the folder
    that points outside it is refused as well.
    """
    folder = ctx.path.parent.resolve()
    try:
        resolved = (folder / text).resolve()
    except (OSError, RuntimeError, ValueError) as error:  # a symlink loop, a NUL byte
        raise ctx.error(f"[{table}].{key}", f"cannot resolve {_shortened(text)!r} ({error})",
                        table=table, key=key) from None
    if not resolved.is_relative_to(folder) and not _allow_outside(allow_outside_paths):
        raise ctx.error(f"[{table}].{key}",
                        f"{_shortened(text)!r} resolves outside the design folder; design files are "
                        f"read only from inside it (to allow it: {ALLOW_OUTSIDE_ENV}=1, or "
                        "load_design(..., allow_outside_paths=True))", table=table, key=key)
    return resolved


def load_design(path: str | Path, *, allow_outside_paths: bool | None = None) -> Design:
    """Load and validate a design folder (or its ``design.toml``).

    Parameters
    ----------
    path
        ``designs/slip_stage`` or ``designs/slip_stage/design.toml``.

    allow_outside_paths
        Accept a ``[design] netlist`` that resolves outside the design folder
        (after following symbolic links).  Default: refused, unless the
        environment variable ``CIRCUITLAB_ALLOW_OUTSIDE_PATHS`` is ``1`` (the
        opt-out is the user's, never the file's: design.toml has no such key).

    Raises
    ------
    circuitlab.errors.DesignError
        When design.toml does not follow the schema (the message names the
        file, line and key); netlist errors are raised as
        :class:`~circuitlab.errors.NetlistError` naming the netlist file.

    Examples
    --------
    >>> design = load_design("designs/accelerometer_rc")  # doctest: +SKIP
    >>> design.spec.sampling_rate_hz  # doctest: +SKIP
    2000.0
    """
    source = _locate(path)
    try:
        text = read_input_text(source, what="design.toml")
    except CircuitlabError as error:
        raise DesignError(error.message, source=str(source)) from None
    ctx = _Context(source, text)
    depth, line = _nesting(text)
    if depth > MAX_TOML_NESTING:
        raise DesignError(f"arrays or inline tables nested {depth} deep (at most {MAX_TOML_NESTING})",
                          source=str(source), line=line)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        message = str(error)
        match = re.search(r"\(at line (\d+), column \d+\)", message)
        line = int(match.group(1)) if match else None
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", message)
        raise DesignError(f"invalid TOML: {message}", source=str(source), line=line) from None
    except RecursionError:  # a nesting the scan above did not see: still one line
        raise DesignError("values nested too deep to read", source=str(source)) from None
    for key in data:
        if key not in SECTIONS:
            raise ctx.error(key, f"unknown table (allowed: {', '.join(SECTIONS)})",
                            table=key if isinstance(data[key], dict) else "", key=None if isinstance(data[key], dict) else key)
    name, description, netlist = _design_section(ctx, data.get("design"))
    netlist_path = _data_path(ctx, "design", "netlist", netlist, allow_outside_paths)
    if not netlist_path.exists():
        raise ctx.error("[design].netlist", f"netlist file {_shortened(netlist)!r} not found next to "
                        "design.toml", table="design", key="netlist")
    try:
        input_size(netlist_path, what="netlist")
    except CircuitlabError as error:  # a folder, FIFO or device, or too large: named at its line
        raise ctx.error("[design].netlist", f"{_shortened(netlist)!r} is {error.message}",
                        table="design", key="netlist") from None
    # .include stays inside the design folder or the shared lib/ beside it (the layout of designs/)
    folder = netlist_path.parent if _allow_outside(allow_outside_paths) else ctx.path.parent.resolve()
    roots = None if _allow_outside(allow_outside_paths) else (folder, folder.parent / "lib")
    circuit = Circuit.from_spice(netlist_path, include_roots=roots,
                                 outside_hint=f" (to allow it: {ALLOW_OUTSIDE_ENV}=1, or "
                                              "load_design(..., allow_outside_paths=True))")
    ctx.circuit = circuit
    io = _io_section(ctx, data.get("io"))
    spec = _spec_section(ctx, data.get("spec"), io)
    tolerances, temperature = _tolerances_section(ctx, data.get("tolerances"))
    parts = _parts_section(ctx, data.get("parts"))
    circuit = _with_opamp_parts(ctx, circuit, parts, spec.rails_v)
    circuit, measured = measured_circuit(circuit, dict(parts.macromodels), spec.rails_v, lambda name, message: ctx.error(
        _where("parts.opamps", name), message, table="parts.opamps", key=name))
    parts = replace(parts, macromodels=measured)
    series = _series_section(ctx, data.get("series"))
    checks = _checks_section(ctx, data.get("checks"))
    board = board_section(ctx, data.get("board"), parts.opamps)  # [board]: circuitlab/design/board.py
    adc = adc_section(ctx, data.get("adc"))  # [adc]: circuitlab/design/adc.py
    if io.analysis == "dc" and io.dc_range is None and spec.force_range_n is None:
        raise ctx.error("[io].dc_range", 'analysis = "dc" needs dc_range (or [spec] force_range_n)', table="io")
    return Design(name=name, description=description, folder=source.parent, source=source,
                  netlist_path=netlist_path, circuit=circuit, io=io, spec=spec, tolerances=tolerances,
                  parts=parts, series=series, checks=checks, temperature=temperature, board=board, adc=adc)
