"""Subcircuit expansion, value evaluation and DC topology checks.

The size of the expanded circuit (elements and MNA unknowns) is counted per
subcircuit definition before anything is expanded, so a netlist whose
subcircuits instantiate each other exponentially is refused in one line by the
``elements`` and ``unknowns`` budgets (:mod:`circuitlab.budgets`).  The circuit is a
:class:`~circuitlab.netlist.circuit.Circuit`, read by its attributes (typed ``Any``): this
module sits below it (docs/architecture.md, "The netlist modules").
"""

from __future__ import annotations

import operator
from collections import Counter
from collections.abc import Mapping
from dataclasses import replace
from itertools import chain, compress, repeat
from typing import TYPE_CHECKING, Any

from circuitlab.budgets import require
from circuitlab.errors import CircuitlabError, NetlistError, TopologyError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.netlist import registry
from circuitlab.netlist.data import (GROUND_NAMES, SubcircuitDefinition, _location, collection_paused, is_ground,
                                     symbol_name, without_foreign_text)
from circuitlab.netlist.directives import Global, find_cards
from circuitlab.netlist.elements import Element, SubcircuitInstance
from circuitlab.netlist.evaluation import ValueEvaluator
from circuitlab.netlist.flat import FlatCircuit, FlatElement, FlatTable, flat_element, paths_of
from circuitlab.netlist.table import ElementTable, kinds_of, nodes_of

if TYPE_CHECKING:  # annotations only (the functions import numpy where they use it)
    import numpy as np

MAX_DEPTH = 32
_SATURATED = 10**18  # counts beyond this are reported as this (they are refused anyway)


class _Context:
    """What an element's :meth:`~circuitlab.netlist.elements.Element.effective_values` may ask
    of the flattening: a ``.model`` card's evaluated parameters, the circuit temperature
    (read once, when an element needs it) and numbers in the flattening's domain."""

    def __init__(self, circuit: Any, env: Mapping[str, Any], evaluator: ValueEvaluator) -> None:
        self.circuit = circuit
        self.env = env
        self.evaluator = evaluator
        self.numeric = evaluator.domain == "numeric"
        self._models: dict[str, Any] = {}
        self._temperature: tuple[float, float] | None = None

    def model(self, name: str) -> Any:
        key = name.lower()
        if key not in self._models:
            model = self.circuit.model(name)
            if model is None:
                self._models[key] = None
            else:
                try:
                    parameters = {k: self.evaluator(v, self.env) for k, v in model.parameters}
                except CircuitlabError as error:
                    raise error.located(element=f".model {model.name}", **_location(model.origin)) from None
                self._models[key] = (model, parameters)
        return self._models[key]

    def temperature(self) -> tuple[float, float]:
        if self._temperature is None:
            from circuitlab.netlist.directives import simulation_temperature

            self._temperature = simulation_temperature(self.circuit)
        return self._temperature

    def expression(self, text: str, path: str, origin: Any) -> Any:
        """``text`` (a word of an element card that names no ``.model``) evaluated as a value."""
        from circuitlab.errors import ValueParseError

        try:
            return self.evaluator(Expression.parse(text), self.env)
        except ValueParseError:
            raise NetlistError(f"unknown model {text!r} (no .model card, nor a .param, of that name)",
                               element=path, **_location(origin)) from None

    def number(self, value: float) -> Any:
        return value if self.numeric else _convert_defaults({"x": value}, "sympy")["x"]


def _number_if_text(value: Any, name: str, circuit: Any) -> Any:
    """Text substitutions are SPICE numbers (``"3.3k"``), parsed here: never passed on as text."""
    if not isinstance(value, str):
        return value
    from circuitlab.values import parse_value

    try:
        return parse_value(value)
    except ValueParseError as error:
        raise error.located(source=circuit.source, element=name) from None


