"""Tests of circuitlab.report (figures, HTML, build_report) and ``circuitlab report``.

Oracles: closed forms (RC corner 1/(2π·R·C), non-inverting gain 1 + R5/R4, the single-pole
open-loop line crossing at GBW/noise gain), the ngspice reference corner quoted in the slip
design (849.6 Hz), one plain silicon diode drop (~0.3-0.6 V), the PNG/SVG file formats, the checks
run independently with circuitlab.checks.run_checks, and the bytes written on disk.
"""

from __future__ import annotations

import base64
import json
import math
import re
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from circuitlab.errors import CircuitlabError
from circuitlab import figures
from circuitlab.report import html
from circuitlab.report.build import ReportError, build_report, check_output_folder

from support import DESIGNS

DESIGN_NAMES = ("slip_stage", "accelerometer_rc", "fsr_force_channel")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _design_folder(name: str) -> Path:
    folder = DESIGNS / name
    if not (folder / "design.toml").exists():
        pytest.skip(f"designs/{name} does not exist yet")
    return folder


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    """Each design's report, built once (with timing)."""
    built = {}
    for name in DESIGN_NAMES:
        if not (DESIGNS / name / "design.toml").exists():
            continue
        out = tmp_path_factory.mktemp(f"report_{name}")
        started = time.perf_counter()
        result = build_report(DESIGNS / name, out)
        built[name] = (result, time.perf_counter() - started)
    return built


def _report(reports, name):
    _design_folder(name)
    return reports[name][0]


def _text(result) -> str:
    return result.html.read_text(encoding="utf-8")


# ---------------------------------------------------------------------------
# Every design
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_report_embeds_every_figure_and_writes_png_and_svg(reports, name):
    result = _report(reports, name)
    page = _text(result)
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(embedded) == len(result.figures) >= 2
    on_disk = {png.read_bytes() for png, _svg in result.figures.values()}
    assert {base64.b64decode(data) for data in embedded} == on_disk  # the page embeds exactly the files
    for png, svg in result.figures.values():
        assert png.read_bytes()[:8] == PNG_MAGIC
        text = svg.read_text(encoding="utf-8")
        assert "<svg" in text[:2000] and text.rstrip().endswith("</svg>")
        assert png.parent == result.folder and svg.parent == result.folder
    assert "<script" not in page.lower() and "http://" not in page.replace("http://www.w3.org", "")


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_report_has_the_check_table_with_every_finding(reports, name):
    from circuitlab.checks import run_checks
    from circuitlab.design import load_design

    result = _report(reports, name)
    page = _text(result)
    assert '<table class="checks">' in page
    table = page[page.index('<table class="checks">'):]
    table = table[: table.index("</table>")]
    findings = run_checks(load_design(DESIGNS / name)).findings
    rows = table.count("<tr>") - 1
    assert rows == len(findings) > 0
    for finding in findings:
        assert f"<td>{html.escape(finding.id)}</td>" in table
        assert f'class="badge {html.SEVERITY_CLASSES[finding.severity]}"' in table


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_report_lists_netlist_components_and_spec(reports, name):
    from circuitlab.design import load_design

    design = load_design(DESIGNS / name)
    page = _text(_report(reports, name))
    netlist = design.netlist_path.read_text(encoding="utf-8")
    assert html.escape(netlist.splitlines()[0]) in page
    for element in design.circuit.elements:
        assert f"<td>{html.escape(element.name)}</td>" in page
    for target in design.spec.targets:
        assert f"<td>{html.escape(target.name)}</td>" in page
    assert "±1 %" in page or "±15 %" in page or "±5 %" in page  # tolerances are listed


def test_report_generation_time(reports):
    if not reports:
        pytest.skip("no design yet")
    for name, (_result, seconds) in reports.items():
        assert seconds < 60.0, f"{name} took {seconds:.1f} s"


# ---------------------------------------------------------------------------
# Figures of merit shown in the reports
# ---------------------------------------------------------------------------


