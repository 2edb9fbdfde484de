""":class:`SlipDetection` speaks the export vocabulary of ``analysis/results_ac.py``.

A detection run on a synthetic burst: ``to_csv`` read back equals ``to_dict``'s decisions and
:meth:`SlipDetection.time` exactly, ``to_dict`` is strict JSON, ``to_dataframe`` has the CSV's
columns (or raises one line naming pandas), ``plot`` returns a Figure, and the CSV is never
written onto an input.
"""

from __future__ import annotations

import csv
import io
import json

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest
from matplotlib.figure import Figure

from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.dsp.pipeline import SlipPipeline
from circuitlab.dsp.presets import preset

try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False


@pytest.fixture(scope="module")
def detection():
    config = preset("fsr")
    time = np.arange(int(0.6 * config.fs)) / config.fs
    burst = np.where((time > 0.2) & (time < 0.4), 0.2 * np.sin(2 * np.pi * 300 * time), 0.0)
    signal = np.tile(burst, (2, 1)) + 1.0
    return SlipPipeline(config).run_batch(signal)


def test_csv_reads_back_the_dict_and_the_times(detection, tmp_path):
    path = tmp_path / "slip.csv"
    text = detection.to_csv(path, per_channel=True)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    data = detection.to_dict()
    assert [int(row["slip"]) for row in rows] == data["decision"]
    assert [int(row["slip_ch1"]) for row in rows] == data["channel_decisions"][0]
    assert np.array_equal([float(row["time_s"]) for row in rows], detection.time())
    assert 0 < sum(data["decision"]) < data["n_samples"]  # the burst is detected, the quiet part is not


def test_dict_json_dataframe_plot_and_inputs(detection, tmp_path):
    data = detection.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert isinstance(detection.plot(), Figure)
    if HAVE_PANDAS:
        assert list(detection.to_dataframe().columns) == ["time_s", "slip"]
    else:
        with pytest.raises(AnalysisError) as error:
            detection.to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)
    source = tmp_path / "in.csv"
    source.write_text("x\n")
    with pytest.raises(CircuitlabError):
        detection.to_csv(source, inputs=[source])
    assert source.read_text() == "x\n"
