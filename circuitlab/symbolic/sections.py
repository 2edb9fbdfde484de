"""First- and second-order sections: poles, zeros, natural frequency, damping, Q.

A polynomial in ``s`` is split into sections

* first order ``a1 s + a0``: corner ``w0 = a0 / a1`` (rad/s);
* second order ``a2 s^2 + a1 s + a0``: ``w0 = sqrt(a0 / a2)``,
  ``zeta = a1 / (2 sqrt(a0 a2))`` and ``Q = 1 / (2 zeta)``;

symbolically by factoring over the integers in all symbols (the slip stage
with ideal op-amps gives ``(R1 C1 s + 1)(R2 R3 C2 C3 s^2 + R2 (C2 + C3) s + 1)``),
numerically from the roots (real roots give first-order sections, conjugate
pairs second-order ones).  A transfer function is written as

    H(s) = gain * prod(numerator sections, monic) / prod(denominator sections, monic)

so ``gain`` is the ratio of the leading coefficients in ``s`` (the
high-frequency gain when numerator and denominator have the same degree).
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import sympy

from circuitlab.data_classes import dataclass
from circuitlab.errors import AnalysisError
from circuitlab.symbolic.mna import LAPLACE, PI_SYMBOL, as_sympy

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np


class Factorable(Protocol):
    """What factoring needs of a :class:`circuitlab.symbolic.transfer.TransferFunctionResult`.

    A protocol, so that this module (which :mod:`circuitlab.symbolic.transfer` imports)
    does not import it back.
    """

    ring_numerator: Any
    ring_denominator: Any
    numerator_hints: Any
    denominator_hints: Any

    @property
    def is_symbolic(self) -> bool: ...

    def substitute(self, *args: Any, **kwargs: Any) -> Any: ...

__all__ = [
    "Section",
    "Factorization",
    "second_order_parameters",
    "first_order_corner",
    "numeric_roots",
    "polynomial_sections",
    "factorize",
    "denominator_sections",
    "numerator_sections",
    "MAX_FACTOR_TERMS",
]

#: largest polynomial (in terms) factored symbolically
MAX_FACTOR_TERMS = 3000


def _is_symbolic(*values: Any) -> bool:
    return any(isinstance(v, sympy.Basic) and v.free_symbols for v in values)


def _sqrt(value: Any) -> Any:
    if isinstance(value, sympy.Basic):
        return sympy.sqrt(value)
    return math.sqrt(value)


def second_order_parameters(a2: Any, a1: Any, a0: Any) -> tuple[Any, Any, Any]:
    """``(w0, zeta, Q)`` of ``a2 s^2 + a1 s + a0``.

    ``w0 = sqrt(a0/a2)`` (rad/s), ``zeta = a1 / (2 sqrt(a0 a2))``,
    ``Q = 1/(2 zeta) = sqrt(a0 a2) / a1``.  Symbolic coefficients give sympy
    expressions, numbers give floats.

    Parameters
    ----------
    a2, a1, a0
        Coefficients of ``s^2``, ``s`` and ``1`` (numbers or sympy
        expressions; ``a2`` in s^2 and ``a1`` in s per unit of ``a0``).  If any
        of them holds a symbol, all three are treated symbolically.

    Returns
    -------
    (w0, zeta, Q)
        Natural angular frequency in rad/s, damping ratio and quality factor
        (floats, or sympy expressions for symbolic coefficients).  A numeric
        ``a1 = 0`` gives ``Q = inf``.

    Raises
    ------
    AnalysisError
        For numeric coefficients with ``a2 = 0`` or ``a0 / a2 <= 0`` (real
        roots of opposite signs: no natural frequency), and for text
        coefficients (never parsed).

    Examples
    --------
    >>> second_order_parameters(1.0, 2.0, 4.0)
    (2.0, 0.5, 1.0)
    >>> R, C = sympy.symbols("R C", positive=True)
    >>> second_order_parameters(R**2 * C**2, 3 * R * C, 1)   # two RC sections, unbuffered
    (1/(C*R), 3/2, 1/3)
    """
    a2, a1, a0 = (as_sympy(v, what="coefficient") for v in (a2, a1, a0))
    if not _is_symbolic(a2, a1, a0):
        a2, a1, a0 = float(a2), float(a1), float(a0)
        if a2 == 0:
            raise AnalysisError("not a second-order polynomial (a2 = 0)")
        if a0 / a2 <= 0:
            raise AnalysisError("a0/a2 <= 0: real roots of opposite signs, no natural frequency")
        w0 = math.sqrt(a0 / a2)
        zeta = a1 / (2 * math.sqrt(a0 * a2)) if a0 * a2 > 0 else math.inf
        q = 1 / (2 * zeta) if zeta else math.inf
        return w0, zeta, q
    w0 = sympy.sqrt(a0 / a2)
    zeta = a1 / (2 * sympy.sqrt(a0 * a2))
    q = sympy.sqrt(a0 * a2) / a1
    return w0, zeta, q


def first_order_corner(a1: Any, a0: Any) -> Any:
    """Corner frequency ``w0 = a0 / a1`` (rad/s) of ``a1 s + a0``.

    Parameters
    ----------
    a1, a0
        Coefficients of ``s`` and ``1`` (numbers or sympy expressions).

    Returns
    -------
    float or sympy.Expr
        ``a0 / a1`` in rad/s (the magnitude of the real root ``-a0/a1``); a
        float for numbers, a sympy expression when either coefficient holds a
        symbol.

    Raises
    ------
    ZeroDivisionError
        For a numeric ``a1 = 0`` (not a first-order polynomial).
    AnalysisError
        For text coefficients (never parsed).

    Examples
    --------
    >>> first_order_corner(1e-3, 1)          # R C = 1 ms
    1000.0
    >>> R, C = sympy.symbols("R C", positive=True)
    >>> first_order_corner(R * C, 1)
    1/(C*R)
    """
    a1, a0 = as_sympy(a1, what="coefficient"), as_sympy(a0, what="coefficient")
    if not _is_symbolic(a1, a0):
        return float(a0) / float(a1)
    return a0 / a1


@dataclass(frozen=True)
class Section:
    """A polynomial factor of ``s`` of a numerator or denominator.

    Attributes
    ----------
    coefficients
        Coefficients in descending powers of ``s`` (sympy expressions or
        floats): ``(a1, a0)`` or ``(a2, a1, a0)``; higher orders are kept
        when a symbolic polynomial does not factor further.
    multiplicity
        How many times the factor occurs.
    """

    coefficients: tuple[Any, ...]
    multiplicity: int = 1

    @property
    def order(self) -> int:
        """Degree in ``s``."""
        return len(self.coefficients) - 1

    @property
    def is_symbolic(self) -> bool:
        """Whether the coefficients hold symbols."""
        return _is_symbolic(*self.coefficients)

    @property
    def w0(self) -> Any:
        """Natural (order 2) or corner (order 1) angular frequency in rad/s."""
        if self.order == 1:
            return first_order_corner(*self.coefficients)
        if self.order == 2:
            return second_order_parameters(*self.coefficients)[0]
        raise AnalysisError(f"w0 of a section of order {self.order} is not defined")

    @property
    def f0(self) -> Any:
        """``w0 / (2 pi)`` in Hz."""
        w0 = self.w0
        return w0 / (2 * sympy.pi) if isinstance(w0, sympy.Basic) else w0 / (2 * math.pi)

    @property
    def zeta(self) -> Any:
        """Damping ratio of a second-order section."""
        self._need_second_order("zeta")
        return second_order_parameters(*self.coefficients)[1]

    @property
    def Q(self) -> Any:  # noqa: N802 - the usual name of the quality factor
        """Quality factor ``1/(2 zeta)`` of a second-order section."""
        self._need_second_order("Q")
        return second_order_parameters(*self.coefficients)[2]

    def _need_second_order(self, what: str) -> None:
        if self.order != 2:
            raise AnalysisError(f"{what} is defined for second-order sections (this one has order {self.order})")

    @property
    def polynomial(self) -> Any:
        """The section as a sympy expression in ``s``."""
        n = self.order
        return sum((as_sympy(c, what="coefficient") * LAPLACE ** (n - k)
                    for k, c in enumerate(self.coefficients)),
                   sympy.Integer(0))

    def roots(self) -> tuple[Any, ...]:
        """Roots of the section (each once; see :attr:`multiplicity`)."""
        if self.is_symbolic:
            if self.order > 2:
                raise AnalysisError(
                    f"a symbolic factor of order {self.order} has no closed-form roots here; "
                    "substitute values first")
            solutions = sympy.roots(sympy.Poly(self.polynomial, LAPLACE))
            listed: list[Any] = []
            for root, count in solutions.items():
                listed += [root] * count
            return tuple(listed)
        return tuple(numeric_roots([float(c) for c in self.coefficients]))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (strings for symbolic values, floats otherwise)."""
        def convert(value: Any) -> Any:
            if isinstance(value, sympy.Basic):
                return str(value) if value.free_symbols else float(value)
            return float(value)

        data: dict[str, Any] = {"order": self.order, "multiplicity": self.multiplicity,
                                "coefficients": [convert(c) for c in self.coefficients]}
        if self.order in (1, 2):
            try:
                data["w0"] = convert(self.w0)
                data["f0"] = convert(self.f0)
            except (AnalysisError, ZeroDivisionError):
                pass
        if self.order == 2:
            try:
                data["zeta"] = convert(self.zeta)
                data["Q"] = convert(self.Q)
            except (AnalysisError, ZeroDivisionError):
                pass
        return data