def flatten_circuit(
    circuit: Any, substitutions: Mapping[str, Any], *, domain: str, check: bool
) -> FlatCircuit:
    """Expand the subcircuits of ``circuit`` and evaluate every value (see :meth:`Circuit.flatten`).

    Parameters
    ----------
    circuit
        The circuit to flatten.
    substitutions
        Values by element path (``R1``, ``X1.R2``) or ``.param`` name
        (case-insensitive); numpy arrays give a batch axis, sympy expressions
        are used as is in the sympy domain, text is read as a SPICE number
        (``"3.3k"``; anything else raises :class:`~circuitlab.errors.ValueParseError`).
    domain
        ``"numeric"`` (floats / arrays) or ``"sympy"``.
    check
        Run :func:`check_topology` on the result.

    Raises
    ------
    circuitlab.errors.NetlistError
        When a substitution names no element or ``.param``.
    circuitlab.errors.TopologyError
        When ``check`` is set and the circuit cannot be solved at DC.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> circuit = Circuit.from_spice("t\\n.param r=1k\\nV1 a 0 1\\nR1 a 0 {2*r}\\n")
    >>> flatten_circuit(circuit, {}, domain="numeric", check=True).element("R1").values["value"]
    2000.0
    """
    try:
        with collection_paused():
            return _flatten(circuit, substitutions, domain=domain, check=check)
    except CircuitlabError as error:
        raise without_foreign_text(error, circuit.source) from None


def _flatten(circuit: Any, substitutions: Mapping[str, Any], *, domain: str, check: bool) -> FlatCircuit:
    top = _without_instances(circuit)
    if top is None:
        check_expansion_size(circuit)
    else:  # no subcircuit instance: the counts of the circuit as it is
        top.check_size()
    evaluator = ValueEvaluator(domain)
    lowered = {key.lower(): _number_if_text(value, key, circuit) for key, value in substitutions.items()}
    param_substitutions = {k: v for k, v in lowered.items() if circuit.param(k) is not None}
    element_substitutions = {k: v for k, v in lowered.items() if k not in param_substitutions}
    overrides = {path.lower(): expr for path, expr in circuit.overrides}
    try:
        env = evaluator.resolve(circuit.params, {}, param_substitutions, "",
                                dict(circuit.param_origins))
    except CircuitlabError as error:
        raise error.located(source=circuit.source) from None
    rows = _FlatRows(circuit.elements if isinstance(circuit.elements, ElementTable) else None)
    shared = global_nodes(circuit)
    _expand(circuit, circuit.elements, "", shared, env, evaluator, element_substitutions,
            overrides, rows, (), domain, shared, _Context(circuit, env, evaluator),
            None if top is None else top.mapped(shared))
    flat = _link_values(rows.elements())
    used = set(map(str.lower, paths_of(flat))) if element_substitutions else set()
    unknown = [k for k in element_substitutions if k not in used]
    if unknown:
        raise NetlistError(f"no element or .param named {unknown[0]!r} to substitute",
                           source=circuit.source)
    if top is not None:
        result = top.flat_circuit(flat, domain, shared)
    else:
        nodes: dict[str, str] = {}
        for node in dict.fromkeys(chain.from_iterable(nodes_of(flat))):
            if not is_ground(node):  # node names as written, in order, each looked at once
                nodes.setdefault(node.lower(), node)
        result = FlatCircuit(circuit=circuit, elements=flat, nodes=tuple(nodes.values()),
                             domain=domain)
    if check:
        check_topology(result)
    return result




def _without_instances(circuit: Any) -> _TopLevel | None:
    """The top level of a circuit without subcircuit instances; None for one with an instance."""
    kinds = Counter(kinds_of(circuit.elements))
    return None if any(registry.is_subcircuit(kind) for kind in kinds) else _TopLevel(circuit, kinds)


class _FlatRows:
    """The flat elements as :func:`_expand` makes them: the plain rows of the circuit's
    :class:`~circuitlab.netlist.table.ElementTable` as columns (``add_plain``), every other
    element as a flat element (``append``); :meth:`elements` gives the
    :class:`~circuitlab.netlist.table.FlatTable`."""

    def __init__(self, table: ElementTable | None) -> None:
        self.table = table
        # the FlatTable columns: kind, path, flat nodes, value and table row of each flat element
        self.kinds: list[type[Element]] = []
        self.paths: list[str] = []
        self.nodes: list[tuple[str, ...]] = []
        self.numbers: list[Any] = []
        self.rows: list[int] = []
        self.special: dict[int, FlatElement] = {}
        self.lowered: list[str] = []  # each path in lower case (the branch numbering's keys)

    def append(self, flat: FlatElement) -> None:
        self.special[len(self.paths)] = flat
        self.kinds.append(type(flat.element))
        self.paths.append(flat.path)
        self.lowered.append(flat.path.lower())
        self.nodes.append(flat.nodes)
        self.numbers.append(None)
        self.rows.append(-1)

    def extend_plain(self, kinds: list[type[Element]], paths: list[str], nodes: list[tuple[str, ...]],
                     numbers: list[float], rows: range, lowered: list[str]) -> None:
        """Add plain rows of the table (columns of equal length, ``lowered`` the paths in lower
        case): no flat element is built."""
        self.kinds += kinds
        self.paths += paths
        self.lowered += lowered
        self.nodes += nodes
        self.numbers += numbers
        self.rows += rows

    def elements(self) -> FlatTable:
        return FlatTable(self.table, self.kinds, self.paths, self.nodes, self.numbers, self.rows,
                         self.special, lowered=self.lowered)


