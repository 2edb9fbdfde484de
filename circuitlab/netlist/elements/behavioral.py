"""Behavioural sources: ``B`` cards and the ``VALUE``, ``TABLE`` and ``POLY`` forms of E, G, F, H.

``Bname n+ n- V={expr}`` / ``I={expr}`` with ``V(a)``, ``V(a,b)``, ``I(Vx)``, ``.param`` names
and the functions of :mod:`circuitlab.expressions`; ``E``/``G`` ``VALUE={expr}`` and
``TABLE {expr} = (x1,y1) (x2,y2) ...``; ``E``/``G`` ``POLY(n) nc1+ nc1- ... p0 p1 ...`` and
``F``/``H`` ``POLY(n) V1 ... Vn p0 p1 ...``.  All are one nonlinear device
(:mod:`circuitlab.devices.behavioral`): the expression is compiled into a tape whose
interpreter gives the value and the gradient with respect to every control.  A degree-1
POLY of one control without offset is read as the linear E/G/F/H it is.  The card is
written back in the form it was read.
"""

from __future__ import annotations

from typing import Any, ClassVar

from circuitlab.data_classes import dataclass
from circuitlab.errors import CircuitlabError
from circuitlab.expressions import Expression
from circuitlab.netlist.elements.base import CONTROLLED_SOURCE, Element, format_expression

__all__ = ["BehavioralVoltage", "BehavioralCurrent", "read_controlled_form", "FORMS"]

#: the forms a behavioural source is read from (and written back in)
FORMS = ("b", "value", "table", "poly")


def _ground_pair(control: tuple[str, ...]) -> tuple[str, str]:
    return (control[1], control[2]) if control[0] == "v" else ("0", "0")


@dataclass(frozen=True)
class _Behavioral(Element):
    """Common part: the expression (or POLY coefficients / TABLE points) and the controls."""

    source_letter: str = "B"
    form: str = "b"
    text: str = ""
    controls: tuple[tuple[str, ...], ...] = ()
    coefficients: tuple[Expression, ...] = ()
    points: tuple[tuple[Expression, Expression], ...] = ()
    category: ClassVar[str] = CONTROLLED_SOURCE
    linear: ClassVar[bool] = False
    device_kind: ClassVar[str | None] = "behavioral"
    symbolic: ClassVar[str] = "operating point"
    output: ClassVar[str] = "v"
    node_count: ClassVar[int] = 2  # n+ n- (then the controlling node pairs, as many as it names)

    def tree(self) -> tuple:
        """The expression tree (controls named ``ctl__j``, POLY coefficients ``coef__i``)."""
        from circuitlab.devices.behavioral_tape import poly_tree, read_expression

        if self.form == "poly":
            return poly_tree(len(self.controls), len(self.coefficients))
        return read_expression(self.text)[0].tree

    def expressions(self) -> dict[str, Expression]:
        from circuitlab.devices.behavioral_tape import COEFFICIENT_PREFIX, free_names

        values = {f"p:{name}": Expression.parse(name) for name in free_names(self.tree())}
        for index, coefficient in enumerate(self.coefficients):
            values[f"{COEFFICIENT_PREFIX}{index}"] = coefficient
        for index, (x, y) in enumerate(self.points):
            values[f"x{index}"] = x
            values[f"y{index}"] = y
        return values

    def table_values(self, values: dict[str, Any]) -> list[tuple[float, float]] | None:
        """The TABLE points as numbers (None for other forms)."""
        if self.form != "table":
            return None
        return [(float(values[f"x{i}"]), float(values[f"y{i}"])) for i in range(len(self.points))]

    def control_unknowns(self, nodes: tuple[int, ...], branch_of: Any) -> list[tuple[int, int]]:
        """``(plus, minus)`` unknowns of each control: node pairs, or a branch current and ground."""
        result = []
        for j, control in enumerate(self.controls):
            if control[0] == "v":
                result.append((nodes[2 + 2 * j], nodes[3 + 2 * j]))
            else:
                result.append((branch_of(control[1]), -1))
        return result

    def write_card(self, override=None):
        head = f"{self.name} {self.nodes[0]} {self.nodes[1]}"
        if self.form == "b":
            return f"{head} {self.output.upper()}={{{self.text}}}"
        if self.form == "value":
            return f"{head} VALUE={{{self.text}}}"
        if self.form == "table":
            pairs = " ".join(f"({format_expression(x)},{format_expression(y)})" for x, y in self.points)
            return f"{head} TABLE {{{self.text}}} = {pairs}"
        names = " ".join(c[1] if c[0] == "i" else f"{c[1]} {c[2]}" for c in self.controls)
        coefficients = " ".join(format_expression(c) for c in self.coefficients)
        return f"{head} POLY({len(self.controls)}) {names} {coefficients}"

    def stamp(self, stamper, nodes, branches, values, branch_of):
        # the small-signal stamp at an operating point: the gradient g0_j of the expression
        if "g0_0" not in values:
            from circuitlab.errors import AnalysisError

            raise AnalysisError("a behavioural source needs a nonlinear operating point; use op, ac or tran",
                                element=self.name)
        a, b = nodes[0], nodes[1]
        if self.output == "v":
            k = branches[0]
            stamper.add("G", a, k, 1)
            stamper.add("G", b, k, -1)
            stamper.add("G", k, a, 1)
            stamper.add("G", k, b, -1)
        for j, (plus, minus) in enumerate(self.control_unknowns(nodes, branch_of)):
            gradient = values.get(f"g0_{j}", 0.0)
            if self.output == "v":
                stamper.add("G", k, plus, -gradient)
                stamper.add("G", k, minus, gradient)
            else:
                stamper.add("G", a, plus, gradient)
                stamper.add("G", a, minus, -gradient)
                stamper.add("G", b, plus, -gradient)
                stamper.add("G", b, minus, gradient)

    @classmethod
    def read_card(cls, card):
        words = card.words
        usage = "a B source takes 'n+ n- V={expression}' or 'n+ n- I={expression}'"
        if "=" not in words or words.index("=") != 3 or words[2].lower() not in ("v", "i") \
                or len(words) < 5:
            raise card.error(usage)
        output, text = words[2].lower(), "".join(words[4:]) if len(words) > 5 else words[4]
        kind = BehavioralVoltage if output == "v" else BehavioralCurrent
        if "=" in words[4:]:
            raise card.error(usage)
        return _make(kind, card, tuple(words[:2]), "B", "b", _inner(text), ())


