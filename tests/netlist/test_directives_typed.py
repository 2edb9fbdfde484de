"""Typed ``.param``, ``.include`` and ``.lib`` cards, and the rule that only the reader reads card text.

Oracles: closed forms (a divider whose resistors are ``.param`` values, ``sqrt(2)``
exactly), ngspice 39 running the written text (where installed), and the
netlist text itself (file and line of each card).  The last tests scan the
package's source with :mod:`ast`: outside ``netlist/directives.py`` and
``netlist/spice.py`` no module reads a dot-card's text (``Circuit.directives``,
``card.text``) or tests a line for a dot-card keyword; a planted sample proves
the scan finds such code.
"""

from __future__ import annotations

import ast
import dataclasses
import math
from pathlib import Path

import pytest

from circuitlab.analysis.op import operating_point
from circuitlab.analysis.tran import parse_tran_directive, tran_times
from circuitlab.errors import AnalysisError, CircuitlabError, NetlistError
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.directives import (
    Include, LibraryCall, LibrarySection, Param, Tran, directive_cards, find_cards, netlist_cards,
    parse_directive,
)

PACKAGE = Path(__file__).resolve().parents[2] / "circuitlab"
#: the modules that read dot-card text: the reader and the typed cards
READERS = {"netlist/directives.py", "netlist/spice.py"}


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


@pytest.fixture
def divider(tmp_path: Path) -> Path:
    """A 10 V divider: ra in the main file, rb from an .include, the diode model from a .lib section."""
    _write(tmp_path, "lib/values.inc", "* values\n.param rb = {2*ra}\n")
    _write(tmp_path, "lib/models.lib", "* library\n.lib fast\n.model dfast D(is=1e-12)\n.endl\n"
                                       ".lib slow\n.model dslow D(is=1e-15)\n.endl\n")
    return _write(tmp_path, "main.cir", "divider\n.param ra=1k\n.include lib/values.inc\n"
                                        ".lib lib/models.lib slow\nV1 in 0 dc 10\nR1 in out {ra}\n"
                                        "R2 out 0 {rb}\nD1 0 out dslow\n.op\n.end\n")


# ------------------------------------------------------------------ each card from text
def test_param_card_from_text_keeps_assignments_origin_and_text() -> None:
    circuit = Circuit.from_spice("p\n.param r = sqrt(2)*1k c=10n\n.subckt f a b\n.param g=2\n"
                                 "R1 a b {g}\n.ends\nR1 a 0 {r}\nC1 a 0 {c}\nX1 a 0 f\n", name="p.cir")
    top, inner = find_cards(circuit, Param)
    assert top.text == ".param r = sqrt(2)*1k c=10n" and top.scope is None
    assert [name for name, _ in top.assignments] == ["r", "c"]
    assert top.assignments[0][1].evaluate() == pytest.approx(math.sqrt(2) * 1e3, rel=1e-15)
    assert top.assignments[1][1].evaluate() == pytest.approx(10e-9, rel=1e-15)
    assert (top.origin.source, top.origin.line) == ("p.cir", 2)
    assert inner.scope == "f" and inner.origin.line == 4 and inner.assignments[0][0] == "g"
    # the values in effect are Circuit.params, built from the cards
    assert dict(circuit.params) == dict(top.assignments)
    assert Param not in {type(card) for card in directive_cards(circuit)}  # written from Circuit.params


def test_include_and_lib_cards_carry_paths_and_origins(divider: Path) -> None:
    circuit = Circuit.from_spice(divider)
    kinds = [type(card).__name__ for card in netlist_cards(circuit)]
    assert kinds == ["Param", "Include", "Param", "LibraryCall", "Op"]  # netlist order, included text in place
    (include,) = find_cards(circuit, Include)
    assert include.path == "lib/values.inc" and include.resolved == (divider.parent / "lib/values.inc").resolve()
    assert (include.origin.source, include.origin.line) == (str(divider), 3)
    rb = find_cards(circuit, Param)[1]
    assert (rb.origin.source, rb.origin.line) == (str(divider.parent.resolve() / "lib/values.inc"), 2)
    (call,) = find_cards(circuit, LibraryCall)
    assert (call.path, call.section, call.origin.line) == ("lib/models.lib", "slow", 4)
    assert call.resolved == (divider.parent / "lib/models.lib").resolve()
    assert [model.name for model in circuit.models] == ["dslow"]  # only the section asked for
    # closed form: the diode (reverse biased, Is = 1e-15 A) takes 1e-15 A of the 1 mA divider current
    assert operating_point(circuit).voltage("out") == pytest.approx(10 * 2 / 3, rel=1e-9)


