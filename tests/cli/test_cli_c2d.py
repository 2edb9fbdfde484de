"""``circuitlab c2d`` through a subprocess: JSON contract, warnings, errors.

Oracles: scipy.signal.bilinear_zpk on the analog ZPK (Tustin), exp(p/fs) for matched
poles, closed-form ZOH and impulse-invariant equivalents of an RC low-pass, and the
closed-form ideal-op-amp slip stage of thesis sec. 4.4.2 (eqs. 4.13-4.19).
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import bilinear_zpk

from circuitlab.analysis.linear import transfer_function_zpk
from circuitlab.netlist.circuit import Circuit

from support import DATA, DESIGNS

ROOT = Path(__file__).resolve().parents[2]
SLIP_AC = DATA / "slip_stage.cir"  # same circuit as ../shared/reference/ngspice/slip_ac.cir
SLIP_DESIGN = DESIGNS / "slip_stage" / "slip_stage.cir"
RC_TEXT = "rc low-pass\nV1 in 0 ac 1\nR1 in out 1k\nC1 out 0 1u\n"
RC_POLE = -1 / (1e3 * 1e-6)


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "circuitlab", "c2d", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def _in_process(*args: str, capsys) -> subprocess.CompletedProcess:  # noqa: ANN001
    """Same as :func:`_run` through ``circuitlab.cli.main.main`` (fast: no interpreter start-up)."""
    from circuitlab.cli.main import main

    capsys.readouterr()
    try:
        code = main(["c2d", *args])
    except SystemExit as exit_:  # argparse errors
        code = int(exit_.code or 0)
    captured = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, captured.out, captured.err)


def _assert_same_roots(actual: np.ndarray, expected: np.ndarray, atol: float) -> None:
    actual = list(np.asarray(actual, dtype=complex))
    assert len(actual) == len(expected)
    for root in np.asarray(expected, dtype=complex):
        distances = [abs(root - other) for other in actual]
        i = int(np.argmin(distances))
        assert distances[i] <= atol, (root, actual)
        actual.pop(i)


def _json(result: subprocess.CompletedProcess) -> dict:
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def _roots(pairs: list) -> np.ndarray:
    return np.sort_complex(np.array([complex(a, b) for a, b in pairs]))


def _warnings(result: subprocess.CompletedProcess) -> list[str]:
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert all(line.startswith("circuitlab c2d: warning: ") for line in lines), result.stderr
    return lines


@pytest.fixture(scope="module")
def rc(tmp_path_factory) -> Path:  # noqa: ANN001
    path = tmp_path_factory.mktemp("c2d") / "rc.cir"
    path.write_text(RC_TEXT)
    return path


def _analog_zpk(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    return transfer_function_zpk(Circuit.from_spice(path).flatten(), "out")


def test_slip_stage_at_daq_rate_warns_and_matches_bilinear() -> None:
    result = _run(str(SLIP_AC), "--node", "out", "--fs", "2000", "--method", "tustin", "--json")
    data = _json(result)
    za, pa, ka = _analog_zpk(SLIP_AC)
    z, p, k = bilinear_zpk(za, pa, ka, 2000.0)
    _assert_same_roots(_roots(data["z"]), z, atol=1e-9)
    _assert_same_roots(_roots(data["p"]), p, atol=1e-9)
    assert data["k"] == pytest.approx(float(np.real(k)), rel=1e-9)
    assert data["fs"] == 2000.0 and data["method"] == "tustin" and data["prewarp"] is None
    lines = _warnings(result)
    assert any("1061 Hz" in line and "Nyquist" in line for line in lines)
    assert any("670 Hz" in line and "fs/4" in line for line in lines)
    assert data["warnings"] and len(data["warnings"]) == len(lines)
    report = data["error_report"]
    assert report["band_hz"] == [1.0, 900.0]
    assert report["max_magnitude_error_db"] > 1.0  # not faithful at 2 kHz
    # the SOS realize the same filter
    sos = np.array(data["sos"])
    from scipy.signal import sosfreqz, freqz_zpk

    w = np.linspace(0.05, 0.9, 20) * np.pi
    _, h_sos = sosfreqz(sos, worN=w)
    _, h_zpk = freqz_zpk(z, p, k, worN=w)
    np.testing.assert_allclose(h_sos, h_zpk, rtol=1e-8)


def test_slip_stage_at_100khz_is_faithful_for_the_stage_corners() -> None:
    result = _run(str(SLIP_AC), "--node", "out", "--fs", "100000", "--method", "tustin", "--band", "1:10000",
                  "--json")
    data = _json(result)
    lines = _warnings(result)
    # only the op-amps' closed-loop poles (44 kHz, 3 MHz) are near/above Nyquist
    assert not any("1061" in line or " 670 Hz" in line for line in lines)
    assert data["error_report"]["max_magnitude_error_db"] < 0.1
    assert data["error_report"]["max_phase_error_deg"] < 1.0
    # with ideal op-amps nothing is near Nyquist: no warning at all, faithful up to 0.45 fs
    ideal = _run(str(SLIP_DESIGN), "--node", "out", "--fs", "100000", "--method", "tustin",
                 "--ideal-opamps", "--json")
    data = _json(ideal)
    assert _warnings(ideal) == [] and data["warnings"] == []
    assert data["error_report"]["band_hz"] == [1.0, 45000.0]
    assert data["error_report"]["max_magnitude_error_db"] < 0.1
    # closed form of thesis eqs. 4.15-4.16 (G = 1 + R5/R4), bilinear transform by scipy
    wc1 = 1 / (15e3 * 10e-9)
    w2 = 1 / math.sqrt(12e3 * 47e3 * 10e-9 * 10e-9)
    zeta = math.sqrt(12e3 / 47e3)
    pair = w2 * (-zeta + 1j * math.sqrt(1 - zeta**2))
    z, p, k = bilinear_zpk([0, 0, 0], [-wc1, pair, np.conj(pair)], 1 + 100e3 / 1.5e3, 100e3)
    _assert_same_roots(_roots(data["z"]), z, atol=1e-9)
    _assert_same_roots(_roots(data["p"]), p, atol=1e-9)
    assert data["k"] == pytest.approx(float(np.real(k)), rel=1e-9)


def test_matched_poles_are_exp_p_over_fs(capsys) -> None:  # noqa: ANN001
    data = _json(_in_process(str(SLIP_AC), "--node", "out", "--fs", "100000", "--method", "matched", "--json",
                             capsys=capsys))
    _, pa, _ = _analog_zpk(SLIP_AC)
    _assert_same_roots(_roots(data["p"]), np.exp(pa / 100e3), atol=1e-12)
    zeros = _roots(data["z"])
    assert np.sum(np.abs(zeros - 1) < 1e-12) == 3  # zeros at s = 0 map to z = 1 exactly


def test_rc_tustin_prewarp_zoh_impulse_closed_forms(rc: Path, capsys) -> None:  # noqa: ANN001
    def _run(*args: str) -> subprocess.CompletedProcess:
        return _in_process(*args, capsys=capsys)

    fs = 1000.0
    T = 1 / fs
    a = math.exp(RC_POLE * T)
    # Tustin with pre-warp at 100 Hz: exact response at 100 Hz
    data = _json(_run(str(rc), "--node", "out", "--fs", str(fs), "--method", "tustin", "--prewarp", "100",
                      "--json"))
    assert data["prewarp"] == 100.0
    zd, pd, kd = _roots(data["z"]), _roots(data["p"]), data["k"]
    point = np.exp(2j * np.pi * 100 / fs)
    discrete = kd * np.prod(point - zd) / np.prod(point - pd)
    analog = -RC_POLE / (2j * np.pi * 100 - RC_POLE)
    assert abs(discrete - analog) < 1e-12
    # ZOH: H(z) = (1 - a) / (z - a)
    data = _json(_run(str(rc), "--node", "out", "--fs", str(fs), "--method", "zoh", "--json"))
    assert data["z"] == [] and _roots(data["p"])[0] == pytest.approx(a, rel=1e-12)
    assert data["k"] == pytest.approx(1 - a, rel=1e-9)
    # impulse invariance with the mid-point correction: H(z) = (T/RC) (1/(1 - a/z) - 1/2)
    data = _json(_run(str(rc), "--node", "out", "--fs", str(fs), "--method", "impulse", "--json"))
    zd, pd, kd = _roots(data["z"]), _roots(data["p"]), data["k"]
    for f in (10.0, 150.0, 400.0):
        point = np.exp(2j * np.pi * f / fs)
        got = kd * np.prod(point - zd) / np.prod(point - pd)
        expected = (-RC_POLE * T) * (1 / (1 - a / point) - 0.5)
        assert abs(got - expected) < 1e-12 * abs(expected)


def test_between_two_nodes(tmp_path: Path, capsys) -> None:  # noqa: ANN001
    def _run(*args: str) -> subprocess.CompletedProcess:
        return _in_process(*args, capsys=capsys)

    path = tmp_path / "ladder.cir"
    path.write_text("ladder\nV1 in 0 ac 1\nR1 in a 1k\nC1 a 0 1u\nR2 a out 2k\nC2 out 0 470n\n")
    data = _json(_run(str(path), "--node", "out", "--input-node", "a", "--fs", "10000", "--method",
                      "matched", "--json"))
    assert _roots(data["p"])[0] == pytest.approx(math.exp(-1 / (2e3 * 470e-9) / 1e4), rel=1e-12)
    assert data["analog"]["input_node"] == "a"


def test_errors_are_one_line(rc: Path, tmp_path: Path, capsys) -> None:  # noqa: ANN001
    """In process (the subprocess path is the same main(); one subprocess case below)."""
    cases = [
        ([str(rc), "--node", "nope", "--fs", "1000", "--method", "zoh"], "unknown node"),
        ([str(rc), "--node", "out", "--fs", "1000", "--method", "zoh", "--prewarp", "10"], "applies only to"),
        ([str(rc), "--node", "out", "--fs", "1000", "--method", "tustin", "--prewarp", "600"], "Nyquist"),
        ([str(rc), "--node", "out", "--fs", "-5", "--method", "tustin"], "positive"),
        ([str(rc), "--node", "out", "--fs", "1000", "--method", "tustin", "--band", "1:600"], "Nyquist"),
        ([str(tmp_path / "missing.cir"), "--node", "out", "--fs", "1000", "--method", "tustin"], "not found"),
    ]
    for args, message in cases:
        result = _in_process(*args, capsys=capsys)
        assert result.returncode != 0
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
        assert message in lines[0]
    bad_method = _in_process(str(rc), "--node", "out", "--fs", "1000", "--method", "bogus", capsys=capsys)
    assert bad_method.returncode == 2 and "invalid choice" in bad_method.stderr
    result = _run(str(rc), "--node", "nope", "--fs", "1000", "--method", "zoh")
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and "unknown node" in result.stderr