class _TopLevel:
    """The nodes of a circuit without subcircuit instances, found in one pass: the flat circuit's
    nodes are its own (``gnd`` read as ``0``, a ``.global`` node by its first spelling), so its
    counts, node numbering and flat node names need no expansion."""

    def __init__(self, circuit: Any, kinds: Counter) -> None:
        self.circuit = circuit
        self.kinds = kinds
        self.written = list(dict.fromkeys(chain.from_iterable(nodes_of(circuit.elements))))
        self.lowered = list(map(str.lower, self.written))
        # a name is ground when its lower case is (is_ground: lower case never shortens a name)
        self.keys = dict.fromkeys(self.lowered)
        self.grounded = [name for name in GROUND_NAMES if self.keys.pop(name, "") is None]

    def check_size(self) -> None:
        """:func:`check_expansion_size` of the circuit: the same counts and refusals."""
        elements = sum(self.kinds.values())
        unknowns = len(self.keys) + sum(number * kind.branch_count for kind, number in self.kinds.items())
        source = {"source": self.circuit.source}
        require("elements", float(min(elements, _SATURATED)), "the circuit after subcircuit expansion",
                **source)
        require("unknowns", float(min(unknowns, _SATURATED)),
                "the circuit's MNA system after subcircuit expansion", **source)

    def mapped(self, shared: Mapping[str, str]) -> dict[str, str]:
        """Each node name as written -> its flat name (what ``_expand``'s ``map_node`` gives)."""
        if not shared:
            mapped = dict(zip(self.written, self.written))
        else:
            mapped = {name: shared.get(key, name) for name, key in zip(self.written, self.lowered)}
        for name in self.ground_spellings():
            mapped[name] = "0"
        return mapped

    def ground_spellings(self) -> list[str]:
        """The names as written that are ground (``0``, ``gnd``, ``GND``, ...)."""
        if not self.grounded:
            return []
        return list(compress(self.written, map(GROUND_NAMES.__contains__, self.lowered)))

    def flat_circuit(self, elements: FlatTable, domain: str,
                     shared: Mapping[str, str]) -> FlatCircuit:
        """The flat circuit of ``elements``, its node numbering known already."""
        first = dict(zip(reversed(self.lowered), reversed(self.written)))  # first spelling of each
        names = [shared.get(key) or first[key] for key in self.keys] if shared else \
            list(map(first.__getitem__, self.keys))
        result = FlatCircuit(circuit=self.circuit, elements=elements, nodes=tuple(names), domain=domain)
        node_index = dict(zip(self.keys, range(len(names))))
        result.__dict__["node_index"] = node_index  # the cached properties, as they compute them
        if not shared:
            terminals = dict(zip(self.written, map(node_index.get, self.lowered)))
            for name in self.ground_spellings():
                del terminals[name]  # the flat elements write "0"
            if self.grounded:
                terminals["0"] = -1
            result.__dict__["terminal_index"] = terminals
        return result


