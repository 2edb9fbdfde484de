"""Design-rule checks and design.toml validation.

Every measured figure is compared with a closed form computed here from the
element values (thesis sec. 2.3.4 RC low-pass, sec. 4.4.2 eqs. 4.16-4.19),
the Shockley diode equation, the FSR module's current density, or reference-values.md.
"""

from __future__ import annotations

import json
import math
import re
import shutil

import numpy as np
import pytest

from circuitlab.checks import Finding, run_checks
from circuitlab.cli.main import main
from circuitlab.design import load_design
from circuitlab.errors import DesignError
from support import DESIGNS

R1, R2, R3, R4, R5, R6, C6 = 15e3, 12e3, 47e3, 1.5e3, 100e3, 100e3, 100e-9
C = 10e-9
AMPLITUDE = 0.005
BAND = (1000.0, 10000.0)


@pytest.fixture(scope="module")
def slip():
    return run_checks(load_design(DESIGNS / "slip_stage"))


@pytest.fixture(scope="module")
def accelerometer():
    return run_checks(load_design(DESIGNS / "accelerometer_rc"))


@pytest.fixture(scope="module")
def fsr():
    return run_checks(load_design(DESIGNS / "fsr_force_channel"))


def _one(report, check_id, element):
    found = [f for f in report.by_id(check_id) if f.elements[:1] == (element,) and "node" not in f.details]
    assert len(found) == 1, found
    return found[0]


def _h1(f):
    s = 2j * np.pi * np.asarray(f, dtype=float)
    return s / (s + 1 / (R1 * C))


def _gain_stage(f):
    """1 + R5/R4 closed around a single-pole op-amp (A0 = 2e5, GBW = 3 MHz)."""
    gain = 1 + R5 / R4
    open_loop = 2e5 / (1 + 1j * np.asarray(f, dtype=float) * 2e5 / 3e6)
    return gain / (1 + gain / open_loop)


def test_finding_rejects_unknown_severity():
    with pytest.raises(ValueError):
        Finding("gbw", "bad", None, None, "", "x")


# ------------------------------------------------------------------------ gbw
def test_gbw_closed_loop_bandwidth_of_the_gain_stage(slip):
    finding = _one(slip, "gbw", "X1")
    assert finding.severity == "pass"
    assert finding.details["noise_gain"] == pytest.approx(1 + R5 / R4, rel=1e-9)
    assert finding.measured == pytest.approx(3e6 / (1 + R5 / R4), rel=1e-9)  # ≈ 44 kHz
    assert finding.measured == pytest.approx(44e3, rel=0.01)
    assert finding.limit == BAND[1]
    # single-pole loop: 1 / (1 + NG/A(jf)) at the band edge
    a = 2e5 / (1 + 1j * BAND[1] * 2e5 / 3e6)
    expected = -20 * math.log10(abs(1 + (1 + R5 / R4) / a))
    assert finding.details["gain_error_db_at_band_edge"] == pytest.approx(expected, abs=1e-9)


def test_gbw_noise_gain_of_the_sallen_key_follower(slip):
    # follower with the Sallen-Key network feeding its output back to its + input: NG = 1/(1 - T),
    # T = V(b)/V(out) of R2-(a)-C3-(b)-R3 with C2 from a to the (ideal, zero) X1 output
    f = np.geomspace(BAND[0], BAND[1], 2001)
    s = 2j * np.pi * f
    # node equations for Vout = 1: (1 - Va)/R2 = Va s C2 + (Va - Vb) s C3 and (Va - Vb) s C3 = Vb/R3
    k = s * C * R3 / (1 + s * C * R3)  # Vb = k Va
    va = (1 / R2) / (1 / R2 + s * C + s * C * (1 - k))
    noise_gain = np.abs(1 / (1 - k * va))
    finding = _one(slip, "gbw", "X2")
    assert finding.details["noise_gain"] == pytest.approx(noise_gain.max(), rel=2e-3)
    assert finding.measured == pytest.approx(3e6 / noise_gain.max(), rel=2e-3)


