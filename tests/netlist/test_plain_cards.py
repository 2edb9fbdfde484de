"""The plain-card paths of reading and flattening against the general ones (the oracle).

A card ``Xname n+ n- value`` of R, C, L, V or I with a plain number is read by
``Element.from_plain_card``, a finite value alone is flattened by ``Element.plain_value``, a
circuit without subcircuit instances is numbered in one pass, and the DC paths to ground are
found over arrays.  Each has a general path that does everything card by card: with those
forced here (``reference_paths``), every netlist of designs/, tests/data/ and ../shared (when
present), and random netlists of R, C, L, V and I cards, must give equal circuits (origins
too), flat circuits, numbering, warnings and one-line errors.
"""

from __future__ import annotations

import contextlib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circuitlab.errors import CircuitlabError
from circuitlab.netlist import flatten, registry
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.elements import Element
from support import DATA, DESIGNS, SHARED


@contextlib.contextmanager
def reference_paths():
    """Every plain-card path off: the card readers, evaluation, the expansion count and the walk."""
    patch = pytest.MonkeyPatch()
    try:
        patch.setattr(registry, "PLAIN_READERS", {})
        for kind in registry.KINDS:
            if "plain_value" in vars(kind):
                patch.setattr(kind, "plain_value", Element.plain_value)
            if "plain_card_value" in vars(kind):  # a table's plain rows flatten as elements
                patch.setattr(kind, "plain_card_value", Element.plain_card_value)
        patch.setattr(flatten, "_without_instances", lambda circuit: None)
        patch.setattr(flatten, "_grounded_at_dc", lambda flat: False)
        yield
    finally:
        patch.undo()


