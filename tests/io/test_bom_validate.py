"""Bills of materials: reading, matching to a design, validation of a PCB's values.

Oracles: the thesis' closed forms (eq. 4.16 G = 1 + R5/R4, eq. 4.19 ζ = √(R2/R3)) evaluated
here for the BOM values, and the designators written in the test BOMs.
"""

from __future__ import annotations

import json
import math

import pytest

from circuitlab.checks.validate import validate_bom
from circuitlab.cli.main import main
from circuitlab.design import load_design
from circuitlab.io.bom import BomError, expand_designators, read_bom
from support import DESIGNS

SLIP = DESIGNS / "slip_stage"
EXAMPLE = SLIP / "bom_example.csv"


@pytest.fixture(scope="module")
def design():
    return load_design(SLIP)


def _bom(tmp_path, text, name="bom.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _example_with(tmp_path, **replacements):
    lines = EXAMPLE.read_text().splitlines()
    out = []
    for line in lines:
        designator = line.split(",", 1)[0]
        if designator in replacements:
            value = replacements[designator]
            if value is None:
                continue
            out.append(value)
        else:
            out.append(line)
    return _bom(tmp_path, "\n".join(out) + "\n")


# --------------------------------------------------------------------- reading
def test_read_example_bom():
    bom = read_bom(EXAMPLE)
    assert bom.designators == ("R1", "R2", "R3", "R4", "R5", "R6", "C1", "C2", "C3", "C6", "D1", "X1", "X2")
    assert bom.row("C2").value == pytest.approx(10e-9)
    assert bom.row("C2").tolerance == pytest.approx(0.05)
    assert bom.row("R4").package == "0603"
    assert bom.row("D1").value is None and bom.row("D1").tolerance is None


def test_designator_lists_and_ranges():
    assert expand_designators("R7-R9") == ["R7", "R8", "R9"]
    assert expand_designators("c1, c2;C3 C4") == ["C1", "C2", "C3", "C4"]
    for bad in ("R9-R7", "R1-C3", "", "R-1x"):
        with pytest.raises(Exception):
            expand_designators(bad)


def test_values_and_tolerances_forms(tmp_path):
    path = _bom(tmp_path, "Designator,Value,Tolerance\nR1,4k7,±1 %\nR2,1.5 kΩ,+/-0.5%\nC1,10 nF,\n")
    bom = read_bom(path)
    assert [r.value for r in bom] == pytest.approx([4700.0, 1500.0, 10e-9])
    assert bom.row("R1").tolerance == pytest.approx(0.01)
    assert bom.row("R2").tolerance == pytest.approx(0.005)
    assert bom.row("C1").tolerance is None


@pytest.mark.parametrize("text, line, message", [
    ("designator,tolerance\nR1,1%\n", 1, "missing column 'value'"),
    ("designator,value,tolerance\nR1,l.5k,1%\n", 2, "cannot read 'l.5k'"),
    ("designator,value,tolerance\nR1,1k,1%\nR2,1k,1%\n\"R3,R1\",1k,1%\n", 4, "duplicate designator (first listed at line 2)"),
    ("designator,value,tolerance\nR1,1k,1\n", 2, "percentage"),
    ("designator,value,tolerance\nR1,,1%\n", 2, "empty value"),
    ("designator,value,tolerance\nR9-R7,1k,1%\n", 2, "backwards"),
    ("designator,value,tolerance\n", 1, "no parts"),
    ("\n\n", 1, "the BOM is empty"),
])
def test_bad_bom_files(tmp_path, text, line, message):
    path = _bom(tmp_path, text)
    with pytest.raises(BomError) as caught:
        read_bom(path)
    assert message in str(caught.value)
    assert str(caught.value).startswith(f"{path}:{line}:")
    assert caught.value.line == line


def test_unknown_and_missing_designators_are_findings(tmp_path, design):
    # one run reports the unknown part, the missing parts and the netlist source together (was: the first only)
    path = _example_with(tmp_path, R6="V1,1,1%\nR99,1k,1%,0603", R5=None)
    report = validate_bom(design, path)
    extra = {d.designators: d for d in report.by_kind("extra")}
    assert f"{path}:7" in extra[("R99",)].message and "not in the design" in extra[("R99",)].message
    assert "V1 is a voltage source of the netlist" in extra[("V1",)].message
    assert {d.designators for d in report.by_kind("missing")} == {("R5",), ("R6",)}
    assert report.failed and report.exit_code == 1


def test_off_board_part_is_a_finding(tmp_path):
    design = load_design(DESIGNS / "accelerometer_rc")
    report = validate_bom(design, _bom(tmp_path, "designator,value,tolerance\nC1,10n,10%\nR1,32k,15%\n"))
    (extra,) = report.by_kind("extra")
    assert extra.designators == ("R1",) and "off board" in extra.message and report.exit_code == 1
    report = validate_bom(design, _bom(tmp_path, "designator,value,tolerance\nC1,10n,10%\nC9,100n,10%\n"),
                          ignore=["C9"])
    # the 7 dB anti-alias failure is the design's own, not the BOM's: exit 3, not 0 (the PCB does not pass)
    assert report.exit_code == 3 and not report.failed and not report.by_kind("substitution")
    assert [d.designators for d in report.by_kind("off-design")] == [("C9",)]
    assert [d.check for d in report.by_kind("still-failing")] == ["anti-alias"]


# ------------------------------------------------------------------ validation
def test_example_bom_passes(design):
    report = validate_bom(design, EXAMPLE)
    assert report.exit_code == 3 and not report.failed and not report.passed  # matches; the design fails
    assert not [d for d in report.deviations if d.severity in ("fail", "warning")]
    # the nominal design's own failure (diode drop) is reported but not blamed on the BOM
    assert [d.check for d in report.by_kind("still-failing")] == ["diode-drop"]


def test_r4_change_shifts_the_gain(tmp_path, design):
    report = validate_bom(design, _example_with(tmp_path, R4="R4,1.2k,1%,0603"))
    assert report.exit_code == 1
    (missed,) = report.by_kind("spec-missed")
    assert missed.designators == ("R4",)
    assert missed.actual == pytest.approx(1 + 100 / 1.2, rel=1e-3)
    assert "gain" in missed.message
    (changed,) = report.by_kind("wrong-value")
    assert changed.nominal == pytest.approx(1.5e3) and changed.actual == pytest.approx(1.2e3)
    assert changed.severity == "fail" and changed.designators == ("R4",)


def test_r2_r3_swap_breaks_zeta(tmp_path, design):
    path = _example_with(tmp_path, R2="R2,47k,1%,0603", R3="R3,12k,1%,0603")
    report = validate_bom(design, path)
    assert report.exit_code == 1
    missed = {d.message.split()[0]: d for d in report.by_kind("spec-missed")}
    assert missed["zeta"].actual == pytest.approx(math.sqrt(47 / 12), rel=1e-6)
    assert set(missed["zeta"].designators) == {"R2", "R3"}
    assert "f2_hz" not in missed  # sqrt(R2 R3) is unchanged by the swap


def test_part_tolerance_series_and_margin_deviations(tmp_path, design):
    path = _example_with(tmp_path, D1="D1,1N4001,,SMA", R1="R1,15k,5%,0603", R5="R5,101k,1%,0603")
    path.write_text(path.read_text().replace('"C1,C2,C3",10nF,5%,0603', 'C1,11n,5%,0603\n"C2,C3",10nF,5%,0603'))
    report = validate_bom(design, path)
    (mismatch,) = report.by_kind("part-mismatch")
    assert mismatch.designators == ("D1",) and mismatch.severity == "fail"
    (looser,) = report.by_kind("tolerance-looser")
    assert looser.designators == ("R1",) and looser.actual == pytest.approx(0.05)
    series = report.by_kind("not-in-series")
    assert {d.designators for d in series} == {("R5",), ("C1",)}  # 101k is not E24, 11n not E12
    missed = {d.message.split()[0]: d for d in report.by_kind("spec-missed")}
    # C1 = 11n: fc1 = 1/(2 pi 15k 11n) = 965 Hz; R5 = 101k: G = 1 + 101/1.5 = 68.3 (> 66.7 + 2 %)
    assert missed["fc1_hz"].actual == pytest.approx(1 / (2 * math.pi * 15e3 * 11e-9), rel=1e-6)
    assert missed["fc1_hz"].designators == ("C1",)
    assert missed["gain"].actual == pytest.approx(1 + 101 / 1.5, rel=1e-4)
    assert missed["gain"].designators == ("R5",)


def test_bom_package_feeds_the_power_check(tmp_path):
    # VS = 24 V puts (VS/2)^2/Rw = 65 mW in RW1: a warning in the design's 0603 (100 mW, derated to 50 %),
    # a failure in the 0201 (50 mW) the BOM lists
    design = load_design(DESIGNS / "fsr_force_channel").with_values(VS=24)
    rows = ["designator,value,tolerance,package", "RW1,2.2k,1%,0201", "RW2,2.2k,1%,0603", "RW3,2.2k,1%,0603",
            "\"R7,R9\",10k,0.1%,0603", "\"R8,R10\",20k,0.1%,0603"]
    report = validate_bom(design, _bom(tmp_path, "\n".join(rows) + "\n"))
    (failed,) = [d for d in report.by_kind("check-failed") if d.check == "power"]
    assert failed.designators == ("RW1",)
    assert failed.actual == pytest.approx(1e3 * 12.0**2 / 2200, rel=1e-6)
    assert report.exit_code == 1


def test_cli_validate(tmp_path, capsys):
    assert main(["validate", str(SLIP), "--bom", str(EXAMPLE)]) == 3
    out = capsys.readouterr().out
    assert "the PCB matches slip_stage; the design itself fails: diode-drop" in out and "passes" not in out
    path = _example_with(tmp_path, R4="R4,1.2k,1%,0603")
    assert main(["validate", str(SLIP), "--bom", str(path), "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["failed"] is True
    assert any(d["kind"] == "spec-missed" and d["designators"] == ["R4"] for d in data["deviations"])
    bad = _bom(tmp_path, "designator,value,tolerance\nR1,1k,1%\nR1,2k,1%\n", "bad.csv")
    assert main(["validate", str(SLIP), "--bom", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:3: R1: duplicate designator" in err
    assert "Traceback" not in err
    output = tmp_path / "report.json"
    assert main(["validate", str(SLIP), "--bom", str(EXAMPLE), "-o", str(output)]) == 3
    assert json.loads(output.read_text())["failed"] is False
    assert main(["validate", str(SLIP), "--bom", str(EXAMPLE), "-o", str(EXAMPLE)]) == 2
