"""Immutable circuits, subcircuit flattening and topology checks.

A :class:`Circuit` is plain data: a title, top-level elements, subcircuit
definitions, ``.param`` assignments, ``.model`` cards and the remaining
directives, all in tuples.  Edits (:meth:`Circuit.with_values`) return new
circuits.  :meth:`Circuit.flatten` expands subcircuits (internal elements are
named ``X1.R2``, internal nodes ``X1.n``), evaluates every value in the chosen
domain (floats, numpy arrays for Monte Carlo, or sympy) and checks that the
circuit can be solved at DC.
"""

from __future__ import annotations

from collections.abc import Callable, Container, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Any

from circuitlab.errors import CircuitlabError, NetlistError, TopologyError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.netlist import registry
from circuitlab.netlist.elements import GROUND, Element, Origin

__all__ = [
    "Model",
    "SubcircuitDefinition",
    "Circuit",
    "FlatElement",
    "FlatCircuit",
    "is_ground",
    "symbol_name",
    "resolve_data_file",
]

GROUND_NAMES = frozenset({"0", "gnd"})
#: Names of files whose text may appear in messages (besides the netlist read itself).
NETLIST_SUFFIXES = frozenset({".cir", ".ckt", ".net", ".sp", ".spi", ".spice", ".inc", ".lib",
                              ".mod", ".model", ".sub", ".subckt", ".cmp", ".mdl"})


def shows_text(source: str | None, main: str | None) -> bool:
    """Whether messages may quote text from ``source`` (see :func:`without_foreign_text`).

    Parameters
    ----------
    source
        The file an error is located in.
    main
        The netlist that was read (a file the user named, or ``"<string>"``-like text).

    Returns
    -------
    bool
        ``True`` for the netlist itself, text that is not a file (``<string>``) and
        files named like netlists (:data:`NETLIST_SUFFIXES`); ``False`` for any other
        file (``/etc/shadow`` reached through ``.include``).
    """
    if source is None or source == main or source.startswith("<"):
        return True
    return Path(source).suffix.lower() in NETLIST_SUFFIXES


def without_foreign_text(error: CircuitlabError, main: str | None) -> CircuitlabError:
    """``error``, or when it is located in a file that is not named like a netlist, the same
    error naming only that file and line.

    An ``.include`` can name any file (``/etc/shadow``); the text of such a file
    must not be echoed in a message (a card's text, an element name, an
    expression), so the message then says where, but not what.

    Parameters
    ----------
    error
        An error raised while reading or flattening the netlist ``main``.
    main
        The netlist that was read.

    Returns
    -------
    CircuitlabError
        ``error`` itself, or one of the same type without the file's text.
    """
    if shows_text(error.source, main):
        return error
    return type(error)("this line is refused; the file is not named like a netlist (.cir, .sp, .inc, "
                       ".lib, ...), so its text is not shown", source=error.source, line=error.line)


def is_ground(node: str) -> bool:
    """Whether ``node`` is the ground node (``0`` or its alias ``gnd``).

    Parameters
    ----------
    node
        Node name as written in the netlist (case-insensitive).

    Returns
    -------
    bool
    """
    # called for every node of every element: lower-case only what could be "gnd"
    return node in GROUND_NAMES or (len(node) <= 3 and node.lower() in GROUND_NAMES)


def symbol_name(path: str) -> str:
    """The sympy symbol name of an element path, a Python identifier: ``X1.R2`` -> ``X1_R2``.

    Dots (and any other character that cannot appear in a Python identifier)
    become ``_``; a name that is a Python keyword (an inductor called
    ``lambda``) gets a trailing ``_``.  Both sympy routes (the symbolic MNA of
    :mod:`circuitlab.symbolic` and sympy-domain values of
    :meth:`FlatCircuit`) name their symbols with it.

    Parameters
    ----------
    path
        Element path after flattening (designators joined by ``.``).

    Returns
    -------
    str

    Examples
    --------
    >>> symbol_name("X1.R2"), symbol_name("R-1"), symbol_name("lambda")
    ('X1_R2', 'R_1', 'lambda_')
    """
    import keyword
    import re

    name = re.sub(r"[^0-9A-Za-z_]", "_", path)
    return name + "_" if keyword.iskeyword(name) else name


