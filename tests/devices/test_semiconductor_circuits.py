"""Transistor amplifiers through circuitlab's op, ac and noise against ngspice 39.

A common-emitter BJT stage (with and without the series resistances RB, RC, RE), an NMOS
common-source stage, an n-JFET source follower and an n-JFET common-source stage (netlists in
tests/data/devices/generate_ngspice_circuits.py; ngspice's results checked in as
ngspice_circuits.json, and rerun live when ngspice is installed).  circuitlab uses the
exact SI k and q, ngspice CODATA 2014 (k/q lower by 3.4e-7), so the BJT stages agree to
about 1 uV and 1e-6 relative, not to the bit (the FET stages, whose currents are no
exponentials, to 1e-13); ngspice runs with tightened tolerances (its default reltol and
vntol leave its operating point up to 40 uV from the solution).  Tolerances: 5 uV,
gains 1e-6 and noise densities 1e-5 relative, up to 100 MHz (measured at most
4.1e-7 and 2.8e-7).  With series resistances the
small-signal system keeps the devices' internal nodes (``q1#b``) as unknowns, as ngspice's
does: the CE stage with RB = 100 ohm agrees to 3.5e-7 at 100 MHz (it was 1.3e-2 at 1 MHz
with the resistances folded into the terminals) and its output noise, with RB's, RC's,
RE's thermal noise between terminal and internal node, to 2.5e-7 (was 6.5 % low); the
JFET follower with RD = 20, RS = 10 ohm to 2e-14 (AC) and 1.7e-7 (noise; was 1.3 % low).
"""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.noise import noise_analysis
from circuitlab.analysis.op import operating_point
from circuitlab.netlist.circuit import read_spice

DATA = Path(__file__).resolve().parent.parent / "data" / "devices"
_spec = importlib.util.spec_from_file_location("generate_ngspice_circuits",
                                               DATA / "generate_ngspice_circuits.py")
generator = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(generator)  # type: ignore[union-attr]
CHECKED_IN = {c["name"]: c for c in
              json.loads((DATA / "ngspice_circuits.json").read_text(encoding="utf-8"))["circuits"]}
HAVE_NGSPICE = shutil.which("ngspice") is not None
VOLTAGE_ATOL = 5e-6
GAIN_RTOL = 1e-6
NOISE_RTOL = 1e-5


def _compare(name, netlist, output, nodes, reference) -> None:
    circuit = read_spice(netlist + ".end\n")
    op = operating_point(circuit)
    names = op.flat.nodes
    for node in nodes:
        value = float(op.solution[names.index(node)])
        assert abs(value - reference["op"][node]) <= VOLTAGE_ATOL, (name, node, value,
                                                                  reference["op"][node])
    frequencies = np.array(generator.FREQUENCIES)
    response = ac_analysis(circuit, node=output, frequencies=frequencies).response
    expected = np.array(reference["ac_real"]) + 1j * np.array(reference["ac_imag"])
    np.testing.assert_allclose(response, expected, rtol=GAIN_RTOL, atol=0.0, err_msg=name)
    noise = noise_analysis(circuit, node=output, source="vin",
                           frequencies=np.array(generator.NOISE_FREQUENCIES))
    np.testing.assert_allclose(noise.output_density, reference["onoise"], rtol=NOISE_RTOL,
                               atol=0.0, err_msg=f"{name} output noise")


@pytest.mark.parametrize("case", generator.CIRCUITS, ids=lambda case: case[0])
def test_checked_in_ngspice_amplifiers(case) -> None:
    name, netlist, output, nodes = case
    _compare(name, netlist, output, nodes, CHECKED_IN[name])


@pytest.mark.skipif(not HAVE_NGSPICE, reason="ngspice is not installed")
@pytest.mark.parametrize("case", generator.CIRCUITS, ids=lambda case: case[0])
def test_live_ngspice_amplifiers(case) -> None:
    name, netlist, output, nodes = case
    _compare(name, netlist, output, nodes, generator.run(netlist, output, nodes))


def test_transistor_cards_round_trip() -> None:
    from circuitlab.netlist.spice import write_spice

    text = ("t\nvcc vcc 0 5\nq1 vcc b 0 sub qm 2 m=3\nq2 vcc b 0 qm area=1.5\nj1 vcc b 0 jm 2\n"
            "m1 vcc b 0 0 nm l=2u w=20u as=4p ad=5p m=2\n.model qm npn(is=1e-15)\n"
            ".model jm njf(vto=-2)\n.model nm nmos(vto=0.7)\n.end\n")
    circuit = read_spice(text)
    written = write_spice(circuit)
    for line in ("q1 vcc b 0 sub qm area=2 m=3", "q2 vcc b 0 qm area=1.5", "j1 vcc b 0 jm area=2",
                 "m1 vcc b 0 0 nm l=2u w=20u ad=5p as=4p m=2"):
        assert line in written.lower(), (line, written)
    assert read_spice(written).elements == circuit.elements


