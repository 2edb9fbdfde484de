"""The shipped designs: they load, run unchanged in ngspice, and give the thesis' figures.

Oracles: closed forms of thesis eq. 2.2, sec. 2.3.4 and eqs. 4.13-4.19 evaluated here from the element values,
the published thesis numbers, /work/shared/spec/reference-values.md, live
ngspice runs of the design netlists, and circuitlab.sensors.fsr's bridge
constants (derived with sympy by another module).
"""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.linear import ideal_opamp_circuit
from circuitlab.analysis.op import operating_point
from circuitlab.design import load_design
from circuitlab.models.opamps import LIBRARY
from circuitlab.netlist.elements import OpAmp
from support import DESIGNS

DESIGN_NAMES = ("slip_stage", "slip_stage_precision", "accelerometer_rc", "fsr_force_channel")

# values derived from the corners of thesis sec. 4.4.2 with C = 10 nF (docs/fidelity.md)
R1, R2, R3, R4, R5 = 15e3, 12e3, 47e3, 1.5e3, 100e3
C = 10e-9


def _cascade(f):
    """Ideal-op-amp slip stage response from thesis eqs. 4.13-4.16, H1·G·H2."""
    s = 2j * np.pi * np.asarray(f, dtype=float)
    w1 = 1 / (R1 * C)
    w2 = 1 / math.sqrt(R2 * R3 * C * C)
    zeta = math.sqrt(R2 / R3)
    return s / (s + w1) * (1 + R5 / R4) * s**2 / (s**2 + 2 * zeta * w2 * s + w2**2)


