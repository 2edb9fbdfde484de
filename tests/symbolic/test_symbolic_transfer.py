"""Symbolic transfer functions: closed forms, numeric MNA cross-checks, ideal limits, errors.

Oracles: closed-form network functions (exact sympy), the numeric float MNA of
``circuitlab.analysis.ac`` (LU solve per frequency), scipy's generalized
eigenvalues (``transfer_function_zpk``) for poles and zeros, and sympy.limit.
"""

from __future__ import annotations

import json
import re

import mpmath
import numpy as np
import pytest
import sympy

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.linear import transfer_function_zpk
from circuitlab.errors import AnalysisError, TopologyError
from circuitlab.netlist.circuit import Circuit
from circuitlab.symbolic.determinant import DeterminantLimits
from circuitlab.symbolic.transfer import LAPLACE as s
from circuitlab.symbolic.transfer import transfer_function

from support import REFERENCE_NGSPICE

SLIP = REFERENCE_NGSPICE / "slip_ac.cir"
FREQUENCIES = np.array([1.0, 37.0, 1e3, 2.2e4, 5e5])


def slip_text(opamp: str | None = None) -> str:
    """slip_ac.cir, optionally with its subcircuit op-amps replaced by a library model."""
    text = SLIP.read_text()
    if opamp is None:
        return text
    text = re.sub(r"\.subckt.*?\.ends\n", "", text, flags=re.S)
    return text.replace(" opamp\n", f" {opamp}\n")


def ladder_text(sections: int) -> str:
    lines = [f"rc ladder {sections}", "V1 in 0 ac 1"]
    previous = "in"
    for k in range(1, sections + 1):
        node = "out" if k == sections else f"n{k}"
        lines += [f"R{k} {previous} {node} {k}k", f"C{k} {node} 0 {10 * k}n"]
        previous = node
    return "\n".join(lines) + "\n"


CIRCUITS = {
    "rc": ("rc\nV1 in 0 ac 1\nR1 in out 1k\nC1 out 0 1u\n", "out", None),
    "rl": ("rl\nV1 in 0 ac 1\nR1 in out 1k\nL1 out 0 10m\n", "out", None),
    "rlc_series": ("rlc\nV1 in 0 ac 1\nR1 in a 100\nL1 a out 10m\nC1 out 0 1u\n", "out", None),
    "rlc_parallel": ("tank\nI1 0 out ac 1\nR1 out 0 1k\nL1 out 0 10m\nC1 out 0 1u\n", "out", None),
    "sallen_key": ("sk\nV1 in 0 ac 1\nC2 in a 10n\nC3 a b 10n\nR2 a out 12k\nR3 b 0 47k\n"
                   "X2 b out out OPAMP_1POLE\n", "out", None),
    "controlled": ("egfh\nV1 in 0 ac 1\nR1 in a 1k\nR2 a 0 2k\nE1 b 0 a 0 3\nR3 b c 500\n"
                   "C1 c 0 100n\nG1 0 d c 0 2m\nR4 d e 1k\nVsense e 0 0\nF1 0 f Vsense 4\n"
                   "R6 f 0 300\nH1 g 0 Vsense 50\nR7 g out 1k\nC2 out 0 10n\nR8 f out 3k\n",
                   "out", None),
    "bridge": ("bridge\nV1 in 0 ac 1\nR1 in a 1k\nR2 a 0 2k\nR3 in b 1.5k\nC1 b 0 100n\n",
               "a", "b"),
    "ladder6": (ladder_text(6), "out", None),
}


def _circuit(name: str) -> tuple[Circuit, str, str | None]:
    text, node, reference = CIRCUITS[name]
    return Circuit.from_spice(text), node, reference


def _relative_error(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.abs(b)))


