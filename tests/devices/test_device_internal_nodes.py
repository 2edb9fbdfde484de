"""Devices' internal nodes (behind RB/RC/RE, RD/RS, a diode's RS) as unknowns of the linear analyses.

The agreement with ngspice 39 (AC to 1e-6 up to 100 MHz, output noise to 1e-5) of the
common-emitter stage with RB/RC/RE, the JFET follower and the NMOS stage with RD/RS and the
diode with RS is tests/devices/test_semiconductor_circuits.py.  Here: the structure the analyses
rely on.  Oracles: the Schur complement of the extended system onto the circuit's own
unknowns at DC is the folded terminal stamp (exact for ``G``, as
:func:`circuitlab.devices.semiconductor.terminal_admittance` computes it independently), and a
batch of values gives each sample's own one-circuit result.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.mna import assemble
from circuitlab.analysis.small_signal import linearize
from circuitlab.netlist.circuit import read_spice

DATA = Path(__file__).resolve().parent.parent / "data" / "devices"
_spec = importlib.util.spec_from_file_location("generate_ngspice_circuits",
                                               DATA / "generate_ngspice_circuits.py")
generator = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(generator)  # type: ignore[union-attr]
CIRCUITS = {case[0]: case for case in generator.CIRCUITS}


def _circuit(name: str):
    return read_spice(CIRCUITS[name][1] + ".end\n")


@pytest.mark.parametrize("name, expected", [
    ("common_emitter_rb", ["q1#c", "q1#b", "q1#e"]),
    ("jfet_source_follower", ["j1#d", "j1#s"]),
    ("nmos_common_source_rdrs", ["m1#d", "m1#s"]),
    ("diode_rs", ["d1#anode"]),
    ("common_emitter", []),
    ("jfet_common_source", []),
])
def test_internal_nodes_follow_the_circuit_unknowns(name: str, expected: list[str]) -> None:
    flat = _circuit(name).flatten()
    system = assemble(flat, linearize(flat))
    assert list(system.internal_nodes) == expected
    assert list(system.internal_nodes.values()) == list(range(flat.size, flat.size + len(expected)))
    assert system.size == flat.size + len(expected)


@pytest.mark.parametrize("name", ["common_emitter_rb", "jfet_source_follower", "nmos_common_source_rdrs",
                                  "diode_rs"])
def test_eliminated_internal_nodes_give_the_folded_conductances(name: str) -> None:
    flat = _circuit(name).flatten()
    linearization = linearize(flat)
    extended = assemble(flat, linearization).G
    folded = assemble(flat, {key: {k: v for k, v in values.items() if not k.startswith("internal:")}
                             for key, values in linearization.items()}).G
    n = flat.size
    schur = extended[:n, :n] - extended[:n, n:] @ np.linalg.solve(extended[n:, n:], extended[n:, :n])
    scale = np.abs(folded).max()
    np.testing.assert_allclose(schur, folded, rtol=0, atol=1e-12 * scale)


def test_a_batch_keeps_the_internal_nodes_of_every_sample() -> None:
    circuit = _circuit("common_emitter_rb")
    frequencies = np.array(generator.FREQUENCIES)
    values = np.array([4.0e3, 4.7e3, 5.6e3])
    batch = ac_analysis(circuit, node="c", frequencies=frequencies, values={"rc": values}).response
    for k, value in enumerate(values):
        one = ac_analysis(circuit, node="c", frequencies=frequencies, values={"rc": value}).response
        np.testing.assert_allclose(batch[k], one, rtol=1e-12, atol=0)
