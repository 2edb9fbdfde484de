"""A circuit that fills: an RC mesh with a supply rail and controlled sources, on the sparse path.

Ladders and boards of channels do not fill under any sensible ordering; a 2-D mesh does, a rail
tied to many nodes is a dense row (ordered last), and a voltage source and a VCVS put zeros on
the diagonal (pivots off the diagonal).  Oracles: ngspice 39 run now on the same netlist (op and
AC), the dense solvers on the same equations, and the transient's dense strategy.
"""

from __future__ import annotations

import numpy as np
import pytest

from circuitlab.analysis import op as op_module
from circuitlab.analysis import sparse, tran_sparse
from circuitlab.analysis.ac import ac_analysis
from circuitlab.analysis.op import operating_point
from circuitlab.analysis.tran import transient
from circuitlab.netlist.circuit import Circuit

SIDE = 34  # 1,156 mesh nodes: above the dense op's 1,000 unknowns


def mesh_netlist(side: int = SIDE) -> str:
    """``side x side`` resistor mesh, a capacitor to ground at every node, a 2 V rail through
    100k to every 3rd node, a 1 V source at one corner and a VCVS buffer of the centre node."""
    lines = [f"* RC mesh {side} x {side}", "VIN m0_0 0 dc 1 ac 1", "VRAIL rail 0 dc 2"]
    for row in range(side):
        for column in range(side):
            node = f"m{row}_{column}"
            if column + 1 < side:
                lines.append(f"RH{row}_{column} {node} m{row}_{column + 1} {1000 + 7 * ((row + column) % 5)}")
            if row + 1 < side:
                lines.append(f"RV{row}_{column} {node} m{row + 1}_{column} {1200 + 11 * ((row * column) % 3)}")
            lines.append(f"C{row}_{column} {node} 0 {1 + (row + 2 * column) % 4}n")
            if (row * side + column) % 3 == 1:
                lines.append(f"RR{row}_{column} rail {node} 100k")
    centre = f"m{side // 2}_{side // 2}"
    lines += [f"E1 buf 0 {centre} 0 2", "RL buf 0 10k", f"RG m{side - 1}_{side - 1} 0 5k"]
    return "\n".join(lines) + "\n.end\n"


@pytest.fixture(autouse=True)
def kernels_always(monkeypatch: pytest.MonkeyPatch) -> None:
    """The compiled kernels without the ahead-of-time build too (numba's JIT then)."""
    monkeypatch.setattr(sparse, "JIT_FROM", 0.0)


@pytest.fixture(scope="module")
def mesh() -> Circuit:
    return Circuit.from_spice(mesh_netlist())


def test_the_mesh_takes_the_sparse_path_and_fills(mesh: Circuit) -> None:
    flat = mesh.flatten()
    assert flat.size > op_module.DENSE_UP_TO  # sparse even without the compiled kernels
    from circuitlab.analysis.mna import assemble

    system = assemble(flat, sparse=None)
    assert sparse.is_sparse(system.G)
    pencil = sparse.Pencil(system.G, system.C)
    q, estimate = sparse.ordering(pencil.matrix(1.0), pencil.key)
    assert q is not None and sorted(q.tolist()) == list(range(flat.size))
    # a mesh fills, unlike a ladder: L alone holds more than twice A's off-diagonal entries
    assert estimate > 2 * (pencil.nnz - flat.size)
    rail = flat.node("rail")
    assert q[-1] == rail  # 385 neighbours, more than 10 sqrt(n): a dense row, ordered last


def test_mesh_operating_point_equals_the_dense_solve(mesh: Circuit, monkeypatch: pytest.MonkeyPatch) -> None:
    ours = operating_point(mesh)
    monkeypatch.setattr(sparse, "SPARSE_FROM", 10**9)
    dense = operating_point(mesh)
    for node, value in dense.voltages.items():
        assert ours.voltage(node) == pytest.approx(value, rel=1e-10, abs=1e-13), node


@pytest.mark.needs_ngspice
def test_mesh_operating_point_matches_ngspice(mesh: Circuit) -> None:
    ours = operating_point(mesh)
    theirs = operating_point(mesh, engine="ngspice")
    for node, value in ours.voltages.items():
        assert theirs.voltage(node) == pytest.approx(value, rel=1e-6, abs=1e-9), node
    for element in ("VIN", "VRAIL", "E1"):
        assert theirs.current(element) == pytest.approx(ours.current(element), rel=1e-6, abs=1e-12)


@pytest.mark.needs_ngspice
@pytest.mark.parametrize("node", ["buf", f"m{SIDE - 1}_{SIDE - 1}"])
def test_mesh_ac_matches_ngspice(mesh: Circuit, node: str) -> None:
    options = dict(node=node, fstart=10, fstop=1e7, points_per_decade=5)
    ours = ac_analysis(mesh, **options)
    theirs = ac_analysis(mesh, engine="ngspice", **options)
    assert ours.solver.pencil is not None  # the sparse sweep
    np.testing.assert_allclose(theirs.magnitude_db, ours.magnitude_db, rtol=0, atol=1e-5)
    np.testing.assert_allclose(theirs.phase_deg(), ours.phase_deg(), rtol=0, atol=1e-4)


def test_mesh_transient_sparse_equals_dense(mesh: Circuit, monkeypatch: pytest.MonkeyPatch) -> None:
    text = mesh_netlist(12).replace("VIN m0_0 0 dc 1 ac 1", "VIN m0_0 0 dc 0 pulse(0 1 0 1u 1u 5u 20u)")
    circuit = Circuit.from_spice(text)
    options = dict(stop=2e-5, step=2e-7, nodes=["buf", "m11_11"])
    ours = transient(circuit, **options)
    assert ours.metadata["kernel_strategy"] == "sparse"
    monkeypatch.setattr(tran_sparse, "SPARSE_FROM", 10**9)
    dense = transient(circuit, **options)
    assert dense.metadata["kernel_strategy"] == "dense"
    np.testing.assert_allclose(ours.time, dense.time, rtol=1e-12, atol=0)
    for node in ("buf", "m11_11"):
        np.testing.assert_allclose(ours.voltage(node), dense.voltage(node), rtol=1e-9, atol=1e-12)
