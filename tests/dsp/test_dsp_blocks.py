"""Analog blocks of circuits and the slip-stage model (circuitlab.dsp.blocks).

Oracles: closed forms (RC ladder, ideal-op-amp slip stage of thesis sec. 4.4.2), ngspice's AC
output of the slip stage (tests/data/slip_stage.ngspice.txt), ngspice's transient of the
slip chain with its 1N4148 envelope (tests/data/tran/slip_chain.ngspice.txt), and the
sine steady state |H(j w)| A.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from circuitlab.dsp.blocks import (
    THESIS_SLIP_STAGE_NETLIST,
    AnalogBlock,
    analog_block,
    cancel_common_roots,
    slip_stage,
)
from circuitlab.errors import AnalysisError, CircuitlabError, NumericalWarning, SpecificationError
from circuitlab.netlist.circuit import Circuit

from support import DATA, DESIGNS

LADDER = "two RCs\nV1 in 0 ac 1\nR1 in a 1k\nC1 a 0 1u\nR2 a out 2k\nC2 out 0 470n\n"
R1, C1, R2, C2 = 1e3, 1e-6, 2e3, 470e-9

# values derived from the corners of thesis sec. 4.4.2 with C = 10 nF (docs/fidelity.md)
S_R1, S_C1, S_R2, S_R3, S_C2, S_C3, S_R4, S_R5 = 15e3, 10e-9, 12e3, 47e3, 10e-9, 10e-9, 1.5e3, 100e3


def _ideal_slip_response(f: np.ndarray) -> np.ndarray:
    s = 2j * np.pi * f
    h1 = s / (s + 1 / (S_R1 * S_C1))
    gain = 1 + S_R5 / S_R4
    h2 = s**2 / (s**2 + s * (S_C2 + S_C3) / (S_R3 * S_C2 * S_C3) + 1 / (S_R2 * S_R3 * S_C2 * S_C3))
    return h1 * gain * h2


def test_between_two_nodes_rc_ladder_closed_form() -> None:
    block = analog_block(Circuit.from_spice(LADDER), "out", input_node="a")
    # V(out)/V(a) = 1 / (1 + s R2 C2): one pole, no zeros, gain 1/(R2 C2)
    assert block.zeros.size == 0
    assert block.poles.size == 1
    assert block.poles[0].real == pytest.approx(-1 / (R2 * C2), rel=1e-9)
    assert block.poles[0].imag == 0
    assert block.gain == pytest.approx(1 / (R2 * C2), rel=1e-9)
    assert any("cancelled" in note for note in block.notes)


def test_between_two_nodes_input_is_the_source_node() -> None:
    f = np.geomspace(1, 1e5, 30)
    s = 2j * np.pi * f
    expected = 1 / (1 + s * (R1 * C1 + R2 * C2 + R1 * C2) + s**2 * R1 * R2 * C1 * C2)
    direct = analog_block(LADDER, "out")
    ratio = analog_block(LADDER, "out", input_node="in")
    for block in (direct, ratio):
        np.testing.assert_allclose(block.frequency_response(f), expected, rtol=1e-9)
        assert block.poles.size == 2 and block.zeros.size == 0
    # V(a)/V(in) has a zero at -1/(R2 C2): loading of node a by the second section
    upstream = analog_block(LADDER, "a", input_node="in")
    np.testing.assert_allclose(upstream.zeros, [-1 / (R2 * C2)], rtol=1e-9)


def test_differential_output_and_reference() -> None:
    block = analog_block(LADDER, "a", reference="out")
    f = np.array([10.0, 300.0, 3e3])
    s = 2j * np.pi * f
    den = 1 + s * (R1 * C1 + R2 * C2 + R1 * C2) + s**2 * R1 * R2 * C1 * C2
    v_out = 1 / den
    v_a = (1 + s * R2 * C2) / den
    np.testing.assert_allclose(block.frequency_response(f), v_a - v_out, rtol=1e-9)


def test_slip_stage_ideal_opamps_matches_thesis_closed_form() -> None:
    block = analog_block(DESIGNS / "slip_stage" / "slip_stage.cir", "out", ideal_opamps=True)
    f = np.geomspace(10, 1e5, 40)
    np.testing.assert_allclose(block.frequency_response(f), _ideal_slip_response(f), rtol=1e-8)
    sections = block.pole_sections()
    assert len(sections) == 2
    pair = [s for s in sections if s["zeta"] < 1][0]
    assert pair["f_hz"] == pytest.approx(1 / (2 * math.pi * math.sqrt(S_R2 * S_R3 * S_C2 * S_C3)), rel=1e-9)
    assert pair["zeta"] == pytest.approx(math.sqrt(S_R2 / S_R3), rel=1e-9)  # equal capacitors
    assert np.all(block.zeros == 0) and block.zeros.size == 3
    assert any("independent of the nonlinear element(s) D1" in note for note in block.notes)


def test_slip_stage_single_pole_matches_ngspice_ac() -> None:
    data = np.loadtxt(DATA / "slip_stage.ngspice.txt", skiprows=1)
    f, reference = data[:, 0], data[:, 1] + 1j * data[:, 2]
    block = analog_block(DATA / "slip_stage.cir", "out")
    response = block.frequency_response(f)
    mag_error = np.abs(20 * np.log10(np.abs(response) / np.abs(reference)))
    phase_error = np.abs(np.degrees(np.angle(response / reference)))
    assert mag_error.max() < 1e-3
    assert phase_error.max() < 0.01
    corners = block.corners_hz()
    assert corners[0] == pytest.approx(670.0, rel=2e-3)
    assert corners[1] == pytest.approx(1061.0, rel=1e-3)


def _thesis_text() -> str:
    """The design folder's slip-stage netlist as text, its TL074 library included by absolute path."""
    return THESIS_SLIP_STAGE_NETLIST.read_text().replace("../lib/tl074.lib", str(DESIGNS / "lib" / "tl074.lib"))