def test_gbw_gain_error_of_the_chain_matches_reference_value(slip):
    finding = next(f for f in slip.by_id("gbw") if f.details.get("node") == "out")
    # reference-values.md: 36.356 dB at 10 kHz with single-pole op-amps; ideal from the closed forms
    w2 = 1 / math.sqrt(R2 * R3 * C * C)
    zeta = math.sqrt(R2 / R3)
    s = 2j * math.pi * 1e4
    ideal = abs(_h1(1e4) * (1 + R5 / R4) * s**2 / (s**2 + 2 * zeta * w2 * s + w2**2))
    assert finding.measured == pytest.approx(36.356 - 20 * math.log10(ideal), abs=0.003)


# ----------------------------------------------------------------------- slew
def test_slew_requirement(slip):
    finding = _one(slip, "slew", "X1")
    f = np.geomspace(BAND[0], BAND[1], 101)
    closed = np.max(2 * np.pi * f * AMPLITUDE * np.abs(_gain_stage(f) * _h1(f))) / 1e6
    assert finding.measured == pytest.approx(closed, rel=1e-6)
    assert finding.limit == pytest.approx(13.0)
    assert finding.severity == "pass"


# --------------------------------------------------------------- swing and CM
def test_output_swing_headroom(slip):
    finding = _one(slip, "output-swing", "X1")
    f = np.geomspace(*BAND, 2001)
    gain = np.max(np.abs(_gain_stage(f) * _h1(f)))
    assert finding.measured == pytest.approx(13.5 - AMPLITUDE * gain, abs=1e-4)
    assert finding.details["max_input_amplitude_v"] == pytest.approx(13.5 / gain, rel=1e-3)
    assert finding.severity == "pass"


def test_common_mode_margin_to_the_negative_limit(slip):
    finding = _one(slip, "common-mode", "X1")
    # X1's + input carries the high-passed input only; the part library's TL074 ([parts.opamps])
    # has the common-mode range -12 .. +15 V at +/-15 V (VICR -12 V typ: ST TL072 and ON TL071C
    # tables, checked 2026-12-22; the earlier -11.5 V matched no datasheet)
    assert finding.measured == pytest.approx(12.0 - AMPLITUDE * abs(_h1(BAND[1])), abs=1e-6)
    assert "negative rail" in finding.explanation


def test_common_mode_fails_near_the_negative_rail():
    from dataclasses import replace

    # rails -5/+15 V move the TL074's lower common-mode limit to -5 + 3.0 = -2.0 V (VICR -12 V typ
    # at +/-15 V, opamp_parts.toml); a -8.5 V offset at the difference amplifier's reference pin
    # puts its inputs at (2/3) VS/2 - 8.5/3 = -2.19 V
    design = load_design(DESIGNS / "fsr_force_channel")
    design = replace(design, spec=replace(design.spec, rails_v=(-5.0, 15.0))).with_values(VOFF=-8.5)
    finding = _one(run_checks(design, only=["common-mode"]), "common-mode", "X3")
    assert finding.measured == pytest.approx(2 / 3 * 0.97 - 8.5 / 3 + 2.0, abs=1e-3)
    assert finding.severity == "fail"


# ----------------------------------------------------------------- diode drop
def test_diode_drop_against_shockley(slip):
    finding = _one(slip, "diode-drop", "D1")
    peak = finding.details["peak_v"]
    assert peak == pytest.approx(AMPLITUDE * np.max(np.abs(
        _h1(np.geomspace(*BAND, 101)) * (1 + R5 / R4))), rel=0.02)
    thermal = 1.380649e-23 * 300.15 / 1.602176634e-19
    current = peak / R6
    vf = 1.752 * thermal * math.log(1 + current / 2.52e-9) + current * 0.568
    assert finding.details["forward_voltage_v"] == pytest.approx(vf, rel=1e-6)
    assert 0.3 < vf < 0.6  # "a plain diode drops ~0.3-0.6 V"
    # measured and limit are what the verdict compares: the lost fraction (%) against fail_loss (50 %)
    assert finding.unit == "%"
    assert finding.measured == pytest.approx(100 * vf / peak, rel=1e-6)
    assert finding.limit == pytest.approx(50.0)
    assert finding.measured >= finding.limit and finding.severity == "fail"
    assert finding.margin == pytest.approx(1 - (vf / peak) / 0.5, rel=1e-6)
    assert f"{1e3 * peak:.0f} mV peak" in finding.explanation and f"{1e3 * vf:.0f} mV forward drop" in finding.explanation
    assert "at or above the 50 % fail_loss" in finding.explanation
    assert "precision rectifier" in finding.suggestion
    vf_1ma = 1.752 * thermal * math.log(1 + 1e-3 / 2.52e-9) + 1e-3 * 0.568
    assert finding.details["forward_voltage_at_1ma_v"] == pytest.approx(vf_1ma, rel=1e-6)
    assert finding.details["fail_loss"] == 0.5 and finding.details["warn_loss"] == 0.1