# ------------------------------------------------------------ closed forms
def test_rc_lowpass_closed_form() -> None:
    circuit, node, _ = _circuit("rc")
    result = transfer_function(circuit, node=node, symbolic=True)
    R1, C1 = result.symbols["R1"], result.symbols["C1"]
    assert sympy.cancel(result.expression - 1 / (R1 * C1 * s + 1)) == 0
    numeric = transfer_function(circuit, node=node)
    assert numeric.den == pytest.approx([1.0, 1000.0], rel=1e-15)
    assert numeric.num == pytest.approx([1000.0], rel=1e-15)


def test_rl_highpass_closed_form() -> None:
    circuit, node, _ = _circuit("rl")
    result = transfer_function(circuit, node=node, symbolic=True)
    R1, L1 = result.symbols["R1"], result.symbols["L1"]
    assert sympy.cancel(result.expression - s * L1 / (R1 + s * L1)) == 0


def test_rlc_series_closed_form() -> None:
    circuit, node, _ = _circuit("rlc_series")
    result = transfer_function(circuit, node=node, symbolic=True)
    R1, L1, C1 = (result.symbols[k] for k in ("R1", "L1", "C1"))
    assert sympy.cancel(result.expression - 1 / (L1 * C1 * s**2 + R1 * C1 * s + 1)) == 0
    section = result.factorize().denominator[0]
    assert sympy.simplify(section.w0 - 1 / sympy.sqrt(L1 * C1)) == 0
    assert sympy.simplify(section.zeta - R1 / 2 * sympy.sqrt(C1 / L1)) == 0


def test_rlc_parallel_impedance_closed_form() -> None:
    circuit, node, _ = _circuit("rlc_parallel")
    result = transfer_function(circuit, node=node, symbolic=True)
    R1, L1, C1 = (result.symbols[k] for k in ("R1", "L1", "C1"))
    impedance = 1 / (1 / R1 + s * C1 + 1 / (s * L1))
    assert sympy.cancel(result.expression - impedance) == 0


def test_controlled_sources_closed_form() -> None:
    # Hand-written nodal equations with the SPICE conventions: G and F push their
    # current from n+ through the source into n-; I(Vsense) flows from e to 0.
    circuit, node, _ = _circuit("controlled")
    result = transfer_function(circuit, node=node, symbolic=True)
    x = result.symbols
    v_a = x["R2"] / (x["R1"] + x["R2"])
    v_c = x["E1"] * v_a / (1 + s * x["R3"] * x["C1"])
    sense = x["G1"] * v_c  # node d: G1 V(c) arrives, leaves through R4 into Vsense
    v_g = x["H1"] * sense
    v_f, v_out = sympy.symbols("v_f v_out")
    solution = sympy.solve([
        sympy.Eq(x["F1"] * sense, v_f / x["R6"] + (v_f - v_out) / x["R8"]),
        sympy.Eq((v_g - v_out) / x["R7"] + (v_f - v_out) / x["R8"], s * x["C2"] * v_out),
    ], [v_f, v_out])
    assert sympy.cancel(result.expression - solution[v_out]) == 0


def test_noninverting_amplifier_ideal_is_the_limit_of_finite_gain() -> None:
    circuit = Circuit.from_spice("amp\nV1 in 0 ac 1\nX1 in fb out OPAMP_1POLE\nR1 fb 0 1k\nR2 out fb 9k\n")
    finite = transfer_function(circuit, node="out", symbolic=True)
    ideal = transfer_function(circuit, node="out", symbolic=True, ideal_opamps=True)
    R1, R2 = finite.symbols["R1"], finite.symbols["R2"]
    a0, gbw = finite.symbols["X1.A0"], finite.symbols["X1.GBW"]
    assert sympy.cancel(ideal.expression - (1 + R2 / R1)) == 0
    limit = sympy.limit(sympy.limit(finite.expression, gbw, sympy.oo), a0, sympy.oo)
    assert sympy.simplify(limit - ideal.expression) == 0
    assert sympy.cancel(finite.limit_ideal().expression - ideal.expression) == 0


