""":class:`MeasurementResult` speaks the export vocabulary of ``analysis/results_ac.py``.

An RC low-pass stepped over R (1 kOhm, 2 kOhm; C = 100 nF): the ``-3.0103 dB`` crossing is
``1 / (2 pi R C)`` (1591.5 Hz, 795.8 Hz); a level never crossed fails.  ``to_csv`` read back
equals ``to_dict`` to 1e-12 (a failure's value NaN in the CSV, null in JSON), ``to_dict`` is
strict JSON, ``to_dataframe`` raises one line naming pandas (or gives the CSV's columns), and a
CSV is never written onto an input.  A measurement is one number: it has no plot.
"""

from __future__ import annotations

import csv
import io
import json
import math

import pytest

from circuitlab.analysis.measure import measure
from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.netlist.circuit import Circuit

NETLIST = ("rc\n.param rv=1k\nV1 in 0 dc 0 ac 1\nR1 in out {rv}\nC1 out 0 100n\n.ac dec 100 10 1meg\n"
           ".step param rv list 1k 2k\n.meas ac fc when vdb(out)=-3.0103\n.meas ac f60 when vdb(out)=-300\n")
try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False


@pytest.fixture(scope="module")
def results():
    return measure(Circuit.from_spice(NETLIST))


def test_csv_is_the_dict_and_the_closed_form(results, tmp_path):
    corners = [r for r in results if r.name == "fc"]
    assert [r.step for r in corners] == [(("rv", 1e3),), (("rv", 2e3),)]
    for result in results:
        path = tmp_path / f"{result.name}.csv"
        text = result.to_csv(path)
        assert path.read_text() == text
        (row,) = list(csv.DictReader(io.StringIO(text)))
        data = result.to_dict()
        assert row["name"] == data["name"] and row["analysis"] == data["analysis"] == "ac"
        assert float(row["step_rv"]) == data["step"]["rv"]
        if data["value"] is None:
            assert math.isnan(float(row["value"])) and row["failure"] == data["failure"] != ""
        else:
            assert float(row["value"]) == pytest.approx(data["value"], rel=1e-12, abs=0)
            assert row["failure"] == ""
            assert data["value"] == pytest.approx(1 / (2 * math.pi * data["step"]["rv"] * 100e-9), rel=1e-4)


def test_dict_json_dataframe_and_inputs(results, tmp_path):
    for result in results:
        data = result.to_dict()
        assert json.loads(json.dumps(data, allow_nan=False)) == data
        assert data["card"].startswith(".meas ac")
    if HAVE_PANDAS:
        assert list(results[0].to_dataframe().columns) == ["name", "analysis", "value", "step_rv", "failure"]
    else:
        with pytest.raises(AnalysisError) as error:
            results[0].to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)
    source = tmp_path / "in.cir"
    source.write_text(NETLIST)
    with pytest.raises(CircuitlabError):
        results[0].to_csv(source, inputs=[source])
    assert source.read_text() == NETLIST
