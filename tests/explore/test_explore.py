"""Tests of circuitlab.explore (resistor-choice explorer) and ``circuitlab explore``.

Oracles: the thesis' statements about Rw = 1k / 2.2k / 30k (§2.3.2, Fig. 2.10), Table 2.2.1
as printed, the bridge law written out here (Vout = G·Vs·(1/2 − Rw/(Rw + R)) + V_off),
scipy root finding of the balanced Rw, a plain Python loop over the E24 pairs, the circuit's
own poles (MNA of a Sallen-Key netlist with an ideal op-amp) and the component values derived
from the corners of thesis sec. 4.4.2 (R1 = 15k; R2 = 12k, R3 = 47k with C = 10 nF).

Bridge model used throughout (stated in the module and the report): the physical (a < 0) row
"tripod (human), thumb" of Table 2.2.1, a = −1.585, b = 4.267; its c = −8542 V·Ω at
Rw = 2.2 kΩ and G = 2 implies G·Vs = 8542/2200 = 3.883 V (Vs = 1.941 V); d = −3.722 V
implies an offset of 1.78 V at the amplifier's reference pin with equal arms.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from circuitlab import explore
from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.values import series_values

from support import DESIGNS

A, B, C_ROW, D_ROW = -1.585, 4.267, -8542.0, -3.722  # Table 2.2.1, tripod (human), thumb
GAIN = 2.0
GVS = -C_ROW / 2200.0  # G·Vs implied by c at Rw = 2.2 kΩ
OFFSET = -D_ROW - GVS / 2  # so that d = -G·Vs/2 - V_off


def r_fsr(force):
    return 10.0 ** (A * np.log10(force) + B)


def vout(force, rw):
    """Independent closed form of the equal-arm bridge + difference amplifier."""
    return GVS * (0.5 - rw / (rw + r_fsr(force))) + OFFSET


def span(rw, low, high):
    return abs(vout(high, rw) - vout(low, rw))


def sensitivity(force, rw, step=1e-6):
    return abs(vout(force * (1 + step), rw) - vout(force * (1 - step), rw)) / (2 * step * force)


@pytest.fixture(scope="module")
def e24():
    return explore.explore_rw(series="E24")


# ---------------------------------------------------------------------------
# Bridge model
# ---------------------------------------------------------------------------


def test_bridge_law_reproduces_the_published_row_at_2k2():
    law = explore.BridgeLaw.from_table_row("tripod (human)", "thumb")
    force = np.geomspace(0.2, 8.0, 25)
    published = C_ROW / (2200.0 + r_fsr(force)) - D_ROW  # eq. 2 with the printed constants
    np.testing.assert_allclose(law.vout(force, 2200.0), published, rtol=0, atol=1e-9)
    assert law.supply == pytest.approx(GVS / GAIN, rel=1e-12)
    assert law.output_offset == pytest.approx(OFFSET, rel=1e-12)


def test_bridge_law_matches_closed_form_for_every_rw():
    law = explore.BridgeLaw.from_table_row()
    force = np.geomspace(0.2, 10.0, 30)[None, :]
    rw = np.array([470.0, 1e3, 2.2e3, 30e3, 100e3])[:, None]
    np.testing.assert_allclose(law.vout(force, rw), vout(force, rw), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.abs(law.sensitivity(force, rw)), sensitivity(force, rw), rtol=1e-6)


def test_mirrored_row_gives_the_same_law():
    # bipod/index has a < 0 already; robotic rows have a > 0 and must be mirrored to a < 0
    law = explore.BridgeLaw.from_table_row("tripod (robotic)", "thumb")
    assert law.a < 0
    force = np.geomspace(0.2, 8.0, 12)
    published = 8155.0 / (2200.0 + 10 ** (1.591 * np.log10(force) + 2.5)) - (-0.242)
    np.testing.assert_allclose(law.vout(force, 2200.0), published, atol=1e-9)


def test_unknown_row_is_a_clear_error():
    with pytest.raises(AnalysisError, match="no Table 2.2.1 row"):
        explore.BridgeLaw.from_table_row("tripod (human)", "pinky")


# ---------------------------------------------------------------------------
# The thesis' statements (sec. 2.3.2, Fig. 2.10)
# ---------------------------------------------------------------------------


def test_rw_1k_under_1v_across_4_6_and_6_8_newtons_but_so_is_2k2(e24):
    """The thesis' argument against 1 kΩ, checked against 2.2 kΩ: it does not discriminate.

    Both give under 1 V across 4–6 N and 6–8 N; above 3 N, 1 kΩ resolves *better* than 2.2 kΩ.
    What 1 kΩ loses is the low-force band (and so its span FOM rank).
    """
    c1k, c2k2 = e24.candidate(1e3), e24.candidate(2.2e3)
    for c in (c1k, c2k2):
        assert c.subrange_spans[0] == pytest.approx(span(c.rw, 4.0, 6.0), rel=1e-9)
        assert c.subrange_spans[1] == pytest.approx(span(c.rw, 6.0, 8.0), rel=1e-9)
        assert c.subrange_spans[0] < 1.0 and c.subrange_spans[1] < 1.0
    assert c2k2.subrange_spans == pytest.approx((0.596, 0.357), abs=1e-3)
    assert c1k.subrange_spans == pytest.approx((0.595, 0.438), abs=1e-3)
    # above 3 N 1k beats 2.2k: 6-8 N 0.438 vs 0.357 V, 3-10 N 1.707 vs 1.617 V; 4-6 N is a tie
    assert c1k.subrange_spans[1] > 1.2 * c2k2.subrange_spans[1]
    assert c1k.band_spans[1] > c2k2.band_spans[1]
    assert c1k.band_spans[1] == pytest.approx(1.707, abs=1e-3) and c2k2.band_spans[1] == pytest.approx(1.617, abs=1e-3)
    assert abs(c1k.subrange_spans[0] - c2k2.subrange_spans[0]) < 0.01
    # where 1k loses: below 3 N (0.899 vs 1.534 V)
    assert c1k.band_spans[0] < 0.6 * c2k2.band_spans[0]


def test_resolution_fom_ranks_1k_first_in_e12():
    """`circuitlab explore rw --series E12 --fom resolution`: 1 kΩ first (9.48 mN), 2.2 kΩ sixth."""
    e12 = explore.explore_rw(series="E12", figure_of_merit="resolution")
    assert e12.best.rw == 1000.0
    assert e12.best.worst_resolution == pytest.approx(9.48e-3, abs=0.01e-3)
    assert e12.candidate(2200.0).rank == 6


def test_low_force_sensitivity_ordering_30k_2k2_1k(e24):
    s = {rw: e24.candidate(rw).low_force_sensitivity for rw in (1e3, 2.2e3, 30e3)}
    assert s[30e3] > s[2.2e3] > s[1e3]
    for rw, value in s.items():
        assert value == pytest.approx(sensitivity(0.2, rw), rel=1e-5)
    assert s[30e3] > 5 * s[2.2e3]  # "really high sensitivity at low forces"


def test_rw_30k_loses_resolution_above_3_newtons(e24):
    high_30k = e24.candidate(30e3).band_spans[1]  # 3-10 N
    high_2k2 = e24.candidate(2.2e3).band_spans[1]
    assert e24.bands[1] == (3.0, 10.0)
    assert high_30k == pytest.approx(span(30e3, 3.0, 10.0), rel=1e-9)
    assert high_30k < 0.25 * high_2k2
    assert high_30k < 0.5  # under half a volt for 7 N
    # and most of its output swing is spent below 3 N
    assert e24.candidate(30e3).band_spans[0] > 9 * high_30k


def test_2k2_is_the_trade_off(e24):
    e12 = explore.explore_rw(series="E12")
    assert e12.best.rw == 2200.0
    ranked = [c.rw for c in e24.candidates]
    assert ranked.index(2200.0) < 2  # 2.4k (not in E12) edges it in E24
    assert e24.candidate(2200.0).fom > 0.95 * e24.best.fom
    assert e24.candidate(2200.0).fom > 1.5 * e24.candidate(1e3).fom
    assert e24.candidate(2200.0).fom > 4 * e24.candidate(30e3).fom


def test_span_fom_optimum_balances_the_two_bands():
    # continuous optimum: the Rw where the low- and high-force spans are equal
    balanced = brentq(lambda rw: span(rw, 0.2, 3.0) - span(rw, 3.0, 10.0), 500.0, 20e3)
    e96 = explore.explore_rw(series="E96")
    neighbours = [v for v in e96.rw_values if 0.9 * balanced < v < 1.1 * balanced]
    best_by_hand = max(neighbours, key=lambda rw: min(span(rw, 0.2, 3.0), span(rw, 3.0, 10.0)))
    assert e96.best.rw == best_by_hand
    assert 2.2e3 < balanced < 2.5e3
    assert e96.best.fom <= min(span(balanced, 0.2, 3.0), span(balanced, 3.0, 10.0)) + 1e-12


def test_fom_definition_for_every_candidate(e24):
    for c in e24.candidates[:20]:
        assert c.fom == pytest.approx(min(span(c.rw, 0.2, 3.0), span(c.rw, 3.0, 10.0)), rel=1e-9)
    foms = [c.fom for c in e24.candidates]
    assert foms == sorted(foms, reverse=True)
    assert [c.rank for c in e24.candidates] == list(range(1, len(foms) + 1))


def test_resolution_fom_is_the_worst_force_step():
    lsb = 5.0 / 4096
    result = explore.explore_rw(series="E24", figure_of_merit="resolution", lsb=lsb)
    grid = np.geomspace(0.2, 10.0, 2001)
    for c in result.candidates[:5]:
        worst = lsb / np.min(sensitivity(grid, c.rw))
        assert c.worst_resolution == pytest.approx(worst, rel=2e-3)
        assert -c.fom == pytest.approx(c.worst_resolution, rel=1e-12)
    # the absolute force resolution favours a smaller Rw than the span balance
    assert result.best.rw < 2.2e3


def test_design_netlist_gives_the_same_ranking():
    netlist = DESIGNS / "fsr_force_channel" / "fsr_force_channel.cir"
    if not netlist.exists():
        pytest.skip("designs/fsr_force_channel not written yet")
    from circuitlab.netlist.circuit import Circuit

    circuit = Circuit.from_spice(netlist)
    vs = float(circuit.param("VS").evaluate({}))
    offset = float(circuit.param("VOFF").evaluate({})) if circuit.param("VOFF") is not None else 0.0
    law = explore.BridgeLaw(a=A, b=B, supply=vs, gain=GAIN, output_offset=offset)
    by_law = explore.explore_rw(series="E12", law=law)
    by_circuit = explore.explore_rw(series="E12", circuit=circuit, node="out")
    assert [c.rw for c in by_circuit.candidates[:5]] == [c.rw for c in by_law.candidates[:5]]
    for x, y in zip(by_circuit.candidates, by_law.candidates):
        assert x.fom == pytest.approx(y.fom, rel=2e-3)  # TL074 A0 = 2e5 vs ideal amplifier


def test_bad_rw_options():
    with pytest.raises(AnalysisError, match="E-series"):
        explore.explore_rw(series="E7")
    with pytest.raises(AnalysisError, match="split_force"):
        explore.explore_rw(split_force=20.0)
    with pytest.raises(AnalysisError, match="force_range"):
        explore.explore_rw(force_range=(5.0, 1.0))
    with pytest.raises(AnalysisError, match="figure of merit"):
        explore.explore_rw(figure_of_merit="beauty")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        explore.explore_rw(colour="red")  # type: ignore[call-arg]


def test_rw_csv_and_dict(tmp_path, e24):
    path = tmp_path / "rw.csv"
    text = e24.to_csv(path)
    assert path.read_text() == text
    rows = text.strip().splitlines()
    assert len(rows) == len(e24.candidates) + 1
    first = rows[1].split(",")
    assert float(first[1]) == e24.best.rw
    data = json.loads(json.dumps(e24.to_dict(top=3)))
    assert len(data["candidates"]) == 3 and data["series"] == "E24"


# ---------------------------------------------------------------------------
# Filter stages
# ---------------------------------------------------------------------------


def test_highpass_thesis_target_with_10n():
    result = explore.explore_highpass_rc(fc=1.06e3, capacitor=10e-9, series="E24")
    derived = result.find(R1=15e3)
    assert derived is not None and derived.rank <= 3
    derived_error = abs(1 / (2 * math.pi * 15e3 * 10e-9) / 1.06e3 - 1)
    assert derived.error == pytest.approx(derived_error, rel=1e-9)
    assert result.best.error <= derived_error + 1e-15
    # worst case over the corners of R ±1 %, C ±5 % (closed form)
    fc = 1 / (2 * math.pi * 15e3 * 10e-9)
    low, high = derived.worst_case["fc"]
    assert low == pytest.approx(fc / (1.01 * 1.05), rel=1e-12)
    assert high == pytest.approx(fc / (0.99 * 0.95), rel=1e-12)
    assert derived.sensitivities["fc"] == {"R1": pytest.approx(-1, abs=1e-6), "C1": pytest.approx(-1, abs=1e-6)}
    sigma = math.sqrt((0.01 / math.sqrt(3)) ** 2 + (0.05 / math.sqrt(3)) ** 2)
    assert derived.sigma["fc"] == pytest.approx(sigma, rel=1e-6)


def test_sallen_key_thesis_target_with_10n():
    result = explore.explore_sallen_key(f0=670.0, zeta=0.5, capacitor=10e-9, series="E24")
    f0 = 1 / (2 * math.pi * 10e-9 * math.sqrt(12e3 * 47e3))
    zeta = math.sqrt(12e3 / 47e3)
    derived_error = math.hypot(f0 / 670 - 1, zeta / 0.5 - 1)
    derived = result.find(R2=12e3, R3=47e3)
    assert derived is not None and derived.rank <= 3
    assert derived.error == pytest.approx(derived_error, rel=1e-9)
    assert result.best.error <= derived_error + 1e-15
    assert derived.achieved["f0"] == pytest.approx(670.2, abs=0.05)  # derived values: 670.2 Hz
    assert derived.achieved["zeta"] == pytest.approx(0.505, abs=5e-4)  # derived values: 0.505
    s = derived.sensitivities
    assert s["f0"] == {k: pytest.approx(-0.5, abs=1e-6) for k in ("R2", "R3", "C2", "C3")}
    assert s["zeta"]["R2"] == pytest.approx(0.5, abs=1e-6)
    assert s["zeta"]["R3"] == pytest.approx(-0.5, abs=1e-6)
    assert abs(s["zeta"]["C2"]) < 1e-6 and abs(s["zeta"]["C3"]) < 1e-6


def test_sallen_key_search_equals_a_plain_loop():
    values = series_values("E24", 1e3, 100e3)
    best = min(itertools.product(values, values), key=lambda p: math.hypot(
        1 / (2 * math.pi * 10e-9 * math.sqrt(p[0] * p[1])) / 670 - 1, math.sqrt(p[0] / p[1]) / 0.5 - 1))
    result = explore.explore_sallen_key(f0=670.0, zeta=0.5, capacitor=10e-9, resistor_range=(1e3, 100e3))
    assert (result.best.values["R2"], result.best.values["R3"]) == best
    assert result.searched == len(values) ** 2


def test_sallen_key_formula_against_circuit_poles():
    from circuitlab.analysis.linear import prepare, transfer_function_zpk
    from circuitlab.netlist.circuit import Circuit

    text = """unity-gain Sallen-Key high-pass