def _slip_with_diode_options(tmp_path, options: str):
    folder = tmp_path / "slip"
    shutil.copytree(DESIGNS / "slip_stage", folder)
    shutil.copytree(DESIGNS / "lib", tmp_path / "lib")
    toml = folder / "design.toml"
    toml.write_text(toml.read_text().replace("[checks]\n", f"[checks]\n[checks.diode-drop]\n{options}\n", 1))
    return load_design(folder)


def test_diode_drop_warning_limit_is_warn_loss(tmp_path):
    # fail_loss = 1.0 turns the 98 % loss into a warning: the limit shown is then warn_loss
    design = _slip_with_diode_options(tmp_path, "warn_loss = 0.2\nfail_loss = 1.0")
    finding = _one(run_checks(design, only=["diode-drop"]), "diode-drop", "D1")
    assert finding.severity == "warning"
    loss = finding.details["forward_voltage_v"] / finding.details["peak_v"]
    assert finding.measured == pytest.approx(100 * loss, rel=1e-9)
    assert finding.limit == pytest.approx(20.0)
    assert "at or above the 20 % warn_loss (it fails at 100 %)" in finding.explanation


def test_precision_rectifier_passes_diode_drop():
    report = run_checks(load_design(DESIGNS / "slip_stage_precision"))
    finding = _one(report, "diode-drop", "D1")
    assert finding.severity == "pass"
    loop_gain = abs(2e5 / (1 + 1j * BAND[1] * 2e5 / 3e6))
    drop = finding.details["forward_voltage_v"] / loop_gain
    assert finding.details["effective_drop_v"] == pytest.approx(drop, rel=1e-9)
    assert finding.measured == pytest.approx(100 * drop / finding.details["peak_v"], rel=1e-9)
    assert finding.limit == pytest.approx(10.0)  # compared with warn_loss (it passes below it)
    assert "below the 10 % warn_loss" in finding.explanation
    assert report.exit_code == 0


# ----------------------------------------------------------------- anti-alias
def test_accelerometer_anti_alias_only_7_db(accelerometer):
    finding = accelerometer.by_id("anti-alias")[0]
    fc = 1 / (2 * math.pi * 32e3 * 10e-9)
    closed = 10 * math.log10(1 + (1000 / fc) ** 2) - 10 * math.log10(1 + (1 / fc) ** 2)
    assert finding.measured == pytest.approx(closed, abs=1e-6)
    assert finding.measured == pytest.approx(7.0, abs=0.05)  # reference-values.md
    assert finding.severity == "fail"
    assert accelerometer.exit_code == 1


def test_slip_envelope_anti_alias(slip):
    finding = slip.by_id("anti-alias")[0]
    assert finding.measured == pytest.approx(10 * math.log10(1 + (2 * math.pi * 1000 * R6 * C6) ** 2), abs=1e-6)
    assert set(finding.elements) == {"R6", "C6"}