@dataclass(frozen=True)
class BehavioralVoltage(_Behavioral):
    """``Bname n+ n- V={expr}``, ``E ... VALUE|TABLE|POLY``, ``H ... POLY``: a voltage of the controls."""

    letter: ClassVar[str] = "B"
    kind: ClassVar[str] = "behavioural voltage source"
    branch_count: ClassVar[int] = 1
    dc_paths = ((0, 1),)
    voltage_defining = ((0, 1),)
    output: ClassVar[str] = "v"


@dataclass(frozen=True)
class BehavioralCurrent(_Behavioral):
    """``Bname n+ n- I={expr}``, ``G ... VALUE|TABLE|POLY``, ``F ... POLY``: a current n+ -> n-."""

    letter: ClassVar[str] = "B"
    kind: ClassVar[str] = "behavioural current source"
    reads_card: ClassVar[bool] = False  # B cards are read by BehavioralVoltage's reader
    output: ClassVar[str] = "i"


def _inner(text: str) -> str:
    text = text.strip()
    if text.startswith("{") and text.endswith("}"):
        return text[1:-1].strip()
    if len(text) > 1 and text[0] == text[-1] == "'":
        return text[1:-1].strip()
    return text


def _make(kind, card, outputs, letter, form, text, controls, coefficients=(), points=()):
    from circuitlab.devices.behavioral_tape import free_names, read_expression

    try:
        if form != "poly":
            expression, controls = read_expression(text)
            if "time" in free_names(expression.tree):
                raise card.error("'time' in a behavioural expression is not supported (use a PWL, "
                                 "PULSE or SIN source as the control)")
    except CircuitlabError as error:
        raise error.located(element=card.name, source=card.origin.source, line=card.origin.line) from None
    nodes = outputs + tuple(node for control in controls for node in _ground_pair(control))
    return kind(card.name, nodes, source_letter=letter, form=form, text=text, controls=tuple(controls),
                coefficients=tuple(coefficients), points=tuple(points), origin=card.origin)


