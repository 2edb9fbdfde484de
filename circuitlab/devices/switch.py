"""Voltage- and current-controlled switches (S with ``SW`` models, W with ``CSW``) with hysteresis.

A conductance ``1/RON`` or ``1/ROFF`` chosen by a control (``V(c+) - V(c-)`` for S, a voltage
source's current for W) as ngspice's sw/csw (swload.c), with the hysteresis state kept in the
parameter row (``p[STATE]``) and written by :func:`accept` (docs/devices.md, "Switches").
Controls: ``u0`` the switch voltage, ``u1`` the control; one output, the switch current.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.constants import BOLTZMANN, CELSIUS_TO_KELVIN
from circuitlab.errors import NetlistError

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS", "STATE",
           "evaluate", "limit", "accept", "series_resistances", "parameters", "small_signal", "noise",
           "instance", "MODEL_PARAMETERS"]

TERMINALS = ("plus", "minus")
INTERNAL: tuple[str, ...] = ()
#: the switch voltage and the control (placed by :func:`instance`: a node pair or a branch current)
CONTROLS = (("plus", "minus"), ("cplus", "cminus"))
OUTPUTS = (("plus", "minus"),)
PARAMETER_NAMES = ("gon", "goff", "threshold", "hysteresis", "state", "kelvin")
#: index of the on/off state in the parameter row
STATE = 4
DEFAULTS: dict[str, float] = {}
#: model type -> (threshold name, hysteresis name); RON = 1 ohm, ROFF = 1/gmin by default (ngspice)
MODEL_PARAMETERS = {"SW": ("vt", "vh"), "CSW": ("it", "ih")}


def _state(control, p):
    """On (1.0) above threshold + hysteresis, off (0.0) below threshold - hysteresis, else the kept state."""
    if control > p[2] + p[3]:
        return 1.0
    if control < p[2] - p[3]:
        return 0.0
    return p[STATE]


def evaluate(u, p, c, g, q, cq):
    """Switch current ``G(state) u0``; the control's derivative is zero (a piecewise-constant G).

    Parameters
    ----------
    u
        ``[switch voltage (V), control (V for S, A for W)]``.
    p
        Parameter row (:data:`PARAMETER_NAMES`).
    c, g, q, cq
        Written: ``c[0]`` switch current (A), ``g[0, :]`` = dc/du (S); no charge.

    Examples
    --------
    >>> row = parameters({"ron": 10.0, "roff": 1e6, "threshold": 1.0, "hysteresis": 0.5}, {}, 27.0, 27.0)
    >>> c, g, q, cq = np.zeros(1), np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2))
    >>> evaluate(np.array([2.0, 1.2]), row, c, g, q, cq)  # inside the band: the kept (off) state
    >>> float(c[0])
    2e-06
    >>> evaluate(np.array([2.0, 1.6]), row, c, g, q, cq)  # above VT + VH: on
    >>> float(c[0]), float(g[0, 1])
    (0.2, 0.0)
    """
    conductance = p[0] if _state(u[1], p) > 0.5 else p[1]
    c[0] = conductance * u[0]
    g[0, 0] = conductance
    g[0, 1] = 0.0
    q[0] = 0.0
    cq[0, 0] = 0.0
    cq[0, 1] = 0.0


def limit(u_new, u_old, p, out):
    """No limiting: ``out`` is ``u_new``; False (device contract: docs/devices.md).

    Parameters
    ----------
    u_new, u_old, p, out
        Proposed and previous controls, parameter row, the controls to use (written).

    Examples
    --------
    >>> out = np.zeros(2)
    >>> limit(np.array([5.0, 1.5]), np.zeros(2), np.zeros(6), out), out.tolist()
    (False, [5.0, 1.5])
    """
    out[0] = u_new[0]
    out[1] = u_new[1]
    return False


def accept(u, p):
    """Record the state at an accepted time point (the memory of the hysteresis band).

    Parameters
    ----------
    u
        Controls at the accepted point.
    p
        Parameter row; ``p[STATE]`` is written.

    Examples
    --------
    >>> row = parameters({"ron": 1.0, "roff": 1e6, "threshold": 1.0, "hysteresis": 0.5}, {}, 27.0, 27.0)
    >>> accept(np.array([0.0, 2.0]), row); float(row[STATE])
    1.0
    >>> accept(np.array([0.0, 0.8]), row); float(row[STATE])  # inside the band: kept on
    1.0
    >>> accept(np.array([0.0, 0.4]), row); float(row[STATE])
    0.0
    """
    p[STATE] = _state(u[1], p)


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """None: a switch has no internal node (device contract: docs/devices.md).

    Parameters
    ----------
    p
        Parameter row (:data:`PARAMETER_NAMES`).

    Examples
    --------
    >>> series_resistances(np.zeros(6))
    ()
    """
    return ()


def parameters(model: Mapping[str, float], instance: Mapping[str, float], temperature: float,
               nominal: float) -> np.ndarray:
    """The parameter row of one switch (:data:`PARAMETER_NAMES`).

    Parameters
    ----------
    model
        ``ron``, ``roff`` (ohm), ``threshold`` and ``hysteresis`` (V for S, A for W).
    instance
        ``on`` (0 or 1, default 0): the initial state.
    temperature, nominal
        Simulation temperature (degC, for the thermal noise); TNOM, unused (RON and ROFF have
        no temperature coefficient).

    Raises
    ------
    NetlistError
        Unless RON, ROFF > 0 and the hysteresis >= 0.

    Examples
    --------
    >>> row = parameters({"ron": 2.0, "roff": 1e6, "threshold": 1.0, "hysteresis": 0.5}, {"on": 1}, 27.0, 27.0)
    >>> row.tolist()  # 1/RON, 1/ROFF, VT, VH, state, kelvin
    [0.5, 1e-06, 1.0, 0.5, 1.0, 300.15]
    """
    ron, roff = model["ron"], model["roff"]
    if not (ron > 0 and roff > 0):
        raise NetlistError(f"switch needs RON > 0 and ROFF > 0 (got RON={ron:g}, ROFF={roff:g})")
    if model["hysteresis"] < 0:
        raise NetlistError("a negative switch hysteresis is not supported (ngspice's inverted band)")
    return np.array([1.0 / ron, 1.0 / roff, model["threshold"], model["hysteresis"],
                     float(instance.get("on", 0.0)), temperature + CELSIUS_TO_KELVIN], dtype=float)


def small_signal(g, cq, p) -> dict[str, float]:
    """The conductance of the state at the operating point: ``{"conductance": g[0, 0]}``.

    Parameters
    ----------
    g, cq, p
        Jacobian blocks ``dc/du``, ``dq/du`` (1 x 2) at the operating point; parameter row.

    Examples
    --------
    >>> row = parameters({"ron": 10.0, "roff": 1e6, "threshold": 1.0, "hysteresis": 0.0}, {}, 27.0, 27.0)
    >>> c, g, q, cq = np.zeros(1), np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2))
    >>> evaluate(np.array([0.0, 2.0]), row, c, g, q, cq)  # control above VT: on
    >>> small_signal(g, cq, row)  # 1/RON
    {'conductance': 0.1}
    """
    return {"conductance": float(g[0, 0])}


def noise(u, p, c, g) -> list:
    """Thermal noise of the present conductance, ``[(0, "thermal", 4 k T G)]`` (as ngspice's switch).

    Parameters
    ----------
    u, p, c, g
        Controls, parameter row, output current and Jacobian at the operating point.

    Examples
    --------
    >>> row = parameters({"ron": 10.0, "roff": 1e6, "threshold": 1.0, "hysteresis": 0.0}, {"on": 1}, 27.0, 27.0)
    >>> [(where, kind, round(float(psd(1e3)) / (4 * BOLTZMANN * 300.15 / 10.0), 12))  # 4kT/RON
    ...  for where, kind, psd in noise(None, row, None, np.array([[0.1, 0.0]]))]
    [(0, 'thermal', 1.0)]
    """
    return [(0, "thermal", lambda f, level=4 * BOLTZMANN * p[5] * float(g[0, 0]): level)]


def instance(element: Any, values: Mapping[str, float], nodes: tuple[int, ...], context: Any):
    """Place one switch: its ``.model`` card read, the control a node pair (S) or a branch current (W).

    Parameters
    ----------
    element
        The flat element (its ``element`` a :class:`~circuitlab.netlist.elements.switch.VoltageSwitch`
        or ``CurrentSwitch``).
    values
        Its numeric values (unused: the switch is described by its ``.model``).
    nodes
        Unknown indices of its nodes (``n+ n-``, then ``nc+ nc-`` for S).
    context
        The host (:class:`circuitlab.analysis.device_instances.DeviceContext`).

    Returns
    -------
    DeviceInstance
        The placed switch.

    Raises
    ------
    NetlistError
        For a missing or wrong-type model, or an unsupported model parameter.
    """
    from circuitlab.devices.instance import DeviceInstance

    switch = element.element
    circuit = context.flat.circuit
    card = circuit.model(switch.model)
    wanted = switch.model_type  # SW (voltage control) or CSW (current control)
    if card is None or card.type.upper() != wanted:
        found = "" if card is None else f" (it is a {card.type} model)"
        raise NetlistError(f"switch model {switch.model!r} must be a .model {wanted}{found}")
    where = {"source": card.origin.source, "line": card.origin.line} if card.origin else {}
    given = {key.lower(): float(expression.evaluate(context.env)) for key, expression in card.parameters}
    threshold_name, hysteresis_name = MODEL_PARAMETERS[wanted]
    unknown = sorted(set(given) - {threshold_name, hysteresis_name, "ron", "roff"})
    if unknown:
        raise NetlistError(f"model {card.name}: unsupported parameters {', '.join(unknown)}",
                           element=f".model {card.name}", **where)
    model = {"ron": given.get("ron", 1.0), "roff": given.get("roff", 1.0 / context.gmin),
             "threshold": given.get(threshold_name, 0.0), "hysteresis": given.get(hysteresis_name, 0.0)}
    row = parameters(model, {"on": 1.0 if switch.initial == "on" else 0.0}, context.temperature,
                     context.nominal)
    a, b = nodes[0], nodes[1]
    if wanted == "SW":
        control = (nodes[2], nodes[3])
    else:
        control = (context.flat.branch_resolver(element.path)(switch.control), -1)
    column: dict[int, float] = {}
    for node, sign in ((a, -1.0), (b, 1.0)):
        if node >= 0:
            column[node] = column.get(node, 0.0) + sign
    return DeviceInstance(element=element.path, kind="switch", parameters=row,
                          controls=((a, b), control), injections=(column,),
                          labels=(f"switch {element.path}",))