def test_slip_stage_ideal_limit_matches_ideal_opamps() -> None:
    circuit = Circuit.from_spice(slip_text("OPAMP_1POLE"))
    finite = transfer_function(circuit, node="out", symbolic=True)
    ideal = transfer_function(circuit, node="out", symbolic=True, ideal_opamps=True)
    assert sympy.cancel(finite.limit_ideal().expression - ideal.expression) == 0
    # independent numeric limit: huge A0 and GBW approach the ideal response
    huge = {name: 10**40 for name in ("X1.A0", "X1.GBW", "X2.A0", "X2.GBW")}
    near = finite.substitute(huge).evaluate(FREQUENCIES)
    assert _relative_error(near, ideal.substitute().evaluate(FREQUENCIES)) < 1e-9


def test_slip_stage_ideal_high_frequency_gain_is_one_plus_r5_over_r4() -> None:
    circuit = Circuit.from_spice(slip_text("OPAMP_1POLE"))
    ideal = transfer_function(circuit, node="out", symbolic=True, ideal_opamps=True)
    R4, R5 = ideal.symbols["R4"], ideal.symbols["R5"]
    assert sympy.simplify(ideal.high_frequency_gain() - (1 + R5 / R4)) == 0
    assert ideal.dc_gain() == 0


# --------------------------------------------------- numeric cross-checks
@pytest.mark.parametrize("name", sorted(CIRCUITS))
def test_numeric_and_symbolic_match_numeric_mna(name: str) -> None:
    circuit, node, reference = _circuit(name)
    expected = ac_analysis(circuit, node=node, reference=reference, frequencies=FREQUENCIES).response
    numeric = transfer_function(circuit, node=node, reference=reference)
    symbolic = transfer_function(circuit, node=node, reference=reference, symbolic=True)
    assert not numeric.is_symbolic and symbolic.is_symbolic
    assert _relative_error(numeric.evaluate(FREQUENCIES), expected) < 1e-9
    assert _relative_error(symbolic.substitute().evaluate(FREQUENCIES), expected) < 1e-9
    # both paths end in the same exact rationals
    assert symbolic.substitute().den == numeric.den
    assert symbolic.substitute().num == numeric.num


@pytest.mark.parametrize("opamp", [None, "OPAMP_1POLE", "TL074"])
@pytest.mark.parametrize("ideal", [False, True])
def test_slip_stage_matches_numeric_mna(opamp: str | None, ideal: bool) -> None:
    circuit = Circuit.from_spice(slip_text(opamp))
    expected = ac_analysis(circuit, node="out", frequencies=FREQUENCIES, ideal_opamps=ideal).response
    with pytest.warns(UserWarning, match="no library op-amp") if (ideal and opamp is None) else _null():
        numeric = transfer_function(circuit, node="out", ideal_opamps=ideal)
    assert _relative_error(numeric.evaluate(FREQUENCIES), expected) < 1e-9
    if opamp is not None:
        symbolic = transfer_function(circuit, node="out", symbolic=True, ideal_opamps=ideal)
        assert _relative_error(symbolic.substitute().evaluate(FREQUENCIES), expected) < 1e-9


class _null:
    def __enter__(self):
        return self

    def __exit__(self, *args):
        return False


def test_subcircuit_internals_are_named_with_underscores() -> None:
    result = transfer_function(Circuit.from_spice(slip_text()), node="out", symbolic=True)
    assert result.symbols["X1.Rp"] == sympy.Symbol("X1_Rp", positive=True)
    assert result.nominal[result.symbols["X1.Rp"]] == 200000
    assert result.nominal[result.symbols["C1"]] == sympy.Rational(1, 10**8)