def read_controlled_form(card, words: list[str], voltage_controlled: bool, voltage_output: bool):
    """An E/G/F/H card's VALUE, TABLE or POLY form as a behavioural source; None for the linear form.

    A degree-1 POLY of one control without offset returns ``("linear", nodes, gain)``.

    Parameters
    ----------
    card
        The card being read (:class:`~circuitlab.netlist.elements.base.Card`).
    words
        The card's tokens after the designator, ``(a,b)`` node pairs opened.
    voltage_controlled
        True for E and G (node-voltage controls), False for F and H (source currents).
    voltage_output
        True for E and H (a voltage output with a branch row), False for G and F.

    Returns
    -------
    BehavioralVoltage, BehavioralCurrent, tuple or None
        The behavioural source; ``("linear", nodes, gain)``; or None for the linear form.

    Raises
    ------
    NetlistError
        For a malformed VALUE, TABLE or POLY form, or a POLY over
        :data:`~circuitlab.devices.behavioral_tape.MAX_INSTRUCTIONS` instructions.
    """
    kind = BehavioralVoltage if voltage_output else BehavioralCurrent
    letter = card.name[:1].upper()
    if len(words) < 3:
        return None
    head = words[2].lower()
    outputs = tuple(words[:2])
    rest = words[3:]
    if voltage_controlled and (head in ("value", "vol", "cur") or head.startswith(("value=", "vol=", "cur="))):
        text = " ".join(rest)
        if rest and rest[0] == "=":
            text = " ".join(rest[1:])
        elif "=" in head:
            text = words[2].split("=", 1)[1]
        card.need([text] if text.strip() else [], 1, "an expression after VALUE=")
        return _make(kind, card, outputs, letter, "value", _inner(text), ())
    if voltage_controlled and head == "table":
        raw = card.words
        rest = raw[[w.lower() for w in raw].index("table") + 1:]  # the points unopened
        if len(rest) < 3 or rest[1] != "=":
            raise card.error("TABLE takes '{expression} = (x1,y1) (x2,y2) ...'")
        points = []
        for word in rest[2:]:
            inner = word[1:-1].replace(",", " ").split() if word.startswith("(") and word.endswith(")") else []
            if len(inner) != 2:
                raise card.error(f"TABLE point {word!r} is not '(x,y)'")
            points.append((card.expression(inner[0]), card.expression(inner[1])))
        if len(points) < 2:
            raise card.error("TABLE needs at least two points")
        return _make(kind, card, outputs, letter, "table", _inner(rest[0]), (), points=points)
    if head.startswith("poly"):
        order_text = head[4:] or (rest.pop(0) if rest else "")
        try:
            dimensions = int(order_text.strip("()"))
        except ValueError:
            raise card.error(f"POLY needs a number of controls, as POLY(2), not {order_text!r}") from None
        if not 1 <= dimensions <= 20:
            raise card.error(f"POLY({dimensions}): 1 to 20 controls are supported")
        width = 2 if voltage_controlled else 1
        if len(rest) < width * dimensions + 1:
            raise card.error(f"POLY({dimensions}) needs {width * dimensions} control "
                             f"{'nodes' if voltage_controlled else 'sources'} and at least one coefficient")
        names = rest[:width * dimensions]
        controls = tuple(("v", names[2 * j], names[2 * j + 1]) if voltage_controlled else ("i", names[j])
                         for j in range(dimensions))
        from circuitlab.devices.behavioral_tape import MAX_INSTRUCTIONS, poly_size

        coefficients = [card.expression(word) for word in rest[width * dimensions:]]
        if len(coefficients) > MAX_INSTRUCTIONS or poly_size(dimensions, len(coefficients)) > MAX_INSTRUCTIONS:
            raise card.error(f"POLY({dimensions}) with {len(coefficients)} coefficients is too large "
                             f"(more than {MAX_INSTRUCTIONS} operations)")
        if (dimensions == 1 and len(coefficients) == 2 and coefficients[0].is_constant
                and coefficients[0].evaluate({}) == 0):
            return ("linear", outputs + tuple(names), coefficients[1])
        return _make(kind, card, outputs, letter, "poly", "", controls, coefficients)
    return None