@pytest.mark.parametrize("text, message", [
    ("m1 d g s nm l=2u", "drain gate source bulk model"),
    ("m1 d g s 0 nm q=2", "unsupported MOSFET instance parameter 'q'"),
    ("q1 c b qm", "collector base emitter"),
    ("j1 d g s jm 2 3", "unexpected '3'"),
    ("q1 c b e qm off", "flag 'off'"),
])
def test_transistor_card_errors_are_located(text, message) -> None:
    from circuitlab.errors import NetlistError

    with pytest.raises(NetlistError, match=message) as caught:
        read_spice(f"t\nv1 d 0 1\n{text}\n.model nm nmos\n.end\n")
    assert ":3:" in str(caught.value) and "\n" not in str(caught.value)


def test_a_model_of_another_device_is_refused() -> None:
    from circuitlab.errors import NetlistError

    circuit = read_spice("t\nvcc c 0 5\nvb b 0 0.7\nq1 c b 0 nm\n.model nm nmos(vto=0.7)\n.end\n")
    with pytest.raises(NetlistError, match="not one of npn, pnp") as caught:
        operating_point(circuit)
    assert "\n" not in str(caught.value)


@pytest.mark.slow
def test_common_emitter_transient_against_ngspice() -> None:
    """The CE stage (RB, RC, RE, CJE, CJC, TF) driven by a 20 mV 100 kHz sine: v(c) over 30 us
    against ngspice's (tight tolerances, checked in): measured 1.3e-4 V on a 5.4 V swing
    (time discretisation and the SI/CODATA constants), bound 1e-3 V."""
    from circuitlab.analysis.tran import transient

    reference = np.array(json.loads((DATA / "ngspice_circuits.json").read_text(encoding="utf-8"))
                         ["transient"])
    circuit = read_spice(generator.TRANSIENT + ".end\n")
    result = transient(circuit, stop=generator.TRANSIENT_STOP, step=0.05e-6, max_step=0.02e-6,
                       nodes=["c"], reltol=1e-6, vntol=1e-9)
    simulated = np.interp(reference[:, 0], result.time, np.asarray(result.voltage("c")))
    assert np.ptp(reference[:, 1]) > 5.0  # the stage swings several volts: a real test
    assert np.max(np.abs(simulated - reference[:, 1])) <= 1e-3


@pytest.mark.slow
def test_nmos_transient_with_meyer_capacitances_against_ngspice() -> None:
    """An NMOS stage (TOX = 20 nm: Meyer gate capacitances, plus overlaps and CBD/CBS) driven
    by a 0.5 V 1 MHz sine: v(d) over 3 us against ngspice's (checked in): measured 1.4e-3 V
    on a 1.8 V swing (Meyer's non-conservative C dv integrated along each branch), bound
    5e-3 V."""
    from circuitlab.analysis.tran import transient

    reference = np.array(json.loads((DATA / "ngspice_circuits.json").read_text(encoding="utf-8"))
                         ["mos_transient"])
    circuit = read_spice(generator.MOS_TRANSIENT + ".end\n")
    result = transient(circuit, stop=generator.MOS_TRANSIENT_STOP, step=5e-9, max_step=2e-9,
                       nodes=["d"], reltol=1e-6, vntol=1e-9)
    simulated = np.interp(reference[:, 0], result.time, np.asarray(result.voltage("d")))
    assert np.ptp(reference[:, 1]) > 1.5
    assert np.max(np.abs(simulated - reference[:, 1])) <= 5e-3


@pytest.mark.slow
def test_jfet_transient_against_ngspice() -> None:
    """The JFET common-source stage (CGS, CGD depletion charges) driven by a 0.3 V 200 kHz sine:
    v(d) over 20 us against ngspice's (tight tolerances, checked in): measured 3.0e-5 V on a 7.2 V
    swing, bound 1e-3 V."""
    from circuitlab.analysis.tran import transient

    reference = np.array(json.loads((DATA / "ngspice_circuits.json").read_text(encoding="utf-8"))
                         ["jfet_transient"])
    circuit = read_spice(generator.JFET_TRANSIENT + ".end\n")
    result = transient(circuit, stop=generator.JFET_TRANSIENT_STOP, step=20e-9, max_step=10e-9,
                       nodes=["d"], reltol=1e-6, vntol=1e-9)
    simulated = np.interp(reference[:, 0], result.time, np.asarray(result.voltage("d")))
    assert np.ptp(reference[:, 1]) > 5.0  # a swing of several volts: a real test
    assert np.max(np.abs(simulated - reference[:, 1])) <= 1e-3
