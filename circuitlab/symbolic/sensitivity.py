"""Normalized sensitivities ``S_x^y = (x / y) dy/dx`` of transfer-function figures.

``y`` may be

* ``"H"``: the transfer function itself, a rational function of ``s``:
  ``S_x^H(s) = x (N_x / N - D_x / D)``;
* ``"magnitude"``: ``|H(j omega)|`` at a frequency, ``S = Re S_x^H(j omega)``;
  its symbolic form is the real rational function
  ``(x/2) d/dx ln(|N(j omega)|^2 / |D(j omega)|^2)`` of :data:`OMEGA`;
* ``"w0"``, ``"zeta"``, ``"Q"``: of a second-order (or ``"w0"`` of a
  first-order) section of the denominator;
* ``"pole"``: a pole ``p``, with ``dp/dx = -D_x(p) / D_s(p)``.

Each figure comes as a sympy expression (when the result is symbolic and the
expression can be formed) and as a number at the netlist values, or at
``values=`` given per designator.  A fractional change ``dx/x`` of the element
changes the figure by ``S dx/x``.

Examples
--------
>>> from circuitlab.netlist.circuit import Circuit
>>> from circuitlab.symbolic.transfer import transfer_function
>>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
>>> h = transfer_function(rc, node="out", symbolic=True)
>>> sensitivity(h, "R1", "w0").expression
-1
>>> round(sensitivity(h, "R1", "magnitude", frequency=159.15494309189535).value, 12)
-0.5
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Iterable, Mapping
from typing import Any

import sympy
from sympy.polys.domains import QQ

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.symbolic.mna import LAPLACE, PI_RATIONAL, PI_SYMBOL, as_sympy, exact_rational
from circuitlab.symbolic.sections import Section, factorize
from circuitlab.symbolic.transfer import GCD_TERM_LIMIT, TransferFunctionResult

__all__ = [
    "OMEGA",
    "QUANTITIES",
    "Sensitivity",
    "normalized_sensitivity",
    "sensitivity",
    "sensitivities",
]

#: angular frequency (rad/s) of the symbolic magnitude sensitivities
OMEGA = sympy.Symbol("omega", positive=True)
#: the figures :func:`sensitivity` knows
QUANTITIES = ("H", "magnitude", "w0", "zeta", "Q", "pole")


@dataclass(frozen=True)
class Sensitivity:
    """One normalized sensitivity ``S_x^y``.

    Attributes
    ----------
    parameter
        Designator of ``x`` (``"R2"``, ``"X1.A0"``).
    quantity
        ``y``: one of :data:`QUANTITIES`.
    expression
        Symbolic ``S`` (sympy), a function of ``s`` for ``"H"`` and of
        :data:`OMEGA` for ``"magnitude"``; ``None`` when only a number was asked
        for or no closed form exists.
    value
        ``S`` at the evaluation point: complex for ``"H"`` and ``"pole"``,
        float otherwise; ``None`` for ``"H"`` without a frequency.
    frequency
        Frequency in Hz for ``"H"`` / ``"magnitude"``.
    """

    parameter: str
    quantity: str
    expression: Any = None
    value: Any = None
    frequency: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (expression as text, complex values as ``[re, im]``)."""
        value = self.value
        if isinstance(value, complex):
            value = [value.real, value.imag]
        return {"parameter": self.parameter, "quantity": self.quantity,
                "expression": None if self.expression is None else str(self.expression),
                "value": value, "frequency": self.frequency}


