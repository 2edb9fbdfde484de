"""Boards of independent channels: DC and AC solved per component, against ngspice and the whole system.

A board whose channels share only ground has block-diagonal MNA equations.  The DC solver
solves one copy of each class of bit-identical channels (``nonlinear._replicas``) and factors
the blocks of different channels apart (``nonlinear._BlockJacobian``); the AC analysis solves
only the channels that reach the output (``ac._output_part``).  Oracles: ngspice 39 run now
(the live engine of :mod:`circuitlab.analysis.ngspice`), each channel solved alone as a small
circuit (the dense path, untouched by the split), the whole sparse system (the split
disabled), and scipy's connected components.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from circuitlab.analysis import ac as ac_module
from circuitlab.analysis import nonlinear
from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.components import Blocks, CooMatrix
from circuitlab.netlist.flatten import component_labels
from circuitlab.analysis.op import operating_point
from circuitlab.errors import AnalysisError, ConvergenceError
from circuitlab.netlist.circuit import Circuit
from support import DESIGNS, ROOT

TL074 = DESIGNS / "lib" / "tl074.lib"

#: the slip stage of benchmarks/bench_board.py (C1/R1 high-pass, gain 1 + R5/R4, Sallen-Key,
#: 1N4148 into R6 || C6)
SLIP_CHANNEL = """.subckt SLIPCH in out env
C1 in n1 10n
R1 n1 0 15k
X1 n1 fb o1 TL074
R4 fb 0 1.5k
R5 o1 fb 100k
C2 o1 a 10n
C3 a b 10n
R2 a out 12k
R3 b 0 47k
X2 b out out TL074
D1 out env D1N4148
R6 env 0 100k
C6 env 0 100n
.ends SLIPCH
"""

#: a DC-coupled channel whose diode conducts: V(o1) = 7.67 V(n1), the envelope one diode drop below
BIASED_CHANNEL = """.subckt BIASCH in out env
R1 in n1 15k
R2 n1 0 47k
X1 n1 fb o1 TL074
R4 fb 0 1.5k
R5 o1 fb 10k
D1 o1 env D1N4148
R6 env 0 100k
C6 env 0 100n
R7 o1 out 1k
C7 out 0 10n
.ends BIASCH
"""

MODEL = ".model D1N4148 D(Is=2.52n Rs=0.568 N=1.752 Cjo=4p M=0.4 tt=20n)"


def slip_board(channels: int) -> str:
    """The benchmark board: ``channels`` slip stages, each with its own 5 mV source."""
    lines = [f"* slip board, {channels} channels", MODEL, f".include {TL074}", SLIP_CHANNEL]
    for k in range(1, channels + 1):
        lines += [f"V{k} in{k} 0 dc 0 ac 1 sin(0 5m 1.5k)", f"X{k} in{k} out{k} env{k} SLIPCH"]
    return "\n".join(lines) + "\n.end\n"


def biased_board(levels: list[float]) -> str:
    """One biased channel per DC input level (equal levels: identical channels)."""
    lines = [f"* biased board, {len(levels)} channels", MODEL, f".include {TL074}", BIASED_CHANNEL]
    for k, level in enumerate(levels, start=1):
        lines += [f"V{k} in{k} 0 dc {level!r} ac 1", f"X{k} in{k} out{k} env{k} BIASCH"]
    return "\n".join(lines) + "\n.end\n"


IDENTICAL = [0.2] * 16                                         # 144 unknowns: the split applies
DISTINCT = [0.02 + 0.015 * k for k in range(16)]               # no two channels alike


def test_the_boards_take_the_split_path() -> None:
    """The boards are large enough for the split, and the DC system is kept as triplets."""
    for text in (biased_board(IDENTICAL), slip_board(16)):
        flat = Circuit.from_spice(text).flatten()
        system = nonlinear.build_system(flat, sparse=None, split=True)
        assert system.size >= nonlinear.REPLICAS_FROM
        assert isinstance(system.G, CooMatrix)
        # each channel one component or more (the slip stage's capacitors cut it at DC)
        assert nonlinear._dc_blocks(system).count in (16, 48)
        # the same matrices as the dense stamper's, bit for bit
        dense = nonlinear.build_system(flat, sparse=False)
        np.testing.assert_array_equal(system.G.toarray(), dense.G)
        np.testing.assert_array_equal(system.C.toarray(), dense.C)


@pytest.mark.parametrize("levels", [IDENTICAL, DISTINCT], ids=["identical", "distinct"])
def test_each_channel_equals_the_channel_solved_alone(levels: list[float]) -> None:
    """Copies (identical) and blocks (distinct): every channel as the dense solve of it alone."""
    board = operating_point(Circuit.from_spice(biased_board(levels)))
    for k, level in enumerate(levels, start=1):
        alone = operating_point(Circuit.from_spice(biased_board([level])))
        for node in ("n1", "fb", "o1"):
            assert board.voltage(f"X{k}.{node}") == pytest.approx(alone.voltage(f"X1.{node}"),
                                                                   rel=1e-9, abs=1e-12)
        for node in ("out", "env"):
            assert board.voltage(f"{node}{k}") == pytest.approx(alone.voltage(f"{node}1"),
                                                                 rel=1e-9, abs=1e-12)
        assert board.current(f"V{k}") == pytest.approx(alone.current("V1"), rel=1e-9, abs=1e-15)
    assert max(board.voltage(f"env{k}") for k in range(1, len(levels) + 1)) > 0.3  # diodes conduct


@pytest.mark.parametrize("levels", [IDENTICAL, DISTINCT], ids=["identical", "distinct"])
def test_board_equals_the_whole_system(monkeypatch: pytest.MonkeyPatch, levels: list[float]) -> None:
    """The split solve against the whole board on the sparse Newton (split and copies disabled)."""
    circuit = Circuit.from_spice(biased_board(levels))
    split = operating_point(circuit)
    monkeypatch.setattr(nonlinear, "REPLICAS_FROM", 10**9)
    flat = circuit.flatten()
    system = nonlinear.build_system(flat, sparse=None)  # sparse G: the Jacobian of sparse.py
    b = system.rhs(nonlinear.source_values(system, waveforms=nonlinear.dc_waveforms(system)))
    whole, info = nonlinear.solve_dc(system, b)
    np.testing.assert_allclose(split.solution, whole[:flat.size], rtol=1e-9, atol=1e-12)
    assert split.info["iterations"] == info["iterations"]


@pytest.mark.needs_ngspice
@pytest.mark.parametrize("text", [biased_board(IDENTICAL), biased_board(DISTINCT), slip_board(16)],
                         ids=["identical", "distinct", "slip16"])
def test_board_operating_point_matches_ngspice(text: str) -> None:
    circuit = Circuit.from_spice(text)
    ours = operating_point(circuit)
    theirs = operating_point(circuit, engine="ngspice")
    assert ours.info["method"] == "newton"
    # ngspice stops Newton at its RELTOL = 1e-3 criterion: its envelope nodes (100k behind the
    # diode) sit 5e-6 relative from the converged point, for one channel alone as well
    for node, value in ours.voltages.items():
        assert theirs.voltage(node) == pytest.approx(value, rel=2e-5, abs=1e-9), node
    for element, value in ours.currents.items():
        assert theirs.current(element) == pytest.approx(value, rel=2e-5, abs=1e-12), element


@pytest.mark.needs_ngspice
@pytest.mark.parametrize("text, node", [(slip_board(16), "out16"), (biased_board(DISTINCT), "out5")],
                         ids=["slip16", "distinct"])
def test_board_ac_matches_ngspice(text: str, node: str) -> None:
    circuit = Circuit.from_spice(text)
    options = dict(node=node, fstart=1, fstop=1e6, points_per_decade=10)
    ours = ac_analysis(circuit, **options)
    theirs = ac_analysis(circuit, engine="ngspice", **options)
    assert ours.solver.G.shape[-1] < 16  # one channel of the board was solved
    np.testing.assert_allclose(theirs.magnitude_db, ours.magnitude_db, rtol=0, atol=1e-4)
    np.testing.assert_allclose(theirs.phase_deg(), ours.phase_deg(), rtol=0, atol=1e-3)


@pytest.mark.parametrize("linear", [False, True], ids=["linearized", "linear"])
def test_board_ac_equals_the_whole_sparse_system(monkeypatch: pytest.MonkeyPatch, linear: bool) -> None:
    """The output's channel alone against the whole board on the sparse sweep.

    Linearized (diodes, TL074): the channel's elements assembled alone; linear (a resistor for
    the diode, ideal op-amps): the channel's block of the dense matrices.
    """
    text = biased_board(DISTINCT)
    if linear:
        text = text.replace("D1 o1 env D1N4148", "RD o1 env 1k")
    circuit = Circuit.from_spice(text)
    frequency = np.logspace(0, 6, 61)
    part = ac_analysis(circuit, node="env7", frequencies=frequency, ideal_opamps=linear)
    monkeypatch.setattr(ac_module, "SPLIT_UP_TO", 0)
    monkeypatch.setattr(ac_module, "_output_circuit", lambda *arguments: None)
    whole = ac_analysis(circuit, node="env7", frequencies=frequency, ideal_opamps=linear)
    assert whole.solver.pencil is not None and part.solver.pencil is None
    assert part.solver.G.shape == (9 - linear, 9 - linear)  # one channel (with D1's internal node)
    np.testing.assert_allclose(part.response, whole.response, rtol=1e-9, atol=0)
    np.testing.assert_allclose(part.solver.derivative(), whole.solver.derivative(), rtol=1e-7)
    np.testing.assert_allclose(part.solver.evaluate(np.array([123.0])),
                               whole.solver.evaluate(np.array([123.0])), rtol=1e-9)
    assert part.metadata["notes"] == whole.metadata["notes"]


@pytest.mark.parametrize("linear", [False, True], ids=["linearized", "linear"])
def test_a_singular_channel_elsewhere_is_still_reported(linear: bool) -> None:
    """+1k and -1k from node y to ground cancel: the error names y, as for the whole system.

    Linearized: the DC operating point already fails there; linear: the other channels' blocks
    are solved at the first frequency, and the singular one sends the sweep to the whole system.
    """
    text = biased_board(DISTINCT).replace(".end\n", "Rp y 0 1k\nRm y 0 -1k\nIy 0 y 1m ac 1\n.end\n")
    if linear:
        text = text.replace("D1 o1 env D1N4148", "RD o1 env 1k")
    with pytest.raises(AnalysisError, match="the voltage of node 'y' is not determined"):
        ac_analysis(Circuit.from_spice(text), node="out3", frequencies=[10.0, 100.0], ideal_opamps=linear)


def test_a_failing_copy_solve_reports_as_the_whole_system(monkeypatch: pytest.MonkeyPatch) -> None:
    """Newton limited to 3 iterations and no aids fails; the message is the whole system's."""
    circuit = Circuit.from_spice(biased_board(IDENTICAL))
    options = dict(max_iterations=3, aids=())
    with pytest.raises(ConvergenceError) as split:
        operating_point(circuit, **options)
    monkeypatch.setattr(nonlinear, "REPLICAS_FROM", 10**9)
    with pytest.raises(ConvergenceError) as whole:
        operating_point(circuit, **options)
    assert str(split.value) == str(whole.value)


