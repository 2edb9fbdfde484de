"""Symbolic modified nodal analysis: the element stamps over a polynomial ring ``ZZ[s, symbols...]``.

The elements stamp themselves with the sympy values chosen here; resistors go in as conductance
generators and rows with denominators are scaled by their LCM, so the determinant code only sees
polynomials.  Symbols are named after designators (``X1.R2`` -> ``X1_R2``,
:func:`element_symbol_name`); diodes enter by their small-signal values.  Why and how:
docs/symbolic.md, "circuitlab.symbolic.mna".
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import field
from fractions import Fraction
from typing import Any

import sympy
from sympy.polys.domains import ZZ
from sympy.polys.fields import field as fraction_field

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import FlatCircuit, symbol_name

__all__ = [
    "LAPLACE",
    "PI_SYMBOL",
    "ElementSymbols",
    "PolynomialMna",
    "element_values",
    "build_mna",
    "exact_rational",
    "as_sympy",
]

#: the Laplace variable
LAPLACE = sympy.Symbol("s")
#: stand-in generator for pi in symbolic mode (printed as ``pi``; sympify reads it as sympy.pi)
PI_SYMBOL = sympy.Symbol("pi", positive=True)
#: exact rational value of the double closest to pi (numeric mode)
PI_RATIONAL = sympy.Rational(Fraction(math.pi))


def exact_rational(value: Any, *, element: str | None = None) -> sympy.Rational:
    """The exact rational of a netlist number: ``1e-08`` -> ``1/100000000``.

    Floats go through their shortest round-trip decimal (``repr``), which is
    the number as written in the netlist for every value read from text.

    Parameters
    ----------
    value
        A sympy ``Rational`` (returned as is), an ``int``, a
        :class:`fractions.Fraction`, or anything :func:`float` converts
        (``float``, numpy scalars, a 0-d array).  SPICE text such as
        ``"4.7k"`` must be read with :func:`circuitlab.values.parse_value`
        first.
    element
        Designator the value belongs to, for the error message.

    Returns
    -------
    sympy.Rational
        Exact for ints, fractions and rationals; for floats the rational of
        their shortest decimal representation.

    Raises
    ------
    AnalysisError
        When ``value`` is text, is not a single number (a Monte Carlo batch,
        a list) or is not finite.

    Examples
    --------
    >>> exact_rational(1e-08)
    1/100000000
    >>> exact_rational(0.1)      # the decimal 0.1, not the binary double
    1/10
    """
    if isinstance(value, sympy.Rational):
        return value
    if isinstance(value, int) and not isinstance(value, bool):
        return sympy.Integer(value)
    if isinstance(value, Fraction):
        return sympy.Rational(value.numerator, value.denominator)
    if isinstance(value, (str, bytes)):
        raise AnalysisError(f"value {value!r} is text: read SPICE numbers with "
                            "circuitlab.values.parse_value first", element=element)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise AnalysisError(
            f"value {value!r} is not a single number (a batch of values cannot be "
            "used in a transfer function)", element=element) from None
    if not math.isfinite(number):
        raise AnalysisError(f"value {number!r} is not finite", element=element)
    # repr: the shortest decimal that reads back to the double (1e-08 -> 1/10**8, not 2**-k noise)
    fraction = Fraction(repr(number))
    return sympy.Rational(fraction.numerator, fraction.denominator)


def as_sympy(value: Any, *, what: str = "value") -> sympy.Basic:
    """A number or sympy object as a sympy object, never parsing text.

    Every value that enters the symbolic code from outside goes through here
    instead of :func:`sympy.sympify`, which would parse (and evaluate) a
    string such as ``"__import__('os')"``.

    Parameters
    ----------
    value
        A sympy object (returned as is), a Python or numpy number, a
        :class:`fractions.Fraction`, or an object with a ``_sympy_`` method.
    what
        What ``value`` is, for the error message (``"y"``, ``"coefficient"``).

    Raises
    ------
    AnalysisError
        For text (``str``/``bytes``) and for anything sympy cannot convert
        without parsing (lists, arbitrary objects).

    Examples
    --------
    >>> from fractions import Fraction
    >>> as_sympy(Fraction(1, 3)) + as_sympy(2)
    7/3
    >>> as_sympy("4.7k", what="R1")
    Traceback (most recent call last):
    ...
    circuitlab.errors.AnalysisError: R1 '4.7k' is text (str); ...
    """
    if isinstance(value, sympy.Basic):
        return value
    if isinstance(value, (str, bytes)):
        raise AnalysisError(
            f"{what} {value!r} is text ({type(value).__name__}); symbolic functions take numbers "
            "or sympy expressions and never parse text (read SPICE numbers with "
            "circuitlab.values.parse_value, build expressions with sympy.Symbol)")
    try:
        return sympy.sympify(value, strict=True)
    except sympy.SympifyError:
        raise AnalysisError(f"{what} {value!r} ({type(value).__name__}) is not a number or sympy "
                            "expression") from None


@dataclass(frozen=True, eq=False)
class ElementSymbols:
    """The values an analysis stamps, and what the symbols stand for.

    Attributes
    ----------
    overrides
        Per element path (lower case): the values handed to its ``stamp``.
    symbols
        Designator -> sympy symbol of the result (``"R1"``, ``"X1.R2"``,
        and ``"X1.A0"`` / ``"X1.GBW"`` for library op-amps).
    nominal
        Symbol -> exact rational netlist value.
    conductances
        Internal conductance symbol -> resistance symbol.
    opamp_gains
        Per library op-amp with a finite gain: (A0 symbol, GBW symbol).
    """

    overrides: Mapping[str, Mapping[str, Any]]
    symbols: Mapping[str, sympy.Symbol] = field(default_factory=dict)
    nominal: Mapping[sympy.Symbol, sympy.Rational] = field(default_factory=dict)
    conductances: Mapping[sympy.Symbol, sympy.Symbol] = field(default_factory=dict)
    opamp_gains: tuple[tuple[sympy.Symbol, sympy.Symbol], ...] = ()


_SILENT_SOURCE = {"dc": 0, "ac_magnitude": 0, "ac_phase": 0}


def element_symbol_name(path: str) -> str:
    """The symbol name of an element path (:func:`circuitlab.netlist.circuit.symbol_name`).

    Parameters
    ----------
    path
        Element path after flattening (designators joined by ``.``).

    Examples
    --------
    >>> element_symbol_name("X1.R2"), element_symbol_name("R-1"), element_symbol_name("lambda")
    ('X1_R2', 'R_1', 'lambda_')
    """
    return symbol_name(path)


def _location(flat_element: Any) -> dict[str, Any]:
    """``source`` and ``line`` of a flat element's card, for errors."""
    origin = getattr(flat_element, "origin", None)
    if origin is None:
        return {}
    return {"source": getattr(origin, "source", None), "line": getattr(origin, "line", None)}


