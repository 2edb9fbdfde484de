"""The columnar tables of plain cards (ElementTable, FlatTable) against the element objects.

The reader keeps a netlist's plain top-level cards as columns and flattening keeps their flat
form as columns; an element object is built only when asked for.  The oracle is the
element-by-element reading (``reference_paths`` of test_plain_cards.py): the same circuits, flat
circuits and solutions, bit for bit, while a linear ``op`` builds no element object for a plain
card.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from circuitlab.analysis.op import operating_point
from circuitlab.errors import CircuitlabError
from circuitlab.netlist import registry
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.flat import FlatTable
from circuitlab.netlist.table import ElementTable, kinds_of, names_of, nodes_of
from test_plain_cards import assert_same_elements, outcome, reference_paths

LADDER = "ladder\nV1 n0 0 dc 1 ac 1\n" + "".join(
    f"R{k} n{k - 1} n{k} 1k\nC{k} n{k} {'gnd' if k % 3 else '0'} 1n\n" for k in range(1, 200)) + "R999 n199 0 10k\n"


@pytest.fixture
def built(monkeypatch):
    """The names of the plain-card elements built from here on."""
    calls: list[str] = []
    real = Circuit.from_spice("t\nR1 a 0 1\n").elements.kinds[0].from_plain_card.__func__

    def counted(cls, name, *arguments):
        calls.append(name)
        return real(cls, name, *arguments)

    for kind in set(registry.PLAIN_READERS.values()):
        monkeypatch.setattr(kind, "from_plain_card", classmethod(counted))
    return calls


def test_a_table_is_the_tuple_of_its_elements() -> None:
    circuit = Circuit.from_spice(LADDER)
    table = circuit.elements
    assert isinstance(table, ElementTable) and len(table) == 400
    items = tuple(table)
    assert table == items and items == table and hash(table) == hash(items)
    assert table[-1] is items[-1] and table[5] is items[5]  # built once, then kept
    assert table[10:13] == items[10:13] and list(reversed(table)) == list(reversed(items))
    assert table + () == items and () + table == items
    with pytest.raises(IndexError):
        table[400]
    with pytest.raises(IndexError):
        table[-401]
    assert repr(table) == repr(items)
    assert names_of(table)[:3] == ["V1", "R1", "C1"] and nodes_of(table)[2] == ("n1", "gnd")
    assert [kind.__name__ for kind in kinds_of(table)[:2]] == ["VoltageSource", "Resistor"]


def test_a_table_survives_pickle_and_copy() -> None:
    circuit = Circuit.from_spice(LADDER)
    for other in (pickle.loads(pickle.dumps(circuit)), copy.deepcopy(circuit), copy.copy(circuit)):
        assert other == circuit
        assert [vars(e) for e in other.elements] == [vars(e) for e in circuit.elements]  # origins too


def test_rows_are_built_only_when_asked(built) -> None:
    table = Circuit.from_spice(LADDER).elements
    assert built == []
    assert table[8].name == "C4" and built == ["C4"]
    assert table.origin(8).line == 10 and built == ["C4"]  # the line without the element
    list(table)
    assert len(built) == 399 and built.count("C4") == 1  # V1 (dc 1 ac 1) is read as an element


def test_the_table_reads_as_the_card_by_card_reader() -> None:
    with reference_paths():
        slow = Circuit.from_spice(LADDER)
    fast = Circuit.from_spice(LADDER)
    assert len(slow.elements.special) == len(slow.elements)  # the reference: every card an element
    assert_same_elements(fast.elements, slow.elements)
    assert fast == slow


def test_a_linear_op_builds_no_element_of_a_plain_card(built) -> None:
    point = operating_point(Circuit.from_spice(LADDER))
    assert built == ["R1", "C1"]  # the first of each kind, whose stamp takes the kind's arrays
    assert isinstance(point.flat.elements, FlatTable)
    with reference_paths():
        reference = operating_point(Circuit.from_spice(LADDER))
    assert np.array_equal(point.solution, reference.solution)  # bit for bit
    assert point.voltages == reference.voltages and point.currents == reference.currents
    # closed form: the ladder ends in 10k to ground behind 199 x 1k: V = 10 / 209
    assert point.voltage("n199") == pytest.approx(10 / 209, rel=1e-12)


@pytest.mark.parametrize("extra", [
    "",
    ".global n5\nX1 n5 n6 mid\n.subckt mid a b\nR1 a b 3k\nC1 b 0 1p\n.ends\n",  # an instance
    "L1 n7 mid 1m\nL2 mid 0 2m\nK1 L1 L2 0.5\n",  # a K reads the inductances of plain L rows
    "E1 e 0 n3 0 2\nR998 e 0 1k\n",
])
def test_flat_tables_equal_the_flat_elements(extra: str) -> None:
    text = LADDER + extra
    fast = Circuit.from_spice(text).flatten()
    with reference_paths():
        slow = Circuit.from_spice(text).flatten()
    assert isinstance(fast.elements, FlatTable)
    assert fast == slow and list(fast.elements) == list(slow.elements)
    assert fast.nodes == slow.nodes and fast.branch_index == slow.branch_index
    assert list(fast.elements.lowered_paths()) == [f.path.lower() for f in slow.elements]
    assert fast.unknown_names == slow.unknown_names
    positions = list(range(len(fast.elements)))
    assert fast.values_at(positions) == [f.values.get("value") for f in slow.elements]
    assert [fast.origin_of(k) for k in positions] == [f.origin for f in slow.elements]
    assert np.array_equal(operating_point(Circuit.from_spice(text)).solution,
                          operating_point(slow.circuit).solution)


def test_an_edited_table_stays_a_table(built) -> None:
    circuit = Circuit.from_spice(LADDER)
    edited = circuit.with_values(R5="2k", C7=2e-9)
    assert isinstance(edited.elements, ElementTable) and set(edited.elements.special) == {0, 9, 14}
    assert built == ["R5", "C7"]  # the rows edited, and nothing else
    with reference_paths():
        reference = Circuit.from_spice(LADDER).with_values(R5="2k", C7=2e-9)
    assert edited == reference and edited.element("R5").value.evaluate() == 2000.0
    assert np.array_equal(operating_point(edited).solution, operating_point(reference).solution)
    assert circuit.element("R5").value.evaluate() == 1000.0  # the original is unchanged
    assert edited.nodes == reference.nodes
    assert edited.elements.lowered_names() == [name.lower() for name in names_of(reference.elements)]


def test_names_that_differ_in_case_only_are_one_name() -> None:
    text = "* case\nV1 a 0 1\nRload a b 1k\nrx b 0 2k\nL1 b 0 1m\n"
    flat = Circuit.from_spice(text).flatten()
    assert list(flat.elements.lowered_paths()) == ["v1", "rload", "rx", "l1"]
    assert flat.branch_index["v1"] == (2,) and flat.branch_index["l1"] == (3,)
    assert flat.branch_index["rload"] == () and "RLOAD" not in flat.branch_index
    with pytest.raises(CircuitlabError, match=r":4: RLOAD: duplicate element name \(first defined at line 3\)"):
        Circuit.from_spice("* case\nV1 a 0 1\nRload a 0 1k\nRLOAD a 0 2k\n", name="dup.cir")


def test_edits_of_plain_rows_flatten_as_elements() -> None:
    circuit = Circuit.from_spice(LADDER)
    edited = circuit.with_values(R5="2k")
    flat = edited.flatten()
    assert flat.element("R5").values["value"] == 2000.0
    substituted = circuit.flatten(values={"R6": np.array([1e3, 2e3])})
    assert list(substituted.element("R6").values["value"]) == [1e3, 2e3]
    assert substituted.element("R7").values["value"] == 1e3


def test_errors_of_plain_rows_keep_file_line_and_element(tmp_path) -> None:
    path = tmp_path / "bad.cir"
    path.write_text(LADDER + "R4 n1 0 1k\n")
    with pytest.raises(CircuitlabError, match=r"bad\.cir:402: R4: duplicate element name \(first defined at line 9\)"):
        Circuit.from_spice(path)
    path.write_text(LADDER + "R998 n3 0 0\n")
    with pytest.raises(CircuitlabError, match=r"bad\.cir:402: R998: a resistor of 0 ohm"):
        Circuit.from_spice(path).flatten()
    path.write_text(LADDER + "C998 lone 0 1n\n")
    with pytest.raises(CircuitlabError, match=r"bad\.cir:402: C998: node 'lone' has no DC path"):
        Circuit.from_spice(path).flatten()


#: cards mixed at random: plain, not plain (groups, RKM codes, instance parameters), malformed,
#: dot-cards, comments and continuations, ground aliases, values out of range
CARDS = ["R{k} n{a} n{b} 1k", "C{k} n{a} 0 1n", "L{k} n{a} n{b} 1u", "R{k} n{a} gnd 4k7", "r{k} N{a} n{b} 1K",
         "R{k}\tn{a}\tn{b}\t1k", "V{k} n{a} 0 dc 1", "I{k} n{a} 0 1m", "E{k} n{a} 0 n{b} 0 2",
         "C{k} n{a} 0 1n ic=1", "R{k} n{a} n{b} {{2*rr}}", "R{k} n{a} n{b} 0", "C{k} n{a} 0 -1n",
         "R{k} n{a}", "R{k} n{a} n{b} 1k 2k", "R{k} n{a} n{b} 1e400", "R{k} n{a} n{b} 1e-320",
         "R{k} n{a} n{a} 1k", "R1 n1 0 1k", "+ 5", "* comment", "R{k} n{a} n{b} 1k ; note", "$ note",
         ".param rr=1k", ".global n3", "X{k} n{a} n{b} sub", ".subckt sub p q", ".ends", ".end"]


@settings(max_examples=150, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(st.tuples(st.sampled_from(CARDS), st.integers(0, 8), st.integers(0, 8)), max_size=40),
       st.booleans())
def test_random_netlists_read_flatten_and_solve_as_card_by_card(cards, crlf: bool) -> None:
    """Columns or elements, the same outcome: elements (origins too), flat circuit and solution,
    or the same one-line error, and the same warnings."""
    lines = ["fuzz", "V1 n0 0 dc 1", "R0 n0 0 1k", ".subckt sub p q", "R1 p q 1k", ".ends"]
    lines += [card.format(k=k + 2, a=a, b=b) for k, (card, a, b) in enumerate(cards)]
    text = ("\r\n" if crlf else "\n").join(lines) + "\n"

    def run():
        circuit = Circuit.from_spice(text)
        return [vars(e) for e in circuit.elements], circuit.flatten(), operating_point(circuit).solution

    fast = outcome(run)
    with reference_paths():
        slow = outcome(run)
    assert fast[1:] == slow[1:]  # warnings, error
    if fast[0] is not None:
        assert fast[0][0] == slow[0][0] and fast[0][1] == slow[0][1]
        assert np.array_equal(fast[0][2], slow[0][2], equal_nan=True)