# -------------------------------------------------------------------- nyquist
def test_slip_corners_vs_nyquist(slip):
    findings = {tuple(sorted(f.elements)): f for f in slip.by_id("nyquist")}
    first = findings[("C1", "R1")]
    assert first.measured == pytest.approx(1 / (2 * math.pi * R1 * C), rel=1e-6)
    assert first.severity == "warning"  # at/above 1 kHz; sampled behind the rectifier
    second = findings[("C2", "C3", "R2", "R3")]
    f2 = 1 / (2 * math.pi * math.sqrt(R2 * R3) * C)
    assert second.measured == pytest.approx(f2, rel=1e-6)
    assert second.severity == "info"
    assert second.details["tustin_image_hz"] == pytest.approx(2000 / math.pi * math.atan(math.pi * f2 / 2000), rel=1e-9)
    assert len(findings) == 2  # the envelope RC is not a corner of V(out)


def test_accelerometer_corner_below_nyquist(accelerometer):
    (finding,) = accelerometer.by_id("nyquist")
    assert finding.severity == "pass"
    assert finding.elements == ("R1", "C1")


# ------------------------------------------------------------------- e-series
def test_e_series(slip):
    assert [f.severity for f in slip.by_id("e-series")] == ["pass"]
    report = run_checks(load_design(DESIGNS / "slip_stage"), {"R4": "1.234k"}, only=["e-series"])
    (finding,) = report.by_id("e-series")
    assert finding.severity == "warning" and finding.elements == ("R4",)
    assert finding.limit == pytest.approx(1.2e3)


# ---------------------------------------------------------------- fsr current
def test_fsr_current_density(fsr):
    from circuitlab.sensors.fsr import FSR400_ACTIVE_AREA_M2, fsr_current_density, fsr_resistance

    (finding,) = fsr.by_id("fsr-current")
    expected = float(fsr_current_density(1.94, 2200.0, fsr_resistance(20.0, -1.585, 4.267), FSR400_ACTIVE_AREA_M2))
    assert finding.measured == pytest.approx(expected, rel=1e-6)
    assert finding.limit == 1.0
    assert finding.severity == "fail"  # the thesis bridge drives an FSR 400 past 1 mA/cm2
    crossing = finding.details["limit_crossed_at_n"]
    assert float(fsr_current_density(1.94, 2200.0, fsr_resistance(crossing, -1.585, 4.267),
                                     FSR400_ACTIVE_AREA_M2)) == pytest.approx(1.0, rel=0.01)


# ---------------------------------------------------------------------- power
def test_power_pass_and_fail(fsr):
    from circuitlab.sensors.fsr import fsr_resistance

    (finding,) = fsr.by_id("power")
    r_fsr = fsr_resistance(20.0, -1.585, 4.267)
    assert finding.measured == pytest.approx(1e3 * (1.94 * 2200 / (2200 + r_fsr)) ** 2 / 2200, rel=1e-6)
    assert finding.severity == "pass"
    design = load_design(DESIGNS / "fsr_force_channel").with_values(VS=25).with_packages({"RW1": "0402"})
    report = run_checks(design, only=["power"])
    failing = _one(report, "power", "RW1")
    assert failing.measured == pytest.approx(1e3 * 12.5**2 / 2200, rel=1e-6)
    assert failing.severity == "fail" and failing.limit == pytest.approx(63.0)


# --------------------------------------------------------------- spec / report
def test_spec_findings_fail_when_a_target_is_missed():
    report = run_checks(load_design(DESIGNS / "slip_stage"), {"R4": "1.2k"}, only=["spec"])
    gain = next(f for f in report.by_id("spec") if f.details["target_name"] == "gain")
    assert gain.severity == "fail" and gain.measured == pytest.approx(1 + 100 / 1.2, rel=1e-3)
    assert gain.elements == ("R4", "R5")
    assert report.exit_code == 1


def test_report_exit_codes_and_json(slip, fsr):
    assert slip.exit_code == 1  # diode-drop
    assert fsr.exit_code == 1  # fsr-current
    data = json.loads(slip.to_json())
    assert data["failed"] is True
    assert {f["id"] for f in data["findings"]} >= {"gbw", "slew", "output-swing", "common-mode", "diode-drop",
                                                  "anti-alias", "nyquist", "e-series", "power", "spec"}
    assert all(set(f) >= {"id", "severity", "measured", "limit", "unit", "explanation", "elements"}
               for f in data["findings"])
    assert "fsr-current" in [s["id"] for s in data["skipped"]]
    assert "diode-drop" in slip.table()