def _minus_3db(page: str) -> list[float]:
    from circuitlab.values import parse_value

    match = re.search(r"−3 dB points \([^)]*\)[^:]*: ([^.]+(?:\.\d+[^.,]*)*(?:, [^.]+(?:\.\d+[^.,]*)*)*)\.", page)
    assert match, "no −3 dB sentence"
    values = []
    for part in match.group(1).split(", "):
        number, unit = part.split(" ")
        values.append(parse_value(number + unit.replace("Hz", "")))
    return values


def test_accelerometer_corner_matches_rc_closed_form(reports):
    page = _text(_report(reports, "accelerometer_rc"))
    (corner,) = _minus_3db(page)
    assert corner == pytest.approx(1 / (2 * math.pi * 32e3 * 10e-9), rel=1e-3)  # 497.4 Hz


def test_slip_stage_corners_and_family(reports):
    from circuitlab.design import load_design
    from circuitlab.report.build import corner_sensitivities

    result = _report(reports, "slip_stage")
    page = _text(result)
    low, high = _minus_3db(page)
    assert low == pytest.approx(849.6, rel=5e-3)  # ngspice reference quoted in the design
    # upper corner: the X1 loop closes at GBW/(1 + R5/R4) with the single-pole model
    assert high == pytest.approx(3e6 / (1 + 100e3 / 1.5e3), rel=0.03)
    assert {"bode", "family", "gbw"} <= set(result.figures)
    # regression: the family varied the gain resistor R4, whose curves all share the low corner; it
    # now varies the on-board part that moves the (ideal-op-amp) corners most
    design = load_design(DESIGNS / "slip_stage")
    sensitivities = corner_sensitivities(design, np.geomspace(1.0, 1e6, 601))
    assert sensitivities["R4"] == pytest.approx(0.0, abs=1e-3) and sensitivities["R5"] == pytest.approx(0.0, abs=1e-3)
    chosen = max((n for n in sensitivities if n not in design.off_board), key=sensitivities.get)
    header, *rows = _table_rows(page[page.index('id="family"'):])
    assert header[0] == chosen and len(rows) == 5
    lows = [_hz_cell(row[2].split(",")[0]) for row in rows]
    assert max(lows) / min(lows) > 1.3  # the corners move across the family
    assert all(np.diff(lows) < 0) or all(np.diff(lows) > 0)


def test_corner_sensitivity_of_an_rc_is_one():
    """fc = 1/(2π R C): |d ln fc / d ln R| = |d ln fc / d ln C| = 1 (a 1 % step gives exactly 1)."""
    from circuitlab.design import load_design
    from circuitlab.report.build import corner_sensitivities

    sensitivities = corner_sensitivities(load_design(DESIGNS / "accelerometer_rc"), np.geomspace(1.0, 1e5, 501))
    assert sensitivities == pytest.approx({"R1": 1.0, "C1": 1.0}, abs=2e-3)


def test_slip_stage_gbw_table(reports):
    page = _text(_report(reports, "slip_stage"))
    section = page[page.index('id="gbw"'):]
    row = re.search(r"<td>X1</td>.*?</tr>", section, re.S).group(0)
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", row)
    assert float(cells[3]) == pytest.approx(1 + 100e3 / 1.5e3, rel=1e-3)  # noise gain of X1
    bandwidth = cells[4].split(" ")
    from circuitlab.values import parse_value

    value = parse_value(bandwidth[0] + bandwidth[1].replace("Hz", ""))
    assert value == pytest.approx(3e6 / (1 + 100e3 / 1.5e3), rel=5e-3)


def _table_rows(section: str) -> list[list[str]]:
    import html as html_lib

    table = section[section.index("<table"):section.index("</table>")]
    return [[html_lib.unescape(re.sub("<[^>]+>", "", cell)).strip()
             for cell in re.findall(r"<t[hd][^>]*>(.*?)</t[hd]>", row, re.S)]
            for row in re.findall(r"<tr>(.*?)</tr>", table, re.S)]


