"""Resistor, capacitor and inductor cards with ngspice's instance parameters and ``.model`` cards.

One table per kind says which instance parameters (``m``, ``tc1``, ``tc2``, ``temp``,
``dtemp``, ``scale``, ``l``, ``w``) and which ``.model`` parameters (``RES``: ``RSH``,
``NARROW``, ``SHORT``, ``DEFW``, ``L``, ``TC1``, ``TC2``, ``TNOM``, ``R``; ``C``: ``CAP``,
``CJ``, ``CJSW``, ``DEFW``, ``DEFL``, ``NARROW``, ``SHORT``, ``TC1``, ``TC2``, ``TNOM``;
``L``: ``IND``, ``TC1``, ``TC2``, ``TNOM``) circuitlab reads; any other one is refused in one
located line naming it.  :func:`effective_values` turns the card value into the value the
element has in the circuit, as ngspice's ``REStemp``, ``CAPtemp`` and ``INDtemp`` do::

    factor = 1 + TC1 (T - TNOM) + TC2 (T - TNOM)^2      T = temp, or the circuit's + dtemp
    R = value * factor * scale / m     C = value * factor * scale * m     L = value * factor * scale / m

Flattening stores that effective value as the element's ``value``: every analysis, the
symbolic path, Monte Carlo (a relative tolerance on the card value is the same relative
tolerance on the effective value: ``m``, ``scale`` and the temperature factor are factors)
and the bill of materials see it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

from circuitlab.data_classes import dataclass
from circuitlab.errors import NetlistError, ValueParseError
from circuitlab.expressions import Expression
from circuitlab.values import try_parse_value
from circuitlab.netlist.elements.base import Card, format_expression

__all__ = ["PassiveRules", "RESISTOR_RULES", "CAPACITOR_RULES", "INDUCTOR_RULES",
           "read_passive_card", "write_passive_card", "passive_expressions", "effective_values",
           "with_plain_value", "plain_resistance", "plain_storage_value", "plain_number"]

_TEMPERATURE = ("m", "tc1", "tc2", "temp", "dtemp", "scale")
_KELVIN_OFFSET = 273.15


@dataclass(frozen=True)
class PassiveRules:
    """What one kind (R, C or L) reads: instance and model parameters (alias -> canonical name)."""

    kind: str
    #: instance parameter spellings; ``"value"`` and ``"initial_condition"`` are fields
    instance: Mapping[str, str]
    #: ``.model`` types this kind takes (upper case)
    model_types: tuple[str, ...]
    #: ``.model`` parameter spellings (lower case) -> canonical name
    model: Mapping[str, str]
    #: ngspice parameters circuitlab refuses, with why (the one line names them)
    refused: Mapping[str, str]


RESISTOR_RULES = PassiveRules(
    kind="resistor",
    instance={"r": "value", "resistance": "value", "m": "m", "tc": "tc1", "tc1": "tc1",
              "tc2": "tc2", "temp": "temp", "dtemp": "dtemp", "scale": "scale", "l": "l", "w": "w"},
    model_types=("R", "RES"),
    model={"rsh": "rsh", "narrow": "narrow", "dw": "narrow", "short": "short", "dlr": "short",
           "tc1": "tc1", "tc1r": "tc1", "tc2": "tc2", "tc2r": "tc2", "defw": "defw", "w": "defw",
           "l": "defl", "defl": "defl", "tnom": "tnom", "r": "r", "res": "r"},
    refused={"ac": "one value serves DC and AC here", "noisy": "every resistor is noisy here",
             "tce": "the exponential temperature coefficient is not modelled",
             "kf": "resistor flicker noise is not modelled", "af": "resistor flicker noise is not modelled",
             "bv_max": "safe-operating-area limits are not checked"},
)
CAPACITOR_RULES = PassiveRules(
    kind="capacitor",
    instance={"c": "value", "cap": "value", "capacitance": "value", "ic": "initial_condition",
              "m": "m", "tc1": "tc1", "tc2": "tc2", "temp": "temp", "dtemp": "dtemp",
              "scale": "scale", "l": "l", "w": "w"},
    model_types=("C",),
    model={"cap": "cap", "cj": "cj", "cox": "cj", "cjsw": "cjsw", "capsw": "cjsw", "defw": "defw",
           "w": "defw", "defl": "defl", "l": "defl", "narrow": "narrow", "short": "short",
           "tc1": "tc1", "tc2": "tc2", "tnom": "tnom"},
    refused={"di": "the oxide-thickness form is not modelled: give CJ",
             "thick": "the oxide-thickness form is not modelled: give CJ",
             "del": "give NARROW and SHORT instead", "bv_max": "safe-operating-area limits are not checked"},
)
INDUCTOR_RULES = PassiveRules(
    kind="inductor",
    instance={"l": "value", "inductance": "value", "ic": "initial_condition", "m": "m",
              "tc1": "tc1", "tc2": "tc2", "temp": "temp", "dtemp": "dtemp", "scale": "scale"},
    model_types=("L",),
    model={"ind": "ind", "tc1": "tc1", "tc2": "tc2", "tnom": "tnom"},
    refused={"nt": "the turns form is not modelled: give the inductance",
             "csect": "the geometric form is not modelled: give IND",
             "length": "the geometric form is not modelled: give IND",
             "mu": "the geometric form is not modelled: give IND"},
)


_INFINITY = float("inf")


def plain_resistance(element: Any) -> float | None:
    """:meth:`~circuitlab.netlist.elements.base.Element.plain_value` of a resistor: its card value
    when a finite nonzero float without model or instance parameters (what
    :func:`~circuitlab.netlist.elements.base.check_valued` passes without numpy), else None.

    Parameters
    ----------
    element
        The resistor.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> plain, scaled = Circuit.from_spice("t\\nR1 a 0 1k\\nR2 a 0 1k m=2\\n").elements
    >>> plain_resistance(plain), plain_resistance(scaled)
    (1000.0, None)
    """
    if element.model is None and not element.parameters and element.value is not None:
        return plain_number(element.value)
    return None


def plain_number(value: Expression, *, positive: bool = False) -> float | None:
    """The float of a constant ``value`` when finite and nonzero (a plain resistance), and
    positive as well with ``positive`` (a plain capacitance or inductance); else None.

    Parameters
    ----------
    value
        The card's value expression.
    positive
        Refuse negative values too.

    Examples
    --------
    >>> plain_number(Expression.parse("1k")), plain_number(Expression.parse("0"))
    (1000.0, None)
    >>> negative = Expression("-1n", ("num", -1e-9))  # as the reader reads the value word -1n
    >>> plain_number(negative), plain_number(negative, positive=True)
    (-1e-09, None)
    """
    tree = value.tree
    if tree[0] == "num" and type(tree[1]) is float and 0 < (tree[1] if positive else abs(tree[1])) < _INFINITY:
        return tree[1]
    return None


def plain_storage_value(element: Any) -> float | None:
    """:meth:`~circuitlab.netlist.elements.base.Element.plain_value` of a capacitor or inductor:
    its card value when a finite positive float without model, instance parameters or ``ic=``.

    Parameters
    ----------
    element
        The capacitor or inductor.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> plain, charged = Circuit.from_spice("t\\nC1 a 0 1n\\nC2 a 0 1n ic=1\\n").elements
    >>> plain_storage_value(plain), plain_storage_value(charged)
    (1e-09, None)
    """
    if element.model is None and not element.parameters and element.initial_condition is None \
            and element.value is not None:
        return plain_number(element.value, positive=True)
    return None


def _is_value(word: str) -> bool:
    return word[:1] in "{'\"" or try_parse_value(word) is not None


def _refusal(rules: PassiveRules, key: str, what: str, allowed: Mapping[str, str]) -> str:
    why = rules.refused.get(key)
    if why is not None:
        return f"the {rules.kind} {what} {key!r} is not supported ({why})"
    return (f"unsupported {rules.kind} {what} {key!r} (circuitlab reads "
            f"{', '.join(sorted(allowed))})")


def read_passive_card(cls: type, card: Card, rules: PassiveRules) -> Any:
    """``Xname n+ n- [value] [model] [name=value ...]`` of a resistor, capacitor or inductor.

    Parameters
    ----------
    cls
        The element class (:class:`Resistor`, :class:`Capacitor`, :class:`Inductor`).
    card
        The card being read.
    rules
        The kind's parameter table.

    Returns
    -------
    Element
        The element; its ``value`` is None when a ``.model`` gives it.
    """
    words, pairs = card.split(card.words)
    if not pairs and len(words) == 3 and _is_value(words[2]):  # "R1 a b 1k": most cards
        return cls(card.name, (words[0], words[1]), value=card.expression(words[2]), origin=card.origin)
    card.need(words, 2, "two nodes")
    rest = words[2:]
    value = model = None
    if rest and _is_value(rest[0]):
        value = card.expression(rest.pop(0))
    if rest and not _is_value(rest[0]):
        model = rest.pop(0)
    if rest:
        raise card.error(f"unexpected {rest[0]!r} (expected two nodes, a value and/or a model name)")
    fields: dict[str, Expression] = {}
    parameters: dict[str, Expression] = {}
    for key, text in pairs:
        name = rules.instance.get(key.lower())
        if name is None:
            raise card.error(_refusal(rules, key.lower(), "parameter", rules.instance))
        target = fields if name in ("value", "initial_condition") else parameters
        if name in target or (name == "value" and value is not None):
            raise card.error(f"the {rules.kind} parameter {key!r} is given twice")
        target[name] = card.expression(text)
    value = fields.pop("value", value)
    if value is None and model is None:
        raise card.error(f"a {rules.kind} needs a value or a model name")
    if "temp" in parameters and "dtemp" in parameters:
        raise card.error("give temp= (the instance temperature) or dtemp= (an offset from the "
                         "circuit's), not both (ngspice ignores dtemp then)")
    ordered = ()
    if parameters:
        order = {name: index for index, name in enumerate(dict.fromkeys(rules.instance.values()))}
        ordered = tuple(sorted(parameters.items(), key=lambda item: order[item[0]]))
    return cls(card.name, tuple(words[:2]), value=value, model=model, parameters=ordered,
               origin=card.origin, **fields)


def write_passive_card(element: Any, override: Expression | None) -> str:
    """The card of a resistor, capacitor or inductor: value, model, ``name=value`` pairs, ``ic=``.

    Parameters
    ----------
    element
        The resistor, capacitor or inductor.
    override
        The element's value in the circuit (as a ``with_values`` edit inside a subcircuit sets
        it), or None: with one the card is written plain, without model and parameters.

    Returns
    -------
    str
        The card text, which ngspice 39 and :func:`read_passive_card` both read.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> resistor = Circuit.from_spice("t\\nR1 a 0 1k rmod m=2\\n.model rmod r tc1=1e-3\\n").elements[0]
    >>> write_passive_card(resistor, None), write_passive_card(resistor, resistor.value)
    ('R1 a 0 1k rmod m=2', 'R1 a 0 1k')
    """
    parts = [element.name, *element.nodes]
    if override is not None:
        parts.append(format_expression(override))
    else:
        if element.value is not None:
            parts.append(format_expression(element.value))
        if element.model is not None:
            parts.append(element.model)
        parts += [f"{name}={format_expression(expression)}" for name, expression in element.parameters]
    if getattr(element, "initial_condition", None) is not None:
        parts.append(f"ic={format_expression(element.initial_condition)}")
    return " ".join(parts)


def with_plain_value(element: Any, expression: Expression) -> Any:
    """``element`` set to the value ``expression`` in the circuit: without model or parameters.

    An edit (``Circuit.with_values``, a flattening substitution) sets the effective value (module
    docstring), so ``m``, ``scale``, the temperature coefficients and the model go with it.

    Parameters
    ----------
    element
        The resistor, capacitor or inductor.
    expression
        Its new value.

    Returns
    -------
    Element
        A new element; the argument is unchanged.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> resistor = Circuit.from_spice("t\\nR1 a 0 1k rmod m=2\\n.model rmod r tc1=1e-3\\n").elements[0]
    >>> write_passive_card(with_plain_value(resistor, Expression.parse("500")), None)
    'R1 a 0 500'
    """

    return replace(element, value=expression, model=None, parameters=())


def passive_expressions(element: Any) -> dict[str, Expression]:
    """The value fields and instance parameters of ``element`` by name (flattening evaluates them).

    Parameters
    ----------
    element
        The resistor, capacitor or inductor.

    Returns
    -------
    dict
        ``value``, ``initial_condition`` (when set) and each instance parameter, as expressions.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> resistor = Circuit.from_spice("t\\nR1 a 0 1k rmod m=2\\n.model rmod r tc1=1e-3\\n").elements[0]
    >>> {name: expression.text for name, expression in passive_expressions(resistor).items()}
    {'value': '1k', 'm': '2'}
    """
    values = {}
    for name in element.value_fields:
        expression = getattr(element, name)
        if expression is not None:
            values[name] = expression
    values.update(element.parameters)
    return values


def _model_parameters(name: str | None, element: Any, rules: PassiveRules, context: Any,
                      path: str) -> dict[str, Any]:
    """The parameters of ``.model name`` by canonical name (refused ones named at the card)."""
    if name is None:
        return {}
    found = context.model(name)
    if found is None:
        raise NetlistError(f"unknown {rules.kind} model {name!r} (no .model card of that name)",
                           element=path, **_where(element.origin))
    model, parameters = found
    where = _where(model.origin)
    if model.type.upper() not in rules.model_types:
        raise NetlistError(f"model {model.name} is of type {model.type}; a {rules.kind} takes a "
                           f"{' or '.join(rules.model_types)} model", element=path, **_where(element.origin))
    result = {}
    for key, value in parameters.items():
        name = rules.model.get(key.lower())
        if name is None:
            raise NetlistError(_refusal(rules, key.lower(), "model parameter", rules.model),
                               element=f".model {model.name}", **where)
        result[name] = value
    return result


def _where(origin: Any) -> dict[str, Any]:
    return {"source": origin.source, "line": origin.line} if origin is not None else {}


def _card_value(element: Any, rules: PassiveRules, values: Mapping[str, Any],
                model: Mapping[str, Any], path: str, numeric: bool) -> Any:
    """The nominal value: the card's, else the one the model gives (geometry or its default)."""
    if "value" in values:
        return values["value"]
    where = {"element": path, **_where(element.origin)}
    if rules.kind == "resistor":
        length = values.get("l", model.get("defl", 10e-6))
        width = values.get("w", model.get("defw", 10e-6))
        sheet = model.get("rsh", 0.0)
        if not numeric or float(sheet * length * width) > 0:
            # ngspice 39 narrows and shortens at both ends: RSH (L - 2 SHORT) / (W - 2 NARROW)
            # (measured: RSH=100 L=10u W=1u SHORT=1u gives 800 ohm)
            effective_width = width - 2 * model.get("narrow", 0.0)
            if numeric and float(effective_width) <= 0:
                raise ValueParseError("the resistor's width W - 2 NARROW is not positive", **where)
            return sheet * (length - 2 * model.get("short", 0.0)) / effective_width
        if "r" in model:
            return model["r"]
        raise ValueParseError("the resistor has no value: give one, R= in its model, or RSH with L "
                              "and W (ngspice would take 1 mOhm)", **where)
    if rules.kind == "capacitor":
        if "cap" in model:
            return model["cap"]
        width = values.get("w", model.get("defw", 10e-6)) - model.get("narrow", 0.0)
        length = values.get("l", model.get("defl", 0.0)) - model.get("short", 0.0)
        return model.get("cj", 0.0) * width * length + model.get("cjsw", 0.0) * 2 * (length + width)
    if "ind" in model:
        return model["ind"]
    raise ValueParseError("the inductor has no value: give one or IND= in its model", **where)


