"""The design results speak the export vocabulary of ``analysis/results_ac.py``.

For the ``[spec]`` evaluation of ``designs/accelerometer_rc`` (:class:`SpecReport` and its
:class:`TargetResult`) and the noise section of a small RC design with an ``[adc]``:
``to_csv`` read back equals ``to_dict`` to 1e-12, ``to_dict`` is strict JSON (a failed
measurement's NaN is null), ``to_dataframe`` raises one line naming pandas (or gives the CSV's
columns), ``plot`` returns a Figure, and a CSV is never written onto an input.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from support import assert_export_contract, DESIGNS
from circuitlab.design import load_design
from circuitlab.design.noise import noise_section
from circuitlab.design.spec import SpecReport

@pytest.fixture(scope="module")
def results(tmp_path_factory):
    report = load_design(DESIGNS / "accelerometer_rc" / "design.toml").evaluate_spec()
    failed = dataclasses.replace(report.results[0], measured_value=math.nan, error="no -3 dB crossing")
    folder = tmp_path_factory.mktemp("rc")
    (folder / "rc.cir").write_text("rc low-pass\nV1 in 0 dc 0 ac 1\nR1 in out 100k\nC1 out 0 10p\n.end\n")
    (folder / "design.toml").write_text(
        '[design]\nname = "rc"\nnetlist = "rc.cir"\n\n[io]\ninput = "V1"\noutput = "out"\n\n'
        "[spec]\nband_hz = [10.0, 1e6]\n\n[adc]\nbits = 12\nfull_scale_v = 3.3\n")
    section = noise_section(load_design(folder / "design.toml"))
    return {"report": report, "target": report.results[0], "failed": failed,
            "failed_report": SpecReport(design="failed", results=(failed,)), "noise": section}


def read_back(result, path):
    text = result.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    return {name: [row[name] for row in rows] for name in rows[0]}


def close(texts, expected):
    actual = np.array([float(t) if t != "" else np.nan for t in texts])
    expected = np.array([np.nan if e is None else float(e) for e in expected])
    return np.allclose(actual, expected, rtol=1e-12, atol=0, equal_nan=True)


def test_spec_csv_is_the_dict(results, tmp_path):
    report = results["report"]
    targets = report.to_dict()["targets"]
    columns = read_back(report, tmp_path / "spec.csv")
    assert columns["name"] == [t["name"] for t in targets] == ["fc_hz"]
    for name in ("target", "low", "high", "formula_value", "measured_value", "margin"):
        assert close(columns[name], [t[name] for t in targets]), name
    assert columns["passed"] == ["1"] and targets[0]["passed"] is True
    # the closed form of the thesis' accelerometer filter: 1 / (2 pi 32 kOhm 10 nF) = 497.4 Hz
    assert targets[0]["formula_value"] == pytest.approx(1 / (2 * math.pi * 32e3 * 10e-9), rel=1e-12)
    assert read_back(results["target"], tmp_path / "target.csv") == columns


def test_failed_measurement_is_null_in_json_and_empty_in_csv(results, tmp_path):
    data = results["failed"].to_dict()
    assert data["measured_value"] is None and data["margin"] is None and data["passed"] is False
    columns = read_back(results["failed"], tmp_path / "failed.csv")
    assert columns["measured_value"] == [""] and columns["error"] == ["no -3 dB crossing"]


@pytest.mark.parametrize("name", ["report", "target", "failed", "failed_report", "noise"])
def test_dict_json_dataframe_plot_and_inputs(results, name, tmp_path):
    result = results[name]
    assert_export_contract(result, tmp_path)
