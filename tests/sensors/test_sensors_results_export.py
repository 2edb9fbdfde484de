""":class:`HysteresisResult` speaks the export vocabulary of ``analysis/results_ac.py``.

A load/unload cycle whose branches differ by ``0.2 sin(pi F / 10)`` V over a 3 V span
(hysteresis 0.2 / 3 = 6.667 %): ``to_csv`` read back equals ``to_dict`` to 1e-12 and the
branches, ``to_dict`` is strict JSON, ``to_dataframe`` raises one line naming pandas (or gives
the CSV's columns), ``plot`` returns a Figure, and a CSV is never written onto an input.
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
from circuitlab.sensors.fsr.hysteresis import hysteresis

try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False

FORCE = np.linspace(0.0, 10.0, 21)
LOAD = 4 - 0.3 * FORCE + 0.1 * np.sin(np.pi * FORCE / 10)
UNLOAD = 4 - 0.3 * FORCE - 0.1 * np.sin(np.pi * FORCE / 10)


def test_csv_is_the_dict_and_the_branches(tmp_path):
    result = hysteresis(FORCE, LOAD, FORCE[::-1], UNLOAD[::-1])
    path = tmp_path / "hysteresis.csv"
    text = result.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    data = result.to_dict()
    for name, key in (("force_n", "force_n"), ("vout_load_v", "vout_load_v"), ("difference_v", "difference_v")):
        assert np.allclose([float(row[name]) for row in rows], data[key], rtol=1e-12, atol=0)
    assert np.allclose([float(row["vout_unload_v"]) for row in rows], UNLOAD, rtol=1e-12, atol=1e-15)
    assert data["percent"] == pytest.approx(100 * 0.2 / 3.0, rel=1e-12)
    assert max(data["difference_v"]) == pytest.approx(data["max_difference"], rel=1e-12)


def test_dict_json_dataframe_plot_and_inputs(tmp_path):
    result = hysteresis(FORCE, LOAD, FORCE, UNLOAD)
    data = result.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    figure = result.plot()
    assert isinstance(figure, Figure) and figure.axes
    if HAVE_PANDAS:
        assert list(result.to_dataframe().columns) == ["force_n", "vout_load_v", "vout_unload_v", "difference_v"]
    else:
        with pytest.raises(AnalysisError) as error:
            result.to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)
    source = tmp_path / "in.csv"
    source.write_text("x\n")
    with pytest.raises(CircuitlabError):
        result.to_csv(source, inputs=[source])
    assert source.read_text() == "x\n"