@dataclass(frozen=True)
class Factorization:
    """``H(s) = gain * prod(numerator) / prod(denominator)`` with monic sections.

    Attributes
    ----------
    gain
        Ratio of the leading coefficients in ``s`` of numerator and denominator.
    numerator, denominator
        The sections (:class:`Section`, coefficients not normalized; they are
        made monic when the product is formed).
    """

    gain: Any
    numerator: tuple[Section, ...]
    denominator: tuple[Section, ...]

    def second_order(self) -> tuple[Section, ...]:
        """The second-order sections of the denominator."""
        return tuple(section for section in self.denominator if section.order == 2)

    def first_order(self) -> tuple[Section, ...]:
        """The first-order sections of the denominator."""
        return tuple(section for section in self.denominator if section.order == 1)

    def expression(self) -> Any:
        """The factored transfer function as a sympy expression."""
        def product(sections: tuple[Section, ...]) -> Any:
            total = sympy.Integer(1)
            for section in sections:
                lead = as_sympy(section.coefficients[0], what="coefficient")
                total *= (section.polynomial / lead) ** section.multiplicity
            return total

        return as_sympy(self.gain, what="gain") * product(self.numerator) / product(self.denominator)


def numeric_roots(coefficients: Sequence[float]) -> "np.ndarray":
    """Roots of a real polynomial (descending powers), robust to widely spread roots.

    Zero roots are counted exactly from trailing zero coefficients; the rest
    come from the companion matrix of the polynomial rescaled to unit
    geometric-mean root magnitude, then two Newton steps on the rescaled
    polynomial.  Sorted by magnitude, then imaginary part.

    Parameters
    ----------
    coefficients
        Real coefficients in descending powers of ``s``; leading zeros are
        dropped.

    Returns
    -------
    numpy.ndarray
        Complex roots, one per degree (repeated roots repeated).  Nearly real
        roots (``|im| <= 1e-10 |z|``) are returned as real and conjugate
        pairs as exact conjugates.

    Raises
    ------
    AnalysisError
        For the zero polynomial.

    Examples
    --------
    >>> numeric_roots([1, 3, 2])               # (s + 1)(s + 2)
    array([-1.+0.j, -2.+0.j])
    >>> numeric_roots([1, 0, 1, 0])            # s (s^2 + 1)
    array([0.+0.j, 0.-1.j, 0.+1.j])
    """
    import numpy as np

    values = [float(c) for c in coefficients]
    while values and values[0] == 0:
        values.pop(0)
    if not values:
        raise AnalysisError("the zero polynomial has no roots")
    zeros_at_origin = 0
    while len(values) > 1 and values[-1] == 0:
        values.pop()
        zeros_at_origin += 1
    degree = len(values) - 1
    roots: list[complex] = [0j] * zeros_at_origin
    if degree > 0:
        scale = abs(values[-1] / values[0]) ** (1.0 / degree)
        if not (scale > 0 and math.isfinite(scale)):
            scale = 1.0
        scaled = [c * scale ** (degree - k) for k, c in enumerate(values)]
        lead = scaled[0]
        scaled = [c / lead for c in scaled]
        found = np.roots(scaled)
        derivative = [c * (degree - k) for k, c in enumerate(scaled[:-1])]
        polished = []
        for z in found:
            z = complex(z)
            for _ in range(2):
                p = _horner(scaled, z)
                dp = _horner(derivative, z)
                if dp == 0:
                    break
                step = p / dp
                # polish only: a large Newton step means a nearby root attracts z, so keep the eigenvalue
                if not cmath.isfinite(step) or abs(step) > 1e-3 * max(abs(z), 1e-300):
                    break
                z -= step
            polished.append(z * scale)
        roots += _conjugate_symmetric(polished)
    result = np.array(roots, dtype=complex)
    order = np.lexsort((result.imag, np.abs(result)))
    return result[order]