def element_values(flat: FlatCircuit, *, symbolic: bool, ideal_opamps: bool,
                   linearization: Mapping[str, Mapping[str, Any]] | None = None) -> ElementSymbols:
    """Choose the value every element of ``flat`` (numeric domain) is stamped with.

    Parameters
    ----------
    flat
        A circuit flattened in the numeric domain (its values are the nominal values).
    symbolic
        Every element value becomes its own symbol; otherwise exact rationals.
    ideal_opamps
        Stamp library op-amps as nullors.
    linearization
        Small-signal values by element path (lower case) at an operating
        point, as :func:`circuitlab.analysis.small_signal.linearize` returns
        them: diodes are stamped with their ``conductance`` and
        ``capacitance``, swing-limited op-amps (TL074) with their effective
        ``a0`` and ``gbw`` (numeric mode), as exact rationals of the floats.

    Raises
    ------
    AnalysisError
        For a nonlinear element (diode) without small-signal values (naming
        its file, line and designator), and for two elements whose symbol
        names coincide.
    """
    taken: dict[str, str] = {}

    def new_symbol(name: str, flat_element: Any, what: str) -> sympy.Symbol:
        if name in taken:
            raise AnalysisError(
                f"the symbol {name} would stand for both {taken[name]} and {what}: rename one of "
                "the elements (symbol names replace dots and other characters with '_')",
                **_location(flat_element), element=flat_element.path)
        taken[name] = what
        return sympy.Symbol(name, positive=True)

    small_signal = {key.lower(): value for key, value in (linearization or {}).items()}
    overrides: dict[str, dict[str, Any]] = {}
    symbols: dict[str, sympy.Symbol] = {}
    nominal: dict[sympy.Symbol, sympy.Rational] = {}
    conductances: dict[sympy.Symbol, sympy.Symbol] = {}
    opamp_gains: list[tuple[sympy.Symbol, sympy.Symbol]] = []
    for flat_element in flat.elements:
        element = flat_element.element
        path = flat_element.path
        key = path.lower()
        values = flat_element.values
        if not element.linear:
            if key in small_signal:
                overrides[key] = {name: exact_rational(value, element=path)
                                  for name, value in small_signal[key].items()}
                continue
            hint = ("a symbolic transfer function needs a linear circuit: use the numeric form "
                    "(without --symbolic), which linearizes it at the DC operating point"
                    if symbolic else "a transfer function needs a linear circuit (linearize it at "
                    "an operating point, or remove it)")
            raise AnalysisError(f"the {element.kind} is nonlinear: {hint}", **_location(flat_element),
                                element=path)
        treatment = element.symbolic  # declared by the element kind
        if treatment == "silent source":
            overrides[key] = dict(_SILENT_SOURCE)
            continue
        if treatment == "op-amp gains":
            if ideal_opamps or element.level == "ideal":
                overrides[key] = {"ideal": True}
                continue
            gains = small_signal.get(key, values) if not symbolic else values
            a0 = exact_rational(gains["a0"], element=path)
            gbw = exact_rational(gains["gbw"], element=path)
            if symbolic:
                name = element_symbol_name(path)
                a0_symbol = new_symbol(f"A0_{name}", flat_element, f"the A0 of {path}")
                gbw_symbol = new_symbol(f"GBW_{name}", flat_element, f"the GBW of {path}")
                symbols[f"{path}.A0"] = a0_symbol
                symbols[f"{path}.GBW"] = gbw_symbol
                nominal[a0_symbol] = a0
                nominal[gbw_symbol] = gbw
                opamp_gains.append((a0_symbol, gbw_symbol))
                overrides[key] = {"a0": a0_symbol, "gbw": gbw_symbol}
            else:
                overrides[key] = {"a0": a0, "gbw": gbw}
            continue
        if treatment == "mutual inductance":  # K: the symbol is M = k sqrt(L1 L2), kept rational
            mutual = exact_rational(float(values["coupling"]) * math.sqrt(float(values["l1"]) * float(values["l2"])),
                                    element=path)
            if symbolic:
                symbol = new_symbol(f"M_{element_symbol_name(path)}", flat_element, f"the M of {path}")
                symbols[path] = symbol
                nominal[symbol] = mutual
                overrides[key] = {"mutual": symbol}
            else:
                overrides[key] = {"mutual": mutual}
            continue
        primary = element.primary_field
        if primary is None or primary not in values:
            continue
        number = exact_rational(values[primary], element=path)
        if not symbolic:
            overrides[key] = {primary: number}
            continue
        symbol = new_symbol(element_symbol_name(path), flat_element, path)
        symbols[path] = symbol
        nominal[symbol] = number
        if treatment == "conductance":
            conductance = sympy.Dummy(f"G_{symbol.name}", positive=True)
            conductances[conductance] = symbol
            overrides[key] = {primary: 1 / conductance}
        else:
            overrides[key] = {primary: symbol}
    return ElementSymbols(overrides, symbols, nominal, conductances, tuple(opamp_gains))