def expansion_size(circuit: Any) -> tuple[int, int, Element | None]:
    """Elements and MNA unknowns of ``circuit`` after subcircuit expansion, without expanding.

    Each definition is counted once (its own elements and internal nodes plus
    those of the definitions it instantiates), so the cost is linear in the
    netlist even when the expansion is exponential.  Unknown or recursive
    subcircuits count as empty here; :func:`flatten_circuit` reports them.

    Parameters
    ----------
    circuit
        The circuit.

    Returns
    -------
    tuple
        ``(elements, unknowns, instance)``: element and unknown counts (at most
        10^18), and the top-level subcircuit instance that contributes the most
        elements (``None`` without instances), to name in messages.
    """
    memo: dict[str, tuple[int, int]] = {}
    visiting: set[str] = set()

    def size_of(name: str) -> tuple[int, int]:
        """(elements, internal unknowns) of definition ``name``, iteratively (no recursion limit)."""
        stack = [name.lower()]
        while stack:
            key = stack[-1]
            if key in memo:
                stack.pop()
                continue
            definition = circuit.subcircuit(key)
            if definition is None:
                memo[key] = (0, 0)
                stack.pop()
                continue
            visiting.add(key)
            children = [e.subcircuit.lower() for e in definition.elements
                        if registry.is_subcircuit(e)]
            waiting = [c for c in children if c not in memo and c not in visiting]
            if waiting:
                stack += waiting
                continue
            ports = {port.lower() for port in definition.ports}
            elements, unknowns = _own_size(definition.elements, ports)
            for child in children:
                inner = memo.get(child, (0, 0))  # a recursive one counts as empty
                elements, unknowns = elements + inner[0], unknowns + inner[1]
            memo[key] = (min(elements, _SATURATED), min(unknowns, _SATURATED))
            visiting.discard(key)
            stack.pop()
        return memo[name.lower()]

    elements, unknowns = _own_size(circuit.elements, set())
    largest: tuple[int, Element | None] = (-1, None)
    instances = {kind for kind in set(kinds_of(circuit.elements)) if registry.is_subcircuit(kind)}
    for index, kind in enumerate(kinds_of(circuit.elements)) if instances else ():
        if kind in instances:
            element = circuit.elements[index]
            inner = size_of(element.subcircuit)
            elements, unknowns = elements + inner[0], unknowns + inner[1]
            if inner[0] > largest[0]:
                largest = (inner[0], element)
    return min(elements, _SATURATED), min(unknowns, _SATURATED), largest[1]


def _own_size(elements: tuple[Element, ...], ports: set[str]) -> tuple[int, int]:
    """Primitive elements, and their internal nodes plus branch currents, of one scope."""
    # node names as written, each looked at once
    written = dict.fromkeys(chain.from_iterable(nodes_of(elements)))
    nodes = {node.lower() for node in written if not is_ground(node)} - ports
    count = branches = 0
    for kind, number in Counter(kinds_of(elements)).items():  # the kind declares its branches
        if not registry.is_subcircuit(kind):
            count += number
            branches += number * kind.branch_count
    return count, len(nodes) + branches


def check_expansion_size(circuit: Any) -> None:
    """Refuse a circuit whose expansion exceeds the ``elements`` or ``unknowns`` budget (a one-line
    :class:`~circuitlab.budgets.BudgetError` at the top-level instance that contributes most).

    Parameters
    ----------
    circuit
        The circuit, counted with :func:`expansion_size` (nothing is expanded).
    """
    elements, unknowns, instance = expansion_size(circuit)
    location = dict(_location(instance.origin)) if instance is not None else {"source": circuit.source}
    if instance is not None:
        location["element"] = instance.name
        location.setdefault("source", circuit.source)
    require("elements", float(elements), "the circuit after subcircuit expansion", **location)
    require("unknowns", float(unknowns), "the circuit's MNA system after subcircuit expansion",
            **location)


def global_nodes(circuit: Any) -> dict[str, str]:
    """The nodes named on ``.global`` cards, by lower-case name (ground excluded).

    Parameters
    ----------
    circuit
        The circuit whose directives are read.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> global_nodes(Circuit.from_spice("t\\n.global VCC 0\\nV1 VCC 0 5\\nR1 VCC 0 1k\\n"))
    {'vcc': 'VCC'}
    """
    shared: dict[str, str] = {}
    for card in find_cards(circuit, Global):
        for node in card.nodes:
            if not is_ground(node):
                shared.setdefault(node.lower(), node)
    return shared


