"""Host side of the behavioural device: expression text -> controls -> a tape in a parameter row.

:func:`read_expression` rewrites ``V(a)``, ``V(a,b)`` and ``I(Vx)`` into control names and parses
the rest with the whitelist parser :mod:`circuitlab.expressions` (never ``eval``);
:func:`compile_tape` turns the tree into the instruction row that
:func:`circuitlab.devices.behavioral.evaluate` interprets; :func:`place` puts one source into
the host's MNA system.  Plain Python, never compiled.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from circuitlab.budgets import require_memory
from circuitlab.devices import behavioral_ops as _b
from circuitlab.errors import NetlistError
from circuitlab.expressions import Expression

__all__ = ["CONTROL_PREFIX", "read_expression", "poly_terms", "poly_size", "poly_tree", "free_names", "compile_tape", "place",
           "MAX_INSTRUCTIONS"]

#: control j of an expression is the name ``CONTROL_PREFIX + str(j)`` in its tree
CONTROL_PREFIX = "ctl__"
#: coefficient i of a POLY is the name ``COEFFICIENT_PREFIX + str(i)``
COEFFICIENT_PREFIX = "coef__"
#: most instructions of one source (bounds the parameter row a netlist can ask for)
MAX_INSTRUCTIONS = 20_000

_REFERENCE = re.compile(r"(?<![A-Za-z0-9_.])([vViI])\s*\(\s*([^(),\s]+)\s*(?:,\s*([^(),\s]+)\s*)?\)")

_UNARY = {"exp": _b.OP_EXP, "log": _b.OP_LOG, "ln": _b.OP_LOG, "log10": _b.OP_LOG10, "sqrt": _b.OP_SQRT,
          "sin": _b.OP_SIN, "cos": _b.OP_COS, "tan": _b.OP_TAN, "atan": _b.OP_ATAN, "abs": _b.OP_ABS,
          "tanh": _b.OP_TANH, "sinh": _b.OP_SINH, "cosh": _b.OP_COSH, "u": _b.OP_STEP,
          "uramp": _b.OP_RAMP}
_BINARY = {"+": _b.OP_ADD, "-": _b.OP_SUB, "*": _b.OP_MUL, "/": _b.OP_DIV, "^": _b.OP_POW,
           "pow": _b.OP_POW, "min": _b.OP_MIN, "max": _b.OP_MAX}


def read_expression(text: str) -> tuple[Expression, tuple[tuple[str, ...], ...]]:
    """``text`` with its control references replaced, parsed; and the controls in order.

    Parameters
    ----------
    text
        A behavioural expression, e.g. ``2*V(a,b)*I(Vx) + k``.

    Returns
    -------
    (Expression, controls)
        Controls are ``("v", plus, minus)`` (minus ``"0"`` for ``V(a)``) or ``("i", source)``.

    Raises
    ------
    circuitlab.errors.ValueParseError
        For text the whitelist parser refuses (comparisons and ``?:`` among them).
    NetlistError
        For ``I(a,b)`` (a current names one voltage source).

    Examples
    --------
    >>> expression, controls = read_expression("2*V(a,b)*I(Vx) + V(a, b) + V(c)")
    >>> controls
    (('v', 'a', 'b'), ('i', 'Vx'), ('v', 'c', '0'))
    >>> str(expression)
    '2*ctl__0*ctl__1 + ctl__0 + ctl__2'
    """
    controls: list[tuple[str, ...]] = []

    def replace(match: re.Match) -> str:
        letter, first, second = match.group(1).lower(), match.group(2), match.group(3)
        if letter == "v":
            control = ("v", first, second if second is not None else "0")
        else:
            if second is not None:
                raise NetlistError(f"I({first},{second}) names two elements; I() takes one voltage source")
            control = ("i", first)
        key = tuple(part.lower() for part in control)
        for index, known in enumerate(controls):
            if tuple(part.lower() for part in known) == key:
                return f"{CONTROL_PREFIX}{index}"
        controls.append(control)
        return f"{CONTROL_PREFIX}{len(controls) - 1}"

    rewritten = _REFERENCE.sub(replace, text)
    return Expression.parse(rewritten), tuple(controls)


def _balanced(op: str, items: list[tuple]) -> tuple:
    """``items`` joined by ``op`` as a balanced tree (depth log2 n: no deep recursion for long POLYs)."""
    while len(items) > 1:
        items = [("bin", op, items[k], items[k + 1]) if k + 1 < len(items) else items[k]
                 for k in range(0, len(items), 2)]
    return items[0]


def poly_terms(dimensions: int, coefficient_count: int):
    """The control indices of each POLY(n) term in SPICE's order (degree 0, 1, 2, ...).

    Terms of degree ``d`` are the index combinations with repetition ``i1 <= ... <= id`` in
    lexicographic order: ``p0 + p1 x1 + ... + pn xn + p(n+1) x1^2 + p x1 x2 + ...``.

    Parameters
    ----------
    dimensions
        ``n`` of POLY(n): the number of controls.
    coefficient_count
        Number of coefficients given (the terms stop there, mid-degree if need be).

    Yields
    ------
    tuple of int
        The control indices multiplied in each term (``()`` for the constant).

    Examples
    --------
    >>> list(poly_terms(2, 5))
    [(), (0,), (1,), (0, 0), (0, 1)]
    """
    index = 0
    degree = 0
    while index < coefficient_count:
        for combination in itertools.combinations_with_replacement(range(dimensions), degree):
            if index >= coefficient_count:
                return
            yield combination
            index += 1
        degree += 1


def poly_size(dimensions: int, coefficient_count: int) -> int:
    """Instructions of the POLY's tape (checked against :data:`MAX_INSTRUCTIONS` before building it).

    An upper bound (one more than the tape of :func:`poly_tree`), computed without building it.

    Parameters
    ----------
    dimensions, coefficient_count
        As in :func:`poly_terms`.

    Returns
    -------
    int
        The instruction count.

    Examples
    --------
    >>> coefficients = {f"{COEFFICIENT_PREFIX}{i}": 1.0 for i in range(6)}
    >>> poly_size(2, 6), int(compile_tape(poly_tree(2, 6), 2, coefficients)[1])
    (28, 27)
    """
    return sum(2 * len(term) + 2 for term in poly_terms(dimensions, coefficient_count))


def poly_tree(dimensions: int, coefficient_count: int) -> tuple:
    """The SPICE POLY(n) polynomial as a tree, coefficients named ``coef__i``, controls ``ctl__j``.

    Parameters
    ----------
    dimensions, coefficient_count
        As in :func:`poly_terms`.

    Examples
    --------
    >>> poly_tree(1, 2)  # coef__0 + coef__1 ctl__0: the tuples of circuitlab.expressions
    ('bin', '+', ('name', 'coef__0'), ('bin', '*', ('name', 'coef__1'), ('name', 'ctl__0')))
    """
    terms = []
    for index, combination in enumerate(poly_terms(dimensions, coefficient_count)):
        factors = [("name", f"{COEFFICIENT_PREFIX}{index}")]
        factors += [("name", f"{CONTROL_PREFIX}{j}") for j in combination]
        terms.append(_balanced("*", factors))
    return _balanced("+", terms)


def free_names(tree: tuple) -> list[str]:
    """Names in ``tree`` that are neither controls nor POLY coefficients (``.param`` names, pi).

    Parameters
    ----------
    tree
        An expression tree from :func:`read_expression` or :func:`poly_tree`.

    Returns
    -------
    list of str
        The names, lower-case, in order of first appearance.

    Examples
    --------
    >>> expression, _ = read_expression("Gain*V(a) + offset*gain")
    >>> free_names(expression.tree)
    ['gain', 'offset']
    """
    found: list[str] = []

    def walk(node: tuple) -> None:
        kind = node[0]
        if kind == "name":
            name = node[1]
            if not name.startswith((CONTROL_PREFIX, COEFFICIENT_PREFIX)) and name.lower() not in found:
                found.append(name.lower())
        elif kind == "neg":
            walk(node[1])
        elif kind == "bin":
            walk(node[2])
            walk(node[3])
        elif kind == "call":
            for argument in node[2]:
                walk(argument)

    walk(tree)
    return found


def compile_tape(tree: tuple, control_count: int, values: Mapping[str, float],
                 table: Sequence[tuple[float, float]] | None = None) -> np.ndarray:
    """The parameter row of ``tree`` (and, for TABLE, its points applied to the tree's value).

    Parameters
    ----------
    tree
        The expression tree, controls named ``ctl__j``.
    control_count
        Number of controls (the gradient's length).
    values
        ``p:name`` for each free name (:func:`free_names`) and ``coef__i`` for POLY coefficients.
    table
        TABLE points ``(x, y)``, x increasing; None for VALUE, POLY and B forms.

    Returns
    -------
    numpy.ndarray
        The parameter row (layout in :mod:`circuitlab.devices.behavioral`).

    Raises
    ------
    NetlistError
        For a function a behavioural source does not evaluate, or a tape over
        :data:`MAX_INSTRUCTIONS`, or TABLE abscissae that do not increase.

    Examples
    --------
    >>> from circuitlab.devices.behavioral import evaluate
    >>> expression, _ = read_expression("k*V(a)*V(b)")
    >>> row = compile_tape(expression.tree, 2, {"p:k": 2.0})
    >>> c, g, q, cq = np.zeros(1), np.zeros((1, 2)), np.zeros(1), np.zeros((1, 2))
    >>> evaluate(np.array([3.0, 0.5]), row, c, g, q, cq)
    >>> float(c[0]), g[0].tolist()  # 2 a b and its gradient (2 b, 2 a)
    (3.0, [1.0, 6.0])
    """
    instructions: list[tuple[float, float, float, float]] = []
    data: list[float] = []

    def emit(op: int, a: float = 0.0, b: float = 0.0, c: float = 0.0) -> int:
        instructions.append((float(op), float(a), float(b), float(c)))
        if len(instructions) > MAX_INSTRUCTIONS:
            raise NetlistError(f"behavioural expression too large (more than {MAX_INSTRUCTIONS} operations)")
        return len(instructions) - 1

    def run(node: tuple) -> int:
        kind = node[0]
        if kind == "num":
            return emit(_b.OP_CONST, node[1])
        if kind == "name":
            name = node[1]
            if name.startswith(CONTROL_PREFIX):
                return emit(_b.OP_CONTROL, int(name[len(CONTROL_PREFIX):]))
            if name.startswith(COEFFICIENT_PREFIX):
                return emit(_b.OP_CONST, values[name])
            return emit(_b.OP_CONST, values[f"p:{name.lower()}"])
        if kind == "neg":
            return emit(_b.OP_NEG, run(node[1]))
        if kind == "bin":
            left = run(node[2])
            right = run(node[3])
            return emit(_BINARY[node[1]], left, right)
        function, arguments = node[1], node[2]
        slots = [run(argument) for argument in arguments]
        if function in _UNARY:
            return emit(_UNARY[function], slots[0])
        if function in _BINARY:
            return emit(_BINARY[function], slots[0], slots[1])
        if function == "limit":
            return emit(_b.OP_LIMIT, slots[0], slots[1], slots[2])
        raise NetlistError(f"function {function}() is not available in behavioural sources")

    result = run(tree)
    if table is not None:
        xs = [float(x) for x, _ in table]
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise NetlistError("TABLE abscissae must increase from one point to the next")
        start = len(data)
        data += xs + [float(y) for _, y in table]
        result = emit(_b.OP_TABLE, result, start, len(xs))
    count = len(instructions)
    data_offset = _b.HEADER + 4 * count
    work = data_offset + len(data)
    # the work area holds a gradient per instruction: count x (controls + 1) floats
    require_memory(8.0 * (work + count * (control_count + 1)), "the behavioural source's tape")
    row = np.zeros(work + count * (control_count + 1))
    row[0], row[1], row[2] = control_count, count, work
    for i, (op, a, b, c) in enumerate(instructions):
        if op == _b.OP_TABLE:
            b += data_offset
        row[_b.HEADER + 4 * i: _b.HEADER + 4 * i + 4] = (op, a, b, c)
    row[data_offset:work] = data
    return row


def place(element: Any, values: Mapping[str, float], nodes: tuple[int, ...], context: Any):
    """The :class:`~circuitlab.devices.DeviceInstance` of one flat behavioural source.

    A voltage output adds its branch row; a constant expression gets one control with a zero
    gradient so the contract's array shapes hold.

    Parameters
    ----------
    element
        The flat element (its ``element`` a
        :class:`~circuitlab.netlist.elements.behavioral.BehavioralVoltage` or ``BehavioralCurrent``).
    values
        Its numeric values (``p:name`` parameters, ``coef__i`` coefficients, TABLE points).
    nodes
        Unknown indices of its nodes (``n+ n-`` then the controlling node pairs).
    context
        The host (:class:`circuitlab.analysis.device_instances.DeviceContext`).

    Returns
    -------
    DeviceInstance
        The placed source.
    """
    from circuitlab.devices.instance import DeviceInstance

    source = element.element
    branch_of = context.flat.branch_resolver(element.path)
    controls = list(source.control_unknowns(nodes, branch_of))
    count = len(controls)
    table = source.table_values(values)
    row = compile_tape(source.tree(), count, values, table)
    if count == 0:  # a constant: one control with a zero gradient keeps the contract's shapes
        controls = [(nodes[0], nodes[1])]
        row = compile_tape(source.tree(), 1, values, table)
    a, b = nodes[0], nodes[1]
    if source.output == "v":
        k = context.branches[0]
        stamps = (("G", a, k, 1.0), ("G", b, k, -1.0), ("G", k, a, 1.0), ("G", k, b, -1.0))
        injections = ({k: 1.0},)
        label = f"behavioural voltage {element.path}"
    else:
        stamps = ()
        column: dict[int, float] = {}
        for node, sign in ((a, -1.0), (b, 1.0)):
            if node >= 0:
                column[node] = column.get(node, 0.0) + sign
        injections = (column,)
        label = f"behavioural current {element.path}"
    return DeviceInstance(element=element.path, kind="behavioral", parameters=row,
                          controls=tuple(controls), injections=injections, stamps=stamps,
                          labels=(label,))