class _Collector:
    """A stamper that sums the ``G`` and ``C`` entries as sympy values."""

    def __init__(self) -> None:
        self.entries: dict[str, dict[tuple[int, int], Any]] = {"G": {}, "C": {}}

    def add(self, matrix: str, row: int, column: int, value: Any) -> None:
        if row < 0 or column < 0:
            return
        store = self.entries[matrix]
        store[(row, column)] = store.get((row, column), 0) + value

    def add_source(self, row: int, *, dc: Any = 0, ac: Any = 0, name: str = "") -> None:
        """Excitations are built per source by :meth:`PolynomialMna.excitation`."""


@dataclass(frozen=True, eq=False)
class PolynomialMna:
    """The MNA matrix ``A = G + s C`` with polynomial entries.

    Attributes
    ----------
    flat
        The flattened circuit.
    ring
        ``ZZ[s, generators...]`` (a :func:`sympy.polys.rings.ring`).
    generators
        The sympy symbols of the ring generators, ``s`` first.
    entries
        Non-zero entries ``{(row, column): PolyElement}`` of the row-scaled matrix.
    row_scale
        The polynomial each row was multiplied by (``ring.one`` for most rows).
    """

    flat: FlatCircuit
    ring: Any
    generators: tuple[sympy.Symbol, ...]
    entries: Mapping[tuple[int, int], Any]
    row_scale: tuple[Any, ...]

    @property
    def size(self) -> int:
        """Number of MNA unknowns."""
        return self.flat.size

    def excitation(self, source: str) -> dict[int, Any]:
        """Right-hand side of a unit AC excitation of the independent source ``source``."""
        flat_element = _find_source(self.flat, source)
        element = flat_element.element
        vector: dict[int, int] = {}
        if registry.is_a(element, registry.VOLTAGE_SOURCE):
            vector[self.flat.branch_index[flat_element.path.lower()][0]] = 1
        else:  # current flows from n+ through the source to n-
            plus, minus = (self.flat.node(n) for n in flat_element.nodes)
            if plus >= 0:
                vector[plus] = vector.get(plus, 0) - 1
            if minus >= 0:
                vector[minus] = vector.get(minus, 0) + 1
        return {row: self.row_scale[row] * value for row, value in vector.items() if value}

    def selector(self, node: str, reference: str | None = None) -> dict[int, Any]:
        """Output selector ``c`` with ``c . x = V(node) - V(reference)``."""
        vector: dict[int, int] = {}
        index = self.flat.node(node)
        if index >= 0:
            vector[index] = 1
        if reference is not None:
            other = self.flat.node(reference)
            if other >= 0:
                vector[other] = vector.get(other, 0) - 1
        vector = {k: v for k, v in vector.items() if v}
        if not vector:
            where = f"V({node}, {reference})" if reference else f"V({node})"
            raise AnalysisError(f"the output {where} is identically zero (ground or the same node)")
        return {k: self.ring(v) for k, v in vector.items()}