def test_cli_check(capsys):
    assert main(["check", str(DESIGNS / "slip_stage_precision")]) == 0
    capsys.readouterr()
    assert main(["check", str(DESIGNS / "accelerometer_rc"), "--json", "--only", "anti-alias"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert [f["id"] for f in data["findings"]] == ["anti-alias"]
    assert main(["check", str(DESIGNS / "slip_stage"), "--only", "nope"]) == 2
    assert "unknown check" in capsys.readouterr().err


# ------------------------------------------------------------------ schema
@pytest.fixture
def folder(tmp_path):
    shutil.copy(DESIGNS / "accelerometer_rc" / "accelerometer_rc.cir", tmp_path / "net.cir")
    return tmp_path


BASE = """[design]
name = "t"
netlist = "net.cir"

[io]
input = "V1"
output = "out"
"""


@pytest.mark.parametrize("extra, key, message", [
    ("[spec]\nsampling_rate_hz = true\n", "[spec].sampling_rate_hz", "expected a number"),
    ("[spec]\nbogus = 3\n", "[spec].bogus", "unknown key"),
    ("[spec]\nfc = { target = 1, tolerance = \"2%\", formula = \"1/(R9*C1)\" }\n", "[spec.fc].formula", "'R9'"),
    ("[spec]\nfc = { target = 1, formula = \"R1\" }\n", "[spec.fc]", "needs a tolerance"),
    ("[spec]\nfc = { target = 1, tolerance = \"2%\" }\n", "[spec.fc]", "formula or a measure"),
    ("[spec]\nfc = { target = 1, tolerance = \"x\", formula = \"R1\" }\n", "[spec.fc].tolerance", "percentage"),
    ("[spec]\nfc = { min = 1, measure = { kind = \"gain\" } }\n", "[spec.fc.measure].at_hz", "needs 'at_hz'"),
    ("[spec]\nfc = { min = 1, measure = { kind = \"magic\" } }\n", "[spec.fc.measure].kind", "expected one of"),
    ("[tolerances]\n\"Q*\" = \"1%\"\n", "[tolerances].Q*", "matches no element"),
    ("[tolerances]\nR1 = \"1\"\n", "[tolerances].R1", "percentage"),
    ("[parts.opamps]\nX1 = \"TL074\"\n", "[parts.opamps].X1", "not an op-amp"),
    ("[parts]\noff_board = [\"R7\"]\n", "[parts].off_board", "unknown element"),
    ("[series]\nR = \"E7\"\n", "[series].R", "unknown E-series"),
    ("[checks]\nrun = [\"gbw\", \"wow\"]\n", "[checks].run", "unknown check"),
    ("[checks.gbw]\nmax_error = 1\n", "[checks.gbw].max_error", "unknown key"),
    ("[extra]\nx = 1\n", "extra", "unknown table"),
])
def test_schema_errors_name_file_line_and_key(folder, extra, key, message):
    path = folder / "design.toml"
    path.write_text(BASE + extra)
    with pytest.raises(DesignError) as caught:
        load_design(folder)
    text = str(caught.value)
    assert text.startswith(str(path))
    assert key in text and message in text
    assert "\n" not in text
    assert caught.value.line is not None and caught.value.line > 5


@pytest.mark.parametrize("text, message", [
    ("[io]\noutput = \"out\"\ninput = \"V1\"\n", "missing required table [design]"),
    (BASE.replace('output = "out"', 'output = "nowhere"'), "unknown node 'nowhere'"),
    (BASE.replace('input = "V1"', 'input = "R1"'), "not an independent source"),
    (BASE.replace('netlist = "net.cir"', 'netlist = "gone.cir"'), "not found"),
    (BASE.replace('name = "t"', 'name = 3'), "expected a non-empty string"),
    ("[design\nname = 1", "invalid TOML"),
])
def test_schema_errors_other(folder, text, message):
    (folder / "design.toml").write_text(text)
    with pytest.raises(DesignError, match=re.escape(message)):
        load_design(folder)


def test_missing_design_file(tmp_path):
    with pytest.raises(DesignError, match="design file not found"):
        load_design(tmp_path)