@pytest.mark.parametrize("nodeset", ["v(X4.o1)=1.2", "v(X4.o1)=1.2 v(X9.o1)=1.2"], ids=["one", "two"])
def test_nodeset_channels_are_solved_as_the_whole_system(monkeypatch: pytest.MonkeyPatch,
                                                         nodeset: str) -> None:
    """A .nodeset hold makes its channels differ from the others (held first, then released)."""
    circuit = Circuit.from_spice(biased_board(IDENTICAL).replace(".end\n", f".nodeset {nodeset}\n.end\n"))
    split = operating_point(circuit)
    monkeypatch.setattr(nonlinear, "REPLICAS_FROM", 10**9)
    whole = operating_point(circuit)
    np.testing.assert_allclose(split.solution, whole.solution, rtol=1e-9, atol=1e-12)
    assert split.voltage("env4") == pytest.approx(split.voltage("env1"), rel=1e-9)


def test_channels_that_differ_in_one_value_are_not_copies() -> None:
    """R6 of channel 9 is 10 % larger: that channel is solved apart, the other 15 as copies."""
    text = biased_board(IDENTICAL).replace("X9 in9 out9 env9 BIASCH", "X9 in9 out9 env9 BIASCH2")
    text = text.replace(".end\n", BIASED_CHANNEL.replace("BIASCH", "BIASCH2")
                        .replace("R6 env 0 100k", "R6 env 0 110k") + ".end\n")
    flat = Circuit.from_spice(text).flatten()
    system = nonlinear.build_system(flat, sparse=None, split=True)
    b = system.rhs(nonlinear.source_values(system, waveforms=nonlinear.dc_waveforms(system)))
    held = np.full(system.size, np.nan)
    keep, copies = nonlinear._replicas(system, b, np.zeros(system.size), held)
    assert keep.size == 2 * 9 and sum(targets.shape[0] for targets, _ in copies) == 14
    point = operating_point(Circuit.from_spice(text))
    other = operating_point(Circuit.from_spice(biased_board([0.2])))
    assert point.voltage("env3") == pytest.approx(other.voltage("env1"), rel=1e-9)
    assert point.voltage("env9") > point.voltage("env3") * 1.0001  # the larger R6 holds more