def normalized_sensitivity(y: Any, x: sympy.Symbol, *, simplify: bool = True) -> Any:
    """``S_x^y = (x / y) dy/dx`` of a sympy expression.

    Rational functions are put over a common denominator with
    :func:`sympy.cancel`; other expressions (square roots of ``w0``,
    ``zeta``...) go through :func:`sympy.simplify`.

    Parameters
    ----------
    y
        The figure, a sympy expression (or a number, whose sensitivity is 0).
        Text is refused, never parsed.
    x
        The sympy symbol ``y`` is differentiated by (an element value).
    simplify
        Simplify the result; ``False`` returns ``x * dy/dx / y`` as formed,
        which is much cheaper for large expressions.

    Returns
    -------
    sympy.Expr
        ``S_x^y``: a fractional change ``dx/x`` changes ``y`` by
        ``S dx/x``; ``0`` when ``y`` does not depend on ``x``.

    Raises
    ------
    AnalysisError
        When ``y`` is text or not convertible to sympy, or ``x`` is not a
        sympy symbol.

    Examples
    --------
    >>> R2, R3, C = sympy.symbols("R2 R3 C", positive=True)
    >>> normalized_sensitivity(1 / sympy.sqrt(R2 * R3 * C**2), R2)
    -1/2
    """
    y = as_sympy(y, what="y")
    if not isinstance(x, sympy.Symbol):
        raise AnalysisError(f"x must be a sympy Symbol (an element value), not {type(x).__name__} "
                            f"{x!r}; text is never parsed")
    expression = x * sympy.diff(y, x) / y
    if not simplify:
        return expression
    if expression.is_rational_function():
        return sympy.cancel(expression)
    return sympy.simplify(expression)


# ------------------------------------------------------------------ numbers
def _point(result: TransferFunctionResult, values: Mapping[Any, Any] | None) -> dict[sympy.Symbol, Any]:
    from circuitlab.values import parse_value

    point: dict[sympy.Symbol, Any] = dict(result.nominal)
    point[PI_SYMBOL] = PI_RATIONAL
    for key, value in dict(values or {}).items():
        if isinstance(value, str):
            value = parse_value(value)
        point[result._symbol(key)] = exact_rational(value, element=str(key))
    return point


def _without_pi(point: Mapping[sympy.Symbol, Any]) -> dict[sympy.Symbol, Any]:
    return {k: v for k, v in point.items() if k is not PI_SYMBOL}


def _univariate(polynomial: Any, point: Mapping[sympy.Symbol, Any]) -> list[float]:
    """Float coefficients in ``s`` (descending) of a ring polynomial with every symbol at ``point``."""
    ring = polynomial.ring
    values = {}
    for index, symbol in enumerate(ring.symbols[1:], start=1):
        if symbol not in point:
            raise AnalysisError(f"no value for {symbol} to evaluate the sensitivity")
        value = point[symbol]
        values[index] = QQ(int(value.p), int(value.q))
    degree = max(polynomial.degree(0), 0)
    coefficients = [QQ.zero] * (degree + 1)
    for monomial, coefficient in polynomial.iterterms():
        term = QQ.convert(coefficient)
        for index, value in values.items():
            if monomial[index]:
                term *= value ** monomial[index]
        coefficients[degree - monomial[0]] += term
    return [float(c) for c in coefficients]


def _horner(coefficients: list[float], z: complex) -> complex:
    total = 0j
    for c in coefficients:
        total = total * z + c
    return total


def _generator(result: TransferFunctionResult, symbol: sympy.Symbol) -> Any | None:
    ring = result.ring_denominator.ring
    if symbol in ring.symbols:
        return ring.gens[ring.symbols.index(symbol)]
    return None


def _designator(result: TransferFunctionResult, symbol: sympy.Symbol) -> str:
    for designator, candidate in result.symbols.items():
        if candidate == symbol:
            return designator
    return symbol.name


def _log_derivative_at(result: TransferFunctionResult, symbol: sympy.Symbol, s0: complex,
                       point: Mapping[sympy.Symbol, Any]) -> complex:
    """``S_x^H(s0) = x (N_x/N - D_x/D)`` at ``s0`` (0 if ``x`` does not appear)."""
    generator = _generator(result, symbol)
    if generator is None:
        return 0j
    x = float(point[symbol])
    numerator, denominator = result.ring_numerator, result.ring_denominator
    n = _horner(_univariate(numerator, point), s0)
    d = _horner(_univariate(denominator, point), s0)
    n_x = _horner(_univariate(numerator.diff(generator), point), s0) if numerator else 0j
    d_x = _horner(_univariate(denominator.diff(generator), point), s0)
    if n == 0 or d == 0:
        raise AnalysisError(f"H has a zero or pole at s = {s0}: its sensitivity is not defined there")
    return x * (n_x / n - d_x / d)


