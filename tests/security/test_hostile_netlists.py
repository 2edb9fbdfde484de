"""Hostile and huge netlists: budgets checked before work, one located line for every refusal.

Each test names the input that used to crash, hang or leak (a MemoryError traceback for a
netlist of subcircuits that double 15 times, a read of /dev/zero that never ends, a named
pipe that hangs, OverflowError / ZeroDivisionError / TypeError / LinAlgError tracebacks,
``v(a) = inf V`` with exit 0, the first line of /etc/shadow echoed in an error) and checks
the refusal against what is known independently: the budget's own numbers, the file and line
of the card, closed-form results for what is accepted.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from circuitlab.analysis.linear import _condition_estimate, singular_matrix_error, solve_stacked
from circuitlab.analysis.op import operating_point
from circuitlab.budgets import BUDGETS, BudgetError
from circuitlab.cli.main import main
from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.netlist.circuit import Circuit
from circuitlab.netlist.flatten import expansion_size

DATA = Path(__file__).resolve().parent.parent / "data"


def one_line_error(capsys, *arguments: str) -> str:
    """The CLI's single stderr line for a refused run (exit status 2, no traceback)."""
    status = main([str(a) for a in arguments])
    captured = capsys.readouterr()
    assert status == 2, (status, captured.out[-300:], captured.err[-300:])
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err, captured.err
    return lines[0]


def doubling(levels: int) -> str:
    """Subcircuit s_k instantiates s_(k-1) twice in series: 2^levels resistors of 1k."""
    lines = ["doubling", ".subckt s0 a b", "R1 a b 1k", ".ends"]
    for k in range(1, levels + 1):
        lines += [f".subckt s{k} a b", f"X1 a m s{k - 1}", f"X2 m b s{k - 1}", ".ends"]
    lines += [f"X1 in 0 s{levels}", "V1 in 0 1"]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ expansion budgets
@pytest.mark.parametrize("levels, budget", [(17, "unknowns"), (18, "elements"), (60, "elements")])
def test_exponential_subcircuits_are_refused_before_expanding(capsys, tmp_path, levels, budget) -> None:
    """15 levels used to allocate 8 GiB (MemoryError traceback); 18+ ran until killed.

    Since the sparse assembly the 'unknowns' budget is 100,000 (it was 3,000), so 15 levels
    (32,769 unknowns) now run; 17 levels (131,073 unknowns, under the elements budget) are
    refused by it.
    """
    path = tmp_path / "double.cir"
    path.write_text(doubling(levels))
    started = time.perf_counter()
    line = one_line_error(capsys, "op", path)
    assert time.perf_counter() - started < 5.0
    last_line = 4 * levels + 5  # the top-level X1 card
    assert line.startswith(f"circuitlab op: error: {path}:{last_line}: X1: ")
    assert f"over the '{budget}' budget" in line and BUDGETS[budget].env in line
    if levels < 50:
        count = 2**levels + 1 if budget == "elements" else 2**levels + 1  # resistors + V1 / nodes + i(V1)
        assert f"{count:,}" in line


def test_expansion_is_counted_exactly() -> None:
    """The counts before expanding equal those of the expanded circuit (oracle: flatten)."""
    for circuit in (Circuit.from_spice(doubling(6)), Circuit.from_spice(DATA / "nested_filters.cir"),
                    Circuit.from_spice(DATA / "opamp_library.cir")):
        elements, unknowns, _instance = expansion_size(circuit)
        flat = circuit.flatten()
        assert (elements, unknowns) == (len(flat.elements), flat.size)


def test_a_raised_budget_lets_the_circuit_run(monkeypatch) -> None:
    """10 levels: 1024 resistors of 1k in series, I = 1 V / 1.024 Mohm (closed form)."""
    circuit = Circuit.from_spice(doubling(10))
    assert operating_point(circuit).current("V1") == pytest.approx(-1 / 1.024e6, rel=1e-9)
    monkeypatch.setenv("CIRCUITLAB_MAX_ELEMENTS", "1000")
    with pytest.raises(BudgetError, match=r"1,025 elements, over the 'elements' budget of 1,000"):
        circuit.flatten()