def test_component_labels_match_scipy() -> None:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(7)
    for size, edges in ((1, 0), (50, 20), (200, 150), (500, 499), (300, 1000)):
        rows = rng.integers(0, size, edges)
        columns = rng.integers(0, size, edges)
        labels = component_labels(size, rows, columns)
        count, theirs = connected_components(coo_matrix((np.ones(edges), (rows, columns)),
                                                        shape=(size, size)), directed=False)
        assert np.unique(labels).size == count
        # the same partition, each labelled by its smallest vertex
        for component in range(count):
            members = np.flatnonzero(theirs == component)
            assert np.all(labels[members] == members.min())
    chain = np.arange(999)
    assert np.all(component_labels(1000, chain, chain + 1) == 0)  # a long path: one component


def test_coo_matrix_and_blocks_against_dense() -> None:
    rng = np.random.default_rng(3)
    labels = np.repeat(np.arange(0, 30, 3), 3)[rng.permutation(30)]  # ten components of three
    blocks = Blocks.from_labels(labels)
    assert blocks.count == 10 and blocks.largest == 3
    same = labels[:, None] == labels[None, :]
    rows, columns = np.nonzero(same & (rng.random((30, 30)) < 0.7))
    rows, columns = np.concatenate([rows, np.arange(30), rows[:5]]), np.concatenate(
        [columns, np.arange(30), columns[:5]])  # a diagonal, and duplicates to be summed
    values = rng.normal(size=rows.size)
    matrix = CooMatrix(30, rows, columns, values)
    dense = np.zeros((30, 30))
    np.add.at(dense, (rows, columns), values)
    np.testing.assert_array_equal(matrix.toarray(), dense)
    x = rng.normal(size=30)
    np.testing.assert_allclose(matrix @ x, dense @ x, rtol=1e-12, atol=1e-12)
    for index, block in zip(blocks.groups, blocks.gather(dense)):
        np.testing.assert_array_equal(matrix.blocks(index), block)
    rhs = rng.normal(size=30)
    np.testing.assert_allclose(blocks.solve(blocks.gather(dense), rhs), np.linalg.solve(dense, rhs),
                               rtol=1e-9, atol=1e-9)
    keep = np.flatnonzero(labels == labels[0])
    np.testing.assert_array_equal(matrix.submatrix(keep).toarray(), dense[np.ix_(keep, keep)])


def test_board_commands_do_not_import_scipy_sparse(tmp_path) -> None:
    """op and ac of the 64-channel slip board stay on numpy (importing scipy.sparse costs ~0.1 s)."""
    board = tmp_path / "board64.cir"
    board.write_text(slip_board(64))
    script = (
        "import sys\n"
        "from circuitlab.cli.main import main\n"
        f"assert main(['op', {str(board)!r}]) == 0\n"
        f"assert main(['ac', {str(board)!r}, '--node', 'out64', '-o', {str(tmp_path / 'ac.csv')!r}]) == 0\n"
        "print(sorted(name for name in sys.modules if name.startswith('scipy.sparse')))\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT,
                          check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]"