def effective_values(element: Any, rules: PassiveRules, values: Mapping[str, Any], context: Any,
                     path: str) -> dict[str, Any]:
    """``values`` with ``value`` the element's value in the circuit (multiplier, scale, temperature).

    Parameters
    ----------
    element
        The resistor, capacitor or inductor.
    rules
        Its kind's parameter table.
    values
        The evaluated card value and instance parameters (floats, arrays or sympy); returned
        as is for an element without parameters or model.
    context
        The flattening context: ``model(name)``, ``temperature()`` (circuit temperature
        and TNOM, degC), ``number(x)`` (a float in the flattening's domain), ``numeric``.
    path
        The element's flat path (for messages).

    Returns
    -------
    dict
        The values with ``value`` replaced by the effective one, and ``kelvin`` the
        instance temperature when ``temp`` or ``dtemp`` sets one (thermal noise uses it).
    """
    if not element.parameters and element.model is None:
        return values
    import numpy

    numeric = context.numeric
    if element.model is not None and "value" not in values and context.model(element.model) is None:
        # no .model of that name: a bare .param name or expression as the value (ngspice
        # substitutes it too, with a "can't find model" warning)
        values = {**values, "value": context.expression(element.model, path, element.origin)}
        element_model = None
    else:
        element_model = element.model
    model = _model_parameters(element_model, element, rules, context, path)
    result = dict(values)
    nominal = _card_value(element, rules, values, model, path, numeric)
    where = {"element": path, **_where(element.origin)}
    multiplier = values.get("m", 1)
    scale = values.get("scale", 1)
    if numeric:
        for name, number in (("m", multiplier), ("scale", scale)):
            if not numpy.all(numpy.asarray(number, dtype=float) > 0):
                raise ValueParseError(f"{name}= must be positive", **where)
    tc1 = values.get("tc1", model.get("tc1", 0))
    tc2 = values.get("tc2", model.get("tc2", 0))
    factor: Any = 1
    kelvin = None
    if "temp" in values or "dtemp" in values or _nonzero(tc1, numeric) or _nonzero(tc2, numeric):
        circuit_celsius, nominal_celsius = context.temperature()
        celsius = values["temp"] if "temp" in values else context.number(circuit_celsius) + values.get("dtemp", 0)
        if "temp" in values or "dtemp" in values:
            kelvin = celsius + context.number(_KELVIN_OFFSET)
            if numeric and not numpy.all(numpy.asarray(kelvin, dtype=float) > 0):
                raise ValueParseError("the instance temperature must be above absolute zero", **where)
        difference = celsius - model.get("tnom", context.number(nominal_celsius))
        factor = 1 + tc1 * difference + tc2 * difference**2
        if numeric and not numpy.all(numpy.asarray(factor, dtype=float) > 0):
            raise ValueParseError("the temperature factor 1 + tc1 dT + tc2 dT^2 is not positive at "
                                  "the instance temperature", **where)
    if rules.kind == "capacitor":
        result["value"] = nominal * factor * scale * multiplier
    else:
        result["value"] = nominal * factor * scale / multiplier
    if kelvin is not None:
        result["kelvin"] = kelvin
    return result


def _nonzero(value: Any, numeric: bool) -> bool:
    if not numeric:
        return value != 0
    import numpy

    return bool(numpy.any(numpy.asarray(value, dtype=float) != 0))
