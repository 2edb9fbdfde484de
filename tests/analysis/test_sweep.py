"""Families of responses over element and .param values (``circuitlab sweep``).

Oracles: the closed forms G = 1 + R5/R4 (thesis eq. 4.16) and the bridge law
c/(Rw + R_FSR) − d from circuitlab.sensors.fsr.bridge_constants (thesis eq. 2.2),
and one-at-a-time AC analyses for the batched family.
"""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.linear import ideal_opamp_circuit
from circuitlab.analysis.sweep import SweepAxis, ac_family, dc_family
from circuitlab.cli.main import main
from circuitlab.design import load_design
from circuitlab.errors import CircuitlabError, ValueParseError
from circuitlab.sensors.fsr import bridge_constants, fsr_resistance
from support import DESIGNS

R4_VALUES = (1e3, 1.5e3, 2.2e3, 3.3e3)


@pytest.mark.parametrize("text, name, values, log", [
    ("R4=1k:3k:3", "R4", [1e3, 2e3, 3e3], False),
    ("R4=1k:100k:3:log", "R4", [1e3, 1e4, 1e5], True),
    ("RW=1k,2.2k,30k", "RW", [1e3, 2.2e3, 30e3], True),
    ("F = 0.2 : 10 : 2", "F", [0.2, 10.0], False),
])
def test_axis_parse(text, name, values, log):
    axis = SweepAxis.parse(text)
    assert axis.name == name and axis.log == log
    assert axis.values.tolist() == pytest.approx(values, rel=1e-12)


@pytest.mark.parametrize("text", ["R4", "R4=", "R4=1k:2k", "R4=1k:2k:x", "R4=0:1k:3:log", "R4=1k:2k:0",
                                  "R4=1k:2k:3:cubic", "R4=abc"])
def test_axis_parse_errors(text):
    with pytest.raises(ValueParseError):
        SweepAxis.parse(text)


@pytest.fixture(scope="module")
def slip():
    return load_design(DESIGNS / "slip_stage")


def test_ac_family_over_r4_matches_closed_form_and_single_runs(slip):
    circuit = slip.linear_circuit()
    family = ac_family(circuit, [SweepAxis("R4", np.array(R4_VALUES))], node="out", source="V1",
                       frequencies=[1e6], ideal_opamps=True)
    assert family.response.shape == (4, 1)
    # at 1 MHz both high-pass sections are flat to 1e-6: |H| = 1 + R5/R4
    assert np.abs(family.response[:, 0]) == pytest.approx([1 + 100e3 / r for r in R4_VALUES], rel=1e-5)
    real = ac_family(circuit, {"R4": np.array(R4_VALUES)}, node="out", source="V1", fstart=10, fstop=1e5,
                     points_per_decade=10)
    for index, value in enumerate(R4_VALUES):
        single = ac_analysis(circuit.with_values(R4=value), node="out", source="V1", fstart=10, fstop=1e5,
                             points_per_decade=10)
        assert real.response[index] == pytest.approx(single.response, rel=1e-9)


def test_two_axis_family_shape_and_csv(slip):
    family = ac_family(slip.linear_circuit(), [SweepAxis.parse("R4=1k,2k"), SweepAxis.parse("R1=10k:20k:3")],
                       node="out", source="V1", fstart=100, fstop=1e4, points_per_decade=5)
    assert family.response.shape == (2, 3, family.frequency.size)
    rows = list(csv.DictReader(io.StringIO(family.to_csv())))
    assert list(rows[0]) == ["R4", "R1", "freq_hz", "mag_db", "phase_deg"]
    assert len(rows) == 6 * family.frequency.size
    # C order: R4 outermost, then R1, then frequency
    assert float(rows[family.frequency.size]["R1"]) == pytest.approx(15e3)
    index = 4 * family.frequency.size + 2
    assert float(rows[index]["mag_db"]) == pytest.approx(family.magnitude_db[1, 1, 2], rel=1e-9)


def test_dc_family_over_rw_matches_bridge_law():
    design = load_design(DESIGNS / "fsr_force_channel")
    forces = np.geomspace(0.2, 10, 30)
    rws = np.array([1e3, 2.2e3, 30e3])
    family = dc_family(ideal_opamp_circuit(design.circuit), SweepAxis("F", forces), [SweepAxis("RW", rws)],
                       node="out")
    assert family.output.shape == (3, 30)
    for row, rw in zip(family.output, rws):
        c, d = bridge_constants(1.94, 2.0, rw, output_offset=1.78)
        assert row == pytest.approx(c / (rw + fsr_resistance(forces, -1.585, 4.267)) - d, rel=1e-9, abs=1e-9)
    # thesis Fig. 2.10: Rw = 1k changes Vout by < 1 V over 4-6 N; Rw = 30k is flat above ~3 N
    low = np.interp(4, forces, family.output[0]) - np.interp(6, forces, family.output[0])
    assert 0 < low < 1.0
    flat = np.interp(3, forces, family.output[2]) - np.interp(10, forces, family.output[2])
    assert flat < 0.5 * (np.interp(3, forces, family.output[1]) - np.interp(10, forces, family.output[1]))


def test_unknown_name_is_an_error(slip):
    with pytest.raises(CircuitlabError, match="(?i)r44"):
        ac_family(slip.linear_circuit(), {"R44": [1e3]}, node="out", source="V1", frequencies=[1e3])


def test_cli_sweep_ac_and_dc(tmp_path, capsys):
    out = tmp_path / "r4.csv"
    plot = tmp_path / "r4.png"
    assert main(["sweep", str(DESIGNS / "slip_stage"), "--param", "R4=1k,1.5k,2.2k", "--ppd", "5",
                 "-o", str(out), "--plot", str(plot)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0]) == ["R4", "freq_hz", "mag_db", "phase_deg"]
    assert len(rows) == 3 * 31
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["sweep", str(DESIGNS / "fsr_force_channel"), "--param", "RW=1k,2.2k", "--points", "5"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert list(rows[0]) == ["RW", "F", "vout"]
    assert len(rows) == 10 and float(rows[0]["F"]) == pytest.approx(0.2)
    c, d = bridge_constants(1.94, 2.0, 1e3, output_offset=1.78)
    assert float(rows[0]["vout"]) == pytest.approx(c / (1e3 + fsr_resistance(0.2, -1.585, 4.267)) - d, abs=5e-4)
    netlist = DESIGNS / "accelerometer_rc" / "accelerometer_rc.cir"
    assert main(["sweep", str(netlist), "--node", "out", "--param", "C1=10n,22n", "-o", str(netlist)]) == 2
    assert "refusing to overwrite" in capsys.readouterr().err
    assert main(["sweep", str(DESIGNS / "slip_stage"), "--param", "R4=1k:2k"]) == 2


def test_legend_labels_of_a_log_axis_have_four_significant_digits():
    axis = SweepAxis.parse("R4=1k:3.3k:4:log")
    # geomspace(1k, 3.3k, 4): 1000 * 3.3**(k/3) = 1000, 1488.8, 2216.5, 3300 ohm
    assert [axis.label(v) for v in axis.values] == ["R4=1k", "R4=1.489k", "R4=2.217k", "R4=3.3k"]
    assert SweepAxis.parse("C1=10n,22n").label(22e-9) == "C1=22n"