V1 in 0 ac 1
C2 in a 10n
C3 a b 12n
R2 a out 12k
R3 b 0 47k
X1 b out out OPAMP_IDEAL
.end
"""
    flat = prepare(Circuit.from_spice(text))
    _zeros, poles, _gain = transfer_function_zpk(flat, "out")
    pole = poles[np.argmax(np.abs(poles.imag))]
    w0 = abs(pole)
    formula = explore.sallen_key_highpass(12e3, 47e3, 10e-9, 12e-9)
    assert float(formula["f0"]) == pytest.approx(w0 / (2 * math.pi), rel=1e-9)
    assert float(formula["zeta"]) == pytest.approx(-pole.real / w0, rel=1e-9)


def test_free_capacitor_search_is_no_worse_and_distinct():
    fixed = explore.explore_sallen_key(f0=670.0, zeta=0.5, capacitor=10e-9)
    free = explore.explore_sallen_key(f0=670.0, zeta=0.5)
    assert free.best.error <= fixed.best.error + 1e-15
    keys = {(round(c.achieved["f0"], 6), round(c.achieved["zeta"], 9)) for c in free.candidates}
    assert len(keys) == len(free.candidates)  # no scaled duplicates


def test_bad_filter_options():
    with pytest.raises(AnalysisError, match="fc"):
        explore.explore_highpass_rc(fc=-1.0)
    with pytest.raises(AnalysisError, match="tolerance"):
        explore.explore_highpass_rc(fc=1e3, tolerances={"R": 2.0})
    with pytest.raises(AnalysisError, match="unknown component"):
        explore.explore_sallen_key(f0=670, zeta=0.5, tolerances={"R9": 0.01})


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------


def _cli(capsys, *arguments):
    from circuitlab.cli.main import main

    status = main(list(arguments))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_cli_rw_json(capsys):
    status, out, err = _cli(capsys, "explore", "rw", "--series", "E12", "--force", "0.2:10", "--json", "--top", "3")
    assert status == 0
    data = json.loads(out)
    assert data["candidates"][0]["rw_ohm"] == 2200.0
    assert data["candidates"][0]["band_spans_v"][0] == pytest.approx(span(2200.0, 0.2, 3.0), rel=1e-9)
    assert "searching" in err


def test_cli_rw_resolution_fom_is_shown_alike_in_table_and_thesis_lines(capsys):
    status, out, _ = _cli(capsys, "explore", "rw", "--series", "E12", "--fom", "resolution")
    assert status == 0
    row = next(line for line in out.splitlines() if line.split()[:3] == ["1", "1", "kΩ"])
    assert row.split()[3:5] == ["9.48", "mN"]
    assert "thesis value 1000 ohm: rank 1 of 37, FOM 9.48 mN" in out
    assert "thesis value 2200 ohm: rank 6 of 37, FOM 13.5 mN" in out
    assert "FOM -" not in out
    status, out, _ = _cli(capsys, "explore", "rw", "--series", "E12")
    assert "thesis value 2200 ohm: rank 1 of 37, FOM 1.534 V" in out


def test_cli_rw_plot_and_csv(tmp_path, capsys):
    png, table = tmp_path / "rw.png", tmp_path / "rw.csv"
    status, out, _ = _cli(capsys, "explore", "rw", "--plot", str(png), "--csv", str(table))
    assert status == 0 and "thesis value 2200 ohm" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert table.read_text().startswith("rank,rw_ohm,fom")


def test_cli_sallen_key_text_and_json(capsys):
    status, out, _ = _cli(capsys, "explore", "sallen-key", "--f0", "670", "--zeta", "0.5", "--c", "10n")
    assert status == 0 and "12 k" in out and "47 k" in out
    status, out, _ = _cli(capsys, "explore", "highpass", "--fc", "1.06k", "--c", "10n", "--json")
    assert status == 0
    assert json.loads(out)["candidates"][0]["values"]["R1"] == 15000.0


def test_cli_errors_are_one_line(capsys):
    status, _out, err = _cli(capsys, "explore", "rw", "--series", "E5")
    assert status == 2 and "unknown E-series" in err and "Traceback" not in err
    status, _out, err = _cli(capsys, "explore", "rw", "--a=-1.5")
    assert status == 2 and "go together" in err
    with pytest.raises(SystemExit):
        _cli(capsys, "explore", "highpass", "--fc", "abc")


def test_errors_are_circuitlab_errors():
    assert issubclass(AnalysisError, CircuitlabError)
