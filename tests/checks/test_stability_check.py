"""The ``stability`` design-rule check.

Oracles: the equal-component Sallen-Key low-pass with a VCVS of gain K has the damping ratio
``(3 - K)/2`` (fails for K > 3, warns below ``min_damping_ratio``); the thesis slip stage's
unity-gain Sallen-Key high-pass (C2 = C3 = 10 nF, R2 = 12 kOhm, R3 = 47 kOhm) has
``zeta = R2 (C2 + C3) / (2 sqrt(R2 R3 C2 C3))`` = 0.5053 with ideal op-amps.
"""

from __future__ import annotations

import math

import pytest

from circuitlab.checks import run_checks
from circuitlab.design import load_design
from support import DESIGNS


def _design(tmp_path, gain: float, extra: str = ""):
    (tmp_path / "net.cir").write_text(f"""* Sallen-Key low-pass, VCVS gain {gain}
V1 in 0 dc 0 ac 1
R1 in a 10k
R2 a b 10k
C1 a out 10n
C2 b 0 10n
E1 out 0 b 0 {gain}
.end
""")
    (tmp_path / "design.toml").write_text(f"""[design]
name = "sallen_key"
netlist = "net.cir"
[io]
input = "V1"
output = "out"
{extra}""")
    return load_design(tmp_path)


def _only(report):
    (finding,) = report.by_id("stability")
    return finding


def test_gain_of_four_fails(tmp_path):
    finding = _only(run_checks(_design(tmp_path, 4.0), only=["stability"]))
    assert finding.severity == "fail"
    assert finding.measured == pytest.approx(-0.5, abs=1e-9)
    assert "right half-plane" in finding.explanation and finding.suggestion


def test_barely_damped_stage_warns_and_the_limit_is_an_option(tmp_path):
    finding = _only(run_checks(_design(tmp_path, 2.95), only=["stability"]))
    assert finding.severity == "warning"
    assert finding.measured == pytest.approx(0.025, abs=1e-9)
    relaxed = _design(tmp_path, 2.95, "[checks.stability]\nmin_damping_ratio = 0.01\n")
    assert _only(run_checks(relaxed, only=["stability"])).severity == "pass"


def test_slip_stage_passes_with_its_sallen_key_damping():
    finding = _only(run_checks(load_design(DESIGNS / "slip_stage"), only=["stability"]))
    zeta = 12e3 * 20e-9 / (2 * math.sqrt(12e3 * 47e3 * 1e-16))
    assert finding.severity == "pass"
    # the TL074 model's finite gain-bandwidth moves it by ~1e-4
    assert finding.measured == pytest.approx(zeta, rel=1e-3)


def test_no_dynamics_is_skipped(tmp_path):
    (tmp_path / "net.cir").write_text("* divider\nV1 in 0 dc 1 ac 1\nR1 in out 1k\nR2 out 0 1k\n.end\n")
    (tmp_path / "design.toml").write_text('[design]\nname = "divider"\nnetlist = "net.cir"\n'
                                          '[io]\ninput = "V1"\noutput = "out"\n')
    report = run_checks(load_design(tmp_path), only=["stability"])
    assert not report.by_id("stability")
    assert any(check_id == "stability" and "no dynamics" in why for check_id, why in report.skipped)