def test_library_section_definitions_are_typed_and_not_read(tmp_path: Path) -> None:
    path = _write(tmp_path, "lib.cir", "l\n.lib typ\n.model d1 D\n.endl\nR1 a 0 1k\n")
    circuit = Circuit.from_spice(path)
    (section,) = find_cards(circuit, LibrarySection)
    assert (section.name, section.origin.line, section.end_line, section.text) == ("typ", 2, 4, ".lib typ")
    assert circuit.models == ()


def test_parse_directive_reads_include_and_lib_cards() -> None:
    assert parse_directive('.inc "my parts.inc"') == Include('.inc "my parts.inc"', path="my parts.inc")
    assert parse_directive(".lib m.lib tt") == LibraryCall(".lib m.lib tt", path="m.lib", section="tt")
    assert parse_directive(".lib tt").name == "tt"


def test_edited_directives_keep_the_structure_cards(divider: Path) -> None:
    circuit = Circuit.from_spice(divider)
    edited = dataclasses.replace(circuit, directives=(".tran 1u 1m",))
    assert [type(card) for card in netlist_cards(edited)] == [Param, Include, Param, LibraryCall, Tran]
    assert [card.text for card in directive_cards(edited)] == [".tran 1u 1m"]


# ------------------------------------------------------------------ writing
def test_written_text_reads_back_equal(divider: Path) -> None:
    circuit = Circuit.from_spice(divider)
    written = circuit.to_spice()
    assert ".param ra=1k" in written and ".param rb={2*ra}" in written
    assert ".include" not in written and ".lib" not in written  # included text is spliced in
    again = Circuit.from_spice(written)
    assert again == circuit
    assert [card.assignments for card in find_cards(again, Param)] == \
        [card.assignments for card in find_cards(circuit, Param)]


@pytest.mark.needs_ngspice
def test_written_text_runs_unchanged_in_ngspice(divider: Path) -> None:
    from circuitlab.analysis.ngspice import ngspice_op

    circuit = Circuit.from_spice(Circuit.from_spice(divider).to_spice())
    assert ngspice_op(circuit).voltage("out") == pytest.approx(10 * 2 / 3, rel=1e-6)


# ------------------------------------------------------------------ errors: one line, file:line
@pytest.mark.parametrize(("card", "expected"), [
    (".include", "bad.cir:3: .include needs a file name"),
    (".lib a b c d", "bad.cir:3: .lib: expects .lib FILE SECTION (or .lib SECTION ... .endl in a library file)"),
    (".param 1k", "bad.cir:3: .param expects name=value pairs"),
    (".param r={1+}", "bad.cir:3: .param r: "),
    (".param r=1k r2", "bad.cir:3: .param r: unexpected 'r2' in expression '1k r2'"),
    (".endl", "bad.cir:3: .endl without .lib SECTION"),
    (".include nowhere.inc", "bad.cir:3: .include file 'nowhere.inc' not found"),
    (".lib nowhere.lib tt", "bad.cir:3: .include file 'nowhere.lib' not found"),
])
def test_errors_are_one_located_line(tmp_path: Path, card: str, expected: str) -> None:
    path = _write(tmp_path, "bad.cir", f"bad\nR1 a 0 1k\n{card}\n")
    with pytest.raises(CircuitlabError) as caught:  # NetlistError; ValueParseError for the expression
        Circuit.from_spice(path)
    text = str(caught.value)
    assert "\n" not in text and text.startswith(f"{tmp_path}/{expected}"), text


def test_param_needs_the_reader() -> None:
    with pytest.raises(NetlistError) as caught:
        parse_directive(".param x=1")
    assert "\n" not in str(caught.value) and "read with their netlist" in str(caught.value)