def _hz_cell(cell: str) -> float:
    number, unit = cell.split(" ")
    return float(number) * {"Hz": 1.0, "kHz": 1e3, "MHz": 1e6, "GHz": 1e9}[unit]


def test_gbw_table_uses_the_gbw_checks_definitions(reports):
    """Noise gain, closed-loop bandwidth and gain error in the table are the gbw check's figures."""
    from circuitlab.checks import run_checks
    from circuitlab.design import load_design

    page = _text(_report(reports, "slip_stage"))
    header, *rows = _table_rows(page[page.index('id="gbw"'):])
    assert "GBW / noise gain" in header[4] and "|1/β|" in header[5]
    findings = {f.elements[0]: f for f in run_checks(load_design(DESIGNS / "slip_stage"), only=["gbw"]).findings
                if f.details and "noise_gain" in f.details}
    for row in rows:
        finding = findings[row[0]]
        assert float(row[3]) == pytest.approx(finding.details["noise_gain"], rel=1e-3)
        assert _hz_cell(row[4]) == pytest.approx(finding.measured, rel=1e-3)
        assert float(row[6].split()[0]) == pytest.approx(finding.details["gain_error_db_at_band_edge"], abs=1e-3)
    x2 = next(row for row in rows if row[0] == "X2")
    # the Sallen-Key buffer: 2.38 in band -> GBW/NG = 1.26 MHz; its 1/β falls to 1, meeting |A| near 3 MHz
    assert float(x2[3]) == pytest.approx(2.38, abs=0.01)
    assert _hz_cell(x2[4]) == pytest.approx(3e6 / float(x2[3]), rel=1e-3)
    assert _hz_cell(x2[5]) == pytest.approx(3e6, rel=0.02)


def test_family_corners_use_the_spec_definition(reports):
    """The family's −3 dB points are taken from the ideal-op-amp pass-band gain, as f3db_low_hz and the Bode section."""
    page = _text(_report(reports, "slip_stage"))
    bode_low = _minus_3db(page)[0]
    header, *rows = _table_rows(page[page.index('id="family"'):])
    assert "ideal op-amps" in header[2]
    nominal = next(row for row in rows if row[0] == f"{header[0]} = 10 nF")  # C1 (or C2, C3) nominal
    assert _hz_cell(nominal[2].split(",")[0]) == pytest.approx(bode_low, rel=1e-9)  # 848.27 Hz, not 829.6 Hz


def test_corner_is_quoted_alike_in_bode_text_spec_and_yield_tables(reports):
    """Regression: the Bode text said 20.34 Hz (a grid crossing) where the spec table said 20.333 Hz."""
    page = _text(_report(reports, "slip_stage"))
    text = re.search(r"−3 dB points \([^)]*\)[^:]*: ([^,]+),", page).group(1)
    spec_rows = {row[0]: row for row in _table_rows(page[page.index('id="spec"'):])}
    yield_rows = {row[0]: row for row in _table_rows(page[page.index('id="monte-carlo"'):])}
    assert text == spec_rows["f3db_low_hz"][3] == yield_rows["f3db_low_hz"][2] == "848.27 Hz"


def test_phase_convention_is_the_sweeps(reports):
    """Report figures and bode.csv unwrap the phase from its principal value at the lowest frequency, as sweep does."""
    from circuitlab.analysis.sweep import ac_family
    from circuitlab.design import load_design

    result = _report(reports, "slip_stage")
    data = np.genfromtxt(result.folder / "bode.csv", delimiter=",", names=True)
    assert -180.0 < data["phase_deg"][0] <= 180.0
    design = load_design(DESIGNS / "slip_stage")
    family = ac_family(design.linear_circuit(), {"R4": [1e3, 1.5e3, 2.2e3]}, node="out", source="V1",
                       frequencies=data["freq_hz"])
    plotted = np.array([figures._phase_deg(row, None, True) for row in family.response])
    np.testing.assert_allclose(plotted, family.phase_deg(), atol=1e-9)  # what `circuitlab sweep` plots
    np.testing.assert_allclose(plotted[1], data["phase_deg"], atol=1e-6)
    # the 3rd-order high-pass starts near -90° (principal value of +270°) and falls by 360° towards the band
    assert plotted[1][0] == pytest.approx(-90, abs=5) and plotted[1][np.argmin(abs(data["freq_hz"] - 5e3))] < -300