def test_thesis_netlist_equals_design_folder() -> None:
    embedded = slip_stage()
    design = slip_stage(DESIGNS / "slip_stage" / "slip_stage.cir")
    f = np.geomspace(10, 1e5, 25)
    np.testing.assert_allclose(embedded.block.frequency_response(f), design.block.frequency_response(f),
                               rtol=1e-12)
    assert embedded.detector == design.detector
    # one copy: the default is the design folder's netlist itself
    assert THESIS_SLIP_STAGE_NETLIST == (DESIGNS / "slip_stage" / "slip_stage.cir").resolve()


def test_slip_stage_reads_rectifier_from_netlist() -> None:
    stage = slip_stage(DESIGNS / "slip_stage" / "slip_stage.cir")
    assert stage.rectifier_input == "out" and stage.envelope_node == "env"
    assert stage.detector.resistance == pytest.approx(100e3)
    assert stage.detector.capacitance == pytest.approx(100e-9)
    diode = stage.detector.diode
    assert (diode.saturation_current, diode.emission_coefficient, diode.series_resistance) == \
        pytest.approx((2.52e-9, 1.752, 0.568))
    assert stage.opamp_limits["vomax"] == pytest.approx(13.5)
    assert stage.opamp_limits["slew_rate"] == pytest.approx(13e6)
    # two R || C combine
    text = _thesis_text().replace("R6 env 0 100k", "R6 env 0 200k\nR7 env 0 200k")
    assert slip_stage(text).detector.resistance == pytest.approx(100e3)
    # the precision variant keeps the RC
    precision = stage.with_rectifier("precision")
    assert precision.detector.rectifier == "precision" and precision.detector.resistance == 100e3