@dataclass(frozen=True)
class Model:
    """A ``.model NAME TYPE(param=value ...)`` card."""

    name: str
    type: str
    parameters: tuple[tuple[str, Expression], ...] = ()
    origin: Origin | None = field(default=None, compare=False, repr=False)

    def parameter_values(self, env: Mapping[str, Any] | None = None) -> dict[str, float]:
        """Parameters as numbers, keys upper case."""
        return {name.upper(): float(value.evaluate(env)) for name, value in self.parameters}


@dataclass(frozen=True)
class SubcircuitDefinition:
    """A ``.subckt NAME ports... [params: k=v ...]`` ... ``.ends`` block.

    A ``.subckt inner`` defined inside ``.subckt outer`` is known only there, as
    in ngspice: it is kept as its own definition named ``outer/inner`` (the
    outer body's ``X`` cards name it so), and written at the top level.
    """

    name: str
    ports: tuple[str, ...]
    parameters: tuple[tuple[str, Expression], ...] = ()
    elements: tuple[Element, ...] = ()
    params: tuple[tuple[str, Expression], ...] = ()  # .param cards inside the body
    origin: Origin | None = field(default=None, compare=False, repr=False)
    #: ``(name, Origin)`` of the body's ``.param`` cards, so that their errors are located
    param_origins: tuple[tuple[str, Origin], ...] = field(default=(), compare=False, repr=False)


@dataclass(frozen=True)
class FlatElement:
    """An element after flattening: full path, flat node names and evaluated values."""

    path: str
    element: Element
    nodes: tuple[str, ...]
    values: Mapping[str, Any]

    @property
    def origin(self) -> Origin | None:
        """File and line of the element's card (in the subcircuit body for internals), if known."""
        return self.element.origin


def _location(origin: Origin | None) -> dict[str, Any]:
    if origin is None:
        return {}
    return {"source": origin.source, "line": origin.line}


def resolve_data_file(name: str, base_directory: str | Path | None,
                      roots: Sequence[Path] | None = None, outside_hint: str = "") -> Path:
    """The path a ``PWL(file=name)`` reads, as every engine finds it.

    A relative name is looked up next to the netlist (``base_directory``)
    first, then in the working folder.  With ``roots`` (a design's folder and
    the shared ``lib/`` beside it) a relative name is only looked up next to the
    netlist, and the resolved path (symlinks followed) must lie inside a root.

    Parameters
    ----------
    name
        The file name as written in the netlist.
    base_directory
        The netlist's folder, or None for netlist text.
    roots
        Folders the file must resolve inside, or None (anywhere).
    outside_hint
        Appended to the refusal (how the user opts out).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    NetlistError
        When ``roots`` are given and the file resolves outside all of them
        (without location: the caller names the element).
    """
    path = Path(name)
    if not path.is_absolute() and base_directory is not None:
        candidate = Path(base_directory) / path
        if roots is not None or candidate.exists() or not path.exists():
            path = candidate
    if roots is None:
        return path
    resolved = path.resolve()
    if not any(resolved.is_relative_to(root) for root in roots):
        folders = " or ".join(str(root) for root in roots)
        raise NetlistError(f"PWL(file={name!r}) resolves outside the folders this netlist may read "
                           f"({folders}){outside_hint}")
    return resolved


