"""Normalized sensitivities against closed forms and against finite differences of numeric analyses.

Finite differences perturb the netlist value (``Circuit.with_values``) and
re-run independent numeric code: ``ac_analysis`` (float MNA) for ``H`` and
``|H|``, high-precision roots (mpmath) of the numeric transfer function for
poles, ``w0`` and ``zeta``.
"""

from __future__ import annotations

import math
import re

import mpmath
import numpy as np
import pytest
import sympy

from circuitlab.analysis.ac import ac_analysis
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit
from circuitlab.symbolic.sensitivity import (
    OMEGA,
    normalized_sensitivity,
    sensitivities,
    sensitivity,
)
from circuitlab.symbolic.transfer import transfer_function

from support import REFERENCE_NGSPICE

SLIP = REFERENCE_NGSPICE / "slip_ac.cir"
SALLEN_KEY = """sallen-key high-pass
V1 o1 0 ac 1
C2 o1 a 10n
C3 a b 10n
R2 a out 12k
R3 b 0 47k
X2 b out out OPAMP_IDEAL
"""
STEP = 1e-4


def slip_circuit() -> Circuit:
    text = re.sub(r"\.subckt.*?\.ends\n", "", SLIP.read_text(), flags=re.S)
    return Circuit.from_spice(text.replace(" opamp\n", " OPAMP_1POLE\n"))


def _nominal(circuit: Circuit, designator: str) -> float:
    return float(circuit.element(designator).value.evaluate())


def _perturbed(circuit: Circuit, designator: str, factor: float) -> Circuit:
    return circuit.with_values({designator: _nominal(circuit, designator) * factor})


def _central(function, circuit: Circuit, designator: str) -> complex:
    """d ln y / d ln x by a fourth-order central difference in ln x."""
    values = {k: function(_perturbed(circuit, designator, math.exp(k * STEP))) for k in (-2, -1, 1, 2)}
    logs = {k: np.log(v) for k, v in values.items()}
    return (-logs[2] + 8 * logs[1] - 8 * logs[-1] + logs[-2]) / (12 * STEP)


def _upper_pole(circuit: Circuit, near: complex) -> complex:
    result = transfer_function(circuit, node="out")
    mpmath.mp.dps = 40
    exact = [mpmath.mpf(c.p) / c.q for c in result.denominator.all_coeffs()]
    roots = [complex(z) for z in mpmath.polyroots(exact, maxsteps=200, extraprec=300)]
    return min(roots, key=lambda z: abs(z - near))


# ----------------------------------------------------------- closed forms
def test_sallen_key_closed_form_sensitivities() -> None:
    result = transfer_function(Circuit.from_spice(SALLEN_KEY), node="out", symbolic=True)
    C2, C3 = result.symbols["C2"], result.symbols["C3"]
    expected = {("w0", "R2"): -sympy.Rational(1, 2), ("w0", "C3"): -sympy.Rational(1, 2),
                ("zeta", "R2"): sympy.Rational(1, 2), ("zeta", "R3"): -sympy.Rational(1, 2),
                ("Q", "R2"): -sympy.Rational(1, 2)}
    for (quantity, parameter), value in expected.items():
        item = sensitivity(result, parameter, quantity)
        assert sympy.simplify(item.expression - value) == 0
        assert item.value == pytest.approx(float(value), rel=1e-12)
    # zeta's capacitor sensitivities vanish for equal capacitors
    zeta_c2 = sensitivity(result, "C2", "zeta").expression
    assert sympy.simplify(zeta_c2 - (C2 - C3) / (2 * (C2 + C3))) == 0
    assert sensitivity(result, "C2", "zeta").value == pytest.approx(0.0, abs=1e-15)


def test_rc_closed_forms() -> None:
    result = transfer_function(Circuit.from_spice("rc\nV1 in 0 ac 1\nR1 in out 1k\nC1 out 0 1u\n"),
                               node="out", symbolic=True)
    R1, C1 = result.symbols["R1"], result.symbols["C1"]
    s = sympy.Symbol("s")
    assert sympy.cancel(sensitivity(result, "R1", "H").expression + R1 * C1 * s / (R1 * C1 * s + 1)) == 0
    magnitude = sensitivity(result, "C1", "magnitude", frequency=1000.0)
    omega_rc_squared = (OMEGA * R1 * C1) ** 2
    assert sympy.cancel(magnitude.expression + omega_rc_squared / (1 + omega_rc_squared)) == 0
    x = (2 * math.pi * 1000.0 * 1e-3) ** 2
    assert magnitude.value == pytest.approx(-x / (1 + x), rel=1e-12)
    assert sensitivity(result, "R1", "pole", pole=0).value == pytest.approx(-1.0, rel=1e-12)
    assert normalized_sensitivity(1 / (2 * sympy.pi * R1 * C1), R1) == -1