def test_slip_stage_transient_matches_ngspice() -> None:
    """Diode + RC envelope of the slip chain against ngspice's transient (10 us steps)."""
    reference = np.loadtxt(DATA / "tran" / "slip_chain.ngspice.txt", skiprows=1)
    stage = slip_stage(DATA / "tran" / "slip_chain.cir", source="VF")
    fs = 100e3
    t = np.arange(int(0.8 * fs) + 1) / fs
    force = np.clip((t - 0.1) / 0.05, 0, 1) * 0.5 * (t >= 0.1)
    burst = 20e-3 * (np.sin(2 * np.pi * 1500 * (t - 0.5)) * (t >= 0.5)
                     - np.sin(2 * np.pi * 1500 * (t - 0.7)) * (t >= 0.7))
    with warnings.catch_warnings():
        warnings.simplefilter("error", NumericalWarning)  # 100 kHz must be faithful over 1-10 kHz
        result = stage.simulate(force + burst, fs)
    assert result.error_report.max_magnitude_error_db < 0.1
    envelope = np.interp(reference[:, 0], t, result.envelope.output[0])
    out = np.interp(reference[:, 0], t, result.filtered[0])
    assert np.max(np.abs(out - reference[:, 2])) < 0.01 * np.max(np.abs(reference[:, 2]))
    assert np.max(np.abs(envelope - reference[:, 1])) < 0.01 * np.max(reference[:, 1])
    during = (reference[:, 0] > 0.55) & (reference[:, 0] < 0.7)
    assert np.mean(envelope[during]) == pytest.approx(np.mean(reference[during, 1]), rel=2e-3)


def test_simulate_sine_steady_state_and_precision_envelope() -> None:
    stage = slip_stage()
    fs, f0, amplitude = 100e3, 1500.0, 5e-3
    t = np.arange(int(0.1 * fs)) / fs
    result = stage.with_rectifier("precision").simulate(amplitude * np.sin(2 * np.pi * f0 * t), fs)
    gain = abs(stage.block.frequency_response(np.array([f0]))[0])
    tail = result.filtered[0, t > 0.05]
    assert np.max(np.abs(tail)) == pytest.approx(gain * amplitude, rel=2e-3)
    envelope = result.envelope.output[0, t > 0.05]
    peak = gain * amplitude
    droop = math.exp(-1 / (f0 * stage.detector.time_constant))
    assert envelope.max() <= peak * (1 + 2e-3)
    assert envelope.min() >= peak * droop * (1 - 5e-3)


def test_simulate_warns_when_rate_is_too_low_and_clips_to_swing() -> None:
    stage = slip_stage()
    with pytest.warns(NumericalWarning, match="differs from the analog block"):
        stage.simulate(np.zeros(100), 2000.0, band=(1.0, 900.0))
    fs = 100e3
    t = np.arange(4000) / fs
    big = 1.0 * np.sin(2 * np.pi * 5e3 * t)  # 66 V peak before clipping
    result = stage.simulate(big, fs)
    assert np.max(np.abs(result.filtered)) == pytest.approx(13.5)
    assert any("clipped to the op-amp swing" in note for note in result.notes)


def test_block_depending_on_a_diode_is_refused_or_linearized() -> None:
    text = "diode in the path\nV1 in 0 dc 1 ac 1\nR1 in out 1k\nD1 out 0 DX\n.model DX D(IS=1e-14)\n"
    try:
        import circuitlab.analysis.small_signal  # noqa: F401
    except ImportError:
        with pytest.raises(AnalysisError, match="depends on the nonlinear element"):
            analog_block(text, "out")
    else:  # linearized at the operating point: a resistive divider with the diode's g_d
        block = analog_block(text, "out")
        assert block.poles.size == 0 and any("linearized" in note for note in block.notes)
    with pytest.raises(SpecificationError, match="depends on D1"):
        slip_stage(text.replace("D1 out 0 DX", "D1 out env DX\nR6 env 0 100k\nC6 env 0 100n"))


