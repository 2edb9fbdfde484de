"""The immutable circuit: a netlist's elements, subcircuits, parameters, models and directives.

A :class:`Circuit` is plain data in tuples; edits (:meth:`Circuit.with_values`) return new
circuits.  It is the top of the netlist modules (docs/architecture.md, "The netlist modules"):
:meth:`Circuit.from_spice` assembles what the reader (:mod:`circuitlab.netlist.spice`) found,
:meth:`Circuit.to_spice` hands the circuit to the writer, and :meth:`Circuit.flatten` to the
flattener (:mod:`circuitlab.netlist.flatten`), which expands subcircuits (``X1.R2``, nodes
``X1.n``), evaluates every value in the chosen domain (floats, numpy arrays for Monte Carlo,
or sympy) and checks that the circuit can be solved at DC.  The data of the lower modules
(:class:`Model`, :class:`SubcircuitDefinition`, :class:`FlatCircuit`, ...) is importable from
here as well.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import field, fields, replace
from functools import cached_property
from pathlib import Path
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import NetlistError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.netlist import registry
# the data of the lower modules, importable from here as before they moved there
from circuitlab.netlist.data import (  # noqa: F401
    GROUND_NAMES,
    NETLIST_SUFFIXES,
    Model,
    SubcircuitDefinition,
    is_ground,
    resolve_data_file,
    shows_text,
    symbol_name,
    without_foreign_text,
)
from circuitlab.netlist.elements import Element, Origin
from circuitlab.netlist.flat import FlatCircuit, FlatElement
from circuitlab.netlist.flatten import flatten_circuit
from circuitlab.netlist.spice import read_netlist, write_spice
from circuitlab.netlist.table import ElementTable, names_of, nodes_of

__all__ = [
    "Model",
    "SubcircuitDefinition",
    "Circuit",
    "FlatElement",
    "FlatCircuit",
    "is_ground",
    "symbol_name",
    "resolve_data_file",
    "read_spice",
]


@dataclass(frozen=True)
class Circuit:
    """An immutable SPICE-like circuit.

    Use :meth:`from_spice` to read a netlist and :meth:`to_spice` to write one.

    Attributes
    ----------
    title
        The first line of the netlist.
    elements
        Top-level elements in netlist order: a tuple, or (read from a netlist) an
        :class:`~circuitlab.netlist.table.ElementTable` equal to that tuple, which keeps the
        plain cards as columns and builds their elements when asked for.
    subcircuits
        Subcircuit definitions.
    params
        Global ``.param`` assignments in order.
    models
        ``.model`` cards.
    directives
        Other dot-cards and ``.control`` blocks, kept verbatim so the written
        netlist still runs in ngspice.
    overrides
        Values set on subcircuit internals (``X1.R2``) by :meth:`with_values`.
    source
        The file the circuit was read from, if any (not part of equality).
    input_files
        Every file the circuit was read from, as resolved paths: the main
        netlist, each ``.include`` file (nested ones too) and each
        ``PWL(file=...)`` data file, in reading order (not part of equality,
        so a written and re-read circuit still equals the original).  Commands
        never write over these (:func:`circuitlab.io.files.check_output`).
    directive_origins
        ``(card text, Origin)`` of each directive as read, so that an error in a
        card names its file and line (not part of equality).
    cards
        The typed dot-cards (:mod:`circuitlab.netlist.directives`) as the reader
        parsed them, in netlist order: one per entry of ``directives``, and the
        ``.param``, ``.include`` and ``.lib`` cards (not part of equality; read
        them with :func:`~circuitlab.netlist.directives.directive_cards` or
        :func:`~circuitlab.netlist.directives.find_cards`, which re-read edited
        directive text).
    param_origins
        ``(name, Origin)`` of each global ``.param`` card as read (lower-case
        names), so that an error evaluating one names its file and line (not
        part of equality).
    data_roots
        Folders that ``PWL(file=...)`` data may be read from (a design's folder
        and the shared ``lib/`` beside it), or None (anywhere): set by the
        reader like the ``.include`` roots, consulted when the waveform is
        read (:func:`resolve_data_file`; not part of equality).
    data_roots_hint
        Appended to the refusal of a data file outside ``data_roots``.
    """

    title: str = "circuit"
    elements: Sequence[Element] = ()
    subcircuits: tuple[SubcircuitDefinition, ...] = ()
    params: tuple[tuple[str, Expression], ...] = ()
    models: tuple[Model, ...] = ()
    directives: tuple[str, ...] = ()
    overrides: tuple[tuple[str, Expression], ...] = ()
    source: str | None = field(default=None, compare=False, repr=False)
    input_files: tuple[Path, ...] = field(default=(), compare=False, repr=False)
    directive_origins: tuple[tuple[str, Origin], ...] = field(default=(), compare=False, repr=False)
    cards: tuple[Any, ...] = field(default=(), compare=False, repr=False)
    param_origins: tuple[tuple[str, Origin], ...] = field(default=(), compare=False, repr=False)
    data_roots: tuple[Path, ...] | None = field(default=None, compare=False, repr=False)
    data_roots_hint: str = field(default="", compare=False, repr=False)

    # ----------------------------------------------------------------- I/O
    @classmethod
    def from_spice(cls, text_or_path: str | Path, *, name: str | None = None,
                   include_roots: Sequence[str | Path] | None = None, outside_hint: str = "") -> "Circuit":
        """Read a SPICE netlist from text (anything with a newline; its first line is the title)
        or from a file path; the keywords and errors are those of :func:`read_spice`.

        Examples
        --------
        >>> Circuit.from_spice("rc\\nR1 in out 1k\\nC1 out 0 1u\\n").title
        'rc'
        """
        parsed = read_netlist(text_or_path, name=name, include_roots=include_roots,
                              outside_hint=outside_hint)
        return cls(**{item.name: getattr(parsed, item.name) for item in fields(parsed)})

    def to_spice(self) -> str:
        """The netlist as SPICE text that ngspice runs unchanged."""
        return write_spice(self)

    # ------------------------------------------------------------- lookups
    @cached_property
    def _element_positions(self) -> dict[str, int]:
        """Position of each top-level element by lower-case name (the first of a name given twice:
        a circuit built by hand; the reader refuses duplicates)."""
        positions: dict[str, int] = {}
        for position, name in enumerate(names_of(self.elements)):
            positions.setdefault(name.lower(), position)
        return positions

    @cached_property
    def _subcircuit_map(self) -> dict[str, SubcircuitDefinition]:
        return {definition.name.lower(): definition for definition in self.subcircuits}

    def element(self, name: str) -> Element:
        """The top-level element called ``name`` (case-insensitive)."""
        try:
            return self.elements[self._element_positions[name.lower()]]
        except KeyError:
            raise NetlistError(f"no element named {name!r} in the circuit", source=self.source) from None

    def subcircuit(self, name: str) -> SubcircuitDefinition | None:
        """The subcircuit definition called ``name``, or ``None``."""
        return self._subcircuit_map.get(name.lower())

    def param(self, name: str) -> Expression | None:
        """The ``.param`` expression called ``name``, or ``None``."""
        for key, value in self.params:
            if key.lower() == name.lower():
                return value
        return None

    def model(self, name: str) -> Model | None:
        """The ``.model`` card called ``name``, or ``None``."""
        for model in self.models:
            if model.name.lower() == name.lower():
                return model
        return None

    @cached_property
    def nodes(self) -> tuple[str, ...]:
        """Top-level node names in order of appearance (ground excluded)."""
        seen: dict[str, None] = {}
        for nodes in nodes_of(self.elements):
            for node in nodes:
                if not is_ground(node):
                    seen.setdefault(node, None)
        return tuple(seen)

    # --------------------------------------------------------------- edits
    def with_values(self, values: Mapping[str, Any] | None = None, /, **kwargs: Any) -> "Circuit":
        """A new circuit with element values or ``.param`` values replaced.

        Keys are element designators (``R4``), subcircuit internals (``X1.R2``)
        or ``.param`` names; values are numbers, SPICE text (``"3.3k"``) or
        :class:`Expression`.

        Examples
        --------
        >>> c = Circuit.from_spice("rc\\nR1 in out 1k\\nC1 out 0 1u\\n")
        >>> c.with_values(R1="2k").element("R1").value.evaluate()
        2000.0
        """
        changes = dict(values or {})
        changes.update(kwargs)
        edits: dict[int, Element] = {}  # position -> the element with its new value
        params = list(self.params)
        overrides = dict(self.overrides)
        for key, raw in changes.items():
            expression = _as_expression(raw, key)
            if "." in key:
                self._check_path(key)
                if key.rpartition(".")[2][:1].upper() in _POSITIVE_LETTERS:
                    _check_positive(key, raw, expression)
                overrides[key] = expression
                continue
            index = self._element_positions.get(key.lower())
            if index is not None:
                element = edits.get(index) or self.elements[index]
                if element.primary_field is None:
                    raise NetlistError(f"element {element.name} has no single value to set")
                if registry.is_passive(element):
                    _check_positive(element.name, raw, expression)
                edits[index] = element.with_value(expression)
                continue
            pindex = next((i for i, (n, _) in enumerate(params) if n.lower() == key.lower()), None)
            if pindex is not None:
                params[pindex] = (params[pindex][0], expression)
                continue
            raise NetlistError(f"no element or .param named {key!r} to set", source=self.source)
        if isinstance(self.elements, ElementTable):  # a table stays one, the edited rows elements
            edited = self.elements.with_rows(edits)
        else:
            items = list(self.elements)
            for index, element in edits.items():
                items[index] = element
            edited = tuple(items)
        return replace(self, elements=edited, params=tuple(params), overrides=tuple(overrides.items()))

    def _check_path(self, path: str) -> None:
        names = {flat.path.lower() for flat in self.flatten(check=False).elements}
        if path.lower() not in names:
            raise NetlistError(f"no element {path!r} inside the circuit's subcircuits", source=self.source)

    # ---------------------------------------------------------- flattening
    def flatten(
        self,
        values: Mapping[str, Any] | None = None,
        *,
        domain: str = "numeric",
        check: bool = True,
    ) -> "FlatCircuit":
        """Expand subcircuits and evaluate all values (:func:`circuitlab.netlist.flatten.flatten_circuit`).

        Parameters
        ----------
        values
            Substitutions by element path (``R1``, ``X1.R2``) or ``.param`` name: numpy
            arrays give a Monte Carlo batch axis, sympy expressions stay in the sympy domain.
        domain
            ``"numeric"`` (floats / arrays) or ``"sympy"``.
        check
            Run the topology checks (ground, DC paths, voltage-source loops).

        Examples
        --------
        >>> circuit = Circuit.from_spice("rc\\nV1 in 0 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
        >>> circuit.flatten({"R1": "2k"}).element("R1").values["value"]
        2000.0
        """
        return flatten_circuit(self, dict(values or {}), domain=domain, check=check)


_POSITIVE_LETTERS = frozenset("RCL")


def _check_positive(name: str, raw: Any, expression: Expression) -> None:
    """Refuse a non-positive or non-finite resistance, capacitance or inductance set by value.

    Only values that are numbers by themselves are checked (an expression of
    ``.param`` names is evaluated later, where its value is known).
    """
    import math

    if not expression.is_constant:
        if {n.lower() for n in expression.names()} <= {"inf", "infinity", "nan"}:  # --set R4=inf
            value = math.nan
        else:
            return
    else:
        try:
            value = float(expression.evaluate())
        except (TypeError, ValueError, ArithmeticError, NetlistError, ValueParseError):
            return
    if not (math.isfinite(value) and value > 0):
        kind = {"R": "resistance", "C": "capacitance", "L": "inductance"}[name.rpartition(".")[2][0].upper()]
        shown = raw if isinstance(raw, str) else f"{value:g}"
        raise NetlistError(f"cannot set the {kind} to {shown}: it must be a positive, finite value",
                           element=name)


def _as_expression(raw: Any, key: str) -> Expression:
    if isinstance(raw, Expression):
        return raw
    if isinstance(raw, (int, float)):
        try:
            return Expression.constant(float(raw))
        except ValueParseError as error:
            raise error.located(element=key) from None
    if isinstance(raw, str):
        try:
            return Expression.parse(raw)
        except ValueParseError as error:
            raise error.located(element=key) from None
    raise NetlistError(f"cannot set {key} to {raw!r}: use a number, SPICE text or an Expression")


def iter_elements(elements: Iterable[Element]) -> Iterable[Element]:
    """Elements, skipping subcircuit instances (helper for listings)."""
    return (e for e in elements if not registry.is_subcircuit(e))


def read_spice(text_or_path: str | Path, *, name: str | None = None,
               include_roots: Sequence[str | Path] | None = None, outside_hint: str = "") -> Circuit:
    """Read a SPICE netlist (text or file path) into a :class:`Circuit` (:meth:`Circuit.from_spice`).

    Parameters
    ----------
    text_or_path, name, include_roots, outside_hint
        As :func:`circuitlab.netlist.spice.read_netlist`, which documents the
        reading, its errors and warnings.

    Examples
    --------
    >>> [element.name for element in read_spice("rc\\nR1 in out 1k\\nC1 out 0 1u\\n").elements]
    ['R1', 'C1']
    """
    return Circuit.from_spice(text_or_path, name=name, include_roots=include_roots,
                              outside_hint=outside_hint)