def test_poles_and_zeros_match_high_precision_roots() -> None:
    circuit = Circuit.from_spice(slip_text("OPAMP_1POLE"))
    result = transfer_function(circuit, node="out")
    mpmath.mp.dps = 50
    exact = [mpmath.mpf(c.p) / c.q for c in result.denominator.all_coeffs()]
    oracle = np.array([complex(z) for z in mpmath.polyroots(exact, maxsteps=200, extraprec=300)])
    assert np.allclose(np.sort_complex(result.poles()), np.sort_complex(oracle), rtol=1e-12, atol=0)
    assert np.array_equal(result.zeros(), np.zeros(3))
    # the QZ eigenvalues of the MNA pencil, Newton-polished, agree with the exact roots
    # (unpolished they lose ~1e-6 on the 279 krad/s pole), and complex poles come out
    # as exact conjugate pairs, so sorting cannot pair them differently
    zeros, poles, _gain = transfer_function_zpk(circuit.flatten(), "out")
    assert np.allclose(np.sort_complex(oracle), np.sort_complex(poles), rtol=1e-12, atol=0)
    complex_poles = poles[poles.imag != 0]
    assert sorted(complex_poles.tolist(), key=lambda z: z.imag) == sorted(
        np.conj(complex_poles).tolist(), key=lambda z: z.imag)
    assert len(zeros) == 3


def test_superposition_of_two_sources() -> None:
    text = "two\nV1 in 0 ac 1\nI2 0 out ac 1\nR1 in out 1k\nC1 out 0 1u\nR2 out 0 3k\n"
    circuit = Circuit.from_spice(text)
    with pytest.raises(AnalysisError, match="several AC sources"):
        transfer_function(circuit, node="out")
    total = ac_analysis(circuit, node="out", frequencies=FREQUENCIES).response
    parts = sum(transfer_function(circuit, node="out", source=name).evaluate(FREQUENCIES)
                for name in ("V1", "I2"))
    assert _relative_error(parts, total) < 1e-12


def test_to_control_matches_evaluate() -> None:
    result = transfer_function(Circuit.from_spice(slip_text()), node="out")
    system = result.to_control()
    response = np.array([system(2j * np.pi * f) for f in FREQUENCIES])
    assert _relative_error(response, result.evaluate(FREQUENCIES)) < 1e-9


# ------------------------------------------------------------ substitution
def test_substitute_partial_number_and_symbol() -> None:
    circuit = Circuit.from_spice(CIRCUITS["sallen_key"][0].replace("OPAMP_1POLE", "OPAMP_IDEAL"))
    result = transfer_function(circuit, node="out", symbolic=True)
    R2, R3, C2, C3 = (result.symbols[k] for k in ("R2", "R3", "C2", "C3"))
    expected = s**2 / (s**2 + s * (C2 + C3) / (R3 * C2 * C3) + 1 / (R2 * R3 * C2 * C3))
    assert sympy.cancel(result.expression - expected) == 0
    half = result.substitute(R2="4.7k")
    assert sympy.cancel(half.expression - expected.subs(R2, 4700)) == 0
    equal = result.substitute({"C3": C2})
    assert sympy.cancel(equal.expression - expected.subs(C3, C2)) == 0
    with pytest.raises(AnalysisError, match="no symbol"):
        result.substitute(R9=1)


def test_to_dict_expression_parses_back() -> None:
    result = transfer_function(Circuit.from_spice(slip_text("OPAMP_1POLE")), node="out", symbolic=True)
    data = json.loads(json.dumps(result.to_dict()))
    names = {symbol.name: symbol for symbol in result.symbols.values()}
    parsed_numerator, parsed_denominator = sympy.fraction(sympy.sympify(data["expression"], locals=names))
    numerator, denominator = sympy.fraction(result.expression)
    assert sympy.expand(parsed_numerator - numerator) == 0
    assert sympy.expand(parsed_denominator - denominator) == 0
    assert "num" not in data
    numeric = transfer_function(Circuit.from_spice(CIRCUITS["rc"][0]), node="out").to_dict()
    assert sympy.cancel(sympy.sympify(numeric["expression"]) - 1000 / (s + 1000)) == 0
    assert numeric["num"] == [1000.0] and numeric["den"] == [1.0, 1000.0]