@dataclass(frozen=True)
class Circuit:
    """An immutable SPICE-like circuit.

    Use :meth:`from_spice` to read a netlist and :meth:`to_spice` to write one.

    Attributes
    ----------
    title
        The first line of the netlist.
    elements
        Top-level elements in netlist order.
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
        The typed directives (:mod:`circuitlab.netlist.directives`), one per
        entry of ``directives``, as the reader parsed them (not part of
        equality; read them with :func:`circuitlab.netlist.directives.directive_cards`,
        which re-reads edited directive text).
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
    elements: tuple[Element, ...] = ()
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
        """Read a SPICE netlist from text or from a file path.

        A string containing a newline is taken as netlist text; otherwise it is
        a path.  The first line of netlist text is its title, as in SPICE.
        ``include_roots`` and ``outside_hint``: see
        :func:`circuitlab.netlist.spice.read_spice`.
        """
        from circuitlab.netlist.spice import read_spice

        return read_spice(text_or_path, name=name, include_roots=include_roots, outside_hint=outside_hint)

    def to_spice(self) -> str:
        """The netlist as SPICE text that ngspice runs unchanged."""
        from circuitlab.netlist.spice import write_spice

        return write_spice(self)

    # ------------------------------------------------------------- lookups
    @cached_property
    def _element_map(self) -> dict[str, Element]:
        return {element.name.lower(): element for element in self.elements}

    @cached_property
    def _subcircuit_map(self) -> dict[str, SubcircuitDefinition]:
        return {definition.name.lower(): definition for definition in self.subcircuits}

    def element(self, name: str) -> Element:
        """The top-level element called ``name`` (case-insensitive)."""
        try:
            return self._element_map[name.lower()]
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
        for element in self.elements:
            for node in element.nodes:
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
        elements = list(self.elements)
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
            index = next((i for i, e in enumerate(elements) if e.name.lower() == key.lower()), None)
            if index is not None:
                element = elements[index]
                if element.primary_field is None:
                    raise NetlistError(f"element {element.name} has no single value to set")
                if registry.is_passive(element):
                    _check_positive(element.name, raw, expression)
                elements[index] = element.with_value(expression)
                continue
            pindex = next((i for i, (n, _) in enumerate(params) if n.lower() == key.lower()), None)
            if pindex is not None:
                params[pindex] = (params[pindex][0], expression)
                continue
            raise NetlistError(f"no element or .param named {key!r} to set", source=self.source)
        return replace(self, elements=tuple(elements), params=tuple(params),
                       overrides=tuple(overrides.items()))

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
        """Expand subcircuits and evaluate all values.

        Parameters
        ----------
        values
            Substitutions by element path (``R1``, ``X1.R2``) or ``.param``
            name; in the numeric domain they may be numpy arrays (a Monte
            Carlo batch axis), in the sympy domain sympy expressions.
        domain
            ``"numeric"`` (floats / arrays) or ``"sympy"``.
        check
            Run the topology checks (ground, DC paths, voltage-source loops).
        """
        from circuitlab.netlist.flatten import flatten_circuit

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


@dataclass(frozen=True)
class FlatCircuit:
    """A flattened circuit ready for MNA: primitive elements and an unknown numbering.

    Unknowns are the non-ground node voltages (in :attr:`nodes` order)
    followed by one current per branch (voltage sources, inductors,
    controlled voltage sources and op-amp outputs).
    """

    circuit: Circuit
    elements: tuple[FlatElement, ...]
    nodes: tuple[str, ...]
    domain: str = "numeric"

    @cached_property
    def node_index(self) -> dict[str, int]:
        """Node name (lower case) -> unknown index."""
        return {node.lower(): i for i, node in enumerate(self.nodes)}

    @cached_property
    def branch_index(self) -> dict[str, tuple[int, ...]]:
        """Element path (lower case) -> indices of its branch-current unknowns."""
        index = len(self.nodes)
        result: dict[str, tuple[int, ...]] = {}
        for flat in self.elements:
            count = flat.element.branch_count
            result[flat.path.lower()] = tuple(range(index, index + count))
            index += count
        return result

    @property
    def size(self) -> int:
        """Number of MNA unknowns."""
        return len(self.nodes) + sum(flat.element.branch_count for flat in self.elements)

    @cached_property
    def unknown_names(self) -> tuple[str, ...]:
        """``v(node)`` and ``i(element)`` labels of the unknowns."""
        names = [f"v({node})" for node in self.nodes]
        for flat in self.elements:
            names += [f"i({flat.path})"] * flat.element.branch_count
        return tuple(names)

    def node(self, name: str) -> int:
        """Unknown index of node ``name`` (ground gives -1)."""
        if is_ground(name):
            return GROUND
        try:
            return self.node_index[name.lower()]
        except KeyError:
            known = ", ".join(self.nodes[:12]) + (" ..." if len(self.nodes) > 12 else "")
            raise TopologyError(
                f"unknown node {name!r} (nodes: {known})", source=self.circuit.source
            ) from None

    def element(self, path: str) -> FlatElement:
        """The flat element at ``path`` (``R1``, ``X1.R2``), case-insensitive."""
        for flat in self.elements:
            if flat.path.lower() == path.lower():
                return flat
        raise NetlistError(f"no element named {path!r}", source=self.circuit.source)

    def branch_of(self, path: str) -> int:
        """The branch-current unknown of a voltage source (for F and H elements)."""
        branches = self.branch_index.get(path.lower())
        if not branches:
            raise NetlistError(f"{path!r} is not a voltage source with a branch current")
        return branches[0]

    def branch_resolver(self, path: str) -> Callable[[str], int]:
        """``branch_of`` for the element at ``path``: a name inside its subcircuit first, then global."""
        scope = path.rpartition(".")[0]

        def branch_of(name: str) -> int:
            if scope and f"{scope}.{name}".lower() in self.branch_index:
                return self.branch_of(f"{scope}.{name}")
            return self.branch_of(name)

        return branch_of

    def stamp(self, stamper: Any, values: Mapping[str, Mapping[str, Any]] | None = None, *,
              skip: Container[int] = ()) -> None:
        """Stamp every element; ``values`` optionally replaces per-element values by path.

        A stamper with a ``begin_element(flat_element)`` method is told which element
        stamps next (the numeric stamper uses it to name an element whose stamp is not finite).
        ``skip`` holds positions in :attr:`elements` not stamped here (stamped by kind elsewhere).
        """
        begin = getattr(stamper, "begin_element", None)
        index_of: dict[str, int] = {}  # node name as written -> unknown index, looked up once
        branch_index = self.branch_index
        resolvers: dict[str, Callable[[str], int]] = {}  # one branch lookup per subcircuit scope
        for position, flat in enumerate(self.elements):
            if skip and position in skip:
                continue
            if begin is not None:
                begin(flat)
            nodes = []
            for name in flat.nodes:
                index = index_of.get(name)
                if index is None:
                    index = index_of[name] = self.node(name)
                nodes.append(index)
            path = flat.path
            key = path.lower()
            element_values = flat.values
            if values and key in values:
                element_values = {**flat.values, **values[key]}
            if values and flat.element.linked_elements():  # a K reads its inductors' replaced values
                element_values = {**element_values, **self._linked_values(flat, values)}
            scope = path.rpartition(".")[0]
            branch_of = resolvers.get(scope)
            if branch_of is None:
                branch_of = resolvers[scope] = self.branch_resolver(path)
            flat.element.stamp(stamper, tuple(nodes), branch_index[key], element_values, branch_of)

    def _linked_values(self, flat: FlatElement, values: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
        """The values ``flat`` reads from the elements it links, with their replacements in ``values``."""
        scope = flat.path.rpartition(".")[0]
        linked = []
        for name in flat.element.linked_elements():
            key = f"{scope}.{name}".lower() if scope and f"{scope}.{name}".lower() in self.branch_index \
                else name.lower()
            other = self.element(key)
            if key in values:
                other = replace(other, values={**other.values, **values[key]})
            linked.append(other)
        return flat.element.link_values(flat.path, tuple(linked))

    @cached_property
    def sources(self) -> tuple[FlatElement, ...]:
        """Independent sources in order."""
        return tuple(f for f in self.elements if registry.is_source(f.element))

    @cached_property
    def is_linear(self) -> bool:
        """Whether every element is linear at DC: no diodes and no swing-limited op-amps.

        A ``limited`` op-amp (TL074: output swing and slew-rate limits) is
        nonlinear: its operating point may be saturated, and its small-signal
        gain is that of the operating point (the saturated gain when the output
        is clipped), as ngspice's ``.ac`` finds it from the library subcircuit.
        Analyses that take a linear circuit only (``op`` of a batch, the
        symbolic transfer function) treat it by its linear region.  One with
        ``ideal`` set (``ideal_opamps=True``) is linear.
        """
        return all(
            flat.element.linear
            and not (registry.is_opamp(flat.element) and flat.element.level == "limited"
                     and not flat.values.get("ideal"))
            for flat in self.elements)

    def opamps(self) -> tuple[FlatElement, ...]:
        """The op-amp elements."""
        return tuple(f for f in self.elements if registry.is_opamp(f.element))

    def voltage_sources(self) -> tuple[FlatElement, ...]:
        """The independent voltage sources."""
        return tuple(f for f in self.elements if registry.is_a(f.element, registry.VOLTAGE_SOURCE))


def iter_elements(elements: Iterable[Element]) -> Iterable[Element]:
    """Elements, skipping subcircuit instances (helper for listings)."""
    return (e for e in elements if not registry.is_subcircuit(e))