def _to_expression(polynomial: Any, variable: sympy.Symbol | None = None) -> Any:
    expression = polynomial.as_expr()
    replacements = {PI_SYMBOL: sympy.pi}
    if variable is not None:
        replacements[LAPLACE] = variable
    return expression.xreplace(replacements)


def _ratio_expression(numerator: Any, denominator: Any, variable: sympy.Symbol | None = None) -> Any:
    if len(numerator) * len(denominator) <= GCD_TERM_LIMIT and len(numerator) > 0:
        _common, numerator, denominator = numerator.cofactors(denominator)
    return _to_expression(numerator, variable) / _to_expression(denominator, variable)


def _h_expression(result: TransferFunctionResult, symbol: sympy.Symbol) -> Any:
    generator = _generator(result, symbol)
    if generator is None:
        return sympy.Integer(0)
    numerator, denominator = result.ring_numerator, result.ring_denominator
    top = generator * (numerator.diff(generator) * denominator - numerator * denominator.diff(generator))
    if not top:
        return sympy.Integer(0)
    return _ratio_expression(top, numerator * denominator)


def _magnitude_squared(polynomial: Any) -> Any:
    """``|P(j w)|^2`` as a ring polynomial (generator 0 read as ``w``)."""
    ring = polynomial.ring
    real: dict[tuple[int, ...], Any] = {}
    imaginary: dict[tuple[int, ...], Any] = {}
    for monomial, coefficient in polynomial.iterterms():
        power = monomial[0]
        sign = -1 if (power // 2) % 2 else 1
        target = real if power % 2 == 0 else imaginary
        target[monomial] = target.get(monomial, 0) + sign * coefficient
    real_part = ring.from_dict({m: c for m, c in real.items() if c}) if real else ring.zero
    imaginary_part = ring.from_dict({m: c for m, c in imaginary.items() if c}) if imaginary else ring.zero
    return real_part**2 + imaginary_part**2


def _magnitude_expression(result: TransferFunctionResult, symbol: sympy.Symbol) -> Any:
    generator = _generator(result, symbol)
    if generator is None or not result.ring_numerator:
        return sympy.Integer(0)
    n2 = _magnitude_squared(result.ring_numerator)
    d2 = _magnitude_squared(result.ring_denominator)
    top = generator * (n2.diff(generator) * d2 - n2 * d2.diff(generator))
    if not top:
        return sympy.Integer(0)
    return _ratio_expression(top, 2 * n2 * d2, OMEGA)


# --------------------------------------------------------------- sections
def _choose_section(result: TransferFunctionResult, section: Any, quantity: str,
                    symbolic: bool) -> Section:
    if isinstance(section, Section):
        return section
    sections = factorize(result, symbolic=symbolic).denominator
    wanted = [s for s in sections if s.order == 2] if quantity in ("zeta", "Q") else [
        s for s in sections if s.order in (1, 2)]
    if section is None:
        second = [s for s in wanted if s.order == 2]
        candidates = second if second else wanted
        if len(candidates) != 1:
            raise AnalysisError(
                f"the denominator has {len(candidates)} candidate sections for {quantity}: "
                "choose one with section= (an index or a Section)")
        return candidates[0]
    if not isinstance(section, int) or not -len(wanted) <= section < len(wanted):
        raise AnalysisError(f"section={section!r}: the denominator has {len(wanted)} sections "
                            f"with a {quantity}")
    return wanted[section]


def _section_pole(section: Section, point: Mapping[sympy.Symbol, Any]) -> complex:
    coefficients = [complex(as_sympy(c, what="section coefficient").xreplace(dict(point)))
                    for c in section.coefficients]
    if section.order == 1:
        return -coefficients[1] / coefficients[0]
    a2, a1, a0 = coefficients
    root = cmath.sqrt(a1 * a1 - 4 * a2 * a0)
    candidates = [(-a1 + root) / (2 * a2), (-a1 - root) / (2 * a2)]
    return max(candidates, key=lambda z: z.imag)


def _pole_log_derivative(result: TransferFunctionResult, symbol: sympy.Symbol, pole: complex,
                         point: Mapping[sympy.Symbol, Any]) -> complex:
    """``S_x^p = (x/p) dp/dx`` with ``dp/dx = -D_x(p) / D_s(p)``."""
    generator = _generator(result, symbol)
    if generator is None:
        return 0j
    denominator = result.ring_denominator
    s_generator = denominator.ring.gens[0]
    d_x = _horner(_univariate(denominator.diff(generator), point), pole)
    d_s = _horner(_univariate(denominator.diff(s_generator), point), pole)
    if d_s == 0:
        raise AnalysisError(f"the pole {pole} is repeated: its sensitivity is not defined")
    x = float(point[symbol])
    return -x * d_x / (d_s * pole)


def _figure_from_pole(quantity: str, section_order: int, log_pole: complex, pole: complex) -> float:
    if quantity == "w0":
        return log_pole.real
    theta = cmath.phase(pole)
    zeta = -math.cos(theta)
    s_zeta = math.sin(theta) * log_pole.imag / zeta
    return s_zeta if quantity == "zeta" else -s_zeta


# --------------------------------------------------------------------- API
def sensitivity(
    result: TransferFunctionResult,
    parameter: Any,
    quantity: str = "H",
    *,
    frequency: float | None = None,
    section: int | Section | None = None,
    pole: int | complex | None = None,
    values: Mapping[Any, Any] | None = None,
    symbolic: bool = True,
) -> Sensitivity:
    """The normalized sensitivity ``S_x^y`` of one figure of a symbolic transfer function.

    Parameters
    ----------
    result
        A symbolic :class:`~circuitlab.symbolic.transfer.TransferFunctionResult`.
    parameter
        ``x``: a designator (``"R2"``, ``"X1.R2"``, ``"X1.A0"``), symbol name or symbol.
    quantity
        ``y``: ``"H"``, ``"magnitude"``, ``"w0"``, ``"zeta"``, ``"Q"`` or ``"pole"``.
    frequency
        Hz; needed for ``"magnitude"``, optional for ``"H"`` (value at ``j 2 pi f``).
    section
        For ``"w0"``/``"zeta"``/``"Q"``: index into the denominator sections that
        have the figure (second-order ones for zeta/Q), or a
        :class:`~circuitlab.symbolic.sections.Section`; default the only
        second-order section (or the only section).
    pole
        For ``"pole"``: index into ``result.poles(symbolic=False)`` or a complex
        value (the nearest pole is taken).
    values
        Evaluation point per designator; default the netlist values.
    symbolic
        Also form the symbolic expression (set ``False`` for numbers only,
        which is much cheaper on large results).

    Raises
    ------
    AnalysisError
        Numeric results (no symbols), unknown parameters or quantities, or a
        figure that is not defined.
    """
    if quantity not in QUANTITIES:
        raise AnalysisError(f"unknown sensitivity quantity {quantity!r} (use one of {', '.join(QUANTITIES)})")
    if not result.symbols:
        raise AnalysisError("sensitivities need a symbolic transfer function (symbolic=True)")
    symbol = result._symbol(parameter)
    name = _designator(result, symbol)
    point = _point(result, values)
    expression: Any = None
    value: Any = None
    if quantity in ("H", "magnitude"):
        if quantity == "magnitude" and frequency is None:
            raise AnalysisError("the magnitude sensitivity needs frequency= (Hz)")
        if symbolic:
            expression = (_h_expression if quantity == "H" else _magnitude_expression)(result, symbol)
        if frequency is not None:
            log_h = _log_derivative_at(result, symbol, 2j * math.pi * float(frequency), point)
            value = log_h if quantity == "H" else log_h.real
        return Sensitivity(name, quantity, expression, value,
                           None if frequency is None else float(frequency))
    if quantity == "pole":
        poles = result.substitute(_without_pi(point)).poles()
        if pole is None:
            raise AnalysisError("the pole sensitivity needs pole= (an index or a complex value)")
        if isinstance(pole, int):
            if not -len(poles) <= pole < len(poles):
                raise AnalysisError(f"pole={pole}: the transfer function has {len(poles)} poles")
            chosen = complex(poles[pole])
        else:
            chosen = complex(min(poles, key=lambda p: abs(p - complex(pole))))
        value = _pole_log_derivative(result, symbol, chosen, point)
        if symbolic:
            expression = _symbolic_pole_sensitivity(result, symbol, chosen, point)
        return Sensitivity(name, quantity, expression, value)
    # section figures
    chosen_section = None
    if symbolic:
        try:
            chosen_section = _choose_section(result, section, quantity, True)
        except AnalysisError:
            if isinstance(section, Section):
                raise
            chosen_section = None
    if chosen_section is not None and chosen_section.is_symbolic:
        figure = getattr(chosen_section, quantity)
        expression = normalized_sensitivity(figure, symbol)
        value = float(expression.xreplace(dict(point)).xreplace({sympy.pi: PI_RATIONAL}))
        return Sensitivity(name, quantity, expression, value)
    numeric_section = chosen_section if chosen_section is not None else _choose_section(
        result.substitute(_without_pi(point)), section, quantity, False)
    pole_value = _section_pole(numeric_section, point)
    log_pole = _pole_log_derivative(result, symbol, pole_value, point)
    if numeric_section.order == 1 and quantity != "w0":
        raise AnalysisError(f"{quantity} is defined for second-order sections")
    value = _figure_from_pole(quantity, numeric_section.order, log_pole, pole_value)
    return Sensitivity(name, quantity, None, value)


def _symbolic_pole_sensitivity(result: TransferFunctionResult, symbol: sympy.Symbol, pole: complex,
                               point: Mapping[sympy.Symbol, Any]) -> Any:
    try:
        roots = result.poles(symbolic=True)
    except AnalysisError:
        return None
    substitution = {**dict(point), sympy.pi: PI_RATIONAL}
    best, distance = None, math.inf
    for root in roots:
        try:
            number = complex(as_sympy(root, what="pole").xreplace(substitution))
        except (TypeError, ValueError):
            continue
        if abs(number - pole) < distance:
            best, distance = root, abs(number - pole)
    if best is None or distance > 1e-6 * max(abs(pole), 1e-300):
        return None
    return normalized_sensitivity(best, symbol)


def sensitivities(
    result: TransferFunctionResult,
    quantity: str = "H",
    *,
    parameters: Iterable[Any] | None = None,
    **options: Any,
) -> dict[str, Sensitivity]:
    """:func:`sensitivity` of one figure to every element symbol (or to ``parameters``).

    Keyword options are those of :func:`sensitivity`; the keys of the returned
    dict are designators.

    Parameters
    ----------
    result
        A symbolic :class:`~circuitlab.symbolic.transfer.TransferFunctionResult`.
    quantity
        ``y``: one of :data:`QUANTITIES` (``"H"``, ``"magnitude"``, ``"w0"``,
        ``"zeta"``, ``"Q"``, ``"pole"``).
    parameters
        Designators, symbol names or symbols to differentiate by; default
        every element symbol of ``result`` (``result.symbols``), in its order.
    **options
        ``frequency`` (Hz), ``section``, ``pole``, ``values`` and
        ``symbolic``, passed to :func:`sensitivity` for every parameter.

    Returns
    -------
    dict of str to Sensitivity
        Designator -> sensitivity, in the order of ``parameters``.

    Raises
    ------
    TypeError
        For an unknown keyword option.
    AnalysisError
        As :func:`sensitivity` (numeric result, unknown parameter or
        quantity, undefined figure).

    Examples
    --------
    The corner ``w0 = 1/(R1 C1)`` of an RC low-pass falls by 1 % when R1 or
    C1 rises by 1 %:

    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.symbolic.transfer import transfer_function
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> h = transfer_function(rc, node="out", symbolic=True)
    >>> {name: item.value for name, item in sensitivities(h, "w0").items()}
    {'R1': -1.0, 'C1': -1.0}
    """
    unknown = set(options) - {"frequency", "section", "pole", "values", "symbolic"}
    if unknown:
        raise TypeError(f"sensitivities() got unexpected options: {', '.join(sorted(unknown))}")
    chosen = list(result.symbols) if parameters is None else list(parameters)
    table: dict[str, Sensitivity] = {}
    for parameter in chosen:
        item = sensitivity(result, parameter, quantity, **options)
        table[item.parameter] = item
    return table