def _expand(
    circuit: Any,
    elements: tuple[Element, ...],
    prefix: str,
    node_map: Mapping[str, str],
    env: Mapping[str, Any],
    evaluator: ValueEvaluator,
    substitutions: Mapping[str, Any],
    overrides: Mapping[str, Expression],
    out: _FlatRows,
    stack: tuple[str, ...],
    domain: str,
    shared: Mapping[str, str],
    context: _Context,
    top_nodes: dict[str, str] | None = None,
) -> None:
    # node name as written -> flat name, in this scope (``top_nodes``: known for every node already)
    mapped: dict[str, str] = {} if top_nodes is None else top_nodes

    def map_node(node: str) -> str:
        if is_ground(node):
            return "0"
        key = node.lower()
        if key in node_map:
            return node_map[key]
        return f"{prefix}{node}"

    numeric = domain == "numeric"
    lookup = mapped.__getitem__
    edited = bool(substitutions or overrides)
    renamed = None  # at the top level: the node names as written that flattening renames
    if not prefix:
        if top_nodes is None:
            for node in dict.fromkeys(chain.from_iterable(nodes_of(elements))):
                mapped[node] = map_node(node)
        renamed = set(compress(mapped, map(operator.ne, mapped, mapped.values())))

    def expand_one(element: Element) -> None:
        """Add the flat element(s) of ``element`` to ``out``."""
        if renamed is not None:  # 'gnd' is '0' and a .global node has its first spelling
            path = element.name
            nodes = element.nodes if not renamed or renamed.isdisjoint(element.nodes) \
                else tuple(map(lookup, element.nodes))
        else:
            path = f"{prefix}{element.name}"
            try:
                nodes = tuple(map(lookup, element.nodes))
            except KeyError:
                for node in element.nodes:
                    if node not in mapped:
                        mapped[node] = map_node(node)
                nodes = tuple(map(lookup, element.nodes))
        if numeric:
            # a finite number alone (most elements of a large netlist): the value as evaluated
            # below, which the kind's checks pass as is
            value = element.plain_value()
            if value is not None and not (edited and (path.lower() in substitutions
                                                      or path.lower() in overrides)):
                out.append(flat_element(path, element, nodes, {"value": value}))
                return
        if registry.is_subcircuit(element):
            definition = circuit.subcircuit(element.subcircuit)
            if definition is None:
                wanted = "/" + element.subcircuit.lower()
                hidden = [d.name for d in circuit.subcircuits if d.name.lower().endswith(wanted)]
                hint = (f" (a .subckt {element.subcircuit} is defined inside .subckt "
                        f"{hidden[0].rpartition('/')[0]}, and is known only there)" if hidden else "")
                raise NetlistError(
                    f"unknown subcircuit {element.subcircuit!r}{hint}", element=path,
                    **_location(element.origin),
                )
            if definition.name.lower() in stack:
                cycle = " -> ".join(stack + (definition.name.lower(),))
                raise NetlistError(f"recursive subcircuit definition ({cycle})", element=path,
                                   **_location(element.origin))
            if len(stack) >= MAX_DEPTH:
                raise NetlistError("subcircuits nested too deeply", element=path,
                                   **_location(element.origin))
            if len(nodes) != len(definition.ports):
                raise NetlistError(
                    f"subcircuit {definition.name} has {len(definition.ports)} ports but "
                    f"{len(nodes)} nodes were given", element=path, **_location(element.origin),
                )
            inner_env = _instance_env(definition, element, env, evaluator, path)
            # a .global node is the same node in every instance (a port of that name still
            # connects where the instance line says, as in ngspice)
            inner_map = dict(shared)
            inner_map.update({port.lower(): node for port, node in zip(definition.ports, nodes)})
            _expand(circuit, definition.elements, f"{path}.", inner_map, inner_env, evaluator,
                    substitutions, overrides, out, stack + (definition.name.lower(),), domain, shared,
                    context)
            return
        values = {}
        key = path.lower()
        if overrides and key in overrides and element.primary_field is not None:
            # an edit sets the value in the circuit: the element becomes plain
            element = element.with_value(overrides[key])
        for field_name, expression in element.expressions().items():
            try:
                values[field_name] = expression.evaluate(env) if numeric else evaluator(expression, env)
            except CircuitlabError as error:
                raise error.located(element=path, **_location(element.origin)) from None
        defaults = element.default_values()  # an op-amp's library A0, GBW, ... under its own values
        if defaults:
            values = {**_convert_defaults(defaults, domain), **values}
        # the value in the circuit (.model, m=, scale=, temperature); a substitution below sets
        # that effective value (Monte Carlo samples around it)
        values = element.effective_values(values, context, path)
        if key in substitutions:
            field_name = element.primary_field
            if field_name is None:
                raise NetlistError("this element has no single value to substitute", element=path,
                                   **_location(element.origin))
            values[field_name] = substitutions[key]
        if numeric:
            element.check_values(path, values)  # the kind refuses values it cannot stamp
        if element.control_field is not None:
            element = replace(element, control=element.control)
        out.append(flat_element(path, element, nodes, values))

    table = elements if isinstance(elements, ElementTable) and numeric else None
    if table is None:
        for element in elements:
            expand_one(element)
        return
    # the circuit's plain rows (prefix "": a table is the top level), column by column: a finite
    # number alone is the value as evaluated, which the kind's checks pass as is (the kind says
    # once per distinct value object: the reader shares one per value word); no element is built
    kinds, names, values = table.kinds, table.names, table.values
    lowered = table.lowered_names()  # the duplicate check made them: the rows' flat paths, lowered
    identities = list(map(id, values))
    keys = list(zip(kinds, identities))
    by_identity = dict(zip(identities, values))
    plain = dict.fromkeys(keys)
    for kind, identity in plain:
        value = by_identity[identity]
        plain[kind, identity] = None if value is None else kind.plain_card_value(value)
    numbers = list(map(plain.__getitem__, keys))
    nodes = table.nodes
    if renamed:  # 'gnd' is '0' and a .global node has its first spelling
        nodes = [row if renamed.isdisjoint(row) else tuple(map(lookup, row)) for row in nodes]
    # the rows flattened element by element: read as elements, not plain, or edited
    one_by_one = set(table.special)
    one_by_one.update(compress(range(len(numbers)), map(operator.is_, numbers, repeat(None))))
    if edited:
        one_by_one.update(index for index, key in enumerate(map(str.lower, names))
                          if key in substitutions or key in overrides)
    start = 0
    for index in sorted(one_by_one) + [len(names)]:
        if index > start:
            out.extend_plain(kinds[start:index], names[start:index], nodes[start:index],
                             numbers[start:index], range(start, index), lowered[start:index])
        if index < len(names):
            expand_one(table[index])
        start = index + 1