def outcome(action):
    """``(result, warnings, error)`` of ``action()``: the one-line error as text, if any."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result, error = action(), None
        except CircuitlabError as raised:
            result, error = None, f"{type(raised).__name__}: {raised}"
    return result, [f"{w.category.__name__}: {w.message}" for w in caught], error


def assert_same_elements(fast, slow) -> None:
    assert [type(e) for e in fast] == [type(e) for e in slow]
    assert [vars(e) for e in fast] == [vars(e) for e in slow]  # the origins (not part of ==) too


def assert_same_circuit(fast: Circuit, slow: Circuit) -> None:
    assert fast == slow
    assert vars(fast) == vars(slow)
    assert_same_elements(fast.elements, slow.elements)
    for mine, theirs in zip(fast.subcircuits, slow.subcircuits):
        assert_same_elements(mine.elements, theirs.elements)


# the FlatCircuit properties as they were computed element by element (the oracle)
def reference_branch_index(flat) -> dict:
    index = len(flat.nodes)
    result = {}
    for item in flat.elements:
        count = item.element.branch_count
        result[item.path.lower()] = tuple(range(index, index + count))
        index += count
    return result


def reference_is_linear(flat) -> bool:
    return all(item.element.linear and not (registry.is_opamp(item.element) and item.element.level == "limited"
                                            and not item.values.get("ideal"))
               for item in flat.elements)


def assert_same_flat(fast, slow) -> None:
    assert fast == slow
    assert [vars(f) for f in fast.elements] == [vars(f) for f in slow.elements]
    assert_same_elements([f.element for f in fast.elements], [f.element for f in slow.elements])
    nodes = {node.lower(): i for i, node in enumerate(slow.nodes)}
    assert fast.node_index == slow.node_index == nodes
    written = {name for item in slow.elements for name in item.nodes}
    assert fast.terminal_index == {name: slow.node(name) for name in written}
    assert fast.branch_index == reference_branch_index(slow)
    assert fast.size == len(slow.nodes) + sum(item.element.branch_count for item in slow.elements)
    assert fast.sources == tuple(f for f in slow.elements if registry.is_source(f.element))
    assert fast.opamps() == tuple(f for f in slow.elements if registry.is_opamp(f.element))
    assert fast.voltage_sources() == tuple(f for f in slow.elements
                                           if registry.is_a(f.element, registry.VOLTAGE_SOURCE))
    assert fast.is_linear == reference_is_linear(slow)
    for kind in set(fast.element_kinds):
        found = fast.kind_terminals(kind)
        members = [(p, f) for p, f in enumerate(slow.elements) if type(f.element) is kind]
        if found is None:
            assert len({len(f.nodes) for _, f in members}) > 1
            continue
        positions, terminals = found
        assert positions.tolist() == [p for p, _ in members]
        assert terminals.tolist() == [[slow.node(name) for name in f.nodes] for _, f in members]


def assert_same_reading(source, **keywords) -> None:
    """Read ``source`` both ways, then flatten both ways (checked and not) when it reads."""
    fast = outcome(lambda: Circuit.from_spice(source, **keywords))
    with reference_paths():
        slow = outcome(lambda: Circuit.from_spice(source, **keywords))
    assert fast[1:] == slow[1:]
    if fast[0] is None:
        return
    assert_same_circuit(fast[0], slow[0])
    for check in (True, False):
        flat = outcome(lambda: fast[0].flatten(check=check))
        with reference_paths():
            reference = outcome(lambda: slow[0].flatten(check=check))
        assert flat[1:] == reference[1:]
        if flat[0] is not None:
            assert_same_flat(flat[0], reference[0])


def netlists() -> list[Path]:
    found = sorted(DESIGNS.rglob("*.cir")) + sorted(DATA.rglob("*.cir"))
    if SHARED.exists():
        found += sorted(SHARED.rglob("*.cir"))
    return found


@pytest.mark.parametrize("path", netlists(), ids=lambda path: path.name)
def test_every_reference_netlist_reads_and_flattens_as_card_by_card(path: Path) -> None:
    assert_same_reading(path)


def test_the_paths_compared_are_the_plain_ones() -> None:
    """The test can fail: the plain paths are taken on a ladder, and the reference ones are not."""
    text = "ladder\nV1 n0 0 1\n" + "".join(f"R{k} n{k - 1} n{k} 1k\nC{k} n{k} 0 1n\n" for k in range(1, 50))
    calls = []
    real = registry.PLAIN_READERS["R"].from_plain_card.__func__

    def counted(cls, *arguments):
        calls.append(cls.__name__)
        return real(cls, *arguments)

    with pytest.MonkeyPatch.context() as patch:
        for kind in set(registry.PLAIN_READERS.values()):
            patch.setattr(kind, "from_plain_card", classmethod(counted))
        circuit = Circuit.from_spice(text)
        assert calls == []  # the reader keeps the plain cards as columns: no element yet
        assert len(list(circuit.elements)) == 99 and len(calls) == 99
        list(circuit.elements)
        assert len(calls) == 99  # built once
        with reference_paths():
            list(Circuit.from_spice(text).elements)
        assert len(calls) == 99
    assert flatten._without_instances(Circuit.from_spice(text)) is not None
    assert_same_reading(text)


def test_a_ladder_and_its_errors_read_as_card_by_card(tmp_path: Path) -> None:
    """Large and hostile: duplicates, floating nodes, zero and non-finite values, ground aliases."""
    body = "".join(f"R{k} n{k - 1} n{k} 1k\nC{k} n{k} GND 1n\n" for k in range(1, 400))
    cases = [
        "V1 n0 0 1\n" + body,
        "V1 n0 gnd 1\n" + body + "R1 n5 0 2k\n",  # duplicate name
        "V1 n0 0 1\n" + body + "C9999 lone 0 1n\n",  # no DC path
        "V1 n0 0 1\n" + body + "R9999 n3 0 0\n",  # a zero resistor
        "V1 n0 0 1\n" + body + "C9999 n3 0 -1n\n",  # a negative capacitor
        "V1 n0 0 1\n" + body + "R9999 n3 0 1e400\n",  # beyond the floating-point range
        "V1 n0 0 1\n" + body + "R9999 n3 0 4k7\nR9998 n2 0 4M7\n",  # RKM codes (warned)
        "V1 n0 0 1\n" + body + "R9999 n3 0 2.2x\n",  # ignored letters (warned)
        "V1 n0 0 1\nL1 n0 n1 1u\nL2 n1 n0 1u\n" + body,  # a loop of inductors and a source
        ".global n7\nV1 n0 0 1\n" + body,
        "V1 n0 0 1\n" + body.replace("n1 ", "N1 "),  # the same node in two spellings
    ]
    for number, text in enumerate(cases):
        path = tmp_path / f"case{number}.cir"
        path.write_text("* ladder\n" + text + ".end\n")
        assert_same_reading(path)


_NODES = ["0", "gnd", "GND", "n1", "N1", "n2", "a", "b_2", "x.y"]
_PLAIN = ["1k", "1K", "4.7n", "10nF", "1meg", ".5", "+3", "1e3", "5", "-2.5m", "2.2u"]
_ODD = ["4k7", "2R2", "R47", "4M7", "2.2x", "1MEG", "0", "-1", "1e400", "1e-320", "{2*r}", "{r}", "r",
        "rmod", "abc"]
_EXTRAS = [" m=2", " ic=1", " dc 1", " ac 1", " tc1=1e-3", " rmod", " 1", " = 2", " ; note", " $ note",
           "\n+ m=3", "\n+ 1k", "\n* a comment\n+ 2"]


@st.composite
def cards(draw) -> str:
    """One card: mostly a plain R, C, L, V or I card, else anything the reader meets."""
    letter = draw(st.sampled_from("RRRRCCCLLVVIIrclvi" + "DX"))
    name = letter + draw(st.sampled_from(["1", "2", "10", "a", "_x"]))
    count = draw(st.sampled_from([2] * 8 + [1, 3]))
    nodes = draw(st.lists(st.sampled_from(_NODES), min_size=count, max_size=count))
    space = draw(st.sampled_from([" "] * 6 + ["  ", "\t", " \t "]))
    value = draw(st.sampled_from(_PLAIN * 3 + _ODD))
    extra = draw(st.sampled_from([""] * 12 + _EXTRAS))
    return space.join([name, *nodes, value]) + extra


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(cards(), min_size=1, max_size=10), st.booleans(), st.booleans(), st.booleans())
def test_random_cards_read_and_flatten_as_card_by_card(lines: list[str], params: bool, model: bool,
                                                       grounded: bool) -> None:
    text = "random\n" + (".param r=1k\n" if params else "") + (".model rmod r(r=5)\n" if model else "")
    if grounded:  # every node of the pool with a DC path, so that more circuits flatten
        text += "".join(f"Rg{k} {node} 0 1meg\n" for k, node in enumerate(_NODES[3:]))
    assert_same_reading(text + "\n".join(lines) + "\n")


def test_the_kind_wise_assembly_equals_the_per_element_one(monkeypatch) -> None:
    """The sparse G and C of a ladder, bit for bit, with and without the kind-wise stamping."""
    from circuitlab.analysis import mna

    text = "ladder\nV1 n0 0 1 ac 1\nL1 n0 m 1u\n" + "".join(
        f"R{k} {'m' if k == 1 else f'n{k - 1}'} n{k} {k}k\nC{k} n{k} 0 {k}n\n" for k in range(1, 200))
    flat = Circuit.from_spice(text).flatten()
    fast = mna.assemble(flat, sparse=True)
    monkeypatch.setattr(mna, "_assemble_by_kind", lambda *arguments: None)
    slow = mna.assemble(flat, sparse=True)
    for name in ("G", "C"):
        mine, theirs = getattr(fast, name), getattr(slow, name)
        assert np.array_equal(mine.indptr, theirs.indptr) and np.array_equal(mine.indices, theirs.indices)
        assert np.array_equal(mine.data, theirs.data)
    assert np.array_equal(fast.b_dc, slow.b_dc) and np.array_equal(fast.b_ac, slow.b_ac)
