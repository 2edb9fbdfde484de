"""Behavioural sources (B, and E/G/F/H with VALUE, TABLE or POLY) as one device of the contract.

An expression of ``nc`` controls (``V(a,b)``, ``I(Vx)``) is compiled on the host
(:mod:`circuitlab.devices.behavioral_tape`) into a tape of instructions in the parameter row;
:func:`evaluate` interprets it with forward-mode derivatives (value and full gradient, one
output).  Row layout and ngspice's function definitions: docs/devices.md, "Behavioural sources".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from circuitlab.devices.behavioral_ops import (  # noqa: F401 (opcodes: literals in the kernel)
    HEADER,
    HUGE,
    OP_CONST,
    OP_CONTROL,
    OP_ADD,
    OP_SUB,
    OP_MUL,
    OP_DIV,
    OP_POW,
    OP_NEG,
    OP_EXP,
    OP_LOG,
    OP_SQRT,
    OP_SIN,
    OP_COS,
    OP_TAN,
    OP_ATAN,
    OP_ABS,
    OP_TANH,
    OP_SINH,
    OP_COSH,
    OP_LOG10,
    OP_STEP,
    OP_RAMP,
    OP_MIN,
    OP_MAX,
    OP_LIMIT,
    OP_TABLE,
)
from circuitlab.devices.behavioral_tape import place

__all__ = ["TERMINALS", "INTERNAL", "CONTROLS", "OUTPUTS", "PARAMETER_NAMES", "DEFAULTS",
           "evaluate", "limit", "series_resistances", "parameters", "noise", "instance"]

TERMINALS = ("plus", "minus")
INTERNAL: tuple[str, ...] = ()
#: the controls are the expression's own (see :func:`instance`); none are fixed
CONTROLS: tuple[tuple[str, str], ...] = ()
OUTPUTS = (("plus", "minus"),)
PARAMETER_NAMES = ("controls", "instructions", "work", "unused")
DEFAULTS: dict[str, float] = {}


def _unary(op, x):
    """Value and derivative of a one-argument instruction at ``x``."""
    if op == OP_NEG:
        return -x, -1.0
    if op == OP_EXP:
        e = math.exp(min(x, 700.0))
        return e, e
    if op == OP_LOG or op == OP_LOG10:
        a = abs(x)
        if a < 1e-300:
            a = 1e-300
        scale = 1.0 if op == OP_LOG else 1.0 / math.log(10.0)
        return math.log(a) * scale, (scale / x if x != 0.0 else 0.0)
    if op == OP_SQRT:
        a = abs(x)
        r = math.sqrt(a)
        if r == 0.0:
            return 0.0, 0.0
        return r, (0.5 / r if x > 0.0 else -0.5 / r)
    if op == OP_SIN:
        return math.sin(x), math.cos(x)
    if op == OP_COS:
        return math.cos(x), -math.sin(x)
    if op == OP_TAN:
        t = math.tan(x)
        return t, 1.0 + t * t
    if op == OP_ATAN:
        return math.atan(x), 1.0 / (1.0 + x * x)
    if op == OP_ABS:
        return abs(x), (1.0 if x > 0.0 else (-1.0 if x < 0.0 else 0.0))
    if op == OP_TANH:
        t = math.tanh(x)
        return t, 1.0 - t * t
    if op == OP_SINH:
        y = min(max(x, -700.0), 700.0)
        return math.sinh(y), math.cosh(y)
    if op == OP_COSH:
        y = min(max(x, -700.0), 700.0)
        return math.cosh(y), math.sinh(y)
    if op == OP_STEP:
        return (1.0 if x > 0.0 else (0.0 if x < 0.0 else 0.5)), 0.0
    if op == OP_RAMP:
        return (x if x > 0.0 else 0.0), (1.0 if x > 0.0 else 0.0)
    return x, 1.0


def _binary(op, a, b):
    """Value and the two partial derivatives of a two-argument instruction."""
    if op == OP_ADD:
        return a + b, 1.0, 1.0
    if op == OP_SUB:
        return a - b, 1.0, -1.0
    if op == OP_MUL:
        return a * b, b, a
    if op == OP_DIV:
        if b == 0.0:
            return (HUGE if a >= 0.0 else -HUGE), 0.0, 0.0
        return a / b, 1.0 / b, -a / (b * b)
    if op == OP_POW:
        base = abs(a)
        if base == 0.0:
            if b < 0.0:
                return HUGE, 0.0, 0.0
            return 0.0, (b if b == 1.0 else 0.0), 0.0
        v = math.pow(base, b)
        sign = 1.0 if a > 0.0 else -1.0
        return v, sign * b * v / base, v * math.log(base)
    if op == OP_MIN:
        if a > b:
            return b, 0.0, 1.0
        return a, 1.0, 0.0
    if op == OP_MAX:
        if a > b:
            return a, 1.0, 0.0
        return b, 0.0, 1.0
    return 0.0, 0.0, 0.0


def _table(p, x, start, count):
    """Piecewise-linear table at ``x``: value and slope (the end values outside, as ngspice)."""
    if x <= p[start]:
        return p[start + count], 0.0
    last = start + count - 1
    if x >= p[last]:
        return p[last + count], 0.0
    k = start
    while k < last - 1 and x >= p[k + 1]:
        k += 1
    x0 = p[k]
    x1 = p[k + 1]
    y0 = p[k + count]
    y1 = p[k + 1 + count]
    slope = (y1 - y0) / (x1 - x0)
    return y0 + slope * (x - x0), slope


def evaluate(u, p, c, g, q, cq):
    """Run the tape: ``c[0]`` the expression's value, ``g[0, :nc]`` its gradient; no charge.

    Parameters
    ----------
    u
        The ``nc`` controls (V or A).
    p
        Parameter row (the tape, :func:`~circuitlab.devices.behavioral_tape.compile_tape`);
        its work area is overwritten.
    c, g, q, cq
        Written: ``c[0]`` the value, ``g[0, :nc]`` its gradient; ``q``, ``cq`` zero.

    Examples
    --------
    >>> from circuitlab.devices.behavioral_tape import compile_tape, read_expression
    >>> expression, _ = read_expression("exp(V(a)) - V(a)^2")
    >>> row = compile_tape(expression.tree, 1, {})
    >>> c, g, q, cq = np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.zeros((1, 1))
    >>> evaluate(np.array([0.0]), row, c, g, q, cq)  # exp(u) - u^2 and exp(u) - 2 u at u = 0
    >>> float(c[0]), float(g[0, 0])
    (1.0, 1.0)
    """
    nc = int(p[0])
    count = int(p[1])
    work = int(p[2])
    stride = nc + 1
    for i in range(count):
        base = HEADER + 4 * i
        op = int(p[base])
        dst = work + i * stride
        if op == OP_CONST:
            p[dst] = p[base + 1]
            for m in range(nc):
                p[dst + 1 + m] = 0.0
            continue
        if op == OP_CONTROL:
            j = int(p[base + 1])
            p[dst] = u[j]
            for m in range(nc):
                p[dst + 1 + m] = 1.0 if m == j else 0.0
            continue
        sa = work + int(p[base + 1]) * stride
        if op == OP_TABLE:
            v, da = _table(p, p[sa], int(p[base + 2]), int(p[base + 3]))
            p[dst] = v
            for m in range(nc):
                p[dst + 1 + m] = da * p[sa + 1 + m]
            continue
        if op >= OP_NEG and op <= OP_RAMP:
            v, da = _unary(op, p[sa])
            p[dst] = v
            for m in range(nc):
                p[dst + 1 + m] = da * p[sa + 1 + m]
            continue
        sb = work + int(p[base + 2]) * stride
        if op == OP_LIMIT:
            sc = work + int(p[base + 3]) * stride
            x = p[sa]
            low = p[sb]
            high = p[sc]
            if x < low:
                source = sb
            elif x > high:
                source = sc
            else:
                source = sa
            p[dst] = p[source]
            for m in range(nc):
                p[dst + 1 + m] = p[source + 1 + m]
            continue
        v, da, db = _binary(op, p[sa], p[sb])
        p[dst] = v
        for m in range(nc):
            p[dst + 1 + m] = da * p[sa + 1 + m] + db * p[sb + 1 + m]
    last = work + (count - 1) * stride
    c[0] = p[last]
    q[0] = 0.0
    for m in range(nc):
        g[0, m] = p[last + 1 + m]
        cq[0, m] = 0.0


def limit(u_new, u_old, p, out):
    """No limiting (the expression is the user's; ngspice does not limit B sources either); False.

    Parameters
    ----------
    u_new, u_old, p, out
        Proposed and previous controls, the tape (``p[0]`` the number of controls), ``u_new``
        copied (written).

    Examples
    --------
    >>> out = np.zeros(2)
    >>> limit(np.array([1.0, 2.0]), np.zeros(2), np.array([2.0]), out), out.tolist()
    (False, [1.0, 2.0])
    """
    nc = int(p[0])
    for j in range(nc):
        out[j] = u_new[j]
    return False


def series_resistances(p) -> tuple[tuple[str, str, float], ...]:
    """None: a behavioural source has no internal node (device contract: docs/devices.md).

    Parameters
    ----------
    p
        Parameter row (the tape).

    Examples
    --------
    >>> series_resistances(np.array([1.0]))
    ()
    """
    return ()


def parameters(model: Mapping[str, float], instance: Mapping[str, float], temperature: float,
               nominal: float) -> np.ndarray:
    """Not used: the row is the compiled tape (:func:`instance`); raises NotImplementedError.

    Parameters
    ----------
    model, instance, temperature, nominal
        As in the device contract (docs/devices.md; ignored).

    Examples
    --------
    >>> parameters({}, {}, 27.0, 27.0)
    Traceback (most recent call last):
    ...
    NotImplementedError: a behavioural source's parameter row is its compiled tape
    """
    raise NotImplementedError("a behavioural source's parameter row is its compiled tape")


def noise(u, p, c, g) -> list:
    """Noiseless (as ngspice's B, E, G, F and H sources): ``[]``.

    Parameters
    ----------
    u, p, c, g
        Controls, parameter row, output current and Jacobian at the operating point (unused).

    Examples
    --------
    >>> noise(np.zeros(1), np.array([1.0]), np.zeros(1), np.zeros((1, 1)))
    []
    """
    return []


def instance(element: Any, values: Mapping[str, float], nodes: tuple[int, ...], context: Any):
    """Place one behavioural source: its controls, its output and, for a voltage output, its branch row.

    Parameters
    ----------
    element
        The flat element (a :class:`~circuitlab.netlist.elements.behavioral.BehavioralVoltage`
        or ``BehavioralCurrent``).
    values
        Its numeric values (the parameters and coefficients the expression names).
    nodes
        Unknown indices of its nodes (``n+ n-`` then the controlling node pairs).
    context
        The host (:class:`circuitlab.analysis.device_instances.DeviceContext`).

    Examples
    --------
    >>> from circuitlab.analysis.device_instances import DeviceContext
    >>> from circuitlab.netlist.circuit import Circuit
    >>> flat = Circuit.from_spice("t\\nV1 b 0 1\\nB1 a 0 I=3*V(b)^2\\nR1 a 0 1\\n").flatten()
    >>> source, context = flat.elements[1], DeviceContext(flat, list(flat.unknown_names), 1e-12, 27.0, 27.0)
    >>> placed = instance(source, {}, tuple(flat.node(n) for n in source.nodes), context)
    >>> flat.unknown_names, placed.controls, placed.injections  # controlled by v(b); out of node a
    (('v(b)', 'v(a)', 'i(V1)'), ((0, -1),), ({1: -1.0},))
    """
    return place(element, values, nodes, context)