def test_errors() -> None:
    with pytest.raises(CircuitlabError, match="unknown node"):
        analog_block(LADDER, "nope")
    with pytest.raises(AnalysisError, match="identically zero"):
        analog_block(LADDER, "out", input_node="0")
    with pytest.raises(AnalysisError, match="no AC source"):
        analog_block("no ac\nV1 in 0 dc 1\nR1 in out 1k\nC1 out 0 1u\n", "out")
    with pytest.raises(CircuitlabError, match="no independent source"):
        analog_block(LADDER, "out", source="V9")
    with pytest.raises(SpecificationError, match="besides R"):
        slip_stage(_thesis_text().replace("C6 env 0 100n", "C6 env 0 100n\nL1 env 0 1m"))


def test_cancel_common_roots() -> None:
    z, p, n = cancel_common_roots([0, -1 + 2j, -1 - 2j, -5], [-1 + 2j * (1 + 1e-9), -1 - 2j * (1 + 1e-9), -7, 0])
    assert n == 3
    np.testing.assert_allclose(z, [-5])
    np.testing.assert_allclose(p, [-7])
    z, p, n = cancel_common_roots([-1.0], [-1.01])
    assert n == 0 and z.size == 1 and p.size == 1


def test_block_discretize_and_serialization() -> None:
    from scipy.signal import bilinear_zpk

    block = AnalogBlock.from_zpk([0.0], [-2 * np.pi * 100.0], 1.0, node="out")
    filt = block.discretize(2000.0, method="tustin")
    z, p, k = bilinear_zpk([0.0], [-2 * np.pi * 100.0], 1.0, 2000.0)
    np.testing.assert_allclose(np.sort_complex(filt.z), np.sort_complex(z), atol=1e-12)
    np.testing.assert_allclose(filt.p, p, rtol=1e-12)
    assert filt.k == pytest.approx(k, rel=1e-12)
    data = block.to_dict()
    assert data["poles"] == [[-2 * np.pi * 100.0, 0.0]] and data["corners_hz"] == [pytest.approx(100.0)]
    half_power = block.minus_3db_frequencies()[0]  # the half-power corner, 10 log10 2 below the pass band
    assert half_power == pytest.approx(100.0, rel=1e-9)
    g = 10 ** (-3.0 / 10)  # |H|^2 = f^2 / (f^2 + fc^2) at exactly -3.000 dB, when asked for
    assert block.minus_3db_frequencies(level_db=-3.0)[0] == pytest.approx(100.0 * math.sqrt(g / (1 - g)), rel=1e-6)


def test_discrete_engine_agrees_with_the_transient_engine() -> None:
    """Tustin + diode/RC model against the whole netlist in circuitlab.analysis.tran (own engine)."""
    from circuitlab.dsp.trials import generate_trial

    trial = generate_trial("fsr", seed=7, fs=100e3, roughness_um=3.2, speed_cm_s=4.0)
    window = (trial.time >= 0.85) & (trial.time < 1.15)  # 150 ms hold, 150 ms of slip
    x = trial.signals[:, window] - trial.signals[:, window][:, :1]
    stage = slip_stage()
    fs = 100e3
    tran = stage.simulate(x, fs, engine="tran")
    discrete = stage.simulate(x, fs)
    assert tran.engine == "tran" and tran.filter is None and discrete.engine == "discrete"
    slip = np.arange(x.shape[1]) / fs >= 0.15 + 0.02
    # the two read the samples differently above ~fs/4 (PWL vs Tustin), hence percent-level agreement
    assert np.std(discrete.filtered[0, slip]) == pytest.approx(np.std(tran.filtered[0, slip]), rel=0.03)
    assert np.mean(discrete.envelope.output[0, slip]) == pytest.approx(
        np.mean(tran.envelope.output[0, slip]), rel=0.03)
    with pytest.raises(SpecificationError, match="unknown engine"):
        stage.simulate(x, fs, engine="spice")
