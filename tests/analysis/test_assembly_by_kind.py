"""The sparse MNA assembly that stamps resistors and capacitors per kind (index arrays).

Oracles: the conductance and capacitance matrices written out from the element values with
numpy (an RC network of random values, independent of any stamp), exactly; the per-element
stamp loop (``assemble(..., sparse=False)``, dense) to 1e-15 relative; and the per-element
path's located error for a value whose conductance is not finite.
"""

from __future__ import annotations

import numpy as np
import pytest

from circuitlab.analysis import mna
from circuitlab.analysis.mna import assemble
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit

SECTIONS = 150  # 150 resistors and 150 capacitors: above mna._BY_KIND_FROM and the sparse threshold


def random_network(seed: int = 7) -> tuple[str, np.ndarray, np.ndarray, list[tuple[int, int]]]:
    """A ladder with random R and C values, extra resistors between random nodes and a
    voltage source in the middle of the card list; returns text, R and C values, R node pairs."""
    rng = np.random.default_rng(seed)
    resistances = rng.uniform(100.0, 1e5, SECTIONS + 20)
    capacitances = rng.uniform(1e-12, 1e-6, SECTIONS)
    pairs = [(index, index + 1) for index in range(SECTIONS)]
    pairs += [tuple(int(k) for k in rng.integers(0, SECTIONS + 1, 2)) for _ in range(20)]
    lines = ["* random RC network"]
    for index, (a, b) in enumerate(pairs):
        lines.append(f"R{index} n{a} n{b} {float(resistances[index])!r}")
        if index < SECTIONS:
            lines.append(f"C{index} n{index + 1} 0 {float(capacitances[index])!r}")
        if index == SECTIONS // 2:
            lines.append("V1 n0 0 dc 1 ac 1")
    return "\n".join(lines) + "\n.end\n", resistances, capacitances, pairs


def test_by_kind_matrices_equal_the_written_out_network():
    text, resistances, capacitances, pairs = random_network()
    flat = Circuit.from_spice(text).flatten()
    system = assemble(flat, sparse=None)
    assert hasattr(system.G, "indptr"), "the network should take the sparse path"
    n = flat.size
    G = np.zeros((n, n))
    C = np.zeros((n, n))
    for (a, b), resistance in zip(pairs, resistances):
        i, j = flat.node(f"n{a}"), flat.node(f"n{b}")
        for row, column, sign in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
            if row >= 0 and column >= 0:
                G[row, column] += sign / resistance
    for index, capacitance in enumerate(capacitances):
        node = flat.node(f"n{index + 1}")
        C[node, node] += capacitance
    branch = flat.branch_of("V1")
    source = flat.node("n0")
    G[source, branch] += 1
    G[branch, source] += 1
    np.testing.assert_allclose(system.G.toarray(), G, rtol=1e-13, atol=0)
    np.testing.assert_array_equal(system.C.toarray(), C)
    dense = assemble(flat, sparse=False)
    np.testing.assert_allclose(system.G.toarray(), dense.G, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(system.C.toarray(), dense.C)
    np.testing.assert_array_equal(system.b_dc, dense.b_dc)


def test_by_kind_entries_keep_the_per_element_order(monkeypatch):
    """The CSC matrices are those of the per-element loop (same entries, same order: bitwise)."""
    text, *_ = random_network(seed=11)
    flat = Circuit.from_spice(text).flatten()
    by_kind = assemble(flat, sparse=True)
    monkeypatch.setattr(mna, "_BY_KIND_FROM", 10**9)  # every element through its own stamp call
    per_element = assemble(flat, sparse=True)
    for ours, theirs in ((by_kind.G, per_element.G), (by_kind.C, per_element.C)):
        np.testing.assert_array_equal(ours.indptr, theirs.indptr)
        np.testing.assert_array_equal(ours.indices, theirs.indices)
        np.testing.assert_array_equal(ours.data, theirs.data)


def test_a_conductance_beyond_range_names_its_resistor():
    text, *_ = random_network()
    lines = text.splitlines()
    number = next(k for k, line in enumerate(lines) if line.startswith("R40 "))
    words = lines[number].split()
    lines[number] = " ".join(words[:3] + ["1e-320"])
    flat = Circuit.from_spice("\n".join(lines) + "\n", name="net.cir").flatten()
    with pytest.raises(AnalysisError) as caught:
        assemble(flat, sparse=None)
    assert str(caught.value) == (
        f"net.cir:{number + 1}: R40: resistor R40 stamps a conductance that is not a finite number "
        "(its value is too close to zero or too large for floating point, about 1e-308 to 1.8e308)")


def test_a_batch_of_values_takes_the_per_element_path():
    text, resistances, *_ = random_network()
    flat = Circuit.from_spice(text).flatten({"R3": np.array([resistances[3], 2 * resistances[3]])})
    system = assemble(flat, sparse=None)
    assert system.batch_shape == (2,)
    i, j = flat.node("n3"), flat.node("n4")
    np.testing.assert_allclose(system.G[1, i, j] - system.G[0, i, j], 0.5 / resistances[3], rtol=1e-12)
