"""The dsp results speak the export vocabulary of ``analysis/results_ac.py``.

For the envelope, slip-stage, discretization-error, method-comparison and slip-comparison
results: ``to_csv`` written to a file and read back with the csv module equals ``to_dict``'s
numbers to 1e-12, ``to_dict`` passes ``json.dumps(allow_nan=False)``, ``to_dataframe`` raises
one line naming pandas (or gives the CSV's columns), ``plot`` returns a Figure, and a CSV is
never written onto an input.
"""

from __future__ import annotations

import csv
import io

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from support import assert_export_contract
from matplotlib.figure import Figure

from circuitlab.dsp.blocks import slip_stage
from circuitlab.dsp.compare import DetectorSpec, compare_slip_detection
from circuitlab.dsp.discretize import compare_methods, discretize
from circuitlab.dsp.envelope import EnvelopeDetector
from circuitlab.dsp.metrics import evaluate_detection
from circuitlab.dsp.spectra import spectrogram, suggest_band, welch_psd
from circuitlab.dsp.trials import generate_trial
from circuitlab.errors import CircuitlabError

try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False

#: One real pole at 100 Hz and one at 2 kHz (rad/s), unit DC gain.
ZEROS, POLES = [], [-2 * np.pi * 100.0, -2 * np.pi * 2e3]
GAIN = float(np.prod(np.abs(POLES)))


@pytest.fixture(scope="module")
def results():
    fs = 20e3
    time = np.arange(400) / fs
    burst = np.vstack([0.8 * np.sin(2 * np.pi * 300 * time), 0.5 * np.sin(2 * np.pi * 500 * time)])
    envelope = EnvelopeDetector().simulate(burst, fs)
    stage = slip_stage().simulate(0.05 * np.sin(2 * np.pi * 300 * time), fs, band=(10.0, 5e3))
    report = discretize(ZEROS, POLES, GAIN, 20e3, method="tustin").error_report(band=(10.0, 2e3), n=40)
    methods = compare_methods(ZEROS, POLES, GAIN, 20e3, band=(10.0, 2e3), methods=("tustin", "zoh"), n=40)
    detectors = (DetectorSpec("analog", "b", "analog"),
                 DetectorSpec("c2d-tustin", "c", "tustin", method="tustin"))
    comparison = compare_slip_detection(n_trials=1, seed=5, calibration_trials=1, detectors=detectors)
    noise = np.random.default_rng(4).normal(0.0, 0.01, (2, 4096))
    tone = np.sin(2 * np.pi * 1250.0 * np.arange(4096) / fs)
    psd = welch_psd(noise + tone, fs, nperseg=256)
    trial = np.arange(6500) / 1000.0
    metrics = evaluate_detection(trial, ((trial >= 2.05) & (trial < 4.0)) | ((trial >= 5.0) & (trial < 5.2)),
                                 [(2.0, 4.5), (6.0, 6.3)])
    return {"trial": generate_trial("mems", seed=3), "metrics": metrics, "envelope": envelope, "stage": stage, "report": report, "methods": methods,
            "comparison": comparison, "psd": psd, "spectrogram": spectrogram(noise + tone, fs, nperseg=256),
            "band": suggest_band(psd, welch_psd(noise, fs, nperseg=256), fraction=0.9)}


def read_back(result, path):
    """``result.to_csv(path)`` read back from the file as columns of text; the returned text is the file's."""
    text = result.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    return {name: [row[name] for row in rows] for name in rows[0]}


def numbers(texts):
    return np.array([float(text) if text != "" else np.nan for text in texts])


def close(actual, expected):
    expected = np.array([np.nan if value is None else value for value in expected], dtype=float)
    return np.allclose(numbers(actual), expected, rtol=1e-12, atol=0, equal_nan=True)


def test_envelope_csv_is_the_dict(results, tmp_path):
    result, data = results["envelope"], results["envelope"].to_dict()
    columns = read_back(result, tmp_path / "envelope.csv")
    assert close(columns["time_s"], data["time_s"])
    assert close(columns["ch1"], data["envelope"][0]) and close(columns["ch2"], data["envelope"][1])
    # a half-wave rectifier into R || C: the envelope rises and stays below the 0.8 V peak
    assert 0 < max(data["envelope"][0]) < 0.8


def test_slip_stage_csv_is_the_dict(results, tmp_path):
    data = results["stage"].to_dict()
    columns = read_back(results["stage"], tmp_path / "stage.csv")
    assert close(columns["time_s"], data["time_s"])
    assert close(columns["filtered_ch1"], data["filtered"][0])
    assert close(columns["envelope_ch1"], data["envelope"][0])
    assert data["engine"] == "discrete" and data["error_report"]["max_magnitude_error_db"] >= 0


def test_error_report_csv_is_the_dict(results, tmp_path):
    result, data = results["report"], results["report"].to_dict()
    columns = read_back(result, tmp_path / "report.csv")
    for name in ("frequency_hz", "analog_db", "discrete_db", "magnitude_error_db", "phase_error_deg",
                 "group_delay_analog_s", "group_delay_discrete_s"):
        assert close(columns[name], data[name]), name
    assert data["max_magnitude_error_db"] == pytest.approx(np.max(np.abs(data["magnitude_error_db"])), rel=1e-12)
    # the analog column is the closed form 1 / ((1 + j f/100)(1 + j f/2000)) in dB
    f = np.array(data["frequency_hz"])
    closed = -10 * np.log10((1 + (f / 100) ** 2) * (1 + (f / 2e3) ** 2))
    assert np.allclose(data["analog_db"], closed, rtol=0, atol=1e-9)