def test_slip_stage_burst_envelope(reports):
    result = _report(reports, "slip_stage")
    if "burst_2" not in result.figures:
        pytest.skip("transient engine not available: " + "; ".join(result.notes))
    data = np.genfromtxt(result.folder / "burst_2.csv", delimiter=",", names=True)
    out_peak = float(np.max(data["vout"]))
    env_peak = float(np.max(data["venv"]))
    drop = out_peak - env_peak
    assert 0.2 < drop < 0.7  # a plain silicon diode drops ~0.3-0.6 V (here at a few µA)
    # the envelope decays with tau = R6 C6 = 10 ms after the burst (ends at 30 ms)
    t = data["time_s"]
    v35, v45 = np.interp([0.035, 0.045], t, data["venv"])
    assert v45 / v35 == pytest.approx(math.exp(-0.010 / (100e3 * 100e-9)), rel=0.05)


def test_fsr_report_has_rw_ranking(reports):
    result = _report(reports, "fsr_force_channel")
    page = _text(result)
    assert "rw_family" in result.figures and "dc_transfer" in result.figures
    section = page[page.index('id="rw"'):]
    for label in ("1 kΩ", "2.2 kΩ", "30 kΩ"):
        assert f"<td>{label}</td>" in section
    ranking = (result.folder / "rw_ranking.csv").read_text().splitlines()
    assert ranking[0].startswith("rank,rw_ohm")
    top = [float(line.split(",")[1]) for line in ranking[1:4]]
    assert 2200.0 in top


def test_fsr_report_labels(reports, tmp_path, monkeypatch):
    """The off-board FSR is not shown as 'E24 ()', and the DC transfer's x-axis carries the force unit."""
    from circuitlab import figures as figure_module

    page = _text(_report(reports, "fsr_force_channel"))
    section = page[page.index('id="components"'):page.index('id="spec"')]
    assert "()" not in section
    row = re.search(r"<td>RFSR</td>.*?</tr>", section, re.S).group(0)
    assert "not checked (off board)" in row
    labels = []
    original = figure_module.curve_family_figure

    def spy(*args, **kwargs):
        labels.append(kwargs.get("xlabel"))
        return original(*args, **kwargs)

    monkeypatch.setattr(figure_module, "curve_family_figure", spy)
    build_report(DESIGNS / "fsr_force_channel", tmp_path / "out")
    assert "F (N)" in labels


# ---------------------------------------------------------------------------
# Safety: never into the design folder, never over an input
# ---------------------------------------------------------------------------


@pytest.fixture
def design_copy(tmp_path):
    folder = _design_folder("accelerometer_rc")
    copy = tmp_path / "accelerometer_rc"
    shutil.copytree(folder, copy)
    return copy