def _find_source(flat: FlatCircuit, source: str):
    for flat_element in flat.sources:
        if flat_element.path.lower() == source.lower():
            return flat_element
    names = ", ".join(f.path for f in flat.sources) or "none"
    raise AnalysisError(f"no independent source named {source!r} (sources: {names})")


def build_mna(flat: FlatCircuit, values: ElementSymbols) -> PolynomialMna:
    """Stamp ``flat`` with ``values`` and convert ``G + s C`` to polynomial entries.

    Parameters
    ----------
    flat
        A circuit flattened in the numeric domain.
    values
        From :func:`element_values`.
    """
    collector = _Collector()
    flat.stamp(collector, values.overrides)
    generators: list[sympy.Symbol] = [LAPLACE]
    seen = {LAPLACE}
    uses_pi = False
    combined: dict[tuple[int, int], Any] = {}
    symbolic = bool(values.symbols)
    for name, store in collector.entries.items():
        for key, value in store.items():
            value = as_sympy(value, what=f"{name} entry {key}")
            if value.has(sympy.pi):
                if symbolic:
                    value = value.xreplace({sympy.pi: PI_SYMBOL})
                    uses_pi = True
                else:
                    value = value.xreplace({sympy.pi: PI_RATIONAL})
            if value == 0:
                continue
            term = value if name == "G" else LAPLACE * value
            combined[key] = combined[key] + term if key in combined else term
    conductance_of = {resistance: conductance for conductance, resistance in values.conductances.items()}
    named = sorted(values.nominal, key=lambda symbol: (symbol.name.lower(), symbol.name))
    ordered = [conductance_of.get(symbol, symbol) for symbol in named]
    free = set().union(*(v.free_symbols for v in combined.values())) if combined else set()
    for symbol in ordered:
        if symbol in free and symbol not in seen:
            generators.append(symbol)
            seen.add(symbol)
    extra = free - seen - {PI_SYMBOL}
    if extra:  # pragma: no cover - every symbol comes from `values`
        raise AnalysisError(f"unexpected symbols in the stamps: {sorted(map(str, extra))}")
    if uses_pi:
        generators.append(PI_SYMBOL)
    field_, *_gens = fraction_field(generators, ZZ)
    ring = field_.ring
    fractions: dict[tuple[int, int], Any] = {}
    for key, value in combined.items():
        fraction = field_.from_expr(value)
        if fraction:
            fractions[key] = fraction
    size = flat.size
    # scaling a row by the LCM of its denominators scales det(A) and every Cramer numerator alike
    row_scale = [ring.one] * size
    for (row, _column), fraction in fractions.items():
        if fraction.denom != ring.one:
            row_scale[row] = row_scale[row].lcm(fraction.denom)
    entries = {}
    for (row, column), fraction in fractions.items():
        scale = row_scale[row]
        if scale == ring.one:
            entries[(row, column)] = fraction.numer
        else:
            entries[(row, column)] = fraction.numer * scale.exquo(fraction.denom)
    return PolynomialMna(flat, ring, tuple(generators), entries, tuple(row_scale))