def test_a_long_flat_netlist_is_refused_while_it_is_read(monkeypatch, tmp_path) -> None:
    """Plain top-level cards past the element budget stop the read at the card that crosses it
    (each is one element of the expanded circuit), naming the file and line; under the budget the
    same netlist runs: 150 resistors of 1k in series, I = 1 V / 150 kohm (closed form)."""
    path = tmp_path / "long.cir"
    path.write_text("* long\nV1 n0 0 1\n" + "".join(f"R{i} n{i - 1} n{i} 1k\n" for i in range(1, 151))
                    + "R151 n150 0 0.001\n.end\n")
    monkeypatch.setenv("CIRCUITLAB_MAX_ELEMENTS", "100")
    with pytest.raises(BudgetError, match=r"the circuit read so far would need 101 elements, over the "
                                          r"'elements' budget of 100") as caught:
        Circuit.from_spice(path)
    assert f"{path}:102:" in str(caught.value)
    monkeypatch.setenv("CIRCUITLAB_MAX_ELEMENTS", "1000")
    assert operating_point(Circuit.from_spice(path)).current("V1") == pytest.approx(-1 / 150.000001e3, rel=1e-9)


def test_mna_matrices_are_checked_against_the_memory_budget(monkeypatch) -> None:
    """The sparse path is budgeted by its nonzeros and estimated fill, not n^2.

    1024 resistors in series and V1: a tridiagonal nodal matrix of 1024 nodes (1024 + 2 x 1023
    entries) plus V1's two incidence entries is 3,072 nonzeros (closed form).  The dense
    matrices (16.1 MiB, the budget this test checked before the sparse assembly) no longer
    count: 10 MiB is enough, 100,000 bytes is not.
    """
    circuit = Circuit.from_spice(doubling(10))
    monkeypatch.setenv("CIRCUITLAB_MAX_MEMORY", str(100_000))
    with pytest.raises(BudgetError, match=r"the sparse MNA matrices \(1025 unknowns, 3,072 nonzeros\) "
                                          r"and their estimated LU fill would need [0-9.]+ KiB"):
        operating_point(circuit)
    monkeypatch.setenv("CIRCUITLAB_MAX_MEMORY", str(10 * 2**20))
    assert operating_point(circuit).current("V1") == pytest.approx(-1 / 1.024e6, rel=1e-9)