def _ngspice(netlist: Path, control: str, tmp_path: Path) -> dict[str, float]:
    """Run a design netlist in ngspice with a .control block appended; return its meas results."""
    text = netlist.read_text()
    text = re.sub(r"(?im)^\.end\s*$", "", text).rstrip() + "\n"
    lib = (netlist.parent / ".." / "lib").resolve()
    text = text.replace(".include ../lib/", f".include {lib}/")
    deck = tmp_path / netlist.name
    deck.write_text(text + ".control\n" + control.strip() + "\n.endc\n.end\n")
    run = subprocess.run(["ngspice", "-b", str(deck)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stdout + run.stderr
    values = {}
    for line in run.stdout.splitlines():
        match = re.match(r"^\s*([\w()]+)\s*=\s*([-+0-9.eE]+)", line)
        if match:
            values[match.group(1).lower()] = float(match.group(2))
    return values


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_design_loads(name):
    design = load_design(DESIGNS / name)
    assert design.name == name
    assert design.netlist_path.is_file()
    assert design.io.output in design.circuit.nodes


def test_library_file_is_verbatim_library_text():
    text = (DESIGNS / "lib" / "tl074.lib").read_text()
    assert text == LIBRARY["TL074"].spice, (
        "designs/lib/tl074.lib must be circuitlab's TL074 text verbatim; regenerate it with: python -c "
        "\"from circuitlab.models.opamps import LIBRARY; "
        "open('designs/lib/tl074.lib','w').write(LIBRARY['TL074'].spice)\"")


@pytest.mark.parametrize("name", ("slip_stage", "fsr_force_channel"))
def test_included_library_subckt_becomes_native_opamp(name):
    design = load_design(DESIGNS / name)
    opamps = [e for e in design.circuit.elements if isinstance(e, OpAmp)]
    assert opamps and all(e.model == "TL074" for e in opamps)
    assert design.circuit.subcircuits == ()
    assert design.circuit.to_spice().lower().count(".subckt tl074") == 1


@pytest.mark.needs_ngspice
@pytest.mark.ngspice
@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_netlist_runs_unchanged_in_ngspice(name):
    netlist = DESIGNS / name / f"{name}.cir"
    run = subprocess.run(["ngspice", "-b", str(netlist)], capture_output=True, text=True, timeout=60,
                         cwd="/")
    assert run.returncode == 0
    assert "error" not in (run.stdout + run.stderr).lower()


# ------------------------------------------------------------------ slip stage
@pytest.fixture(scope="module")
def slip():
    design = load_design(DESIGNS / "slip_stage")
    return design, design.evaluate_spec()


def test_slip_closed_forms_match_thesis(slip):
    _design, spec = slip
    assert spec["fc1_hz"].formula_value == pytest.approx(1 / (2 * math.pi * R1 * C), rel=1e-12)
    assert spec["fc1_hz"].formula_value == pytest.approx(1060, rel=0.005)  # thesis 1.06 kHz
    assert spec["f2_hz"].formula_value == pytest.approx(1 / (2 * math.pi * math.sqrt(R2 * R3) * C), rel=1e-12)
    assert spec["f2_hz"].formula_value == pytest.approx(670, rel=0.005)  # thesis 0.67 kHz
    assert spec["zeta"].formula_value == pytest.approx(math.sqrt(R2 / R3), rel=1e-12)
    assert spec["zeta"].formula_value == pytest.approx(0.5, abs=0.01)
    # the documented discrepancy: the thesis' 66.7 is R5/R4, the circuit gives 1 + R5/R4
    assert spec["gain"].formula_value == pytest.approx(1 + R5 / R4, rel=1e-12)
    assert R5 / R4 == pytest.approx(66.7, rel=1e-3)
    assert spec["gain"].formula_value / 66.7 - 1 == pytest.approx(0.0145, abs=0.001)
    assert spec.passed


def test_slip_measured_figures_match_closed_forms(slip):
    _design, spec = slip
    assert spec["fc1_hz"].measured_value == pytest.approx(1 / (2 * math.pi * R1 * C), rel=1e-6)
    assert spec["f2_hz"].measured_value == pytest.approx(1 / (2 * math.pi * math.sqrt(R2 * R3) * C), rel=1e-6)
    assert spec["zeta"].measured_value == pytest.approx(math.sqrt(R2 / R3), rel=1e-6)
    assert spec["gain"].measured_value == pytest.approx(abs(_cascade(1e5)), rel=1e-6)
    slope = 20 * math.log10(abs(_cascade(100)) / abs(_cascade(10)))
    assert spec["rolloff_db_per_decade"].measured_value == pytest.approx(slope, abs=0.01)
    assert spec["rolloff_db_per_decade"].measured_value == pytest.approx(60, abs=0.2)  # 60 dB/decade
    assert spec["envelope_tau_ms"].formula_value == pytest.approx(10.0, rel=1e-12)  # R6 C6 = 100k x 100n


def test_slip_gain_at_10khz_matches_reference_value(slip):
    design, _ = slip
    result = ac_analysis(design.linear_circuit(), node="out", source="V1", frequencies=[1e4])
    # reference-values.md: |H| at 10 kHz = 36.356 dB with single-pole op-amps (A0 2e5, GBW 3 MHz)
    assert float(result.magnitude_db[0]) == pytest.approx(36.356, abs=0.002)


@pytest.mark.needs_ngspice
@pytest.mark.ngspice
def test_slip_ac_and_corner_against_ngspice(slip, tmp_path):
    design, spec = slip
    values = _ngspice(design.netlist_path, """
ac lin 4001 840 860
meas ac corner when vdb(out)=33.5972
ac lin 3 9.99e3 1.001e4
meas ac g10k find vdb(out) at=1e4
""", tmp_path)
    ideal_peak_db = 20 * math.log10(1 + R5 / R4) - 20 * math.log10(math.sqrt(2))
    assert ideal_peak_db == pytest.approx(33.5972, abs=1e-4)
    assert spec["f3db_low_hz"].measured_value == pytest.approx(values["corner"], rel=5e-5)
    result = ac_analysis(design.linear_circuit(), node="out", source="V1", frequencies=[1e4])
    assert float(result.magnitude_db[0]) == pytest.approx(values["g10k"], abs=1e-3)


@pytest.mark.needs_ngspice
@pytest.mark.ngspice
def test_precision_rectifier_variant_recovers_the_diode_drop(tmp_path):
    control = """
tran 5u 60m
meas tran outmax max v(out) from=40m to=60m
meas tran envmin min v(env) from=40m to=60m
"""
    plain = _ngspice(DESIGNS / "slip_stage" / "slip_stage.cir", control, tmp_path)
    precision = _ngspice(DESIGNS / "slip_stage_precision" / "slip_stage_precision.cir", control, tmp_path)
    # 5 mV at 1.5 kHz filtered to ~0.3 V: the plain 1N4148 passes a small fraction of it
    assert plain["envmin"] < 0.2 * plain["outmax"]
    assert precision["envmin"] > 0.7 * precision["outmax"]


def _tran_csv(netlist: Path, tmp_path: Path, engine: str, *nodes: str) -> dict[str, np.ndarray]:
    from circuitlab.cli.main import main

    out = tmp_path / f"{netlist.stem}-{engine}.csv"
    args = ["tran", str(netlist), "--stop", "60m", "--step", "5u", "--engine", engine, "-o", str(out)]
    for node in nodes:
        args += ["--node", node]
    assert main(args) == 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    return {name: np.asarray(data[name]) for name in data.dtype.names}


PRECISION_NETLIST = DESIGNS / "slip_stage_precision" / "slip_stage_precision.cir"


def test_precision_rectifier_op_amp_never_saturates(tmp_path):
    """The feedback diode D2 holds X3's output a diode drop below V(out) on the negative half-cycles.

    Without it (the first version of this design) V(drv) swung from -13.50 V to +0.72 V every cycle.
    """
    run = _tran_csv(PRECISION_NETLIST, tmp_path, "builtin", "drv", "env", "out")
    drv, env, out, time = run["vdrv"], run["venv"], run["vout"], run["time_s"]
    assert drv.min() > -2.0 and drv.max() < 2.0
    assert -0.8 < drv.min() < -0.4  # one forward drop below the -0.30 V trough of V(out)
    steady = time >= 40e-3
    peak = out[steady].max()
    assert peak == pytest.approx(0.300, abs=0.005)
    # the envelope holds at 85-98 % of the peak and does not overshoot it (R9 damps X3's loop)
    assert 0.8 * peak < env[steady].min() and env[steady].max() < peak


@pytest.mark.needs_ngspice
@pytest.mark.ngspice
def test_precision_rectifier_transient_against_ngspice(tmp_path):
    ours = _tran_csv(PRECISION_NETLIST, tmp_path, "builtin", "drv", "env")
    theirs = _tran_csv(PRECISION_NETLIST, tmp_path, "ngspice", "drv", "env")
    assert ours["time_s"] == pytest.approx(theirs["time_s"])
    for name in ("vdrv", "venv"):
        nrmse = np.sqrt(np.mean((ours[name] - theirs[name]) ** 2)) / np.ptp(theirs[name])
        assert nrmse < 0.01, name
    assert theirs["vdrv"].min() > -2.0
    plain = _tran_csv(DESIGNS / "slip_stage" / "slip_stage.cir", tmp_path, "ngspice", "env")
    steady = theirs["time_s"] >= 40e-3
    assert plain["venv"][steady].max() < 0.1 * theirs["venv"][steady].min()


# ------------------------------------------------------------- accelerometer
def test_accelerometer_corner():
    design = load_design(DESIGNS / "accelerometer_rc")
    spec = design.evaluate_spec()
    closed = 1 / (2 * math.pi * 32e3 * 10e-9)
    assert spec["fc_hz"].formula_value == pytest.approx(closed, rel=1e-12)
    # the corner is taken 3.01 dB below the peak on a grid starting at 1 Hz (-1.8e-5 dB there)
    assert spec["fc_hz"].measured_value == pytest.approx(closed, rel=2e-5)
    assert closed == pytest.approx(497.4, abs=0.05)  # reference-values.md
    assert design.tolerance_of("R1").relative == pytest.approx(0.15)
    assert design.tolerance_of("R1").distribution == "uniform"
    assert design.tolerance_of("C1").relative == pytest.approx(0.10)
    assert "R1" not in design.board_parts()


# ---------------------------------------------------------------- FSR channel
A, B, VS, VOFF, RW = -1.585, 4.267, 1.94, 1.78, 2200.0


def _fsr_closed_form(force, rw=RW):
    from circuitlab.sensors.fsr import bridge_constants, fsr_resistance

    c, d = bridge_constants(VS, 2.0, rw, output_offset=VOFF)
    return c / (rw + fsr_resistance(force, A, B)) - d


def test_fsr_dc_sweep_matches_bridge_closed_form():
    design = load_design(DESIGNS / "fsr_force_channel")
    forces = np.geomspace(0.2, 20, 25)
    ideal = operating_point(ideal_opamp_circuit(design.circuit), values={"F": forces})
    assert np.asarray(ideal.voltage("out")) == pytest.approx(_fsr_closed_form(forces), rel=1e-9, abs=1e-9)
    real = operating_point(design.circuit, values={"F": forces})  # TL074 with A0 = 2e5
    assert np.asarray(real.voltage("out")) == pytest.approx(_fsr_closed_form(forces), abs=5e-4)


def test_fsr_reproduces_table_row_and_thesis_levels():
    from circuitlab.sensors.fsr import table_2_2_1

    design = load_design(DESIGNS / "fsr_force_channel")
    spec = design.evaluate_spec()
    row = table_2_2_1()[0]  # tripod (human), thumb
    assert (row.a, row.b) == (A, B)
    published = row.parameters().vout(np.array([0.2, 1.0, 8.0]))
    ours = operating_point(design.circuit, values={"F": np.array([0.2, 1.0, 8.0])}).voltage("out")
    assert np.asarray(ours) == pytest.approx(published, abs=0.01)  # VS, VOFF rounded to 10 mV
    assert spec["vout_low_force_v"].measured_value == pytest.approx(float(_fsr_closed_form(0.2)), abs=5e-4)
    assert 3.6 < spec["vout_low_force_v"].measured_value < 3.9  # thesis: ~3.7-3.9 V
    assert spec["s_mean_v_per_n"].measured_value == pytest.approx(row.s_mean, abs=0.01)  # -0.37 V/N
    assert spec["gain"].formula_value == pytest.approx(2.0, rel=1e-12)


@pytest.mark.needs_ngspice
@pytest.mark.ngspice
def test_fsr_operating_points_against_ngspice(tmp_path):
    design = load_design(DESIGNS / "fsr_force_channel")
    forces = (0.2, 8.0)
    ours = np.asarray(operating_point(design.circuit, values={"F": np.array(forces)}).voltage("out"))
    for force, value in zip(forces, ours):
        result = _ngspice(design.netlist_path, f"alterparam F={force}\nreset\nop\nprint v(out)\n", tmp_path)
        assert value == pytest.approx(result["v(out)"], abs=1e-5)
