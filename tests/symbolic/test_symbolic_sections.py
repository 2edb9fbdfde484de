"""Sections, w0/zeta/Q and poles: thesis eqs. 4.13-4.19 closed forms and the thesis' slip-stage figures."""

from __future__ import annotations

import math
import re

import mpmath
import numpy as np
import pytest
import sympy

from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit
from circuitlab.symbolic.sections import (
    Section,
    factorize,
    numeric_roots,
    second_order_parameters,
)
from circuitlab.symbolic.transfer import LAPLACE as s
from circuitlab.symbolic.transfer import transfer_function

from support import REFERENCE_NGSPICE

SLIP = REFERENCE_NGSPICE / "slip_ac.cir"

# topology of slip_ac.cir (Fig. 4.15 is not in the thesis text; R2 to the op-amp output
# gives eq. 4.19): C2 o1-a, C3 a-b, R2 a-out (to the op-amp output), R3 b-0,
# X2 a unity-gain buffer b-out-out
SALLEN_KEY = """sallen-key high-pass
V1 o1 0 ac 1
C2 o1 a 10n
C3 a b 10n
R2 a out 12k
R3 b 0 47k
X2 b out out OPAMP_IDEAL
"""


def slip_circuit(opamp: str) -> Circuit:
    text = re.sub(r"\.subckt.*?\.ends\n", "", SLIP.read_text(), flags=re.S)
    return Circuit.from_spice(text.replace(" opamp\n", f" {opamp}\n"))


def test_sallen_key_w0_and_zeta_closed_forms() -> None:
    result = transfer_function(Circuit.from_spice(SALLEN_KEY), node="out", symbolic=True)
    R2, R3, C2, C3 = (result.symbols[k] for k in ("R2", "R3", "C2", "C3"))
    factorization = result.factorize()
    (section,) = factorization.second_order()
    assert sympy.simplify(section.w0 - 1 / sympy.sqrt(R2 * R3 * C2 * C3)) == 0
    assert sympy.simplify(section.zeta.subs(C3, C2) - sympy.sqrt(R2 / R3)) == 0
    assert sympy.simplify(section.Q.subs(C3, C2) - sympy.sqrt(R3 / R2) / 2) == 0
    # the same with C3 = C2 substituted before factoring
    equal = result.substitute({"C3": C2}).factorize().second_order()[0]
    assert sympy.simplify(equal.zeta - sympy.sqrt(R2 / R3)) == 0
    # unity gain, double zero at the origin
    assert factorization.gain == 1
    assert [(z.coefficients, z.multiplicity) for z in factorization.numerator] == [((1, 0), 2)]
    assert sympy.cancel(factorization.expression() - result.expression) == 0


def test_slip_stage_ideal_factorizes_into_first_and_second_order_sections() -> None:
    result = transfer_function(slip_circuit("OPAMP_1POLE"), node="out", symbolic=True, ideal_opamps=True)
    x = result.symbols
    factorization = result.factorize()
    (first,) = factorization.first_order()
    (second,) = factorization.second_order()
    assert sympy.simplify(first.f0 - 1 / (2 * sympy.pi * x["R1"] * x["C1"])) == 0
    assert sympy.simplify(second.w0 - 1 / sympy.sqrt(x["R2"] * x["R3"] * x["C2"] * x["C3"])) == 0
    assert sympy.simplify(second.zeta.subs(x["C3"], x["C2"]) - sympy.sqrt(x["R2"] / x["R3"])) == 0
    assert sympy.simplify(factorization.gain - (1 + x["R5"] / x["R4"])) == 0
    assert sympy.cancel(factorization.expression() - result.expression) == 0
    # fc1 = 1061 Hz, f2 = 670.2 Hz, zeta = 0.505 (eqs. 4.17-4.19 at R1 = 15k, R2 = 12k, R3 = 47k,
    # values derived from the thesis' corners with C = 10 nF)
    point = {symbol: result.nominal[symbol] for symbol in result.nominal}
    assert float(first.f0.subs(point)) == pytest.approx(1061, rel=1e-3)
    assert float(second.f0.subs(point)) == pytest.approx(670.2, rel=1e-3)
    assert float(second.zeta.subs(point)) == pytest.approx(0.505, rel=1e-3)
    assert float(factorization.gain.subs(point)) == pytest.approx(1 + 100 / 1.5, rel=1e-12)


