"""Transfer functions ``V(node) - V(reference)`` per unit of one independent source.

:func:`transfer_function` stamps the circuit over ``ZZ[s, symbols...]`` (:mod:`circuitlab.symbolic.mna`),
solves it by Cramer's rule with memoized Laplace expansions (:mod:`circuitlab.symbolic.determinant`)
and returns a frozen :class:`TransferFunctionResult` of exact sparse polynomials, numeric (exact
rationals of the netlist values) or symbolic (one positive symbol per element).  The modes, the
source convention and circuits with diodes: docs/symbolic.md, "circuitlab.symbolic.transfer".

Text: :meth:`TransferFunctionResult.expression_text` is Python syntax, but
designators that are sympy names (``E``, ``I``, ``S``, ``N``, ``Q``, ``re``,
``rf``, ``Ci``, ``Li``, ``beta``, ``gamma``...) would be read as sympy's
constants and functions by a plain :func:`sympy.sympify`.  Parse it with every
name of :attr:`TransferFunctionResult.symbol_names` bound to a symbol::

    sympy.parse_expr(text, local_dict={n: sympy.Symbol(n) for n in result.symbol_names})
"""

from __future__ import annotations

import math
import operator
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import sympy
from sympy.polys.domains import QQ, ZZ
from sympy.polys.rings import PolyRing

from circuitlab.analysis.results_export import dataframe, exact_csv_text, json_safe, write_csv
from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit, FlatCircuit
from circuitlab.symbolic import sections as _sections
from circuitlab.symbolic.determinant import DEFAULT_LIMITS, DeterminantLimits, transfer_factors
from circuitlab.symbolic.mna import (
    LAPLACE,
    PI_RATIONAL,
    PI_SYMBOL,
    as_sympy,
    build_mna,
    element_values,
    exact_rational,
)

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

__all__ = ["TransferFunctionResult", "transfer_function", "polynomial_text", "LAPLACE", "GCD_TERM_LIMIT"]

#: symbolic numerator/denominator pairs up to this many terms (product) get a full gcd cancel
GCD_TERM_LIMIT = 250_000


# ------------------------------------------------------------------ helpers
def _ring(generators: Sequence[sympy.Symbol], domain: Any) -> PolyRing:
    return PolyRing(tuple(generators), domain, "lex")


def _to_expression(polynomial: Any) -> Any:
    expression = polynomial.as_expr()
    if PI_SYMBOL in expression.free_symbols:
        expression = expression.xreplace({PI_SYMBOL: sympy.pi})
    return expression


def _rebuild(ring: PolyRing, terms: Mapping[tuple[int, ...], Any]) -> Any:
    """A ring element from ``{monomial: coefficient}`` already in ``ring.domain`` (no zeros)."""
    return ring.dtype(terms) if terms else ring.zero


def _drop_generators(numerator: Any, denominator: Any) -> tuple[Any, Any]:
    """Move both polynomials to the ring of the generators they actually use (``s`` kept)."""
    ring = denominator.ring
    used = [0]
    for index in range(1, ring.ngens):
        if any(m[index] for m in numerator.itermonoms()) or any(
                m[index] for m in denominator.itermonoms()):
            used.append(index)
    if len(used) == ring.ngens:
        return numerator, denominator
    new_ring = _ring([ring.symbols[i] for i in used], ring.domain)

    def convert(polynomial: Any) -> Any:
        return _rebuild(new_ring, {tuple(m[i] for i in used): c for m, c in polynomial.iterterms()})

    return convert(numerator), convert(denominator)


def _lowest(terms: Mapping[tuple[int, ...], Any], count: int) -> list[int]:
    """Smallest exponent of each of ``count`` generators over the monomials of ``terms``."""
    if not terms:
        return [0] * count
    return [min(column) for column in zip(*terms.keys())]


def _highest(polynomial: Any) -> list[int]:
    """Largest exponent of every generator in ``polynomial`` (zeros for the zero polynomial)."""
    monomials = list(polynomial.keys())
    if not monomials:
        return [0] * polynomial.ring.ngens
    return [max(column) for column in zip(*monomials)]