# -------------------------------------------------------- finite differences
@pytest.mark.parametrize("parameter", ["R1", "R4", "R5", "C2", "R2", "R3"])
def test_magnitude_and_h_sensitivities_match_finite_differences(parameter: str) -> None:
    circuit = slip_circuit()
    result = transfer_function(circuit, node="out", symbolic=True)
    for frequency in (300.0, 2e3, 4e4):
        def response(c: Circuit) -> complex:
            return complex(ac_analysis(c, node="out", frequencies=[frequency]).response[0])

        numeric = _central(response, circuit, parameter)
        magnitude = sensitivity(result, parameter, "magnitude", frequency=frequency, symbolic=False)
        h = sensitivity(result, parameter, "H", frequency=frequency, symbolic=False)
        assert magnitude.value == pytest.approx(numeric.real, rel=1e-6, abs=1e-9)
        assert h.value == pytest.approx(numeric, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("parameter", ["R2", "R3", "C2", "C3", "R5"])
def test_w0_zeta_q_and_pole_sensitivities_match_finite_differences(parameter: str) -> None:
    circuit = slip_circuit()
    result = transfer_function(circuit, node="out", symbolic=True)
    nominal_pole = _upper_pole(circuit, -2126.74 + 3633.13j)

    def pole(c: Circuit) -> complex:
        return _upper_pole(c, nominal_pole)

    log_pole = _central(pole, circuit, parameter)
    theta = np.angle(nominal_pole)
    zeta = -math.cos(theta)
    expected = {"w0": log_pole.real, "zeta": math.sin(theta) * log_pole.imag / zeta}
    expected["Q"] = -expected["zeta"]
    for quantity, value in expected.items():
        item = sensitivity(result, parameter, quantity, symbolic=False)
        assert item.value == pytest.approx(value, rel=1e-6, abs=1e-9), quantity
    pole_item = sensitivity(result, parameter, "pole", pole=nominal_pole)
    assert pole_item.value == pytest.approx(log_pole, rel=1e-6, abs=1e-9)


def test_symbolic_and_numeric_paths_agree_on_the_ideal_slip_stage() -> None:
    result = transfer_function(slip_circuit(), node="out", symbolic=True, ideal_opamps=True)
    for parameter in ("R2", "R3", "C2", "C3", "R1"):
        for quantity in ("w0", "zeta"):
            symbolic = sensitivity(result, parameter, quantity)
            numeric = sensitivity(result, parameter, quantity, symbolic=False)
            assert symbolic.expression is not None
            assert symbolic.value == pytest.approx(numeric.value, rel=1e-9, abs=1e-12)
    # eq. 4.19 closed form at the derived values (equal capacitors): S_R2^zeta = 1/2, S_C2^zeta = 0
    assert sensitivity(result, "R2", "zeta").value == pytest.approx(0.5, rel=1e-12)
    assert sensitivity(result, "C2", "zeta").value == pytest.approx(0.0, abs=1e-12)


def test_sensitivity_table_and_values_override() -> None:
    result = transfer_function(Circuit.from_spice(SALLEN_KEY), node="out", symbolic=True)
    table = sensitivities(result, "zeta", values={"C3": "22n"}, symbolic=False)
    assert set(table) == {"R2", "R3", "C2", "C3"}
    c2, c3 = 10e-9, 22e-9
    assert table["C2"].value == pytest.approx((c2 - c3) / (2 * (c2 + c3)), rel=1e-9)
    with pytest.raises(TypeError):
        sensitivities(result, "zeta", frequncy=1.0)


def test_sensitivity_errors() -> None:
    circuit = Circuit.from_spice(SALLEN_KEY)
    with pytest.raises(AnalysisError, match="symbolic"):
        sensitivity(transfer_function(circuit, node="out"), "R2", "w0")
    result = transfer_function(circuit, node="out", symbolic=True)
    with pytest.raises(AnalysisError, match="frequency"):
        sensitivity(result, "R2", "magnitude")
    with pytest.raises(AnalysisError, match="unknown sensitivity quantity"):
        sensitivity(result, "R2", "phase")
    with pytest.raises(AnalysisError, match="no symbol"):
        sensitivity(result, "R9", "w0")
