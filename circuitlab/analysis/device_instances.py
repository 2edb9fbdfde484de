"""From a flat element to a placed nonlinear device: the one place elements meet device modules.

:func:`device_instance` reads the element's ``device_kind``, looks its module up
in :data:`circuitlab.devices.DEVICES` and places it in the MNA system: the
module's own ``instance`` hook when it has one (the op-amp, whose outputs
enter a branch row), otherwise the contract's generic path (``.model`` card
-> ``parameters`` -> ``series_resistances`` with internal nodes ->
``CONTROLS`` / ``OUTPUTS`` between terminals).  A new device kind (a BJT)
needs its module, its element class and its netlist card; nothing here or in
the solvers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import field
from typing import Any

import numpy as np

from circuitlab.data_classes import dataclass
from circuitlab.devices import DEVICES, DeviceInstance
from circuitlab.errors import AnalysisError, CircuitlabError, NetlistError
from circuitlab.netlist.circuit import FlatCircuit, FlatElement

__all__ = ["DeviceContext", "device_instance", "model_parameters"]


@dataclass
class DeviceContext:
    """What the host offers a device while it is placed.

    Attributes
    ----------
    flat
        The flat circuit.
    names
        Labels of the unknowns so far (internal nodes are appended).
    gmin
        Junction shunt conductance (S), passed to ``parameters`` as instance ``gmin``.
    temperature, nominal
        Simulation temperature and default TNOM (degC).
    env
        ``.param`` values for ``.model`` parameters written as expressions.
    branches
        Branch-current unknowns of the element being placed.
    """

    flat: FlatCircuit
    names: list[str]
    gmin: float
    temperature: float
    nominal: float
    env: Mapping[str, Any] = field(default_factory=dict)
    branches: tuple[int, ...] = ()
    #: parameter rows already computed, by (kind, model name, instance values): the devices of
    #: a board's channels share a few models
    rows: dict[tuple, np.ndarray] = field(default_factory=dict)

    def internal_node(self, label: str) -> int:
        """A new unknown ``v(label)``; returns its index."""
        self.names.append(f"v({label})")
        return len(self.names) - 1


def _origin(element: FlatElement) -> dict[str, Any]:
    origin = element.origin
    return {"source": origin.source, "line": origin.line} if origin is not None else {}


def _numeric_values(element: FlatElement) -> dict[str, float]:
    values: dict[str, float] = {}
    for key, value in element.values.items():
        if value is None or isinstance(value, str):
            continue
        array = np.asarray(value, dtype=float)
        if array.ndim:
            raise AnalysisError(f"{key} is a batch of values: nonlinear analyses take one circuit "
                                "at a time (loop over the samples)", element=element.path)
        values[key] = float(array)
    return values


def model_parameters(circuit: Any, name: str, defaults: Mapping[str, float], *, element: str | None,
                     env: Mapping[str, Any] | None, origin: Any) -> dict[str, float]:
    """Lower-case parameters of the ``.model`` card ``name``, ``defaults`` for missing ones.

    Parameters
    ----------
    circuit, name, defaults, element, env, origin
        The circuit holding the ``.model`` cards; the model name; the device's ``DEFAULTS`` (also
        the known parameter names); designator, ``.param`` values, origin (messages, expressions).

    Raises
    ------
    NetlistError
        For an unknown model or parameter, located at the card or the element.
    """
    card = circuit.model(name) if name else None
    if card is None:
        where = {"source": origin.source, "line": origin.line} if origin is not None else {}
        raise NetlistError(f"unknown model {name!r} (define it with .model)", element=element, **where)
    location = {"source": card.origin.source, "line": card.origin.line} if card.origin else {}
    try:
        values = {key.lower(): float(expression.evaluate(env)) for key, expression in card.parameters}
    except CircuitlabError as error:
        raise error.located(element=f".model {card.name}", **location) from None
    unknown = sorted(set(values) - set(defaults) - {"level"})
    if unknown:
        raise NetlistError(f"model {card.name}: unsupported parameters {', '.join(unknown)}",
                           element=f".model {card.name}", **location)
    return {**defaults, **values}


def device_instance(element: FlatElement, context: DeviceContext) -> DeviceInstance | None:
    """The device ``element`` places in the MNA system, or None (linear, or declined by its module).

    Parameters
    ----------
    element, context
        A flat element (its class's ``device_kind`` names the module); the host (unknown
        names, gmin, temperature).

    Raises
    ------
    NetlistError
        For an unknown model or invalid parameters, located at the element.
    """
    kind = getattr(element.element, "device_kind", None)
    if kind is None:
        return None
    module = DEVICES[kind]
    flat = context.flat
    nodes = tuple(flat.node(n) for n in element.nodes)
    values = _numeric_values(element)
    hook = getattr(module, "instance", None)
    try:
        if hook is not None:
            return hook(element, values, nodes, context)
        return _generic_instance(kind, module, element, values, nodes, context)
    except NetlistError as error:
        raise error.located(element=element.path, **_origin(element)) from None


def _generic_instance(kind: str, module: Any, element: FlatElement, values: dict[str, float],
                      nodes: tuple[int, ...], context: DeviceContext) -> DeviceInstance:
    path = element.path
    name = getattr(element.element, "model", None)
    key = (kind, name, tuple(sorted(values.items())))
    row = context.rows.get(key)
    if row is None:
        lookup = getattr(module, "model_parameters", None)
        if lookup is not None:
            model = lookup(context.flat.circuit, name, element=path, env=context.env, origin=element.origin)
        else:
            model = model_parameters(context.flat.circuit, name, module.DEFAULTS, element=path,
                                     env=context.env, origin=element.origin)
        row = np.asarray(module.parameters(model, {**values, "gmin": context.gmin}, context.temperature,
                                           context.nominal), dtype=float)
        context.rows[key] = row
    row = row.copy()
    where: dict[str, int] = {"0": -1}
    for index, terminal in enumerate(module.TERMINALS):
        where[terminal] = nodes[index] if index < len(nodes) else -1
    stamps: list[tuple[str, int, int, float]] = []
    for terminal, internal, resistance in module.series_resistances(row):
        if resistance > 0:
            node = context.internal_node(f"{path}#{terminal}")
            conductance = 1.0 / resistance
            outer = where[terminal]
            stamps += [("G", outer, outer, conductance), ("G", node, node, conductance),
                       ("G", outer, node, -conductance), ("G", node, outer, -conductance)]
            where[internal] = node
        else:
            where[internal] = where[terminal]
    controls = tuple((where[plus], where[minus]) for plus, minus in module.CONTROLS)
    injections = []
    labels = []
    terminal_names = dict(zip(module.TERMINALS, element.nodes))
    for source, target in module.OUTPUTS:
        column: dict[int, float] = {}
        for node, sign in ((where[source], -1.0), (where[target], 1.0)):
            if node >= 0:
                column[node] = column.get(node, 0.0) + sign
        injections.append(column)
        shown = " -> ".join(terminal_names.get(t.rstrip("'"), t) for t in (source, target))
        labels.append(f"{element.element.kind} {path} ({shown})")
    return DeviceInstance(element=path, kind=kind, parameters=row, controls=controls,
                          injections=tuple(injections), stamps=tuple(stamps), labels=tuple(labels))