def grid_text(size: int) -> str:
    lines = ["rc grid", "V1 in 0 ac 1", "Rin in g0_0 1k"]
    k = 0
    for i in range(size):
        for j in range(size):
            k += 1
            lines.append(f"C{k} g{i}_{j} 0 {k}n")
            if i + 1 < size:
                k += 1
                lines.append(f"R{k} g{i}_{j} g{i + 1}_{j} {k}k")
            if j + 1 < size:
                k += 1
                lines.append(f"R{k} g{i}_{j} g{i}_{j + 1} {k}k")
    return "\n".join(lines) + "\n"


def test_numeric_large_matrices_fall_back_to_fraction_free_elimination() -> None:
    circuit = Circuit.from_spice(grid_text(4))
    expected = ac_analysis(circuit, node="g3_3", frequencies=FREQUENCIES).response
    forced = transfer_function(circuit, node="g3_3", limits=DeterminantLimits(max_numeric_minors=10))
    default = transfer_function(circuit, node="g3_3")
    assert forced.den == default.den and forced.num == default.num
    assert _relative_error(forced.evaluate(FREQUENCIES), expected) < 1e-9


def test_symbolic_size_guard_refuses_with_advice() -> None:
    circuit = Circuit.from_spice(grid_text(3))
    with pytest.raises(AnalysisError, match=r"limit of 2,000 terms.*numeric values"):
        transfer_function(circuit, node="g2_2", symbolic=True, limits=DeterminantLimits(max_terms=2000))
    with pytest.raises(AnalysisError, match=r"more than 50 distinct minors"):
        transfer_function(circuit, node="g2_2", symbolic=True, limits=DeterminantLimits(max_minors=50))


# ------------------------------------------------------------------ errors
def test_errors_are_circuitlab_errors() -> None:
    rc = Circuit.from_spice(CIRCUITS["rc"][0])
    with pytest.raises(TopologyError, match="unknown node"):
        transfer_function(rc, node="nowhere")
    with pytest.raises(AnalysisError, match="no independent source named"):
        transfer_function(rc, node="out", source="V7")
    with pytest.raises(AnalysisError, match="identically zero"):
        transfer_function(rc, node="0")
    dc_only = Circuit.from_spice("rc\nV1 in 0 5\nR1 in out 1k\nC1 out 0 1u\n")
    with pytest.raises(AnalysisError, match="no AC source"):
        transfer_function(dc_only, node="out")
    assert transfer_function(dc_only, node="out", source="V1").den == [1.0, 1000.0]
    diode = Circuit.from_spice("d\nV1 in 0 ac 1\nD1 in out DX\nR1 out 0 1k\n.model DX D(IS=1e-14)\n")
    with pytest.raises(AnalysisError, match="nonlinear"):  # numeric: linearized at the OP instead
        transfer_function(diode, node="out", symbolic=True)


def test_numeric_result_refuses_symbolic_only_operations() -> None:
    numeric = transfer_function(Circuit.from_spice(CIRCUITS["rc"][0]), node="out")
    with pytest.raises(AnalysisError, match="limit_ideal"):
        numeric.limit_ideal()
    symbolic = transfer_function(Circuit.from_spice(CIRCUITS["rc"][0]), node="out", symbolic=True)
    with pytest.raises(AnalysisError, match="substitute"):
        symbolic.to_control()


def test_plot_draws_the_evaluated_response() -> None:
    import matplotlib

    matplotlib.use("Agg")
    result = transfer_function(Circuit.from_spice(CIRCUITS["rc"][0]), node="out", symbolic=True)
    magnitude_axes = result.plot(frequencies=[10.0, 159.15494309189535, 1e4]).axes[0]
    y = magnitude_axes.get_lines()[0].get_ydata()
    assert y[1] == pytest.approx(-10 * np.log10(2), abs=1e-9)