def _link_values(flat: FlatTable) -> FlatTable:
    """Add the values an element reads from others (a K's inductances), names scoped as F/H controls."""
    kinds = kinds_of(flat)
    linking = {kind for kind in set(kinds)
               if getattr(kind, "linked_elements", None) is not Element.linked_elements}
    positions = [index for index, kind in enumerate(kinds) if kind in linking] if linking else []
    if not any(flat[index].element.linked_elements() for index in positions):
        return flat  # most circuits: no K element (a kind that links none keeps the default)
    by_path = {key: index for index, key in enumerate(flat.lowered_paths())}
    special = dict(flat.special)
    for index in positions:
        item = flat[index]
        names = item.element.linked_elements()
        if names:
            scope = item.path.rpartition(".")[0]
            found = []
            for name in names:
                key = f"{scope}.{name}".lower() if scope else name.lower()
                other = by_path.get(key, by_path.get(name.lower()))
                if other is None:
                    raise NetlistError(f"no element named {name!r}", element=item.path,
                                       **_location(item.element.origin))
                found.append(flat[other])
            values = {**item.values, **item.element.link_values(item.path, tuple(found))}
            special[index] = replace(item, values=values)
    return FlatTable(flat.table, flat.kinds, flat.paths, flat.nodes, flat.numbers, flat.rows, special,
                     lowered=flat.lowered_paths())


def _convert_defaults(defaults: Mapping[str, float], domain: str) -> dict[str, Any]:
    if domain == "numeric":
        return dict(defaults)
    import sympy

    return {k: sympy.nsimplify(v, rational=True) for k, v in defaults.items()}


def _instance_env(
    definition: SubcircuitDefinition,
    instance: SubcircuitInstance,
    env: Mapping[str, Any],
    evaluator: ValueEvaluator,
    path: str,
) -> dict[str, Any]:
    inner = dict(env)
    given = {name.lower(): expr for name, expr in instance.parameters}
    declared = {name.lower() for name, _ in definition.parameters}
    for name in given:
        if name not in declared:
            raise NetlistError(
                f"subcircuit {definition.name} has no parameter {name!r}", element=path,
                **_location(instance.origin),
            )
    for name, default in definition.parameters:
        key = name.lower()
        expression = given.get(key, default)
        scope = env if key in given else inner
        try:
            inner[key] = evaluator(expression, scope)
        except CircuitlabError as error:
            raise error.located(element=path, **_location(instance.origin)) from None
    if definition.params:
        try:
            inner = evaluator.resolve(definition.params, inner, {}, path, dict(definition.param_origins))
        except CircuitlabError as error:
            raise error.located(**_location(definition.origin)) from None
    return inner