def _horner(coefficients: Sequence[float], z: complex) -> complex:
    total = 0j
    for c in coefficients:
        total = total * z + c
    return total


def _conjugate_symmetric(roots: list[complex]) -> list[complex]:
    """Make nearly real roots real and pair the others as exact conjugates."""
    cleaned: list[complex] = []
    pending = list(roots)
    while pending:
        z = pending.pop(0)
        if abs(z.imag) <= 1e-10 * abs(z):
            cleaned.append(complex(z.real, 0.0))
            continue
        partner = min(range(len(pending)), key=lambda i: abs(pending[i] - z.conjugate()),
                      default=None)
        if partner is not None and abs(pending[partner] - z.conjugate()) <= 1e-6 * abs(z):
            other = pending.pop(partner)
            mean = (z + other.conjugate()) / 2
            cleaned += [mean, mean.conjugate()]
        else:
            cleaned.append(z)
    return cleaned


def _sections_from_roots(roots: "np.ndarray") -> tuple[Section, ...]:
    sections: list[Section] = []
    origin = sum(1 for z in roots if z == 0)
    if origin:
        sections.append(Section((1.0, 0.0), origin))
    used = [False] * len(roots)
    for i, z in enumerate(roots):
        if used[i] or z == 0:
            continue
        used[i] = True
        if z.imag == 0:
            sections.append(Section((1.0, -z.real)))
            continue
        for j in range(i + 1, len(roots)):
            if not used[j] and roots[j] == z.conjugate():
                used[j] = True
                break
        sections.append(Section((1.0, -2 * z.real, abs(z) ** 2)))
    return tuple(sections)