def _integer_terms(polynomial: Any, scale: int) -> dict[tuple[int, ...], int]:
    if polynomial.ring.domain == ZZ and scale == 1:
        return {m: int(c) for m, c in polynomial.iterterms()}
    return {m: int(c.numerator) * (scale // int(c.denominator)) if hasattr(c, "denominator")
            else int(c) * scale for m, c in polynomial.iterterms()}


def _canonical(numerator: Any, denominator: Any) -> tuple[Any, Any]:
    """Cancel common factors and normalize the scale of ``numerator / denominator``.

    Common monomials and (when affordable, see :data:`GCD_TERM_LIMIT`) the full
    polynomial gcd are cancelled.  A numeric result (only ``s``) comes back over
    ``QQ`` with a monic denominator; a symbolic one over ``ZZ`` with no common
    integer content and a positive leading denominator coefficient.
    """
    if not denominator:
        raise AnalysisError("the transfer function has a zero denominator (singular circuit)")
    generators = denominator.ring.symbols
    numeric = len(generators) == 1
    integer_ring = _ring(generators, ZZ)
    if not numerator:
        ring = _ring(generators, QQ) if numeric else integer_ring
        return ring.zero, ring.one
    scale = 1
    if denominator.ring.domain != ZZ or numerator.ring.domain != ZZ:
        for polynomial in (numerator, denominator):
            for value in polynomial.itercoeffs():
                scale = math.lcm(scale, int(getattr(value, "denominator", 1)))
    numerator_terms = _integer_terms(numerator, scale)
    denominator_terms = _integer_terms(denominator, scale)
    count = len(generators)
    lowest = [min(a, b) for a, b in zip(_lowest(numerator_terms, count),
                                        _lowest(denominator_terms, count))]
    if any(lowest):
        def shift(terms: dict) -> dict:
            return {tuple(map(operator.sub, m, lowest)): c for m, c in terms.items()}

        numerator_terms, denominator_terms = shift(numerator_terms), shift(denominator_terms)
    numerator = _rebuild(integer_ring, numerator_terms)
    denominator = _rebuild(integer_ring, denominator_terms)
    if len(numerator) > 1 and len(denominator) > 1 and (
            numeric or len(numerator) * len(denominator) <= GCD_TERM_LIMIT):
        common, reduced_numerator, reduced_denominator = numerator.cofactors(denominator)
        if not common.is_ground:
            numerator, denominator = reduced_numerator, reduced_denominator
    if numeric:
        rational_ring = _ring(generators, QQ)
        lead = int(denominator.LC)

        def monic(polynomial: Any) -> Any:
            return _rebuild(rational_ring, {m: QQ(int(c), lead) for m, c in polynomial.iterterms()})

        return monic(numerator), monic(denominator)
    content = 0
    for polynomial in (numerator, denominator):
        for value in polynomial.itercoeffs():
            content = math.gcd(content, int(value))
            if content == 1:  # coprime already: no need to scan the remaining coefficients
                break
    if denominator.LC < 0:
        content = -content
    if content != 1:
        numerator = _rebuild(integer_ring, {m: int(c) // content for m, c in numerator.iterterms()})
        denominator = _rebuild(integer_ring, {m: int(c) // content for m, c in denominator.iterterms()})
    return numerator, denominator


def _resistances(generators: tuple[sympy.Symbol, ...], numerator: Any, denominator: Any,
                 conductances: Mapping[sympy.Symbol, sympy.Symbol],
                 highest: Sequence[int] | None = None) -> tuple[Any, Any]:
    """Rewrite the conductance generators ``G = 1/R`` as resistances.

    Both polynomials are multiplied by ``R^k`` with ``k`` the highest degree of
    ``G`` in either (or ``highest[i]``), so a monomial ``G^e`` becomes ``R^(k - e)``.
    """
    positions = [i for i, g in enumerate(generators) if g in conductances]
    if highest is None:
        highest = [max(a, b) for a, b in zip(_highest(numerator), _highest(denominator))]
    new_ring = _ring([conductances.get(g, g) for g in generators], numerator.ring.domain)
    # e -> offset + sign * e: R^k G^e = R^(k - e) on conductance positions, unchanged elsewhere
    offsets = [highest[i] if i in positions else 0 for i in range(len(generators))]
    signs = [-1 if i in positions else 1 for i in range(len(generators))]

    def convert(polynomial: Any) -> Any:
        if not positions:
            return _rebuild(new_ring, dict(polynomial.iterterms()))
        return _rebuild(new_ring, {tuple(map(operator.add, offsets, map(operator.mul, signs, m))): c
                                   for m, c in polynomial.iterterms()})

    return convert(numerator), convert(denominator)


def _factor_resistances(generators: tuple[sympy.Symbol, ...], numerator_factors: list[Any],
                        denominator_factors: list[Any],
                        conductances: Mapping[sympy.Symbol, sympy.Symbol]) -> tuple[list[Any], list[Any]]:
    """:func:`_resistances` factor by factor, with the monomial ``R^(K_den - K_num)`` it implies.

    ``f(G)`` with ``G = 1/R`` is ``f_R(R) / R^k`` (``k`` the degree of ``G`` in ``f``),
    so the ratio of the products gains ``prod R^(sum k_den - sum k_num)``.
    """
    positions = [i for i, g in enumerate(generators) if g in conductances]
    count = len(generators)
    balance = [0] * count
    converted: list[list[Any]] = [[], []]
    for side, factors in enumerate((numerator_factors, denominator_factors)):
        for factor in factors:
            highest = _highest(factor)
            for i in positions:
                balance[i] += highest[i] if side == 1 else -highest[i]
            new, _ = _resistances(generators, factor, factor.ring.zero, conductances, highest)
            converted[side].append(new)
    ring = converted[1][0].ring if converted[1] else _ring(
        [conductances.get(g, g) for g in generators], ZZ)
    if any(balance):
        upper = tuple(max(b, 0) for b in balance)
        lower = tuple(max(-b, 0) for b in balance)
        if any(upper):
            converted[0].append(_rebuild(ring, {upper: ring.domain.one}))
        if any(lower):
            converted[1].append(_rebuild(ring, {lower: ring.domain.one}))
    return converted[0], converted[1]


def _primitive(factor: Any) -> tuple[Any, Any]:
    """``(content, primitive part)`` with a positive leading coefficient."""
    content, primitive = factor.primitive()
    if primitive.LC < 0:
        content, primitive = -content, -primitive
    return content, primitive


def _cancel_common_factors(numerator_factors: list[Any],
                           denominator_factors: list[Any]) -> tuple[list[Any], list[Any]]:
    """Cancel factors that occur identically (up to a constant) above and below."""
    ring = denominator_factors[0].ring
    constant = QQ.one
    above: list[Any] = []
    below: list[Any] = []
    for side, factors in ((above, numerator_factors), (below, denominator_factors)):
        for factor in factors:
            if not factor:
                return [ring.zero], [ring.one]
            if factor.is_ground:
                value = QQ.convert(factor.LC)
                constant = constant * value if side is above else constant / value
                continue
            content, primitive = _primitive(factor)
            content = QQ.convert(content)
            constant = constant * content if side is above else constant / content
            side.append(primitive)
    remaining_below = list(below)
    kept_above = []
    for factor in above:
        for k, other in enumerate(remaining_below):
            if factor == other:
                del remaining_below[k]
                break
        else:
            kept_above.append(factor)
    top = [ring(int(constant.numerator))] if constant.numerator != 1 else []
    bottom = [ring(int(constant.denominator))] if constant.denominator != 1 else []
    return (top + kept_above) or [ring.one], (bottom + remaining_below) or [ring.one]


def _product(factors: list[Any]) -> Any:
    product = factors[0]
    for factor in factors[1:]:
        product = product * factor
    return product


def _hints(factors: list[Any], ring: PolyRing) -> tuple[Any, ...]:
    """Factors with ``s`` moved into ``ring`` (integer, primitive): splitting hints for sections."""
    if ring.ngens == 1 or ring.domain != ZZ:
        return ()
    useful = [f for f in factors if not f.is_ground and f.degree(0) > 0]
    if len(useful) < 2:  # a single factor in s is the whole polynomial: nothing to split
        return ()
    position = {symbol: i for i, symbol in enumerate(ring.symbols)}
    hints = []
    for factor in useful:
        symbols = factor.ring.symbols
        used = [i for i, e in enumerate(_highest(factor)) if e]
        if any(symbols[i] not in position for i in used):
            continue
        scale = 1
        if factor.ring.domain != ZZ:
            for value in factor.itercoeffs():
                scale = math.lcm(scale, int(getattr(value, "denominator", 1)))
        targets = [(i, position[symbols[i]]) for i in used]
        terms = {}
        for monomial, value in factor.iterterms():
            exponents = [0] * ring.ngens
            for source, target in targets:
                exponents[target] = monomial[source]
            terms[tuple(exponents)] = int(value * scale)
        hints.append(_primitive(_rebuild(ring, terms))[1])
    return tuple(hints)


def _number_text(value: Any, numeric: bool) -> str:
    if numeric:
        return repr(float(value))
    denominator = int(getattr(value, "denominator", 1))
    if denominator == 1:
        return str(int(value))
    return f"{int(value.numerator)}/{denominator}"


def _join(pieces: Sequence[tuple[bool, str]]) -> str:
    parts: list[str] = []
    for negative, piece in pieces:
        if not parts:
            parts.append(f"-{piece}" if negative else piece)
        else:
            parts.append(f" - {piece}" if negative else f" + {piece}")
    return "".join(parts) or "0"


def polynomial_text(polynomial: Any, *, numeric: bool | None = None) -> str:
    """A polynomial in ``s`` as sympy-parsable text, grouped by descending powers of ``s``.

    Coefficients of each power of ``s`` are parenthesized sums of monomials in
    the element symbols (``(C1*R1 + C1*R2 + C2*R2)*s``); numeric coefficients
    are written with ``repr(float)``.

    Parameters
    ----------
    polynomial
        A :class:`sympy.polys.rings.PolyElement` whose first generator is ``s``
        (``result.ring_numerator`` / ``ring_denominator`` of a
        :class:`TransferFunctionResult`).
    numeric
        Write the numbers as floats (``1000.0``); ``False`` writes exact
        integers and fractions (``1/2``).  Default: floats when the ring has
        no generator but ``s``, exact numbers otherwise.

    Returns
    -------
    str
        The polynomial, highest power of ``s`` first; ``"0"`` for the zero
        polynomial.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> h = transfer_function(rc, node="out", symbolic=True)
    >>> polynomial_text(h.ring_denominator)
    'C1*R1*s + 1'
    >>> polynomial_text(h.substitute().ring_denominator)   # 1/(R1 C1) = 1000 rad/s
    's + 1000.0'
    """
    ring = polynomial.ring
    if numeric is None:
        numeric = ring.ngens == 1
    names = [symbol.name for symbol in ring.symbols[1:]]
    powers = [[f"{name}**{e}" if e > 1 else name for e in range(8)] for name in names]

    def term(value: Any, exponents: Sequence[int], suffix: str) -> tuple[bool, str]:
        factors = [powers[i][e] if e < 8 else f"{names[i]}**{e}"
                   for i, e in enumerate(exponents) if e]
        if suffix:
            factors.append(suffix)
        negative = value < 0
        magnitude = -value if negative else value
        if magnitude != 1 or not factors:
            factors.insert(0, _number_text(magnitude, numeric))
        return negative, "*".join(factors)

    groups: dict[int, list[tuple[tuple[int, ...], Any]]] = {}
    for monomial, value in polynomial.iterterms():
        groups.setdefault(monomial[0], []).append((monomial[1:], value))
    pieces: list[tuple[bool, str]] = []
    for power in sorted(groups, reverse=True):
        terms = sorted(groups[power], key=lambda item: item[0], reverse=True)
        s_text = "" if power == 0 else ("s" if power == 1 else f"s**{power}")
        if len(terms) == 1:
            exponents, value = terms[0]
            pieces.append(term(value, exponents, s_text))
            continue
        inner = _join([term(value, exponents, "") for exponents, value in terms])
        pieces.append((False, f"({inner})*{s_text}" if s_text else f"({inner})"))
    return _join(pieces)


def _has_top_level_sum(text: str) -> bool:
    """Whether ``text`` has a ``+`` or ``-`` outside parentheses (beyond a leading sign)."""
    depth = 0
    for index, character in enumerate(text):
        if character == "(":
            depth += 1
        elif character == ")":
            depth -= 1
        elif character in "+-" and depth == 0 and index > 0 and text[index - 1] == " ":
            return True
    return text.startswith("-")


def _is_group(text: str) -> bool:
    """Whether ``text`` is one parenthesized group ``(...)``."""
    if not (text.startswith("(") and text.endswith(")")):
        return False
    depth = 0
    for index, character in enumerate(text):
        depth += character == "("
        depth -= character == ")"
        if depth == 0 and index < len(text) - 1:
            return False
    return True


def _horner(coefficients: Sequence[float], z: Any) -> Any:
    total = 0 * z
    for c in coefficients:
        total = total * z + c
    return total


# -------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class TransferFunctionResult:
    """``H(s) = N(s) / D(s)`` of ``V(node) - V(reference)`` per unit of ``source``.

    Attributes
    ----------
    ring_numerator, ring_denominator
        Exact numerator and denominator: :class:`sympy.polys.rings.PolyElement`
        over ``QQ[s, symbols...]`` (``s`` is generator 0).  Common factors are
        cancelled; numeric results have a monic denominator.
    node, reference
        Output node and optional reference node.
    source
        The exciting independent source.
    symbols
        Designator -> sympy symbol (``"R1"`` -> ``R1``, ``"X1.R2"`` ->
        ``X1_R2``, ``"X1.A0"`` -> ``A0_X1``); empty for a numeric result.
    nominal
        Symbol -> exact netlist value (rational), used by :meth:`substitute`.
    opamp_gains
        ``(A0, GBW)`` symbol pairs of the finite-gain library op-amps.
    ideal_opamps
        Whether op-amps were taken ideal.
    title
        Title of the circuit.
    numerator_hints, denominator_hints
        Polynomial factors found from the block-triangular structure of the
        MNA matrix (one per buffered stage), used to split the polynomials
        before symbolic factoring; each is checked by exact division.
    notes
        Remarks on how the result was obtained, e.g. that nonlinear elements
        were linearized at the DC operating point (printed by :meth:`pretty`,
        ``"notes"`` in :meth:`to_dict`).
    """

    ring_numerator: Any
    ring_denominator: Any
    node: str
    reference: str | None = None
    source: str = ""
    symbols: Mapping[str, sympy.Symbol] = field(default_factory=dict)
    nominal: Mapping[sympy.Symbol, Any] = field(default_factory=dict)
    opamp_gains: tuple[tuple[sympy.Symbol, sympy.Symbol], ...] = ()
    ideal_opamps: bool = False
    title: str = ""
    numerator_hints: tuple[Any, ...] = ()
    denominator_hints: tuple[Any, ...] = ()
    notes: tuple[str, ...] = ()

    # ------------------------------------------------------------ views
    @property
    def generators(self) -> tuple[sympy.Symbol, ...]:
        """Ring generators: ``s`` then the symbols the result depends on (``pi`` as a symbol)."""
        return tuple(self.ring_denominator.ring.symbols)

    @property
    def symbol_names(self) -> list[str]:
        """Names of every symbol the text of the result may contain: ``"s"`` then the element symbols.

        Bind each to a symbol when parsing :meth:`expression_text` (the module docstring shows how);
        ``pi`` is not listed: it stands for :data:`sympy.pi`.

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
        >>> transfer_function(rc, node="out", symbolic=True).symbol_names
        ['s', 'C1', 'R1']
        """
        return [LAPLACE.name] + [g.name for g in self.generators[1:] if g is not PI_SYMBOL]

    @property
    def is_symbolic(self) -> bool:
        """Whether the result still holds symbols besides ``s``."""
        return self.ring_denominator.ring.ngens > 1

    @property
    def output(self) -> str:
        """``V(node)`` or ``V(node, reference)``."""
        return f"V({self.node}, {self.reference})" if self.reference else f"V({self.node})"

    @cached_property
    def expression(self) -> Any:
        """``N(s)/D(s)`` as a sympy expression (``pi`` is :data:`sympy.pi`)."""
        return _to_expression(self.ring_numerator) / _to_expression(self.ring_denominator)

    @cached_property
    def numerator(self) -> sympy.Poly:
        """Numerator as a :class:`sympy.Poly` in ``s``."""
        return sympy.Poly(_to_expression(self.ring_numerator), LAPLACE)

    @cached_property
    def denominator(self) -> sympy.Poly:
        """Denominator as a :class:`sympy.Poly` in ``s``."""
        return sympy.Poly(_to_expression(self.ring_denominator), LAPLACE)

    @property
    def order(self) -> int:
        """Degree of the denominator in ``s``."""
        return max(self.ring_denominator.degree(0), 0)

    def numerator_coefficients(self) -> tuple[Any, ...]:
        """Numerator coefficients (sympy), descending powers of ``s``."""
        return tuple(_to_expression(c) for c in _sections._coefficients_in_s(self.ring_numerator))

    def denominator_coefficients(self) -> tuple[Any, ...]:
        """Denominator coefficients (sympy), descending powers of ``s``."""
        return tuple(_to_expression(c) for c in _sections._coefficients_in_s(self.ring_denominator))

    @cached_property
    def num(self) -> list[float] | None:
        """Numerator coefficients as floats (descending powers of ``s``); ``None`` if symbolic."""
        if self.is_symbolic:
            return None
        return [float(c) for c in _sections._univariate_coefficients(self.ring_numerator)]

    @cached_property
    def den(self) -> list[float] | None:
        """Denominator coefficients as floats (descending, monic); ``None`` if symbolic."""
        if self.is_symbolic:
            return None
        return [float(c) for c in _sections._univariate_coefficients(self.ring_denominator)]

    def _numeric(self) -> "TransferFunctionResult":
        return self.substitute() if self.is_symbolic else self

    # ---------------------------------------------------------- numbers
    def evaluate(self, frequency: Any) -> "np.ndarray":
        """``H(j 2 pi f)`` at frequencies ``f`` in Hz (symbols at their netlist values)."""
        import numpy as np

        numeric = self._numeric()
        s = 2j * np.pi * np.asarray(frequency, dtype=float)
        return _horner(numeric.num, s) / _horner(numeric.den, s)

    def dc_gain(self) -> Any:
        """``H(0)`` (sympy expression, ``oo`` for a pole at the origin)."""
        n0 = self.ring_numerator.evaluate(self.ring_numerator.ring.gens[0], 0) if self.ring_numerator else 0
        d0 = self.ring_denominator.evaluate(self.ring_denominator.ring.gens[0], 0)
        n0 = _ground_expression(n0)
        d0 = _ground_expression(d0)
        if d0 == 0:
            return sympy.oo if n0 != 0 else sympy.nan
        return sympy.cancel(n0 / d0)

    def high_frequency_gain(self) -> Any:
        """``lim H(s)`` for ``s -> oo`` (0 or ``oo`` unless numerator and denominator degrees match)."""
        if not self.ring_numerator:
            return sympy.Integer(0)
        dn, dd = self.ring_numerator.degree(0), self.ring_denominator.degree(0)
        if dn < dd:
            return sympy.Integer(0)
        if dn > dd:
            return sympy.oo
        lead_n = _to_expression(_sections._coefficients_in_s(self.ring_numerator)[0])
        lead_d = _to_expression(_sections._coefficients_in_s(self.ring_denominator)[0])
        return sympy.cancel(lead_n / lead_d)

    def poles(self, *, symbolic: bool | None = None) -> Any:
        """Poles (rad/s): a complex numpy array, or sympy roots of the symbolic sections.

        Parameters
        ----------
        symbolic
            Default: as the result.  ``False`` on a symbolic result evaluates it at its netlist values
            first.

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
        >>> transfer_function(rc, node="out").poles()
        array([-1000.+0.j])
        >>> transfer_function(rc, node="out", symbolic=True).poles()
        (-1/(C1*R1),)
        """
        return self._roots(self.ring_denominator, symbolic)

    def zeros(self, *, symbolic: bool | None = None) -> Any:
        """Finite zeros (rad/s); see :meth:`poles`."""
        if not self.ring_numerator:
            raise AnalysisError("the transfer function is identically zero: it has no zeros")
        return self._roots(self.ring_numerator, symbolic)

    def _roots(self, polynomial: Any, symbolic: bool | None) -> Any:
        if symbolic is None:
            symbolic = self.is_symbolic
        if not symbolic:
            numeric = self._numeric()
            target = numeric.ring_denominator if polynomial is self.ring_denominator else numeric.ring_numerator
            return _sections.numeric_roots(_sections._univariate_coefficients(target))
        hints = self.denominator_hints if polynomial is self.ring_denominator else self.numerator_hints
        _lead, found = _sections.polynomial_sections(polynomial, symbolic=True, hints=hints)
        roots: list[Any] = []
        for section in found:
            roots += list(section.roots()) * section.multiplicity
        return tuple(roots)

    def factorize(self, *, symbolic: bool | None = None) -> "_sections.Factorization":
        """Gain and first/second-order sections; see :func:`circuitlab.symbolic.sections.factorize`."""
        return _sections.factorize(self, symbolic=symbolic)

    # ------------------------------------------------------ substitution
    def _symbol(self, key: Any) -> sympy.Symbol:
        if isinstance(key, sympy.Symbol):
            return key
        if not isinstance(key, str):
            raise AnalysisError(f"cannot substitute {key!r}: use a designator or a sympy symbol")
        lowered = key.lower()
        for designator, symbol in self.symbols.items():
            if designator.lower() == lowered or symbol.name.lower() == lowered:
                return symbol
        known = ", ".join(sorted(self.symbols)) or "none (numeric result)"
        raise AnalysisError(f"no symbol for {key!r} in this transfer function (symbols: {known})")

    def substitute(self, values: Mapping[Any, Any] | None = None, /, **kwargs: Any) -> "TransferFunctionResult":
        """A new result with some or all symbols replaced.

        Parameters
        ----------
        values, **kwargs
            Designator (``"R1"``, ``"X1.R2"``, ``"X1.A0"``), symbol name or
            sympy symbol -> number, SPICE text (``"4.7k"``) or sympy
            expression.  With no arguments every symbol takes its netlist
            value (a numeric result).

        Examples
        --------
        >>> from circuitlab.netlist.circuit import Circuit
        >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
        >>> h = transfer_function(rc, node="out", symbolic=True)
        >>> h.substitute(R1="2k").expression
        1/(2000*C1*s + 1)
        >>> h.substitute().den
        [1.0, 1000.0]
        """
        from circuitlab.values import parse_value

        mapping: dict[sympy.Symbol, Any] = {}
        if values is None and not kwargs:
            mapping = dict(self.nominal)
        for key, value in {**dict(values or {}), **kwargs}.items():
            symbol = self._symbol(key)
            if isinstance(value, str):
                value = exact_rational(parse_value(value), element=str(key))
            elif isinstance(value, sympy.Basic):
                value = value.xreplace({sympy.pi: PI_SYMBOL})
                if value.is_Float:
                    value = exact_rational(float(value), element=str(key))
            elif isinstance(value, (int, float)) or hasattr(value, "__float__"):
                value = exact_rational(value, element=str(key))
            else:
                raise AnalysisError(f"cannot substitute {value!r} for {key}")
            mapping[symbol] = value
        remaining = [g for g in self.generators[1:] if g not in mapping and g is not PI_SYMBOL]
        if PI_SYMBOL in self.generators and not remaining:
            mapping.setdefault(PI_SYMBOL, PI_RATIONAL)
        exact = all(isinstance(v, sympy.Rational) for v in mapping.values())
        numerator_hints: list[Any] = []
        denominator_hints: list[Any] = []
        if exact:
            numerator, denominator, extra = self._evaluate_exact(
                mapping, self.numerator_hints + self.denominator_hints)
            numerator_hints = extra[:len(self.numerator_hints)]
            denominator_hints = extra[len(self.numerator_hints):]
        else:
            numerator, denominator = self._substitute_expressions(mapping)
        numerator, denominator = _drop_generators(numerator, denominator)
        numerator, denominator = _canonical(numerator, denominator)
        ring_symbols = set(denominator.ring.symbols)
        symbols = {k: v for k, v in self.symbols.items() if v in ring_symbols}
        nominal = {k: v for k, v in self.nominal.items() if k in ring_symbols}
        gains = tuple(pair for pair in self.opamp_gains if pair[0] in ring_symbols or pair[1] in ring_symbols)
        return TransferFunctionResult(numerator, denominator, self.node, self.reference, self.source,
                                      symbols, nominal, gains, self.ideal_opamps, self.title,
                                      _hints(numerator_hints, denominator.ring),
                                      _hints(denominator_hints, denominator.ring), self.notes)

    def _evaluate_exact(self, mapping: Mapping[sympy.Symbol, Any],
                        extra: Sequence[Any] = ()) -> tuple[Any, Any, list[Any]]:
        """Numerator, denominator (and ``extra`` polynomials) with generators set to rationals."""
        ring = self.ring_denominator.ring
        values = {i: QQ(int(mapping[g].p), int(mapping[g].q))
                  for i, g in enumerate(ring.symbols) if g in mapping}
        if not values:
            return self.ring_numerator, self.ring_denominator, list(extra)
        keep = [i for i in range(ring.ngens) if i not in values]
        new_ring = _ring([ring.symbols[i] for i in keep], QQ)
        powers: dict[tuple[int, int], Any] = {}

        def evaluate(polynomial: Any) -> Any:
            terms: dict[tuple[int, ...], Any] = {}
            for monomial, coefficient in polynomial.iterterms():
                coefficient = QQ.convert(coefficient)
                for i, value in values.items():
                    exponent = monomial[i]
                    if exponent:
                        key = (i, exponent)
                        if key not in powers:
                            powers[key] = value**exponent
                        coefficient = coefficient * powers[key]
                reduced = tuple(monomial[i] for i in keep)
                terms[reduced] = terms.get(reduced, QQ.zero) + coefficient
            return _rebuild(new_ring, {k: v for k, v in terms.items() if v})

        return (evaluate(self.ring_numerator), evaluate(self.ring_denominator),
                [evaluate(p) for p in extra if p.ring == ring])

    def _substitute_expressions(self, mapping: Mapping[sympy.Symbol, Any]) -> tuple[Any, Any]:
        numerator = self.ring_numerator.as_expr().xreplace(mapping)
        denominator = self.ring_denominator.as_expr().xreplace(mapping)
        return _polynomials_of(numerator / denominator, self.generators)

    # ------------------------------------------------------------- limits
    def limit_ideal(self) -> "TransferFunctionResult":
        """The limit of every finite-gain op-amp becoming ideal (``A0, GBW -> oo``).

        Each op-amp's row is ``V(out) (2 pi GBW + s A0) = 2 pi GBW A0 (V+ - V-)``,
        so the determinants are affine in that row and their leading part in
        ``A0 GBW`` is the nullor determinant: the limit is the ratio of the
        leading coefficients in every op-amp's ``A0 * GBW``.

        Raises
        ------
        AnalysisError
            If the result has no op-amp gain symbols (numeric or ideal), or if
            the denominator has no leading term (no negative feedback).
        """
        if not self.opamp_gains:
            raise AnalysisError(
                "limit_ideal() needs the op-amp gain symbols of a symbolic result with finite-gain "
                "library op-amps (use symbolic=True; or ask for ideal_opamps=True directly)")
        ring = self.ring_denominator.ring
        position = {g: i for i, g in enumerate(ring.symbols)}
        pairs = [tuple(position[g] for g in pair if g in position) for pair in self.opamp_gains]
        numerator, denominator = self.ring_numerator, self.ring_denominator
        for indices in pairs:
            if not indices:
                continue

            def weight(monomial: tuple[int, ...], indices: tuple[int, ...] = indices) -> int:
                return sum(monomial[i] for i in indices)

            top = max(weight(m) for m in denominator.itermonoms())
            if numerator and max(weight(m) for m in numerator.itermonoms()) > top:
                raise AnalysisError("the ideal op-amp limit is infinite (no negative feedback)")
            denominator = _rebuild(ring, {m: c for m, c in denominator.iterterms() if weight(m) == top})
            numerator = _rebuild(ring, {m: c for m, c in numerator.iterterms() if weight(m) == top})
        numerator, denominator = _canonical(numerator, denominator)
        numerator, denominator = _drop_generators(numerator, denominator)
        numerator, denominator = _canonical(numerator, denominator)
        gains = {g for pair in self.opamp_gains for g in pair}
        symbols = {k: v for k, v in self.symbols.items() if v not in gains}
        nominal = {k: v for k, v in self.nominal.items() if k not in gains}
        if PI_SYMBOL in denominator.ring.symbols:  # pragma: no cover - pi cancels with the gains
            numerator, denominator, _ = TransferFunctionResult(
                numerator, denominator, self.node)._evaluate_exact({PI_SYMBOL: PI_RATIONAL})
            numerator, denominator = _canonical(*_drop_generators(numerator, denominator))
        return TransferFunctionResult(numerator, denominator, self.node, self.reference, self.source,
                                      symbols, nominal, (), True, self.title, notes=self.notes)

    # ------------------------------------------------------------ exports
    def to_control(self) -> Any:
        """The numeric transfer function as a :class:`control.TransferFunction`."""
        if self.is_symbolic:
            raise AnalysisError("a symbolic transfer function: call .substitute() (netlist values) "
                                "or .substitute(values) before .to_control()")
        import control

        return control.tf(self.num, self.den)

    @cached_property
    def _texts(self) -> tuple[str, str]:
        return polynomial_text(self.ring_numerator), polynomial_text(self.ring_denominator)

    def plot(self, *, frequencies: Any = None, label: str | None = None, **options: Any) -> Any:
        """Bode plot (:func:`circuitlab.figures.bode_figure`, ``options`` passed on); returns the Figure.

        ``frequencies`` in Hz default to 1 Hz - 1 MHz, 50 points per decade;
        a symbolic result is drawn at its netlist values.
        """
        import numpy as np

        from circuitlab.figures import bode_figure

        frequency = np.logspace(0, 6, 301) if frequencies is None else np.asarray(frequencies, float)
        options.setdefault("title", f"{self.output} / {self.source}")
        return bode_figure(frequency, self.evaluate(frequency), label=label, **options)

    def _columns(self) -> dict[str, list[Any]]:
        numeric = self._numeric()
        numerator, denominator = numeric.num, numeric.den
        order = max(len(numerator), len(denominator)) - 1

        def padded(coefficients: list[float]) -> list[float]:
            return [0.0] * (order + 1 - len(coefficients)) + list(coefficients)

        return {"power": list(range(order, -1, -1)), "numerator": padded(numerator),
                "denominator": padded(denominator)}

    def to_csv(self, path: str | os.PathLike[str] | None = None, *,
               inputs: Sequence[str | os.PathLike[str]] = ()) -> str:
        """CSV ``power,numerator,denominator`` of ``s**power`` (netlist values); atomic, never onto ``inputs``."""
        return write_csv(exact_csv_text(self._columns()), path, inputs)

    def to_dataframe(self) -> Any:
        """The :meth:`to_csv` table as a pandas DataFrame (needs pandas)."""
        return dataframe(self._columns())

    def numerator_text(self) -> str:
        """The numerator as sympy-parsable text (see :func:`polynomial_text`)."""
        return self._texts[0]

    def denominator_text(self) -> str:
        """The denominator as sympy-parsable text (see :func:`polynomial_text`)."""
        return self._texts[1]

    def expression_text(self) -> str:
        """``(N)/(D)`` as sympy-parsable text in ``s`` and the designator symbols."""
        numerator, denominator = self.numerator_text(), self.denominator_text()
        if self.ring_denominator.is_one:
            return numerator
        if _has_top_level_sum(numerator):
            numerator = f"({numerator})"
        if not (len(self.ring_denominator) == 1 and self.ring_denominator.is_generator) and not (
                _is_group(denominator)):
            denominator = f"({denominator})"
        return f"{numerator}/{denominator}"

    def _description(self) -> str:
        mode = "symbolic" if self.is_symbolic else "numeric"
        if self.ideal_opamps:
            mode += ", ideal op-amps"
        return f"H(s) = {self.output} / {self.source}  [{mode}]"

    def pretty(self) -> str:
        """Human-readable text: the ratio, its numerator and denominator, and numeric poles."""
        lines = [self._description(), "  H(s) = N(s) / D(s)",
                 f"  N(s) = {self.numerator_text()}", f"  D(s) = {self.denominator_text()}"]
        lines += [f"  note: {note}" for note in self.notes]
        if self.is_symbolic:
            names = ", ".join(symbol.name for symbol in self.generators[1:])
            lines.append(f"  symbols: {names}")
            return "\n".join(lines)
        from circuitlab.values import format_engineering

        for section in _sections.denominator_sections(self):
            if section.order == 1:
                lines.append(f"  real pole: f = {format_engineering(section.f0, 'Hz')}")
            else:
                lines.append(f"  pole pair: f0 = {format_engineering(section.f0, 'Hz')}, "
                             f"zeta = {section.zeta:.4g}, Q = {section.Q:.4g}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict of the result (non-finite numbers as None).

        Keys: ``expression``, ``numerator``, ``denominator`` (Python-syntax text in
        ``s`` and the element symbols); ``symbols``, the list of every name that
        text may contain (``"s"`` first, :attr:`symbol_names`); ``designators``,
        designator -> symbol name (``"X1.R2": "X1_R2"``); ``notes`` (e.g. the
        linearization of diodes); and for a numeric result ``num`` / ``den``
        (descending powers of ``s``), ``poles`` and ``zeros`` as ``[re, im]``
        pairs in rad/s.  Parse the text with every name of ``symbols`` bound:
        ``sympy.parse_expr(expression, local_dict={n: sympy.Symbol(n) for n in
        symbols})`` (plain ``sympy.sympify`` reads ``E``, ``I``, ``S``, ``re``...
        as sympy's constants and functions).
        """
        data: dict[str, Any] = {
            "expression": self.expression_text(),
            "numerator": self.numerator_text(),
            "denominator": self.denominator_text(),
            "output": self.output,
            "node": self.node,
            "reference": self.reference,
            "source": self.source,
            "symbolic": self.is_symbolic,
            "ideal_opamps": self.ideal_opamps,
            "order": self.order,
            "symbols": self.symbol_names,
            "designators": {designator: symbol.name for designator, symbol in self.symbols.items()},
            "notes": list(self.notes),
        }
        if not self.is_symbolic:
            data["num"] = self.num
            data["den"] = self.den
            data["poles"] = [[float(z.real), float(z.imag)] for z in self.poles()]
            if self.ring_numerator:
                data["zeros"] = [[float(z.real), float(z.imag)] for z in self.zeros()]
            else:
                data["zeros"] = []
        return json_safe(data)

    def __str__(self) -> str:
        return self.expression_text()


def _ground_expression(value: Any) -> Any:
    if hasattr(value, "as_expr"):
        return _to_expression(value)
    return QQ.to_sympy(value) if not isinstance(value, int) else sympy.Integer(value)


def _polynomials_of(expression: Any, generators: Sequence[sympy.Symbol]) -> tuple[Any, Any]:
    """Numerator and denominator ring polynomials of a rational sympy expression in ``s``."""
    expression = as_sympy(expression, what="expression").xreplace({sympy.pi: PI_SYMBOL})
    numerator, denominator = sympy.fraction(sympy.together(expression))
    free = (numerator.free_symbols | denominator.free_symbols) - {LAPLACE}
    ordered = [g for g in generators[1:] if g in free]
    ordered += sorted(free - set(ordered), key=lambda x: x.name)
    ring = _ring([LAPLACE] + ordered, QQ)
    try:
        return ring.from_expr(sympy.expand(numerator)), ring.from_expr(sympy.expand(denominator))
    except (ValueError, sympy.polys.polyerrors.PolynomialError) as error:
        raise AnalysisError(f"the substituted transfer function is not rational in s: {error}") from None


# ------------------------------------------------------------------ analysis
def _flatten(circuit: Circuit | FlatCircuit) -> FlatCircuit:
    if isinstance(circuit, FlatCircuit):
        if circuit.domain != "numeric":
            raise AnalysisError("transfer_function takes a circuit flattened in the numeric domain")
        return circuit
    if not isinstance(circuit, Circuit):
        raise AnalysisError(f"transfer_function needs a Circuit, not {type(circuit).__name__}")
    return circuit.flatten()


def _choose_source(flat: FlatCircuit, source: str | None) -> str:
    if source is not None:
        for flat_element in flat.sources:
            if flat_element.path.lower() == source.lower():
                return flat_element.path
        names = ", ".join(f.path for f in flat.sources) or "none"
        raise AnalysisError(f"no independent source named {source!r} (sources: {names})",
                            source=flat.circuit.source)
    exciting = [f.path for f in flat.sources if _nonzero(f.values.get("ac_magnitude"))]
    if len(exciting) == 1:
        return exciting[0]
    if not exciting:
        raise AnalysisError("the circuit has no AC source: give a source an 'ac 1' value or name "
                            "one with source= (--source)", source=flat.circuit.source)
    raise AnalysisError(f"several AC sources ({', '.join(exciting)}): name one with source= (--source)",
                        source=flat.circuit.source)


def _nonzero(value: Any) -> bool:
    try:
        return value is not None and float(value) != 0.0
    except (TypeError, ValueError):
        return True


def transfer_function(
    circuit: Circuit | FlatCircuit,
    *,
    node: str,
    reference: str | None = None,
    source: str | None = None,
    symbolic: bool = False,
    ideal_opamps: bool = False,
    limits: DeterminantLimits = DEFAULT_LIMITS,
) -> TransferFunctionResult:
    """Transfer function from one independent source to ``V(node) - V(reference)``.

    Parameters
    ----------
    circuit
        A circuit (or one flattened in the numeric domain).  Nonlinear
        elements (diodes) are linearized at the DC operating point in numeric
        mode, as :func:`circuitlab.analysis.ac.ac_analysis` does (see
        :attr:`TransferFunctionResult.notes`); symbolic mode refuses them.
    node, reference
        Output node and optional reference node (default ground).
    source
        The exciting source; default the netlist's only source with an AC value.
        The result is per unit of the source (its AC magnitude is not included).
    symbolic
        Every element value is its own symbol named after its designator
        (``X1.R2`` -> ``X1_R2``; library op-amps ``A0_X1``, ``GBW_X1``).
        Otherwise the netlist values are used as exact rationals.
    ideal_opamps
        Stamp every library op-amp as a nullor (the limit of
        :meth:`TransferFunctionResult.limit_ideal`).  Op-amps written as
        subcircuits in the netlist keep their own model.
    limits
        Size limits of the symbolic determinant
        (:class:`~circuitlab.symbolic.determinant.DeterminantLimits`).

    Raises
    ------
    AnalysisError
        No or several AC sources (naming the file), a nonlinear element in
        symbolic mode (naming file, line and element), two elements whose
        symbol names coincide, a singular circuit, or a determinant beyond
        ``limits``.
    TopologyError
        Unknown nodes and the topology errors of flattening.

    Examples
    --------
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> transfer_function(rc, node="out", symbolic=True).expression
    1/(C1*R1*s + 1)
    >>> transfer_function(rc, node="out").den
    [1.0, 1000.0]
    """
    flat = _flatten(circuit)
    source_name = _choose_source(flat, source)
    if ideal_opamps and not any(registry.is_opamp(f.element) for f in flat.elements):
        warnings.warn("ideal_opamps=True but the circuit has no library op-amp (OPAMP_IDEAL, "
                      "OPAMP_1POLE, TL074); op-amps written as subcircuits keep their model",
                      UserWarning, stacklevel=2)
    linearization, notes = _small_signal(flat, symbolic=symbolic, ideal_opamps=ideal_opamps)
    values = element_values(flat, symbolic=symbolic, ideal_opamps=ideal_opamps,
                            linearization=linearization)
    mna = build_mna(flat, values)
    selector = mna.selector(node, reference)
    excitation = mna.excitation(source_name)
    numerator_factors, denominator_factors = transfer_factors(
        mna.entries, mna.size, excitation, selector, mna.ring, limits=limits)
    numerator_factors, denominator_factors = _factor_resistances(
        mna.generators, numerator_factors, denominator_factors, values.conductances)
    numerator_factors, denominator_factors = _cancel_common_factors(numerator_factors,
                                                                    denominator_factors)
    numerator = _product(numerator_factors)
    denominator = _product(denominator_factors)
    numerator, denominator = _drop_generators(numerator, denominator)
    numerator, denominator = _canonical(numerator, denominator)
    return TransferFunctionResult(
        numerator, denominator, node, reference, source_name, dict(values.symbols),
        dict(values.nominal), values.opamp_gains, ideal_opamps, flat.circuit.title,
        _hints(numerator_factors, denominator.ring), _hints(denominator_factors, denominator.ring),
        notes,
    )


def _small_signal(flat: FlatCircuit, *, symbolic: bool,
                  ideal_opamps: bool) -> tuple[dict[str, dict[str, float]] | None, tuple[str, ...]]:
    """Small-signal values of the nonlinear elements at the DC operating point, as AC takes them.

    ``(None, ())`` for a linear circuit.  A symbolic request on a nonlinear
    circuit is left to :func:`element_values`, which refuses it with the element's
    file and line.  With ``ideal_opamps`` the operating point is that of the
    circuit with ideal op-amps, as ``ac_analysis(..., ideal_opamps=True)`` solves it.
    """
    if flat.is_linear or symbolic:
        return None, ()
    from dataclasses import replace

    from circuitlab.analysis.small_signal import linearize, linearized_names, nonlinear_elements

    solved = flat
    if ideal_opamps:
        solved = replace(flat, elements=tuple(
            replace(f, element=replace(f.element, level="ideal")) if registry.is_opamp(f.element) else f
            for f in flat.elements))
    # diodes and swing-limited op-amps (a saturated TL074 has the saturated small-signal gain)
    nonlinear = nonlinear_elements(solved)
    if not nonlinear:
        return None, ()
    linearization = linearize(solved)
    names = linearized_names(solved, linearization)
    if not names:  # op-amps in their linear region: their own model, nothing to note
        return linearization, ()
    return linearization, (f"nonlinear element(s) {names} linearized at the DC operating point "
                           "(small-signal values, as the ac analysis does)",)
