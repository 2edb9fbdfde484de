"""The design-search, filter-stage and Rw results speak the export vocabulary of ``analysis/results_ac.py``.

``to_csv`` written and read back equals ``to_dict`` to 1e-12 (the numbers are exact), ``to_dict``
is strict JSON (``allow_nan=False``), ``to_dataframe`` equals the CSV's header (or raises one line
naming pandas), ``plot`` returns a matplotlib Figure and a CSV never overwrites an input.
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

import explore_designs
from circuitlab import explore
from circuitlab.design import load_design
from circuitlab.errors import AnalysisError, CircuitlabError
from circuitlab.explore.design_search import explore_design

try:
    import pandas  # noqa: F401
    HAVE_PANDAS = True
except ImportError:
    HAVE_PANDAS = False


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    folder = explore_designs.write(tmp_path_factory.mktemp("user_designs"), "adxl_antialias")
    return {"design": explore_design(load_design(folder), free="C1", fixed="R1", mc_samples=200, seed=3),
            "filter": explore.explore_highpass_rc(fc=1000.0, top=5),
            "rw": explore.explore_rw(series="E12")}


def read_back(result, path):
    result.to_csv(path)
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return {name: [row[name] for row in rows] for name in rows[0]}


def close(texts, expected):
    return np.allclose([float(t) for t in texts], [np.nan if e is None else e for e in expected],
                       rtol=1e-12, atol=0, equal_nan=True)


@pytest.mark.parametrize("name", ["design", "filter", "rw"])
def test_dict_is_strict_json_plot_is_a_figure_dataframe_or_one_line(results, name):
    result = results[name]
    data = result.to_dict()
    assert json.loads(json.dumps(data, allow_nan=False)) == data
    assert isinstance(result.plot(), Figure)
    if HAVE_PANDAS:
        assert list(result.to_dataframe().columns) == result.to_csv().splitlines()[0].split(",")
    else:
        with pytest.raises(AnalysisError) as error:
            result.to_dataframe()
        assert "pandas" in str(error.value) and "\n" not in str(error.value)


def test_design_search_csv_reads_back_its_dict(results, tmp_path):
    result = results["design"]
    data = result.to_dict()
    table = read_back(result, tmp_path / "d.csv")
    ranked = [i for i, label in enumerate(table["set"]) if label == "ranked"]
    assert len(ranked) == len(data["candidates"])
    assert close([table["C1"][i] for i in ranked], [c["values"]["C1"] for c in data["candidates"]])
    assert close([table["fom"][i] for i in ranked], [c["fom"] for c in data["candidates"]])
    assert close([table["yield"][i] for i in ranked], [c["yield"] for c in data["candidates"]])
    assert close([table["fc_hz"][i] for i in ranked], [c["achieved"]["fc_hz"] for c in data["candidates"]])
    assert close([table["term_yield"][i] for i in ranked], [c["terms"]["yield"] for c in data["candidates"]])


def test_filter_and_rw_csv_read_back_their_dicts(results, tmp_path):
    stage = results["filter"]
    table = read_back(stage, tmp_path / "f.csv")
    candidates = stage.to_dict()["candidates"]
    assert close(table["R1"], [c["values"]["R1"] for c in candidates])
    assert close(table["wc_max_fc"], [c["worst_case"]["fc"][1] for c in candidates])
    assert close(table["error"], [c["error"] for c in candidates])
    rw = results["rw"]
    table = read_back(rw, tmp_path / "rw.csv")
    candidates = rw.to_dict()["candidates"]
    assert close(table["rw_ohm"], [c["rw_ohm"] for c in candidates])
    assert close(table["worst_resolution_n"], [c["worst_resolution_n"] for c in candidates])
    assert close(table["fom"], [c["fom"] for c in candidates])


def test_a_csv_never_overwrites_an_input(results, tmp_path):
    source = tmp_path / "input.cir"
    source.write_text("* input\n")
    for result in results.values():
        with pytest.raises(CircuitlabError):
            result.to_csv(source, inputs=[source])
    assert source.read_text() == "* input\n"
