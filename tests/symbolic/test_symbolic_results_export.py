""":class:`TransferFunctionResult` speaks the export vocabulary of ``analysis/results_ac.py``.

An RC low-pass (1 kOhm, 1 uF): ``H(s) = 1000 / (s + 1000)``.  ``to_dict`` carries the expression
as text and is strict JSON; ``to_csv`` (the coefficients of ``s**power``) read back equals
``to_dict``'s ``num``/``den`` to 1e-12, and a symbolic result's CSV is its netlist values';
``to_dataframe`` raises one line naming pandas (or gives the CSV's columns); ``plot`` is the
Bode figure of :func:`circuitlab.figures.bode_figure`; a CSV is never written onto an input.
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
from circuitlab.netlist.circuit import Circuit
from circuitlab.symbolic.transfer import transfer_function

RC = "rc\nV1 in 0 ac 1\nR1 in out 1k\nC1 out 0 1u\n"
try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False


@pytest.fixture(scope="module")
def results():
    circuit = Circuit.from_spice(RC)
    return {"numeric": transfer_function(circuit, node="out"),
            "symbolic": transfer_function(circuit, node="out", symbolic=True)}


def read_back(result, path):
    text = result.to_csv(path)
    assert path.read_text() == text
    rows = list(csv.DictReader(io.StringIO(text)))
    return {name: [float(row[name]) for row in rows] for name in rows[0]}


def test_csv_is_the_dict_coefficients(results, tmp_path):
    data = results["numeric"].to_dict()
    columns = read_back(results["numeric"], tmp_path / "h.csv")
    assert columns["power"] == [1.0, 0.0]
    assert np.allclose(columns["numerator"], [0.0] * (2 - len(data["num"])) + data["num"], rtol=1e-12, atol=0)
    assert np.allclose(columns["denominator"], data["den"], rtol=1e-12, atol=0)
    assert np.allclose(data["den"], [1.0, 1000.0], rtol=1e-12) and np.allclose(data["num"], [1000.0], rtol=1e-12)
    assert read_back(results["symbolic"], tmp_path / "hs.csv") == columns  # at the netlist values


def test_dict_is_strict_json_with_the_expression(results):
    for result in results.values():
        data = result.to_dict()
        assert json.loads(json.dumps(data, allow_nan=False)) == data
        assert isinstance(data["expression"], str) and data["expression"] == result.expression_text()
    assert "R1" in results["symbolic"].to_dict()["expression"]


@pytest.mark.parametrize("name", ["numeric", "symbolic"])
def test_plot_dataframe_and_inputs(results, name, tmp_path):
    result = results[name]
    figure = result.plot(frequencies=np.geomspace(1.0, 1e5, 101))
    assert isinstance(figure, Figure) and len(figure.axes) >= 2
    magnitude = figure.axes[0].get_lines()[0].get_ydata()
    f = np.geomspace(1.0, 1e5, 101)
    assert np.allclose(magnitude, -10 * np.log10(1 + (2 * np.pi * f * 1e-3) ** 2), atol=1e-9)
    if HAVE_PANDAS:
        assert list(result.to_dataframe().columns) == ["power", "numerator", "denominator"]
    else:
        with pytest.raises(AnalysisError) as error:
            result.to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)
    source = tmp_path / "in.cir"
    source.write_text(RC)
    with pytest.raises(CircuitlabError):
        result.to_csv(source, inputs=[source])
    assert source.read_text() == RC