# ------------------------------------------------------------------ files
def test_special_files_are_refused_without_reading_them(capsys, tmp_path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    (tmp_path / "folder").mkdir()
    cases = {"/dev/zero": "is a character device, not a regular file",
             "/dev/urandom": "is a character device, not a regular file",
             str(fifo): "is a named pipe (FIFO), not a regular file",
             "folder": "is a folder, not a netlist file"}
    for target, reason in cases.items():
        path = tmp_path / "inc.cir"
        path.write_text(f"t\nV1 a 0 1\n.include {target}\nR1 a 0 1k\n")
        started = time.perf_counter()
        line = one_line_error(capsys, "op", path)
        assert time.perf_counter() - started < 5.0
        assert line.startswith(f"circuitlab op: error: {path}:3: .include") and reason in line
    for target, reason in list(cases.items())[:3]:
        path = tmp_path / "pwl.cir"
        path.write_text(f"t\nV1 a 0 PWL(file={target})\nR1 a 0 1k\n")
        line = one_line_error(capsys, "tran", path, "--step", "1u", "--stop", "10u")
        assert line.startswith(f"circuitlab tran: error: {path}:2: V1: cannot read PWL file") and reason in line


def test_the_main_netlist_may_be_a_stream_but_only_within_the_budget(capsys, tmp_path, monkeypatch) -> None:
    """/dev/zero used to be read until memory ran out; a FIFO without a writer used to hang."""
    monkeypatch.setenv("CIRCUITLAB_MAX_INPUT_BYTES", str(2**20))
    line = one_line_error(capsys, "op", "/dev/zero")
    assert line == ("circuitlab op: error: /dev/zero: reading netlist file would need more than 1.0 MiB, "
                    "over the 'input_bytes' budget (raise it with CIRCUITLAB_MAX_INPUT_BYTES=...)")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert one_line_error(capsys, "op", fifo) == f"circuitlab op: error: {fifo}: the netlist is empty"
    # a FIFO with a writer is read like stdin
    def write() -> None:
        with open(fifo, "w") as stream:
            stream.write("t\nV1 a 0 2\nR1 a 0 1k\n")
    writer = threading.Thread(target=write)
    writer.start()
    time.sleep(0.2)
    assert main(["op", str(fifo)]) == 0
    writer.join(5)
    assert "i(V1) = -2 mA" in capsys.readouterr().out
    big = tmp_path / "big.cir"
    big.write_text("t\n" + "* padding\n" * 120_000)
    line = one_line_error(capsys, "op", big)
    assert line.startswith(f"circuitlab op: error: {big}: reading netlist file would need 1.1 MiB")


def test_include_budgets(capsys, tmp_path, monkeypatch) -> None:
    """Fan-out of 2^15 reads used to be accepted; depth and bytes are budgets too."""
    for k in range(15):
        body = f".include f{k + 1}.inc\n.include f{k + 1}.inc\n" if k < 14 else "R9 a 0 1k\n"
        (tmp_path / f"f{k}.inc").write_text(body)
    main_file = tmp_path / "fan.cir"
    main_file.write_text("t\nV1 a 0 1\n.include f0.inc\n")
    started = time.perf_counter()
    line = one_line_error(capsys, "op", main_file)
    assert time.perf_counter() - started < 10.0
    assert "would need 1,001 file reads, over the 'include_files' budget of 1,000" in line
    assert "CIRCUITLAB_MAX_INCLUDE_FILES" in line
    (tmp_path / "self.inc").write_text(".include self.inc\n")
    main_file.write_text("t\nV1 a 0 1\nR1 a 0 1\n.include self.inc\n")
    line = one_line_error(capsys, "op", main_file)
    assert f"{tmp_path / 'self.inc'}:1: .include nested too deeply" in line
    assert "would need 17 levels, over the 'include_depth' budget of 16" in line
    monkeypatch.setenv("CIRCUITLAB_MAX_INCLUDE_BYTES", "100")
    (tmp_path / "big.inc").write_text("* " + "x" * 200 + "\n")
    main_file.write_text("t\nV1 a 0 1\nR1 a 0 1\n.include big.inc\n")
    line = one_line_error(capsys, "op", main_file)
    assert f"{main_file}:4: .include 'big.inc'" in line and "'include_bytes' budget of 100 B" in line


@pytest.mark.slow
def test_param_chains_cost_linear_time() -> None:
    """20,000 chained .param cards took 26 s (a quadratic redefinition check); the value is exact."""
    def chain(count: int) -> str:
        lines = ["t", ".param p0=1"] + [f".param p{i}={{p{i - 1}+1}}" for i in range(1, count)]
        return "\n".join(lines + [f"V1 a 0 {{p{count - 1}}}", "R1 a 0 1k"]) + "\n"

    timings = {}
    for count in (5_000, 20_000):
        started = time.process_time()  # CPU time: the shared machine's wall clock is noisy
        flat = Circuit.from_spice(chain(count)).flatten()
        timings[count] = time.process_time() - started
        assert flat.element("V1").values["dc"] == count
    assert timings[20_000] < 10.0
    assert timings[20_000] < 10 * timings[5_000]  # linear: 4x (quadratic would be 16x)


# ------------------------------------------------------------------ values
@pytest.mark.parametrize("card, element, reason", [
    ("R1 a 0 {10^400}", "R1", "overflow in expression {10^400}"),
    ("R1 a 0 1e400", "R1", "the value '1e400' is beyond the floating-point range"),
    ("R1 a 0 {exp(1000)}", "R1", "overflow in expression {exp(1000)}"),
    ("R1 a 0 {1e200*1e200}", "R1", "overflow in expression {1e200*1e200}"),
    ("V2 b 0 dc 1 ac {0^-1}", "V2", "division by zero in expression {0^-1}"),
    ("R1 a 0 {1/(2-2)}", "R1", "division by zero"),
    ("R1 a 0 {(-2)^0.5}", "R1", "has a complex value"),
    ("V2 b 0 {sqrt(-1)}", "V2", "is not a number (NaN"),
    ("E1 b 0 a 0 {log(-1)}", "E1", "is not a number (NaN"),
    ("R1 a 0 {log(0)}", "R1", "overflow in expression {log(0)}"),
])
def test_values_that_are_not_finite_reals_are_refused_at_their_card(capsys, tmp_path, card, element,
                                                                     reason) -> None:
    path = tmp_path / "v.cir"
    path.write_text(f"t\nV1 a 0 1\nR9 b 0 1k\n{card}\n")
    line = one_line_error(capsys, "op", path)
    assert line.startswith(f"circuitlab op: error: {path}:4: {element}: ") and reason in line


def test_parameter_values_are_located_at_their_card(tmp_path) -> None:
    cases = {
        "t\n.param k=400\n.param big={10^k}\nV1 a 0 1\nR1 a 0 {big}\n": ":3: .param big: overflow",
        "t\n.subckt s p\n.param z=0\n.param g={1/z}\nR1 p 0 {g}\n.ends\nV1 a 0 1\nX1 a s\n":
            ":4: .param g: division by zero",
        "t\nV1 a 0 1\nR1 a b 1k\nD1 b 0 DX\n.model DX D(IS={temper})\n": ":5: .model DX: unknown parameter 'temper'",
        "t\n.subckt s p params: r=1\nR1 p 0 {r*1e300*1e300}\n.ends\nV1 a 0 1\nX1 a s r=2\n":
            ":3: X1.R1: overflow",
    }
    for text, expected in cases.items():
        path = tmp_path / "p.cir"
        path.write_text(text)
        with pytest.raises(CircuitlabError) as caught:
            operating_point(Circuit.from_spice(path))
        assert str(caught.value).startswith(f"{path}{expected}"), str(caught.value)


def test_a_transient_parameter_error_is_located(capsys, tmp_path) -> None:
    path = tmp_path / "t.cir"
    path.write_text("t\nV1 a 0 SIN(0 {temper} 1k)\nR1 a 0 1k\n")
    line = one_line_error(capsys, "tran", path, "--step", "10u", "--stop", "1m")
    assert line.startswith(f"circuitlab tran: error: {path}:2: V1: unknown parameter 'temper'")


@pytest.mark.parametrize("value, reason", [("{temper}", "unknown parameter 'temper'"),
                                           ("{10^400}", "overflow in expression {10^400}"),
                                           ("1e400", "the initial voltage of node 'a' (1e400) is beyond")])
def test_initial_conditions_are_located_at_the_ic_card(capsys, tmp_path, value, reason) -> None:
    """An .ic value error named no file or line."""
    path = tmp_path / "ic.cir"
    path.write_text(f"t\nV1 a 0 1\nR1 a 0 1k\n.ic v(a)={value}\n")
    line = one_line_error(capsys, "tran", path, "--step", "10u", "--stop", "1m")
    assert line.startswith(f"circuitlab tran: error: {path}:4: .ic: {reason}")


def test_temperatures_that_break_the_diode_law_are_refused_at_the_diode(capsys, tmp_path) -> None:
    for temperature in ("1e308", "1e200", "-273"):
        path = tmp_path / "d.cir"
        path.write_text(f"t\nV1 a 0 1\nR1 a b 1k\nD1 b 0 DX\n.model DX D(IS=1e-14)\n.temp {temperature}\n")
        line = one_line_error(capsys, "op", path)
        assert line.startswith(f"circuitlab op: error: {path}:4: D1: diode model DX: its temperature "
                               "scaling breaks down")
    # an ordinary hot diode still solves: IS(85 C) / IS(27 C) as in the module's doctest
    path.write_text("t\nI1 0 b 1m\nD1 b 0 DX\n.model DX D(IS=1e-14)\n.temp 85\n")
    assert 0.3 < operating_point(Circuit.from_spice(path)).voltage("b") < 0.7


# ------------------------------------------------------------------ matrices and results
@pytest.mark.parametrize("card", ["R1 in 0 1e-320", "R1 in 0 4e-324"])
def test_a_stamp_beyond_floating_point_is_refused_at_its_element(capsys, tmp_path, card) -> None:
    """1/1e-320 is inf: the condition estimate's SVD used to fail ('SVD did not converge')."""
    for extra in ("", "D1 in x DX\nR2 x 0 1k\n.model DX D(IS=1e-14)\n"):
        path = tmp_path / "s.cir"
        path.write_text(f"t\nV1 in 0 1\n{card}\n{extra}")
        line = one_line_error(capsys, "op", path)
        assert line.startswith(f"circuitlab op: error: {path}:3: R1: resistor R1 stamps ")
        assert "not a finite number" in line


@pytest.mark.parametrize("netlist, unknowns", [
    ("t\nV1 a 0 1e308\nR1 a 0 0.5\n", "v(a), i(V1)"),
    ("t\nV1 a 0 2\nR1 a 0 1e-308\n", "i(V1)"),
    ("t\nV1 a 0 1e308\nR1 a b 1k\nE1 c 0 a 0 1e10\nR2 c 0 1k\nR3 b 0 1k\n", "v(c)"),
])
def test_results_that_overflow_are_refused_naming_the_unknowns(capsys, tmp_path, netlist, unknowns) -> None:
    """These printed 'v(a) = inf V' with exit 0."""
    path = tmp_path / "o.cir"
    path.write_text(netlist)
    line = one_line_error(capsys, "op", path)
    assert line.startswith(f"circuitlab op: error: {path}:")
    assert "solution is not finite at" in line and unknowns in line


def test_sine_of_huge_amplitude_writes_no_inf(capsys, tmp_path) -> None:
    """SIN(0 1e308 1k) wrote 'inf' samples: the interpolation's slope overflowed."""
    path = tmp_path / "sin.cir"
    path.write_text("t\nV1 a 0 SIN(0 1e308 1k)\nR1 a 0 1k\n")
    assert main(["tran", str(path), "--step", "10u", "--stop", "1m"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[1:]
    values = np.array([float(row.split(",")[1]) for row in rows])
    times = np.array([float(row.split(",")[0]) for row in rows])
    assert np.isfinite(values).all()
    assert values == pytest.approx(1e308 * np.sin(2 * np.pi * 1e3 * times), rel=1e-3, abs=1e305)
    path.write_text("t\nV1 a 0 SIN(0 1e308 1k)\nR1 a b 1k\nE1 b 0 a 0 3\n")
    line = one_line_error(capsys, "tran", path, "--step", "10u", "--stop", "1m")
    assert line.startswith(f"circuitlab tran: error: {path}:") and "transient solution is not finite at v(b)" in line


def test_condition_estimate_matches_the_exact_one_norm_condition_number() -> None:
    """LAPACK gecon is an estimate: within a factor 3 of cond(A, 1) (oracle: the explicit inverse)."""
    generator = np.random.default_rng(7)
    for n in (2, 5, 20, 60):
        for _ in range(5):
            matrix = generator.standard_normal((n, n)) @ np.diag(np.logspace(0, generator.uniform(0, 10), n))
            exact = np.linalg.norm(matrix, 1) * np.linalg.norm(np.linalg.inv(matrix), 1)
            assert exact / 3 <= _condition_estimate(matrix) <= exact * 1.0000001
            complex_matrix = matrix + 1j * generator.standard_normal((n, n))
            exact = np.linalg.norm(complex_matrix, 1) * np.linalg.norm(np.linalg.inv(complex_matrix), 1)
            assert exact / 3 <= _condition_estimate(complex_matrix) <= exact * 1.0000001
    assert _condition_estimate(np.array([[1.0, 1.0], [1.0, 1.0]])) == np.inf


def test_matrices_that_are_not_finite_are_refused() -> None:
    for bad in (np.nan, np.inf):
        with pytest.raises(AnalysisError, match="not finite numbers"):
            solve_stacked(np.array([[1.0, bad], [0.0, 1.0]]), np.ones(2), what="DC")


# ------------------------------------------------------------------ singular matrices
@pytest.mark.parametrize("netlist, start, text", [
    ("t\nV1 in 0 1\nR1 in out -1k\nR2 out 0 1k\n", ":3: R1: the DC matrix is singular: the voltage of node "
     "'out' is not determined", "add a resistor to ground"),
    ("t\nV1 in 0 1\nR1 in 0 1k\nXU1 in 0 out OPAMP_IDEAL\nR2 out 0 1k\n", ":4: XU1: the DC matrix is "
     "singular: op-amp 'XU1' has no working feedback", "its output 'out' is not determined"),
    ("t\nV1 in 0 1\nR1 in x 1k\nD1 x 0 DX\n.model DX D(IS=1e-14)\nXU1 x 0 out OPAMP_IDEAL\nR2 out 0 1k\n",
     ":6: XU1: the DC matrix is singular: op-amp 'XU1' has no working feedback", "feedback"),
])
def test_the_singular_message_names_what_it_found(capsys, tmp_path, netlist, start, text) -> None:
    """This used to be 'the DC matrix is singular: check for floating nodes or loops of sources'."""
    path = tmp_path / "sing.cir"
    path.write_text(netlist)
    line = one_line_error(capsys, "op", path)
    assert line.startswith(f"circuitlab op: error: {path}{start}") and text in line


def test_a_loop_of_dependent_sources_is_named_from_the_matrix() -> None:
    """Two branch currents with identical equations (the matrix structure alone, no circuit)."""
    matrix = np.array([[1e-3, 0.0, 1.0, 1.0],   # KCL at a: both sources feed it
                       [0.0, 1e-3, 0.0, 0.0],
                       [1.0, 0.0, 0.0, 0.0],    # V1: v(a) = 1
                       [1.0, 0.0, 0.0, 0.0]])   # E1: v(a) = 1 as well
    error = singular_matrix_error(matrix, "DC", None, names=["v(a)", "v(b)", "i(V1)", "i(E1)"])
    assert "the currents of 'V1', 'E1' are not determined: a loop of voltage sources" in str(error)


# ------------------------------------------------------------------ no file contents in messages
def test_text_of_files_not_named_like_netlists_is_never_shown(capsys, tmp_path) -> None:
    """.include /etc/shadow printed that file's first line in the error."""
    secret = tmp_path / "shadow"
    secret.write_text("root:$6$SECRET-HASH:19000:0:99999:7:::\n")
    path = tmp_path / "leak.cir"
    path.write_text(f"t\nV1 a 0 1\n.include {secret}\nR1 a 0 1k\n")
    line = one_line_error(capsys, "op", path)
    assert line == (f"circuitlab op: error: {secret}:1: this line is refused; the file is not named like "
                    "a netlist (.cir, .sp, .inc, .lib, ...), so its text is not shown")
    # a file whose first lines happen to read as cards, and a bad expression later on
    secret.write_text("Vault token 0 1\nR2 token 0 {SECRET_WORD}\n")
    line = one_line_error(capsys, "op", path)
    assert f"{secret}:2: this line is refused" in line and "SECRET" not in line
    # a PWL data file: the line is named, its text is not
    data = tmp_path / "data.txt"
    data.write_text("0 0\n1m SECRET\n")
    path.write_text(f"t\nV1 a 0 PWL(file={data})\nR1 a 0 1k\n")
    line = one_line_error(capsys, "tran", path, "--step", "10u", "--stop", "1m")
    assert f"{data}:2:" in line and "SECRET" not in line
    # a netlist include keeps its text in messages
    (tmp_path / "parts.inc").write_text("R2 a 0 {SECRET_WORD}\n")
    path.write_text("t\nV1 a 0 1\n.include parts.inc\n")
    line = one_line_error(capsys, "op", path)
    assert f"parts.inc:1: R2: unknown parameter 'SECRET_WORD'" in line


def test_every_budget_is_documented() -> None:
    """docs/security.md lists each budget with its default and variable."""
    text = (Path(__file__).resolve().parents[2] / "docs" / "security.md").read_text()
    for budget in BUDGETS.values():
        assert budget.env in text and f"`{budget.name}`" in text


def test_an_ac_output_no_source_reaches_is_refused_not_written_as_minus_inf(capsys, tmp_path) -> None:
    """A node the AC source does not reach was written as '-inf' dB at every frequency."""
    path = tmp_path / "z.cir"
    path.write_text("t\nV1 in 0 ac 1\nR1 in 0 1k\nV2 b 0 1\nR2 b 0 1k\n")
    line = one_line_error(capsys, "ac", path, "--node", "b")
    assert line == (f"circuitlab ac: error: {path}: V(b) is exactly 0 at every frequency (-inf dB): no AC "
                    "source reaches node 'b'; check the node name and which source has an 'ac' value")
