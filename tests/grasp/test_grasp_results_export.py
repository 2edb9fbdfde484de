"""The grasp results speak the export vocabulary of ``analysis/results_ac.py``.

For a :class:`GraspSimResult`, its :class:`TableComparison` with Table 4.3 and a
:class:`DelaySweep`: ``to_csv``
read back equals ``to_dict`` to 1e-12, ``to_dict`` is strict JSON, ``to_dataframe`` raises one
line naming pandas (or gives the CSV's columns), ``plot`` returns a Figure, and a CSV is never
written onto an input.
"""

from __future__ import annotations

import csv
import io

import matplotlib

matplotlib.use("Agg")
import numpy as np
import pytest

from support import assert_export_contract

from circuitlab.errors import SpecificationError
from circuitlab.grasp.simulate import simulate_grasp, sweep_delays, wilson_interval
from circuitlab.grasp.thesis import compare_with_table

@pytest.fixture(scope="module")
def results():
    run = simulate_grasp("cup", speed_m_s=0.04, control=False, trials=3, seed=2, keep_trace=True)
    (cell,) = compare_with_table([run])
    sweep = sweep_delays("egg-bipod", [0.0, 0.2], trials=4, seed=0)
    return {"run": run, "cell": cell, "sweep": sweep}


def read_back(result, path):
    text = result.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    return {name: [row[name] for row in rows] for name in rows[0]}


def close(texts, expected):
    actual = np.array([float(t) if t != "" else np.nan for t in texts])
    expected = np.array([np.nan if e is None else float(e) for e in expected])
    return np.allclose(actual, expected, rtol=1e-12, atol=0, equal_nan=True)


def test_run_csv_is_the_dict(results, tmp_path):
    data = results["run"].to_dict()
    columns = read_back(results["run"], tmp_path / "run.csv")
    outcomes = data["outcomes"]
    assert columns["trial"] == [str(o["index"]) for o in outcomes] == ["0", "1", "2"]
    for name in ("failure_time_s", "max_slip_m", "detection_delay_s", "mu_static", "index_force_peak_n"):
        assert close(columns[name], [o[name] for o in outcomes]), name
    assert [int(v) for v in columns["failed"]] == [int(o["failed"]) for o in outcomes]
    assert sum(int(v) for v in columns["failed"]) == data["failures"]


def test_cell_csv_is_the_dict(results, tmp_path):
    data = results["cell"].to_dict()
    columns = read_back(results["cell"], tmp_path / "cell.csv")
    assert columns["object"] == ["cup"] and columns["condition"] == [data["condition"]]
    assert close(columns["thesis_low"] + columns["thesis_high"], data["thesis_interval"])
    assert close(columns["model_rate"], [data["model_rate"]])
    # Table 4.3: the cup fails 5 of 6 times without slip control; the interval is Wilson's
    assert data["thesis_failures"] == 5 and data["thesis_interval"] == list(wilson_interval(5, 6))


def test_sweep_csv_is_the_dict(results, tmp_path):
    data = results["sweep"].to_dict()
    columns = read_back(results["sweep"], tmp_path / "sweep.csv")
    assert close(columns["delay_s"], data["delays_s"]) and close(columns["failure_rate"], data["failure_rate"])
    assert close(columns["wilson_low"], [low for low, _ in data["failure_rate_wilson95"]])
    assert [int(v) for v in columns["failures"]] == data["failures"]
    assert data["failure_rate_wilson95"][0] == pytest.approx(wilson_interval(data["failures"][0], 4), rel=1e-12)


@pytest.mark.parametrize("name", ["run", "cell", "sweep"])
def test_dict_json_dataframe_plot_and_inputs(results, name, tmp_path):
    result = results[name]
    assert_export_contract(result, tmp_path)


def test_plot_without_trace_is_a_one_line_error():
    run = simulate_grasp("highlighter", control=False, trials=1, seed=1, pushes=1)
    with pytest.raises(SpecificationError, match="keep_trace=True") as error:
        run.plot()
    assert "\n" not in str(error.value)
