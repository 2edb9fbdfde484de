"""``tf`` on circuits with diodes, its error messages, and a JSON expression safe to parse.

Oracles: the AC analysis of the same netlist (diodes linearized at the DC operating point, itself
checked against ngspice in test_ac_nonlinear_small_signal.py) within 1e-9 relative; the exact
in-process sympy expression for the JSON round trip.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy

from circuitlab.analysis.ac import ac_analysis
from circuitlab.cli.main import main
from circuitlab.errors import AnalysisError
from circuitlab.netlist.circuit import Circuit
from circuitlab.symbolic.transfer import transfer_function
from support import DESIGNS

SLIP = DESIGNS / "slip_stage" / "slip_stage.cir"
SYMPY_NAMES = "ce\nV1 in 0 ac 1\nre in x 1k\nCi x 0 1n\nLi x y 1m\nrf y 0 1k\nE out2 0 x 0 2\nRl out2 0 1k\n.end\n"
BIASED = """biased diode divider
V1 in 0 dc 5 ac 1
R1 in a 10k
D1 a 0 DX
C1 a 0 10n
.model DX D(IS=1e-14 N=1 CJO=2p)
.end
"""


def run(capsys, *arguments: str) -> tuple[int, str, str]:
    status = main(list(arguments))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_numeric_tf_of_the_slip_stage_is_its_ac_linearization(capsys) -> None:
    # Cause: tf refused any diode ("D1: diode D1 is nonlinear ...", exit 2, no file/line).
    status, out, err = run(capsys, "tf", str(SLIP), "--node", "out", "--json")
    assert status == 0, err
    data = json.loads(out.strip().splitlines()[-1])
    assert any("D1" in note and "operating point" in note for note in data["notes"])
    assert "note: nonlinear element(s) D1 linearized at the DC operating point" in out
    ac = ac_analysis(Circuit.from_spice(SLIP), node="out")
    s = 1j * ac.omega
    tf = np.polyval(data["num"], s) / np.polyval(data["den"], s)
    np.testing.assert_allclose(tf, ac.response, rtol=1e-9)


def test_numeric_tf_of_a_biased_diode_uses_its_operating_point() -> None:
    circuit = Circuit.from_spice(BIASED)
    result = transfer_function(circuit, node="a")
    assert result.order == 1 and result.notes
    frequency = np.logspace(1, 8, 29)
    np.testing.assert_allclose(result.evaluate(frequency),
                               ac_analysis(circuit, node="a", frequencies=frequency).response, rtol=1e-9)


def test_symbolic_tf_of_a_diode_is_a_located_one_line_error(capsys) -> None:
    status, _out, err = run(capsys, "tf", str(SLIP), "--node", "out", "--symbolic")
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1
    line = next(number for number, text in enumerate(Path(SLIP).read_text().splitlines(), 1)
                if text.startswith("D1 "))  # located at D1's own card
    assert f"{SLIP}:{line}: D1: the diode is nonlinear" in lines[0]
    assert "without --symbolic" in lines[0]


def test_tf_without_an_ac_source_names_the_file(capsys, tmp_path: Path) -> None:
    path = tmp_path / "noac.cir"
    path.write_text("dc only\nV1 in 0 dc 1\nR1 in out 1k\nR2 out 0 1k\n.end\n")
    status, _out, err = run(capsys, "tf", str(path), "--node", "out")
    assert status == 2 and err.strip() == (
        f"circuitlab tf: error: {path}: the circuit has no AC source: give a source an 'ac 1' "
        "value or name one with source= (--source)")


def test_json_expression_round_trips_with_the_documented_parse(capsys, tmp_path: Path) -> None:
    # Cause: re, rf, Ci, Li, E are sympy names: plain sympify read them as functions/constants.
    path = tmp_path / "n.cir"
    path.write_text(SYMPY_NAMES)
    status, out, err = run(capsys, "tf", str(path), "--node", "out2", "--symbolic", "--json")
    assert status == 0, err
    data = json.loads(out.strip().splitlines()[-1])
    assert data["symbols"] == ["s", "Ci", "E", "Li", "re", "rf"]
    assert data["designators"]["re"] == "re" and data["designators"]["Rl"] == "Rl"
    parsed = sympy.parse_expr(data["expression"], local_dict={n: sympy.Symbol(n) for n in data["symbols"]})
    in_process = transfer_function(Circuit.from_spice(path), node="out2", symbolic=True).expression
    plain = in_process.xreplace({symbol: sympy.Symbol(symbol.name) for symbol in in_process.free_symbols})
    for ours, theirs in zip(sympy.fraction(parsed), sympy.fraction(plain)):
        assert sympy.expand(ours) == sympy.expand(theirs)  # same polynomials, term by term
    assert sympy.cancel(parsed - plain) == 0
    assert {str(symbol) for symbol in parsed.free_symbols} == set(data["symbols"])
    # the documented reason: a plain sympify reads E as Euler's number (or fails on re, rf)
    try:
        naive = sympy.sympify(data["expression"])
    except (TypeError, sympy.SympifyError):
        naive = None
    assert naive is None or sympy.Symbol("E") not in naive.free_symbols


def test_numeric_json_lists_only_s(capsys, tmp_path: Path) -> None:
    path = tmp_path / "n.cir"
    path.write_text(SYMPY_NAMES)
    status, out, _err = run(capsys, "tf", str(path), "--node", "out2", "--json")
    data = json.loads(out.strip().splitlines()[-1])
    assert status == 0 and data["symbols"] == ["s"] and data["notes"] == []


def test_colliding_symbol_names_are_a_one_line_error_naming_both(capsys, tmp_path: Path) -> None:
    # X1.X2.R1 and X1_X2.R1 both map to X1_X2_R1 (was: "unexpected symbols in the stamps")
    path = tmp_path / "collide.cir"
    path.write_text("c\nV1 in 0 ac 1\nR0 in out 1k\nX1 out 0 s1\nX1_X2 out 0 s2\n"
                    ".subckt s1 a b\nX2 a b s2\n.ends\n.subckt s2 a b\nR1 a b 1k\n.ends\n.end\n")
    status, _out, err = run(capsys, "tf", str(path), "--node", "out", "--symbolic")
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert "X1_X2_R1" in err and "X1.X2.R1" in err and "X1_X2.R1" in err and str(path) in err
    assert "unexpected symbols" not in err
    numeric = transfer_function(Circuit.from_spice(path), node="out")  # numeric needs no names
    assert float(numeric.dc_gain()) == pytest.approx(1 / 3, rel=1e-15)


def test_designators_that_are_not_identifiers_give_parsable_text() -> None:
    circuit = Circuit.from_spice("odd\nV1 in 0 ac 1\nR-1 in x 1k\nC$1 x 0 1n\nLlambda x 0 1m\n.end\n")
    result = transfer_function(circuit, node="x", symbolic=True)
    assert result.symbol_names == ["s", "C_1", "Llambda", "R_1"]
    parsed = sympy.parse_expr(result.expression_text(),
                              local_dict={n: sympy.Symbol(n) for n in result.symbol_names})
    plain = result.expression.xreplace({x: sympy.Symbol(x.name) for x in result.expression.free_symbols})
    assert sympy.cancel(parsed - plain) == 0
    assert result.symbols["R-1"].name == "R_1"
    with pytest.raises(AnalysisError, match="R_1 would stand for both R-1 and R_1"):
        transfer_function(Circuit.from_spice("odd\nV1 in 0 ac 1\nR-1 in x 1k\nR_1 x 0 1k\n.end\n"),
                          node="x", symbolic=True)