def _listing(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("target", [".", "report", "sub/deeper", "accelerometer_rc.cir", "design.toml"])
def test_refuses_to_write_into_the_design_folder(design_copy, target):
    before = _listing(design_copy)
    with pytest.raises(ReportError, match="refusing"):
        build_report(design_copy, design_copy / target)
    assert _listing(design_copy) == before
    assert not (design_copy / "report").exists() and not (design_copy / "sub").exists()


def test_refuses_an_input_file_outside_the_folder(design_copy, tmp_path):
    from circuitlab.design import load_design

    design = load_design(design_copy)
    with pytest.raises(ReportError):
        check_output_folder(design, design.source)
    assert issubclass(ReportError, CircuitlabError)
    existing_file = tmp_path / "not_a_folder.txt"
    existing_file.write_text("x")
    with pytest.raises(ReportError, match="not a folder"):
        build_report(design, existing_file)


def test_sibling_folder_with_common_prefix_is_allowed(design_copy):
    # "accelerometer_rc_report" starts with the design folder's name but is outside it
    result = build_report(design_copy, design_copy.parent / (design_copy.name + "_report"), transient=False,
                          formats=("png",))
    assert result.html.exists()
    assert all(not str(p).startswith(str(design_copy) + "/") for p in result.files)


def test_text_from_the_design_is_escaped(design_copy, tmp_path):
    netlist = design_copy / "accelerometer_rc.cir"
    lines = netlist.read_text().splitlines()
    lines.insert(1, "* <script>alert('x')</script> & <b>bold</b>")
    netlist.write_text("\n".join(lines) + "\n")
    toml = design_copy / "design.toml"
    toml.write_text(toml.read_text().replace('description = "', 'description = "<img src=x onerror=alert(1)> ', 1))
    result = build_report(design_copy, tmp_path / "escaped", formats=("png",))
    page = _text(result)
    assert "<script>" not in page and "<img src=x" not in page
    assert "&lt;script&gt;alert(&#x27;x&#x27;)&lt;/script&gt; &amp; &lt;b&gt;bold&lt;/b&gt;" in page
    assert "&lt;img src=x onerror=alert(1)&gt;" in page


# ---------------------------------------------------------------------------
# Figure helpers
# ---------------------------------------------------------------------------


def test_minus_3db_points_of_an_rc_and_bode_figure(tmp_path):
    frequency = np.geomspace(1.0, 1e6, 601)
    fc = 1 / (2 * math.pi * 1e3 * 1e-6)
    response = 1 / (1 + 1j * frequency / fc)
    (point,) = figures.minus_3db_points(frequency, response)
    assert point == pytest.approx(fc, rel=1e-3)
    limits = [figures.SpecLimit("fc", "frequency", low=0.98 * fc, high=1.02 * fc, target=fc),
              figures.SpecLimit("gain", "gain_db", low=-0.5, high=0.5, target=0.0, at_hz=10.0),
              figures.SpecLimit("att", "gain_db", high=-20.0, at_hz=1e4),
              figures.SpecLimit("band", "band", low=1.0, high=100.0),
              figures.SpecLimit("nyquist", "line", target=1e3)]
    figure = figures.bode_figure(frequency, response, limits=limits, title="RC")
    png = figures.save_figure(figure, tmp_path / "rc.png")
    svg = figures.save_figure(figure, tmp_path / "rc.svg")
    assert png.read_bytes()[:8] == PNG_MAGIC and "<svg" in svg.read_text()[:2000]
    with pytest.raises(CircuitlabError, match=".png or .svg"):
        figures.save_figure(figure, tmp_path / "rc.jpg")
    with pytest.raises(CircuitlabError):
        figures.SpecLimit("x", "wobble")


def test_open_loop_line_and_closed_loop_bandwidth():
    frequency = np.geomspace(1.0, 1e8, 2001)
    gain = figures.open_loop_gain(frequency, 2e5, 3e6)
    fp = 3e6 / 2e5
    np.testing.assert_allclose(np.abs(gain), 2e5 / np.sqrt(1 + (frequency / fp) ** 2), rtol=1e-12)
    # well above fp = GBW/A0 = 15 Hz the line is GBW/f
    assert abs(figures.open_loop_gain(1e5, 2e5, 3e6)) == pytest.approx(30.0, rel=1e-6)
    stage = figures.StageGain("X1", frequency, np.full(frequency.shape, 67.67 + 0j), 2e5, 3e6)
    crossing = stage.closed_loop_bandwidth
    exact = math.sqrt((2e5 / 67.67) ** 2 - 1) * 3e6 / 2e5  # |A0/(1+jf/fp)| = NG
    assert crossing == pytest.approx(exact, rel=2e-3)


def test_histogram_and_transient_figures():
    rng = np.random.default_rng(1)
    figure = figures.histogram_figure(rng.normal(1.0, 0.1, 20000), label="fc", unit="kHz", limits=(0.9, 1.1),
                                      nominal=1.0)
    title = figure.axes[0].get_title()
    inside = float(re.search(r"([\d.]+) % within", title).group(1))
    assert inside == pytest.approx(68.27, abs=1.5)  # ±1 σ of a normal distribution (binomial σ 0.33 %)
    time_axis = np.linspace(0, 0.01, 101)
    figure = figures.transient_figure(time_axis, {"v(env)": np.sin(time_axis)}, sampled="v(env)", sample_rate=2e3)
    assert figures.figure_bytes(figure)[:8] == PNG_MAGIC


def test_html_helpers_escape():
    cell = "<b>&"
    fragment = html.table(["a<b"], [[cell], [html.raw(html.severity_badge("fail"))]])
    assert "&lt;b&gt;&amp;" in fragment and "a&lt;b" in fragment and 'class="badge sev-fail"' in fragment
    page = html.render_page("t<", [html.paragraph("<p>")])
    assert "<title>t&lt;</title>" in page and "&lt;p&gt;" in page


# ---------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------


def test_cli_report(tmp_path, capsys):
    from circuitlab.cli.main import main

    folder = _design_folder("accelerometer_rc")
    out = tmp_path / "acc_report"
    status = main(["report", str(folder), "-o", str(out), "--no-transient", "--json"])
    captured = capsys.readouterr()
    assert status == 0
    data = json.loads(captured.out)
    assert Path(data["html"]).exists() and "bode" in data["figures"]
    assert "circuitlab report:" in captured.err and "done" in captured.err  # progress on stderr

    status = main(["report", str(folder), "-o", str(folder / "inside")])
    captured = capsys.readouterr()
    assert status == 2 and "refusing" in captured.err and "Traceback" not in captured.err
    assert len(captured.err.strip().splitlines()) <= 2
    assert not (folder / "inside").exists()


def test_accelerometer_monte_carlo_mean(reports):
    result = _report(reports, "accelerometer_rc")
    if "monte_carlo" not in result.figures:
        pytest.skip("tolerance module not available")
    page = _text(result)
    rows = {row[0]: row for row in _table_rows(page[page.index('id="monte-carlo"'):])}
    mean = _hz_cell(rows["fc_hz"][3])
    # E[1/(2π R C)] with R uniform ±15 % and C gaussian (10 % = 3 σ): E[1/R] = ln(1.15/0.85)/(0.3 R0),
    # E[1/C] ≈ (1 + σ²)/C0; 2000 samples give a standard error of about 1 Hz
    expected = 1 / (2 * math.pi * 32e3 * 10e-9) * math.log(1.15 / 0.85) / 0.3 * (1 + (0.1 / 3) ** 2)
    assert mean == pytest.approx(expected, abs=4.0)


def test_check_table_keeps_the_units_of_the_limits(reports):
    """Regression: a slew rate of 0.0206 V/us was shown as "20.61 mV/us" (or µV/us) next to "13 V/us"."""
    from circuitlab.checks import run_checks
    from circuitlab.design import load_design
    from circuitlab.values import format_quantity

    page = _text(_report(reports, "slip_stage"))
    rows = [row for row in _table_rows(page[page.index('id="checks"'):]) if row[0] == "slew"]
    findings = [f for f in run_checks(load_design(DESIGNS / "slip_stage"), only=["slew"]).findings]
    assert len(rows) == len(findings) == 2
    for row, finding in zip(rows, findings):
        assert row[3] == format_quantity(finding.measured, "V/us") and row[3].endswith(" V/us")
        assert row[4] == "13 V/us"
        assert float(row[3].split()[0]) == pytest.approx(finding.measured, rel=1e-4)


@pytest.mark.parametrize("name", DESIGN_NAMES)
def test_components_table_has_no_empty_column(reports, name):
    """Regression: the components table's last column had no header and was empty for on-board parts."""
    page = _text(_report(reports, name))
    header, *rows = _table_rows(page[page.index('id="components"'):])
    assert all(header) and header[-1] == "placement"
    for column in range(len(header)):
        assert any(row[column] not in ("", "–") for row in rows) or header[column] in ("series (member)", "package")
    assert all(row[-1] in ("on board", "off board", "–") for row in rows)
