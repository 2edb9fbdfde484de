"""Execute the shipped notebooks (nbclient) and check their key figures.

Each notebook asserts its own figures; it also prints one ``SUMMARY {json}`` line that is
checked here against independent oracles: the thesis' statements about Rw (§2.3.2, Fig. 2.10), the
bridge closed form, the component values derived from the corners of thesis sec. 4.4.2 with
C = 10 nF and its closed forms (fc1 = 1/(2π·R1·C1),
f2, ζ = sqrt(R2/R3), G = 1 + R5/R4, GBW/G), the ngspice reference corner of the slip design
(849.6 Hz) and one plain silicon diode drop (~0.3-0.6 V at these currents).
"""

from __future__ import annotations

import json
import math

import pytest

from support import ROOT

NOTEBOOKS = ROOT / "notebooks"
TIMEOUT_S = 300

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")


@pytest.fixture(autouse=True)
def _kernel_finds_circuitlab(monkeypatch):
    """The kernel is a subprocess: let it import circuitlab from this checkout (installed or not)."""
    import os

    existing = os.environ.get("PYTHONPATH")
    monkeypatch.setenv("PYTHONPATH", str(ROOT) + (os.pathsep + existing if existing else ""))
    monkeypatch.setenv("MPLBACKEND", "Agg")


def _execute(name: str) -> tuple[object, dict]:
    path = NOTEBOOKS / name
    notebook = nbformat.read(path, as_version=4)
    nbformat.validate(notebook)
    client = nbclient.NotebookClient(notebook, timeout=TIMEOUT_S, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOKS)}})
    client.execute()
    summary = None
    for cell in notebook.cells:
        if cell.cell_type != "code":
            continue
        for output in cell.get("outputs", []):
            assert output.get("output_type") != "error", f"{name}: {output.get('ename')}: {output.get('evalue')}"
            if output.get("output_type") == "stream":
                for line in output.get("text", "").splitlines():
                    if line.startswith("SUMMARY "):
                        summary = json.loads(line[len("SUMMARY "):])
    assert summary is not None, f"{name} printed no SUMMARY line"
    return notebook, summary


def test_notebooks_are_valid_nbformat_v4_without_outputs():
    names = sorted(p.name for p in NOTEBOOKS.glob("*.ipynb"))
    assert {"wheatstone_resistor_choice.ipynb", "slip_stage_bode_gbw.ipynb"} <= set(names)
    for name in names:
        notebook = nbformat.read(NOTEBOOKS / name, as_version=4)
        nbformat.validate(notebook)
        assert notebook.nbformat == 4
        assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")


def test_wheatstone_resistor_choice_notebook():
    _notebook, s = _execute("wheatstone_resistor_choice.ipynb")
    gvs = 8542.0 / 2200.0  # G·Vs implied by Table 2.2.1 thumb row
    assert s["supply_v"] == pytest.approx(gvs / 2, rel=1e-9)

    def r_fsr(force):
        return 10 ** (-1.585 * math.log10(force) + 4.267)

    def span(rw, low, high):
        return gvs * abs(rw / (rw + r_fsr(high)) - rw / (rw + r_fsr(low)))

    # thesis: Rw = 1k gives under 1 V across 4-6 N and 6-8 N
    assert s["span_4_6_1k_v"] == pytest.approx(span(1e3, 4, 6), rel=1e-6) and s["span_4_6_1k_v"] < 1.0
    assert s["span_6_8_1k_v"] == pytest.approx(span(1e3, 6, 8), rel=1e-6) and s["span_6_8_1k_v"] < 1.0
    # thesis: 30k very sensitive at low force, loses resolution above 3 N
    sens = s["sensitivity_02_v_per_n"]
    assert sens["30k"] > sens["2.2k"] > sens["1k"]
    assert s["span_3_10_v"]["30k"] == pytest.approx(span(30e3, 3, 10), rel=1e-6)
    assert s["span_3_10_v"]["30k"] < 0.25 * s["span_3_10_v"]["2.2k"]
    # thesis: 2.2k is the trade-off
    assert s["best"]["E12"] == 2200.0 and s["rank_2k2_e24"] <= 2
    assert 2.2e3 < s["balanced_rw_ohm"] < 2.5e3
    assert abs(span(s["balanced_rw_ohm"], 0.2, 3) - span(s["balanced_rw_ohm"], 3, 10)) < 1e-6
    if s["circuit_fom_difference"] is not None:
        assert s["circuit_fom_difference"] < 2e-3


def test_slip_stage_bode_gbw_notebook():
    if not (ROOT / "designs" / "slip_stage" / "design.toml").exists():
        pytest.skip("designs/slip_stage does not exist")
    _notebook, s = _execute("slip_stage_bode_gbw.ipynb")
    assert s["fc1_hz"] == pytest.approx(1 / (2 * math.pi * 15e3 * 10e-9), rel=1e-9)
    assert s["f2_hz"] == pytest.approx(1 / (2 * math.pi * 10e-9 * math.sqrt(12e3 * 47e3)), rel=1e-9)
    assert s["zeta"] == pytest.approx(math.sqrt(12e3 / 47e3), rel=1e-9)
    gain = 1 + 100e3 / 1.5e3
    assert s["gain"] == pytest.approx(gain, rel=1e-9)
    assert s["f3db_low_hz"] == pytest.approx(849.6, rel=5e-3)  # ngspice reference
    assert s["f3db_high_hz"] == pytest.approx(3e6 / gain, rel=0.03)
    assert s["rolloff_db_per_decade"] == pytest.approx(60.0, abs=0.5)  # third-order high-pass
    assert s["x1_closed_loop_bandwidth_hz"] == pytest.approx(3e6 / gain, rel=0.01)
    # single-pole gain error at 10 kHz: |1/(1 + G/A(f))| with A = GBW/(j f) well above fp
    expected = 20 * math.log10(abs(1 / (1 + gain / (2e5 / (1 + 1j * 10e3 * 2e5 / 3e6)))))
    assert s["x1_gain_error_db_10k"] == pytest.approx(expected, abs=1e-6)
    for r4, peak in s["r4_peak_db"].items():
        assert peak == pytest.approx(20 * math.log10(1 + 100e3 / float(r4)), abs=0.6)
    small_out, small_env = s["burst"]["0.005"]
    large_out, large_env = s["burst"]["0.033"]
    assert small_out == pytest.approx(0.005 * gain, rel=0.05)  # pass-band gain at 1.5 kHz
    assert small_env < 0.1 * small_out
    assert 0.2 < large_out - large_env < 0.7