def _split(polynomial: Any, hints: Sequence[Any]) -> list[Any]:
    """Pieces of ``polynomial`` whose product is it, splitting off the hints that divide it exactly."""
    pieces: list[Any] = []
    rest = polynomial
    for hint in hints:
        if hint.ring != rest.ring or hint.is_ground or rest.degree(0) < hint.degree(0):
            continue
        quotient, remainder = rest.div(hint)
        if not remainder:
            pieces.append(hint)
            rest = quotient
    if not rest.is_ground:
        pieces.append(rest)
    return pieces


def polynomial_sections(polynomial: Any, *, symbolic: bool | None = None,
                        hints: Sequence[Any] = ()) -> tuple[Any, tuple[Section, ...]]:
    """Split a ring polynomial in ``s`` (generator 0) into sections.

    Parameters
    ----------
    polynomial
        A :class:`sympy.polys.rings.PolyElement` whose first generator is ``s``
        (as held by a transfer-function result).
    symbolic
        Factor symbolically (default: when the ring has generators besides ``s``).
    hints
        Known factors (same ring); those that divide exactly are split off
        before the (costly) multivariate factoring of what remains.

    Returns
    -------
    (leading coefficient, sections)
        The leading coefficient in ``s`` (sympy expression or float) and the
        sections.

    Raises
    ------
    AnalysisError
        When the polynomial is too large to factor symbolically
        (:data:`MAX_FACTOR_TERMS`).
    """
    ring = polynomial.ring
    if symbolic is None:
        symbolic = ring.ngens > 1
    if not polynomial:
        raise AnalysisError("the zero polynomial has no sections")
    if not symbolic:
        if ring.ngens > 1:
            raise AnalysisError("numeric sections need numeric coefficients: substitute values first")
        coefficients = _univariate_coefficients(polynomial)
        roots = numeric_roots(coefficients)
        return float(coefficients[0]), _sections_from_roots(roots)
    factors = []
    for piece in _split(polynomial, hints):
        if piece.degree(0) <= 0:
            continue
        if len(piece) > MAX_FACTOR_TERMS:
            raise AnalysisError(
                f"a polynomial factor has {len(piece):,} terms, above the limit of "
                f"{MAX_FACTOR_TERMS:,} for symbolic factoring; substitute values for some symbols")
        factors += piece.factor_list()[1]
    sections: list[Section] = []
    for factor, multiplicity in factors:
        degree = factor.degree(0)
        if degree <= 0:
            continue
        coefficients = _coefficients_in_s(factor)
        if _is_negative_lead(coefficients[0]):
            coefficients = tuple(-c for c in coefficients)
        sections.append(Section(tuple(_to_expression(c) for c in coefficients), multiplicity))
    merged: dict[tuple[Any, ...], int] = {}
    for section in sections:
        merged[section.coefficients] = merged.get(section.coefficients, 0) + section.multiplicity
    sections = [Section(coefficients, count) for coefficients, count in merged.items()]
    sections.sort(key=lambda section: section.order)
    lead = _to_expression(_coefficients_in_s(polynomial)[0])
    return lead, tuple(sections)