# ------------------------------------------------------------------ topology
class _UnionFind:
    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def find(self, node: str) -> str:
        self.parent.setdefault(node, node)
        while self.parent[node] != node:
            self.parent[node] = self.parent[self.parent[node]]
            node = self.parent[node]
        return node

    def union(self, a: str, b: str) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[ra] = rb
        return True


def _pair_nodes(flat: FlatElement, pair: tuple[int, int]) -> tuple[str, str]:
    a, b = pair
    first = flat.nodes[a].lower() if a >= 0 else "0"
    second = flat.nodes[b].lower() if b >= 0 else "0"
    return ("0" if is_ground(first) else first), ("0" if is_ground(second) else second)


#: rounds of hooking after which :func:`_grounded_at_dc` leaves the question to the walk
def component_labels(size: int, rows: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """The connected components of the graph on ``size`` vertices with edges ``rows[k] -- columns[k]``.

    Parameters
    ----------
    size
        Number of vertices (MNA unknowns, possibly followed by auxiliary vertices).
    rows, columns
        Edge end points (the row and column of every stored matrix entry); ground (``-1``) has
        no edges.

    Returns
    -------
    numpy.ndarray
        ``labels[v]``: the smallest vertex of ``v``'s component (int64, shape ``(size,)``).

    Examples
    --------
    >>> import numpy as np
    >>> component_labels(5, np.array([0, 3, 2]), np.array([2, 4, 2])).tolist()
    [0, 1, 0, 3, 3]
    """
    import numpy as np

    parent = np.arange(size, dtype=np.int64)
    rows = np.asarray(rows, dtype=np.int64)
    columns = np.asarray(columns, dtype=np.int64)
    keep = (rows != columns) & (rows >= 0) & (columns >= 0)
    rows, columns = rows[keep], columns[keep]
    # hooking and pointer jumping: every root joins the smallest root it shares an edge with,
    # then every vertex points at its root again; each vertex only ever moves to smaller labels
    while rows.size:
        first, second = parent[rows], parent[columns]
        differ = first != second
        if not differ.any():
            break
        np.minimum.at(parent, np.maximum(first[differ], second[differ]),
                      np.minimum(first[differ], second[differ]))
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
    return parent


def _grounded_at_dc(flat_circuit: FlatCircuit) -> bool:
    """Whether every node of ``flat_circuit`` has a DC path to ground, by connected components
    over arrays (:func:`component_labels` of the DC paths, ground a vertex of its own): True only
    when it does; False leaves the answer (and the message naming the first node without one, at
    its first element) to the walk of :func:`check_topology`."""
    import numpy as np

    size = len(flat_circuit.nodes)  # the unknown index of every node; ground is ``size`` here
    firsts: list[np.ndarray] = []
    seconds: list[np.ndarray] = []
    try:
        for kind in dict.fromkeys(flat_circuit.element_kinds):
            if not kind.dc_paths:
                continue
            found = flat_circuit.kind_terminals(kind)
            if found is None:
                return False
            terminals = found[1]
            ground = np.full(len(terminals), -1, dtype=np.int64)
            for a, b in kind.dc_paths:
                firsts.append(terminals[:, a] if a >= 0 else ground)
                seconds.append(terminals[:, b] if b >= 0 else ground)
    except (CircuitlabError, KeyError, IndexError):
        return False  # a flat circuit not made by flattening: the walk says what is wrong
    first = np.concatenate(firsts) if firsts else np.zeros(0, dtype=np.int64)
    second = np.concatenate(seconds) if seconds else np.zeros(0, dtype=np.int64)
    first[first < 0] = size
    second[second < 0] = size
    labels = component_labels(size + 1, first, second)
    return bool((labels == labels[size]).all())


def check_topology(flat_circuit: FlatCircuit) -> None:
    """Raise :class:`TopologyError` if the circuit cannot be solved at DC.

    Checks: a ground node exists; every node has a DC path to ground; no loop
    consists only of voltage sources, inductors and op-amp outputs; current
    controlled sources name an existing voltage source.

    Parameters
    ----------
    flat_circuit
        The flattened circuit; errors name the file, line and element of the
        card that causes them.
    """
    circuit = flat_circuit.circuit
    if not flat_circuit.elements:
        raise TopologyError("the circuit has no elements", source=circuit.source)
    if not any(map(is_ground, chain.from_iterable(nodes_of(flat_circuit.elements)))):
        first = flat_circuit.elements[0]
        raise TopologyError("no element connects to ground (node 0 or gnd)",
                            element=first.path, **_location(first.origin))
    kinds = set(flat_circuit.element_kinds)
    controlled = {kind for kind in kinds if kind.control_field is not None}
    for flat in flat_circuit.of_kinds(controlled.__contains__) if controlled else ():
        element = flat.element
        if element.control_field is not None:
            scope = flat.path.rpartition(".")[0]
            candidates = [f"{scope}.{element.control}".lower()] if scope else []
            candidates.append(element.control.lower())
            if not any(flat_circuit.branch_index.get(c) and
                       registry.is_a(flat_circuit.element(c).element, registry.VOLTAGE_SOURCE)
                       for c in candidates if c in flat_circuit.branch_index):
                raise TopologyError(
                    f"controlling source {element.control!r} is not a voltage source of the circuit",
                    element=flat.path, **_location(flat.origin),
                )
    # voltage-source loops
    loops = _UnionFind()
    defining = {kind for kind in kinds if kind.voltage_defining}
    for flat in flat_circuit.of_kinds(defining.__contains__) if defining else ():
        for pair in flat.element.voltage_defining:
            a, b = _pair_nodes(flat, pair)
            if a == b or not loops.union(a, b):
                raise TopologyError(
                    "loop of voltage sources, inductors or op-amp outputs: "
                    f"{flat.element.kind} {flat.path} closes it (its voltage is over-determined)",
                    element=flat.path, **_location(flat.origin),
                )
    if _grounded_at_dc(flat_circuit):
        return
    # DC path to ground: union-find over node numbers (a large netlist has one per node)
    numbers: dict[str, int] = {}  # node name (lower case, ground "0") -> number
    written: dict[str, int] = {}  # node name as written -> number
    parent: list[int] = []
    first_seen: list[FlatElement | None] = []  # the first element at each node

    def number_of(key: str, flat: FlatElement | None) -> int:
        found = numbers.get(key)
        if found is None:
            found = numbers[key] = len(parent)
            parent.append(found)
            first_seen.append(flat)
        return found

    def find(node: int) -> int:
        while parent[node] != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    for flat in flat_circuit.elements:
        terminals = []
        for node in flat.nodes:
            found = written.get(node)
            if found is None:
                found = written[node] = number_of("0" if is_ground(node) else node.lower(), flat)
            terminals.append(found)
        for a, b in flat.element.dc_paths:
            first = find(terminals[a] if a >= 0 else number_of("0", None))
            second = find(terminals[b] if b >= 0 else number_of("0", None))
            if first != second:
                parent[first] = second
    ground = find(number_of("0", None))
    for node in flat_circuit.nodes:
        key = node.lower()
        if find(numbers[key]) != ground:
            culprit = first_seen[numbers[key]]
            raise TopologyError(
                f"node {node!r} has no DC path to ground (it is connected only through "
                "capacitors, current sources or amplifier inputs); add a resistor to ground",
                element=culprit.path, **_location(culprit.origin),
            )


def symbolic_values(flat_circuit: FlatCircuit) -> dict[str, Any]:
    """One positive sympy symbol (:func:`~circuitlab.netlist.data.symbol_name`) per primary value of each
    resistor, capacitor, inductor and controlled source, by path.

    Parameters
    ----------
    flat_circuit
        The flattened circuit.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> symbolic_values(Circuit.from_spice("rc\\nV1 in 0 1\\nR1 in out 1k\\nC1 out 0 1u\\n").flatten())
    {'R1': R1, 'C1': C1}
    """
    import sympy

    return {
        flat.path: sympy.Symbol(symbol_name(flat.path), positive=True)
        for flat in flat_circuit.elements
        if flat.element.primary_field and (registry.is_passive(flat.element)
                                           or registry.is_a(flat.element, registry.CONTROLLED_SOURCE))
    }