def test_tran_values_are_located_at_the_card(tmp_path: Path) -> None:
    inc = _write(tmp_path, "analysis.inc", "* cards\n.tran {tstep} 1m\n")
    main = _write(tmp_path, "main.cir", "x\nR1 a 0 1k\n.include analysis.inc\n")
    circuit = Circuit.from_spice(main)
    with pytest.raises(CircuitlabError) as caught:
        parse_tran_directive(directive_cards(circuit))
    assert str(caught.value).startswith(f"{inc}:2: .tran: ")
    negative = Circuit.from_spice("x\nR1 a 0 1k\n.tran 10u -1m\n", name="neg.cir")
    with pytest.raises(AnalysisError, match=r"^neg.cir:3: \.tran: the stop time must be positive \(got -0.001 s\)$"):
        tran_times(negative)
    with pytest.raises(AnalysisError, match=r"^the stop time must be positive \(got -1 s\)$"):
        tran_times(negative, stop=-1.0)  # a given value is not the card's
    assert tran_times(negative, stop=2e-3) == (2e-3, 1e-5)
    assert tran_times(Circuit.from_spice("x\nR1 a 0 1k\n")) == (None, None)


# ------------------------------------------------------------------ only the reader reads card text
#: dot-card keywords a consumer might test a line for
KEYWORDS = {".param", ".include", ".inc", ".lib", ".endl", ".tran", ".ac", ".op", ".dc", ".ic", ".nodeset",
            ".options", ".option", ".opt", ".temp", ".global", ".meas", ".measure", ".step", ".noise",
            ".func", ".model", ".subckt", ".ends", ".end", ".control", ".endc", ".title"}
#: calls whose results are typed dot-cards
CARD_SOURCES = {"directive_cards", "find_cards", "netlist_cards", "parse_directive", "_typed"}


def _calls_card_source(node: ast.AST) -> bool:
    return any(isinstance(sub, ast.Call) and getattr(sub.func, "id", getattr(sub.func, "attr", None))
               in CARD_SOURCES for sub in ast.walk(node))


def _text_readers(tree: ast.AST) -> list[tuple[int, str]]:
    """(line, what) of every place ``tree`` reads dot-card text instead of a typed card's fields."""
    found: list[tuple[int, str]] = []
    card_names: set[str] = set()
    for node in ast.walk(tree):  # names bound to typed cards: loops over, or results of, the card sources
        if isinstance(node, (ast.For, ast.comprehension)) and _calls_card_source(node.iter):
            card_names |= {n.id for n in ast.walk(node.target) if isinstance(n, ast.Name)}
        elif isinstance(node, ast.Assign) and _calls_card_source(node.value):
            card_names |= {n.id for t in node.targets for n in ast.walk(t) if isinstance(n, ast.Name)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
            if node.attr in ("directives", "directive_origins"):
                found.append((node.lineno, f"reads .{node.attr} (the cards' text)"))
            elif node.attr == "text" and isinstance(node.value, ast.Name) and node.value.id in card_names:
                found.append((node.lineno, f"reads {node.value.id}.text"))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                and node.func.attr in ("startswith", "endswith") and node.args):
            constants = [c.value for c in ast.walk(node.args[0]) if isinstance(c, ast.Constant)]
            if any(isinstance(c, str) and c.lower() in KEYWORDS for c in constants):
                found.append((node.lineno, "tests a line for a dot-card keyword"))
    return found


def test_the_scan_finds_text_reading_code() -> None:
    planted = '''
def deck(circuit):
    kept = [keep(card.text) for card in directive_cards(circuit)]
    tran = parse(circuit.directives)
    return [line for line in lines if line.lower().startswith((".param", ".foo"))]
'''
    assert sorted(line for line, _ in _text_readers(ast.parse(planted))) == [3, 4, 5]


def test_no_module_outside_the_reader_reads_dot_card_text() -> None:
    offenders = []
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE).as_posix()
        if relative in READERS:
            continue
        for line, what in _text_readers(ast.parse(path.read_text(encoding="utf-8"))):
            offenders.append(f"circuitlab/{relative}:{line}: {what}")
    assert offenders == [], "read the typed cards (netlist/directives.py) instead:\n" + "\n".join(offenders)