def _is_negative_lead(polynomial: Any) -> bool:
    return bool(polynomial) and polynomial.LC < 0


def _univariate_coefficients(polynomial: Any) -> list[Any]:
    if not polynomial:
        return [polynomial.ring.domain.zero]
    degree = polynomial.degree(0)
    coefficients = [0] * (degree + 1)
    for (exponent, *_rest), value in polynomial.terms():
        coefficients[degree - exponent] = value
    return coefficients


def _coefficients_in_s(polynomial: Any) -> tuple[Any, ...]:
    """Coefficients (ring elements without ``s``) in descending powers of ``s``."""
    ring = polynomial.ring
    if not polynomial:
        return (ring.zero,)
    degree = polynomial.degree(0)
    groups: list[dict[tuple[int, ...], Any]] = [{} for _ in range(degree + 1)]
    for monomial, value in polynomial.terms():
        groups[degree - monomial[0]][(0,) + monomial[1:]] = value
    return tuple(ring.from_dict(group) if group else ring.zero for group in groups)


def _to_expression(polynomial: Any) -> Any:
    expression = polynomial.as_expr()
    if PI_SYMBOL in expression.free_symbols:
        expression = expression.xreplace({PI_SYMBOL: sympy.pi})
    return expression


def factorize(result: Factorable, *, symbolic: bool | None = None) -> Factorization:
    """Factor a transfer function into sections.

    Parameters
    ----------
    result
        A transfer-function result.
    symbolic
        Factor symbolically (default: when the result is symbolic); with
        ``False`` a symbolic result is evaluated at its netlist values first.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.symbolic.transfer import transfer_function
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> f = factorize(transfer_function(rc, node="out", symbolic=True))
    >>> f.denominator[0].w0
    1/(C1*R1)
    """
    if symbolic is None:
        symbolic = result.is_symbolic
    if not symbolic and result.is_symbolic:
        result = result.substitute()
    lead_n, numerator = polynomial_sections(result.ring_numerator, symbolic=symbolic,
                                            hints=result.numerator_hints)
    lead_d, denominator = polynomial_sections(result.ring_denominator, symbolic=symbolic,
                                              hints=result.denominator_hints)
    if symbolic:
        gain = sympy.cancel(as_sympy(lead_n, what="leading coefficient") / lead_d)
    else:
        gain = lead_n / lead_d
    return Factorization(gain, numerator, denominator)