def test_method_comparison_csv_is_the_dict(results, tmp_path):
    data = results["methods"].to_dict()
    columns = read_back(results["methods"], tmp_path / "methods.csv")
    assert columns["method"] == [entry["method"] for entry in data["methods"]] == ["tustin", "zoh"]
    for name in ("max_magnitude_error_db", "max_phase_error_deg", "max_group_delay_error_s"):
        assert close(columns[name], [entry[name] for entry in data["methods"]]), name
    assert close(columns["fs"], [data["fs"]] * 2)


def test_slip_comparison_csv_is_the_dict(results, tmp_path):
    data = results["comparison"].to_dict()
    columns = read_back(results["comparison"], tmp_path / "comparison.csv")
    rows = data["summaries"]
    assert columns["detector"] == [row["detector"] for row in rows]
    for name in ("mean_delay_ms", "false_positive_percent", "threshold", "tpr_ci_low", "tpr_ci_high"):
        assert close(columns[name], [row[name] for row in rows]), name
    assert data["thresholds"]["analog"] == pytest.approx(rows[0]["threshold"], rel=1e-12)


def test_analog_block_csv_is_its_response(tmp_path):
    block = slip_stage().block
    freqs = np.geomspace(10.0, 1e4, 30)
    text = block.to_csv(tmp_path / "block.csv", freqs=freqs)
    assert (tmp_path / "block.csv").read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    expected = 20 * np.log10(np.abs(block.frequency_response(freqs)))
    assert close([row["mag_db"] for row in rows], expected) and close([row["freq_hz"] for row in rows], freqs)
    assert isinstance(block.plot(freqs=freqs), Figure)
    source = tmp_path / "in.csv"
    source.write_text("x\n")
    with pytest.raises(CircuitlabError):
        block.to_csv(source, inputs=[source])
    assert source.read_text() == "x\n"


def test_trial_csv_is_the_dict(results, tmp_path):
    data = results["trial"].to_dict()
    columns = read_back(results["trial"], tmp_path / "trial.csv")
    assert close(columns["time_s"], data["time_s"]) and close(columns["ch16"], data["signals"][15])
    assert data["ground_truth"]["slip_start"] < data["ground_truth"]["slip_end"] and data["fs"] == 380.0


def test_detection_metrics_csv_is_the_dict(results, tmp_path):
    data = results["metrics"].to_dict()
    columns = read_back(results["metrics"], tmp_path / "metrics.csv")
    for name in ("start_s", "end_s", "delay_s", "detected"):
        assert close(columns[name], data[name]), name
    # the first slip is found 50 ms after its start, the second never; 0.2 s ON outside 4.2 s of no slip
    assert data["delay_s"][0] == pytest.approx(0.05, abs=1e-9) and data["delay_s"][1] is None
    assert data["true_positive_rate"] == 0.5
    assert data["false_positive_percent"] == pytest.approx(100 * 0.2 / (6.5 - 2.5 - 0.3), rel=1e-9)


def test_spectra_csv_is_the_dict(results, tmp_path):
    psd, data = results["psd"], results["psd"].to_dict()
    columns = read_back(psd, tmp_path / "psd.csv")
    assert close(columns["frequency_hz"], data["frequency_hz"]) and close(columns["ch2"], data["psd"][1])
    # the 1250 Hz tone sits on a bin (fs / nperseg = 78.125 Hz): the peak of both channels
    assert list(psd.peak_frequency(f_min=100.0)) == [1250.0, 1250.0]
    grid = results["spectrogram"].to_dict()
    columns = read_back(results["spectrogram"], tmp_path / "spectrogram.csv")
    n_freqs = len(grid["frequency_hz"])
    assert close(columns["time_s"][:n_freqs], [grid["time_s"][0]] * n_freqs)
    assert close(columns["ch1"], np.array(grid["power"][0]).T.ravel())
    band = results["band"].to_dict()
    columns = read_back(results["band"], tmp_path / "band.csv")
    assert close(columns["excess"], band["excess"]) and close(columns["in_band"], band["in_band"])
    assert band["f_low"] <= 1250.0 <= band["f_high"] and band["captured"] >= 0.9


@pytest.mark.parametrize("name", ["trial", "metrics", "envelope", "stage", "report", "methods", "comparison", "psd", "spectrogram",
                                  "band"])
def test_dict_json_dataframe_plot_and_inputs(results, name, tmp_path):
    result = results[name]
    assert_export_contract(result, tmp_path)


def test_slip_comparison_plot_kinds(results):
    for kind in ("delays", "false_positives", "responses", "example"):
        assert isinstance(results["comparison"].plot(kind), Figure)
    with pytest.raises(CircuitlabError, match="unknown plot kind"):
        results["comparison"].plot("spectrum")