@pytest.mark.parametrize("opamp", ["OPAMP_IDEAL", "OPAMP_1POLE"])
def test_slip_stage_numeric_sections(opamp: str) -> None:
    result = transfer_function(slip_circuit(opamp), node="out")
    factorization = factorize(result)
    second = factorization.second_order()
    assert len(second) == 1
    # finite GBW (3 MHz) moves the sections by well under 1e-3
    assert second[0].f0 == pytest.approx(1 / (2 * math.pi * math.sqrt(12e3 * 47e3) * 1e-8), rel=1e-3)
    assert second[0].zeta == pytest.approx(math.sqrt(12 / 47), rel=1e-3)
    corners = sorted(section.f0 for section in factorization.first_order())
    assert corners[0] == pytest.approx(1 / (2 * math.pi * 15e3 * 1e-8), rel=1e-3)
    if opamp == "OPAMP_1POLE":
        # the gain stage closes at GBW / noise gain = 3 MHz / 67.67
        assert corners[1] == pytest.approx(3e6 / (1 + 100 / 1.5), rel=2e-2)


def test_second_order_parameters_numeric_and_symbolic() -> None:
    assert second_order_parameters(2.0, 2.0, 8.0) == pytest.approx((2.0, 0.25, 2.0), rel=1e-15)
    a, b, c = sympy.symbols("a b c", positive=True)
    w0, zeta, q = second_order_parameters(a, b, c)
    assert sympy.simplify(w0**2 - c / a) == 0
    assert sympy.simplify(zeta * q - sympy.Rational(1, 2)) == 0
    with pytest.raises(AnalysisError):
        second_order_parameters(1.0, 0.0, -1.0)


def test_section_roots_and_errors() -> None:
    section = Section((1.0, 2.0, 4.0))
    roots = np.array(section.roots())
    assert np.allclose(roots, [-1 - 1j * math.sqrt(3), -1 + 1j * math.sqrt(3)], rtol=1e-14)
    with pytest.raises(AnalysisError):
        Section((1.0, 3.0)).zeta
    r, c = sympy.symbols("r c", positive=True)
    assert Section((r * c, 1)).roots() == (-1 / (r * c),)


@pytest.mark.parametrize("roots", [
    [-1.0, -1e3, -1e6, -1e9],
    [-2e3 + 3.6e3j, -2e3 - 3.6e3j, -1.9e7, -2.8e5, -6.7e3],
    [0.0, 0.0, -5.0, -1e4 + 1e5j, -1e4 - 1e5j],
])
def test_numeric_roots_of_widely_spread_polynomials(roots: list[complex]) -> None:
    coefficients = np.real(np.poly(roots))
    mpmath.mp.dps = 40
    oracle = np.array([complex(z) for z in mpmath.polyroots(
        [mpmath.mpf(float(c)) for c in coefficients], maxsteps=400, extraprec=400)])
    found = numeric_roots(coefficients)
    assert np.allclose(np.sort_complex(found), np.sort_complex(oracle), rtol=1e-10, atol=1e-12)


def test_symbolic_poles_of_the_rc_and_sallen_key() -> None:
    rc = transfer_function(Circuit.from_spice("rc\nV1 in 0 ac 1\nR1 in out 1k\nC1 out 0 1u\n"),
                           node="out", symbolic=True)
    R1, C1 = rc.symbols["R1"], rc.symbols["C1"]
    assert rc.poles() == (-1 / (R1 * C1),)
    sk = transfer_function(Circuit.from_spice(SALLEN_KEY), node="out", symbolic=True)
    poles = sk.poles()
    point = {symbol: value for symbol, value in sk.nominal.items()}
    numeric = np.sort_complex(np.array([complex(p.subs(point)) for p in poles]))
    assert np.allclose(numeric, np.sort_complex(sk.poles(symbolic=False)), rtol=1e-12)
    assert sk.zeros() == (0, 0)


def test_finite_gain_slip_stage_splits_into_stage_factors() -> None:
    # the block-triangular form gives one factor per buffered stage: the C1-R1 high-pass,
    # the gain stage's closed-loop pole and the Sallen-Key with its buffer (order 3)
    result = transfer_function(slip_circuit("OPAMP_1POLE"), node="out", symbolic=True)
    factorization = result.factorize()
    assert sorted(section.order for section in factorization.denominator) == [1, 1, 3]
    # the product of the sections is the transfer function (exact, at a rational point)
    point = {symbol: value for symbol, value in result.nominal.items()}
    point[s] = sympy.Rational(7, 3) * 10**3 * sympy.I
    value = factorization.expression().xreplace(point)
    assert sympy.simplify(value - result.expression.xreplace(point)) == 0
    (first,) = [x for x in factorization.denominator if x.order == 1 and x.coefficients[1] == 1]
    x = result.symbols
    assert sympy.simplify(first.w0 - 1 / (x["R1"] * x["C1"])) == 0