def _sections_of(result: Factorable, side: str, symbolic: bool | None) -> tuple[Section, ...]:
    if symbolic is None:
        symbolic = result.is_symbolic
    if not symbolic and result.is_symbolic:
        result = result.substitute()
    polynomial = result.ring_denominator if side == "denominator" else result.ring_numerator
    hints = result.denominator_hints if side == "denominator" else result.numerator_hints
    return polynomial_sections(polynomial, symbolic=symbolic, hints=hints)[1]


def denominator_sections(result: Factorable, *, symbolic: bool | None = None) -> tuple[Section, ...]:
    """Sections of the denominator (the poles) of ``result``; see :func:`factorize`.

    Parameters
    ----------
    result
        A :class:`~circuitlab.symbolic.transfer.TransferFunctionResult`.
    symbolic
        Factor symbolically over the element symbols (default: when the result
        is symbolic); with ``False`` a symbolic result is evaluated at its
        netlist values and the sections come from the numeric roots.

    Returns
    -------
    tuple of Section
        The factors in ``s`` of the denominator, lowest order first (the
        leading coefficient in ``s`` is not included; see :func:`factorize`).

    Raises
    ------
    AnalysisError
        When a symbolic factor is larger than :data:`MAX_FACTOR_TERMS`.

    Examples
    --------
    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.symbolic.transfer import transfer_function
    >>> rc = Circuit.from_spice("rc\\nV1 in 0 ac 1\\nR1 in out 1k\\nC1 out 0 1u\\n")
    >>> h = transfer_function(rc, node="out", symbolic=True)
    >>> denominator_sections(h)
    (Section(coefficients=(C1*R1, 1), multiplicity=1),)
    >>> denominator_sections(h, symbolic=False)[0].w0     # 1/(R1 C1) in rad/s
    1000.0
    """
    return _sections_of(result, "denominator", symbolic)


def numerator_sections(result: Factorable, *, symbolic: bool | None = None) -> tuple[Section, ...]:
    """Sections of the numerator (the zeros) of ``result``; see :func:`factorize`.

    Parameters
    ----------
    result
        A :class:`~circuitlab.symbolic.transfer.TransferFunctionResult`.
    symbolic
        Factor symbolically over the element symbols (default: when the result
        is symbolic); with ``False`` a symbolic result is evaluated at its
        netlist values and the sections come from the numeric roots.

    Returns
    -------
    tuple of Section
        The factors in ``s`` of the numerator, lowest order first; empty when
        the numerator does not depend on ``s`` (no finite zeros).

    Raises
    ------
    AnalysisError
        When a symbolic factor is larger than :data:`MAX_FACTOR_TERMS`.

    Examples
    --------
    The RC high-pass ``s R1 C1 / (s R1 C1 + 1)`` has a zero at ``s = 0``:

    >>> from circuitlab.netlist.circuit import Circuit
    >>> from circuitlab.symbolic.transfer import transfer_function
    >>> hp = Circuit.from_spice("hp\\nV1 in 0 ac 1\\nC1 in out 1u\\nR1 out 0 1k\\n")
    >>> numerator_sections(transfer_function(hp, node="out", symbolic=True))
    (Section(coefficients=(1, 0), multiplicity=1),)
    """
    return _sections_of(result, "numerator", symbolic)
